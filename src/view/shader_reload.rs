//! Shader hot reload: saving a file in the shader folder wakes the window (an event-loop user
//! event), whose next frame compiles the changed shaders and rebuilds the pipelines whose
//! SPIR-V changed ([`Renderer::reload_shaders`]); kept shadow maps and the still view's mean
//! start over. A compile error (file:line) is shown in the overlay and logged, and the last
//! good pipelines keep running.
//!
//! [`Renderer::reload_shaders`]: crate::renderer::Renderer::reload_shaders

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{anyhow, Result};
use notify::{EventKind, RecommendedWatcher, RecursiveMode, Watcher};
use winit::event_loop::EventLoopProxy;

use super::App;

pub struct ShaderWatcher {
    dir: PathBuf,
    changed: Arc<AtomicBool>,
    /// Watches while it lives.
    _watcher: RecommendedWatcher,
}

impl ShaderWatcher {
    /// Watches the shader folder, `PROBELIGHT_SHADER_DIR` or else `shaders/` in the current
    /// directory where it holds this renderer's shaders (a source checkout); None for neither
    /// (an installed binary runs its built-in SPIR-V).
    pub fn start(wake: EventLoopProxy<()>) -> Option<Result<ShaderWatcher>> {
        let dir = match std::env::var_os("PROBELIGHT_SHADER_DIR") {
            Some(dir) => PathBuf::from(dir),
            None => PathBuf::from("shaders"),
        };
        dir.join("light_batch.frag")
            .is_file()
            .then(|| Self::watch(dir, wake))
    }

    fn watch(dir: PathBuf, wake: EventLoopProxy<()>) -> Result<ShaderWatcher> {
        let changed = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&changed);
        let mut watcher =
            notify::recommended_watcher(move |event: notify::Result<notify::Event>| {
                let Ok(event) = event else { return };
                let edits = matches!(
                    event.kind,
                    EventKind::Create(_) | EventKind::Modify(_) | EventKind::Remove(_)
                );
                let shader = |p: &PathBuf| {
                    matches!(
                        p.extension().and_then(|e| e.to_str()),
                        Some("vert" | "frag" | "glsl")
                    )
                };
                if edits && event.paths.iter().any(shader) {
                    flag.store(true, Ordering::Release);
                    // The window may have closed meanwhile: nothing to wake then.
                    let _ = wake.send_event(());
                }
            })
            .map_err(|e| anyhow!("{}: cannot watch the shaders: {e}", dir.display()))?;
        watcher
            .watch(&dir, RecursiveMode::Recursive)
            .map_err(|e| anyhow!("{}: cannot watch the shaders: {e}", dir.display()))?;
        log::info!("watching {} for shader edits", dir.display());
        Ok(ShaderWatcher {
            dir,
            changed,
            _watcher: watcher,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether a shader changed since the last call.
    pub fn take_change(&self) -> bool {
        self.changed.swap(false, Ordering::AcqRel)
    }
}

impl App {
    /// Rebuilds the pipelines if a shader changed; an error is kept for the overlay.
    pub(super) fn reload_changed_shaders(&mut self) {
        let Some(watcher) = self.shader_watcher.as_ref().filter(|w| w.take_change()) else {
            return;
        };
        match self.renderer.reload_shaders(watcher.dir()) {
            Ok(rebuilt) => {
                log::info!(
                    "shaders reloaded from {}: {rebuilt} of {} pipelines rebuilt",
                    watcher.dir().display(),
                    self.renderer.pipeline_count()
                );
                self.shader_error = None;
                if rebuilt > 0 {
                    // Kept shadow maps and the still view's mean are of the old shaders: the
                    // lights go up again (a new shadow generation), the mean starts over.
                    self.lights_stale = true;
                    if let Some(mean) = self.mean.as_mut() {
                        mean.restart();
                    }
                }
            }
            Err(e) => {
                let message = crate::error_line(&e);
                log::error!("shader reload: {message} (the last good pipelines keep running)");
                self.shader_error = Some(message);
            }
        }
    }
}
