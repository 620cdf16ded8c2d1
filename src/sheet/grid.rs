//! Lays tiles out in a labelled grid with tiny-skia: the composition step of every sheet.

use glam::Vec2;
use tiny_skia::{Color, Paint, PathBuilder, Pixmap, PixmapPaint, Stroke, Transform};

use crate::output::text;

/// One picture of a sheet with its caption lines and optional landmark overlay.
#[derive(Clone, Debug)]
pub struct Tile {
    /// The picture, premultiplied-free 8-bit RGBA (as decoded from a PNG).
    pub rgba: Vec<u8>,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Caption lines drawn at the tile's top-left, first line first.
    pub labels: Vec<String>,
    /// Points to mark on the tile, in its pixel coordinates.
    pub points: Vec<Vec2>,
}

/// Gap between tiles in pixels.
const GAP_PX: u32 = 2;

/// Composes `tiles` row by row, `columns` per row, on a dark background.
///
/// # Panics
/// Never for tiles whose buffers match their sizes (checked by construction in this crate).
#[must_use]
pub fn compose(tiles: &[Tile], columns: u32) -> Pixmap {
    let columns = columns.max(1).min(tiles.len().max(1) as u32);
    let rows = (tiles.len() as u32).div_ceil(columns).max(1);
    let cell_w = tiles.iter().map(|t| t.width).max().unwrap_or(1);
    let cell_h = tiles.iter().map(|t| t.height).max().unwrap_or(1);
    let width = columns * cell_w + (columns + 1) * GAP_PX;
    let height = rows * cell_h + (rows + 1) * GAP_PX;
    let mut sheet = Pixmap::new(width, height).expect("non-zero sheet size");
    sheet.fill(Color::from_rgba8(24, 24, 28, 255));
    for (i, tile) in tiles.iter().enumerate() {
        let (col, row) = (i as u32 % columns, i as u32 / columns);
        let x = GAP_PX + col * (cell_w + GAP_PX);
        let y = GAP_PX + row * (cell_h + GAP_PX);
        if let Some(picture) = tile_pixmap(tile) {
            sheet.draw_pixmap(
                x as i32,
                y as i32,
                picture.as_ref(),
                &PixmapPaint::default(),
                Transform::identity(),
                None,
            );
        }
        draw_points(&mut sheet, &tile.points, Vec2::new(x as f32, y as f32));
        // Below 64 px a tile is too small for an 8 px font: captions would cover the face.
        let captions = if tile.width >= 64 { tile.labels.as_slice() } else { &[] };
        for (line, label) in captions.iter().enumerate() {
            let line_h = (text::GLYPH_PX + 4) as f32;
            text::draw_label(&mut sheet, label, x as f32, y as f32 + line as f32 * line_h, 1);
        }
    }
    sheet
}

fn tile_pixmap(tile: &Tile) -> Option<Pixmap> {
    let mut pixmap = Pixmap::new(tile.width, tile.height)?;
    if tile.rgba.len() != pixmap.data().len() {
        return None;
    }
    for (dst, src) in pixmap.pixels_mut().iter_mut().zip(tile.rgba.chunks_exact(4)) {
        *dst = tiny_skia::ColorU8::from_rgba(src[0], src[1], src[2], src[3]).premultiply();
    }
    Some(pixmap)
}

fn draw_points(sheet: &mut Pixmap, points: &[Vec2], origin: Vec2) {
    let mut paint = Paint::default();
    paint.set_color(Color::from_rgba8(40, 255, 120, 255));
    paint.anti_alias = true;
    let mut outline = Paint::default();
    outline.set_color(Color::from_rgba8(0, 0, 0, 200));
    for p in points {
        let c = origin + *p;
        if let Some(circle) = PathBuilder::from_circle(c.x, c.y, 1.6) {
            sheet.stroke_path(
                &circle,
                &outline,
                &Stroke { width: 1.0, ..Stroke::default() },
                Transform::identity(),
                None,
            );
            sheet.fill_path(&circle, &paint, tiny_skia::FillRule::Winding, Transform::identity(), None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tile(v: u8) -> Tile {
        Tile { rgba: [v, v, v, 255].repeat(16 * 16), width: 16, height: 16, labels: vec![], points: vec![] }
    }

    #[test]
    fn tiles_land_in_row_major_cells() {
        let sheet = compose(&[tile(50), tile(100), tile(150)], 2);
        assert_eq!((sheet.width(), sheet.height()), (2 * 16 + 3 * GAP_PX, 2 * 16 + 3 * GAP_PX));
        let at = |x: u32, y: u32| sheet.pixel(x, y).unwrap().demultiply().red();
        assert_eq!(at(GAP_PX + 8, GAP_PX + 8), 50);
        assert_eq!(at(2 * GAP_PX + 16 + 8, GAP_PX + 8), 100);
        assert_eq!(at(GAP_PX + 8, 2 * GAP_PX + 16 + 8), 150);
        assert_eq!(at(2 * GAP_PX + 16 + 8, 2 * GAP_PX + 16 + 8), 24, "empty cell is background");
    }

    #[test]
    fn labels_and_points_draw_over_the_tile() {
        let plain = compose(&[tile(128)], 1);
        let mut marked = tile(128);
        marked.labels.push("JawOpen".into());
        marked.points.push(Vec2::new(12.0, 12.0));
        let drawn = compose(&[marked], 1);
        assert_ne!(plain.data(), drawn.data());
        let green = drawn.pixel(GAP_PX + 12, GAP_PX + 12).unwrap().demultiply();
        assert!(green.green() > 200 && green.red() < 100, "{green:?}");
    }
}
