//! Cross-validation of the solver through a detector: each saved round trip is replayed with a
//! detector profile fitted on the others, at each lasso asked for, and the scores are averaged
//! over the round trips. This is how `SolveSettings::detected()`'s lasso is chosen.

use std::sync::Arc;

use super::detections::SavedDetections;
use super::detector_fit::{fit_profile, FitRidges};
use super::roundtrip::{run_from, LandmarkSource, MapperConfig, RoundTripError};
use crate::face::Generator;
use crate::mapper::solve::SolveSettings;

/// The mean scores of one lasso over the held-out round trips.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossValidated {
    /// The lasso, px² per unit weight.
    pub lasso_px2: f64,
    /// Mean `skill` (S+M shapes).
    pub skill: f64,
    /// Mean `mae_active`.
    pub mae_active: f64,
    /// Mean `false_positive_rate`.
    pub false_positive_rate: f64,
    /// Mean `activation`.
    pub activation: f64,
    /// Mean head-pose MAE, degrees.
    pub pose_mae_deg: f64,
}

/// Scores `settings` at each of `lassos` on every round trip of `files`, each with a profile
/// fitted (by `ridges`) on all the other files, and averages over the files (each counts once,
/// whatever its size). Rows come in the order of `lassos`.
///
/// # Errors
/// A replay that does not match its file (cannot happen for files read whole), or a fold with no
/// lead-in to fit on.
pub fn cross_validate(
    generator: &Generator,
    files: &[SavedDetections],
    ridges: FitRidges,
    detector: &str,
    settings: SolveSettings,
    lassos: &[f64],
) -> Result<Vec<CrossValidated>, RoundTripError> {
    let mut sums = vec![[0.0_f64; 5]; lassos.len()];
    for (held, file) in files.iter().enumerate() {
        let others = files.iter().enumerate().filter(|&(k, _)| k != held).map(|(_, f)| f);
        let (lead_ins, samples) = SavedDetections::training_of(others);
        if lead_ins.is_empty() {
            return Err(RoundTripError::Saved("no lead-in with a face to fit a profile on".to_owned()));
        }
        let profile = Arc::new(fit_profile(generator, &lead_ins, &samples, ridges, detector));
        for (sum, &lasso_px2) in sums.iter_mut().zip(lassos) {
            let mapper = MapperConfig::Solve(SolveSettings { lasso_px2, ..settings });
            let source = LandmarkSource::Saved(file, Some(&profile));
            let s = run_from(generator, &file.classes, &file.spec(), &mapper, source)?.summary;
            let scores = [s.skill, s.mae_active, s.false_positive_rate, s.activation, s.pose_mae_deg];
            for (total, score) in sum.iter_mut().zip(scores) {
                *total += f64::from(score);
            }
        }
    }
    let n = files.len().max(1) as f64;
    Ok(lassos
        .iter()
        .zip(sums)
        .map(|(&lasso_px2, s)| CrossValidated {
            lasso_px2,
            skill: s[0] / n,
            mae_active: s[1] / n,
            false_positive_rate: s[2] / n,
            activation: s[3] / n,
            pose_mae_deg: s[4] / n,
        })
        .collect())
}

/// The rule that picks `SolveSettings::detected()`'s lasso: the weakest whose cross-validated
/// skill is not below the all-zero predictor's (0), so the solver reads as much as it can without
/// doing worse than saying nothing.
#[must_use]
pub fn weakest_lasso_with_skill(rows: &[CrossValidated]) -> Option<f64> {
    rows.iter().filter(|r| r.skill >= 0.0).map(|r| r.lasso_px2).min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(lasso_px2: f64, skill: f64) -> CrossValidated {
        CrossValidated {
            lasso_px2,
            skill,
            mae_active: 0.0,
            false_positive_rate: 0.0,
            activation: 0.0,
            pose_mae_deg: 0.0,
        }
    }

    #[test]
    fn the_rule_takes_the_weakest_lasso_that_does_not_lose_to_saying_nothing() {
        let rows = [row(20.0, 0.10), row(5.0, -0.2), row(10.0, 0.0), row(15.0, 0.09)];
        assert_eq!(weakest_lasso_with_skill(&rows), Some(10.0));
        assert_eq!(weakest_lasso_with_skill(&[row(5.0, -0.1)]), None);
    }
}
