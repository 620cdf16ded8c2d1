//! One golden case as the manifest gives it: what to render, what file it writes, how close it
//! must be, with the defaults filled in.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::compare::Tolerance;
use crate::face::Preset;
use crate::render::Integrator;

/// Longest case name.
pub const MAX_NAME_CHARS: usize = 100;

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
