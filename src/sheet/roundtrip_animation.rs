//! One frame of a round-trip animation: side by side, the truth render, the same render with the
//! landmarks the mapper saw drawn over it, and the render of what the mapper recovered, captioned
//! with the frame's weight and pose errors.

use glam::Vec2;
use tiny_skia::Pixmap;

use super::grid::{compose, Tile};
use crate::avatar::{Avatar, MorphWeights};
use crate::blendshape::{Blendshape, Weights};
use crate::camera::Camera;
use crate::face::{Generator, Identity};
use crate::output::png::{encode_pixel, Tonemap};
use crate::pose::HeadPose;
use crate::render::{Frame, RenderError, Renderer, Settings};

/// What one animation frame shows.
#[derive(Clone)]
pub struct RoundtripFrame<'a> {
    /// The frame's index in the sequence.
    pub index: usize,
    /// Its time, seconds.
    pub t_s: f64,
    /// The weights the landmarks were made from.
    pub truth: &'a Weights,
    /// The head pose they were made with.
    pub truth_pose: HeadPose,
    /// The face shape (both renders use it).
    pub identity: &'a Identity,
    /// What the mapper recovered.
    pub recovered: &'a Weights,
    /// The head pose the mapper recovered.
    pub recovered_pose: HeadPose,
    /// The points the mapper saw, in `camera`'s pixels.
    pub landmarks: &'a [Vec2; 68],
    /// The camera the points were seen through; the panels use it scaled to their size.
    pub camera: Camera,
    /// Where the points came from, for the middle panel's caption.
    pub source: &'a str,
}

/// Mean absolute weight error over the 51 shapes, and mean absolute angle error in degrees.
#[must_use]
pub fn frame_errors(
    truth: &Weights,
    truth_pose: HeadPose,
    recovered: &Weights,
    recovered_pose: HeadPose,
) -> (f32, f32) {
    let mae = Blendshape::ALL.iter().map(|&b| (truth[b] - recovered[b]).abs()).sum::<f32>()
        / Blendshape::COUNT as f32;
    let (t, r) = (truth_pose, recovered_pose);
    let pose = ((t.yaw - r.yaw).abs() + (t.pitch - r.pitch).abs() + (t.roll - r.roll).abs()) / 3.0;
    (mae, pose)
}

/// Draws round-trip frames: one renderer for the truth and one for the recovery, so each builds
/// its BVH once and refits it frame after frame.
pub struct RoundtripAnimator<'a> {
    generator: &'a Generator,
    truth: Renderer<'a>,
    recovered: Renderer<'a>,
    size_px: u32,
}

impl<'a> RoundtripAnimator<'a> {
    /// Panels of `size_px × size_px` of `avatar` (whose face `generator` warps and whose camera
    /// places lines without a camera pose), rendered with `settings`.
    #[must_use]
    pub fn new(avatar: &'a Avatar, generator: &'a Generator, size_px: u32, settings: Settings) -> Self {
        let camera = generator.camera().with_size(size_px, size_px);
        Self {
            generator,
            truth: Renderer::new(avatar, camera, settings.clone()),
            recovered: Renderer::new(avatar, camera, settings),
            size_px,
        }
    }

    /// The three panels of `frame`, side by side.
    ///
    /// # Errors
    /// Invalid render settings.
    pub fn frame(&mut self, frame: &RoundtripFrame<'_>) -> Result<Pixmap, RenderError> {
        let size = self.size_px;
        let panel_camera = frame.camera.with_size(size, size);
        let warp = Some(frame.identity).filter(|i| !i.is_neutral()).map(|i| self.generator.identity_warp(i));
        let truth_weights = MorphWeights::from(*frame.truth);
        let recovered_weights = MorphWeights::from(*frame.recovered);
        let rgba = |film: crate::render::Film| -> Vec<u8> {
            film.beauty.iter().flat_map(|&p| encode_pixel(p, Tonemap::None)).collect()
        };
        let truth = rgba(self.truth.render(
            &Frame::new(&truth_weights).posed(frame.truth_pose).warped(warp.as_ref()).through(panel_camera),
            None,
        )?);
        let recovered = rgba(
            self.recovered.render(
                &Frame::new(&recovered_weights)
                    .posed(frame.recovered_pose)
                    .warped(warp.as_ref())
                    .through(panel_camera),
                None,
            )?,
        );
        // A camera and its `with_size` copy project every point to the same place up to a scale
        // about the principal point.
        let scale = panel_camera.focal_px / frame.camera.focal_px;
        let points = frame
            .landmarks
            .iter()
            .map(|&p| (p - frame.camera.principal_px) * scale + panel_camera.principal_px)
            .collect();
        let (mae, pose) = frame_errors(frame.truth, frame.truth_pose, frame.recovered, frame.recovered_pose);
        let tile = |rgba: Vec<u8>, labels: Vec<String>, points: Vec<Vec2>| Tile {
            rgba,
            width: size,
            height: size,
            labels,
            points,
        };
        let p = frame.truth_pose;
        let tiles = [
            tile(
                truth.clone(),
                vec![
                    format!("#{} t {:.2}s truth", frame.index, frame.t_s),
                    format!("y{:.0} p{:.0} r{:.0}", p.yaw, p.pitch, p.roll),
                ],
                Vec::new(),
            ),
            tile(truth, vec![format!("landmarks ({})", frame.source)], points),
            tile(
                recovered,
                vec!["recovered".into(), format!("MAE {mae:.3}"), format!("pose {pose:.2} deg")],
                Vec::new(),
            ),
        ];
        Ok(compose(&tiles, 3))
    }
}
