//! The scene's lights as the GPU reads them: sorted by the shadow map they share, each map
//! with its projection, and one copy of them per frame in flight.

use anyhow::Result;

use super::scene_gpu::SceneInputs;
use crate::passes::{GpuLight, GpuShadowMap};
use crate::shadows::{cluster_lights, cluster_lights_above_ground, fit_projection, lod};
use crate::vk::{Context, TexelBuffer};

/// One frame in flight's copy of the lights and their shadow maps.
pub(super) struct LightCopy {
    pub(super) lights: TexelBuffer,
    pub(super) shadow_maps: TexelBuffer,
    /// The `SceneGpu::shadow_generation` the copy holds.
    pub(super) generation: u64,
}

impl LightCopy {
    pub(super) fn new(ctx: &Context) -> Result<Self> {
        let mut lights = TexelBuffer::with_data(ctx, "lights", &[0; 16])?;
        let shadow_maps = TexelBuffer::with_data(ctx, "shadow maps", &[0; 16])
            .inspect_err(|_| lights.destroy(ctx))?;
        Ok(LightCopy {
            lights,
            shadow_maps,
            generation: 0,
        })
    }
}

/// The lights sorted by the shadow map they share, the maps (each with its orthographic
/// projection fitted to the casters and receivers), and each light's map.
pub(super) fn gpu_lights(inputs: &SceneInputs) -> (Vec<GpuLight>, Vec<GpuShadowMap>, Vec<u32>) {
    let clusters = if inputs.ground.is_some() {
        cluster_lights_above_ground(inputs.lights, inputs.shadow_maps as usize)
    } else {
        cluster_lights(inputs.lights, inputs.shadow_maps as usize)
    };
    let lights: Vec<GpuLight> = clusters
        .lights
        .iter()
        .zip(&clusters.cluster_of)
        .map(|(light, &map)| {
            let dir = light.dir.normalize();
            let hidden_by_ground = inputs.ground.is_some() && dir.y < 0.0;
            let spread = light.spread.max(0.0);
            GpuLight {
                direction: [
                    dir.x,
                    dir.y,
                    dir.z,
                    if hidden_by_ground {
                        -1.0 - spread
                    } else {
                        spread
                    },
                ],
                irradiance: [light.rgb[0], light.rgb[1], light.rgb[2], map as f32],
            }
        })
        .collect();
    let max_energy = clusters
        .clusters
        .iter()
        .map(|c| c.energy)
        .fold(0.0, f64::max);
    let runs = light_runs(&clusters.cluster_of, clusters.clusters.len());
    let maps: Vec<GpuShadowMap> = clusters
        .clusters
        .iter()
        .zip(runs)
        .map(|(cluster, run)| {
            let scale = if inputs.shadow_lod {
                lod::map_scale(cluster.energy, max_energy, inputs.shadow_resolution)
            } else {
                1.0
            };
            let projection = fit_projection(
                cluster.direction,
                &inputs.caster_bounds,
                &inputs.receiver_bounds,
                inputs.shadow_resolution,
            );
            let d = cluster.direction;
            GpuShadowMap {
                view_proj_rows: GpuShadowMap::view_proj_rows(&projection.view_proj),
                direction: [d.x, d.y, d.z, 0.0],
                params: [
                    projection.texel / scale,
                    cluster.spread.min(1.0).tan(),
                    projection.depth_range,
                    scale,
                ],
                lights: run,
                upward_irradiance: upward_irradiance(
                    &lights[run[0] as usize..(run[0] + run[1]) as usize],
                ),
            }
        })
        .collect();
    (lights, maps, clusters.cluster_of)
}

/// Each map's lights, a run of the lights sorted by map: its first light and its length
/// (`GpuShadowMap::lights`).
fn light_runs(map_of_light: &[u32], maps: usize) -> Vec<[u32; 4]> {
    let mut runs = vec![[0u32; 4]; maps];
    for (i, &map) in map_of_light.iter().enumerate().rev() {
        let run = &mut runs[map as usize];
        run[0] = i as u32;
        run[1] += 1;
    }
    runs
}

/// Angular spacing of `n` lights spread over `solid_angle`: the side of the patch each stands
/// for, `sqrt(solid_angle / n)` radians.
pub(super) fn light_spacing(n: usize, solid_angle: f32) -> f32 {
    (solid_angle / n.max(1) as f32).sqrt()
}

/// Whether a surface of `roughness` takes part of its specular lobe from the environment
/// reflection, under lights `spacing` radians apart: `reflection_weight` in `brdf.glsl` is
/// above 0 below alpha = spacing / 4. With room for the G-buffer's fp16 roughness (within
/// 1e-3) and the shader's fp32 arithmetic, so that no surface that reflects is missed.
pub(super) fn reflects_environment(roughness: f32, spacing: f32) -> bool {
    let alpha = (roughness - 1e-3).max(0.0).powi(2);
    alpha < 0.25 * spacing * 1.001
}

/// `sum E_i max(0, l_i.y)`: the irradiance of an upward-facing, unshadowed surface.
pub(super) fn upward_irradiance(lights: &[GpuLight]) -> [f32; 4] {
    let mut sum = [0.0f64; 3];
    for light in lights {
        let cos = light.direction[1].max(0.0) as f64;
        for (s, e) in sum.iter_mut().zip(light.irradiance) {
            *s += e as f64 * cos;
        }
    }
    [sum[0] as f32, sum[1] as f32, sum[2] as f32, 0.0]
}

/// What one shadow map serves (the overlay's shadow-map view says it).
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowMapSummary {
    pub map: u32,
    /// How many lights it shadows.
    pub lights: usize,
    /// Their share of all the lights' energy (luminance).
    pub energy_share: f64,
    /// The cluster's mean direction: degrees above the horizon, and azimuth in degrees (the
    /// lat-long map's u times 360).
    pub elevation_deg: f64,
    pub azimuth_deg: f64,
    /// RMS angular spread of its lights in degrees (0: a map of one light).
    pub spread_deg: f64,
    /// Side in texels of the corner of its layer it renders into (shadow level of detail).
    pub texels: u32,
}

impl std::fmt::Display for ShadowMapSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let lights = if self.lights == 1 { "light" } else { "lights" };
        write!(
            f,
            "map {}: {} {lights}, {:.1}% of the energy; toward {:.0}° up, azimuth {:.0}°; \
             spread {:.1}°; {}² texels",
            self.map,
            self.lights,
            100.0 * self.energy_share,
            self.elevation_deg,
            self.azimuth_deg,
            self.spread_deg,
            self.texels
        )
    }
}

/// The summary of map `map` of `maps`, shadowing `lights` (sorted by map, the map's index in
/// `irradiance.w`) at `resolution` texels per layer side; `None` past the last map.
pub(super) fn summarize(
    lights: &[GpuLight],
    maps: &[GpuShadowMap],
    map: u32,
    resolution: u32,
) -> Option<ShadowMapSummary> {
    let m = maps.get(map as usize)?;
    let energy =
        |l: &GpuLight| crate::env::luminance([l.irradiance[0], l.irradiance[1], l.irradiance[2]]);
    let total: f64 = lights.iter().map(energy).sum();
    let served: Vec<&GpuLight> = lights
        .iter()
        .filter(|l| l.irradiance[3] as u32 == map)
        .collect();
    let own: f64 = served.iter().map(|l| energy(l)).sum();
    let [x, y, z, _] = m.direction.map(f64::from);
    Some(ShadowMapSummary {
        map,
        lights: served.len(),
        energy_share: if total > 0.0 { own / total } else { 0.0 },
        elevation_deg: y.clamp(-1.0, 1.0).asin().to_degrees(),
        azimuth_deg: x.atan2(-z).to_degrees().rem_euclid(360.0),
        spread_deg: f64::from(m.params[1]).atan().to_degrees(),
        texels: (resolution as f32 * m.params[3]).round() as u32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(dir: [f32; 3], e: f32, map: u32) -> GpuLight {
        GpuLight {
            direction: [dir[0], dir[1], dir[2], 0.0],
            irradiance: [e, e, e, map as f32],
        }
    }

    fn map(dir: [f32; 3], tan_spread: f32, scale: f32) -> GpuShadowMap {
        GpuShadowMap {
            view_proj_rows: [[0.0; 4]; 3],
            direction: [dir[0], dir[1], dir[2], 0.0],
            params: [0.01, tan_spread, 10.0, scale],
            lights: [0; 4],
            upward_irradiance: [0.0; 4],
        }
    }

    /// `reflection_weight` of `brdf.glsl`, in f32 as the shader computes it.
    fn reflection_weight(roughness: f32, spacing: f32) -> f32 {
        let (edge0, edge1) = (0.125 * spacing, 0.25 * spacing);
        let t = ((roughness * roughness - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
        1.0 - t * t * (3.0 - 2.0 * t)
    }

    /// A record keeps the projection whole: its dropped last row is the orthographic one's.
    #[test]
    fn a_map_record_holds_its_projection() {
        let bounds = crate::scene::Aabb {
            min: glam::Vec3::new(-1.0, 0.0, -2.0),
            max: glam::Vec3::new(1.5, 2.0, 1.0),
        };
        let projection = fit_projection(glam::Vec3::new(0.3, 0.8, -0.2), &bounds, &bounds, 512);
        let record = GpuShadowMap {
            view_proj_rows: GpuShadowMap::view_proj_rows(&projection.view_proj),
            ..map([0.0, 1.0, 0.0], 0.0, 1.0)
        };
        assert_eq!(record.view_proj(), projection.view_proj);
    }

    #[test]
    fn a_surface_that_takes_any_of_the_reflection_is_found() {
        for lights in [16, 64, 256, 1024] {
            let spacing = light_spacing(lights, 2.0 * std::f32::consts::PI);
            let mut reflecting = 0;
            for step in 0..=10_000 {
                let roughness = step as f32 / 10_000.0;
                // Within the G-buffer's rounding of the roughness.
                for stored in [roughness - 4e-4, roughness, roughness + 4e-4] {
                    if reflection_weight(stored.max(0.0), spacing) > 0.0 {
                        assert!(reflects_environment(roughness, spacing), "{roughness}");
                        reflecting += 1;
                    }
                }
            }
            // And the rough surfaces are left out: at 64 lights (spacing 0.31) alpha < 0.078,
            // roughness < 0.28.
            assert!(!reflects_environment(0.5, spacing), "{lights} lights");
            assert!(reflecting > 0, "{lights} lights");
        }
        assert!(!reflects_environment(
            0.29,
            light_spacing(64, 2.0 * std::f32::consts::PI)
        ));
    }

    #[test]
    fn each_map_knows_its_run_of_lights() {
        let runs = light_runs(&[0, 0, 1, 2, 2, 2], 3);
        assert_eq!(runs, [[0, 2, 0, 0], [2, 1, 0, 0], [3, 3, 0, 0]]);
    }

    #[test]
    fn a_summary_counts_the_maps_lights_and_their_energy() {
        let up = [0.0, 1.0, 0.0];
        let east = [1.0, 0.0, 0.0];
        let lights = [light(up, 3.0, 0), light(up, 1.0, 0), light(east, 4.0, 1)];
        let maps = [map(up, 0.1, 0.5), map(east, 0.0, 1.0)];
        let first = summarize(&lights, &maps, 0, 1024).unwrap();
        assert_eq!((first.lights, first.texels), (2, 512));
        assert!((first.energy_share - 0.5).abs() < 1e-9);
        assert!((first.elevation_deg - 90.0).abs() < 1e-6);
        assert!((first.spread_deg - 0.1f64.atan().to_degrees()).abs() < 1e-4);
        let second = summarize(&lights, &maps, 1, 1024).unwrap();
        assert_eq!((second.lights, second.spread_deg), (1, 0.0));
        // +x is u = 0.25 of the lat-long map: azimuth 90 degrees.
        assert!((second.azimuth_deg - 90.0).abs() < 1e-6, "{second}");
        assert!(second
            .to_string()
            .starts_with("map 1: 1 light, 50.0% of the energy"));
        assert_eq!(summarize(&lights, &maps, 2, 1024), None);
    }
}
