//! Frame time against load: one scene, one parameter moved at a time from the scene's own
//! settings (the number of lights, the output width, the model), each for every G-buffer
//! layout asked for.

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::plot::{self, Panel, Series};
use super::{emit_csv, measure, BenchArgs};
use crate::frame::Output;
use crate::job::{Job, Overrides};
use crate::renderer::Renderer;
use plotters::prelude::SeriesLabelPosition;

const CSV_HEADER: &str =
    "sweep,gbuffer,lights,width,height,triangles,gpu_ms,wall_ms,shadow_ms,gbuffer_ms,lighting_ms,coverage_ms";

/// The triangle-count sweep: spot from the repository, the larger models from the shared
/// assets beside it (5.9k, 65k, 124k and 1.03M triangles).
const DEFAULT_MODELS: [&str; 4] = [
    "assets/spot.glb",
    "../shared/assets/models/beast.glb",
    "../shared/assets/models/ogre.glb",
    "../shared/assets/models/beast-x16.glb",
];

/// What one configuration changes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Sweep {
    Lights,
    Width,
    Model,
}

impl Sweep {
    fn name(self) -> &'static str {
        match self {
            Sweep::Lights => "lights",
            Sweep::Width => "width",
            Sweep::Model => "model",
        }
    }
}

struct Row {
    sweep: Sweep,
    gbuffer: String,
    lights: usize,
    width: u32,
    height: u32,
    triangles: usize,
    gpu_ms: f64,
    wall_ms: f64,
    /// Shadow maps, G-buffer, light batches: see [`super::Stage`].
    stage_ms: [f64; 4],
}

pub fn run(args: &BenchArgs, renderer: &Renderer) -> Result<()> {
    let base = Job::prepare(args.scene.as_deref(), &args.overrides)?;
    let render = &base.scene.file.render;
    let aspect = render.height as f64 / render.width as f64;
    let (lights, widths, models, frames) = if args.quick {
        (
            vec![4, 16, 64],
            vec![128, 256],
            vec![PathBuf::from(DEFAULT_MODELS[0])],
            1,
        )
    } else {
        (
            vec![4, 16, 64, 256, 1024],
            vec![128, 256, 512, 1024],
            DEFAULT_MODELS.map(PathBuf::from).to_vec(),
            3,
        )
    };
    let lights = args.sweep.sweep_lights.clone().unwrap_or(lights);
    let widths = args.sweep.sweep_width.clone().unwrap_or(widths);
    let models: Vec<PathBuf> = args
        .sweep
        .sweep_models
        .clone()
        .unwrap_or(models)
        .into_iter()
        .filter(|m| {
            let present = m.is_file();
            if !present {
                log::warn!(
                    "{}: not found; left out of the triangle-count sweep",
                    m.display()
                );
            }
            present
        })
        .collect();
    let frames = args.frames.unwrap_or(frames);

    // Every configuration as the overrides that make it.
    let mut configs: Vec<(Sweep, Overrides)> = Vec::new();
    for gbuffer in &args.sweep.sweep_gbuffer {
        let with_layout = Overrides {
            gbuffer: Some(gbuffer.clone()),
            ..args.overrides.clone()
        };
        for &n in &lights {
            configs.push((
                Sweep::Lights,
                Overrides {
                    lights: Some(n),
                    ..with_layout.clone()
                },
            ));
        }
        for &w in &widths {
            let height = ((w as f64 * aspect).round() as u32).max(1);
            configs.push((
                Sweep::Width,
                Overrides {
                    width: Some(w),
                    height: Some(height),
                    ..with_layout.clone()
                },
            ));
        }
        for model in &models {
            configs.push((
                Sweep::Model,
                Overrides {
                    models: vec![model.clone()],
                    ..with_layout.clone()
                },
            ));
        }
    }

    let bar = crate::progress::bar((configs.len()) as u64, "");
    let mut rows = Vec::new();
    for (sweep, overrides) in &configs {
        bar.set_message(describe(*sweep, overrides));
        let job = Job::prepare(args.scene.as_deref(), overrides)?;
        let settings = job.settings(Output::Hdr)?;
        let measured = measure(renderer, &job, &settings, frames)?;
        rows.push(Row {
            sweep: *sweep,
            gbuffer: job.scene.file.render.gbuffer.clone(),
            lights: job.lights.lights.len(),
            width: settings.width,
            height: settings.height,
            triangles: job.scene.triangle_count(),
            gpu_ms: measured.gpu_ms,
            wall_ms: measured.wall_ms,
            stage_ms: measured.stage_ms,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();

    let mut csv = vec![CSV_HEADER.to_owned()];
    csv.extend(rows.iter().map(|r| {
        let [shadow, gbuffer, lighting, coverage] = r.stage_ms;
        format!(
            "{},{},{},{},{},{},{:.3},{:.3},{shadow:.3},{gbuffer:.3},{lighting:.3},{coverage:.3}",
            r.sweep.name(),
            r.gbuffer,
            r.lights,
            r.width,
            r.height,
            r.triangles,
            r.gpu_ms,
            r.wall_ms
        )
    }));
    emit_csv(&csv, args.csv.as_deref())?;
    if let Some(path) = &args.plot {
        plot_rows(path, &rows, &args.sweep.sweep_gbuffer)?;
    }
    Ok(())
}

fn describe(sweep: Sweep, o: &Overrides) -> String {
    let layout = o.gbuffer.as_deref().unwrap_or("lean");
    match sweep {
        Sweep::Lights => format!("{layout}: {} lights", o.lights.unwrap_or_default()),
        Sweep::Width => format!("{layout}: {} px wide", o.width.unwrap_or_default()),
        Sweep::Model => format!(
            "{layout}: {}",
            o.models
                .first()
                .map_or(String::new(), |m| m.display().to_string())
        ),
    }
}

/// GPU time against lights, pixels and triangles (the frame for each layout, and the stages
/// of the first layout's frame), and the G-buffer pass alone against pixels for each layout.
fn plot_rows(path: &Path, rows: &[Row], layouts: &[String]) -> Result<()> {
    type Y = fn(&Row) -> f64;
    let frame: Y = |r| r.gpu_ms;
    let stages: [(&str, Y); 4] = [
        ("shadow maps", |r| r.stage_ms[0]),
        ("G-buffer pass", |r| r.stage_ms[1]),
        ("light batches", |r| r.stage_ms[2]),
        ("outline coverage", |r| r.stage_ms[3]),
    ];
    let curve = |sweep: Sweep, x: Y, y: Y, layout: &str, label: String| Series {
        label,
        points: rows
            .iter()
            .filter(|r| r.sweep == sweep && r.gbuffer == layout)
            .map(|r| (x(r), y(r)))
            .collect(),
    };
    let load_panel = |sweep: Sweep, title: &str, x_label: &str, x: Y| {
        let mut series: Vec<Series> = layouts
            .iter()
            .map(|layout| curve(sweep, x, frame, layout, format!("frame, {layout} G-buffer")))
            .collect();
        if let Some(first) = layouts.first() {
            series.extend(
                stages
                    .iter()
                    .map(|&(name, y)| curve(sweep, x, y, first, format!("{name}, {first}"))),
            );
        }
        Panel {
            title: title.to_owned(),
            x_label: x_label.to_owned(),
            y_label: "GPU time (ms)".to_owned(),
            series,
            guide: None,
            // Time grows with load: the upper left stays empty.
            legend: SeriesLabelPosition::UpperLeft,
        }
    };
    let pixels: Y = |r| f64::from(r.width * r.height);
    let gbuffer_pass = Panel {
        title: "G-buffer pass against resolution".to_owned(),
        x_label: "pixels".to_owned(),
        y_label: "GPU time (ms)".to_owned(),
        series: layouts
            .iter()
            .map(|layout| {
                curve(
                    Sweep::Width,
                    pixels,
                    stages[1].1,
                    layout,
                    format!("{layout} G-buffer"),
                )
            })
            .collect(),
        guide: None,
        legend: SeriesLabelPosition::UpperLeft,
    };
    let panels = [
        load_panel(Sweep::Lights, "Frame time against lights", "lights", |r| {
            r.lights as f64
        }),
        load_panel(
            Sweep::Width,
            "Frame time against resolution",
            "pixels",
            pixels,
        ),
        load_panel(
            Sweep::Model,
            "Frame time against triangles",
            "triangles",
            |r| r.triangles as f64,
        ),
        gbuffer_pass,
    ];
    plot::write_png(path, &panels, 2)
}
