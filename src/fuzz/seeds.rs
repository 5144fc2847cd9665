//! Small valid inputs of every format, made here so that each execution is fast (microseconds,
//! not the milliseconds of a real 2k map) and every variant of a format the loaders accept is
//! a starting point: flat and run-length Radiance files, OpenEXR with each compression in
//! scan lines and tiles, half and float channels, glb and glTF with an embedded buffer, the
//! shipped scene files.

use std::io::Cursor;

use exr::image::IntoSample;
use exr::prelude::{
    Blocks, Encoding, Image, Layer, LayerAttributes, LineOrder, SpecificChannels, Vec2,
    WritableImage,
};
use half::f16;

use super::Target;

/// A small sky: bright at the top, a sun-like spot, dark below the horizon.
fn texel(x: usize, y: usize, width: usize, height: usize) -> [f32; 3] {
    let v = 1.0 - y as f32 / height as f32;
    let sun = if x == width / 3 && y == height / 4 {
        50.0
    } else {
        0.0
    };
    [v + sun, v * 0.8 + sun, v * 0.5 + 0.1 + sun]
}

/// The seeds of `target`.
pub fn seeds(target: Target) -> Vec<Vec<u8>> {
    match target {
        Target::Hdr | Target::Lights => vec![hdr(16, 8), hdr(1, 4), hdr(40, 3)],
        Target::Exr => exr_seeds(),
        Target::Gltf => vec![glb(), gltf_json()],
        Target::Scene => vec![
            include_bytes!("../../assets/default.toml").to_vec(),
            include_bytes!("../../tests/scenes/spot_studio.toml").to_vec(),
            include_bytes!("../../tests/scenes/spot_catcher.toml").to_vec(),
            include_bytes!("../../tests/scenes/spot_metal.toml").to_vec(),
        ],
    }
}

/// A Radiance file through the image crate's encoder (run-length encoded from 8 texels wide).
fn hdr(width: usize, height: usize) -> Vec<u8> {
    let pixels: Vec<image::Rgb<f32>> = (0..height)
        .flat_map(|y| (0..width).map(move |x| image::Rgb(texel(x, y, width, height))))
        .collect();
    let mut bytes = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut bytes)
        .encode(&pixels, width, height)
        .expect("encoding a small map in memory");
    bytes
}

fn exr_seeds() -> Vec<Vec<u8>> {
    let mut seeds = Vec::new();
    for (i, compression) in crate::env::WRITABLE_EXR_COMPRESSIONS
        .into_iter()
        .enumerate()
    {
        let blocks = if i % 2 == 0 {
            Blocks::ScanLines
        } else {
            Blocks::Tiles(Vec2(8, 4))
        };
        let encoding = Encoding {
            compression,
            blocks,
            line_order: LineOrder::Increasing,
        };
        seeds.push(exr(16, 8, encoding, i % 3 == 0));
    }
    seeds
}

/// An RGB OpenEXR file, f32 channels or (`half`) f16 ones.
fn exr(width: usize, height: usize, encoding: Encoding, half: bool) -> Vec<u8> {
    if half {
        exr_of(width, height, encoding, f16::from_f32)
    } else {
        exr_of(width, height, encoding, |v| v)
    }
}

/// An RGB OpenEXR file whose samples are `sample(value)`.
fn exr_of<T: IntoSample>(
    width: usize,
    height: usize,
    encoding: Encoding,
    sample: impl Fn(f32) -> T + Sync,
) -> Vec<u8> {
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let [r, g, b] = texel(x, y, width, height);
        (sample(r), sample(g), sample(b))
    });
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        encoding,
        channels,
    );
    let mut bytes = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .expect("encoding a small map in memory");
    bytes.into_inner()
}

/// Two triangles (a square) with normals and texture coordinates, indexed: the buffer's bytes.
fn square_buffer() -> Vec<u8> {
    let positions: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let normals = [[0f32, 0., 1.]; 4];
    let uvs: [[f32; 2]; 4] = [[0., 0.], [1., 0.], [1., 1.], [0., 1.]];
    let indices: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bytes: Vec<u8> = Vec::new();
    bytes.extend(positions.iter().flatten().flat_map(|v| v.to_le_bytes()));
    bytes.extend(normals.iter().flatten().flat_map(|v| v.to_le_bytes()));
    bytes.extend(uvs.iter().flatten().flat_map(|v| v.to_le_bytes()));
    bytes.extend(indices.iter().flat_map(|v| v.to_le_bytes()));
    bytes
}

/// The square's document; `uri` is the buffer's, or none for a glb's binary chunk.
fn gltf_document(buffer_length: usize, uri: Option<String>) -> String {
    let uri = uri.map_or(String::new(), |u| format!(r#","uri":"{u}""#));
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
"nodes":[{{"mesh":0,"translation":[0,0.5,0],"scale":[2,2,2]}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}},"indices":3,"material":0,"mode":4}}]}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.5,0.2,1],"metallicFactor":0.5,"roughnessFactor":0.3}}}}],
"buffers":[{{"byteLength":{buffer_length}{uri}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":48}},
{{"buffer":0,"byteOffset":96,"byteLength":32}},{{"buffer":0,"byteOffset":128,"byteLength":12}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5126,"count":4,"type":"VEC3"}},
{{"bufferView":2,"componentType":5126,"count":4,"type":"VEC2"}},
{{"bufferView":3,"componentType":5123,"count":6,"type":"SCALAR"}}]}}"#
    )
}

/// The square as `.gltf` with its buffer in a base64 data URI.
fn gltf_json() -> Vec<u8> {
    let buffer = square_buffer();
    let data = base64::encode(&buffer);
    gltf_document(
        buffer.len(),
        Some(format!("data:application/octet-stream;base64,{data}")),
    )
    .into_bytes()
}

/// The square as `.glb`: header, JSON chunk, binary chunk, each padded to 4 bytes.
fn glb() -> Vec<u8> {
    let mut buffer = square_buffer();
    let mut json = gltf_document(buffer.len(), None).into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !buffer.len().is_multiple_of(4) {
        buffer.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + buffer.len();
    let mut bytes = Vec::with_capacity(total);
    bytes.extend_from_slice(b"glTF");
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(&(total as u32).to_le_bytes());
    bytes.extend_from_slice(&(json.len() as u32).to_le_bytes());
    bytes.extend_from_slice(b"JSON");
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&(buffer.len() as u32).to_le_bytes());
    bytes.extend_from_slice(b"BIN\0");
    bytes.extend_from_slice(&buffer);
    bytes
}

#[cfg(test)]
mod tests {
    use super::super::{execute, Outcome, Target};
    use super::seeds;

    /// Every seed is valid: a mutant of it starts from an input the loader accepts.
    #[test]
    fn every_seed_is_accepted() {
        for target in Target::ALL {
            for (i, seed) in seeds(target).iter().enumerate() {
                assert_eq!(
                    execute(target, seed),
                    Outcome::Accepted,
                    "{} seed {i}",
                    target.name()
                );
            }
        }
    }
}
