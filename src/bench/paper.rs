//! `probelight bench --paper`: the paper's results table (Horsch 2008, GeForce 8800 GTS, 64
//! lights) on this device.
//!
//! The paper timed three models (65k, 700k and 1.1M polygons) at 800x600 and 1280x1024, with
//! supersampling off and on. The shared assets stand in for them: beast (64,618 triangles, the
//! 65k), nefertiti and ogre (100k-124k) and beast-x16 (1.03M, the 1.1M). Every row is rendered
//! twice, in one run:
//!
//! - **paper**: what the paper did: the uniform grid of 64 lights (all of them, also where the
//!   map is black), 4 lights per light-batch pass,
//!   the paper's four RGBA16F G-buffer targets, a full-resolution shadow map per light with every
//!   caster triangle, every supersample shaded, every map looked up at every pixel, both sides
//!   of every triangle drawn, no coverage pass;
//! - **default**: the renderer's defaults (median cut, shared shadow maps with level of detail,
//!   all lights in one pass, the lean G-buffer, edge-aware supersampling, the shadow lookups
//!   culled per tile, back faces of solids culled, the outline's coverage).
//!
//! Each configuration renders warm-up frames first, then `--frames` timed ones: the median, the
//! fastest and the slowest frame, and each pass's median. The Markdown table sets the paper's
//! frames per second beside them where the paper had a model of that size.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Result};
use serde::Serialize;

use super::{emit_csv, median, render_frames, BenchArgs, WARM_UP_FRAMES};
use crate::frame::Output;
use crate::job::{Job, Overrides};
use crate::renderer::Renderer;
use crate::vk::DeviceInfo;

/// The paper's light count.
const LIGHTS: u32 = 64;
/// The paper's models' stand-ins (`../shared/assets/README.md`).
const MODELS: [&str; 4] = [
    "../shared/assets/models/beast.glb",
    "../shared/assets/models/nefertiti.glb",
    "../shared/assets/models/ogre.glb",
    "../shared/assets/models/beast-x16.glb",
];
const SIZES: [(u32, u32); 2] = [(800, 600), (1280, 1024)];

/// The paper's frames per second (its table, 8800 GTS), by polygons, width and SSAA on; rows
/// of models the assets have a stand-in for (65k: beast, 1.1M: beast-x16).
const PAPER_FPS: [(u32, u32, bool, f64); 8] = [
    (65_000, 800, false, 22.0),
    (1_100_000, 800, false, 3.0),
    (65_000, 1280, false, 13.0),
    (1_100_000, 1280, false, 3.0),
    (65_000, 800, true, 10.0),
    (1_100_000, 800, true, 4.0),
    (65_000, 1280, true, 4.0),
    (1_100_000, 1280, true, 2.0),
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
enum Config {
    Paper,
    Default,
}

impl Config {
    fn name(self) -> &'static str {
        match self {
            Config::Paper => "paper",
            Config::Default => "default",
        }
    }

    /// The command-line options that make this configuration.
    fn overrides(self, base: &Overrides) -> Overrides {
        let mut o = base.clone();
        o.lights = Some(LIGHTS);
        if self == Config::Paper {
            o.method = Some("uniform".into());
            o.keep_dim_lights = true;
            o.batch = Some(4);
            o.gbuffer = Some("paper".into());
            o.shadow_maps = Some(LIGHTS);
            o.no_shadow_lod = true;
            o.no_shadow_culling = true;
            o.no_geometry_lod = true;
            o.no_back_face_culling = true;
            o.no_coverage = true;
            o.ssaa_shading = Some("all".into());
        }
        o
    }
}

/// One row of the table, as `--json` writes it.
#[derive(Clone, Debug, Serialize)]
struct Row {
    model: String,
    triangles: usize,
    width: u32,
    height: u32,
    ssaa: u32,
    config: Config,
    lights: usize,
    median_ms: f64,
    min_ms: f64,
    max_ms: f64,
    /// Each pass's median GPU time.
    passes: BTreeMap<String, f64>,
}

/// `"800x600"` as (800, 600): `--sweep-size`'s parser.
#[cfg(feature = "cli")]
pub(super) fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let parsed = text
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
    match parsed {
        Some((w, h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(format!(
            "expected WIDTHxHEIGHT with both at least 1, got '{text}'"
        )),
    }
}

pub(super) fn run(args: &BenchArgs, renderer: &Renderer) -> Result<()> {
    let (models, sizes, frames) = if args.quick {
        (vec![PathBuf::from(MODELS[0])], vec![SIZES[0]], 2)
    } else {
        (MODELS.map(PathBuf::from).to_vec(), SIZES.to_vec(), 3)
    };
    let models = args.sweep.sweep_models.clone().unwrap_or(models);
    if let Some(missing) = models.iter().find(|m| !m.is_file()) {
        bail!(
            "{}: model not found (bench --paper needs ../shared/assets/models, or --sweep-models)",
            missing.display()
        );
    }
    let sizes = args.sweep.sweep_size.clone().unwrap_or(sizes);
    let ssaas = args.sweep.sweep_ssaa.clone().unwrap_or_else(|| vec![1, 2]);
    let frames = args.frames.unwrap_or(frames);
    if frames == 0 {
        bail!("--frames: expected at least 1 timed frame, got 0");
    }

    let mut configs = Vec::new();
    for model in &models {
        for &size in &sizes {
            for &ssaa in &ssaas {
                for config in [Config::Paper, Config::Default] {
                    configs.push((model, size, ssaa, config));
                }
            }
        }
    }
    let bar = crate::progress::bar(configs.len() as u64, "");
    let mut rows = Vec::new();
    for (model, (width, height), ssaa, config) in configs {
        bar.set_message(format!(
            "{} {width}x{height} SSAA {ssaa} {}",
            model_name(model),
            config.name()
        ));
        let base = Overrides {
            models: vec![model.clone()],
            width: Some(width),
            height: Some(height),
            ssaa: Some(ssaa),
            ..args.overrides.clone()
        };
        let job = Job::prepare(None, &config.overrides(&base))?;
        let settings = job.settings(Output::Ldr)?;
        let (_, timings) = render_frames(renderer, &job, &settings, WARM_UP_FRAMES + frames)?;
        // `render_frames` returns every frame or an error.
        let timed = &timings[WARM_UP_FRAMES..];
        let mut frame_ms: Vec<f64> = timed.iter().map(|t| t.gpu_total_ms).collect();
        let mut by_pass: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for t in timed {
            for (name, ms) in &t.passes {
                by_pass.entry(name.clone()).or_default().push(*ms);
            }
        }
        rows.push(Row {
            model: model_name(model),
            triangles: job.scene.triangle_count(),
            width,
            height,
            ssaa,
            config,
            lights: job.lights.lights.len(),
            median_ms: median(&mut frame_ms),
            min_ms: frame_ms.iter().copied().fold(f64::INFINITY, f64::min),
            max_ms: frame_ms.iter().copied().fold(0.0, f64::max),
            passes: by_pass
                .into_iter()
                .map(|(name, mut ms)| (name, median(&mut ms)))
                .collect(),
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    renderer.ctx.check_validation()?;

    let device = DeviceInfo::of(&renderer.ctx);
    if args.json {
        println!("{}", serde_json::json!({ "device": device, "rows": rows }));
    } else {
        emit_csv(&csv(&rows), args.csv.as_deref())?;
    }
    if let Some(path) = &args.summary {
        let text = markdown(&device, &rows)?;
        crate::output::write_atomically(path, |tmp| Ok(std::fs::write(tmp, text)?))?;
    }
    Ok(())
}

fn model_name(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

fn csv(rows: &[Row]) -> Vec<String> {
    let mut lines =
        vec!["model,triangles,width,height,ssaa,config,lights,median_ms,min_ms,max_ms".to_owned()];
    lines.extend(rows.iter().map(|r| {
        format!(
            "{},{},{},{},{},{},{},{:.3},{:.3},{:.3}",
            r.model,
            r.triangles,
            r.width,
            r.height,
            r.ssaa,
            r.config.name(),
            r.lights,
            r.median_ms,
            r.min_ms,
            r.max_ms
        )
    }));
    lines
}

/// The paper's frames per second for a model of `triangles` at `width` (a row of its table
/// within 10% of the triangle count), if it has one.
fn paper_fps(triangles: usize, width: u32, ssaa: u32) -> Option<f64> {
    PAPER_FPS
        .iter()
        .find(|(polygons, w, on, _)| {
            (triangles as f64 / f64::from(*polygons) - 1.0).abs() < 0.1
                && *w == width
                && *on == (ssaa > 1)
        })
        .map(|row| row.3)
}

/// The table: one line per model, size and SSAA, both configurations and their ratio.
fn markdown(device: &DeviceInfo, rows: &[Row]) -> Result<String> {
    let mut text = format!(
        "Device: {}\n\n\
         | model | triangles | size | SSAA | lights (paper / default) | paper config ms (fps) | \
         default ms (fps) | default speed-up | paper's 8800 GTS fps |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        device.summary()
    );
    for paper in rows.iter().filter(|r| r.config == Config::Paper) {
        let default = rows
            .iter()
            .find(|r| {
                r.config == Config::Default
                    && (&r.model, r.width, r.height, r.ssaa)
                        == (&paper.model, paper.width, paper.height, paper.ssaa)
            })
            .ok_or_else(|| anyhow!("no default row for {}", paper.model))?;
        let fps = |ms: f64| 1000.0 / ms;
        text +=
            &format!(
            "| {} | {} | {}x{} | {} | {} / {} | {:.0} ({:.2}) | {:.0} ({:.2}) | {:.1}x | {} |\n",
            paper.model,
            paper.triangles,
            paper.width,
            paper.height,
            if paper.ssaa > 1 { format!("{}", paper.ssaa) } else { "off".into() },
            paper.lights,
            default.lights,
            paper.median_ms,
            fps(paper.median_ms),
            default.median_ms,
            fps(default.median_ms),
            paper.median_ms / default.median_ms,
            paper_fps(paper.triangles, paper.width, paper.ssaa)
                .map_or("".into(), |f| format!("{f:.0}")),
        );
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "cli")]
    #[test]
    fn sizes_parse_and_bad_ones_are_named() {
        assert_eq!(parse_size("800x600"), Ok((800, 600)));
        assert!(parse_size("800").unwrap_err().contains("'800'"));
        assert!(parse_size("0x600").is_err());
    }

    #[test]
    fn the_papers_rows_are_found_by_triangle_count() {
        assert_eq!(paper_fps(64_618, 800, 1), Some(22.0));
        assert_eq!(paper_fps(1_033_888, 1280, 2), Some(2.0));
        assert_eq!(paper_fps(124_008, 800, 1), None);
    }
}
