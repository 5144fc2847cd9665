//! probelight: real-time HDR image-based lighting with deferred shading (Horsch 2008) on Vulkan.
//!
//! The way data flows through a frame:
//! environment file -> [`env`](mod@env) (cleaned map, N lights) -> [`scene`] (meshes, camera) ->
//! [`job`] (options resolved) -> [`frame`] (the frame declared as a render graph of
//! [`passes`]) -> `probelight_graph::compile` (a plain-data plan) -> [`vk::executor`]
//! (records and submits it) -> readback -> EXR/PNG.

pub mod accumulate;
pub mod bench;
pub mod budget;
pub mod decoder_guard;
pub mod env;
pub mod frame;
pub mod fuzz;
pub mod job;
pub mod metrics;
pub mod output;
pub mod passes;
pub mod profile;
pub mod progress;
pub mod renderer;
pub mod scene;
pub mod shadows;
pub mod view;
pub mod vk;
