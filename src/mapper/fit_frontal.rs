//! Fitting the pose compensation's part of θ (our extension, `frontal`) on posed, near-neutral
//! samples: the depth of every landmark and the camera distance that turn the posed faces back
//! onto their calibrated neutral points.
//!
//! Rounds of: the camera distance by a log-spaced scan (golden-section refined), then one
//! Gauss–Newton step on every depth, each with its rigid fits redone. The error is the frontalised
//! point's distance from its neutral point, in outer-eye-corner distances, summed in squares over
//! all 68 points and all samples; a point and its mirror share one depth.

use glam::Vec2;
use rayon::prelude::*;

use super::frontal::{self, depth_residual, mirror, FrontalParams, NeutralFace};
use crate::landmarks::{Landmarks, COUNT};
use crate::pose::HeadPose;

/// One identity: its calibrated neutral points and posed near-neutral frames, each with the seed's
/// eq. 14–16 pose as the rigid fit's start.
#[derive(Clone, Debug)]
pub struct DepthGroup {
    /// The calibration's mean lead-in points.
    pub points: [Vec2; COUNT],
    /// `(frame, start pose)`.
    pub frames: Vec<(Landmarks, HeadPose)>,
}

const ROUNDS: usize = 12;

/// Per landmark: Σ gᵀe and Σ gᵀg (for the depth step), and the total squared error.
fn accumulate(groups: &[DepthGroup], params: &FrontalParams) -> ([f64; COUNT], [f64; COUNT], f64) {
    let parts: Vec<([f64; COUNT], [f64; COUNT], f64)> = groups
        .par_iter()
        .map(|g| {
            let face = NeutralFace::new(&g.points, params);
            let iod = g.points[36].distance(g.points[45]).max(1e-3);
            let (mut num, mut den, mut total) = ([0.0; COUNT], [0.0; COUNT], 0.0);
            for (lm, start) in &g.frames {
                let fit = frontal::fit_rigid(lm, &face, start);
                for i in 0..COUNT {
                    let (e, de) = depth_residual(lm, &face, &fit, i);
                    // e in outer-eye-corner distances, depth in the same: de/dz = de_px/dz_px.
                    num[i] += f64::from(de.dot(e) / iod);
                    den[i] += f64::from(de.length_squared());
                    total += f64::from(e.length_squared() / (iod * iod));
                }
            }
            (num, den, total)
        })
        .collect();
    let mut out = ([0.0; COUNT], [0.0; COUNT], 0.0);
    for (num, den, total) in parts {
        for i in 0..COUNT {
            out.0[i] += num[i];
            out.1[i] += den[i];
        }
        out.2 += total;
    }
    out
}

fn error(groups: &[DepthGroup], params: &FrontalParams) -> f64 {
    accumulate(groups, params).2
}

/// Fits the camera distance and depths from `start` (see the module doc). Deterministic: sums
/// are per group, then in group order.
#[must_use]
pub fn fit_frontal(groups: &[DepthGroup], start: &FrontalParams) -> FrontalParams {
    let mut params = start.clone();
    if groups.iter().all(|g| g.frames.is_empty()) {
        return params;
    }
    for _ in 0..ROUNDS {
        params.camera_distance = fit_distance(groups, &params);
        let (num, den, _) = accumulate(groups, &params);
        let mut depth = params.depth.clone();
        for i in 0..COUNT {
            let j = mirror(i);
            let (n, d) = (num[i] + num[j], den[i] + den[j]);
            if d > 0.0 {
                depth[i] -= ((n / d) as f32).clamp(-0.1, 0.1);
            }
        }
        params.depth = depth.iter().map(|z| (z * 1e4).round() / 1e4).collect();
    }
    params
}

fn fit_distance(groups: &[DepthGroup], params: &FrontalParams) -> f32 {
    let cost = |d: f64| {
        let p = FrontalParams { camera_distance: d.exp() as f32, ..params.clone() };
        error(groups, &p)
    };
    let (lo, hi) = (2.0_f64.ln(), 40.0_f64.ln());
    let n = 16;
    let step = (hi - lo) / f64::from(n - 1);
    let best = (0..n).map(|k| lo + f64::from(k) * step).min_by(|a, b| cost(*a).total_cmp(&cost(*b)));
    let best = best.expect("a non-empty grid");
    let (mut a, mut b) = (best - step, best + step);
    let ratio = 0.5 * (5.0_f64.sqrt() - 1.0);
    for _ in 0..12 {
        let (c, d) = (b - ratio * (b - a), a + ratio * (b - a));
        if cost(c) <= cost(d) {
            b = d;
        } else {
            a = c;
        }
    }
    (((0.5 * (a + b)).exp() * 1e3).round() / 1e3) as f32
}
