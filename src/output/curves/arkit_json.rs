//! ARKit JSON: one document holding every mapped frame with ARKit's blendshape names, for web and
//! game-engine players (three.js, Unity) that key morph targets by `ARFaceAnchor.BlendShapeLocation`.
//!
//! ```json
//! {"format": "yanimoji-arkit", "version": 1, "angleUnit": "radians",
//!  "frames": [{"frame": 0, "t": 0.0,
//!              "blendShapes": {"eyeBlinkLeft": 0.0, …52 in Live Link Face's order…, "tongueOut": 0.0},
//!              "headRotation": {"yaw": 0.0, "pitch": 0.0, "roll": 0.0}}, …]}
//! ```
//!
//! `t` is seconds; `blendShapes` holds all 52 locations (`tongueOut` always 0); `headRotation` is in
//! radians with the signs of [`super::head_radians`]. Our layout: ARKit itself has no file format.

use std::io::{self, Write};

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

use super::{arkit_weight, head_radians, CurveFrame, ARKIT_LOCATIONS};
use crate::Weights;

/// The `format` field's value.
pub const FORMAT: &str = "yanimoji-arkit";

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Document<'a> {
    format: &'static str,
    version: u32,
    angle_unit: &'static str,
    frames: Vec<Frame<'a>>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Frame<'a> {
    frame: u64,
    t: f64,
    blend_shapes: BlendShapes<'a>,
    head_rotation: HeadRotation,
}

#[derive(Serialize)]
struct HeadRotation {
    yaw: f64,
    pitch: f64,
    roll: f64,
}

/// The 52 locations in order (a JSON object keeps the order it is written in).
struct BlendShapes<'a>(&'a Weights);

impl Serialize for BlendShapes<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(ARKIT_LOCATIONS.len()))?;
        for name in ARKIT_LOCATIONS {
            map.serialize_entry(name, &arkit_weight(self.0, name))?;
        }
        map.end()
    }
}

/// Writes `frames` as one ARKit JSON document (pretty-printed, newline-terminated).
///
/// # Errors
/// The writer fails.
pub fn write(out: &mut dyn Write, frames: &[CurveFrame]) -> io::Result<()> {
    let frames = frames
        .iter()
        .map(|f| {
            let [yaw, pitch, roll] = head_radians(&f.pose);
            Frame {
                frame: f.frame,
                t: f.t_s,
                blend_shapes: BlendShapes(&f.weights),
                head_rotation: HeadRotation { yaw, pitch, roll },
            }
        })
        .collect();
    let document = Document { format: FORMAT, version: 1, angle_unit: "radians", frames };
    serde_json::to_writer_pretty(&mut *out, &document)?;
    out.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Blendshape, HeadPose};

    #[test]
    fn a_frame_names_all_52_locations_in_order() {
        let frame = CurveFrame {
            frame: 7,
            t_s: 0.25,
            weights: Weights::NEUTRAL.with(Blendshape::JawOpen, 0.5),
            pose: HeadPose::from_degrees(90.0, 0.0, -45.0),
        };
        let mut bytes = Vec::new();
        write(&mut bytes, &[frame]).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let first = text.find("\"eyeBlinkLeft\"").unwrap();
        assert!(first < text.find("\"jawOpen\"").unwrap() && text.find("\"tongueOut\"").unwrap() > first);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["format"], FORMAT);
        let f = &v["frames"][0];
        assert_eq!(f["frame"], 7);
        assert_eq!(f["blendShapes"].as_object().unwrap().len(), 52);
        assert_eq!(f["blendShapes"]["jawOpen"], 0.5);
        assert!((f["headRotation"]["yaw"].as_f64().unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((f["headRotation"]["roll"].as_f64().unwrap() + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }
}
