//! The core of compile(): order, layouts, barriers, attachments and lifetimes of a small
//! deferred frame, and the classic depth-then-sample layout bug.

mod common;

use common::*;
use probelight_graph::*;

use vk::AccessFlags2 as A;
use vk::ImageLayout as L;
use vk::PipelineStageFlags2 as S;

const TESTS: S = S::from_raw(S::EARLY_FRAGMENT_TESTS.as_raw() | S::LATE_FRAGMENT_TESTS.as_raw());

struct Frame {
    albedo: ResourceId,
    depth: ResourceId,
    hdr: ResourceId,
    swapchain: ResourceId,
}

/// gbuffer -> lighting (read-only depth + sampled depth) -> tonemap -> present.
fn small_frame() -> (RenderGraph<Vec<String>>, Frame) {
    let mut graph = RenderGraph::new();
    let albedo = graph.create_image("albedo", rgba8());
    let depth = graph.create_image("depth", full(vk::Format::D32_SFLOAT));
    let hdr = graph.create_image("hdr", full(vk::Format::R16G16B16A16_SFLOAT));
    let swapchain = import_swapchain(&mut graph);
    let ids = Frame {
        albedo: albedo.id(),
        depth: depth.id(),
        hdr: hdr.id(),
        swapchain: swapchain.id(),
    };

    let mut gbuffer = graph.add_pass("gbuffer", PassKind::Graphics);
    let albedo = gbuffer.write_color(albedo, clear_color());
    let depth = gbuffer.write_depth(depth, clear_depth());
    gbuffer.execute(|log: &mut Vec<String>| log.push("gbuffer".into()));

    let mut lighting = graph.add_pass("lighting", PassKind::Graphics);
    lighting.read_sampled(&albedo, FRAGMENT);
    lighting.read_depth(&depth);
    lighting.read_sampled(&depth, FRAGMENT);
    let hdr = lighting.write_color(hdr, clear_color());
    lighting.execute(|log: &mut Vec<String>| log.push("lighting".into()));

    let mut tonemap = graph.add_pass("tonemap", PassKind::Graphics);
    tonemap.read_sampled(&hdr, FRAGMENT);
    let swapchain = tonemap.write_color(swapchain, LoadOp::DontCare);
    tonemap.execute(|log: &mut Vec<String>| log.push("tonemap".into()));

    graph
        .add_pass("present", PassKind::Graphics)
        .present(swapchain);
    (graph, ids)
}

fn expect_barrier(
    pass: &PlannedPass,
    image: ResourceId,
    (old_layout, new_layout): (L, L),
    (src_stage, src_access): (S, A),
    (dst_stage, dst_access): (S, A),
) {
    let barrier = barrier_for(pass, image)
        .unwrap_or_else(|| panic!("pass '{}' has no barrier for image {image:?}", pass.name));
    assert_eq!(
        (barrier.old_layout, barrier.new_layout),
        (old_layout, new_layout),
        "{}",
        pass.name
    );
    assert_eq!(
        (barrier.src_stage, barrier.src_access),
        (src_stage, src_access),
        "{}",
        pass.name
    );
    assert_eq!(
        (barrier.dst_stage, barrier.dst_access),
        (dst_stage, dst_access),
        "{}",
        pass.name
    );
}

#[test]
fn small_frame_runs_in_declaration_order() {
    let (graph, _) = small_frame();
    let plan = compile(graph);
    assert_eq!(names(&plan), ["gbuffer", "lighting", "tonemap", "present"]);
    assert!(plan.culled.is_empty());
}

#[test]
fn small_frame_barriers_and_layouts() {
    let (graph, f) = small_frame();
    let plan = compile(graph);
    let colour_write = (S::COLOR_ATTACHMENT_OUTPUT, A::COLOR_ATTACHMENT_WRITE);
    let sampled = (S::FRAGMENT_SHADER, A::SHADER_SAMPLED_READ);
    let nothing = (S::NONE, A::NONE);

    let gbuffer = pass(&plan, "gbuffer");
    assert_eq!(gbuffer.image_barriers.len(), 2);
    expect_barrier(
        gbuffer,
        f.albedo,
        (L::UNDEFINED, L::ATTACHMENT_OPTIMAL),
        nothing,
        colour_write,
    );
    let depth_rw = A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE;
    expect_barrier(
        gbuffer,
        f.depth,
        (L::UNDEFINED, L::ATTACHMENT_OPTIMAL),
        nothing,
        (TESTS, depth_rw),
    );
    assert_eq!(
        barrier_for(gbuffer, f.depth).unwrap().aspect,
        vk::ImageAspectFlags::DEPTH
    );
    assert_eq!(
        barrier_for(gbuffer, f.albedo).unwrap().aspect,
        vk::ImageAspectFlags::COLOR
    );

    let lighting = pass(&plan, "lighting");
    assert_eq!(lighting.image_barriers.len(), 3);
    expect_barrier(
        lighting,
        f.albedo,
        (L::ATTACHMENT_OPTIMAL, L::READ_ONLY_OPTIMAL),
        colour_write,
        sampled,
    );
    expect_barrier(
        lighting,
        f.depth,
        (L::ATTACHMENT_OPTIMAL, L::READ_ONLY_OPTIMAL),
        (TESTS, A::DEPTH_STENCIL_ATTACHMENT_WRITE),
        (
            TESTS | S::FRAGMENT_SHADER,
            A::DEPTH_STENCIL_ATTACHMENT_READ | A::SHADER_SAMPLED_READ,
        ),
    );
    expect_barrier(
        lighting,
        f.hdr,
        (L::UNDEFINED, L::ATTACHMENT_OPTIMAL),
        nothing,
        colour_write,
    );

    let tonemap = pass(&plan, "tonemap");
    assert_eq!(tonemap.image_barriers.len(), 2);
    expect_barrier(
        tonemap,
        f.hdr,
        (L::ATTACHMENT_OPTIMAL, L::READ_ONLY_OPTIMAL),
        colour_write,
        sampled,
    );
    // The acquire semaphore waits at colour output: chain the transition to it.
    expect_barrier(
        tonemap,
        f.swapchain,
        (L::UNDEFINED, L::ATTACHMENT_OPTIMAL),
        (S::COLOR_ATTACHMENT_OUTPUT, A::NONE),
        colour_write,
    );

    let present = pass(&plan, "present");
    assert_eq!(present.image_barriers.len(), 1);
    expect_barrier(
        present,
        f.swapchain,
        (L::ATTACHMENT_OPTIMAL, L::PRESENT_SRC_KHR),
        colour_write,
        nothing,
    );
    // Already in the final state: nothing after the last pass.
    assert!(plan.final_barriers.is_empty());
    assert!(plan.passes.iter().all(|p| p.buffer_barriers.is_empty()));
}

#[test]
fn small_frame_attachments() {
    let (graph, f) = small_frame();
    let plan = compile(graph);
    let gbuffer = pass(&plan, "gbuffer");
    assert_eq!(gbuffer.render_extent, Some((1280, 720)));
    assert_eq!(gbuffer.color_attachments.len(), 1);
    let albedo = &gbuffer.color_attachments[0];
    assert_eq!(
        (albedo.image, albedo.layout, albedo.store),
        (f.albedo, L::ATTACHMENT_OPTIMAL, true)
    );
    let depth = gbuffer.depth_attachment.as_ref().unwrap();
    assert_eq!(
        (depth.image, depth.store, depth.read_only),
        (f.depth, true, false)
    );
    assert_eq!(depth.load, clear_depth());

    let lighting = pass(&plan, "lighting");
    let depth = lighting.depth_attachment.as_ref().unwrap();
    assert_eq!(
        (depth.layout, depth.load, depth.read_only),
        (L::READ_ONLY_OPTIMAL, LoadOp::Load, true)
    );
    let sampled_depth = lighting
        .image_uses
        .iter()
        .find(|u| u.image == f.depth)
        .unwrap();
    assert_eq!(sampled_depth.layout, L::READ_ONLY_OPTIMAL);

    let tonemap = pass(&plan, "tonemap");
    let swapchain = &tonemap.color_attachments[0];
    assert_eq!(
        (swapchain.image, swapchain.store, swapchain.load),
        (f.swapchain, true, LoadOp::DontCare)
    );
}

#[test]
fn small_frame_images_lifetimes_and_usage() {
    let (graph, f) = small_frame();
    let plan = compile(graph);
    let image = |id: ResourceId| &plan.images[id.0 as usize];
    assert_eq!(image(f.albedo).lifetime, Some((0, 1)));
    assert_eq!(image(f.depth).lifetime, Some((0, 1)));
    assert_eq!(image(f.hdr).lifetime, Some((1, 2)));
    assert_eq!(image(f.swapchain).lifetime, Some((2, 3)));
    use vk::ImageUsageFlags as U;
    assert_eq!(image(f.albedo).usage, U::COLOR_ATTACHMENT | U::SAMPLED);
    assert_eq!(
        image(f.depth).usage,
        U::DEPTH_STENCIL_ATTACHMENT | U::SAMPLED
    );
    assert_eq!(image(f.swapchain).usage, U::COLOR_ATTACHMENT);
    assert!(image(f.swapchain).imported && image(f.swapchain).alias.is_none());
    assert_eq!((image(f.hdr).width, image(f.hdr).height), (1280, 720));
    for id in [f.albedo, f.depth, f.hdr] {
        assert!(image(id).alias.is_some(), "transient {id:?} gets a slot");
    }
}

#[test]
fn record_pass_runs_the_callbacks_in_plan_order() {
    let (graph, _) = small_frame();
    let mut compiled = graph.compile(&options()).unwrap();
    let mut log = Vec::new();
    let order: Vec<PassId> = compiled.plan.passes.iter().map(|p| p.id).collect();
    for id in order {
        compiled.record_pass(id, &mut log); // "present" has no callback: a no-op
    }
    assert_eq!(log, ["gbuffer", "lighting", "tonemap"]);
    compiled.record_pass(PassId(99), &mut log);
    assert_eq!(log.len(), 3);
}

/// Depth written in one pass and sampled in the next: the layout must change from
/// ATTACHMENT_OPTIMAL to READ_ONLY_OPTIMAL, after the depth writes, before the shader reads.
#[test]
fn depth_written_then_sampled_is_transitioned() {
    for (format, aspect) in [
        (vk::Format::D32_SFLOAT, vk::ImageAspectFlags::DEPTH),
        (
            vk::Format::D24_UNORM_S8_UINT,
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL,
        ),
    ] {
        let mut graph = RenderGraph::<()>::new();
        let depth = graph.create_image("shadow_map", ImageDesc::absolute(format, 1024, 1024));
        let out = graph.import_image("out", rgba8(), ImageState::UNDEFINED, ImageState::UNDEFINED);
        let mut shadow = graph.add_pass("shadow", PassKind::Graphics);
        let depth = shadow.write_depth(depth, clear_depth());
        drop(shadow);
        let mut shade = graph.add_pass("shade", PassKind::Graphics);
        shade.read_sampled(&depth, FRAGMENT);
        shade.write_color(out, clear_color());
        drop(shade);
        let plan = compile(graph);

        let shadow = pass(&plan, "shadow");
        assert_eq!(shadow.render_extent, Some((1024, 1024)));
        assert!(
            shadow.depth_attachment.as_ref().unwrap().store,
            "the depth is read later"
        );
        let shade = pass(&plan, "shade");
        let barrier = barrier_for(shade, depth.id()).expect("a barrier before sampling");
        assert_eq!(barrier.old_layout, L::ATTACHMENT_OPTIMAL);
        assert_eq!(barrier.new_layout, L::READ_ONLY_OPTIMAL);
        assert_eq!(barrier.src_stage, TESTS);
        assert_eq!(barrier.src_access, A::DEPTH_STENCIL_ATTACHMENT_WRITE);
        assert_eq!(barrier.dst_stage, S::FRAGMENT_SHADER);
        assert_eq!(barrier.dst_access, A::SHADER_SAMPLED_READ);
        assert_eq!(barrier.aspect, aspect);
        assert_eq!(
            plan.images[depth.id().0 as usize].usage,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED
        );
    }
}
