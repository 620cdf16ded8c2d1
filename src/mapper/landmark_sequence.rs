//! A landmark sequence as every reader returns it: the good frames, the bad ones kept aside with
//! their place, the image the points were found in, the reading errors, and the bad-frame policy.

use std::path::PathBuf;

use super::calibration::WINDOW_S;
use crate::landmarks::{Landmarks, LandmarksError};

/// Above this share of bad frames, a sequence is refused rather than mapped with gaps.
pub const MAX_BAD_FRACTION: f64 = 0.05;

/// What kind of input was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// JSON Lines from `synth`, one frame per line.
    JsonLines,
    /// One landmark file: one frame, no lead-in.
    SingleFrame,
    /// A folder of `.pts` files, one frame each, in name order.
    PtsFolder,
    /// An OpenFace 2.0 `FeatureExtraction` CSV, one frame per row.
    OpenFace,
}

/// One good frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The frame number (the line's `frame`, or the position).
    pub frame: u64,
    /// Time in seconds.
    pub t_s: f64,
    /// The 68 points.
    pub landmarks: Landmarks,
}

/// A frame that could not be used, where it is and why.
#[derive(Clone, Debug, PartialEq)]
pub struct BadFrame {
    /// `file:line`, or the file of a `.pts` folder.
    pub location: String,
    /// What is wrong.
    pub problem: String,
    /// How many good frames precede it.
    pub good_before: usize,
}

impl std::fmt::Display for BadFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.location, self.problem)
    }
}

/// What a frame's line says about the picture its points are in: `detect`'s `image` (`width`,
/// `height`), or `synth`'s `camera` (`width_px`, `height_px` and its intrinsics and pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameImage {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// A `synth` camera's focal length and principal point, pixels.
    pub intrinsics: Option<(f32, [f32; 2])>,
    /// A `synth` camera's pose: rows of its camera-to-world matrix `[R | t]`.
    pub world_from_camera: Option<[[f32; 4]; 3]>,
}

impl std::fmt::Display for FrameImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.width_px, self.height_px)?;
        if let Some((focal, [cx, cy])) = self.intrinsics {
            write!(f, " (focal {focal} px, principal point ({cx}, {cy}))")?;
        }
        Ok(())
    }
}

/// A read sequence: its good frames in order and the bad ones set aside.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// The file or folder read.
    pub source: PathBuf,
    /// Its kind.
    pub kind: InputKind,
    /// Good frames, timestamps strictly increasing.
    pub frames: Vec<Frame>,
    /// Bad frames.
    pub bad: Vec<BadFrame>,
    /// Frames the tracker itself reported as lost (OpenFace's `success` 0): left out, with a
    /// warning, and never counted as bad input.
    pub skipped: Vec<BadFrame>,
    /// The picture every good frame's points are in, when the lines say (they must agree).
    pub image: Option<FrameImage>,
}

/// Why an input cannot be mapped.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file or folder could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A landmark file is wrong.
    #[error(transparent)]
    Landmarks(#[from] LandmarksError),
    /// A bad frame that cannot be skipped (in the calibration lead-in or a single-frame input).
    #[error("{0}")]
    Fatal(BadFrame),
    /// Too many bad frames to trust the rest.
    #[error("{path}: {bad} of {total} frames are bad (more than {:.0} %); first: {first}", MAX_BAD_FRACTION * 100.0)]
    TooManyBad {
        /// The input.
        path: PathBuf,
        /// Bad frames.
        bad: usize,
        /// All frames.
        total: usize,
        /// The first bad frame.
        first: BadFrame,
    },
    /// No frame at all.
    #[error("{0}: no frames")]
    Empty(PathBuf),
    /// The file is not in the layout its name or first line promise.
    #[error("{path}: {problem}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, with its line.
        problem: String,
    },
    /// Frames from pictures of different sizes or cameras: their pixels are not comparable.
    #[error(
        "{location}: this frame's image is {this}, the first frame's (line {first_line}) is {first}; a \
         sequence must come from one camera"
    )]
    MixedImages {
        /// `file:line` of the first frame that differs.
        location: String,
        /// The first frame's image.
        first: String,
        /// Its line.
        first_line: usize,
        /// This frame's image.
        this: String,
    },
}

/// Whether the mapper calibrates on this sequence's first second (so a bad frame there is fatal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeadIn {
    /// The first [`WINDOW_S`] seconds are the calibration.
    Calibrates,
    /// The calibration comes from elsewhere (a file): the first second is ordinary frames.
    Ordinary,
}

impl Sequence {
    /// Applies the bad-frame policy: a bad frame is fatal in a single-frame input, before the first
    /// good frame, or (when the `lead_in` calibrates) inside the first [`WINDOW_S`] seconds;
    /// elsewhere it is skipped, unless more than [`MAX_BAD_FRACTION`] of the frames are bad.
    ///
    /// # Errors
    /// The first fatal bad frame, or too many bad frames.
    pub fn accept(self, lead_in: LeadIn) -> Result<Self, InputError> {
        let calibrating = lead_in == LeadIn::Calibrates;
        let lead_in_end = self.frames.first().map_or(f64::NEG_INFINITY, |f| f.t_s + WINDOW_S);
        for b in &self.bad {
            // The frame after a bad one tells whether it fell inside the lead-in.
            let next_in_lead_in = self.frames.get(b.good_before).is_some_and(|next| next.t_s < lead_in_end);
            let fatal =
                self.kind == InputKind::SingleFrame || b.good_before == 0 || (calibrating && next_in_lead_in);
            if fatal {
                let mut b = b.clone();
                if calibrating && b.good_before > 0 {
                    b.problem = format!("{} (inside the {WINDOW_S} s calibration lead-in)", b.problem);
                }
                return Err(InputError::Fatal(b));
            }
        }
        let total = self.frames.len() + self.bad.len();
        if let Some(first) = self.bad.first() {
            if self.bad.len() as f64 > MAX_BAD_FRACTION * total as f64 {
                return Err(InputError::TooManyBad {
                    path: self.source.clone(),
                    bad: self.bad.len(),
                    total,
                    first: first.clone(),
                });
            }
        }
        Ok(self)
    }
}
