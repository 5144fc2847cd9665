//! Writing results: a render as `.exr` (linear HDR, 32-bit float RGB, lossless) or `.png`
//! (tone-mapped 8-bit sRGB). Files are written next to their destination and renamed into
//! place, so a failure never leaves a partial output file.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};

use crate::frame::Output;
use crate::metrics::{write_exr, Image};

/// Which image an output path asks for, from its extension.
pub fn output_kind(path: &Path) -> Result<Output> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("exr") => Ok(Output::Hdr),
        Some("png") => Ok(Output::Ldr),
        _ => bail!(
            "{}: unsupported output format (use .exr or .png)",
            path.display()
        ),
    }
}

/// Refuses `path` unless it names a `.png`, in one line naming it and `option`.
pub fn require_png(path: &Path, option: &str) -> Result<()> {
    if !matches!(output_kind(path), Ok(Output::Ldr)) {
        bail!("{}: {option} writes a .png", path.display());
    }
    Ok(())
}

/// Writes through a temporary file in the same folder, then renames it to `path`.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let file_name = path
        .file_name()
        .with_context(|| format!("{}: not a file path", path.display()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp: PathBuf = path.with_file_name(tmp_name);
    // Keep the real extension last: the image crate picks the encoder from it.
    let tmp = tmp.with_extension(format!(
        "tmp.{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

pub fn write_hdr_exr(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<()> {
    let image = Image {
        width: width as usize,
        height: height as usize,
        rgb: rgb.to_vec(),
    };
    write_atomically(path, |tmp| {
        write_exr(tmp, &image).with_context(|| format!("{}: cannot write EXR", path.display()))
    })
}

pub fn write_ldr_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<()> {
    write_atomically(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            rgba,
            width,
            height,
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .with_context(|| format!("{}: cannot write PNG", path.display()))
    })
}
