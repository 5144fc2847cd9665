#![deny(missing_docs)]
//! A render graph with no device: declare a frame's passes and the resources they read and
//! write, then `compile()` it into a plain-data [`Plan`] that a Vulkan recorder walks.
//!
//! # The chapter plan
//!
//! 1. **Declare** ([`RenderGraph`], [`PassBuilder`]). Resources are transient (sized absolutely
//!    or relative to the output; memory owned by the graph) or imported (swapchain, readback,
//!    history). Each pass says how it uses them: colour/depth attachment, sampled, storage,
//!    transfer, present. Handles are versioned: a write consumes the handle and returns the
//!    next version, so a pass can only name a superseded version through `clone()`.
//! 2. **Compile** (`compile/`, one function per phase, in this order):
//!    1. *descriptions* — resolve every image's size for the output; reject nonsense.
//!    2. *versions* — follow the handles: who wrote and who read each version. Stale clones,
//!       two writers of one version and reads of never-written contents are errors.
//!    3. *dependencies* — read-after-write, write-after-write, write-after-read between passes.
//!    4. *order* — topological, declaration order breaking ties; a cycle is an error. (With
//!       versioned handles every dependency points forward in declaration order; the one
//!       cycle a frame can declare is a pass that reads its own output.)
//!    5. *usages* — merge each pass's uses of one resource (a depth buffer may be a read-only
//!       attachment and sampled at once); conflicting layouts, wrong formats and attachment
//!       sizes are errors.
//!    6. *culling* — keep only passes whose outputs reach a sink: an imported resource's final
//!       version, a presented image, or a pass marked `side_effect()`.
//!    7. *lifetimes* — first and last schedule position of every resource.
//!    8. *image usage flags* — the union of each image's live uses.
//!    9. *aliasing* — transients whose lifetimes do not overlap share one allocation.
//!    10. *barriers* — synchronization2 barriers and layout transitions before
//!        each pass, aliasing barriers, and final transitions of imported images.
//! 3. **Keep** ([`Persistent`]): an image that outlives the frame carries the key of the
//!    inputs its contents were made from; a frame with the same key imports it readable and
//!    declares no pass to refill it (shadow maps while only the camera moves).
//! 4. **Reuse** ([`PlanCache`]): a frame declared with the same shape as the last one
//!    (passes, resources, uses, output size) gets the last plan back without compiling.
//! 5. **Record**: the renderer walks [`Plan::passes`], records each pass's barriers and then
//!    [`CompiledGraph::record_pass`]. [`Plan::to_dot`] and [`Plan::to_json`] show the plan.
//!
//! A mistake is a [`GraphError`]: its [`ErrorKind`] names the passes and resources, and its
//! [`Site`]s say which source lines declared them (every declaring method is
//! `#[track_caller]`), e.g. `pass 'tonemap' reads 'hdr', but no pass wrote it [pass 'tonemap'
//! at src/frame.rs:40; its use of 'hdr' at src/frame.rs:41; image 'hdr' at src/frame.rs:12]`.
//!
//! # A small frame
//!
//! ```
//! use probelight_graph::*;
//!
//! struct Recorder; // the renderer's command-recording context
//!
//! let mut graph = RenderGraph::<Recorder>::new();
//! let albedo = graph.create_image("albedo", ImageDesc::output_relative(vk::Format::R8G8B8A8_UNORM, 1.0));
//! let depth = graph.create_image("depth", ImageDesc::output_relative(vk::Format::D32_SFLOAT, 1.0));
//! let hdr = graph.create_image("hdr", ImageDesc::output_relative(vk::Format::R16G16B16A16_SFLOAT, 1.0));
//! let swapchain = graph.import_image(
//!     "swapchain",
//!     ImageDesc::output_relative(vk::Format::B8G8R8A8_SRGB, 1.0),
//!     ImageState {
//!         layout: vk::ImageLayout::UNDEFINED,
//!         stage: vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
//!         access: vk::AccessFlags2::NONE,
//!     },
//!     ImageState::UNDEFINED,
//! );
//!
//! let mut gbuffer = graph.add_pass("gbuffer", PassKind::Graphics);
//! let albedo = gbuffer.write_color(albedo, LoadOp::Clear(ClearValue::Color([0.0; 4])));
//! let depth = gbuffer.write_depth(depth, LoadOp::Clear(ClearValue::Depth(1.0)));
//! gbuffer.execute(|_: &mut Recorder| { /* draw the meshes */ });
//!
//! let mut lighting = graph.add_pass("lighting", PassKind::Graphics);
//! lighting.read_sampled(&albedo, vk::PipelineStageFlags2::FRAGMENT_SHADER);
//! lighting.read_depth(&depth); // depth test skips the background ...
//! lighting.read_sampled(&depth, vk::PipelineStageFlags2::FRAGMENT_SHADER); // ... and positions
//! let hdr = lighting.write_color(hdr, LoadOp::Clear(ClearValue::Color([0.0; 4])));
//! drop(lighting); // registered without a callback
//!
//! let mut tonemap = graph.add_pass("tonemap", PassKind::Graphics);
//! tonemap.read_sampled(&hdr, vk::PipelineStageFlags2::FRAGMENT_SHADER);
//! let swapchain = tonemap.write_color(swapchain, LoadOp::DontCare);
//! drop(tonemap);
//!
//! graph.add_pass("present", PassKind::Graphics).present(swapchain);
//!
//! let compiled = graph.compile(&CompileOptions::new(1280, 720)).expect("a valid frame");
//! let plan = &compiled.plan;
//! let order: Vec<&str> = plan.passes.iter().map(|p| p.name.as_str()).collect();
//! assert_eq!(order, ["gbuffer", "lighting", "tonemap", "present"]);
//! // The depth buffer goes from attachment to read-only before lighting.
//! let depth_barrier = plan.passes[1].image_barriers.iter().find(|b| b.image == depth.id()).unwrap();
//! assert_eq!(depth_barrier.old_layout, vk::ImageLayout::ATTACHMENT_OPTIMAL);
//! assert_eq!(depth_barrier.new_layout, vk::ImageLayout::READ_ONLY_OPTIMAL);
//! // albedo and depth are dead once lighting ends; tonemap's hdr does not alias them because
//! // hdr is alive during lighting too.
//! assert!(plan.memory.aliased_bytes <= plan.memory.unaliased_bytes);
//! println!("{}", plan.to_dot(None));
//! ```

mod builder;
mod cache;
mod compile;
mod dot;
mod error;
mod persistent;
mod plan;
mod resource;
mod usage;

pub use ash::vk;

pub use builder::{ClearValue, LoadOp, PassBuilder, PassKind, RenderGraph};
pub use cache::PlanCache;
pub use compile::{CompileOptions, ImageMemory, ESTIMATE_ALIGNMENT};
pub use error::{ErrorKind, GraphError, Site};
pub use persistent::{Import, Persistent};
pub use plan::{
    AliasSlot, Attachment, BufferBarrier, CompiledGraph, CulledPass, ImageBarrier, ImageUse,
    MemoryReport, Plan, PlannedBuffer, PlannedImage, PlannedPass,
};
pub use resource::{
    Buffer, BufferDesc, BufferHandle, Handle, Image, ImageDesc, ImageExtent, ImageHandle,
    ImageState, PassId, ResourceId,
};
pub use usage::format_aspect;
