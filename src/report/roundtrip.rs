//! The round trip: generate samples with known truth, map them, and measure the error blendshape
//! by blendshape. Each identity gets its own one-second neutral, frontal calibration lead-in
//! (seed §2.3), then independent single-frame samples with random expressions and poses.

use rayon::prelude::*;
use serde::Serialize;

use super::detected::{DetectorRig, Disagreement, DisagreementSum};
use super::detections::SavedDetections;
pub use super::sampling::{
    group_identity, lead_in, lead_in_frames, sample_params, RoundTripError, RoundTripSpec,
};
use super::stats::{blendshape_stats, BlendshapeStats, Summary, Tally};
use crate::avatar::observability::ObservabilityClass;
use crate::blendshape::{Blendshape, Weights};
use crate::face::{FaceParams, Generator};
use crate::landmarks::Landmarks;
use crate::mapper::solve::{DetectorProfile, Solve, SolveSettings};
use crate::mapper::{Calibration, Mapper, MapperKind, Profile, Seed, SeedVariant, Smoothing};
use crate::pose::HeadPose;

/// The mapper to measure, configured.
#[derive(Clone, Debug)]
pub enum MapperConfig {
    /// The 2018 algorithm with this profile, as written or with our pose compensation.
    Seed {
        /// θ and C.
        profile: Box<Profile>,
        /// Pose-compensated, or exactly as written (`--seed-strict`).
        variant: SeedVariant,
    },
    /// The model-based solver.
    Solve(SolveSettings),
}

impl MapperConfig {
    /// Which mapper this configures.
    #[must_use]
    pub fn kind(&self) -> MapperKind {
        match self {
            MapperConfig::Seed { .. } => MapperKind::Seed,
            MapperConfig::Solve(_) => MapperKind::Solve,
        }
    }

    /// `seed` or `solve`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
}

/// One sample's truth and what the mapper recovered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleResult {
    /// The generated parameters.
    pub params: FaceParams,
    /// The landmarks the mapper saw.
    pub landmarks: Landmarks,
    /// Recovered weights.
    pub weights: Weights,
    /// Recovered pose.
    pub pose: HeadPose,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct RoundTrip {
    /// `seed` or `solve`.
    pub mapper: String,
    /// Number of samples.
    pub count: usize,
    /// Whose observability classes group the rows: `anchors` or `detector`.
    pub classes: String,
    /// One row per blendshape, seed order.
    pub blendshapes: Vec<BlendshapeStats>,
    /// Headline numbers.
    pub summary: Summary,
    /// Through the detector: its misses and where its points sit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detector: Option<DetectorReport>,
    /// The shapes the mapper holds at 0 whatever the landmarks (seed names): for solve, those that
    /// move no anchor and, through a detector profile, those the detector does not see move.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<String>,
    /// The samples (not serialised; for plots and sheets).
    #[serde(skip)]
    pub samples: Vec<SampleResult>,
    /// Through a detector: every picture's points, to save and replay (not serialised here).
    #[serde(skip)]
    pub detections: Option<SavedDetections>,
}

/// Where a round trip's landmarks come from.
#[derive(Clone, Copy)]
pub enum LandmarkSource<'a> {
    /// The generator's points (the avatar's anchors, posed and projected).
    Anchors,
    /// Each frame rendered and run through a real detector.
    Detector(&'a DetectorRig<'a>),
    /// A detector's points saved by an earlier run of the same spec (`RoundTrip::detections`),
    /// with the profile of that detector for the solver, if any.
    Saved(&'a SavedDetections, Option<&'a std::sync::Arc<DetectorProfile>>),
}

impl LandmarkSource<'_> {
    /// The detector profile the solver is built with, if any.
    fn profile(&self) -> Option<&std::sync::Arc<DetectorProfile>> {
        match self {
            LandmarkSource::Anchors => None,
            LandmarkSource::Detector(rig) => rig.profile(),
            LandmarkSource::Saved(_, profile) => *profile,
        }
    }
}

/// What the detector did in a round trip.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DetectorReport {
    /// Samples where no face was found (left out of the table).
    pub sample_misses: usize,
    /// Identities whose neutral lead-in picture had no face found (their samples are left out).
    pub lead_in_misses: usize,
    /// Detected against generated points, over every frame with a face (lead-ins included).
    pub disagreement: Disagreement,
}

/// A seed mapper with `profile`, calibrated on `lead_in`, unsmoothed (samples are single frames);
/// as `variant` says.
///
/// # Errors
/// The lead-in cannot calibrate, or the profile is unusable.
pub fn calibrate_seed(
    profile: &Profile,
    variant: SeedVariant,
    lead_in: &[(f64, Landmarks)],
) -> Result<Seed, RoundTripError> {
    let calibrated = Calibration::from_lead_in(lead_in.iter().map(|(t, l)| (*t, l)))
        .map_err(|e| RoundTripError::Seed(e.to_string()))?;
    let seed = Seed::new(profile, &calibrated.calibration, &Smoothing::None)
        .map_err(|e| RoundTripError::Seed(e.to_string()))?;
    Ok(seed.with_variant(variant))
}

/// A mapper calibrated on one identity's lead-in.
enum Calibrated {
    Seed(Box<Seed>),
    Solve(Box<Solve>),
}

impl Calibrated {
    fn map(&mut self, t_s: f64, landmarks: &Landmarks) -> (Weights, HeadPose) {
        let out = match self {
            Calibrated::Seed(m) => {
                m.reset();
                m.map(t_s, landmarks)
            }
            Calibrated::Solve(m) => m.solve_single(landmarks),
        };
        (out.weights, out.pose)
    }
}

/// The solver as the round trip builds it, uncalibrated.
fn solver(
    generator: &Generator,
    spec: &RoundTripSpec,
    settings: &SolveSettings,
    source: LandmarkSource<'_>,
) -> Result<Solve, RoundTripError> {
    let camera = spec.camera.unwrap_or(*generator.camera());
    let model = generator.model().landmarks().clone();
    Ok(match source.profile() {
        Some(profile) => Solve::with_detector_profile(model, &camera, *settings, profile.clone())
            .map_err(RoundTripError::Solve)?,
        None => Solve::new(model, &camera, *settings),
    })
}

/// The shapes `mapper` holds at 0 whatever the landmarks (none listed for the seed mapper, whose
/// held shapes are its write-up's rules).
fn held_by(
    generator: &Generator,
    spec: &RoundTripSpec,
    mapper: &MapperConfig,
    source: LandmarkSource<'_>,
) -> Result<Vec<Blendshape>, RoundTripError> {
    Ok(match mapper {
        MapperConfig::Seed { .. } => Vec::new(),
        MapperConfig::Solve(settings) => solver(generator, spec, settings, source)?.held_shapes(),
    })
}

fn calibrate(
    generator: &Generator,
    spec: &RoundTripSpec,
    mapper: &MapperConfig,
    source: LandmarkSource<'_>,
    lead_in: &[(f64, Landmarks)],
) -> Result<Calibrated, RoundTripError> {
    Ok(match mapper {
        MapperConfig::Seed { profile, variant } => {
            Calibrated::Seed(Box::new(calibrate_seed(profile, *variant, lead_in)?))
        }
        MapperConfig::Solve(settings) => {
            let mut solve = solver(generator, spec, settings, source)?;
            let frames: Vec<Landmarks> = lead_in.iter().map(|(_, l)| *l).collect();
            solve.calibrate(&frames);
            Calibrated::Solve(Box::new(solve))
        }
    })
}

/// Runs the round trip on the generator's points. `classes` is the avatar's observability class
/// per blendshape.
///
/// # Errors
/// A sample off the camera, or a seed calibration failure.
pub fn run(
    generator: &Generator,
    classes: &[ObservabilityClass; Blendshape::COUNT],
    spec: &RoundTripSpec,
    mapper: &MapperConfig,
) -> Result<RoundTrip, RoundTripError> {
    run_from(generator, classes, spec, mapper, LandmarkSource::Anchors)
}

/// One identity group's results: its samples, and with a detector its misses and disagreement.
#[derive(Default)]
struct GroupResult {
    samples: Vec<SampleResult>,
    sample_misses: usize,
    lead_in_missed: bool,
    disagreement: DisagreementSum,
    /// Through a detector: the lead-in's points and each sample's, for `RoundTrip::detections`.
    lead_in_points: Option<Landmarks>,
    sample_points: Vec<(usize, Option<Landmarks>)>,
}

/// Runs the round trip with landmarks from `source`. Through a detector, each identity's lead-in
/// is one picture (its frames are the same neutral, frontal face) detected once.
///
/// # Errors
/// A sample off the camera, or a seed calibration failure.
pub fn run_from(
    generator: &Generator,
    classes: &[ObservabilityClass; Blendshape::COUNT],
    spec: &RoundTripSpec,
    mapper: &MapperConfig,
    source: LandmarkSource<'_>,
) -> Result<RoundTrip, RoundTripError> {
    let per = spec.samples_per_identity.max(1);
    let groups: Vec<usize> = (0..spec.count.div_ceil(per)).collect();
    let lead_in_frames = lead_in_frames(spec);
    if let LandmarkSource::Saved(saved, _) = source {
        if let Some(problem) = saved.mismatch(spec, &generator.model().landmarks().fingerprint()) {
            return Err(RoundTripError::Saved(problem));
        }
    }
    let detecting = !matches!(source, LandmarkSource::Anchors);
    let results: Result<Vec<GroupResult>, RoundTripError> = groups
        .par_iter()
        .map(|&g| {
            let identity = group_identity(spec, g);
            let mut lead_in = lead_in(generator, spec, g, identity)?;
            let mut out = GroupResult::default();
            let mut scene = None;
            if detecting {
                let params = FaceParams { identity, camera: spec.camera, ..FaceParams::default() };
                let found = match source {
                    LandmarkSource::Detector(rig) => rig.detect(&mut scene, &params),
                    LandmarkSource::Saved(saved, _) => saved.lead_ins[g],
                    LandmarkSource::Anchors => unreachable!("detecting"),
                };
                out.lead_in_points = found;
                let Some(detected) = found else {
                    out.lead_in_missed = true;
                    out.sample_misses = ((g + 1) * per).min(spec.count) - g * per;
                    return Ok(out);
                };
                out.disagreement.add(&detected, &lead_in[0].1);
                for frame in &mut lead_in {
                    frame.1 = detected;
                }
            }
            let mut mapper = calibrate(generator, spec, mapper, source, &lead_in)?;
            let t = lead_in_frames as f64 / spec.fps;
            for i in g * per..((g + 1) * per).min(spec.count) {
                let params = sample_params(spec, identity, i);
                let sample = generator.generate(&params).map_err(|e| RoundTripError::OffCamera {
                    sample: i,
                    point: match e {
                        crate::face::GenerateError::OffCamera(p) => p,
                    },
                })?;
                let found = match source {
                    LandmarkSource::Anchors => Some(sample.landmarks),
                    LandmarkSource::Detector(rig) => rig.detect(&mut scene, &params),
                    LandmarkSource::Saved(saved, _) => saved.samples[i],
                };
                if detecting {
                    out.sample_points.push((i, found));
                }
                let Some(landmarks) = found else {
                    out.sample_misses += 1;
                    continue;
                };
                if detecting {
                    out.disagreement.add(&landmarks, &sample.landmarks);
                }
                let (weights, pose) = mapper.map(t, &landmarks);
                out.samples.push(SampleResult { params, landmarks, weights, pose });
            }
            Ok(out)
        })
        .collect();
    let results = results?;
    let detections = detecting.then(|| {
        let box_jitter = match source {
            LandmarkSource::Detector(rig) => rig.box_jitter(),
            LandmarkSource::Saved(saved, _) => saved.box_jitter,
            LandmarkSource::Anchors => unreachable!("detecting"),
        };
        let mut saved =
            SavedDetections::new(spec, generator.model().landmarks().fingerprint(), box_jitter, *classes);
        for (g, r) in results.iter().enumerate() {
            saved.lead_ins[g] = r.lead_in_points;
            for &(i, points) in &r.sample_points {
                saved.samples[i] = points;
            }
        }
        saved
    });
    let detector = detecting.then(|| {
        let mut sum = DisagreementSum::default();
        for r in &results {
            sum.merge(&r.disagreement);
        }
        DetectorReport {
            sample_misses: results.iter().map(|r| r.sample_misses).sum(),
            lead_in_misses: results.iter().filter(|r| r.lead_in_missed).count(),
            disagreement: sum.finish(),
        }
    });
    let samples: Vec<SampleResult> = results.into_iter().flat_map(|r| r.samples).collect();
    let mut report = summarise(mapper.name(), classes, samples);
    report.held =
        held_by(generator, spec, mapper, source)?.iter().map(|b| b.seed_name().to_owned()).collect();
    report.detector = detector;
    report.detections = detections;
    Ok(report)
}

/// Statistics of finished samples.
#[must_use]
pub fn summarise(
    mapper: &str,
    classes: &[ObservabilityClass; Blendshape::COUNT],
    samples: Vec<SampleResult>,
) -> RoundTrip {
    let mut strong_moderate = Tally::default();
    let blendshapes: Vec<BlendshapeStats> = Blendshape::ALL
        .iter()
        .map(|&b| {
            let pairs: Vec<(f32, f32)> =
                samples.iter().map(|s| (s.params.weights[b], s.weights[b])).collect();
            let row = blendshape_stats(b, classes[b.index()], &pairs);
            if matches!(row.observability, 'S' | 'M') {
                strong_moderate = strong_moderate.plus(Tally::of(&pairs));
            }
            row
        })
        .collect();
    let mean_of = |rows: &mut dyn Iterator<Item = &BlendshapeStats>| {
        let (sum, n) = rows.fold((0.0_f64, 0usize), |(s, n), r| (s + f64::from(r.mae), n + 1));
        (sum / n.max(1) as f64) as f32
    };
    let mae_strong_moderate =
        mean_of(&mut blendshapes.iter().filter(|r| matches!(r.observability, 'S' | 'M')));
    let mae_zero = strong_moderate.mae_zero();
    let mae_all = mean_of(&mut blendshapes.iter());
    let n = samples.len().max(1) as f64;
    let mut per_axis = [0.0_f64; 3];
    for s in &samples {
        let (t, r) = (s.params.pose, s.pose);
        per_axis[0] += f64::from((t.yaw - r.yaw).abs()) / n;
        per_axis[1] += f64::from((t.pitch - r.pitch).abs()) / n;
        per_axis[2] += f64::from((t.roll - r.roll).abs()) / n;
    }
    let summary = Summary {
        mae_strong_moderate,
        mae_zero,
        skill: if mae_zero > 0.0 { 1.0 - mae_strong_moderate / mae_zero } else { 0.0 },
        mae_active: strong_moderate.mae_active().unwrap_or(0.0),
        false_positive_rate: strong_moderate.false_positive_rate().unwrap_or(0.0),
        activation: strong_moderate.detection_rate().unwrap_or(0.0),
        mae_all,
        pose_mae_deg: (per_axis.iter().sum::<f64>() / 3.0) as f32,
        pose_mae_yaw_pitch_roll_deg: per_axis.map(|v| v as f32),
    };
    RoundTrip {
        mapper: mapper.to_owned(),
        count: samples.len(),
        classes: "anchors".to_owned(),
        detections: None,
        blendshapes,
        summary,
        detector: None,
        held: Vec::new(),
        samples,
    }
}
