//! Outputs that are whole or absent.
//!
//! * A file: [`write_atomic`] writes a temporary file in the target's folder (a unique name,
//!   so two writers never share one), syncs it, and renames it over the target. A kill, a full
//!   disk or an error leaves the old file or none, never a part; the temporary file is removed
//!   on every error path.
//! * A folder: [`StagedDir`] is built beside its target (`.NAME.staging-XXXXXX`) and moved into
//!   place whole by [`StagedDir::commit`]; dropped without a commit (an error, a panic), it is
//!   removed. A kill leaves the old folder complete (or, in the instant between the two
//!   renames of a commit, none) and at most a hidden staging folder, which the next writer
//!   removes. A lock (`.NAME.lock` beside the target, kept) refuses a second writer while the
//!   first holds it.
//!
//! Neither replaces what is not a regular file (for a file) or a folder (for a folder): a
//! device, a FIFO, a socket or a symbolic link at the target is a clear error and stays as
//! it is. Nor does a folder replace a folder it did not write: every staged folder carries
//! [`MARKER`], and an existing folder is replaced only when it has one or is empty (`--out ~`
//! or `--out .` is refused, the folder kept as it is).

use std::fmt;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why an output could not be written.
#[derive(Debug)]
pub enum OutputError {
    /// A file system call failed.
    Io {
        /// The path it was about.
        path: PathBuf,
        /// The system's error.
        error: std::io::Error,
    },
    /// The target exists and is not what may be replaced (a device, FIFO, socket or symbolic
    /// link; a file where a folder is written, or a folder where a file is).
    NotReplaceable {
        /// The target.
        path: PathBuf,
        /// What is there.
        found: &'static str,
    },
    /// Another writer holds the output's lock.
    Locked {
        /// The target.
        path: PathBuf,
    },
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, error } => write!(f, "{}: cannot write: {error}", path.display()),
            Self::NotReplaceable { path, found } => write!(
                f,
                "{}: is {found}; refusing to replace it (give another output path)",
                path.display()
            ),
            Self::Locked { path } => write!(
                f,
                "{}: another process is writing this output (its lock is held)",
                path.display()
            ),
        }
    }
}

impl std::error::Error for OutputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { error, .. } => Some(error),
            _ => None,
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |error| OutputError::Io {
        path: path.to_owned(),
        error,
    }
}

/// What is at `path`, without following a symbolic link: `None` when nothing is.
fn what_is_at(path: &Path) -> Result<Option<std::fs::FileType>, OutputError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) => Ok(Some(m.file_type())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io(path)(e)),
    }
}

fn describe(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_block_device() || t.is_char_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a regular file"
    }
}

/// The file every folder [`StagedDir`] writes holds: the sign that the folder is an output,
/// which the next writer to the same path may replace whole.
pub const MARKER: &str = ".ofuav-output";

/// What [`MARKER`] says to whoever opens it.
const MARKER_TEXT: &str = "This folder is an ofuav output: the next run given this path \
replaces it whole.\n";

/// True when `dir` (a folder) may be replaced: it is empty, or it has [`MARKER`].
fn replaceable_folder(dir: &Path) -> Result<bool, OutputError> {
    if what_is_at(&dir.join(MARKER))?.is_some_and(|t| t.is_file()) {
        return Ok(true);
    }
    Ok(std::fs::read_dir(dir).map_err(io(dir))?.next().is_none())
}

/// The error for a folder [`replaceable_folder`] refuses.
fn not_ours(path: &Path) -> OutputError {
    OutputError::NotReplaceable {
        path: path.to_owned(),
        found: "a folder ofuav did not write (it is not empty and has no .ofuav-output)",
    }
}

/// The folder a target lives in (`.` for a bare name).
fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

fn file_name(path: &Path) -> Result<String, OutputError> {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| OutputError::NotReplaceable {
            path: path.to_owned(),
            found: "not a file name",
        })
}

/// Sync a folder, so that a rename in it survives a power cut (best effort: some file systems
/// refuse to sync a folder).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Check, before a long computation, that `path` may later be written as a file: absent or a
/// regular file (a folder, a device, a FIFO, a socket or a link is refused).
pub fn check_file_target(path: &Path) -> Result<(), OutputError> {
    match what_is_at(path)? {
        Some(t) if !t.is_file() => Err(OutputError::NotReplaceable {
            path: path.to_owned(),
            found: describe(&t),
        }),
        _ => Ok(()),
    }
}

/// An output is created with `mode` before the umask (on Unix): 0666 for a file and 0777 for
/// a folder give the user's usual 0644 and 0755, not a temporary file's 0600 and 0700.
fn with_mode<'a, 'b, 'c>(
    b: &'c mut tempfile::Builder<'a, 'b>,
    mode: u32,
) -> &'c mut tempfile::Builder<'a, 'b> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(mode))
    }
    #[cfg(not(unix))]
    {
        let _ = mode;
        b
    }
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, synced, renamed
/// over `path`. The folder is created if missing. `path` may be absent or a regular file;
/// anything else is refused.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    check_file_target(path)?;
    let dir = parent_of(path);
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let name = file_name(path)?;
    let mut builder = tempfile::Builder::new();
    let mut tmp = with_mode(&mut builder, 0o666)
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(io(dir))?;
    // On any error below, dropping `tmp` removes the temporary file.
    tmp.write_all(bytes).map_err(io(tmp.path()))?;
    tmp.as_file().sync_all().map_err(io(tmp.path()))?;
    tmp.persist(path).map_err(|e| io(path)(e.error))?;
    sync_dir(dir);
    Ok(())
}

/// An exclusive lock on an output, held while the value lives.
#[derive(Debug)]
pub struct OutputLock {
    _file: File,
}

impl OutputLock {
    /// Take the lock of `target` (`.NAME.lock` in its folder, created if missing, never
    /// removed), or [`OutputError::Locked`] when another writer holds it.
    pub fn acquire(target: &Path) -> Result<Self, OutputError> {
        let dir = parent_of(target);
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let lock_path = dir.join(format!(".{}.lock", file_name(target)?));
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io(&lock_path))?;
        match file.try_lock() {
            Ok(()) => Ok(Self { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(OutputError::Locked {
                path: target.to_owned(),
            }),
            Err(std::fs::TryLockError::Error(e)) => Err(io(&lock_path)(e)),
        }
    }
}

/// A folder built beside its target and moved into place whole.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    staging: Option<tempfile::TempDir>,
    _lock: OutputLock,
}

impl StagedDir {
    /// Lock `target` and create an empty staging folder beside it. `target` may be absent or
    /// a folder (which [`commit`](Self::commit) replaces); anything else is refused. Staging
    /// folders a killed writer left are removed.
    pub fn create(target: &Path) -> Result<Self, OutputError> {
        if let Some(t) = what_is_at(target)? {
            if !t.is_dir() {
                return Err(OutputError::NotReplaceable {
                    path: target.to_owned(),
                    found: describe(&t),
                });
            }
            if !replaceable_folder(target)? {
                return Err(not_ours(target));
            }
        }
        let lock = OutputLock::acquire(target)?;
        let dir = parent_of(target);
        let name = file_name(target)?;
        let prefix = format!(".{name}.staging-");
        remove_stale(dir, &prefix);
        let mut builder = tempfile::Builder::new();
        let staging = with_mode(&mut builder, 0o777)
            .prefix(&prefix)
            .tempdir_in(dir)
            .map_err(io(dir))?;
        let marker = staging.path().join(MARKER);
        std::fs::write(&marker, MARKER_TEXT).map_err(io(&marker))?;
        Ok(Self {
            target: target.to_owned(),
            staging: Some(staging),
            _lock: lock,
        })
    }

    /// Where to write the folder's contents until the commit.
    pub fn path(&self) -> &Path {
        self.staging
            .as_ref()
            .map_or(self.target.as_path(), |s| s.path())
    }

    /// The folder it will become.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Move the staging folder into place: an old folder at the target is moved aside, the
    /// new one renamed in, the old one removed.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let Some(staging) = self.staging.take() else {
            return Ok(self.target.clone());
        };
        let staged = staging.keep();
        let dir = parent_of(&self.target).to_owned();
        let aside = match what_is_at(&self.target)? {
            Some(t) if t.is_dir() && !replaceable_folder(&self.target)? => {
                let _ = std::fs::remove_dir_all(&staged);
                return Err(not_ours(&self.target));
            }
            Some(t) if t.is_dir() => {
                let name = file_name(&self.target)?;
                let aside = tempfile::Builder::new()
                    .prefix(&format!(".{name}.old-"))
                    .tempdir_in(&dir)
                    .map_err(io(&dir))?
                    .keep();
                // rename(2) replaces an empty folder: the old one goes into the empty one's place.
                std::fs::rename(&self.target, &aside).map_err(io(&self.target))?;
                Some(aside)
            }
            Some(t) => {
                let _ = std::fs::remove_dir_all(&staged);
                return Err(OutputError::NotReplaceable {
                    path: self.target.clone(),
                    found: describe(&t),
                });
            }
            None => None,
        };
        if let Err(e) = std::fs::rename(&staged, &self.target) {
            // Put the old folder back: the target keeps its old, complete contents.
            if let Some(a) = &aside {
                let _ = std::fs::rename(a, &self.target);
            }
            let _ = std::fs::remove_dir_all(&staged);
            return Err(io(&self.target)(e));
        }
        sync_dir(&dir);
        if let Some(a) = aside {
            let _ = std::fs::remove_dir_all(a);
        }
        Ok(self.target.clone())
    }
}

/// Remove the staging and set-aside folders of `prefix` a killed writer left in `dir` (called
/// under the output's lock, so no live writer owns them).
fn remove_stale(dir: &Path, staging_prefix: &str) {
    let aside_prefix = staging_prefix.replace(".staging-", ".old-");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let stale = name.starts_with(staging_prefix) || name.starts_with(&aside_prefix);
        if stale && e.file_type().is_ok_and(|t| t.is_dir()) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Outputs are the user's files: created 0666 and 0777 less the umask (here the test
    /// process's), like any file a program writes, not a temporary file's 0600 and 0700.
    #[cfg(unix)]
    #[test]
    fn outputs_get_the_usual_modes_not_a_temporary_files() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let probe = dir.path().join("probe");
        std::fs::write(&probe, b"").unwrap();
        std::fs::create_dir(dir.path().join("probe-dir")).unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let (file_mode, dir_mode) = (mode(&probe), mode(&dir.path().join("probe-dir")));
        let p = dir.path().join("a.json");
        write_atomic(&p, b"x").unwrap();
        assert_eq!(mode(&p), file_mode);
        let staged = StagedDir::create(&dir.path().join("run")).unwrap();
        let target = staged.commit().unwrap();
        assert_eq!(mode(&target), dir_mode);
    }

    #[test]
    fn a_file_is_replaced_whole_and_a_non_regular_target_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        // Nothing but the file is left in the folder.
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 1);
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&p, &link).unwrap();
        assert!(matches!(
            write_atomic(&link, b"x"),
            Err(OutputError::NotReplaceable {
                found: "a symbolic link",
                ..
            })
        ));
        assert!(matches!(
            write_atomic(Path::new("/dev/null"), b"x"),
            Err(OutputError::NotReplaceable {
                found: "a device",
                ..
            })
        ));
        assert!(matches!(
            write_atomic(dir.path(), b"x"),
            Err(OutputError::NotReplaceable {
                found: "a folder",
                ..
            })
        ));
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
    }

    #[test]
    fn a_folder_is_replaced_whole_under_a_lock() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("run");
        let s = StagedDir::create(&target).unwrap();
        std::fs::write(s.path().join("a"), b"1").unwrap();
        // A second writer is refused while the first holds the lock.
        assert!(matches!(
            StagedDir::create(&target),
            Err(OutputError::Locked { .. })
        ));
        assert!(!target.exists());
        s.commit().unwrap();
        assert_eq!(std::fs::read(target.join("a")).unwrap(), b"1");
        // Rewritten: the old files do not survive beside the new ones.
        let s = StagedDir::create(&target).unwrap();
        std::fs::write(s.path().join("b"), b"2").unwrap();
        s.commit().unwrap();
        assert!(!target.join("a").exists() && target.join("b").exists());
        // Dropped without a commit (an error): the old folder stays, the staging goes.
        let s = StagedDir::create(&target).unwrap();
        std::fs::write(s.path().join("c"), b"3").unwrap();
        drop(s);
        assert!(target.join("b").exists() && !target.join("c").exists());
        let hidden: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.') && !n.ends_with(".lock"))
            .collect();
        assert!(hidden.is_empty(), "{hidden:?}");
        // A folder it did not write (not empty, no marker): refused, kept as it is, at the
        // start and at the commit.
        let mine = dir.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("thesis.tex"), b"x").unwrap();
        let e = StagedDir::create(&mine).err();
        assert!(
            matches!(e, Some(OutputError::NotReplaceable { .. })),
            "{e:?}"
        );
        let late = dir.path().join("late");
        let s = StagedDir::create(&late).unwrap();
        std::fs::create_dir(&late).unwrap();
        std::fs::write(late.join("notes.txt"), b"y").unwrap();
        assert!(matches!(
            s.commit(),
            Err(OutputError::NotReplaceable { .. })
        ));
        assert_eq!(std::fs::read(late.join("notes.txt")).unwrap(), b"y");
        assert_eq!(std::fs::read(mine.join("thesis.tex")).unwrap(), b"x");
        // An empty folder is replaced; the output carries the marker.
        let empty = dir.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        StagedDir::create(&empty).unwrap().commit().unwrap();
        assert!(empty.join(MARKER).is_file());
        // A file where a folder is written: refused.
        let f = dir.path().join("file");
        std::fs::write(&f, b"x").unwrap();
        assert!(matches!(
            StagedDir::create(&f),
            Err(OutputError::NotReplaceable { .. })
        ));
    }
}
