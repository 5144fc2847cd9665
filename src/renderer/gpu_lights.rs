//! The scene's lights as the GPU reads them: sorted by the shadow map they share, each map
//! with its projection, and one copy of them per frame in flight.

use anyhow::Result;
use ash::vk;

use super::scene_gpu::SceneInputs;
use crate::env::Light;
use crate::passes::{GpuLight, GpuShadowMap};
use crate::shadows::{cluster_lights, cluster_lights_above_ground, fit_projection, lod};
use crate::vk::{Buffer, Context};

/// Writes `bytes` into the storage buffer `buffer` (the GPU done with it), replaced by a
/// larger one if they do not fit.
pub(super) fn overwrite(
    ctx: &Context,
    buffer: &mut Buffer,
    name: &str,
    bytes: &[u8],
) -> Result<()> {
    if bytes.len() as u64 <= buffer.size {
        buffer.mapped_mut()[..bytes.len()].copy_from_slice(bytes);
    } else {
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let larger = Buffer::with_data(ctx, name, bytes, usage)?;
        std::mem::replace(buffer, larger).destroy(ctx);
    }
    Ok(())
}

/// One frame in flight's copy of the lights and their shadow maps.
pub(super) struct LightCopy {
    pub(super) lights: Buffer,
    pub(super) shadow_maps: Buffer,
    /// The `SceneGpu::shadow_generation` the copy holds.
    pub(super) generation: u64,
}

impl LightCopy {
    pub(super) fn new(ctx: &Context) -> Result<Self> {
        let empty =
            |name| Buffer::with_data(ctx, name, &[0; 16], vk::BufferUsageFlags::STORAGE_BUFFER);
        Ok(LightCopy {
            lights: empty("lights")?,
            shadow_maps: empty("shadow maps")?,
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
    let lights = clusters
        .lights
        .iter()
        .zip(&clusters.cluster_of)
        .map(|(light, &map)| {
            let dir = light.dir.normalize();
            let hidden_by_ground = inputs.ground.is_some() && dir.y < 0.0;
            GpuLight {
                direction: [
                    dir.x,
                    dir.y,
                    dir.z,
                    if hidden_by_ground { 1.0 } else { 0.0 },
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
    let maps = clusters
        .clusters
        .iter()
        .map(|cluster| {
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
                view_proj: projection.view_proj.to_cols_array_2d(),
                direction: [d.x, d.y, d.z, 0.0],
                params: [
                    projection.texel / scale,
                    cluster.spread.min(1.0).tan(),
                    projection.depth_range,
                    scale,
                ],
            }
        })
        .collect();
    (lights, maps, clusters.cluster_of)
}

/// Angular spacing of `n` lights spread over `solid_angle`: the side of the patch each stands
/// for, `sqrt(solid_angle / n)` radians.
pub(super) fn light_spacing(n: usize, solid_angle: f32) -> f32 {
    (solid_angle / n.max(1) as f32).sqrt()
}

/// `sum E_i max(0, l_i.y)`: the irradiance of an upward-facing, unshadowed surface.
pub(super) fn upward_irradiance(lights: &[Light]) -> [f32; 4] {
    let mut sum = [0.0f64; 3];
    for light in lights {
        let cos = light.dir.normalize().y.max(0.0) as f64;
        for (s, e) in sum.iter_mut().zip(light.rgb) {
            *s += e as f64 * cos;
        }
    }
    [sum[0] as f32, sum[1] as f32, sum[2] as f32, 0.0]
}
