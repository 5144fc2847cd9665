//! Cleaning decoded texels so that nothing downstream sees NaN, infinity or negative radiance.
//!
//! The rule, per colour channel, deterministic (texels are visited in row-major order):
//!
//! 1. NaN and -inf become 0. +inf (typically a sun that overflowed fp16) becomes the largest
//!    finite value of that channel in the map (0 if there is none). Values above
//!    [`MAX_RADIANCE`] become it: summed over a light's region in f32 they would overflow to
//!    infinite light (the loaders' fuzzer found this with RGBE exponents near the top).
//! 2. A negative texel `p` (lossy DWA compression rings around bright sources) becomes 0 and
//!    its energy deficit `D = -L(p) dw(p)` is taken from the positive texels around it: in a
//!    square window of radius 1, 2, 4 or 8 texels (wrapping around in `u`, clipped at the
//!    poles), the first one whose positive energy `P = sum L dw` covers `D` has each of its
//!    positive texels scaled by `1 - D / P`. This keeps the map's full-sphere integral, keeps
//!    every texel non-negative and moves energy at most 8 texels.
//! 3. A deficit that no window covers is taken from the whole channel the same way (every
//!    positive texel scaled by `1 - D_rest / P_total`); if even the whole channel's positive
//!    energy cannot cover it, the channel's integral was negative and the channel becomes 0.

use super::map::EnvMap;

/// The brightest radiance kept (about 1e13 times the sun's): a map of 2^26 texels all at it
/// still integrates to a finite f32.
pub const MAX_RADIANCE: f32 = 1e18;

/// The window radii tried, in order, around a negative texel.
const WINDOW_RADII: [usize; 4] = [1, 2, 4, 8];

/// What [`EnvMap::sanitize`] found and changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SanitizeReport {
    /// Channel values that were NaN.
    pub nan: usize,
    /// Channel values that were +inf or -inf.
    pub infinite: usize,
    /// Channel values that were finite and negative.
    pub negative: usize,
    /// Channel values above [`MAX_RADIANCE`] (before it replaced +inf), clamped to it.
    pub too_bright: usize,
    /// Per channel, the energy (`sum |L| dw`) of the negative values, taken from their
    /// neighbours.
    pub negative_energy: [f64; 3],
    /// Per channel, deficit that could not be taken from the map at all (its integral was
    /// negative) and was dropped; the channel is then black.
    pub unrecovered_energy: [f64; 3],
}

impl SanitizeReport {
    /// True when the map needed no change.
    pub fn is_clean(&self) -> bool {
        self.nan == 0 && self.infinite == 0 && self.negative == 0 && self.too_bright == 0
    }
}

impl std::fmt::Display for SanitizeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "replaced {} NaN, {} infinite and {} negative channel values",
            self.nan, self.infinite, self.negative
        )?;
        if self.too_bright > 0 {
            write!(f, "; clamped {} above {MAX_RADIANCE:e}", self.too_bright)?;
        }
        if self.negative > 0 {
            let [r, g, b] = self.negative_energy;
            write!(
                f,
                " (negative energy {r:.4e} {g:.4e} {b:.4e} taken from neighbours)"
            )?;
        }
        if self.unrecovered_energy.iter().any(|&e| e > 0.0) {
            write!(
                f,
                "; a channel integrated to below zero and was set to black"
            )?;
        }
        Ok(())
    }
}

impl EnvMap {
    /// Makes every texel finite and non-negative by the rule in the module docs; returns what
    /// it did. Does not log: the command line warns once per file.
    pub fn sanitize(&mut self) -> SanitizeReport {
        let mut report = SanitizeReport::default();
        for channel in 0..3 {
            let negatives = self.replace_non_finite(channel, &mut report);
            if !negatives.is_empty() {
                self.redistribute_negatives(channel, &negatives, &mut report);
            }
        }
        report
    }

    /// Step 1 for one channel; returns the indices of finite negative values (left in place).
    fn replace_non_finite(&mut self, channel: usize, report: &mut SanitizeReport) -> Vec<usize> {
        let max_finite = self
            .texels
            .iter()
            .map(|t| t[channel])
            .filter(|v| v.is_finite())
            .fold(0.0f32, f32::max)
            .min(MAX_RADIANCE);
        let mut negatives = Vec::new();
        for (i, texel) in self.texels.iter_mut().enumerate() {
            let v = &mut texel[channel];
            if v.is_nan() {
                report.nan += 1;
                *v = 0.0;
            } else if v.is_infinite() {
                report.infinite += 1;
                *v = if *v > 0.0 { max_finite } else { 0.0 };
            } else if *v < 0.0 {
                report.negative += 1;
                negatives.push(i);
            } else if *v > MAX_RADIANCE {
                report.too_bright += 1;
                *v = MAX_RADIANCE;
            }
        }
        negatives
    }

    /// Steps 2 and 3 for one channel.
    fn redistribute_negatives(
        &mut self,
        channel: usize,
        negatives: &[usize],
        report: &mut SanitizeReport,
    ) {
        let dw: Vec<f64> = (0..self.height)
            .map(|y| self.texel_solid_angle(y))
            .collect();
        let mut rest = 0.0;
        for &i in negatives {
            let (x, y) = (i % self.width, i / self.width);
            let deficit = -(self.texels[i][channel] as f64) * dw[y];
            self.texels[i][channel] = 0.0;
            report.negative_energy[channel] += deficit;
            let covered = WINDOW_RADII.iter().any(|&radius| {
                let window = Window::around(self, x, y, radius);
                let positive = window.positive_energy(self, channel, &dw);
                if positive >= deficit && positive > 0.0 {
                    window.scale(self, channel, (1.0 - deficit / positive) as f32);
                    true
                } else {
                    false
                }
            });
            if !covered {
                rest += deficit;
            }
        }
        if rest > 0.0 {
            let all = Window::whole(self);
            let positive = all.positive_energy(self, channel, &dw);
            if positive >= rest && positive > 0.0 {
                all.scale(self, channel, (1.0 - rest / positive) as f32);
            } else {
                all.scale(self, channel, 0.0);
                report.unrecovered_energy[channel] = rest - positive;
            }
        }
    }
}

/// A rectangle of texels: rows `y0..=y1`, and `columns` columns starting at `x0`, wrapping.
struct Window {
    x0: usize,
    columns: usize,
    y0: usize,
    y1: usize,
}

impl Window {
    fn around(map: &EnvMap, x: usize, y: usize, radius: usize) -> Window {
        let columns = (2 * radius + 1).min(map.width);
        Window {
            // Start `radius` columns to the left, wrapping; a full-width window starts anywhere.
            x0: (x + map.width - radius % map.width) % map.width,
            columns,
            y0: y.saturating_sub(radius),
            y1: (y + radius).min(map.height - 1),
        }
    }

    fn whole(map: &EnvMap) -> Window {
        Window {
            x0: 0,
            columns: map.width,
            y0: 0,
            y1: map.height - 1,
        }
    }

    /// `(row, texel index)` of every texel in the window, for a map `width` texels wide.
    fn indices(&self, width: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        (self.y0..=self.y1).flat_map(move |y| {
            (0..self.columns).map(move |dx| (y, y * width + (self.x0 + dx) % width))
        })
    }

    fn positive_energy(&self, map: &EnvMap, channel: usize, dw: &[f64]) -> f64 {
        self.indices(map.width)
            .map(|(y, i)| (map.texels[i][channel].max(0.0) as f64) * dw[y])
            .sum()
    }

    fn scale(&self, map: &mut EnvMap, channel: usize, factor: f32) {
        for (_, i) in self.indices(map.width) {
            let v = &mut map.texels[i][channel];
            if *v > 0.0 {
                *v *= factor;
            }
        }
    }
}
