//! The round trip as text: a table grouped by observability class, a pose line and a summary
//! line; and as CSV.

use std::fmt::Write as _;

use super::roundtrip::RoundTrip;
use super::stats::BlendshapeStats;

fn class_rank(c: char) -> usize {
    "SMWU".find(c).unwrap_or(4)
}

fn opt(v: Option<f32>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}

/// Rows ordered by class (S, M, W, U), then by the seed's order.
#[must_use]
pub fn ordered(report: &RoundTrip) -> Vec<&BlendshapeStats> {
    let mut rows: Vec<&BlendshapeStats> = report.blendshapes.iter().collect();
    rows.sort_by_key(|r| class_rank(r.observability));
    rows
}

/// The printed table.
#[must_use]
pub fn text(report: &RoundTrip) -> String {
    let mut out = format!(
        "round trip: mapper {}, {} samples (classes from the {} observability table)\n\
         {:<2} {:<16} {:>7} {:>7} {:>7} {:>8} {:>7} {:>7} {:>7}\n",
        report.mapper,
        report.count,
        if report.classes == "detector" { "detector's" } else { "avatar's" },
        "",
        "blendshape",
        "MAE",
        "max",
        "r",
        "act.acc",
        "active",
        "MAE>0.2",
        "FP rate"
    );
    for r in ordered(report) {
        let _ = writeln!(
            out,
            "{:<2} {:<16} {:>7.4} {:>7.3} {:>7} {:>8} {:>7} {:>7} {:>7}",
            r.observability,
            r.name,
            r.mae,
            r.max_error,
            opt(r.pearson, 3),
            opt(r.activation_accuracy, 3),
            r.active_samples,
            opt(r.mae_active, 3),
            opt(r.false_positive_rate, 3)
        );
    }
    let s = &report.summary;
    let [y, p, ro] = s.pose_mae_yaw_pitch_roll_deg;
    let _ =
        writeln!(out, "head pose MAE: {:.3}° (yaw {y:.3}°, pitch {p:.3}°, roll {ro:.3}°)", s.pose_mae_deg);
    let _ = writeln!(
        out,
        "summary: mae_strong_moderate {:.4}, mae_all {:.4}, pose_mae_deg {:.3}",
        s.mae_strong_moderate, s.mae_all, s.pose_mae_deg
    );
    let _ = writeln!(
        out,
        "S+M: mae_zero {:.4}, skill {:.3}, mae_active {:.3}, false_positive_rate {:.3}, activation {:.3}",
        s.mae_zero, s.skill, s.mae_active, s.false_positive_rate, s.activation
    );
    if !report.held.is_empty() {
        let _ = writeln!(out, "held at 0 by the mapper (no motion it can see): {}", report.held.join(", "));
    }
    if let Some(d) = &report.detector {
        let _ = writeln!(
            out,
            "detector: {} samples with no face found, {} identities whose lead-in had none (left out)",
            d.sample_misses, d.lead_in_misses
        );
        let g = &d.disagreement;
        let groups: Vec<String> = g
            .groups
            .iter()
            .zip(g.mean_px.iter().zip(&g.mean_iod))
            .map(|(name, (px, iod))| format!("{name} {px:.2} px / {iod:.3} IOD"))
            .collect();
        let _ = writeln!(
            out,
            "detected vs generated points over {} frames: all {:.3} IOD; {}",
            g.frames,
            g.all_iod,
            groups.join(", ")
        );
    }
    out
}

/// The table as CSV, one row per blendshape in class order, then a row `S+M` with the summary
/// over the strong and moderate shapes (`mae` = `mae_strong_moderate`, `activation_accuracy` =
/// `activation`, `skill` only there).
#[must_use]
pub fn csv(report: &RoundTrip) -> String {
    let mut out = String::from(
        "name,observability,mae,max_error,pearson,activation_accuracy,active_samples,mae_zero,mae_active,\
         false_positive_rate,skill\n",
    );
    let opt = |v: Option<f32>| v.map_or(String::new(), |v| v.to_string());
    for r in ordered(report) {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},",
            r.name,
            r.observability,
            r.mae,
            r.max_error,
            opt(r.pearson),
            opt(r.activation_accuracy),
            r.active_samples,
            r.mae_zero,
            opt(r.mae_active),
            opt(r.false_positive_rate)
        );
    }
    let s = &report.summary;
    let _ = writeln!(
        out,
        "S+M,SM,{},,,{},,{},{},{},{}",
        s.mae_strong_moderate, s.activation, s.mae_zero, s.mae_active, s.false_positive_rate, s.skill
    );
    out
}
