//! The round trip as a picture: one bar per blendshape (MAE, with a tick at the max error),
//! grouped and coloured by observability class, so failures show at a glance.

use tiny_skia::{Color, Paint, Pixmap, Rect, Transform};

use super::roundtrip::RoundTrip;
use super::table::ordered;
use crate::output::text;

const ROW_PX: u32 = 12;
const LABEL_PX: u32 = 17 * 8 + 8;
const BAR_PX: u32 = 400;

fn class_color(c: char) -> Color {
    match c {
        'S' => Color::from_rgba8(70, 170, 90, 255),
        'M' => Color::from_rgba8(80, 140, 210, 255),
        'W' => Color::from_rgba8(220, 160, 60, 255),
        _ => Color::from_rgba8(150, 150, 150, 255),
    }
}

fn fill(pixmap: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, color: Color) {
    if let Some(rect) = Rect::from_xywh(x, y, w.max(1.0), h) {
        let mut paint = Paint::default();
        paint.set_color(color);
        pixmap.fill_rect(rect, &paint, Transform::identity(), None);
    }
}

/// The chart: MAE bars on a 0–`full_scale` axis (errors beyond it are clipped).
#[must_use]
pub fn chart(report: &RoundTrip) -> Pixmap {
    let rows = ordered(report);
    let full_scale = 0.5_f32;
    let header = 3 * ROW_PX;
    let width = LABEL_PX + BAR_PX + 80;
    let height = header + rows.len() as u32 * ROW_PX + 2 * ROW_PX;
    let mut pixmap = Pixmap::new(width, height).expect("non-zero");
    pixmap.fill(Color::from_rgba8(250, 250, 250, 255));
    let title = format!(
        "{}: {} samples  MAE S+M {:.4}  all {:.4}  pose {:.2} deg",
        report.mapper,
        report.count,
        report.summary.mae_strong_moderate,
        report.summary.mae_all,
        report.summary.pose_mae_deg
    );
    let dark = Color::from_rgba8(20, 20, 20, 255);
    text::draw_text(&mut pixmap, &title, 4.0, 4.0, 1, dark);
    text::draw_text(
        &mut pixmap,
        "bar: MAE, tick: max error, axis 0..0.5; colour: S M W U",
        4.0,
        16.0,
        1,
        dark,
    );
    for g in 0..=5 {
        let x = (LABEL_PX + g * BAR_PX / 5) as f32;
        fill(
            &mut pixmap,
            x,
            header as f32 - 4.0,
            1.0,
            (rows.len() as u32 * ROW_PX + 4) as f32,
            Color::from_rgba8(210, 210, 210, 255),
        );
    }
    for (i, row) in rows.iter().enumerate() {
        let y = (header + i as u32 * ROW_PX) as f32;
        text::draw_text(&mut pixmap, &format!("{} {}", row.observability, row.name), 4.0, y + 2.0, 1, dark);
        let scale = BAR_PX as f32 / full_scale;
        fill(
            &mut pixmap,
            LABEL_PX as f32,
            y + 2.0,
            row.mae.min(full_scale) * scale,
            (ROW_PX - 4) as f32,
            class_color(row.observability),
        );
        fill(
            &mut pixmap,
            LABEL_PX as f32 + row.max_error.min(full_scale) * scale,
            y + 1.0,
            2.0,
            (ROW_PX - 2) as f32,
            dark,
        );
        text::draw_text(
            &mut pixmap,
            &format!("{:.3}", row.mae),
            (LABEL_PX + BAR_PX + 8) as f32,
            y + 2.0,
            1,
            dark,
        );
    }
    pixmap
}
