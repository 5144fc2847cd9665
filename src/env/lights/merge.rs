//! Folding lights too dim to be worth a shadow map into their nearest neighbour.

use glam::DVec3;

use super::{rms_angle, Light};
use crate::env::map::luminance;

/// Merges every light whose luminance energy is below `threshold` (absolute) into the
/// nearest (by angle) light at or above it. Energy is conserved: the kept light takes the sum
/// of the colours and the luminance-weighted mean of the directions. Lights are visited in
/// order, so the result is deterministic.
///
/// When no light reaches the threshold (a black map), everything becomes one light, pointing
/// at the luminance-weighted mean direction or, if that is zero, straight up (+Y).
pub(super) fn merge_dim(lights: Vec<Light>, threshold: f64) -> Vec<Light> {
    let bright = |l: &Light| {
        let y = luminance(l.rgb);
        y > 0.0 && y >= threshold
    };
    let (kept, dim): (Vec<Light>, Vec<Light>) = lights.into_iter().partition(bright);
    if dim.is_empty() {
        return kept;
    }
    if kept.is_empty() {
        let mut one = Accumulator::default();
        for light in &dim {
            one.add(light);
        }
        return vec![one.finish(DVec3::Y)];
    }
    let mut sums: Vec<Accumulator> = kept
        .iter()
        .map(|l| {
            let mut a = Accumulator::default();
            a.add(l);
            a
        })
        .collect();
    for light in &dim {
        let nearest = kept
            .iter()
            .enumerate()
            .max_by(|(_, a), (_, b)| a.dir.dot(light.dir).total_cmp(&b.dir.dot(light.dir)))
            .map(|(i, _)| i)
            .unwrap_or(0);
        sums[nearest].add(light);
    }
    sums.into_iter()
        .zip(&kept)
        .map(|(sum, original)| sum.finish(original.dir.as_dvec3()))
        .collect()
}

/// Sums of colour and luminance-weighted direction, in f64.
#[derive(Default)]
struct Accumulator {
    rgb: [f64; 3],
    weighted_dir: DVec3,
    luminance: f64,
    /// sum of luminance x spread^2 of the lights added.
    weighted_spread_squared: f64,
}

impl Accumulator {
    fn add(&mut self, light: &Light) {
        for c in 0..3 {
            self.rgb[c] += light.rgb[c] as f64;
        }
        let y = luminance(light.rgb);
        self.weighted_dir += light.dir.as_dvec3() * y;
        self.luminance += y;
        self.weighted_spread_squared += y * f64::from(light.spread).powi(2);
    }

    /// The merged light: its spread is the RMS angle of the merged lights' radiance, their
    /// own spreads and their spread around the merged direction added in squares.
    fn finish(self, fallback: DVec3) -> Light {
        let around = rms_angle(self.weighted_dir, self.luminance);
        let own = if self.luminance > 0.0 {
            self.weighted_spread_squared / self.luminance
        } else {
            0.0
        };
        Light {
            dir: self
                .weighted_dir
                .try_normalize()
                .unwrap_or(fallback)
                .as_vec3(),
            rgb: self.rgb.map(|c| c as f32),
            spread: (around * around + own).sqrt() as f32,
        }
    }
}
