//! A round trip's detections saved to a file and replayed: what the detector found on every
//! lead-in and sample picture of one `RoundTripSpec`, so that both mappers, other settings and
//! `fit-detector` can use the same renders without rendering again. JSON Lines: a header naming
//! the spec and the avatar, then one line per picture (`null` points where no face was found).

use serde::{Deserialize, Serialize};

use super::detector_fit::DetectedSample;
use super::fit_set::{FitFrame, FitFrames};
use super::sampling::{group_identity, lead_in_frames, sample_params, RoundTripError, RoundTripSpec};
use crate::avatar::observability::ObservabilityClass;
use crate::blendshape::Blendshape;
use crate::blendshape::Weights;
use crate::detect::BoxJitter;
use crate::face::FaceParams;
use crate::landmarks::Landmarks;
use crate::mapper::Calibration;
use crate::pose::HeadPose;

/// The header's `format` field.
pub const FORMAT: &str = "yanimoji round-trip detections";
/// The layout this build reads and writes.
pub const VERSION: u32 = 2;

/// What the detector found on one round trip's pictures.
#[derive(Clone, Debug, PartialEq)]
pub struct SavedDetections {
    /// The spec's fields that decide the pictures.
    pub key: SpecKey,
    /// The avatar's landmark-model fingerprint (`LandmarkModel::fingerprint`).
    pub avatar: String,
    /// How the points were predicted in each face's box ([`BoxJitter`]).
    pub box_jitter: BoxJitter,
    /// The detector's observability class per blendshape (seed order), as the run used them.
    pub classes: [ObservabilityClass; Blendshape::COUNT],
    /// Per identity group, its neutral lead-in picture's points (`None`: no face found).
    pub lead_ins: Vec<Option<Landmarks>>,
    /// Per sample, its points (`None`: no face found).
    pub samples: Vec<Option<Landmarks>>,
}

/// The fields of a [`RoundTripSpec`] that decide which pictures a round trip renders.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecKey {
    /// Samples.
    pub count: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Yaw bound, degrees.
    pub max_yaw_deg: f32,
    /// Pitch bound, degrees.
    pub max_pitch_deg: f32,
    /// Roll bound, degrees.
    pub max_roll_deg: f32,
    /// Random identities or the avatar as built.
    pub random_identity: bool,
    /// Samples per identity.
    pub samples_per_identity: usize,
}

impl SpecKey {
    /// The key of `spec`.
    #[must_use]
    pub fn of(spec: &RoundTripSpec) -> Self {
        Self {
            count: spec.count,
            seed: spec.seed,
            max_yaw_deg: spec.max_yaw_deg,
            max_pitch_deg: spec.max_pitch_deg,
            max_roll_deg: spec.max_roll_deg,
            random_identity: spec.random_identity,
            samples_per_identity: spec.samples_per_identity,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: String,
    version: u32,
    avatar: String,
    /// [`BoxJitter::steps`].
    box_jitter: u32,
    spec: SpecKey,
    classes: String,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lead_in: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sample: Option<usize>,
    points: Option<Vec<[f32; 2]>>,
}

fn points_of(landmarks: &Option<Landmarks>) -> Option<Vec<[f32; 2]>> {
    landmarks.as_ref().map(|l| l.points().iter().map(|p| [p.x, p.y]).collect())
}

impl SavedDetections {
    /// An empty record for `spec`'s pictures.
    #[must_use]
    pub fn new(
        spec: &RoundTripSpec,
        avatar: String,
        box_jitter: BoxJitter,
        classes: [ObservabilityClass; Blendshape::COUNT],
    ) -> Self {
        let groups = spec.count.div_ceil(spec.samples_per_identity.max(1));
        Self {
            key: SpecKey::of(spec),
            avatar,
            box_jitter,
            classes,
            lead_ins: vec![None; groups],
            samples: vec![None; spec.count],
        }
    }

    /// The spec these detections were made for (its other fields at their defaults, which do not
    /// change the pictures).
    #[must_use]
    pub fn spec(&self) -> RoundTripSpec {
        let k = self.key;
        RoundTripSpec {
            count: k.count,
            seed: k.seed,
            max_yaw_deg: k.max_yaw_deg,
            max_pitch_deg: k.max_pitch_deg,
            max_roll_deg: k.max_roll_deg,
            random_identity: k.random_identity,
            samples_per_identity: k.samples_per_identity,
            ..RoundTripSpec::default()
        }
    }

    /// The pictures with a face, with what was rendered: one lead-in per identity whose lead-in
    /// had a face (`face` numbers them from `first_face`), and those identities' samples.
    #[must_use]
    pub fn training(&self, first_face: usize) -> (Vec<DetectedSample>, Vec<DetectedSample>) {
        let spec = self.spec();
        let per = spec.samples_per_identity.max(1);
        let (mut lead_ins, mut samples) = (Vec::new(), Vec::new());
        for (g, lead_in) in self.lead_ins.iter().enumerate() {
            let Some(detected) = lead_in else { continue };
            let identity = group_identity(&spec, g);
            let face = first_face + lead_ins.len();
            let params = FaceParams { identity, camera: spec.camera, ..FaceParams::default() };
            lead_ins.push(DetectedSample { params, detected: *detected, face });
            for i in g * per..((g + 1) * per).min(spec.count) {
                if let Some(detected) = self.samples[i] {
                    samples.push(DetectedSample {
                        params: sample_params(&spec, identity, i),
                        detected,
                        face,
                    });
                }
            }
        }
        (lead_ins, samples)
    }

    /// [`SavedDetections::training`] of several files, one after another, their faces numbered
    /// on from one file to the next.
    #[must_use]
    pub fn training_of<'a>(
        files: impl IntoIterator<Item = &'a SavedDetections>,
    ) -> (Vec<DetectedSample>, Vec<DetectedSample>) {
        let (mut lead_ins, mut samples) = (Vec::new(), Vec::new());
        for file in files {
            let (l, s) = file.training(lead_ins.len());
            lead_ins.extend(l);
            samples.extend(s);
        }
        (lead_ins, samples)
    }

    /// The seed mapper's fit set (§4) on these pictures: per identity whose lead-in had a face,
    /// the calibration on that detected lead-in (held for the lead-in's second) and the detected
    /// samples with their truth; the lead-in itself joins as a zero-control frame (eq. 31), the
    /// only kind a round trip's samples do not include.
    ///
    /// # Errors
    /// A lead-in that cannot calibrate.
    pub fn fit_frames(&self) -> Result<FitFrames, RoundTripError> {
        let spec = self.spec();
        let per = spec.samples_per_identity.max(1);
        let frames = lead_in_frames(&spec);
        let mut groups = Vec::new();
        for (g, lead_in) in self.lead_ins.iter().enumerate() {
            let Some(detected) = lead_in else { continue };
            let held = (0..frames).map(|k| (k as f64 / spec.fps, detected));
            let calibration =
                Calibration::from_lead_in(held).map_err(|e| RoundTripError::Seed(e.to_string()))?.calibration;
            let identity = group_identity(&spec, g);
            let mut fit = vec![FitFrame {
                landmarks: *detected,
                truth: Weights::NEUTRAL,
                pose: HeadPose::default(),
                control: true,
            }];
            for i in g * per..((g + 1) * per).min(spec.count) {
                if let Some(landmarks) = self.samples[i] {
                    let params = sample_params(&spec, identity, i);
                    fit.push(FitFrame {
                        landmarks,
                        truth: params.weights,
                        pose: params.pose,
                        control: false,
                    });
                }
            }
            groups.push((calibration, fit));
        }
        Ok(FitFrames { groups })
    }

    /// Why these detections are not `spec`'s pictures of the avatar `avatar`, if they are not.
    #[must_use]
    pub fn mismatch(&self, spec: &RoundTripSpec, avatar: &str) -> Option<String> {
        if self.avatar != avatar {
            return Some(format!(
                "saved for another avatar (landmark model {}, this one is {avatar})",
                self.avatar
            ));
        }
        let want = SpecKey::of(spec);
        (self.key != want).then(|| {
            format!(
                "saved for another round trip ({:?}); this run asks for {:?}: give the same --count, --seed, \
                 --max-yaw, --max-pitch, --max-roll and --identity",
                self.key, want
            )
        })
    }

    /// The JSON Lines text: the header, the lead-ins, then the samples.
    #[must_use]
    pub fn to_json_lines(&self) -> String {
        let header = Header {
            format: FORMAT.to_owned(),
            version: VERSION,
            avatar: self.avatar.clone(),
            box_jitter: self.box_jitter.steps(),
            spec: self.key,
            classes: self.classes.iter().map(|c| c.letter()).collect(),
        };
        let mut out = serde_json::to_string(&header).expect("plain data") + "\n";
        for (g, l) in self.lead_ins.iter().enumerate() {
            let line = Line { lead_in: Some(g), sample: None, points: points_of(l) };
            out += &(serde_json::to_string(&line).expect("plain data") + "\n");
        }
        for (i, l) in self.samples.iter().enumerate() {
            let line = Line { lead_in: None, sample: Some(i), points: points_of(l) };
            out += &(serde_json::to_string(&line).expect("plain data") + "\n");
        }
        out
    }

    /// Reads [`SavedDetections::to_json_lines`] text.
    ///
    /// # Errors
    /// A message naming the line: not this format or version, a picture out of range or given
    /// twice or missing, points that are not 68 finite pairs.
    pub fn from_json_lines(text: &str) -> Result<Self, String> {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let (_, first) = lines.next().ok_or("empty file: no header line")?;
        let value: serde_json::Value =
            serde_json::from_str(first).map_err(|e| format!("line 1: not JSON: {e}"))?;
        if value.get("format").and_then(serde_json::Value::as_str) != Some(FORMAT) {
            return Err(format!("line 1: not saved round-trip detections (no \"format\": \"{FORMAT}\")"));
        }
        let header: Header = serde_json::from_value(value).map_err(|e| format!("line 1: {e}"))?;
        if header.version != VERSION {
            return Err(format!("line 1: version {}; this yanimoji reads version {VERSION}", header.version));
        }
        let letters: Vec<char> = header.classes.chars().collect();
        if letters.len() != Blendshape::COUNT {
            return Err(format!("line 1: {} classes, not {}", letters.len(), Blendshape::COUNT));
        }
        let mut classes = [ObservabilityClass::Unobservable; Blendshape::COUNT];
        for (c, &letter) in classes.iter_mut().zip(&letters) {
            *c = ObservabilityClass::from_letter(letter)
                .ok_or_else(|| format!("line 1: class `{letter}` is not S, M, W or U"))?;
        }
        let key = header.spec;
        let groups = key.count.div_ceil(key.samples_per_identity.max(1));
        let mut lead_ins: Vec<Option<Option<Landmarks>>> = vec![None; groups];
        let mut samples: Vec<Option<Option<Landmarks>>> = vec![None; key.count];
        for (n, text) in lines {
            let bad = |e: String| format!("line {}: {e}", n + 1);
            let line: Line = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
            let points = match line.points {
                None => None,
                Some(list) => {
                    let array: [glam::Vec2; 68] = list
                        .iter()
                        .map(|p| glam::Vec2::from(*p))
                        .collect::<Vec<_>>()
                        .try_into()
                        .map_err(|v: Vec<glam::Vec2>| bad(format!("{} points, not 68", v.len())))?;
                    Some(Landmarks::new(array).map_err(|i| bad(format!("point {i} is not finite")))?)
                }
            };
            let (slot, what, index) = match (line.lead_in, line.sample) {
                (Some(g), None) => (lead_ins.get_mut(g), "lead-in", g),
                (None, Some(i)) => (samples.get_mut(i), "sample", i),
                _ => return Err(bad("a line names exactly one of \"lead_in\" and \"sample\"".to_owned())),
            };
            let slot = slot.ok_or_else(|| bad(format!("{what} {index} is beyond the header's spec")))?;
            if slot.replace(points).is_some() {
                return Err(bad(format!("{what} {index} given twice")));
            }
        }
        let complete = |v: Vec<Option<Option<Landmarks>>>, what: &str| {
            v.into_iter()
                .enumerate()
                .map(|(i, s)| s.ok_or_else(|| format!("{what} {i} is missing")))
                .collect::<Result<Vec<_>, _>>()
        };
        if header.box_jitter > BoxJitter::MAX_STEPS {
            return Err(format!(
                "line 1: box_jitter {}; at most {}",
                header.box_jitter,
                BoxJitter::MAX_STEPS
            ));
        }
        Ok(Self {
            key,
            avatar: header.avatar,
            box_jitter: BoxJitter::new(header.box_jitter),
            classes,
            lead_ins: complete(lead_ins, "lead-in")?,
            samples: complete(samples, "sample")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> RoundTripSpec {
        RoundTripSpec { count: 3, samples_per_identity: 2, ..RoundTripSpec::default() }
    }

    fn points(shift: f32) -> Landmarks {
        Landmarks::new(std::array::from_fn(|i| glam::Vec2::new(i as f32 + shift, 2.0 * i as f32))).unwrap()
    }

    #[test]
    fn the_text_reads_back_and_names_what_is_wrong() {
        let mut saved = SavedDetections::new(
            &spec(),
            "fnv1a64:0".into(),
            BoxJitter::STABLE,
            [ObservabilityClass::Moderate; 51],
        );
        saved.lead_ins[0] = Some(points(0.25));
        saved.samples[1] = Some(points(0.5));
        let text = saved.to_json_lines();
        assert_eq!(SavedDetections::from_json_lines(&text).unwrap(), saved);
        assert!(saved.mismatch(&spec(), "fnv1a64:0").is_none());
        assert!(saved
            .mismatch(&RoundTripSpec { seed: 9, ..spec() }, "fnv1a64:0")
            .unwrap()
            .contains("--seed"));
        assert!(saved.mismatch(&spec(), "fnv1a64:1").unwrap().contains("another avatar"));
        let dropped: String =
            text.lines().filter(|l| !l.contains("\"sample\":2")).map(|l| format!("{l}\n")).collect();
        assert!(SavedDetections::from_json_lines(&dropped).unwrap_err().contains("sample 2 is missing"));
        let doubled = format!("{text}{{\"sample\":0,\"points\":null}}\n");
        assert!(SavedDetections::from_json_lines(&doubled).unwrap_err().contains("given twice"));
        let beyond = format!("{text}{{\"sample\":3,\"points\":null}}\n");
        assert!(SavedDetections::from_json_lines(&beyond).unwrap_err().contains("beyond"));
        assert!(SavedDetections::from_json_lines("{}\n").unwrap_err().contains("format"));
    }
}
