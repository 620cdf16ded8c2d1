//! Reading and writing 68-point landmark files: iBUG `.pts`, `face_recognition` JSON, plain JSON.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::Vec2;
use serde_json::Value;

use super::{Group, Landmarks, COUNT};
use crate::input::number::{f32_from_f64, json_f32};
use crate::input::{read_text, Cap};

/// A landmark file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandmarksFormat {
    /// The iBUG 300-W `.pts` text format (`version: 1`, `n_points: 68`, `{`, 68 `x y` lines, `}`).
    Pts,
    /// `face_recognition`'s dictionary of named groups, `{"chin": [[x, y], …], …}`.
    FaceRecognition,
    /// A JSON array of 68 `[x, y]` pairs.
    JsonArray,
}

/// Why a landmark file could not be read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LandmarksError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A line of a `.pts` file is wrong.
    #[error("{path}:{line}: {problem}")]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// A key or element of a JSON file is wrong.
    #[error("{path}: {key}: {problem}")]
    Key {
        /// The file.
        path: PathBuf,
        /// The JSON key or path (`chin[3]`).
        key: String,
        /// What is wrong.
        problem: String,
    },
    /// The file is not valid JSON or not a landmark file at all.
    #[error("{path}: {problem}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// Reads a landmark file, choosing the format from its content (`.pts` text or either JSON form).
///
/// # Errors
/// See [`LandmarksError`]: the file, and the line or key at fault.
pub fn read_file(path: &Path) -> Result<Landmarks, LandmarksError> {
    let text = read_text(path, Cap::Text)
        .map_err(|source| LandmarksError::Io { path: path.to_path_buf(), source })?;
    let trimmed = text.trim_start();
    if trimmed.starts_with('{') || trimmed.starts_with('[') {
        let value: Value = crate::input::json::parse(&text).map_err(|e| LandmarksError::File {
            path: path.to_path_buf(),
            problem: format!("invalid JSON: {e}"),
        })?;
        Landmarks::from_json_value(&value, path)
    } else {
        Landmarks::from_pts(&text, path)
    }
}

impl Landmarks {
    /// Parses the iBUG `.pts` format; `path` is only used in error messages.
    ///
    /// # Errors
    /// A missing header or brace, a line that is not two finite numbers, or not 68 points.
    pub fn from_pts(text: &str, path: &Path) -> Result<Self, LandmarksError> {
        let err =
            |line: usize, problem: String| LandmarksError::Line { path: path.to_path_buf(), line, problem };
        let mut lines =
            text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).filter(|(_, l)| !l.is_empty());
        let mut declared = None;
        let mut opened = false;
        for (n, line) in lines.by_ref() {
            if let Some(rest) = line.strip_prefix("n_points:") {
                let count: usize =
                    rest.trim().parse().map_err(|_| err(n, format!("bad n_points `{}`", rest.trim())))?;
                if count != COUNT {
                    return Err(err(n, format!("n_points is {count}, expected {COUNT}")));
                }
                declared = Some(count);
            } else if line.starts_with("version:") {
            } else if line == "{" {
                opened = true;
                break;
            } else {
                return Err(err(n, format!("unexpected `{}` before `{{`", shown(line))));
            }
        }
        if !opened {
            return Err(LandmarksError::File {
                path: path.to_path_buf(),
                problem: "no `{` opening the point list".into(),
            });
        }
        let _ = declared;
        let mut points = Vec::with_capacity(COUNT);
        let mut closed = false;
        let mut last_line = 0;
        for (n, line) in lines.by_ref() {
            last_line = n;
            if line == "}" {
                closed = true;
                break;
            }
            let mut fields = line.split_whitespace();
            let (x, y) = (fields.next(), fields.next());
            if fields.next().is_some() {
                return Err(err(n, format!("expected `x y`, got `{}`", shown(line))));
            }
            let number = |f: Option<&str>| f.and_then(|s| s.parse::<f64>().ok());
            match (number(x), number(y)) {
                (Some(x), Some(y)) => match (f32_from_f64(x), f32_from_f64(y)) {
                    (Some(x), Some(y)) => points.push(Vec2::new(x, y)),
                    _ => {
                        return Err(err(
                            n,
                            format!(
                                "point {} is not finite as a 32-bit number: `{}`",
                                points.len(),
                                shown(line)
                            ),
                        ))
                    }
                },
                _ => return Err(err(n, format!("expected two numbers `x y`, got `{}`", shown(line)))),
            }
            if points.len() > COUNT {
                return Err(err(n, format!("more than {COUNT} points")));
            }
        }
        if !closed {
            return Err(err(last_line, "no `}` closing the point list".into()));
        }
        if points.len() != COUNT {
            return Err(err(last_line, format!("{} points, expected {COUNT}", points.len())));
        }
        Ok(Self::new(points.try_into().expect("68 checked")).expect("finite checked"))
    }

    /// Parses either JSON form (`face_recognition` dictionary or a plain array of 68 pairs).
    ///
    /// # Errors
    /// A missing group, a wrong count, an element that is not a pair of finite numbers, or lip groups
    /// whose shared corners disagree.
    pub fn from_json_value(value: &Value, path: &Path) -> Result<Self, LandmarksError> {
        let key_err =
            |key: String, problem: String| LandmarksError::Key { path: path.to_path_buf(), key, problem };
        match value {
            Value::Array(items) => {
                let points = parse_pairs(items, "", path)?;
                if points.len() != COUNT {
                    return Err(LandmarksError::File {
                        path: path.to_path_buf(),
                        problem: format!("{} points, expected {COUNT}", points.len()),
                    });
                }
                Ok(Self::new(points.try_into().expect("68 checked")).expect("finite checked"))
            }
            Value::Object(map) => {
                let mut points = [None::<Vec2>; COUNT];
                for group in Group::ALL {
                    let key = group.key();
                    let items = map
                        .get(key)
                        .ok_or_else(|| key_err(key.into(), "missing group".into()))?
                        .as_array()
                        .ok_or_else(|| key_err(key.into(), "not an array of [x, y] pairs".into()))?;
                    let pairs = parse_pairs(items, key, path)?;
                    let indices = group.indices();
                    if pairs.len() != indices.len() {
                        return Err(key_err(
                            key.into(),
                            format!("{} points, expected {}", pairs.len(), indices.len()),
                        ));
                    }
                    for (k, (&index, p)) in indices.iter().zip(pairs).enumerate() {
                        match points[index] {
                            Some(q) if q.distance(p) > 1e-3 => {
                                return Err(key_err(
                                    format!("{key}[{k}]"),
                                    format!("point {index} is given twice and disagrees ({q} vs {p})"),
                                ))
                            }
                            _ => points[index] = Some(p),
                        }
                    }
                }
                Ok(Self::new(points.map(|p| p.expect("groups cover all 68"))).expect("finite checked"))
            }
            _ => Err(LandmarksError::File {
                path: path.to_path_buf(),
                problem: "expected a JSON array of 68 [x, y] pairs or a face_recognition object".into(),
            }),
        }
    }

    /// The iBUG `.pts` text.
    #[must_use]
    pub fn to_pts(&self) -> String {
        let mut out = format!("version: 1\nn_points:  {COUNT}\n{{\n");
        for p in &self.points {
            let _ = writeln!(out, "{} {}", p.x, p.y);
        }
        out.push_str("}\n");
        out
    }

    /// The `face_recognition` dictionary, lip groups with their repeated corners.
    #[must_use]
    pub fn to_face_recognition_json(&self) -> Value {
        let mut map = serde_json::Map::new();
        for group in Group::ALL {
            let pairs = self.group(group).map(pair_json).collect();
            map.insert(group.key().into(), Value::Array(pairs));
        }
        Value::Object(map)
    }

    /// A plain JSON array of 68 `[x, y]` pairs.
    #[must_use]
    pub fn to_json_array(&self) -> Value {
        Value::Array(self.points.iter().copied().map(pair_json).collect())
    }

    /// The text of this set in `format`.
    #[must_use]
    pub fn to_format(&self, format: LandmarksFormat) -> String {
        match format {
            LandmarksFormat::Pts => self.to_pts(),
            LandmarksFormat::FaceRecognition => format!("{}\n", self.to_face_recognition_json()),
            LandmarksFormat::JsonArray => format!("{}\n", self.to_json_array()),
        }
    }
}

/// A line as quoted in a message: at most 80 characters, so a 10 MB line is not echoed whole.
fn shown(line: &str) -> String {
    const MAX_CHARS: usize = 80;
    match line.char_indices().nth(MAX_CHARS) {
        None => line.to_owned(),
        Some((end, _)) => format!("{}… ({} bytes in all)", &line[..end], line.len()),
    }
}

fn pair_json(p: Vec2) -> Value {
    Value::Array(vec![Value::from(f64::from(p.x)), Value::from(f64::from(p.y))])
}

fn parse_pairs(items: &[Value], key: &str, path: &Path) -> Result<Vec<Vec2>, LandmarksError> {
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let at = || if key.is_empty() { format!("[{i}]") } else { format!("{key}[{i}]") };
            let pair = item.as_array().filter(|a| a.len() == 2).ok_or_else(|| LandmarksError::Key {
                path: path.to_path_buf(),
                key: at(),
                problem: format!("expected [x, y], got {item}"),
            })?;
            match (json_f32(&pair[0]), json_f32(&pair[1])) {
                (Some(x), Some(y)) => Ok(Vec2::new(x, y)),
                _ => Err(LandmarksError::Key {
                    path: path.to_path_buf(),
                    key: at(),
                    problem: format!("not a pair of finite numbers: {item}"),
                }),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Landmarks {
        let mut pts = [Vec2::ZERO; COUNT];
        for (i, p) in pts.iter_mut().enumerate() {
            *p = Vec2::new(100.0 + i as f32 * 1.5, 200.0 - i as f32 * 0.25);
        }
        Landmarks::new(pts).unwrap()
    }

    fn p() -> &'static Path {
        Path::new("face.pts")
    }

    #[test]
    fn every_format_round_trips() {
        let lm = sample();
        assert_eq!(Landmarks::from_pts(&lm.to_pts(), p()).unwrap(), lm);
        assert_eq!(Landmarks::from_json_value(&lm.to_face_recognition_json(), p()).unwrap(), lm);
        assert_eq!(Landmarks::from_json_value(&lm.to_json_array(), p()).unwrap(), lm);
        let fr = lm.to_face_recognition_json();
        assert_eq!(fr["top_lip"].as_array().unwrap().len(), 12);
        assert_eq!(fr["top_lip"][9], pair_json(lm.point(62)));
        assert_eq!(fr["bottom_lip"][9], pair_json(lm.point(66)));
    }

    #[test]
    fn a_pts_file_with_67_points_names_the_file_and_line() {
        let text = sample().to_pts();
        let mut short: Vec<&str> = text.lines().collect();
        short.remove(10);
        let text67 = short.join("\n");
        let e = Landmarks::from_pts(&text67, p()).unwrap_err().to_string();
        assert!(e.starts_with("face.pts:"), "{e}");
        assert!(e.contains("67 points"), "{e}");
        let e =
            Landmarks::from_pts(&text.replace("n_points:  68", "n_points: 67"), p()).unwrap_err().to_string();
        assert_eq!(e, "face.pts:2: n_points is 67, expected 68");
    }

    #[test]
    fn a_malformed_or_nan_line_is_named() {
        let text = sample().to_pts();
        let bad = text.replacen("100 200", "100 nan", 1);
        let e = Landmarks::from_pts(&bad, p()).unwrap_err().to_string();
        assert!(e.starts_with("face.pts:4:") && e.contains("not finite"), "{e}");
        let bad = text.replacen("100 200", "100,200", 1);
        let e = Landmarks::from_pts(&bad, p()).unwrap_err().to_string();
        assert!(e.starts_with("face.pts:4:"), "{e}");
        let unclosed = text.replace('}', "");
        assert!(Landmarks::from_pts(&unclosed, p()).unwrap_err().to_string().contains("closing"));
    }

    #[test]
    fn values_beyond_f32_are_errors_not_panics() {
        let mut arr = sample().to_json_array();
        arr[5] = serde_json::json!([1e39, 2.0]);
        let e = Landmarks::from_json_value(&arr, p()).unwrap_err().to_string();
        assert!(e.contains("[5]") && e.contains("finite"), "{e}");
        let mut fr = sample().to_face_recognition_json();
        fr["chin"][2] = serde_json::json!([3.0, -1.7e308]);
        let e = Landmarks::from_json_value(&fr, p()).unwrap_err().to_string();
        assert!(e.contains("chin[2]"), "{e}");
        let bad = sample().to_pts().replacen("100 200", "1e39 200", 1);
        let e = Landmarks::from_pts(&bad, p()).unwrap_err().to_string();
        assert!(e.starts_with("face.pts:4:") && e.contains("not finite"), "{e}");
    }

    #[test]
    fn a_huge_bad_line_is_quoted_short() {
        let huge = "x".repeat(10 << 20);
        let text = sample().to_pts().replacen("100 200", &huge, 1);
        let e = Landmarks::from_pts(&text, p()).unwrap_err().to_string();
        assert!(e.len() < 300 && e.contains("10485760 bytes"), "{}", &e[..e.len().min(300)]);
    }

    #[test]
    fn json_errors_name_the_key() {
        let mut fr = sample().to_face_recognition_json();
        fr.as_object_mut().unwrap().remove("nose_tip");
        let e = Landmarks::from_json_value(&fr, p()).unwrap_err().to_string();
        assert_eq!(e, "face.pts: nose_tip: missing group");
        let mut fr = sample().to_face_recognition_json();
        fr["chin"][3] = serde_json::json!([1.0, null]);
        let e = Landmarks::from_json_value(&fr, p()).unwrap_err().to_string();
        assert!(e.contains("chin[3]"), "{e}");
        let mut fr = sample().to_face_recognition_json();
        fr["bottom_lip"][6] = serde_json::json!([0.0, 0.0]);
        let e = Landmarks::from_json_value(&fr, p()).unwrap_err().to_string();
        assert!(e.contains("bottom_lip[6]") && e.contains("point 48"), "{e}");
        let mut arr = sample().to_json_array();
        arr.as_array_mut().unwrap().pop();
        let e = Landmarks::from_json_value(&arr, p()).unwrap_err().to_string();
        assert!(e.contains("67 points"), "{e}");
    }
}
