//! A hand-made parametric face for the mapper tests and bench: 68 points in 3D (x image-right =
//! the subject's left, y down, z towards the camera), posed and projected orthographically.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use yanimoji::landmarks::{Landmarks, COUNT};
use yanimoji::mapper::Calibration;

/// Pixels per face unit and the image position of the face origin (near the nasion).
pub const SCALE: f32 = 1.5;
/// Where the face origin lands in the image.
pub const ORIGIN: Vec2 = Vec2::new(320.0, 200.0);

/// The neutral face in face units (~1 mm): a 140-wide, 145-long face.
#[must_use]
pub fn neutral() -> [Vec3; COUNT] {
    let mut p = [Vec3::ZERO; COUNT];
    // 0–16 jaw: half an ellipse from image-left (0) through the chin (8) to image-right (16),
    // further back at the ends than at the chin.
    for (i, q) in p.iter_mut().enumerate().take(17) {
        let a = std::f32::consts::PI * i as f32 / 16.0;
        *q = Vec3::new(-70.0 * a.cos(), -5.0 + 120.0 * a.sin(), -70.0 + 60.0 * a.sin());
    }
    // 17–21 image-left brow (outer → inner), 22–26 image-right brow (inner → outer).
    let brow = [(-55.0, -38.0), (-45.0, -43.0), (-34.0, -45.0), (-23.0, -44.0), (-12.0, -41.0)];
    for (k, &(x, y)) in brow.iter().enumerate() {
        p[17 + k] = Vec3::new(x, y, -12.0);
        p[26 - k] = Vec3::new(-x, y, -12.0);
    }
    // 27–30 nose bridge, 30 the tip.
    for (k, (y, z)) in [(-30.0, 0.0), (-18.0, 8.0), (-6.0, 16.0), (6.0, 25.0)].into_iter().enumerate() {
        p[27 + k] = Vec3::new(0.0, y, z);
    }
    // 31–35 nose base, 33 centre.
    for (k, (x, y, z)) in
        [(-16.0, 16.0, 5.0), (-8.0, 18.0, 10.0), (0.0, 20.0, 12.0), (8.0, 18.0, 10.0), (16.0, 16.0, 5.0)]
            .into_iter()
            .enumerate()
    {
        p[31 + k] = Vec3::new(x, y, z);
    }
    // 36–41 image-left eye: 36 outer, 37–38 upper lid, 39 inner, 40–41 lower lid.
    let eye =
        [(-47.0, -20.0), (-37.0, -25.0), (-27.0, -25.0), (-17.0, -20.0), (-27.0, -15.0), (-37.0, -15.0)];
    for (k, &(x, y)) in eye.iter().enumerate() {
        p[36 + k] = Vec3::new(x, y, -10.0);
    }
    // 42–47 image-right eye, mirrored: 42 inner, 43–44 upper, 45 outer, 46–47 lower.
    for (k, src) in [39, 38, 37, 36, 41, 40].into_iter().enumerate() {
        let q = p[src];
        p[42 + k] = Vec3::new(-q.x, q.y, q.z);
    }
    // 48–59 outer lip: 48 image-left corner, 51 top centre, 54 image-right corner, 57 bottom centre.
    let outer = [
        (-25.0, 45.0),
        (-15.0, 40.0),
        (-6.0, 38.0),
        (0.0, 39.0),
        (6.0, 38.0),
        (15.0, 40.0),
        (25.0, 45.0),
        (15.0, 52.0),
        (6.0, 55.0),
        (0.0, 56.0),
        (-6.0, 55.0),
        (-15.0, 52.0),
    ];
    for (k, &(x, y)) in outer.iter().enumerate() {
        p[48 + k] = Vec3::new(x, y, 12.0 - x.abs() * 0.4);
    }
    // 60–67 inner lip: 60 / 64 corners, 61–63 upper (62 centre), 65–67 lower (66 centre).
    let inner = [
        (-20.0, 45.0),
        (-8.0, 44.0),
        (0.0, 44.0),
        (8.0, 44.0),
        (20.0, 45.0),
        (8.0, 46.0),
        (0.0, 46.0),
        (-8.0, 46.0),
    ];
    for (k, &(x, y)) in inner.iter().enumerate() {
        p[60 + k] = Vec3::new(x, y, 10.0 - x.abs() * 0.4);
    }
    p
}

/// Rotates by the README's head pose (degrees; yaw > 0 nose to image-right, pitch > 0 face down,
/// roll > 0 counter-clockwise on screen) about the face origin, projects and places in the image.
#[must_use]
pub fn project(points: &[Vec3; COUNT], yaw_deg: f32, pitch_deg: f32, roll_deg: f32) -> Landmarks {
    let (sy, cy) = yaw_deg.to_radians().sin_cos();
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let (sr, cr) = roll_deg.to_radians().sin_cos();
    let mut out = [Vec2::ZERO; COUNT];
    for (o, q) in out.iter_mut().zip(points) {
        // R = Ry(yaw)·Rx(pitch)·Rz(roll): roll first, counter-clockwise on screen (image y down).
        let (x, y) = (q.x * cr + q.y * sr, -q.x * sr + q.y * cr);
        // pitch: +z (towards the camera) turns to +y (image down).
        let (y, z) = (y * cp + q.z * sp, -y * sp + q.z * cp);
        // yaw: +z turns to +x (image-right).
        let x = x * cy + z * sy;
        *o = ORIGIN + SCALE * Vec2::new(x, y);
    }
    Landmarks::new(out).expect("finite")
}

/// The neutral face, frontal.
#[must_use]
pub fn frontal() -> Landmarks {
    project(&neutral(), 0.0, 0.0, 0.0)
}

/// Moves the listed points of a copy of `points` by `delta` (face units).
#[must_use]
pub fn moved(points: &[Vec3; COUNT], indices: &[usize], delta: Vec3) -> [Vec3; COUNT] {
    let mut p = *points;
    for &i in indices {
        p[i] += delta;
    }
    p
}

/// Opens the jaw by `amount` face units: chin, lower lip and lower jaw line go down.
#[must_use]
pub fn jaw_open(points: &[Vec3; COUNT], amount: f32) -> [Vec3; COUNT] {
    let mut p = *points;
    for i in [55, 56, 57, 58, 59, 65, 66, 67] {
        p[i].y += amount;
    }
    for (i, q) in p.iter_mut().enumerate().take(13).skip(4) {
        // The jaw line follows in proportion to its distance from the ends.
        q.y += amount * (1.0 - ((i as f32 - 8.0) / 5.0).abs());
    }
    p
}

/// Pulls the image-right mouth corner 54 (the subject's LEFT) out by `out` and up by `up`.
#[must_use]
pub fn corner_image_right(points: &[Vec3; COUNT], out: f32, up: f32) -> [Vec3; COUNT] {
    let mut p = moved(points, &[54], Vec3::new(out, -up, 0.0));
    for i in [53, 55, 64] {
        p[i] += Vec3::new(out * 0.5, -up * 0.5, 0.0);
    }
    p
}

/// Pulls the image-left mouth corner 48 (the subject's RIGHT) out by `out` and up by `up`.
#[must_use]
pub fn corner_image_left(points: &[Vec3; COUNT], out: f32, up: f32) -> [Vec3; COUNT] {
    let mut p = moved(points, &[48], Vec3::new(-out, -up, 0.0));
    for i in [49, 59, 60] {
        p[i] += Vec3::new(-out * 0.5, -up * 0.5, 0.0);
    }
    p
}

/// `frames` neutral frontal frames at 30 fps, as `(t_s, landmarks)`.
#[must_use]
pub fn lead_in(frames: usize) -> Vec<(f64, Landmarks)> {
    (0..frames).map(|i| (i as f64 / 30.0, frontal())).collect()
}

/// The calibration of one second of the still neutral face.
#[must_use]
pub fn calibration() -> Calibration {
    let frames = lead_in(30);
    Calibration::from_lead_in(frames.iter().map(|(t, l)| (*t, l))).expect("one second").calibration
}

/// A synth-style JSON line for `landmarks` at frame `frame`, time `t`.
#[must_use]
pub fn jsonl_line(frame: usize, t: f64, landmarks: &Landmarks) -> String {
    let points: Vec<[f32; 2]> = landmarks.points().iter().map(|p| [p.x, p.y]).collect();
    serde_json::json!({"frame": frame, "t": t, "landmarks": points, "truth": {}, "pose": {"yaw": 0, "pitch": 0, "roll": 0}})
        .to_string()
}
