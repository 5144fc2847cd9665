//! Vulkan: the context, memory, shaders, and the executor that records a compiled render graph.
//! Nothing here knows which passes exist.
//!
//! # Safety
//!
//! Every Vulkan call through `ash` is `unsafe`: the compiler cannot check the API's valid
//! usage. The `unsafe` blocks of this crate (here, in `passes/`, `renderer/`, `frame/` and
//! `view/`) rely on these invariants instead of a comment each:
//!
//! 1. **Ownership.** Every handle is created by one owner ([`Context`] for the device, queue,
//!    command pool and allocator; [`memory::Buffer`] and [`memory::Image`] for theirs;
//!    `pipelines::Pipelines` for pipelines, layouts and shader modules; the [`Executor`] for
//!    transient images, their memory and its query pools; the window's frame slots for their
//!    command buffers, fences and semaphores) and destroyed by it exactly once, children before
//!    their parent, after the device is done with them (`device_wait_idle` or the owning
//!    frame's fence). The validation layer, on in every test and debug run, reports any object
//!    left at device destruction as an error.
//! 2. **Lifetimes across the GPU.** Nothing a submitted command buffer uses is destroyed or
//!    rewritten before its fence has signalled: a waiting [`execute`] returns after the fence;
//!    a frame in flight ([`Executor::submit`]) owns its executor's transients and query pools,
//!    and its frame copy of the scene data, until its slot's fence is waited for.
//! 3. **Synchronisation and layouts** come from the render graph's plan: each pass's barriers
//!    and layout transitions are computed without a device (`probelight_graph`) and recorded
//!    before the pass; record-time checks (debug builds) stop a pass from touching a resource it
//!    did not declare. Synchronisation validation runs in the tests.
//! 4. **Parameters.** Structures passed to Vulkan are built with `ash`'s builders from values
//!    that outlive the call (slices and `CString`s held in locals); counts come from the slices
//!    themselves. Push constants and uploads are `bytemuck::Pod` types, so their bytes are
//!    defined (no padding).
//! 5. **Host access.** Mapped memory (`memory::Buffer::mapped`) is read only after the fence of
//!    the frame that wrote it, and only within the allocation's size.

pub mod binding;
pub mod context;
pub mod device_info;
pub mod executor;
pub mod memory;
pub mod pipeline;
pub mod pipelines;
pub mod reflect;
pub mod shader_compiler;
pub mod shaders;
pub mod swapchain;

pub use context::{Context, ContextOptions};
pub use device_info::DeviceInfo;
pub use executor::{
    execute, CpuScope, ExecuteOptions, Executor, FrameTimings, GpuClock, Imports,
    PipelineStatistics, Poison, RecordCtx, Submission,
};
pub use memory::{Buffer, Image, TexelBuffer};

/// How many frames the window lets the GPU work on while the CPU prepares the next.
pub const FRAMES_IN_FLIGHT: usize = 2;
