//! A glTF file opened: its JSON parsed and checked ([`super::checks`]), its buffers loaded
//! from the file itself, from `data:` URIs or from files beside it, each declared size checked
//! against the bytes really there before anything is allocated or read.

use std::path::Path;

use base64::Engine as _;

use super::checks;
use crate::assets::AssetError;
use crate::assets::files;
use crate::limits;

/// A parsed glTF file with its buffers loaded and checked.
pub(super) struct Source {
    pub(super) file: std::path::PathBuf,
    pub(super) document: gltf::Document,
    pub(super) buffers: Vec<Vec<u8>>,
    /// The JSON as written, for quoting numbers in messages.
    pub(super) json: Vec<u8>,
    /// `json` parsed, once, when something the gltf crate drops must be read from it.
    parsed: std::sync::OnceLock<Option<serde_json::Value>>,
}

pub(super) fn invalid(
    file: &Path,
    place: impl Into<String>,
    message: impl Into<String>,
) -> AssetError {
    AssetError::invalid(file, place, message)
}

/// The JSON text of a `.gltf` file or of a `.glb` file's first chunk, kept for quoting
/// numbers as they were written (serde has already turned 1e39 into an f32 infinity); parsed
/// only when a message needs it.
fn json_text(bytes: &[u8]) -> Vec<u8> {
    let json = if bytes.starts_with(b"glTF") {
        bytes
            .get(12..16)
            .and_then(|b| b.try_into().ok())
            .map(|b| u32::from_le_bytes(b) as usize)
            .and_then(|length| bytes.get(20..20usize.checked_add(length)?))
            .unwrap_or(&[])
    } else {
        bytes
    };
    json.to_vec()
}

/// The number at a JSON `path` (keys and indices, separated by dots) as written, or
/// `fallback`.
pub(super) fn as_written(json: &[u8], path: &str, fallback: f32) -> String {
    let parsed = serde_json::from_slice::<serde_json::Value>(json).ok();
    let mut v = parsed.as_ref();
    for key in path.split('.') {
        v = v.and_then(|v| match key.parse::<usize>() {
            Ok(i) => v.get(i),
            Err(_) => v.get(key),
        });
    }
    match v {
        Some(serde_json::Value::Number(n)) => n
            .as_f64()
            .map_or_else(|| n.to_string(), crate::scene::written),
        _ => crate::scene::written32(fallback),
    }
}

/// Decodes a `data:` URI's payload, refusing one smaller than `declared` before decoding.
fn data_uri(uri: &str, declared: usize) -> Result<Vec<u8>, String> {
    let payload = uri
        .split_once(";base64,")
        .map(|(_, p)| p)
        .ok_or("only base64 data URIs are supported")?;
    if payload.len() / 4 * 3 + 3 < declared {
        return Err(format!(
            "declares {declared} bytes but its data URI holds at most {}",
            payload.len() / 4 * 3
        ));
    }
    base64::engine::general_purpose::STANDARD
        .decode(payload)
        .map_err(|e| format!("bad base64: {e}"))
}

/// A URI's `%XX` escapes decoded (a file name with spaces is written `a%20b.bin`).
pub(super) fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        // Byte-wise, so a '%' before a multi-byte character cannot split it.
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let (Some(hi), Some(lo)) = (hex(bytes[i + 1]), hex(bytes[i + 2]))
        {
            out.push((hi * 16 + lo) as u8);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl Source {
    pub(super) fn open(file: &Path) -> Result<Self, AssetError> {
        let bytes = files::read_file(file, limits::MAX_GLTF_FILE_BYTES)?;
        Self::from_bytes(&bytes, file)
    }

    pub(super) fn from_bytes(bytes: &[u8], file: &Path) -> Result<Self, AssetError> {
        let json_len = if bytes.starts_with(b"glTF") {
            bytes
                .get(12..16)
                .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64)
        } else {
            bytes.len() as u64
        };
        if json_len > limits::MAX_GLTF_JSON_BYTES {
            return Err(invalid(
                file,
                "document",
                format!(
                    "its JSON is {json_len} bytes; the limit is {}",
                    limits::MAX_GLTF_JSON_BYTES
                ),
            ));
        }
        let mut gltf = gltf::Gltf::from_slice_without_validation(bytes)
            .map_err(|e| invalid(file, "document", e.to_string()))?;
        // The gltf crate's own validation indexes accessors before checking them; check the
        // references it would trip on first, then let it validate the rest.
        let root = gltf.document.clone().into_json();
        checks::check_root(&root).map_err(|(place, message)| invalid(file, place, message))?;
        gltf.document = gltf::Document::from_json(root)
            .map_err(|e| invalid(file, "document", e.to_string()))?;
        let base = file.parent().unwrap_or(Path::new("."));
        let mut buffers = Vec::new();
        let mut total = 0u64;
        for buffer in gltf.document.buffers() {
            let place = format!("buffers[{}]", buffer.index());
            let declared = buffer.length();
            total = total.saturating_add(declared as u64);
            if total > limits::MAX_GLTF_BUFFER_BYTES {
                return Err(invalid(
                    file,
                    &place,
                    format!(
                        "declares {declared} bytes ({total} with the buffers before it); the \
                         limit for all the buffers of a file is {}",
                        limits::MAX_GLTF_BUFFER_BYTES
                    ),
                ));
            }
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => {
                    let blob = gltf.blob.as_deref().ok_or_else(|| {
                        invalid(file, &place, "refers to a GLB binary chunk the file lacks")
                    })?;
                    if blob.len() < declared {
                        return Err(invalid(
                            file,
                            &place,
                            format!(
                                "declares {declared} bytes but the binary chunk holds {}",
                                blob.len()
                            ),
                        ));
                    }
                    blob[..declared].to_vec()
                }
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    data_uri(uri, declared).map_err(|e| invalid(file, &place, e))?
                }
                gltf::buffer::Source::Uri(uri) => {
                    let path = base.join(percent_decode(uri));
                    let size = files::check_regular_file(&path, u64::MAX)
                        .map_err(|e| invalid(file, &place, format!("buffer file {e}")))?;
                    if size < declared as u64 {
                        return Err(invalid(
                            file,
                            &place,
                            format!(
                                "declares {declared} bytes but {} has {size}",
                                path.display()
                            ),
                        ));
                    }
                    // Only the declared bytes are read: the rest of the file is not the buffer's.
                    let data = files::read_prefix(&path, declared as u64)
                        .map_err(|e| invalid(file, &place, format!("buffer file {e}")))?;
                    if data.starts_with(b"version https://git-lfs") {
                        return Err(invalid(
                            file,
                            &place,
                            format!(
                                "{} is a Git LFS pointer, not the buffer's data",
                                path.display()
                            ),
                        ));
                    }
                    data
                }
            };
            if data.len() < declared {
                return Err(invalid(
                    file,
                    &place,
                    format!("declares {declared} bytes but holds {}", data.len()),
                ));
            }
            buffers.push(data);
        }
        Ok(Self {
            file: file.into(),
            document: gltf.document,
            buffers,
            json: json_text(bytes),
            parsed: std::sync::OnceLock::new(),
        })
    }
    /// The JSON as written, parsed on first use (`None` if it does not parse as JSON alone).
    pub(super) fn json_value(&self) -> Option<&serde_json::Value> {
        self.parsed
            .get_or_init(|| serde_json::from_slice(&self.json).ok())
            .as_ref()
    }

    /// An image's encoded bytes: from its buffer view, its `data:` URI, or the file its URI
    /// names beside the model (a regular file within the image limit). `Err` says why not.
    pub(super) fn image_bytes(&self, image: &gltf::Image) -> Result<Vec<u8>, String> {
        let base = self.file.parent().unwrap_or(Path::new("."));
        match image.source() {
            gltf::image::Source::View { view, .. } => {
                let buffer = &self.buffers[view.buffer().index()];
                view.offset()
                    .checked_add(view.length())
                    .and_then(|end| buffer.get(view.offset()..end))
                    .map(<[u8]>::to_vec)
                    .ok_or_else(|| "its buffer view is out of range".to_string())
            }
            gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => data_uri(uri, 0),
            gltf::image::Source::Uri { uri, .. } => {
                let path = base.join(percent_decode(uri));
                files::read_capped(&path, limits::MAX_IMAGE_FILE_BYTES)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_handles_escapes_and_plain_text() {
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("plain.bin"), "plain.bin");
        assert_eq!(percent_decode("bad%2"), "bad%2");
        assert_eq!(
            percent_decode("%é%zz"),
            "%é%zz",
            "no panic on a multi-byte character"
        );
    }
}
