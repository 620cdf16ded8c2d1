//! `golden/manifest.toml`: the list of golden cases, each with what to render and how close the
//! result must be.

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use super::case::{Case, CaseKind, OutputKind, ToleranceOverride};
use super::error::GoldenError;

/// The parsed manifest.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The cases, in file order.
    #[serde(rename = "case")]
    pub cases: Vec<Case>,
}

/// Why the manifest could not be used.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct ManifestError {
    /// The manifest file.
    pub path: PathBuf,
    /// What is wrong.
    pub problem: String,
}

impl Manifest {
    /// Reads and checks `golden/manifest.toml`.
    ///
    /// # Errors
    /// Unreadable, not valid TOML of this shape, two cases with one name, or a case that
    /// [`super::validate::case`] refuses.
    pub fn read(path: &Path) -> Result<Self, ManifestError> {
        let err = |problem: String| ManifestError { path: path.to_path_buf(), problem };
        let text = crate::input::read_text(path, crate::input::Cap::Text).map_err(|e| err(e.to_string()))?;
        let manifest: Manifest = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        let mut names: Vec<&str> = manifest.cases.iter().map(|c| c.name.as_str()).collect();
        names.sort_unstable();
        if let Some(pair) = names.windows(2).find(|p| p[0] == p[1]) {
            return Err(err(format!("case `{}` is listed twice", pair[0])));
        }
        for case in &manifest.cases {
            super::validate::case(case).map_err(|e| err(e.to_string()))?;
        }
        Ok(manifest)
    }

    /// The cases named in `names` (all when empty).
    ///
    /// # Errors
    /// A name that is not in the manifest.
    pub fn select(&self, names: &[String]) -> Result<Vec<&Case>, GoldenError> {
        if names.is_empty() {
            return Ok(self.cases.iter().collect());
        }
        names
            .iter()
            .map(|n| {
                self.cases.iter().find(|c| &c.name == n).ok_or_else(|| GoldenError::UnknownCase(n.clone()))
            })
            .collect()
    }

    /// Files in `golden_dir` (top level) that no case references, other than the manifest.
    #[must_use]
    pub fn unreferenced(&self, golden_dir: &Path) -> Vec<PathBuf> {
        let referenced: Vec<PathBuf> = self.cases.iter().map(|c| c.golden_path(golden_dir)).collect();
        let mut stray: Vec<PathBuf> = std::fs::read_dir(golden_dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("png" | "exr")))
            .filter(|p| !referenced.contains(p))
            .collect();
        stray.sort();
        stray
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::Tolerance;
    use crate::face::Preset;
    use crate::render::Integrator;

    #[test]
    fn defaults_and_overrides_parse() {
        let m: Manifest = toml::from_str(
            r#"
            [[case]]
            name = "neutral_front"
            [[case]]
            name = "aovs"
            output = "exr"
            tolerance = { max_channel_diff = 0.01, reason = "float" }
            "#,
        )
        .unwrap();
        assert_eq!(m.cases[0].kind, CaseKind::Render);
        assert_eq!(m.cases[0].size, [128, 128]);
        assert_eq!(m.cases[0].tolerance(), Tolerance::default());
        assert_eq!(m.cases[1].tolerance().max_channel_diff, 0.01);
        assert_eq!(m.cases[1].golden_path(Path::new("golden")), PathBuf::from("golden/aovs.exr"));
        assert!(m.select(&["nope".into()]).is_err());
    }

    #[test]
    fn a_loosened_tolerance_needs_a_reason_and_unknown_keys_are_refused() {
        let no_reason = toml::from_str::<Manifest>("[[case]]\nname = \"a\"\ntolerance = { hard_cap = 3 }\n");
        assert!(no_reason.is_err());
        let typo = toml::from_str::<Manifest>("[[case]]\nname = \"a\"\nyaww = 3\n");
        assert!(typo.is_err());
    }

    #[test]
    fn presets_and_integrators_are_checked_when_read() {
        let read = |line: &str| toml::from_str::<Manifest>(&format!("[[case]]\nname = \"a\"\n{line}\n"));
        assert_eq!(read("preset = \"wink_left\"").unwrap().cases[0].preset, Some(Preset::WinkLeft));
        assert_eq!(read("integrator = \"path\"").unwrap().cases[0].integrator, Integrator::Path);
        assert!(read("preset = \"grin\"").unwrap_err().to_string().contains("grin"));
        assert!(read("integrator = \"magic\"").unwrap_err().to_string().contains("magic"));
    }
}
