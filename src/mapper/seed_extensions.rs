//! Our extension rules to the seed mapper (on by default, `--seed-strict` leaves them out): rules for
//! outputs the seed holds at 0 or binds, and our measures for LipsTogether and LipsLowerDown.

use super::features::{Feature, Features};
use crate::blendshape::Blendshape;

use Blendshape as B;
use Feature as F;

/// Our extension rules (off with `--seed-strict`), constants of the bundled avatar's rig measured
/// on its full-strength shapes in interocular distances (iod), frontal: how far the lips follow the
/// jaw. JawOpen drops the chin 8 by 0.109 iod and parts the inner lips 62–66 by 0.376: 3.45 per
/// unit of chin drop. An opening beyond that is the lips' own (a funnel's, which the pucker rule
/// discounts).
pub const LIP_GAP_PER_CHIN: f32 = 3.45;
/// JawOpen narrows the lower jaw line (4–12 plus 5–11) by 0.073 iod per 0.108 of chin drop;
/// JawFwd widens it by 0.033 while dropping the chin only 0.017.
pub const JAW_WIDTH_PER_CHIN: f32 = 0.68;
/// LipsStretch moves the corner out 0.091 iod and down 0.022; a smile moves it out 0.043 and up
/// 0.084: the outward motion less half the rise is a stretch's, not a smile's.
pub const STRETCH_RISE_SHARE: f32 = 0.5;
/// Puff moves both corners out 0.074 iod but the lip beside them (49/59, 53/55) only 0.015;
/// stretch moves that 0.064, a smile 0.030. A corner out beyond 1.4 × its lip side is a puff's.
pub const PUFF_SIDE_GAIN: f32 = 1.4;
/// What a puff leaves of a stretch's measure (the lip side's 0.015 of a puff reading 0.054).
pub const STRETCH_PER_PUFF: f32 = 0.27;
/// A pucker narrows the lip sides 49/59–53/55 by 0.062 iod and parts the lips 0.008; a funnel
/// narrows them 0.044 and opens 0.074 beyond the jaw: the narrowing less 0.6 × that opening.
pub const PUCKER_PER_OPENING: f32 = 0.6;

/// Our extension rules (not the seed's; `--seed-strict` leaves them out): the shapes the seed
/// holds at 0 or binds, and two seed-silent rules of ours read against the jaw, in canthus
/// distances, into `r` (the seed's `RuleInputs`, indexed like the weights). See
/// `docs/seed-mapping.md`, "Our extensions".
pub(super) fn extension_inputs(n: &Features, f: &Features, r: &mut [f32; Blendshape::COUNT]) {
    let d = |k: F| f[k] - n[k];
    let mut set = |b: Blendshape, v: f32| r[b.index()] = v;
    let chin = d(F::ChinDown);
    // The lips' own opening, beyond what the jaw brings (negative: held together).
    let lip_opening = d(F::InnerLipGapSigned) - LIP_GAP_PER_CHIN * chin;
    // Lips together: the lower lip 57 rising from the chin 8 and the upper lip 51 dropping
    // towards it (0.225 and 0.148 iod on the avatar); an opening jaw drops the lip away from the
    // chin (−0.25), so it reads negative.
    set(B::LipsTogether, d(F::ChinBelowLowerLip) + d(F::UpperLipDown));
    // One side of the lower lip (56 / 58) dropping more than the other: 0.048 iod on its own side,
    // 0 on the other. The jaw, LipsTogether and JawFwd move both alike. (Against the chin, 3.24 ×
    // its drop under JawOpen, the pose residue on the chin set the dead zone beyond the shape.)
    let (low_r, low_l) = (d(F::LowerLipDownImageLeft), d(F::LowerLipDownImageRight));
    set(B::LipsLowerDownR, low_r - low_l);
    set(B::LipsLowerDownL, low_l - low_r);
    // The inner brow ends (21, 22) rising together (BrowsU_L/R raise the outer brow).
    set(B::BrowsUC, d(F::InnerBrowRiseImageLeft).min(d(F::InnerBrowRiseImageRight)));
    set(B::JawFwd, d(F::JawWidth) + JAW_WIDTH_PER_CHIN * chin);
    // The whole upper lip rising (50 and 52), not one side (LipsUpperUp) or the nostril (Sneer).
    set(B::ChinUpperRaise, d(F::UpperLipRiseImageLeft).min(d(F::UpperLipRiseImageRight)));
    // Corners and lip sides outwards; less the other side's inward motion, so a sideways shift
    // of the mouth (one out, one in) is not a widening.
    let out_l = d(F::CornerAcrossImageRight);
    let out_r = -d(F::CornerAcrossImageLeft);
    let side_l = d(F::LipSideAcrossImageRight);
    let side_r = -d(F::LipSideAcrossImageLeft);
    let (corner_l, corner_r) = (out_l + out_r.min(0.0), out_r + out_l.min(0.0));
    let (lip_l, lip_r) = (side_l + side_r.min(0.0), side_r + side_l.min(0.0));
    let puff_side = |corner: f32, lip: f32| corner.min(corner - PUFF_SIDE_GAIN * lip);
    let puff = puff_side(corner_l, lip_l).min(puff_side(corner_r, lip_r));
    set(B::Puff, puff);
    let stretch = |corner: f32, lip: f32, rise: f32| {
        (corner - STRETCH_RISE_SHARE * rise.max(0.0)).min(lip) - STRETCH_PER_PUFF * puff.max(0.0)
    };
    set(B::LipsStretchL, stretch(corner_l, lip_l, d(F::CornerRiseImageRight)));
    set(B::LipsStretchR, stretch(corner_r, lip_r, d(F::CornerRiseImageLeft)));
    set(B::LipsPucker, -(side_l + side_r) - PUCKER_PER_OPENING * lip_opening.max(0.0));
}
