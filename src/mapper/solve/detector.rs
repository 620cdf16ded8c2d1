//! A detector profile: how a landmark detector sees an avatar, measured on renders. Per landmark,
//! the offset of the point the detector finds from the avatar's anchor (in the head's frame, so it
//! turns with the head: the detector's points behave like points at another depth), a correction of
//! every blendshape's displacement (what the detector sees move, per unit weight), how the offset
//! changes as the head turns (a quadratic in the pose), and the spread of what is left (the
//! solver's per-landmark weights). Versioned JSON, shipped like the seed's profile.

use std::path::Path;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::blendshape::Blendshape;

/// The file's `format` field.
pub const FORMAT: &str = "yanimoji detector profile";
/// The layout this build reads and writes (2: the pose terms).
pub const VERSION: u32 = 2;

/// How many pose features [`pose_features`] gives.
pub const POSE_FEATURES: usize = 5;

/// The pose features the offset's pose terms multiply: with `y = sin(yaw)`, `p = sin(pitch)`,
/// `[y, p, y², p², y·p]`. All zero for a frontal face, so a frontal lead-in sees none of them.
#[must_use]
pub fn pose_features(yaw_deg: f64, pitch_deg: f64) -> [f64; POSE_FEATURES] {
    let (y, p) = (yaw_deg.to_radians().sin(), pitch_deg.to_radians().sin());
    [y, p, y * y, p * p, y * p]
}

/// The shipped profile: dlib's 68-point model on the bundled avatar (`yanimoji fit-detector`).
const SHIPPED: &str = include_str!("../detector_profile.json");

/// How one detector sees one avatar.
/// # Example
/// ```
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let profile = yanimoji::DetectorProfile::shipped();
/// // Measured on the bundled avatar's landmark model.
/// assert_eq!(profile.avatar, yanimoji::LandmarkModel::from_avatar(&avatar)?.fingerprint());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DetectorProfile {
    /// The avatar measured ([`LandmarkModel::fingerprint`](crate::landmark_model::LandmarkModel::fingerprint)).
    pub avatar: String,
    /// The detector measured, in words (model file and hash).
    pub detector: String,
    /// How it was fitted, in words (samples, seeds, ridge).
    pub fit: String,
    /// Per landmark, where the detector's point sits off the avatar's anchor at rest, model space
    /// (the avatar as built), metres.
    pub neutral_m: [DVec3; 68],
    /// Per blendshape, the correction of its anchor displacement, metres per unit weight.
    pub shapes: Vec<(Blendshape, [DVec3; 68])>,
    /// Per pose feature ([`pose_features`]), the change of the neutral offset per unit of it,
    /// model space, metres: where the detector's points drift as the head turns (on the bundled
    /// avatar dlib moves the eyes and the nose further along a turn than the anchors go). Empty,
    /// or [`POSE_FEATURES`] long.
    pub pose_m: Vec<[DVec3; 68]>,
    /// Per landmark, the standard deviation of the detector's point about the corrected model, in
    /// interocular distances (outer eye corners), less what [`DetectorProfile::modes`] explain.
    pub sigma_iod: [f64; 68],
    /// The detector's correlated errors: the principal components of what the corrected model
    /// leaves, strongest first. The solver gives each a coefficient with this prior, so an error
    /// the detector typically makes is not read as an expression.
    pub modes: Vec<ErrorMode>,
}

/// One correlated error of a detector: all 68 points moving together.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorMode {
    /// Its standard deviation, in interocular distances.
    pub sd_iod: f64,
    /// Per landmark, image-space `(x right, y down)`, unit length over all 136 coordinates.
    pub vector: [DVec2; 68],
}

/// Why a profile could not be read.
pub type DetectorProfileError = crate::input::FileError;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    version: u32,
    about: String,
    avatar: String,
    detector: String,
    fit: String,
    /// Per landmark, standard deviation in IODs.
    sigma_iod: Vec<f64>,
    /// Per landmark `[x, y, z]`, micrometres.
    neutral_um: Vec<[i64; 3]>,
    /// Per blendshape (seed name), per landmark `[x, y, z]`, micrometres per unit weight.
    shapes: Vec<(String, Vec<[i64; 3]>)>,
    /// Per pose feature, per landmark `[x, y, z]`, micrometres per unit of the feature.
    pose_um: Vec<Vec<[i64; 3]>>,
    /// Correlated errors: standard deviation (IODs) and per landmark `[x, y]` (unit vector).
    modes: Vec<(f64, Vec<[f64; 2]>)>,
}

fn to_um(v: DVec3) -> [i64; 3] {
    (v * 1e6).round().to_array().map(|x| x as i64)
}

fn from_um(v: [i64; 3]) -> DVec3 {
    DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64) * 1e-6
}

fn points(what: &str, list: &[[i64; 3]]) -> Result<[DVec3; 68], String> {
    let v: Vec<DVec3> = list.iter().map(|&p| from_um(p)).collect();
    v.try_into().map_err(|v: Vec<DVec3>| format!("{what} has {} points, not 68", v.len()))
}

impl DetectorProfile {
    /// The shipped profile.
    ///
    /// # Panics
    /// Never: the shipped file is parsed by a test.
    #[must_use]
    pub fn shipped() -> Self {
        Self::from_json(SHIPPED).expect("the shipped detector profile parses")
    }

    /// Reads a profile file.
    ///
    /// # Errors
    /// The file cannot be read or is not a profile of this version.
    pub fn load(path: &Path) -> Result<Self, DetectorProfileError> {
        let text = crate::input::bounded::read_text(path, crate::input::bounded::Cap::Text)
            .map_err(|source| DetectorProfileError::Io { path: path.to_path_buf(), source })?;
        Self::from_json(&text)
            .map_err(|problem| DetectorProfileError::Invalid { path: path.to_path_buf(), problem })
    }

    /// Parses the JSON text.
    ///
    /// # Errors
    /// A message when the text is not a profile of this version.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let value = crate::input::json::parse(text).map_err(|e| format!("not JSON: {e}"))?;
        if value.get("format").and_then(serde_json::Value::as_str) != Some(FORMAT) {
            return Err(format!("not a detector profile (no \"format\": \"{FORMAT}\")"));
        }
        let version = value.get("version").and_then(serde_json::Value::as_u64);
        if version != Some(u64::from(VERSION)) {
            return Err(format!(
                "detector profile version {version:?}; this yanimoji reads version {VERSION}"
            ));
        }
        let file: File = serde_json::from_value(value).map_err(|e| e.to_string())?;
        let sigma_iod: [f64; 68] = file
            .sigma_iod
            .clone()
            .try_into()
            .map_err(|v: Vec<f64>| format!("sigma_iod has {} values, not 68", v.len()))?;
        if let Some(bad) = sigma_iod.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(format!("sigma_iod[{bad}] = {} is not a positive number", sigma_iod[bad]));
        }
        let mut shapes = Vec::new();
        for (name, list) in &file.shapes {
            let shape =
                Blendshape::from_name(name).ok_or_else(|| format!("shapes: unknown blendshape `{name}`"))?;
            shapes.push((shape, points(&format!("shapes.{name}"), list)?));
        }
        if !(file.pose_um.is_empty() || file.pose_um.len() == POSE_FEATURES) {
            return Err(format!(
                "pose_um has {} features, not {POSE_FEATURES} (or none)",
                file.pose_um.len()
            ));
        }
        let mut pose_m = Vec::new();
        for (k, list) in file.pose_um.iter().enumerate() {
            pose_m.push(points(&format!("pose_um[{k}]"), list)?);
        }
        let mut modes = Vec::new();
        for (k, (sd_iod, list)) in file.modes.iter().enumerate() {
            let vector: [DVec2; 68] = list
                .iter()
                .map(|&v| DVec2::from_array(v))
                .collect::<Vec<_>>()
                .try_into()
                .map_err(|v: Vec<DVec2>| format!("modes[{k}] has {} points, not 68", v.len()))?;
            let finite = sd_iod.is_finite() && *sd_iod > 0.0 && vector.iter().all(|v| v.is_finite());
            if !finite {
                return Err(format!("modes[{k}] holds a value that is not a finite number"));
            }
            modes.push(ErrorMode { sd_iod: *sd_iod, vector });
        }
        Ok(Self {
            avatar: file.avatar,
            detector: file.detector,
            fit: file.fit,
            neutral_m: points("neutral_um", &file.neutral_um)?,
            shapes,
            pose_m,
            sigma_iod,
            modes,
        })
    }

    /// The JSON text.
    #[must_use]
    pub fn to_json_string(&self) -> String {
        let file = File {
            format: FORMAT.to_owned(),
            version: VERSION,
            about: "How a landmark detector sees an avatar, measured on renders (yanimoji fit-detector): per \
                    landmark the detected point's offset from the anchor at rest (model space, the head's frame), \
                    per blendshape the correction of the anchors' displacement per unit weight, per pose feature \
                    [sin yaw, sin pitch, sin² yaw, sin² pitch, sin yaw · sin pitch] the offset's change per unit \
                    (all micrometres), and the spread of what is left in interocular distances. --mapper solve \
                    uses it for detected points."
                .to_owned(),
            avatar: self.avatar.clone(),
            detector: self.detector.clone(),
            fit: self.fit.clone(),
            sigma_iod: self.sigma_iod.iter().map(|s| (s * 1e5).round() / 1e5).collect(),
            neutral_um: self.neutral_m.iter().map(|&p| to_um(p)).collect(),
            shapes: self
                .shapes
                .iter()
                .map(|(shape, d)| (shape.seed_name().to_owned(), d.iter().map(|&p| to_um(p)).collect()))
                .collect(),
            pose_um: self.pose_m.iter().map(|d| d.iter().map(|&p| to_um(p)).collect()).collect(),
            modes: self
                .modes
                .iter()
                .map(|m| {
                    let round = |x: f64| (x * 1e5).round() / 1e5;
                    (round(m.sd_iod), m.vector.iter().map(|v| [round(v.x), round(v.y)]).collect())
                })
                .collect(),
        };
        // One line per field, per shape: short enough to read and to diff.
        let shapes: Vec<String> = file.shapes.iter().map(|s| format!("    {}", json(s))).collect();
        let modes: Vec<String> = file.modes.iter().map(|m| format!("    {}", json(m))).collect();
        let pose: Vec<String> = file.pose_um.iter().map(|d| format!("    {}", json(d))).collect();
        format!(
            "{{\n  \"format\": {},\n  \"version\": {},\n  \"about\": {},\n  \"avatar\": {},\n  \"detector\": {},\n  \
             \"fit\": {},\n  \"sigma_iod\": {},\n  \"neutral_um\": {},\n  \"shapes\": [\n{}\n  ],\n  \"pose_um\": [\n{}\n  \
             ],\n  \"modes\": [\n{}\n  ]\n}}\n",
            json(&file.format),
            file.version,
            json(&file.about),
            json(&file.avatar),
            json(&file.detector),
            json(&file.fit),
            json(&file.sigma_iod),
            json(&file.neutral_um),
            shapes.join(",\n"),
            pose.join(",\n"),
            modes.join(",\n")
        )
    }

    /// A 64-bit FNV-1a hash of the profile's JSON text, in hex: what a calibration was made with.
    #[must_use]
    pub fn fingerprint(&self) -> String {
        let hash = crate::landmark_model::fnv1a64(self.to_json_string().bytes());
        format!("detector-profile-fnv1a64:{hash:016x}")
    }

    /// The correction of `shape`'s displacement, if the profile has one.
    #[must_use]
    pub fn shape(&self, shape: Blendshape) -> Option<&[DVec3; 68]> {
        self.shapes.iter().find(|(s, _)| *s == shape).map(|(_, d)| d)
    }

    /// Per-landmark weights `1/σ²`, scaled to a mean of 1 (so the priors' scale in px² holds).
    #[must_use]
    pub fn landmark_weights(&self) -> [f64; 68] {
        let raw = self.sigma_iod.map(|s| 1.0 / (s * s));
        let mean = raw.iter().sum::<f64>() / 68.0;
        raw.map(|w| w / mean)
    }
}

/// Compact JSON of one value, for the line-per-field layout.
fn json<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).expect("plain data serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_profile_is_the_bundled_avatars_and_has_the_modes_the_detected_settings_use() {
        let avatar = crate::avatar::load(Path::new(crate::avatar::BUNDLED_PATH)).expect("bundled avatar");
        let generator = crate::face::Generator::from_avatar(&avatar).expect("anchors");
        let profile = DetectorProfile::shipped();
        assert_eq!(profile.avatar, generator.model().landmarks().fingerprint());
        assert!(profile.modes.len() >= super::super::SolveSettings::detected().error_modes);
        assert!(profile.sigma_iod.iter().all(|s| (1e-4..0.1).contains(s)), "{:?}", profile.sigma_iod);
        assert_eq!(DetectorProfile::from_json(&profile.to_json_string()).unwrap(), profile);
    }

    #[test]
    fn a_profile_of_another_version_or_format_is_refused_by_name() {
        let text = DetectorProfile::shipped().to_json_string();
        let other = text.replacen("\"version\": 2", "\"version\": 1", 1);
        assert!(DetectorProfile::from_json(&other).unwrap_err().contains("version"));
        assert!(DetectorProfile::from_json("{\"format\": \"x\"}")
            .unwrap_err()
            .contains("not a detector profile"));
    }
}
