//! Shadow maps for many lights: which lights share a map (shadow clusters), and each map's
//! orthographic projection.
//!
//! A shadow map costs a pass over every caster, whatever its resolution (on lavapipe the vertex
//! work per map dominates). Most of the lights a map is split into are dim: their shadows are
//! faint and blurred by their neighbours' anyway. So the lights are grouped into at most
//! `maps` clusters of nearby directions (energy-weighted k-means on the sphere: a bright light
//! pulls a cluster centre onto itself and keeps a map of its own, dim ones share), each cluster
//! gets one map rendered from its energy-weighted mean direction, and the light-batch shader
//! looks every light of a cluster up in that one map, filtered to the cluster's angular spread
//! (a percentage-closer soft shadow: the group's soft shadow, not the hard shadow of its mean).
//! With `maps >= lights` every light has its own map and nothing changes.

pub mod cells;
pub mod lod;

use std::ops::Range;

use glam::{Mat4, Vec3};

use crate::env::Light;
use crate::scene::Aabb;

/// Lights grouped by the shadow map they share.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowClusters {
    /// The lights, reordered so that each cluster's lights are consecutive.
    pub lights: Vec<Light>,
    /// For each light of `lights`, the index of its cluster.
    pub cluster_of: Vec<u32>,
    pub clusters: Vec<Cluster>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// Unit direction toward the lights: the energy-weighted mean of theirs.
    pub direction: Vec3,
    /// Indices into [`ShadowClusters::lights`].
    pub lights: Range<usize>,
    /// Energy-weighted RMS angle (radians) between the cluster's lights and `direction`; 0 for
    /// a single light.
    pub spread: f32,
    /// The luminance of its lights' irradiance, summed.
    pub energy: f64,
}

/// The default number of shadow maps for `light_count` lights: every light its own up to
/// this many, then shared.
pub fn default_shadow_maps(light_count: u32) -> u32 {
    light_count.clamp(1, DEFAULT_SHADOW_MAPS)
}

/// Chosen from `probelight bench --accuracy` (`tools/accuracy_report.md`).
pub const DEFAULT_SHADOW_MAPS: u32 = 32;

/// Lloyd iterations after seeding; the assignment is stable long before on real maps.
const ITERATIONS: usize = 16;

fn weight(light: &Light) -> f64 {
    let [r, g, b] = light.rgb.map(f64::from);
    // Luminance; zero-energy lights still need a cluster, so they weigh a little.
    (0.2126 * r + 0.7152 * g + 0.0722 * b).max(1e-30)
}

fn angle(a: Vec3, b: Vec3) -> f64 {
    f64::from(a.dot(b).clamp(-1.0, 1.0)).acos()
}

/// Groups `lights` into at most `maps` shadow clusters (at least one per light when
/// `maps >= lights.len()`). Deterministic.
pub fn cluster_lights(lights: &[Light], maps: usize) -> ShadowClusters {
    let n = lights.len();
    let k = maps.clamp(1, n.max(1));
    if k >= n {
        return ShadowClusters {
            lights: lights.to_vec(),
            cluster_of: (0..n as u32).collect(),
            clusters: lights
                .iter()
                .enumerate()
                .map(|(i, l)| Cluster {
                    direction: l.dir.normalize(),
                    lights: i..i + 1,
                    spread: 0.0,
                    energy: weight(l),
                })
                .collect(),
        };
    }
    let dirs: Vec<Vec3> = lights.iter().map(|l| l.dir.normalize()).collect();
    let weights: Vec<f64> = lights.iter().map(weight).collect();
    let centers = lloyd(&dirs, &weights, seed(&dirs, &weights, k));
    // Clusters (centre, members) in the order of their first light; empty ones dropped.
    let mut groups: Vec<(Vec3, Vec<usize>)> = centers
        .iter()
        .copied()
        .zip(assign(&dirs, &centers))
        .filter(|(_, members)| !members.is_empty())
        .collect();
    groups.sort_by_key(|(_, members)| members[0]);
    let mut result = ShadowClusters {
        lights: Vec::with_capacity(n),
        cluster_of: Vec::with_capacity(n),
        clusters: Vec::with_capacity(groups.len()),
    };
    for (index, (center, members)) in groups.iter().enumerate() {
        let start = result.lights.len();
        let direction = mean_direction(&dirs, &weights, members).unwrap_or(*center);
        let (mut sum_w, mut sum_w_angle2) = (0.0, 0.0);
        for &i in members {
            result.lights.push(lights[i]);
            result.cluster_of.push(index as u32);
            let a = angle(dirs[i], direction);
            sum_w += weights[i];
            sum_w_angle2 += weights[i] * a * a;
        }
        result.clusters.push(Cluster {
            direction,
            lights: start..result.lights.len(),
            spread: (sum_w_angle2 / sum_w).sqrt() as f32,
            energy: sum_w,
        });
    }
    result
}

/// [`cluster_lights`] for a scene with a ground: the lights above and below the horizon are
/// clustered apart (the maps shared out by light count, at least one each), so that no map
/// mixes light that reaches the whole scene with light that reaches the objects only past the
/// ground's edge (`Scene::horizon_band`).
pub fn cluster_lights_above_ground(lights: &[Light], maps: usize) -> ShadowClusters {
    let (above, below): (Vec<Light>, Vec<Light>) = lights.iter().partition(|l| l.dir.y >= 0.0);
    if above.is_empty() || below.is_empty() || maps < 2 {
        return cluster_lights(lights, maps);
    }
    let below_maps = ((maps * below.len()) as f64 / lights.len() as f64).round() as usize;
    let below_maps = below_maps.clamp(1, maps - 1);
    let mut clusters = cluster_lights(&above, maps - below_maps);
    let below = cluster_lights(&below, below_maps);
    let (light_offset, cluster_offset) = (clusters.lights.len(), clusters.clusters.len() as u32);
    clusters.lights.extend(below.lights);
    clusters
        .cluster_of
        .extend(below.cluster_of.iter().map(|c| c + cluster_offset));
    clusters
        .clusters
        .extend(below.clusters.into_iter().map(|c| Cluster {
            lights: c.lights.start + light_offset..c.lights.end + light_offset,
            ..c
        }));
    clusters
}

/// Weighted farthest-point seeding: the brightest light first, then each time the light with
/// the largest `weight * angle^2` to its nearest centre (k-means++ without the randomness).
fn seed(dirs: &[Vec3], weights: &[f64], k: usize) -> Vec<Vec3> {
    let brightest = (0..dirs.len())
        .max_by(|&a, &b| weights[a].total_cmp(&weights[b]))
        .unwrap_or(0);
    let mut centers = vec![dirs[brightest]];
    let mut distance2: Vec<f64> = dirs
        .iter()
        .map(|&d| angle(d, dirs[brightest]).powi(2))
        .collect();
    while centers.len() < k {
        let next = (0..dirs.len())
            .max_by(|&a, &b| (weights[a] * distance2[a]).total_cmp(&(weights[b] * distance2[b])))
            .unwrap_or(0);
        if distance2[next] == 0.0 {
            break; // every light sits on a centre already
        }
        centers.push(dirs[next]);
        for (d2, &d) in distance2.iter_mut().zip(dirs) {
            *d2 = d2.min(angle(d, dirs[next]).powi(2));
        }
    }
    centers
}

/// For each centre, the indices of the directions nearest to it, in increasing order.
fn assign(dirs: &[Vec3], centers: &[Vec3]) -> Vec<Vec<usize>> {
    let mut members = vec![Vec::new(); centers.len()];
    for (i, &d) in dirs.iter().enumerate() {
        members[nearest(centers, d)].push(i);
    }
    members
}

fn lloyd(dirs: &[Vec3], weights: &[f64], mut centers: Vec<Vec3>) -> Vec<Vec3> {
    for _ in 0..ITERATIONS {
        let members = assign(dirs, &centers);
        let mut moved = false;
        for (center, members) in centers.iter_mut().zip(&members) {
            if let Some(mean) = mean_direction(dirs, weights, members) {
                moved |= mean.dot(*center) < 1.0 - 1e-7;
                *center = mean;
            }
        }
        if !moved {
            break;
        }
    }
    centers
}

fn nearest(centers: &[Vec3], d: Vec3) -> usize {
    (0..centers.len())
        .max_by(|&a, &b| d.dot(centers[a]).total_cmp(&d.dot(centers[b])))
        .unwrap_or(0)
}

/// The normalised energy-weighted mean of the members' directions (`None` when they cancel).
fn mean_direction(dirs: &[Vec3], weights: &[f64], members: &[usize]) -> Option<Vec3> {
    let sum = members.iter().fold(glam::DVec3::ZERO, |s, &i| {
        s + dirs[i].as_dvec3() * weights[i]
    });
    (sum.length() > 1e-12 * members.iter().map(|&i| weights[i]).sum::<f64>())
        .then(|| sum.normalize().as_vec3())
}

/// A shadow map's orthographic projection, fitted to the casters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowProjection {
    /// World -> clip space of the map, depth in [0, 1].
    pub view_proj: Mat4,
    /// Side of one texel in metres.
    pub texel: f32,
    /// Metres between depth 0 and depth 1.
    pub depth_range: f32,
}

/// The orthographic shadow projection for light direction `dir` (toward the light), fitted to
/// the casters' bounds as seen from the light (x, y) and reaching back to the farthest
/// receiver (z), for a map of `resolution` texels.
pub fn fit_projection(
    dir: Vec3,
    casters: &Aabb,
    receivers: &Aabb,
    resolution: u32,
) -> ShadowProjection {
    let receivers = receivers.union(casters);
    let dir = dir.normalize();
    let up = if dir.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let center = casters.center();
    let view = Mat4::look_at_rh(center + dir, center, up);
    let (cmin, cmax) = light_space_bounds(&view, casters);
    let (rmin, _) = light_space_bounds(&view, &receivers);
    // Light-space z grows toward the light; near/far are distances along -z.
    let pad = 1e-3 * (cmax - cmin).length().max(1e-3);
    let near = -(cmax.z + pad);
    let far = -(rmin.z - pad);
    let proj = Mat4::orthographic_rh(
        cmin.x - pad,
        cmax.x + pad,
        cmin.y - pad,
        cmax.y + pad,
        near,
        far,
    );
    ShadowProjection {
        view_proj: proj * view,
        texel: ((cmax.x - cmin.x).max(cmax.y - cmin.y) + 2.0 * pad) / resolution as f32,
        depth_range: far - near,
    }
}

fn light_space_bounds(view: &Mat4, bounds: &Aabb) -> (Vec3, Vec3) {
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for corner in bounds.corners() {
        let p = view.transform_point3(corner);
        min = min.min(p);
        max = max.max(p);
    }
    (min, max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(dir: Vec3, e: f32) -> Light {
        Light {
            dir: dir.normalize(),
            rgb: [e; 3],
            spread: 0.0,
        }
    }

    fn ring(n: usize, e: f32) -> Vec<Light> {
        (0..n)
            .map(|i| {
                let a = i as f32 / n as f32 * std::f32::consts::TAU;
                light(Vec3::new(a.cos(), 0.5, a.sin()), e)
            })
            .collect()
    }

    #[test]
    fn as_many_maps_as_lights_keeps_every_light_alone() {
        let lights = ring(8, 1.0);
        let c = cluster_lights(&lights, 8);
        assert_eq!(c.lights, lights);
        assert_eq!(c.clusters.len(), 8);
        assert!(c
            .clusters
            .iter()
            .all(|c| c.spread == 0.0 && c.lights.len() == 1));
        assert_eq!(cluster_lights(&lights, 100).clusters.len(), 8);
    }

    #[test]
    fn clusters_partition_the_lights_and_keep_their_energy() {
        let mut lights = ring(64, 1.0);
        lights.push(light(Vec3::new(0.2, 1.0, 0.1), 1000.0));
        let c = cluster_lights(&lights, 8);
        assert!(c.clusters.len() <= 8 && c.clusters.len() >= 2);
        assert_eq!(c.lights.len(), lights.len());
        let covered: usize = c.clusters.iter().map(|c| c.lights.len()).sum();
        assert_eq!(covered, lights.len());
        for (index, cluster) in c.clusters.iter().enumerate() {
            for i in cluster.lights.clone() {
                assert_eq!(c.cluster_of[i], index as u32);
            }
        }
        let energy = |ls: &[Light]| ls.iter().map(|l| f64::from(l.rgb[0])).sum::<f64>();
        assert!((energy(&c.lights) - energy(&lights)).abs() < 1e-9);
    }

    #[test]
    fn a_bright_light_keeps_a_map_of_its_own() {
        let mut lights = ring(64, 1.0);
        let sun = light(Vec3::new(0.9, 0.6, 0.2), 1e4);
        lights.push(sun);
        let c = cluster_lights(&lights, 4);
        let own = c
            .clusters
            .iter()
            .find(|cl| c.lights[cl.lights.clone()].contains(&sun))
            .expect("the sun is in a cluster");
        assert!(own.direction.dot(sun.dir) > 0.999, "{:?}", own.direction);
        assert!(own.spread < 0.05, "spread {}", own.spread);
    }

    #[test]
    fn clustering_is_deterministic_and_handles_degenerate_sets() {
        let lights = ring(33, 1.0);
        assert_eq!(cluster_lights(&lights, 5), cluster_lights(&lights, 5));
        // Identical directions: one cluster is enough, whatever was asked.
        let same = vec![light(Vec3::Y, 1.0); 10];
        let c = cluster_lights(&same, 4);
        assert_eq!(c.clusters.len(), 1);
        assert_eq!(c.clusters[0].spread, 0.0);
        // Zero-energy lights still belong somewhere.
        let dark = vec![
            light(Vec3::X, 0.0),
            light(Vec3::Y, 0.0),
            light(Vec3::Z, 0.0),
        ];
        assert_eq!(cluster_lights(&dark, 2).lights.len(), 3);
        assert!(cluster_lights(&[], 4).clusters.is_empty());
    }

    #[test]
    fn the_projection_covers_the_casters() {
        let casters = Aabb {
            min: Vec3::new(-1.0, 0.0, -1.0),
            max: Vec3::new(1.0, 2.0, 1.0),
        };
        let p = fit_projection(Vec3::new(0.3, 1.0, 0.2), &casters, &casters, 512);
        for corner in casters.corners() {
            let c = p.view_proj.project_point3(corner);
            assert!(c.x.abs() <= 1.0 && c.y.abs() <= 1.0, "{c:?}");
            assert!((0.0..=1.0).contains(&c.z), "{c:?}");
        }
        assert!(p.texel > 0.0 && p.depth_range > 0.0);
    }
}
