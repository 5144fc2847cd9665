//! The in-memory lat-long map, its direction <-> pixel mapping and its integrals.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use glam::Vec3;

/// A linear-radiance lat-long (equirectangular) environment map.
///
/// `texels` is row-major with row 0 at the top (+Y); `texels.len() == width * height`, and
/// every method relies on that. Maps coming out of [`EnvMap::load`] are sanitised: every value
/// is finite and non-negative.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMap {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<[f32; 3]>,
}

/// The part of the sphere that lights may be placed in and that integrals run over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hemisphere {
    /// Directions with `y >= 0`: the rows whose centre lies on or above the horizon (for an
    /// odd height the middle row, centred on the horizon, counts as upper).
    Upper,
    /// The whole sphere.
    Full,
}

impl Hemisphere {
    /// The default of the contract: upper when the scene has a ground plane, else full.
    pub fn default_for_scene(has_ground_plane: bool) -> Self {
        if has_ground_plane {
            Hemisphere::Upper
        } else {
            Hemisphere::Full
        }
    }

    /// How many rows of a map of `height` rows, counted from the top, lie in this hemisphere.
    pub fn rows(self, height: usize) -> usize {
        self.cap().rows(height)
    }

    /// This hemisphere as a polar cap.
    pub fn cap(self) -> PolarCap {
        PolarCap {
            max_theta: self.max_theta(),
        }
    }

    /// The upper hemisphere widened `below_horizon` radians under the horizon (at most to the
    /// whole sphere): the directions objects above a finite ground also see past its edge.
    /// The full sphere stays whole.
    pub fn widened(self, below_horizon: f64) -> PolarCap {
        PolarCap {
            max_theta: (self.max_theta() + below_horizon.max(0.0)).min(PI),
        }
    }

    /// The largest polar angle (from +Y) of the hemisphere, in radians.
    pub fn max_theta(self) -> f64 {
        match self {
            Hemisphere::Upper => PI / 2.0,
            Hemisphere::Full => PI,
        }
    }
}

/// The directions `theta <= max_theta` (polar angle from +Y) that lights are placed in and
/// integrals run over: a [`Hemisphere`], or the upper one widened under the horizon
/// ([`Hemisphere::widened`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolarCap {
    pub max_theta: f64,
}

impl PolarCap {
    /// How many rows of a map of `height` rows, counted from the top, have their centre in the
    /// cap (for the upper hemisphere and an odd height, the middle row, centred on the horizon,
    /// counts).
    pub fn rows(self, height: usize) -> usize {
        // Row y's centre lies at theta = pi (y + 0.5) / height; the tolerance keeps a centre
        // exactly on the boundary inside.
        let rows = (self.max_theta / PI * height as f64 + 0.5 + 1e-9).floor();
        (rows.max(0.0) as usize).min(height)
    }

    /// The cap's solid angle, `2 pi (1 - cos max_theta)`.
    pub fn solid_angle(self) -> f64 {
        2.0 * PI * (1.0 - self.max_theta.cos())
    }
}

impl fmt::Display for Hemisphere {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Hemisphere::Upper => "upper",
            Hemisphere::Full => "full",
        })
    }
}

impl FromStr for Hemisphere {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "upper" => Ok(Hemisphere::Upper),
            "full" => Ok(Hemisphere::Full),
            _ => Err(format!("unknown hemisphere '{s}' (expected upper or full)")),
        }
    }
}

/// Rec. 709 luminance of a linear RGB value; the scalar all light placement decides on.
pub fn luminance(rgb: [f32; 3]) -> f64 {
    0.2126 * rgb[0] as f64 + 0.7152 * rgb[1] as f64 + 0.0722 * rgb[2] as f64
}

/// The unit direction for lat-long coordinates `u, v` in [0, 1] (the contract's mapping).
pub fn direction_from_uv(u: f64, v: f64) -> glam::DVec3 {
    let (sin_phi, cos_phi) = (2.0 * PI * u).sin_cos();
    let (sin_theta, cos_theta) = (PI * v).sin_cos();
    glam::DVec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi)
}

/// Lat-long coordinates of a direction: `u` wrapped into [0, 1), `v` in [0, 1]. A zero or
/// non-finite direction maps to the zenith.
pub fn uv_from_direction(dir: Vec3) -> (f64, f64) {
    let d = dir.as_dvec3().normalize_or(glam::DVec3::Y);
    let u = (d.x.atan2(-d.z) / (2.0 * PI)).rem_euclid(1.0);
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    // rem_euclid can round up to exactly 1.0 for tiny negative inputs.
    (if u >= 1.0 { 0.0 } else { u }, v)
}

impl EnvMap {
    /// A map of one colour. A zero `width` or `height` is taken as 1.
    pub fn constant(width: usize, height: usize, rgb: [f32; 3]) -> EnvMap {
        let (width, height) = (width.max(1), height.max(1));
        EnvMap {
            width,
            height,
            texels: vec![rgb; width * height],
        }
    }

    /// The map with every texel multiplied by `intensity` (`environment.intensity`). An
    /// intensity that is negative or not finite would bring back what sanitising removed: it
    /// is warned about and gives a black map. Products beyond `f32::MAX` saturate there.
    pub fn scaled(mut self, intensity: f32) -> EnvMap {
        let intensity = if intensity.is_finite() && intensity >= 0.0 {
            intensity
        } else {
            log::warn!(
                "environment intensity {intensity} is not a finite non-negative number; using 0"
            );
            0.0
        };
        for texel in &mut self.texels {
            for c in texel.iter_mut() {
                *c = (*c * intensity).min(f32::MAX);
            }
        }
        self
    }

    /// The map rotated by `deg` degrees about +Y in the sense of Mitsuba's
    /// `rotate([0, 1, 0], deg)` on the emitter: the result looked up at a world direction `d`
    /// gives what this map holds at `R(-deg) d`. A rotation about +Y only shifts columns, so
    /// each row is resampled with linear interpolation (wrapping around); that keeps each
    /// row's sum, and so the map's integral, exactly. A non-finite angle is warned about and
    /// taken as 0.
    pub fn rotated_y(&self, deg: f32) -> EnvMap {
        let deg = if deg.is_finite() {
            deg
        } else {
            log::warn!("environment rotation {deg} degrees is not finite; using 0");
            0.0
        };
        // R(-deg) adds deg to the azimuth phi = 2 pi u: out(u) = self(u + deg / 360).
        let shift = (deg as f64 / 360.0).rem_euclid(1.0) * self.width as f64;
        let whole = shift.floor();
        let frac = (shift - whole) as f32;
        let whole = whole as usize;
        let mut texels = Vec::with_capacity(self.texels.len());
        for row in self.texels.chunks_exact(self.width) {
            for x in 0..self.width {
                let a = row[(x + whole) % self.width];
                let b = row[(x + whole + 1) % self.width];
                texels.push(std::array::from_fn(|c| a[c] * (1.0 - frac) + b[c] * frac));
            }
        }
        EnvMap {
            width: self.width,
            height: self.height,
            texels,
        }
    }

    /// Radiance seen in direction `dir` (need not be unit length), bilinearly interpolated
    /// between texel centres; wraps around in `u`, clamps at the poles.
    pub fn radiance(&self, dir: Vec3) -> [f32; 3] {
        let (u, v) = uv_from_direction(dir);
        let px = u * self.width as f64 - 0.5;
        let py = (v * self.height as f64 - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (px.floor(), py.floor());
        let (fx, fy) = ((px - x0) as f32, (py - y0) as f32);
        let x0 = (x0 as isize).rem_euclid(self.width as isize) as usize;
        let x1 = (x0 + 1) % self.width;
        let y0 = y0 as usize;
        let y1 = (y0 + 1).min(self.height - 1);
        let t = |x: usize, y: usize| self.texels[y * self.width + x];
        let (a, b, c, d) = (t(x0, y0), t(x1, y0), t(x0, y1), t(x1, y1));
        std::array::from_fn(|i| {
            let top = a[i] + (b[i] - a[i]) * fx;
            let bottom = c[i] + (d[i] - c[i]) * fx;
            top + (bottom - top) * fy
        })
    }

    /// Solid angle `dw` of one texel of row `y`: `(2 pi / W) (pi / H) sin(theta)`.
    pub fn texel_solid_angle(&self, y: usize) -> f64 {
        let theta = PI * (y as f64 + 0.5) / self.height as f64;
        (2.0 * PI / self.width as f64) * (PI / self.height as f64) * theta.sin()
    }

    /// The unit direction through the centre of texel `(x, y)`.
    pub fn texel_direction(&self, x: usize, y: usize) -> glam::DVec3 {
        direction_from_uv(
            (x as f64 + 0.5) / self.width as f64,
            (y as f64 + 0.5) / self.height as f64,
        )
    }

    /// `sum L(p) dw(p)` over the texels of `hemisphere`, per channel.
    pub fn integral(&self, hemisphere: Hemisphere) -> [f64; 3] {
        self.integral_over(hemisphere.cap())
    }

    /// `sum L(p) dw(p)` over the texels of `cap`, per channel.
    pub fn integral_over(&self, cap: PolarCap) -> [f64; 3] {
        let mut sum = [0.0; 3];
        let rows = cap.rows(self.height);
        for (y, row) in self.texels.chunks_exact(self.width).take(rows).enumerate() {
            let dw = self.texel_solid_angle(y);
            let mut row_sum = [0.0; 3];
            for texel in row {
                for c in 0..3 {
                    row_sum[c] += texel[c] as f64;
                }
            }
            for c in 0..3 {
                sum[c] += row_sum[c] * dw;
            }
        }
        sum
    }
}
