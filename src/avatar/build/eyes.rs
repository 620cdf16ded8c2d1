//! The eyeballs: sclera spheres, iris rings and pupil discs for both eyes, and the gaze rotation
//! of iris and pupil about the eyeball centre.

use glam::{DQuat, DVec3};

use super::mesh::{polar_lattice, reflect, FrontPole, Part};
use super::sculpt::{EYEBALL_RADIUS_M, EYE_CENTRE};

const SEGMENTS: usize = 28;
/// Iris radius, as an angle from the eye's optical axis (≈ 5.8 mm on a 12.5 mm eyeball).
const IRIS_POLAR_RAD: f64 = 0.48;
/// Pupil radius (≈ 2.4 mm).
const PUPIL_POLAR_RAD: f64 = 0.195;

/// The three eyeball parts, each holding the +X eye's vertices first and the −X eye's after.
#[derive(Clone, Debug)]
pub struct Eyes {
    /// White spheres (open at the back, inside the head).
    pub sclera: Part,
    /// Coloured rings just in front of the sclera.
    pub iris: Part,
    /// Black discs just in front of the iris.
    pub pupil: Part,
}

/// Builds both eyes.
#[must_use]
pub fn build() -> Eyes {
    let on_sphere = |radius: f64| {
        move |polar: f64, around: f64| {
            let (s, c) = polar.sin_cos();
            EYE_CENTRE + DVec3::new(s * around.cos(), s * around.sin(), c) * radius
        }
    };
    let sclera = polar_lattice(15, SEGMENTS, (0.12, 2.6), FrontPole::Closed, on_sphere(EYEBALL_RADIUS_M));
    let iris = polar_lattice(
        4,
        SEGMENTS,
        (PUPIL_POLAR_RAD - 0.02, IRIS_POLAR_RAD),
        FrontPole::Open,
        on_sphere(EYEBALL_RADIUS_M + 0.00008),
    );
    let pupil = polar_lattice(
        2,
        SEGMENTS,
        (0.1, PUPIL_POLAR_RAD),
        FrontPole::Closed,
        on_sphere(EYEBALL_RADIUS_M + 0.00016),
    );
    Eyes { sclera: pair(&sclera), iris: pair(&iris), pupil: pair(&pupil) }
}

/// The +X eye's part followed by its mirror image, with the mirror map pairing them.
fn pair(left: &Part) -> Part {
    let n = left.positions.len() as u32;
    let mut part = left.clone();
    part.positions.extend(left.positions.iter().map(|&p| reflect(p)));
    part.triangles.extend(left.triangles.iter().map(|&[a, b, c]| [a + n, c + n, b + n]));
    part.mirror = (n..2 * n).chain(0..n).collect();
    part
}

/// Where the gaze shapes of the +X eye turn it: `pitch_rad` > 0 looks down, `yaw_rad` > 0 looks
/// towards +X (outwards for that eye).
#[must_use]
pub fn gaze(positions: &[DVec3], pitch_rad: f64, yaw_rad: f64) -> Vec<DVec3> {
    let turn = DQuat::from_rotation_y(yaw_rad) * DQuat::from_rotation_x(pitch_rad);
    let half = positions.len() / 2;
    positions
        .iter()
        .enumerate()
        .map(|(i, &p)| if i < half { EYE_CENTRE + turn * (p - EYE_CENTRE) } else { p })
        .collect()
}
