//! Median cut (Debevec 2005, "A Median Cut Algorithm for Light Probe Sampling").
//!
//! Regions are rectangles of the lat-long map, restricted to the hemisphere's rows. A region
//! is cut across its longer side, the width measured on the sphere (`columns * 2pi/W *
//! sin(theta)` at the region's middle row, against `rows * pi/H`), at the texel boundary that
//! best halves its energy `sum Y dw` (luminance `Y`, from an f64 summed-area table). Instead
//! of splitting every region once per round (which only gives powers of two), the most
//! energetic region is split next, so any `N` works.

use super::region::{partition, Geometry, Rect, Sat, Split};
use crate::env::map::{luminance, EnvMap};

/// `n` regions of the band of `map` that `geometry` covers.
pub(super) fn regions(map: &EnvMap, geometry: &Geometry, n: usize) -> Vec<Rect> {
    let energy = Sat::<1>::build(map, geometry, |_, y, texel| {
        [luminance(texel) * geometry.dw[y]]
    });
    let e = |r: Rect| energy.sum(r)[0];
    partition(geometry.whole(), n, |r| {
        if r.width() * r.height() == 1 {
            return None;
        }
        let halves = if cut_across_columns(map, r) {
            r.cut_x(balanced_cut(r.x0, r.x1, |c| e(Rect { x1: c, ..r }), e(r)))
        } else {
            r.cut_y(balanced_cut(r.y0, r.y1, |c| e(Rect { y1: c, ..r }), e(r)))
        };
        Some(Split {
            priority: e(r),
            halves,
        })
    })
}

/// True when the region is to be cut by a column boundary: it is wider than tall on the
/// sphere, or it is one row high. (Only meaningful for regions of more than one texel.)
fn cut_across_columns(map: &EnvMap, r: Rect) -> bool {
    if r.width() == 1 || r.height() == 1 {
        return r.height() == 1;
    }
    let middle_theta = std::f64::consts::PI * (r.y0 + r.y1) as f64 / (2.0 * map.height as f64);
    let width = r.width() as f64 * std::f64::consts::TAU / map.width as f64 * middle_theta.sin();
    let height = r.height() as f64 * std::f64::consts::PI / map.height as f64;
    width > height
}

/// The boundary `lo < c < hi` whose prefix sum `prefix(c)` (non-decreasing in `c`) is closest
/// to half of `total`; the middle when the region is black. Needs `hi - lo >= 2`.
fn balanced_cut(lo: usize, hi: usize, prefix: impl Fn(usize) -> f64, total: f64) -> usize {
    if total <= 0.0 {
        return lo + (hi - lo) / 2;
    }
    let half = total / 2.0;
    // First c in (lo, hi) with prefix(c) >= half, by bisection.
    let (mut a, mut b) = (lo + 1, hi - 1);
    while a < b {
        let mid = a + (b - a) / 2;
        if prefix(mid) >= half {
            b = mid;
        } else {
            a = mid + 1;
        }
    }
    if a > lo + 1 && (half - prefix(a - 1)) < (prefix(a) - half) {
        a - 1
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::balanced_cut;

    #[test]
    fn balanced_cut_halves_a_ramp_and_a_spike() {
        static RAMP: [f64; 4] = [1.0, 1.0, 1.0, 1.0];
        let prefix = |values: &'static [f64]| move |c: usize| values[..c].iter().sum::<f64>();
        assert_eq!(balanced_cut(0, 4, prefix(&RAMP), 4.0), 2);
        static SPIKE: [f64; 5] = [0.1, 0.1, 10.0, 0.1, 0.1];
        let c = balanced_cut(0, 5, prefix(&SPIKE), 10.4);
        assert!(
            c == 2 || c == 3,
            "cut {c} should be at an edge of the spike"
        );
        assert_eq!(balanced_cut(0, 6, |_| 0.0, 0.0), 3);
    }
}
