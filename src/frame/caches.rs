//! What a frame keeps across frames: the shadow maps and a still view's running mean.

use probelight_graph::ResourceId;

use crate::passes::accumulate::RunningMean;
use crate::passes::shadow::ShadowCache;
use crate::vk::Imports;

/// What a frame keeps across frames, each optional: the shadow maps (re-rendered only when
/// their inputs change) and the running mean of a still view.
#[derive(Default)]
pub struct FrameCaches<'a> {
    pub shadows: Option<&'a mut ShadowCache>,
    pub mean: Option<&'a mut RunningMean>,
}

impl FrameCaches<'_> {
    /// `imports` with the images of the caches the frame imported.
    pub fn imports(
        &self,
        mut imports: Imports,
        shadow: Option<ResourceId>,
        mean: Option<ResourceId>,
    ) -> Imports {
        if let (Some(id), Some(cache)) = (shadow, self.shadows.as_deref()) {
            let (image, view) = cache.image();
            imports.images.push((id, image, view));
        }
        if let (Some(id), Some(mean)) = (mean, self.mean.as_deref()) {
            let (image, view) = mean.image();
            imports.images.push((id, image, view));
        }
        imports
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
