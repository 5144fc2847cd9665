//! Frame times of a window run, and their JSON (`view --json`).

/// Frame times of a run.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    pub frames: u32,
    pub total_ms: f64,
    /// The window's size at the last frame.
    pub width: u32,
    pub height: u32,
    /// Each frame's wall time and GPU timings.
    pub timings: Vec<(f64, crate::vk::FrameTimings)>,
    /// The last still view's convergence estimate (`accumulate::Convergence`).
    pub convergence: Option<(u32, f64)>,
}

impl FrameStats {
    /// Adds the times of completed frames, oldest first.
    pub fn push(&mut self, completed: impl IntoIterator<Item = crate::vk::FrameTimings>) {
        self.timings
            .extend(completed.into_iter().map(|t| (t.wall_ms, t)));
    }

    pub fn mean_ms(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.total_ms / self.frames as f64)
    }

    pub fn to_json(&self) -> serde_json::Value {
        let frames: Vec<serde_json::Value> = self
            .timings
            .iter()
            .map(|(wall_ms, t)| {
                let passes: Vec<serde_json::Value> = t
                    .passes
                    .iter()
                    .map(|(name, ms)| serde_json::json!({"name": name, "gpu_ms": ms}))
                    .collect();
                serde_json::json!({"wall_ms": wall_ms, "gpu_ms": t.gpu_total_ms, "passes": passes})
            })
            .collect();
        let convergence = crate::accumulate::Convergence::json(self.convergence);
        serde_json::json!({
            "width": self.width,
            "height": self.height,
            "frames": frames,
            "convergence": convergence,
        })
    }
}
