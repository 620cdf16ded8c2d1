//! The temporary files this process has live (staged by the atomic writer, or written by ffmpeg
//! for us), and their removal when SIGINT, SIGTERM or SIGHUP arrives.

use std::path::{Path, PathBuf};

/// The temporary files that exist now (created, neither renamed into place nor removed). Held
/// while a temporary file is created, renamed or removed, so the signal handler, which holds it
/// until the process dies, sees each file either registered or gone.
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

pub(super) fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic elsewhere while holding the lock leaves the list itself intact.
    LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub(super) fn forget(temp: &Path, live: &mut Vec<PathBuf>) {
    if let Some(at) = live.iter().position(|p| p == temp) {
        live.swap_remove(at);
    }
}

/// Registers `temp`, a temporary file another program writes for us (ffmpeg's video), so a
/// signal removes it as it removes ours. [`finish_tracked`] renames or removes it.
pub(crate) fn track(temp: &Path) {
    live().push(temp.to_path_buf());
}

/// Renames a [`track`]ed temporary file to `target` (or removes it, for `None`) and forgets it,
/// under the lock the signal handler takes, so the two never race.
///
/// # Errors
/// The rename or removal failed (the file is forgotten either way; on a failed rename the caller
/// removes it with `None`).
pub(crate) fn finish_tracked(temp: &Path, target: Option<&Path>) -> std::io::Result<()> {
    let mut live = live();
    let result = match target {
        Some(target) => std::fs::rename(temp, target),
        None => std::fs::remove_file(temp),
    };
    if result.is_ok() || target.is_none() {
        forget(temp, &mut live);
    }
    result
}

/// The temporary files of this process that exist now (for tests and diagnostics).
#[must_use]
pub fn live_temporaries() -> Vec<PathBuf> {
    live().clone()
}

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove every live temporary file and
/// then let the signal take its default course (the process dies of it, so the shell sees
/// 130, 143 or 129). The handlers run on a thread of their own (`signal-hook`'s iterator), not in
/// signal context, so removing files is safe there.
///
/// # Errors
/// The handlers could not be installed.
pub fn remove_temporaries_on_signals() -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new().name("signal cleanup".into()).spawn(move || {
        if let Some(signal) = signals.forever().next() {
            // Held until the process dies: no temporary file is created or renamed after this.
            let live = live();
            for temp in live.iter() {
                let _ = std::fs::remove_file(temp);
            }
            let _ = signal_hook::low_level::emulate_default_handler(signal);
            // Not reached for these signals; exit as a shell would report them, just in case.
            std::process::exit(128 + signal);
        }
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tracked_temporary_is_live_until_finished() {
        let dir = crate::test_scratch::scratch_dir("track");
        let (temp, target) = (dir.path().join(".v.mp4.tmp"), dir.path().join("v.mp4"));
        std::fs::write(&temp, b"frames").unwrap();
        track(&temp);
        assert!(live_temporaries().contains(&temp));
        finish_tracked(&temp, Some(&target)).unwrap();
        assert!(!live_temporaries().contains(&temp) && !temp.exists() && target.exists());
        std::fs::write(&temp, b"partial").unwrap();
        track(&temp);
        finish_tracked(&temp, None).unwrap();
        assert!(!live_temporaries().contains(&temp) && !temp.exists());
    }
}
