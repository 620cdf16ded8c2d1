//! The expression sheet: neutral plus every blendshape at weight 1 (or the presets), each tile
//! labelled with its seed and ARKit names, optionally with the generator's 68 points on top.

use glam::Vec4;
use tiny_skia::Pixmap;

use super::grid::{compose, Tile};
use super::tiles::{RenderedTile, TileRenderer};
use crate::avatar::MorphWeights;
use crate::blendshape::{Blendshape, Weights};
use crate::face::{Identity, Preset};
use crate::pose::HeadPose;
use crate::render::RenderError;

/// One tile of a sheet: its caption and its weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Caption lines.
    pub labels: Vec<String>,
    /// What to render.
    pub weights: MorphWeights,
}

/// Neutral, then each of `shapes` at weight 1, labelled `seed name` / `ARKit name`.
#[must_use]
pub fn blendshape_entries(shapes: &[Blendshape]) -> Vec<Entry> {
    let mut entries = vec![Entry { labels: vec!["neutral".into()], weights: MorphWeights::default() }];
    entries.extend(shapes.iter().map(|&b| Entry {
        labels: vec![b.seed_name().to_owned(), b.arkit_name().to_owned()],
        weights: MorphWeights::from(Weights::NEUTRAL.with(b, 1.0)),
    }));
    entries
}

/// Every expression preset, labelled with its name.
#[must_use]
pub fn preset_entries() -> Vec<Entry> {
    Preset::ALL
        .iter()
        .map(|p| Entry { labels: vec![p.name().to_owned()], weights: MorphWeights::from(p.weights()) })
        .collect()
}

/// The rendered sheet: the labelled 8-bit picture, and the tiles' linear beauty for EXR output.
pub struct Sheet {
    /// The composed picture.
    pub pixmap: Pixmap,
    /// Each tile's pixels, in entry order.
    pub tiles: Vec<RenderedTile>,
}

/// Whether a sheet's tiles show the generator's landmarks over the picture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LandmarkOverlay {
    /// Pictures only.
    #[default]
    Hidden,
    /// The 68 landmarks drawn on each tile (when the avatar has landmark anchors).
    Drawn,
}

/// Renders `entries` with `renderer` and lays them out `columns` wide; `on_tile` is told as each
/// tile finishes (for a progress bar).
///
/// # Errors
/// Invalid render settings.
pub fn render_sheet(
    renderer: &mut TileRenderer<'_>,
    entries: &[Entry],
    columns: u32,
    landmarks: LandmarkOverlay,
    on_tile: &dyn Fn(usize),
) -> Result<Sheet, RenderError> {
    let (w, h) = (renderer.camera().width_px, renderer.camera().height_px);
    let mut tiles = Vec::with_capacity(entries.len());
    let mut rendered = Vec::with_capacity(entries.len());
    for (i, entry) in entries.iter().enumerate() {
        let tile = renderer.render(&entry.weights, &HeadPose::FRONTAL, &Identity::NEUTRAL)?;
        tiles.push(Tile {
            rgba: tile.rgba.clone(),
            width: w,
            height: h,
            labels: entry.labels.clone(),
            points: if landmarks == LandmarkOverlay::Drawn {
                tile.landmarks.map(|p| p.to_vec()).unwrap_or_default()
            } else {
                Vec::new()
            },
        });
        rendered.push(tile);
        on_tile(i + 1);
    }
    Ok(Sheet { pixmap: compose(&tiles, columns), tiles: rendered })
}

/// Linear beauty of the sheet's tiles laid out like the picture (no labels, no gaps), for EXR.
#[must_use]
pub fn linear_mosaic(tiles: &[Vec<Vec4>], tile_w: u32, tile_h: u32, columns: u32) -> (u32, u32, Vec<Vec4>) {
    let columns = columns.max(1).min(tiles.len().max(1) as u32);
    let rows = (tiles.len() as u32).div_ceil(columns).max(1);
    let (w, h) = (columns * tile_w, rows * tile_h);
    let mut out = vec![Vec4::ZERO; (w * h) as usize];
    for (i, tile) in tiles.iter().enumerate() {
        let (cx, cy) = ((i as u32 % columns) * tile_w, (i as u32 / columns) * tile_h);
        for y in 0..tile_h {
            for x in 0..tile_w {
                out[((cy + y) * w + cx + x) as usize] = tile[(y * tile_w + x) as usize];
            }
        }
    }
    (w, h, out)
}
