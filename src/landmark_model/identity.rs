//! Identity: seven shape parameters that vary the face the way people differ, each a smooth
//! spatial warp of model-space points, applied identically to landmark anchors and to meshes.
//!
//! Every parameter is a dimensionless fraction (0 = the avatar as built). The warps are placed by
//! a [`FaceFrame`] measured on the avatar's neutral anchors, so they work on any avatar with
//! landmarks. Each warp is a displacement field: a linear stretch times a smooth mask (Gaussian
//! bumps around the eyes, nose and mouth; logistic ramps for the lower face), so the map is C∞ and,
//! for the documented range, has a positive Jacobian (no fold-overs).

use glam::{Mat3, Vec3};

use crate::avatar::PosedMesh;

use super::frame::FaceFrame;

/// The shape parameters, fractions of the avatar's own measurements.
/// # Example
/// ```
/// use yanimoji::Identity;
/// let wide = Identity { face_width: 0.05, ..Identity::NEUTRAL };
/// assert!(!wide.is_neutral() && Identity::NEUTRAL.is_neutral());
/// assert_eq!(Identity::random(1, 2), Identity::random(1, 2));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Identity {
    /// Whole-head width about the mid-plane (0.05 = 5 % wider).
    pub face_width: f32,
    /// Lower face (below the eyes) length.
    pub face_length: f32,
    /// Inner eye corner gap: each eye moves outwards by half this fraction of the gap.
    pub eye_spacing: f32,
    /// Eye region scale about each eye centre.
    pub eye_size: f32,
    /// Nose length from the nasion down.
    pub nose_length: f32,
    /// Mouth width about its centre.
    pub mouth_width: f32,
    /// Lower jaw width below the mouth.
    pub jaw_width: f32,
}

/// The identity prior: standard deviations of the seven parameters (the generator draws
/// independent normals truncated at ±2σ; the solver's calibration uses them as its prior). Chosen so
/// that ±2σ spans everyday adult variation of these proportions (roughly ±10 % face width and
/// length, ±16 % eye gap); they are design values, not anthropometric measurements.
pub const SIGMA: Identity = Identity {
    face_width: 0.05,
    face_length: 0.05,
    eye_spacing: 0.08,
    eye_size: 0.08,
    nose_length: 0.10,
    mouth_width: 0.08,
    jaw_width: 0.06,
};

impl Identity {
    /// The avatar as built: the identity warp.
    pub const NEUTRAL: Identity = Identity {
        face_width: 0.0,
        face_length: 0.0,
        eye_spacing: 0.0,
        eye_size: 0.0,
        nose_length: 0.0,
        mouth_width: 0.0,
        jaw_width: 0.0,
    };

    /// The seven values in declaration order.
    #[must_use]
    pub fn to_array(&self) -> [f32; 7] {
        [
            self.face_width,
            self.face_length,
            self.eye_spacing,
            self.eye_size,
            self.nose_length,
            self.mouth_width,
            self.jaw_width,
        ]
    }

    /// From the seven values in declaration order.
    #[must_use]
    pub fn from_array(a: [f32; 7]) -> Self {
        Identity {
            face_width: a[0],
            face_length: a[1],
            eye_spacing: a[2],
            eye_size: a[3],
            nose_length: a[4],
            mouth_width: a[5],
            jaw_width: a[6],
        }
    }

    /// Whether this is the identity warp.
    #[must_use]
    pub fn is_neutral(&self) -> bool {
        *self == Self::NEUTRAL
    }

    /// The warp of this identity on a face measured by `frame`.
    #[must_use]
    pub fn warp(&self, frame: &FaceFrame) -> IdentityWarp {
        IdentityWarp { identity: *self, frame: *frame }
    }
}

/// An identity placed on a face: a smooth map of model-space points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdentityWarp {
    identity: Identity,
    frame: FaceFrame,
}

fn bump(p: Vec3, centre: Vec3, radius: f32) -> f32 {
    (-(p - centre).length_squared() / (2.0 * radius * radius)).exp()
}

fn logistic(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// A smooth `min(x, 0)`: k·ln(1 + e^{x/k}) − x reflected, with softness `k`.
fn soft_negative_part(x: f32, k: f32) -> f32 {
    let t = x / k;
    if t > 20.0 {
        0.0
    } else {
        x - k * t.exp().ln_1p()
    }
}

impl IdentityWarp {
    /// The identity it applies.
    #[must_use]
    pub fn identity(&self) -> Identity {
        self.identity
    }

    /// The displacement at `p`.
    #[must_use]
    pub fn displacement(&self, p: Vec3) -> Vec3 {
        let (id, f) = (&self.identity, &self.frame);
        let mut d = Vec3::ZERO;
        let dx = p.x - f.midline_x;
        if id.face_width != 0.0 {
            d.x += id.face_width * dx;
        }
        if id.face_length != 0.0 {
            // Stretches y below the eye line; softness a tenth of the face height.
            d.y += id.face_length * soft_negative_part(p.y - f.eye_y, 0.1 * f.face_height);
        }
        // 0.6 eye widths: the bump of one eye is below 0.2 % at the other eye.
        let eye_radius = 0.6 * f.eye_width;
        if id.eye_spacing != 0.0 {
            let half_shift = 0.5 * id.eye_spacing * f.inner_eye_gap;
            // Right eye (−X) moves to −X, left eye to +X; the bumps cancel on the mid-plane.
            d.x +=
                half_shift * (bump(p, f.eye_centres[1], eye_radius) - bump(p, f.eye_centres[0], eye_radius));
        }
        if id.eye_size != 0.0 {
            for &c in &f.eye_centres {
                d += id.eye_size * (p - c) * bump(p, c, eye_radius);
            }
        }
        if id.nose_length != 0.0 {
            d.y += id.nose_length * (p.y - f.nasion.y) * bump(p, f.nose_centre, 0.6 * f.nose_length);
        }
        if id.mouth_width != 0.0 {
            d.x +=
                id.mouth_width * (p.x - f.mouth_centre.x) * bump(p, f.mouth_centre, 1.2 * f.mouth_half_width);
        }
        if id.jaw_width != 0.0 {
            // 1 below the mouth, 0 above the nose base.
            let ramp_height = (f.nose_base_y - f.mouth_centre.y).abs().max(1e-3);
            let low = logistic((0.5 * (f.nose_base_y + f.mouth_centre.y) - p.y) / (0.25 * ramp_height));
            d.x += id.jaw_width * dx * low;
        }
        d
    }

    /// The warped point.
    #[must_use]
    pub fn apply(&self, p: Vec3) -> Vec3 {
        p + self.displacement(p)
    }

    /// Warps points in place.
    pub fn apply_all(&self, points: &mut [Vec3]) {
        if self.identity.is_neutral() {
            return;
        }
        for p in points {
            *p = self.apply(*p);
        }
    }

    /// The Jacobian of the warp at `p`, by central differences (step 0.1 mm; the warp is smooth
    /// on the scale of centimetres, so the error is far below f32 noise in normals).
    #[must_use]
    pub fn jacobian(&self, p: Vec3) -> Mat3 {
        let h = 1e-4;
        let column = |axis: Vec3| (self.apply(p + axis * h) - self.apply(p - axis * h)) / (2.0 * h);
        Mat3::from_cols(column(Vec3::X), column(Vec3::Y), column(Vec3::Z))
    }

    /// Warps a mesh: positions through the map, normals by the inverse transpose of its Jacobian
    /// (renormalised), so shading follows the warped surface exactly.
    pub fn warp_mesh(&self, mesh: &mut PosedMesh) {
        if self.identity.is_neutral() {
            return;
        }
        for (p, n) in mesh.positions.iter_mut().zip(mesh.normals.iter_mut()) {
            let j = self.jacobian(*p);
            *n = (j.inverse().transpose() * *n).normalize_or_zero();
            *p = self.apply(*p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> FaceFrame {
        FaceFrame {
            midline_x: 0.0,
            eye_centres: [Vec3::new(-0.032, 0.03, 0.07), Vec3::new(0.032, 0.03, 0.07)],
            eye_width: 0.03,
            inner_eye_gap: 0.035,
            nasion: Vec3::new(0.0, 0.035, 0.085),
            nose_centre: Vec3::new(0.0, 0.01, 0.095),
            nose_length: 0.05,
            mouth_centre: Vec3::new(0.0, -0.035, 0.085),
            mouth_half_width: 0.027,
            eye_y: 0.03,
            nose_base_y: -0.015,
            face_height: 0.13,
        }
    }

    #[test]
    fn neutral_is_the_identity_map() {
        let w = Identity::NEUTRAL.warp(&frame());
        let p = Vec3::new(0.01, -0.02, 0.08);
        assert_eq!(w.apply(p), p);
    }

    #[test]
    fn each_parameter_moves_what_its_name_says() {
        let f = frame();
        let one = |set: fn(&mut Identity)| {
            let mut id = Identity::NEUTRAL;
            set(&mut id);
            id.warp(&f)
        };
        let left_eye = f.eye_centres[1];
        let w = one(|i| i.eye_spacing = 0.2);
        assert!(w.apply(left_eye).x > left_eye.x + 0.003);
        assert!(w.apply(f.eye_centres[0]).x < f.eye_centres[0].x - 0.003);
        assert!(w.apply(Vec3::new(0.0, 0.0, 0.09)).x.abs() < 1e-7, "mid-plane stays");
        let w = one(|i| i.face_width = 0.1);
        assert!((w.apply(Vec3::new(0.07, 0.0, 0.0)).x - 0.077).abs() < 1e-6);
        let w = one(|i| i.face_length = 0.1);
        let chin = Vec3::new(0.0, -0.1, 0.06);
        assert!(w.apply(chin).y < chin.y - 0.011, "chin drops by about 10 % of its 13 cm drop");
        assert!((w.apply(Vec3::new(0.0, 0.1, 0.0)).y - 0.1).abs() < 1e-4, "forehead stays");
        let w = one(|i| i.nose_length = 0.2);
        let tip = Vec3::new(0.0, -0.005, 0.11);
        assert!(w.apply(tip).y < tip.y - 0.003);
        let w = one(|i| i.mouth_width = 0.2);
        let corner = Vec3::new(0.027, -0.035, 0.08);
        assert!(w.apply(corner).x > corner.x + 0.002);
        let w = one(|i| i.jaw_width = 0.1);
        let jaw = Vec3::new(0.06, -0.07, 0.0);
        assert!((w.apply(jaw).x - 0.066).abs() < 3e-4);
        assert!((w.apply(Vec3::new(0.06, 0.04, 0.0)).x - 0.06).abs() < 1e-4, "upper face stays");
        let w = one(|i| i.eye_size = 0.2);
        let corner = left_eye + Vec3::new(0.015, 0.0, 0.0);
        assert!(w.apply(corner).x > corner.x + 0.001);
        assert!((w.apply(left_eye) - left_eye).length() < 1e-4, "the eye centre stays");
    }

    #[test]
    fn extreme_identities_never_fold_space() {
        let f = frame();
        let id = Identity::from_array(SIGMA.to_array().map(|s| 2.0 * s));
        let neg = Identity::from_array(SIGMA.to_array().map(|s| -2.0 * s));
        for w in [id.warp(&f), neg.warp(&f)] {
            for i in 0..2000 {
                let t = i as f32;
                let p = Vec3::new((t * 0.37).sin() * 0.09, (t * 0.23).cos() * 0.12, (t * 0.11).sin() * 0.1);
                let det = w.jacobian(p).determinant();
                // A fold-over is det ≤ 0; shrinking an eye by 16 % alone gives 0.84³ ≈ 0.59.
                assert!(det > 0.3, "at {p}: {det}");
            }
        }
    }

    #[test]
    fn mesh_normals_follow_the_warp() {
        // A plane z = 0 sheared by the warp: its warped normal must be perpendicular to the
        // warped surface's tangents.
        let f = frame();
        let w = Identity { face_width: 0.1, eye_size: 0.15, nose_length: 0.2, ..Identity::NEUTRAL }.warp(&f);
        let p = Vec3::new(0.02, 0.02, 0.07);
        let n = Vec3::new(0.3, 0.2, 1.0).normalize();
        let t1 = n.any_orthonormal_vector();
        let t2 = n.cross(t1);
        let mut mesh = PosedMesh { positions: vec![p], normals: vec![n] };
        w.warp_mesh(&mut mesh);
        let h = 1e-4;
        for t in [t1, t2] {
            let tangent = (w.apply(p + t * h) - w.apply(p - t * h)).normalize();
            assert!(mesh.normals[0].dot(tangent).abs() < 1e-3, "{}", mesh.normals[0].dot(tangent));
        }
        assert!((mesh.positions[0] - w.apply(p)).length() < 1e-7);
    }
}
