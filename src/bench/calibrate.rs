//! `probelight bench --calibrate`: the calibration that `render --budget-ms` and
//! `--target-error` choose from (`crate::budget`): every reference scene of
//! `tests/reference/` rendered over a grid of configurations; the median and worst relMSE of
//! each configuration, and the frame-time model fitted to all the renders, written as JSON.

use std::path::Path;

use anyhow::{bail, Result};

use super::accuracy::{
    check_reference_overrides, load_reference, reference_scenes, render_one, Setting, REFERENCE_DIR,
};
use super::BenchArgs;
use crate::budget::{features, fit_time_model, Calibration, Config, ConfigError, Load, TIME_MODEL};
use crate::env::Method;
use crate::renderer::Renderer;

/// The grid: lights, shared shadow maps, shadow-map side, SSAA.
fn grid(quick: bool) -> Vec<Config> {
    let (lights, maps, res, ssaa): (&[u32], &[u32], &[u32], &[u32]) = if quick {
        (&[16, 64], &[8], &[256], &[1, 2])
    } else {
        (&[16, 32, 64, 128, 256], &[8, 32], &[256, 1024], &[1, 2])
    };
    let mut configs = Vec::new();
    for &l in lights {
        for &m in maps {
            for &r in res {
                for &s in ssaa {
                    configs.push(Config {
                        lights: l,
                        shadow_maps: m,
                        shadow_res: r,
                        ssaa: s,
                    });
                }
            }
        }
    }
    configs
}

pub fn run(args: &BenchArgs, renderer: &Renderer, out: &Path) -> Result<()> {
    check_reference_overrides(&args.overrides)?;
    let mut references = Vec::new();
    for scene in reference_scenes(Path::new(REFERENCE_DIR))? {
        references.push(load_reference(&scene, &args.overrides)?);
    }
    if references.is_empty() {
        bail!("{REFERENCE_DIR}: no reference scenes to calibrate on");
    }
    let configs = grid(args.quick);
    let bar = crate::progress::bar((references.len() * configs.len()) as u64, "");
    let mut time_rows = Vec::new();
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); configs.len()];
    for reference in &mut references {
        let load = Load::of(&reference.job, configs.iter().map(|c| c.shadow_res));
        for (config, errors) in configs.iter().zip(&mut errors) {
            bar.set_message(format!("{}: {config:?}", reference.name));
            let setting = Setting {
                shadow_maps: Some(config.shadow_maps),
                shadow_res: Some(config.shadow_res),
                ssaa: Some(config.ssaa),
                ..Setting::of(Method::MedianCut)
            };
            let row = render_one(renderer, reference, &setting, config.lights, 1)?;
            time_rows.push((features(config, &load), row.gpu_ms));
            errors.push(row.error.rel_mse);
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let Some(coefficients) = fit_time_model(&time_rows) else {
        bail!("the frame-time model could not be fitted (too few distinct renders)");
    };
    let mut relative: Vec<f64> = time_rows
        .iter()
        .map(|(x, ms)| {
            let predicted: f64 = x.iter().zip(&coefficients).map(|(a, b)| a * b).sum();
            (predicted - ms).abs() / ms.max(1e-9)
        })
        .collect();
    relative.sort_by(f64::total_cmp);
    let calibration = Calibration {
        time_model: TIME_MODEL,
        device: renderer.ctx.device_name.clone(),
        time_coefficients: coefficients.to_vec(),
        time_median_relative_error: relative[relative.len() / 2],
        time_worst_relative_error: relative[relative.len() - 1],
        configs: configs
            .iter()
            .zip(errors)
            .map(|(&config, mut e)| {
                e.sort_by(f64::total_cmp);
                ConfigError {
                    config,
                    median_rel_mse: e[e.len() / 2],
                    worst_rel_mse: e[e.len() - 1],
                }
            })
            .collect(),
    };
    let json = serde_json::to_string_pretty(&calibration)?;
    crate::output::write_atomically(out, |tmp| Ok(std::fs::write(tmp, &json)?))?;
    eprintln!(
        "wrote {} ({} configurations x {} scenes on {}); frame-time model off by {:.0}% (median), {:.0}% (worst) on these renders",
        out.display(),
        configs.len(),
        references.len(),
        calibration.device,
        100.0 * calibration.time_median_relative_error,
        100.0 * calibration.time_worst_relative_error
    );
    Ok(())
}
