//! The window and what presents into it: opened when the event loop resumes, closed (surface
//! before window) while the event loop still holds the display connection; and the view's
//! teardown.

use anyhow::{anyhow, Context as _, Result};
use ash::vk;
use raw_window_handle::HasWindowHandle;
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::overlay::Overlay;
use super::stats::FrameStats;
use super::App;
use crate::vk::swapchain::{Surface, Swapchain};

/// The window and what presents into it. Declared in destruction order.
pub(super) struct WindowTarget {
    pub swapchain: Swapchain,
    pub surface: Surface,
    pub window: Window,
}

impl App {
    /// Destroys every Vulkan object (the renderer last), then reports the first error, or the
    /// validation layer's complaints, or the frame times.
    pub(super) fn finish(mut self) -> Result<FrameStats> {
        let ctx = &self.renderer.ctx;
        // The frames in flight complete first; after an error only the device is waited for.
        if self.error.is_none() {
            match self.slots.finish(ctx) {
                Ok(times) => self.stats.push(times),
                Err(e) => self.error = Some(e),
            }
        }
        if let (None, Some(screenshots)) = (&self.error, &self.screenshots) {
            self.error = screenshots.write().err();
        }
        self.slots.destroy(ctx);
        // The painter's Vulkan objects go with it; nothing is in flight any more.
        self.overlay = None;
        if let Some(mut screenshots) = self.screenshots.take() {
            screenshots.destroy(ctx);
        }
        if let Some(capture) = self.capture.take() {
            capture.destroy(ctx);
        }
        if let Some(probe) = self.mean_probe.take() {
            probe.destroy(ctx);
        }
        self.close_window();
        let ctx = &self.renderer.ctx;
        if let Some(mut scene) = self.scene.take() {
            scene.destroy(ctx);
        }
        if let Some(mut cache) = self.shadow_cache.take() {
            cache.destroy(ctx);
        }
        if let Some(mut mean) = self.mean.take() {
            mean.destroy(ctx);
        }
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        ctx.check_validation()?;
        self.stats.convergence = self.convergence.estimate;
        Ok(self.stats)
    }

    /// Destroys the swapchain and the surface, then the window. Called while the event loop
    /// (and with it the display connection) still exists.
    pub(super) fn close_window(&mut self) {
        if let Some(WindowTarget {
            mut swapchain,
            surface,
            window,
        }) = self.target.take()
        {
            swapchain.destroy(&self.renderer.ctx);
            surface.destroy();
            drop(window);
        }
    }

    /// After the surface was lost: the old swapchain and surface destroyed (the device idle),
    /// a new surface of the same window and a new swapchain. Frames go on as after a resize.
    pub(super) fn recover_surface(&mut self) -> Result<()> {
        let Some(WindowTarget {
            mut swapchain,
            surface,
            window,
        }) = self.target.take()
        else {
            return Ok(());
        };
        let ctx = &self.renderer.ctx;
        swapchain.destroy(ctx);
        surface.destroy();
        let (surface, swapchain) = self.present_into(&window)?;
        log::warn!("the window's surface was lost: presenting into a new one");
        self.target = Some(WindowTarget {
            swapchain,
            surface,
            window,
        });
        Ok(())
    }

    /// A surface of `window` and its swapchain.
    fn present_into(&self, window: &Window) -> Result<(Surface, Swapchain)> {
        let handle = window
            .window_handle()
            .map_err(|e| anyhow!("no window handle: {e}"))?
            .as_raw();
        let ctx = &self.renderer.ctx;
        // SAFETY: `close_window` destroys the surface before the window, from `exiting`, while
        // the event loop still holds the display connection.
        let surface = unsafe { Surface::new(ctx, self.display, handle)? };
        let extent = extent_of(window.inner_size());
        match Swapchain::new(ctx, &surface, extent, self.vsync) {
            Ok(swapchain) => Ok((surface, swapchain)),
            Err(e) => {
                surface.destroy();
                Err(e)
            }
        }
    }

    pub(super) fn open_window(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let attributes = Window::default_attributes()
            .with_title("probelight")
            .with_inner_size(PhysicalSize::new(self.settings.width, self.settings.height));
        let window = event_loop
            .create_window(attributes)
            .context("cannot create the window")?;
        let (surface, mut swapchain) = self.present_into(&window)?;
        let ctx = &self.renderer.ctx;
        match Overlay::new(ctx, &window, self.overlay_at_start) {
            Ok(overlay) => self.overlay = Some(overlay),
            Err(e) => {
                swapchain.destroy(ctx);
                surface.destroy();
                return Err(e);
            }
        }
        self.target = Some(WindowTarget {
            swapchain,
            surface,
            window,
        });
        Ok(())
    }
}

pub(super) fn extent_of(size: PhysicalSize<u32>) -> vk::Extent2D {
    vk::Extent2D {
        width: size.width,
        height: size.height,
    }
}
