//! Decoding `.hdr` (Radiance RGBE, with the `image` crate) and `.exr` (OpenEXR, with the
//! `exr` crate) into a sanitised [`EnvMap`].
//!
//! Before anything is allocated for the pixels, the header's dimensions are checked: neither
//! side may be zero, the map may hold at most [`MAX_PIXELS`] texels, and the file must be long
//! enough to hold that many scanlines (or EXR chunks) in their most compact encoding, and an
//! EXR file long enough for its samples at the most its compression can pack into a byte.

use std::io::Cursor;
use std::path::Path;

use exr::prelude::{FlatSamples, ReadChannels, ReadLayers};

use super::error::EnvError;
use super::map::EnvMap;
use super::sanitize::SanitizeReport;

/// The most texels a map may have (16384 x 4096, or 8192 x 8192): 768 MiB as f32 RGB. More
/// detail than this cannot change a few thousand lights, and the light methods' summed-area
/// tables need several times the map's own memory.
pub const MAX_PIXELS: u64 = 1 << 26;

/// The fewest bytes a Radiance scanline of more than one pixel can take: its first RGBE
/// pixel plus one (old-style, multiplying) run-length marker.
const MIN_HDR_SCANLINE_BYTES: u64 = 8;

/// The fewest bytes an EXR chunk can take: its offset-table entry (u64), its block
/// coordinate (i32) and its data size (i32).
const MIN_EXR_CHUNK_BYTES: u64 = 16;

/// Every compression the exr crate can write (it reads DWAA, DWAB and HTJ2K too): the loader's
/// test and the fuzzer's seeds cover each.
pub(crate) const WRITABLE_EXR_COMPRESSIONS: [exr::compression::Compression; 8] = {
    use exr::compression::Compression as C;
    [
        C::Uncompressed,
        C::RLE,
        C::ZIP1,
        C::ZIP16,
        C::PIZ,
        C::PXR24,
        C::B44,
        C::B44A,
    ]
};

/// The most bytes of samples one byte of an EXR file can decode to under `compression`: run
/// lengths pack at most 128 equal bytes into 2; deflate (the ZIP kinds, PXR24 after its f32
/// -> 24-bit step) at most 1032 into 1; B44A a flat 4 x 4 block of halves (32 bytes) into 3.
/// PIZ's Huffman runs and the quantised blocks of DWA and HTJ2K have no tight bound: 65536,
/// generous, so that only a file thousands of times too short for its header is refused
/// before decoding (one of 476 bytes claiming 67 million texels took 7 s to fail in the
/// decoder).
fn max_exr_expansion(compression: exr::compression::Compression) -> u64 {
    use exr::compression::Compression as C;
    match compression {
        C::Uncompressed => 1,
        C::RLE => 64,
        C::ZIP1 | C::ZIP16 => 1032,
        C::PXR24 => 1376,
        C::B44 | C::B44A => 11,
        C::PIZ | C::DWAA(_) | C::DWAB(_) | C::HTJ2K32 | C::HTJ2K256 => 65536,
    }
}

enum Format {
    Hdr,
    Exr,
}

impl EnvMap {
    /// Reads and sanitises the map at `path`; the format is chosen by the extension
    /// (`.hdr` or `.exr`, any case). Warns once (with `log`) when texels had to be replaced.
    pub fn load(path: &Path) -> Result<(EnvMap, SanitizeReport), EnvError> {
        let name = path.display().to_string();
        // Check the extension first so that a wrong file type is not read at all.
        format_of(&name)?;
        let bytes = std::fs::read(path).map_err(|source| EnvError::Io {
            path: path.to_owned(),
            action: "cannot read",
            source,
        })?;
        EnvMap::from_bytes(&bytes, &name)
    }

    /// Decodes and sanitises a map held in memory. `name` is used in messages and its
    /// extension picks the format, as in [`EnvMap::load`]. What cleaning replaced is in the
    /// report, for the caller to tell the user about.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<(EnvMap, SanitizeReport), EnvError> {
        let format = format_of(name)?;
        let decoded = crate::decoder_guard::run(|| match format {
            Format::Hdr => decode_hdr(bytes, name),
            Format::Exr => decode_exr(bytes, name),
        });
        let mut map = decoded.map_err(|reason| match format {
            Format::Hdr => EnvError::Hdr {
                name: name.to_owned(),
                reason,
            },
            Format::Exr => EnvError::Exr {
                name: name.to_owned(),
                reason,
            },
        })??;
        let report = map.sanitize();
        Ok((map, report))
    }
}

fn format_of(name: &str) -> Result<Format, EnvError> {
    let extension = Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("hdr") => Ok(Format::Hdr),
        Some("exr") => Ok(Format::Exr),
        _ => Err(EnvError::UnknownExtension {
            name: name.to_owned(),
        }),
    }
}

/// Rejects zero, absurd, or (given the file's size) impossible dimensions.
fn check_dimensions(
    name: &str,
    width: u64,
    height: u64,
    min_bytes: u64,
    file_bytes: u64,
) -> Result<(), EnvError> {
    let reject = |reason: String| {
        Err(EnvError::Dimensions {
            name: name.to_owned(),
            width,
            height,
            reason,
        })
    };
    if width == 0 || height == 0 {
        return reject("the map is empty".into());
    }
    if width.saturating_mul(height) > MAX_PIXELS {
        return reject(format!("more than the limit of {MAX_PIXELS} texels"));
    }
    if file_bytes < min_bytes {
        return reject(format!(
            "the file has {file_bytes} bytes, too few for that size (at least {min_bytes})"
        ));
    }
    Ok(())
}

fn decode_hdr(bytes: &[u8], name: &str) -> Result<EnvMap, EnvError> {
    let hdr_error = |reason: String| EnvError::Hdr {
        name: name.to_owned(),
        reason,
    };
    // The image crate's strict mode knows only `#?RADIANCE`; we check the signature ourselves
    // (also accepting `#?RGBE`) and let the lenient parser skip it as a comment.
    if !(bytes.starts_with(b"#?RADIANCE") || bytes.starts_with(b"#?RGBE")) {
        return Err(hdr_error("missing #?RADIANCE or #?RGBE signature".into()));
    }
    let decoder = image::codecs::hdr::HdrDecoder::new_nonstrict(Cursor::new(bytes))
        .map_err(|e| hdr_error(e.to_string()))?;
    let meta = decoder.metadata();
    let (width, height) = (meta.width as u64, meta.height as u64);
    let min_line = if width > 1 { MIN_HDR_SCANLINE_BYTES } else { 4 };
    check_dimensions(
        name,
        width,
        height,
        height.saturating_mul(min_line),
        bytes.len() as u64,
    )?;
    let image = image::DynamicImage::from_decoder(decoder).map_err(|e| hdr_error(e.to_string()))?;
    let texels = image
        .into_rgb32f()
        .into_raw()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Ok(EnvMap {
        width: width as usize,
        height: height as usize,
        texels,
    })
}

fn decode_exr(bytes: &[u8], name: &str) -> Result<EnvMap, EnvError> {
    let exr_error = |reason: String| EnvError::Exr {
        name: name.to_owned(),
        reason,
    };
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| exr_error(e.to_string()))?;
    let header = meta
        .headers
        .iter()
        .find(|h| !h.deep)
        .ok_or_else(|| exr_error("no flat (non-deep) layer".into()))?;
    let (width, height) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
    // The samples of the largest level, each channel at its own sampling rate.
    let sample_bytes = header.channels.list.iter().fold(0u64, |sum, c| {
        let samples = (width / c.sampling.0.max(1) as u64)
            .saturating_mul(height / c.sampling.1.max(1) as u64);
        sum.saturating_add(samples.saturating_mul(c.sample_type.bytes_per_sample() as u64))
    });
    check_dimensions(
        name,
        width,
        height,
        (header.chunk_count as u64)
            .saturating_mul(MIN_EXR_CHUNK_BYTES)
            .max(sample_bytes / max_exr_expansion(header.compression)),
        bytes.len() as u64,
    )?;

    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| exr_error(e.to_string()))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.0, layer.size.1);
    let channels = &layer.channel_data.list;
    let find = |wanted: &str| {
        channels.iter().find(|c| {
            let full = c.name.to_string();
            // Accept both `R` and layer-prefixed names such as `beauty.R`.
            full == wanted || full.ends_with(&format!(".{wanted}"))
        })
    };
    let sources: [&FlatSamples; 3] = match (find("R"), find("G"), find("B"), find("Y")) {
        (Some(r), Some(g), Some(b), _) => [&r.sample_data, &g.sample_data, &b.sample_data],
        (_, _, _, Some(y)) => [&y.sample_data; 3],
        _ if channels.len() == 1 => [&channels[0].sample_data; 3],
        _ => {
            // Escaped: a corrupt name may hold line breaks, and the error is one line.
            let names: Vec<String> = channels
                .iter()
                .map(|c| c.name.to_string().escape_debug().to_string())
                .collect();
            return Err(exr_error(format!(
                "no R, G, B or Y channel (channels: {})",
                names.join(", ")
            )));
        }
    };
    // Subsampled channels (chroma sampling) hold fewer values than texels.
    if sources.iter().any(|s| s.len() != width * height) {
        return Err(exr_error("subsampled channels are not supported".into()));
    }
    let texels = (0..width * height)
        .map(|i| std::array::from_fn(|c| sources[c].value_by_flat_index(i).to_f32()))
        .collect();
    Ok(EnvMap {
        width,
        height,
        texels,
    })
}

#[cfg(test)]
mod tests {
    use exr::prelude::*;

    /// A 1024 x 512 RGB image of `value` everywhere, written with `compression`.
    fn constant_exr<T: IntoSample + Copy + Sync>(value: T, compression: Compression) -> Vec<u8> {
        let channels = SpecificChannels::rgb(move |_: Vec2<usize>| (value, value, value));
        let encoding = Encoding {
            compression,
            ..Encoding::SMALL_LOSSLESS
        };
        let layer = Layer::new((1024, 512), LayerAttributes::default(), encoding, channels);
        let mut bytes = std::io::Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .to_buffered(&mut bytes)
            .unwrap();
        bytes.into_inner()
    }

    /// The size check's bound on each compression's packing leaves the most compressible
    /// image there is, a constant one, readable under every compression the exr crate writes.
    #[test]
    fn a_constant_map_is_readable_under_every_compression() {
        for compression in super::WRITABLE_EXR_COMPRESSIONS {
            for (kind, bytes) in [
                ("f32", constant_exr(1.0f32, compression)),
                ("f16", constant_exr(f16::from_f32(1.0), compression)),
            ] {
                let map = super::decode_exr(&bytes, "constant.exr").unwrap_or_else(|e| {
                    panic!("{compression:?}, {kind}, {} bytes: {e}", bytes.len())
                });
                assert_eq!((map.width, map.height), (1024, 512));
                assert!(
                    map.texels.iter().all(|t| *t == [1.0; 3]),
                    "{compression:?}, {kind}"
                );
            }
        }
    }
}
