//! Profiling reports of a rendered frame: the Chrome / Perfetto trace (or, to a `.png`, a
//! picture of its timeline), each pass's line in `render --json`, and the notes `--dot` writes
//! into each pass's box. Every report names the device ([`DeviceInfo`]), so numbers from
//! different machines are never mixed up.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use crate::bench::plot::Span;
use crate::vk::{DeviceInfo, FrameTimings, PipelineStatistics};

/// Each executed pass as `render --json` lists it: `{"name","gpu_ms"}`, with `"stats"` (its
/// pipeline statistics) when they were counted.
pub fn passes_json(timings: &FrameTimings) -> Vec<serde_json::Value> {
    timings
        .passes
        .iter()
        .enumerate()
        .map(|(i, (name, ms))| match timings.statistics.get(i) {
            Some(stats) => serde_json::json!({"name": name, "gpu_ms": ms, "stats": stats}),
            None => serde_json::json!({"name": name, "gpu_ms": ms}),
        })
        .collect()
}

/// Pass name -> the lines `--dot` adds to its box: the GPU time, and the statistics when
/// counted.
pub fn dot_notes(timings: &FrameTimings) -> HashMap<String, String> {
    timings
        .passes
        .iter()
        .enumerate()
        .map(|(i, (name, ms))| {
            let mut note = format!("GPU {ms:.3} ms");
            if let Some(s) = timings.statistics.get(i) {
                note += &format!("\n{}", statistics_text(s));
            }
            (name.clone(), note)
        })
        .collect()
}

/// "12k primitives, 36k vertices, 80k fragments" (the counters that are not zero).
fn statistics_text(s: &PipelineStatistics) -> String {
    let count = |n: u64| match n {
        n if n >= 10_000_000 => format!("{}M", n / 1_000_000),
        n if n >= 10_000 => format!("{}k", n / 1000),
        n => n.to_string(),
    };
    let parts: Vec<String> = [
        (s.input_assembly_primitives, "primitives"),
        (s.vertex_shader_invocations, "vertices"),
        (s.clipping_primitives, "clipped primitives out"),
        (s.fragment_shader_invocations, "fragments"),
        (s.compute_shader_invocations, "invocations"),
    ]
    .iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{} {what}", count(*n)))
    .collect();
    parts.join(", ")
}

/// Frames as Chrome trace / Perfetto JSON ("X" events, microseconds from the first thing any
/// frame did): each frame's GPU passes on one track at their own begin and end timestamps,
/// placed on the CPU's clock by its `gpu_clock`; the CPU's scopes on another; a marker where
/// each frame began. `otherData` names the device and says how the GPU clock was placed.
pub fn chrome_trace(frames: &[FrameTimings], device: &DeviceInfo) -> serde_json::Value {
    let us = microseconds_since_start(frames);
    let track = |tid: u32, name: &str| serde_json::json!({"name": "thread_name", "ph": "M", "pid": 1, "tid": tid, "args": {"name": name}});
    let mut events = vec![track(1, "GPU queue"), track(2, "CPU")];
    for (frame, timings) in frames.iter().enumerate() {
        events.push(serde_json::json!({
            "name": format!("frame {frame}"), "cat": "frame", "ph": "i", "s": "p", "pid": 1,
            "tid": 2, "ts": frame_start(timings).map_or(0.0, &us),
        }));
        let gpu_origin_us = timings
            .gpu_clock
            .as_ref()
            .map_or(0.0, |c| us(c.first_timestamp));
        let passes = timings.passes.iter().zip(&timings.pass_start_ms);
        for (i, ((name, ms), start_ms)) in passes.enumerate() {
            let mut event = serde_json::json!({
                "name": name, "cat": "gpu", "ph": "X", "pid": 1, "tid": 1,
                "ts": gpu_origin_us + start_ms * 1e3, "dur": ms * 1e3,
                "args": { "frame": frame },
            });
            if let Some(stats) = timings.statistics.get(i) {
                event["args"]["stats"] = serde_json::json!(stats);
            }
            events.push(event);
        }
        for scope in &timings.cpu_scopes {
            events.push(serde_json::json!({
                "name": scope.name, "cat": "cpu", "ph": "X", "pid": 1, "tid": 2,
                "ts": us(scope.start), "dur": (scope.end - scope.start).as_secs_f64() * 1e6,
                "args": { "frame": frame },
            }));
        }
    }
    let deviation = frames
        .iter()
        .find_map(|t| t.gpu_clock.as_ref())
        .map(|c| c.calibration_deviation_ns);
    let clock = match deviation {
        Some(Some(deviation)) => format!(
            "GPU timestamps placed on the CPU clock with VK_EXT_calibrated_timestamps \
             (max deviation {deviation} ns)"
        ),
        Some(None) => "no calibrated timestamps: each frame's last GPU timestamp is placed \
                       where its fence was found signalled"
            .to_owned(),
        None => "no GPU timestamps".to_owned(),
    };
    let serialised = if device.kind == "cpu" {
        "a CPU device (lavapipe): each timestamp flushes the work before it, so the passes run \
         one after another and their times add up to the frame"
    } else {
        "passes may overlap on the GPU; the timestamps bound each pass's work"
    };
    serde_json::json!({
        "traceEvents": events,
        "displayTimeUnit": "ms",
        "otherData": { "device": device, "gpu_clock": clock, "timestamps": serialised },
    })
}

/// Writes `frames` to `path`: a picture of their timeline if it ends in `.png`, else Chrome
/// trace / Perfetto JSON ([`chrome_trace`]).
pub fn write_trace(path: &Path, frames: &[FrameTimings], device: &DeviceInfo) -> Result<()> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        return crate::bench::plot::write_timeline_png(path, &timeline(frames));
    }
    let json = chrome_trace(frames, device);
    crate::output::write_atomically(path, |tmp| Ok(std::fs::write(tmp, json.to_string())?))
}

/// The same events as [`chrome_trace`] as spans for a picture: the GPU passes (track 0) and
/// the CPU's scopes (track 1), in milliseconds from the first thing any frame did.
fn timeline(frames: &[FrameTimings]) -> Vec<Span> {
    let us = microseconds_since_start(frames);
    let mut spans = Vec::new();
    for timings in frames {
        let gpu_origin_us = timings
            .gpu_clock
            .as_ref()
            .map_or(0.0, |c| us(c.first_timestamp));
        for ((name, ms), start_ms) in timings.passes.iter().zip(&timings.pass_start_ms) {
            spans.push(Span {
                track: 0,
                name: name.clone(),
                start_ms: gpu_origin_us * 1e-3 + start_ms,
                duration_ms: *ms,
            });
        }
        for scope in &timings.cpu_scopes {
            spans.push(Span {
                track: 1,
                name: scope.name.to_owned(),
                start_ms: us(scope.start) * 1e-3,
                duration_ms: (scope.end - scope.start).as_secs_f64() * 1e3,
            });
        }
    }
    spans
}

/// Microseconds from the first thing any of `frames` did (an instant before it, from a clock
/// skew, is negative).
fn microseconds_since_start(frames: &[FrameTimings]) -> impl Fn(Instant) -> f64 {
    let origin = frames.iter().filter_map(frame_start).min();
    move |at: Instant| {
        origin.map_or(0.0, |o| {
            if at >= o {
                (at - o).as_secs_f64() * 1e6
            } else {
                -((o - at).as_secs_f64() * 1e6)
            }
        })
    }
}

/// The first thing a frame did: its first CPU scope, or its first GPU timestamp.
fn frame_start(timings: &FrameTimings) -> Option<Instant> {
    timings
        .cpu_scopes
        .iter()
        .map(|s| s.start)
        .chain(timings.gpu_clock.as_ref().map(|c| c.first_timestamp))
        .min()
}
