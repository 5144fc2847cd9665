//! Vulkan: the context, memory, shaders, and the executor that records a compiled render graph.
//! Nothing here knows which passes exist.

pub mod context;
pub mod device_info;
pub mod executor;
pub mod memory;
pub mod pipeline;
pub mod shader_compiler;
pub mod shaders;
pub mod swapchain;

pub use context::{Context, ContextOptions};
pub use device_info::DeviceInfo;
pub use executor::{
    execute, CpuScope, ExecuteOptions, Executor, FrameTimings, GpuClock, Imports,
    PipelineStatistics, RecordCtx, Submission,
};
pub use memory::{Buffer, Image};

/// How many frames the window lets the GPU work on while the CPU prepares the next.
pub const FRAMES_IN_FLIGHT: usize = 2;
