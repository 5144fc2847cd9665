//! The window's persistent images, resized with the window and its settings.

use anyhow::Result;

use crate::job::SHADOW_BATCH_BUDGET_BYTES;
use crate::passes::accumulate::RunningMean;
use crate::passes::shadow::ShadowCache;

/// Makes `mean` a running mean of `width` x `height` images, or none when `limit` is 1 (no
/// refinement).
pub fn ensure_running_mean(
    ctx: &crate::vk::Context,
    mean: &mut Option<RunningMean>,
    limit: u32,
    width: u32,
    height: u32,
) -> Result<()> {
    if limit <= 1 || mean.as_ref().is_some_and(|m| m.fits(width, height)) {
        return Ok(());
    }
    if let Some(mut old) = mean.take() {
        old.destroy(ctx);
    }
    *mean = Some(RunningMean::new(ctx, width, height, limit)?);
    Ok(())
}

/// Makes `cache` hold `maps` shadow maps of `resolution`^2, or none where they would take more
/// than one light batch's shadow-map budget (those frames render their maps per batch).
pub fn ensure_shadow_cache(
    ctx: &crate::vk::Context,
    cache: &mut Option<ShadowCache>,
    resolution: u32,
    maps: u32,
) -> Result<()> {
    if cache.as_ref().is_some_and(|c| c.fits(resolution, maps)) {
        return Ok(());
    }
    if let Some(mut old) = cache.take() {
        // The executor waited for the last frame: nothing uses the old maps.
        old.destroy(ctx);
    }
    let bytes = u64::from(resolution).pow(2) * 2 * u64::from(maps.max(1));
    if bytes <= SHADOW_BATCH_BUDGET_BYTES {
        *cache = Some(ShadowCache::new(ctx, resolution, maps)?);
    }
    Ok(())
}
