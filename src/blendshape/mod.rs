//! The closed vocabulary of the seed's 51 Faceshift-style blendshapes and the `Weights` indexed by it.
//!
//! Names, order and the ARKit / MediaPipe equivalents follow the seed's list (§2.1) and the table in
//! `docs/faces.md` §2 (Apple `ARFaceAnchor.BlendShapeLocation`, MediaPipe `face_blendshapes_graph.cc`).
//! `_L`/`_R` are the *subject's* left and right, as in ARKit.

mod morph_weights;
mod weights;

pub use morph_weights::MorphWeights;
pub use weights::{Weights, WeightsError};

use std::fmt;
use std::str::FromStr;

macro_rules! blendshapes {
    ($($variant:ident = ($seed:literal, $arkit:literal, $mediapipe:literal),)*) => {
        /// One of the seed's 51 blendshapes, in the seed's order (§2.1).
        ///
        /// # Example
        /// ```
        /// use yanimoji::Blendshape;
        /// let smile: Blendshape = "mouthSmileLeft".parse()?; // ARKit's name, or the seed's
        /// assert_eq!((smile, smile.seed_name(), smile.mirror()), (Blendshape::MouthSmileL, "MouthSmile_L", Blendshape::MouthSmileR));
        /// assert_eq!(Blendshape::ALL.len(), Blendshape::COUNT);
        /// # Ok::<(), Box<dyn std::error::Error>>(())
        /// ```
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Blendshape { $(#[doc = $seed] $variant,)* }

        impl Blendshape {
            /// All 51, in the seed's order.
            pub const ALL: [Blendshape; 51] = [$(Blendshape::$variant,)*];
            const SEED_NAMES: [&'static str; 51] = [$($seed,)*];
            const ARKIT_NAMES: [&'static str; 51] = [$($arkit,)*];
            const MEDIAPIPE_INDICES: [u8; 51] = [$($mediapipe,)*];
        }
    };
}

blendshapes! {
    EyeBlinkL = ("EyeBlink_L", "eyeBlinkLeft", 9),
    EyeBlinkR = ("EyeBlink_R", "eyeBlinkRight", 10),
    EyeSquintL = ("EyeSquint_L", "eyeSquintLeft", 19),
    EyeSquintR = ("EyeSquint_R", "eyeSquintRight", 20),
    EyeDownL = ("EyeDown_L", "eyeLookDownLeft", 11),
    EyeDownR = ("EyeDown_R", "eyeLookDownRight", 12),
    EyeInL = ("EyeIn_L", "eyeLookInLeft", 13),
    EyeInR = ("EyeIn_R", "eyeLookInRight", 14),
    EyeOpenL = ("EyeOpen_L", "eyeWideLeft", 21),
    EyeOpenR = ("EyeOpen_R", "eyeWideRight", 22),
    EyeOutL = ("EyeOut_L", "eyeLookOutLeft", 15),
    EyeOutR = ("EyeOut_R", "eyeLookOutRight", 16),
    EyeUpL = ("EyeUp_L", "eyeLookUpLeft", 17),
    EyeUpR = ("EyeUp_R", "eyeLookUpRight", 18),
    BrowsDL = ("BrowsD_L", "browDownLeft", 1),
    BrowsDR = ("BrowsD_R", "browDownRight", 2),
    BrowsUC = ("BrowsU_C", "browInnerUp", 3),
    BrowsUL = ("BrowsU_L", "browOuterUpLeft", 4),
    BrowsUR = ("BrowsU_R", "browOuterUpRight", 5),
    JawOpen = ("JawOpen", "jawOpen", 25),
    LipsTogether = ("LipsTogether", "mouthClose", 27),
    JawLeft = ("JawLeft", "jawLeft", 24),
    JawRight = ("JawRight", "jawRight", 26),
    JawFwd = ("JawFwd", "jawForward", 23),
    LipsUpperUpL = ("LipsUpperUp_L", "mouthUpperUpLeft", 48),
    LipsUpperUpR = ("LipsUpperUp_R", "mouthUpperUpRight", 49),
    LipsLowerDownL = ("LipsLowerDown_L", "mouthLowerDownLeft", 34),
    LipsLowerDownR = ("LipsLowerDown_R", "mouthLowerDownRight", 35),
    LipsUpperClose = ("LipsUpperClose", "mouthRollUpper", 41),
    LipsLowerClose = ("LipsLowerClose", "mouthRollLower", 40),
    MouthSmileL = ("MouthSmile_L", "mouthSmileLeft", 44),
    MouthSmileR = ("MouthSmile_R", "mouthSmileRight", 45),
    MouthDimpleL = ("MouthDimple_L", "mouthDimpleLeft", 28),
    MouthDimpleR = ("MouthDimple_R", "mouthDimpleRight", 29),
    LipsStretchL = ("LipsStretch_L", "mouthStretchLeft", 46),
    LipsStretchR = ("LipsStretch_R", "mouthStretchRight", 47),
    MouthFrownL = ("MouthFrown_L", "mouthFrownLeft", 30),
    MouthFrownR = ("MouthFrown_R", "mouthFrownRight", 31),
    MouthPressL = ("MouthPress_L", "mouthPressLeft", 36),
    MouthPressR = ("MouthPress_R", "mouthPressRight", 37),
    LipsPucker = ("LipsPucker", "mouthPucker", 38),
    LipsFunnel = ("LipsFunnel", "mouthFunnel", 32),
    MouthLeft = ("MouthLeft", "mouthLeft", 33),
    MouthRight = ("MouthRight", "mouthRight", 39),
    ChinLowerRaise = ("ChinLowerRaise", "mouthShrugLower", 42),
    ChinUpperRaise = ("ChinUpperRaise", "mouthShrugUpper", 43),
    SneerL = ("Sneer_L", "noseSneerLeft", 50),
    SneerR = ("Sneer_R", "noseSneerRight", 51),
    Puff = ("Puff", "cheekPuff", 6),
    CheekSquintL = ("CheekSquint_L", "cheekSquintLeft", 7),
    CheekSquintR = ("CheekSquint_R", "cheekSquintRight", 8),
}

/// Which side of the face a blendshape acts on, from the subject's point of view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The subject's left: image-right in an unmirrored camera image, +X in model space.
    Left,
    /// The subject's right: image-left in an unmirrored camera image, −X in model space.
    Right,
    /// Symmetric about the mid-plane.
    Centre,
}

impl Blendshape {
    /// Number of blendshapes.
    pub const COUNT: usize = 51;

    /// Position in the seed's order, 0..51.
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The blendshape at `index` in the seed's order.
    #[must_use]
    pub fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }

    /// The seed's name (`EyeBlink_L`, with the seed's `EyeBink` typo corrected).
    #[must_use]
    pub const fn seed_name(self) -> &'static str {
        Self::SEED_NAMES[self as usize]
    }

    /// The ARKit `ARFaceAnchor.BlendShapeLocation` name (`eyeBlinkLeft`).
    #[must_use]
    pub const fn arkit_name(self) -> &'static str {
        Self::ARKIT_NAMES[self as usize]
    }

    /// Index in MediaPipe Face Landmarker's 52 outputs (0 is `_neutral`).
    #[must_use]
    pub const fn mediapipe_index(self) -> u8 {
        Self::MEDIAPIPE_INDICES[self as usize]
    }

    /// The subject's side this shape acts on.
    #[must_use]
    pub fn side(self) -> Side {
        let name = self.seed_name();
        if name.ends_with("_L") {
            Side::Left
        } else if name.ends_with("_R") {
            Side::Right
        } else {
            Side::Centre
        }
    }

    /// The same action on the other side (`EyeBlink_L` ↔ `EyeBlink_R`); `JawLeft` ↔ `JawRight` and
    /// `MouthLeft` ↔ `MouthRight` are mirror pairs too. Centre shapes are their own mirror.
    #[must_use]
    pub fn mirror(self) -> Self {
        use Blendshape::*;
        match self {
            JawLeft => JawRight,
            JawRight => JawLeft,
            MouthLeft => MouthRight,
            MouthRight => MouthLeft,
            other => match other.side() {
                Side::Centre => other,
                // `_L` and `_R` of one action are adjacent in the seed's order, `_L` first.
                Side::Left => Self::ALL[other.index() + 1],
                Side::Right => Self::ALL[other.index() - 1],
            },
        }
    }

    /// Looks a name up: the seed's (`EyeBlink_L`, and the seed's typo `EyeBink_L`) or ARKit's
    /// (`eyeBlinkLeft`). Exact, case-sensitive match.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        let name = match name {
            "EyeBink_L" => "EyeBlink_L",
            "EyeBink_R" => "EyeBlink_R",
            other => other,
        };
        Self::ALL.iter().copied().find(|b| b.seed_name() == name || b.arkit_name() == name)
    }
}

impl fmt::Display for Blendshape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.seed_name())
    }
}

/// A name that is neither a seed nor an ARKit blendshape name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown blendshape name `{0}` (expected a seed name such as `JawOpen` or an ARKit name such as `jawOpen`)")]
pub struct UnknownBlendshape(pub String);

impl FromStr for Blendshape {
    type Err = UnknownBlendshape;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s.trim()).ok_or_else(|| UnknownBlendshape(s.trim().to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifty_one_unique_names_in_seed_order() {
        assert_eq!(Blendshape::ALL.len(), 51);
        assert_eq!(Blendshape::ALL[0].seed_name(), "EyeBlink_L");
        assert_eq!(Blendshape::ALL[19].seed_name(), "JawOpen");
        assert_eq!(Blendshape::ALL[50].seed_name(), "CheekSquint_R");
        let mut seed: Vec<_> = Blendshape::ALL.iter().map(|b| b.seed_name()).collect();
        let mut arkit: Vec<_> = Blendshape::ALL.iter().map(|b| b.arkit_name()).collect();
        let mut mp: Vec<_> = Blendshape::ALL.iter().map(|b| b.mediapipe_index()).collect();
        seed.sort_unstable();
        seed.dedup();
        arkit.sort_unstable();
        arkit.dedup();
        mp.sort_unstable();
        mp.dedup();
        assert_eq!((seed.len(), arkit.len(), mp.len()), (51, 51, 51));
        // MediaPipe has 52 outputs: `_neutral` at 0 and no tongueOut, so 1..=51 are ours.
        assert_eq!(mp.first(), Some(&1));
        assert_eq!(mp.last(), Some(&51));
        for (i, b) in Blendshape::ALL.iter().enumerate() {
            assert_eq!(b.index(), i);
            assert_eq!(Blendshape::from_index(i), Some(*b));
        }
    }

    #[test]
    fn names_round_trip_and_the_seed_typo_is_an_alias() {
        for b in Blendshape::ALL {
            assert_eq!(Blendshape::from_name(b.seed_name()), Some(b));
            assert_eq!(Blendshape::from_name(b.arkit_name()), Some(b));
            assert_eq!(b.to_string(), b.seed_name());
        }
        assert_eq!(Blendshape::from_name("EyeBink_L"), Some(Blendshape::EyeBlinkL));
        assert_eq!(Blendshape::from_name("EyeBink_R"), Some(Blendshape::EyeBlinkR));
        assert_eq!(Blendshape::from_name("eyeblinkleft"), None);
        assert!("Nope".parse::<Blendshape>().is_err());
    }

    #[test]
    fn left_means_the_subjects_left_as_in_arkit() {
        assert_eq!(Blendshape::EyeBlinkL.arkit_name(), "eyeBlinkLeft");
        assert_eq!(Blendshape::EyeBlinkL.side(), Side::Left);
        assert_eq!(Blendshape::MouthSmileR.arkit_name(), "mouthSmileRight");
        assert_eq!(Blendshape::BrowsUC.side(), Side::Centre);
    }

    #[test]
    fn mirror_pairs_swap_sides() {
        for b in Blendshape::ALL {
            let m = b.mirror();
            assert_eq!(m.mirror(), b);
            match b.side() {
                Side::Left => assert_eq!(m.side(), Side::Right),
                Side::Right => assert_eq!(m.side(), Side::Left),
                Side::Centre => {}
            }
            if m != b {
                let stem =
                    |s: &str| s.replace("_L", "").replace("_R", "").replace("Left", "").replace("Right", "");
                assert_eq!(stem(b.seed_name()), stem(m.seed_name()), "{b} ↔ {m}");
            }
        }
        assert_eq!(Blendshape::JawLeft.mirror(), Blendshape::JawRight);
    }
}
