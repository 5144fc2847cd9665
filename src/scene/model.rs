//! glTF 2.0 models (`.gltf` with external or embedded buffers, `.glb`) to [`Mesh`]es.
//!
//! The default scene's node tree is walked with its transforms, every triangle primitive is
//! read (lists, strips and fans; points and lines are skipped with a warning; `COLOR_0`
//! multiplies the base colour; animations are ignored), and primitives sharing a glTF
//! material are merged into one mesh in model space. Nothing in the file is trusted: every
//! failure is a [`SceneError`] naming the file, never a panic.

use std::collections::btree_map::{BTreeMap, Entry};
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use gltf::mesh::{Mode, Semantic};
use gltf::Document;

use super::accessor::{read_indices, read_vectors};
use super::error::SceneError;
use super::gltf_json::parse_document;
use super::mesh::{area_weighted_normals, Aabb, Material, Mesh, Texture, WrapMode};
use super::topology::triangle_list;

/// Loads every triangle of a glTF file, one mesh per material, in model space.
pub fn load_gltf(path: &Path) -> Result<Vec<Mesh>, SceneError> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: path.to_owned(),
        source,
    })?;
    load_gltf_bytes(&bytes, path, Some(path.parent().unwrap_or(Path::new("."))))
}

/// Like [`load_gltf`] for a file already in memory. `name` is used in errors and mesh names;
/// external buffers and images are looked up in `base_dir`, and are an error without one.
pub fn load_gltf_bytes(
    bytes: &[u8],
    name: &Path,
    base_dir: Option<&Path>,
) -> Result<Vec<Mesh>, SceneError> {
    let model_name = name
        .file_stem()
        .map_or_else(|| "model".to_owned(), |s| s.to_string_lossy().into_owned());
    crate::decoder_guard::run(|| load(bytes, base_dir, &model_name))
        .and_then(|loaded| loaded)
        .map_err(|message| SceneError::model(name, message))
}

fn load(bytes: &[u8], base_dir: Option<&Path>, model_name: &str) -> Result<Vec<Mesh>, String> {
    let (document, blob) = parse_document(bytes, model_name)?;
    let buffers = load_buffers(&document, blob, base_dir)?;
    triangles_by_material(&document, &buffers, model_name)?
        .into_iter()
        .map(|(key, mut mesh)| {
            let gltf_material = key.and_then(|i| document.materials().nth(i));
            mesh.name = match gltf_material.as_ref() {
                Some(m) => format!("{model_name}/{}", m.name().unwrap_or("material")),
                None => model_name.to_owned(),
            };
            if let Some(m) = gltf_material {
                mesh.material = read_material(&m, &buffers, base_dir)?;
            }
            Ok(mesh)
        })
        .collect()
}

/// Every triangle primitive of every mesh instance, transformed into model space and merged
/// per glTF material index (`None`: no material), ordered by that index.
fn triangles_by_material(
    document: &Document,
    buffers: &[gltf::buffer::Data],
    model_name: &str,
) -> Result<BTreeMap<Option<usize>, Mesh>, String> {
    let mut groups: BTreeMap<Option<usize>, Mesh> = BTreeMap::new();
    let mut skipped = 0;
    for (mesh, transform) in mesh_instances(document)? {
        if !transform.is_finite() || transform.determinant().abs() < 1e-12 {
            log::warn!(
                "{model_name}: mesh {} has a degenerate node transform; skipped",
                mesh.index()
            );
            continue;
        }
        for primitive in mesh.primitives() {
            if !matches!(
                primitive.mode(),
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                skipped += 1;
                continue;
            }
            let what = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            let mut part =
                read_primitive(&primitive, buffers).map_err(|e| format!("{what}: {e}"))?;
            part.transform(transform);
            match groups.entry(primitive.material().index()) {
                Entry::Occupied(mut group) => {
                    let group = group.get_mut();
                    if group.positions.len() + part.positions.len() > u32::MAX as usize {
                        return Err(format!("{what}: more vertices than u32 indices address"));
                    }
                    group.append(part);
                }
                Entry::Vacant(slot) => {
                    slot.insert(part);
                }
            }
        }
    }
    if skipped > 0 {
        log::warn!("{model_name}: skipped {skipped} primitive(s) of points or lines");
    }
    if groups.is_empty() {
        return Err(format!(
            "no triangles to render ({skipped} primitive(s) of other modes skipped)"
        ));
    }
    Ok(groups)
}

/// Reads every buffer: the GLB's binary chunk, `data:` URIs, or files next to the model.
fn load_buffers(
    document: &Document,
    mut blob: Option<Vec<u8>>,
    base_dir: Option<&Path>,
) -> Result<Vec<gltf::buffer::Data>, String> {
    document
        .buffers()
        .map(|buffer| {
            let what = format!("buffer {}", buffer.index());
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => blob
                    .take()
                    .ok_or_else(|| format!("{what}: the GLB has no binary chunk"))?,
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    gltf::buffer::Data::from_source(buffer.source(), None)
                        .map_err(|e| format!("{what}: bad data URI: {e}"))?
                        .0
                }
                gltf::buffer::Source::Uri(uri) => {
                    let path = resolve_uri(uri, base_dir).map_err(|e| format!("{what}: {e}"))?;
                    std::fs::read(&path)
                        .map_err(|e| format!("{what}: cannot read {}: {e}", path.display()))?
                }
            };
            if data.len() < buffer.length() {
                return Err(format!(
                    "{what}: has {} bytes, the file declares {}",
                    data.len(),
                    buffer.length()
                ));
            }
            Ok(gltf::buffer::Data(data))
        })
        .collect()
}

/// The file a relative or `file:` URI names. Percent-escapes are decoded; a decoding that
/// is not UTF-8 is an error here (the `gltf` crate would panic on it).
fn resolve_uri(uri: &str, base_dir: Option<&Path>) -> Result<PathBuf, String> {
    let base_dir = base_dir.ok_or_else(|| {
        format!("refers to external file {uri:?}, but the model was not loaded from a file")
    })?;
    if let Some(absolute) = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
    {
        return Ok(PathBuf::from(absolute));
    }
    if uri.contains(':') {
        return Err(format!("unsupported URI scheme in {uri:?}"));
    }
    Ok(base_dir.join(percent_decode(uri)?))
}

fn percent_decode(uri: &str) -> Result<String, String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let escaped = (bytes[i] == b'%')
            .then(|| uri.get(i + 1..i + 3))
            .flatten()
            .and_then(|hex| u8::from_str_radix(hex, 16).ok());
        match escaped {
            Some(byte) => {
                out.push(byte);
                i += 3;
            }
            None => {
                out.push(bytes[i]);
                i += 1;
            }
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI {uri:?} does not decode to UTF-8"))
}

/// Every mesh reachable from the default scene (else the first scene; else every root node;
/// else every mesh untransformed), with its node's model-space transform.
fn mesh_instances(document: &Document) -> Result<Vec<(gltf::Mesh<'_>, Mat4)>, String> {
    let roots: Vec<gltf::Node> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().collect(),
        None => {
            let children: Vec<usize> = document
                .nodes()
                .flat_map(|n| n.children().map(|c| c.index()))
                .collect();
            document
                .nodes()
                .filter(|n| !children.contains(&n.index()))
                .collect()
        }
    };
    if roots.is_empty() {
        return Ok(document.meshes().map(|m| (m, Mat4::IDENTITY)).collect());
    }

    let node_count = document.nodes().count();
    let mut instances = Vec::new();
    let mut stack: Vec<(gltf::Node, Mat4, usize)> =
        roots.into_iter().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        // A tree is never deeper than its node count; deeper means a cycle.
        if depth > node_count {
            return Err("the node hierarchy contains a cycle".to_owned());
        }
        let transform = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            instances.push((mesh, transform));
        }
        stack.extend(node.children().map(|c| (c, transform, depth + 1)));
    }
    Ok(instances)
}

/// One triangle primitive in its node's local space, with the default material.
fn read_primitive(
    primitive: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
) -> Result<Mesh, String> {
    let positions_accessor = primitive
        .get(&Semantic::Positions)
        .ok_or("has no POSITION attribute")?;
    let positions: Vec<[f32; 3]> = read_vectors(&positions_accessor, buffers, "POSITION")?;
    if let Some(i) = positions.iter().position(|p| !Vec3::from(*p).is_finite()) {
        return Err(format!("POSITION {i} is not finite: {:?}", positions[i]));
    }

    let drawn = match primitive.indices() {
        Some(accessor) => read_indices(&accessor, buffers)?,
        None => (0..positions.len() as u32).collect(),
    };
    let indices = triangle_list(primitive.mode(), &drawn).ok_or("is not made of triangles")?;
    if indices.len() % 3 != 0 {
        return Err(format!(
            "{} indices is not a whole number of triangles",
            indices.len()
        ));
    }
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(format!(
            "index {bad} is out of range ({} vertices)",
            positions.len()
        ));
    }

    let normals = match primitive.get(&Semantic::Normals) {
        Some(accessor) => {
            let normals: Vec<[f32; 3]> = read_vectors(&accessor, buffers, "NORMAL")?;
            if normals.len() != positions.len() {
                return Err(format!(
                    "{} normals for {} positions",
                    normals.len(),
                    positions.len()
                ));
            }
            let usable = |n: &[f32; 3]| Vec3::from(*n).try_normalize().is_some();
            if normals.iter().all(usable) {
                normals
                    .into_iter()
                    .map(|n| Vec3::from(n).normalize().into())
                    .collect()
            } else {
                log::warn!(
                    "primitive {}: zero or non-finite normals; recomputed",
                    primitive.index()
                );
                area_weighted_normals(&positions, &indices)
            }
        }
        None => area_weighted_normals(&positions, &indices),
    };

    let set = primitive
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .map_or(0, |info| info.tex_coord());
    let texcoords = match primitive.get(&Semantic::TexCoords(set)) {
        Some(accessor) => {
            let texcoords: Vec<[f32; 2]> =
                read_vectors(&accessor, buffers, &format!("TEXCOORD_{set}"))?;
            if texcoords.len() != positions.len() {
                return Err(format!(
                    "{} texture coordinates for {} positions",
                    texcoords.len(),
                    positions.len()
                ));
            }
            if texcoords.iter().any(|t| !t.iter().all(|c| c.is_finite())) {
                return Err(format!("TEXCOORD_{set} has non-finite values"));
            }
            texcoords
        }
        None => Vec::new(),
    };

    let colors = read_colors(primitive, buffers, positions.len())?;

    Ok(Mesh {
        name: String::new(),
        bounds: Aabb::from_points(&positions),
        positions,
        normals,
        texcoords,
        colors,
        indices,
        material: Material::default(),
        casts_shadow: true,
        is_ground: false,
    })
}

/// `COLOR_0` as linear RGB (its alpha unused: nothing here is transparent), which multiplies
/// the base colour; empty when the primitive has none.
fn read_colors(
    primitive: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    vertices: usize,
) -> Result<Vec<[f32; 3]>, String> {
    let Some(accessor) = primitive.get(&Semantic::Colors(0)) else {
        return Ok(Vec::new());
    };
    let colors: Vec<[f32; 3]> = match accessor.dimensions() {
        gltf::accessor::Dimensions::Vec4 => read_vectors::<4>(&accessor, buffers, "COLOR_0")?
            .into_iter()
            .map(|[r, g, b, _]| [r, g, b])
            .collect(),
        _ => read_vectors::<3>(&accessor, buffers, "COLOR_0")?,
    };
    if colors.len() != vertices {
        return Err(format!(
            "{} COLOR_0 values for {vertices} positions",
            colors.len()
        ));
    }
    if colors.iter().flatten().any(|c| !c.is_finite()) {
        return Err("COLOR_0 has non-finite values".to_owned());
    }
    Ok(colors)
}

/// The metallic-roughness factors and base-colour texture of a glTF material.
fn read_material(
    material: &gltf::Material,
    buffers: &[gltf::buffer::Data],
    base_dir: Option<&Path>,
) -> Result<Material, String> {
    let pbr = material.pbr_metallic_roughness();
    let what = format!("material {}", material.index().unwrap_or(0));
    let base_color = pbr.base_color_factor();
    let (roughness, metallic) = (pbr.roughness_factor(), pbr.metallic_factor());
    if !base_color
        .iter()
        .chain([&roughness, &metallic])
        .all(|v| v.is_finite())
    {
        return Err(format!("{what}: non-finite factors"));
    }
    let base_color_texture = pbr
        .base_color_texture()
        .map(|info| read_texture(&info.texture(), buffers, base_dir))
        .transpose()
        .map_err(|e| format!("{what}: base colour texture: {e}"))?;
    Ok(Material {
        base_color: base_color.map(|c| c.clamp(0.0, 1.0)),
        roughness: roughness.clamp(0.0, 1.0),
        metallic: metallic.clamp(0.0, 1.0),
        specular: 1.0,
        base_color_texture,
    })
}

/// Decodes a texture's image (PNG or JPEG, via the `gltf` crate) to RGBA8.
fn read_texture(
    texture: &gltf::Texture,
    buffers: &[gltf::buffer::Data],
    base_dir: Option<&Path>,
) -> Result<Texture, String> {
    let image = texture.source();
    // Check what the `gltf` crate's decoder would index or unwrap without checking.
    match image.source() {
        gltf::image::Source::View { view, .. } => {
            let buffer = &buffers[view.buffer().index()];
            if view
                .offset()
                .checked_add(view.length())
                .is_none_or(|end| end > buffer.len())
            {
                return Err(format!("image {}: buffer view out of range", image.index()));
            }
        }
        gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
            resolve_uri(uri, base_dir).map_err(|e| format!("image {}: {e}", image.index()))?;
        }
        gltf::image::Source::Uri { .. } => {}
    }
    let data =
        gltf::image::Data::from_source(image.source(), base_dir.or(Some(Path::new("."))), buffers)
            .map_err(|e| format!("image {}: {e}", image.index()))?;
    let rgba8 = to_rgba8(&data).ok_or_else(|| {
        format!(
            "image {}: unsupported pixel format {:?}",
            image.index(),
            data.format
        )
    })?;
    let sampler = texture.sampler();
    Ok(Texture {
        width: data.width,
        height: data.height,
        rgba8,
        wrap_u: wrap_mode(sampler.wrap_s()),
        wrap_v: wrap_mode(sampler.wrap_t()),
    })
}

fn wrap_mode(mode: gltf::texture::WrappingMode) -> WrapMode {
    match mode {
        gltf::texture::WrappingMode::Repeat => WrapMode::Repeat,
        gltf::texture::WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
        gltf::texture::WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
    }
}

/// Expands grey, grey-alpha and RGB to RGBA and keeps the high byte of 16-bit channels.
/// Float images (which PNG and JPEG never decode to) give `None`.
fn to_rgba8(data: &gltf::image::Data) -> Option<Vec<u8>> {
    use gltf::image::Format;
    let (channels, bytes_per_channel) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT | Format::R32G32B32A32FLOAT => return None,
    };
    let texel_bytes = channels * bytes_per_channel;
    let texels = data.width as usize * data.height as usize;
    if data.pixels.len() < texels * texel_bytes {
        return None;
    }
    let channel = |texel: &[u8], c: usize| match bytes_per_channel {
        1 => texel[c],
        // 16-bit channels are stored in native byte order.
        _ => (u16::from_ne_bytes([texel[2 * c], texel[2 * c + 1]]) >> 8) as u8,
    };
    let mut rgba8 = Vec::with_capacity(texels * 4);
    for texel in data.pixels.chunks_exact(texel_bytes).take(texels) {
        let rgba = match channels {
            1 => [channel(texel, 0), channel(texel, 0), channel(texel, 0), 255],
            2 => [
                channel(texel, 0),
                channel(texel, 0),
                channel(texel, 0),
                channel(texel, 1),
            ],
            3 => [channel(texel, 0), channel(texel, 1), channel(texel, 2), 255],
            _ => [
                channel(texel, 0),
                channel(texel, 1),
                channel(texel, 2),
                channel(texel, 3),
            ],
        };
        rgba8.extend_from_slice(&rgba);
    }
    Some(rgba8)
}
