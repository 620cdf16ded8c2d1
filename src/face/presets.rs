//! Named expressions as `Weights`, and single-blendshape sweeps.
//!
//! The emotion presets start from the prototypes of Ekman & Friesen's EMFACS (happiness AU6+12,
//! surprise AU1+2+5+26, anger AU4+5+7+23, sadness AU1+4+15, disgust AU9+15+16, fear
//! AU1+2+4+5+7+20+26), translated to the seed's blendshapes through `docs/head-anatomy.md`'s AU table.
//! Each variant's doc lists the AUs its weights set. Four depart from the prototype, as
//! `docs/head-anatomy.md`'s preset table shows: anger without AU5, disgust with AU10 (LipsUpperUp)
//! in place of AU16, fear without AU7, sadness with AU17 (ChinLowerRaise). The intensities are ours
//! (moderate, so that presets stay inside the avatar's plausible range).

use std::fmt;
use std::str::FromStr;

use crate::blendshape::{Blendshape, Weights};

/// A named expression: `--preset` (through [`PresetParser`]) and the golden manifest's `preset`
/// take its snake_case names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Preset {
    /// Everything at rest.
    Neutral,
    /// AU6 + AU12: corners up, cheeks raised.
    Smile,
    /// AU1 + AU2 + AU5 + AU26: brows up, eyes wide, jaw dropped.
    Surprise,
    /// AU4 + AU7 + AU23: brows down and together, lids tight, lips pressed.
    Anger,
    /// AU1 + AU4 + AU15 (+ AU17): inner brows up, corners down, chin raised.
    Sadness,
    /// AU9 + AU10 + AU15: nose wrinkled, upper lip up, corners down.
    Disgust,
    /// AU1 + AU2 + AU4 + AU5 + AU20 + AU26: brows up and drawn, eyes wide, lips stretched.
    Fear,
    /// The subject's left eye closed (image-right eye, points 42–47).
    WinkLeft,
    /// The subject's right eye closed (image-left eye, points 36–41).
    WinkRight,
    /// AU18: lips pushed forward and narrowed.
    Kiss,
    /// AU30: jaw slid to the subject's left.
    JawLeft,
    /// AU30: jaw slid to the subject's right.
    JawRight,
}

/// A name that is not a preset.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown preset `{0}` (expected one of: {names})", names = Preset::NAMES.join(", "))]
pub struct UnknownPreset(pub String);

impl Preset {
    /// All presets.
    pub const ALL: [Preset; 12] = [
        Preset::Neutral,
        Preset::Smile,
        Preset::Surprise,
        Preset::Anger,
        Preset::Sadness,
        Preset::Disgust,
        Preset::Fear,
        Preset::WinkLeft,
        Preset::WinkRight,
        Preset::Kiss,
        Preset::JawLeft,
        Preset::JawRight,
    ];

    /// Their names, in the order of [`Preset::ALL`].
    pub const NAMES: [&'static str; 12] = [
        "neutral",
        "smile",
        "surprise",
        "anger",
        "sadness",
        "disgust",
        "fear",
        "wink_left",
        "wink_right",
        "kiss",
        "jaw_left",
        "jaw_right",
    ];

    /// The preset's name (`wink_left`).
    #[must_use]
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The weights of the preset.
    #[must_use]
    pub fn weights(self) -> Weights {
        use Blendshape::*;
        let both = |w: Weights, left: Blendshape, v: f32| w.with(left, v).with(left.mirror(), v);
        let n = Weights::NEUTRAL;
        match self {
            Preset::Neutral => n,
            Preset::Smile => both(both(both(n, MouthSmileL, 0.8), CheekSquintL, 0.4), EyeSquintL, 0.2),
            Preset::Surprise => {
                both(both(n, BrowsUL, 0.7), EyeOpenL, 0.6).with(BrowsUC, 0.8).with(JawOpen, 0.5)
            }
            Preset::Anger => both(both(both(n, BrowsDL, 0.8), EyeSquintL, 0.5), MouthPressL, 0.5),
            Preset::Sadness => {
                both(both(n, BrowsDL, 0.3), MouthFrownL, 0.7).with(BrowsUC, 0.7).with(ChinLowerRaise, 0.3)
            }
            Preset::Disgust => both(both(both(n, SneerL, 0.8), LipsUpperUpL, 0.5), MouthFrownL, 0.3),
            Preset::Fear => {
                both(both(both(both(n, BrowsUL, 0.4), BrowsDL, 0.3), EyeOpenL, 0.7), LipsStretchL, 0.6)
                    .with(BrowsUC, 0.8)
                    .with(JawOpen, 0.3)
            }
            Preset::WinkLeft => n.with(EyeBlinkL, 1.0).with(CheekSquintL, 0.3),
            Preset::WinkRight => n.with(EyeBlinkR, 1.0).with(CheekSquintR, 0.3),
            Preset::Kiss => n.with(LipsPucker, 0.9).with(ChinUpperRaise, 0.2),
            Preset::JawLeft => n.with(Blendshape::JawLeft, 0.8),
            Preset::JawRight => n.with(Blendshape::JawRight, 0.8),
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = UnknownPreset;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let position = Self::NAMES.iter().position(|&n| n == s.trim());
        position.map(|i| Self::ALL[i]).ok_or_else(|| UnknownPreset(s.trim().to_string()))
    }
}

/// The value parser of a `--preset` flag: clap lists [`Preset`]'s names (help, completions) and
/// refuses others with [`UnknownPreset`]'s message, which names them too.
#[derive(Clone, Copy, Debug, Default)]
pub struct PresetParser;

impl clap::builder::TypedValueParser for PresetParser {
    type Value = Preset;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<Preset, clap::Error> {
        let parse = |text: &str| text.parse::<Preset>();
        parse.parse_ref(cmd, arg, value)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        let variants = <Preset as clap::ValueEnum>::value_variants();
        Some(Box::new(variants.iter().filter_map(clap::ValueEnum::to_possible_value)))
    }
}

/// `shape` alone from 0 to 1 in `steps` evenly spaced weights (both ends included); one step is
/// the full shape.
#[must_use]
pub fn sweep(shape: Blendshape, steps: usize) -> Vec<Weights> {
    (0..steps)
        .map(|i| {
            let w = if steps == 1 { 1.0 } else { i as f32 / (steps - 1) as f32 };
            Weights::NEUTRAL.with(shape, w)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_fail() {
        for p in Preset::ALL {
            assert_eq!(p.name().parse::<Preset>(), Ok(p));
        }
        let err = "grin".parse::<Preset>().unwrap_err().to_string();
        assert!(err.contains("grin") && err.contains("wink_left"), "{err}");
    }

    #[test]
    fn serde_and_clap_take_the_same_names() {
        for p in Preset::ALL {
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(json, format!("\"{}\"", p.name()));
            assert_eq!(serde_json::from_str::<Preset>(&json).unwrap(), p);
            let value = clap::ValueEnum::to_possible_value(&p).unwrap();
            assert_eq!(value.get_name(), p.name());
        }
    }

    #[test]
    fn presets_are_in_range_and_winks_are_one_sided() {
        for p in Preset::ALL {
            assert!(p.weights().iter().all(|(_, w)| (0.0..=1.0).contains(&w)), "{p}");
            assert_eq!(p == Preset::Neutral, p.weights() == Weights::NEUTRAL, "{p}");
        }
        let left = Preset::WinkLeft.weights();
        assert_eq!((left[Blendshape::EyeBlinkL], left[Blendshape::EyeBlinkR]), (1.0, 0.0));
        // The two winks and the two jaw slides are mirror images.
        let mirrored = |w: Weights| {
            let mut m = Weights::NEUTRAL;
            for (b, v) in w.iter() {
                m[b.mirror()] = v;
            }
            m
        };
        assert_eq!(mirrored(left), Preset::WinkRight.weights());
        assert_eq!(mirrored(Preset::JawLeft.weights()), Preset::JawRight.weights());
        assert_eq!(mirrored(Preset::Smile.weights()), Preset::Smile.weights());
    }

    #[test]
    fn sweeps_cover_zero_to_one() {
        let s = sweep(Blendshape::JawOpen, 5);
        let values: Vec<f32> = s.iter().map(|w| w[Blendshape::JawOpen]).collect();
        assert_eq!(values, [0.0, 0.25, 0.5, 0.75, 1.0]);
        assert!(s.iter().all(|w| w.nonzero().all(|(b, _)| b == Blendshape::JawOpen)));
        assert_eq!(sweep(Blendshape::Puff, 1)[0][Blendshape::Puff], 1.0);
        assert!(sweep(Blendshape::Puff, 0).is_empty());
    }
}
