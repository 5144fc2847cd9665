//! A window surface and its swapchain: creation, recreation on resize, acquire and present.
//!
//! Synchronisation (frames in flight, `src/view/slots.rs`): an image is acquired with a
//! semaphore that the frame's submission waits for before it writes the image; the submission
//! signals a semaphore of that image, which presentation waits for. The host waits for
//! nothing here.

use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use super::context::Context;

/// How long to wait for the presentation engine to hand out an image before giving up.
const ACQUIRE_TIMEOUT_NS: u64 = 10_000_000_000;

/// The instance extensions a surface on `display` needs (for [`crate::vk::ContextOptions`]).
pub fn required_instance_extensions(
    display: RawDisplayHandle,
) -> Result<Vec<*const std::ffi::c_char>> {
    let extensions = ash_window::enumerate_required_extensions(display)
        .context("this window system has no Vulkan surface extension")?;
    Ok(extensions.to_vec())
}

/// A `VkSurfaceKHR` of one window.
pub struct Surface {
    loader: ash::khr::surface::Instance,
    surface: vk::SurfaceKHR,
}

impl Surface {
    /// Creates the surface of a window and checks that the context's queue can present to it.
    ///
    /// # Safety
    /// The window and display behind the handles must outlive the surface (destroy it first).
    pub unsafe fn new(
        ctx: &Context,
        display: RawDisplayHandle,
        window: RawWindowHandle,
    ) -> Result<Self> {
        let surface = ash_window::create_surface(&ctx.entry, &ctx.instance, display, window, None)
            .context("cannot create a Vulkan surface for the window")?;
        let loader = ash::khr::surface::Instance::new(&ctx.entry, &ctx.instance);
        let surface = Surface { loader, surface };
        let supported = surface.loader.get_physical_device_surface_support(
            ctx.physical_device,
            ctx.queue_family,
            surface.surface,
        );
        match supported {
            Ok(true) => Ok(surface),
            Ok(false) => {
                surface.destroy();
                bail!("{} cannot present to this window", ctx.device_name)
            }
            Err(e) => {
                surface.destroy();
                Err(anyhow!("querying presentation support: {e}"))
            }
        }
    }

    pub fn destroy(self) {
        unsafe { self.loader.destroy_surface(self.surface, None) };
    }
}

/// What [`Swapchain::acquire`] got.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acquired {
    /// The index of an image that is ready to be rendered into.
    Image(u32),
    /// The swapchain no longer matches the surface (resized): it is now stale; rebuild it and
    /// try again.
    OutOfDate,
    /// The surface is gone (`VK_ERROR_SURFACE_LOST_KHR`): make a new surface of the window
    /// and a new swapchain, and try again.
    SurfaceLost,
}

/// `PROBELIGHT_TEST_LOSE_SURFACE=N` (debug builds): the N-th acquisition of the process
/// reports a lost surface once, for the test of the recovery (`tests/view.rs`); a real loss
/// cannot be provoked on a virtual display.
fn simulate_surface_loss() -> bool {
    use std::sync::atomic::{AtomicU32, Ordering};
    use std::sync::OnceLock;
    static ACQUISITIONS: AtomicU32 = AtomicU32::new(0);
    // Read once, not at every frame's acquisition.
    static LOSE_AT: OnceLock<Option<u32>> = OnceLock::new();
    let lose_at = LOSE_AT.get_or_init(|| {
        std::env::var("PROBELIGHT_TEST_LOSE_SURFACE")
            .ok()
            .and_then(|v| v.parse::<u32>().ok())
            .filter(|_| cfg!(debug_assertions))
    });
    let Some(at) = *lose_at else {
        return false;
    };
    ACQUISITIONS.fetch_add(1, Ordering::Relaxed) + 1 == at
}

/// The swapchain of a [`Surface`] and its images.
pub struct Swapchain {
    loader: ash::khr::swapchain::Device,
    swapchain: vk::SwapchainKHR,
    pub images: Vec<vk::Image>,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    /// The present mode: FIFO with vertical sync, else MAILBOX or IMMEDIATE where the surface
    /// has them (FIFO where it has neither).
    pub present_mode: vk::PresentModeKHR,
    vsync: bool,
    /// See [`Swapchain::is_stale`].
    stale: bool,
    /// See [`Swapchain::is_lost`].
    lost: bool,
}

impl Swapchain {
    /// A swapchain of about `extent` (the window's size; the surface may impose its own) whose
    /// images can be blitted into (`TRANSFER_DST`). It is stale (no images) while the surface
    /// has no area, e.g. a minimised window. `vsync`: wait for the display's refresh.
    pub fn new(
        ctx: &Context,
        surface: &Surface,
        extent: vk::Extent2D,
        vsync: bool,
    ) -> Result<Self> {
        let loader = ash::khr::swapchain::Device::new(&ctx.instance, &ctx.device);
        let mut swapchain = Swapchain {
            loader,
            swapchain: vk::SwapchainKHR::null(),
            images: Vec::new(),
            format: vk::Format::UNDEFINED,
            extent: vk::Extent2D::default(),
            present_mode: vk::PresentModeKHR::FIFO,
            vsync,
            stale: true,
            lost: false,
        };
        if let Err(e) = swapchain.rebuild(ctx, surface, extent) {
            swapchain.destroy(ctx);
            return Err(e);
        }
        Ok(swapchain)
    }

    /// Whether it must be rebuilt before the next frame: presenting reported it suboptimal or
    /// out of date, or the surface had no area at the last rebuild.
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// Whether acquiring or presenting reported the surface lost: the window needs a new
    /// surface and swapchain (`view::window`).
    pub fn is_lost(&self) -> bool {
        self.lost
    }

    /// Replaces the swapchain with one of the surface's current size (after a resize or an
    /// out-of-date report). Waits for the device first: the old images may still be in use.
    /// When the surface has no area the swapchain stays stale, with no images.
    pub fn rebuild(
        &mut self,
        ctx: &Context,
        surface: &Surface,
        extent: vk::Extent2D,
    ) -> Result<()> {
        unsafe { ctx.device.device_wait_idle()? };
        let pd = ctx.physical_device;
        let caps = unsafe {
            surface
                .loader
                .get_physical_device_surface_capabilities(pd, surface.surface)?
        };
        let extent = choose_extent(&caps, extent);
        if extent.width == 0 || extent.height == 0 {
            self.retire();
            self.stale = true;
            return Ok(());
        }
        if !caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_DST)
        {
            bail!("the window surface does not accept copies into its images (TRANSFER_DST)");
        }
        let formats = unsafe {
            surface
                .loader
                .get_physical_device_surface_formats(pd, surface.surface)?
        };
        let format = choose_format(ctx, &formats)?;
        let composite_alpha = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|&mode| caps.supported_composite_alpha.contains(mode))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
        let modes = unsafe {
            surface
                .loader
                .get_physical_device_surface_present_modes(pd, surface.surface)?
        };
        // FIFO is the only mode every driver has; it also paces an interactive window.
        let unpaced = [vk::PresentModeKHR::MAILBOX, vk::PresentModeKHR::IMMEDIATE];
        let present_mode = unpaced
            .into_iter()
            .find(|mode| !self.vsync && modes.contains(mode))
            .unwrap_or(vk::PresentModeKHR::FIFO);
        let mut image_count = caps.min_image_count + 1;
        if caps.max_image_count != 0 {
            image_count = image_count.min(caps.max_image_count);
        }
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface.surface)
            .min_image_count(image_count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::TRANSFER_DST)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(composite_alpha)
            .present_mode(present_mode)
            .clipped(true)
            .old_swapchain(self.swapchain);
        let created = unsafe { self.loader.create_swapchain(&info, None) }
            .context("cannot create the swapchain");
        // The old swapchain is retired by the create call, whether it succeeded or not.
        self.retire();
        self.swapchain = created?;
        self.images = unsafe { self.loader.get_swapchain_images(self.swapchain)? };
        for (i, &image) in self.images.iter().enumerate() {
            ctx.set_name(image, &format!("swapchain image {i}"));
        }
        self.format = format.format;
        self.extent = extent;
        self.present_mode = present_mode;
        self.stale = false;
        log::debug!(
            "swapchain: {} images {:?} {}x{}, {:?}",
            self.images.len(),
            self.format,
            extent.width,
            extent.height,
            present_mode
        );
        Ok(())
    }

    /// The next image's index (waiting at most ten seconds for one); `acquired` is signalled
    /// when the image may be written.
    pub fn acquire(&mut self, acquired: vk::Semaphore) -> Result<Acquired> {
        if simulate_surface_loss() {
            self.lost = true;
            return Ok(Acquired::SurfaceLost);
        }
        let result = unsafe {
            self.loader.acquire_next_image(
                self.swapchain,
                ACQUIRE_TIMEOUT_NS,
                acquired,
                vk::Fence::null(),
            )
        };
        let index = match result {
            Ok((index, suboptimal)) => {
                self.stale |= suboptimal;
                index
            }
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.stale = true;
                return Ok(Acquired::OutOfDate);
            }
            Err(vk::Result::ERROR_SURFACE_LOST_KHR) => {
                self.lost = true;
                return Ok(Acquired::SurfaceLost);
            }
            Err(vk::Result::TIMEOUT | vk::Result::NOT_READY) => {
                bail!("the window system handed out no swapchain image for 10 s")
            }
            Err(e) => return Err(anyhow!("vkAcquireNextImageKHR failed: {e}")),
        };
        Ok(Acquired::Image(index))
    }

    /// Queues image `index` for presentation once `rendered` is signalled (by the submission
    /// that left the image in `PRESENT_SRC_KHR`).
    pub fn present(&mut self, ctx: &Context, index: u32, rendered: vk::Semaphore) -> Result<()> {
        let swapchains = [self.swapchain];
        let indices = [index];
        let waits = [rendered];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        match unsafe { self.loader.queue_present(ctx.queue, &info) } {
            Ok(suboptimal) => self.stale |= suboptimal,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => self.stale = true,
            Err(vk::Result::ERROR_SURFACE_LOST_KHR) => self.lost = true,
            Err(e) => bail!("vkQueuePresentKHR failed: {e}"),
        }
        Ok(())
    }

    pub fn destroy(&mut self, ctx: &Context) {
        unsafe {
            let _ = ctx.device.device_wait_idle();
        }
        self.retire();
    }

    fn retire(&mut self) {
        if self.swapchain != vk::SwapchainKHR::null() {
            unsafe { self.loader.destroy_swapchain(self.swapchain, None) };
        }
        self.swapchain = vk::SwapchainKHR::null();
        self.images.clear();
    }
}

/// The surface's fixed size if it has one, else the window's size within the allowed range.
fn choose_extent(caps: &vk::SurfaceCapabilitiesKHR, window: vk::Extent2D) -> vk::Extent2D {
    if caps.current_extent.width != u32::MAX {
        return caps.current_extent;
    }
    vk::Extent2D {
        width: window
            .width
            .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
        height: window
            .height
            .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
    }
}

/// An 8-bit sRGB format if the surface has one (the tone-mapped image is sRGB-encoded by the
/// blit), else the first format that can be blitted into, with a warning: colours will be off.
fn choose_format(ctx: &Context, formats: &[vk::SurfaceFormatKHR]) -> Result<vk::SurfaceFormatKHR> {
    let blittable = |f: &&vk::SurfaceFormatKHR| {
        let props = unsafe {
            ctx.instance
                .get_physical_device_format_properties(ctx.physical_device, f.format)
        };
        props
            .optimal_tiling_features
            .contains(vk::FormatFeatureFlags::BLIT_DST)
    };
    let srgb = [vk::Format::B8G8R8A8_SRGB, vk::Format::R8G8B8A8_SRGB];
    let preferred = formats
        .iter()
        .filter(blittable)
        .find(|f| srgb.contains(&f.format) && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR);
    if let Some(format) = preferred {
        return Ok(*format);
    }
    let fallback = formats
        .iter()
        .find(blittable)
        .ok_or_else(|| anyhow!("the window surface offers no format that can be blitted into"))?;
    log::warn!(
        "the window surface has no 8-bit sRGB format; using {:?}, colours will be off",
        fallback.format
    );
    Ok(*fallback)
}
