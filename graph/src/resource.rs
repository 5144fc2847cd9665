//! What a resource is before any pass touches it: ids, descriptions, and the versioned
//! handles through which passes read and write it.
//!
//! Images and buffers have separate id spaces: `ResourceId(3)` names `Plan::images[3]` in an
//! image context and `Plan::buffers[3]` in a buffer context.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicU32, Ordering};

use ash::vk;
use serde::Serialize;

#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct ResourceId(pub u32);

/// A pass, numbered in declaration order (culled passes keep their number).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct PassId(pub u32);

/// How big an image is: fixed, or a fraction (or multiple) of the output.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum ImageExtent {
    Absolute {
        width: u32,
        height: u32,
    },
    /// `max(1, round(output * scale))` per axis: SSAA targets use `scale = s`, glow levels
    /// 0.5, 0.25, ...
    OutputRelative {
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

#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ImageDesc {
    pub format: vk::Format,
    pub extent: ImageExtent,
    pub layers: u32,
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

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct BufferDesc {
    pub size: u64,
}

/// The state of an imported image before the frame, or the state it must be left in after it.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct ImageState {
    pub layout: vk::ImageLayout,
    pub stage: vk::PipelineStageFlags2,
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

pub type ImageHandle = Handle<Image>;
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

    pub fn id(&self) -> ResourceId {
        self.id
    }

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
