//! Run time against error: each reference scene of `tests/reference/` rendered at every light
//! count of the sweep, once per setting (a light method, and for median cut a batch size,
//! shadow resolution or SSAA factor other than the scene's), and compared with its Mitsuba
//! ground truth. Writes one CSV row per render, a log-log plot of error against frame time per
//! scene, and a summary: the fastest setting that reaches relMSE 0.01, how the error falls
//! with N, and (given Mitsuba's own time against error) how long Mitsuba takes to reach the
//! same error on the same machine.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context as _, Result};

mod csv;
mod setting;
mod summary;

use csv::{csv_row, read_accuracy_csv, CSV_HEADER};
pub(super) use setting::Setting;
use summary::{read_mitsuba_csv, summary, MitsubaPoint};

use super::plot::{self, Panel, Series};
use super::{emit_csv, measure, BenchArgs};
use crate::accumulate::{render_accumulated, Frames, RENDER_FRAMES};
use crate::env::{LightPosition, Method};
use crate::frame::{Output, ShadowFilter};
use crate::job::{Job, Overrides};
use crate::metrics::{compare, read_exr, Comparison, Image};
use crate::renderer::Renderer;
use plotters::prelude::SeriesLabelPosition;

/// The errors the summary asks each scene to reach (issue: time to 0.01 and to 0.003).
const TARGETS: [f64; 2] = [0.01, 0.003];
/// The method whose batch size, shadow resolution and SSAA are swept.
const VARIED_METHOD: Method = Method::MedianCut;
pub(super) const REFERENCE_DIR: &str = "tests/reference";
const FULL_LIGHTS: [u32; 9] = [4, 8, 16, 32, 64, 128, 256, 512, 1024];
const QUICK_LIGHTS: [u32; 2] = [16, 64];

/// One render of the sweep.
pub(super) struct Row {
    pub(super) scene: String,
    pub(super) setting: Setting,
    pub(super) lights_requested: u32,
    pub(super) lights: usize,
    pub(super) batch: u32,
    pub(super) shadow_res: u32,
    pub(super) ssaa: u32,
    pub(super) shadow_maps: u32,
    pub(super) accumulate: u32,
    pub(super) triangles: usize,
    pub(super) gpu_ms: f64,
    pub(super) wall_ms: f64,
    pub(super) error: Comparison,
}

/// What the sweep covers.
struct Plan {
    scenes: Vec<PathBuf>,
    lights: Vec<u32>,
    settings: Vec<Setting>,
    frames: usize,
}

impl Plan {
    fn from_args(args: &BenchArgs) -> Result<Plan> {
        let methods = match &args.sweep.methods {
            Some(names) => names
                .iter()
                .map(|n| n.parse().map_err(|e| anyhow!("--methods: {e}")))
                .collect::<Result<Vec<Method>>>()?,
            None => Method::ALL.to_vec(),
        };
        let lights = if args.quick {
            QUICK_LIGHTS.to_vec()
        } else {
            FULL_LIGHTS.to_vec()
        };
        // Median cut's variants: none in the quick sweep or when asked for the methods only.
        let (batches, shadow_res, ssaa) = if args.quick || args.sweep.methods_only {
            (vec![], vec![], vec![])
        } else {
            (vec![4], vec![256, 2048], vec![2])
        };
        let mut settings: Vec<Setting> = methods.iter().map(|&m| Setting::of(m)).collect();
        let varied = || Setting::of(VARIED_METHOD);
        settings.extend(
            args.sweep
                .sweep_batch
                .clone()
                .unwrap_or(batches)
                .into_iter()
                .map(|b| Setting {
                    batch: Some(b),
                    ..varied()
                }),
        );
        settings.extend(
            args.sweep
                .sweep_shadow_res
                .clone()
                .unwrap_or(shadow_res)
                .into_iter()
                .map(|r| Setting {
                    shadow_res: Some(r),
                    ..varied()
                }),
        );
        settings.extend(
            args.sweep
                .sweep_ssaa
                .clone()
                .unwrap_or(ssaa)
                .into_iter()
                .map(|s| Setting {
                    ssaa: Some(s),
                    ..varied()
                }),
        );
        for label in args.sweep.sweep_settings.iter().flatten() {
            let method = label.split(',').next().unwrap_or_default().trim();
            let method: Method = method
                .parse()
                .map_err(|e| anyhow!("--sweep-settings '{label}': {e}"))?;
            let setting = Setting::from_label(label.trim(), method)
                .map_err(|e| anyhow!("--sweep-settings: {e}"))?;
            if !settings.contains(&setting) {
                settings.push(setting);
            }
        }
        let scenes = match &args.sweep.scenes {
            Some(scenes) => scenes.clone(),
            None => reference_scenes(Path::new(REFERENCE_DIR))?,
        };
        Ok(Plan {
            scenes,
            lights: args.sweep.sweep_lights.clone().unwrap_or(lights),
            settings,
            frames: args.frames.unwrap_or(1),
        })
    }
}

/// Every `NAME.toml` in `dir` with a `NAME.exr` beside it, sorted.
pub(super) fn reference_scenes(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).with_context(|| {
        format!(
            "{}: cannot list the reference scenes (run from the repository root or pass --scenes)",
            dir.display()
        )
    })?;
    let mut scenes = Vec::new();
    for entry in entries {
        let path = entry
            .with_context(|| format!("{}: cannot list", dir.display()))?
            .path();
        if path.extension().is_some_and(|e| e == "toml") && path.with_extension("exr").is_file() {
            scenes.push(path);
        }
    }
    scenes.sort();
    Ok(scenes)
}

/// A reference scene, loaded once; each configuration only re-extracts its lights.
pub(super) struct Reference {
    pub(super) name: String,
    pub(super) job: Job,
    pub(super) image: Image,
}

/// Loads reference `scene` with the command line's `overrides` (its switches, such as
/// `--no-reflection` or `--no-coverage`; the sweep sets the lights and the configuration).
pub(super) fn load_reference(scene: &Path, overrides: &Overrides) -> Result<Reference> {
    let name = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .ok_or_else(|| anyhow!("{}: not a scene file", scene.display()))?;
    let job = Job::prepare(Some(scene), overrides)?;
    let image = read_exr(scene.with_extension("exr"))?;
    Ok(Reference { name, job, image })
}

/// Refuses the overrides a comparison with the references cannot take: their size, their
/// map and their models.
pub(super) fn check_reference_overrides(overrides: &Overrides) -> Result<()> {
    if overrides.width.is_some() || overrides.height.is_some() {
        bail!("--width/--height: the references are compared at their own size; leave them out");
    }
    if overrides.env.is_some() || !overrides.models.is_empty() {
        bail!("--env/--model: the references are compared with their own scenes; leave them out");
    }
    Ok(())
}

pub fn run(args: &BenchArgs, renderer: &Renderer) -> Result<()> {
    check_reference_overrides(&args.overrides)?;
    let plan = Plan::from_args(args)?;
    // Read first, so that a bad file stops the run before the sweep.
    let mitsuba = args
        .sweep
        .mitsuba_csv
        .as_deref()
        .map(read_mitsuba_csv)
        .transpose()?;
    let mut references = Vec::new();
    for scene in &plan.scenes {
        match load_reference(scene, &args.overrides) {
            Ok(reference) => references.push(reference),
            // The maps and most models live in ../shared/assets, which may be absent.
            Err(e) => log::warn!("skipping {}: {}", scene.display(), crate::error_line(&e)),
        }
    }
    if references.is_empty() {
        bail!("no reference scene could be loaded (see the warnings above)");
    }

    let bar = crate::progress::bar(
        (references.len() * plan.settings.len() * plan.lights.len()) as u64,
        "",
    );
    let mut rows = Vec::new();
    let mut left_out = Vec::new();
    for reference in &mut references {
        for setting in &plan.settings {
            for &n in &plan.lights {
                bar.set_message(format!(
                    "{}: {}, {n} lights",
                    reference.name,
                    setting.label()
                ));
                // A configuration the device cannot hold (lavapipe has a 2 GiB heap: 1024
                // shadow maps of 1024^2 do not fit) is left out; the rest of the sweep goes on.
                match render_one(renderer, reference, setting, n, plan.frames) {
                    Ok(row) => rows.push(row),
                    Err(e) => {
                        let what = format!("{}: {}, {n} lights", reference.name, setting.label());
                        bar.suspend(|| log::warn!("left out {what}: {}", crate::error_line(&e)));
                        left_out.push(what);
                    }
                }
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    if !left_out.is_empty() {
        eprintln!(
            "{} configuration(s) left out (see the warnings): {}",
            left_out.len(),
            left_out.join("; ")
        );
    }

    let mut csv = vec![CSV_HEADER.to_owned()];
    csv.extend(rows.iter().map(csv_row));
    emit_csv(&csv, args.csv.as_deref())?;
    report(args, &rows, mitsuba.as_deref())
}

/// `--replot FILE.csv`: the plots and summary of an earlier sweep, from its CSV, without
/// rendering.
pub fn replot(args: &BenchArgs, csv: &Path) -> Result<()> {
    let mitsuba = args
        .sweep
        .mitsuba_csv
        .as_deref()
        .map(read_mitsuba_csv)
        .transpose()?;
    report(args, &read_accuracy_csv(csv)?, mitsuba.as_deref())
}

/// Writes the plots (`--plot`) and prints and writes the summary (`--summary`) of `rows`.
fn report(args: &BenchArgs, rows: &[Row], mitsuba: Option<&[MitsubaPoint]>) -> Result<()> {
    let mut scenes: Vec<&str> = Vec::new();
    for row in rows {
        if !scenes.contains(&row.scene.as_str()) {
            scenes.push(&row.scene);
        }
    }
    if let Some(path) = &args.plot {
        write_plots(path, &scenes, rows, mitsuba)?;
    }
    let summary = summary(&scenes, rows, mitsuba);
    eprintln!("{summary}");
    if let Some(path) = &args.summary {
        crate::output::write_atomically(path, |tmp| Ok(std::fs::write(tmp, &summary)?))?;
    }
    Ok(())
}

/// Renders `reference` with `n` lights placed by `setting` and compares it with its reference.
pub(super) fn render_one(
    renderer: &Renderer,
    reference: &mut Reference,
    setting: &Setting,
    n: u32,
    frames: usize,
) -> Result<Row> {
    let job = &mut reference.job;
    let (map, centroid) = (&job.environment, LightPosition::Centroid);
    job.lights = job.extract_lights(map, n as usize, setting.method, centroid);
    job.scene.file.render.lights = n;
    job.method = setting.method;
    let mut settings = job.settings(Output::Hdr)?;
    let lights = job.lights.lights.len();
    settings.batch = setting
        .batch
        .map_or(lights as u32, |b| b.min(lights as u32))
        .max(1);
    settings.shadow_resolution = setting.shadow_res.unwrap_or(settings.shadow_resolution);
    settings.ssaa = setting.ssaa.unwrap_or(settings.ssaa);
    if let Some(maps) = setting.shadow_maps {
        settings.shadow_maps = maps.min(lights as u32).max(1);
    }
    if setting.moments {
        settings.shadow_filter = ShadowFilter::Moments;
    }
    if setting.no_culling {
        settings.shadow_culling = false;
    }
    let accumulated = match (setting.accumulate, setting.converged) {
        (k, true) => Some(Frames::UntilConverged(k.unwrap_or(RENDER_FRAMES.at_most()))),
        (Some(k), false) if k > 1 => Some(Frames::Exactly(k)),
        _ => None,
    };
    let (frame, gpu_ms, wall_ms, accumulate) = match accumulated {
        Some(frames_asked) => {
            // The time to the image: every accumulated frame counts, each warm (`measure`).
            let accumulated =
                render_accumulated(renderer, job, &settings, (frames_asked, true), |_| {})?;
            let frame = accumulated.mean;
            let (gpu, wall) = (frame.timings.gpu_total_ms, frame.timings.wall_ms);
            (frame, gpu, wall, accumulated.frames.len() as u32)
        }
        None => {
            let measured = measure(renderer, job, &settings, frames)?;
            (measured.frame, measured.gpu_ms, measured.wall_ms, 1)
        }
    };
    let image = Image {
        width: frame.width as usize,
        height: frame.height as usize,
        rgb: frame.hdr_rgb,
    };
    let error = compare(&image, &reference.image, settings.exposure)
        .with_context(|| format!("{}: comparing with the reference", reference.name))?;
    Ok(Row {
        scene: reference.name.clone(),
        setting: setting.clone(),
        lights_requested: n,
        lights,
        batch: settings.batch,
        shadow_res: settings.shadow_resolution,
        ssaa: settings.ssaa,
        shadow_maps: settings.shadow_maps,
        accumulate,
        triangles: job.scene.triangle_count(),
        gpu_ms,
        wall_ms,
        error,
    })
}

/// `PATH`: error against time per scene, one curve per method (the scene's other settings)
/// and Mitsuba's when measured; `PATH-settings.png`: the same for median cut's batch sizes,
/// shadow resolutions and SSAA.
fn write_plots(
    path: &Path,
    scenes: &[&str],
    rows: &[Row],
    mitsuba: Option<&[MitsubaPoint]>,
) -> Result<()> {
    let panels = |keep: &dyn Fn(&Setting) -> bool| -> Vec<Panel> {
        scenes
            .iter()
            .map(|&scene| {
                let mine: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.scene == scene && keep(&r.setting))
                    .collect();
                let mut settings: Vec<&Setting> = Vec::new();
                for row in &mine {
                    if !settings.contains(&&row.setting) {
                        settings.push(&row.setting);
                    }
                }
                Panel {
                    title: scene.to_owned(),
                    x_label: "frame time (ms): GPU on lavapipe; Mitsuba: render".to_owned(),
                    y_label: "relMSE".to_owned(),
                    series: settings
                        .into_iter()
                        .map(|s| Series {
                            label: s.label(),
                            points: mine
                                .iter()
                                .filter(|r| &r.setting == s)
                                .map(|r| (r.gpu_ms, r.error.rel_mse))
                                .collect(),
                        })
                        .collect(),
                    guide: Some((TARGETS[0], format!("relMSE {}", TARGETS[0]))),
                    // Error falls as time grows: the lower left stays empty.
                    legend: SeriesLabelPosition::LowerLeft,
                }
            })
            .collect()
    };
    let mut methods = panels(&Setting::is_plain);
    if let Some(points) = mitsuba {
        for (panel, &scene) in methods.iter_mut().zip(scenes) {
            panel.series.push(Series {
                label: "Mitsuba 3 (CPU, spp swept)".to_owned(),
                points: points
                    .iter()
                    .filter(|p| p.scene == scene)
                    .map(|p| (p.seconds * 1e3, p.rel_mse))
                    .collect(),
            });
        }
    }
    plot::write_png(path, &methods, 3)?;
    let has_variations = rows.iter().any(|r| !r.setting.is_plain());
    if has_variations {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let settings_path = path.with_file_name(format!("{stem}-settings.png"));
        let median_cut = |s: &Setting| s.method == VARIED_METHOD;
        plot::write_png(&settings_path, &panels(&median_cut), 3)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_name_what_differs() {
        assert_eq!(Setting::of(Method::Uniform).label(), "uniform");
        let s = Setting {
            shadow_res: Some(256),
            ..Setting::of(Method::MedianCut)
        };
        assert_eq!(s.label(), "median-cut, shadow 256");
        assert!(!s.is_plain());
        let converged = Setting {
            converged: true,
            ..Setting::of(Method::MedianCut)
        };
        assert_eq!(converged.label(), "median-cut, converged");
        let label = "median-cut, SSAA 2, accumulate 16, converged";
        let parsed = Setting::from_label(label, Method::MedianCut).unwrap();
        assert!(parsed.converged && parsed.accumulate == Some(16));
        assert_eq!(parsed.label(), label);
    }
}
