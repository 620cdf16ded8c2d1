//! Pose compensation, our extension to the seed (on by default; `--seed-strict` turns it off):
//! each frame is turned back to frontal before the seed's 2D ratios are measured, so that a head
//! turn is not read as an expression.
//!
//! The face model is the calibrated neutral face: its 2D points from the frontal lead-in, and a
//! depth for each of the 68 points ([`FrontalParams::depth`], part of the profile θ, fitted on
//! posed samples; the default is a generic face, [`TEMPLATE`]). A rigid fit finds the head
//! rotation, scale and offset that project the model's expression-free points ([`RIGID`]) onto the
//! frame, starting from the seed's eq. 14–16 pose; every point is then unprojected at its model
//! depth and reprojected frontally. Projection is perspective, with the camera
//! [`FrontalParams::camera_distance`] outer-eye-corner distances in front of the face: at webcam
//! distances a turned head's near side is magnified by several per cent, as much as a small smile
//! widens the mouth.
//!
//! Axes are image axes: x right, y down, z towards the camera; rotations follow the README
//! (`R = Ry(yaw)·Rx(pitch)·Rz(roll)`).

use glam::{Mat2, Mat3, Mat4, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};

use crate::landmarks::{Landmarks, COUNT};
use crate::pose::HeadPose;

/// A generic adult face, frontal, in outer-eye-corner distances (36–45), nasion 27 at the origin,
/// x image-right, y down, z towards the camera: the hand-made face of the mapper tests (140 mm wide,
/// 145 mm long, 94 mm between the outer eye corners). The default depths.
pub const TEMPLATE: [[f32; 3]; COUNT] = template();
const fn template() -> [[f32; 3]; COUNT] {
    // Face units (mm) before scaling; see `tests/mapper_common` for the same face.
    const MM: [[f32; 3]; COUNT] = [
        [-70.0, 25.0, -70.0],
        [-68.6, 48.4, -58.3],
        [-64.7, 70.9, -47.0],
        [-58.2, 91.7, -36.7],
        [-49.5, 109.9, -27.6],
        [-38.9, 124.8, -20.1],
        [-26.8, 135.9, -14.6],
        [-13.7, 142.7, -11.2],
        [0.0, 145.0, -10.0],
        [13.7, 142.7, -11.2],
        [26.8, 135.9, -14.6],
        [38.9, 124.8, -20.1],
        [49.5, 109.9, -27.6],
        [58.2, 91.7, -36.7],
        [64.7, 70.9, -47.0],
        [68.6, 48.4, -58.3],
        [70.0, 25.0, -70.0],
        [-55.0, -8.0, -12.0],
        [-45.0, -13.0, -12.0],
        [-34.0, -15.0, -12.0],
        [-23.0, -14.0, -12.0],
        [-12.0, -11.0, -12.0],
        [12.0, -11.0, -12.0],
        [23.0, -14.0, -12.0],
        [34.0, -15.0, -12.0],
        [45.0, -13.0, -12.0],
        [55.0, -8.0, -12.0],
        [0.0, 0.0, 0.0],
        [0.0, 12.0, 8.0],
        [0.0, 24.0, 16.0],
        [0.0, 36.0, 25.0],
        [-16.0, 46.0, 5.0],
        [-8.0, 48.0, 10.0],
        [0.0, 50.0, 12.0],
        [8.0, 48.0, 10.0],
        [16.0, 46.0, 5.0],
        [-47.0, 10.0, -10.0],
        [-37.0, 5.0, -10.0],
        [-27.0, 5.0, -10.0],
        [-17.0, 10.0, -10.0],
        [-27.0, 15.0, -10.0],
        [-37.0, 15.0, -10.0],
        [17.0, 10.0, -10.0],
        [27.0, 5.0, -10.0],
        [37.0, 5.0, -10.0],
        [47.0, 10.0, -10.0],
        [37.0, 15.0, -10.0],
        [27.0, 15.0, -10.0],
        [-25.0, 75.0, 2.0],
        [-15.0, 70.0, 6.0],
        [-6.0, 68.0, 9.6],
        [0.0, 69.0, 12.0],
        [6.0, 68.0, 9.6],
        [15.0, 70.0, 6.0],
        [25.0, 75.0, 2.0],
        [15.0, 82.0, 6.0],
        [6.0, 85.0, 9.6],
        [0.0, 86.0, 12.0],
        [-6.0, 85.0, 9.6],
        [-15.0, 82.0, 6.0],
        [-20.0, 75.0, 2.0],
        [-8.0, 74.0, 6.8],
        [0.0, 74.0, 10.0],
        [8.0, 74.0, 6.8],
        [20.0, 75.0, 2.0],
        [8.0, 76.0, 6.8],
        [0.0, 76.0, 10.0],
        [-8.0, 76.0, 6.8],
    ];
    let mut out = [[0.0; 3]; COUNT];
    let mut i = 0;
    while i < COUNT {
        out[i] = [MM[i][0] / 94.0, MM[i][1] / 94.0, MM[i][2] / 94.0];
        i += 1;
    }
    out
}

/// The iBUG mirror partner of landmark `i` (image-left ↔ image-right).
#[must_use]
pub const fn mirror(i: usize) -> usize {
    match i {
        0..=16 => 16 - i,
        17..=26 => 43 - i,
        31..=35 => 66 - i,
        36..=39 => 81 - i,
        40 | 41 => 87 - i,
        42..=45 => 81 - i,
        46 | 47 => 87 - i,
        48..=54 => 102 - i,
        55..=59 => 114 - i,
        60..=64 => 124 - i,
        65..=67 => 132 - i,
        _ => i,
    }
}

/// The pose compensation's part of θ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontalParams {
    /// Camera distance from the face, in outer-eye-corner distances (36–45).
    pub camera_distance: f32,
    /// Each landmark's depth towards the camera, in outer-eye-corner distances (the origin does
    /// not matter); left and right mirror each other.
    pub depth: Vec<f32>,
}

impl Default for FrontalParams {
    fn default() -> Self {
        // 6: a face 9 cm between the eye corners at 55 cm, a webcam's distance.
        Self { camera_distance: 6.0, depth: TEMPLATE.iter().map(|p| p[2]).collect() }
    }
}

impl FrontalParams {
    /// Checks the values: a finite distance above 1.5 and 68 finite depths.
    ///
    /// # Errors
    /// What is wrong, as text.
    pub fn check(&self) -> Result<(), String> {
        if !(self.camera_distance.is_finite() && self.camera_distance > 1.5) {
            return Err(format!(
                "frontal.camera_distance must be a finite number above 1.5, got {}",
                self.camera_distance
            ));
        }
        if self.depth.len() != COUNT || self.depth.iter().any(|z| !z.is_finite()) {
            return Err(format!("frontal.depth must hold {COUNT} finite numbers"));
        }
        Ok(())
    }
}

/// The landmarks no expression of the 51 moves much: nose bridge, nose base centre and the eye
/// corners. The rigid fit uses only these; the jaw line is left out because a detector puts it on
/// the outline, which slides as the head turns.
pub const RIGID: [usize; 11] = [27, 28, 29, 30, 32, 33, 34, 36, 39, 42, 45];

/// Gauss–Newton steps of the rigid fit, fewer when one turns the angles less than 0.05°. From
/// eq. 14–16's start one step leaves up to a few tenths of a degree at ±30° (round-trip skill
/// 0.055 → −0.08 there on the validation seed), two leave nothing a third would change.
const RIGID_STEPS: usize = 2;

/// One calibrated face as the rigid fit needs it: the 3D model points (pixels, centred on the
/// neutral points' centroid, depths from the profile), the camera distance in the same pixels, and
/// per point the frontal perspective factor `d / (d − z)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeutralFace {
    model: [Vec3; COUNT],
    frontal_factor: [f32; COUNT],
    distance_px: f32,
}

impl NeutralFace {
    /// From the calibration's mean lead-in points and the profile's parameters (checked).
    #[must_use]
    pub fn new(points: &[Vec2; COUNT], params: &FrontalParams) -> Self {
        let centre = points.iter().sum::<Vec2>() / COUNT as f32;
        let iod = points[36].distance(points[45]).max(1e-3);
        let mean = RIGID.iter().map(|&i| params.depth[i]).sum::<f32>() / RIGID.len() as f32;
        let d = params.camera_distance * iod;
        let frontal_factor: [f32; COUNT] = std::array::from_fn(|i| d / (d - (params.depth[i] - mean) * iod));
        // The calibration saw the face frontally in perspective: undo that for the 3D model.
        let model = std::array::from_fn(|i| {
            ((points[i] - centre) / frontal_factor[i]).extend((params.depth[i] - mean) * iod)
        });
        Self { model, frontal_factor, distance_px: d }
    }
}

/// The head rotation in image axes (x right, y down, z towards the camera): R = Ry(yaw)·Rx(pitch)·
/// Rz(roll), README conventions (roll turns (x, y); pitch turns +z towards +y, face down; yaw
/// turns +z towards +x, nose image-right). Written out, with the yaw sine and cosine that the
/// pitch derivative needs.
#[derive(Clone, Copy, Debug)]
struct Rotation {
    r: Mat3,
    sy: f32,
    cy: f32,
}

impl Rotation {
    fn new(degrees: Vec3) -> Self {
        let [(sy, cy), (sp, cp), (sr, cr)] = degrees.to_array().map(|d| d.to_radians().sin_cos());
        let rows = [
            [cy * cr + sy * sp * sr, cy * sr - sy * sp * cr, sy * cp],
            [-cp * sr, cp * cr, sp],
            [-sy * cr + cy * sp * sr, -sy * sr - cy * sp * cr, cy * cp],
        ];
        Self { r: Mat3::from_cols_array_2d(&rows).transpose(), sy, cy }
    }

    /// `R·p` and its derivatives by yaw, pitch and roll, per degree. With Ky, Kx, Kz the
    /// generators: ∂R/∂yaw = Ky·R, ∂R/∂roll = R·Kz, and ∂R/∂pitch = Ry·Kx·Rx·Rz, whose middle row is
    /// Rx·Rz's last, `sy·R₀ + cy·R₂`.
    fn apply(&self, p: Vec3) -> (Vec3, [Vec3; 3]) {
        let v = self.r * p;
        let per_degree = std::f32::consts::PI / 180.0;
        let yaw = Vec3::new(v.z, 0.0, -v.x);
        let pitch = Vec3::new(-self.sy * v.y, self.sy * v.x + self.cy * v.z, -self.cy * v.y);
        let roll = self.r * Vec3::new(p.y, -p.x, 0.0);
        (v, [yaw * per_degree, pitch * per_degree, roll * per_degree])
    }
}

/// A rigid fit: the head rotation, and the scale and offset with which the projected model meets
/// the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidFit {
    /// The head rotation (degrees, README conventions).
    pub pose: HeadPose,
    /// Image pixels per model pixel.
    pub scale: f32,
    /// Image position of the model's origin.
    pub offset: Vec2,
}

/// Fits the head rotation that projects `face`'s [`RIGID`] points onto `lm`'s: Gauss–Newton on
/// (yaw, pitch, roll, scale) from `start`; the offset, which enters linearly, is eliminated by
/// centring both point sets.
#[must_use]
pub fn fit_rigid(lm: &Landmarks, face: &NeutralFace, start: &HeadPose) -> RigidFit {
    const N: usize = RIGID.len();
    let q: [Vec2; N] = RIGID.map(|i| lm.point(i));
    let q_mean = q.iter().sum::<Vec2>() / N as f32;
    let qc: [Vec2; N] = q.map(|x| x - q_mean);
    let d = face.distance_px;
    let mut angles = Vec3::new(start.yaw, start.pitch, start.roll);
    let (mut scale, mut p_mean) = (f32::NAN, Vec2::ZERO);
    // The offset and scale are those before the last step: off by a shift and a zoom of the whole
    // face, which no ratio sees.
    for _ in 0..RIGID_STEPS {
        let rotation = Rotation::new(angles);
        // Projected points and their derivatives by yaw, pitch, roll: columns 0–2, points in 3.
        let mut cols = [[Vec2::ZERO; N]; 4];
        let mut means = [Vec2::ZERO; 4];
        for (k, &i) in RIGID.iter().enumerate() {
            let (v, dv) = rotation.apply(face.model[i]);
            let factor = d / (d - v.z);
            let xy = v.truncate() * factor;
            let depth = factor * factor / d;
            for axis in 0..3 {
                cols[axis][k] = dv[axis].truncate() * factor + xy * (depth * dv[axis].z);
            }
            cols[3][k] = xy;
        }
        for (col, mean) in cols.iter_mut().zip(&mut means) {
            *mean = col.iter().sum::<Vec2>() / N as f32;
            col.iter_mut().for_each(|x| *x -= *mean);
        }
        p_mean = means[3];
        if scale.is_nan() {
            let pp: f32 = cols[3].iter().map(|x| x.length_squared()).sum();
            scale = if pp > 0.0 {
                cols[3].iter().zip(&qc).map(|(a, b)| a.dot(*b)).sum::<f32>() / pp
            } else {
                1.0
            };
        }
        for col in &mut cols[..3] {
            col.iter_mut().for_each(|x| *x *= scale);
        }
        let (mut jtj, mut jtr) = ([[0.0_f32; 4]; 4], [0.0_f32; 4]);
        for k in 0..N {
            let residual = cols[3][k] * scale - qc[k];
            for a in 0..4 {
                jtr[a] += cols[a][k].dot(residual);
                for b in a..4 {
                    jtj[a][b] += cols[a][k].dot(cols[b][k]);
                }
            }
        }
        // Symmetric: the lower triangle from the upper one.
        let jtj = Mat4::from_cols_array_2d(&std::array::from_fn(|a| {
            std::array::from_fn(|b| if b < a { jtj[b][a] } else { jtj[a][b] })
        }));
        if jtj.determinant().abs() < 1e-12 {
            break;
        }
        let step = jtj.inverse() * Vec4::from_array(jtr);
        let turn = step.truncate().clamp(Vec3::splat(-10.0), Vec3::splat(10.0));
        angles -= turn;
        scale -= step.w;
        if turn.abs().max_element() < 1.0 {
            break;
        }
    }
    if scale.is_nan() {
        scale = 1.0;
    }
    RigidFit {
        pose: HeadPose::from_degrees(angles.x, angles.y, angles.z),
        scale,
        offset: q_mean - scale * p_mean,
    }
}

/// The fit's rotation as the per-point unprojection needs it: rows x and y, and row z.
struct Unproject {
    r: Mat3,
    inv_scale: f32,
    offset: Vec2,
    d: f32,
}

impl Unproject {
    fn new(fit: &RigidFit, face: &NeutralFace) -> Option<Self> {
        let r = Rotation::new(Vec3::new(fit.pose.yaw, fit.pose.pitch, fit.pose.roll)).r;
        let a = Mat2::from_cols(r.x_axis.truncate(), r.y_axis.truncate());
        (a.determinant().abs() >= 0.1 && fit.scale.abs() >= 1e-6).then(|| Self {
            r,
            inv_scale: 1.0 / fit.scale,
            offset: fit.offset,
            d: face.distance_px,
        })
    }

    /// Image point `q` at model depth `z`, unprojected through the rotation and reprojected
    /// frontally (times `frontal_factor`, the point's `d / (d − z)`).
    fn frontal(&self, q: Vec2, z: f32, frontal_factor: f32) -> Vec2 {
        let (r, d) = (&self.r, self.d);
        let u = (q - self.offset) * self.inv_scale;
        // u·(d − z') = d·(x', y') with (x', y', z') = R·(x, y, z): linear in (x, y).
        let row = |k: usize| r.row(k);
        let (rx, ry, rz) = (row(0), row(1), row(2));
        let m00 = d * rx.x + u.x * rz.x;
        let m01 = d * rx.y + u.x * rz.y;
        let m10 = d * ry.x + u.y * rz.x;
        let m11 = d * ry.y + u.y * rz.y;
        let b0 = u.x * (d - rz.z * z) - d * rx.z * z;
        let b1 = u.y * (d - rz.z * z) - d * ry.z * z;
        let det = m00 * m11 - m01 * m10;
        Vec2::new(m11 * b0 - m01 * b1, m00 * b1 - m10 * b0) * (frontal_factor / det)
    }
}

/// `lm` turned back to frontal by `fit`, in the neutral face's centred coordinates; `None` when
/// the rotation is too oblique to invert.
#[must_use]
pub fn frontalise(lm: &Landmarks, face: &NeutralFace, fit: &RigidFit) -> Option<Landmarks> {
    let un = Unproject::new(fit, face)?;
    lm.map(|i, q| un.frontal(q, face.model[i].z, face.frontal_factor[i])).ok()
}

/// For the depth fit: landmark `i` of `lm` turned back to frontal by `fit`, its error against the
/// neutral point, and the error's derivative with respect to the point's depth (per model pixel).
#[must_use]
pub fn depth_residual(lm: &Landmarks, face: &NeutralFace, fit: &RigidFit, i: usize) -> (Vec2, Vec2) {
    let Some(un) = Unproject::new(fit, face) else { return (Vec2::ZERO, Vec2::ZERO) };
    let d = face.distance_px;
    let at = |z: f32| un.frontal(lm.point(i), z, d / (d - z));
    let z = face.model[i].z;
    let neutral = face.model[i].truncate() * face.frontal_factor[i];
    let h = 1e-2 * d / 6.0;
    (at(z) - neutral, (at(z + h) - at(z - h)) / (2.0 * h))
}
