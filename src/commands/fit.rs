//! `yanimoji fit`: fit the seed mapper's θ and bias C on generated samples (seed §4) and write the
//! profile JSON.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;

use yanimoji::avatar;
use yanimoji::face::Generator;
use yanimoji::mapper::{Profile, SeedVariant};
use yanimoji::output::{atomic, distinct};
use yanimoji::report::fit_set::{self, FitSpec};

use super::Outcome;

/// Most samples of one fit (33 times the default's 3000): every sample's frames stay in memory
/// through the fit.
pub const MAX_SAMPLES: usize = 100_000;

/// Flags of `fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Number of generated samples (a third sweeps, a third random, a third zero-control).
    #[arg(long, default_value_t = FitSpec::default().samples)]
    pub samples: usize,
    /// Seed of everything random (identities, levels, expressions).
    #[arg(long, default_value_t = FitSpec::default().seed)]
    pub seed: u64,
    /// The avatar the samples are generated from.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// Yaw of the samples drawn uniformly within ±this, degrees (0: frontal samples).
    #[arg(long, default_value_t = FitSpec::default().max_yaw_deg)]
    pub max_yaw: f32,
    /// Pitch of the samples drawn uniformly within ±this, degrees.
    #[arg(long, default_value_t = FitSpec::default().max_pitch_deg)]
    pub max_pitch: f32,
    /// Roll of the samples drawn uniformly within ±this, degrees.
    #[arg(long, default_value_t = FitSpec::default().max_roll_deg)]
    pub max_roll: f32,
    /// Share of the samples drawn frontal (0 to 1); the rest are posed within the bounds.
    #[arg(long, default_value_t = FitSpec::default().frontal_share)]
    pub frontal_share: f64,
    /// Fit the seed exactly as written, without our pose compensation.
    #[arg(long)]
    pub seed_strict: bool,
    /// Write the unfitted geometric starting point (`Profile::default`) instead, for before/after
    /// comparisons; nothing is generated.
    #[arg(long)]
    pub unfitted: bool,
    /// Where to write the profile JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// Fit on a detector's points instead of the generator's: round trips' saved detections
    /// (`roundtrip --landmarks detector --save-detections`, repeatable); the pose bounds are the
    /// files'. Round trips reported on must use other seeds.
    #[arg(long, conflicts_with = "unfitted")]
    pub detections: Vec<PathBuf>,
}

/// Runs `fit`.
pub fn run(args: FitArgs) -> anyhow::Result<Outcome> {
    if args.samples > MAX_SAMPLES {
        bail!(
            "--samples {}: at most {MAX_SAMPLES} (every sample's frames are kept for the fit)",
            args.samples
        );
    }
    if args.samples < 3 {
        bail!(
            "--samples must be at least 3 (one sweep, one random and one zero-control sample), got {}",
            args.samples
        );
    }
    for (flag, v) in
        [("--max-yaw", args.max_yaw), ("--max-pitch", args.max_pitch), ("--max-roll", args.max_roll)]
    {
        if !(v.is_finite() && (0.0..80.0).contains(&v)) {
            bail!("{flag} must be a finite number in [0, 80), got {v}");
        }
    }
    if !(args.frontal_share.is_finite() && (0.0..=1.0).contains(&args.frontal_share)) {
        bail!("--frontal-share must be a number from 0 to 1, got {}", args.frontal_share);
    }
    let mut inputs = vec![("--avatar", args.avatar.as_path())];
    inputs.extend(args.detections.iter().map(|p| ("--detections", p.as_path())));
    distinct::check_text(&inputs, &[], &[("--out", &args.out)])?;
    if !args.detections.is_empty() {
        return fit_on_detections(&args);
    }
    if args.unfitted {
        atomic::write(&args.out, Profile::default().to_json_string().as_bytes())?;
        super::say(&args.out, &format!("fit: the unfitted default profile → {}", args.out.display()));
        return Ok(Outcome::Ok);
    }
    let started = Instant::now();
    let avatar = avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar)
        .with_context(|| format!("{}: cannot generate faces", args.avatar.display()))?;
    let spec = FitSpec {
        samples: args.samples,
        seed: args.seed,
        max_yaw_deg: args.max_yaw,
        max_pitch_deg: args.max_pitch,
        max_roll_deg: args.max_roll,
        frontal_share: args.frontal_share,
        variant: SeedVariant::strict_if(args.seed_strict),
        ..FitSpec::default()
    };
    let fitted = fit_set::fit_profile(&generator, &spec)?;
    atomic::write(&args.out, fitted.profile.to_json_string().as_bytes())?;
    super::say(&args.out, &format!(
        "fit: {} samples ({} zero-control), {} identities; mean slack {:.4} (start) → {:.4} (θ*) → {:.4} (θ*, C* = {}); zero-control max {:.3} ({}), 99 % < γ; yaw gain {}, pitch gain {}; {:.1} s → {}",
        fitted.samples,
        fitted.controls,
        args.samples.div_ceil(spec.samples_per_identity),
        fitted.slack_start,
        fitted.slack_theta,
        fitted.slack_fitted,
        fitted.profile.bias,
        fitted.control_max,
        fitted.control_worst,
        fitted.profile.rotation.yaw_gain,
        fitted.profile.rotation.pitch_gain,
        started.elapsed().as_secs_f64(),
        args.out.display()
    ));
    Ok(Outcome::Ok)
}

/// `fit --detections`: the fit set from saved round-trip detections.
fn fit_on_detections(args: &FitArgs) -> anyhow::Result<Outcome> {
    let mut frames = fit_set::FitFrames { groups: Vec::new() };
    let mut spec = FitSpec {
        variant: SeedVariant::strict_if(args.seed_strict),
        max_yaw_deg: 0.0,
        max_pitch_deg: 0.0,
        max_roll_deg: 0.0,
        ..FitSpec::default()
    };
    for path in &args.detections {
        let saved = super::read_saved_detections(path)?;
        let more = saved.fit_frames().map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        frames.groups.extend(more.groups);
        spec.max_yaw_deg = spec.max_yaw_deg.max(saved.key.max_yaw_deg);
        spec.max_pitch_deg = spec.max_pitch_deg.max(saved.key.max_pitch_deg);
        spec.max_roll_deg = spec.max_roll_deg.max(saved.key.max_roll_deg);
    }
    let (fitted, _) = fit_set::fit_on(&frames, &spec)?;
    atomic::write(&args.out, fitted.profile.to_json_string().as_bytes())?;
    super::say(&args.out, &format!(
        "fit: {} detected samples ({} zero-control lead-ins), {} identities; mean slack {:.4} → {:.4} (C* = {}) → {}",
        fitted.samples,
        fitted.controls,
        frames.groups.len(),
        fitted.slack_start,
        fitted.slack_fitted,
        fitted.profile.bias,
        args.out.display()
    ));
    Ok(Outcome::Ok)
}
