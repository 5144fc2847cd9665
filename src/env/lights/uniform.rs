//! The paper's placement (Horsch 2008): lights evenly on a spherical-coordinate grid.
//!
//! The hemisphere's polar range `[0, theta_max]` (`pi/2` upper, `pi` full) is split into `R`
//! rows of equal `d theta`, each row into columns of equal `d phi`, starting at `phi = 0`
//! (`u = 0`). Cells are square at the equator when a row has `C = 2 pi R / theta_max`
//! columns, so `R = round(sqrt(N theta_max / 2 pi))` (`sqrt(N / 4)` upper, `sqrt(N / 2)`
//! full), at least 1. Every row gets `N / R` columns and the `N mod R` rows of largest solid
//! angle (nearest the equator) one more, which makes exactly `N` lights.
//!
//! Each light points at its cell's centre and carries the map's radiance there (bilinear)
//! times the cell's solid angle `d phi (cos theta_0 - cos theta_1)`. It sees nothing of the
//! rest of its cell: a small bright source between cell centres is missed, which is the
//! failure the paper reports; the sum only converges to the map's integral as `N` grows.

use std::f64::consts::TAU;

use super::Light;
use crate::env::map::{direction_from_uv, EnvMap, Hemisphere, PolarCap};

/// Rows and the column count of each row, top row first, for `n >= 1` lights.
pub fn grid(n: usize, hemisphere: Hemisphere) -> Vec<usize> {
    grid_in(n, hemisphere.max_theta())
}

fn grid_in(n: usize, theta_max: f64) -> Vec<usize> {
    let rows = ((n as f64 * theta_max / TAU).sqrt().round() as usize).clamp(1, n);
    let d_theta = theta_max / rows as f64;
    let solid_angle = |r: usize| (d_theta * r as f64).cos() - (d_theta * (r + 1) as f64).cos();
    let mut by_size: Vec<usize> = (0..rows).collect();
    // A stable sort: of rows of equal size, the upper one gets its extra column first.
    by_size.sort_by(|&a, &b| solid_angle(b).total_cmp(&solid_angle(a)));
    let mut columns = vec![n / rows; rows];
    for &r in &by_size[..n % rows] {
        columns[r] += 1;
    }
    columns
}

pub(super) fn lights(map: &EnvMap, n: usize, cap: PolarCap) -> Vec<Light> {
    let columns = grid_in(n, cap.max_theta);
    let d_theta = cap.max_theta / columns.len() as f64;
    let mut lights = Vec::with_capacity(n);
    for (r, &count) in columns.iter().enumerate() {
        let (theta0, theta1) = (d_theta * r as f64, d_theta * (r + 1) as f64);
        let solid_angle = TAU / count as f64 * (theta0.cos() - theta1.cos());
        let theta = (theta0 + theta1) / 2.0;
        let v = theta / std::f64::consts::PI;
        // The RMS angle of a cell of d_theta x d_phi sin(theta) around its centre.
        let d_across = TAU / count as f64 * theta.sin();
        let spread = ((d_theta * d_theta + d_across * d_across) / 12.0).sqrt() as f32;
        for j in 0..count {
            let dir = direction_from_uv((j as f64 + 0.5) / count as f64, v).as_vec3();
            let radiance = map.radiance(dir);
            lights.push(Light {
                dir,
                rgb: radiance.map(|c| (c as f64 * solid_angle) as f32),
                spread,
            });
        }
    }
    lights
}
