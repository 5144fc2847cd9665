//! Turning an environment map into `N` directional lights.
//!
//! * `uniform` — the paper's spherical-coordinate grid ([`uniform`]).
//! * `median-cut` — Debevec 2005 ([`median_cut`]).
//! * `variance-min` — variance minimisation after Viriyothai & Debevec 2009 ([`variance`]);
//!   lower irradiance error than median cut at equal `N` (see `tools/lights_report.md`).
//!
//! The partitioning methods (`median-cut`, `variance-min`) split the hemisphere's texels into
//! regions, each light carrying its region's `sum L dw` exactly, so their `total_rgb` equals
//! the map's hemisphere integral to rounding. Afterwards, lights dimmer than
//! [`ExtractOptions::dim_fraction`] of the mean light are merged into their nearest
//! neighbour (see [`merge`]), so fewer than `N` lights may come back, never more, and never
//! zero: a black map gives one light of zero energy pointing up, so a renderer always has a
//! light to bind and never divides by a light count of zero. Merging also thins the
//! `uniform` grid where the map is dark; `dim_fraction: 0.0` keeps the paper's full grid
//! (only exactly black lights are still merged).

mod median_cut;
mod merge;
mod region;
pub mod uniform;
mod variance;

use std::fmt;
use std::str::FromStr;

use glam::Vec3;

use super::map::{EnvMap, Hemisphere, PolarCap};

/// A directional light: `dir` points from the scene toward the light (unit length), `rgb` is
/// `E_i`, the integral of radiance over the solid angle it stands for, and `spread` the RMS
/// angle (radians) of that radiance around `dir`: how far from a point the light is. The light
/// batch widens a glossy lobe by it (`shaders/include/brdf.glsl`); 0 for a light at one texel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub dir: Vec3,
    pub rgb: [f32; 3],
    pub spread: f32,
}

/// The RMS angle around their mean direction of directions whose weighted sum is `weighted`
/// and whose weights sum to `total`: with the mean resultant length `R = |weighted| / total`,
/// `E[theta^2] ~ 2 (1 - R)` (exact to second order in the angles).
pub(crate) fn rms_angle(weighted: glam::DVec3, total: f64) -> f64 {
    if total <= 0.0 {
        return 0.0;
    }
    (2.0 * (1.0 - weighted.length() / total)).max(0.0).sqrt()
}

/// The lights extracted from a map, and the energies to check them against.
#[derive(Clone, Debug, PartialEq)]
pub struct LightSet {
    pub lights: Vec<Light>,
    /// The sum of the lights' `rgb` (as the renderer will see them: summed from the f32s).
    pub total_rgb: [f64; 3],
    /// `sum L dw` of the map over the hemisphere the lights were placed in.
    pub map_integral_rgb: [f64; 3],
    /// The directions the lights stand for: the hemisphere, or the upper one widened under a
    /// finite ground's horizon ([`ExtractOptions::below_horizon`]).
    pub cap: PolarCap,
}

/// How lights are placed; `FromStr` and `Display` use the command-line names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// `uniform`: the paper's spherical-coordinate grid.
    Uniform,
    /// `median-cut`: Debevec 2005.
    MedianCut,
    /// `variance-min`: variance minimisation on the sphere (Viriyothai & Debevec 2009).
    VarianceMin,
}

impl Method {
    pub const ALL: [Method; 3] = [Method::Uniform, Method::MedianCut, Method::VarianceMin];

    pub fn name(self) -> &'static str {
        match self {
            Method::Uniform => "uniform",
            Method::MedianCut => "median-cut",
            Method::VarianceMin => "variance-min",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                format!("unknown method '{s}' (expected {})", names.join(", "))
            })
    }
}

/// Knobs of [`extract_lights_with`] beyond the contract's options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtractOptions {
    /// A light whose luminance energy is below `dim_fraction * total / N` (total: the sum over
    /// all lights before merging) is merged into its nearest neighbour. 0 keeps all lights
    /// except black ones.
    pub dim_fraction: f64,
    /// With [`Hemisphere::Upper`], lights are also placed this many radians under the horizon:
    /// the band that objects above a finite ground see past its edge (`Scene::horizon_band`).
    /// 0 for the hemisphere alone.
    pub below_horizon: f64,
    /// Where in its region each light of the partitioning methods sits.
    pub position: LightPosition,
}

/// Where a partitioning method puts a region's light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightPosition {
    /// At the region's luminance-weighted centroid, carrying its `sum L dw`: the best single
    /// light set, but a surface that sees only part of a region gets the light of all or none
    /// of it, an error no number of such frames averages away.
    Centroid,
    /// Frame `frame` of a sequence: at a texel drawn from the region's energy, its radiance
    /// reweighted so that the mean of the frames' lights converges to the region's exact
    /// integral (`render --accumulate`, the window's refinement). The draws follow the van der
    /// Corput sequence, so every prefix of the frames is stratified (the first 2^m put one draw
    /// in each 2^-m of the region's energy) and a mean may stop at any frame.
    Stratified { frame: u32 },
}

impl Default for ExtractOptions {
    /// Merges lights below 1% of the mean light.
    fn default() -> Self {
        ExtractOptions {
            dim_fraction: 0.01,
            below_horizon: 0.0,
            position: LightPosition::Centroid,
        }
    }
}

/// [`extract_lights_with`] with the default options.
pub fn extract_lights(map: &EnvMap, n: usize, method: Method, hemisphere: Hemisphere) -> LightSet {
    extract_lights_with(map, n, method, hemisphere, &ExtractOptions::default())
}

/// The most lights [`extract_lights`] places; more are warned about and capped. (Each light
/// is a shadow map: far fewer are useful.)
pub const MAX_EXTRACTED_LIGHTS: usize = 1 << 16;

/// Places (at most) `n` lights on `map` by `method` over `hemisphere`; `n = 0` is taken as 1
/// and `n` above [`MAX_EXTRACTED_LIGHTS`] as [`MAX_EXTRACTED_LIGHTS`].
pub fn extract_lights_with(
    map: &EnvMap,
    n: usize,
    method: Method,
    hemisphere: Hemisphere,
    options: &ExtractOptions,
) -> LightSet {
    if method == Method::Uniform {
        let n = clamp_light_count(n);
        let cap = hemisphere.cap();
        let raw = uniform::lights(map, n, cap);
        return merged(raw, map.integral_over(cap), cap, n, options.dim_fraction);
    }
    Partition::new(map, n, method, hemisphere, options).lights(map, options.position)
}

fn clamp_light_count(n: usize) -> usize {
    if n > MAX_EXTRACTED_LIGHTS {
        log::warn!("{n} lights requested; placing at most {MAX_EXTRACTED_LIGHTS}");
    }
    n.clamp(1, MAX_EXTRACTED_LIGHTS)
}

/// `raw`, `n` lights placed over `cap` (where the map integrates to `map_integral_rgb`), with
/// those below `dim_fraction` of the mean light merged into their neighbours.
fn merged(
    raw: Vec<Light>,
    map_integral_rgb: [f64; 3],
    cap: PolarCap,
    n: usize,
    dim_fraction: f64,
) -> LightSet {
    let total: f64 = raw.iter().map(|l| super::map::luminance(l.rgb)).sum();
    let lights = merge::merge_dim(raw, dim_fraction * total / n as f64);
    LightSet::new(lights, map_integral_rgb, cap)
}

/// A map split into regions by a partitioning method (median cut, variance minimisation),
/// kept so that further light sets of the same regions cost a pass over their rows instead
/// of a new partition: each accumulated frame of a still view draws its lights from the same
/// regions ([`LightPosition::Stratified`]), which for a 2048 x 1024 map saves ~0.1 s a frame.
pub struct Partition {
    bands: Vec<(region::Geometry, Vec<region::SampledRegion>)>,
    cap: PolarCap,
    /// `sum L dw` of the map over `cap`.
    map_integral_rgb: [f64; 3],
    /// The number of lights asked for (before merging).
    n: usize,
    dim_fraction: f64,
    /// The size of the map it was made from: [`Partition::lights`] needs the same map.
    size: (usize, usize),
}

impl Partition {
    /// Partitions `map` into (at most) `n` regions by `method` (a partitioning method: the
    /// uniform grid is treated as median cut) over `hemisphere` and the band under its
    /// horizon. With a band, the hemisphere and the band are partitioned apart, the lights
    /// shared out by energy: a region across the horizon would put the band's light above it,
    /// where it also reaches the ground and the objects' lowest points.
    pub fn new(
        map: &EnvMap,
        n: usize,
        method: Method,
        hemisphere: Hemisphere,
        options: &ExtractOptions,
    ) -> Partition {
        let n = clamp_light_count(n);
        let band = |n: usize, rows: std::ops::Range<usize>| {
            let geometry = region::Geometry::new(map, rows);
            let rects = match method {
                Method::VarianceMin => variance::regions(map, &geometry, n),
                Method::MedianCut | Method::Uniform => median_cut::regions(map, &geometry, n),
            };
            let regions = rects
                .into_iter()
                .map(|r| region::SampledRegion::new(map, &geometry, r))
                .collect();
            (geometry, regions)
        };
        let upper = hemisphere.cap();
        let widened = hemisphere.widened(options.below_horizon);
        let (upper_rows, band_rows) = (upper.rows(map.height), widened.rows(map.height));
        let (upper_integral, widened_integral) =
            (map.integral_over(upper), map.integral_over(widened));
        let luminance_of = |rgb: [f64; 3]| super::map::luminance(rgb.map(|c| c as f32));
        let total = luminance_of(widened_integral);
        let band_energy = total - luminance_of(upper_integral);
        let band_lights = if band_rows > upper_rows && band_energy > 0.0 && n >= 2 {
            ((n as f64 * band_energy / total).round() as usize).clamp(1, n - 1)
        } else {
            0
        };
        let (bands, cap, map_integral_rgb) = if band_lights == 0 {
            (vec![band(n, 0..upper_rows)], upper, upper_integral)
        } else {
            let bands = vec![
                band(n - band_lights, 0..upper_rows),
                band(band_lights, upper_rows..band_rows),
            ];
            (bands, widened, widened_integral)
        };
        Partition {
            bands,
            cap,
            map_integral_rgb,
            n,
            dim_fraction: options.dim_fraction,
            size: (map.width, map.height),
        }
    }

    /// One light per region at `position`, dim ones merged: `map` must be the map the
    /// partition was made from.
    pub fn lights(&self, map: &EnvMap, position: LightPosition) -> LightSet {
        assert_eq!(
            (map.width, map.height),
            self.size,
            "a partition's lights come from the map it was made from"
        );
        let raw = self
            .bands
            .iter()
            .flat_map(|(geometry, regions)| {
                regions
                    .iter()
                    .map(move |r| r.light(map, geometry, position))
            })
            .collect();
        merged(
            raw,
            self.map_integral_rgb,
            self.cap,
            self.n,
            self.dim_fraction,
        )
    }
}

impl LightSet {
    /// Wraps `lights` placed over `cap`, where the map integrates to `map_integral_rgb`,
    /// summing their energy.
    pub fn new(lights: Vec<Light>, map_integral_rgb: [f64; 3], cap: PolarCap) -> LightSet {
        let mut total_rgb = [0.0; 3];
        for light in &lights {
            for (sum, &c) in total_rgb.iter_mut().zip(&light.rgb) {
                *sum += c as f64;
            }
        }
        LightSet {
            lights,
            total_rgb,
            map_integral_rgb,
            cap,
        }
    }

    /// The contract's `--json` shape, each light with its `spread` added:
    /// `{"lights":[{"dir":[x,y,z],"rgb":[r,g,b],"spread":s},...],"total_rgb":[...],"map_integral_rgb":[...]}`.
    pub fn to_json(&self) -> serde_json::Value {
        let lights: Vec<serde_json::Value> = self
            .lights
            .iter()
            .map(|l| serde_json::json!({ "dir": l.dir.to_array(), "rgb": l.rgb, "spread": l.spread }))
            .collect();
        serde_json::json!({
            "lights": lights,
            "total_rgb": self.total_rgb,
            "map_integral_rgb": self.map_integral_rgb,
        })
    }
}

impl fmt::Display for Light {
    /// `dir x y z  rgb r g b` on one line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.dir.to_array();
        let [r, g, b] = self.rgb;
        write!(f, "dir {x:.6} {y:.6} {z:.6}  rgb {r:.6e} {g:.6e} {b:.6e}")
    }
}

impl fmt::Display for LightSet {
    /// One light a line (the plain output of `probelight lights`).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for light in &self.lights {
            writeln!(f, "{light}")?;
        }
        Ok(())
    }
}
