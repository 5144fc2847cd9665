//! The sweep's CSV: one row per render, written as it goes and read back by `--replot`
//! (also sweeps from before shared shadow maps, with the old header).

use anyhow::{anyhow, bail, Context as _, Result};
use std::path::Path;

use super::{Row, Setting};
use crate::env::Method;
use crate::metrics::Comparison;

pub(super) const CSV_HEADER: &str = "scene,setting,method,lights_requested,lights,batch,shadow_res,ssaa,triangles,gpu_ms,wall_ms,rel_mse,rmse,flip,shadow_maps,accumulate";
/// The header of sweeps from before shared shadow maps and accumulation (every light its own
/// map, one frame), still read by `--replot`.
const CSV_HEADER_V1: &str = "scene,setting,method,lights_requested,lights,batch,shadow_res,ssaa,triangles,gpu_ms,wall_ms,rel_mse,rmse,flip";

pub(super) fn csv_row(r: &Row) -> String {
    format!(
        "{},\"{}\",{},{},{},{},{},{},{},{:.3},{:.3},{:.6e},{:.6e},{:.6e},{},{}",
        r.scene,
        r.setting.label(),
        r.setting.method.name(),
        r.lights_requested,
        r.lights,
        r.batch,
        r.shadow_res,
        r.ssaa,
        r.triangles,
        r.gpu_ms,
        r.wall_ms,
        r.error.rel_mse,
        r.error.rmse,
        r.error.flip,
        r.shadow_maps,
        r.accumulate
    )
}

/// Reads a CSV that [`csv_row`] wrote back into rows (for `--replot`).
pub(super) fn read_accuracy_csv(path: &Path) -> Result<Vec<Row>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, header)| header.trim());
    if header != Some(CSV_HEADER) && header != Some(CSV_HEADER_V1) {
        bail!("{}: expected the header '{CSV_HEADER}'", path.display());
    }
    lines
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(index, line)| {
            parse_row(line).with_context(|| format!("{}:{}: '{line}'", path.display(), index + 1))
        })
        .collect()
}

fn parse_row(line: &str) -> Result<Row> {
    let mut fields = split_csv_line(line);
    if fields.len() == CSV_HEADER_V1.split(',').count() {
        // Before shared maps: every light had its own map; one frame.
        let lights = fields[4].clone();
        fields.extend([lights, "1".to_owned()]);
    }
    let [scene, label, method, requested, lights, batch, shadow_res, ssaa, triangles, gpu_ms, wall_ms, rel_mse, rmse, flip, shadow_maps, accumulate] =
        &fields[..]
    else {
        bail!(
            "expected {} fields, got {}",
            CSV_HEADER.split(',').count(),
            fields.len()
        );
    };
    fn number<T: std::str::FromStr>(name: &str, field: &str) -> Result<T> {
        field
            .parse()
            .map_err(|_| anyhow!("{name}: not a number: '{field}'"))
    }
    let method: Method = method.parse().map_err(|e| anyhow!("method: {e}"))?;
    Ok(Row {
        scene: scene.clone(),
        setting: Setting::from_label(label, method)?,
        lights_requested: number("lights_requested", requested)?,
        lights: number("lights", lights)?,
        batch: number("batch", batch)?,
        shadow_res: number("shadow_res", shadow_res)?,
        ssaa: number("ssaa", ssaa)?,
        shadow_maps: number("shadow_maps", shadow_maps)?,
        accumulate: number("accumulate", accumulate)?,
        triangles: number("triangles", triangles)?,
        gpu_ms: number("gpu_ms", gpu_ms)?,
        wall_ms: number("wall_ms", wall_ms)?,
        error: Comparison {
            rel_mse: number("rel_mse", rel_mse)?,
            rmse: number("rmse", rmse)?,
            flip: number("flip", flip)?,
        },
    })
}

/// Splits one CSV line at commas outside double quotes (the labels have commas, no quotes).
fn split_csv_line(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(String::new()),
            _ => fields.last_mut().expect("starts with one field").push(c),
        }
    }
    fields
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_read_back() {
        let row = Row {
            scene: "s".into(),
            setting: Setting {
                batch: Some(4),
                ssaa: Some(2),
                moments: true,
                no_culling: true,
                ..Setting::of(Method::MedianCut)
            },
            lights_requested: 64,
            lights: 63,
            batch: 4,
            shadow_res: 1024,
            ssaa: 2,
            shadow_maps: 16,
            accumulate: 3,
            triangles: 10,
            gpu_ms: 1.5,
            wall_ms: 2.5,
            error: Comparison {
                rel_mse: 0.01,
                rmse: 0.2,
                flip: 0.03,
            },
        };
        let back = parse_row(&csv_row(&row)).unwrap();
        assert_eq!(back.setting, row.setting);
        assert_eq!((back.lights, back.ssaa, back.gpu_ms), (63, 2, 1.5));
        assert_eq!(back.error, row.error);
        assert!(parse_row("s,uniform").is_err());
        assert!(Setting::from_label("median-cut, tiles 4", Method::MedianCut).is_err());
    }
}
