//! The measures the seed reads off one frame of 68 landmarks (§3.4–§3.8): named points, head
//! rotation ratios, canthi, mouth–canthus ratios, corner angles, lid, brow and lip distances.
//!
//! Every measure is a ratio of image distances, so it does not depend on the face's size in
//! pixels. Image-left / image-right in a name are sides of the image: image-left is the
//! subject's RIGHT (`docs/faces.md` §1).

use std::ops::{Index, IndexMut};

use glam::Vec2;

use crate::landmarks::{Group, Landmarks};

/// The seed's guard against division by zero (§3.6 eq. 20, `+ 1e-7`).
const EPSILON: f32 = 1e-7;

macro_rules! features {
    ($($variant:ident = $name:literal,)*) => {
        /// One measure of a frame; see [`measure`] for how each is computed.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Feature { $(#[doc = $name] $variant,)* }

        impl Feature {
            /// All measures, in storage order.
            pub const ALL: [Feature; FEATURE_COUNT] = [$(Feature::$variant,)*];
            const NAMES: [&'static str; FEATURE_COUNT] = [$($name,)*];
        }
    };
}

/// Number of measures per frame.
pub const FEATURE_COUNT: usize = 44;

features! {
    VerticalRotation = "vertical_rotation",
    FrontRotationRad = "front_rotation_rad",
    HorizontalRotation = "horizontal_rotation",
    MouthCanthusRatio = "mouth_canthus_ratio",
    MouthWidthRatioImageLeft = "mouth_width_ratio_image_left",
    MouthWidthRatioImageRight = "mouth_width_ratio_image_right",
    CornerDropImageLeft = "corner_drop_image_left",
    CornerDropImageRight = "corner_drop_image_right",
    MouthAbsolutePercent = "mouth_absolute_percent",
    BrowHeightImageLeft = "brow_height_image_left",
    BrowHeightImageRight = "brow_height_image_right",
    UpperLidImageLeft = "upper_lid_image_left",
    UpperLidImageRight = "upper_lid_image_right",
    LowerLidImageLeft = "lower_lid_image_left",
    LowerLidImageRight = "lower_lid_image_right",
    ChinDrop = "chin_drop",
    InnerLipGap = "inner_lip_gap",
    ChinShift = "chin_shift",
    MouthShift = "mouth_shift",
    UpperLipHeightImageLeft = "upper_lip_height_image_left",
    UpperLipHeightImageRight = "upper_lip_height_image_right",
    LowerLipHeightImageLeft = "lower_lip_height_image_left",
    LowerLipHeightImageRight = "lower_lip_height_image_right",
    UpperLipThickness = "upper_lip_thickness",
    LowerLipThickness = "lower_lip_thickness",
    NostrilEyeImageLeft = "nostril_eye_image_left",
    NostrilEyeImageRight = "nostril_eye_image_right",
    CornerAcrossImageLeft = "corner_across_image_left",
    CornerAcrossImageRight = "corner_across_image_right",
    LipSideAcrossImageLeft = "lip_side_across_image_left",
    LipSideAcrossImageRight = "lip_side_across_image_right",
    CornerRiseImageLeft = "corner_rise_image_left",
    CornerRiseImageRight = "corner_rise_image_right",
    ChinDown = "chin_down",
    LowerLipDownImageLeft = "lower_lip_down_image_left",
    LowerLipDownImageRight = "lower_lip_down_image_right",
    InnerLipGapSigned = "inner_lip_gap_signed",
    JawWidth = "jaw_width",
    UpperLipRiseImageLeft = "upper_lip_rise_image_left",
    UpperLipRiseImageRight = "upper_lip_rise_image_right",
    InnerBrowRiseImageLeft = "inner_brow_rise_image_left",
    InnerBrowRiseImageRight = "inner_brow_rise_image_right",
    ChinBelowLowerLip = "chin_below_lower_lip",
    UpperLipDown = "upper_lip_down",
}

/// The measures our extension rules added (`Seed::rule_inputs`); a calibration file saved before
/// them lacks them and gets them from its neutral points.
pub const EXTENSION_FEATURES: [Feature; 17] = [
    Feature::CornerAcrossImageLeft,
    Feature::CornerAcrossImageRight,
    Feature::LipSideAcrossImageLeft,
    Feature::LipSideAcrossImageRight,
    Feature::CornerRiseImageLeft,
    Feature::CornerRiseImageRight,
    Feature::ChinDown,
    Feature::LowerLipDownImageLeft,
    Feature::LowerLipDownImageRight,
    Feature::InnerLipGapSigned,
    Feature::JawWidth,
    Feature::UpperLipRiseImageLeft,
    Feature::UpperLipRiseImageRight,
    Feature::InnerBrowRiseImageLeft,
    Feature::InnerBrowRiseImageRight,
    Feature::ChinBelowLowerLip,
    Feature::UpperLipDown,
];

impl Feature {
    /// The snake_case name used in calibration files.
    #[must_use]
    pub const fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Looks a name up.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }
}

/// One value per [`Feature`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Features(pub [f32; FEATURE_COUNT]);

impl Features {
    /// All zero.
    pub const ZERO: Features = Features([0.0; FEATURE_COUNT]);
}

impl Index<Feature> for Features {
    type Output = f32;
    #[inline]
    fn index(&self, f: Feature) -> &f32 {
        &self.0[f as usize]
    }
}

impl IndexMut<Feature> for Features {
    #[inline]
    fn index_mut(&mut self, f: Feature) -> &mut f32 {
        &mut self.0[f as usize]
    }
}

/// The named points of seed §3.4 (eq. 3–13), read through `face_recognition`'s groups.
#[derive(Clone, Copy, Debug)]
pub struct NamedPoints {
    /// eq. 3, `chin[1]` = point 1 (image-left jaw).
    pub leftchin: Vec2,
    /// eq. 4, `chin[15]` = point 15 (image-right jaw).
    pub rightchin: Vec2,
    /// eq. 5, `chin[8]` = point 8 (chin tip).
    pub jaw: Vec2,
    /// eq. 6 and eq. 10, `nose_bridge[0]` = point 27 (nasion); the seed calls it both
    /// `forehead` and `nose_root`.
    pub forehead: Vec2,
    /// eq. 7, `nose_bridge[3]` = point 30 (nose tip).
    pub nosetip: Vec2,
    /// eq. 8 and eq. 12, `top_lip[9]` = point 62 (inner upper-lip centre).
    pub uplip: Vec2,
    /// eq. 9 and eq. 13, `bottom_lip[9]` = point 66 (inner lower-lip centre).
    pub downlip: Vec2,
    /// eq. 11, `nose_tip[2]` = point 33 (centre of the nose base, not the tip).
    pub nose_tip_center: Vec2,
}

impl NamedPoints {
    /// Seed §3.4 eq. 3–13.
    #[must_use]
    pub fn of(lm: &Landmarks) -> Self {
        Self {
            leftchin: lm.named(Group::Chin, 1),
            rightchin: lm.named(Group::Chin, 15),
            jaw: lm.named(Group::Chin, 8),
            forehead: lm.named(Group::NoseBridge, 0),
            nosetip: lm.named(Group::NoseBridge, 3),
            uplip: lm.named(Group::TopLip, 9),
            downlip: lm.named(Group::BottomLip, 9),
            nose_tip_center: lm.named(Group::NoseTip, 2),
        }
    }
}

/// Seed §3.5 before eq. 17: the canthus point halfway between an eye's outer corner and the
/// nearest face boundary (jaw-line end 0 or 16, at eye height), which moves less under yaw than
/// the eye corner itself. Returns (image-left, image-right).
#[must_use]
pub fn canthi(lm: &Landmarks) -> (Vec2, Vec2) {
    ((lm.point(36) + lm.point(0)) * 0.5, (lm.point(45) + lm.point(16)) * 0.5)
}

/// The frame's face axes from the canthus line (eq. 17): "across" and its normal "down".
fn face_axes(lm: &Landmarks) -> (Vec2, Vec2, f32) {
    let (left_canthus, right_canthus) = canthi(lm);
    let canthus_axis = right_canthus - left_canthus;
    let canthus_distance = canthus_axis.length() + EPSILON;
    let across = canthus_axis / canthus_distance;
    (across, Vec2::new(-across.y, across.x), canthus_distance)
}

/// Seed §3.5 eq. 14–16 and the mouth height and face length eq. 14 uses:
/// (vertical, front in radians, horizontal, mouth height, face length).
fn rotation(n: &NamedPoints, down: Vec2) -> (f32, f32, f32, f32, f32) {
    // §3.5 eq. 14: nose length against face length less the mouth opening. The opening ‖uplip −
    // downlip‖ is taken along the face's vertical: a jaw moved sideways slides 66 across under 62,
    // and the Euclidean distance would read that as opening (measured on the generator's jaw_left:
    // 12 px across, 0 px down, JawOpen 0.2).
    let mouth_height = (n.downlip - n.uplip).dot(down).max(0.0);
    let face_length = n.jaw.distance(n.forehead) - mouth_height + EPSILON;
    let vertical = n.nosetip.distance(n.forehead) / face_length;
    // §3.5 eq. 15: the angle of the chin line 1→15, y negated because image y points down, so a
    // counter-clockwise tilt on screen is positive (README convention for roll).
    let chin_axis = n.rightchin - n.leftchin;
    let front = (-chin_axis.y).atan2(chin_axis.x);
    // §3.5 eq. 16: nose-tip offset from the chin line's centre over its width; measured along the
    // chin line instead of raw x so that roll does not leak into yaw (identical when roll = 0).
    let chin_width = chin_axis.length() + EPSILON;
    let chin_centre = (n.leftchin + n.rightchin) * 0.5;
    let horizontal = (n.nosetip - chin_centre).dot(chin_axis) / (chin_width * chin_width);
    (vertical, front, horizontal, mouth_height, face_length)
}

/// Only the head-rotation measures of eq. 14–16 (the rest of `f` left 0): what the seed's pose needs.
#[must_use]
pub fn measure_rotation(lm: &Landmarks) -> Features {
    let (_, down, _) = face_axes(lm);
    let (vertical, front, horizontal, _, _) = rotation(&NamedPoints::of(lm), down);
    let mut f = Features::ZERO;
    f[Feature::VerticalRotation] = vertical;
    f[Feature::FrontRotationRad] = front;
    f[Feature::HorizontalRotation] = horizontal;
    f
}

/// Measures one frame. Each line cites the seed; measures the seed is silent on say so.
#[must_use]
pub fn measure(lm: &Landmarks) -> Features {
    let p = |i: usize| lm.point(i);
    let n = NamedPoints::of(lm);
    let mut f = Features::ZERO;

    // eq. 17: the canthus line is the face's horizontal axis; its normal is "down" (image y down).
    let (left_canthus, right_canthus) = canthi(lm);
    let (across, down, canthus_distance) = face_axes(lm);
    let per_canthus = 1.0 / canthus_distance;

    let (vertical, front, horizontal, mouth_height, face_length) = rotation(&n, down);
    f[Feature::VerticalRotation] = vertical;
    f[Feature::FrontRotationRad] = front;
    f[Feature::HorizontalRotation] = horizontal;

    // eq. 18: mouth width (corners 48–54) over the canthus distance.
    f[Feature::MouthCanthusRatio] = p(48).distance(p(54)) * per_canthus;
    // §3.6 eq. 19–20: one half of the mouth (corner to the middle of the inner-lip centres 62/66,
    // across the face) over that side's canthus-to-nose-root distance. Measured across the face so
    // that the lower lip dropping with the jaw does not widen the "half-width".
    let mouth_middle = (n.uplip + n.downlip) * 0.5;
    let half_width = |corner: Vec2| (corner - mouth_middle).dot(across).abs();
    f[Feature::MouthWidthRatioImageLeft] = half_width(p(48)) / (left_canthus.distance(n.forehead) + EPSILON);
    f[Feature::MouthWidthRatioImageRight] =
        half_width(p(54)) / (right_canthus.distance(n.forehead) + EPSILON);
    // §3.6 eq. 23–24: the angle of the corner→mouth-middle vector V "from the horizontal line",
    // the face's horizontal (the canthus line), with the sign eq. 24's square root drops: positive
    // when V points up, i.e. the corner has dropped (frown). Against the face's horizontal, not the
    // corner-to-corner line: that line tilts when the other corner moves, and both corners then read
    // the same angle, so the sides could not be told apart.
    let corner_drop = |corner: Vec2| {
        let v = mouth_middle - corner;
        let cos = (v.dot(across) / (v.length() + EPSILON)).abs().min(1.0);
        let sin = (1.0 - cos * cos).sqrt();
        if v.dot(down) < 0.0 {
            sin
        } else {
            -sin
        }
    };
    f[Feature::CornerDropImageLeft] = corner_drop(p(48));
    f[Feature::CornerDropImageRight] = corner_drop(p(54));
    // §3.7 eq. 25: inner-lip gap 62–66 over the face length (eq. 14's denominator).
    f[Feature::MouthAbsolutePercent] = mouth_height / face_length;

    // §3.8: brow centroid to lower-lid centroid (lower lid = corners and the two lower points),
    // over the nose length 27–30.
    let nose_length = n.forehead.distance(n.nosetip) + EPSILON;
    let centroid = |idx: &[usize]| idx.iter().map(|&i| p(i)).sum::<Vec2>() / idx.len() as f32;
    f[Feature::BrowHeightImageLeft] =
        centroid(&[17, 18, 19, 20, 21]).distance(centroid(&[36, 39, 40, 41])) / nose_length;
    f[Feature::BrowHeightImageRight] =
        centroid(&[22, 23, 24, 25, 26]).distance(centroid(&[42, 45, 46, 47])) / nose_length;

    // Seed silent (blink, wide, squint): each lid's distance from the eye's corner midpoint along
    // the face's vertical, over the eye width, so closing and opening are measured per lid.
    let lids = |outer: usize, inner: usize, upper: [usize; 2], lower: [usize; 2]| {
        let mid = (p(outer) + p(inner)) * 0.5;
        let width = p(outer).distance(p(inner)) + EPSILON;
        let up = -((p(upper[0]) + p(upper[1])) * 0.5 - mid).dot(down) / width;
        let low = ((p(lower[0]) + p(lower[1])) * 0.5 - mid).dot(down) / width;
        (up, low)
    };
    let (up, low) = lids(36, 39, [37, 38], [40, 41]);
    f[Feature::UpperLidImageLeft] = up;
    f[Feature::LowerLidImageLeft] = low;
    let (up, low) = lids(45, 42, [43, 44], [46, 47]);
    f[Feature::UpperLidImageRight] = up;
    f[Feature::LowerLidImageRight] = low;

    // Seed silent: jaw and lip measures, all over the canthus distance (the seed's own reference).
    f[Feature::ChinDrop] = n.nose_tip_center.distance(n.jaw) * per_canthus;
    f[Feature::InnerLipGap] = mouth_height * per_canthus;
    f[Feature::ChinShift] = (n.jaw - n.forehead).dot(across) * per_canthus;
    // The outer-lip centres 51/57, not the corners, so that a one-sided smile is not a shift.
    f[Feature::MouthShift] = ((p(51) + p(57)) * 0.5 - n.forehead).dot(across) * per_canthus;
    f[Feature::UpperLipHeightImageLeft] = (p(50) - p(31)).dot(down) * per_canthus;
    f[Feature::UpperLipHeightImageRight] = (p(52) - p(35)).dot(down) * per_canthus;
    f[Feature::LowerLipHeightImageLeft] = (n.jaw - p(58)).dot(down) * per_canthus;
    f[Feature::LowerLipHeightImageRight] = (n.jaw - p(56)).dot(down) * per_canthus;
    f[Feature::UpperLipThickness] = p(51).distance(n.uplip) * per_canthus;
    f[Feature::LowerLipThickness] = p(57).distance(n.downlip) * per_canthus;
    f[Feature::NostrilEyeImageLeft] = p(31).distance(p(39)) * per_canthus;
    f[Feature::NostrilEyeImageRight] = p(35).distance(p(42)) * per_canthus;

    // Our extensions' measures (not the seed's), in canthus distances along the face's axes:
    // positions across from the nasion 27 (image-right +), heights down from the nose base 33.
    let across_of = |q: Vec2| (q - n.forehead).dot(across) * per_canthus;
    let down_of = |q: Vec2| (q - n.nose_tip_center).dot(down) * per_canthus;
    f[Feature::CornerAcrossImageLeft] = across_of(p(48));
    f[Feature::CornerAcrossImageRight] = across_of(p(54));
    f[Feature::LipSideAcrossImageLeft] = across_of((p(49) + p(59)) * 0.5);
    f[Feature::LipSideAcrossImageRight] = across_of((p(53) + p(55)) * 0.5);
    // The corner's height above the middle of the inner-lip centres (which an opening jaw moves
    // with it), so a jaw opening is no rise.
    f[Feature::CornerRiseImageLeft] = (mouth_middle - p(48)).dot(down) * per_canthus;
    f[Feature::CornerRiseImageRight] = (mouth_middle - p(54)).dot(down) * per_canthus;
    f[Feature::ChinDown] = down_of(n.jaw);
    f[Feature::LowerLipDownImageLeft] = down_of(p(58));
    f[Feature::LowerLipDownImageRight] = down_of(p(56));
    f[Feature::InnerLipGapSigned] = (n.downlip - n.uplip).dot(down) * per_canthus;
    f[Feature::JawWidth] = ((p(12) - p(4)) + (p(11) - p(5))).dot(across) * per_canthus;
    f[Feature::UpperLipRiseImageLeft] = -down_of(p(50));
    f[Feature::UpperLipRiseImageRight] = -down_of(p(52));
    // The inner brow end above the inner eye corner.
    f[Feature::InnerBrowRiseImageLeft] = (p(39) - p(21)).dot(down) * per_canthus;
    f[Feature::InnerBrowRiseImageRight] = (p(42) - p(22)).dot(down) * per_canthus;
    f[Feature::ChinBelowLowerLip] = (n.jaw - p(57)).dot(down) * per_canthus;
    f[Feature::UpperLipDown] = down_of(p(51));
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_round_trip() {
        for (i, f) in Feature::ALL.iter().enumerate() {
            assert_eq!(*f as usize, i);
            assert_eq!(Feature::from_name(f.name()), Some(*f));
        }
        let mut names: Vec<_> = Feature::ALL.iter().map(|f| f.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), FEATURE_COUNT);
    }
}
