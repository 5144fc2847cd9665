//! What the partitioning methods share: texel geometry, rectangles of texels, summed-area
//! tables, the greedy "split the best region next" loop, and turning regions into lights.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::DVec3;

use super::{rms_angle, Light, LightPosition};
use crate::env::map::{luminance, EnvMap};

/// Per-row and per-column trigonometry of a band of the map's rows, so that per-texel
/// directions and solid angles cost no trigonometry.
pub(super) struct Geometry {
    pub width: usize,
    /// The first row of the band (the rows above it are in the tables but never partitioned).
    first_row: usize,
    /// The end of the band: the rows `0..rows` of the map, counted from the top, are tabled.
    pub rows: usize,
    /// Texel solid angle `dw` of each row.
    pub dw: Vec<f64>,
    sin_theta: Vec<f64>,
    cos_theta: Vec<f64>,
    sin_phi: Vec<f64>,
    cos_phi: Vec<f64>,
}

impl Geometry {
    /// The rows `rows` of `map` (a polar cap from the top, or a band under the horizon).
    pub fn new(map: &EnvMap, rows: std::ops::Range<usize>) -> Geometry {
        let (first_row, rows) = (rows.start, rows.end);
        let theta = |y: usize| std::f64::consts::PI * (y as f64 + 0.5) / map.height as f64;
        let phi = |x: usize| std::f64::consts::TAU * (x as f64 + 0.5) / map.width as f64;
        Geometry {
            width: map.width,
            first_row,
            rows,
            dw: (0..rows).map(|y| map.texel_solid_angle(y)).collect(),
            sin_theta: (0..rows).map(|y| theta(y).sin()).collect(),
            cos_theta: (0..rows).map(|y| theta(y).cos()).collect(),
            sin_phi: (0..map.width).map(|x| phi(x).sin()).collect(),
            cos_phi: (0..map.width).map(|x| phi(x).cos()).collect(),
        }
    }

    /// The unit direction through the centre of texel `(x, y)` (the contract's mapping).
    pub fn direction(&self, x: usize, y: usize) -> DVec3 {
        let s = self.sin_theta[y];
        DVec3::new(s * self.sin_phi[x], self.cos_theta[y], -s * self.cos_phi[x])
    }

    pub fn whole(&self) -> Rect {
        Rect {
            x0: 0,
            x1: self.width,
            y0: self.first_row,
            y1: self.rows,
        }
    }
}

/// Texels `x0..x1` by `y0..y1` (ends exclusive) of the lat-long map; never empty.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Rect {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
}

impl Rect {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }

    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }

    /// The two halves of a cut before column `x0 < c < x1`.
    pub fn cut_x(&self, c: usize) -> [Rect; 2] {
        [Rect { x1: c, ..*self }, Rect { x0: c, ..*self }]
    }

    /// The two halves of a cut before row `y0 < c < y1`.
    pub fn cut_y(&self, c: usize) -> [Rect; 2] {
        [Rect { y1: c, ..*self }, Rect { y0: c, ..*self }]
    }
}

/// A summed-area table of `K` f64 quantities per texel over the hemisphere's rows.
pub(super) struct Sat<const K: usize> {
    stride: usize,
    /// `(rows + 1) x (width + 1)`; entry `(y, x)` sums texels `0..x` by `0..y`.
    table: Vec<[f64; K]>,
}

impl<const K: usize> Sat<K> {
    /// Builds the table of `value(x, y, texel)` over the texels in `geometry`.
    pub fn build(
        map: &EnvMap,
        geometry: &Geometry,
        value: impl Fn(usize, usize, [f32; 3]) -> [f64; K],
    ) -> Sat<K> {
        let stride = geometry.width + 1;
        let mut table = vec![[0.0; K]; stride * (geometry.rows + 1)];
        for y in 0..geometry.rows {
            let mut row_sum = [0.0; K];
            for x in 0..geometry.width {
                let v = value(x, y, map.texels[y * map.width + x]);
                for k in 0..K {
                    row_sum[k] += v[k];
                }
                let above = table[y * stride + x + 1];
                table[(y + 1) * stride + x + 1] = std::array::from_fn(|k| above[k] + row_sum[k]);
            }
        }
        Sat { stride, table }
    }

    pub fn sum(&self, r: Rect) -> [f64; K] {
        let at = |x: usize, y: usize| self.table[y * self.stride + x];
        let (a, b, c, d) = (
            at(r.x1, r.y1),
            at(r.x0, r.y1),
            at(r.x1, r.y0),
            at(r.x0, r.y0),
        );
        std::array::from_fn(|k| a[k] - b[k] - c[k] + d[k])
    }
}

/// How a method would split a region: its two halves and how much splitting it is worth.
pub(super) struct Split {
    pub priority: f64,
    pub halves: [Rect; 2],
}

/// Partitions `root` into at most `n` regions: repeatedly splits the region whose planned
/// split has the highest priority (ties: the oldest region). Regions `plan` cannot split
/// (single texels) stay whole, so fewer than `n` regions come back only when every region is
/// a single texel.
pub(super) fn partition(root: Rect, n: usize, plan: impl Fn(Rect) -> Option<Split>) -> Vec<Rect> {
    let mut finished = Vec::new();
    let mut queue = BinaryHeap::new();
    let mut next_seq = 0u64;
    let mut push =
        |rect: Rect, queue: &mut BinaryHeap<Pending>, finished: &mut Vec<Rect>| match plan(rect) {
            Some(split) => {
                queue.push(Pending {
                    rect,
                    split,
                    seq: next_seq,
                });
                next_seq += 1;
            }
            None => finished.push(rect),
        };
    push(root, &mut queue, &mut finished);
    while finished.len() + queue.len() < n {
        let Some(best) = queue.pop() else { break };
        for half in best.split.halves {
            push(half, &mut queue, &mut finished);
        }
    }
    finished.extend(queue.into_iter().map(|p| p.rect));
    finished
}

struct Pending {
    rect: Rect,
    split: Split,
    seq: u64,
}

impl Ord for Pending {
    fn cmp(&self, other: &Self) -> Ordering {
        self.split
            .priority
            .total_cmp(&other.split.priority)
            .then_with(|| other.seq.cmp(&self.seq))
    }
}

impl PartialOrd for Pending {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Pending {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Pending {}

/// A region of a partition, with its energy `sum Y dw` summed row by row so that a light can
/// be drawn from it ([`SampledRegion::light`]) without summing its texels again.
pub(super) struct SampledRegion {
    rect: Rect,
    /// `row_ends[i]`: the energy of the region's rows `y0..=y0 + i`.
    row_ends: Vec<f64>,
}

impl SampledRegion {
    pub fn new(map: &EnvMap, geometry: &Geometry, rect: Rect) -> SampledRegion {
        let mut sum = 0.0;
        let row_ends = (rect.y0..rect.y1)
            .map(|y| {
                sum += (rect.x0..rect.x1)
                    .map(|x| texel_energy(map, geometry, x, y))
                    .sum::<f64>();
                sum
            })
            .collect();
        SampledRegion { rect, row_ends }
    }

    /// The region's light: at its centroid, or for [`LightPosition::Stratified`] at a texel
    /// drawn from its energy ([`SampledRegion::sampled_light`]). Either way summed texel by
    /// texel (not from a table) so that the lights together carry the hemisphere's integral
    /// to rounding.
    pub fn light(&self, map: &EnvMap, geometry: &Geometry, position: LightPosition) -> Light {
        match position {
            LightPosition::Stratified { frame } => {
                let u = stratified_point(self.rect, frame);
                self.sampled_light(map, geometry, u)
                    .unwrap_or_else(|| centroid_light(map, geometry, &self.rect))
            }
            LightPosition::Centroid => centroid_light(map, geometry, &self.rect),
        }
    }

    /// The light at the texel where the region's cumulative energy (row by row) passes the
    /// fraction `u`, carrying that texel's radiance divided by its share of the region's
    /// energy: `L(t) Y_r / Y(t)`. The mean over uniform `u` of such a light's response
    /// `f(w) rgb` is the region's `sum L f dw` exactly, for any response `f` (shadowed, clamped
    /// cosines included), which a light at the centroid only approximates. `None` for a black
    /// region.
    fn sampled_light(&self, map: &EnvMap, geometry: &Geometry, u: f64) -> Option<Light> {
        let r = self.rect;
        let total = *self.row_ends.last()?;
        if total <= 0.0 {
            return None;
        }
        let target = u * total;
        // The first row whose end passes the target has energy (rounding can leave the target
        // at the very end: then the last row with energy).
        let row = self
            .row_ends
            .partition_point(|&end| end <= target)
            .min(self.row_ends.partition_point(|&end| end < total));
        let y = r.y0 + row;
        let mut sum = if row == 0 {
            0.0
        } else {
            self.row_ends[row - 1]
        };
        let energy = |x: usize| texel_energy(map, geometry, x, y);
        let x = (r.x0..r.x1)
            .find(|&x| {
                let e = energy(x);
                sum += e;
                e > 0.0 && sum > target
            })
            .or_else(|| (r.x0..r.x1).rev().find(|&x| energy(x) > 0.0))?;
        let texel = map.texels[y * map.width + x];
        let scale = total / energy(x) * geometry.dw[y];
        Some(Light {
            dir: geometry.direction(x, y).as_vec3(),
            rgb: texel.map(|c| (f64::from(c) * scale) as f32),
            spread: 0.0,
        })
    }
}

/// A texel's energy `Y dw`.
fn texel_energy(map: &EnvMap, geometry: &Geometry, x: usize, y: usize) -> f64 {
    luminance(map.texels[y * map.width + x]) * geometry.dw[y]
}

/// Frame `frame`'s point in [0, 1): the van der Corput sequence (base 2, from frame 0), shifted
/// by an offset hashed from the region (Cranley-Patterson rotation), so that regions do not
/// move in step.
fn stratified_point(r: Rect, frame: u32) -> f64 {
    let mut h = (r.x0 as u64) ^ (r.y0 as u64) << 16 ^ (r.x1 as u64) << 32 ^ (r.y1 as u64) << 48;
    // splitmix64's finaliser.
    h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^= h >> 31;
    let offset = (h >> 11) as f64 / (1u64 << 53) as f64;
    (f64::from(frame.reverse_bits()) / 2f64.powi(32) + offset).fract()
}

/// The light at region `r`'s luminance-weighted centroid, carrying its `sum L dw`.
fn centroid_light(map: &EnvMap, geometry: &Geometry, r: &Rect) -> Light {
    let mut rgb = [0.0f64; 3];
    let mut weighted = DVec3::ZERO;
    let mut energy = 0.0;
    let mut area = DVec3::ZERO;
    for y in r.y0..r.y1 {
        let dw = geometry.dw[y];
        for x in r.x0..r.x1 {
            let texel = map.texels[y * map.width + x];
            let w = geometry.direction(x, y);
            for c in 0..3 {
                rgb[c] += texel[c] as f64 * dw;
            }
            let y = luminance(texel) * dw;
            weighted += w * y;
            energy += y;
            area += w * dw;
        }
    }
    let dir = weighted
        .try_normalize()
        .or(area.try_normalize())
        .unwrap_or(DVec3::Y);
    Light {
        dir: dir.as_vec3(),
        rgb: rgb.map(|c| c as f32),
        spread: rms_angle(weighted, energy) as f32,
    }
}
