//! `golden/manifest.toml`: the list of golden cases, each with what to render and how close the
//! result must be.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::GoldenError;
use crate::compare::Tolerance;
use crate::face::Preset;
use crate::render::Integrator;

/// What a case renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseKind {
    /// One ray-traced frame of an avatar through the sheets' tile renderer (framed on the
    /// landmark anchors).
    Render,
    /// One ray-traced frame as `yanimoji render` makes it: its default camera on the neutral
    /// mesh, the same renderer and PNG or EXR writer.
    RenderCommand,
    /// An expression sheet.
    Sheet,
    /// A round-trip sheet (truth renders over recovered renders and their difference).
    RoundtripSheet,
}

/// The file kind a case writes and compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputKind {
    /// 8-bit sRGB PNG.
    Png,
    /// Linear EXR with AOV layers.
    Exr,
}

impl OutputKind {
    /// The file extension.
    #[must_use]
    pub const fn extension(self) -> &'static str {
        match self {
            OutputKind::Png => "png",
            OutputKind::Exr => "exr",
        }
    }
}

/// A tolerance override, which must say why it loosens the default.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToleranceOverride {
    /// The loosened (or tightened) tolerance; unspecified fields keep the default.
    #[serde(flatten)]
    pub tolerance: Tolerance,
    /// Why this case needs it.
    pub reason: String,
}

/// One golden case, defaults filled in.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Unique name: the golden is `golden/<name>.<ext>`.
    pub name: String,
    /// What to render.
    #[serde(default = "default_kind")]
    pub kind: CaseKind,
    /// The avatar, relative to the repository root.
    #[serde(default = "default_avatar")]
    pub avatar: PathBuf,
    /// An expression preset.
    #[serde(default)]
    pub preset: Option<Preset>,
    /// `NAME=VALUE,...` weights (indices allowed for non-face models).
    #[serde(default)]
    pub weights: Option<String>,
    /// Head yaw in degrees.
    #[serde(default)]
    pub yaw: f32,
    /// Head pitch in degrees.
    #[serde(default)]
    pub pitch: f32,
    /// Head roll in degrees.
    #[serde(default)]
    pub roll: f32,
    /// Image size (for sheets: the tile size), `[width, height]`.
    #[serde(default = "default_size")]
    pub size: [u32; 2],
    /// Samples per pixel.
    #[serde(default = "default_spp")]
    pub spp: u32,
    /// `direct` or `path`.
    #[serde(default)]
    pub integrator: Integrator,
    /// PNG or EXR.
    #[serde(default = "default_output")]
    pub output: OutputKind,
    /// Sheet columns; round-trip sample count.
    #[serde(default)]
    pub count: Option<u32>,
    /// The tolerance, when not the default.
    #[serde(default)]
    pub tolerance: Option<ToleranceOverride>,
}

fn default_kind() -> CaseKind {
    CaseKind::Render
}
fn default_avatar() -> PathBuf {
    PathBuf::from(crate::avatar::BUNDLED_PATH)
}
fn default_size() -> [u32; 2] {
    [128, 128]
}
fn default_spp() -> u32 {
    4
}
fn default_output() -> OutputKind {
    OutputKind::Png
}

impl Case {
    /// The golden file for this case inside `golden_dir`.
    #[must_use]
    pub fn golden_path(&self, golden_dir: &Path) -> PathBuf {
        golden_dir.join(format!("{}.{}", self.name, self.output.extension()))
    }

    /// The tolerance that applies.
    #[must_use]
    pub fn tolerance(&self) -> Tolerance {
        self.tolerance.as_ref().map_or_else(Tolerance::default, |t| t.tolerance)
    }
}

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
