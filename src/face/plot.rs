//! Landmark plots as PNG: the group polylines, the points and their index numbers, drawn with
//! tiny-skia. tiny-skia has no text, so the numbers use a built-in 3×5 bitmap digit font.

use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use crate::landmarks::Landmarks;

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Zero or absurd image size.
    #[error("cannot make a {0}×{1} plot")]
    Size(u32, u32),
    /// PNG encoding failed.
    #[error("PNG encoding: {0}")]
    Png(String),
}

/// The polylines drawn, as index runs; `true` closes the run into a loop.
pub const POLYLINES: [(&[usize], bool); 9] = [
    (&[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16], false),
    (&[17, 18, 19, 20, 21], false),
    (&[22, 23, 24, 25, 26], false),
    (&[27, 28, 29, 30], false),
    (&[31, 32, 33, 34, 35], false),
    (&[36, 37, 38, 39, 40, 41], true),
    (&[42, 43, 44, 45, 46, 47], true),
    (&[48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59], true),
    (&[60, 61, 62, 63, 64, 65, 66, 67], true),
];

// Colour per polyline: jaw grey, image-left (subject's right) features blue, image-right (subject's
// left) features orange, midline green, lips pink.
const COLOURS: [[u8; 3]; 9] = [
    [170, 170, 170],
    [90, 150, 255],
    [255, 150, 60],
    [90, 210, 120],
    [90, 210, 120],
    [90, 150, 255],
    [255, 150, 60],
    [240, 100, 160],
    [240, 100, 160],
];

/// 3×5 digits, one row per entry, bit 2 the left column.
const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b001, 0b001, 0b001],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

fn paint(rgb: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(rgb[0], rgb[1], rgb[2], 255));
    p.anti_alias = true;
    p
}

/// Draws `number` with its top-left corner at (x, y), font pixels `cell` image pixels wide.
pub fn draw_number(pixmap: &mut Pixmap, number: usize, x: f32, y: f32, cell: f32, rgb: [u8; 3]) {
    let mut p = paint(rgb);
    p.anti_alias = false;
    let text = number.to_string();
    for (k, ch) in text.bytes().enumerate() {
        let glyph = DIGITS[usize::from(ch - b'0')];
        let left = x + k as f32 * 4.0 * cell;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..3 {
                if bits & (0b100 >> col) != 0 {
                    let rx = left + col as f32 * cell;
                    let ry = y + row as f32 * cell;
                    if let Some(rect) = Rect::from_xywh(rx, ry, cell, cell) {
                        pixmap.fill_rect(rect, &p, Transform::identity(), None);
                    }
                }
            }
        }
    }
}

/// The plot of `landmarks` on an image of `width_px` × `height_px` (the camera's), magnified by
/// `scale` so the numbers can be read.
///
/// # Errors
/// A zero-sized or over-large image.
pub fn render(landmarks: &Landmarks, width_px: u32, height_px: u32, scale: f32) -> Result<Pixmap, PlotError> {
    let (w, h) = ((width_px as f32 * scale) as u32, (height_px as f32 * scale) as u32);
    let mut pixmap = Pixmap::new(w, h).filter(|_| w <= 8192 && h <= 8192).ok_or(PlotError::Size(w, h))?;
    pixmap.fill(Color::from_rgba8(24, 24, 28, 255));
    draw(&mut pixmap, landmarks, scale);
    Ok(pixmap)
}

/// The plot drawn over `image` (an RGB picture the points were found on), at its own size, as
/// PNG bytes.
///
/// # Errors
/// An image larger than 8192 pixels a side, or PNG encoding failed.
pub fn over_image(landmarks: &Landmarks, image: &image::RgbImage) -> Result<Vec<u8>, PlotError> {
    let (w, h) = image.dimensions();
    let mut pixmap = Pixmap::new(w, h).filter(|_| w <= 8192 && h <= 8192).ok_or(PlotError::Size(w, h))?;
    for (out, px) in pixmap.data_mut().chunks_exact_mut(4).zip(image.pixels()) {
        out.copy_from_slice(&[px[0], px[1], px[2], 255]);
    }
    draw(&mut pixmap, landmarks, 1.0);
    pixmap.encode_png().map_err(|e| PlotError::Png(e.to_string()))
}

/// Draws the polylines, points and numbers onto `pixmap`, points scaled by `scale`.
fn draw(pixmap: &mut Pixmap, landmarks: &Landmarks, scale: f32) {
    let at = |i: usize| landmarks.point(i) * scale;
    let stroke = Stroke { width: 1.2 * scale.max(1.0), ..Stroke::default() };
    for ((run, closed), rgb) in POLYLINES.iter().zip(COLOURS) {
        let mut path = PathBuilder::new();
        path.move_to(at(run[0]).x, at(run[0]).y);
        for &i in &run[1..] {
            path.line_to(at(i).x, at(i).y);
        }
        if *closed {
            path.close();
        }
        if let Some(path) = path.finish() {
            pixmap.stroke_path(&path, &paint(rgb), &stroke, Transform::identity(), None);
        }
    }
    let dot = 1.6 * scale.max(1.0);
    for i in 0..68 {
        let p = at(i);
        if let Some(circle) = PathBuilder::from_circle(p.x, p.y, dot) {
            pixmap.fill_path(
                &circle,
                &paint([255, 255, 255]),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
        let cell = scale.max(1.0).round();
        draw_number(pixmap, i, p.x + dot + 1.0, p.y - 6.0 * cell, cell, [255, 230, 90]);
    }
}

/// The plot as PNG bytes (see [`render`]).
///
/// # Errors
/// As [`render`], or PNG encoding failed.
pub fn png(landmarks: &Landmarks, width_px: u32, height_px: u32, scale: f32) -> Result<Vec<u8>, PlotError> {
    render(landmarks, width_px, height_px, scale)?.encode_png().map_err(|e| PlotError::Png(e.to_string()))
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;

    #[test]
    fn digits_are_drawn_where_asked() {
        let mut pixmap = Pixmap::new(40, 20).unwrap();
        draw_number(&mut pixmap, 10, 2.0, 3.0, 2.0, [255, 0, 0]);
        let red = |x: u32, y: u32| pixmap.pixel(x, y).unwrap().red() == 255;
        // "1": the top-middle cell is on, the top-left cell off; "0": its centre is hollow.
        assert!(red(2 + 2, 3) && !red(2, 3));
        let zero_left = 2 + 8;
        assert!(red(zero_left, 3) && red(zero_left + 4, 3 + 4) && !red(zero_left + 2, 3 + 4));
        assert!(!red(30, 15));
    }

    #[test]
    fn points_are_drawn_at_their_positions() {
        let points =
            std::array::from_fn(|i| Vec2::new(10.0 + (i % 17) as f32 * 7.0, 10.0 + (i / 17) as f32 * 20.0));
        let landmarks = Landmarks::new(points).unwrap();
        let pixmap = render(&landmarks, 140, 100, 2.0).unwrap();
        let p = landmarks.point(20) * 2.0;
        let c = pixmap.pixel(p.x as u32, p.y as u32).unwrap();
        assert_eq!((c.red(), c.green(), c.blue()), (255, 255, 255));
        let corner = pixmap.pixel(279, 199).unwrap();
        assert_eq!((corner.red(), corner.green(), corner.blue()), (24, 24, 28));
        assert!(png(&landmarks, 140, 100, 1.0).unwrap().starts_with(b"\x89PNG"));
        assert!(matches!(render(&landmarks, 0, 10, 1.0), Err(PlotError::Size(..))));
    }
}
