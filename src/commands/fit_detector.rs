//! `yanimoji fit-detector`: fit the detector profile `--mapper solve` uses on detected points
//! (how the detector sees the avatar: neutral offsets, shape corrections, spread, correlated
//! errors) from round trips' saved detections (`roundtrip --landmarks detector --save-detections`).
//! The shipped profile is `src/mapper/detector_profile.json`.

use std::path::PathBuf;

use anyhow::{ensure, Context};
use clap::Args;

use yanimoji::avatar;
use yanimoji::face::Generator;
use yanimoji::mapper::solve::SolveSettings;
use yanimoji::output::{atomic, distinct};
use yanimoji::report::detections::SavedDetections;
use yanimoji::report::detector_cv::{cross_validate, weakest_lasso_with_skill, CrossValidated};
use yanimoji::report::detector_fit::{fit_profile, FitRidges};

use super::Outcome;

/// Flags of `fit-detector`.
#[derive(Debug, Args)]
pub struct FitDetectorArgs {
    /// Where to write the profile JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// Saved round-trip detections to fit on (repeatable). Round trips reported on must use
    /// other seeds.
    #[arg(long, required = true)]
    pub detections: Vec<PathBuf>,
    /// The avatar the detections were made on.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Ridge on the neutral offsets, in observations.
    #[arg(long, default_value_t = FitRidges::default().neutral)]
    pub ridge_neutral: f64,
    /// Ridge on the blendshape corrections, in observations.
    #[arg(long, default_value_t = FitRidges::default().shapes)]
    pub ridge_shapes: f64,
    /// Ridge on each face's own offset, in observations.
    #[arg(long, default_value_t = FitRidges::default().face)]
    pub ridge_face: f64,
    /// Ridge on the pose terms (how the offsets drift as the head turns), in observations.
    #[arg(long, default_value_t = FitRidges::POSE)]
    pub ridge_pose: f64,
    /// Fit no pose terms: the offsets stay fixed in the head's frame (profiles before 2026-12-25).
    #[arg(long)]
    pub no_pose_terms: bool,
    /// Correlated error modes to keep.
    #[arg(long, default_value_t = FitRidges::default().modes)]
    pub modes: usize,
    /// Also cross-validate the solver's lasso at these values (px², comma-separated): each file
    /// replayed with a profile fitted on the others, the means printed, and the weakest lasso whose
    /// skill is not below 0 named (how `SolveSettings::detected()`'s is chosen). Needs two files.
    #[arg(long, value_delimiter = ',', value_name = "LASSOS")]
    pub cross_validate: Vec<f64>,
}

/// Runs `fit-detector`.
pub fn run(args: FitDetectorArgs) -> anyhow::Result<Outcome> {
    for (flag, v) in [
        ("--ridge-neutral", args.ridge_neutral),
        ("--ridge-shapes", args.ridge_shapes),
        ("--ridge-face", args.ridge_face),
        ("--ridge-pose", args.ridge_pose),
    ] {
        ensure!(v.is_finite() && v > 0.0, "{flag} {v}: must be a positive number");
    }
    let mut inputs = vec![("--avatar", args.avatar.as_path())];
    inputs.extend(args.detections.iter().map(|p| ("--detections", p.as_path())));
    distinct::check_text(&inputs, &[], &[("--out", args.out.as_path())])?;
    ensure!(args.modes <= 136, "--modes {}: 68 points have 136 coordinates", args.modes);
    for &lasso in &args.cross_validate {
        ensure!(lasso.is_finite() && lasso >= 0.0, "--cross-validate {lasso}: a lasso is a number >= 0");
    }
    ensure!(
        args.cross_validate.is_empty() || args.detections.len() >= 2,
        "--cross-validate needs two --detections files or more (each is scored with a profile fitted on the others)"
    );
    let avatar = avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar)
        .with_context(|| format!("{}: cannot generate faces", args.avatar.display()))?;
    let here = generator.model().landmarks().fingerprint();
    let (mut sources, mut files) = (Vec::new(), Vec::new());
    let mut box_jitter = None;
    for path in &args.detections {
        let saved = super::read_saved_detections(path)?;
        ensure!(
            saved.avatar == here,
            "{}: detections of another avatar (landmark model {}, {} is {here})",
            path.display(),
            saved.avatar,
            args.avatar.display()
        );
        let first = *box_jitter.get_or_insert(saved.box_jitter);
        ensure!(
            saved.box_jitter == first,
            "{}: detections made with --box-jitter {}, the files before it with {}: a profile describes one way of detecting",
            path.display(),
            saved.box_jitter.steps(),
            first.steps()
        );
        let k = saved.key;
        sources.push(format!(
            "seed {} count {} |yaw| <= {} |pitch| <= {} |roll| <= {}",
            k.seed, k.count, k.max_yaw_deg, k.max_pitch_deg, k.max_roll_deg
        ));
        files.push(saved);
    }
    let (lead_ins, samples) = SavedDetections::training_of(&files);
    ensure!(!lead_ins.is_empty(), "no face was found on any lead-in picture: nothing to fit");
    let ridges = FitRidges {
        neutral: args.ridge_neutral,
        shapes: args.ridge_shapes,
        pose: (!args.no_pose_terms).then_some(args.ridge_pose),
        face: args.ridge_face,
        modes: args.modes,
    };
    let jitter = box_jitter.unwrap_or_default();
    let detector = format!(
        "dlib 68-point shape predictor (box jitter {}: mean of {} predictions) and frontal face detector \
         (upsample 1) on the renders of `roundtrip --landmarks detector`",
        jitter.steps(),
        jitter.predictions()
    );
    let cross_validated = if args.cross_validate.is_empty() {
        None
    } else {
        let settings = SolveSettings::detected();
        Some(cross_validate(&generator, &files, ridges, &detector, settings, &args.cross_validate)?)
    };
    let mut profile = fit_profile(&generator, &lead_ins, &samples, ridges, &detector);
    profile.fit = format!("{}; round trips: {}", profile.fit, sources.join("; "));
    atomic::write(&args.out, profile.to_json_string().as_bytes())?;
    let mut sigma = profile.sigma_iod.to_vec();
    sigma.sort_by(f64::total_cmp);
    super::say(
        &args.out,
        &format!(
            "fit-detector: {} samples of {} faces; {} error modes; residual sd median {:.4} IOD → {}",
            samples.len(),
            lead_ins.len(),
            profile.modes.len(),
            sigma[34],
            args.out.display()
        ),
    );
    if let Some(rows) = cross_validated {
        // Standard output may be the profile itself (`--out -`).
        if atomic::is_stdout(&args.out) {
            eprint!("{}", cross_validation_table(&rows));
        } else {
            print!("{}", cross_validation_table(&rows));
        }
    }
    Ok(Outcome::Ok)
}

/// The cross-validation's rows and the rule's choice, as text.
fn cross_validation_table(rows: &[CrossValidated]) -> String {
    let mut out = String::from(
        "cross-validated (each file scored with a profile fitted on the others; means over files):\n  \
         lasso_px2    skill  mae_active  false_positive_rate  activation  pose_mae_deg\n",
    );
    for r in rows {
        out += &format!(
            "  {:>9}  {:>7.3}  {:>10.3}  {:>19.3}  {:>10.3}  {:>12.3}\n",
            r.lasso_px2, r.skill, r.mae_active, r.false_positive_rate, r.activation, r.pose_mae_deg
        );
    }
    out += &match weakest_lasso_with_skill(rows) {
        Some(lasso) => format!("weakest lasso with skill >= 0: {lasso}\n"),
        None => "no lasso given has skill >= 0\n".to_owned(),
    };
    out
}
