//! `probelight bench --limits`: environment maps at the device's limits. The widest map the
//! device can hold (`maxImageDimension2D` wide, 8 texels high) and, without `--quick`, the
//! largest the loader accepts at that width (`env::MAX_PIXELS` texels: 16384 x 4096 on
//! lavapipe, 768 MiB of RGB floats), each with one texel a million times brighter than the
//! rest, lighting the built-in scene: how long loading and light extraction, the upload and
//! the frame take and how much memory they need (the peak resident memory, and the device
//! memory in use after the frame, the scene still uploaded). The image must stay finite and
//! the validation layer silent, else the benchmark fails.

use std::time::Instant;

use anyhow::{bail, Result};

use super::soak::peak_resident_kib;
use super::{emit_csv, BenchArgs};
use crate::env::MAX_PIXELS;
use crate::frame::{self, Output};
use crate::job::{Job, Overrides};
use crate::metrics::{write_exr, Image};
use crate::renderer::Renderer;

pub(super) fn run(args: &BenchArgs, renderer: &Renderer) -> Result<()> {
    let width = renderer.ctx.properties.limits.max_image_dimension2_d;
    let largest = (u64::from(width / 2)).min(MAX_PIXELS / u64::from(width)) as u32;
    let mut cases = vec![("widest map", width, 8)];
    if !args.quick {
        cases.push(("largest map", width, largest));
    }
    let dir = std::env::temp_dir().join(format!("probelight-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut rows = vec![
        "case,width,height,prepare_ms,upload_ms,frame_wall_ms,gpu_ms,peak_resident_mib,\
         device_mib"
            .to_owned(),
    ];
    let result = cases.iter().try_for_each(|&(case, w, h)| {
        let path = dir.join(format!("{}.exr", case.replace(' ', "-")));
        let mut map = Image::filled(w as usize, h as usize, [0.5; 3]);
        let texel = (h as usize / 4) * w as usize + w as usize / 3;
        map.rgb[texel] = [5e5; 3];
        write_exr(&path, &map)?;
        drop(map);
        rows.push(measure(args, renderer, case, &path, (w, h))?);
        std::fs::remove_file(&path)?;
        Ok::<(), anyhow::Error>(())
    });
    std::fs::remove_dir_all(&dir)?;
    result?;
    renderer.ctx.check_validation()?;
    emit_csv(&rows, args.csv.as_deref())
}

/// Loads `path` into the built-in scene (or `--scene`), renders one frame: one CSV row.
fn measure(
    args: &BenchArgs,
    renderer: &Renderer,
    case: &str,
    path: &std::path::Path,
    (w, h): (u32, u32),
) -> Result<String> {
    let start = Instant::now();
    let overrides = Overrides {
        env: Some(path.to_path_buf()),
        ..args.overrides.clone()
    };
    let job = Job::prepare(args.scene.as_deref(), &overrides)?;
    let settings = job.settings(Output::Hdr)?;
    let prepared = start.elapsed();
    let mut scene = job.upload(renderer, &settings)?;
    let uploaded = start.elapsed();
    let rendered = frame::render(renderer, &scene, &settings);
    let device = renderer.ctx.device_memory_in_use();
    scene.destroy(&renderer.ctx);
    let rendered = rendered?;
    let finite = rendered
        .hdr_rgb
        .iter()
        .flatten()
        .all(|v| v.is_finite() && *v >= 0.0);
    // A benchmark that fails: the image must stay finite at the limits.
    if !finite {
        bail!("{case} ({w}x{h}): the frame has non-finite or negative values");
    }
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    Ok(format!(
        "{case},{w},{h},{:.0},{:.0},{:.0},{:.1},{},{}",
        ms(prepared),
        ms(uploaded - prepared),
        rendered.timings.wall_ms,
        rendered.timings.gpu_total_ms,
        peak_resident_kib() / 1024,
        device >> 20,
    ))
}
