//! How well a light set stands for its map: the irradiance error over many normals.
//!
//! For a normal `n` the map's irradiance is `E(n) = sum_p Y(p) max(0, n . w_p) dw_p` over the
//! hemisphere's texels (luminance `Y`, in f64), and the lights' is
//! `E'(n) = sum_i Y(E_i) max(0, n . w_i)`. The error is the RMS over the normals of the
//! relative error `|E'(n) - E(n)| / E(n)`. Normals form a Fibonacci set over the same
//! hemisphere (`y >= 0` for upper: the surfaces a ground-plane scene shows are lit from above;
//! the whole sphere for full); normals with `E(n) = 0` are left out. This measures the light
//! approximation alone: no shadows, no BRDF beyond the cosine.

use glam::DVec3;

use super::lights::LightSet;
use super::map::{luminance, EnvMap, Hemisphere};

/// The map's irradiance at a fixed set of normals, computed once and compared against any
/// number of light sets.
pub struct IrradianceProbe {
    normals: Vec<DVec3>,
    irradiance: Vec<f64>,
}

impl IrradianceProbe {
    /// Integrates the map at `normals` Fibonacci normals over `hemisphere` (at least one).
    /// Costs `normals x texels` multiply-adds, spread over the available cores.
    pub fn new(map: &EnvMap, hemisphere: Hemisphere, normals: usize) -> IrradianceProbe {
        let normals = fibonacci_normals(normals.max(1), hemisphere);
        let rows = hemisphere.rows(map.height);
        let mut texels: Vec<(DVec3, f64)> = Vec::with_capacity(rows * map.width);
        for y in 0..rows {
            let dw = map.texel_solid_angle(y);
            for x in 0..map.width {
                let energy = luminance(map.texels[y * map.width + x]) * dw;
                if energy > 0.0 {
                    texels.push((map.texel_direction(x, y), energy));
                }
            }
        }
        let irradiance_at =
            |n: &DVec3| -> f64 { texels.iter().map(|(w, e)| e * n.dot(*w).max(0.0)).sum() };
        let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
        let chunk = normals.len().div_ceil(threads);
        let irradiance = std::thread::scope(|scope| {
            let workers: Vec<_> = normals
                .chunks(chunk)
                .map(|part| scope.spawn(move || part.iter().map(irradiance_at).collect::<Vec<_>>()))
                .collect();
            workers
                .into_iter()
                .flat_map(|w| {
                    w.join()
                        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                })
                .collect()
        });
        IrradianceProbe {
            normals,
            irradiance,
        }
    }

    /// RMS relative irradiance error of `set` over the probe's normals (0 for a black map).
    pub fn error(&self, set: &LightSet) -> f64 {
        let lights: Vec<(DVec3, f64)> = set
            .lights
            .iter()
            .map(|l| (l.dir.as_dvec3(), luminance(l.rgb)))
            .collect();
        let (mut sum_sq, mut count) = (0.0, 0usize);
        for (n, &truth) in self.normals.iter().zip(&self.irradiance) {
            if truth <= 0.0 {
                continue;
            }
            let approx: f64 = lights.iter().map(|(w, e)| e * n.dot(*w).max(0.0)).sum();
            sum_sq += ((approx - truth) / truth).powi(2);
            count += 1;
        }
        if count == 0 {
            0.0
        } else {
            (sum_sq / count as f64).sqrt()
        }
    }
}

/// The RMS relative irradiance error of `set` against `map` at `normals` normals over
/// `hemisphere` (see the module docs). Use [`IrradianceProbe`] to compare many sets.
pub fn irradiance_error(
    map: &EnvMap,
    set: &LightSet,
    hemisphere: Hemisphere,
    normals: usize,
) -> f64 {
    IrradianceProbe::new(map, hemisphere, normals).error(set)
}

/// `count` nearly evenly spread unit vectors: a Fibonacci spiral over the hemisphere.
fn fibonacci_normals(count: usize, hemisphere: Hemisphere) -> Vec<DVec3> {
    let golden_angle = std::f64::consts::PI * (3.0 - 5.0f64.sqrt());
    let y_span = match hemisphere {
        Hemisphere::Upper => 1.0,
        Hemisphere::Full => 2.0,
    };
    (0..count)
        .map(|i| {
            let y = 1.0 - y_span * (i as f64 + 0.5) / count as f64;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let (s, c) = (golden_angle * i as f64).sin_cos();
            DVec3::new(r * c, y, r * s)
        })
        .collect()
}
