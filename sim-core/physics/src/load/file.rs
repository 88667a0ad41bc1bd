//! The one way the loader reads a file: [`read_bounded`]. Only regular files (a FIFO, a
//! device, a directory or a socket is refused by kind, before it is opened for reading
//! and again on the opened file), and at most a stated number of bytes, so that a path to
//! `/dev/zero`, `/dev/urandom` or a FIFO is an error and never a read without end (issue
//! 18). Every file a model names goes through here: XML files, meshes, glTF buffers and
//! height files.

use std::fmt;
use std::fs::{File, Metadata, OpenOptions};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Why a file was not read. The message names the path and the reason, never the
/// contents.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileError {
    pub path: PathBuf,
    /// What kind of file it was to be ("XML file", "mesh file", ...).
    pub what: String,
    /// Why not, without the path: "it is a FIFO (named pipe), not a regular file".
    pub reason: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: cannot read the {}: {}",
            self.path.display(),
            self.what,
            self.reason
        )
    }
}

impl std::error::Error for FileError {}

/// What a file system entry is, in words, if it is not a regular file.
fn not_regular(meta: &Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// Checks, without opening it, that `path` is a regular file (symbolic links followed).
pub fn check_regular(path: &Path, what: &str) -> Result<(), FileError> {
    let err = |reason: String| FileError {
        path: path.to_path_buf(),
        what: what.to_string(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(|e| err(e.to_string()))?;
    match not_regular(&meta) {
        Some(kind) => Err(err(format!("it is {kind}, not a regular file"))),
        None => Ok(()),
    }
}

fn open(path: &Path) -> std::io::Result<File> {
    let mut o = OpenOptions::new();
    o.read(true);
    // Non-blocking: should the path have become a FIFO since the check, the open returns
    // at once instead of waiting for a writer (the opened file is checked again below).
    // On a regular file the flag does nothing.
    // The constant is Linux's O_NONBLOCK on x86-64 and AArch64 (`0o4000`, asm-generic
    // fcntl.h), written here so that the physics library links no libc crate; elsewhere the
    // check of the opened file below still refuses a FIFO.
    #[cfg(all(
        target_os = "linux",
        any(target_arch = "x86_64", target_arch = "aarch64")
    ))]
    {
        use std::os::unix::fs::OpenOptionsExt;
        const O_NONBLOCK: i32 = 0o4000;
        o.custom_flags(O_NONBLOCK);
    }
    o.open(path)
}

/// Reads the regular file at `path` (symbolic links followed), at most `limit` bytes: a
/// larger file is an error. `what` names the kind of file in the message ("XML file",
/// "mesh file", ...).
pub fn read_bounded(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>, FileError> {
    read(path, limit, what, true)
}

/// The first `n` bytes of the regular file at `path` (all of it if it is shorter), as
/// [`read_bounded`] checks it.
pub fn read_prefix(path: &Path, n: u64, what: &str) -> Result<Vec<u8>, FileError> {
    read(path, n, what, false)
}

fn read(path: &Path, limit: u64, what: &str, whole: bool) -> Result<Vec<u8>, FileError> {
    let err = |reason: String| FileError {
        path: path.to_path_buf(),
        what: what.to_string(),
        reason,
    };
    let io = |e: std::io::Error| err(e.to_string());
    let meta = std::fs::metadata(path).map_err(io)?;
    let refuse = |kind: &str| err(format!("it is {kind}, not a regular file"));
    if let Some(kind) = not_regular(&meta) {
        return Err(refuse(kind));
    }
    let file = open(path).map_err(io)?;
    // The entry may have been replaced between the check and the open.
    let meta = file.metadata().map_err(io)?;
    if let Some(kind) = not_regular(&meta) {
        return Err(refuse(kind));
    }
    let too_big = || {
        err(format!(
            "it is larger than the limit of {} bytes ({} MiB)",
            limit,
            limit >> 20
        ))
    };
    if whole && meta.len() > limit {
        return Err(too_big());
    }
    let mut bytes = Vec::with_capacity(meta.len().min(limit) as usize);
    let take = if whole { limit + 1 } else { limit };
    file.take(take).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(too_big());
    }
    Ok(bytes)
}

/// [`read_bounded`], then the bytes as UTF-8 text (an error says where the first invalid
/// byte is, not what it is).
pub fn read_text_bounded(path: &Path, limit: u64, what: &str) -> Result<String, FileError> {
    let bytes = read_bounded(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let b = e.as_bytes();
        let line = b[..at].iter().filter(|&&c| c == b'\n').count() + 1;
        FileError {
            path: path.to_path_buf(),
            what: what.to_string(),
            reason: format!("it is not UTF-8 text (an invalid byte on line {line})"),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_directories_and_oversized_files_are_refused_by_kind_and_size() {
        let e = read_bounded(Path::new("/dev/zero"), 1 << 20, "XML file").unwrap_err();
        assert!(e.reason.contains("character device"), "{e}");
        let e = read_bounded(Path::new("/"), 1 << 20, "XML file").unwrap_err();
        assert!(e.reason.contains("directory"), "{e}");
        let dir = std::env::temp_dir().join(format!("sim_file_rs_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("big.xml");
        std::fs::write(&f, vec![b'\n'; 2000]).unwrap();
        let e = read_bounded(&f, 1000, "XML file").unwrap_err();
        assert!(
            e.reason.contains("larger than the limit of 1000 bytes"),
            "{e}"
        );
        assert_eq!(read_bounded(&f, 2000, "XML file").unwrap().len(), 2000);
        std::fs::write(&f, b"ok\n\xff\xfe").unwrap();
        let e = read_text_bounded(&f, 1000, "XML file").unwrap_err();
        assert!(
            e.reason.contains("not UTF-8") && e.reason.contains("line 2"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
