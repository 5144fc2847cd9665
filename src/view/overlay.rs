//! The window's overlay: an egui user interface (`panel.rs`) drawn by its own render-graph pass
//! onto the tone-mapped image, before the blit into the swapchain (and before a screenshot's
//! readback: a screenshot is the presented image). F1 hides and shows it; `view --no-ui`
//! starts with it hidden. Its file dialog (O, or the panel's button; `egui-file-dialog`)
//! opens an environment map or a model as a drop on the window would.
//!
//! egui runs on the CPU before the frame is declared (its controls change the frame's
//! settings); the painter (`egui-ash-renderer`) records its draws into the pass. Its vertex
//! buffers are cycled per frame in flight; its textures (the font atlas) change rarely, and
//! then only after the device is idle, as the frame in flight may be sampling them.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use anyhow::{anyhow, Result};
use ash::vk;
use egui_ash_renderer::{DynamicRendering, Options, RenderMode};
use egui_file_dialog::{DialogState, FileDialog, Filter};
use egui_winit::EventResponse;
use probelight_graph::{ImageHandle, LoadOp, RenderGraph};
use winit::event::WindowEvent;
use winit::window::Window;

use super::reload::Dropped;
use crate::passes::bound::BoundPass;
use crate::passes::formats;
use crate::vk::{Context, RecordCtx, FRAMES_IN_FLIGHT};

type Painter = egui_ash_renderer::Renderer<egui_ash_renderer::allocator::DefaultAllocator>;

/// The dialog for environment maps and models, starting in the current directory and
/// showing the files a drop accepts (`reload::Dropped`).
fn file_dialog() -> FileDialog {
    let loadable = "environment maps and models (.hdr, .exr, .glb, .gltf)";
    FileDialog::new()
        .title("Open an environment map or a model")
        .add_file_filter(loadable, Filter::new(|p: &Path| Dropped::of(p).is_ok()))
        .default_file_filter(loadable)
        // Read a folder at once: the view draws only on change, and would not poll a loader
        // thread.
        .load_via_thread(false)
}

pub struct Overlay {
    egui: egui::Context,
    input: egui_winit::State,
    /// Shared with the frame's overlay pass, whose callback must own what it records with.
    painter: Rc<RefCell<Painter>>,
    pub visible: bool,
    files: FileDialog,
    /// The file dialog opens with the next frame.
    open_requested: bool,
}

/// One frame's overlay, tessellated: what its pass draws.
pub struct OverlayFrame {
    primitives: Vec<egui::ClippedPrimitive>,
    pixels_per_point: f32,
    /// egui asks for another frame soon (an animation, a tooltip appearing).
    pub repaint: bool,
}

impl Overlay {
    pub fn new(ctx: &Context, window: &Window, visible: bool) -> Result<Overlay> {
        let egui = egui::Context::default();
        let max_texture_side = ctx.properties.limits.max_image_dimension2_d as usize;
        let input = egui_winit::State::new(
            egui.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            Some(max_texture_side),
        );
        let painter = Painter::with_default_allocator(
            &ctx.instance,
            ctx.physical_device,
            ctx.device.clone(),
            RenderMode::DynamicRendering(DynamicRendering {
                color_attachment_format: formats::LDR,
                depth_attachment_format: None,
                stencil_attachment_format: None,
            }),
            Options {
                in_flight_frames: FRAMES_IN_FLIGHT,
                // The tone-mapped image is sRGB: the attachment encodes.
                srgb_framebuffer: true,
                ..Options::default()
            },
        )
        .map_err(|e| anyhow!("cannot create the overlay's painter: {e}"))?;
        Ok(Overlay {
            egui,
            input,
            painter: Rc::new(RefCell::new(painter)),
            visible,
            files: file_dialog(),
            open_requested: false,
        })
    }

    /// Opens the file dialog with the next frame (and shows the overlay it is drawn in).
    pub fn open_file_dialog(&mut self) {
        self.visible = true;
        self.open_requested = true;
    }

    /// Whether the file dialog is open: it takes the keys then (Esc closes it, not the view).
    pub fn file_dialog_open(&self) -> bool {
        self.visible && *self.files.state() == DialogState::Open
    }

    /// The file picked in the dialog since the last call.
    pub fn take_picked_file(&mut self) -> Option<PathBuf> {
        self.files.take_picked()
    }

    /// An image for the panel to show (egui uploads it with the next frame's textures).
    pub fn texture(&self, name: &str, image: &image::RgbImage) -> egui::TextureHandle {
        let size = [image.width() as usize, image.height() as usize];
        let pixels = egui::ColorImage::from_rgb(size, image.as_raw());
        self.egui
            .load_texture(name, pixels, egui::TextureOptions::LINEAR)
    }

    /// Feeds a window event to egui (while shown): whether egui takes it (a click on the
    /// panel), so that the view does not act on it too, and whether it wants a redraw.
    pub fn on_window_event(&mut self, window: &Window, event: &WindowEvent) -> EventResponse {
        if !self.visible {
            return EventResponse::default();
        }
        self.input.on_window_event(window, event)
    }

    /// Runs the user interface `ui` for this frame and brings the painter's textures up to
    /// date. None while hidden.
    pub fn run(
        &mut self,
        ctx: &Context,
        window: &Window,
        mut ui: impl FnMut(&mut egui::Ui),
    ) -> Result<Option<OverlayFrame>> {
        if !self.visible {
            return Ok(None);
        }
        let input = self.input.take_egui_input(window);
        let files = &mut self.files;
        let output = self.egui.run_ui(input, |frame_ui| {
            ui(frame_ui);
            files.update(frame_ui.ctx());
        });
        // Opened after this frame's input was handled: the key that opened it (O) would
        // otherwise start the dialog's type-to-search.
        let opened = std::mem::take(&mut self.open_requested);
        if opened {
            self.files.pick_file();
        }
        self.input
            .handle_platform_output(window, output.platform_output);
        let mut textures = output.textures_delta;
        let set: Vec<_> = textures.set.drain().collect();
        let free: Vec<_> = textures.free.drain().collect();
        if !set.is_empty() || !free.is_empty() {
            // The frame in flight may sample the textures being replaced or freed.
            unsafe { ctx.device.device_wait_idle()? };
            let mut painter = self.painter.borrow_mut();
            for (id, deltas) in set {
                for delta in &deltas {
                    painter
                        .set_texture(ctx.queue, ctx.command_pool, id, delta)
                        .map_err(|e| anyhow!("overlay texture upload: {e}"))?;
                }
            }
            for id in free {
                painter
                    .free_texture(id)
                    .map_err(|e| anyhow!("overlay texture: {e}"))?;
            }
        }
        let repaint = opened
            || output
                .viewport_output
                .get(&egui::ViewportId::ROOT)
                .is_some_and(|v| v.repaint_delay.is_zero());
        let primitives = self.egui.tessellate(output.shapes, output.pixels_per_point);
        Ok(Some(OverlayFrame {
            primitives,
            pixels_per_point: output.pixels_per_point,
            repaint,
        }))
    }

    /// Declares the pass that draws `frame` onto `ldr`; returns the new version.
    pub fn declare(
        &self,
        graph: &mut RenderGraph<RecordCtx>,
        ldr: ImageHandle,
        frame: OverlayFrame,
    ) -> ImageHandle {
        let mut pass = BoundPass::graphics(graph, "overlay");
        let ldr = pass.color(ldr, LoadOp::Load);
        let painter = Rc::clone(&self.painter);
        pass.record(move |rec, _| {
            let extent: vk::Extent2D = rec.render_extent;
            let drawn = painter.borrow_mut().cmd_draw(
                rec.cmd,
                extent,
                frame.pixels_per_point,
                &frame.primitives,
            );
            if let Err(e) = drawn {
                log::error!("overlay: {e}");
            }
        });
        ldr
    }
}
