//! Renders avatar tiles for sheets through the frame [`Renderer`], with one camera framing the
//! face from its neutral landmark anchors, so landmarks and pictures share it.

use glam::{Vec2, Vec3, Vec4};

use crate::avatar::{Avatar, MorphWeights};
use crate::camera::Camera;
use crate::face::{FaceParams, Generator, Identity};
use crate::output::png::{encode_pixel, Tonemap};
use crate::pose::HeadPose;
use crate::render::{framing, Film, Frame, RenderError, Renderer, Settings};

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

/// Renders many expressions of one avatar at one tile size, through one [`Renderer`].
pub struct TileRenderer<'a> {
    generator: Option<&'a Generator>,
    renderer: Renderer<'a>,
}

/// The tiles' camera: framed on the face's neutral landmark anchors when the avatar has them,
/// else on its neutral bounds.
fn tile_camera(avatar: &Avatar, width_px: u32, height_px: u32) -> Camera {
    let anchors = avatar.morph_anchors(&MorphWeights::default());
    match anchors.as_ref().and_then(|a| framing::bounds_of(a)) {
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
            let neutral = avatar.morph(&MorphWeights::default());
            let (lo, hi) = neutral.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::ONE));
            framing::front_camera(lo, hi, width_px, height_px)
        }
    }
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
        let renderer = Renderer::new(avatar, tile_camera(avatar, width_px, height_px), settings);
        Self { generator, renderer }
    }

    /// The same renderer through `camera` (for instance the generator's, scaled to the tile with
    /// [`Camera::with_size`], so tiles show what a detector saw).
    #[must_use]
    pub fn with_camera(mut self, camera: Camera) -> Self {
        self.renderer = self.renderer.with_camera(camera);
        self
    }

    /// The tiles' camera.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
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
        let warp = self.generator.filter(|_| !identity.is_neutral()).map(|g| g.identity_warp(identity));
        self.renderer.render(&Frame::new(weights).posed(*pose).warped(warp.as_ref()), None)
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
                camera: Some(*self.renderer.camera()),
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
