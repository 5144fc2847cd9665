//! Image error metrics for comparing renders with references: relMSE, RMSE and FLIP.
//!
//! The HDR metrics work on linear radiance (the EXR that `--out x.exr` writes, the quantity
//! the Mitsuba references in `tests/reference/` hold). FLIP is a perceptual metric for LDR
//! images, so it compares the two images after the renderer's tone mapping
//! `1 - exp(-E * C)` and sRGB encoding to 8 bits, i.e. what the `.png` output shows.
//!
//! ```no_run
//! use probelight::metrics::compare_exr_files;
//! let c = compare_exr_files("out.exr", "tests/reference/spot_studio.exr", 1.0)?;
//! println!("{c}");
//! # Ok::<(), probelight::metrics::MetricsError>(())
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

/// The name an image has in errors when the caller passes images rather than files.
const TEST_NAME: &str = "test image";
const REFERENCE_NAME: &str = "reference image";

/// Added to `r^2` in relMSE's denominator so that black reference pixels do not divide by zero
/// (the usual choice in the rendering literature).
const REL_MSE_EPSILON: f64 = 0.01;

#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    #[error("{path}: cannot read as an RGB OpenEXR image: {source}")]
    Read {
        path: PathBuf,
        source: exr::error::Error,
    },
    #[error("{path}: cannot write OpenEXR image: {source}")]
    Write {
        path: PathBuf,
        source: exr::error::Error,
    },
    #[error("{image}: {pixels} pixels do not fill {width} x {height}")]
    PixelCount {
        image: String,
        width: usize,
        height: usize,
        pixels: usize,
    },
    #[error("{image}: the image is empty")]
    Empty { image: String },
    #[error("{image}: {width} x {height} is too large")]
    TooLarge {
        image: String,
        width: usize,
        height: usize,
    },
    #[error("{image}: pixel ({x}, {y}) is not finite ({value:?})")]
    NonFinite {
        image: String,
        x: usize,
        y: usize,
        value: [f32; 3],
    },
    #[error("size mismatch: {test} is {test_size:?}, {reference} is {reference_size:?}")]
    SizeMismatch {
        test: String,
        test_size: (usize, usize),
        reference: String,
        reference_size: (usize, usize),
    },
    #[error("exposure must be finite and positive, got {0}")]
    Exposure(f32),
}

/// A linear RGB image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[f32; 3]>,
}

impl Image {
    /// An image of one colour.
    pub fn filled(width: usize, height: usize, rgb: [f32; 3]) -> Self {
        Self {
            width,
            height,
            rgb: vec![rgb; width * height],
        }
    }
}

/// The three error measures of one image against a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// `mean((x - r)^2 / (r^2 + 0.01))` over pixels and channels.
    pub rel_mse: f64,
    /// `sqrt(mean((x - r)^2))` over pixels and channels.
    pub rmse: f64,
    /// Mean FLIP error (0 = identical, 1 = maximal) of the tone-mapped images.
    pub flip: f64,
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "relMSE {:.6}  RMSE {:.6}  FLIP {:.6}",
            self.rel_mse, self.rmse, self.flip
        )
    }
}

/// Reads the first RGB layer of an OpenEXR file (any channel type and compression the `exr`
/// crate reads; alpha is ignored).
pub fn read_exr(path: impl AsRef<Path>) -> Result<Image, MetricsError> {
    let path = path.as_ref();
    let read = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |size, _| Image::filled(size.width(), size.height(), [0.0; 3]),
        |image: &mut Image, position, (r, g, b, _a): (f32, f32, f32, f32)| {
            image.rgb[position.y() * image.width + position.x()] = [r, g, b];
        },
    )
    .map_err(|source| MetricsError::Read {
        path: path.to_owned(),
        source,
    })?;
    Ok(read.layer_data.channel_data.pixels)
}

/// Writes a 32-bit float RGB OpenEXR file (lossless).
pub fn write_exr(path: impl AsRef<Path>, image: &Image) -> Result<(), MetricsError> {
    let path = path.as_ref();
    check_shape(image, &path.display().to_string())?;
    exr::prelude::write_rgb_file(path, image.width, image.height, |x, y| {
        let [r, g, b] = image.rgb[y * image.width + x];
        (r, g, b)
    })
    .map_err(|source| MetricsError::Write {
        path: path.to_owned(),
        source,
    })
}

/// Relative mean squared error of `x` against `reference`.
pub fn rel_mse(x: &Image, reference: &Image) -> Result<f64, MetricsError> {
    check_pair(x, TEST_NAME, reference, REFERENCE_NAME)?;
    Ok(rel_mse_unchecked(x, reference))
}

/// Root mean squared error of `x` against `reference`, in radiance units.
pub fn rmse(x: &Image, reference: &Image) -> Result<f64, MetricsError> {
    check_pair(x, TEST_NAME, reference, REFERENCE_NAME)?;
    Ok(rmse_unchecked(x, reference))
}

/// Mean FLIP error of `x` against `reference`, both tone-mapped with `exposure` first.
pub fn flip(x: &Image, reference: &Image, exposure: f32) -> Result<f64, MetricsError> {
    check_pair(x, TEST_NAME, reference, REFERENCE_NAME)?;
    flip_unchecked(x, reference, exposure)
}

/// All three metrics of `x` against `reference`.
pub fn compare(x: &Image, reference: &Image, exposure: f32) -> Result<Comparison, MetricsError> {
    compare_named(x, TEST_NAME, reference, REFERENCE_NAME, exposure)
}

/// Reads two EXR files and compares the first against the second (the reference); errors
/// name the file they are about.
pub fn compare_exr_files(
    test: impl AsRef<Path>,
    reference: impl AsRef<Path>,
    exposure: f32,
) -> Result<Comparison, MetricsError> {
    read_and_compare_exr_files(test, reference, exposure).map(|(comparison, ..)| comparison)
}

/// [`compare_exr_files`], also handing back the two images it read (for an [`error_map`]).
pub fn read_and_compare_exr_files(
    test: impl AsRef<Path>,
    reference: impl AsRef<Path>,
    exposure: f32,
) -> Result<(Comparison, Image, Image), MetricsError> {
    let (test, reference) = (test.as_ref(), reference.as_ref());
    let (x, r) = (read_exr(test)?, read_exr(reference)?);
    let comparison = compare_named(
        &x,
        &test.display().to_string(),
        &r,
        &reference.display().to_string(),
        exposure,
    )?;
    Ok((comparison, x, r))
}

/// The renderer's tone mapping `1 - exp(-E * C)` followed by sRGB encoding to 8 bits, as
/// tightly packed RGB bytes: the image the `.png` output holds.
pub fn tone_map_srgb8(image: &Image, exposure: f32) -> Result<Vec<u8>, MetricsError> {
    if !(exposure.is_finite() && exposure > 0.0) {
        return Err(MetricsError::Exposure(exposure));
    }
    Ok(image
        .rgb
        .iter()
        .flatten()
        .map(|&c| {
            let mapped = (1.0 - (-exposure * c).exp()).clamp(0.0, 1.0);
            (srgb_encode(mapped) * 255.0).round() as u8
        })
        .collect())
}

/// Where an image's error sits: each pixel's share of the relMSE, signed by whether the pixel is
/// brighter or darker than the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorMap {
    pub width: usize,
    pub height: usize,
    /// Per pixel, `mean over channels of (x - r)^2 / (r^2 + 0.01)`: the image's relMSE is the
    /// mean of these.
    pub rel_se: Vec<f64>,
    /// Per pixel, the sum over channels of `x - r`: positive where the image is brighter.
    pub signed_difference: Vec<f64>,
}

/// The relative squared error of one pixel at which [`ErrorMap::to_rgba8`] saturates: a 25%
/// error.
pub const ERROR_MAP_SATURATION: f64 = 0.0625;

impl ErrorMap {
    /// The fraction of the image's relMSE carried by its worst `fraction` of pixels (1.0 when the
    /// image is exact).
    pub fn share_of_worst(&self, fraction: f64) -> f64 {
        let mut sorted = self.rel_se.clone();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let total: f64 = sorted.iter().sum();
        if total <= 0.0 {
            return 1.0;
        }
        let count = ((sorted.len() as f64 * fraction).ceil() as usize).min(sorted.len());
        sorted[..count].iter().sum::<f64>() / total
    }

    /// A picture of the map: red where the image is brighter than the reference, blue where it
    /// is darker, black where it is exact; the brightness is the relative error, linear up to
    /// [`ERROR_MAP_SATURATION`] (so maps of different images compare directly).
    pub fn to_rgba8(&self) -> Vec<u8> {
        self.rel_se
            .iter()
            .zip(&self.signed_difference)
            .flat_map(|(&e, &d)| {
                let level = ((e / ERROR_MAP_SATURATION).sqrt().min(1.0) * 255.0).round() as u8;
                if d >= 0.0 {
                    [level, 0, 0, 255]
                } else {
                    [0, level / 3, level, 255]
                }
            })
            .collect()
    }
}

/// The per-pixel error of `x` against `reference` (see [`ErrorMap`]).
pub fn error_map(x: &Image, reference: &Image) -> Result<ErrorMap, MetricsError> {
    check_pair(x, TEST_NAME, reference, REFERENCE_NAME)?;
    let (rel_se, signed_difference) = x
        .rgb
        .iter()
        .zip(&reference.rgb)
        .map(|(x, r)| {
            let mut rel_se = 0.0;
            let mut difference = 0.0;
            for (&x, &r) in x.iter().zip(r) {
                let (x, r) = (f64::from(x), f64::from(r));
                rel_se += (x - r).powi(2) / (r * r + REL_MSE_EPSILON) / 3.0;
                difference += x - r;
            }
            (rel_se, difference)
        })
        .unzip();
    Ok(ErrorMap {
        width: x.width,
        height: x.height,
        rel_se,
        signed_difference,
    })
}

/// The sRGB transfer function (IEC 61966-2-1) inverted: encoded [0, 1] to linear [0, 1].
pub fn srgb_decode(encoded: f32) -> f32 {
    if encoded <= 0.040_45 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB transfer function (IEC 61966-2-1) from linear [0, 1] to encoded [0, 1].
fn srgb_encode(linear: f32) -> f32 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

fn compare_named(
    x: &Image,
    x_name: &str,
    reference: &Image,
    reference_name: &str,
    exposure: f32,
) -> Result<Comparison, MetricsError> {
    check_pair(x, x_name, reference, reference_name)?;
    Ok(Comparison {
        rel_mse: rel_mse_unchecked(x, reference),
        rmse: rmse_unchecked(x, reference),
        flip: flip_unchecked(x, reference, exposure)?,
    })
}

/// Both images well formed, finite and of the same size: what every metric needs.
fn check_pair(
    x: &Image,
    x_name: &str,
    reference: &Image,
    reference_name: &str,
) -> Result<(), MetricsError> {
    check_shape(x, x_name)?;
    check_shape(reference, reference_name)?;
    if (x.width, x.height) != (reference.width, reference.height) {
        return Err(MetricsError::SizeMismatch {
            test: x_name.to_owned(),
            test_size: (x.width, x.height),
            reference: reference_name.to_owned(),
            reference_size: (reference.width, reference.height),
        });
    }
    check_finite(x, x_name)?;
    check_finite(reference, reference_name)
}

fn check_shape(image: &Image, name: &str) -> Result<(), MetricsError> {
    if image.rgb.len() != image.width * image.height {
        return Err(MetricsError::PixelCount {
            image: name.to_owned(),
            width: image.width,
            height: image.height,
            pixels: image.rgb.len(),
        });
    }
    if image.rgb.is_empty() {
        return Err(MetricsError::Empty {
            image: name.to_owned(),
        });
    }
    // The FLIP library takes u32 sizes.
    if u32::try_from(image.width).is_err() || u32::try_from(image.height).is_err() {
        return Err(MetricsError::TooLarge {
            image: name.to_owned(),
            width: image.width,
            height: image.height,
        });
    }
    Ok(())
}

fn check_finite(image: &Image, name: &str) -> Result<(), MetricsError> {
    match image
        .rgb
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        None => Ok(()),
        Some(index) => Err(MetricsError::NonFinite {
            image: name.to_owned(),
            x: index % image.width,
            y: index / image.width,
            value: image.rgb[index],
        }),
    }
}

/// Mean over pixels and channels of `error(x, r)`, accumulated in f64.
fn mean_over_channels(x: &Image, reference: &Image, error: impl Fn(f64, f64) -> f64) -> f64 {
    let sum: f64 = x
        .rgb
        .iter()
        .flatten()
        .zip(reference.rgb.iter().flatten())
        .map(|(&x, &r)| error(f64::from(x), f64::from(r)))
        .sum();
    sum / (3 * x.rgb.len()) as f64
}

fn rel_mse_unchecked(x: &Image, reference: &Image) -> f64 {
    mean_over_channels(x, reference, |x, r| {
        (x - r).powi(2) / (r * r + REL_MSE_EPSILON)
    })
}

fn rmse_unchecked(x: &Image, reference: &Image) -> f64 {
    mean_over_channels(x, reference, |x, r| (x - r).powi(2)).sqrt()
}

fn flip_unchecked(x: &Image, reference: &Image, exposure: f32) -> Result<f64, MetricsError> {
    // `check_pair` ran: the sizes agree and fit u32, so the FLIP library's asserts cannot fire.
    let (width, height) = (x.width as u32, x.height as u32);
    let flip_image = |image: &Image| -> Result<nv_flip::FlipImageRgb8, MetricsError> {
        Ok(nv_flip::FlipImageRgb8::with_data(
            width,
            height,
            &tone_map_srgb8(image, exposure)?,
        ))
    };
    let error_map = nv_flip::flip(
        flip_image(reference)?,
        flip_image(x)?,
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let errors = error_map.to_vec();
    Ok(errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64)
}
