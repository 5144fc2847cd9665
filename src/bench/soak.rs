//! `probelight bench --soak`: many headless frames in one process, watching memory. Each frame
//! is declared, compiled, executed and read back from scratch (its transient images made and
//! freed), and every tenth frame uploads the scene again, so a leak in either shows up as
//! growth: the host's resident memory (`VmRSS`) and the device memory allocated after each
//! frame, as CSV, then a summary line. The validation layer must stay silent throughout.

use anyhow::{bail, Result};

use super::{emit_csv, BenchArgs};
use crate::frame::{self, Output};
use crate::job::Job;
use crate::renderer::Renderer;

/// Frames between two uploads of the scene.
const UPLOAD_EVERY: usize = 10;

/// This process's resident memory in KiB (Linux `/proc`); 0 where it cannot be read.
pub fn resident_kib() -> u64 {
    process_status_kib("VmRSS:")
}

/// The most resident memory this process has had, in KiB; 0 where it cannot be read.
pub fn peak_resident_kib() -> u64 {
    process_status_kib("VmHWM:")
}

fn process_status_kib(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| {
            status
                .lines()
                .find_map(|l| l.strip_prefix(field))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(0)
}

pub(super) fn run(args: &BenchArgs, renderer: &Renderer) -> Result<()> {
    let frames = args.frames.unwrap_or(if args.quick { 20 } else { 200 });
    if frames == 0 {
        bail!("--frames: expected at least 1 frame, got 0");
    }
    let job = Job::prepare(args.scene.as_deref(), &args.overrides)?;
    let settings = job.settings(Output::Ldr)?;
    let ctx = &renderer.ctx;
    let bar = crate::progress::bar(frames as u64, "soak");
    let mut rows = vec!["frame,resident_kib,device_bytes,gpu_ms".to_owned()];
    let mut samples = Vec::new();
    let mut scene = job.upload(renderer, &settings)?;
    for i in 0..frames {
        if i > 0 && i % UPLOAD_EVERY == 0 {
            scene.destroy(ctx);
            scene = job.upload(renderer, &settings)?;
        }
        let rendered = frame::render(renderer, &scene, &settings);
        let rendered = match rendered {
            Ok(f) => f,
            Err(e) => {
                scene.destroy(ctx);
                return Err(e);
            }
        };
        let sample = (resident_kib(), ctx.device_memory_in_use());
        rows.push(format!(
            "{i},{},{},{:.3}",
            sample.0, sample.1, rendered.timings.gpu_total_ms
        ));
        samples.push(sample);
        bar.inc(1);
    }
    scene.destroy(ctx);
    bar.finish_and_clear();
    ctx.check_validation()?;
    emit_csv(&rows, args.csv.as_deref())?;
    let tenth = (frames / 10).max(1);
    let median = |part: &[(u64, u64)]| {
        let mut kib: Vec<u64> = part.iter().map(|s| s.0).collect();
        kib.sort_unstable();
        kib[kib.len() / 2]
    };
    let (device_min, device_max) = samples
        .iter()
        .fold((u64::MAX, 0), |(lo, hi), s| (lo.min(s.1), hi.max(s.1)));
    eprintln!(
        "soak: {frames} frames; resident memory {} MiB (median of the first tenth) -> {} MiB \
         (the last tenth); device memory after each frame {}..{} bytes",
        median(&samples[..tenth]) / 1024,
        median(&samples[samples.len() - tenth..]) / 1024,
        device_min,
        device_max
    );
    Ok(())
}
