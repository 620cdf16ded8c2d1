//! From a path to a validated glTF document and its buffers: the .glb container, the JSON, and
//! buffer and image URIs (data URIs, relative paths, `file:`), each failure named.

use std::path::{Path, PathBuf};

use gltf::Document;

use crate::avatar::{BUNDLED_GLB, BUNDLED_PATH};
use crate::input::{read_bytes, Cap};

/// A parsed, validated document and the bytes of each of its buffers (index = buffer index).
pub(super) struct Source {
    pub document: Document,
    pub buffers: Vec<Vec<u8>>,
    /// The directory relative URIs resolve against.
    pub base_dir: PathBuf,
}

/// Reads and validates `path`; buffers are loaded and checked against their `byteLength`.
pub(super) fn open(path: &Path) -> Result<Source, String> {
    let bytes = match read_bytes(path, Cap::Model) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && path == Path::new(BUNDLED_PATH) => {
            BUNDLED_GLB.to_vec()
        }
        Err(e) => return Err(format!("cannot read the file: {e}")),
    };
    from_bytes(&bytes, path)
}

/// Validates the glTF or .glb `bytes` as if read from `path` (relative URIs resolve against its
/// folder); buffers are loaded and checked against their `byteLength`.
pub(super) fn from_bytes(bytes: &[u8], path: &Path) -> Result<Source, String> {
    let (json, bin) = if bytes.starts_with(b"glTF") { split_glb(bytes)? } else { (bytes, None) };
    let document = parse(json)?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let index = buffer.index();
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => match (index, bin) {
                (0, Some(bin)) => bin.to_vec(),
                _ => return Err(format!("buffer {index} refers to a .glb BIN chunk, and there is none")),
            },
            gltf::buffer::Source::Uri(uri) => {
                read_uri(uri, &base_dir, Cap::Model).map_err(|e| format!("buffer {index}: {e}"))?
            }
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "buffer {index} has {} bytes, fewer than its byteLength {} (truncated?)",
                data.len(),
                buffer.length()
            ));
        }
        buffers.push(data);
    }
    Ok(Source { document, buffers, base_dir })
}

/// The JSON and BIN chunks of the `.glb` at `path` (the bundled avatar's own copy when
/// [`BUNDLED_PATH`] is asked for and absent); `Err` names the problem, not the file.
pub(crate) fn read_glb(path: &Path) -> Result<(Vec<u8>, Option<Vec<u8>>), String> {
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && path == Path::new(BUNDLED_PATH) => {
            BUNDLED_GLB.to_vec()
        }
        Err(e) => return Err(format!("cannot read the file: {e}")),
    };
    if !bytes.starts_with(b"glTF") {
        return Err("not a .glb file (a .gltf avatar can be packed into one, e.g. with gltf-pipeline)".into());
    }
    let (json, bin) = split_glb(&bytes)?;
    Ok((json.to_vec(), bin.map(<[u8]>::to_vec)))
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a .glb into its JSON chunk and optional BIN chunk (glTF 2.0 §4.4).
///
/// Done here rather than by gltf-rs, whose GLB reader underflows on a header length below 12.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    let truncated = |what: &str| format!("truncated .glb: {} bytes end inside the {what}", bytes.len());
    let version = u32_at(bytes, 4).ok_or_else(|| truncated("12-byte header"))?;
    let declared = u32_at(bytes, 8).ok_or_else(|| truncated("12-byte header"))? as usize;
    if version != 2 {
        return Err(format!(".glb container version {version}, expected 2"));
    }
    if declared > bytes.len() {
        return Err(format!(
            "truncated .glb: the header says {declared} bytes, the file has {}",
            bytes.len()
        ));
    }
    let bytes = &bytes[..declared];
    let mut chunks = Vec::new();
    let mut at = 12;
    while at < bytes.len() {
        let length = u32_at(bytes, at).ok_or_else(|| truncated("chunk header"))? as usize;
        let kind = bytes.get(at + 4..at + 8).ok_or_else(|| truncated("chunk header"))?;
        let data = at.checked_add(8 + length).and_then(|end| bytes.get(at + 8..end)).ok_or_else(|| {
            format!("truncated .glb: chunk {} claims {length} bytes past the end", chunks.len())
        })?;
        chunks.push((kind, data));
        at += 8 + length;
    }
    match chunks.as_slice() {
        [(b"JSON", json), rest @ ..] => {
            let bin = match rest.first() {
                Some((b"BIN\0", bin)) => Some(*bin),
                _ => None,
            };
            Ok((json, bin))
        }
        [] => Err("the .glb has no chunks".into()),
        _ => Err("the .glb's first chunk is not JSON".into()),
    }
}

/// Deserializes and validates the JSON.
///
/// The work runs under `catch_unwind` as a last resort: gltf-json's deserializer and validator
/// are not documented panic-free on hostile input, and a malformed avatar must be an error, not
/// a crash (the corruption test feeds it thousands of damaged files).
fn parse(json: &[u8]) -> Result<Document, String> {
    let parsed = std::panic::catch_unwind(|| -> Result<Document, String> {
        let root: gltf::json::Root =
            gltf::json::deserialize::from_slice(json).map_err(|e| format!("not valid glTF JSON: {e}"))?;
        let version = root.asset.version.as_str();
        if !version.starts_with("2.") {
            return Err(format!("glTF version {version:?}, expected 2.x"));
        }
        precheck(&root)?;
        Document::from_json(root).map_err(|e| match e {
            gltf::Error::Validation(errors) => {
                let shown: Vec<String> =
                    errors.iter().take(5).map(|(path, error)| format!("{path}: {error}")).collect();
                format!("invalid glTF ({} problems): {}", errors.len(), shown.join("; "))
            }
            other => format!("invalid glTF: {other}"),
        })
    });
    parsed.unwrap_or_else(|_| Err("gltf-rs panicked while parsing this file (malformed glTF)".into()))
}

/// Checks what gltf-rs indexes or unwraps before (or without) validating it: the POSITION
/// accessor index (read by its validation hook), each image's source and each camera's
/// projection object.
fn precheck(root: &gltf::json::Root) -> Result<(), String> {
    use gltf::json::camera::Type;
    use gltf::json::validation::Checked;
    for (i, camera) in root.cameras.iter().enumerate() {
        let present = match camera.type_ {
            Checked::Valid(Type::Perspective) => camera.perspective.is_some(),
            Checked::Valid(Type::Orthographic) => camera.orthographic.is_some(),
            Checked::Invalid => true, // validation reports the bad type
        };
        if !present {
            return Err(format!("camera {i}: its type's projection object is missing"));
        }
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive.attributes.get(&Checked::Valid(gltf::Semantic::Positions));
            if let Some(index) = position.filter(|i| i.value() >= root.accessors.len()) {
                return Err(format!(
                    "mesh {m} primitive {p}: POSITION accessor {} does not exist",
                    index.value()
                ));
            }
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        match (&image.buffer_view, &image.mime_type, &image.uri) {
            (Some(_), Some(_), _) | (None, _, Some(_)) => {}
            (Some(_), None, _) => return Err(format!("image {i} has a bufferView but no mimeType")),
            (None, _, None) => return Err(format!("image {i} has neither a uri nor a bufferView")),
        }
    }
    Ok(())
}

/// The bytes behind a URI: a `data:` URI, or a `file:` or plain path relative to `base_dir` and
/// confined to it (no absolute paths, no `..`), read as a regular file of at most `cap`.
pub(super) fn read_uri(uri: &str, base_dir: &Path, cap: Cap) -> Result<Vec<u8>, String> {
    if uri.starts_with("data:") {
        return gltf::buffer::Data::from_source(gltf::buffer::Source::Uri(uri), None)
            .map(|data| data.0)
            .map_err(|e| format!("bad data URI: {e}"));
    }
    let relative = match uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        Some(path) => percent_decode(path)?,
        None if uri.contains(':') => return Err(format!("unsupported URI scheme in {uri:?}")),
        None => percent_decode(uri)?,
    };
    let resolved = if crate::avatar::outside_uris_allowed() {
        if relative.is_empty() {
            return Err("empty URI".into());
        }
        base_dir.join(&relative)
    } else {
        base_dir.join(confined(&relative)?)
    };
    read_bytes(&resolved, cap).map_err(|e| format!("cannot read external file {}: {e}", resolved.display()))
}

/// `relative` when it stays inside the glTF's folder: not absolute, no `..` component. (A
/// symbolic link inside the folder is still followed; the folder's owner put it there.)
fn confined(relative: &str) -> Result<&Path, String> {
    use std::path::Component;
    let path = Path::new(relative);
    for component in path.components() {
        match component {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => {
                return Err(format!(
                "URI {relative:?} leaves the glTF's folder (`..`); refused (--allow-outside-uris reads it)"
            ))
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "URI {relative:?} is an absolute path; only paths inside the glTF's folder are read \
                     (--allow-outside-uris reads it)"
                ))
            }
        }
    }
    if relative.is_empty() {
        return Err("empty URI".into());
    }
    Ok(path)
}

/// Decodes `%XX` escapes (RFC 3986); a `%` not followed by two hex digits stays as it is.
fn percent_decode(text: &str) -> Result<String, String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .filter(|h| h.iter().all(u8::is_ascii_hexdigit))
            .and_then(|h| std::str::from_utf8(h).ok());
        match (bytes[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(byte)) => {
                out.push(byte);
                i += 3;
            }
            (byte, _) => {
                out.push(byte);
                i += 1;
            }
        }
    }
    String::from_utf8(out).map_err(|_| format!("URI {text:?} is not UTF-8 once decoded"))
}
