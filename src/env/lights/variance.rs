//! Variance minimisation (after Viriyothai & Debevec 2009, "Variance Minimization Light
//! Probe Sampling").
//!
//! Like median cut this splits rectangles of the lat-long map, but each region is cut where
//! the two halves' summed variance is least (every boundary across either side is tried), and
//! the region whose best cut lowers the total variance most is split next.
//!
//! The variance is that of the unit directions `w` of the region's texels weighted by their
//! energy `e = Y dw`: `V = sum e |w - c|^2 = E - |m|^2 / E` with `E = sum e`, `m = sum e w`
//! and `c = m / E`, measured on the sphere (Viriyothai & Debevec use lat-long distances with a
//! `cos(latitude)` weight instead). Four f64 summed-area tables (`E` and `m`) make each
//! candidate cut O(1). This is the quantity that matters for the irradiance a light stands
//! for: a region shading as `n . m` becomes a light shading as `n . c E / |c|`, off by
//! `E - |m|`, about `V / 2` for compact regions.

use super::region::{partition, Geometry, Rect, Sat, Split};
use crate::env::map::{luminance, EnvMap};

/// `n` regions of the band of `map` that `geometry` covers.
pub(super) fn regions(map: &EnvMap, geometry: &Geometry, n: usize) -> Vec<Rect> {
    let moments = Sat::<4>::build(map, geometry, |x, y, texel| {
        let e = luminance(texel) * geometry.dw[y];
        let w = geometry.direction(x, y) * e;
        [e, w.x, w.y, w.z]
    });
    let variance = |r: Rect| {
        let [e, mx, my, mz] = moments.sum(r);
        if e > 0.0 {
            (e - (mx * mx + my * my + mz * mz) / e).max(0.0)
        } else {
            0.0
        }
    };
    partition(geometry.whole(), n, |r| {
        let across_columns = (r.x0 + 1..r.x1).map(|c| r.cut_x(c));
        let across_rows = (r.y0 + 1..r.y1).map(|c| r.cut_y(c));
        let (cost, halves) = across_columns
            .chain(across_rows)
            .map(|halves| (variance(halves[0]) + variance(halves[1]), halves))
            // min_by keeps the first of equal costs: deterministic, and columns first.
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        Some(Split {
            priority: variance(r) - cost,
            halves,
        })
    })
}
