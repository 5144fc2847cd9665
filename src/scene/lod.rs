//! Geometry level of detail for the G-buffer: a mesh finer than the pixels it covers is drawn
//! simplified.
//!
//! On lavapipe the vertex work of a draw runs on one thread, so a mesh's triangles cost the
//! G-buffer pass about the same whether they cover the screen or a few pixels: the 69k-triangle
//! bunny of `tests/reference/spot_bunny_warehouse` covers about 40 x 40 pixels of its 128 x 128
//! image (some 40 triangles a pixel) and was half of that frame's time. At upload each mesh gets
//! a chain of simplified copies (indices into its own vertices, so one vertex buffer serves
//! all), each allowed twice the surface error of the one before; each frame draws the coarsest
//! copy whose error, projected at the mesh's nearest point, stays under [`ERROR_PIXELS`] of a
//! (supersampled) pixel.

use glam::{Mat4, Vec3, Vec4Swizzles};

use super::solid::is_outward_solid;
use super::{Aabb, Mesh};

/// Surface error allowed, in pixels of the G-buffer (a sample with SSAA). Measured on the
/// bunny reference (128 x 128, pixels 17 mm at the bunny, 64 lights), relMSE against the mesh
/// in full: 0.1 draws its 24k-triangle copy (1.6 mm) at SSAA 1, -0.4%, and its 41k one (0.6
/// mm) at SSAA 2, +0.0%; the G-buffer pass took 0.45-0.55x the time (`bench` of that scene,
/// 64 lights, 8 maps of 256^2, three interleaved runs). Copies simplified without their
/// borders locked: 2 mm (0.12 pixel) +2.4%, 4 mm (0.24 pixel) +19%.
pub const ERROR_PIXELS: f32 = 0.1;

/// The errors tried, growing by sqrt 2, as shares of the mesh's bounding-box diagonal.
const FIRST_ERROR: f32 = 1.0 / 4096.0;
const LAST_ERROR: f32 = 1.0 / 16.0;

/// A copy is kept when it has at most this share of the triangles of the last one kept.
const MIN_REDUCTION: f32 = 0.7;

/// One copy of a mesh: its triangles' range in the mesh's index buffer and a bound on its
/// surface's distance from the mesh (metres; 0 for the mesh itself).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodLevel {
    pub first_index: u32,
    pub index_count: u32,
    pub error: f32,
    /// Whether the copy bounds solids turned outward, so that its back faces may be culled
    /// (`crate::scene::solid`).
    pub solid: bool,
}

/// The index buffer of `mesh` with its simplified copies after its own indices, and the
/// copies, finest (the mesh itself) first. Open borders stay in place, so that no background
/// shows through a crack.
pub fn lod_chain(mesh: &Mesh) -> (Vec<u32>, Vec<LodLevel>) {
    let vertex_count = mesh.positions.len();
    let mut indices = reuse_order(&mesh.indices, vertex_count);
    // What the next copy is simplified from: the last copy kept, in its own triangle order.
    let mut last_kept = mesh.indices.clone();
    let mut levels = vec![LodLevel {
        first_index: 0,
        index_count: indices.len() as u32,
        error: 0.0,
        solid: is_outward_solid(&mesh.positions, &mesh.indices),
    }];
    let diagonal = (mesh.bounds.max - mesh.bounds.min).length();
    let positions: &[u8] = bytemuck::cast_slice(&mesh.positions);
    let Ok(adapter) = meshopt::VertexDataAdapter::new(positions, 12, 0) else {
        return (indices, levels);
    };
    if mesh.indices.is_empty() || !diagonal.is_finite() || diagonal <= 0.0 {
        return (indices, levels);
    }
    // Normals weigh in, so that shading creases survive as long as the surface does.
    let normals: Vec<f32> = if mesh.normals.len() == mesh.positions.len() {
        mesh.normals.iter().flatten().copied().collect()
    } else {
        vec![0.0; 3 * mesh.positions.len()]
    };
    let locks = vec![false; mesh.positions.len()];
    // Each copy is simplified from the last one kept (far cheaper than from the mesh: a 1M-
    // triangle mesh took 11.5 s in full, each time), by what its error may still grow, so
    // that the errors add up to at most the one it is allowed.
    let mut error = FIRST_ERROR * diagonal;
    while error <= LAST_ERROR * diagonal {
        let kept = *levels.last().expect("level 0");
        let mut grown = 0.0;
        let simplified = meshopt::simplify_with_attributes_and_locks(
            &last_kept,
            &adapter,
            &normals,
            &[0.5; 3],
            12,
            &locks,
            0,
            error - kept.error,
            meshopt::SimplifyOptions::ErrorAbsolute | meshopt::SimplifyOptions::LockBorder,
            Some(&mut grown),
        );
        if !simplified.is_empty()
            && simplified.len() as f32 <= MIN_REDUCTION * kept.index_count as f32
        {
            levels.push(LodLevel {
                first_index: indices.len() as u32,
                index_count: simplified.len() as u32,
                error: kept.error + grown.max(0.0),
                // Each copy is checked: simplification can pinch a solid, or collapse the
                // few faulty faces that kept the mesh from being one.
                solid: is_outward_solid(&mesh.positions, &simplified),
            });
            indices.extend(reuse_order(&simplified, vertex_count));
            last_kept = simplified;
        }
        error *= std::f32::consts::SQRT_2;
    }
    (indices, levels)
}

/// `indices` (a triangle list of `vertex_count` vertices) with the triangles reordered so that
/// consecutive ones share vertices (meshopt's vertex-cache optimisation). lavapipe transforms a
/// vertex again unless it is among those it transformed lately: the bunny's 29.6k-triangle
/// copy ran the vertex shader 51.7k times in its own order and 19.1k times in this one, and
/// the G-buffer pass took 0.79x the time (`render --stats`, `view --orbit` per pass).
pub fn reuse_order(indices: &[u32], vertex_count: usize) -> Vec<u32> {
    meshopt::optimize_vertex_cache(indices, vertex_count)
}

/// How many pixels one metre spans at the nearest point of `bounds` under `view_proj`, for
/// an image `height` pixels high; `None` where the box reaches the camera's plane.
pub fn pixels_per_metre(view_proj: &Mat4, bounds: &Aabb, height: u32) -> Option<f32> {
    // Clip w is the view-space depth, linear in the position, so its least value over the box
    // is at a corner; clip y is (1 / tan(fov / 2)) times view-space y.
    let w_row = view_proj.row(3);
    let y_row = view_proj.row(1);
    let nearest = (0..8)
        .map(|corner| {
            let pick = |bit: usize, min: f32, max: f32| if corner & bit == 0 { min } else { max };
            let p = Vec3::new(
                pick(1, bounds.min.x, bounds.max.x),
                pick(2, bounds.min.y, bounds.max.y),
                pick(4, bounds.min.z, bounds.max.z),
            );
            w_row.xyz().dot(p) + w_row.w
        })
        .fold(f32::INFINITY, f32::min);
    (nearest.is_finite() && nearest > 1e-4)
        .then(|| 0.5 * height as f32 * y_row.xyz().length() / nearest)
}

/// The coarsest of `levels` whose error stays under [`ERROR_PIXELS`] at `pixels_per_metre`
/// (`None`: the mesh itself).
pub fn choose(levels: &[LodLevel], pixels_per_metre: Option<f32>) -> LodLevel {
    let finest = levels[0];
    let Some(scale) = pixels_per_metre else {
        return finest;
    };
    levels
        .iter()
        .rev()
        .find(|level| level.error * scale <= ERROR_PIXELS)
        .copied()
        .unwrap_or(finest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Material;

    /// A sphere of `rings` x `segments` quads, radius 1 at the origin.
    fn sphere(rings: u32, segments: u32) -> Mesh {
        let mut positions = Vec::new();
        for r in 0..=rings {
            let theta = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..=segments {
                let phi = std::f32::consts::TAU * s as f32 / segments as f32;
                positions.push([
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                ]);
            }
        }
        let mut indices = Vec::new();
        let row = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let (a, b) = (r * row + s, r * row + s + 1);
                let (c, d) = (a + row, b + row);
                indices.extend_from_slice(&[a, c, b, b, c, d]);
            }
        }
        Mesh {
            name: "sphere".into(),
            normals: positions.clone(),
            positions,
            texcoords: Vec::new(),
            colors: Vec::new(),
            indices,
            material: Material::default(),
            bounds: Aabb {
                min: Vec3::splat(-1.0),
                max: Vec3::splat(1.0),
            },
            casts_shadow: true,
            is_ground: false,
        }
    }

    #[test]
    fn the_chain_starts_with_the_mesh_and_gets_coarser() {
        let mesh = sphere(64, 128);
        let (indices, levels) = lod_chain(&mesh);
        assert_eq!(levels[0].index_count as usize, mesh.indices.len());
        assert!(levels.len() > 3, "{levels:?}");
        for pair in levels.windows(2) {
            assert!(pair[1].index_count < pair[0].index_count, "{levels:?}");
            assert!(pair[1].error > pair[0].error);
            assert_eq!(
                pair[1].first_index,
                pair[0].first_index + pair[0].index_count
            );
        }
        let last = levels.last().unwrap();
        assert_eq!(indices.len() as u32, last.first_index + last.index_count);
        assert!(indices.iter().all(|&i| (i as usize) < mesh.positions.len()));
    }

    #[test]
    fn a_far_mesh_draws_a_coarser_copy_than_a_near_one() {
        let mesh = sphere(64, 128);
        let (_, levels) = lod_chain(&mesh);
        let view_proj = |distance: f32| {
            let proj = Mat4::perspective_rh(40f32.to_radians(), 1.0, 0.01, 100.0);
            let view = Mat4::look_at_rh(Vec3::new(0.0, 0.0, distance), Vec3::ZERO, Vec3::Y);
            proj * view
        };
        let near = pixels_per_metre(&view_proj(3.0), &mesh.bounds, 512);
        let far = pixels_per_metre(&view_proj(30.0), &mesh.bounds, 512);
        // 512 pixels over 2 tan(20 deg) x 2 m at the nearest corner, 2 m from the camera.
        let expected = 0.5 * 512.0 / 20f32.to_radians().tan() / 2.0;
        assert!(
            (near.unwrap() - expected).abs() < 1e-3 * expected,
            "{near:?}"
        );
        let (near, far) = (choose(&levels, near), choose(&levels, far));
        assert!(far.index_count < near.index_count, "{near:?} {far:?}");
        // The camera inside the box: the mesh itself.
        let inside = pixels_per_metre(&view_proj(0.5), &mesh.bounds, 512);
        assert_eq!(inside, None);
        assert_eq!(choose(&levels, inside), levels[0]);
    }
}
