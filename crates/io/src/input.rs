//! Bounded input: only regular files, each within a stated size.

use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Why a file could not be read.
#[derive(Debug)]
pub enum InputError {
    /// It could not be opened or read.
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        error: std::io::Error,
    },
    /// It is not a regular file (a folder, a FIFO, a device, a socket).
    NotARegularFile {
        /// The file.
        path: PathBuf,
    },
    /// It is larger than the limit.
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, bytes.
        limit_bytes: u64,
    },
}

impl InputError {
    /// What is wrong, without the file's name (for an error that names the file itself).
    pub fn reason(&self) -> String {
        match self {
            Self::Io { error, .. } => format!("cannot read: {error}"),
            Self::NotARegularFile { .. } => {
                "not a regular file (a folder, FIFO or device is not read)".to_owned()
            }
            Self::TooLarge { limit_bytes, .. } => {
                format!("larger than the {limit_bytes}-byte limit for this kind of file")
            }
        }
    }

    /// The file.
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Io { path, .. }
            | Self::NotARegularFile { path }
            | Self::TooLarge { path, .. } => path,
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path().display(), self.reason())
    }
}

impl std::error::Error for InputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// Open `path` for reading without blocking on a FIFO, and check that what was opened is a
/// regular file (the check is on the open handle, so a file swapped for a FIFO after a check
/// by name cannot slip through).
fn open_regular(path: &Path) -> Result<std::fs::File, InputError> {
    use std::os::unix::fs::OpenOptionsExt;
    let io = |error| InputError::Io {
        path: path.to_owned(),
        error,
    };
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(io)?;
    if !file.metadata().map_err(io)?.is_file() {
        return Err(InputError::NotARegularFile {
            path: path.to_owned(),
        });
    }
    Ok(file)
}

/// The bytes of the regular file `path`, at most `limit_bytes` of them.
pub fn read_regular(path: &Path, limit_bytes: u64) -> Result<Vec<u8>, InputError> {
    let file = open_regular(path)?;
    let mut bytes = Vec::new();
    // One byte more than the limit tells a file at the limit from one beyond it (a file that
    // grows while it is read is caught too).
    file.take(limit_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|error| InputError::Io {
            path: path.to_owned(),
            error,
        })?;
    if bytes.len() as u64 > limit_bytes {
        return Err(InputError::TooLarge {
            path: path.to_owned(),
            limit_bytes,
        });
    }
    Ok(bytes)
}

/// The regular file `path` as UTF-8 text, at most `limit_bytes`; invalid UTF-8 is an I/O error
/// of kind `InvalidData`.
pub fn read_text(path: &Path, limit_bytes: u64) -> Result<String, InputError> {
    let bytes = read_regular(path, limit_bytes)?;
    String::from_utf8(bytes).map_err(|e| InputError::Io {
        path: path.to_owned(),
        error: std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()),
    })
}

/// The dotted key a deserialisation error is about, from its path (`serde_path_to_error`'s,
/// dotted) and serde's message: for a missing key (serde names it in the message, and the path
/// is its table's) the key under its table; for an unknown key the path, with the key serde
/// names appended where the path stops at its table (a table serde reads whole first, as an
/// internally tagged enum's: a lens's `distortion`); else the path; `None` for the document's
/// root.
pub fn error_key(path: &str, message: &str) -> Option<String> {
    let path = path.trim_end_matches('.');
    let named = |prefix: &str| {
        message
            .strip_prefix(prefix)
            .and_then(|m| m.split('`').next())
    };
    let last = path.rsplit('.').next().unwrap_or(path);
    let under = match (named("missing field `"), named("unknown field `")) {
        (Some(name), _) => Some(name),
        (None, Some(name)) if last != name => Some(name),
        _ => None,
    };
    match under {
        Some(name) if path.is_empty() => Some(name.to_owned()),
        Some(name) => Some(format!("{path}.{name}")),
        None => Some(path.to_owned()).filter(|p| !p.is_empty()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_names_its_key_a_missing_one_under_its_table() {
        let missing = "missing field `seed`";
        assert_eq!(error_key("", missing).as_deref(), Some("seed"));
        assert_eq!(error_key(".", missing).as_deref(), Some("seed"));
        assert_eq!(error_key("flow", missing).as_deref(), Some("flow.seed"));
        assert_eq!(
            error_key("controller.", missing).as_deref(),
            Some("controller.seed")
        );
        let wrong = "invalid type: string \"a\", expected f64";
        assert_eq!(
            error_key("flow.pixel_noise", wrong).as_deref(),
            Some("flow.pixel_noise")
        );
        assert_eq!(error_key(".", wrong), None);
        // An unknown key: named once, whether the path stops at it or at its table.
        let unknown = "unknown field `k9`, expected one of `k1`, `k2`";
        assert_eq!(
            error_key("camera.lens.distortion.k9", unknown).as_deref(),
            Some("camera.lens.distortion.k9")
        );
        assert_eq!(
            error_key("camera.lens.distortion", unknown).as_deref(),
            Some("camera.lens.distortion.k9")
        );
        assert_eq!(error_key("", unknown).as_deref(), Some("k9"));
    }

    #[test]
    fn only_regular_files_within_the_limit_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("a.txt");
        std::fs::write(&f, b"hello").unwrap();
        assert_eq!(read_regular(&f, 5).ok(), Some(b"hello".to_vec()));
        assert!(matches!(
            read_regular(&f, 4),
            Err(InputError::TooLarge { .. })
        ));
        assert!(matches!(
            read_regular(dir.path(), 100),
            Err(InputError::NotARegularFile { .. })
        ));
        assert!(matches!(
            read_regular(Path::new("/dev/zero"), 100),
            Err(InputError::NotARegularFile { .. })
        ));
        assert!(matches!(
            read_regular(&dir.path().join("missing"), 100),
            Err(InputError::Io { .. })
        ));
        // A FIFO with no writer: refused at once, not waited on.
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert!(matches!(
            read_regular(&fifo, 100),
            Err(InputError::NotARegularFile { .. })
        ));
    }
}
