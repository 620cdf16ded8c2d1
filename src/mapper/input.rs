//! Landmark sequences for the mapper: `synth` JSON Lines, an OpenFace CSV, a single landmark file
//! (`face_recognition` JSON, JSON array or `.pts`), or a folder of `.pts` files; every problem is
//! located by file and line, and bad frames are kept aside for the caller's policy.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::landmarks::{read_file, Landmarks, LandmarksError};

pub use super::landmark_sequence::{
    BadFrame, Frame, FrameImage, InputError, InputKind, LeadIn, Sequence, MAX_BAD_FRACTION,
};

/// Largest image edge accepted from a line, pixels.
const MAX_EDGE_PX: u64 = 1 << 16;

/// Reads `path`: a folder of `.pts` files (timestamps `index / pts_fps`), an OpenFace CSV (a
/// `.csv` name, or a first line that is OpenFace's header), JSON Lines (a `.jsonl` name, or a
/// first line that is an object with `landmarks`), or else one landmark file.
///
/// # Errors
/// The path cannot be read, a single landmark file is wrong, or there are no frames. Bad frames of
/// a sequence are returned in [`Sequence::bad`], not as errors; see [`Sequence::accept`].
pub fn read(path: &Path, pts_fps: f64) -> Result<Sequence, InputError> {
    let io = |source| InputError::Io { path: path.to_path_buf(), source };
    let sequence = if path.is_dir() {
        read_pts_folder(path, pts_fps)?
    } else {
        let text = crate::input::read_text(path, crate::input::Cap::Text).map_err(io)?;
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        let first_is_frame = serde_json::from_str::<Value>(first).is_ok_and(|v| v.get("landmarks").is_some());
        let csv_name = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if csv_name || super::openface::is_header(first) {
            super::openface::read(path, &text)?
        } else if first_is_frame || path.extension().is_some_and(|e| e == "jsonl") {
            read_json_lines(path, &text)?
        } else {
            let landmarks = read_file(path)?;
            Sequence {
                source: path.to_path_buf(),
                kind: InputKind::SingleFrame,
                frames: vec![Frame { frame: 0, t_s: 0.0, landmarks }],
                bad: Vec::new(),
                skipped: Vec::new(),
                image: None,
            }
        }
    };
    if sequence.frames.is_empty() && sequence.bad.is_empty() {
        return Err(InputError::Empty(path.to_path_buf()));
    }
    Ok(sequence)
}

fn read_json_lines(path: &Path, text: &str) -> Result<Sequence, InputError> {
    let mut frames: Vec<Frame> = Vec::new();
    let mut bad = Vec::new();
    // The first good frame's image and line, and whether any good frame lacked one.
    let mut image: Option<(Option<FrameImage>, usize)> = None;
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let location = format!("{}:{}", path.display(), i + 1);
        match parse_line(line, i as u64, path) {
            Ok((frame, this)) => match frames.last() {
                Some(last) if frame.t_s <= last.t_s => bad.push(BadFrame {
                    location,
                    problem: format!(
                        "timestamp t = {} does not increase (previous frame: {})",
                        frame.t_s, last.t_s
                    ),
                    good_before: frames.len(),
                }),
                _ => {
                    match image {
                        None => image = Some((this, i + 1)),
                        Some((first, first_line)) if first != this => {
                            let describe = |m: Option<FrameImage>| {
                                m.map_or_else(|| "not given".to_owned(), |m| m.to_string())
                            };
                            return Err(InputError::MixedImages {
                                location,
                                first: describe(first),
                                first_line,
                                this: describe(this),
                            });
                        }
                        Some(_) => {}
                    }
                    frames.push(frame);
                }
            },
            Err(problem) => bad.push(BadFrame { location, problem, good_before: frames.len() }),
        }
    }
    let image = image.and_then(|(m, _)| m);
    Ok(Sequence {
        source: path.to_path_buf(),
        kind: InputKind::JsonLines,
        frames,
        bad,
        skipped: Vec::new(),
        image,
    })
}

/// The line's `image` (from `detect`) or `camera` (from `synth`), if any.
fn parse_image(value: &Value) -> Result<Option<FrameImage>, String> {
    let edge = |v: &Value, key: &str, field: &str| -> Result<u32, String> {
        v.get(key)
            .and_then(Value::as_u64)
            .filter(|&e| (1..=MAX_EDGE_PX).contains(&e))
            .map(|e| e as u32)
            .ok_or_else(|| format!("`{field}.{key}` is not an image edge of 1 to {MAX_EDGE_PX} pixels"))
    };
    let number = |v: &Value, key: &str| -> Result<f32, String> {
        v.get(key)
            .and_then(crate::input::number::json_f32)
            .ok_or_else(|| format!("`camera.{key}` is not a finite number"))
    };
    if let Some(image) = value.get("image") {
        let (width_px, height_px) = (edge(image, "width", "image")?, edge(image, "height", "image")?);
        return Ok(Some(FrameImage { width_px, height_px, intrinsics: None, world_from_camera: None }));
    }
    let Some(camera) = value.get("camera") else { return Ok(None) };
    let (width_px, height_px) = (edge(camera, "width_px", "camera")?, edge(camera, "height_px", "camera")?);
    let focal = number(camera, "focal_px")?;
    if focal <= 0.0 {
        return Err(format!("`camera.focal_px` {focal} is not positive"));
    }
    let principal: [f32; 2] =
        serde_json::from_value(camera.get("principal_px").cloned().unwrap_or(Value::Null))
            .map_err(|_| "`camera.principal_px` is not two numbers".to_owned())?;
    let world_from_camera: Option<[[f32; 4]; 3]> = match camera.get("world_from_camera") {
        None | Some(Value::Null) => None,
        Some(rows) => Some(
            serde_json::from_value(rows.clone())
                .map_err(|_| "`camera.world_from_camera` is not three rows of four numbers".to_owned())?,
        ),
    };
    let finite = principal.iter().chain(world_from_camera.iter().flatten().flatten()).all(|x| x.is_finite());
    if !finite {
        return Err("`camera` holds a value that is not a finite number".into());
    }
    Ok(Some(FrameImage { width_px, height_px, intrinsics: Some((focal, principal)), world_from_camera }))
}

fn parse_line(line: &str, position: u64, path: &Path) -> Result<(Frame, Option<FrameImage>), String> {
    let value: Value = crate::input::json::parse(line).map_err(|e| format!("invalid JSON: {e}"))?;
    let t_s = value
        .get("t")
        .ok_or("missing `t`")?
        .as_f64()
        .filter(|t| t.is_finite())
        .ok_or("`t` is not a finite number")?;
    let frame = match value.get("frame") {
        None => position,
        Some(v) => v.as_u64().ok_or("`frame` is not a non-negative integer")?,
    };
    let points = value.get("landmarks").ok_or("missing `landmarks`")?;
    if !points.is_array() {
        return Err("`landmarks` is not an array of 68 [x, y] pairs".into());
    }
    let landmarks = Landmarks::from_json_value(points, path).map_err(|e| match e {
        LandmarksError::Key { key, problem, .. } => format!("landmarks{key}: {problem}"),
        LandmarksError::File { problem, .. } | LandmarksError::Line { problem, .. } => {
            format!("landmarks: {problem}")
        }
        LandmarksError::Io { source, .. } => source.to_string(),
    })?;
    Ok((Frame { frame, t_s, landmarks }, parse_image(&value)?))
}

fn read_pts_folder(dir: &Path, fps: f64) -> Result<Sequence, InputError> {
    let io = |source| InputError::Io { path: dir.to_path_buf(), source };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "pts"))
        .collect();
    files.sort();
    let mut frames = Vec::new();
    let mut bad = Vec::new();
    for (index, file) in files.iter().enumerate() {
        match read_file(file) {
            Ok(landmarks) => frames.push(Frame { frame: index as u64, t_s: index as f64 / fps, landmarks }),
            Err(e) => bad.push(BadFrame {
                location: file.display().to_string(),
                problem: e.to_string().trim_start_matches(&format!("{}:", file.display())).trim().to_string(),
                good_before: frames.len(),
            }),
        }
    }
    Ok(Sequence {
        source: dir.to_path_buf(),
        kind: InputKind::PtsFolder,
        frames,
        bad,
        skipped: Vec::new(),
        image: None,
    })
}
