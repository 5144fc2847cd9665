//! What a resource is before any pass touches it: ids, descriptions, and the versioned
//! handles through which passes read and write it.
//!
//! Images and buffers have separate id spaces: `ResourceId(3)` names `Plan::images[3]` in an
//! image context and `Plan::buffers[3]` in a buffer context.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicU32, Ordering};

use ash::vk;
use serde::Serialize;

/// An image or a buffer, numbered in declaration order within its kind (images and buffers
/// have separate id spaces).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct ResourceId(pub u32);

/// A pass, numbered in declaration order (culled passes keep their number).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct PassId(pub u32);

/// How big an image is: fixed, or a fraction (or multiple) of the output.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum ImageExtent {
    /// A fixed size, whatever the output.
    Absolute {
        /// Width in texels.
        width: u32,
        /// Height in texels.
        height: u32,
    },
    /// `max(1, round(output * scale))` per axis: SSAA targets use `scale = s`, glow levels
    /// 0.5, 0.25, ...
    OutputRelative {
        /// The factor applied to both sides of the output; must be finite and positive.
        scale: f32,
    },
}

impl ImageExtent {
    /// The size in texels for an output of `output` = (width, height).
    pub fn resolve(&self, output: (u32, u32)) -> (u32, u32) {
        match *self {
            ImageExtent::Absolute { width, height } => (width, height),
            ImageExtent::OutputRelative { scale } => {
                let side = |o: u32| ((o as f64 * scale as f64).round() as u32).max(1);
                (side(output.0), side(output.1))
            }
        }
    }
}

/// What an image is: its format, size, array layers and mip levels.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ImageDesc {
    /// The texel format (not UNDEFINED); a colour or depth one to suit its attachment uses.
    pub format: vk::Format,
    /// The size, fixed or relative to the output.
    pub extent: ImageExtent,
    /// Array layers; at least 1.
    pub layers: u32,
    /// Mip levels, from 1 up to the full chain of the resolved size.
    pub mip_levels: u32,
}

impl ImageDesc {
    /// One layer, one mip level, sized relative to the output.
    pub fn output_relative(format: vk::Format, scale: f32) -> Self {
        Self {
            format,
            extent: ImageExtent::OutputRelative { scale },
            layers: 1,
            mip_levels: 1,
        }
    }

    /// One layer, one mip level, of a fixed size.
    pub fn absolute(format: vk::Format, width: u32, height: u32) -> Self {
        Self {
            format,
            extent: ImageExtent::Absolute { width, height },
            layers: 1,
            mip_levels: 1,
        }
    }
}

/// What a buffer is: its size.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct BufferDesc {
    /// Size in bytes; at least 1.
    pub size: u64,
}

/// The state of an imported image before the frame, or the state it must be left in after it.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct ImageState {
    /// The layout the image is in, or must be left in (a final UNDEFINED: leave it as it is).
    pub layout: vk::ImageLayout,
    /// Initially the stages of its last use, to wait for; finally the stages that use it next.
    pub stage: vk::PipelineStageFlags2,
    /// The accesses of those stages; of an initial state only the writes need making available.
    pub access: vk::AccessFlags2,
}

impl ImageState {
    /// Contents not needed, nothing to wait for. As a final state: leave the image as it is.
    pub const UNDEFINED: Self = Self {
        layout: vk::ImageLayout::UNDEFINED,
        stage: vk::PipelineStageFlags2::NONE,
        access: vk::AccessFlags2::NONE,
    };
}

/// Tells handles of different graphs apart, so a handle kept from last frame's graph is an
/// error instead of silently naming some other resource.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) struct GraphTag(u32);

impl GraphTag {
    pub(crate) fn fresh() -> Self {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        Self(NEXT.fetch_add(1, Ordering::Relaxed))
    }
}

/// Marks a [`Handle`] as naming an image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Image {}

/// Marks a [`Handle`] as naming a buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Buffer {}

/// One version of a resource. Writing consumes the handle and returns the next version, so
/// using a superseded version takes a deliberate `clone()`, which `compile()` then rejects.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Handle<Kind> {
    pub(crate) graph: GraphTag,
    pub(crate) id: ResourceId,
    pub(crate) version: u32,
    kind: PhantomData<Kind>,
}

/// One version of an image.
pub type ImageHandle = Handle<Image>;
/// One version of a buffer.
pub type BufferHandle = Handle<Buffer>;

impl<Kind> Handle<Kind> {
    pub(crate) fn first(graph: GraphTag, id: ResourceId) -> Self {
        Self {
            graph,
            id,
            version: 0,
            kind: PhantomData,
        }
    }

    /// The resource this handle names: its index in `Plan::images` or `Plan::buffers`.
    pub fn id(&self) -> ResourceId {
        self.id
    }

    /// Which version it is: 0 as created or imported, one more after each write.
    pub fn version(&self) -> u32 {
        self.version
    }

    pub(crate) fn next_version(self) -> Self {
        Self {
            version: self.version + 1,
            ..self
        }
    }
}
