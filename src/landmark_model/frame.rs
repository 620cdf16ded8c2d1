//! Where identity warps act on an avatar: eye, nose and mouth centres and sizes, measured once on
//! its neutral, unposed landmark anchors (index meanings from `docs/faces.md` §1).

use glam::Vec3;

/// Where the warps act, measured once on an avatar's neutral, unposed anchors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceFrame {
    /// x of the mid-plane.
    pub midline_x: f32,
    /// Centres of the subject's right (36–41) and left (42–47) eyes.
    pub eye_centres: [Vec3; 2],
    /// Width of one eye, corner to corner (36–39).
    pub eye_width: f32,
    /// Gap between the inner eye corners (39–42).
    pub inner_eye_gap: f32,
    /// The nasion (27).
    pub nasion: Vec3,
    /// Centre of the nose (between 27 and 33).
    pub nose_centre: Vec3,
    /// Nasion to subnasale (27–33) length.
    pub nose_length: f32,
    /// Centre of the outer lip ring (48–59).
    pub mouth_centre: Vec3,
    /// Half the corner-to-corner mouth width (48–54).
    pub mouth_half_width: f32,
    /// y of the eyes and of the subnasale (33).
    pub eye_y: f32,
    /// See `eye_y`.
    pub nose_base_y: f32,
    /// Brow line (17–26 mean) to chin (8) height.
    pub face_height: f32,
}

fn mean(points: &[Vec3]) -> Vec3 {
    points.iter().copied().sum::<Vec3>() / points.len() as f32
}

impl FaceFrame {
    /// Measures the frame on neutral anchors.
    #[must_use]
    pub fn measure(anchors: &[Vec3; 68]) -> Self {
        let mid = [27, 28, 29, 30, 33, 51, 57, 8];
        let midline_x = mid.iter().map(|&i| anchors[i].x).sum::<f32>() / mid.len() as f32;
        let eye_centres = [mean(&anchors[36..42]), mean(&anchors[42..48])];
        let brow_y = mean(&anchors[17..27]).y;
        Self {
            midline_x,
            eye_centres,
            eye_width: anchors[36].distance(anchors[39]).max(1e-4),
            inner_eye_gap: anchors[39].distance(anchors[42]),
            nasion: anchors[27],
            nose_centre: (anchors[27] + anchors[33]) * 0.5,
            nose_length: anchors[27].distance(anchors[33]).max(1e-4),
            mouth_centre: mean(&anchors[48..60]),
            mouth_half_width: (0.5 * anchors[48].distance(anchors[54])).max(1e-4),
            eye_y: 0.5 * (eye_centres[0].y + eye_centres[1].y),
            nose_base_y: anchors[33].y,
            face_height: (brow_y - anchors[8].y).abs().max(1e-3),
        }
    }
}
