//! The environment prefiltered for glossy reflections, one level per roughness.
//!
//! Level k of the chain stands for a GGX lobe of `alpha_k = pi 2^k / (2 H)`, half its texel
//! size (the renderer picks `lod = log2(2 alpha H / pi)`, `shaders/gbuffer.frag`). A box-filtered mip chain blurs the
//! map about right near a lobe's centre, but GGX has long tails: around a small, very bright
//! source (a studio softbox, the sun) they carry much of the reflected light. So the map is
//! split in two:
//!
//! * its brightest texels (above [`BRIGHT_FACTOR`] times the mean radiance, at most
//!   [`MAX_BRIGHT_TEXELS`]) are convolved with each level's GGX lobe over the whole sphere
//!   (with `n = v = r`, as split-sum prefiltering assumes), texel by texel near the lobe's
//!   centre and as groups of neighbours far from it ([`GROUP_CELL`]);
//! * the rest is box-filtered ([`EnvMap::mip_chain`]).
//!
//! Level 0 is the map itself (a mirror).
//!
//! Each texel also keeps the share of its luminance that the box-filtered rest gives: the part
//! of the reflection from directions near the lobe's centre, which is what the ground hides
//! where the mirror direction meets it (`environment_reflection` in `shaders/gbuffer.frag`;
//! the bright texels' tails come from all over the sky and stay).

use glam::DVec3;

use super::map::{direction_from_uv, luminance, EnvMap};

/// Texels brighter than this many times the map's mean radiance get the exact GGX kernel.
pub const BRIGHT_FACTOR: f64 = 4.0;
/// At most this many of the brightest texels do, in at most [`MAX_BRIGHT_GROUPS`] groups (the
/// most energetic; the rest stay in the box-filtered part), so that the cost stays about
/// texels x groups whatever the map.
pub const MAX_BRIGHT_TEXELS: usize = 1024;
pub const MAX_BRIGHT_GROUPS: usize = 256;

/// Bright texels are grouped by lat-long cells of this many texels a side; a group's summed
/// energy at its mean direction stands for it where the lobe varies little over the group:
/// where the group's angular radius is under [`GROUP_REACH`] of the larger of its distance
/// from the lobe's centre and the lobe's width (the cost is then about texels x groups).
const GROUP_CELL: usize = 8;
const GROUP_REACH: f64 = 0.2;

/// Which bright texels spread GGX tails.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tails {
    /// All of them (no ground).
    WholeSphere,
    /// Only those above the horizon: under it, what a point sees past a ground's edge depends
    /// on the point, and the reflection hides it per point from the box-filtered part
    /// (`ground_hidden_share`), which the texels under the horizon then stay in.
    AboveHorizon,
}

/// The prefiltered levels, and per texel of each the share of its luminance from near the
/// lobe's centre (1 on level 0, a mirror).
pub struct GlossyChain {
    pub levels: Vec<EnvMap>,
    pub centre_share: Vec<Vec<f32>>,
}

/// One bright texel: its index in the map, direction, and radiance times solid angle.
struct BrightTexel {
    index: usize,
    dir: DVec3,
    energy: [f64; 3],
}

/// Bright texels of one cell: their summed energy, its mean direction, the largest angle
/// (radians) of a member from it, and the members.
struct BrightGroup {
    dir: DVec3,
    energy: [f64; 3],
    radius: f64,
    members: Vec<BrightTexel>,
}

impl BrightGroup {
    /// The group's texels convolved with the lobe of `alpha` around `r`, added to `sum`.
    fn add_lobe(&self, r: DVec3, alpha: f64, sum: &mut [f64; 3]) {
        let distance = r.dot(self.dir).clamp(-1.0, 1.0).acos();
        if self.radius <= GROUP_REACH * distance.max(alpha) {
            let w = ggx_lobe(r, self.dir, alpha);
            for (s, e) in sum.iter_mut().zip(self.energy) {
                *s += e * w;
            }
        } else {
            for b in &self.members {
                let w = ggx_lobe(r, b.dir, alpha);
                for (s, e) in sum.iter_mut().zip(b.energy) {
                    *s += e * w;
                }
            }
        }
    }
}

impl EnvMap {
    /// The chain the renderer samples for glossy reflections (see the module docs).
    pub fn glossy_chain(&self, tails: Tails) -> GlossyChain {
        let (bright, dim) = self.split_bright(tails);
        let mut chain = dim.mip_chain();
        chain[0] = self.clone();
        let box_filtered = chain.clone();
        if !bright.is_empty() {
            add_tails(&mut chain[1..], &bright, self.height);
        }
        // Level 0, the map itself, is all centre.
        let centre_share = chain
            .iter()
            .zip(&box_filtered)
            .enumerate()
            .map(|(k, (level, centre))| {
                level
                    .texels
                    .iter()
                    .zip(&centre.texels)
                    .map(|(total, centre)| {
                        let total = luminance(*total);
                        if k > 0 && total > 0.0 {
                            (luminance(*centre) / total).clamp(0.0, 1.0) as f32
                        } else {
                            1.0
                        }
                    })
                    .collect()
            })
            .collect();
        GlossyChain {
            levels: chain,
            centre_share,
        }
    }

    /// The brightest texels (as energies, in groups) and the map without them.
    fn split_bright(&self, tails: Tails) -> (Vec<BrightGroup>, EnvMap) {
        let mut total = 0.0;
        let mut solid_angle = 0.0;
        for y in 0..self.height {
            let dw = self.texel_solid_angle(y);
            for x in 0..self.width {
                total += luminance(self.texels[y * self.width + x]) * dw;
                solid_angle += dw;
            }
        }
        let threshold = BRIGHT_FACTOR * total / solid_angle;
        let mut candidates: Vec<(f64, usize)> = self
            .texels
            .iter()
            .enumerate()
            .map(|(i, t)| (luminance(*t), i))
            .filter(|(l, _)| *l > threshold && threshold > 0.0)
            .filter(|&(_, i)| {
                tails == Tails::WholeSphere
                    || self.texel_direction(i % self.width, i / self.width).y >= 0.0
            })
            .collect();
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0));
        candidates.truncate(MAX_BRIGHT_TEXELS);
        let mut dim = self.clone();
        let mut cells: std::collections::BTreeMap<(usize, usize), Vec<BrightTexel>> =
            std::collections::BTreeMap::new();
        for (_, i) in candidates {
            let (x, y) = (i % self.width, i / self.width);
            let dw = self.texel_solid_angle(y);
            dim.texels[i] = [0.0; 3];
            cells
                .entry((x / GROUP_CELL, y / GROUP_CELL))
                .or_default()
                .push(BrightTexel {
                    index: i,
                    dir: self.texel_direction(x, y),
                    energy: self.texels[i].map(|c| c as f64 * dw),
                });
        }
        let mut groups: Vec<BrightGroup> = cells
            .into_values()
            .map(|members| {
                let mut energy = [0.0; 3];
                let mut weighted = DVec3::ZERO;
                for b in &members {
                    for (e, m) in energy.iter_mut().zip(b.energy) {
                        *e += m;
                    }
                    weighted += b.dir * luminance(b.energy.map(|e| e as f32));
                }
                let dir = weighted.try_normalize().unwrap_or(members[0].dir);
                let radius = members
                    .iter()
                    .map(|b| b.dir.dot(dir).clamp(-1.0, 1.0).acos())
                    .fold(0.0, f64::max);
                BrightGroup {
                    dir,
                    energy,
                    radius,
                    members,
                }
            })
            .collect();
        let energy = |g: &BrightGroup| luminance(g.energy.map(|e| e as f32));
        groups.sort_by(|a, b| energy(b).total_cmp(&energy(a)));
        for dropped in groups.split_off(MAX_BRIGHT_GROUPS.min(groups.len())) {
            for b in dropped.members {
                dim.texels[b.index] = self.texels[b.index];
            }
        }
        (groups, dim)
    }
}

/// Adds the bright groups' GGX tails to `levels`, levels 1.. of a chain of a map `map_height`
/// texels high (level k stands for alpha_k = pi 2^k / (2 H)).
fn add_tails(levels: &mut [EnvMap], bright: &[BrightGroup], map_height: usize) {
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    for (k, level) in (1..).zip(levels.iter_mut()) {
        let alpha = std::f64::consts::PI * (1u64 << k) as f64 / (2.0 * map_height as f64);
        let norm = lobe_integral(alpha);
        let (width, height) = (level.width, level.height);
        // Rows in parallel: texels x bright groups per level is most of an upload's time.
        let rows_per_thread = height.div_ceil(threads).max(1);
        std::thread::scope(|scope| {
            for (part, rows) in level.texels.chunks_mut(rows_per_thread * width).enumerate() {
                scope.spawn(move || {
                    for (i, texel) in rows.iter_mut().enumerate() {
                        let (x, y) = (i % width, part * rows_per_thread + i / width);
                        let r = direction_from_uv(
                            (x as f64 + 0.5) / width as f64,
                            (y as f64 + 0.5) / height as f64,
                        );
                        let mut sum = [0.0f64; 3];
                        for group in bright {
                            group.add_lobe(r, alpha, &mut sum);
                        }
                        for (t, s) in texel.iter_mut().zip(sum) {
                            *t += (s / norm) as f32;
                        }
                    }
                });
            }
        });
    }
}

/// The prefiltering weight of light from `l` for the lobe around `r`: `D(h) max(0, r.l)`,
/// with `h = normalize(r + l)` (n = v = r).
fn ggx_lobe(r: DVec3, l: DVec3, alpha: f64) -> f64 {
    let cos_l = r.dot(l);
    if cos_l <= 0.0 {
        return 0.0;
    }
    // (r.h)^2 with h = (r + l) / |r + l| and |r + l|^2 = 2 + 2 r.l: no square root.
    let cos_h_squared = 0.5 * (1.0 + cos_l);
    let a2 = alpha * alpha;
    let d = cos_h_squared * (a2 - 1.0) + 1.0;
    a2 / (std::f64::consts::PI * d * d) * cos_l
}

/// `integral of D(h) max(0, r.l) dl` over the sphere, numerically: the normalisation that makes
/// the kernel average radiance.
fn lobe_integral(alpha: f64) -> f64 {
    // In the polar angle theta of l around r; the lobe is at most ~10 alpha wide, so sample
    // finely near r.
    let steps = 4096;
    let r = DVec3::Z;
    let mut sum = 0.0;
    for i in 0..steps {
        let t = (i as f64 + 0.5) / steps as f64;
        // theta = (pi/2) t^2 concentrates the samples near the centre.
        let theta = std::f64::consts::FRAC_PI_2 * t * t;
        let dtheta = std::f64::consts::PI * t / steps as f64;
        let l = DVec3::new(theta.sin(), 0.0, theta.cos());
        sum += ggx_lobe(r, l, alpha) * 2.0 * std::f64::consts::PI * theta.sin() * dtheta;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every level of `map`'s chain (of 8 rows or more) holds the map's energy within 5%.
    fn assert_each_level_keeps_the_energy(map: &EnvMap) {
        let chain = map.glossy_chain(Tails::WholeSphere);
        let integral = |m: &EnvMap| m.integral(crate::env::Hemisphere::Full)[0];
        let reference = integral(map);
        for level in chain.levels.iter().filter(|l| l.height >= 8) {
            let e = integral(level);
            assert!(
                (e - reference).abs() < 0.05 * reference,
                "level {}x{}: {e} vs {reference}",
                level.width,
                level.height
            );
        }
    }

    #[test]
    fn a_constant_map_stays_constant() {
        let chain = EnvMap::constant(64, 32, [2.0; 3]).glossy_chain(Tails::WholeSphere);
        for level in &chain.levels {
            for t in &level.texels {
                assert!((t[0] - 2.0).abs() < 1e-3, "{t:?}");
            }
        }
    }

    #[test]
    fn the_centre_share_is_what_the_box_filter_gives() {
        let mut map = EnvMap::constant(128, 64, [0.01; 3]);
        map.texels[20 * 128 + 40] = [1e4; 3];
        let chain = map.glossy_chain(Tails::WholeSphere);
        assert!(chain.centre_share[0].iter().all(|&s| s == 1.0));
        let level = 2;
        let (width, share) = (chain.levels[level].width, &chain.centre_share[level]);
        let scale = 1 << level;
        // Around the bright texel its lobe is nearly all of the radiance; half the sphere
        // away the box-filtered rest is.
        let at = (20 / scale) * width + 40 / scale;
        let opposite = (44 / scale) * width + 104 / scale;
        assert!(share[at] < 0.1, "{}", share[at]);
        assert!(share[opposite] > 0.9, "{}", share[opposite]);
        assert!(share.iter().all(|s| (0.0..=1.0).contains(s)));
    }

    #[test]
    fn a_bright_patch_keeps_its_energy_in_groups() {
        // 40 x 12 texels of 1e3 (several groups of GROUP_CELL^2) over a dim sky.
        let mut map = EnvMap::constant(256, 128, [0.01; 3]);
        for y in 30..42 {
            for x in 100..140 {
                map.texels[y * 256 + x] = [1e3; 3];
            }
        }
        assert_each_level_keeps_the_energy(&map);
    }

    #[test]
    fn tails_above_the_horizon_leave_the_band_to_the_box_filter() {
        let mut map = EnvMap::constant(128, 64, [0.01; 3]);
        map.texels[40 * 128 + 40] = [1e4; 3]; // under the horizon
        let whole = map.glossy_chain(Tails::WholeSphere);
        let above = map.glossy_chain(Tails::AboveHorizon);
        // On level 3 the texel reaches one far above it only as a GGX tail, which the box
        // filter does not give.
        let width = whole.levels[3].width;
        let far = 2 * width + 40 / 8; // about 57 degrees above it
        assert!(whole.levels[3].texels[far][0] > above.levels[3].texels[far][0]);
        assert!(above.centre_share[3][(40 / 8) * width + 40 / 8] > 0.99);
    }

    #[test]
    fn a_bright_texel_spreads_with_the_lobe_and_keeps_its_energy() {
        let mut map = EnvMap::constant(128, 64, [0.01; 3]);
        map.texels[20 * 128 + 40] = [1e4; 3];
        assert_each_level_keeps_the_energy(&map);
    }
}
