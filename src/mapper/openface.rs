//! OpenFace 2.0 `FeatureExtraction` CSV as mapper input: one row per video frame, the 68 2-D
//! landmarks in the columns `x_0..x_67` and `y_0..y_67` (image pixels), with `frame`, `timestamp`
//! (seconds), `confidence` and `success`. Every other column (`face_id`, gaze, pose, 3-D points,
//! action units) is ignored.
//!
//! Layout from OpenFace's wiki, "Output Format" (TadasBaltrusaitis/OpenFace): the header is
//! `frame, face_id, timestamp, confidence, success, gaze_0_x, …` with a space after each comma
//! (older versions omit `face_id`), so names and values are trimmed. A row with `success` 0 is a
//! frame OpenFace could not track: it is set aside as skipped (the caller warns), not as bad input.

use std::collections::HashMap;
use std::path::Path;

use glam::Vec2;

use super::landmark_sequence::{BadFrame, Frame, InputError, InputKind, Sequence};
use crate::landmarks::{Landmarks, COUNT};

/// The columns a file must have besides the landmarks.
const REQUIRED: [&str; 4] = ["frame", "timestamp", "confidence", "success"];

/// Whether `line` looks like an OpenFace header: it names `success`, `timestamp` and `x_0`.
#[must_use]
pub fn is_header(line: &str) -> bool {
    let names: Vec<&str> = line.split(',').map(str::trim).collect();
    ["success", "timestamp", "x_0", "y_0"].iter().all(|n| names.contains(n))
}

/// The header's column positions.
struct Columns {
    count: usize,
    frame: usize,
    timestamp: usize,
    confidence: usize,
    success: usize,
    x: [usize; COUNT],
    y: [usize; COUNT],
}

impl Columns {
    fn from_header(path: &Path, line: &str) -> Result<Self, InputError> {
        let names: Vec<&str> = line.split(',').map(str::trim).collect();
        let index: HashMap<&str, usize> = names.iter().enumerate().rev().map(|(i, n)| (*n, i)).collect();
        let mut missing: Vec<String> =
            REQUIRED.iter().filter(|n| !index.contains_key(*n)).map(|n| (*n).to_owned()).collect();
        let mut points = |axis: &str| {
            let mut columns = [0; COUNT];
            let mut absent = Vec::new();
            for (i, column) in columns.iter_mut().enumerate() {
                match index.get(format!("{axis}_{i}").as_str()) {
                    Some(&at) => *column = at,
                    None => absent.push(i),
                }
            }
            match absent[..] {
                [] => {}
                [one] => missing.push(format!("{axis}_{one}")),
                _ if absent.len() == COUNT => missing.push(format!("{axis}_0..{axis}_{}", COUNT - 1)),
                [first, ..] => {
                    missing.push(format!("{axis}_{first} and {} more {axis}_ columns", absent.len() - 1))
                }
            }
            columns
        };
        let (x, y) = (points("x"), points("y"));
        if !missing.is_empty() {
            return Err(InputError::Format {
                path: path.to_path_buf(),
                problem: format!(
                    "line 1: not an OpenFace FeatureExtraction header: missing column(s) {}",
                    missing.join(", ")
                ),
            });
        }
        Ok(Self {
            count: names.len(),
            frame: index["frame"],
            timestamp: index["timestamp"],
            confidence: index["confidence"],
            success: index["success"],
            x,
            y,
        })
    }
}

/// What one row is.
enum Row {
    Tracked(Box<Frame>),
    /// `success` 0: the tracker lost the face; the problem says so.
    Lost(String),
}

fn parse_row(columns: &Columns, line: &str) -> Result<Row, String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != columns.count {
        return Err(format!("{} fields, the header has {}", fields.len(), columns.count));
    }
    let number = |at: usize, name: &str| -> Result<f64, String> {
        fields[at]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{name}` is {:?}, not a finite number", fields[at]))
    };
    let frame = fields[columns.frame]
        .parse::<u64>()
        .map_err(|_| format!("`frame` is {:?}, not a non-negative integer", fields[columns.frame]))?;
    let t_s = number(columns.timestamp, "timestamp")?;
    let confidence = number(columns.confidence, "confidence")?;
    let success = number(columns.success, "success")?;
    if success == 0.0 {
        return Ok(Row::Lost(format!(
            "frame {frame}: OpenFace did not track a face (success 0, confidence {confidence})"
        )));
    }
    if success != 1.0 {
        return Err(format!("`success` is {success}, not 0 or 1"));
    }
    let mut points = [Vec2::ZERO; COUNT];
    for (i, point) in points.iter_mut().enumerate() {
        let x = number(columns.x[i], &format!("x_{i}"))?;
        let y = number(columns.y[i], &format!("y_{i}"))?;
        *point = Vec2::new(x as f32, y as f32);
    }
    let landmarks = Landmarks::new(points).map_err(|i| format!("landmark {i} is out of range"))?;
    Ok(Row::Tracked(Box::new(Frame { frame, t_s, landmarks })))
}

/// Reads an OpenFace CSV's `text` (from `path`, for messages).
///
/// # Errors
/// The header lacks a required column, or no row has `success` 1 (and no row is bad either).
pub fn read(path: &Path, text: &str) -> Result<Sequence, InputError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else { return Err(InputError::Empty(path.to_path_buf())) };
    let columns = Columns::from_header(path, header)?;
    let mut frames: Vec<Frame> = Vec::new();
    let mut bad = Vec::new();
    let mut skipped = Vec::new();
    for (i, line) in lines {
        let location = format!("{}:{}", path.display(), i + 1);
        let problem = match parse_row(&columns, line) {
            Ok(Row::Tracked(frame)) => match frames.last() {
                Some(last) if frame.t_s <= last.t_s => format!(
                    "timestamp {} does not increase (previous tracked frame: {})",
                    frame.t_s, last.t_s
                ),
                _ => {
                    frames.push(*frame);
                    continue;
                }
            },
            Ok(Row::Lost(problem)) => {
                skipped.push(BadFrame { location, problem, good_before: frames.len() });
                continue;
            }
            Err(problem) => problem,
        };
        bad.push(BadFrame { location, problem, good_before: frames.len() });
    }
    if frames.is_empty() && bad.is_empty() && !skipped.is_empty() {
        return Err(InputError::Format {
            path: path.to_path_buf(),
            problem: format!("none of its {} rows tracked a face (success is 0 in every row)", skipped.len()),
        });
    }
    Ok(Sequence { source: path.to_path_buf(), kind: InputKind::OpenFace, frames, bad, skipped, image: None })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> String {
        let mut names = vec![
            "frame".to_owned(),
            "face_id".into(),
            "timestamp".into(),
            "confidence".into(),
            "success".into(),
        ];
        names.extend((0..68).map(|i| format!("x_{i}")));
        names.extend((0..68).map(|i| format!("y_{i}")));
        names.push("AU01_r".into());
        names.join(", ")
    }

    fn row(frame: u64, t: f64, success: u8, dx: f32) -> String {
        let mut v = vec![frame.to_string(), "0".into(), t.to_string(), "0.98".into(), success.to_string()];
        v.extend((0..68).map(|i| (100.0 + i as f32 * 3.0 + dx).to_string()));
        v.extend((0..68).map(|i| (200.0 + (i % 17) as f32).to_string()));
        v.push("0.5".into());
        v.join(", ")
    }

    #[test]
    fn rows_read_with_spaces_lost_frames_are_skipped_and_broken_rows_are_bad() {
        let path = Path::new("of.csv");
        assert!(is_header(&header()));
        assert!(!is_header("frame,timestamp,x_0"));
        let text = [
            header(),
            row(1, 0.0, 1, 0.0),
            row(2, 0.04, 0, 0.0),
            row(3, 0.08, 1, 1.5),
            "4, 0, 0.12".into(),
            row(5, 0.08, 1, 0.0),
        ]
        .join("\n");
        let seq = read(path, &text).unwrap();
        assert_eq!(seq.kind, InputKind::OpenFace);
        assert_eq!(seq.frames.len(), 2);
        assert_eq!((seq.frames[1].frame, seq.frames[1].t_s), (3, 0.08));
        assert_eq!(seq.frames[1].landmarks.point(2), Vec2::new(107.5, 202.0));
        assert_eq!(seq.skipped.len(), 1);
        assert_eq!(seq.skipped[0].location, "of.csv:3");
        assert!(seq.skipped[0].problem.contains("success 0"), "{}", seq.skipped[0].problem);
        assert_eq!(seq.bad.len(), 2);
        assert!(seq.bad[0].problem.contains("fields"), "{}", seq.bad[0].problem);
        assert!(seq.bad[1].problem.contains("does not increase"), "{}", seq.bad[1].problem);
    }

    #[test]
    fn a_header_without_landmarks_is_refused_by_name() {
        let err = read(Path::new("of.csv"), "frame, timestamp, confidence, success, x_0\n1, 0, 1, 1, 3")
            .unwrap_err();
        let text = err.to_string();
        assert!(
            text.starts_with("of.csv: line 1:") && text.contains("x_1") && text.contains("y_0"),
            "{text}"
        );
        let lost = [header(), row(1, 0.0, 0, 0.0)].join("\n");
        assert!(read(Path::new("of.csv"), &lost).unwrap_err().to_string().contains("success is 0"));
    }
}
