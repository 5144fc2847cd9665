//! Loading the scene again in the running window: R reloads it from disk (after editing the
//! scene file or a map), and a file dropped on the window or picked in the overlay's file
//! dialog (O) replaces the scene's environment map (.hdr, .exr) or its objects (.glb,
//! .gltf). The job is prepared as from the command line; a
//! bad file is reported in the overlay and the log, and the view goes on with what it had.

use std::path::Path;

use anyhow::{bail, Result};

use super::orbit::Orbit;
use super::App;
use crate::frame::Output;
use crate::job::{Job, Overrides};

/// What a dropped file replaces.
#[derive(Debug, PartialEq)]
pub enum Dropped {
    Environment,
    Model,
}

impl Dropped {
    /// By the file's extension (any case); an error naming the file for anything else.
    pub fn of(path: &Path) -> Result<Dropped> {
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("hdr" | "exr") => Ok(Dropped::Environment),
            Some("glb" | "gltf") => Ok(Dropped::Model),
            _ => bail!(
                "{}: drop an environment map (.hdr, .exr) or a model (.glb, .gltf)",
                path.display()
            ),
        }
    }
}

impl App {
    /// A file dropped on the window or picked in the file dialog.
    pub(super) fn open_file(&mut self, path: &Path) {
        let mut overrides = self.overrides.clone();
        let loaded = Dropped::of(path).and_then(|kind| {
            match kind {
                Dropped::Environment => overrides.env = Some(path.to_path_buf()),
                Dropped::Model => overrides.models = vec![path.to_path_buf()],
            }
            self.reload(overrides)
        });
        self.report_load(loaded);
    }

    /// R: the scene file and what it names, read again.
    pub(super) fn reload_scene(&mut self) {
        let loaded = self.reload(self.overrides.clone());
        self.report_load(loaded);
    }

    fn report_load(&mut self, loaded: Result<()>) {
        match loaded {
            Ok(()) => {
                log::info!("scene loaded");
                self.load_error = None;
            }
            Err(e) => {
                let message = crate::error_line(&e);
                log::error!("{message} (the view keeps its scene)");
                self.load_error = Some(message);
            }
        }
        self.request_redraw();
    }

    /// Destroys the GPU scene once the frame in flight is done with it; the next frame
    /// uploads the job's scene again.
    pub(super) fn discard_scene(&mut self) -> Result<()> {
        let ctx = &self.renderer.ctx;
        unsafe { ctx.device.device_wait_idle()? };
        if let Some(mut scene) = self.scene.take() {
            scene.destroy(ctx);
        }
        Ok(())
    }

    /// Prepares the job with `overrides` and, if that works, replaces the GPU scene with it
    /// (uploaded by the next frame). The window's own settings (size, exposure, glow,
    /// vignette, SSAA and the other frame switches) stay; the light-dependent ones follow the
    /// new scene, and the scene file's keys the overlay edits in the job (reflection, shadow
    /// level of detail, shadow bias) are the file's again.
    fn reload(&mut self, overrides: Overrides) -> Result<()> {
        let job = Job::prepare(self.scene_path.as_deref(), &overrides)?;
        let fresh = job.settings(Output::Ldr)?;
        self.discard_scene()?;
        self.overrides = overrides;
        self.job = job;
        self.settings.shadow_maps = fresh.shadow_maps;
        self.settings.batch = fresh.batch;
        self.orbit = Orbit::from_camera(&self.job.scene.camera);
        self.camera_stale = true;
        self.frame_lights = Default::default();
        self.lights_plot = None;
        self.lights_frame = 0;
        self.lights_stale = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::Dropped;

    #[test]
    fn dropped_files_are_told_apart_by_extension() {
        assert_eq!(
            Dropped::of(Path::new("a/sky.HDR")).unwrap(),
            Dropped::Environment
        );
        assert_eq!(
            Dropped::of(Path::new("sky.exr")).unwrap(),
            Dropped::Environment
        );
        assert_eq!(Dropped::of(Path::new("duck.glb")).unwrap(), Dropped::Model);
        assert_eq!(Dropped::of(Path::new("duck.gltf")).unwrap(), Dropped::Model);
        let error = Dropped::of(Path::new("notes.txt")).unwrap_err().to_string();
        assert!(
            error.starts_with("notes.txt: drop an environment map"),
            "{error}"
        );
    }
}
