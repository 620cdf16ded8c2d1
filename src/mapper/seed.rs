//! `mapper::Seed`: the 2018 YAnimoji rules (§3.5–§3.9) turning one frame's measures into the 51
//! weights and a head pose, against a calibration and a profile.

use glam::Vec2;

use super::calibration::Calibration;
use super::features::{measure, measure_rotation, Feature, Features};
use super::frontal::{self, NeutralFace};
use super::profile::{Profile, ProfileError, RotationParams, ALL_RULES, EXTENSION_OUTPUTS, REDEFINED};
use super::rel::Ramp;
use super::seed_extensions::extension_inputs;
pub use super::seed_extensions::{
    JAW_WIDTH_PER_CHIN, LIP_GAP_PER_CHIN, PUCKER_PER_OPENING, PUFF_SIDE_GAIN, STRETCH_PER_PUFF,
    STRETCH_RISE_SHARE,
};
use super::smooth::{Smoother, Smoothing, SmoothingError};
use super::{Mapper, MapperOutput};
use crate::blendshape::{Blendshape, Weights};
use crate::landmarks::{Landmarks, COUNT};
use crate::pose::HeadPose;

use Blendshape as B;
use Feature as F;

/// §3.7 funnel, our combination of eq. 25 with eq. 18 (see [`Seed::rule_inputs`]): the narrowing
/// (relative, of the mouth–canthus ratio) that an opening of the jaw itself brings per unit of
/// opening (eq. 25). Measured on the fit set's identities (seed 2018, frontal sweeps): jaw opening
/// 0.04 median, 0.08 at the 90th percentile; funnel 0.40–0.51; pucker opens nothing.
pub const JAW_NARROWING: f32 = 0.1;

/// §3.7 funnel: how much opening one unit of the mouth's own narrowing (beyond
/// [`JAW_NARROWING`]) vouches for. A funnel's own narrowing is 0.3–0.4 of its opening, so 3 lets
/// its whole opening through.
pub const FUNNEL_WIDTH_GAIN: f32 = 3.0;

/// §3.6 smile, our extension (off with `--seed-strict`): how much mouth widening (eq. 19–22's
/// relative half-width growth) one unit of corner rise (the sine of eq. 23–24's corner angle
/// turning upwards) vouches for. The avatar's smile moves the corner 0.084 interocular distances
/// up and 0.043 out (rise 0.27, widening 0.17), its lip stretch 0.091 out and 0.022 *down*, its
/// puff 0.074 out and 0.016 down: width alone reads the stretch as twice a smile. 2 lets a smile
/// whose corner rises half as much as it widens through whole and stops one whose corner drops.
pub const SMILE_RISE_GAIN: f32 = 2.0;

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

/// Which seed: the write-up's rules with our pose compensation, or the algorithm exactly as
/// written (`--seed-strict`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeedVariant {
    /// Landmarks compensated for the estimated head pose before measuring (our extension).
    #[default]
    PoseCompensated,
    /// The algorithm exactly as written: no compensation, the rules to the letter.
    Strict,
}

impl SeedVariant {
    /// `Strict` when `strict`, as the `--seed-strict` flag reads.
    #[must_use]
    pub fn strict_if(strict: bool) -> Self {
        if strict {
            SeedVariant::Strict
        } else {
            SeedVariant::PoseCompensated
        }
    }
}

/// The seed mapper: the calibration's neutral measures and the profile's ramps, precomputed, plus
/// the smoothing state. Mapping a frame allocates nothing.
/// # Example
/// Calibrate on a second of neutral frames, then map:
/// ```
/// use yanimoji::{Blendshape, Calibration, FaceParams, Generator, Mapper, Profile, Seed, Smoothing, Weights};
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let generator = Generator::from_avatar(&avatar)?;
/// let neutral = generator.generate(&FaceParams::default())?.landmarks;
/// let lead_in: Vec<_> = (0..30).map(|k| (k as f64 / 30.0, neutral)).collect();
/// let calibration = Calibration::from_lead_in(lead_in.iter().map(|(t, l)| (*t, l)))?.calibration;
/// let mut seed = Seed::new(&Profile::fitted(), &calibration, &Smoothing::None)?;
/// let open = FaceParams { weights: Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0), ..FaceParams::default() };
/// let out = seed.map(1.0, &generator.generate(&open)?.landmarks);
/// assert!(out.weights[Blendshape::JawOpen] > 0.5);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Seed {
    neutral: Features,
    ramps: [Ramp; Blendshape::COUNT],
    bias: f32,
    rotation: RotationParams,
    // Per-eye lid spans (neutral upper + lower lid distance), inverted once (blink/wide/squint).
    inv_eye_span_image_left: f32,
    inv_eye_span_image_right: f32,
    // Pose compensation (our extension, `frontal`); `None` for the seed as written.
    frontal: Option<NeutralFace>,
    // The seed's rules as written (`--seed-strict`): no smile gate, no extension rules.
    strict_rules: bool,
    // The ramps of the seed's own measure for the rules our extension redefines (used strict).
    strict_ramps: [Ramp; 3],
    last_rotation: Option<HeadPose>,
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
            frontal: calibration.points.as_ref().filter(|p| p.len() == COUNT).map(|points| {
                let points: [Vec2; COUNT] = std::array::from_fn(|i| Vec2::from(points[i]));
                NeutralFace::new(&points, &profile.frontal)
            }),
            strict_rules: false,
            strict_ramps: {
                let ramp = |b: Blendshape| {
                    let params = profile.strict_params(b).expect("a seed rule");
                    params.ramp().map_err(|source| ProfileError::Rel { shape: b, source })
                };
                [ramp(REDEFINED[0])?, ramp(REDEFINED[1])?, ramp(REDEFINED[2])?]
            },
            last_rotation: None,
            smoother: Smoother::new(smoothing)?,
        })
    }

    /// The seed exactly as written: no pose compensation (`--seed-strict`).
    #[must_use]
    pub fn strict(mut self) -> Self {
        self.frontal = None;
        self.strict_rules = true;
        for (b, ramp) in REDEFINED.iter().zip(self.strict_ramps) {
            self.ramps[b.index()] = ramp;
        }
        self
    }

    /// This mapper as `variant` says ([`Seed::strict`] for [`SeedVariant::Strict`]).
    #[must_use]
    pub fn with_variant(self, variant: SeedVariant) -> Self {
        match variant {
            SeedVariant::PoseCompensated => self,
            SeedVariant::Strict => self.strict(),
        }
    }

    /// Whether frames are turned back to frontal before measuring: not [`Seed::strict`], and the
    /// calibration has its neutral points (files written before they were saved do not).
    #[must_use]
    pub fn compensates_pose(&self) -> bool {
        self.frontal.is_some()
    }

    /// Measures one frame (unsmoothed). With pose compensation the head rotation ratios are the
    /// frame's own and every other measure is read off the frame turned back to frontal; the rigid
    /// fit starts from eq. 14–16's pose.
    #[must_use]
    pub fn measure(&self, lm: &Landmarks) -> Features {
        self.measure_from(lm, None).0
    }

    /// [`Seed::measure`], the rigid fit starting from `start` when given (the last frame's), and
    /// the rotation it found.
    fn measure_from(&self, lm: &Landmarks, start: Option<HeadPose>) -> (Features, Option<HeadPose>) {
        let Some(face) = &self.frontal else { return (measure(lm), None) };
        let raw = measure_rotation(lm);
        let fit = frontal::fit_rigid(lm, face, &start.unwrap_or_else(|| self.pose(&raw)));
        let Some(frontal) = frontal::frontalise(lm, face, &fit) else { return (measure(lm), None) };
        let mut f = measure(&frontal);
        for k in [F::VerticalRotation, F::FrontRotationRad, F::HorizontalRotation] {
            f[k] = raw[k];
        }
        (f, Some(fit.pose))
    }

    /// Maps already measured (and smoothed) features; pure.
    #[must_use]
    pub fn map_features(&self, f: &Features) -> MapperOutput {
        let inputs = self.rule_inputs(f);
        MapperOutput {
            weights: combine(&self.ramps, self.bias, &inputs, self.strict_rules),
            pose: self.pose(f),
        }
    }

    /// The argument of every rule output's ramp (§3.1: the relative change `x/y − 1`, or the
    /// difference `x − y` for near-zero measures), 0 for bound and held outputs. It does not depend
    /// on the profile, so `fit` measures it once per sample and tries many θ on it.
    #[must_use]
    pub fn rule_inputs(&self, f: &Features) -> RuleInputs {
        self.rule_inputs_as(f, self.strict_rules)
    }

    /// [`Seed::rule_inputs`] with the seed's rules as written (`seed_rules`: no smile gate, no
    /// extension rules) or ours, whatever this mapper's variant; `fit` measures the seed's
    /// measures of the redefined rules on pose-compensated frames with it.
    #[must_use]
    pub fn rule_inputs_as(&self, f: &Features, seed_rules: bool) -> RuleInputs {
        let n = &self.neutral;
        let ratio = |x: f32, y: f32| x / y - 1.0;
        let mut r = [0.0_f32; Blendshape::COUNT];
        let mut set = |b: Blendshape, v: f32| r[b.index()] = v;

        // §3.6 eq. 19–22: smile from one half of the mouth widening against its canthus. The seed's
        // `mouth_left_width` is image-left (corner 48), i.e. the subject's RIGHT: MouthSmile_R.
        let smile_r = ratio(f[F::MouthWidthRatioImageLeft], n[F::MouthWidthRatioImageLeft]);
        let smile_l = ratio(f[F::MouthWidthRatioImageRight], n[F::MouthWidthRatioImageRight]);
        if seed_rules {
            set(B::MouthSmileR, smile_r);
            set(B::MouthSmileL, smile_l);
        } else {
            // Our extension: the widening as far as the corner's rise (eq. 23–24's angle turning
            // up) vouches for it, so a stretch or a puff (corners out and down) is no smile.
            let rise_r = n[F::CornerDropImageLeft] - f[F::CornerDropImageLeft];
            let rise_l = n[F::CornerDropImageRight] - f[F::CornerDropImageRight];
            set(B::MouthSmileR, smile_r.min(SMILE_RISE_GAIN * rise_r));
            set(B::MouthSmileL, smile_l.min(SMILE_RISE_GAIN * rise_l));
        }
        // §3.6 eq. 23–24: frown, the corner dropping below the mouth middle (exclusion in `combine`).
        set(B::MouthFrownR, f[F::CornerDropImageLeft] - n[F::CornerDropImageLeft]);
        set(B::MouthFrownL, f[F::CornerDropImageRight] - n[F::CornerDropImageRight]);

        // §3.7: jaw opening is eq. 25's mouth height over face length, against its (near-zero)
        // neutral, hence a difference. "Scaled into [0, 1]" it is also the degree of funneling,
        // which the mouth–canthus ratio (eq. 18) shrinking detects: funnel = lips forward and
        // open, the opening as far as the mouth's own narrowing (beyond what the jaw brings)
        // vouches for it. A pucker narrows without opening, a jaw opening opens without
        // narrowing: neither reads as funnel.
        let opening = f[F::MouthAbsolutePercent] - n[F::MouthAbsolutePercent];
        let narrowing = ratio(n[F::MouthCanthusRatio], f[F::MouthCanthusRatio]);
        let own_narrowing = narrowing - JAW_NARROWING * opening.max(0.0);
        set(B::LipsFunnel, opening.min(FUNNEL_WIDTH_GAIN * own_narrowing));
        set(B::JawOpen, opening);

        // §3.8: brow height over nose length against neutral; up = rel(current, initial). BrowsD
        // (seed silent) is the same measure going down, rel(initial, current). Image-left brow
        // 17–21 is the subject's right.
        set(B::BrowsUR, ratio(f[F::BrowHeightImageLeft], n[F::BrowHeightImageLeft]));
        set(B::BrowsUL, ratio(f[F::BrowHeightImageRight], n[F::BrowHeightImageRight]));
        set(B::BrowsDR, ratio(n[F::BrowHeightImageLeft], f[F::BrowHeightImageLeft]));
        set(B::BrowsDL, ratio(n[F::BrowHeightImageRight], f[F::BrowHeightImageRight]));

        // Seed silent — eyes: the fraction of the neutral lid opening (upper + lower) the upper lid
        // has closed (blink) or opened (EyeUp, which EyeOpen follows, §3.9), and the lower lid has
        // risen (squint). Eye 36–41 is the subject's right.
        let lids = |up: F, low: F, inv_span: f32| {
            ((n[up] - f[up]) * inv_span, (f[up] - n[up]) * inv_span, (n[low] - f[low]) * inv_span)
        };
        let (close, open, rise) =
            lids(F::UpperLidImageLeft, F::LowerLidImageLeft, self.inv_eye_span_image_left);
        set(B::EyeBlinkR, close);
        set(B::EyeUpR, open);
        set(B::EyeSquintR, rise);
        let (close, open, rise) =
            lids(F::UpperLidImageRight, F::LowerLidImageRight, self.inv_eye_span_image_right);
        set(B::EyeBlinkL, close);
        set(B::EyeUpL, open);
        set(B::EyeSquintL, rise);

        // Seed silent — jaw and mouth sideways: chin 8 and the midpoint of the outer-lip centres
        // 51/57 across the face from the nasion, in canthus distances. Image-right (+) is the
        // subject's left.
        let chin = f[F::ChinShift] - n[F::ChinShift];
        let mouth = f[F::MouthShift] - n[F::MouthShift];
        set(B::JawLeft, chin);
        set(B::JawRight, -chin);
        // The mouth follows the jaw; only its shift beyond the chin's is MouthLeft/Right.
        set(B::MouthLeft, mouth - chin.max(0.0));
        set(B::MouthRight, -mouth + chin.min(0.0));
        // Seed silent — lips together: the chin dropped (nose base 33 to chin 8) more than the inner
        // lips parted, both in canthus distances.
        let gap_growth = f[F::InnerLipGap] - n[F::InnerLipGap];
        set(B::LipsTogether, (f[F::ChinDrop] - n[F::ChinDrop]) - gap_growth);
        // Seed silent — lips: upper lip (50 / 52) rising towards the nostril wing (31 / 35), lower lip
        // (58 / 56) dropping towards the chin, lip thickness 51–62 / 57–66 rolling in.
        set(B::LipsUpperUpR, ratio(n[F::UpperLipHeightImageLeft], f[F::UpperLipHeightImageLeft]));
        set(B::LipsUpperUpL, ratio(n[F::UpperLipHeightImageRight], f[F::UpperLipHeightImageRight]));
        set(B::LipsLowerDownR, ratio(n[F::LowerLipHeightImageLeft], f[F::LowerLipHeightImageLeft]));
        set(B::LipsLowerDownL, ratio(n[F::LowerLipHeightImageRight], f[F::LowerLipHeightImageRight]));
        set(B::LipsUpperClose, ratio(n[F::UpperLipThickness], f[F::UpperLipThickness]));
        set(B::LipsLowerClose, ratio(n[F::LowerLipThickness], f[F::LowerLipThickness]));
        // Seed silent — sneer: the nostril wing rising towards the inner eye corner (31–39 / 35–42).
        set(B::SneerR, ratio(n[F::NostrilEyeImageLeft], f[F::NostrilEyeImageLeft]));
        set(B::SneerL, ratio(n[F::NostrilEyeImageRight], f[F::NostrilEyeImageRight]));
        if !seed_rules {
            extension_inputs(n, f, &mut r);
        }
        r
    }

    /// §3.5 eq. 14–16: the rotation ratios against their neutral values, turned into angles by the
    /// profile's gains, scaled into [0, 1] over `range_deg` and mapped back to degrees.
    #[must_use]
    pub fn pose(&self, f: &Features) -> HeadPose {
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

/// The argument of each output's ramp, seed order (see [`Seed::rule_inputs`]).
pub type RuleInputs = [f32; Blendshape::COUNT];

/// The rules' second half: each rule output's ramp on its input (§3.1), then [`finish`].
/// `ramps` is indexed like the weights; entries of bound and held outputs are never read.
#[must_use]
pub fn combine(ramps: &[Ramp; Blendshape::COUNT], bias: f32, inputs: &RuleInputs, strict: bool) -> Weights {
    finish(ramped(ramps, inputs), bias, strict)
}

/// Each rule output's ramp on its input (§3.1); bound and held outputs 0.
#[must_use]
pub fn ramped(ramps: &[Ramp; Blendshape::COUNT], inputs: &RuleInputs) -> Weights {
    let mut w = Weights::NEUTRAL;
    for &shape in &ALL_RULES {
        let i = shape.index();
        w[shape] = ramps[i].apply(inputs[i]);
    }
    w
}

/// From the ramped rule outputs to the 51 weights: the bias C (§4 eq. 33), the smile/frown
/// exclusion (§3.6) and the bindings (§3.9). No `powf`, so `fit` can rerun it per candidate θ.
/// `strict` (`--seed-strict`): our extension rules are held at 0 and LipsPucker is bound.
#[must_use]
pub fn finish(mut w: Weights, bias: f32, strict: bool) -> Weights {
    // §4 eq. 33: g(x) = f(x|θ) + C on every rule output, kept in [0, 1]; held outputs stay 0.
    if bias != 0.0 {
        for &shape in &ALL_RULES {
            w[shape] = (w[shape] + bias).clamp(0.0, 1.0);
        }
    }
    if strict {
        for &shape in &EXTENSION_OUTPUTS {
            w[shape] = 0.0;
        }
    }
    // §3.6: frown is only valid where no smile is detected, per side. After the bias, so that an
    // excluded frown is exactly 0 whatever C is (before it, C > 0 would put C back).
    if w[B::MouthSmileR] > 0.0 {
        w[B::MouthFrownR] = 0.0;
    }
    if w[B::MouthSmileL] > 0.0 {
        w[B::MouthFrownL] = 0.0;
    }
    // §3.9 bindings, after the bias so that they hold exactly. Not strict, BrowsU_C and
    // LipsPucker have rules of their own (our extensions).
    if strict {
        w[B::BrowsUC] = 0.8 * (w[B::BrowsUL] + w[B::BrowsUR]) / 2.0;
        w[B::LipsPucker] = w[B::LipsFunnel] / 2.0;
    }
    // "Eye-open is bound to Eye-up action exactly": EyeOpen follows EyeUp, as LipsPucker follows
    // LipsFunnel.
    w[B::EyeOpenL] = w[B::EyeUpL];
    w[B::EyeOpenR] = w[B::EyeUpR];
    w
}

impl Mapper for Seed {
    fn map(&mut self, t_s: f64, landmarks: &Landmarks) -> MapperOutput {
        // In a sequence the last frame's rotation is a closer start than eq. 14–16's: the rigid
        // fit then usually settles in one step.
        let (mut f, pose) = self.measure_from(landmarks, self.last_rotation);
        self.last_rotation = pose;
        self.smoother.apply(t_s, &mut f);
        self.map_features(&f)
    }

    fn reset(&mut self) {
        self.smoother.reset();
        self.last_rotation = None;
    }
}
