//! The accuracy sweep's Markdown summary, and Mitsuba's time against error to compare with.

use std::fmt::Write as _;
use std::path::Path;

use crate::env::Method;
use anyhow::{anyhow, bail, Context as _, Result};

use super::{Row, Setting, TARGETS, VARIED_METHOD};

/// One measurement of Mitsuba: `spp` samples per pixel took `seconds` and reached `rel_mse`.
pub struct MitsubaPoint {
    pub scene: String,
    pub spp: u32,
    pub seconds: f64,
    pub rel_mse: f64,
}

/// Reads the CSV of `tools/mitsuba_time_to_error.py`: `scene,spp,seconds,rel_mse` (a header,
/// then one line per render; the scene is the file stem).
pub fn read_mitsuba_csv(path: &Path) -> Result<Vec<MitsubaPoint>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, header)) if header.trim() == "scene,spp,seconds,rel_mse" => {}
        _ => bail!(
            "{}: expected the header 'scene,spp,seconds,rel_mse'",
            path.display()
        ),
    }
    lines
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(index, line)| {
            let bad = || {
                anyhow!(
                    "{}:{}: expected scene,spp,seconds,rel_mse, got '{line}'",
                    path.display(),
                    index + 1
                )
            };
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let [scene, spp, seconds, rel_mse] = fields[..] else {
                return Err(bad());
            };
            let point = MitsubaPoint {
                scene: scene.to_owned(),
                spp: spp.parse().map_err(|_| bad())?,
                seconds: seconds.parse().map_err(|_| bad())?,
                rel_mse: rel_mse.parse().map_err(|_| bad())?,
            };
            if !(point.seconds > 0.0 && point.rel_mse > 0.0) {
                return Err(bad());
            }
            Ok(point)
        })
        .collect()
}

/// The time Mitsuba needs to reach `target`: interpolated log-log between the two samples
/// that bracket it (relMSE falls about as 1/spp). `Err` holds what can be said instead.
fn mitsuba_time_to(points: &[&MitsubaPoint], target: f64) -> Result<f64, String> {
    let mut sorted: Vec<&&MitsubaPoint> = points.iter().collect();
    sorted.sort_by_key(|p| p.spp);
    let (first, last) = match (sorted.first(), sorted.last()) {
        (Some(f), Some(l)) => (f, l),
        _ => return Err("not measured".to_owned()),
    };
    if first.rel_mse <= target {
        return Err(format!("< {:.2} s ({} spp)", first.seconds, first.spp));
    }
    for pair in sorted.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if a.rel_mse > target && b.rel_mse <= target {
            let t = (target.ln() - a.rel_mse.ln()) / (b.rel_mse.ln() - a.rel_mse.ln());
            return Ok((a.seconds.ln() + t * (b.seconds.ln() - a.seconds.ln())).exp());
        }
    }
    Err(format!("> {:.2} s ({} spp)", last.seconds, last.spp))
}

/// Least-squares slope k of ln(relMSE) against ln(N): the error falls as N^k.
fn error_slope(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let n = logs.len() as f64;
    if logs.len() < 2 {
        return None;
    }
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / n,
        logs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The Markdown summary: per scene and target error the fastest configuration that reaches
/// it, Mitsuba's time to the same target and the ratio; the slopes of error against N; then
/// median cut's error at each N.
pub fn summary(scenes: &[&str], rows: &[Row], mitsuba: Option<&[MitsubaPoint]>) -> String {
    let mut md = String::new();
    let mut methods: Vec<Method> = Vec::new();
    let mut lights: Vec<u32> = Vec::new();
    for row in rows {
        if row.setting.is_plain() && !methods.contains(&row.setting.method) {
            methods.push(row.setting.method);
        }
        if !lights.contains(&row.lights_requested) {
            lights.push(row.lights_requested);
        }
    }
    lights.sort_unstable();
    writeln!(md, "Time to a given error: per scene and target, the fastest configuration of the sweep whose relMSE reaches the target, and the time Mitsuba needs to reach the same target. Times: GPU time on this machine's lavapipe (median over frames; with accumulation, the sum over the accumulated frames).\n").ok();
    write!(
        md,
        "| scene | target | fastest configuration | lights | shadow maps | time (ms) | relMSE |"
    )
    .ok();
    if mitsuba.is_some() {
        write!(
            md,
            " Mitsuba to the target (s) | Mitsuba time / renderer time |"
        )
        .ok();
    }
    writeln!(md).ok();
    let columns = 7 + if mitsuba.is_some() { 2 } else { 0 };
    writeln!(md, "|{}", "---|".repeat(columns)).ok();
    for &scene in scenes {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.scene == scene).collect();
        let best = mine
            .iter()
            .min_by(|a, b| a.error.rel_mse.total_cmp(&b.error.rel_mse));
        for target in TARGETS {
            let fastest = mine
                .iter()
                .filter(|r| r.error.rel_mse <= target)
                .min_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
            match (fastest, best) {
                (Some(r), _) => write!(
                    md,
                    "| `{scene}` | {target} | {} | {} | {} | {:.1} | {:.4} |",
                    r.setting.label(),
                    r.lights,
                    r.shadow_maps.min(r.lights as u32),
                    r.gpu_ms,
                    r.error.rel_mse
                ),
                (None, Some(b)) => write!(
                    md,
                    "| `{scene}` | {target} | none (best: {}, {} lights, relMSE {:.4}) | | | | |",
                    b.setting.label(),
                    b.lights,
                    b.error.rel_mse
                ),
                (None, None) => write!(md, "| `{scene}` | {target} | not rendered | | | | |"),
            }
            .ok();
            if let Some(points) = mitsuba {
                let points: Vec<&MitsubaPoint> =
                    points.iter().filter(|p| p.scene == scene).collect();
                match (mitsuba_time_to(&points, target), fastest) {
                    (Ok(seconds), Some(r)) => {
                        write!(md, " {seconds:.3} | {:.2} |", seconds / (r.gpu_ms / 1e3))
                    }
                    (Ok(seconds), None) => write!(md, " {seconds:.3} | |"),
                    (Err(text), _) => write!(md, " {text} | |"),
                }
                .ok();
            }
            writeln!(md).ok();
        }
    }

    let slopes_header: Vec<String> = methods.iter().map(|m| format!("k ({m})")).collect();
    writeln!(
        md,
        "\nHow the error falls with N (relMSE ~ N^k, least squares over the sweep, each method with the scene's other settings):\n"
    )
    .ok();
    writeln!(md, "| scene | {} |", slopes_header.join(" | ")).ok();
    writeln!(md, "|---|{}", "---|".repeat(methods.len())).ok();
    for &scene in scenes {
        write!(md, "| `{scene}` |").ok();
        for &method in &methods {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.scene == scene && r.setting == Setting::of(method))
                .map(|r| (r.lights as f64, r.error.rel_mse))
                .collect();
            match error_slope(&points) {
                Some(k) => write!(md, " {k:+.2} |"),
                None => write!(md, " |"),
            }
            .ok();
        }
        writeln!(md).ok();
    }

    let plain = Setting::of(VARIED_METHOD);
    writeln!(
        md,
        "\nrelMSE of {} (the scene's other settings) against N:\n",
        plain.label()
    )
    .ok();
    writeln!(
        md,
        "| scene | {} |",
        lights
            .iter()
            .map(|n| format!("N = {n}"))
            .collect::<Vec<_>>()
            .join(" | ")
    )
    .ok();
    writeln!(md, "|---|{}", "---|".repeat(lights.len())).ok();
    for &scene in scenes {
        write!(md, "| `{}` |", scene).ok();
        for &n in &lights {
            match rows
                .iter()
                .find(|r| r.scene == scene && r.setting == plain && r.lights_requested == n)
            {
                Some(r) => write!(md, " {:.4} |", r.error.rel_mse),
                None => write!(md, " |"),
            }
            .ok();
        }
        writeln!(md).ok();
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(spp: u32, seconds: f64, rel_mse: f64) -> MitsubaPoint {
        MitsubaPoint {
            scene: "s".into(),
            spp,
            seconds,
            rel_mse,
        }
    }

    #[test]
    fn mitsuba_time_interpolates_log_log() {
        let points = [point(1, 1.0, 0.1), point(4, 4.0, 0.025)];
        let refs: Vec<&MitsubaPoint> = points.iter().collect();
        let t = mitsuba_time_to(&refs, 0.05).unwrap();
        assert!((t - 2.0).abs() < 1e-9, "{t}");
        assert!(mitsuba_time_to(&refs, 0.2).unwrap_err().starts_with('<'));
        assert!(mitsuba_time_to(&refs, 0.001).unwrap_err().starts_with('>'));
    }

    #[test]
    fn slope_of_a_power_law() {
        let points: Vec<(f64, f64)> = [4.0, 16.0, 64.0]
            .iter()
            .map(|&n: &f64| (n, 0.5 * n.powf(-0.75)))
            .collect();
        assert!((error_slope(&points).unwrap() + 0.75).abs() < 1e-9);
        assert_eq!(error_slope(&points[..1]), None);
    }
}
