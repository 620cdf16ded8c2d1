//! The synthetic face generator: known weights, identity, head pose, camera and noise in; 68
//! landmarks out, taken from the same morphed, warped, posed avatar geometry the renderer draws.
//!
//! One sample: anchors(weights) (the avatar's morphed landmark anchors, [`FaceModel`]) → identity
//! warp ([`IdentityWarp`]) → head pose about the head pivot ([`HeadPose::transform_about`]) →
//! projection by the shared [`Camera`] → jaw contour ([`Contour`]) → noise ([`Noise`]). The
//! renderer reproduces the same geometry with `Avatar::morph` → [`IdentityWarp::warp_mesh`] →
//! `PosedMesh::transformed(pose.transform_about(pivot))`.

pub mod contour;
mod model;
pub mod noise;
mod outline;
mod patch;
pub mod plot;
pub mod presets;
pub mod random;
mod random_identity;
pub mod record;
pub(crate) mod rng;
pub mod sequence;

pub use crate::landmark_model::{FaceFrame, Identity, IdentityWarp, ModelError};
pub use contour::Contour;
pub use model::FaceModel;
pub use noise::Noise;
pub use patch::MeshBasis;
pub use presets::{sweep, Preset};
pub use random::RandomExpression;
pub use random_identity::TRUNCATE_SIGMA;
pub use sequence::{Sequence, SequenceSpec};

use glam::{Affine3A, Vec2, Vec3};

use crate::avatar::Avatar;
use crate::blendshape::Weights;
use crate::camera::Camera;
use crate::landmarks::Landmarks;
use crate::pose::HeadPose;

/// Everything that defines one sample.
/// # Example
/// ```
/// use yanimoji::{Blendshape, FaceParams, HeadPose, Weights};
/// let params = FaceParams {
///     weights: Weights::NEUTRAL.with(Blendshape::JawOpen, 0.8),
///     pose: HeadPose::from_degrees(10.0, -5.0, 0.0),
///     ..FaceParams::default()
/// };
/// assert_eq!(params.weights[Blendshape::JawOpen], 0.8);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaceParams {
    /// The expression (the ground truth).
    pub weights: Weights,
    /// The head pose.
    pub pose: HeadPose,
    /// The face shape.
    pub identity: Identity,
    /// Landmark noise.
    pub noise: Noise,
    /// Where jaw points 0–16 go.
    pub contour: Contour,
    /// Seed of the noise.
    pub seed: u64,
    /// Which sample of the seed this is (the noise draws are a function of (seed, sample)).
    pub sample: u64,
    /// The camera; `None` uses the generator's.
    pub camera: Option<Camera>,
}

/// One generated sample.
/// # Example
/// ```
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let generator = yanimoji::Generator::from_avatar(&avatar)?;
/// let sample = generator.generate(&yanimoji::FaceParams::default())?;
/// assert_eq!(sample.truth, yanimoji::Weights::NEUTRAL);
/// assert!(sample.landmarks.interocular_distance() > 10.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceSample {
    /// The 68 points, image pixels, y down.
    pub landmarks: Landmarks,
    /// The weights that made them.
    pub truth: Weights,
    /// The head pose that made them.
    pub pose: HeadPose,
    /// The camera that projected them.
    pub camera: Camera,
    /// The face shape.
    pub identity: Identity,
}

/// Why a sample could not be made.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum GenerateError {
    /// A landmark is behind the camera or not finite (a NaN pose, for instance).
    #[error("landmark {0} does not project into the image plane (behind the camera or not finite)")]
    OffCamera(usize),
}

/// A face model and its default camera.
/// # Example
/// ```
/// use yanimoji::{Blendshape, FaceParams, Generator, Weights};
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let generator = Generator::from_avatar(&avatar)?;
/// let open = FaceParams { weights: Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0), ..FaceParams::default() };
/// let (rest, jaw) = (generator.generate(&FaceParams::default())?, generator.generate(&open)?);
/// // The chin (point 8) drops: image y grows downwards.
/// assert!(jaw.landmarks.point(8).y > rest.landmarks.point(8).y + 5.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Generator {
    model: FaceModel,
    camera: Camera,
}

impl Generator {
    /// A generator for `model`, with the landmark model's [`default camera`](crate::landmark_model::default_camera()).
    #[must_use]
    pub fn new(model: FaceModel) -> Self {
        let camera = model.landmarks().default_camera();
        Self { model, camera }
    }

    /// Reads an avatar (see [`FaceModel::from_avatar`]).
    ///
    /// # Errors
    /// The avatar has no landmark anchors.
    pub fn from_avatar(avatar: &Avatar) -> Result<Self, ModelError> {
        FaceModel::from_avatar(avatar).map(Self::new)
    }

    /// The same generator with another default camera.
    #[must_use]
    pub fn with_camera(mut self, camera: Camera) -> Self {
        self.camera = camera;
        self
    }

    /// The default camera.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The face model.
    #[must_use]
    pub fn model(&self) -> &FaceModel {
        &self.model
    }

    /// The warp of `identity` on this avatar, for [`IdentityWarp::warp_mesh`].
    #[must_use]
    pub fn identity_warp(&self, identity: &Identity) -> IdentityWarp {
        self.model.landmarks().identity_warp(identity)
    }

    /// The rigid transform of `pose` about this avatar's head pivot.
    #[must_use]
    pub fn pose_transform(&self, pose: &HeadPose) -> Affine3A {
        self.model.landmarks().pose_transform(pose)
    }

    /// The morphed, warped and posed anchors in world space (what the camera projects).
    #[must_use]
    pub fn posed_anchors(&self, params: &FaceParams) -> [Vec3; 68] {
        let mut anchors = self.model.anchors(&params.weights);
        self.identity_warp(&params.identity).apply_all(&mut anchors);
        let transform = self.pose_transform(&params.pose);
        anchors.map(|p| transform.transform_point3(p))
    }

    /// Makes one sample. Allocation-free (the silhouette contour reuses per-thread buffers, sized by
    /// a thread's first silhouette sample).
    ///
    /// # Errors
    /// [`GenerateError::OffCamera`] when a point cannot be projected.
    pub fn generate(&self, params: &FaceParams) -> Result<FaceSample, GenerateError> {
        let camera = params.camera.unwrap_or(self.camera);
        let world = self.posed_anchors(params);
        let mut points = [Vec2::ZERO; 68];
        for (p, q) in points.iter_mut().zip(camera.project_all(world)) {
            *p = q;
        }
        if let Some(bad) = points.iter().position(|p| !p.is_finite()) {
            return Err(GenerateError::OffCamera(bad));
        }
        if params.contour != Contour::Anchored {
            let warp = self.identity_warp(&params.identity);
            let warp = (!params.identity.is_neutral()).then_some(&warp);
            let (jaw, _) = self.model.patch.silhouette(
                &params.weights,
                warp,
                &self.pose_transform(&params.pose),
                &camera,
                &camera.world_from_camera.inverse(),
                &points,
                params.contour == Contour::Outline,
            );
            let jaw = if params.contour == Contour::Outline { contour::spread_evenly(&jaw) } else { jaw };
            points[..17].copy_from_slice(&jaw);
        }
        let sigma_px = params.noise.sigma_px(points[36].distance(points[45]));
        noise::apply(&mut points, sigma_px, params.seed, params.sample);
        let landmarks = Landmarks::new(points).map_err(GenerateError::OffCamera)?;
        Ok(FaceSample {
            landmarks,
            truth: params.weights,
            pose: params.pose,
            camera,
            identity: params.identity,
        })
    }

    /// For each jaw point, the mesh vertex the silhouette contour chose (`None`: anchor kept).
    #[must_use]
    pub fn silhouette_vertices(&self, params: &FaceParams) -> [Option<u32>; 17] {
        let camera = params.camera.unwrap_or(self.camera);
        let mut points = [Vec2::ZERO; 68];
        for (p, q) in points.iter_mut().zip(camera.project_all(self.posed_anchors(params))) {
            *p = q;
        }
        let warp = self.identity_warp(&params.identity);
        let (_, chosen) = self.model.patch.silhouette(
            &params.weights,
            Some(&warp),
            &self.pose_transform(&params.pose),
            &camera,
            &camera.world_from_camera.inverse(),
            &points,
            false,
        );
        chosen
    }
}

/// Makes one sample with `generator` (see [`Generator::generate`]).
///
/// # Errors
/// See [`Generator::generate`].
pub fn generate(generator: &Generator, params: &FaceParams) -> Result<FaceSample, GenerateError> {
    generator.generate(params)
}
