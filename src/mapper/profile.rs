//! The seed's parameters θ (§4): per-output `rel` parameters, the head-rotation scaling and the
//! global bias C, with a default profile and its JSON form (so `fit` can fill and ship one).

use std::collections::BTreeMap;
use std::path::Path;

use crate::input::FileError;

use serde::{Deserialize, Serialize};

use super::frontal::FrontalParams;
use super::rel::{RelParams, RelParamsError};
use crate::blendshape::Blendshape;

/// How the seed produces one of the 51 outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A rule measures it against the calibration and `rel` scales it: it has [`RelParams`].
    Rule,
    /// §3.9: bound to other outputs (BrowsU_C, LipsPucker, EyeOpen).
    Bound,
    /// Held at 0: not observable enough in 68 2D points (see `docs/seed-mapping.md`).
    Held,
    /// Our extension (off with `--seed-strict`, where it is held at 0, or for LipsPucker bound
    /// as §3.9 says): a rule of ours with [`RelParams`].
    Extension,
}

/// The default `rel` parameters of every rule output, in the seed's order. Chosen from the
/// geometry of a typical face (relative changes a full expression makes); `fit` replaces them.
const DEFAULT_RULES: [(Blendshape, RelParams); 29] = {
    use Blendshape::*;
    [
        (EyeBlinkL, RelParams::linear(0.10, 0.80)),
        (EyeBlinkR, RelParams::linear(0.10, 0.80)),
        (EyeSquintL, RelParams::linear(0.10, 0.50)),
        (EyeSquintR, RelParams::linear(0.10, 0.50)),
        (EyeUpL, RelParams::linear(0.05, 0.40)),
        (EyeUpR, RelParams::linear(0.05, 0.40)),
        (BrowsDL, RelParams::linear(0.04, 0.25)),
        (BrowsDR, RelParams::linear(0.04, 0.25)),
        (BrowsUL, RelParams::linear(0.04, 0.35)),
        (BrowsUR, RelParams::linear(0.04, 0.35)),
        (JawOpen, RelParams::linear(0.01, 0.25)),
        (LipsTogether, RelParams::linear(0.05, 0.20)),
        (JawLeft, RelParams::linear(0.01, 0.08)),
        (JawRight, RelParams::linear(0.01, 0.08)),
        (LipsUpperUpL, RelParams::linear(0.05, 0.35)),
        (LipsUpperUpR, RelParams::linear(0.05, 0.35)),
        (LipsLowerDownL, RelParams::linear(0.03, 0.15)),
        (LipsLowerDownR, RelParams::linear(0.03, 0.15)),
        (LipsUpperClose, RelParams::linear(0.10, 0.60)),
        (LipsLowerClose, RelParams::linear(0.10, 0.60)),
        (MouthSmileL, RelParams::linear(0.03, 0.30)),
        (MouthSmileR, RelParams::linear(0.03, 0.30)),
        (MouthFrownL, RelParams::linear(0.02, 0.20)),
        (MouthFrownR, RelParams::linear(0.02, 0.20)),
        (LipsFunnel, RelParams::linear(0.01, 0.06)),
        (MouthLeft, RelParams::linear(0.01, 0.08)),
        (MouthRight, RelParams::linear(0.01, 0.08)),
        (SneerL, RelParams::linear(0.03, 0.15)),
        (SneerR, RelParams::linear(0.03, 0.15)),
    ]
};

/// Our extension rules (not the seed's; `--seed-strict` holds them at 0 and binds LipsPucker to
/// LipsFunnel as §3.9 says), with their unfitted defaults, in canthus distances (see
/// `Seed::rule_inputs`). A profile file without them gets these.
const DEFAULT_EXTENSIONS: [(Blendshape, RelParams); 7] = {
    use Blendshape::*;
    [
        (BrowsUC, RelParams::linear(0.005, 0.05)),
        (JawFwd, RelParams::linear(0.004, 0.04)),
        (LipsStretchL, RelParams::linear(0.005, 0.05)),
        (LipsStretchR, RelParams::linear(0.005, 0.05)),
        (LipsPucker, RelParams::linear(0.005, 0.05)),
        (ChinUpperRaise, RelParams::linear(0.003, 0.02)),
        (Puff, RelParams::linear(0.005, 0.045)),
    ]
};

/// Our extension rule outputs, seed order.
pub const EXTENSION_OUTPUTS: [Blendshape; 7] = {
    let mut out = [Blendshape::JawOpen; 7];
    let mut i = 0;
    while i < DEFAULT_EXTENSIONS.len() {
        out[i] = DEFAULT_EXTENSIONS[i].0;
        i += 1;
    }
    out
};

/// Every output with [`RelParams`]: the seed's 29 rules, then our extensions.
pub const ALL_RULES: [Blendshape; 36] = {
    let mut out = [Blendshape::JawOpen; 36];
    let mut i = 0;
    while i < 29 {
        out[i] = DEFAULT_RULES[i].0;
        i += 1;
    }
    while i < 36 {
        out[i] = DEFAULT_EXTENSIONS[i - 29].0;
        i += 1;
    }
    out
};

/// The seed-silent rules whose measure our extension replaces (LipsTogether, LipsLowerDown_L/R):
/// strict (`--seed-strict`), they read the seed-era measure with θ of their own
/// ([`Profile::strict_params`]); not strict, ours with [`Profile::params`].
pub const REDEFINED: [Blendshape; 3] =
    [Blendshape::LipsTogether, Blendshape::LipsLowerDownL, Blendshape::LipsLowerDownR];

/// The unfitted θ of our measures for [`REDEFINED`], in canthus distances (a full LipsTogether
/// reads ≈ 0.3, a full LipsLowerDown ≈ 0.04 on the bundled avatar).
const DEFAULT_REDEFINED: [RelParams; 3] =
    [RelParams::linear(0.03, 0.3), RelParams::linear(0.005, 0.04), RelParams::linear(0.005, 0.04)];

/// The 29 rule outputs (those with [`RelParams`]), in the seed's order.
pub const RULE_OUTPUTS: [Blendshape; 29] = {
    let mut out = [Blendshape::JawOpen; 29];
    let mut i = 0;
    while i < DEFAULT_RULES.len() {
        out[i] = DEFAULT_RULES[i].0;
        i += 1;
    }
    out
};

/// The role of `shape` in the seed mapper.
#[must_use]
pub fn role(shape: Blendshape) -> Role {
    use Blendshape::*;
    match shape {
        s if DEFAULT_EXTENSIONS.iter().any(|(b, _)| *b == s) => Role::Extension,
        EyeOpenL | EyeOpenR => Role::Bound,
        s if DEFAULT_RULES.iter().any(|(b, _)| *b == s) => Role::Rule,
        _ => Role::Held,
    }
}

/// Whether `shape` has [`RelParams`]: a seed rule or one of our extension rules.
#[must_use]
pub fn has_params(shape: Blendshape) -> bool {
    matches!(role(shape), Role::Rule | Role::Extension)
}

/// §3.5: how the three rotation ratios become degrees. Each is first turned into an angle by a
/// gain (the depth-to-size ratio of the face, which one frontal view cannot observe), then
/// "scaled into [0, 1]" over `range_deg` centred on 0 and mapped back to degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationParams {
    /// The span of the [0, 1] scale in degrees (the seed's example: 60, i.e. ±30°).
    pub range_deg: f32,
    /// eq. 16: `tan(yaw) = yaw_gain · (ratio − ratio₀)`; jaw width over nose-tip depth.
    pub yaw_gain: f32,
    /// eq. 14: `tan(pitch) = pitch_gain · (ratio/ratio₀ − 1)`; nose drop over nose protrusion.
    pub pitch_gain: f32,
}

impl Default for RotationParams {
    fn default() -> Self {
        // pitch_gain: 2.0 (a human nose's drop over protrusion) read the bundled avatar's pitch 2.26×
        // too large (3000 generated frames, |pitch| ≤ 12°, slope of seed pitch on truth), so 2.0/2.26;
        // `fit` keeps both: its samples are frontal, which cannot observe them (docs/seed-mapping.md).
        Self { range_deg: 60.0, yaw_gain: 1.5, pitch_gain: 0.9 }
    }
}

/// The parameters θ and bias C of the seed mapper (§4 eq. 27–33).
/// # Example
/// ```
/// let shipped = yanimoji::Profile::fitted();
/// let text = shipped.to_json_string();
/// assert!(text.contains("bias"));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// §4 eq. 32–33: the global offset added to every rule output before clamping to [0, 1].
    pub bias: f32,
    /// §3.5 rotation scaling.
    pub rotation: RotationParams,
    /// Our pose compensation's camera distance and depths (not the seed's; see `frontal`).
    pub frontal: FrontalParams,
    rules: [Option<RelParams>; Blendshape::COUNT],
    // θ of the seed's own measure for the [`REDEFINED`] rules, used strict.
    strict_rules: [RelParams; 3],
}

/// Why a profile cannot be used or read.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// The file could not be read, or is not a profile (the path is empty for in-memory text).
    #[error(transparent)]
    File(#[from] FileError),
    /// `rel` parameters of a shape that has no rule.
    #[error("{0} is not a rule output of the seed mapper (it is bound or held at 0)")]
    NotARule(Blendshape),
    /// Unusable `rel` parameters.
    #[error("{shape}: {source}")]
    Rel {
        /// The output.
        shape: Blendshape,
        /// The problem.
        source: RelParamsError,
    },
}

impl Default for Profile {
    fn default() -> Self {
        let mut rules = [None; Blendshape::COUNT];
        for (shape, params) in DEFAULT_RULES.into_iter().chain(DEFAULT_EXTENSIONS) {
            rules[shape.index()] = Some(params);
        }
        let strict_rules = REDEFINED.map(|b| rules[b.index()].expect("a seed rule"));
        for (b, params) in REDEFINED.iter().zip(DEFAULT_REDEFINED) {
            rules[b.index()] = Some(params);
        }
        Self {
            bias: 0.0,
            rotation: RotationParams::default(),
            frontal: FrontalParams::default(),
            rules,
            strict_rules,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    bias: f32,
    rotation: RotationParams,
    #[serde(default)]
    frontal: FrontalParams,
    outputs: BTreeMap<String, RelParams>,
    // Absent from files written before our extensions: their `outputs` θ is the seed's measure's.
    #[serde(default)]
    strict_outputs: BTreeMap<String, RelParams>,
}

/// The profile fitted on the bundled avatar (`yanimoji fit --out src/mapper/default_profile.json`).
pub const FITTED_JSON: &str = include_str!("default_profile.json");

impl Profile {
    /// θ* and C* fitted on the bundled avatar by `yanimoji fit` with its default settings (seed §4):
    /// what `map` and `roundtrip` use unless `--profile` says otherwise. [`Profile::default`] is the
    /// unfitted geometric starting point.
    #[must_use]
    pub fn fitted() -> Self {
        Self::from_json_str(FITTED_JSON, Path::new("src/mapper/default_profile.json"))
            .expect("the shipped profile parses (tested)")
    }

    /// The `rel` parameters of a rule output, `None` for bound and held outputs.
    #[must_use]
    pub fn params(&self, shape: Blendshape) -> Option<RelParams> {
        self.rules[shape.index()]
    }

    /// The `rel` parameters `--seed-strict` uses: [`Profile::params`], but for the [`REDEFINED`]
    /// rules the θ of the seed's own measure.
    #[must_use]
    pub fn strict_params(&self, shape: Blendshape) -> Option<RelParams> {
        match REDEFINED.iter().position(|&b| b == shape) {
            Some(k) => Some(self.strict_rules[k]),
            None => self.params(shape),
        }
    }

    /// Sets the strict θ of a [`REDEFINED`] rule; other outputs have one θ ([`Profile::set_params`]).
    ///
    /// # Errors
    /// The shape is not redefined, or the parameters are degenerate.
    pub fn set_strict_params(&mut self, shape: Blendshape, params: RelParams) -> Result<(), ProfileError> {
        let k = REDEFINED.iter().position(|&b| b == shape).ok_or(ProfileError::NotARule(shape))?;
        params.ramp().map_err(|source| ProfileError::Rel { shape, source })?;
        self.strict_rules[k] = params;
        Ok(())
    }

    /// Sets the `rel` parameters of a rule output (what `fit` does).
    ///
    /// # Errors
    /// The shape has no rule, or the parameters are degenerate.
    pub fn set_params(&mut self, shape: Blendshape, params: RelParams) -> Result<(), ProfileError> {
        if !has_params(shape) {
            return Err(ProfileError::NotARule(shape));
        }
        params.ramp().map_err(|source| ProfileError::Rel { shape, source })?;
        self.rules[shape.index()] = Some(params);
        Ok(())
    }

    /// The rule outputs and their parameters, in the seed's order.
    pub fn rules(&self) -> impl Iterator<Item = (Blendshape, RelParams)> + '_ {
        Blendshape::ALL.iter().filter_map(|&b| self.rules[b.index()].map(|p| (b, p)))
    }

    /// The JSON text: `{"bias", "rotation": {…}, "frontal": {"camera_distance", "depth": [68]},
    /// "outputs": {"JawOpen": {"ignore", "max", "amplifier"}, …}}`.
    #[must_use]
    pub fn to_json_string(&self) -> String {
        let outputs = self.rules().map(|(b, p)| (b.seed_name().to_string(), p)).collect();
        let strict_outputs =
            REDEFINED.iter().zip(self.strict_rules).map(|(b, p)| (b.seed_name().to_string(), p)).collect();
        let file = ProfileFile {
            bias: self.bias,
            rotation: self.rotation,
            frontal: self.frontal.clone(),
            outputs,
            strict_outputs,
        };
        serde_json::to_string_pretty(&file).expect("a profile always serialises") + "\n"
    }

    /// Parses the JSON text; every rule output must be present. `path` names errors.
    ///
    /// # Errors
    /// Not JSON, an unknown or non-rule output name, a missing rule output, degenerate parameters.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Self, ProfileError> {
        let invalid =
            |problem: String| ProfileError::from(FileError::Invalid { path: path.to_path_buf(), problem });
        let file: ProfileFile = serde_json::from_str(text).map_err(|e| invalid(e.to_string()))?;
        if !(file.bias.is_finite()
            && file.rotation.range_deg > 0.0
            && file.rotation.range_deg.is_finite()
            && file.rotation.yaw_gain.is_finite()
            && file.rotation.pitch_gain.is_finite())
        {
            return Err(invalid("bias and rotation gains must be finite, range_deg > 0".into()));
        }
        file.frontal.check().map_err(invalid)?;
        let mut profile = Self {
            bias: file.bias,
            rotation: file.rotation,
            frontal: file.frontal,
            rules: [None; Blendshape::COUNT],
            strict_rules: Profile::default().strict_rules,
        };
        // Files written before our extension rules existed get their defaults.
        for (shape, params) in DEFAULT_EXTENSIONS {
            profile.rules[shape.index()] = Some(params);
        }
        for (name, params) in &file.outputs {
            let shape =
                Blendshape::from_name(name).ok_or_else(|| invalid(format!("unknown output `{name}`")))?;
            profile.set_params(shape, *params).map_err(|e| invalid(e.to_string()))?;
        }
        if let Some(missing) =
            Blendshape::ALL.iter().find(|&&b| role(b) == Role::Rule && profile.params(b).is_none())
        {
            return Err(invalid(format!("output {missing} is missing")));
        }
        for (k, &shape) in REDEFINED.iter().enumerate() {
            profile.strict_rules[k] = match file.strict_outputs.get(shape.seed_name()) {
                Some(&params) => params,
                None => profile.params(shape).expect("checked above"),
            };
            profile.set_strict_params(shape, profile.strict_rules[k]).map_err(|e| invalid(e.to_string()))?;
        }
        if let Some(name) =
            file.strict_outputs.keys().find(|n| !REDEFINED.iter().any(|b| b.seed_name() == n.as_str()))
        {
            return Err(invalid(format!("strict_outputs: `{name}` has one θ for both variants")));
        }
        Ok(profile)
    }

    /// Reads a profile file.
    ///
    /// # Errors
    /// See [`Profile::from_json_str`], or the file cannot be read.
    pub fn load(path: &Path) -> Result<Self, ProfileError> {
        let text = crate::input::read_text(path, crate::input::Cap::Text)
            .map_err(|source| FileError::Io { path: path.to_path_buf(), source })?;
        Self::from_json_str(&text, path)
    }
}

/// A fitted profile value rounded to 1e-5, so that the profile JSON stays short and the value
/// stored is the value the fit scored.
pub(super) fn quantise(v: f64) -> f32 {
    ((v * 1e5).round() / 1e5) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_cover_all_51_and_the_default_round_trips() {
        let count = |r| Blendshape::ALL.iter().filter(|&&b| role(b) == r).count();
        let counts = (count(Role::Rule), count(Role::Bound), count(Role::Held), count(Role::Extension));
        assert_eq!(counts, (29, 2, 13, 7));
        let profile = Profile::default();
        assert_eq!(profile.rules().count(), 36);
        let text = profile.to_json_string();
        assert_eq!(Profile::from_json_str(&text, Path::new("p.json")).unwrap(), profile);
    }

    #[test]
    fn redefined_rules_keep_a_strict_theta_and_older_files_read_theirs_from_outputs() {
        let mut profile = Profile::default();
        profile.set_strict_params(Blendshape::LipsTogether, RelParams::linear(0.02, 0.09)).unwrap();
        assert!(profile.set_strict_params(Blendshape::JawOpen, RelParams::linear(0.0, 1.0)).is_err());
        let text = profile.to_json_string();
        let back = Profile::from_json_str(&text, Path::new("p.json")).unwrap();
        assert_eq!(back, profile);
        assert_eq!(back.strict_params(Blendshape::LipsTogether), Some(RelParams::linear(0.02, 0.09)));
        assert_ne!(back.strict_params(Blendshape::LipsTogether), back.params(Blendshape::LipsTogether));
        assert_eq!(back.strict_params(Blendshape::JawOpen), back.params(Blendshape::JawOpen));
        // A file without `strict_outputs` (before our extensions): its θ is the seed measure's.
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value.as_object_mut().unwrap().remove("strict_outputs");
        let old = Profile::from_json_str(&value.to_string(), Path::new("p.json")).unwrap();
        for shape in REDEFINED {
            assert_eq!(old.strict_params(shape), old.params(shape), "{shape}");
        }
        let bad = text.replacen(
            "\"strict_outputs\": {",
            "\"strict_outputs\": {\"JawOpen\": {\"ignore\": 0.0, \"max\": 1.0, \"amplifier\": 1.0},",
            1,
        );
        let e = Profile::from_json_str(&bad, Path::new("p.json")).unwrap_err().to_string();
        assert!(e.contains("JawOpen"), "{e}");
    }

    #[test]
    fn the_shipped_profile_parses_and_differs_from_the_default() {
        let fitted = Profile::fitted();
        assert_eq!(fitted.rules().count(), 36);
        assert_ne!(fitted, Profile::default());
    }

    #[test]
    fn bad_profiles_are_refused_with_the_file_name() {
        let text = Profile::default().to_json_string();
        let held = text.replacen("\"JawOpen\"", "\"EyeIn_L\"", 1);
        let e = Profile::from_json_str(&held, Path::new("p.json")).unwrap_err().to_string();
        assert!(e.starts_with("p.json:") && e.contains("EyeIn_L"), "{e}");
        let missing = text.replacen("\"JawOpen\"", "\"Nope\"", 1);
        assert!(Profile::from_json_str(&missing, Path::new("p.json")).is_err());
        let far = text.replacen("\"camera_distance\": 6.0", "\"camera_distance\": 1.0", 1);
        assert_ne!(far, text);
        let e = Profile::from_json_str(&far, Path::new("p.json")).unwrap_err().to_string();
        assert!(e.contains("camera_distance"), "{e}");
        let mut profile = Profile::default();
        assert!(profile.set_params(Blendshape::EyeInL, RelParams::linear(0.0, 1.0)).is_err());
        assert!(profile.set_params(Blendshape::JawOpen, RelParams::linear(0.5, 0.1)).is_err());
    }
}
