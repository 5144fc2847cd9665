//! What a frame keeps across frames: the shadow maps and a still view's running mean, and
//! the functions that (re)make them for a size and settings (the window and `bench
//! --interactive` share them).

use anyhow::Result;
use ash::vk;
use probelight_graph::{CompiledGraph, ResourceId};

use super::FrameSettings;
use crate::job::SHADOW_BATCH_BUDGET_BYTES;
use crate::passes::accumulate::RunningMean;
use crate::passes::shadow::ShadowCache;
use crate::vk::{Context, ExecuteOptions, Executor, FrameTimings, Imports, RecordCtx};

/// What a frame keeps across frames, each optional: the shadow maps (re-rendered only when
/// their inputs change), the running mean of a still view, and the executor's plan,
/// transient images and query pool.
#[derive(Default)]
pub struct FrameCaches<'a> {
    pub shadows: Option<&'a mut ShadowCache>,
    pub mean: Option<&'a mut RunningMean>,
    pub executor: Option<&'a mut Executor>,
}

impl FrameCaches<'_> {
    /// `imports` with the images of the caches the frame imported.
    pub fn imports(
        &self,
        mut imports: Imports,
        shadow: Option<ResourceId>,
        mean: Option<ResourceId>,
        shown: Option<ResourceId>,
    ) -> Imports {
        if let (Some(id), Some(cache)) = (shadow, self.shadows.as_deref()) {
            let (image, view) = cache.image();
            imports.images.push((id, image, view));
        }
        if let (Some(id), Some(mean)) = (mean, self.mean.as_deref()) {
            let (image, view) = mean.image();
            imports.images.push((id, image, view));
        }
        if let (Some(id), Some(mean)) = (shown, self.mean.as_deref()) {
            let (image, view) = mean.shown_image();
            imports.images.push((id, image, view));
        }
        imports
    }

    /// Executes `compiled` with the kept executor, or with one made for this frame alone.
    pub fn execute(
        &mut self,
        ctx: &Context,
        compiled: &mut CompiledGraph<RecordCtx>,
        imports: &Imports,
        options: &ExecuteOptions,
    ) -> Result<FrameTimings> {
        match self.executor.as_deref_mut() {
            Some(executor) => executor.execute(ctx, compiled, imports, options),
            None => crate::vk::execute(ctx, compiled, imports, options),
        }
    }

    /// The frame declared last ran (`ok`) or failed: what the caches now hold.
    pub fn frame_finished(&mut self, ok: bool) {
        if let Some(cache) = self.shadows.as_deref_mut() {
            if ok {
                cache.maps.filled();
            } else {
                cache.maps.invalidate();
            }
        }
        if let Some(mean) = self.mean.as_deref_mut() {
            if ok {
                mean.frame_done();
            } else {
                mean.frame_failed();
            }
        }
    }
}

/// Makes `mean` a running mean of up to `limit` frames of `width` x `height`, post-processed
/// in `hdr_format`. With `limit` 1 (no refinement) it still keeps the frame's HDR image and its
/// post-processed copy: an exposure change then re-runs tone mapping alone, a glow change the
/// post-processing.
pub fn ensure_running_mean(
    ctx: &Context,
    mean: &mut Option<RunningMean>,
    limit: u32,
    (width, height): (u32, u32),
    hdr_format: vk::Format,
) -> Result<()> {
    if mean.as_ref().is_some_and(|m| m.fits(width, height)) {
        return Ok(());
    }
    if let Some(mut old) = mean.take() {
        // A frame in flight may still read it.
        unsafe { ctx.device.device_wait_idle()? };
        old.destroy(ctx);
    }
    *mean = Some(RunningMean::new(ctx, width, height, limit, hdr_format)?);
    Ok(())
}

/// Makes `cache` hold `maps` shadow maps as `settings` render and filter them, or none where
/// they would take more than one light batch's shadow-map budget (those frames render their
/// maps per batch).
pub fn ensure_shadow_cache(
    ctx: &Context,
    cache: &mut Option<ShadowCache>,
    settings: &FrameSettings,
    maps: u32,
) -> Result<()> {
    let (resolution, filter) = (settings.shadow_resolution, settings.shadow_filter);
    if cache
        .as_ref()
        .is_some_and(|c| c.fits(resolution, maps, filter))
    {
        return Ok(());
    }
    if let Some(mut old) = cache.take() {
        // A frame in flight may still read them.
        unsafe { ctx.device.device_wait_idle()? };
        old.destroy(ctx);
    }
    let bytes = u64::from(resolution).pow(2) * filter.kept_texel_bytes() * u64::from(maps.max(1));
    if bytes <= SHADOW_BATCH_BUDGET_BYTES {
        *cache = Some(ShadowCache::new(ctx, resolution, maps, filter)?);
    }
    Ok(())
}
