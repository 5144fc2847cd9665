//! The window and what presents into it: opened when the event loop resumes, closed (surface
//! before window) while the event loop still holds the display connection.

use anyhow::{anyhow, Context as _, Result};
use ash::vk;
use raw_window_handle::HasWindowHandle;
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use super::overlay::Overlay;
use super::App;
use crate::vk::swapchain::{Surface, Swapchain};

/// The window and what presents into it. Declared in destruction order.
pub(super) struct WindowTarget {
    pub swapchain: Swapchain,
    pub surface: Surface,
    pub window: Window,
}

impl App {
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

    pub(super) fn open_window(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let attributes = Window::default_attributes()
            .with_title("probelight")
            .with_inner_size(PhysicalSize::new(self.settings.width, self.settings.height));
        let window = event_loop
            .create_window(attributes)
            .context("cannot create the window")?;
        let handle = window
            .window_handle()
            .map_err(|e| anyhow!("no window handle: {e}"))?
            .as_raw();
        let ctx = &self.renderer.ctx;
        // SAFETY: `close_window` destroys the surface before the window, from `exiting`, while
        // the event loop still holds the display connection.
        let surface = unsafe { Surface::new(ctx, self.display, handle)? };
        let extent = extent_of(window.inner_size());
        let mut swapchain = match Swapchain::new(ctx, &surface, extent, self.vsync) {
            Ok(swapchain) => swapchain,
            Err(e) => {
                surface.destroy();
                return Err(e);
            }
        };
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
