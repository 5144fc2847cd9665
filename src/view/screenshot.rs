//! Screenshots. `view --screenshot FILE`: every frame also copies its presented image into its
//! frame slot's readback buffer (one per slot, so frames in flight never share one); at exit
//! the last presented frame's is written as a PNG, exactly the image the window showed before
//! its blit. The P key ([`Capture`]): one frame's presented image and its HDR image, written
//! as `probelight-N.png` and `probelight-N.exr` in the current directory. A still view's
//! running mean is also read back at each power of two of its frames ([`MeanProbe`]), to
//! tell when it has converged.

use std::path::{Path, PathBuf};

use anyhow::Result;
use ash::vk;
use probelight_graph::{ImageHandle, RenderGraph, ResourceId};

use crate::metrics::Image;
use crate::passes::readback;
use crate::vk::{Buffer, Context, RecordCtx};

/// Bytes of an RGBA8 image of `width` x `height`.
fn rgba8_bytes(width: u32, height: u32) -> u64 {
    u64::from(width) * u64::from(height) * 4
}

/// Bytes of an image of `width` x `height` in `format` (an HDR one, as `frame::decode_hdr`
/// reads it).
fn image_bytes(width: u32, height: u32, format: vk::Format) -> u64 {
    u64::from(width) * u64::from(height) * crate::frame::texel_bytes(format)
}

/// An HDR image of `width` x `height` in `format`, decoded from the start of `buffer`.
fn read_hdr(buffer: &Buffer, (width, height): (u32, u32), format: vk::Format) -> Image {
    let bytes = image_bytes(width, height, format) as usize;
    Image {
        width: width as usize,
        height: height as usize,
        rgb: crate::frame::decode_hdr(&buffer.mapped()[..bytes], format),
    }
}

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
        let bytes = rgba8_bytes(width, height);
        let fits =
            matches!(&self.readbacks[slot], Some(r) if (r.width, r.height) == (width, height));
        if !fits {
            if let Some(mut old) = self.readbacks[slot].take() {
                old.buffer.destroy(ctx);
            }
            let buffer = readback::host_buffer(ctx, "screenshot", bytes)?;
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

/// The P key's screenshot of one frame: its presented image and its HDR image (as it enters
/// tone mapping), each read back into its own buffer.
pub struct Capture {
    presented: Buffer,
    hdr: Buffer,
    hdr_format: vk::Format,
    width: u32,
    height: u32,
}

impl Capture {
    /// Declares the copies of `presented` (RGBA8) and `hdr` (`hdr_format`), both `width` x
    /// `height`; returns the capture and the buffers' imports.
    pub fn declare(
        ctx: &Context,
        graph: &mut RenderGraph<RecordCtx>,
        (presented, hdr, hdr_format): (&ImageHandle, &ImageHandle, vk::Format),
        (width, height): (u32, u32),
    ) -> Result<(Capture, Vec<(ResourceId, vk::Buffer)>)> {
        let ldr_bytes = rgba8_bytes(width, height);
        let hdr_bytes = image_bytes(width, height, hdr_format);
        let presented_buffer = readback::host_buffer(ctx, "capture (presented)", ldr_bytes)?;
        let hdr_buffer = match readback::host_buffer(ctx, "capture (HDR)", hdr_bytes) {
            Ok(buffer) => buffer,
            Err(e) => {
                let mut presented_buffer = presented_buffer;
                presented_buffer.destroy(ctx);
                return Err(e);
            }
        };
        let imports = vec![
            (
                readback::add(graph, presented, ldr_bytes),
                presented_buffer.buffer,
            ),
            (readback::add(graph, hdr, hdr_bytes), hdr_buffer.buffer),
        ];
        Ok((
            Capture {
                presented: presented_buffer,
                hdr: hdr_buffer,
                hdr_format,
                width,
                height,
            },
            imports,
        ))
    }

    /// Writes the two files next to the first unused `probelight-N` in `dir` (the frame
    /// completed), then frees the buffers. Returns the PNG's path.
    pub fn write(self, ctx: &Context, dir: &Path) -> Result<PathBuf> {
        let result = self.write_files(dir);
        self.destroy(ctx);
        result
    }

    pub fn destroy(mut self, ctx: &Context) {
        self.presented.destroy(ctx);
        self.hdr.destroy(ctx);
    }

    fn write_files(&self, dir: &Path) -> Result<PathBuf> {
        let base = (1..)
            .map(|n| dir.join(format!("probelight-{n}")))
            .find(|b| !b.with_extension("png").exists() && !b.with_extension("exr").exists())
            .expect("some number is free");
        let (w, h) = (self.width, self.height);
        let png = base.with_extension("png");
        let ldr_bytes = rgba8_bytes(w, h) as usize;
        crate::output::write_ldr_png(&png, w, h, &self.presented.mapped()[..ldr_bytes])?;
        let hdr = read_hdr(&self.hdr, (w, h), self.hdr_format);
        crate::output::write_hdr_exr(&base.with_extension("exr"), w, h, &hdr.rgb)?;
        Ok(png)
    }
}

/// A still view's running mean, read back after the frame that brings it to `frames` frames
/// (a power of two), for `accumulate::Convergence`.
pub struct MeanProbe {
    buffer: Buffer,
    format: vk::Format,
    width: u32,
    height: u32,
    pub frames: u32,
}

impl MeanProbe {
    /// Declares the copy of `mean` (`format`, `width` x `height`); returns the probe and its
    /// buffer's import.
    pub fn declare(
        ctx: &Context,
        graph: &mut RenderGraph<RecordCtx>,
        (mean, format): (&ImageHandle, vk::Format),
        (width, height): (u32, u32),
        frames: u32,
    ) -> Result<(MeanProbe, (ResourceId, vk::Buffer))> {
        let bytes = image_bytes(width, height, format);
        let buffer = readback::host_buffer(ctx, "running mean", bytes)?;
        let import = (readback::add(graph, mean, bytes), buffer.buffer);
        let probe = MeanProbe {
            buffer,
            format,
            width,
            height,
            frames,
        };
        Ok((probe, import))
    }

    /// The mean as linear RGB (its frame completed), then frees the buffer.
    pub fn read(mut self, ctx: &Context) -> Image {
        let image = read_hdr(&self.buffer, (self.width, self.height), self.format);
        self.buffer.destroy(ctx);
        image
    }

    pub fn destroy(mut self, ctx: &Context) {
        self.buffer.destroy(ctx);
    }
}
