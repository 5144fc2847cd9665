//! Whether a mesh bounds solids with its faces turned outward, so that its back faces can be
//! culled.
//!
//! A line of sight from outside a solid enters it before it leaves, through a face turned
//! toward the eye. So where every part of a mesh is a closed surface wound counter-clockwise
//! seen from outside, and the eye (or a shadow map's plane) lies outside the mesh's box, the
//! nearest surface at every pixel is a front face: culling the back faces changes no pixel of
//! the G-buffer, and spares the rasteriser about half the triangles. In a shadow map it
//! changes only texels at a caster's outline, where the slope-scaled depth bias could put a
//! steep back face before the front face (relMSE 1.4e-5 on the default scene's image, none
//! without bias: `tests/shadows.rs`). A mesh that is open, non-manifold, wound inconsistently
//! or inside out is drawn with both sides.

use std::collections::HashMap;

use glam::Mat4;

use super::Aabb;

/// Whether all of `bounds` lies beyond the near plane of `view_proj` (Vulkan clip space, depth
/// 0 at the near plane): then the eye is outside the box and the near plane cuts nothing open,
/// so a solid inside the box shows only front faces. (A shadow map's orthographic projection
/// reaches past its casters on both sides: `crate::shadows::fit_projection`.)
pub fn seen_from_outside(view_proj: &Mat4, bounds: &Aabb) -> bool {
    bounds.corners().iter().all(|&corner| {
        let clip = *view_proj * corner.extend(1.0);
        clip.w > 0.0 && clip.z >= 0.0
    })
}

/// Whether triangles `indices` over `positions` (vertices at the same position, bit for bit,
/// are one point: seams in normals or texture coordinates do not open a surface) form closed
/// surfaces, each edge shared by exactly two triangles that run it in opposite directions, and
/// every part (triangles joined across their edges) encloses a positive volume (outward,
/// counter-clockwise winding).
/// Triangles with two corners at one point cover nothing and are left out.
pub fn is_outward_solid(positions: &[[f32; 3]], indices: &[u32]) -> bool {
    if indices.is_empty() || !indices.len().is_multiple_of(3) {
        return false;
    }
    let point = point_ids(positions, indices);
    let triangles: Vec<[u32; 3]> = indices
        .chunks_exact(3)
        .map(|t| {
            [
                point[t[0] as usize],
                point[t[1] as usize],
                point[t[2] as usize],
            ]
        })
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .collect();
    if triangles.is_empty() {
        return false;
    }
    match part_volumes(positions, &triangles) {
        Some(volumes) => volumes.into_iter().all(|volume| volume > 0.0),
        None => false,
    }
}

/// For each vertex, the first vertex of `indices` at its position (vertices no triangle uses
/// keep their own index).
fn point_ids(positions: &[[f32; 3]], indices: &[u32]) -> Vec<u32> {
    let mut first_at = HashMap::with_capacity(positions.len());
    let mut point: Vec<u32> = (0..positions.len() as u32).collect();
    for &i in indices {
        point[i as usize] = *first_at
            .entry(positions[i as usize].map(f32::to_bits))
            .or_insert(i);
    }
    point
}

/// The signed volume of each part (triangles joined across their edges), positive where the
/// part's triangles wind counter-clockwise seen from outside; `None` unless every directed
/// edge occurs once and its reverse once (closed, manifold, consistently wound). Parts are
/// joined by edges, not by corners: a solid touching an inside-out one at a corner must not
/// pass on their summed volume.
fn part_volumes(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Option<Vec<f64>> {
    let key = |from: u32, to: u32| (u64::from(from) << 32) | u64::from(to);
    // Each directed edge with its triangle, and each reversed: sorted, entry i of the one is
    // the edge that entry i of the other runs the other way, if the surface is closed.
    let mut edges: Vec<(u64, u32)> = Vec::with_capacity(3 * triangles.len());
    let mut reversed: Vec<(u64, u32)> = Vec::with_capacity(3 * triangles.len());
    for (t, &[a, b, c]) in triangles.iter().enumerate() {
        for (from, to) in [(a, b), (b, c), (c, a)] {
            edges.push((key(from, to), t as u32));
            reversed.push((key(to, from), t as u32));
        }
    }
    edges.sort_unstable_by_key(|&(edge, _)| edge);
    reversed.sort_unstable_by_key(|&(edge, _)| edge);
    if edges.windows(2).any(|w| w[0].0 == w[1].0) {
        return None;
    }
    // Union-find over the triangles, each joined to the one across each of its edges.
    let mut parent: Vec<u32> = (0..triangles.len() as u32).collect();
    fn root(parent: &mut [u32], mut t: u32) -> u32 {
        while parent[t as usize] != t {
            // Path halving: each step points the triangle at its grandparent.
            let grandparent = parent[parent[t as usize] as usize];
            parent[t as usize] = grandparent;
            t = grandparent;
        }
        t
    }
    for (&(edge, t), &(reverse, across)) in edges.iter().zip(&reversed) {
        if edge != reverse {
            return None;
        }
        let (rt, ra) = (root(&mut parent, t), root(&mut parent, across));
        parent[rt as usize] = ra;
    }
    // Each part's volume about a corner of its root triangle, which keeps the terms small.
    let at = |v: u32| glam::DVec3::from(positions[v as usize].map(f64::from));
    let mut volume: Vec<Option<f64>> = vec![None; triangles.len()];
    for (t, &[a, b, c]) in triangles.iter().enumerate() {
        let part = root(&mut parent, t as u32);
        let origin = at(triangles[part as usize][0]);
        let (pa, pb, pc) = (at(a) - origin, at(b) - origin, at(c) - origin);
        *volume[part as usize].get_or_insert(0.0) += pa.dot(pb.cross(pc)) / 6.0;
    }
    Some(volume.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube at `offset`, counter-clockwise from outside, with each face's four corners
    /// its own vertices (as a mesh with flat normals has them).
    fn cube(offset: [f32; 3]) -> (Vec<[f32; 3]>, Vec<u32>) {
        let corner = |i: u32| {
            let [x, y, z] = [i & 1, (i >> 1) & 1, (i >> 2) & 1].map(|b| b as f32);
            [x + offset[0], y + offset[1], z + offset[2]]
        };
        // Corner bits: x = 1, y = 2, z = 4; each face counter-clockwise from outside.
        let faces = [
            [0, 2, 3, 1], // z = 0
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        for face in faces {
            let base = positions.len() as u32;
            positions.extend(face.map(corner));
            indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        }
        (positions, indices)
    }

    fn flipped(indices: &[u32]) -> Vec<u32> {
        indices.chunks(3).flat_map(|t| [t[0], t[2], t[1]]).collect()
    }

    /// `other`'s vertices appended to `positions`; returns its indices into them.
    fn append(positions: &mut Vec<[f32; 3]>, other: (Vec<[f32; 3]>, Vec<u32>)) -> Vec<u32> {
        let base = positions.len() as u32;
        positions.extend(other.0);
        other.1.iter().map(|i| i + base).collect()
    }

    #[test]
    fn a_cube_with_split_corners_is_an_outward_solid() {
        let (positions, indices) = cube([0.0; 3]);
        assert!(is_outward_solid(&positions, &indices));
    }

    #[test]
    fn inside_out_open_or_inconsistent_surfaces_are_not() {
        let (positions, indices) = cube([0.0; 3]);
        assert!(
            !is_outward_solid(&positions, &flipped(&indices)),
            "inside out"
        );
        assert!(
            !is_outward_solid(&positions, &indices[6..]),
            "a face missing"
        );
        let mut one_face_flipped = indices.clone();
        one_face_flipped[..6].copy_from_slice(&flipped(&indices[..6]));
        assert!(
            !is_outward_solid(&positions, &one_face_flipped),
            "one face flipped"
        );
        let doubled = [indices.clone(), indices.clone()].concat();
        assert!(!is_outward_solid(&positions, &doubled), "every face twice");
        assert!(!is_outward_solid(&positions, &[]), "nothing");
    }

    #[test]
    fn every_part_must_be_outward() {
        let (mut positions, mut indices) = cube([0.0; 3]);
        let far = append(&mut positions, cube([3.0, 0.0, 0.0]));
        let mut two = indices.clone();
        two.extend(&far);
        assert!(is_outward_solid(&positions, &two), "two cubes");
        // One part inside out: the total volume is 0, and culling would hide that part.
        indices.extend(flipped(&far));
        assert!(
            !is_outward_solid(&positions, &indices),
            "one cube inside out"
        );
    }

    #[test]
    fn a_solid_touching_an_inside_out_one_at_a_corner_is_not_one() {
        // The big cube's corner (2, 2, 2) is the small cube's corner (0, 0, 0): joined by
        // corners they would make one part of positive volume.
        let (big_positions, big) = cube([0.0; 3]);
        let big_positions: Vec<[f32; 3]> =
            big_positions.iter().map(|p| p.map(|c| 2.0 * c)).collect();
        let mut positions = big_positions;
        let small = append(&mut positions, cube([2.0; 3]));
        let mut indices = big.clone();
        indices.extend(flipped(&small));
        assert!(!is_outward_solid(&positions, &indices));
        let mut both_outward = big;
        both_outward.extend(small);
        assert!(is_outward_solid(&positions, &both_outward));
    }

    #[test]
    fn two_solids_sharing_an_edge_are_not_manifold() {
        let (mut positions, mut indices) = cube([0.0; 3]);
        // A second cube touching the first along its edge x = 1, y = 1.
        let other = append(&mut positions, cube([1.0, 1.0, 0.0]));
        indices.extend(other);
        assert!(!is_outward_solid(&positions, &indices));
    }

    #[test]
    fn a_box_is_seen_from_outside_only_beyond_the_near_plane() {
        let view = Mat4::look_at_rh(
            glam::Vec3::new(0.0, 0.0, 5.0),
            glam::Vec3::ZERO,
            glam::Vec3::Y,
        );
        let view_proj = Mat4::perspective_rh(1.0, 1.0, 0.5, 100.0) * view;
        let around = |min: f32, max: f32| Aabb {
            min: glam::Vec3::splat(min),
            max: glam::Vec3::splat(max),
        };
        assert!(seen_from_outside(&view_proj, &around(-1.0, 1.0)));
        // The eye inside the box, and the near plane (at z = 4.5) cutting into it.
        assert!(!seen_from_outside(&view_proj, &around(-6.0, 6.0)));
        assert!(!seen_from_outside(&view_proj, &around(-1.0, 4.7)));
    }

    #[test]
    fn degenerate_triangles_are_left_out() {
        let (positions, mut indices) = cube([0.0; 3]);
        indices.extend([0, 0, 1, 2, 2, 2]);
        assert!(is_outward_solid(&positions, &indices));
    }
}
