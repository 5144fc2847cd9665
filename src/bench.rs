//! `probelight bench`: timed renders of the default scene (or a given one) while one parameter
//! moves: the number of lights, the resolution, the triangle count (models). Prints a table and
//! writes CSV.

use std::path::PathBuf;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};

use probelight::frame::{self, Output};
use probelight::job::{Job, Overrides};
use probelight::renderer::{Renderer, DEFAULT_HDR_FORMAT};
use probelight::vk::ContextOptions;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Scene file; default: the built-in scene.
    scene: Option<PathBuf>,
    #[command(flatten)]
    overrides: Overrides,
    /// Light counts to sweep.
    #[arg(long, value_delimiter = ',', default_value = "4,16,64,256")]
    sweep_lights: Vec<u32>,
    /// Timed frames per configuration (the median is reported).
    #[arg(long, default_value_t = 3)]
    frames: usize,
    /// Write the results as CSV here.
    #[arg(long)]
    csv: Option<PathBuf>,
}

pub fn run(args: BenchArgs, options: ContextOptions) -> Result<()> {
    let renderer = Renderer::new(&options, DEFAULT_HDR_FORMAT)?;
    let bar = ProgressBar::new(args.sweep_lights.len() as u64);
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}")?);
    let mut rows = vec!["lights,width,height,triangles,gpu_ms,wall_ms".to_string()];
    for &lights in &args.sweep_lights {
        bar.set_message(format!("{lights} lights"));
        let mut overrides = args.overrides.clone();
        overrides.lights = Some(lights);
        let job = Job::prepare(args.scene.as_deref(), &overrides)?;
        let settings = job.settings(Output::Hdr)?;
        let mut scene = job.upload(&renderer, &settings)?;
        let mut gpu = Vec::new();
        let mut wall = Vec::new();
        for _ in 0..args.frames.max(1) {
            match frame::render(&renderer, &scene, &settings) {
                Ok(f) => {
                    gpu.push(f.timings.gpu_total_ms);
                    wall.push(f.timings.wall_ms);
                }
                Err(e) => {
                    scene.destroy(&renderer.ctx);
                    return Err(e);
                }
            }
        }
        scene.destroy(&renderer.ctx);
        rows.push(format!(
            "{},{},{},{},{:.3},{:.3}",
            job.lights.lights.len(),
            settings.width,
            settings.height,
            job.scene.triangle_count(),
            median(&mut gpu),
            median(&mut wall)
        ));
        bar.inc(1);
    }
    bar.finish_and_clear();
    for row in &rows {
        println!("{row}");
    }
    if let Some(csv) = &args.csv {
        probelight::output::write_atomically(csv, |tmp| {
            Ok(std::fs::write(tmp, rows.join("\n") + "\n")?)
        })?;
    }
    Ok(())
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}
