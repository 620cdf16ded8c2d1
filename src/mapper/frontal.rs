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

use glam::{Mat2, Mat3, Vec2, Vec3};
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

/// One calibrated face as the rigid fit needs it: neutral points (pixels, centred on their
/// centroid), depths and camera distance in the same pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeutralFace {
    points: [Vec2; COUNT],
    depth_px: [f32; COUNT],
    distance_px: f32,
}

impl NeutralFace {
    /// From the calibration's mean lead-in points and the profile's parameters (checked).
    #[must_use]
    pub fn new(points: &[Vec2; COUNT], params: &FrontalParams) -> Self {
        let centre = points.iter().sum::<Vec2>() / COUNT as f32;
        let points = points.map(|p| p - centre);
        let iod = points[36].distance(points[45]).max(1e-3);
        let mean = RIGID.iter().map(|&i| params.depth[i]).sum::<f32>() / RIGID.len() as f32;
        let distance_px = params.camera_distance * iod;
        // The calibration saw the face frontally in perspective: undo that for the 3D model.
        let depth_px: [f32; COUNT] = std::array::from_fn(|i| (params.depth[i] - mean) * iod);
        let points = std::array::from_fn(|i| points[i] * ((distance_px - depth_px[i]) / distance_px));
        Self { points, depth_px, distance_px }
    }

    /// The model point `i` projected for `pose` (before scale and offset).
    fn project(&self, rotation: &Rotation, i: usize) -> Vec2 {
        let (xy, z) = (self.points[i], self.depth_px[i]);
        let depth = rotation.rz.dot(xy) + rotation.cz * z;
        (rotation.a * xy + rotation.b * z) * (self.distance_px / (self.distance_px - depth))
    }
}

/// The head rotation in image axes: `(x', y') = A·(x, y) + b·z`, `z' = rz·(x, y) + cz·z`.
#[derive(Clone, Copy, Debug)]
struct Rotation {
    a: Mat2,
    b: Vec2,
    rz: Vec2,
    cz: f32,
}

impl Rotation {
    fn new(yaw_deg: f32, pitch_deg: f32, roll_deg: f32) -> Self {
        let (sy, cy) = yaw_deg.to_radians().sin_cos();
        let (sp, cp) = pitch_deg.to_radians().sin_cos();
        let (sr, cr) = roll_deg.to_radians().sin_cos();
        // Roll turns (x, y) into (x₁, y₁); pitch turns +z towards +y (face down); yaw turns +z
        // towards +x (nose image-right).
        let x1 = Vec2::new(cr, sr);
        let y1 = Vec2::new(-sr, cr);
        let row_x = x1 * cy - y1 * (sp * sy);
        let row_y = y1 * cp;
        Self {
            a: Mat2::from_cols(Vec2::new(row_x.x, row_y.x), Vec2::new(row_x.y, row_y.y)),
            b: Vec2::new(cp * sy, sp),
            rz: -x1 * sy - y1 * (sp * cy),
            cz: cp * cy,
        }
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

/// For fixed projected points `p`, the least-squares scale and offset onto `q`.
fn scale_offset(p: &[Vec2], q: &[Vec2]) -> (f32, Vec2) {
    let n = p.len() as f32;
    let (pm, qm) = (p.iter().sum::<Vec2>() / n, q.iter().sum::<Vec2>() / n);
    let (mut pq, mut pp) = (0.0, 0.0);
    for (a, b) in p.iter().zip(q) {
        pq += (*a - pm).dot(*b - qm);
        pp += (*a - pm).length_squared();
    }
    let s = if pp > 0.0 { pq / pp } else { 1.0 };
    (s, qm - s * pm)
}

/// Fits the head rotation that projects `face`'s [`RIGID`] points onto `lm`'s: Gauss–Newton on
/// (yaw, pitch, roll) from `start`, with the scale and offset solved in closed form at each step.
#[must_use]
pub fn fit_rigid(lm: &Landmarks, face: &NeutralFace, start: &HeadPose) -> RigidFit {
    const N: usize = RIGID.len();
    let q: [Vec2; N] = RIGID.map(|i| lm.point(i));
    let residuals = |angles: Vec3| {
        let rotation = Rotation::new(angles.x, angles.y, angles.z);
        let p: [Vec2; N] = RIGID.map(|i| face.project(&rotation, i));
        let (s, t) = scale_offset(&p, &q);
        (std::array::from_fn::<Vec2, N, _>(|k| s * p[k] + t - q[k]), s, t)
    };
    let mut angles = Vec3::new(start.yaw, start.pitch, start.roll);
    // Forward differences in degrees; four steps from eq. 14–16's start settle to 1e-3°.
    const H: f32 = 0.05;
    for _ in 0..4 {
        let (r0, _, _) = residuals(angles);
        let columns: [[Vec2; N]; 3] = std::array::from_fn(|k| {
            let (r, _, _) = residuals(angles + Vec3::AXES[k] * H);
            std::array::from_fn(|j| (r[j] - r0[j]) / H)
        });
        let dot = |a: &[Vec2; N], b: &[Vec2; N]| a.iter().zip(b).map(|(x, y)| x.dot(*y)).sum::<f32>();
        let jtj = Mat3::from_cols_array_2d(&std::array::from_fn(|a| {
            std::array::from_fn(|b| dot(&columns[a], &columns[b]))
        }));
        let jtr = Vec3::from_array(std::array::from_fn(|a| dot(&columns[a], &r0)));
        if jtj.determinant().abs() < 1e-9 {
            break;
        }
        angles -= (jtj.inverse() * jtr).clamp(Vec3::splat(-10.0), Vec3::splat(10.0));
    }
    let (_, scale, offset) = residuals(angles);
    RigidFit { pose: HeadPose::from_degrees(angles.x, angles.y, angles.z), scale, offset }
}

/// Point `q` of landmark `i` turned back to frontal at depth `depth_px` (model pixels): unproject
/// through the fitted rotation, reproject frontally.
fn frontal_point(q: Vec2, fit: &RigidFit, rotation: &Rotation, depth_px: f32, distance_px: f32) -> Vec2 {
    let u = (q - fit.offset) / fit.scale;
    let d = distance_px;
    // u·(d − z') = d·(x', y') with (x', y', z') the rotated model point: linear in (x, y).
    let m =
        Mat2::from_cols(rotation.a.col(0) * d + u * rotation.rz.x, rotation.a.col(1) * d + u * rotation.rz.y);
    let xy = m.inverse() * (u * (d - rotation.cz * depth_px) - rotation.b * (d * depth_px));
    xy * (d / (d - depth_px))
}

/// `lm` turned back to frontal by `fit`, in the neutral face's centred coordinates; `None` when
/// the rotation is too oblique to invert.
#[must_use]
pub fn frontalise(lm: &Landmarks, face: &NeutralFace, fit: &RigidFit) -> Option<Landmarks> {
    let rotation = Rotation::new(fit.pose.yaw, fit.pose.pitch, fit.pose.roll);
    if rotation.a.determinant().abs() < 0.1 || fit.scale.abs() < 1e-6 {
        return None;
    }
    lm.map(|i, q| frontal_point(q, fit, &rotation, face.depth_px[i], face.distance_px)).ok()
}

/// For the depth fit: landmark `i` of `lm` turned back to frontal by `fit`, its error against the
/// neutral point, and the error's derivative with respect to the point's depth (per model pixel).
#[must_use]
pub fn depth_residual(lm: &Landmarks, face: &NeutralFace, fit: &RigidFit, i: usize) -> (Vec2, Vec2) {
    let rotation = Rotation::new(fit.pose.yaw, fit.pose.pitch, fit.pose.roll);
    let at = |z: f32| frontal_point(lm.point(i), fit, &rotation, z, face.distance_px);
    let z = face.depth_px[i];
    let neutral = face.points[i] * (face.distance_px / (face.distance_px - z));
    let h = 1e-2 * face.distance_px / 6.0;
    (at(z) - neutral, (at(z + h) - at(z - h)) / (2.0 * h))
}
