//! Renders avatar tiles for sheets: one scene, refitted per tile (same topology), one camera
//! framing the face from its neutral landmark anchors, so landmarks and pictures share it.

use glam::{Vec2, Vec3, Vec4};

use crate::avatar::{Avatar, MorphWeights, PosedMesh};
use crate::camera::Camera;
use crate::face::{FaceParams, Generator, Identity};
use crate::output::png::{encode_pixel, Tonemap};
use crate::pose::HeadPose;
use crate::render::{framing, render, Film, RenderError, Scene, Settings};

/// How much of the tile the face's landmark box fills.
const FACE_FILL: f32 = 0.62;

/// One rendered tile: 8-bit sRGB RGBA pixels and, when a generator is present, the 68 landmarks
/// projected with the same camera.
#[derive(Clone, Debug)]
pub struct RenderedTile {
    /// `width × height × 4` bytes.
    pub rgba: Vec<u8>,
    /// Linear premultiplied beauty, row-major.
    pub beauty: Vec<Vec4>,
    /// The tile's landmarks, pixels.
    pub landmarks: Option<[Vec2; 68]>,
}

/// Renders many expressions of one avatar at one tile size.
pub struct TileRenderer<'a> {
    avatar: &'a Avatar,
    generator: Option<&'a Generator>,
    camera: Camera,
    settings: Settings,
    scene: Option<Scene>,
    pivot: Vec3,
}

impl<'a> TileRenderer<'a> {
    /// A renderer for tiles of `width_px × height_px`. Faces (avatars with landmark anchors) are
    /// framed on their anchors; other models on their neutral bounds.
    #[must_use]
    pub fn new(
        avatar: &'a Avatar,
        generator: Option<&'a Generator>,
        width_px: u32,
        height_px: u32,
        settings: Settings,
    ) -> Self {
        let neutral = avatar.morph(&MorphWeights::default());
        let anchors = avatar.morph_anchors(&MorphWeights::default());
        let camera = match anchors.as_ref().and_then(|a| framing::bounds_of(a)) {
            Some((lo, hi)) => {
                // The anchors stop at the brows; leave room for the forehead and the chin.
                let pad = Vec3::new(0.0, 0.35 * (hi.y - lo.y), 0.0);
                framing::front_camera_with(
                    lo,
                    hi + pad,
                    width_px,
                    height_px,
                    framing::DEFAULT_VERTICAL_FOV_DEG,
                    FACE_FILL,
                )
            }
            None => {
                let (lo, hi) = neutral.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::ONE));
                framing::front_camera(lo, hi, width_px, height_px)
            }
        };
        let pivot = avatar.head_pivot().unwrap_or_else(|| {
            let (lo, hi) = neutral.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
            0.5 * (lo + hi)
        });
        Self { avatar, generator, camera, settings, scene: None, pivot }
    }

    /// The same renderer through `camera` (for instance the generator's, scaled to the tile with
    /// [`Camera::with_size`], so tiles show what a detector saw).
    #[must_use]
    pub fn with_camera(mut self, camera: Camera) -> Self {
        self.camera = camera;
        self
    }

    /// The tiles' camera.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The posed, identity-warped mesh for these parameters.
    fn posed(&self, weights: &MorphWeights, pose: &HeadPose, identity: &Identity) -> PosedMesh {
        let mut mesh = self.avatar.morph(weights);
        if let (Some(generator), false) = (self.generator, identity.is_neutral()) {
            generator.identity_warp(identity).warp_mesh(&mut mesh);
        }
        if *pose == HeadPose::FRONTAL {
            mesh
        } else {
            mesh.transformed(&pose.transform_about(self.pivot))
        }
    }

    /// Renders one frame with its AOVs.
    ///
    /// # Errors
    /// Invalid render settings.
    pub fn render_film(
        &mut self,
        weights: &MorphWeights,
        pose: &HeadPose,
        identity: &Identity,
    ) -> Result<Film, RenderError> {
        let posed = self.posed(weights, pose, identity);
        match &mut self.scene {
            Some(scene) => scene.update(&posed),
            None => {
                let a = self.avatar;
                self.scene = Some(Scene::build(a.topology(), &posed, a.materials(), a.textures()));
            }
        }
        let scene = self.scene.as_ref().expect("built above");
        render(scene, &self.camera, &self.settings, &|_, _| {})
    }

    /// The generator's landmarks for these parameters through the tiles' camera.
    #[must_use]
    pub fn landmarks(
        &self,
        weights: &MorphWeights,
        pose: &HeadPose,
        identity: &Identity,
    ) -> Option<[Vec2; 68]> {
        self.generator.and_then(|g| {
            let params = FaceParams {
                weights: weights.blendshapes,
                pose: *pose,
                identity: *identity,
                camera: Some(self.camera),
                ..FaceParams::default()
            };
            g.generate(&params).ok().map(|s| *s.landmarks.points())
        })
    }

    /// Renders one tile.
    ///
    /// # Errors
    /// Invalid render settings.
    pub fn render(
        &mut self,
        weights: &MorphWeights,
        pose: &HeadPose,
        identity: &Identity,
    ) -> Result<RenderedTile, RenderError> {
        let film = self.render_film(weights, pose, identity)?;
        let rgba = film.beauty.iter().flat_map(|&p| encode_pixel(p, Tonemap::None)).collect();
        Ok(RenderedTile { rgba, beauty: film.beauty, landmarks: self.landmarks(weights, pose, identity) })
    }
}
