//! Live Link Face's CSV: the layout Epic's Live Link Face iOS app records a take in, so a mapped
//! sequence opens in the tools that read those takes (Unreal's importers, Blender and Maya add-ons).
//!
//! The layout, as published importers of the app's takes read it (JimWest/PyLiveLinkFace and the
//! Blender add-ons built on it, the `LIVE_LINK_FACE_HEADER` they spell out):
//!
//! - header `Timecode,BlendShapeCount,` then the 52 ARKit names in the app's order, first letter
//!   upper-case (`EyeBlinkLeft,EyeLookDownLeft,…,TongueOut`), then `HeadYaw,HeadPitch,HeadRoll,
//!   LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll`;
//! - `BlendShapeCount` is 61: the 52 curves and the 9 angles (Unreal's `EARFaceBlendShape` has 61
//!   members before `MAX`, and the app's recordings say 61);
//! - `Timecode` is `HH:MM:SS:FF.mmm`: hours, minutes, seconds, the frame within the second at the
//!   take's frame rate, and the sub-frame in thousandths of a frame (the app stamps frames with
//!   Unreal's `FQualifiedFrameTime`, a frame number and a fractional sub-frame).
//!
//! Our choices, where the app's own documentation says nothing:
//! - the timecode counts from t = 0 of the input, not the time of day, at `fps` frames a second
//!   (`yanimoji map` uses the input's own rate);
//! - head angles are **radians**, signs as [`super::head_radians`] says (yaw > 0 turns the face to
//!   the subject's left, pitch > 0 tips it down, roll > 0 tilts it towards the right shoulder);
//!   MeFaMo, written to stand in for the app's stream, sends radians too;
//! - `TongueOut` and the six eye angles are 0: landmarks say nothing about them (gaze stays in the
//!   `eyeLook*` curves);
//! - weights are written as the shortest decimal that reads back as the same `f32`.

use std::io::{self, Write};

use super::{arkit_weight, head_radians, CurveFrame, ARKIT_LOCATIONS};

/// The `BlendShapeCount` column's value: 52 curves and 9 angles.
pub const BLEND_SHAPE_COUNT: usize = 61;

/// The nine angle columns after the curves.
pub const ANGLE_COLUMNS: [&str; 9] = [
    "HeadYaw",
    "HeadPitch",
    "HeadRoll",
    "LeftEyeYaw",
    "LeftEyePitch",
    "LeftEyeRoll",
    "RightEyeYaw",
    "RightEyePitch",
    "RightEyeRoll",
];

/// An ARKit name as Live Link Face's column spells it (`eyeBlinkLeft` → `EyeBlinkLeft`).
#[must_use]
pub fn column_name(arkit: &str) -> String {
    let mut chars = arkit.chars();
    chars.next().map(|c| c.to_ascii_uppercase().to_string() + chars.as_str()).unwrap_or_default()
}

/// The header's 63 column names.
#[must_use]
pub fn header() -> Vec<String> {
    let mut columns = vec!["Timecode".to_owned(), "BlendShapeCount".to_owned()];
    columns.extend(ARKIT_LOCATIONS.iter().map(|n| column_name(n)));
    columns.extend(ANGLE_COLUMNS.iter().map(|n| (*n).to_owned()));
    columns
}

/// `t_s` as `HH:MM:SS:FF.mmm` at `fps` frames a second, rounded to the nearest thousandth of a
/// frame; `None` for a negative or non-finite time or a zero rate.
#[must_use]
pub fn timecode(t_s: f64, fps: u32) -> Option<String> {
    if !t_s.is_finite() || t_s < 0.0 || fps == 0 {
        return None;
    }
    let thousandths = (t_s * f64::from(fps) * 1000.0).round();
    if thousandths >= u64::MAX as f64 {
        return None;
    }
    let thousandths = thousandths as u64;
    let (frames, sub) = (thousandths / 1000, thousandths % 1000);
    let (seconds, frame) = (frames / u64::from(fps), frames % u64::from(fps));
    let (hours, minutes, seconds) = (seconds / 3600, seconds / 60 % 60, seconds % 60);
    Some(format!("{hours:02}:{minutes:02}:{seconds:02}:{frame:02}.{sub:03}"))
}

/// Reads a `HH:MM:SS:FF.mmm` timecode (the `.mmm` may be absent) back to seconds at `fps`.
#[must_use]
pub fn parse_timecode(text: &str, fps: u32) -> Option<f64> {
    let (clock, sub) = match text.split_once('.') {
        Some((clock, sub)) => (clock, format!("0.{sub}").parse::<f64>().ok()?),
        None => (text, 0.0),
    };
    let parts: Vec<u64> = clock.split(':').map(|p| p.parse().ok()).collect::<Option<_>>()?;
    let [h, m, s, f] = parts[..] else { return None };
    if m >= 60 || s >= 60 || f >= u64::from(fps) {
        return None;
    }
    Some((h * 3600 + m * 60 + s) as f64 + (f as f64 + sub) / f64::from(fps))
}

/// Writes `frames` as a Live Link Face CSV with timecodes at `fps`.
///
/// # Errors
/// A frame's time cannot be a timecode (negative or not finite), or the writer fails.
pub fn write(out: &mut dyn Write, frames: &[CurveFrame], fps: u32) -> io::Result<()> {
    writeln!(out, "{}", header().join(","))?;
    for f in frames {
        let code = timecode(f.t_s, fps).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "frame {}: t = {} s cannot be a Live Link Face timecode (it must be a time >= 0)",
                    f.frame, f.t_s
                ),
            )
        })?;
        write!(out, "{code},{BLEND_SHAPE_COUNT}")?;
        for name in ARKIT_LOCATIONS {
            write!(out, ",{}", arkit_weight(&f.weights, name))?;
        }
        let [yaw, pitch, roll] = head_radians(&f.pose);
        writeln!(out, ",{yaw},{pitch},{roll},0,0,0,0,0,0")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_is_the_apps_63_columns() {
        let h = header();
        assert_eq!(h.len(), 63);
        assert_eq!(h[..4], ["Timecode", "BlendShapeCount", "EyeBlinkLeft", "EyeLookDownLeft"]);
        assert_eq!(h[16..20], ["JawForward", "JawRight", "JawLeft", "JawOpen"]);
        assert_eq!(h[53], "TongueOut");
        assert_eq!(h[54], "HeadYaw");
        assert_eq!(h[62], "RightEyeRoll");
        assert_eq!(BLEND_SHAPE_COUNT, h.len() - 2);
    }

    #[test]
    fn timecodes_count_frames_and_thousandths_and_read_back() {
        assert_eq!(timecode(0.0, 60).unwrap(), "00:00:00:00.000");
        assert_eq!(timecode(1.0 / 30.0 * 31.0, 30).unwrap(), "00:00:01:01.000");
        assert_eq!(timecode(3723.5 + 0.25 / 60.0, 60).unwrap(), "01:02:03:30.250");
        assert_eq!(timecode(59.0 / 60.0 + 0.9999 / 60.0, 60).unwrap(), "00:00:01:00.000", "carries");
        assert_eq!(timecode(-0.1, 60), None);
        assert_eq!(timecode(f64::NAN, 60), None);
        for t in [0.0, 0.0333, 1.7, 12.345_678, 4000.0] {
            let back = parse_timecode(&timecode(t, 60).unwrap(), 60).unwrap();
            assert!((back - t).abs() <= 0.5 / 60_000.0 + 1e-9, "{t} → {back}");
        }
        assert_eq!(parse_timecode("00:00:01:60.000", 60), None, "frame beyond the rate");
        assert_eq!(parse_timecode("00:00:01", 60), None);
        assert_eq!(parse_timecode("00:00:02:15", 30), Some(2.5));
    }
}
