//! `mapper::Seed`: the 2018 YAnimoji rules (§3.5–§3.9) turning one frame's measures into the 51
//! weights and a head pose, against a calibration and a profile.

use super::calibration::Calibration;
use super::features::{measure, Feature, Features};
use super::profile::{Profile, ProfileError, RotationParams};
use super::rel::Ramp;
use super::smooth::{Smoother, Smoothing, SmoothingError};
use super::{Mapper, MapperOutput};
use crate::blendshape::{Blendshape, Weights};
use crate::landmarks::Landmarks;
use crate::pose::HeadPose;

use Blendshape as B;
use Feature as F;

/// Why a seed mapper could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SeedError {
    /// The profile is unusable.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// The smoothing configuration is unusable.
    #[error(transparent)]
    Smoothing(#[from] SmoothingError),
}

/// The seed mapper: the calibration's neutral measures and the profile's ramps, precomputed, plus
/// the smoothing state. Mapping a frame allocates nothing.
#[derive(Clone, Debug)]
pub struct Seed {
    neutral: Features,
    ramps: [Ramp; Blendshape::COUNT],
    bias: f32,
    rotation: RotationParams,
    // Per-eye lid spans (neutral upper + lower lid distance), inverted once (blink/wide/squint).
    inv_eye_span_image_left: f32,
    inv_eye_span_image_right: f32,
    smoother: Smoother,
}

impl Seed {
    /// A mapper for the face calibrated in `calibration`.
    ///
    /// # Errors
    /// Degenerate profile parameters or an invalid smoothing configuration.
    pub fn new(
        profile: &Profile,
        calibration: &Calibration,
        smoothing: &Smoothing,
    ) -> Result<Self, SeedError> {
        // Held and bound outputs never read their ramp; the placeholder is never applied.
        let placeholder = super::rel::RelParams::linear(0.0, 1.0).ramp().expect("valid");
        let mut ramps = [placeholder; Blendshape::COUNT];
        for (shape, params) in profile.rules() {
            ramps[shape.index()] = params.ramp().map_err(|source| ProfileError::Rel { shape, source })?;
        }
        let n = &calibration.neutral;
        let span = |up: F, low: F| 1.0 / (n[up] + n[low]).max(1e-6);
        Ok(Self {
            neutral: *n,
            ramps,
            bias: profile.bias,
            rotation: profile.rotation,
            inv_eye_span_image_left: span(F::UpperLidImageLeft, F::LowerLidImageLeft),
            inv_eye_span_image_right: span(F::UpperLidImageRight, F::LowerLidImageRight),
            smoother: Smoother::new(smoothing)?,
        })
    }

    /// Maps already measured (and smoothed) features; pure.
    #[must_use]
    pub fn map_features(&self, f: &Features) -> MapperOutput {
        let n = &self.neutral;
        let r = |b: Blendshape| &self.ramps[b.index()];
        let mut w = Weights::NEUTRAL;

        // §3.6 eq. 19–22: smile from one half of the mouth widening against its canthus. The seed's
        // `mouth_left_width` is image-left (corner 48), i.e. the subject's RIGHT: MouthSmile_R.
        let smile_r = r(B::MouthSmileR).rel(f[F::MouthWidthRatioImageLeft], n[F::MouthWidthRatioImageLeft]);
        let smile_l = r(B::MouthSmileL).rel(f[F::MouthWidthRatioImageRight], n[F::MouthWidthRatioImageRight]);
        // §3.6 eq. 23–24 and the exclusion: frown (the corner dropping below the mouth middle) is
        // only valid where no smile is detected, per side.
        let frown_r = r(B::MouthFrownR).delta(f[F::CornerDropImageLeft], n[F::CornerDropImageLeft]);
        let frown_l = r(B::MouthFrownL).delta(f[F::CornerDropImageRight], n[F::CornerDropImageRight]);
        w[B::MouthSmileR] = smile_r;
        w[B::MouthSmileL] = smile_l;
        w[B::MouthFrownR] = if smile_r > 0.0 { 0.0 } else { frown_r };
        w[B::MouthFrownL] = if smile_l > 0.0 { 0.0 } else { frown_l };

        // §3.7: funnel = the mouth–canthus ratio (eq. 18) shrinking against its initial value, i.e.
        // rel(initial, current); jaw opening = eq. 25's mouth height over face length, against its
        // (near-zero) neutral, hence a difference.
        w[B::LipsFunnel] = r(B::LipsFunnel).rel(n[F::MouthCanthusRatio], f[F::MouthCanthusRatio]);
        w[B::JawOpen] = r(B::JawOpen).delta(f[F::MouthAbsolutePercent], n[F::MouthAbsolutePercent]);

        // §3.8: brow height over nose length against neutral; up = rel(current, initial). BrowsD
        // (seed silent) is the same measure going down, rel(initial, current). Image-left brow
        // 17–21 is the subject's right.
        w[B::BrowsUR] = r(B::BrowsUR).rel(f[F::BrowHeightImageLeft], n[F::BrowHeightImageLeft]);
        w[B::BrowsUL] = r(B::BrowsUL).rel(f[F::BrowHeightImageRight], n[F::BrowHeightImageRight]);
        w[B::BrowsDR] = r(B::BrowsDR).rel(n[F::BrowHeightImageLeft], f[F::BrowHeightImageLeft]);
        w[B::BrowsDL] = r(B::BrowsDL).rel(n[F::BrowHeightImageRight], f[F::BrowHeightImageRight]);

        // Seed silent — eyes: the fraction of the neutral lid opening (upper + lower) the upper lid
        // has closed (blink) or opened (wide), and the lower lid has risen (squint). Eye 36–41 is
        // the subject's right.
        let lids = |up: F, low: F, inv_span: f32| {
            ((n[up] - f[up]) * inv_span, (f[up] - n[up]) * inv_span, (n[low] - f[low]) * inv_span)
        };
        let (close, open, rise) =
            lids(F::UpperLidImageLeft, F::LowerLidImageLeft, self.inv_eye_span_image_left);
        w[B::EyeBlinkR] = r(B::EyeBlinkR).apply(close);
        w[B::EyeOpenR] = r(B::EyeOpenR).apply(open);
        w[B::EyeSquintR] = r(B::EyeSquintR).apply(rise);
        let (close, open, rise) =
            lids(F::UpperLidImageRight, F::LowerLidImageRight, self.inv_eye_span_image_right);
        w[B::EyeBlinkL] = r(B::EyeBlinkL).apply(close);
        w[B::EyeOpenL] = r(B::EyeOpenL).apply(open);
        w[B::EyeSquintL] = r(B::EyeSquintL).apply(rise);

        // Seed silent — jaw and mouth sideways: chin 8 and the corner midpoint across the face from
        // the nasion, in canthus distances. Image-right (+) is the subject's left.
        let chin = f[F::ChinShift] - n[F::ChinShift];
        let mouth = f[F::MouthShift] - n[F::MouthShift];
        w[B::JawLeft] = r(B::JawLeft).apply(chin);
        w[B::JawRight] = r(B::JawRight).apply(-chin);
        // The mouth follows the jaw; only its shift beyond the chin's is MouthLeft/Right.
        w[B::MouthLeft] = r(B::MouthLeft).apply(mouth - chin.max(0.0));
        w[B::MouthRight] = r(B::MouthRight).apply(-mouth + chin.min(0.0));
        // Seed silent — lips together: the chin dropped (nose base 33 to chin 8) more than the inner
        // lips parted, both in canthus distances.
        let gap_growth = f[F::InnerLipGap] - n[F::InnerLipGap];
        w[B::LipsTogether] = r(B::LipsTogether).apply((f[F::ChinDrop] - n[F::ChinDrop]) - gap_growth);
        // Seed silent — lips: upper lip (50 / 52) rising towards the nostril wing (31 / 35), lower lip
        // (58 / 56) dropping towards the chin, lip thickness 51–62 / 57–66 rolling in.
        w[B::LipsUpperUpR] =
            r(B::LipsUpperUpR).rel(n[F::UpperLipHeightImageLeft], f[F::UpperLipHeightImageLeft]);
        w[B::LipsUpperUpL] =
            r(B::LipsUpperUpL).rel(n[F::UpperLipHeightImageRight], f[F::UpperLipHeightImageRight]);
        w[B::LipsLowerDownR] =
            r(B::LipsLowerDownR).rel(n[F::LowerLipHeightImageLeft], f[F::LowerLipHeightImageLeft]);
        w[B::LipsLowerDownL] =
            r(B::LipsLowerDownL).rel(n[F::LowerLipHeightImageRight], f[F::LowerLipHeightImageRight]);
        w[B::LipsUpperClose] = r(B::LipsUpperClose).rel(n[F::UpperLipThickness], f[F::UpperLipThickness]);
        w[B::LipsLowerClose] = r(B::LipsLowerClose).rel(n[F::LowerLipThickness], f[F::LowerLipThickness]);
        // Seed silent — sneer: the nostril wing rising towards the inner eye corner (31–39 / 35–42).
        w[B::SneerR] = r(B::SneerR).rel(n[F::NostrilEyeImageLeft], f[F::NostrilEyeImageLeft]);
        w[B::SneerL] = r(B::SneerL).rel(n[F::NostrilEyeImageRight], f[F::NostrilEyeImageRight]);

        // §4 eq. 33: g(x) = f(x|θ) + C on every rule output, kept in [0, 1]; held outputs stay 0.
        if self.bias != 0.0 {
            for shape in Blendshape::ALL {
                if super::profile::role(shape) == super::profile::Role::Rule {
                    w[shape] = (w[shape] + self.bias).clamp(0.0, 1.0);
                }
            }
        }
        // §3.9 bindings, after the bias so that they hold exactly.
        w[B::BrowsUC] = 0.8 * (w[B::BrowsUL] + w[B::BrowsUR]) / 2.0;
        w[B::LipsPucker] = w[B::LipsFunnel] / 2.0;
        w[B::EyeUpL] = w[B::EyeOpenL];
        w[B::EyeUpR] = w[B::EyeOpenR];

        MapperOutput { weights: w, pose: self.pose(f) }
    }

    /// §3.5 eq. 14–16: the rotation ratios against their neutral values, turned into angles by the
    /// profile's gains, scaled into [0, 1] over `range_deg` and mapped back to degrees.
    fn pose(&self, f: &Features) -> HeadPose {
        let n = &self.neutral;
        let rot = &self.rotation;
        let half = 0.5 * rot.range_deg;
        let scaled = |deg: f32| {
            let unit = (0.5 + deg / rot.range_deg).clamp(0.0, 1.0);
            let deg = (unit - 0.5) * rot.range_deg;
            if deg.is_finite() {
                deg.clamp(-half, half)
            } else {
                0.0
            }
        };
        // eq. 14: a face tipping down (pitch > 0) lengthens the projected nose against the face.
        let pitch =
            (rot.pitch_gain * (f[F::VerticalRotation] / n[F::VerticalRotation] - 1.0)).atan().to_degrees();
        // eq. 16: the nose tip moving image-right (yaw > 0 by the README convention).
        let yaw = (rot.yaw_gain * (f[F::HorizontalRotation] - n[F::HorizontalRotation])).atan().to_degrees();
        // eq. 15: counter-clockwise on screen is positive roll.
        let roll = (f[F::FrontRotationRad] - n[F::FrontRotationRad]).to_degrees();
        HeadPose::from_degrees(scaled(yaw), scaled(pitch), scaled(roll))
    }
}

impl Mapper for Seed {
    fn map(&mut self, t_s: f64, landmarks: &Landmarks) -> MapperOutput {
        let mut f = measure(landmarks);
        self.smoother.apply(t_s, &mut f);
        self.map_features(&f)
    }

    fn reset(&mut self) {
        self.smoother.reset();
    }
}
