//! Mapped weight curves in the layouts avatar tools read: Live Link Face's CSV and an ARKit-named
//! JSON document. Both name the 52 ARKit blendshape locations; the seed's 51 map onto them through
//! [`Blendshape::arkit_name`], and the one ARKit has beyond them (`tongueOut`) is written as 0.

pub mod arkit_json;
pub mod livelink;

use crate::{Blendshape, HeadPose, Weights};

/// One mapped frame: what `yanimoji map` computes per input frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurveFrame {
    /// The input's frame number.
    pub frame: u64,
    /// Time in seconds.
    pub t_s: f64,
    /// The 51 weights.
    pub weights: Weights,
    /// The head pose (degrees, the conventions of [`HeadPose`]).
    pub pose: HeadPose,
}

/// The 52 ARKit blendshape locations (`ARFaceAnchor.BlendShapeLocation` raw values), in the column
/// order of Live Link Face's CSV recordings (the app's header, as the public importers of its takes
/// spell it, e.g. the Blender add-ons built on JimWest/PyLiveLinkFace; its column names are these
/// with the first letter upper-case).
pub const ARKIT_LOCATIONS: [&str; 52] = [
    "eyeBlinkLeft",
    "eyeLookDownLeft",
    "eyeLookInLeft",
    "eyeLookOutLeft",
    "eyeLookUpLeft",
    "eyeSquintLeft",
    "eyeWideLeft",
    "eyeBlinkRight",
    "eyeLookDownRight",
    "eyeLookInRight",
    "eyeLookOutRight",
    "eyeLookUpRight",
    "eyeSquintRight",
    "eyeWideRight",
    "jawForward",
    "jawRight",
    "jawLeft",
    "jawOpen",
    "mouthClose",
    "mouthFunnel",
    "mouthPucker",
    "mouthRight",
    "mouthLeft",
    "mouthSmileLeft",
    "mouthSmileRight",
    "mouthFrownLeft",
    "mouthFrownRight",
    "mouthDimpleLeft",
    "mouthDimpleRight",
    "mouthStretchLeft",
    "mouthStretchRight",
    "mouthRollLower",
    "mouthRollUpper",
    "mouthShrugLower",
    "mouthShrugUpper",
    "mouthPressLeft",
    "mouthPressRight",
    "mouthLowerDownLeft",
    "mouthLowerDownRight",
    "mouthUpperUpLeft",
    "mouthUpperUpRight",
    "browDownLeft",
    "browDownRight",
    "browInnerUp",
    "browOuterUpLeft",
    "browOuterUpRight",
    "cheekPuff",
    "cheekSquintLeft",
    "cheekSquintRight",
    "noseSneerLeft",
    "noseSneerRight",
    "tongueOut",
];

/// The weight `weights` gives the ARKit location `name`: the seed blendshape of that ARKit name,
/// or 0 for a location no seed blendshape maps to (`tongueOut`).
#[must_use]
pub fn arkit_weight(weights: &Weights, name: &str) -> f32 {
    Blendshape::from_name(name).map_or(0.0, |shape| weights[shape])
}

/// Head yaw, pitch and roll in radians, signs unchanged. Our angles are right-handed rotations
/// about +Y, +X and +Z of a head frame with +X the subject's left, +Y up, +Z out of the face:
/// ARKit's face-anchor axes (Apple, "ARFaceAnchor": "the positive x-axis points to the viewer's
/// right, that is, the face's own left"), so the signs carry over as they are.
#[must_use]
pub fn head_radians(pose: &HeadPose) -> [f64; 3] {
    [pose.yaw, pose.pitch, pose.roll].map(|deg| f64::from(deg).to_radians())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifty_one_of_the_52_locations_are_seed_blendshapes_each_once() {
        let mapped: Vec<Blendshape> =
            ARKIT_LOCATIONS.iter().filter_map(|n| Blendshape::from_name(n)).collect();
        assert_eq!(mapped.len(), 51);
        let mut sorted = mapped.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 51, "no seed blendshape twice");
        assert_eq!(Blendshape::from_name("tongueOut"), None);
        let w = Weights::NEUTRAL.with(Blendshape::LipsTogether, 0.25);
        assert_eq!(arkit_weight(&w, "mouthClose"), 0.25);
        assert_eq!(arkit_weight(&w, "tongueOut"), 0.0);
    }
}
