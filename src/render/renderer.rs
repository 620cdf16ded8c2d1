//! The one frame renderer: an avatar, a camera, render settings and a head pivot; each frame is
//! morphed, identity-warped and posed about the pivot, and the scene is built once, then refitted.
//!
//! `yanimoji render`, the sheets' tiles (and so the goldens) and the detector rig all render
//! through [`Renderer`], so a frame is posed and traced the same way everywhere.

use glam::Vec3;

use super::film::Film;
use super::scene::Scene;
use super::settings::Settings;
use super::trace::{render, RenderError};
use crate::avatar::{Avatar, MorphWeights, PosedMesh};
use crate::camera::Camera;
use crate::landmark_model::IdentityWarp;
use crate::pose::HeadPose;

/// Called as tiles finish with `(done, total)`.
pub type Progress<'p> = dyn Fn(usize, usize) + Sync + 'p;

/// What a frontal pose ([`HeadPose::FRONTAL`]) does to the mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrontalPose {
    /// Nothing: the morphed mesh is traced as it is (the render command and the sheets).
    #[default]
    Untouched,
    /// Every pose goes through the rigid transform about the pivot, frontal too, as the face
    /// generator poses its anchors (the detector rig), which rounds positions and renormalises
    /// normals.
    Transformed,
}

/// One frame: the expression, the identity warp (when the identity is not neutral), the head pose,
/// and the camera when it is not the renderer's.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'f> {
    /// Morph weights.
    pub weights: &'f MorphWeights,
    /// The identity warp; `None` for the avatar's own face.
    pub identity: Option<&'f IdentityWarp>,
    /// The head pose about the renderer's pivot.
    pub pose: HeadPose,
    /// This frame's camera; `None` for the renderer's.
    pub camera: Option<Camera>,
}

impl<'f> Frame<'f> {
    /// `weights`, frontal, the avatar's own face, through the renderer's camera.
    #[must_use]
    pub fn new(weights: &'f MorphWeights) -> Self {
        Self { weights, identity: None, pose: HeadPose::FRONTAL, camera: None }
    }

    /// The same frame in `pose`.
    #[must_use]
    pub fn posed(self, pose: HeadPose) -> Self {
        Self { pose, ..self }
    }

    /// The same frame warped by `identity`.
    #[must_use]
    pub fn warped(self, identity: Option<&'f IdentityWarp>) -> Self {
        Self { identity, ..self }
    }

    /// The same frame through `camera`.
    #[must_use]
    pub fn through(self, camera: Camera) -> Self {
        Self { camera: Some(camera), ..self }
    }
}

/// Renders frames of one avatar: the scene's BVH is built for the first frame and refitted for
/// the next ones (same topology), which gives the same image as a fresh build.
/// # Example
/// A small, quick frame of the bundled avatar smiling, written as PNG and as linear EXR:
/// ```
/// use yanimoji::output::{exr, png};
/// use yanimoji::render::{framing, Frame, Renderer, Settings};
/// use yanimoji::{Blendshape, MorphWeights, Weights};
/// let avatar = yanimoji::load_avatar(std::path::Path::new(yanimoji::avatar::BUNDLED_PATH))?;
/// let neutral = avatar.morph(&MorphWeights::default());
/// let camera = framing::avatar_camera(&neutral, 48, 48, None).expect("a mesh");
/// let mut renderer = Renderer::new(&avatar, camera, Settings { samples_per_pixel: 1, ..Settings::default() });
/// let smile = MorphWeights::from(Weights::NEUTRAL.with(Blendshape::MouthSmileL, 1.0));
/// let film = renderer.render(&Frame::new(&smile), None)?;
/// assert_eq!((film.width_px, film.height_px), (48, 48));
/// let dir = std::env::temp_dir().join(format!("renderer-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir)?;
/// png::write(&dir.join("smile.png"), &film, png::Tonemap::None, png::Channels::Rgb)?;
/// exr::write(&dir.join("smile.exr"), &film, exr::ExrPrecision::Half)?;
/// std::fs::remove_dir_all(&dir)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Renderer<'a> {
    avatar: &'a Avatar,
    camera: Camera,
    settings: Settings,
    pivot: Vec3,
    frontal: FrontalPose,
    scene: Option<Scene>,
}

/// The avatar's head pivot, else the centre of its neutral bounds, else the origin.
#[must_use]
pub fn default_pivot(avatar: &Avatar) -> Vec3 {
    avatar.head_pivot().unwrap_or_else(|| {
        let neutral = avatar.morph(&MorphWeights::default());
        neutral.bounds().map_or(Vec3::ZERO, |(lo, hi)| 0.5 * (lo + hi))
    })
}

impl<'a> Renderer<'a> {
    /// A renderer of `avatar` through `camera`, posing about [`default_pivot`].
    #[must_use]
    pub fn new(avatar: &'a Avatar, camera: Camera, settings: Settings) -> Self {
        let pivot = default_pivot(avatar);
        Self { avatar, camera, settings, pivot, frontal: FrontalPose::Untouched, scene: None }
    }

    /// The same renderer posing about `pivot`.
    #[must_use]
    pub fn with_pivot(mut self, pivot: Vec3) -> Self {
        self.pivot = pivot;
        self
    }

    /// The same renderer treating frontal poses as `frontal` says.
    #[must_use]
    pub fn with_frontal_pose(mut self, frontal: FrontalPose) -> Self {
        self.frontal = frontal;
        self
    }

    /// The same renderer through `camera`.
    #[must_use]
    pub fn with_camera(mut self, camera: Camera) -> Self {
        self.camera = camera;
        self
    }

    /// The same renderer starting from an already built scene of this avatar (to keep refitting
    /// one scene across renderers; see [`Renderer::into_scene`]).
    #[must_use]
    pub fn with_scene(mut self, scene: Option<Scene>) -> Self {
        self.scene = scene;
        self
    }

    /// The scene of the last frame, if one was rendered.
    #[must_use]
    pub fn into_scene(self) -> Option<Scene> {
        self.scene
    }

    /// The avatar.
    #[must_use]
    pub fn avatar(&self) -> &'a Avatar {
        self.avatar
    }

    /// The renderer's camera.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The render settings.
    #[must_use]
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The point head poses rotate about.
    #[must_use]
    pub fn pivot(&self) -> Vec3 {
        self.pivot
    }

    /// The mesh of `frame`: morphed, identity-warped, then posed about the pivot.
    #[must_use]
    pub fn posed(&self, frame: &Frame<'_>) -> PosedMesh {
        let mut mesh = self.avatar.morph(frame.weights);
        if let Some(warp) = frame.identity {
            warp.warp_mesh(&mut mesh);
        }
        if frame.pose == HeadPose::FRONTAL && self.frontal == FrontalPose::Untouched {
            mesh
        } else {
            mesh.transformed(&frame.pose.transform_about(self.pivot))
        }
    }

    /// Renders `frame`, calling `progress` as tiles finish.
    ///
    /// # Errors
    /// Invalid render settings or camera size (see [`RenderError`]).
    pub fn render(
        &mut self,
        frame: &Frame<'_>,
        progress: Option<&Progress<'_>>,
    ) -> Result<Film, RenderError> {
        let posed = self.posed(frame);
        match &mut self.scene {
            Some(scene) => scene.update(&posed),
            None => {
                let a = self.avatar;
                self.scene = Some(Scene::build(a.topology(), &posed, a.materials(), a.textures()));
            }
        }
        let scene = self.scene.as_ref().expect("built above");
        let camera = frame.camera.as_ref().unwrap_or(&self.camera);
        render(scene, camera, &self.settings, progress.unwrap_or(&|_, _| {}))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blendshape::{Blendshape, Weights};
    use crate::render::framing;

    #[test]
    fn a_refitted_scene_renders_what_a_fresh_one_does() {
        let avatar = crate::avatar::load(std::path::Path::new(crate::avatar::BUNDLED_PATH)).unwrap();
        let neutral = avatar.morph(&MorphWeights::default());
        let camera = framing::avatar_camera(&neutral, 24, 24, None).unwrap();
        let settings = Settings { samples_per_pixel: 1, threads: Some(1), ..Settings::default() };
        let open = MorphWeights::from(Weights::NEUTRAL.with(Blendshape::JawOpen, 1.0));
        let turned = Frame::new(&open).posed(HeadPose::from_degrees(25.0, -10.0, 5.0));
        let mut refitted = Renderer::new(&avatar, camera, settings.clone());
        refitted.render(&Frame::new(&MorphWeights::default()), None).unwrap();
        let again = refitted.render(&turned, None).unwrap();
        let fresh = Renderer::new(&avatar, camera, settings).render(&turned, None).unwrap();
        assert_eq!(again.beauty, fresh.beauty);
        assert!(refitted.into_scene().is_some());
        assert_eq!(Renderer::new(&avatar, camera, Settings::default()).pivot(), default_pivot(&avatar));
    }
}
