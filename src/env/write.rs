//! Writing files whole or not at all, and the map's EXR writer.

use std::io::{Cursor, Write};
use std::path::Path;

use exr::prelude::{
    Encoding, Image, Layer, LayerAttributes, SpecificChannels, Vec2, WritableImage,
};

use super::error::EnvError;
use super::map::EnvMap;

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so that
/// `path` either keeps its old contents or gets all of the new ones, never a partial file.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), EnvError> {
    let io_error = |source| EnvError::Io {
        path: path.to_owned(),
        action: "cannot write",
        source,
    };
    let file_name = path.file_name().ok_or_else(|| {
        io_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a file name",
        ))
    })?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(file_name);
    temp_name.push(format!(".{}.partial", std::process::id()));
    let temp = path.with_file_name(temp_name);
    let result = std::fs::File::create(&temp)
        .and_then(|mut file| {
            file.write_all(bytes)?;
            file.sync_all()
        })
        .and_then(|()| std::fs::rename(&temp, path));
    if result.is_err() {
        // Best effort: the temporary file may not even exist.
        let _ = std::fs::remove_file(&temp);
    }
    result.map_err(io_error)
}

impl EnvMap {
    /// Writes the map as a 32-bit float RGB OpenEXR file, ZIP-compressed (lossless), so that
    /// another renderer (the Mitsuba reference) sees exactly these texels.
    pub fn write_exr(&self, path: &Path) -> Result<(), EnvError> {
        let width = self.width;
        let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
            let [r, g, b] = self.texels[y * width + x];
            (r, g, b)
        });
        let layer = Layer::new(
            (self.width, self.height),
            LayerAttributes::default(),
            Encoding::SMALL_LOSSLESS,
            channels,
        );
        let mut bytes = Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .to_buffered(&mut bytes)
            .map_err(|e| EnvError::Encode {
                name: path.display().to_string(),
                reason: e.to_string(),
            })?;
        write_atomically(path, bytes.get_ref())
    }
}
