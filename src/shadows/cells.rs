//! Where in each shadow map the casters can be: the nearest depth of any caster over a coarse
//! grid of [`CELLS`] x [`CELLS`] cells of the map's square. The light tiles
//! (`shaders/light_tiles.frag`) skip a map's lookup in a tile whose receivers lie in front of
//! the nearest caster of every cell their lookups can read: there the map can only say "lit".
//!
//! The grid is drawn on the CPU from boxes around small groups of the caster triangles as the
//! shadow pass draws them (the simplified copies of `super::lod`), so it is conservative: a
//! texel a triangle covers lies in its group's box, and no texel is nearer than the box's
//! nearest corner (the maps' projections are orthographic, and their raster bias only pushes
//! depths away). One box around all casters, as before this grid, left every ground tile
//! under the casters' box looking the map up; on the default scene 82% of the ground's lookups
//! found it lit.

use glam::{Mat4, Vec3};

use crate::scene::Aabb;

/// Cells per side of a map's grid.
pub const CELLS: usize = 32;

/// The depth of a cell that no caster reaches: beyond every lookup's reference (at most 1).
pub const NO_CASTER: f32 = 2.0;

/// Triangles per box of the finest level.
const TRIANGLES_PER_BOX: usize = 16;

/// At most this many box projections per set of lights (boxes x maps): with many maps the
/// grid is drawn from a coarser level, so that a new light set costs milliseconds.
const PROJECTION_BUDGET: usize = 1 << 16;

/// Boxes around groups of nearby caster triangles, finest level first; each coarser level
/// joins pairs of the one before (down to one box).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CasterBoxes {
    levels: Vec<Vec<Aabb>>,
}

impl CasterBoxes {
    /// The boxes of `casters` (positions and triangle indices of each caster as drawn into the
    /// maps): triangles sorted along a Morton curve of their centres within the casters'
    /// bounds, then grouped `TRIANGLES_PER_BOX` at a time.
    pub fn of(casters: &[(&[[f32; 3]], &[u32])]) -> CasterBoxes {
        let triangles: Vec<[[f32; 3]; 3]> = casters
            .iter()
            .flat_map(|&(positions, indices)| {
                indices.chunks_exact(3).filter_map(move |t| {
                    let corner = |i: u32| positions.get(i as usize).copied();
                    Some([corner(t[0])?, corner(t[1])?, corner(t[2])?])
                })
            })
            .collect();
        let drawn: usize = casters.iter().map(|(_, indices)| indices.len() / 3).sum();
        if triangles.len() < drawn || triangles.iter().flatten().flatten().any(|v| !v.is_finite()) {
            // A triangle the boxes cannot hold: it may cover any cell.
            let everywhere = Aabb {
                min: Vec3::NEG_INFINITY,
                max: Vec3::INFINITY,
            };
            return CasterBoxes {
                levels: vec![vec![everywhere]],
            };
        }
        if triangles.is_empty() {
            return CasterBoxes::default();
        }
        let triangle_boxes: Vec<Aabb> = triangles.iter().map(|t| Aabb::from_points(t)).collect();
        let bounds = union_of(&triangle_boxes);
        let extent = bounds.size().max(Vec3::splat(f32::MIN_POSITIVE));
        let mut order: Vec<(u32, usize)> = triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let centre = t.iter().map(|&p| Vec3::from(p)).sum::<Vec3>() / 3.0;
                let q = ((centre - bounds.min) / extent * 1023.0)
                    .clamp(Vec3::ZERO, Vec3::splat(1023.0));
                (morton3(q.x as u32, q.y as u32, q.z as u32), i)
            })
            .collect();
        order.sort_unstable();
        let finest: Vec<Aabb> = order
            .chunks(TRIANGLES_PER_BOX)
            .map(|group| {
                group
                    .iter()
                    .fold(Aabb::EMPTY, |b, &(_, i)| b.union(&triangle_boxes[i]))
            })
            .collect();
        let mut levels = vec![finest];
        while let Some(last) = levels.last().filter(|l| l.len() > 1) {
            let coarser = last.chunks(2).map(union_of).collect();
            levels.push(coarser);
        }
        CasterBoxes { levels }
    }

    /// The finest level whose boxes, projected into `maps` maps, stay within the budget.
    pub fn for_maps(&self, maps: usize) -> &[Aabb] {
        let fits = |level: &&Vec<Aabb>| level.len() * maps.max(1) <= PROJECTION_BUDGET;
        self.levels
            .iter()
            .find(fits)
            .or(self.levels.last())
            .map_or(&[], |l| l.as_slice())
    }
}

/// Floats of one map's grid with its coarser levels ([`nearest_caster_depths`]).
pub const MAP_FLOATS: usize = pyramid_floats(CELLS);

const fn pyramid_floats(side: usize) -> usize {
    if side <= 1 {
        1
    } else {
        side * side + pyramid_floats(side / 2)
    }
}

/// The grid of a map of projection `view_proj` (world -> clip, depth in [0, 1], uv = xy / 2 +
/// 1/2), row by row: each cell the nearest depth of the boxes whose uv rectangle touches it,
/// [`NO_CASTER`] where none does; then its coarser levels, each cell the nearest of the four
/// below it, down to one cell ([`MAP_FLOATS`] in all). A lookup's rectangle, however large,
/// then reads at most 2 x 2 cells of the level where a cell is as large as the rectangle.
pub fn nearest_caster_depths(view_proj: Mat4, boxes: &[Aabb]) -> Vec<f32> {
    let mut levels = finest_cells(view_proj, boxes);
    levels.reserve(MAP_FLOATS - levels.len());
    let (mut start, mut side) = (0, CELLS);
    while side > 1 {
        let half = side / 2;
        for y in 0..half {
            for x in 0..half {
                let at = |dx: usize, dy: usize| levels[start + (2 * y + dy) * side + 2 * x + dx];
                let nearest = at(0, 0).min(at(1, 0)).min(at(0, 1)).min(at(1, 1));
                levels.push(nearest);
            }
        }
        start += side * side;
        side = half;
    }
    levels
}

/// The finest level of [`nearest_caster_depths`].
fn finest_cells(view_proj: Mat4, boxes: &[Aabb]) -> Vec<f32> {
    let mut cells = vec![NO_CASTER; CELLS * CELLS];
    let side = CELLS as f32;
    for b in boxes {
        let (mut lo, mut hi, mut nearest) =
            ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2], f32::INFINITY);
        for corner in b.corners() {
            let ndc = view_proj.project_point3(corner);
            let uv = [ndc.x * 0.5 + 0.5, ndc.y * 0.5 + 0.5];
            for k in 0..2 {
                lo[k] = lo[k].min(uv[k]);
                hi[k] = hi[k].max(uv[k]);
            }
            nearest = nearest.min(ndc.z);
        }
        if !(lo.iter().chain(&hi).all(|v| v.is_finite()) && nearest.is_finite()) {
            // A box the projection cannot place: it may be anywhere.
            cells.fill(f32::NEG_INFINITY);
            continue;
        }
        // The cells the rectangle touches (none where it lies off the map).
        let first = |v: f32| (v * side).floor().clamp(0.0, side) as usize;
        let last = |v: f32| ((v * side).floor() + 1.0).clamp(0.0, side) as usize;
        for y in first(lo[1])..last(hi[1]) {
            for cell in
                &mut cells[y * CELLS + first(lo[0])..y * CELLS + last(hi[0]).max(first(lo[0]))]
            {
                *cell = cell.min(nearest);
            }
        }
    }
    cells
}

/// The smallest box holding all of `boxes`.
fn union_of(boxes: &[Aabb]) -> Aabb {
    boxes.iter().fold(Aabb::EMPTY, |b, x| b.union(x))
}

/// `x`, `y`, `z` (10 bits each) interleaved.
fn morton3(x: u32, y: u32, z: u32) -> u32 {
    let spread = |mut v: u32| {
        v &= 0x3ff;
        v = (v | (v << 16)) & 0x0300_00ff;
        v = (v | (v << 8)) & 0x0300_f00f;
        v = (v | (v << 4)) & 0x030c_30c3;
        (v | (v << 2)) & 0x0924_9249
    };
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two small triangles far apart on the ground (y = 0), seen from straight above by an
    /// orthographic map over [-1, 1]^2 whose depth runs from y = 1 (0) to y = -1 (1).
    fn two_triangles() -> (Vec<[f32; 3]>, Vec<u32>) {
        let positions = vec![
            [-0.9, 0.0, -0.9],
            [-0.8, 0.0, -0.9],
            [-0.9, 0.0, -0.8],
            [0.8, 0.5, 0.8],
            [0.9, 0.5, 0.8],
            [0.8, 0.5, 0.9],
        ];
        (positions, vec![0, 1, 2, 3, 4, 5])
    }

    fn top_down() -> Mat4 {
        // x -> u, z -> v, depth = (1 - y) / 2.
        Mat4::from_cols_array_2d(&[
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, -0.5, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.5, 1.0],
        ])
    }

    #[test]
    fn cells_hold_the_nearest_caster_where_casters_are_and_none_elsewhere() {
        let (positions, indices) = two_triangles();
        // Two casters of one triangle each: the finest level groups up to
        // `TRIANGLES_PER_BOX` triangles, so both share one box.
        let boxes = CasterBoxes::of(&[
            (&positions[..3], &indices[..3]),
            (&positions, &indices[3..]),
        ]);
        let finest = boxes.for_maps(1);
        assert_eq!(finest.len(), 1, "two triangles make one group");
        let grid = nearest_caster_depths(top_down(), finest);
        // One box around both: every cell between them holds their nearest depth (y = 0.5).
        let cell = |u: f32, v: f32| {
            grid[(v * CELLS as f32) as usize * CELLS + (u * CELLS as f32) as usize]
        };
        assert_eq!(cell(0.5, 0.5), 0.25);
        assert_eq!(cell(0.01, 0.01), NO_CASTER);
        // Separate boxes: the cells between the triangles are empty.
        let separate = [
            Aabb::from_points(&positions[..3]),
            Aabb::from_points(&positions[3..]),
        ];
        let grid = nearest_caster_depths(top_down(), &separate);
        let cell = |u: f32, v: f32| {
            grid[(v * CELLS as f32) as usize * CELLS + (u * CELLS as f32) as usize]
        };
        assert_eq!(cell(0.5, 0.5), NO_CASTER);
        assert_eq!(cell(0.07, 0.07), 0.5, "the ground triangle at y = 0");
        assert_eq!(cell(0.93, 0.93), 0.25, "the raised one at y = 0.5");
        // Every cell a triangle's corner projects into is marked.
        for p in &positions {
            let (u, v) = (p[0] * 0.5 + 0.5, p[2] * 0.5 + 0.5);
            assert!(cell(u, v) < NO_CASTER, "{p:?}");
        }
    }

    #[test]
    fn many_maps_draw_from_a_coarser_level_and_no_casters_mark_nothing() {
        let positions: Vec<[f32; 3]> = (0..3000)
            .map(|i| [(i % 100) as f32 * 0.01, (i / 100) as f32 * 0.01, 0.0])
            .collect();
        let indices: Vec<u32> = (0..2998).flat_map(|i| [i, i + 1, i + 2]).collect();
        let boxes = CasterBoxes::of(&[(&positions, &indices)]);
        let finest = boxes.for_maps(1).len();
        assert_eq!(finest, 2998usize.div_ceil(TRIANGLES_PER_BOX));
        assert!(boxes.for_maps(PROJECTION_BUDGET).len() <= 1);
        assert!(
            boxes.for_maps(PROJECTION_BUDGET / 8).len() * PROJECTION_BUDGET / 8
                <= PROJECTION_BUDGET
        );
        let empty = CasterBoxes::of(&[]);
        assert!(empty.for_maps(4).is_empty());
        assert!(nearest_caster_depths(top_down(), &[])
            .iter()
            .all(|&d| d == NO_CASTER));
    }

    #[test]
    fn each_coarser_level_holds_the_nearest_of_the_four_cells_below() {
        let (positions, _) = two_triangles();
        let separate = [
            Aabb::from_points(&positions[..3]),
            Aabb::from_points(&positions[3..]),
        ];
        let grid = nearest_caster_depths(top_down(), &separate);
        assert_eq!(grid.len(), MAP_FLOATS);
        let (mut start, mut side) = (0, CELLS);
        while side > 1 {
            let next = start + side * side;
            for y in 0..side / 2 {
                for x in 0..side / 2 {
                    let below = [(0, 0), (1, 0), (0, 1), (1, 1)]
                        .map(|(dx, dy)| grid[start + (2 * y + dy) * side + 2 * x + dx]);
                    let want = below.into_iter().fold(f32::INFINITY, f32::min);
                    assert_eq!(grid[next + y * side / 2 + x], want);
                }
            }
            start = next;
            side /= 2;
        }
        assert_eq!(
            grid[MAP_FLOATS - 1],
            0.25,
            "the one cell: the nearest caster of all"
        );
    }

    #[test]
    fn a_triangle_the_boxes_cannot_hold_marks_every_cell() {
        let (mut positions, indices) = two_triangles();
        positions[4][0] = f32::NAN;
        let boxes = CasterBoxes::of(&[(&positions, &indices)]);
        let grid = nearest_caster_depths(top_down(), boxes.for_maps(1));
        assert!(grid.iter().all(|&d| d == f32::NEG_INFINITY));
        let out_of_range = [0, 1, 7];
        let boxes = CasterBoxes::of(&[(&positions[..3], &out_of_range)]);
        let grid = nearest_caster_depths(top_down(), boxes.for_maps(1));
        assert!(grid.iter().all(|&d| d == f32::NEG_INFINITY));
    }

    /// The light tiles read the grids with the same layout (`light_tiles.frag`).
    #[test]
    fn the_shader_reads_the_grids_as_they_are_written() {
        let shader = include_str!("../../shaders/light_tiles.frag");
        let constant = |name: &str| {
            crate::vk::shaders::declared_constant::<usize>(shader, name)
                .unwrap_or_else(|| panic!("light_tiles.frag declares {name}"))
        };
        assert_eq!(constant("CASTER_CELLS"), CELLS);
        assert_eq!(constant("CASTER_MAP_FLOATS"), MAP_FLOATS);
        assert_eq!(1 << (constant("CASTER_LEVELS") - 1), CELLS);
    }

    #[test]
    fn a_box_the_projection_cannot_place_marks_every_cell() {
        let nan = Aabb {
            min: Vec3::splat(f32::NAN),
            max: Vec3::splat(f32::NAN),
        };
        let grid = nearest_caster_depths(top_down(), &[nan]);
        assert!(grid.iter().all(|&d| d == f32::NEG_INFINITY));
    }
}
