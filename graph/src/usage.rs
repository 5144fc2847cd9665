//! The one table of what each declared usage means to Vulkan: pipeline stages, access,
//! image layout and the image-usage flag the image must be created with. Everything else in
//! the crate derives barriers from these values; nothing else spells out a layout.

use ash::vk;

use crate::builder::LoadOp;

/// How a pass uses an image (one call on the `PassBuilder`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ImageUsage {
    ColorAttachment {
        load: LoadOp,
    },
    DepthAttachment {
        load: LoadOp,
    },
    /// Depth test without depth writes; can be sampled in the same pass.
    ReadOnlyDepth,
    Sampled {
        stages: vk::PipelineStageFlags2,
    },
    StorageRead {
        stages: vk::PipelineStageFlags2,
    },
    StorageWrite {
        stages: vk::PipelineStageFlags2,
    },
    TransferRead,
    TransferWrite,
    Present,
}

/// The Vulkan meaning of one usage.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct ImageSync {
    pub stage: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub layout: vk::ImageLayout,
    pub usage: vk::ImageUsageFlags,
}

/// Which kind of format a usage needs.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum FormatClass {
    Color,
    Depth,
}

const FRAGMENT_TESTS: vk::PipelineStageFlags2 = vk::PipelineStageFlags2::from_raw(
    vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS.as_raw()
        | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS.as_raw(),
);

impl ImageUsage {
    /// Produces a new version of the image.
    pub fn writes(&self) -> bool {
        matches!(
            self,
            ImageUsage::ColorAttachment { .. }
                | ImageUsage::DepthAttachment { .. }
                | ImageUsage::StorageWrite { .. }
                | ImageUsage::TransferWrite
        )
    }

    /// Needs the previous contents, so some pass must have written them: every read, and an
    /// attachment with `LoadOp::Load`.
    pub fn needs_contents(&self) -> bool {
        match self {
            ImageUsage::ColorAttachment { load } | ImageUsage::DepthAttachment { load } => {
                matches!(load, LoadOp::Load)
            }
            ImageUsage::StorageWrite { .. } | ImageUsage::TransferWrite => false,
            _ => true,
        }
    }

    /// The previous contents can survive into what this usage leaves behind: what needs them,
    /// plus storage and transfer writes, which may cover only part of the image.
    pub fn keeps_contents(&self) -> bool {
        self.needs_contents()
            || matches!(
                self,
                ImageUsage::StorageWrite { .. } | ImageUsage::TransferWrite
            )
    }

    pub fn sync(&self) -> ImageSync {
        use vk::AccessFlags2 as A;
        use vk::ImageLayout as L;
        use vk::ImageUsageFlags as U;
        use vk::PipelineStageFlags2 as S;
        let (stage, access, layout, usage) = match *self {
            ImageUsage::ColorAttachment { load } => {
                // Loading reads the attachment; blending may too, but only a Load pass can blend
                // onto meaningful contents.
                let access = match load {
                    LoadOp::Load => A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE,
                    _ => A::COLOR_ATTACHMENT_WRITE,
                };
                (
                    S::COLOR_ATTACHMENT_OUTPUT,
                    access,
                    L::ATTACHMENT_OPTIMAL,
                    U::COLOR_ATTACHMENT,
                )
            }
            ImageUsage::DepthAttachment { .. } => (
                FRAGMENT_TESTS,
                A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                L::ATTACHMENT_OPTIMAL,
                U::DEPTH_STENCIL_ATTACHMENT,
            ),
            ImageUsage::ReadOnlyDepth => (
                FRAGMENT_TESTS,
                A::DEPTH_STENCIL_ATTACHMENT_READ,
                L::READ_ONLY_OPTIMAL,
                U::DEPTH_STENCIL_ATTACHMENT,
            ),
            ImageUsage::Sampled { stages } => (
                stages,
                A::SHADER_SAMPLED_READ,
                L::READ_ONLY_OPTIMAL,
                U::SAMPLED,
            ),
            ImageUsage::StorageRead { stages } => {
                (stages, A::SHADER_STORAGE_READ, L::GENERAL, U::STORAGE)
            }
            ImageUsage::StorageWrite { stages } => {
                (stages, A::SHADER_STORAGE_WRITE, L::GENERAL, U::STORAGE)
            }
            ImageUsage::TransferRead => (
                S::ALL_TRANSFER,
                A::TRANSFER_READ,
                L::TRANSFER_SRC_OPTIMAL,
                U::TRANSFER_SRC,
            ),
            ImageUsage::TransferWrite => (
                S::ALL_TRANSFER,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                U::TRANSFER_DST,
            ),
            // Presentation waits on a semaphore, not on a stage: the barrier only transitions.
            ImageUsage::Present => (S::NONE, A::NONE, L::PRESENT_SRC_KHR, U::empty()),
        };
        ImageSync {
            stage,
            access,
            layout,
            usage,
        }
    }

    /// The pipeline stages the caller named, where the usage takes them.
    pub fn named_stages(&self) -> Option<vk::PipelineStageFlags2> {
        match *self {
            ImageUsage::Sampled { stages }
            | ImageUsage::StorageRead { stages }
            | ImageUsage::StorageWrite { stages } => Some(stages),
            _ => None,
        }
    }

    pub fn format_class(&self) -> Option<FormatClass> {
        match self {
            ImageUsage::ColorAttachment { .. } => Some(FormatClass::Color),
            ImageUsage::DepthAttachment { .. } | ImageUsage::ReadOnlyDepth => {
                Some(FormatClass::Depth)
            }
            _ => None,
        }
    }

    /// For error messages.
    pub fn describe(&self) -> &'static str {
        match self {
            ImageUsage::ColorAttachment { .. } => "colour attachment",
            ImageUsage::DepthAttachment { .. } => "depth attachment",
            ImageUsage::ReadOnlyDepth => "read-only depth attachment",
            ImageUsage::Sampled { .. } => "sampled image",
            ImageUsage::StorageRead { .. } => "storage image (read)",
            ImageUsage::StorageWrite { .. } => "storage image (write)",
            ImageUsage::TransferRead => "transfer source",
            ImageUsage::TransferWrite => "transfer destination",
            ImageUsage::Present => "presented image",
        }
    }
}

/// How a pass uses a buffer: the caller names stages and access directly.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct BufferUsage {
    pub stages: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub writes: bool,
}

impl BufferUsage {
    /// The buffer-usage flags the accesses imply.
    pub fn usage_flags(&self) -> vk::BufferUsageFlags {
        use vk::AccessFlags2 as A;
        use vk::BufferUsageFlags as U;
        let table = [
            (A::INDIRECT_COMMAND_READ, U::INDIRECT_BUFFER),
            (A::INDEX_READ, U::INDEX_BUFFER),
            (A::VERTEX_ATTRIBUTE_READ, U::VERTEX_BUFFER),
            (A::UNIFORM_READ, U::UNIFORM_BUFFER),
            (A::SHADER_READ, U::UNIFORM_BUFFER | U::STORAGE_BUFFER),
            (A::SHADER_STORAGE_READ, U::STORAGE_BUFFER),
            (A::SHADER_WRITE, U::STORAGE_BUFFER),
            (A::SHADER_STORAGE_WRITE, U::STORAGE_BUFFER),
            (A::TRANSFER_READ, U::TRANSFER_SRC),
            (A::TRANSFER_WRITE, U::TRANSFER_DST),
        ];
        table
            .iter()
            .filter(|(access, _)| self.access.intersects(*access))
            .fold(U::empty(), |flags, (_, usage)| flags | *usage)
    }
}

/// Every access bit that writes memory. Only writes need to be made available by a barrier;
/// a read before a write needs an execution dependency alone.
pub(crate) const WRITE_ACCESS: vk::AccessFlags2 = vk::AccessFlags2::from_raw(
    vk::AccessFlags2::SHADER_WRITE.as_raw()
        | vk::AccessFlags2::SHADER_STORAGE_WRITE.as_raw()
        | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE.as_raw()
        | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE.as_raw()
        | vk::AccessFlags2::TRANSFER_WRITE.as_raw()
        | vk::AccessFlags2::HOST_WRITE.as_raw()
        | vk::AccessFlags2::MEMORY_WRITE.as_raw()
        | vk::AccessFlags2::ACCELERATION_STRUCTURE_WRITE_KHR.as_raw()
        | vk::AccessFlags2::TRANSFORM_FEEDBACK_WRITE_EXT.as_raw()
        | vk::AccessFlags2::TRANSFORM_FEEDBACK_COUNTER_WRITE_EXT.as_raw(),
);

pub(crate) fn write_bits(access: vk::AccessFlags2) -> vk::AccessFlags2 {
    access & WRITE_ACCESS
}

/// The aspects a barrier on an image of this format must name.
pub fn format_aspect(format: vk::Format) -> vk::ImageAspectFlags {
    use vk::Format as F;
    use vk::ImageAspectFlags as A;
    match format {
        F::D16_UNORM | F::X8_D24_UNORM_PACK32 | F::D32_SFLOAT => A::DEPTH,
        F::D16_UNORM_S8_UINT | F::D24_UNORM_S8_UINT | F::D32_SFLOAT_S8_UINT => {
            A::DEPTH | A::STENCIL
        }
        F::S8_UINT => A::STENCIL,
        _ => A::COLOR,
    }
}

pub(crate) fn format_class(format: vk::Format) -> FormatClass {
    if format_aspect(format) == vk::ImageAspectFlags::COLOR {
        FormatClass::Color
    } else {
        FormatClass::Depth
    }
}

/// Bytes per texel of the common uncompressed formats, for the memory estimate used when the
/// device is not asked. `None`: not in the table.
pub(crate) fn texel_bytes(format: vk::Format) -> Option<u64> {
    use vk::Format as F;
    let bytes = match format {
        F::R8_UNORM | F::R8_SNORM | F::R8_UINT | F::R8_SINT | F::R8_SRGB | F::S8_UINT => 1,
        F::R8G8_UNORM
        | F::R8G8_SNORM
        | F::R8G8_UINT
        | F::R8G8_SINT
        | F::R16_UNORM
        | F::R16_SNORM
        | F::R16_UINT
        | F::R16_SINT
        | F::R16_SFLOAT
        | F::R5G6B5_UNORM_PACK16
        | F::D16_UNORM => 2,
        F::R8G8B8A8_UNORM
        | F::R8G8B8A8_SNORM
        | F::R8G8B8A8_UINT
        | F::R8G8B8A8_SINT
        | F::R8G8B8A8_SRGB
        | F::B8G8R8A8_UNORM
        | F::B8G8R8A8_SRGB
        | F::A2B10G10R10_UNORM_PACK32
        | F::A2R10G10B10_UNORM_PACK32
        | F::B10G11R11_UFLOAT_PACK32
        | F::E5B9G9R9_UFLOAT_PACK32
        | F::R16G16_UNORM
        | F::R16G16_SNORM
        | F::R16G16_UINT
        | F::R16G16_SINT
        | F::R16G16_SFLOAT
        | F::R32_UINT
        | F::R32_SINT
        | F::R32_SFLOAT
        | F::D32_SFLOAT
        | F::X8_D24_UNORM_PACK32
        | F::D24_UNORM_S8_UINT
        | F::D16_UNORM_S8_UINT => 4,
        F::R16G16B16A16_UNORM
        | F::R16G16B16A16_SNORM
        | F::R16G16B16A16_UINT
        | F::R16G16B16A16_SINT
        | F::R16G16B16A16_SFLOAT
        | F::R32G32_UINT
        | F::R32G32_SINT
        | F::R32G32_SFLOAT
        | F::D32_SFLOAT_S8_UINT => 8,
        F::R32G32B32_UINT | F::R32G32B32_SINT | F::R32G32B32_SFLOAT => 12,
        F::R32G32B32A32_UINT | F::R32G32B32A32_SINT | F::R32G32B32A32_SFLOAT => 16,
        _ => return None,
    };
    Some(bytes)
}
