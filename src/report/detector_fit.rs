//! Fitting a [`DetectorProfile`]: detected points on renders with known truth, against the
//! generator's anchors, by linear least squares per landmark. A detected point is modelled as the
//! projection of the anchor moved, in the head's frame, by a neutral offset plus a correction per
//! unit of each active weight, plus a drift with the pose, plus the face's own static offset (one
//! per identity, fitted on its lead-in as calibration will):
//! `d ≈ π(g) + A·(Δ + Σ_k w_k·E_k + Σ_j φ_j·P_j + o_face)`, `A` the projection's derivative wrt a
//! model-space displacement, `φ` the pose features ([`pose_features`]).

use glam::{DMat3, DVec2, DVec3, Vec3};

use super::dense::{jacobi_eigen, solve_dense};
use crate::blendshape::Blendshape;
use crate::face::{FaceParams, Generator};
use crate::landmarks::Landmarks;
use crate::mapper::solve::{pose_features, DetectorProfile, ErrorMode, POSE_FEATURES};

/// One render and what the detector found on it.
#[derive(Clone, Copy, Debug)]
pub struct DetectedSample {
    /// What was rendered.
    pub params: FaceParams,
    /// The detected points.
    pub detected: Landmarks,
    /// Which face (lead-in) it belongs to.
    pub face: usize,
}

/// Ridges of the fit, in sample equivalents (multiples of one landmark observation's mean
/// information).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitRidges {
    /// On the neutral offsets.
    pub neutral: f64,
    /// On the shape corrections.
    pub shapes: f64,
    /// On the pose terms; `None` fits none.
    pub pose: Option<f64>,
    /// On each face's static offset (what makes the neutral offsets the faces' mean).
    pub face: f64,
    /// Correlated error modes kept (principal components of the residual).
    pub modes: usize,
}

impl FitRidges {
    /// The default ridge on the pose terms (cross-validated, leaving one fitting seed out at a
    /// time, against 0.3, 1, 10 and 30; README, "Through the detector").
    pub const POSE: f64 = 3.0;
}

impl Default for FitRidges {
    fn default() -> Self {
        Self { neutral: 0.1, shapes: 5.0, pose: Some(Self::POSE), face: 1.0, modes: 40 }
    }
}

/// Adds one residual coordinate's `(unknown, coefficient)` terms to the normal equations.
type AddTerms<'a> = dyn FnMut(&[(usize, f64)], f64) + 'a;

/// One landmark of one sample: the projection derivative `A` (2×3) and the residual.
struct Row {
    a: [DVec3; 2],
    r: [f64; 2],
    iod: f64,
}

/// Rows of all 68 landmarks of one sample.
fn rows(generator: &Generator, params: &FaceParams, detected: &Landmarks) -> Vec<Row> {
    let camera = params.camera.unwrap_or(*generator.camera());
    let model = generator.model();
    let warp = generator.identity_warp(&params.identity);
    let world = generator.posed_anchors(params);
    let d3 = |m: glam::Mat3| DMat3::from_cols(m.x_axis.as_dvec3(), m.y_axis.as_dvec3(), m.z_axis.as_dvec3());
    let camera_axes = d3(camera.world_from_camera.matrix3.into());
    let eye = Vec3::from(camera.world_from_camera.translation).as_dvec3();
    let rotation = DMat3::from_quat(params.pose.rotation().as_dquat());
    let (f, principal) = (f64::from(camera.focal_px), camera.principal_px.as_dvec2());
    let generated_iod = {
        let p = |i: usize| camera_axes.transpose() * (world[i].as_dvec3() - eye);
        let project = |c: DVec3| glam::DVec2::new(c.x, c.y) / -c.z * f;
        (project(p(36)) - project(p(45))).length()
    };
    (0..68)
        .map(|i| {
            let c = camera_axes.transpose() * (world[i].as_dvec3() - eye);
            let depth = (-c.z).max(1e-6);
            let across = f / depth;
            let uv = (principal.x + across * c.x, principal.y - across * c.y);
            let to_camera =
                camera_axes.transpose() * rotation * d3(warp.jacobian(model.neutral_anchors()[i]));
            // Rows of ∂(u, v)/∂c times ∂c/∂(model displacement).
            let du = DVec3::new(across, 0.0, across * c.x / depth);
            let dv = DVec3::new(0.0, -across, -across * c.y / depth);
            let point = detected.point(i).as_dvec2();
            Row {
                a: [to_camera.transpose() * du, to_camera.transpose() * dv],
                r: [point.x - uv.0, point.y - uv.1],
                iod: generated_iod,
            }
        })
        .collect()
}

/// The pose features of a sample's true head pose.
fn features_of(params: &FaceParams) -> [f64; POSE_FEATURES] {
    pose_features(f64::from(params.pose.yaw), f64::from(params.pose.pitch))
}

/// The shapes the avatar's anchors show (the solver's basis).
#[must_use]
pub fn observable(generator: &Generator) -> Vec<Blendshape> {
    let model = generator.model();
    Blendshape::ALL
        .into_iter()
        .filter(|b| model.landmarks().anchor_deltas(*b).iter().any(|d| d.length() >= 1e-6))
        .collect()
}

/// Fits the profile of the detector that found `samples` and `lead_ins` (one frontal neutral
/// render per face, index = `DetectedSample::face`) on `generator`'s avatar.
#[must_use]
pub fn fit_profile(
    generator: &Generator,
    lead_ins: &[DetectedSample],
    samples: &[DetectedSample],
    ridges: FitRidges,
    detector: &str,
) -> DetectorProfile {
    let shapes = observable(generator);
    let faces = lead_ins.len();
    let lead_rows: Vec<Vec<Row>> = lead_ins.iter().map(|s| rows(generator, &s.params, &s.detected)).collect();
    let sample_rows: Vec<Vec<Row>> =
        samples.iter().map(|s| rows(generator, &s.params, &s.detected)).collect();
    // Unknowns per landmark: Δ (3), E per shape (3 each), P per pose feature (3 each), the faces'
    // offsets (x, y each).
    let (features, pose_ridge) = ridges.pose.map_or((0, 0.0), |r| (POSE_FEATURES, r));
    let pose_base = 3 + 3 * shapes.len();
    let face_base = pose_base + 3 * features;
    let n = face_base + 2 * faces;
    let mut neutral_m = [DVec3::ZERO; 68];
    let mut corrections = vec![[DVec3::ZERO; 68]; shapes.len()];
    let mut pose_m = vec![[DVec3::ZERO; 68]; features];
    for i in 0..68 {
        let mut normal = vec![0.0; n * n];
        let mut rhs = vec![0.0; n];
        let mut information = 0.0;
        // (unknown index, coefficient) terms of one residual coordinate.
        let mut add = |terms: &[(usize, f64)], r: f64| {
            for &(a, ca) in terms {
                rhs[a] += ca * r;
                for &(b, cb) in terms {
                    normal[a * n + b] += ca * cb;
                }
            }
        };
        let mut terms = Vec::new();
        let mut fill = |row: &Row, params: Option<&FaceParams>, face: usize, add: &mut AddTerms<'_>| {
            let weights = params.map(|p| &p.weights);
            let phi = params.map_or([0.0; POSE_FEATURES], features_of);
            for k in 0..2 {
                let a = row.a[k];
                terms.clear();
                terms.extend((0..3).map(|j| (j, a[j])));
                if let Some(w) = weights {
                    for (s, &shape) in shapes.iter().enumerate() {
                        let x = f64::from(w[shape]);
                        if x != 0.0 {
                            terms.extend((0..3).map(|j| (3 + 3 * s + j, x * a[j])));
                        }
                    }
                }
                for (j, &f) in phi.iter().enumerate().take(features) {
                    if f != 0.0 {
                        terms.extend((0..3).map(|c| (pose_base + 3 * j + c, f * a[c])));
                    }
                }
                let base = face_base + 2 * face;
                terms.extend([(base, a.x), (base + 1, a.y)]);
                add(&terms, row.r[k]);
            }
        };
        for (face, rows) in lead_rows.iter().enumerate() {
            fill(&rows[i], None, face, &mut add);
            information += rows[i].a[0].length_squared() + rows[i].a[1].length_squared();
        }
        for (sample, rows) in samples.iter().zip(&sample_rows) {
            fill(&rows[i], Some(&sample.params), sample.face, &mut add);
            information += rows[i].a[0].length_squared() + rows[i].a[1].length_squared();
        }
        // One observation's information per coordinate and unknown.
        let unit = information / (6.0 * (lead_rows.len() + samples.len()).max(1) as f64);
        for a in 0..n {
            let ridge = if a < 3 {
                ridges.neutral
            } else if a < pose_base {
                ridges.shapes
            } else if a < face_base {
                pose_ridge
            } else {
                ridges.face
            };
            normal[a * n + a] += ridge * unit + 1e-12;
        }
        let x = solve_dense(normal, rhs, n);
        neutral_m[i] = DVec3::new(x[0], x[1], x[2]);
        for (s, c) in corrections.iter_mut().enumerate() {
            c[i] = DVec3::new(x[3 + 3 * s], x[4 + 3 * s], x[5 + 3 * s]);
        }
        for (j, p) in pose_m.iter_mut().enumerate() {
            let b = pose_base + 3 * j;
            p[i] = DVec3::new(x[b], x[b + 1], x[b + 2]);
        }
    }
    let mut profile = DetectorProfile {
        avatar: generator.model().landmarks().fingerprint(),
        detector: detector.to_owned(),
        fit: format!(
            "{} samples of {} faces; ridges (sample equivalents): neutral {}, shapes {}, pose {}, face {}",
            samples.len(),
            faces,
            ridges.neutral,
            ridges.shapes,
            ridges.pose.map_or_else(|| "none (no pose terms)".to_owned(), |r| r.to_string()),
            ridges.face
        ),
        neutral_m,
        shapes: shapes.into_iter().zip(corrections).collect(),
        pose_m,
        sigma_iod: [1.0; 68],
        modes: Vec::new(),
    };
    // What is left with each face's offset from its lead-in, as the solver will see it: its
    // strongest correlated modes, and per landmark the rest.
    let left = residuals(generator, &profile, lead_ins, samples);
    let (modes, sigma_iod) = error_modes(&left, ridges.modes);
    profile.modes = modes;
    profile.sigma_iod = sigma_iod;
    profile
}

/// The `count` principal components of residual vectors (136 coordinates, IODs) by their second
/// moment, and per landmark the root-mean-square residual the components leave.
fn error_modes(left: &[[[f64; 2]; 68]], count: usize) -> (Vec<ErrorMode>, [f64; 68]) {
    const N: usize = 136;
    let flat = |r: &[[f64; 2]; 68]| -> Vec<f64> { r.iter().flatten().copied().collect() };
    let samples = left.len().max(1) as f64;
    let mut moment = vec![0.0; N * N];
    for r in left {
        let v = flat(r);
        for a in 0..N {
            for b in 0..N {
                moment[a * N + b] += v[a] * v[b] / samples;
            }
        }
    }
    let (values, vectors) = jacobi_eigen(moment, N);
    let mut order: Vec<usize> = (0..N).collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    let kept: Vec<usize> = order.into_iter().take(count).filter(|&k| values[k] > 0.0).collect();
    let modes: Vec<ErrorMode> = kept
        .iter()
        .map(|&k| ErrorMode {
            sd_iod: values[k].sqrt(),
            vector: std::array::from_fn(|i| {
                DVec2::new(vectors[(2 * i) * N + k], vectors[(2 * i + 1) * N + k])
            }),
        })
        .collect();
    let mut sum = [0.0; 68];
    for r in left {
        let mut v = flat(r);
        for &k in &kept {
            let c: f64 = (0..N).map(|a| v[a] * vectors[a * N + k]).sum();
            for (a, x) in v.iter_mut().enumerate() {
                *x -= c * vectors[a * N + k];
            }
        }
        for i in 0..68 {
            sum[i] += v[2 * i].powi(2) + v[2 * i + 1].powi(2);
        }
    }
    (modes, sum.map(|s| (s / (2.0 * samples)).sqrt().max(1e-3)))
}

/// Each sample's residual at the truth, per landmark `(x, y)` in IODs, of `profile` on
/// detections: each face's offset taken from its lead-in (the residual there, in the image plane,
/// as calibration takes it), then the detected point against the anchor moved by the profile and
/// that offset.
#[must_use]
pub fn residuals(
    generator: &Generator,
    profile: &DetectorProfile,
    lead_ins: &[DetectedSample],
    samples: &[DetectedSample],
) -> Vec<[[f64; 2]; 68]> {
    let lead_rows: Vec<Vec<Row>> = lead_ins.iter().map(|s| rows(generator, &s.params, &s.detected)).collect();
    samples
        .iter()
        .map(|sample| {
            let rows = rows(generator, &sample.params, &sample.detected);
            std::array::from_fn(|i| {
                let lead = &lead_rows[sample.face][i];
                // The lead-in residual left by Δ, solved for a lateral (x, y) offset: a 2×2 system.
                let (a, b) = (lead.a[0], lead.a[1]);
                let r = [lead.r[0] - a.dot(profile.neutral_m[i]), lead.r[1] - b.dot(profile.neutral_m[i])];
                let det = a.x * b.y - a.y * b.x;
                let offset =
                    DVec3::new((r[0] * b.y - a.y * r[1]) / det, (a.x * r[1] - b.x * r[0]) / det, 0.0);
                let mut moved = profile.neutral_m[i] + offset;
                for (shape, correction) in &profile.shapes {
                    moved += correction[i] * f64::from(sample.params.weights[*shape]);
                }
                for (f, p) in features_of(&sample.params).iter().zip(&profile.pose_m) {
                    moved += p[i] * *f;
                }
                let iod = rows[i].iod.max(1e-9);
                [
                    (rows[i].r[0] - rows[i].a[0].dot(moved)) / iod,
                    (rows[i].r[1] - rows[i].a[1].dot(moved)) / iod,
                ]
            })
        })
        .collect()
}

/// Per landmark, the root-mean-square of [`residuals`] over samples and both coordinates.
#[must_use]
pub fn held_out_residual(
    generator: &Generator,
    profile: &DetectorProfile,
    lead_ins: &[DetectedSample],
    samples: &[DetectedSample],
) -> [f64; 68] {
    let all = residuals(generator, profile, lead_ins, samples);
    let count = (2 * all.len()).max(1) as f64;
    std::array::from_fn(|i| {
        (all.iter().map(|r| r[i][0].powi(2) + r[i][1].powi(2)).sum::<f64>() / count).sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blendshape::Weights;
    use crate::face::{Identity, RandomExpression};
    use crate::pose::HeadPose;

    fn bundled() -> Generator {
        let avatar =
            crate::avatar::load(std::path::Path::new(crate::avatar::BUNDLED_PATH)).expect("bundled avatar");
        Generator::from_avatar(&avatar).expect("anchors")
    }

    /// A stand-in detector whose points are the anchors moved, in the head's frame, by `neutral`
    /// (depth included), by `jaw` per unit of JawOpen, and by a lateral offset of each face.
    fn detect(
        generator: &Generator,
        params: &FaceParams,
        neutral: &[DVec3; 68],
        jaw: &[DVec3; 68],
        face: usize,
    ) -> Landmarks {
        let warp = generator.identity_warp(&params.identity);
        let rotation = params.pose.rotation();
        let world = generator.posed_anchors(params);
        let camera = generator.camera();
        let points = std::array::from_fn(|i| {
            let lateral = DVec3::new(0.001 * (face as f64 - 1.0), 0.0005 * ((i + face) % 3) as f64, 0.0);
            let d = neutral[i] + jaw[i] * f64::from(params.weights[Blendshape::JawOpen]) + lateral;
            let moved =
                world[i] + rotation * (warp.jacobian(generator.model().neutral_anchors()[i]) * d.as_vec3());
            camera.project(moved).unwrap()
        });
        Landmarks::new(points).unwrap()
    }

    #[test]
    fn the_fit_recovers_a_known_offset_depth_included_and_a_shape_correction() {
        let generator = bundled();
        let neutral: [DVec3; 68] = std::array::from_fn(|i| {
            DVec3::new(0.0, 0.0015 * ((i % 5) as f64 - 2.0), 0.006 * ((i % 4) as f64 - 1.5))
        });
        let jaw: [DVec3; 68] =
            std::array::from_fn(|i| if i >= 48 { DVec3::new(0.0, -0.002, 0.0) } else { DVec3::ZERO });
        let (mut lead_ins, mut samples) = (Vec::new(), Vec::new());
        for face in 0..3 {
            let identity = Identity::random(21, face as u64);
            let params = FaceParams { identity, ..FaceParams::default() };
            lead_ins.push(DetectedSample {
                params,
                detected: detect(&generator, &params, &neutral, &jaw, face),
                face,
            });
            for k in 0..40_u64 {
                let u = |j: u64| ((k * 7 + j * 13 + face as u64 * 5) % 17) as f32 / 8.0 - 1.0;
                let mut weights = RandomExpression::default().draw(face as u64, k);
                if k % 3 == 0 {
                    weights = Weights::NEUTRAL.with(Blendshape::JawOpen, 0.3 + 0.02 * k as f32);
                }
                let pose = HeadPose::from_degrees(25.0 * u(0), 25.0 * u(1), 8.0 * u(2));
                let params = FaceParams { identity, weights, pose, ..FaceParams::default() };
                samples.push(DetectedSample {
                    params,
                    detected: detect(&generator, &params, &neutral, &jaw, face),
                    face,
                });
            }
        }
        let ridges = FitRidges { neutral: 1e-4, shapes: 1e-3, pose: None, face: 1e-3, modes: 0 };
        let profile = fit_profile(&generator, &lead_ins, &samples, ridges, "stand-in");
        // The faces' lateral offsets average to (0, 0.0005·k) around each landmark's own.
        for (i, (fitted, made)) in profile.neutral_m.iter().zip(&neutral).enumerate() {
            let depth_error = (fitted.z - made.z).abs();
            assert!(depth_error < 3e-4, "landmark {i}: depth {} vs {}", fitted.z, made.z);
        }
        let fitted = profile.shape(Blendshape::JawOpen).unwrap();
        for i in 48..68 {
            assert!((fitted[i] - jaw[i]).length() < 2e-4, "landmark {i}: {:?} vs {:?}", fitted[i], jaw[i]);
        }
        assert!(profile.sigma_iod.iter().all(|&s| s < 0.01), "{:?}", profile.sigma_iod);
        let back = DetectorProfile::from_json(&profile.to_json_string()).unwrap();
        assert!(back.neutral_m.iter().zip(&profile.neutral_m).all(|(a, b)| (*a - *b).length() < 1e-6));
    }

    #[test]
    fn the_fit_recovers_a_drift_with_the_pose_that_a_fixed_offset_cannot_explain() {
        let generator = bundled();
        let none = [DVec3::ZERO; 68];
        // The eyes and the nose slide sideways in the head's frame with sin(yaw), as dlib's do.
        let drift: [DVec3; 68] = std::array::from_fn(|i| {
            if (27..48).contains(&i) {
                DVec3::new(0.006, 0.0, 0.0)
            } else {
                DVec3::ZERO
            }
        });
        let (mut lead_ins, mut samples) = (Vec::new(), Vec::new());
        for face in 0..3 {
            let identity = Identity::random(23, face as u64);
            let params = FaceParams { identity, ..FaceParams::default() };
            lead_ins.push(DetectedSample {
                params,
                detected: detect(&generator, &params, &none, &none, 1),
                face,
            });
            for k in 0..40_u64 {
                let u = |j: u64| ((k * 7 + j * 13 + face as u64 * 5) % 17) as f32 / 8.0 - 1.0;
                let pose = HeadPose::from_degrees(25.0 * u(0), 25.0 * u(1), 8.0 * u(2));
                let params = FaceParams { identity, pose, ..FaceParams::default() };
                let sideways = f64::from(pose.yaw).to_radians().sin();
                let moved = drift.map(|d| d * sideways);
                samples.push(DetectedSample {
                    params,
                    detected: detect(&generator, &params, &moved, &none, 1),
                    face,
                });
            }
        }
        let ridges = FitRidges { neutral: 1e-4, shapes: 1e-3, pose: Some(1e-3), face: 1e-3, modes: 0 };
        let profile = fit_profile(&generator, &lead_ins, &samples, ridges, "stand-in");
        assert_eq!(profile.pose_m.len(), POSE_FEATURES);
        for (i, (fitted, made)) in profile.pose_m[0].iter().zip(&drift).enumerate() {
            assert!((*fitted - *made).length() < 3e-4, "landmark {i}: {fitted:?}");
        }
        let with = held_out_residual(&generator, &profile, &lead_ins, &samples);
        let fixed =
            fit_profile(&generator, &lead_ins, &samples, FitRidges { pose: None, ..ridges }, "stand-in");
        assert!(fixed.pose_m.is_empty());
        let without = held_out_residual(&generator, &fixed, &lead_ins, &samples);
        // A drift of 6 mm · sin(yaw) is up to 0.03 IOD at 25°; a fixed offset (depth included)
        // explains some of it and leaves 0.009 IOD RMS at the outer eye corner.
        assert!(
            without[36] > 0.005 && with[36] < 0.001,
            "eye corner: {} without, {} with",
            without[36],
            with[36]
        );
        let back = DetectorProfile::from_json(&profile.to_json_string()).unwrap();
        assert!(back.pose_m[0].iter().zip(&profile.pose_m[0]).all(|(a, b)| (*a - *b).length() < 1e-6));
    }
}
