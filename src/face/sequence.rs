//! Sequences: a calibration lead-in of neutral, frontal frames, then expression events with
//! onset, hold and release curves and smooth head motion within bounds, all a pure function of
//! the seed (any frame can be made alone).
//!
//! Curves. An event's envelope rises with smoothstep 3s² − 2s³ over its onset, holds at 1, and
//! falls with the mirrored smoothstep over its release, so weights are C¹ in time. Durations are
//! uniform: onset 0.15–0.5 s, hold 0.3–1.5 s, release 0.2–0.6 s, then a 0.1–0.8 s gap (blinks and
//! expressions in video take a few hundred milliseconds to form). Events never overlap, so each
//! frame's weights are one random expression ([`RandomExpression`]) times its envelope and keep its
//! exclusions.
//!
//! Head motion, per angle: three sinusoids with frequencies uniform in 0.05–0.4 Hz, random phases,
//! amplitudes summing to the angle's bound, faded in by a 1 s smoothstep after the lead-in, so the
//! pose is smooth, starts frontal and never leaves ±bound.

use std::f64::consts::TAU;

use glam::Vec3;

use crate::blendshape::Weights;
use crate::pose::HeadPose;

use super::random::RandomExpression;
use super::rng::{stream, Draws};

/// How far the head may move during a sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadBounds {
    /// |yaw| ≤ this, degrees.
    pub yaw_deg: f32,
    /// |pitch| ≤ this, degrees.
    pub pitch_deg: f32,
    /// |roll| ≤ this, degrees.
    pub roll_deg: f32,
    /// |x|, |y| translation ≤ this, metres.
    pub translation_m: f32,
}

impl Default for HeadBounds {
    fn default() -> Self {
        Self { yaw_deg: 25.0, pitch_deg: 15.0, roll_deg: 10.0, translation_m: 0.01 }
    }
}

/// What to make.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceSpec {
    /// Number of frames (≥ 1).
    pub frames: usize,
    /// Frames per second (> 0).
    pub fps: f32,
    /// The seed of everything random.
    pub seed: u64,
    /// Length of the neutral, frontal lead-in in seconds (≥ 1; none when `frames` is 1).
    pub lead_in_s: f32,
    /// Fixed weights for every frame (replaces the events).
    pub weights: Option<Weights>,
    /// Fixed yaw, pitch, roll for every frame (each replaces that angle's motion).
    pub yaw: Option<f32>,
    /// See `yaw`.
    pub pitch: Option<f32>,
    /// See `yaw`.
    pub roll: Option<f32>,
    /// Bounds of the head motion.
    pub bounds: HeadBounds,
    /// How event expressions are drawn.
    pub expression: RandomExpression,
}

impl Default for SequenceSpec {
    fn default() -> Self {
        Self {
            frames: 1,
            fps: 30.0,
            seed: 0,
            lead_in_s: 1.0,
            weights: None,
            yaw: None,
            pitch: None,
            roll: None,
            bounds: HeadBounds::default(),
            expression: RandomExpression::default(),
        }
    }
}

/// Why a sequence cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SequenceError {
    /// Zero frames.
    #[error("the number of frames must be at least 1")]
    NoFrames,
    /// More frames, or a longer sequence, than the caps.
    #[error("{frames} frames at {fps} fps last {duration_s:.3e} s: at most {MAX_FRAMES} frames and {MAX_DURATION_S} s (24 h)")]
    TooLong {
        /// Frames asked for.
        frames: usize,
        /// Frame rate asked for.
        fps: f32,
        /// The duration they make.
        duration_s: f64,
    },
    /// A rate, duration, bound or fixed angle that is not a usable number.
    #[error("{name} must be {expected}, got {value}")]
    Bad {
        /// The setting.
        name: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it was.
        value: f32,
    },
}

/// One frame of a sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Frame number.
    pub index: usize,
    /// Time in seconds, `index / fps`.
    pub t_s: f64,
    /// The expression.
    pub weights: Weights,
    /// The head pose.
    pub pose: HeadPose,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Event {
    start_s: f64,
    onset_s: f64,
    hold_s: f64,
    release_s: f64,
    weights: Weights,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Wave {
    amplitude: f64,
    frequency_hz: f64,
    phase: f64,
}

/// A validated sequence, ready to give frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    spec: SequenceSpec,
    lead_in_s: f64,
    events: Vec<Event>,
    // yaw, pitch, roll, x, y
    motion: [[Wave; 3]; 5],
}

/// 3s² − 2s³ on [0, 1], clamped outside.
#[must_use]
pub fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Most frames in one sequence.
pub const MAX_FRAMES: usize = 10_000_000;
/// Longest sequence, in seconds: its expression events are laid out up front, about one per
/// 1.5 s, so the duration (not only the frame count) bounds the memory.
pub const MAX_DURATION_S: f64 = 86_400.0;

fn check(name: &'static str, value: f32, ok: bool, expected: &'static str) -> Result<(), SequenceError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SequenceError::Bad { name, expected, value })
    }
}

impl Sequence {
    /// Validates the spec and lays out its events.
    ///
    /// # Errors
    /// Zero frames, fps ≤ 0, a lead-in under 1 s, negative bounds, or a non-finite number.
    pub fn new(spec: SequenceSpec) -> Result<Self, SequenceError> {
        if spec.frames == 0 {
            return Err(SequenceError::NoFrames);
        }
        check("fps", spec.fps, spec.fps > 0.0, "a number > 0")?;
        check("lead-in", spec.lead_in_s, spec.lead_in_s >= 1.0, "at least 1 s")?;
        let b = spec.bounds;
        for (name, v) in [("yaw bound", b.yaw_deg), ("pitch bound", b.pitch_deg), ("roll bound", b.roll_deg)]
        {
            check(name, v, v >= 0.0, "a number ≥ 0")?;
        }
        check("translation bound", b.translation_m, b.translation_m >= 0.0, "a number ≥ 0")?;
        for (name, v) in [("yaw", spec.yaw), ("pitch", spec.pitch), ("roll", spec.roll)] {
            if let Some(v) = v {
                check(name, v, true, "a finite number of degrees")?;
            }
        }
        if let Some(w) = spec.weights {
            for (_, v) in w.iter() {
                check("weight", v, (0.0..=1.0).contains(&v), "in [0, 1]")?;
            }
        }
        let lead_in_s = if spec.frames == 1 { 0.0 } else { f64::from(spec.lead_in_s) };
        let duration_s = spec.frames as f64 / f64::from(spec.fps);
        if spec.frames > MAX_FRAMES || duration_s > MAX_DURATION_S {
            return Err(SequenceError::TooLong { frames: spec.frames, fps: spec.fps, duration_s });
        }
        let mut events = Vec::new();
        let mut timing = Draws::new(spec.seed, stream::EVENTS, 0);
        let mut start_s = lead_in_s;
        while start_s < duration_s {
            let event = Event {
                start_s,
                onset_s: timing.range(0.15, 0.5),
                hold_s: timing.range(0.3, 1.5),
                release_s: timing.range(0.2, 0.6),
                weights: spec.expression.draw(spec.seed, events.len() as u64),
            };
            start_s += event.onset_s + event.hold_s + event.release_s + timing.range(0.1, 0.8);
            events.push(event);
        }
        let mut waves = Draws::new(spec.seed, stream::HEAD_MOTION, 0);
        let bounds = [b.yaw_deg, b.pitch_deg, b.roll_deg, b.translation_m, b.translation_m];
        let motion = bounds.map(|bound| {
            let shares = [0; 3].map(|_| waves.range(0.2, 1.0));
            let total: f64 = shares.iter().sum();
            shares.map(|share| Wave {
                amplitude: f64::from(bound) * share / total,
                frequency_hz: waves.range(0.05, 0.4),
                phase: waves.range(0.0, TAU),
            })
        });
        Ok(Self { spec, lead_in_s, events, motion })
    }

    /// Number of frames.
    #[must_use]
    pub fn len(&self) -> usize {
        self.spec.frames
    }

    /// Always false: a sequence has at least one frame.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The spec it was made from.
    #[must_use]
    pub fn spec(&self) -> &SequenceSpec {
        &self.spec
    }

    /// Frames in the neutral, frontal lead-in (those with t < lead-in).
    #[must_use]
    pub fn lead_in_frames(&self) -> usize {
        ((self.lead_in_s * f64::from(self.spec.fps)).ceil() as usize).min(self.spec.frames)
    }

    fn envelope(event: &Event, t_s: f64) -> f64 {
        let s = t_s - event.start_s;
        if s < event.onset_s {
            smoothstep(s / event.onset_s)
        } else if s < event.onset_s + event.hold_s {
            1.0
        } else {
            1.0 - smoothstep((s - event.onset_s - event.hold_s) / event.release_s)
        }
    }

    fn expression_at(&self, t_s: f64) -> Weights {
        let i = self.events.partition_point(|e| e.start_s <= t_s);
        let Some(event) = i.checked_sub(1).map(|k| &self.events[k]) else { return Weights::NEUTRAL };
        let e = Self::envelope(event, t_s) as f32;
        let mut w = event.weights;
        for (shape, v) in event.weights.nonzero() {
            w[shape] = v * e;
        }
        w
    }

    fn motion_at(&self, axis: usize, t_s: f64) -> f32 {
        let tau = t_s - self.lead_in_s;
        if tau <= 0.0 {
            return 0.0;
        }
        let sum: f64 = self.motion[axis]
            .iter()
            .map(|w| w.amplitude * (TAU * w.frequency_hz * tau + w.phase).sin())
            .sum();
        (smoothstep(tau) * sum) as f32
    }

    /// Frame `index` (< `len()`).
    #[must_use]
    pub fn frame(&self, index: usize) -> Frame {
        let t_s = index as f64 / f64::from(self.spec.fps);
        let weights = self.spec.weights.unwrap_or_else(|| self.expression_at(t_s));
        let pose = HeadPose {
            yaw: self.spec.yaw.unwrap_or_else(|| self.motion_at(0, t_s)),
            pitch: self.spec.pitch.unwrap_or_else(|| self.motion_at(1, t_s)),
            roll: self.spec.roll.unwrap_or_else(|| self.motion_at(2, t_s)),
            translation: Vec3::new(self.motion_at(3, t_s), self.motion_at(4, t_s), 0.0),
        };
        Frame { index, t_s, weights, pose }
    }

    /// All frames in order.
    pub fn frames(&self) -> impl Iterator<Item = Frame> + '_ {
        (0..self.spec.frames).map(|i| self.frame(i))
    }
}
