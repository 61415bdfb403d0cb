//! Reading the files a scene names: only regular files (a FIFO would block, `/dev/zero` never
//! ends), and at most the bytes their kind may hold ([`crate::limits`]), checked before a byte
//! is read.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::assets::AssetError;
use crate::limits::MAX_SCENE_FILE_BYTES;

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

/// Why a write failed, worded for the person who must free the space or fix the folder: the
/// system's message, with what it means where the cause is the disk or the folder rather than
/// the data (a full disk, a quota, a file size limit such as `ulimit -f`, a read-only folder).
pub fn write_error_reason(error: &std::io::Error) -> String {
    use std::io::ErrorKind;
    let hint = match error.kind() {
        ErrorKind::StorageFull => Some("the disk is full"),
        ErrorKind::QuotaExceeded => Some("the disk quota is used up"),
        ErrorKind::FileTooLarge => Some("past the file size limit (ulimit -f)"),
        ErrorKind::ReadOnlyFilesystem => Some("the file system is read-only"),
        ErrorKind::PermissionDenied => Some("the folder or the file is not writable"),
        _ => None,
    };
    match hint {
        Some(hint) => format!("{error}: {hint}"),
        None => error.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
