//! Checked before a command does any work: every output can be written (its directory exists,
//! it is not a special file), none is the same file as an input, and no two outputs share a
//! file. "The same file" compares canonical paths, and device and inode when both exist (so a
//! hard link or a symbolic link to an input is caught too).

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use super::atomic::{self, WriteError};

/// Why a command's outputs were refused before it started.
#[derive(Debug, thiserror::Error)]
pub enum OutputsError {
    /// Two of the command's files are one file.
    #[error("{first_flag} {first} and {second_flag} {second} are the same file; nothing was written")]
    Same {
        /// The first file's flag.
        first_flag: String,
        /// The first file.
        first: PathBuf,
        /// The second file's flag.
        second_flag: String,
        /// The second file.
        second: PathBuf,
    },
    /// `-` given for an output that cannot go to standard output.
    #[error(
        "{flag} -: this output is binary and cannot go to standard output; write ./- for a file named `-`"
    )]
    Stdout {
        /// The flag.
        flag: String,
    },
    /// `-` given for two text outputs, which would interleave on standard output.
    #[error("{first} - and {second} -: only one output can go to standard output")]
    TwoStdout {
        /// The first flag.
        first: String,
        /// The second flag.
        second: String,
    },
    /// An output cannot be written.
    #[error("{flag}: {source}")]
    Target {
        /// The flag.
        flag: String,
        /// Why.
        source: WriteError,
    },
}

/// What identifies a file: its canonical path, and its device and inode when it exists.
struct Identity {
    canonical: PathBuf,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn of(path: &Path) -> Self {
        let inode = std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()));
        let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| {
            let dir = std::fs::canonicalize(atomic::directory_of(path))
                .unwrap_or_else(|_| atomic::directory_of(path).to_path_buf());
            path.file_name().map_or(dir.clone(), |name| dir.join(name))
        });
        Self { canonical, inode }
    }

    fn same(&self, other: &Self) -> bool {
        self.canonical == other.canonical || matches!((self.inode, other.inode), (Some(a), Some(b)) if a == b)
    }
}

/// Checks a command's `(flag, path)` inputs and outputs; see the module documentation. An output
/// given as `-` is refused (it cannot go to standard output); see [`check_text`] for outputs
/// that can.
///
/// # Errors
/// An output that is `-`, cannot be written, or is the same file as an input or another output.
pub fn check(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), OutputsError> {
    check_text(inputs, outputs, &[])
}

/// As [`check`], with `text` outputs that may be `-` (standard output, which the atomic writer
/// prints on commit), at most one of them; `binary` outputs may not.
///
/// # Errors
/// A binary output that is `-`, two text outputs that are, an output that cannot be written, or
/// one that is the same file as an input or another output.
pub fn check_text(
    inputs: &[(&str, &Path)],
    binary: &[(&str, &Path)],
    text: &[(&str, &Path)],
) -> Result<(), OutputsError> {
    let mut to_stdout = text.iter().filter(|(_, p)| atomic::is_stdout(p)).map(|(f, _)| *f);
    if let (Some(first), Some(second)) = (to_stdout.next(), to_stdout.next()) {
        return Err(OutputsError::TwoStdout { first: first.to_owned(), second: second.to_owned() });
    }
    let files: Vec<(&str, &Path)> =
        binary.iter().chain(text.iter().filter(|(_, p)| !atomic::is_stdout(p))).copied().collect();
    let outputs = files.as_slice();
    for (flag, path) in outputs {
        if atomic::is_stdout(path) {
            return Err(OutputsError::Stdout { flag: (*flag).to_owned() });
        }
        atomic::check_target(path)
            .map_err(|source| OutputsError::Target { flag: (*flag).to_owned(), source })?;
    }
    let ids: Vec<(&str, &Path, Identity)> =
        outputs.iter().map(|&(flag, path)| (flag, path, Identity::of(path))).collect();
    for (i, (flag, path, id)) in ids.iter().enumerate() {
        let earlier_inputs = inputs.iter().map(|&(f, p)| (f, p, Identity::of(p)));
        let earlier_outputs = ids[..i].iter().map(|(f, p, _)| (*f, *p, Identity::of(p)));
        for (other_flag, other, other_id) in earlier_inputs.chain(earlier_outputs) {
            if id.same(&other_id) {
                return Err(OutputsError::Same {
                    first_flag: other_flag.to_owned(),
                    first: other.to_path_buf(),
                    second_flag: (*flag).to_owned(),
                    second: path.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_on_inputs_or_on_each_other_are_refused() {
        let tmp = crate::test_scratch::scratch_dir("distinct");
        let dir = tmp.path();
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let input = dir.join("in.jsonl");
        std::fs::write(&input, "x").unwrap();
        let e = check(&[("--in", &input)], &[("--out", &input)]).unwrap_err().to_string();
        assert!(e.contains("--in") && e.contains("--out") && e.contains("same file"), "{e}");
        // Another spelling of the same path.
        let spelled = dir.join("sub/../in.jsonl");
        assert!(check(&[("--in", &input)], &[("--out", &spelled)]).is_err());
        let hard = dir.join("hard.jsonl");
        std::fs::hard_link(&input, &hard).unwrap();
        assert!(check(&[("--in", &input)], &[("--out", &hard)]).is_err(), "a hard link is the same file");
        let (a, b) = (dir.join("p.png"), dir.join("./p.png"));
        let e = check(&[], &[("--out", &a), ("--plot", &b)]).unwrap_err().to_string();
        assert!(e.contains("--out") && e.contains("--plot"), "{e}");
        assert!(check(&[("--in", &input)], &[("--out", &dir.join("out.jsonl")), ("--plot", &a)]).is_ok());
        assert!(matches!(check(&[], &[("--out", Path::new("-"))]), Err(OutputsError::Stdout { .. })));
        let dash = Path::new("-");
        assert!(check_text(&[("--in", &input)], &[("--plot", &a)], &[("--out", dash)]).is_ok());
        let e = check_text(&[], &[], &[("--json", dash), ("--csv", dash)]).unwrap_err().to_string();
        assert!(e.contains("--json") && e.contains("--csv") && e.contains("only one"), "{e}");
        let e = check_text(&[], &[("--plot", dash)], &[("--out", &a)]).unwrap_err().to_string();
        assert!(e.contains("--plot") && e.contains("binary"), "{e}");
        let e = check(&[], &[("--csv", &dir.join("missing/x.csv"))]).unwrap_err().to_string();
        assert!(e.contains("--csv") && e.contains("does not exist"), "{e}");
    }
}
