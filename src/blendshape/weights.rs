//! `Weights`: one value per blendshape, indexed by `Blendshape`, with the parsers for
//! `NAME=VALUE,...` lists and JSON objects (seed or ARKit names).

use std::collections::BTreeMap;
use std::fmt;
use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};

use super::{Blendshape, UnknownBlendshape};

/// Why a weight list could not be parsed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// The name is not a blendshape.
    #[error(transparent)]
    Unknown(#[from] UnknownBlendshape),
    /// An item is not `NAME=VALUE`.
    #[error("`{0}` is not NAME=VALUE")]
    Malformed(String),
    /// The value is not a finite number.
    #[error("weight `{value}` for {name} is not a finite number")]
    BadValue {
        /// The blendshape name as written.
        name: String,
        /// The value as written.
        value: String,
    },
    /// The JSON is not an object of names to numbers.
    #[error("weights JSON: {0}")]
    Json(String),
    /// A weight is outside [0, 1].
    #[error("{name}={value} is outside [0, 1]")]
    OutOfRange {
        /// The blendshape, or `target N`.
        name: String,
        /// The weight.
        value: f32,
    },
    /// Two items name one blendshape (`JawOpen=0.2,JawOpen=0.9`, or a seed and an ARKit name
    /// for it): which one was meant is ambiguous, so neither wins silently.
    #[error("{second} sets {shape} again (after {first}); give each blendshape once")]
    Duplicate {
        /// The blendshape.
        shape: Blendshape,
        /// The first name as written.
        first: String,
        /// The second name as written.
        second: String,
    },
    /// Two items set one morph target by index.
    #[error("`{item}` sets target {index} again; give each target once")]
    DuplicateTarget {
        /// The second item as written.
        item: String,
        /// The target index.
        index: usize,
    },
}

/// Records that `name` sets `shape`, refusing a second name for one blendshape.
pub(super) fn once(
    seen: &mut Vec<(Blendshape, String)>,
    shape: Blendshape,
    name: &str,
) -> Result<(), WeightsError> {
    if let Some((_, first)) = seen.iter().find(|(s, _)| *s == shape) {
        return Err(WeightsError::Duplicate { shape, first: first.clone(), second: name.to_owned() });
    }
    seen.push((shape, name.to_owned()));
    Ok(())
}

/// The items of a `KEY=VALUE,...` list, each as (item, key, value), trimmed; empty items skipped.
pub(super) fn list_items(text: &str) -> impl Iterator<Item = Result<(&str, &str, &str), WeightsError>> {
    text.split(',').map(str::trim).filter(|s| !s.is_empty()).map(|item| {
        let (key, value) = item.split_once('=').ok_or_else(|| WeightsError::Malformed(item.to_string()))?;
        Ok((item, key.trim(), value.trim()))
    })
}

/// One weight per blendshape, indexed by [`Blendshape`]; 0 is neutral, 1 the full shape.
/// # Example
/// ```
/// use yanimoji::{Blendshape, Weights};
/// let w = Weights::parse_list("JawOpen=0.5,mouthSmileLeft=1")?; // seed or ARKit names
/// assert_eq!((w[Blendshape::JawOpen], w[Blendshape::MouthSmileL]), (0.5, 1.0));
/// assert_eq!(w.nonzero().count(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, PartialEq)]
pub struct Weights([f32; Blendshape::COUNT]);

impl Weights {
    /// All zero: the neutral face.
    pub const NEUTRAL: Weights = Weights([0.0; Blendshape::COUNT]);

    /// From an array in the seed's order.
    #[must_use]
    pub const fn from_array(values: [f32; Blendshape::COUNT]) -> Self {
        Self(values)
    }

    /// The values in the seed's order.
    #[must_use]
    pub const fn as_array(&self) -> &[f32; Blendshape::COUNT] {
        &self.0
    }

    /// A copy with `shape` set to `weight`.
    #[must_use]
    pub fn with(mut self, shape: Blendshape, weight: f32) -> Self {
        self.0[shape.index()] = weight;
        self
    }

    /// `(shape, weight)` for every blendshape, in the seed's order.
    pub fn iter(&self) -> impl Iterator<Item = (Blendshape, f32)> + '_ {
        Blendshape::ALL.iter().map(move |&b| (b, self.0[b.index()]))
    }

    /// The shapes whose weight is not zero.
    pub fn nonzero(&self) -> impl Iterator<Item = (Blendshape, f32)> + '_ {
        self.iter().filter(|&(_, w)| w != 0.0)
    }

    /// Every weight clamped to [0, 1].
    #[must_use]
    pub fn clamped(mut self) -> Self {
        for w in &mut self.0 {
            *w = w.clamp(0.0, 1.0);
        }
        self
    }

    /// Parses `NAME=VALUE,NAME=VALUE` with seed or ARKit names; an empty string is neutral.
    ///
    /// # Errors
    /// An unknown name, an item without `=`, a value that is not a finite number, or a
    /// blendshape named twice.
    pub fn parse_list(text: &str) -> Result<Self, WeightsError> {
        let mut weights = Self::NEUTRAL;
        let mut seen = Vec::new();
        for item in list_items(text) {
            let (_, name, value) = item?;
            let shape: Blendshape = name.parse()?;
            once(&mut seen, shape, name)?;
            let weight = parse_finite(value)
                .ok_or_else(|| WeightsError::BadValue { name: name.to_string(), value: value.to_string() })?;
            weights[shape] = weight;
        }
        Ok(weights)
    }

    /// Parses a JSON object `{"JawOpen": 0.5, "mouthSmileLeft": 1}` (seed or ARKit names).
    ///
    /// # Errors
    /// Not an object, an unknown name, a value that is not a number, or a blendshape named
    /// twice (a seed and an ARKit name for it).
    pub fn from_json_value(value: &serde_json::Value) -> Result<Self, WeightsError> {
        let object = value
            .as_object()
            .ok_or_else(|| WeightsError::Json("expected an object of blendshape names to numbers".into()))?;
        let mut weights = Self::NEUTRAL;
        let mut seen = Vec::new();
        for (name, v) in object {
            let shape: Blendshape = name.parse()?;
            once(&mut seen, shape, name)?;
            let w = crate::input::number::json_f32(v)
                .ok_or_else(|| WeightsError::BadValue { name: name.clone(), value: v.to_string() })?;
            weights[shape] = w;
        }
        Ok(weights)
    }

    /// A JSON object keyed by seed names, every blendshape present, in the seed's order.
    #[must_use]
    pub fn to_json_value(&self) -> serde_json::Value {
        let mut map = serde_json::Map::new();
        for (shape, w) in self.iter() {
            map.insert(shape.seed_name().to_string(), serde_json::Value::from(f64::from(w)));
        }
        serde_json::Value::Object(map)
    }
}

fn parse_finite(text: &str) -> Option<f32> {
    crate::input::number::parse_f32(text)
}

impl Default for Weights {
    fn default() -> Self {
        Self::NEUTRAL
    }
}

impl Index<Blendshape> for Weights {
    type Output = f32;
    fn index(&self, shape: Blendshape) -> &f32 {
        &self.0[shape.index()]
    }
}

impl IndexMut<Blendshape> for Weights {
    fn index_mut(&mut self, shape: Blendshape) -> &mut f32 {
        &mut self.0[shape.index()]
    }
}

impl fmt::Debug for Weights {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_map().entries(self.nonzero().map(|(b, w)| (b.seed_name(), w))).finish()
    }
}

impl Serialize for Weights {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let map: BTreeMap<usize, (&str, f32)> =
            self.iter().map(|(b, w)| (b.index(), (b.seed_name(), w))).collect();
        serializer.collect_map(map.values().copied())
    }
}

impl<'de> Deserialize<'de> for Weights {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let value = crate::input::json::UniqueValue::deserialize(deserializer)?.0;
        Self::from_json_value(&value).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_list_accepts_seed_and_arkit_names() {
        let w = Weights::parse_list("JawOpen=0.5, mouthSmileLeft=1,EyeBink_R=0.25").unwrap();
        assert_eq!(w[Blendshape::JawOpen], 0.5);
        assert_eq!(w[Blendshape::MouthSmileL], 1.0);
        assert_eq!(w[Blendshape::EyeBlinkR], 0.25);
        assert_eq!(w.nonzero().count(), 3);
        assert_eq!(Weights::parse_list("").unwrap(), Weights::NEUTRAL);
    }

    #[test]
    fn parse_list_rejects_bad_items() {
        assert!(matches!(Weights::parse_list("Jaw=1"), Err(WeightsError::Unknown(_))));
        assert!(matches!(Weights::parse_list("JawOpen"), Err(WeightsError::Malformed(_))));
        assert!(matches!(Weights::parse_list("JawOpen=x"), Err(WeightsError::BadValue { .. })));
        assert!(matches!(Weights::parse_list("JawOpen=NaN"), Err(WeightsError::BadValue { .. })));
        assert!(matches!(Weights::parse_list("JawOpen=1e39"), Err(WeightsError::BadValue { .. })));
    }

    #[test]
    fn a_blendshape_named_twice_is_refused() {
        let e = Weights::parse_list("JawOpen=0.2,JawOpen=0.9").unwrap_err();
        assert!(matches!(e, WeightsError::Duplicate { shape: Blendshape::JawOpen, .. }), "{e}");
        // A seed and an ARKit name for one shape.
        let e = Weights::parse_list("MouthSmile_L=1, mouthSmileLeft=0").unwrap_err().to_string();
        assert!(e.contains("mouthSmileLeft") && e.contains("MouthSmile_L") && e.contains("once"), "{e}");
        let e = Weights::from_json_value(&serde_json::json!({"JawOpen": 0.2, "jawOpen": 0.9})).unwrap_err();
        assert!(matches!(e, WeightsError::Duplicate { .. }), "{e}");
    }

    #[test]
    fn json_values_beyond_f32_are_refused() {
        let e = Weights::from_json_value(&serde_json::json!({"JawOpen": 1e39})).unwrap_err();
        assert!(matches!(e, WeightsError::BadValue { .. }), "{e}");
        assert!(serde_json::from_str::<Weights>(r#"{"JawOpen": -1e300}"#).is_err());
    }

    #[test]
    fn json_round_trip() {
        let w = Weights::NEUTRAL.with(Blendshape::JawOpen, 0.5).with(Blendshape::SneerR, 1.0);
        let text = serde_json::to_string(&w).unwrap();
        assert!(text.starts_with("{\"EyeBlink_L\":0.0"), "{text}");
        let back: Weights = serde_json::from_str(&text).unwrap();
        assert_eq!(back, w);
        let arkit: Weights = serde_json::from_str(r#"{"jawOpen": 0.5, "noseSneerRight": 1}"#).unwrap();
        assert_eq!(arkit, w);
        assert!(serde_json::from_str::<Weights>(r#"{"jaw": 1}"#).is_err());
        assert!(serde_json::from_str::<Weights>(r#"[1]"#).is_err());
    }
}
