//! One generated frame as a JSON Lines record:
//! `{"frame", "t", "landmarks": [[x, y]×68], "truth": {seed name: w ×51}, "pose": {"yaw", "pitch",
//! "roll", "translation"}, "identity": {…}, "camera": {…}}`. Numbers are written as the shortest
//! decimal that reads back to the same `f32`, so output is byte-identical across runs.

use glam::{Affine3A, Mat3A, Vec2, Vec3A};
use serde::{Deserialize, Serialize};

use crate::blendshape::Weights;
use crate::camera::Camera;

use super::{FaceSample, Identity};

#[derive(Serialize)]
struct PoseRecord {
    yaw: f32,
    pitch: f32,
    roll: f32,
    translation: [f32; 3],
}

/// A frame's `camera`: intrinsics and the camera-to-world pose as three rows of a 3×4 matrix
/// (rotation | translation). Files written before the pose was recorded lack `world_from_camera`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraRecord {
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// Focal length in pixels.
    pub focal_px: f32,
    /// Principal point in pixels.
    pub principal_px: [f32; 2],
    /// Rows of the camera-to-world matrix `[R | t]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world_from_camera: Option<[[f32; 4]; 3]>,
}

/// Largest image edge a camera record may give.
const MAX_EDGE_PX: u32 = 16_384;

impl CameraRecord {
    /// The record of `camera`.
    #[must_use]
    pub fn from_camera(camera: &Camera) -> Self {
        let m = camera.world_from_camera.matrix3;
        let t = camera.world_from_camera.translation;
        let row = |i: usize| [m.x_axis[i], m.y_axis[i], m.z_axis[i], t[i]];
        Self {
            width_px: camera.width_px,
            height_px: camera.height_px,
            focal_px: camera.focal_px,
            principal_px: camera.principal_px.to_array(),
            world_from_camera: Some([row(0), row(1), row(2)]),
        }
    }

    /// The camera, checked: image edges 1–16384 px, a positive finite focal length, a finite
    /// principal point and a rigid pose (rotation orthonormal within 1e-3, no mirror). A record
    /// without a pose gets `default_pose`.
    ///
    /// # Errors
    /// What is wrong with the record.
    pub fn to_camera(&self, default_pose: Affine3A) -> Result<Camera, String> {
        let (w, h) = (self.width_px, self.height_px);
        if w == 0 || h == 0 || w > MAX_EDGE_PX || h > MAX_EDGE_PX {
            return Err(format!("camera image size {w}x{h}: each edge must be 1 to {MAX_EDGE_PX} pixels"));
        }
        if !(self.focal_px.is_finite() && self.focal_px > 0.0) {
            return Err(format!("camera focal_px {}: must be a positive number", self.focal_px));
        }
        if !self.principal_px.iter().all(|v| v.is_finite()) {
            return Err("camera principal_px: must be finite".to_owned());
        }
        let pose = match self.world_from_camera {
            None => default_pose,
            Some(rows) => {
                if !rows.iter().flatten().all(|v| v.is_finite()) {
                    return Err("camera world_from_camera: must be finite".to_owned());
                }
                let col = |j: usize| Vec3A::new(rows[0][j], rows[1][j], rows[2][j]);
                let rotation = Mat3A::from_cols(col(0), col(1), col(2));
                let off_identity = (rotation.transpose() * rotation - Mat3A::IDENTITY).to_cols_array();
                if off_identity.iter().any(|v| v.abs() > 1e-3) || rotation.determinant() <= 0.0 {
                    return Err("camera world_from_camera: the rotation is not a rigid rotation".to_owned());
                }
                Affine3A { matrix3: rotation, translation: col(3) }
            }
        };
        Ok(Camera::from_intrinsics(self.focal_px, Vec2::from_array(self.principal_px), w, h, pose))
    }
}

#[derive(Serialize)]
struct FrameRecord<'a> {
    frame: usize,
    t: f64,
    landmarks: Vec<[f32; 2]>,
    truth: &'a Weights,
    pose: PoseRecord,
    identity: &'a Identity,
    camera: CameraRecord,
}

/// The record of frame `frame` at time `t_s`, one line with its newline.
#[must_use]
pub fn jsonl_line(frame: usize, t_s: f64, sample: &FaceSample) -> String {
    let pose = &sample.pose;
    let record = FrameRecord {
        frame,
        t: t_s,
        landmarks: sample.landmarks.points().iter().map(|p| [p.x, p.y]).collect(),
        truth: &sample.truth,
        pose: PoseRecord {
            yaw: pose.yaw,
            pitch: pose.pitch,
            roll: pose.roll,
            translation: pose.translation.to_array(),
        },
        identity: &sample.identity,
        camera: CameraRecord::from_camera(&sample.camera),
    };
    // Serialising plain structs of numbers and strings cannot fail.
    let mut line = serde_json::to_string(&record).expect("frame records always serialise");
    line.push('\n');
    line
}

#[cfg(test)]
mod tests {
    use glam::{Affine3A, Vec2};

    use super::*;
    use crate::blendshape::Blendshape;
    use crate::camera::Camera;
    use crate::landmarks::Landmarks;
    use crate::pose::HeadPose;

    #[test]
    fn a_record_has_the_documented_fields_and_reads_back() {
        let points = std::array::from_fn(|i| Vec2::new(i as f32 + 0.5, 2.0 * i as f32));
        let sample = FaceSample {
            landmarks: Landmarks::new(points).unwrap(),
            truth: Weights::NEUTRAL.with(Blendshape::JawOpen, 0.25),
            pose: HeadPose::from_degrees(10.0, -5.0, 2.5),
            camera: Camera::from_intrinsics(640.0, Vec2::new(320.0, 240.0), 640, 480, Affine3A::IDENTITY),
            identity: Identity { face_width: 0.1, ..Identity::NEUTRAL },
        };
        let line = jsonl_line(7, 0.25, &sample);
        assert!(line.ends_with('\n') && !line[..line.len() - 1].contains('\n'));
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["frame"], 7);
        assert_eq!(v["t"], 0.25);
        assert_eq!(v["landmarks"].as_array().unwrap().len(), 68);
        assert_eq!(v["landmarks"][3], serde_json::json!([3.5, 6.0]));
        assert_eq!(v["truth"]["JawOpen"], 0.25);
        assert_eq!(v["truth"].as_object().unwrap().len(), 51);
        assert_eq!(v["pose"]["yaw"], 10.0);
        assert_eq!(v["pose"]["roll"], 2.5);
        assert_eq!(v["identity"]["face_width"].as_f64().unwrap() as f32, 0.1);
        assert!(line.contains("\"face_width\":0.1,"), "f32s print short: {line}");
        let camera: CameraRecord = serde_json::from_value(v["camera"].clone()).unwrap();
        assert_eq!(camera.to_camera(Affine3A::ZERO).unwrap(), sample.camera);
        let back: Weights = serde_json::from_value(v["truth"].clone()).unwrap();
        assert_eq!(back, sample.truth);
    }
}
