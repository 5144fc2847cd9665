//! Shared helpers for the graph tests.
#![allow(dead_code)] // each test binary uses its own subset

use probelight_graph::*;

pub const FRAGMENT: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::FRAGMENT_SHADER;
pub const COMPUTE: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::COMPUTE_SHADER;

pub fn clear_color() -> LoadOp {
    LoadOp::Clear(ClearValue::Color([0.0; 4]))
}

pub fn clear_depth() -> LoadOp {
    LoadOp::Clear(ClearValue::Depth(1.0))
}

pub fn full(format: vk::Format) -> ImageDesc {
    ImageDesc::output_relative(format, 1.0)
}

pub fn rgba8() -> ImageDesc {
    full(vk::Format::R8G8B8A8_UNORM)
}

/// A swapchain image as acquired: contents undefined, the acquire semaphore waited on at
/// colour output; left in PRESENT_SRC by the present pass.
pub fn import_swapchain<C>(graph: &mut RenderGraph<C>) -> ImageHandle {
    graph.import_image(
        "swapchain",
        full(vk::Format::B8G8R8A8_SRGB),
        ImageState {
            layout: vk::ImageLayout::UNDEFINED,
            stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
            access: vk::AccessFlags2::NONE,
        },
        ImageState {
            layout: vk::ImageLayout::PRESENT_SRC_KHR,
            stage: vk::PipelineStageFlags2::NONE,
            access: vk::AccessFlags2::NONE,
        },
    )
}

pub fn options() -> CompileOptions<'static> {
    CompileOptions::new(1280, 720)
}

pub fn compile<C>(graph: RenderGraph<C>) -> Plan {
    match graph.compile(&options()) {
        Ok(compiled) => compiled.plan,
        Err(error) => panic!("the graph should compile: {error}"),
    }
}

/// Why the graph does not compile (the reason without the declarations' source lines).
pub fn compile_error<C>(graph: RenderGraph<C>) -> ErrorKind {
    *located_compile_error(graph).kind
}

/// The whole error, with the source lines of the declarations it names.
pub fn located_compile_error<C>(graph: RenderGraph<C>) -> GraphError {
    match graph.compile(&options()) {
        Ok(_) => panic!("the graph should not compile"),
        Err(error) => error,
    }
}

pub fn pass<'p>(plan: &'p Plan, name: &str) -> &'p PlannedPass {
    plan.passes
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no pass '{name}'"))
}

pub fn barrier_for(pass: &PlannedPass, image: ResourceId) -> Option<&ImageBarrier> {
    pass.image_barriers.iter().find(|b| b.image == image)
}

pub fn names(plan: &Plan) -> Vec<&str> {
    plan.passes.iter().map(|p| p.name.as_str()).collect()
}
