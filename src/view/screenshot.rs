//! `view --screenshot FILE`: every frame also copies its tone-mapped image into its frame
//! slot's readback buffer (one per slot, so frames in flight never share one); at exit the last
//! presented frame's is written as a PNG, exactly the image the window showed before its blit.

use std::path::PathBuf;

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageHandle, RenderGraph, ResourceId};

use crate::passes::readback;
use crate::vk::{Buffer, Context, RecordCtx};

/// A readback buffer and the frame size it holds.
struct Readback {
    buffer: Buffer,
    width: u32,
    height: u32,
}

pub struct Screenshots {
    path: PathBuf,
    /// Per frame slot.
    readbacks: Vec<Option<Readback>>,
    /// The slot of the last presented frame.
    last: Option<usize>,
}

impl Screenshots {
    pub fn new(path: PathBuf, slots: usize) -> Self {
        Screenshots {
            path,
            readbacks: (0..slots).map(|_| None).collect(),
            last: None,
        }
    }

    /// Declares the copy of `ldr` (RGBA8, `width` x `height`) into `slot`'s buffer, whose
    /// previous frame has completed; returns the buffer's import.
    pub fn declare(
        &mut self,
        ctx: &Context,
        graph: &mut RenderGraph<RecordCtx>,
        ldr: &ImageHandle,
        slot: usize,
        (width, height): (u32, u32),
    ) -> Result<(ResourceId, vk::Buffer)> {
        let bytes = u64::from(width) * u64::from(height) * 4;
        let fits =
            matches!(&self.readbacks[slot], Some(r) if (r.width, r.height) == (width, height));
        if !fits {
            if let Some(mut old) = self.readbacks[slot].take() {
                old.buffer.destroy(ctx);
            }
            let buffer = Buffer::new(
                ctx,
                "screenshot",
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
                gpu_allocator::MemoryLocation::GpuToCpu,
            )?;
            self.readbacks[slot] = Some(Readback {
                buffer,
                width,
                height,
            });
        }
        let id = readback::add(graph, ldr, bytes);
        let readback = self.readbacks[slot].as_ref().expect("made above");
        Ok((id, readback.buffer.buffer))
    }

    /// The frame of `slot` was presented.
    pub fn presented(&mut self, slot: usize) {
        self.last = Some(slot);
    }

    /// Writes the last presented frame (the device idle). No frame presented: an error naming
    /// the option.
    pub fn write(&self) -> Result<()> {
        let Some(Readback {
            buffer,
            width,
            height,
        }) = self.last.and_then(|slot| self.readbacks[slot].as_ref())
        else {
            anyhow::bail!(
                "{}: --screenshot: no frame was presented",
                self.path.display()
            );
        };
        let bytes = *width as usize * *height as usize * 4;
        crate::output::write_ldr_png(&self.path, *width, *height, &buffer.mapped()[..bytes])
    }

    pub fn destroy(&mut self, ctx: &Context) {
        for mut readback in self.readbacks.drain(..).flatten() {
            readback.buffer.destroy(ctx);
        }
    }
}
