//! Atomic file writes: stage a temporary file beside the target, then rename it into place, so a
//! crash or an error never leaves half a file under the target's name.
//!
//! The guarantees, each pinned by a test below:
//! - the target must be absent, a regular file, or a symbolic link; a directory, device node,
//!   FIFO or socket is refused before anything is written (renaming over `/dev/full` would turn
//!   the device into a plain file);
//! - a symbolic link at the target is *replaced by the new file*: the link itself goes, its
//!   destination is never written through;
//! - the temporary file has an unpredictable name in the target's directory and is created with
//!   `create_new` (`O_CREAT | O_EXCL`), which never opens an existing file or follows a planted
//!   link; a name collision is retried with a fresh name;
//! - the data is fsynced before the rename, and the temporary file is removed on every error
//!   (a [`Staged`] file that is dropped without [`Staged::commit`] deletes itself).
//!
//! - every live temporary file is registered, and [`remove_temporaries_on_signals`] (the program
//!   calls it at start-up) removes them on SIGINT, SIGTERM and SIGHUP before the process dies of
//!   the signal.
//!
//! - the target `-` is standard output: the content is held in memory and printed by
//!   [`Staged::commit`], so a command's all-or-nothing promise holds for it too (commands refuse
//!   `-` for binary outputs, see [`super::distinct::check_text`]).
//!
//! Only SIGKILL (which no process can catch) can still leave a `.NAME.RANDOM.tmp` file behind.

use super::temporaries::{forget, live};
pub use super::temporaries::{live_temporaries, remove_temporaries_on_signals};
pub use crate::input::special_kind;
use std::collections::hash_map::RandomState;
use std::fs::{File, OpenOptions};
use std::hash::{BuildHasher, Hasher};
use std::io::Write;
use std::path::{Path, PathBuf};

/// How many fresh temporary names are tried before giving up.
const ATTEMPTS: u32 = 16;

/// Why a file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct WriteError {
    /// The file that was to be written.
    pub path: PathBuf,
    /// The underlying error.
    pub source: std::io::Error,
}

fn error(path: &Path, kind: std::io::ErrorKind, message: String) -> WriteError {
    WriteError { path: path.to_path_buf(), source: std::io::Error::new(kind, message) }
}

/// The directory a target is written in: its parent, or `.` for a bare name.
#[must_use]
pub fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Whether `path` is `-`, standard output (`./-` is a file named `-`).
#[must_use]
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Checks that `path` may be written: its directory exists, and the path is absent, a regular
/// file or a symbolic link (which will be replaced, not followed). Nothing is created.
///
/// # Errors
/// The directory is missing, or the target is a directory, device, FIFO or socket.
pub fn check_target(path: &Path) -> Result<(), WriteError> {
    if is_stdout(path) {
        return Ok(());
    }
    let dir = directory_of(path);
    if path.as_os_str().is_empty() || path.file_name().is_none() {
        return Err(error(path, std::io::ErrorKind::InvalidInput, "not a file name".into()));
    }
    if !dir.is_dir() {
        return Err(error(
            path,
            std::io::ErrorKind::NotFound,
            format!("directory {} does not exist", dir.display()),
        ));
    }
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(WriteError { path: path.to_path_buf(), source }),
        Ok(meta) if meta.file_type().is_symlink() => Ok(()),
        Ok(meta) => match special_kind(&meta) {
            None => Ok(()),
            Some(kind) => Err(error(
                path,
                std::io::ErrorKind::InvalidInput,
                format!("is {kind}, not a regular file; refusing to replace it"),
            )),
        },
    }
}

/// A fresh, unpredictable 64-bit value: std's `RandomState` is keyed from the OS's random
/// source, and the time and a counter keep two calls in one process apart.
fn random_u64(attempt: u32) -> u64 {
    let mut hasher = RandomState::new().build_hasher();
    hasher.write_u32(attempt);
    hasher.write_u32(std::process::id());
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    hasher.write_u128(now.as_nanos());
    hasher.finish()
}

/// A temporary file holding a target's complete new content, not yet in place. Dropping it
/// without [`Staged::commit`] removes the temporary file and leaves the target untouched.
#[derive(Debug)]
pub struct Staged {
    temp: PathBuf,
    /// The content, when the target is `-` (standard output) rather than a file.
    stdout: Option<Vec<u8>>,
    target: PathBuf,
    done: bool,
}

impl Staged {
    /// The file this will replace.
    #[must_use]
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the temporary file over the target (replacing a symbolic link, not its
    /// destination) and syncs the directory.
    ///
    /// # Errors
    /// The target became a special file since staging, or the rename failed.
    pub fn commit(mut self) -> Result<(), WriteError> {
        if let Some(bytes) = self.stdout.take() {
            self.done = true;
            let mut out = std::io::stdout().lock();
            return out
                .write_all(&bytes)
                .and_then(|()| out.flush())
                .map_err(|source| WriteError { path: PathBuf::from("standard output"), source });
        }
        check_target(&self.target)?;
        {
            let mut live = live();
            std::fs::rename(&self.temp, &self.target)
                .map_err(|source| WriteError { path: self.target.clone(), source })?;
            forget(&self.temp, &mut live);
        }
        self.done = true;
        // Durability of the rename itself; a directory that cannot be opened or synced (some
        // file systems) does not undo a write that has already happened.
        if let Ok(dir) = File::open(directory_of(&self.target)) {
            let _ = dir.sync_all();
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done && self.stdout.is_none() {
            let mut live = live();
            let _ = std::fs::remove_file(&self.temp);
            forget(&self.temp, &mut live);
        }
    }
}

/// Creates a new temporary file beside `path` under an unpredictable name, never opening an
/// existing file.
fn create_temp(path: &Path) -> Result<(File, PathBuf), WriteError> {
    let dir = directory_of(path);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut last = None;
    for attempt in 0..ATTEMPTS {
        let temp = dir.join(format!(".{name}.{:016x}.tmp", random_u64(attempt)));
        let mut live = live();
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(file) => {
                live.push(temp.clone());
                return Ok((file, temp));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(source) => return Err(WriteError { path: path.to_path_buf(), source }),
        }
    }
    Err(WriteError {
        path: path.to_path_buf(),
        source: last.unwrap_or_else(|| std::io::Error::other("no temporary name was free")),
    })
}

/// Writes the complete new content of `path` to a temporary file beside it, fsynced, through a
/// closure that streams into a buffered writer. Nothing is in place until [`Staged::commit`].
///
/// # Errors
/// See [`check_target`]; or the closure, the write or the sync failed (the temporary file is
/// removed).
pub fn stage(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<Staged, WriteError> {
    if is_stdout(path) {
        let mut bytes = Vec::new();
        fill(&mut bytes).map_err(|source| WriteError { path: path.to_path_buf(), source })?;
        return Ok(Staged {
            temp: PathBuf::new(),
            stdout: Some(bytes),
            target: path.to_path_buf(),
            done: false,
        });
    }
    check_target(path)?;
    let (file, temp) = create_temp(path)?;
    let staged = Staged { temp, stdout: None, target: path.to_path_buf(), done: false };
    let result = (|| {
        let mut writer = std::io::BufWriter::new(file);
        fill(&mut writer)?;
        let file = writer.into_inner().map_err(std::io::IntoInnerError::into_error)?;
        file.sync_all()
    })();
    match result {
        Ok(()) => Ok(staged),
        Err(source) => Err(WriteError { path: path.to_path_buf(), source }),
    }
}

/// Stages every `(path, bytes)` and only then renames them all into place, so an error in any
/// (a missing directory, a special file, a full disk) leaves every target untouched.
///
/// # Errors
/// The first output that could not be staged or committed.
pub fn write_all(outputs: &[(&Path, &[u8])]) -> Result<(), WriteError> {
    for (path, _) in outputs {
        check_target(path)?;
    }
    let staged = outputs
        .iter()
        .map(|(path, bytes)| stage(path, |w| w.write_all(bytes)))
        .collect::<Result<Vec<_>, _>>()?;
    staged.into_iter().try_for_each(Staged::commit)
}

/// Writes `bytes` to `path` atomically.
///
/// # Errors
/// The directory does not exist or cannot be written, or the target is a special file.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_with(path, |w| w.write_all(bytes))
}

/// Writes to `path` atomically through a closure that streams into a buffered writer.
/// If the closure fails, the temporary file is removed and the target is untouched.
///
/// # Errors
/// The directory does not exist, the target is a special file, or the closure or the rename
/// failed.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    stage(path, fill)?.commit()
}

#[cfg(test)]
mod tests {
    use std::os::unix::fs::FileTypeExt;

    use super::*;

    /// A scratch folder, removed with everything in it when the guard is dropped.
    fn scratch(tag: &str) -> tempfile::TempDir {
        crate::test_scratch::scratch_dir(&format!("atomic-{tag}"))
    }

    #[test]
    fn a_failed_write_leaves_nothing_behind() {
        let dir = scratch("failed");
        let target = dir.path().join("out.txt");
        write(&target, b"first").unwrap();
        let failed = write_with(&target, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&target).unwrap(), b"first");
        let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(leftovers, 1, "temporary file removed");
        let missing = write(&dir.path().join("nope/out.txt"), b"x").unwrap_err().to_string();
        assert!(missing.contains("does not exist"), "{missing}");
    }

    #[test]
    fn a_symlink_planted_at_the_old_temporary_name_is_not_written_through() {
        let dir = scratch("planted");
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"precious").unwrap();
        // The name the old writer used, predictable from the pid.
        let planted = dir.path().join(format!(".out.txt.{}.tmp", std::process::id()));
        std::os::unix::fs::symlink(&victim, &planted).unwrap();
        let target = dir.path().join("out.txt");
        write(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert!(std::fs::symlink_metadata(&planted).unwrap().file_type().is_symlink());
    }

    #[test]
    fn a_symlink_at_the_target_is_replaced_not_followed() {
        let dir = scratch("link");
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"precious").unwrap();
        let target = dir.path().join("out.txt");
        std::os::unix::fs::symlink(&victim, &target).unwrap();
        write(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert!(std::fs::symlink_metadata(&target).unwrap().file_type().is_file());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn special_files_and_directories_are_refused_and_stay_what_they_were() {
        let dir = scratch("special");
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        let e = write(&fifo, b"x").unwrap_err().to_string();
        assert!(e.contains("FIFO") && e.contains("refusing"), "{e}");
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let e = write(&sub, b"x").unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        assert!(sub.is_dir());
        if Path::new("/dev/null").exists() {
            let e = check_target(Path::new("/dev/null")).unwrap_err().to_string();
            assert!(e.contains("character device"), "{e}");
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "no temporary files left");
    }

    #[test]
    fn write_all_writes_every_output_or_none() {
        let dir = scratch("all");
        let (a, b) = (dir.path().join("a.json"), dir.path().join("missing/b.csv"));
        let e = write_all(&[(&a, b"a"), (&b, b"b")]).unwrap_err().to_string();
        assert!(e.contains("does not exist"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "a.json not written");
        let c = dir.path().join("c.csv");
        write_all(&[(&a, b"a"), (&c, b"c")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"a");
        assert_eq!(std::fs::read(&c).unwrap(), b"c");
    }

    #[test]
    fn dash_is_standard_output_and_never_a_file() {
        let existed = Path::new("-").exists();
        let staged = stage(Path::new("-"), |w| w.write_all(b"")).unwrap();
        assert!(staged.temp.as_os_str().is_empty() && staged.stdout.is_some(), "no temporary file");
        staged.commit().unwrap();
        write_all(&[(Path::new("-"), b"")]).unwrap();
        assert_eq!(Path::new("-").exists(), existed, "no file named `-` made");
    }

    #[test]
    fn temporary_names_differ() {
        assert_ne!(random_u64(0), random_u64(0));
    }
}
