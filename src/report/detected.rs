//! Landmarks through a real detector: each sample is rendered with the generator's camera and
//! identity, and dlib's detector and predictor find the 68 points on the picture, as they would on
//! a camera image. Also measures where the detected points sit against the generated ones.

use glam::Vec2;
use rayon::prelude::*;
use serde::Serialize;

use crate::avatar::observability::ObservabilityClass;
use crate::avatar::{Avatar, MorphWeights};
use crate::blendshape::{Blendshape, Weights};
use crate::detect::LandmarkDetector;
use crate::face::{FaceParams, Generator};
use crate::landmarks::Landmarks;
use crate::mapper::solve::DetectorProfile;
use crate::output::png::{encode_pixel, Tonemap};
use crate::render::{Frame, FrontalPose, Renderer, Scene, Settings};

/// Samples per pixel of the renders the detector sees (the detector reads an 8-bit picture; more
/// samples change the points by far less than the detector's own error).
pub const DETECTOR_SPP: u32 = 4;

/// The landmark groups the disagreement is reported by, as index ranges.
pub const GROUPS: [(&str, std::ops::Range<usize>); 5] =
    [("jaw", 0..17), ("brows", 17..27), ("nose", 27..36), ("eyes", 36..48), ("mouth", 48..68)];

/// Renders faces and detects their landmarks.
pub struct DetectorRig<'a> {
    avatar: &'a Avatar,
    generator: &'a Generator,
    detector: &'a LandmarkDetector,
    settings: Settings,
    profile: Option<std::sync::Arc<DetectorProfile>>,
}

impl<'a> DetectorRig<'a> {
    /// A rig drawing `avatar` through `generator`'s camera, detecting with `detector`.
    #[must_use]
    pub fn new(avatar: &'a Avatar, generator: &'a Generator, detector: &'a LandmarkDetector) -> Self {
        let settings = Settings { samples_per_pixel: DETECTOR_SPP, threads: Some(1), ..Settings::default() };
        Self { avatar, generator, detector, settings, profile: None }
    }

    /// The same rig, telling the solver how this detector sees the avatar.
    #[must_use]
    pub fn with_profile(mut self, profile: Option<std::sync::Arc<DetectorProfile>>) -> Self {
        self.profile = profile;
        self
    }

    /// The detector's profile, for the solver, if the rig has one.
    #[must_use]
    pub fn profile(&self) -> Option<&std::sync::Arc<DetectorProfile>> {
        self.profile.as_ref()
    }

    /// The picture of `params` (weights, identity, pose; the generator's camera unless the params
    /// name one), 8-bit sRGB. `scene` is built on first use and refitted after.
    ///
    /// # Panics
    /// Never for valid settings (the rig's are fixed).
    #[must_use]
    pub fn picture(&self, scene: &mut Option<Scene>, params: &FaceParams) -> image::RgbImage {
        let camera = params.camera.unwrap_or(*self.generator.camera());
        // Posed as the generator poses its anchors: about its pivot, frontal poses included.
        let mut renderer = Renderer::new(self.avatar, camera, self.settings.clone())
            .with_pivot(self.generator.model().head_pivot())
            .with_frontal_pose(FrontalPose::Transformed)
            .with_scene(scene.take());
        let weights = MorphWeights::from(params.weights);
        let warp = self.generator.identity_warp(&params.identity);
        let frame = Frame::new(&weights).posed(params.pose).warped(Some(&warp));
        let film = renderer.render(&frame, None).expect("the rig's settings are valid");
        *scene = renderer.into_scene();
        let rgb: Vec<u8> =
            film.beauty.iter().flat_map(|&p| encode_pixel(p, Tonemap::None)[..3].to_vec()).collect();
        image::RgbImage::from_raw(camera.width_px, camera.height_px, rgb).expect("film size matches camera")
    }

    /// How the detector predicts points in a face's box.
    #[must_use]
    pub fn box_jitter(&self) -> crate::detect::BoxJitter {
        self.detector.box_jitter()
    }

    /// The detected points of `params`' picture, or `None` when no face is found.
    #[must_use]
    pub fn detect(&self, scene: &mut Option<Scene>, params: &FaceParams) -> Option<Landmarks> {
        let picture = self.picture(scene, params);
        self.detector.detect(&picture).map(|found| found.landmarks)
    }
}

/// How far detected points sit from generated ones, per group.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Disagreement {
    /// Group names, as [`GROUPS`].
    pub groups: Vec<String>,
    /// Mean distance per group, pixels.
    pub mean_px: Vec<f32>,
    /// Mean distance per group, in interocular distances (outer eye corners 36–45) of the
    /// generated points.
    pub mean_iod: Vec<f32>,
    /// Mean over all 68 points, IOD.
    pub all_iod: f32,
    /// Frames measured.
    pub frames: usize,
}

/// Accumulates [`Disagreement`] over frames.
#[derive(Clone, Debug, Default)]
pub struct DisagreementSum {
    px: [f64; 5],
    iod: [f64; 5],
    all_iod: f64,
    frames: usize,
}

impl DisagreementSum {
    /// Adds one frame.
    pub fn add(&mut self, detected: &Landmarks, generated: &Landmarks) {
        let iod = f64::from(generated.interocular_distance()).max(1e-6);
        let distance = |i: usize| f64::from((detected.point(i) - generated.point(i)).length());
        for (k, (_, range)) in GROUPS.iter().enumerate() {
            let mean = range.clone().map(distance).sum::<f64>() / range.len() as f64;
            self.px[k] += mean;
            self.iod[k] += mean / iod;
        }
        self.all_iod += (0..68).map(distance).sum::<f64>() / 68.0 / iod;
        self.frames += 1;
    }

    /// Merges another sum.
    pub fn merge(&mut self, other: &Self) {
        for k in 0..5 {
            self.px[k] += other.px[k];
            self.iod[k] += other.iod[k];
        }
        self.all_iod += other.all_iod;
        self.frames += other.frames;
    }

    /// The means.
    #[must_use]
    pub fn finish(&self) -> Disagreement {
        let n = self.frames.max(1) as f64;
        Disagreement {
            groups: GROUPS.iter().map(|(name, _)| (*name).to_owned()).collect(),
            mean_px: self.px.iter().map(|v| (v / n) as f32).collect(),
            mean_iod: self.iod.iter().map(|v| (v / n) as f32).collect(),
            all_iod: (self.all_iod / n) as f32,
            frames: self.frames,
        }
    }
}

/// The mean offset of each detected point from its generated one over frames (a static bias, for
/// the detector's view of the avatar).
#[must_use]
pub fn mean_offsets(pairs: &[(Landmarks, Landmarks)]) -> [Vec2; 68] {
    let n = pairs.len().max(1) as f32;
    std::array::from_fn(|i| pairs.iter().map(|(d, g)| d.point(i) - g.point(i)).sum::<Vec2>() / n)
}

/// One row of the detector's observability table: a blendshape at weight 1 (frontal, neutral
/// identity), and how far it moves the *detected* points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DetectedRow {
    /// The blendshape (its seed name in JSON).
    #[serde(serialize_with = "seed_name")]
    pub blendshape: Blendshape,
    /// Largest detected-point displacement from the detected neutral, in IODs (of the detected
    /// neutral); `None` when no face was found at weight 1.
    pub max_iod: Option<f32>,
    /// Root mean square of the 68 displacements, in IODs.
    pub rms_iod: Option<f32>,
    /// The class of `max_iod` by the anchors' thresholds (`U` when no face was found).
    #[serde(serialize_with = "class_letter")]
    pub class: ObservabilityClass,
}

fn seed_name<S: serde::Serializer>(shape: &Blendshape, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(shape.seed_name())
}

fn class_letter<S: serde::Serializer>(class: &ObservabilityClass, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_char(class.letter())
}

/// The detector's observability table: each blendshape the avatar has, at weight 1, rendered
/// frontally with the neutral identity and detected. `None` when the neutral face is not found.
#[must_use]
pub fn detected_observability(rig: &DetectorRig<'_>) -> Option<Vec<DetectedRow>> {
    let mut scene = None;
    let neutral = rig.detect(&mut scene, &FaceParams::default())?;
    let iod = neutral.interocular_distance().max(1e-6);
    let shapes: Vec<Blendshape> = Blendshape::ALL
        .into_iter()
        .filter(|&b| rig.avatar.morph_targets().iter().any(|t| t.blendshape == Some(b)))
        .collect();
    // Shapes in parallel, each worker refitting its own scene (a picture does not depend on it).
    let rows = shapes
        .into_par_iter()
        .map_init(
            || None,
            |scene, blendshape| {
                let params =
                    FaceParams { weights: Weights::NEUTRAL.with(blendshape, 1.0), ..FaceParams::default() };
                let moved = rig.detect(scene, &params).map(|detected| {
                    let squares: Vec<f32> =
                        (0..68).map(|i| detected.point(i).distance_squared(neutral.point(i))).collect();
                    let max = squares.iter().copied().fold(0.0, f32::max).sqrt() / iod;
                    (max, (squares.iter().sum::<f32>() / 68.0).sqrt() / iod)
                });
                DetectedRow {
                    blendshape,
                    max_iod: moved.map(|m| m.0),
                    rms_iod: moved.map(|m| m.1),
                    class: moved.map_or(ObservabilityClass::Unobservable, |m| ObservabilityClass::of(m.0)),
                }
            },
        )
        .collect();
    Some(rows)
}

/// The detector's class per blendshape (shapes the avatar lacks are `U`).
#[must_use]
pub fn detected_classes(rows: &[DetectedRow]) -> [ObservabilityClass; Blendshape::COUNT] {
    let mut classes = [ObservabilityClass::Unobservable; Blendshape::COUNT];
    for row in rows {
        classes[row.blendshape.index()] = row.class;
    }
    classes
}

/// Yaws of the neutral pose sweep, degrees (issue 11's "yaw ±30°").
pub const SWEEP_YAWS: [f32; 5] = [-30.0, -15.0, 0.0, 15.0, 30.0];
/// Pitches of the neutral pose sweep, degrees ("pitch ±15°").
pub const SWEEP_PITCHES: [f32; 3] = [-15.0, 0.0, 15.0];

/// Where the detector puts the neutral face's points against the anchors, over a pose sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NeutralSweep {
    /// Poses rendered ([`SWEEP_YAWS`] × [`SWEEP_PITCHES`]).
    pub poses: usize,
    /// Poses on which no face was found (left out of the means).
    pub missed: usize,
    /// Mean distance of each detected point from its generated one, in the generated IOD.
    pub point_iod: Vec<f32>,
    /// Mean over the jaw line, points 0–16, IOD.
    pub jaw_iod: f32,
    /// Mean over points 17–67, IOD.
    pub inner_iod: f32,
    /// The same per group.
    pub groups: Disagreement,
}

/// The neutral face, neutral identity, at every pose of the sweep: rendered, detected and compared
/// with the generator's points. `None` when no pose's face is found.
#[must_use]
pub fn neutral_sweep(rig: &DetectorRig<'_>, contour: crate::face::Contour) -> Option<NeutralSweep> {
    let poses: Vec<(f32, f32)> =
        SWEEP_YAWS.iter().flat_map(|&yaw| SWEEP_PITCHES.iter().map(move |&pitch| (yaw, pitch))).collect();
    let pairs: Vec<Option<(Landmarks, Landmarks)>> = poses
        .par_iter()
        .map_init(
            || None,
            |scene, &(yaw, pitch)| {
                let params = FaceParams {
                    pose: crate::pose::HeadPose { yaw, pitch, ..Default::default() },
                    contour,
                    ..FaceParams::default()
                };
                let generated = rig.generator.generate(&params).ok()?.landmarks;
                rig.detect(scene, &params).map(|detected| (detected, generated))
            },
        )
        .collect();
    let found: Vec<(Landmarks, Landmarks)> = pairs.iter().flatten().cloned().collect();
    if found.is_empty() {
        return None;
    }
    let mut sum = DisagreementSum::default();
    let mut point_iod = vec![0.0_f64; 68];
    for (detected, generated) in &found {
        sum.add(detected, generated);
        let iod = f64::from(generated.interocular_distance()).max(1e-6);
        for (i, total) in point_iod.iter_mut().enumerate() {
            *total += f64::from((detected.point(i) - generated.point(i)).length()) / iod;
        }
    }
    let n = found.len() as f64;
    let point_iod: Vec<f32> = point_iod.iter().map(|v| (v / n) as f32).collect();
    let mean =
        |range: std::ops::Range<usize>| point_iod[range.clone()].iter().sum::<f32>() / range.len() as f32;
    Some(NeutralSweep {
        poses: poses.len(),
        missed: poses.len() - found.len(),
        jaw_iod: mean(0..17),
        inner_iod: mean(17..68),
        point_iod,
        groups: sum.finish(),
    })
}
