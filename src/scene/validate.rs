//! The scene file's value checks: every value against the range documented on its key.

use std::path::Path;

use glam::Vec3;

use super::error::SceneError;
use super::file::{SceneFile, MAX_IMAGE_SIDE, MAX_LIGHTS, MAX_SHADOW_BIAS, MAX_SSAA};

impl SceneFile {
    /// Checks every value against its documented range. The error names `self.origin` and
    /// the dotted key of the first bad value.
    pub fn validate(&self) -> Result<(), SceneError> {
        let check = Checker {
            origin: &self.origin,
        };

        let env = &self.environment;
        check.non_negative("environment.intensity", env.intensity)?;
        check.finite("environment.rotation_deg", env.rotation_deg)?;

        let cam = &self.camera;
        check.finite_vec("camera.position", cam.position)?;
        check.finite_vec("camera.target", cam.target)?;
        check.finite_vec("camera.up", cam.up)?;
        check.open_range("camera.fov_y_deg", cam.fov_y_deg, 0.0, 180.0)?;
        let view = cam.target - cam.position;
        if view.length() < 1e-6 {
            return Err(check.fail("camera.target", "must differ from camera.position"));
        }
        if cam.up.length() < 1e-6 || view.normalize().cross(cam.up.normalize()).length() < 1e-4 {
            return Err(check.fail(
                "camera.up",
                "must be non-zero and not parallel to the view direction (target - position)",
            ));
        }

        for (i, object) in self.objects.iter().enumerate() {
            let field = |name: &str| format!("object[{i}].{name}");
            if object.path.as_os_str().is_empty() {
                return Err(check.fail(&field("path"), "must not be empty"));
            }
            check.finite_vec(&field("translate"), object.translate)?;
            check.finite(&field("rotate_y_deg"), object.rotate_y_deg)?;
            check.positive(&field("scale"), object.scale)?;
            if let Some(material) = &object.material {
                check.unit_rgb(&field("material.base_color"), material.base_color)?;
                check.unit(&field("material.roughness"), material.roughness)?;
                check.unit(&field("material.metallic"), material.metallic)?;
                check.unit(&field("material.specular"), material.specular)?;
            }
        }

        let ground = &self.ground;
        check.finite("ground.height", ground.height)?;
        check.positive("ground.size", ground.size)?;
        check.unit_rgb("ground.albedo", ground.albedo)?;

        let render = &self.render;
        check.count("render.width", render.width, 1, MAX_IMAGE_SIDE)?;
        check.count("render.height", render.height, 1, MAX_IMAGE_SIDE)?;
        check.count("render.lights", render.lights, 1, MAX_LIGHTS)?;
        if let Some(batch) = render.batch {
            check.count("render.batch", batch, 1, render.lights)?;
        }
        check.count("render.shadow_res", render.shadow_res, 16, MAX_IMAGE_SIDE)?;
        if let Some(maps) = render.shadow_maps {
            check.count("render.shadow_maps", maps, 1, MAX_LIGHTS)?;
        }
        check.finite("render.shadow_bias", render.shadow_bias)?;
        if !(0.0..=MAX_SHADOW_BIAS).contains(&render.shadow_bias) {
            return Err(check.fail(
                "render.shadow_bias",
                format!(
                    "must be in [0, {MAX_SHADOW_BIAS}], got {}",
                    render.shadow_bias
                ),
            ));
        }
        check.count("render.ssaa", render.ssaa, 1, MAX_SSAA)?;
        let largest_side = u64::from(render.width.max(render.height)) * u64::from(render.ssaa);
        if largest_side > u64::from(MAX_IMAGE_SIDE) {
            return Err(check.fail(
                "render.ssaa",
                format!("supersampled image side {largest_side} exceeds {MAX_IMAGE_SIDE} pixels"),
            ));
        }
        check.positive("render.exposure", render.exposure)?;
        check.unit("render.glow_strength", render.glow_strength)?;
        check.count("render.glow_levels", render.glow_levels, 1, 8)?;
        check.unit("render.vignette", render.vignette)?;
        if render.method.trim().is_empty() {
            return Err(check.fail("render.method", "must not be empty"));
        }
        Ok(())
    }
}

/// Range checks that produce [`SceneError::InvalidValue`] naming the file and the key.
struct Checker<'a> {
    origin: &'a Path,
}

impl Checker<'_> {
    fn fail(&self, field: &str, message: impl Into<String>) -> SceneError {
        SceneError::invalid(self.origin, field, message)
    }

    fn finite(&self, field: &str, value: f32) -> Result<(), SceneError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be a finite number, got {value}")))
        }
    }

    fn finite_vec(&self, field: &str, value: Vec3) -> Result<(), SceneError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be finite, got {value}")))
        }
    }

    fn positive(&self, field: &str, value: f32) -> Result<(), SceneError> {
        self.finite(field, value)?;
        if value > 0.0 {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be > 0, got {value}")))
        }
    }

    fn non_negative(&self, field: &str, value: f32) -> Result<(), SceneError> {
        self.finite(field, value)?;
        if value >= 0.0 {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be >= 0, got {value}")))
        }
    }

    fn open_range(&self, field: &str, value: f32, lo: f32, hi: f32) -> Result<(), SceneError> {
        self.finite(field, value)?;
        if value > lo && value < hi {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be in ({lo}, {hi}), got {value}")))
        }
    }

    fn unit(&self, field: &str, value: f32) -> Result<(), SceneError> {
        self.finite(field, value)?;
        if (0.0..=1.0).contains(&value) {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be in [0, 1], got {value}")))
        }
    }

    fn unit_rgb(&self, field: &str, rgb: [f32; 3]) -> Result<(), SceneError> {
        rgb.iter().try_for_each(|&c| self.unit(field, c))
    }

    fn count(&self, field: &str, value: u32, lo: u32, hi: u32) -> Result<(), SceneError> {
        if (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(self.fail(field, format!("must be in [{lo}, {hi}], got {value}")))
        }
    }
}
