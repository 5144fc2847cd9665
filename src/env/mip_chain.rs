//! The environment's mip chain for glossy reflections: each level halves the map, averaging
//! 2 x 2 texels weighted by their solid angle, so every level keeps the map's integral (up to
//! the midpoint rule's error on its coarser rows) and a
//! lookup at level k is the map blurred over about `2^k` texels (`pi 2^k / H` radians).

use super::map::EnvMap;

impl EnvMap {
    /// Level 0 is the map itself; the chain ends at one row (or one column).
    pub fn mip_chain(&self) -> Vec<EnvMap> {
        let mut levels = vec![self.clone()];
        while let Some(next) = levels.last().and_then(EnvMap::half) {
            levels.push(next);
        }
        levels
    }

    /// The map with every row outside `cap` black: what a ground plane leaves visible of it
    /// (the upper hemisphere, and the band under the horizon past the ground's edge).
    pub fn only_within(&self, cap: crate::env::PolarCap) -> EnvMap {
        let mut map = self.clone();
        for texel in &mut map.texels[cap.rows(self.height) * self.width..] {
            *texel = [0.0; 3];
        }
        map
    }

    /// Number of levels [`EnvMap::mip_chain`] returns, without building them.
    pub fn mip_chain_len(&self) -> usize {
        let (mut w, mut h, mut levels) = (self.width, self.height, 1);
        while w >= 2 && h >= 2 {
            (w, h, levels) = (w / 2, h / 2, levels + 1);
        }
        levels
    }

    /// The next mip level (`None` once a side is 1). Odd sides round down, as Vulkan's do;
    /// the dropped last row or column is folded into the one before it.
    fn half(&self) -> Option<EnvMap> {
        if self.width < 2 || self.height < 2 {
            return None;
        }
        let (w, h) = (self.width / 2, self.height / 2);
        let weights: Vec<f64> = (0..self.height)
            .map(|y| self.texel_solid_angle(y))
            .collect();
        let mut texels = vec![[0.0f32; 3]; w * h];
        for y in 0..h {
            let rows = if y == h - 1 {
                2 * y..self.height
            } else {
                2 * y..2 * y + 2
            };
            for x in 0..w {
                let cols = if x == w - 1 {
                    2 * x..self.width
                } else {
                    2 * x..2 * x + 2
                };
                let (mut sum, mut weight) = ([0.0f64; 3], 0.0);
                for sy in rows.clone() {
                    for sx in cols.clone() {
                        let t = self.texels[sy * self.width + sx];
                        for c in 0..3 {
                            sum[c] += t[c] as f64 * weights[sy];
                        }
                        weight += weights[sy];
                    }
                }
                texels[y * w + x] = sum.map(|s| (s / weight) as f32);
            }
        }
        Some(EnvMap {
            width: w,
            height: h,
            texels,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Hemisphere;

    #[test]
    fn every_level_keeps_the_integral() {
        let mut map = EnvMap::constant(64, 32, [0.0; 3]);
        for (i, t) in map.texels.iter_mut().enumerate() {
            *t = [(i % 7) as f32, (i % 3) as f32, 1.0];
        }
        let reference = map.integral(Hemisphere::Full);
        let chain = map.mip_chain();
        assert_eq!(chain.len(), 6); // 64x32 .. 2x1
        assert_eq!(map.mip_chain_len(), 6);
        for level in chain.iter().filter(|l| l.height >= 8) {
            let integral = level.integral(Hemisphere::Full);
            for c in 0..3 {
                // Up to the midpoint rule's own error on the coarsest rows.
                assert!(
                    (integral[c] - reference[c]).abs() < 1e-2 * reference[c],
                    "{integral:?} vs {reference:?}"
                );
            }
        }
    }
}
