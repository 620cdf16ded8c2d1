//! The head's skin surface: a signed distance field sculpted from smooth unions of ellipsoids,
//! sampled along a fixed family of rays, so that every skin point has a ray and skin can slide
//! over the head (lids over the eyeball, brows over the forehead) without leaving the surface.
//!
//! Proportions follow `docs/head-anatomy.md` (an average adult, metres): eyes at y = 0, outer eye
//! corners ≈ 90 mm apart, nose tip ≈ 37 mm in front of the eye corners, chin ≈ 115 mm below the
//! eyes, mouth corners ≈ 58 mm apart.

use glam::DVec3;

/// Centre of the subject's left (+X) eyeball; the right one is its mirror image.
pub const EYE_CENTRE: DVec3 = DVec3::new(0.0335, 0.0, 0.0575);
/// Radius of the eyeball (sclera sphere).
pub const EYEBALL_RADIUS_M: f64 = 0.0125;
/// Radius of the sphere the eyelids lie on, concentric with the eyeball.
pub const LID_RADIUS_M: f64 = 0.013;
/// Height of the line where the lips meet.
pub const MOUTH_Y: f64 = -0.064;
/// Half the mouth width (corner to midline).
pub const MOUTH_HALF_WIDTH_M: f64 = 0.029;
/// The rays start on the vertical axis x = 0, z = `AXIS_Z` (behind the face, so that the face is
/// seen from the axis at a comfortable angle everywhere, even beside the nose).
pub const AXIS_Z: f64 = -0.03;
/// Between these heights the rays are horizontal, from (0, y, `AXIS_Z`); above and below they
/// fan out from the band's end points.
pub const BAND_TOP_Y: f64 = 0.034;
/// Lower end of the horizontal band.
pub const BAND_BOTTOM_Y: f64 = -0.085;

/// A ray of the skin's parameterisation.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Start, on the axis.
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
}

impl Ray {
    /// The ray of a grid row and azimuth: `elevation_rad` is 0 inside the band (where `band_y`
    /// gives the height), positive in the top fan, negative in the bottom fan.
    #[must_use]
    pub fn from_row(band_y: f64, elevation_rad: f64, azimuth_rad: f64) -> Self {
        let (sin_e, cos_e) = elevation_rad.sin_cos();
        let (sin_a, cos_a) = azimuth_rad.abs().sin_cos();
        let sign = if azimuth_rad < 0.0 { -1.0 } else { 1.0 };
        Self {
            origin: DVec3::new(0.0, band_y, AXIS_Z),
            dir: DVec3::new(sign * sin_a * cos_e, sin_e, cos_a * cos_e),
        }
    }

    /// The ray of the family that passes through `q`.
    #[must_use]
    pub fn through(q: DVec3) -> Self {
        let origin_y = q.y.clamp(BAND_BOTTOM_Y, BAND_TOP_Y);
        let origin = DVec3::new(0.0, origin_y, AXIS_Z);
        let mut dir = q - origin;
        if origin_y == q.y {
            dir.y = 0.0;
        }
        Self { origin, dir: dir.normalize() }
    }
}

/// Where a ray leaves the head for the last time (the outermost crossing).
#[must_use]
pub fn surface_on_ray(ray: Ray) -> DVec3 {
    // March inwards from outside with sphere-tracing steps, then bisect the crossing; marching
    // from outside finds the outermost crossing even where the field is not star-shaped.
    let dir = DVec3::new(ray.dir.x.abs(), ray.dir.y, ray.dir.z);
    let at = |t: f64| head_sdf(ray.origin + dir * t);
    let mut outside = 0.3;
    let mut t = outside;
    loop {
        let d = at(t);
        if d < 0.0 || t <= 0.0 {
            break;
        }
        outside = t;
        t -= (0.7 * d).max(2e-4);
    }
    let mut inside = t.max(0.0);
    for _ in 0..40 {
        let mid = 0.5 * (inside + outside);
        if at(mid) < 0.0 {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    let t = 0.5 * (inside + outside);
    let p = ray.origin + dir * t;
    DVec3::new(if ray.dir.x < 0.0 { -p.x } else { p.x }, p.y, p.z)
}

/// The surface point on the ray through `q`: `q` projected onto the skin.
#[must_use]
pub fn project(q: DVec3) -> DVec3 {
    surface_on_ray(Ray::through(q))
}

/// Signed distance (approximately, in metres) to the head's skin; negative inside. Mirror-
/// symmetric by construction: it only sees |x|.
#[must_use]
pub fn head_sdf(p: DVec3) -> f64 {
    let p = DVec3::new(p.x.abs(), p.y, p.z);
    let v = DVec3::new;
    let cranium = ellipsoid(p, v(0.0, 0.03, -0.008), v(0.076, 0.09, 0.094));
    let face = ellipsoid(p, v(0.0, -0.035, 0.012), v(0.066, 0.065, 0.072));
    let jaw = ellipsoid(p, v(0.0, -0.075, 0.02), v(0.055, 0.04, 0.06));
    let chin = ellipsoid(p, v(0.0, -0.1, 0.058), v(0.022, 0.018, 0.02));
    let mut d = smin(cranium, face, 0.03);
    d = smin(d, jaw, 0.025);
    d = smin(d, chin, 0.015);
    let neck_radial = (p.x * p.x + (p.z + 0.018) * (p.z + 0.018)).sqrt() - 0.05;
    let neck = neck_radial.max(-0.185 - p.y).max(p.y + 0.03);
    d = smin(d, neck, 0.02);
    d = smin(d, ellipsoid(p, v(0.0, 0.021, 0.055), v(0.06, 0.013, 0.026)), 0.02);
    d = smin(d, sphere(p, v(0.047, -0.02, 0.04), 0.024), 0.015);
    d = smin(d, ellipsoid(p, v(0.0, -0.062, 0.062), v(0.034, 0.03, 0.03)), 0.015);
    let socket = ellipsoid(p, v(EYE_CENTRE.x, 0.0005, 0.068), v(0.0155, 0.0135, 0.019));
    d = smax(d, -socket, 0.012);
    d = smin(d, sphere(p, EYE_CENTRE, LID_RADIUS_M), 0.009);
    // The upper lid's fold (the orbital fat under the brow): without it the socket above the lid
    // is a trench the brow shades, which a detector reads as the lid.
    let fold = ellipsoid(p, v(EYE_CENTRE.x, 0.009, 0.058), v(0.016, 0.008, 0.012));
    d = smin(d, fold, 0.008);
    // The ear: a flattened lobe on the side of the head with a bowl (the concha) on its outer
    // face; seen from the axis it stays star-shaped, so it is a relief rather than a free flap.
    let ear = ellipsoid(p, v(0.071, -0.014, -0.016), v(0.013, 0.029, 0.016));
    let ear = smax(ear, -sphere(p, v(0.087, -0.017, -0.011), 0.0105), 0.004);
    d = smin(d, ear, 0.006);
    let bridge = round_cone(p, v(0.0, 0.006, 0.078), v(0.0, -0.026, 0.094), 0.006, 0.009);
    let tip = sphere(p, v(0.0, -0.027, 0.091), 0.0105);
    let ala = sphere(p, v(0.0135, -0.033, 0.081), 0.0075);
    let nose = smin(smin(bridge, tip, 0.006), ala, 0.005);
    d = smin(d, nose, 0.008);
    let upper_lip = ellipsoid(p, v(0.0, -0.0595, 0.086), v(0.025, 0.0055, 0.0095));
    let lower_lip = ellipsoid(p, v(0.0, -0.0705, 0.084), v(0.022, 0.0072, 0.0095));
    d = smin(d, smin(upper_lip, lower_lip, 0.002), 0.006);
    d
}

fn sphere(p: DVec3, centre: DVec3, radius: f64) -> f64 {
    (p - centre).length() - radius
}

/// Inigo Quilez's ellipsoid distance bound, `k0 (k0 − 1) / k1`.
fn ellipsoid(p: DVec3, centre: DVec3, radii: DVec3) -> f64 {
    let q = p - centre;
    let k0 = (q / radii).length();
    let k1 = (q / (radii * radii)).length();
    if k1 == 0.0 {
        return -radii.min_element();
    }
    k0 * (k0 - 1.0) / k1
}

/// A cone with rounded ends from `a` (radius `ra`) to `b` (radius `rb`), approximately.
fn round_cone(p: DVec3, a: DVec3, b: DVec3, ra: f64, rb: f64) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).length() - (ra + (rb - ra) * t)
}

/// Polynomial smooth minimum (union) with blend width `k`.
fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Polynomial smooth maximum (intersection, or subtraction with a negated operand).
fn smax(a: f64, b: f64, k: f64) -> f64 {
    -smin(-a, -b, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_surface_is_where_the_field_changes_sign() {
        for &(y, az) in &[(0.0, 0.3), (0.02, 0.0), (-0.06, -0.4), (0.03, 1.5)] {
            let p = surface_on_ray(Ray::from_row(y, 0.0, az));
            assert!(head_sdf(p).abs() < 1e-6, "{p}");
            let back = project(p);
            assert!((back - p).length() < 1e-9, "{p} {back}");
        }
        let left = surface_on_ray(Ray::from_row(-0.03, 0.0, 0.4));
        let right = surface_on_ray(Ray::from_row(-0.03, 0.0, -0.4));
        assert_eq!(left, DVec3::new(-right.x, right.y, right.z));
    }
}
