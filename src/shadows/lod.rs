//! Shadow level of detail: what each shadow map costs follows what it can show.
//!
//! - **Casters**: a shadow map resolves nothing smaller than a texel, while every map of a
//!   batch draws every caster triangle again (on lavapipe the vertex work of the instanced draw
//!   runs on one thread: the 69k-triangle bunny costs ~17 ms per map). Each caster is drawn into
//!   the maps as a simplified copy whose surface stays within [`ERROR_TEXELS`] of the finest
//!   texel any of its maps can have.
//! - **Resolution**: a map whose lights carry a small share of the brightest map's energy casts
//!   a faint shadow, and (shared by a cluster) a soft one. It renders into a corner of its layer,
//!   [`map_scale`] of the side, down to [`MIN_MAP_SCALE`].
//!
//! Both measured on the references at 256 lights (`tools/accuracy_report.md`).

use crate::scene::{Aabb, Mesh};

/// Simplification error allowed, in texels of the finest shadow map: below the light-batch
/// shader's smallest normal offset (0.75 texel), so that a simplified surface never rises above
/// the lit surface it stands for (shadow acne). Measured on the bunny (69k triangles, 256
/// lights, 1024^2): 0.5 texel keeps 21k triangles, 1 keeps 10.6k, 2 keeps 4.6k, at relMSE
/// +0.0%, +0.0%, +0.3%; but on the studio at 256^2, 1 texel leaks light under the spot (relMSE
/// x5) where 0.5 does not (+0.2%).
pub const ERROR_TEXELS: f32 = 0.5;

/// A map's resolution follows its energy share to this power. 1 (linear) was measured +7% on
/// the studio; 0.5 within 3% of full resolution on every reference.
const MAP_SCALE_EXPONENT: f64 = 0.5;

/// The smallest share of the side a map renders into. A quarter holds every reference within
/// 3%; a sixteenth breaks the studio's contact shadows (relMSE x25).
pub const MIN_MAP_SCALE: f32 = 0.25;

/// The fewest texels on a side a map renders into: below this, light leaks under the
/// objects (the studio at 256^2 with dim maps at 64^2: relMSE 0.097, at 256^2 throughout
/// 0.019).
pub const MIN_MAP_TEXELS: u32 = 256;

/// The smallest texel (metres) a map of `resolution` fitted to `casters` can have: a map spans
/// at least the middle side of the casters' box, whichever way it looks.
pub fn finest_texel(casters: &Aabb, resolution: u32) -> f32 {
    let size = casters.max - casters.min;
    let mut sides = [size.x, size.y, size.z];
    sides.sort_by(f32::total_cmp);
    sides[1].max(sides[2] * 1e-3) / resolution.max(1) as f32
}

/// The simplification error allowed for casters of maps of side `resolution` over
/// `caster_bounds`: [`ERROR_TEXELS`] of the finest texel, or none without level of detail.
pub fn caster_error(caster_bounds: &Aabb, resolution: u32, level_of_detail: bool) -> f32 {
    if level_of_detail {
        ERROR_TEXELS * finest_texel(caster_bounds, resolution)
    } else {
        0.0
    }
}

/// What a caster draws into the shadow maps: positions only, and triangles into them.
#[derive(Clone, Debug, PartialEq)]
pub struct CasterGeometry {
    pub positions: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
}

/// `mesh` for the shadow maps: vertices that share a position are merged (seams in normals or
/// texture coordinates do not matter to depth, and would stop the simplifier), then the surface
/// is simplified with at most `max_error` metres of deviation, its open borders kept in place so
/// that no light leaks through a crack. A `max_error` that is not positive only merges. The
/// triangles come in the order that reuses the most transformed vertices (`reuse_order`).
pub fn caster_geometry(mesh: &Mesh, max_error: f32) -> CasterGeometry {
    let mut caster = simplified(mesh, max_error);
    caster.indices = crate::scene::lod::reuse_order(&caster.indices, caster.positions.len());
    caster
}

fn simplified(mesh: &Mesh, max_error: f32) -> CasterGeometry {
    let merged = merge_positions(mesh);
    if max_error.is_nan() || max_error <= 0.0 || merged.indices.is_empty() {
        return merged;
    }
    let bytes: &[u8] = bytemuck::cast_slice(&merged.positions);
    let Ok(adapter) = meshopt::VertexDataAdapter::new(bytes, 12, 0) else {
        return merged;
    };
    let indices = meshopt::simplify(
        &merged.indices,
        &adapter,
        0,
        max_error,
        meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::LockBorder,
        None,
    );
    if indices.is_empty() {
        return merged;
    }
    CasterGeometry {
        positions: merged.positions,
        indices,
    }
}

/// One vertex per distinct position (compared bit for bit), the triangles re-indexed.
fn merge_positions(mesh: &Mesh) -> CasterGeometry {
    let mut first_of = std::collections::HashMap::new();
    let mut positions = Vec::new();
    let indices = mesh
        .indices
        .iter()
        .map(|&i| {
            let p = mesh.positions[i as usize];
            *first_of.entry(p.map(f32::to_bits)).or_insert_with(|| {
                positions.push(p);
                positions.len() as u32 - 1
            })
        })
        .collect();
    CasterGeometry { positions, indices }
}

/// The share of its layer's side (`resolution` texels) a map of `energy` renders into, when
/// the brightest map has `max_energy`: `(energy / max_energy)^0.5` rounded down to a power of
/// two, at least [`MIN_MAP_SCALE`] and [`MIN_MAP_TEXELS`]; 1 for the brightest.
pub fn map_scale(energy: f64, max_energy: f64, resolution: u32) -> f32 {
    if max_energy.is_nan() || max_energy <= 0.0 || energy.is_nan() || energy < 0.0 {
        return 1.0;
    }
    let wanted = (energy / max_energy).powf(MAP_SCALE_EXPONENT).min(1.0);
    let scale = 2f64.powi(wanted.log2().floor() as i32);
    let floor =
        f64::from(MIN_MAP_SCALE).max(f64::from(MIN_MAP_TEXELS) / f64::from(resolution.max(1)));
    scale.max(floor).min(1.0) as f32
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::scene::Material;

    /// A flat `n` x `n` grid of quads over the unit square, with a seam: every vertex twice.
    fn grid(n: u32) -> Mesh {
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        let at = |x: u32, z: u32| [x as f32 / n as f32, 0.0, z as f32 / n as f32];
        for z in 0..n {
            for x in 0..n {
                let base = positions.len() as u32;
                positions.extend([at(x, z), at(x + 1, z), at(x + 1, z + 1), at(x, z + 1)]);
                indices.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
            }
        }
        Mesh {
            name: "grid".into(),
            bounds: Aabb::from_points(&positions),
            normals: vec![[0.0, 1.0, 0.0]; positions.len()],
            texcoords: Vec::new(),
            colors: Vec::new(),
            positions,
            indices,
            material: Material::default(),
            casts_shadow: true,
            is_ground: false,
        }
    }

    #[test]
    fn a_flat_grid_simplifies_to_a_few_triangles_with_its_border_kept() {
        let mesh = grid(16);
        let merged = caster_geometry(&mesh, 0.0);
        assert_eq!(
            merged.indices.len(),
            mesh.indices.len(),
            "merging drops no triangle"
        );
        assert_eq!(merged.positions.len(), 17 * 17, "one vertex per grid point");
        let simplified = caster_geometry(&mesh, 1e-3);
        let kept = simplified.indices.len();
        assert!(kept < mesh.indices.len() / 4, "{kept} indices kept");
        // Every index points at a vertex.
        assert!(simplified
            .indices
            .iter()
            .all(|&i| (i as usize) < simplified.positions.len()));
        // The border is locked: every border vertex of the grid is still used, so the
        // simplified surface covers the same square.
        let used: Vec<Vec3> = simplified
            .indices
            .iter()
            .map(|&i| Vec3::from(simplified.positions[i as usize]))
            .collect();
        for k in 0..=16 {
            let t = k as f32 / 16.0;
            for corner in [Vec3::new(t, 0.0, 0.0), Vec3::new(0.0, 0.0, t)] {
                assert!(used.iter().any(|p| p.distance(corner) < 1e-6), "{corner}");
            }
        }
    }

    #[test]
    fn no_error_allowed_keeps_every_triangle() {
        let mesh = grid(4);
        let kept = caster_geometry(&mesh, f32::NAN);
        assert_eq!(kept.indices.len(), mesh.indices.len());
    }

    #[test]
    fn the_finest_texel_is_the_middle_side_over_the_resolution() {
        let casters = Aabb {
            min: Vec3::ZERO,
            max: Vec3::new(4.0, 1.0, 2.0),
        };
        assert_eq!(finest_texel(&casters, 1024), 2.0 / 1024.0);
        let flat = Aabb {
            min: Vec3::ZERO,
            max: Vec3::new(4.0, 0.0, 0.0),
        };
        assert!(
            finest_texel(&flat, 1024) > 0.0,
            "a degenerate box still has a texel"
        );
    }

    #[test]
    fn map_scales_are_powers_of_two_that_grow_with_energy() {
        assert_eq!(map_scale(1.0, 1.0, 1024), 1.0);
        assert_eq!(map_scale(0.25, 1.0, 1024), 0.5);
        assert_eq!(map_scale(0.2, 1.0, 1024), 0.25);
        assert_eq!(map_scale(0.0, 1.0, 1024), MIN_MAP_SCALE);
        assert_eq!(map_scale(1.0, 0.0, 1024), 1.0);
        assert_eq!(map_scale(f64::NAN, 1.0, 1024), 1.0);
        // Never below MIN_MAP_TEXELS on a side: small maps keep their resolution.
        assert_eq!(map_scale(0.0, 1.0, 512), 0.5);
        assert_eq!(map_scale(0.0, 1.0, 256), 1.0);
        assert_eq!(map_scale(0.0, 1.0, 128), 1.0);
        let mut last = 0.0;
        for i in 0..=100 {
            let s = map_scale(f64::from(i) / 100.0, 1.0, 1024);
            assert!(s >= last && (s.log2().fract() == 0.0), "{s}");
            last = s;
        }
    }
}
