//! A time or quality target: `render --budget-ms T` picks the configuration (lights, shared
//! shadow maps, shadow resolution, supersampling) that fits T on this device with the least
//! error, `--target-error E` the fastest that reaches E, from a calibration that
//! `probelight bench --calibrate` measured on the reference scenes of this device.
//!
//! The calibration holds, for a grid of configurations, the median relMSE over the reference
//! scenes (the error a typical scene gets; a scene's own error is not known without its ground
//! truth), and a frame-time model fitted to every calibration render by least squares of the
//! relative error ([`fit_time_model`]):
//!
//! `t = c0 + c1 * P s^2 + c2 * P N + c3 * P M + c4 * M T(R) + c5 * M R^2`
//!
//! with P the output pixels, s the SSAA factor, N the lights, M the shadow maps, R the
//! shadow-map side and T(R) the triangles each map draws (the casters as shadow level of detail
//! simplifies them for maps of side R, `crate::shadows::lod`): a fixed cost, the G-buffer and
//! environment per sample, the light batches per light and pixel and per map and pixel (the
//! lookup's bookkeeping, which on lavapipe costs more than the shading), the shadow passes per
//! map and triangle and per map texel. The file records how far the model was off on the
//! renders it was fitted to, and the model's version ([`TIME_MODEL`]): a file fitted to another
//! model's features is refused.
//!
//! The model predicts a warm frame: the calibration renders many configurations in one process,
//! so all but its first render find their pipelines drawn with before. A process's first frame
//! can cost more on drivers that compile shader variants at the first draw (llvmpipe: about
//! twice a warm frame of the references); the README gives the measurements.

use std::path::Path;

use anyhow::{anyhow, bail, Context as _, Result};
use serde::{Deserialize, Serialize};

/// The time model's version, recorded in every calibration. 2: the per-map lookup term and the
/// simplified casters (1 counted every scene triangle in every map).
pub const TIME_MODEL: u32 = 2;
/// Its number of coefficients.
pub const FEATURES: usize = 6;

/// Where `bench --calibrate` writes the calibration and `render --budget-ms` reads it.
pub const DEFAULT_CALIBRATION: &str = "probelight-calibration.json";

/// One configuration the calibration measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Config {
    pub lights: u32,
    pub shadow_maps: u32,
    pub shadow_res: u32,
    pub ssaa: u32,
}

/// What a frame costs: the quantities the time model is linear in.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    pub pixels: f64,
    /// For each shadow-map side, the triangles each map draws.
    pub caster_triangles: Vec<(u32, f64)>,
}

impl Load {
    /// The load of `job`'s scene at its output size, for maps of each side in `resolutions`.
    pub fn of(job: &crate::job::Job, resolutions: impl IntoIterator<Item = u32>) -> Load {
        let scene = &job.scene;
        let render = &scene.file.render;
        let bounds = scene.object_bounds();
        let sides: std::collections::BTreeSet<u32> = resolutions.into_iter().collect();
        let caster_triangles = sides
            .into_iter()
            .map(|r| {
                let error = crate::shadows::lod::caster_error(&bounds, r, render.shadow_lod);
                let triangles: usize = scene
                    .meshes
                    .iter()
                    .filter(|m| m.casts_shadow && !m.indices.is_empty())
                    .map(|m| crate::shadows::lod::caster_geometry(m, error).indices.len() / 3)
                    .sum();
                (r, triangles as f64)
            })
            .collect();
        Load {
            pixels: f64::from(render.width) * f64::from(render.height),
            caster_triangles,
        }
    }

    /// The triangles each map of side `resolution` draws (of the nearest side known).
    fn caster_triangles_at(&self, resolution: u32) -> f64 {
        self.caster_triangles
            .iter()
            .min_by_key(|(r, _)| r.abs_diff(resolution))
            .map_or(0.0, |&(_, t)| t)
    }
}

/// The calibration's error of a configuration, over the reference scenes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfigError {
    pub config: Config,
    pub median_rel_mse: f64,
    pub worst_rel_mse: f64,
}

/// A device's calibration (`bench --calibrate`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// [`TIME_MODEL`] of the fit (files of the first model have none).
    #[serde(default = "first_model")]
    pub time_model: u32,
    /// The Vulkan device it was measured on.
    pub device: String,
    /// c0..c5 of the module's time model, in milliseconds per unit.
    pub time_coefficients: Vec<f64>,
    /// |predicted - measured| / measured over the fitted renders: median and worst.
    pub time_median_relative_error: f64,
    pub time_worst_relative_error: f64,
    pub configs: Vec<ConfigError>,
}

fn first_model() -> u32 {
    1
}

/// The time model's features of `config` under `load`.
pub fn features(config: &Config, load: &Load) -> [f64; FEATURES] {
    let s = f64::from(config.ssaa);
    let maps = f64::from(config.shadow_maps.min(config.lights));
    [
        1.0,
        load.pixels * s * s,
        load.pixels * f64::from(config.lights),
        load.pixels * maps,
        maps * load.caster_triangles_at(config.shadow_res),
        maps * f64::from(config.shadow_res).powi(2),
    ]
}

/// Least-squares coefficients of `ms ~ features . c` in relative terms: the sum of
/// ((features . c - ms) / ms)^2 is least, as the calibration judges its model by the relative
/// error (a plain fit lets the renders of a second or more decide, and missed the 15 ms ones
/// by up to 97%). Normal equations, Gaussian elimination with partial pivoting; features
/// scaled to unit size first so that the system stays well conditioned. `None` without
/// enough independent rows, or with a time that is not positive.
pub fn fit_time_model(rows: &[([f64; FEATURES], f64)]) -> Option<[f64; FEATURES]> {
    const K: usize = FEATURES;
    if rows.iter().any(|(_, ms)| !ms.is_finite() || *ms <= 0.0) {
        return None;
    }
    // Each row divided by its time: the residuals are relative ones.
    let rows: Vec<([f64; K], f64)> = rows
        .iter()
        .map(|(x, ms)| (x.map(|v| v / ms), 1.0))
        .collect();
    let mut scale = [0.0f64; K];
    for (x, _) in &rows {
        for (s, v) in scale.iter_mut().zip(x) {
            *s = s.max(v.abs());
        }
    }
    if scale.contains(&0.0) {
        return None;
    }
    let mut a = [[0.0f64; K + 1]; K];
    for (x, y) in &rows {
        let x: Vec<f64> = x.iter().zip(&scale).map(|(v, s)| v / s).collect();
        for i in 0..K {
            for j in 0..K {
                a[i][j] += x[i] * x[j];
            }
            a[i][K] += x[i] * y;
        }
    }
    for col in 0..K {
        let pivot = (col..K).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        let pivot_row = a[col];
        for (row, values) in a.iter_mut().enumerate() {
            if row != col {
                let f = values[col] / pivot_row[col];
                for (v, p) in values[col..].iter_mut().zip(&pivot_row[col..]) {
                    *v -= f * p;
                }
            }
        }
    }
    let mut c = [0.0; K];
    for i in 0..K {
        c[i] = a[i][K] / a[i][i] / scale[i];
    }
    Some(c)
}

impl Calibration {
    /// Reads a calibration file; errors name the file and say how to make one.
    pub fn load(path: &Path) -> Result<Calibration> {
        let text = std::fs::read_to_string(path).with_context(|| {
            format!(
                "{}: cannot read the calibration (run `probelight bench --calibrate` to make it)",
                path.display()
            )
        })?;
        let calibration: Calibration = serde_json::from_str(&text)
            .map_err(|e| anyhow!("{}: not a probelight calibration: {e}", path.display()))?;
        if calibration.time_model != TIME_MODEL {
            bail!(
                "{}: a calibration of time model {} (this probelight fits model {TIME_MODEL}); \
                 run `probelight bench --calibrate` again",
                path.display(),
                calibration.time_model
            );
        }
        if calibration.configs.is_empty()
            || calibration.time_coefficients.len() != FEATURES
            || !calibration.time_coefficients.iter().all(|c| c.is_finite())
        {
            bail!(
                "{}: the calibration has no usable configurations",
                path.display()
            );
        }
        Ok(calibration)
    }

    /// Predicted frame time of `config` under `load`, in milliseconds.
    pub fn predict_ms(&self, config: &Config, load: &Load) -> f64 {
        features(config, load)
            .iter()
            .zip(&self.time_coefficients)
            .map(|(f, c)| f * c)
            .sum::<f64>()
            .max(0.0)
    }

    /// The configuration with the least median error whose predicted time fits `budget_ms`.
    pub fn for_budget(&self, budget_ms: f64, load: &Load) -> Result<Choice> {
        check_budget_ms(budget_ms)?;
        self.choices(load)
            .filter(|c| c.predicted_ms <= budget_ms)
            .min_by(|a, b| a.predicted_rel_mse.total_cmp(&b.predicted_rel_mse))
            .ok_or_else(|| {
                let fastest = self
                    .choices(load)
                    .map(|c| c.predicted_ms)
                    .fold(f64::INFINITY, f64::min);
                anyhow!(
                    "--budget-ms: no calibrated configuration fits {budget_ms} ms here (the fastest is predicted at {fastest:.1} ms)"
                )
            })
    }

    /// The fastest configuration whose median error reaches `target`.
    pub fn for_target_error(&self, target: f64, load: &Load) -> Result<Choice> {
        check_target_error(target)?;
        self.choices(load)
            .filter(|c| c.predicted_rel_mse <= target)
            .min_by(|a, b| a.predicted_ms.total_cmp(&b.predicted_ms))
            .ok_or_else(|| {
                let best = self
                    .configs
                    .iter()
                    .map(|c| c.median_rel_mse)
                    .fold(f64::INFINITY, f64::min);
                anyhow!(
                    "--target-error: no calibrated configuration reaches relMSE {target} (the best reaches {best:.4})"
                )
            })
    }

    fn choices<'a>(&'a self, load: &'a Load) -> impl Iterator<Item = Choice> + 'a {
        self.configs.iter().map(move |c| Choice {
            config: c.config,
            predicted_ms: self.predict_ms(&c.config, load),
            predicted_rel_mse: c.median_rel_mse,
        })
    }
}

/// Refuses a time budget that is not a positive number, naming the option.
pub fn check_budget_ms(budget_ms: f64) -> Result<()> {
    if !(budget_ms.is_finite() && budget_ms > 0.0) {
        bail!("--budget-ms: expected a positive number of milliseconds, got {budget_ms}");
    }
    Ok(())
}

/// Refuses an error target that is not a positive number, naming the option.
pub fn check_target_error(target: f64) -> Result<()> {
    if !(target.is_finite() && target > 0.0) {
        bail!("--target-error: expected a positive relMSE, got {target}");
    }
    Ok(())
}

/// A configuration chosen for a target, with what it is predicted to cost and reach.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Choice {
    pub config: Config,
    pub predicted_ms: f64,
    pub predicted_rel_mse: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(lights: u32, shadow_maps: u32, shadow_res: u32, ssaa: u32) -> Config {
        Config {
            lights,
            shadow_maps,
            shadow_res,
            ssaa,
        }
    }

    fn calibration() -> Calibration {
        let error = |config, e| ConfigError {
            config,
            median_rel_mse: e,
            worst_rel_mse: 2.0 * e,
        };
        Calibration {
            time_model: TIME_MODEL,
            device: "test".into(),
            time_coefficients: vec![10.0, 1e-4, 1e-5, 1e-6, 1e-6, 1e-6],
            time_median_relative_error: 0.1,
            time_worst_relative_error: 0.3,
            configs: vec![
                error(config(16, 8, 256, 1), 0.02),
                error(config(64, 16, 256, 1), 0.008),
                error(config(256, 32, 1024, 2), 0.002),
            ],
        }
    }

    fn load() -> Load {
        Load {
            pixels: 128.0 * 128.0,
            caster_triangles: vec![(256, 2000.0), (1024, 6000.0)],
        }
    }

    #[test]
    fn the_time_model_recovers_its_coefficients() {
        let truth = [5.0, 2e-4, 3e-6, 2e-6, 4e-7, 5e-7];
        let mut rows = Vec::new();
        for lights in [8, 32, 128] {
            for maps in [4, 16] {
                for res in [256, 1024] {
                    for ssaa in [1, 2] {
                        for pixels in [4096.0, 65536.0] {
                            // Casters simplified more for coarser maps.
                            let load = Load {
                                pixels,
                                caster_triangles: vec![(256, 900.0 + pixels), (1024, 6000.0)],
                            };
                            let x = features(&config(lights, maps, res, ssaa), &load);
                            let y: f64 = x.iter().zip(&truth).map(|(a, b)| a * b).sum();
                            rows.push((x, y));
                        }
                    }
                }
            }
        }
        let c = fit_time_model(&rows).expect("a fit");
        for (got, want) in c.iter().zip(&truth) {
            assert!((got - want).abs() <= 1e-6 * want.abs().max(1e-9), "{c:?}");
        }
        assert_eq!(fit_time_model(&rows[..2]), None);
        // The residuals are divided by the times: a time that is not positive has no fit.
        rows[0].1 = 0.0;
        assert_eq!(fit_time_model(&rows), None);
    }

    #[test]
    fn budgets_and_targets_pick_the_right_configuration() {
        let c = calibration();
        let load = load();
        let all: Vec<f64> = c
            .configs
            .iter()
            .map(|e| c.predict_ms(&e.config, &load))
            .collect();
        let picked = c.for_budget(all[1] + 0.01, &load).unwrap();
        assert_eq!(picked.config, c.configs[1].config, "least error that fits");
        let picked = c.for_target_error(0.01, &load).unwrap();
        assert_eq!(
            picked.config, c.configs[1].config,
            "fastest that reaches it"
        );
        assert!(c.for_budget(0.5 * all[0], &load).is_err());
        assert!(c.for_target_error(1e-4, &load).is_err());
        for bad in [0.0, -1.0, f64::NAN] {
            let e = c.for_budget(bad, &load).unwrap_err().to_string();
            assert!(e.starts_with("--budget-ms"), "{e}");
            let e = c.for_target_error(bad, &load).unwrap_err().to_string();
            assert!(e.starts_with("--target-error"), "{e}");
        }
    }

    #[test]
    fn a_calibration_reads_back() {
        let dir = std::env::temp_dir().join(format!("probelight-budget-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("calibration.json");
        std::fs::write(&path, serde_json::to_string(&calibration()).unwrap()).unwrap();
        assert_eq!(Calibration::load(&path).unwrap(), calibration());
        std::fs::write(&path, "{}").unwrap();
        let e = Calibration::load(&path).unwrap_err().to_string();
        assert!(e.contains("calibration.json"), "{e}");
        // A file of the first time model (5 coefficients, no version) is refused by name.
        let mut old = serde_json::to_value(calibration()).unwrap();
        old.as_object_mut().unwrap().remove("time_model");
        old["time_coefficients"] = serde_json::json!([10.0, 1e-4, 1e-5, 1e-6, 1e-6]);
        std::fs::write(&path, old.to_string()).unwrap();
        let e = Calibration::load(&path).unwrap_err().to_string();
        assert!(
            e.contains("time model 1") && e.contains("bench --calibrate"),
            "{e}"
        );
        let e = Calibration::load(&dir.join("missing.json")).unwrap_err();
        assert!(format!("{e:#}").contains("bench --calibrate"), "{e:#}");
    }
}
