//! The glTF document as JSON, before the `gltf` crate sees it: the GLB container split, what
//! a still-frame metallic-roughness renderer does not use removed (with one warning, never a
//! rejection), and the checks for what the crate assumes instead of checking.

use gltf::mesh::Semantic;
use gltf::Document;

/// Top-level parts of a document the renderer never reads. Animations go first: their
/// channel targets may use `KHR_animation_pointer` (no `node`), which the crate's JSON schema
/// rejects although nothing here animates.
const UNUSED: &[&str] = &["animations"];

/// The validated document and the GLB binary chunk, if any.
pub fn parse_document(
    bytes: &[u8],
    model_name: &str,
) -> Result<(Document, Option<Vec<u8>>), String> {
    check_glb_header(bytes)?;
    let (json, blob) = if bytes.starts_with(b"glTF") {
        let glb = gltf::Glb::from_slice(bytes).map_err(|e| format!("not a valid GLB file: {e}"))?;
        (glb.json.into_owned(), glb.bin.map(|b| b.into_owned()))
    } else {
        (bytes.to_vec(), None)
    };
    let json = without_unused_parts(&json, model_name)?;
    let json: gltf::json::Root =
        serde_json::from_value(json).map_err(|e| format!("not a valid glTF 2.0 file: {e}"))?;
    check_before_validation(&json)?;
    let document = Document::from_json(json).map_err(|e| e.to_string())?;
    Ok((document, blob))
}

/// `json` parsed, without the [`UNUSED`] parts, saying once which were dropped. (Parsed once:
/// the document is then read from the value, not from text again.)
fn without_unused_parts(json: &[u8], model_name: &str) -> Result<serde_json::Value, String> {
    let mut root: serde_json::Value =
        serde_json::from_slice(json).map_err(|e| format!("not a valid glTF 2.0 file: {e}"))?;
    let Some(object) = root.as_object_mut() else {
        return Err("not a valid glTF 2.0 file: the document is not a JSON object".to_owned());
    };
    let dropped: Vec<String> = UNUSED
        .iter()
        .filter_map(|&key| {
            let value = object.remove(key)?;
            let count = value.as_array().map_or(1, Vec::len);
            (count > 0).then(|| format!("{count} {key}"))
        })
        .collect();
    if !dropped.is_empty() {
        log::warn!(
            "{model_name}: ignored {} (probelight renders a still frame)",
            dropped.join(", ")
        );
    }
    Ok(root)
}

/// The `gltf` crate's GLB parser subtracts before it checks; refuse a header it would
/// underflow on.
fn check_glb_header(bytes: &[u8]) -> Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    let length = bytes
        .get(8..12)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
        .ok_or("truncated GLB header")?;
    if length < 12 || length > bytes.len() {
        return Err(format!(
            "truncated or corrupt GLB: header says {length} bytes, file has {}",
            bytes.len()
        ));
    }
    Ok(())
}

/// What the `gltf` crate assumes instead of checking (it indexes or unwraps with these): the
/// version, that a `POSITION` attribute names an existing accessor, and that an image has a
/// MIME type when it lives in a buffer view and a URI otherwise.
fn check_before_validation(json: &gltf::json::Root) -> Result<(), String> {
    if !json.asset.version.starts_with("2.") {
        let version = &json.asset.version;
        return Err(format!(
            "glTF version {version} is not supported (2.x only)"
        ));
    }
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let positions = gltf::json::validation::Checked::Valid(Semantic::Positions);
            if let Some(index) = primitive.attributes.get(&positions) {
                if index.value() >= json.accessors.len() {
                    return Err(format!(
                        "mesh {m} primitive {p}: POSITION accessor {} does not exist",
                        index.value()
                    ));
                }
            }
        }
    }
    for (i, image) in json.images.iter().enumerate() {
        match (&image.buffer_view, &image.mime_type, &image.uri) {
            (Some(_), None, _) => return Err(format!("image {i}: bufferView without mimeType")),
            (None, _, None) => return Err(format!("image {i}: neither uri nor bufferView")),
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn animations_are_dropped_and_everything_else_kept() {
        let json = br#"{"asset":{"version":"2.0"},"animations":[{"channels":[{"sampler":0,"target":{"path":"pointer"}}],"samplers":[]}],"meshes":[]}"#;
        let value = without_unused_parts(json, "test").unwrap();
        assert!(value.get("animations").is_none());
        assert_eq!(value["asset"]["version"], "2.0");
        assert!(value.get("meshes").is_some());
        let plain = br#"{"asset":{"version":"2.0"}}"#;
        let plain_value: serde_json::Value = serde_json::from_slice(plain).unwrap();
        assert_eq!(without_unused_parts(plain, "test").unwrap(), plain_value);
        assert!(without_unused_parts(b"[1, 2]", "test").is_err());
        assert!(without_unused_parts(b"{ nope", "test").is_err());
    }
}
