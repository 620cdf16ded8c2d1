//! `yanimoji completions SHELL` and `yanimoji manpage --out DIR`: what an installed command needs
//! besides the binary (shell completion scripts from `clap_complete`, man pages from `clap_mangen`).

use std::path::{Path, PathBuf};

use anyhow::{ensure, Context};

use super::Outcome;
use yanimoji::output::atomic;

/// Writes the completion script of the command line `command` for `shell` to standard output.
pub fn completions(shell: clap_complete::Shell, mut command: clap::Command) -> anyhow::Result<Outcome> {
    clap_complete::generate(shell, &mut command, "yanimoji", &mut std::io::stdout());
    Ok(Outcome::Ok)
}

/// Writes `yanimoji.1` and one `yanimoji-<command>.1` per subcommand of `command` into `dir`.
pub fn manpages(dir: &Path, command: clap::Command) -> anyhow::Result<Outcome> {
    ensure!(dir.is_dir(), "--out {}: not an existing directory", dir.display());
    let mut pages: Vec<(PathBuf, clap::Command)> = vec![(dir.join("yanimoji.1"), command.clone())];
    for sub in command.get_subcommands() {
        let name = format!("yanimoji-{}", sub.get_name());
        pages.push((dir.join(format!("{name}.1")), sub.clone().name(name)));
    }
    for (path, page) in pages {
        let mut roff = Vec::new();
        clap_mangen::Man::new(page).render(&mut roff).with_context(|| path.display().to_string())?;
        atomic::write(&path, &roff)?;
    }
    Ok(Outcome::Ok)
}
