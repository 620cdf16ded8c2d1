//! `MorphWeights`: blendshape weights plus morph-target index overrides, parsed once from
//! `NAME=V,INDEX=V` text and from JSON objects, every value a checked finite number.

use super::{Weights, WeightsError};
use crate::input::number::{json_f32, parse_f32};

/// The weights that drive an avatar's morph targets.
///
/// A target whose index is in `by_index` takes that weight; otherwise a target mapped to a
/// blendshape takes `blendshapes[b]`; otherwise it keeps the file's default weight (the node's
/// `weights`, else the mesh's).
/// # Example
/// ```
/// use yanimoji::{Blendshape, MorphWeights};
/// let weights = MorphWeights::parse_list("JawOpen=0.5,mouthSmileLeft=1")?;
/// assert!(weights.check_unit_range().is_ok());
/// assert!(MorphWeights::parse_list("JawOpen=2")?.check_unit_range().is_err());
/// # let _ = Blendshape::JawOpen;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MorphWeights {
    /// Weights by blendshape, for targets whose names map to one.
    pub blendshapes: Weights,
    /// Explicit `(target index, weight)` overrides, for any mesh's target of that index.
    pub by_index: Vec<(usize, f32)>,
}

impl From<Weights> for MorphWeights {
    fn from(blendshapes: Weights) -> Self {
        Self { blendshapes, by_index: Vec::new() }
    }
}

/// How a target index is named in messages.
fn target_name(index: usize) -> String {
    format!("target {index}")
}

impl MorphWeights {
    /// Parses `NAME=VALUE,INDEX=VALUE,...`: seed or ARKit names set blendshapes, bare indices
    /// set any model's targets; an empty string is neutral.
    ///
    /// # Errors
    /// An item without `=`, an unknown name, a value that is not a finite number, or a blendshape
    /// or target given twice.
    pub fn parse_list(text: &str) -> Result<Self, WeightsError> {
        Self::default().overlaid(text)
    }

    /// These weights with the items of `text` (as [`MorphWeights::parse_list`] reads them) set
    /// over them.
    ///
    /// # Errors
    /// As [`MorphWeights::parse_list`].
    pub fn overlaid(mut self, text: &str) -> Result<Self, WeightsError> {
        let mut seen_names = Vec::new();
        let mut seen_indices = Vec::new();
        for parsed in super::weights::list_items(text) {
            let (item, key, value) = parsed?;
            let bad = |name: String| WeightsError::BadValue { name, value: value.to_string() };
            match key.parse::<usize>() {
                Ok(index) => {
                    let weight = parse_f32(value).ok_or_else(|| bad(target_name(index)))?;
                    if seen_indices.contains(&index) {
                        return Err(WeightsError::DuplicateTarget { item: item.to_string(), index });
                    }
                    seen_indices.push(index);
                    self.by_index.push((index, weight));
                }
                Err(_) => {
                    let shape = key.parse()?;
                    super::weights::once(&mut seen_names, shape, key)?;
                    self.blendshapes[shape] = parse_f32(value).ok_or_else(|| bad(key.to_string()))?;
                }
            }
        }
        Ok(self)
    }

    /// Parses a JSON object of blendshape names (seed or ARKit) and bare target indices
    /// (`{"JawOpen": 0.5, "0": 1}`) to numbers.
    ///
    /// # Errors
    /// Not an object, an unknown name, a value that is not a finite number, or a blendshape or
    /// target given twice (`"0"` and `" 0"` name one target).
    pub fn from_json_value(value: &serde_json::Value) -> Result<Self, WeightsError> {
        // Anything but an object gets the blendshape parser's own message.
        let Some(object) = value.as_object() else { return Ok(Weights::from_json_value(value)?.into()) };
        let mut named = serde_json::Map::new();
        let mut by_index = Vec::new();
        for (key, weight) in object {
            match key.trim().parse::<usize>() {
                Ok(index) => {
                    let w = json_f32(weight).ok_or_else(|| WeightsError::BadValue {
                        name: target_name(index),
                        value: weight.to_string(),
                    })?;
                    if by_index.iter().any(|&(i, _)| i == index) {
                        return Err(WeightsError::DuplicateTarget { item: key.clone(), index });
                    }
                    by_index.push((index, w));
                }
                Err(_) => {
                    named.insert(key.clone(), weight.clone());
                }
            }
        }
        Ok(Self { blendshapes: Weights::from_json_value(&named.into())?, by_index })
    }

    /// Checks that every weight is in [0, 1] (a weight outside extrapolates the morph targets
    /// into garbage geometry).
    ///
    /// # Errors
    /// [`WeightsError::OutOfRange`] for the first weight outside.
    pub fn check_unit_range(&self) -> Result<(), WeightsError> {
        if let Some((b, v)) = self.blendshapes.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            return Err(WeightsError::OutOfRange { name: b.to_string(), value: v });
        }
        if let Some(&(i, v)) = self.by_index.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            return Err(WeightsError::OutOfRange { name: target_name(i), value: v });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blendshape::Blendshape;

    #[test]
    fn lists_take_names_and_indices_and_refuse_non_finite_values() {
        let w = MorphWeights::parse_list("JawOpen=0.5, 3=1,mouthSmileLeft=0.25").unwrap();
        assert_eq!(w.blendshapes[Blendshape::JawOpen], 0.5);
        assert_eq!(w.blendshapes[Blendshape::MouthSmileL], 0.25);
        assert_eq!(w.by_index, [(3, 1.0)]);
        assert_eq!(MorphWeights::parse_list("").unwrap(), MorphWeights::default());
        for bad in ["JawOpen", "Jaw=1", "JawOpen=NaN", "JawOpen=1e39", "0=x", "0=inf"] {
            assert!(MorphWeights::parse_list(bad).is_err(), "{bad}");
        }
        let over = MorphWeights::from(Weights::NEUTRAL.with(Blendshape::Puff, 1.0)).overlaid("JawOpen=1");
        assert_eq!(over.unwrap().blendshapes.nonzero().count(), 2);
    }

    #[test]
    fn json_takes_names_and_indices() {
        let twice = MorphWeights::from_json_value(&serde_json::json!({"0": 0.5, " 0": 1})).unwrap_err();
        assert!(matches!(twice, WeightsError::DuplicateTarget { index: 0, .. }), "{twice}");
        let w = MorphWeights::from_json_value(&serde_json::json!({"jawOpen": 0.5, "2": 1})).unwrap();
        assert_eq!((w.blendshapes[Blendshape::JawOpen], w.by_index.as_slice()), (0.5, &[(2, 1.0)][..]));
        let e = MorphWeights::from_json_value(&serde_json::json!({"0": 1e39})).unwrap_err();
        assert!(e.to_string().contains("target 0"), "{e}");
        assert!(MorphWeights::from_json_value(&serde_json::json!([1])).is_err());
    }

    #[test]
    fn the_unit_range_is_checked() {
        assert!(MorphWeights::parse_list("JawOpen=1,0=0").unwrap().check_unit_range().is_ok());
        let e = MorphWeights::parse_list("JawOpen=2").unwrap().check_unit_range().unwrap_err();
        assert_eq!(e.to_string(), "JawOpen=2 is outside [0, 1]");
        let e = MorphWeights::parse_list("0=-1").unwrap().check_unit_range().unwrap_err();
        assert_eq!(e.to_string(), "target 0=-1 is outside [0, 1]");
    }
}
