//! The round trip as a picture: a row of truth renders, below it a row of renders of what the
//! mapper recovered (each with its error figure), and a row of difference heat maps.

use glam::Vec2;
use tiny_skia::Pixmap;

use super::grid::{compose, Tile};
use super::tiles::TileRenderer;
use crate::avatar::MorphWeights;
use crate::blendshape::Blendshape;
use crate::camera::Camera;
use crate::compare::{difference_heat_map, Raster};
use crate::render::RenderError;
use crate::report::SampleResult;

/// The labels of a truth tile: its index and its strongest shapes.
fn truth_labels(index: usize, sample: &SampleResult) -> Vec<String> {
    let mut active: Vec<(Blendshape, f32)> = sample.params.weights.nonzero().collect();
    active.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut labels =
        vec![format!("#{index} truth y{:.0} p{:.0}", sample.params.pose.yaw, sample.params.pose.pitch)];
    labels.extend(active.iter().take(3).map(|(b, w)| format!("{} {w:.2}", b.seed_name())));
    labels
}

/// Mean absolute weight error over the 51 and mean absolute angle error of one sample.
#[must_use]
pub fn sample_errors(sample: &SampleResult) -> (f32, f32) {
    let mae =
        Blendshape::ALL.iter().map(|&b| (sample.params.weights[b] - sample.weights[b]).abs()).sum::<f32>()
            / Blendshape::COUNT as f32;
    let (t, r) = (sample.params.pose, sample.pose);
    let pose = ((t.yaw - r.yaw).abs() + (t.pitch - r.pitch).abs() + (t.roll - r.roll).abs()) / 3.0;
    (mae, pose)
}

/// Renders the three rows for `samples`. With `seen_through`, the camera the mapper's landmarks
/// were found through (same pose and field of view as the renderer's, another image size), the
/// truth tiles also show the points the mapper saw.
///
/// # Errors
/// Invalid render settings.
pub fn render_roundtrip_sheet(
    renderer: &mut TileRenderer<'_>,
    samples: &[SampleResult],
    seen_through: Option<&Camera>,
    on_tile: &dyn Fn(usize),
) -> Result<Pixmap, RenderError> {
    let tile_camera = *renderer.camera();
    // A camera and its `with_size` copy project every point to the same place up to a scale
    // about the principal point.
    let to_tile = |source: &Camera, p: Vec2| {
        let scale = tile_camera.focal_px / source.focal_px;
        (p - source.principal_px) * scale + tile_camera.principal_px
    };
    let (w, h) = (renderer.camera().width_px, renderer.camera().height_px);
    let mut truth_row = Vec::new();
    let mut recovered_row = Vec::new();
    let mut diff_row = Vec::new();
    for (i, sample) in samples.iter().enumerate() {
        let p = &sample.params;
        let truth = renderer.render(&MorphWeights::from(p.weights), &p.pose, &p.identity)?;
        on_tile(3 * i + 1);
        let recovered = renderer.render(&MorphWeights::from(sample.weights), &sample.pose, &p.identity)?;
        on_tile(3 * i + 2);
        let (a, b) = (
            Raster::from_rgba8(w as usize, h as usize, &truth.rgba),
            Raster::from_rgba8(w as usize, h as usize, &recovered.rgba),
        );
        let heat = difference_heat_map(&a, &b, 64.0);
        let max_diff = crate::compare::compare(&a, &b, &crate::compare::Tolerance::default()).max_diff;
        let (mae, pose) = sample_errors(sample);
        let tile = |rgba: Vec<u8>, labels: Vec<String>| Tile {
            rgba,
            width: w,
            height: h,
            labels,
            points: Vec::new(),
        };
        let mut truth_tile = tile(truth.rgba, truth_labels(i, sample));
        if let Some(source) = seen_through {
            truth_tile.points = sample.landmarks.points().iter().map(|&p| to_tile(source, p)).collect();
        }
        truth_row.push(truth_tile);
        recovered_row.push(tile(
            recovered.rgba,
            vec!["recovered".into(), format!("MAE {mae:.3}"), format!("pose {pose:.2} deg")],
        ));
        diff_row.push(tile(heat, vec![format!("diff max {max_diff:.0}")]));
        on_tile(3 * i + 3);
    }
    let columns = samples.len().max(1) as u32;
    let tiles: Vec<Tile> = truth_row.into_iter().chain(recovered_row).chain(diff_row).collect();
    Ok(compose(&tiles, columns))
}
