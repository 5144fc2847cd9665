//! `probelight view`: the frame in a window. Every redraw declares the frame as a render graph
//! that ends in the window's swapchain image (`frame::present`), compiles it (or gets
//! back the plan of a recent frame of the same shape), and queues it without waiting: two
//! frames are in flight, each in its own slot (`slots.rs`: command buffer, fence, semaphores,
//! and an executor that keeps its transient images and query pool). The shadow maps live in a
//! [`ShadowCache`] across frames: a redraw after a camera move renders none; the HDR image
//! lives in a [`RunningMean`], with its post-processed copy: a redraw after a glow change only
//! post-processes it, one after an exposure change only tone-maps it.
//!
//! Input (`input.rs`): drag with the left mouse button to orbit around the camera target, the
//! wheel to zoom, `S` and `G` to toggle shadows and glow, `+`/`-` to change the exposure, F1
//! for the overlay (`overlay.rs`, `panel.rs`: times, memory and controls; `controls.rs`: what
//! a control invalidates), H for the keys, P for a screenshot (`screenshot.rs`), V for the
//! debug views, R to reload the scene or drop a file on the window (`reload.rs`), `Esc` or `Q`
//! to quit; saving a shader rebuilds the pipelines (`shader_reload.rs`). The title shows the
//! time a frame takes.

use std::path::Path;
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use ash::vk;
use raw_window_handle::{HasDisplayHandle, RawDisplayHandle};
use winit::dpi::PhysicalPosition;
use winit::event_loop::{ActiveEventLoop, EventLoop};

use crate::accumulate;
use crate::frame::{self, FrameSettings, Output};
use crate::frame::{ensure_running_mean, ensure_shadow_cache, FrameCaches};
use crate::job::Job;
use crate::passes::accumulate::RunningMean;
use crate::passes::glow::GlowSettings;
use crate::passes::shadow::ShadowCache;
use crate::renderer::{Renderer, SceneGpu, DEFAULT_HDR_FORMAT};
use crate::vk::swapchain::{self, Acquired};
use crate::vk::{ContextOptions, ExecuteOptions, Imports, Submission};

mod args;
mod controls;
mod input;
mod orbit;
mod overlay;
mod panel;
mod reload;
mod screenshot;
mod shader_reload;
mod slots;
mod stats;
mod window;

pub use args::ViewArgs;
pub use orbit::Orbit;
use overlay::Overlay;
use screenshot::{Capture, MeanProbe, Screenshots};
use shader_reload::ShaderWatcher;
use slots::FrameSlots;
use stats::FrameStats;
use window::{extent_of, WindowTarget};

/// Frames a still view refines itself for at most (it stops where its mean has converged,
/// `accumulate::Convergence`), unless `--accumulate` says otherwise.
pub const DEFAULT_REFINEMENT_FRAMES: u32 = 64;

/// Each `+` or `-` multiplies or divides the exposure by this (half a stop).
const EXPOSURE_STEP: f32 = std::f32::consts::SQRT_2;

/// Opens the window and runs until it is closed (or `--frames` were rendered).
pub fn run(args: &ViewArgs, mut context: ContextOptions) -> Result<()> {
    if let Some(path) = &args.screenshot {
        crate::output::require_png(path, "--screenshot")?;
    }
    let event_loop = open_display()?;
    let job = Job::prepare(args.scene.as_deref(), &args.overrides)?;
    let settings = job.settings(Output::Ldr)?;
    let display = event_loop
        .display_handle()
        .map_err(|e| anyhow!("no display handle: {e}"))?
        .as_raw();
    context.surface_extensions = swapchain::required_instance_extensions(display)?;
    let renderer = Renderer::new(&context, DEFAULT_HDR_FORMAT)?;
    if let Some(deg) = args.orbit {
        if !deg.is_finite() {
            bail!("--orbit: expected a finite number of degrees, got {deg}");
        }
    }
    let device = crate::vk::DeviceInfo::of(&renderer.ctx);
    let mut app = App::new(job, renderer, settings, display, args.frames)?;
    app.orbit_per_frame = args.orbit.unwrap_or(0.0).to_radians();
    app.overlay_at_start = !args.no_ui;
    app.vsync = args.vsync;
    app.scene_path = args.scene.clone();
    app.overrides = args.overrides.clone();
    app.shader_watcher = match ShaderWatcher::start(event_loop.create_proxy()) {
        Some(Ok(watcher)) => Some(watcher),
        Some(Err(e)) => {
            log::warn!("{}; shader edits need a restart", crate::error_line(&e));
            None
        }
        None => None,
    };
    crate::accumulate::check_frames(args.accumulate)?;
    app.accumulate_limit = args.accumulate;
    app.screenshots = args
        .screenshot
        .clone()
        .map(|path| Screenshots::new(path, crate::vk::FRAMES_IN_FLIGHT));
    let result = event_loop.run_app(&mut app);
    let stats = app.finish();
    result.map_err(|e| anyhow!("window event loop: {e}"))?;
    let stats = stats?;
    if args.json {
        println!("{}", stats.to_json());
    }
    if let Some(path) = &args.trace {
        let frames: Vec<_> = stats.timings.iter().map(|(_, t)| t.clone()).collect();
        crate::profile::write_trace(path, &frames, &device)?;
    }
    if let Some(mean) = stats.mean_ms() {
        eprintln!(
            "view: {} frames, {mean:.1} ms per frame on average",
            stats.frames
        );
    }
    Ok(())
}

/// The event loop, or a one-line reason why there is no display to open a window on.
fn open_display() -> Result<EventLoop<()>> {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") && !set("WAYLAND_SOCKET") {
        bail!("view needs a display, but neither DISPLAY nor WAYLAND_DISPLAY is set (for a virtual one: xvfb-run -a probelight view)");
    }
    EventLoop::new().map_err(|e| anyhow!("cannot connect to the display: {e}"))
}

/// What a redraw did.
enum Drawn {
    Presented,
    /// The swapchain was out of date: it is rebuilt on the next try.
    Retry,
    /// The window has no area (minimised): nothing to draw until it is resized.
    Hidden,
}

struct App {
    job: Job,
    renderer: Renderer,
    settings: FrameSettings,
    /// What `G` switches glow back on with.
    glow: GlowSettings,
    display: RawDisplayHandle,
    /// Stop after this many frames.
    frame_limit: Option<u32>,
    /// Radians the camera turns about its target after each frame (`--orbit`).
    orbit_per_frame: f32,
    target: Option<WindowTarget>,
    scene: Option<SceneGpu>,
    /// The shadow maps, kept while only the camera or the post-processing changes.
    shadow_cache: Option<ShadowCache>,
    /// The running mean of a still view (none with `--accumulate 1`).
    mean: Option<RunningMean>,
    /// The frames in flight: each with its command buffer, fence, semaphores and executor.
    slots: FrameSlots,
    /// Refine a still view for at most this many frames.
    accumulate_limit: u32,
    /// Which frame's light set the scene holds (0: the job's own).
    lights_frame: u32,
    /// Where a still view's further light sets come from.
    frame_lights: accumulate::FrameLights,
    /// The lights must be uploaded again (the overlay changed their placement or maps).
    lights_stale: bool,
    /// The frame data's switches must be rewritten (the overlay changed the reflection or
    /// the facets' shadows; `SceneGpu::set_switches`).
    switches_stale: bool,
    overlay: Option<Overlay>,
    /// Whether the overlay shows when the window opens (`--no-ui`: not).
    overlay_at_start: bool,
    /// `--vsync`: present in step with the display.
    vsync: bool,
    /// The key help is shown (H).
    help: bool,
    /// The next frame is captured (P).
    capture_requested: bool,
    /// This frame's capture, until it is written (destroyed at exit after an error).
    capture: Option<Capture>,
    /// Tells when a still view's mean has converged, from the mean at powers of two of its
    /// frames; it stops refining there (before its limit).
    convergence: accumulate::Convergence,
    /// This frame's read-back of the mean for `convergence`, until it is read.
    mean_probe: Option<MeanProbe>,
    /// Rebuilds the pipelines when a shader is saved (a source checkout only).
    shader_watcher: Option<ShaderWatcher>,
    /// The last shader reload's error, shown in the overlay until a reload succeeds.
    shader_error: Option<String>,
    /// The scene file and the options it was loaded with (R and dropped files load it again).
    scene_path: Option<std::path::PathBuf>,
    overrides: crate::job::Overrides,
    /// The last scene reload's error, shown in the overlay until a load succeeds.
    load_error: Option<String>,
    /// The overlay's picture of the lights over the map (made again for a new light set).
    lights_plot: Option<egui::TextureHandle>,
    /// The last frame's transient memory, for the overlay.
    memory: Option<probelight_graph::MemoryReport>,
    /// The camera or the output size changed since the frame data was written.
    camera_stale: bool,
    orbit: Orbit,
    /// The left button is held.
    dragging: bool,
    /// Where the cursor was at the last event of this drag. Not taken from before the press:
    /// a motion event can arrive after the press it preceded, and the camera would jump.
    drag_from: Option<PhysicalPosition<f64>>,
    resized: bool,
    stats: FrameStats,
    /// `--screenshot`: each frame's tone-mapped image, read back.
    screenshots: Option<Screenshots>,
    error: Option<anyhow::Error>,
}

impl App {
    fn new(
        job: Job,
        renderer: Renderer,
        settings: FrameSettings,
        display: RawDisplayHandle,
        frame_limit: Option<u32>,
    ) -> Result<Self> {
        let orbit = Orbit::from_camera(&job.scene.camera);
        let slots = FrameSlots::new(&renderer.ctx)?;
        Ok(App {
            job,
            renderer,
            glow: settings.glow.unwrap_or_default(),
            settings,
            display,
            frame_limit,
            orbit_per_frame: 0.0,
            target: None,
            scene: None,
            shadow_cache: None,
            mean: None,
            accumulate_limit: 1,
            lights_frame: 0,
            frame_lights: Default::default(),
            lights_stale: false,
            switches_stale: false,
            overlay: None,
            overlay_at_start: true,
            vsync: true,
            help: false,
            capture_requested: false,
            capture: None,
            convergence: accumulate::Convergence::default(),
            mean_probe: None,
            shader_watcher: None,
            shader_error: None,
            scene_path: None,
            overrides: Default::default(),
            load_error: None,
            lights_plot: None,
            memory: None,
            camera_stale: true,
            orbit,
            dragging: false,
            drag_from: None,
            resized: false,
            stats: FrameStats::default(),
            slots,
            screenshots: None,
            error: None,
        })
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        self.error.get_or_insert(error);
        event_loop.exit();
    }

    /// Renders and presents one frame, if the window can show one.
    fn draw(&mut self) -> Result<Drawn> {
        self.reload_changed_shaders();
        let completed = self.slots.collect_completed(&self.renderer.ctx)?;
        self.stats.push(completed);
        let overlay_frame = self.run_overlay()?;
        if self.target.as_ref().is_some_and(|t| t.swapchain.is_lost()) {
            self.recover_surface()?;
        }
        let Some(target) = self.target.as_mut() else {
            return Ok(Drawn::Hidden);
        };
        let ctx = &self.renderer.ctx;
        if self.resized || target.swapchain.is_stale() {
            target.swapchain.rebuild(
                ctx,
                &target.surface,
                extent_of(target.window.inner_size()),
            )?;
            self.resized = false;
            if target.swapchain.is_stale() {
                return Ok(Drawn::Hidden);
            }
            let extent = target.swapchain.extent;
            if (extent.width, extent.height) != (self.settings.width, self.settings.height) {
                self.settings.width = extent.width;
                self.settings.height = extent.height;
                self.camera_stale = true;
            }
        }
        let started = Instant::now();
        // The next frame slot: its last frame completed; its times arrive now.
        let (slot, completed) = self.slots.next_slot(ctx)?;
        self.stats.push(completed);
        if self.scene.is_none() {
            self.scene = Some(self.job.upload(&self.renderer, &self.settings)?);
        }
        ensure_running_mean(
            ctx,
            &mut self.mean,
            self.accumulate_limit,
            (self.settings.width, self.settings.height),
            self.renderer.hdr_format,
        )?;
        if self.camera_stale {
            self.job.scene.camera.position = self.orbit.position();
            log::debug!("camera at {}", self.job.scene.camera.position);
            if let Some(mean) = self.mean.as_mut() {
                mean.restart();
            }
            self.camera_stale = false;
        }
        // Frame k of a still view: sub-pixel jitter and light set k (k = 0: the plain frame).
        // A finished mean is only shown again (post-processing alone).
        let k = self.mean.as_ref().map_or(0, |m| m.frames);
        let finished = self.mean.as_ref().is_some_and(RunningMean::is_finished);
        if k == 0 {
            self.convergence = accumulate::Convergence::default();
        }
        if let Some(scene) = self.scene.as_mut() {
            // This slot's copy of the frame data: the other frame in flight reads its own.
            scene.use_frame_copy(ctx, slot)?;
            if self.switches_stale {
                let render = &self.job.scene.file.render;
                scene.set_switches(render.reflection, render.facet_shadows);
                self.switches_stale = false;
            }
        }
        if let Some(scene) = self.scene.as_mut().filter(|_| !finished) {
            let view_proj = self.job.view_projection(&self.settings);
            let view_proj = accumulate::frame_view_projection(view_proj, k, &self.settings);
            if self.lights_frame == k && !self.lights_stale {
                // The scene holds frame k's lights already (frame 0's, or a debug view's
                // frames, which do not advance the mean).
                scene.set_camera(view_proj, self.job.scene.camera.position);
            } else {
                let lights = self.frame_lights.light_set(&self.job, k);
                // Into this slot's copy: the frame in flight reads its own.
                scene.set_lights(
                    ctx,
                    &self.job.scene_inputs(&self.settings, &lights, view_proj),
                )?;
                self.lights_frame = k;
                self.lights_stale = false;
            }
            scene.set_jitter(k, accumulate::jitter_ndc(k, &self.settings));
        }
        let Some(scene) = self.scene.as_ref() else {
            return Ok(Drawn::Hidden);
        };
        let frame_slot = self.slots.slot(slot);
        let index = match target.swapchain.acquire(frame_slot.acquired)? {
            Acquired::Image(index) => index,
            Acquired::OutOfDate | Acquired::SurfaceLost => return Ok(Drawn::Retry),
        };
        ensure_shadow_cache(
            ctx,
            &mut self.shadow_cache,
            &self.settings,
            scene.shadow_map_count,
        )?;
        let frame_slot = self.slots.slot(slot);
        let mut caches = FrameCaches {
            shadows: self.shadow_cache.as_mut(),
            mean: self.mean.as_mut(),
            executor: None,
        };
        let mut shaded = frame::declare_shaded(&self.renderer, scene, &self.settings, &mut caches)?;
        let repaint = overlay_frame.as_ref().is_some_and(|f| f.repaint);
        let ldr = match (self.overlay.as_ref(), overlay_frame) {
            (Some(overlay), Some(f)) => overlay.declare(&mut shaded.graph, shaded.ldr.clone(), f),
            _ => shaded.ldr.clone(),
        };
        let size = (self.settings.width, self.settings.height);
        let screenshot = match self.screenshots.as_mut() {
            Some(s) => Some(s.declare(ctx, &mut shaded.graph, &ldr, slot, size)?),
            None => None,
        };
        let mut readback_imports = Vec::new();
        // `self.refining()`, with `target` borrowed from `self`.
        let refining = !finished && self.settings.debug_view.is_none();
        if refining && shaded.mean_import.is_some() && accumulate::Convergence::wants(k + 1) {
            let hdr_format = shaded.graph.image_desc(&shaded.hdr).format;
            let mean = (&shaded.hdr, hdr_format);
            let (probe, import) = MeanProbe::declare(ctx, &mut shaded.graph, mean, size, k + 1)?;
            // One left from a frame that failed to submit is not in flight.
            if let Some(unread) = self.mean_probe.replace(probe) {
                unread.destroy(ctx);
            }
            readback_imports.push(import);
        }
        if std::mem::take(&mut self.capture_requested) {
            let hdr_format = shaded.graph.image_desc(&shaded.hdr).format;
            let images = (&ldr, &shaded.hdr, hdr_format);
            let (capture, imports) = Capture::declare(ctx, &mut shaded.graph, images, size)?;
            // One left from a frame that failed to submit is not in flight.
            if let Some(unwritten) = self.capture.replace(capture) {
                unwritten.destroy(ctx);
            }
            readback_imports.extend(imports);
        }
        let swapchain_id = frame::present(&mut shaded.graph, &ldr, target.swapchain.format);
        let mut compiled = frame::compile(
            &self.renderer,
            shaded.graph,
            &self.settings,
            Some(&mut frame_slot.executor.plans),
        )?;
        self.memory = Some(compiled.plan.memory.clone());
        // No image view: the graph only blits into the swapchain image.
        let imports = caches.imports(
            Imports {
                images: vec![(
                    swapchain_id,
                    target.swapchain.images[index as usize],
                    vk::ImageView::null(),
                )],
                buffers: screenshot.into_iter().chain(readback_imports).collect(),
            },
            shaded.shadow_import,
            shaded.mean_import,
            shaded.shown_import,
        );
        let options = ExecuteOptions {
            poison_transients: self.settings.poison_transients,
            pipeline_statistics: false,
        };
        let rendered = self
            .slots
            .rendered(ctx, index, target.swapchain.images.len())?;
        let frame_slot = self.slots.slot(slot);
        let submitted = frame_slot.executor.submit(
            ctx,
            &mut compiled,
            &imports,
            &options,
            &Submission {
                cmd: frame_slot.cmd,
                // The first use of the swapchain image (a blit) waits for the acquire.
                wait: &[(frame_slot.acquired, vk::PipelineStageFlags2::ALL_COMMANDS)],
                signal: &[rendered],
                fence: frame_slot.done,
            },
        );
        caches.frame_finished(submitted.is_ok());
        submitted?;
        target.swapchain.present(ctx, index, rendered)?;
        if let Some(screenshots) = self.screenshots.as_mut() {
            screenshots.presented(slot);
        }
        if let Some(probe) = self.mean_probe.take() {
            // At the powers of two of a still view's frames only: wait for this frame rather
            // than keep its buffer for later.
            unsafe { ctx.device.device_wait_idle()? };
            let frames = probe.frames;
            let converged = self.convergence.converged(frames, probe.read(ctx));
            log::debug!(
                "the mean after {frames} frames: {:?}",
                self.convergence.estimate
            );
            if converged {
                if let Some(mean) = self.mean.as_mut() {
                    log::info!("the still view converged after {frames} frames");
                    mean.limit = mean.frames;
                }
            }
        }
        if let Some(capture) = self.capture.take() {
            // A one-off: wait for this frame rather than keep its buffers for later.
            unsafe { ctx.device.device_wait_idle()? };
            match capture.write(ctx, Path::new(".")) {
                Ok(png) => log::info!("screenshot: {} (and .exr)", png.display()),
                Err(e) => log::error!("screenshot: {}", crate::error_line(&e)),
            }
        }
        let ms = started.elapsed().as_secs_f64() * 1e3;
        self.stats.frames += 1;
        self.stats.total_ms += ms;
        self.stats.width = self.settings.width;
        self.stats.height = self.settings.height;
        if self.orbit_per_frame != 0.0 {
            self.orbit.yaw += self.orbit_per_frame;
            self.camera_stale = true;
        }
        if repaint {
            target.window.request_redraw();
        }
        let refinement = match &self.mean {
            Some(mean) if mean.limit > 1 => {
                let change = self.convergence.estimate.map(|e| e.1);
                format!(
                    ", {}",
                    panel::refinement_text(mean.frames, mean.limit, change)
                )
            }
            _ => String::new(),
        };
        let gpu_ms = self
            .stats
            .timings
            .last()
            .map_or(0.0, |(_, t)| t.gpu_total_ms);
        target.window.set_title(&format!(
            "probelight — {}x{}, {} lights, shadows {}, glow {}, exposure {:.2}{refinement} — {ms:.1} ms/frame (GPU {gpu_ms:.1} ms)",
            self.settings.width,
            self.settings.height,
            scene.light_count,
            on_off(self.settings.shadows),
            on_off(self.settings.glow.is_some()),
            self.settings.exposure,
        ));
        Ok(Drawn::Presented)
    }

    /// A still view whose mean has fewer frames than it will take (a debug view does not
    /// refine).
    fn refining(&self) -> bool {
        self.settings.debug_view.is_none() && self.mean.as_ref().is_some_and(|m| !m.is_finished())
    }

    fn request_redraw(&self) {
        if let Some(target) = &self.target {
            target.window.request_redraw();
        }
    }
}

fn on_off(on: bool) -> &'static str {
    if on {
        "on"
    } else {
        "off"
    }
}
