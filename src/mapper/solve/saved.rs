//! The solver's calibration as a file: versioned JSON with everything [`Solve::restore`] needs
//! (identity, lead-in pose, neutral offsets) and what it was made for (the avatar's fingerprint,
//! the camera), so a later run maps single frames exactly as the calibrating run did.

use std::path::Path;

use glam::{Affine3A, DMat3, DQuat, DVec3, Vec2};
use serde::{Deserialize, Serialize};

use super::calibration::SolveCalibration;
use super::solver::Solve;
use crate::blendshape::Blendshape;
use crate::camera::Camera;
use crate::landmark_model::Identity;

/// The file's `format` field.
pub const FORMAT: &str = "yanimoji solve calibration";
/// The file layout this build writes and reads.
pub const VERSION: u32 = 1;

/// Why a calibration file could not be used (not read, or not a solver calibration for this
/// avatar and camera).
pub type SolveFileError = crate::input::FileError;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    version: u32,
    /// [`LandmarkModel::fingerprint`](crate::landmark_model::LandmarkModel::fingerprint) of the avatar calibrated for.
    avatar: String,
    camera: CameraRecord,
    identity: Identity,
    /// The lead-in's head rotation in camera axes (x right, y up, looking down −z).
    rotation_xyzw: [f64; 4],
    /// The head pivot's lead-in position in camera space, metres.
    pivot_m: [f64; 3],
    neutral_offsets_m: Vec<[f64; 3]>,
    rms_residual_px: f64,
    frames: usize,
    /// The strongest shape the lead-in read as before the offsets, and its weight.
    lead_in_expression: Option<(String, f64)>,
    /// [`DetectorProfile::fingerprint`](super::DetectorProfile::fingerprint) of the profile the
    /// solver was built with; absent without one (the offsets are relative to its neutral).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    detector_profile: Option<String>,
}

#[derive(Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct CameraRecord {
    width_px: u32,
    height_px: u32,
    focal_px: f32,
    principal_px: [f32; 2],
}

impl CameraRecord {
    fn of(camera: &Camera) -> Self {
        Self {
            width_px: camera.width_px,
            height_px: camera.height_px,
            focal_px: camera.focal_px,
            principal_px: camera.principal_px.to_array(),
        }
    }

    fn describe(&self) -> String {
        format!(
            "{}x{} with a {} px focal length, principal point ({}, {})",
            self.width_px, self.height_px, self.focal_px, self.principal_px[0], self.principal_px[1]
        )
    }

    /// The same camera up to the rounding of a JSON round trip.
    fn matches(&self, other: &Self) -> bool {
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * a.abs().max(b.abs()).max(1.0);
        self.width_px == other.width_px
            && self.height_px == other.height_px
            && close(self.focal_px, other.focal_px)
            && close(self.principal_px[0], other.principal_px[0])
            && close(self.principal_px[1], other.principal_px[1])
    }
}

impl Solve {
    /// The calibration as the JSON text of a file, or `None` before calibration.
    #[must_use]
    pub fn calibration_json(&self) -> Option<String> {
        let c = self.calibration.as_ref()?;
        let (axes, position) = camera_pose(&self.camera);
        let pivot = axes.transpose() * (self.basis.pivot + c.translation - position);
        let file = File {
            format: FORMAT.to_owned(),
            version: VERSION,
            avatar: self.model.fingerprint(),
            camera: CameraRecord::of(&self.camera),
            identity: c.identity,
            rotation_xyzw: (DQuat::from_mat3(&axes.transpose()) * c.rotation).normalize().to_array(),
            pivot_m: pivot.to_array(),
            neutral_offsets_m: c.neutral_offsets_m.iter().map(|o| o.to_array()).collect(),
            rms_residual_px: c.rms_residual_px,
            frames: c.frames,
            lead_in_expression: c.expression.map(|(s, w)| (s.seed_name().to_owned(), w)),
            detector_profile: self.profile.as_ref().map(|p| p.fingerprint()),
        };
        Some(serde_json::to_string_pretty(&file).expect("a calibration always serialises") + "\n")
    }

    /// Reads a calibration file written by [`Solve::calibration_json`] and restores it.
    ///
    /// # Errors
    /// The file cannot be read, is not a solver calibration (a seed-mapper calibration is named
    /// as such), has another version, or was made for another avatar or camera.
    pub fn load_calibration(&mut self, path: &Path) -> Result<SolveCalibration, SolveFileError> {
        let text = crate::input::read_text(path, crate::input::Cap::Text)
            .map_err(|source| SolveFileError::Io { path: path.to_path_buf(), source })?;
        let invalid = |problem: String| SolveFileError::Invalid { path: path.to_path_buf(), problem };
        let value = crate::input::json::parse(&text).map_err(|e| invalid(format!("not JSON: {e}")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            None if value.get("neutral").is_some() => {
                return Err(invalid(
                    "a seed-mapper calibration (saved by --mapper seed); --mapper solve needs one saved \
                     by `map --mapper solve --save-calibration`"
                        .into(),
                ))
            }
            _ => return Err(invalid(format!("not a solver calibration (no \"format\": \"{FORMAT}\")"))),
        }
        match value.get("version").and_then(serde_json::Value::as_u64) {
            Some(v) if v == u64::from(VERSION) => {}
            v => {
                return Err(invalid(format!(
                    "calibration file version {}; this yanimoji reads version {VERSION}: calibrate again",
                    v.map_or_else(|| "missing".to_owned(), |v| v.to_string())
                )))
            }
        }
        let file: File = serde_json::from_value(value).map_err(|e| invalid(e.to_string()))?;
        let here = self.model.fingerprint();
        if file.avatar != here {
            return Err(invalid(format!(
                "made for another avatar (landmark model {}, this avatar's is {here}): calibrate again with \
                 this --avatar",
                file.avatar
            )));
        }
        let profile = self.profile.as_ref().map(|p| p.fingerprint());
        if file.detector_profile != profile {
            let describe = |p: &Option<String>| p.clone().unwrap_or_else(|| "no detector profile".to_owned());
            return Err(invalid(format!(
                "made with {} and this run uses {}: give the same --detector-profile, or calibrate again",
                describe(&file.detector_profile),
                describe(&profile)
            )));
        }
        let camera = CameraRecord::of(&self.camera);
        if !file.camera.matches(&camera) {
            return Err(invalid(format!(
                "made for another camera ({}; this run's is {}): give the same --image-size and --focal-px, \
                 or calibrate again",
                file.camera.describe(),
                camera.describe()
            )));
        }
        let mut calibration = calibration_of(&file).map_err(invalid)?;
        // Into this run's world: only the pose relative to the camera carries over.
        let (axes, position) = camera_pose(&self.camera);
        calibration.rotation = (DQuat::from_mat3(&axes) * calibration.rotation).normalize();
        calibration.translation = axes * calibration.translation + position - self.basis.pivot;
        self.restore(&calibration);
        Ok(calibration)
    }
}

fn calibration_of(file: &File) -> Result<SolveCalibration, String> {
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let offsets: [DVec3; 68] = file
        .neutral_offsets_m
        .iter()
        .map(|&o| DVec3::from_array(o))
        .collect::<Vec<_>>()
        .try_into()
        .map_err(|v: Vec<DVec3>| format!("neutral_offsets_m has {} points, not 68", v.len()))?;
    let identity = file.identity.to_array();
    let all_finite = finite(&file.rotation_xyzw)
        && finite(&file.pivot_m)
        && file.neutral_offsets_m.iter().all(|o| finite(o))
        && identity.iter().all(|x| x.is_finite());
    if !all_finite {
        return Err("holds a value that is not a finite number".into());
    }
    let rotation = DQuat::from_array(file.rotation_xyzw);
    if (rotation.length() - 1.0).abs() > 1e-6 {
        return Err(format!("rotation_xyzw {:?} is not a unit quaternion", file.rotation_xyzw));
    }
    let expression = match &file.lead_in_expression {
        None => None,
        Some((name, w)) => Some((
            Blendshape::from_name(name)
                .ok_or_else(|| format!("lead_in_expression: unknown blendshape `{name}`"))?,
            *w,
        )),
    };
    Ok(SolveCalibration {
        identity: file.identity,
        rotation,
        // The pivot in camera space until the caller places it in its world.
        translation: DVec3::from_array(file.pivot_m),
        neutral_offsets_m: offsets,
        rms_residual_px: file.rms_residual_px,
        frames: file.frames,
        expression,
    })
}

/// The camera's axes and position in world space.
fn camera_pose(camera: &Camera) -> (DMat3, DVec3) {
    let m = camera.world_from_camera;
    let axes = DMat3::from_cols(
        m.matrix3.x_axis.as_dvec3(),
        m.matrix3.y_axis.as_dvec3(),
        m.matrix3.z_axis.as_dvec3(),
    );
    (axes, m.translation.as_dvec3())
}

/// The pinhole `map` assumes for a landmark file: `focal_px` (the image width unless given), the
/// principal point at the image centre, at the origin looking down −Z with +Y up (head poses are
/// then relative to the camera).
#[must_use]
pub fn image_camera(width_px: u32, height_px: u32, focal_px: Option<f32>) -> Camera {
    let focal_px = focal_px.unwrap_or(width_px as f32);
    let centre = Vec2::new(width_px as f32, height_px as f32) * 0.5;
    Camera::from_intrinsics(focal_px, centre, width_px, height_px, Affine3A::IDENTITY)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blendshape::Weights;
    use crate::face::{FaceParams, Generator};
    use crate::landmarks::Landmarks;
    use crate::mapper::solve::SolveSettings;
    use crate::pose::HeadPose;

    fn bundled() -> Generator {
        let avatar =
            crate::avatar::load(std::path::Path::new(crate::avatar::BUNDLED_PATH)).expect("bundled avatar");
        Generator::from_avatar(&avatar).expect("anchors")
    }

    fn face(generator: &Generator, weights: Weights, pose: HeadPose, sample: u64) -> Landmarks {
        let identity = Identity::random(6, 3);
        generator
            .generate(&FaceParams { weights, pose, identity, sample, ..FaceParams::default() })
            .unwrap()
            .landmarks
    }

    /// A solver calibrated on a lead-in whose points sit off the anchors, its file, and a scratch
    /// path (an empty file, removed when the `TempPath` is dropped).
    fn calibrated(generator: &Generator, tag: &str) -> (Solve, String, tempfile::TempPath) {
        let lead_in: Vec<_> = (0..30)
            .map(|k| {
                let l = face(generator, Weights::NEUTRAL, HeadPose::default(), k);
                l.map(|i, p| p + glam::Vec2::new((i % 3) as f32 - 1.0, (i % 4) as f32 * 0.5)).unwrap()
            })
            .collect();
        let mut solve =
            Solve::new(generator.model().landmarks().clone(), generator.camera(), SolveSettings::default());
        solve.calibrate(&lead_in);
        let prefix = format!("yanimoji-solve-{tag}-{}-", std::process::id());
        let path =
            tempfile::Builder::new().prefix(&prefix).suffix(".json").tempfile().unwrap().into_temp_path();
        (solve.clone(), solve.calibration_json().unwrap(), path)
    }

    #[test]
    fn a_restored_calibration_maps_single_frames_exactly_as_the_calibrating_solver() {
        let generator = bundled();
        let (mut solve, json, path) = calibrated(&generator, "restore");
        std::fs::write(&path, &json).unwrap();
        // Another camera pose with the same intrinsics: only the pose relative to it carries over.
        let moved = Camera { world_from_camera: Affine3A::IDENTITY, ..*generator.camera() };
        for camera in [*generator.camera(), moved] {
            let mut restored =
                Solve::new(generator.model().landmarks().clone(), &camera, SolveSettings::default());
            let calibration = restored.load_calibration(&path).unwrap();
            assert_eq!(calibration.identity, solve.calibration().unwrap().identity);
            let offset =
                camera.world_from_camera.translation - generator.camera().world_from_camera.translation;
            for (k, (shape, yaw)) in
                [(Blendshape::JawOpen, 18.0), (Blendshape::MouthSmileL, -22.0)].into_iter().enumerate()
            {
                let frame = face(
                    &generator,
                    Weights::NEUTRAL.with(shape, 0.7),
                    HeadPose::from_degrees(yaw, 9.0, 3.0),
                    99 + k as u64,
                );
                let (a, b) = (solve.solve_single(&frame), restored.solve_single(&frame));
                for (x, y) in a.weights.as_array().iter().zip(b.weights.as_array()) {
                    assert!((x - y).abs() < 1e-5, "{:?} vs {:?}", a.weights, b.weights);
                }
                let angle = a.pose.rotation_gap_rad(&b.pose);
                assert!(angle < 1e-5, "{angle} rad");
                assert!((a.pose.translation + glam::Vec3::from(offset) - b.pose.translation).length() < 1e-5);
            }
        }
    }

    #[test]
    fn a_file_for_another_avatar_version_camera_or_mapper_is_refused_by_name() {
        let generator = bundled();
        let (_, json, path) = calibrated(&generator, "refuse");
        let fingerprint = generator.model().landmarks().fingerprint();
        let seed = "{\"fps\": 30.0, \"frames\": 30, \"interocular_px\": 90.0, \"lead_in_motion_iod\": 0.0, \"neutral\": {}}";
        let cases = [
            (json.replace(&fingerprint, "fnv1a64:0123456789abcdef"), "made for another avatar"),
            (json.replace("\"version\": 1", "\"version\": 2"), "version 2; this yanimoji reads version 1"),
            (json.replace("\"focal_px\": 640.0", "\"focal_px\": 800.0"), "made for another camera"),
            (json.replace("\"format\"", "\"formt\""), "not a solver calibration"),
            (seed.to_owned(), "a seed-mapper calibration"),
            ("{".to_owned(), "not JSON"),
        ];
        for (text, expected) in cases {
            std::fs::write(&path, text).unwrap();
            let mut solve = Solve::new(
                generator.model().landmarks().clone(),
                generator.camera(),
                SolveSettings::default(),
            );
            let error = solve.load_calibration(&path).unwrap_err().to_string();
            assert!(error.starts_with(&path.display().to_string()) && error.contains(expected), "{error}");
            assert!(solve.calibration().is_none());
        }
    }
}
