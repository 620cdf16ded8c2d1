//! The 51 morph targets as displacement fields: per shape, each skin vertex slides along the
//! skin (lids, brows, cheeks), moves freely (lips, puff) and/or turns with the jaw, each scaled by
//! a smooth mask; gaze turns iris and pupil. `_L` shapes are authored on the +X side, `_R`
//! shapes (and `JawRight`, `MouthRight`) are their exact reflections.
//!
//! Motions follow the FACS table in `docs/head-anatomy.md` (Ekman & Friesen action units).

use glam::DVec3;

use crate::blendshape::{Blendshape, Side};

use super::eyes;
use super::model::Model;
use super::mouth::{self, open_jaw, smoothstep, upper_side};
use super::sculpt::{self, MOUTH_Y};
use super::skin::{self, Margin};

/// Whether `shape` is authored directly (the others are reflections of their mirror).
#[must_use]
pub fn is_authored(shape: Blendshape) -> bool {
    shape.side() != Side::Right && shape != Blendshape::JawRight && shape != Blendshape::MouthRight
}

/// How one skin vertex moves under one shape at weight 1.
#[derive(Clone, Copy, Debug, Default)]
struct Motion {
    /// Along the skin (the result is projected back onto the surface).
    slide: DVec3,
    /// Straight displacement after the slide.
    free: DVec3,
    /// Share of the jaw opening (a rotation about the hinge).
    jaw_open: f64,
}

/// Displaced positions of every part (skin, brows, sclera, iris, pupil, mouth) for an authored
/// shape at weight 1. Brows follow the displaced skin along its recomputed normals.
#[must_use]
pub fn displaced(model: &Model, shape: Blendshape) -> Vec<Vec<DVec3>> {
    let skin = &model.skin;
    let skin_positions: Vec<DVec3> = (0..skin.closed.len())
        .map(|v| {
            let m = skin_motion(model, shape, v);
            let p = skin.part.positions[v];
            let slid = if m.slide == DVec3::ZERO { p } else { sculpt::project(p + m.slide) };
            let moved = slid + m.free;
            if m.jaw_open == 0.0 {
                moved
            } else {
                open_jaw(moved, m.jaw_open)
            }
        })
        .collect();
    let skin_normals = skin.part.normals_of(&skin_positions);
    let brows = model.brows.place(&skin_positions, &skin_normals);
    let (pitch, yaw) = match shape {
        Blendshape::EyeUpL => (-0.35, 0.0),
        Blendshape::EyeDownL => (0.35, 0.0),
        Blendshape::EyeInL => (0.0, -0.4),
        Blendshape::EyeOutL => (0.0, 0.4),
        _ => (0.0, 0.0),
    };
    let (iris, pupil) = if pitch == 0.0 && yaw == 0.0 {
        (model.eyes.iris.positions.clone(), model.eyes.pupil.positions.clone())
    } else {
        (
            eyes::gaze(&model.eyes.iris.positions, pitch, yaw),
            eyes::gaze(&model.eyes.pupil.positions, pitch, yaw),
        )
    };
    let cavity = model.cavity.positions.iter().map(|&p| cavity_motion(shape, p)).collect();
    vec![skin_positions, brows, model.eyes.sclera.positions.clone(), iris, pupil, cavity]
}

fn cavity_motion(shape: Blendshape, p: DVec3) -> DVec3 {
    let w = mouth::cavity_jaw_weight(p);
    match shape {
        Blendshape::JawOpen => open_jaw(p, w),
        Blendshape::JawLeft => p + DVec3::new(0.009, 0.0, 0.0) * w,
        Blendshape::JawFwd => p + DVec3::new(0.0, 0.0, 0.008) * w,
        Blendshape::MouthLeft => p + DVec3::new(0.006, 0.0, 0.0),
        _ => p,
    }
}

fn skin_motion(model: &Model, shape: Blendshape, v: usize) -> Motion {
    use Blendshape::*;
    let skin = &model.skin;
    let c = skin.closed[v];
    let p = skin.part.positions[v];
    let front = smoothstep(0.0, 0.04, c.z);
    // A smooth bump of compact support in the frontal (x, y) plane, below and above its centre
    // with different reaches.
    let bump = |x: f64, cx: f64, cy: f64, rx: f64, ry_below: f64, ry_above: f64| {
        let ry = if c.y < cy { ry_below } else { ry_above };
        let q = ((x - cx) / rx).powi(2) + ((c.y - cy) / ry).powi(2);
        let k = (1.0 - q).max(0.0);
        k * k * front
    };
    let blob = |cx, cy, rx, ry_below, ry_above| bump(c.x, cx, cy, rx, ry_below, ry_above);
    // The same bump on both sides of the face, for centre shapes.
    let blob_both = |cx, cy, rx, ry_below, ry_above| bump(c.x.abs(), cx, cy, rx, ry_below, ry_above);
    let up = DVec3::Y;
    let upper = upper_side(skin, v);
    let lower = 1.0 - upper;
    let jaw = mouth::jaw_weight(skin, v);
    let (lid_upper, lid_lower) = lid_shares(model, v);
    let lid = |upper_share: f64, lower_share: f64| up * (upper_share * lid_upper + lower_share * lid_lower);
    let corner = blob(sculpt::MOUTH_HALF_WIDTH_M, MOUTH_Y, 0.03, 0.026, 0.026);
    let lip_edge = blob(0.0, MOUTH_Y, 0.03, 0.008, 0.008);
    let mut m = Motion::default();
    match shape {
        EyeBlinkL => {
            // The upper margin slides exactly onto the lower margin: the aperture closes.
            if let Some(s) = lid_span(model, v) {
                let dy = skin.side_of_slit(v, skin.eye_row);
                if dy > 0.0 {
                    let closing = skin::upper_lid_opening(s) + skin::lower_lid_opening(s);
                    m.slide = -up * closing * skin::falloff(dy, skin::UPPER_LID_REACH_M);
                }
            }
        }
        EyeSquintL => m.slide = lid(-0.2, 0.55),
        EyeOpenL => m.slide = lid(0.45, -0.1),
        EyeUpL => m.slide = lid(0.3, 0.15),
        EyeDownL => m.slide = lid(-0.35, -0.1),
        EyeInL | EyeOutL => {}
        BrowsDL => {
            let k = blob(0.03, 0.021, 0.032, 0.013, 0.03);
            m.slide = DVec3::new(-0.004, -0.005, 0.0) * k;
            m.free = DVec3::new(0.0, 0.0, 0.0015) * k;
        }
        BrowsUC => m.slide = up * 0.0065 * blob_both(0.012, 0.024, 0.02, 0.014, 0.04),
        BrowsUL => m.slide = up * 0.006 * blob(0.045, 0.024, 0.026, 0.014, 0.04),
        JawOpen => m.jaw_open = jaw,
        LipsTogether => {
            let lower_lip = blob(0.0, MOUTH_Y - 0.004, 0.034, 0.016, 0.016) * lower;
            m.jaw_open = -0.6 * lower_lip;
            m.free = DVec3::new(0.0, -0.013, 0.0) * blob(0.0, MOUTH_Y + 0.004, 0.034, 0.016, 0.016) * upper;
        }
        JawLeft => m.free = DVec3::new(0.009, 0.0, 0.0) * jaw,
        JawFwd => m.free = DVec3::new(0.0, 0.0, 0.008) * jaw,
        LipsUpperUpL => {
            m.free =
                DVec3::new(0.0, 0.0045, 0.001) * blob(0.011, MOUTH_Y + 0.004, 0.018, 0.014, 0.014) * upper;
        }
        LipsLowerDownL => {
            m.free =
                DVec3::new(0.0, -0.005, 0.0005) * blob(0.011, MOUTH_Y - 0.005, 0.018, 0.014, 0.014) * lower;
        }
        LipsUpperClose => m.free = DVec3::new(0.0, 0.003, -0.005) * lip_edge * upper,
        LipsLowerClose => m.free = DVec3::new(0.0, -0.0035, -0.005) * lip_edge * lower,
        MouthSmileL => {
            m.free = DVec3::new(0.004, 0.007, -0.004) * corner;
            m.slide = up * 0.003 * blob(0.04, -0.035, 0.025, 0.02, 0.02);
        }
        MouthDimpleL => m.free = DVec3::new(0.002, 0.0, -0.006) * corner,
        LipsStretchL => m.free = DVec3::new(0.008, -0.002, -0.002) * corner,
        MouthFrownL => m.free = DVec3::new(0.001, -0.006, 0.0) * corner,
        MouthPressL => {
            let lips = blob(0.012, MOUTH_Y, 0.024, 0.012, 0.012);
            m.free = DVec3::new(0.0, -0.0012 * upper + 0.0012 * lower, -0.001) * lips;
        }
        LipsPucker => {
            let k = blob(0.0, MOUTH_Y, 0.036, 0.026, 0.026);
            m.free = DVec3::new(-0.35 * p.x, 0.0, 0.009) * k;
        }
        LipsFunnel => {
            let k = blob(0.0, MOUTH_Y, 0.036, 0.026, 0.026);
            m.free = DVec3::new(-0.25 * p.x, 0.0, 0.007) * k + up * 0.003 * lip_edge * (upper - lower);
        }
        MouthLeft => m.free = DVec3::new(0.009, 0.0, 0.0) * blob(0.0, MOUTH_Y, 0.045, 0.03, 0.03),
        ChinLowerRaise => {
            m.free = DVec3::new(0.0, 0.004, 0.002) * blob(0.0, -0.092, 0.03, 0.03, 0.03) * lower
        }
        ChinUpperRaise => {
            m.free = DVec3::new(0.0, 0.0025, 0.003) * blob(0.0, MOUTH_Y + 0.006, 0.03, 0.016, 0.016) * upper;
        }
        SneerL => {
            m.slide = up * 0.004 * blob(0.014, -0.034, 0.014, 0.016, 0.016);
            m.free = up * 0.0025 * blob(0.012, MOUTH_Y + 0.006, 0.016, 0.012, 0.012) * upper;
        }
        Puff => {
            let k = blob_both(0.038, -0.058, 0.028, 0.03, 0.03);
            m.free = model.skin_normals[v] * 0.011 * k;
        }
        CheekSquintL => m.slide = up * 0.004 * blob(0.038, -0.02, 0.028, 0.022, 0.022) + lid(0.0, 0.35),
        _ => {}
    }
    m
}

/// Position along the +X eye's slit for a vertex near it, if its column is inside the span.
fn lid_span(model: &Model, v: usize) -> Option<f64> {
    let skin = &model.skin;
    if skin.closed[v].x <= 0.0 || skin.row_of[v] == usize::MAX {
        return None;
    }
    if skin.rows[skin.row_of[v]].elevation_rad != 0.0 {
        return None;
    }
    skin.eye_span(skin.azimuth_of[v])
}

/// The +X eye's upper and lower lid openings at vertex `v`, scaled by how much of the margin's
/// motion the vertex shares (0 away from the lids).
fn lid_shares(model: &Model, v: usize) -> (f64, f64) {
    let skin = &model.skin;
    let Some(s) = lid_span(model, v) else { return (0.0, 0.0) };
    let dy = skin.side_of_slit(v, skin.eye_row);
    if dy > 0.0 || skin.margin[v] == Margin::UpperLid {
        (skin::upper_lid_opening(s) * skin::falloff(dy, skin::UPPER_LID_REACH_M), 0.0)
    } else {
        (0.0, skin::lower_lid_opening(s) * skin::falloff(dy, skin::LOWER_LID_REACH_M))
    }
}
