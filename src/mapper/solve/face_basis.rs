//! The solver's linear bases built from the avatar's face model: the identity basis calibration
//! fits, the identity-warped expression basis every frame fits, and the rigid face (with the
//! landmarks no expression moves) a cold frame aligns first.

use glam::{DVec3, Vec3};

use super::basis::{Column, LinearBasis};
use super::detector::DetectorProfile;
use super::settings::SolveSettings;
use crate::avatar::observability::ObservabilityClass;
use crate::blendshape::Blendshape;
use crate::landmark_model::{Identity, LandmarkModel, SIGMA};

/// The weaker member of each confusable pair of `docs/faces.md` §3 (both sides where sided).
const CONFUSABLE_WEAKER: [Blendshape; 12] = [
    Blendshape::CheekSquintL,
    Blendshape::CheekSquintR,
    Blendshape::MouthDimpleL,
    Blendshape::MouthDimpleR,
    Blendshape::LipsPucker,
    Blendshape::SneerL,
    Blendshape::SneerR,
    Blendshape::EyeUpL,
    Blendshape::EyeUpR,
    Blendshape::MouthLeft,
    Blendshape::MouthRight,
    Blendshape::Puff,
];

fn dvec(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// The avatar's neutral anchors in model space, moved to where `profile`'s detector finds them.
fn neutral_points(model: &LandmarkModel, profile: Option<&DetectorProfile>) -> [Vec3; 68] {
    let mut points = *model.neutral_anchors();
    if let Some(profile) = profile {
        for (p, d) in points.iter_mut().zip(&profile.neutral_m) {
            *p += d.as_vec3();
        }
    }
    points
}

/// The basis of the seven identity parameters over the neutral anchors (as `profile`'s detector
/// sees them), with the generator's prior (σ per parameter, bounds at ±4σ): what calibration fits
/// to the mean lead-in frame.
pub(super) fn identity_basis(model: &LandmarkModel, profile: Option<&DetectorProfile>) -> LinearBasis {
    let frame = model.frame();
    let points = neutral_points(model, profile);
    let neutral = points.map(dvec);
    let sigma = SIGMA.to_array();
    // The identity warp is linear in its seven parameters, so each is an exact column.
    let columns: Vec<Column> = (0..7)
        .map(|j| {
            let mut unit = [0.0_f32; 7];
            unit[j] = 1.0;
            let warp = Identity::from_array(unit).warp(frame);
            let deltas = points.map(|p| dvec(warp.displacement(p)));
            let s = f64::from(sigma[j]);
            Column { deltas, lo: -4.0 * s, hi: 4.0 * s, ridge: 1.0 / (s * s), prior: 0.0, l1: 0.0 }
        })
        .collect();
    LinearBasis::new(neutral, columns, dvec(model.head_pivot()))
}

/// The identity-warped landmark basis of every blendshape that moves a landmark: warped neutral
/// anchors, and deltas carried through the warp's Jacobian at each neutral anchor (exact to first
/// order in the delta; the warps bend on the scale of centimetres). With a detector profile, both
/// as that detector sees them.
pub(super) fn expression_basis(
    model: &LandmarkModel,
    identity: &Identity,
    settings: &SolveSettings,
    profile: Option<&DetectorProfile>,
) -> (LinearBasis, Vec<Blendshape>) {
    let warp = identity.warp(model.frame());
    let neutral_model = neutral_points(model, profile);
    let jacobians: Vec<_> = neutral_model.iter().map(|&p| warp.jacobian(p)).collect();
    let neutral = neutral_model.map(|p| dvec(warp.apply(p)));
    let mut columns = Vec::new();
    let mut shapes = Vec::new();
    let iod_m = neutral_model[45].distance(neutral_model[36]);
    for shape in Blendshape::ALL {
        let raw = model.anchor_deltas(shape);
        if raw.iter().all(|d| d.length() < 1e-6) {
            continue;
        }
        let correction = profile.and_then(|p| p.shape(shape));
        let seen: [Vec3; 68] =
            std::array::from_fn(|i| raw[i] + correction.map_or(Vec3::ZERO, |c| c[i].as_vec3()));
        if profile.is_some() && unobservable(&seen, iod_m) {
            continue;
        }
        let mut deltas = [DVec3::ZERO; 68];
        for (i, d) in deltas.iter_mut().enumerate() {
            *d = dvec(jacobians[i] * seen[i]);
        }
        let extra = if CONFUSABLE_WEAKER.contains(&shape) { settings.confusable_ridge_px2 } else { 0.0 };
        columns.push(Column {
            deltas,
            lo: 0.0,
            hi: 1.0,
            ridge: settings.ridge_px2 + extra,
            prior: 0.0,
            l1: settings.lasso_px2,
        });
        shapes.push(shape);
    }
    let mut pose_terms = Vec::new();
    if let Some(profile) = profile {
        columns.extend(error_mode_columns(&neutral, profile, settings));
        pose_terms = profile
            .pose_m
            .iter()
            .map(|term| std::array::from_fn(|i| dvec(jacobians[i] * term[i].as_vec3())))
            .collect();
    }
    (LinearBasis::new(neutral, columns, dvec(model.head_pivot())).with_pose_terms(pose_terms), shapes)
}

/// Whether displacements `seen` (per unit weight, metres) are below the observability table's
/// weakest class (`U`: under 0.005 IOD at every landmark): a shape the detector does not see move
/// is held at 0, as the anchors' U shapes are, rather than fitted to the detector's noise.
fn unobservable(seen: &[Vec3; 68], iod_m: f32) -> bool {
    let weakest = ObservabilityClass::THRESHOLDS[ObservabilityClass::THRESHOLDS.len() - 1].1;
    seen.iter().all(|d| d.length() < weakest * iod_m)
}

pub(super) fn rigid_face(basis: &LinearBasis) -> LinearBasis {
    LinearBasis::new(basis.neutral, Vec::new(), basis.pivot).with_pose_terms(basis.pose_terms.clone())
}

/// No expression moves a rigid landmark by more than this per unit weight, metres.
const RIGID_MOTION_M: f64 = 5e-4;

/// `weights` on the landmarks the basis's columns barely move (on the bundled avatar the top of
/// the jaw line, the nose bridge, the outer eye corners: 12 of 68), zero on the rest; all of
/// `weights` when fewer than four such landmarks carry weight, too few to pin a pose.
pub(super) fn rigid_landmark_weights(basis: &LinearBasis, weights: &[f64; 68]) -> [f64; 68] {
    let rigid: [f64; 68] = std::array::from_fn(|i| {
        let still = basis.support[i].iter().all(|(_, d)| d.length() <= RIGID_MOTION_M);
        if still {
            weights[i]
        } else {
            0.0
        }
    });
    if rigid.iter().filter(|&&w| w > 0.0).count() < 4 {
        *weights
    } else {
        rigid
    }
}

/// The detector's correlated errors as nuisance unknowns after the shapes: each mode's image-space
/// vector laid in the face's plane (image x along the model's +X, image y down along −Y), one
/// unit = one interocular distance along the unit vector, pulled to 0 by a ridge of
/// `mode_ridge_px2 / sd²` and bounded at ±4 sd. An error the detector typically makes then costs
/// less as a mode than as an expression.
fn error_mode_columns(
    neutral: &[DVec3; 68],
    profile: &DetectorProfile,
    settings: &SolveSettings,
) -> Vec<Column> {
    let iod_m = (neutral[45] - neutral[36]).length();
    profile
        .modes
        .iter()
        .take(settings.error_modes)
        .map(|mode| {
            let deltas = mode.vector.map(|v| DVec3::new(v.x, -v.y, 0.0) * iod_m);
            let sd = mode.sd_iod;
            Column {
                deltas,
                lo: -4.0 * sd,
                hi: 4.0 * sd,
                ridge: settings.mode_ridge_px2 / (sd * sd),
                prior: 0.0,
                l1: 0.0,
            }
        })
        .collect()
}
