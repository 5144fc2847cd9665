//! A picture of the lights over the map (Figure 2 of Horsch 2008): the tone-mapped lat-long
//! map, one disc per light with its area proportional to the light's energy, and the horizon
//! drawn when the lights keep to the upper hemisphere.

use std::path::Path;

use image::{ImageEncoder, Rgb, RgbImage};

use super::error::EnvError;
use super::lights::LightSet;
use super::map::{direction_from_uv, luminance, uv_from_direction, EnvMap};
use super::write::write_atomically;

const MARKER_FILL: Rgb<u8> = Rgb([255, 40, 20]);
const MARKER_RING: Rgb<u8> = Rgb([255, 255, 255]);
const HORIZON: Rgb<u8> = Rgb([80, 200, 255]);

/// Writes the plot as a PNG (at least 512 and at most 2048 pixels wide, 2:1), through a
/// temporary file so that `path` never holds a partial image.
pub fn plot_lights(map: &EnvMap, set: &LightSet, path: &Path) -> Result<(), EnvError> {
    let image = lights_image(map, set, map.width.clamp(512, 2048) as u32);
    let (width, height) = image.dimensions();

    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(
            image.as_raw(),
            width,
            height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| EnvError::Encode {
            name: path.display().to_string(),
            reason: e.to_string(),
        })?;
    write_atomically(path, &png)
}

/// The lights drawn over the tone-mapped map, `width` x `width / 2` (as Figure 2 of the
/// paper): what `lights --plot` writes and the window's overlay shows.
pub fn lights_image(map: &EnvMap, set: &LightSet, width: u32) -> RgbImage {
    let mut image = tone_mapped(map, width, width / 2);
    if set.lights.iter().all(|l| l.dir.y >= 0.0) {
        draw_horizon(&mut image);
    }
    draw_markers(&mut image, set);
    image
}

/// The map resampled to `width x height`, tone-mapped with `1 - exp(-E c)` where the exposure
/// `E` puts the log-average luminance (Reinhard's key; the plain mean would let a few bright
/// lamps darken all the rest) at Reinhard's middle grey 0.18, then sRGB-encoded.
fn tone_mapped(map: &EnvMap, width: u32, height: u32) -> RgbImage {
    const DELTA: f64 = 1e-4;
    let log_sum: f64 = map
        .texels
        .iter()
        .map(|&t| (DELTA + luminance(t)).ln())
        .sum();
    let log_average = (log_sum / map.texels.len() as f64).exp();
    // 1 - exp(-E * average) = 0.18.
    let exposure = (-(0.82f64.ln()) / log_average) as f32;
    RgbImage::from_fn(width, height, |x, y| {
        let dir = direction_from_uv(
            (x as f64 + 0.5) / width as f64,
            (y as f64 + 0.5) / height as f64,
        );
        let rgb = map.radiance(dir.as_vec3());
        Rgb(rgb.map(|c| srgb_byte(1.0 - (-exposure * c).exp())))
    })
}

fn srgb_byte(linear: f32) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let encoded = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (encoded * 255.0).round() as u8
}

fn draw_horizon(image: &mut RgbImage) {
    let y = image.height() / 2;
    for x in (0..image.width()).filter(|x| x % 8 < 5) {
        image.put_pixel(x, y, HORIZON);
    }
}

/// Discs with their area by energy (luminance), from radius 2 up to one that lets `N` discs
/// of the largest size sit side by side (`height / 2 sqrt(N)`, at most `height / 32`);
/// brightest last so they stay on top.
fn draw_markers(image: &mut RgbImage, set: &LightSet) {
    let energy = |rgb: [f32; 3]| luminance(rgb).max(0.0);
    let brightest = set.lights.iter().map(|l| energy(l.rgb)).fold(0.0, f64::max);
    let height = image.height() as f64;
    let max_radius = (0.5 * height / (set.lights.len() as f64).sqrt()).clamp(3.0, height / 32.0);
    let mut order: Vec<_> = set.lights.iter().collect();
    order.sort_by(|a, b| energy(a.rgb).total_cmp(&energy(b.rgb)));
    for light in order {
        let share = if brightest > 0.0 {
            energy(light.rgb) / brightest
        } else {
            0.0
        };
        let radius = 2.0 + (max_radius - 2.0) * share.sqrt();
        let (u, v) = uv_from_direction(light.dir);
        let centre = (u * image.width() as f64, v * image.height() as f64);
        draw_disc(image, centre, radius);
    }
}

/// A filled disc with a one-pixel ring, wrapping around horizontally.
fn draw_disc(image: &mut RgbImage, (cx, cy): (f64, f64), radius: f64) {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let reach = radius.ceil() as i64 + 1;
    for dy in -reach..=reach {
        let y = cy.floor() as i64 + dy;
        if !(0..h).contains(&y) {
            continue;
        }
        for dx in -reach..=reach {
            let x = cx.floor() as i64 + dx;
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            let colour = if d <= radius - 1.0 {
                MARKER_FILL
            } else if d <= radius {
                MARKER_RING
            } else {
                continue;
            };
            image.put_pixel(x.rem_euclid(w) as u32, y as u32, colour);
        }
    }
}
