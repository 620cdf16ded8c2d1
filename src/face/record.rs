//! One generated frame as a JSON Lines record:
//! `{"frame", "t", "landmarks": [[x, y]×68], "truth": {seed name: w ×51}, "pose": {"yaw", "pitch",
//! "roll", "translation"}, "identity": {…}, "camera": {…}}`. Numbers are written as the shortest
//! decimal that reads back to the same `f32`, so output is byte-identical across runs.

use serde::Serialize;

use crate::blendshape::Weights;
pub use crate::camera::CameraRecord;

use super::{FaceSample, Identity};

#[derive(Serialize)]
struct PoseRecord {
    yaw: f32,
    pitch: f32,
    roll: f32,
    translation: [f32; 3],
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
