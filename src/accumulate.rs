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
use crate::metrics::{rel_mse, srgb_decode, Image};
use crate::passes::accumulate::RunningMean;
use crate::renderer::Renderer;
use crate::vk::{Executor, FrameTimings};

/// The most frames `--accumulate` takes.
pub const MAX_FRAMES: u32 = 65536;

/// How many frames a mean takes ([`render_accumulated`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frames {
    /// Exactly this many (`--accumulate K`).
    Exactly(u32),
    /// Until the mean has converged ([`Convergence`]), at most this many.
    UntilConverged(u32),
}

impl Frames {
    /// The most frames the mean may take.
    pub fn at_most(self) -> u32 {
        match self {
            Frames::Exactly(k) | Frames::UntilConverged(k) => k,
        }
    }
}

/// What a `render` accumulates unless `--accumulate` says otherwise: a still image is a mean
/// that runs until it has converged, as a still window refines itself, within the window's
/// 64 frames. See [`Convergence`] for what that gives on the references.
pub const RENDER_FRAMES: Frames = Frames::UntilConverged(64);

/// A mean counts as converged once its estimated error ([`Convergence`]) is below this.
pub const CONVERGED_RELMSE: f64 = 1e-3;

/// Whether a running mean has converged, told from the mean alone: at each power of two k >= 4
/// of frames, the relMSE of the mean of all k frames against the mean of the first k / 2.
///
/// Any prefix of the frames is stratified (the jitter's Halton points and the lights' van der
/// Corput draws), so the mean's error falls at least as fast as 1 / k, and the change over the
/// second half is about the error left in the first half's mean: an estimate, on the high
/// side, of what sampling still adds to the mean's error. The method's own error (lights at
/// regions, shadow maps, the glossy reflection) is not in it, as more frames cannot lower it.
/// Measured on `tests/reference` (64 lights, SSAA 1, 2026-12-22, fourteenth session): the
/// mean stops at 4 frames on the forest (relMSE 0.0007), 8 on the sunrise, lobby, bunny and
/// copper (0.0003-0.0007), 16 on the silver (0.0022), 32 on the studio, metal and chrome
/// (0.0023, 0.0009, 0.0100), where one frame had 0.0009-0.0238 and 16 frames each
/// 0.0002-0.0107.
#[derive(Default)]
pub struct Convergence {
    /// The mean at the last power of two of frames.
    half: Option<Image>,
    /// The last estimate: after how many frames, and the relMSE of the mean against its half.
    pub estimate: Option<(u32, f64)>,
}

impl Convergence {
    /// The first power of two of frames checked: the plain frame and three drawn.
    const FIRST_CHECK: u32 = 4;

    /// Whether the mean after `frames` frames is wanted ([`Convergence::converged`] takes
    /// it): at the powers of two from 2.
    pub fn wants(frames: u32) -> bool {
        frames >= Self::FIRST_CHECK / 2 && frames.is_power_of_two()
    }

    /// An [`Convergence::estimate`] as `--json` reports it: `{"frames", "relmse_against_half",
    /// "converged"}`, or null where no mean was tested.
    pub fn json(estimate: Option<(u32, f64)>) -> serde_json::Value {
        match estimate {
            Some((frames, change)) => serde_json::json!({
                "frames": frames,
                "relmse_against_half": change,
                "converged": change < CONVERGED_RELMSE,
            }),
            None => serde_json::Value::Null,
        }
    }

    /// Takes the mean after `frames` frames (linear RGB); true where it counts as converged.
    /// Only the means that [`Convergence::wants`] count.
    pub fn converged(&mut self, frames: u32, image: Image) -> bool {
        if !Self::wants(frames) {
            return false;
        }
        let change = self
            .half
            .as_ref()
            .filter(|_| frames >= Self::FIRST_CHECK)
            .and_then(|half| rel_mse(&image, half).ok());
        self.half = Some(image);
        if let Some(change) = change {
            self.estimate = Some((frames, change));
        }
        change.is_some_and(|change| change < CONVERGED_RELMSE)
    }
}

/// A read-back frame as linear RGB: its HDR image, or its tone-mapped sRGB one decoded.
fn linear_image(frame: &RenderedFrame) -> Image {
    let rgb = if frame.hdr_rgb.is_empty() {
        let decode = |c: u8| srgb_decode(f32::from(c) / 255.0);
        (frame.ldr_rgba.chunks_exact(4))
            .map(|p| [decode(p[0]), decode(p[1]), decode(p[2])])
            .collect()
    } else {
        frame.hdr_rgb.clone()
    };
    Image {
        width: frame.width as usize,
        height: frame.height as usize,
        rgb,
    }
}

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
    /// The lights of frame k: the job's own for k = 0 (the best single frame); then every
    /// later frame puts each region's light at a texel drawn from the region's energy,
    /// stratified over the frames however many there are ([`LightPosition::Stratified`]), so
    /// that their mean converges to the map's exact integral against each pixel's response.
    pub fn light_set(&self, job: &Job, k: u32) -> Vec<Light> {
        if k == 0 {
            return job.lights.lights.clone();
        }
        let partition = self
            .partition
            .get_or_init(|| (job.method != Method::Uniform).then(|| job.partition()));
        match partition {
            Some(partition) => {
                let position = LightPosition::Stratified { frame: k - 1 };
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
    /// For [`Frames::UntilConverged`], the last [`Convergence`] estimate.
    pub convergence: Option<(u32, f64)>,
}

/// The mean of the `frames_asked` frames of `job` (see the module docs), accumulated on the GPU
/// as the window does it (`passes::accumulate`). With `warm_up`, one untimed frame first (its mean
/// thrown away), so that every timed frame finds the plan and the transient memory made
/// (`bench --accuracy`).
pub fn render_accumulated(
    renderer: &Renderer,
    job: &Job,
    settings: &frame::FrameSettings,
    (frames_asked, warm_up): (Frames, bool),
    mut progress: impl FnMut(u32),
) -> Result<Accumulated> {
    let frames = frames_asked.at_most();
    check_frames(frames)?;
    let mut convergence = Convergence::default();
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
            let lights = frame_lights.light_set(job, k);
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
        let frame = match rendered {
            Ok(frame) => frame,
            Err(e) => {
                result = Err(e);
                break;
            }
        };
        timings.gpu_total_ms += frame.timings.gpu_total_ms;
        timings.wall_ms += frame.timings.wall_ms;
        timings.cpu_record_ms += frame.timings.cpu_record_ms;
        add_pass_times(&mut timings.passes, &frame.timings.passes);
        each_frame.push(frame.timings.clone());
        let converged = matches!(frames_asked, Frames::UntilConverged(_))
            && Convergence::wants(k + 1)
            && convergence.converged(k + 1, linear_image(&frame));
        last = Some(frame);
        progress(k + 1);
        if converged {
            break;
        }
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
        convergence: convergence.estimate,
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

    /// A mean whose error halves with each doubling of its frames (an image off by 0.4 / k)
    /// counts as converged at the first power of two whose change against its half is under
    /// [`CONVERGED_RELMSE`], and only the powers of two from 2 are looked at.
    #[test]
    fn a_mean_converges_where_its_second_half_changes_it_little() {
        let mean = |k: u32| Image::filled(4, 4, [1.0 + 0.4 / k as f32; 3]);
        let mut convergence = Convergence::default();
        let stopped = (1..=64)
            .find(|&k| {
                assert_eq!(Convergence::wants(k), k >= 2 && k.is_power_of_two(), "{k}");
                Convergence::wants(k) && convergence.converged(k, mean(k))
            })
            .expect("converged");
        // The change over the second half is 0.4 / k, against the half's 1 + 0.8 / k: relMSE
        // 0.0020 at k = 8, 0.00056 at k = 16.
        assert_eq!(stopped, 16);
        let (after, change) = convergence.estimate.unwrap();
        assert_eq!(after, 16);
        let expected = 0.025f64.powi(2) / (1.05f64.powi(2) + 0.01);
        assert!(
            (change - expected).abs() < 1e-6,
            "{change} against {expected}"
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
