//! Bounded reads: every input file is read only if it is a regular file (a FIFO would hang,
//! `/dev/zero` would never end) and no larger than the cap for its kind, so hostile input cannot
//! exhaust memory before it is even parsed.

use std::io::Read;
use std::path::Path;

/// The largest file each kind of input may be, in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cap {
    /// A glTF/GLB avatar, or one of its external buffers: 1 GiB.
    Model,
    /// An image referenced by a glTF or read for detection: 256 MiB.
    Image,
    /// Landmark files, sequences, weights, calibrations, profiles, manifests: 256 MiB.
    Text,
}

impl Cap {
    /// The cap in bytes.
    #[must_use]
    pub const fn bytes(self) -> u64 {
        match self {
            Cap::Model => 1 << 30,
            Cap::Image | Cap::Text => 256 << 20,
        }
    }
}

fn invalid(message: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, message)
}

/// Reads `path` whole, refusing anything but a regular file (symbolic links are followed) and
/// anything over `cap`. The error carries no path: callers name the file.
///
/// # Errors
/// The file cannot be opened or read, is not a regular file, or is larger than the cap.
pub fn read_bytes(path: &Path, cap: Cap) -> std::io::Result<Vec<u8>> {
    let limit = cap.bytes();
    let meta = std::fs::metadata(path)?;
    if let Some(kind) = special_kind(&meta) {
        return Err(invalid(format!("is {kind}, not a regular file")));
    }
    let too_big = |len: u64| invalid(format!("is {len} bytes, over the {limit}-byte cap for this input"));
    if meta.len() > limit {
        return Err(too_big(meta.len()));
    }
    let file = std::fs::File::open(path)?;
    // The path could have been swapped between the check and the open: check what was opened.
    let opened = file.metadata()?;
    if let Some(kind) = special_kind(&opened) {
        return Err(invalid(format!("is {kind}, not a regular file")));
    }
    let mut bytes = Vec::with_capacity(opened.len().min(limit) as usize);
    // A file that grows while it is read (or reports no size, like /proc) stops at the cap.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads `path` as UTF-8 text (see [`read_bytes`]), a leading byte-order mark removed.
///
/// # Errors
/// See [`read_bytes`]; or the file is not UTF-8.
pub fn read_text(path: &Path, cap: Cap) -> std::io::Result<String> {
    let bytes = read_bytes(path, cap)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_owned(),
        None => text,
    })
}

/// What a path that is not a regular file is, for messages; `None` for a regular file.
#[must_use]
pub fn special_kind(meta: &std::fs::Metadata) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    let kind = meta.file_type();
    if kind.is_file() {
        None
    } else if kind.is_dir() {
        Some("a directory")
    } else if kind.is_char_device() {
        Some("a character device")
    } else if kind.is_block_device() {
        Some("a block device")
    } else if kind.is_fifo() {
        Some("a FIFO")
    } else if kind.is_socket() {
        Some("a socket")
    } else if kind.is_symlink() {
        Some("a symbolic link")
    } else {
        Some("not a regular file")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_refused_without_reading() {
        let dir = crate::test_scratch::scratch_dir("bounded");
        let fifo = dir.path().join("pipe");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        // Would block forever if it were opened.
        let e = read_bytes(&fifo, Cap::Text).unwrap_err().to_string();
        assert!(e.contains("FIFO"), "{e}");
        let e = read_bytes(dir.path(), Cap::Text).unwrap_err().to_string();
        assert!(e.contains("directory"), "{e}");
        if Path::new("/dev/zero").exists() {
            let e = read_bytes(Path::new("/dev/zero"), Cap::Model).unwrap_err().to_string();
            assert!(e.contains("character device"), "{e}");
        }
        let text = dir.path().join("bom.json");
        std::fs::write(&text, "\u{feff}[1]").unwrap();
        assert_eq!(read_text(&text, Cap::Text).unwrap(), "[1]");
        std::fs::write(&text, [0xff, 0xfe]).unwrap();
        assert!(read_text(&text, Cap::Text).unwrap_err().to_string().contains("UTF-8"));
    }

    #[test]
    fn a_file_over_the_cap_is_refused() {
        let dir = crate::test_scratch::scratch_dir("bounded-cap");
        let big = dir.path().join("big.txt");
        let file = std::fs::File::create(&big).unwrap();
        // Sparse: no disk space used.
        file.set_len(Cap::Text.bytes() + 1).unwrap();
        let e = read_bytes(&big, Cap::Text).unwrap_err().to_string();
        assert!(e.contains("cap"), "{e}");
    }
}
