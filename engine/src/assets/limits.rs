//! What one file may ask for, checked before the work is done.
//!
//! Every limit is a constant here, documented in docs/LIMITS.md, and every refusal names the
//! file, the place, the value written and the limit. The numbers are chosen so that the
//! largest accepted scene stays within about 2 GiB on llvmpipe (the CI machine), and so that no
//! single GPU buffer passes wgpu's default `max_buffer_size` (256 MiB), which every adapter
//! offers: the flat path's unshared vertex buffer is the largest, 132 bytes per triangle.
//!
//! The alternative, catching allocation failures and wgpu errors after the fact, was rejected:
//! an allocation of 4 GB succeeds on Linux and the machine swaps or the OOM killer strikes, and
//! wgpu panics on a buffer beyond its limit rather than returning an error.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use super::AssetError;

/// Bytes a scene (RON) or demo file may hold.
pub const MAX_SCENE_FILE_BYTES: u64 = 64 << 20;
/// Bytes a `.gltf` (JSON) or `.glb` file may hold.
pub const MAX_GLTF_FILE_BYTES: u64 = 512 << 20;
/// Bytes of a glTF file's JSON (a `.gltf` file, or a `.glb` file's JSON chunk): parsed into
/// a document several times its size.
pub const MAX_GLTF_JSON_BYTES: u64 = 64 << 20;
/// Bytes all buffers of one glTF file may declare together.
pub const MAX_GLTF_BUFFER_BYTES: u64 = 512 << 20;
/// Bytes an image file (PNG or JPEG) may hold.
pub const MAX_IMAGE_FILE_BYTES: u64 = 64 << 20;

/// Vertices in one mesh (a primitive, a glTF mesh merged, or a built-in primitive).
pub const MAX_VERTICES_PER_MESH: u64 = 1 << 21;
/// Triangles in one mesh (the flat path's buffer: 132 bytes each, 138 MB at the limit).
pub const MAX_TRIANGLES_PER_MESH: u64 = 1 << 20;
/// Vertices in all the meshes a scene loads (meshes shared by several entities count once).
pub const MAX_VERTICES_PER_SCENE: u64 = 1 << 22;
/// Triangles in all the meshes a scene loads.
pub const MAX_TRIANGLES_PER_SCENE: u64 = 1 << 22;

/// The limits of one texture live with the texture (`scene/texture.rs`), which checks them
/// when it decodes a file.
pub use crate::scene::{MAX_TEXTURE_PIXELS, MAX_TEXTURE_SIDE};

/// Estimated bytes of all the textures of a scene: RGBA8 with the mip chain (× 4/3).
pub const MAX_TEXTURE_BYTES_PER_SCENE: u64 = 512 << 20;

/// Entities one scene may spawn, its glTF models' nodes and primitives included.
pub const MAX_ENTITIES: u64 = 1_000_000;
/// Levels of parents in one file's hierarchy (a root is level 1). The transform propagation
/// follows at most 10 000 levels; a scene file's hierarchy with a glTF model under it stays
/// below that.
pub const MAX_HIERARCHY_DEPTH: u64 = 1_000;

/// Frames a demo may have (at 240 fps, seven minutes).
pub const MAX_DEMO_FRAMES: u64 = 100_000;

/// Bytes a headless render may need for its frame (GPU targets, readback and the PNG) and,
/// with `--reference` or `--compare`, the f64 reference's buffers. 2 GiB: what a normal render
/// on llvmpipe fits in, with room for the scene.
pub const MAX_FRAME_BYTES: u64 = 2 << 30;
/// Estimated bytes per pixel of a GPU frame: colour and depth targets, the readback buffer,
/// the RGBA8 image and the PNG encoder's rows. Measured: `render --size 16384x16384` peaked at
/// 4.2 GB, 16 bytes per pixel.
pub const GPU_BYTES_PER_PIXEL: u64 = 16;
/// Estimated bytes per pixel of the f64 reference: colour and unclamped colour (24 each),
/// the four lights' shadow visibility (32), depth (8), the object id (4), the sRGB image (4)
/// and which visibilities count (1), rounded up. Its per-sample buffers are rendered in
/// bands of bounded size (`reference::raster`), whatever the image's size.
pub const REFERENCE_BYTES_PER_PIXEL: u64 = 104;

/// Checks a render size against [`MAX_FRAME_BYTES`]: the GPU frame, plus `references` f64
/// reference images rendered beside it (`--compare` holds two: one sample a pixel and the
/// supersampled one). The message names the size, the estimate and the limit.
pub fn check_frame_size(width: u32, height: u32, references: u64, gpu: bool) -> Result<(), String> {
    let pixels = width as u64 * height as u64;
    let per_pixel =
        if gpu { GPU_BYTES_PER_PIXEL } else { 0 } + references * REFERENCE_BYTES_PER_PIXEL;
    let bytes = pixels.saturating_mul(per_pixel);
    if bytes > MAX_FRAME_BYTES {
        let what = match (gpu, references) {
            (true, 0) | (false, 0) => "the GPU frame".to_string(),
            (true, 1) => "the GPU frame and the f64 reference".to_string(),
            (false, 1) => "the f64 reference".to_string(),
            (true, n) => format!("the GPU frame and {n} f64 references"),
            (false, n) => format!("{n} f64 references"),
        };
        return Err(format!(
            "render size {width}x{height} is not allowed: {what} would need about {} MiB \
             ({per_pixel} bytes a pixel); the limit is {} MiB",
            bytes >> 20,
            MAX_FRAME_BYTES >> 20
        ));
    }
    Ok(())
}

/// The estimated bytes of a scene's textures: RGBA8, and a third more for the mip chain.
pub fn texture_bytes(width: u32, height: u32) -> u64 {
    width as u64 * height as u64 * 4 * 4 / 3
}

pub use crate::scene::written;

/// What a file budget has spent so far, over one load (a scene and the models it places).
#[derive(Clone, Copy, Debug, Default)]
pub struct Budget {
    pub entities: u64,
    pub vertices: u64,
    pub triangles: u64,
    pub texture_bytes: u64,
}

impl Budget {
    /// Adds a mesh of `vertices` and `triangles`; the error names what passed which limit.
    pub fn add_mesh(&mut self, vertices: u64, triangles: u64) -> Result<(), String> {
        if vertices > MAX_VERTICES_PER_MESH {
            return Err(format!(
                "the mesh has {vertices} vertices; the limit per mesh is {MAX_VERTICES_PER_MESH}"
            ));
        }
        if triangles > MAX_TRIANGLES_PER_MESH {
            return Err(format!(
                "the mesh has {triangles} triangles; the limit per mesh is {MAX_TRIANGLES_PER_MESH}"
            ));
        }
        let (v, t) = (self.vertices + vertices, self.triangles + triangles);
        if v > MAX_VERTICES_PER_SCENE {
            return Err(format!(
                "the scene's meshes would hold {v} vertices; the limit per scene is {MAX_VERTICES_PER_SCENE}"
            ));
        }
        if t > MAX_TRIANGLES_PER_SCENE {
            return Err(format!(
                "the scene's meshes would hold {t} triangles; the limit per scene is {MAX_TRIANGLES_PER_SCENE}"
            ));
        }
        (self.vertices, self.triangles) = (v, t);
        Ok(())
    }

    /// Adds `count` entities.
    pub fn add_entities(&mut self, count: u64) -> Result<(), String> {
        let total = self.entities.saturating_add(count);
        if total > MAX_ENTITIES {
            return Err(format!(
                "the scene would spawn {total} entities; the limit is {MAX_ENTITIES}"
            ));
        }
        self.entities = total;
        Ok(())
    }

    /// Checks a texture's size from its header, before it is decoded, and adds its cost.
    pub fn add_texture(&mut self, width: u32, height: u32) -> Result<(), String> {
        check_texture_size(width, height)?;
        let total = self.texture_bytes + texture_bytes(width, height);
        if total > MAX_TEXTURE_BYTES_PER_SCENE {
            return Err(format!(
                "the scene's textures would take {} MiB (RGBA8 with mipmaps); the limit is {} MiB",
                total >> 20,
                MAX_TEXTURE_BYTES_PER_SCENE >> 20
            ));
        }
        self.texture_bytes = total;
        Ok(())
    }
}

/// The size limits of one texture.
pub fn check_texture_size(width: u32, height: u32) -> Result<(), String> {
    crate::scene::check_texture_size(width, height)
}

/// What a path is, when it is not a regular file.
fn kind_of(metadata: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = metadata.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Why `path` cannot be read as a regular file of at most `limit` bytes (symlinks followed):
/// "does not exist", "is a directory", "is a FIFO (named pipe)", "holds N bytes; the limit…".
/// `Ok` with its size otherwise. The file is not opened, so a FIFO cannot block.
pub fn check_regular_file(path: &Path, limit: u64) -> Result<u64, String> {
    let metadata = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(format!("{} does not exist", path.display()));
        }
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    if !metadata.is_file() {
        return Err(format!(
            "{} is {}, not a regular file",
            path.display(),
            kind_of(&metadata)
        ));
    }
    if metadata.len() > limit {
        return Err(format!(
            "{} holds {} bytes; the limit for this kind of file is {limit}",
            path.display(),
            metadata.len()
        ));
    }
    Ok(metadata.len())
}

/// Reads a regular file of at most `limit` bytes (see [`check_regular_file`]); the read itself
/// is capped too, so a file that grows while it is read cannot pass the limit.
pub fn read_capped(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let size = check_regular_file(path, limit)?;
    let file = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.len() as u64 > limit {
        return Err(format!(
            "{} holds more than {limit} bytes, the limit for this kind of file",
            path.display()
        ));
    }
    Ok(bytes)
}

/// The first `n` bytes of a regular file (fewer if it is shorter).
pub fn read_prefix(path: &Path, n: u64) -> Result<Vec<u8>, String> {
    let size = check_regular_file(path, u64::MAX)?;
    let file = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut bytes = Vec::with_capacity(size.min(n) as usize);
    file.take(n)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(bytes)
}

/// [`read_capped`] as an [`AssetError::Read`] of `path`.
pub fn read_file(path: &Path, limit: u64) -> Result<Vec<u8>, AssetError> {
    read_capped(path, limit).map_err(|reason| AssetError::Read {
        file: path.into(),
        reason,
    })
}

/// Text of a scene or demo file: at most [`MAX_SCENE_FILE_BYTES`], UTF-8 (an invalid byte is an
/// error at its line and column), a leading byte-order mark dropped.
pub fn read_text(path: &Path) -> Result<String, AssetError> {
    let bytes = read_file(path, MAX_SCENE_FILE_BYTES)?;
    text_of(bytes, path)
}

/// `bytes` as text (see [`read_text`]).
pub fn text_of(bytes: Vec<u8>, path: &Path) -> Result<String, AssetError> {
    let bytes = match bytes.strip_prefix(b"\xEF\xBB\xBF") {
        Some(rest) => rest.to_vec(),
        None => bytes,
    };
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        let start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let column = String::from_utf8_lossy(&valid[start..]).chars().count() + 1;
        let byte = e.as_bytes()[valid.len()];
        AssetError::invalid(
            path,
            format!("{line}:{column}"),
            format!("the file is not UTF-8 text (byte 0x{byte:02x})"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_shown_as_written() {
        assert_eq!(written(1e39), "1e39");
        assert_eq!(written(1e-300), "1e-300");
        assert_eq!(written(2.5), "2.5");
        assert_eq!(written(0.0), "0");
    }

    #[test]
    fn special_files_are_named_for_what_they_are() {
        let dir = std::env::temp_dir();
        let e = check_regular_file(&dir, 10).unwrap_err();
        assert!(e.contains("is a directory"), "{e}");
        let e = check_regular_file(Path::new("/dev/zero"), 10).unwrap_err();
        assert!(e.contains("is a character device"), "{e}");
        let e = check_regular_file(Path::new("/no/such/file"), 10).unwrap_err();
        assert!(e.contains("does not exist"), "{e}");
    }

    #[test]
    fn invalid_utf8_is_placed_and_a_bom_is_dropped() {
        let e = text_of(b"ab\ncd\xffe".to_vec(), Path::new("x.ron")).unwrap_err();
        assert!(e.to_string().starts_with("x.ron:2:3:"), "{e}");
        assert_eq!(
            text_of(b"\xEF\xBB\xBF(a)".to_vec(), Path::new("x")).unwrap(),
            "(a)"
        );
    }

    #[test]
    fn budgets_refuse_past_their_limits() {
        let mut b = Budget::default();
        assert!(b.add_mesh(MAX_VERTICES_PER_MESH + 1, 1).is_err());
        assert!(b.add_mesh(10, 10).is_ok());
        assert!(b.add_texture(16_384, 16_384).is_err());
        assert!(b.add_texture(4096, 4096).is_ok());
        assert!(b.add_entities(MAX_ENTITIES + 1).is_err());
    }
}
