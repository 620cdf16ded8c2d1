//! Text labels drawn into tiny-skia pixmaps with an 8×8 bitmap font compiled into the binary
//! (the `font8x8` crate's public-domain glyphs), so output never depends on installed fonts.

use font8x8::UnicodeFonts as _;
use tiny_skia::{Color, Paint, Pixmap, Rect, Transform};

/// Glyph cell size in font pixels.
pub const GLYPH_PX: u32 = 8;

/// Width in pixels of `text` drawn at `scale`.
#[must_use]
pub fn text_width_px(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * GLYPH_PX * scale
}

/// Draws `text` with its top-left corner at (`x`, `y`), each font pixel a `scale`×`scale` square.
/// Characters outside the font's basic Latin set draw as `?`.
pub fn draw_text(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, scale: u32, color: Color) {
    let mut paint = Paint::default();
    paint.set_color(color);
    paint.anti_alias = false;
    let s = scale as f32;
    for (i, ch) in text.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS.get(ch).or_else(|| font8x8::BASIC_FONTS.get('?')).unwrap_or([0; 8]);
        let left = x + (i as u32 * GLYPH_PX * scale) as f32;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    if let Some(rect) = Rect::from_xywh(left + col as f32 * s, y + row as f32 * s, s, s) {
                        pixmap.fill_rect(rect, &paint, Transform::identity(), None);
                    }
                }
            }
        }
    }
}

/// Draws `text` on a translucent dark box, readable over any picture.
pub fn draw_label(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, scale: u32) {
    let pad = scale as f32 * 2.0;
    let (w, h) = (text_width_px(text, scale) as f32, (GLYPH_PX * scale) as f32);
    if let Some(rect) = Rect::from_xywh(x, y, w + 2.0 * pad, h + 2.0 * pad) {
        let mut paint = Paint::default();
        paint.set_color(Color::from_rgba8(0, 0, 0, 170));
        pixmap.fill_rect(rect, &paint, Transform::identity(), None);
    }
    draw_text(pixmap, text, x + pad, y + pad, scale, Color::WHITE);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_draws_inside_its_box_and_differs_by_glyph() {
        let render = |t: &str| {
            let mut p = Pixmap::new(40, 12).unwrap();
            draw_text(&mut p, t, 2.0, 2.0, 1, Color::WHITE);
            p
        };
        let a = render("Ab");
        let lit: Vec<(u32, u32)> = (0..12)
            .flat_map(|y| (0..40).map(move |x| (x, y)))
            .filter(|&(x, y)| a.pixel(x, y).unwrap().alpha() > 0)
            .collect();
        assert!(!lit.is_empty());
        assert!(lit.iter().all(|&(x, y)| (2..18).contains(&x) && (2..10).contains(&y)), "{lit:?}");
        assert_ne!(render("Ab").data(), render("Ac").data());
        assert_eq!(text_width_px("JawOpen", 2), 112);
    }
}
