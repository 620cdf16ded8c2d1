//! The observability table: how far each blendshape moves the 68 landmark anchors at weight 1,
//! in units of the neutral interocular distance (outer eye corners, points 36 and 45).
//!
//! A shape that barely moves any landmark cannot be recovered from landmarks, whatever the
//! mapper does; this table says which ones, before anyone tunes a solver against them.

use std::cmp::Ordering;

use super::{Avatar, MorphWeights};
use crate::blendshape::{Blendshape, Weights};

/// How visible a shape is in the 68 landmarks, by its largest anchor displacement per IOD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ObservabilityClass {
    /// `S`: max displacement ≥ 0.10 IOD.
    Strong,
    /// `M`: ≥ 0.03 IOD.
    Moderate,
    /// `W`: ≥ 0.005 IOD.
    Weak,
    /// `U`: below 0.005 IOD, practically invisible to a landmark detector.
    Unobservable,
}

impl ObservabilityClass {
    /// Thresholds on max displacement per IOD, strongest first (the legend `avatar info` prints).
    pub const THRESHOLDS: [(ObservabilityClass, f32); 3] = [
        (ObservabilityClass::Strong, 0.10),
        (ObservabilityClass::Moderate, 0.03),
        (ObservabilityClass::Weak, 0.005),
    ];

    /// The class of a max displacement (in IODs).
    #[must_use]
    pub fn of(max_iod: f32) -> Self {
        Self::THRESHOLDS
            .iter()
            .find(|(_, t)| max_iod >= *t)
            .map_or(ObservabilityClass::Unobservable, |(c, _)| *c)
    }

    /// One letter: S, M, W or U.
    #[must_use]
    pub const fn letter(self) -> char {
        match self {
            ObservabilityClass::Strong => 'S',
            ObservabilityClass::Moderate => 'M',
            ObservabilityClass::Weak => 'W',
            ObservabilityClass::Unobservable => 'U',
        }
    }

    /// The class of a [`ObservabilityClass::letter`], if it is one.
    #[must_use]
    pub fn from_letter(letter: char) -> Option<Self> {
        [Self::Strong, Self::Moderate, Self::Weak, Self::Unobservable]
            .into_iter()
            .find(|c| c.letter() == letter)
    }
}

/// One row: a blendshape (or an unmapped target, driven by index) at weight 1.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservabilityRow {
    /// The blendshape's seed name, or the unmapped target's name.
    pub label: String,
    /// The blendshape, `None` for an unmapped target.
    pub blendshape: Option<Blendshape>,
    /// The unmapped target's index (`MorphWeights::by_index`), `None` for a blendshape.
    pub target_index: Option<usize>,
    /// Largest anchor displacement, in IODs.
    pub max_iod: f32,
    /// Root mean square of the 68 anchor displacements, in IODs.
    pub rms_iod: f32,
    /// The class of `max_iod`.
    pub class: ObservabilityClass,
}

/// The whole table.
#[derive(Clone, Debug, PartialEq)]
pub struct Observability {
    /// Distance between anchors 36 and 45 in the neutral pose, metres.
    pub interocular_distance_m: f32,
    /// Rows sorted by `max_iod`, largest first (ties by label).
    pub rows: Vec<ObservabilityRow>,
    /// Blendshapes no target maps to.
    pub missing: Vec<Blendshape>,
}

impl Observability {
    /// Each blendshape's class in seed order; a shape no target maps to is `Unobservable`.
    #[must_use]
    pub fn classes(&self) -> [ObservabilityClass; Blendshape::COUNT] {
        let mut classes = [ObservabilityClass::Unobservable; Blendshape::COUNT];
        for row in &self.rows {
            if let Some(b) = row.blendshape {
                classes[b.index()] = row.class;
            }
        }
        classes
    }
}

/// The table for `avatar`; `None` without landmark anchors or with a zero interocular distance.
#[must_use]
pub fn observability(avatar: &Avatar) -> Option<Observability> {
    let neutral_weights = MorphWeights::default();
    let neutral = avatar.morph_anchors(&neutral_weights)?;
    let iod = neutral[36].distance(neutral[45]);
    if !(iod.is_finite() && iod > 0.0) {
        return None;
    }
    let row = |label: String, blendshape, target_index, on: &MorphWeights, off: &MorphWeights| {
        let (a, b) = (avatar.morph_anchors(on)?, avatar.morph_anchors(off)?);
        let squares: Vec<f32> = a.iter().zip(&b).map(|(p, q)| p.distance_squared(*q)).collect();
        let max_iod = squares.iter().copied().fold(0.0, f32::max).sqrt() / iod;
        let rms_iod = (squares.iter().sum::<f32>() / 68.0).sqrt() / iod;
        Some(ObservabilityRow {
            label,
            blendshape,
            target_index,
            max_iod,
            rms_iod,
            class: ObservabilityClass::of(max_iod),
        })
    };
    let targets = avatar.morph_targets();
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    for shape in Blendshape::ALL {
        if targets.iter().any(|t| t.blendshape == Some(shape)) {
            let on = MorphWeights::from(Weights::NEUTRAL.with(shape, 1.0));
            rows.push(row(shape.seed_name().to_owned(), Some(shape), None, &on, &neutral_weights)?);
        } else {
            missing.push(shape);
        }
    }
    let mut unmapped: Vec<(usize, &str)> =
        targets.iter().filter(|t| t.blendshape.is_none()).map(|t| (t.index, t.name.as_str())).collect();
    unmapped.sort_unstable();
    unmapped.dedup_by_key(|(index, _)| *index);
    for (index, name) in unmapped {
        let on = MorphWeights { by_index: vec![(index, 1.0)], ..MorphWeights::default() };
        let off = MorphWeights { by_index: vec![(index, 0.0)], ..MorphWeights::default() };
        rows.push(row(name.to_owned(), None, Some(index), &on, &off)?);
    }
    rows.sort_by(|a, b| {
        b.max_iod.partial_cmp(&a.max_iod).unwrap_or(Ordering::Equal).then_with(|| a.label.cmp(&b.label))
    });
    Some(Observability { interocular_distance_m: iod, rows, missing })
}
