//! Progressive refinement of a still image: the mean of K frames, each shaded with a new
//! sub-pixel jitter and a new light set (`render --accumulate K`).
//!
//! One frame has two error floors that more lights cannot lower: the silhouettes, sampled once
//! per pixel (or S x S times with SSAA) where the reference box-filters them, and each light
//! standing at its region's centroid: a surface that sees part of a region (a clamped cosine,
//! a penumbra) gets all or none of it. Frame k therefore moves the camera by a sub-pixel
//! offset (the Halton (2, 3) sequence: the offsets cover the pixel evenly for any K, so the
//! mean converges to the box filter) and moves each region's light to a texel drawn from the
//! region's energy, stratified over the frames and reweighted so that the mean of the frames
//! is unbiased ([`FrameLights::light_set`]). Frame 0 is the plain frame: `--accumulate 1` is a plain
//! render. The mean is kept on the GPU
//! (`passes::accumulate`), as in the window, so that the PNG is the tone-mapped mean.

use anyhow::{bail, Result};
use glam::{Mat4, Vec2};

use crate::env::{Light, LightPosition, Method, Partition};
use crate::frame::{self, FrameCaches, RenderedFrame};
use crate::job::Job;
use crate::passes::accumulate::RunningMean;
use crate::renderer::Renderer;
use crate::vk::{Executor, FrameTimings};

/// The most frames `--accumulate` takes.
pub const MAX_FRAMES: u32 = 65536;

/// Frames a `render` accumulates unless `--accumulate` says otherwise: a still image is the
/// mean of this many frames, as a still window refines itself. With the default 64 lights
/// and SSAA 1, 16 frames bring every diffuse scene of `tests/reference` under relMSE 0.003
/// (the studio, the hardest, 0.0078 after one frame, 0.0035 after 8, 0.0026 after 16) for
/// about 3x the wall time of one frame (the time goes to the first frame's pipelines).
pub const RENDER_FRAMES: u32 = 16;

/// The i-th element (from 1) of the van der Corput sequence in `base`: in [0, 1).
fn radical_inverse(mut i: u32, base: u32) -> f32 {
    let mut result = 0.0f64;
    let mut scale = 1.0 / f64::from(base);
    while i > 0 {
        result += f64::from(i % base) * scale;
        i /= base;
        scale /= f64::from(base);
    }
    result as f32
}

/// Frame k's offset in samples of the supersampled grid, each in [-0.5, 0.5): none for the
/// first frame, then Halton (2, 3).
pub fn jitter(k: u32) -> (f32, f32) {
    if k == 0 {
        return (0.0, 0.0);
    }
    (radical_inverse(k, 2) - 0.5, radical_inverse(k, 3) - 0.5)
}

/// Frame k's `view_proj` for `settings`: moved by [`jitter`]`(k)` of one sample, not of one
/// output pixel. With SSAA S each of a pixel's S x S samples then moves within its own cell,
/// and the mean converges to the pixel's box filter; a jitter of a whole output pixel would
/// widen the filter to (2S - 1) / S pixels and blur every edge (measured on the studio
/// reference, SSAA 2, 64 lights: relMSE 0.0075 after one frame, 0.0146 after 16).
pub fn frame_view_projection(view_proj: Mat4, k: u32, settings: &frame::FrameSettings) -> Mat4 {
    Mat4::from_translation(jitter_ndc(k, settings).extend(0.0)) * view_proj
}

/// Frame k's [`jitter`] in normalised device coordinates: the translation
/// [`frame_view_projection`] puts in front of the camera's projection.
pub fn jitter_ndc(k: u32, settings: &frame::FrameSettings) -> Vec2 {
    let samples = settings.ssaa.max(1);
    pixels_to_ndc(
        jitter(k),
        settings.width * samples,
        settings.height * samples,
    )
}

/// `offset` pixels on an image of `width` x `height`, in normalised device coordinates.
pub fn pixels_to_ndc(offset: (f32, f32), width: u32, height: u32) -> Vec2 {
    Vec2::new(
        2.0 * offset.0 / width as f32,
        2.0 * offset.1 / height as f32,
    )
}

/// The light sets of one job's still-view frames, drawn from the job's partition of its map
/// (made at the first frame that needs it, then kept).
#[derive(Default)]
pub struct FrameLights {
    /// None for the uniform grid, which has one placement only.
    partition: std::cell::OnceCell<Option<Partition>>,
}

impl FrameLights {
    /// The lights of frame k of `frames`: the job's own for k = 0 (the best single frame);
    /// then frames 1..K-1 each put every region's light at a texel drawn from the region's
    /// energy, stratified over those K - 1 frames ([`LightPosition::Stratified`]), so that
    /// their mean converges to the map's exact integral against each pixel's response.
    pub fn light_set(&self, job: &Job, k: u32, frames: u32) -> Vec<Light> {
        if k == 0 {
            return job.lights.lights.clone();
        }
        let partition = self
            .partition
            .get_or_init(|| (job.method != Method::Uniform).then(|| job.partition()));
        match partition {
            Some(partition) => {
                let position = LightPosition::Stratified {
                    frame: k - 1,
                    of: frames.saturating_sub(1).max(1),
                };
                partition.lights(&job.environment, position).lights
            }
            None => job.lights.lights.clone(),
        }
    }
}

/// Refuses a frame count outside [1, MAX_FRAMES], naming the option.
pub fn check_frames(frames: u32) -> Result<()> {
    if !(1..=MAX_FRAMES).contains(&frames) {
        bail!("--accumulate: expected a frame count in [1, {MAX_FRAMES}], got {frames}");
    }
    Ok(())
}

/// An accumulated still image ([`render_accumulated`]).
pub struct Accumulated {
    /// The last frame, which read the mean back: its image and plan; its timings are the sums
    /// over all frames.
    pub mean: RenderedFrame,
    /// Each frame's own timings, in order (a trace draws them one after another).
    pub frames: Vec<FrameTimings>,
}

/// The mean of `frames` frames of `job` (see the module docs), accumulated on the GPU as the
/// window does it (`passes::accumulate`). With `warm_up`, one untimed frame first (its mean
/// thrown away), so that every timed frame finds the plan and the transient memory made
/// (`bench --accuracy`).
pub fn render_accumulated(
    renderer: &Renderer,
    job: &Job,
    settings: &frame::FrameSettings,
    (frames, warm_up): (u32, bool),
    mut progress: impl FnMut(u32),
) -> Result<Accumulated> {
    check_frames(frames)?;
    let base_view_proj = job.view_projection(settings);
    let ctx = &renderer.ctx;
    let mut scene = job.upload(renderer, settings)?;
    let (width, height) = (settings.width, settings.height);
    let mut mean = match RunningMean::new(ctx, width, height, frames, renderer.hdr_format) {
        Ok(mean) => mean,
        Err(e) => {
            scene.destroy(ctx);
            return Err(e);
        }
    };
    let mut timings = FrameTimings::default();
    let mut each_frame = Vec::with_capacity(frames as usize);
    // One executor for all frames: one plan and one set of transient images for the first
    // frames, another once the coverage pass leaves the frames (`COVERED_FRAMES`).
    let mut executor = Executor::new();
    let mut last = None;
    let mut result = Ok(());
    let frame_lights = FrameLights::default();
    if warm_up {
        let mut caches = FrameCaches {
            shadows: None,
            mean: Some(&mut mean),
            executor: Some(&mut executor),
        };
        result = frame::render_cached(renderer, &scene, settings, &mut caches).map(|_| ());
        mean.restart();
    }
    for k in (0..frames).take_while(|_| result.is_ok()) {
        // Frame 0 is the plain frame the upload already holds.
        let updated = if k == 0 {
            Ok(())
        } else {
            let lights = frame_lights.light_set(job, k, frames);
            let view_proj = frame_view_projection(base_view_proj, k, settings);
            let set = scene.set_lights(ctx, &job.scene_inputs(settings, &lights, view_proj));
            set.map(|()| scene.set_jitter(k, jitter_ndc(k, settings)))
        };
        let rendered = updated.and_then(|()| {
            let mut caches = FrameCaches {
                shadows: None,
                mean: Some(&mut mean),
                executor: Some(&mut executor),
            };
            frame::render_cached(renderer, &scene, settings, &mut caches)
        });
        match rendered {
            Ok(frame) => {
                timings.gpu_total_ms += frame.timings.gpu_total_ms;
                timings.wall_ms += frame.timings.wall_ms;
                timings.cpu_record_ms += frame.timings.cpu_record_ms;
                add_pass_times(&mut timings.passes, &frame.timings.passes);
                each_frame.push(frame.timings.clone());
                last = Some(frame);
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
        progress(k + 1);
    }
    executor.destroy(ctx);
    mean.destroy(ctx);
    scene.destroy(ctx);
    result?;
    let mut last = last.expect("at least one frame");
    last.timings = timings;
    Ok(Accumulated {
        mean: last,
        frames: each_frame,
    })
}

/// Adds each pass's time to the pass of the same name (appending passes not seen before).
fn add_pass_times(total: &mut Vec<(String, f64)>, frame: &[(String, f64)]) {
    for (name, ms) in frame {
        match total.iter_mut().find(|(n, _)| n == name) {
            Some((_, t)) => *t += ms,
            None => total.push((name.clone(), *ms)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_covers_the_pixel_evenly() {
        assert_eq!(jitter(0), (0.0, 0.0));
        let k = 64;
        let (mut mx, mut my) = (0.0, 0.0);
        let mut quadrants = [0; 4];
        for i in 0..k {
            let (x, y) = jitter(i);
            assert!((-0.5..0.5).contains(&x) && (-0.5..0.5).contains(&y));
            mx += x;
            my += y;
            quadrants[(x >= 0.0) as usize * 2 + (y >= 0.0) as usize] += 1;
        }
        assert!((mx / k as f32).abs() < 0.02 && (my / k as f32).abs() < 0.02);
        assert!(
            quadrants.iter().all(|&q| (12..=20).contains(&q)),
            "{quadrants:?}"
        );
    }

    #[test]
    fn jittering_moves_the_image_by_the_offset() {
        let ndc = pixels_to_ndc((0.5, -0.25), 100, 50);
        let m = Mat4::from_translation(ndc.extend(0.0));
        let p = m.project_point3(glam::Vec3::ZERO);
        assert!(
            (p.x - 0.01).abs() < 1e-6 && (p.y + 0.01).abs() < 1e-6,
            "{p:?}"
        );
    }
}
