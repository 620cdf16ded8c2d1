//! The 68 iBUG 300-W / dlib facial landmarks and the named groups of Python `face_recognition`.
//!
//! Points are image pixels, x right, y down. Index facts: `docs/faces.md` §1 (iBUG 300-W markup;
//! `face_recognition/api.py`, `face_landmarks()`).

mod io;

pub use io::{read_file, LandmarksError, LandmarksFormat};

use glam::Vec2;

/// Number of points in the scheme.
pub const COUNT: usize = 68;

/// A named group of landmarks as Python `face_recognition` defines them, so the seed's
/// `named_landmark[top_lip][9]` reads `landmarks.named(Group::TopLip, 9)`.
///
/// `Left*` groups are **image-left**, i.e. the subject's right (the classic mirror trap).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Group {
    /// 0–16, the jaw line.
    Chin,
    /// 17–21, image-left brow (subject's right).
    LeftEyebrow,
    /// 22–26, image-right brow (subject's left).
    RightEyebrow,
    /// 27–30, nasion to nose tip.
    NoseBridge,
    /// 31–35, the nose base.
    NoseTip,
    /// 36–41, image-left eye (subject's right).
    LeftEye,
    /// 42–47, image-right eye (subject's left).
    RightEye,
    /// 48–54 then 64, 63, 62, 61, 60.
    TopLip,
    /// 54–59 then 48, 60, 67, 66, 65, 64.
    BottomLip,
}

const CHIN: [usize; 17] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16];
const LEFT_EYEBROW: [usize; 5] = [17, 18, 19, 20, 21];
const RIGHT_EYEBROW: [usize; 5] = [22, 23, 24, 25, 26];
const NOSE_BRIDGE: [usize; 4] = [27, 28, 29, 30];
const NOSE_TIP: [usize; 5] = [31, 32, 33, 34, 35];
const LEFT_EYE: [usize; 6] = [36, 37, 38, 39, 40, 41];
const RIGHT_EYE: [usize; 6] = [42, 43, 44, 45, 46, 47];
const TOP_LIP: [usize; 12] = [48, 49, 50, 51, 52, 53, 54, 64, 63, 62, 61, 60];
const BOTTOM_LIP: [usize; 12] = [54, 55, 56, 57, 58, 59, 48, 60, 67, 66, 65, 64];

impl Group {
    /// All nine groups in `face_recognition`'s order.
    pub const ALL: [Group; 9] = [
        Group::Chin,
        Group::LeftEyebrow,
        Group::RightEyebrow,
        Group::NoseBridge,
        Group::NoseTip,
        Group::LeftEye,
        Group::RightEye,
        Group::TopLip,
        Group::BottomLip,
    ];

    /// The key `face_recognition` uses (`"top_lip"`).
    #[must_use]
    pub const fn key(self) -> &'static str {
        match self {
            Group::Chin => "chin",
            Group::LeftEyebrow => "left_eyebrow",
            Group::RightEyebrow => "right_eyebrow",
            Group::NoseBridge => "nose_bridge",
            Group::NoseTip => "nose_tip",
            Group::LeftEye => "left_eye",
            Group::RightEye => "right_eye",
            Group::TopLip => "top_lip",
            Group::BottomLip => "bottom_lip",
        }
    }

    /// The 68-point indices of the group, in `face_recognition`'s order (lip groups repeat
    /// 48, 54, 60 and 64).
    #[must_use]
    pub const fn indices(self) -> &'static [usize] {
        match self {
            Group::Chin => &CHIN,
            Group::LeftEyebrow => &LEFT_EYEBROW,
            Group::RightEyebrow => &RIGHT_EYEBROW,
            Group::NoseBridge => &NOSE_BRIDGE,
            Group::NoseTip => &NOSE_TIP,
            Group::LeftEye => &LEFT_EYE,
            Group::RightEye => &RIGHT_EYE,
            Group::TopLip => &TOP_LIP,
            Group::BottomLip => &BOTTOM_LIP,
        }
    }
}

/// 68 landmark points in image pixels (x right, y down), all finite.
/// # Example
/// ```
/// let mut points = [glam::Vec2::ZERO; 68];
/// points[36] = glam::Vec2::new(100.0, 100.0);
/// points[45] = glam::Vec2::new(160.0, 100.0);
/// let landmarks = yanimoji::Landmarks::new(points).expect("finite");
/// assert_eq!(landmarks.point(45).x, 160.0);
/// points[7].x = f32::NAN;
/// assert_eq!(yanimoji::Landmarks::new(points), Err(7));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmarks {
    points: [Vec2; COUNT],
}

impl Landmarks {
    /// From 68 points.
    ///
    /// # Errors
    /// A point with a NaN or infinite coordinate (its index is returned).
    pub fn new(points: [Vec2; COUNT]) -> Result<Self, usize> {
        match points.iter().position(|p| !p.is_finite()) {
            Some(bad) => Err(bad),
            None => Ok(Self { points }),
        }
    }

    /// All 68 points.
    #[must_use]
    pub const fn points(&self) -> &[Vec2; COUNT] {
        &self.points
    }

    /// Point `index` of the 68.
    #[must_use]
    pub fn point(&self, index: usize) -> Vec2 {
        self.points[index]
    }

    /// `face_recognition`'s `named_landmark[group][i]`.
    #[must_use]
    pub fn named(&self, group: Group, i: usize) -> Vec2 {
        self.points[group.indices()[i]]
    }

    /// The points of a group in `face_recognition`'s order.
    pub fn group(&self, group: Group) -> impl Iterator<Item = Vec2> + '_ {
        group.indices().iter().map(|&i| self.points[i])
    }

    /// Distance between the outer eye corners 36 and 45, the usual normaliser.
    #[must_use]
    pub fn interocular_distance(&self) -> f32 {
        self.points[36].distance(self.points[45])
    }

    /// A copy with every point moved by `f`.
    ///
    /// # Errors
    /// As [`Landmarks::new`], if `f` produced a non-finite point.
    pub fn map(&self, mut f: impl FnMut(usize, Vec2) -> Vec2) -> Result<Self, usize> {
        let mut points = self.points;
        for (i, p) in points.iter_mut().enumerate() {
            *p = f(i, *p);
        }
        Self::new(points)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_cover_all_68_points_with_the_seed_indices() {
        let mut seen = [false; COUNT];
        for g in Group::ALL {
            for &i in g.indices() {
                seen[i] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
        // seed §3.4 eq. 3–13 through docs/faces.md §1
        assert_eq!(Group::Chin.indices()[1], 1);
        assert_eq!(Group::Chin.indices()[15], 15);
        assert_eq!(Group::Chin.indices()[8], 8);
        assert_eq!(Group::NoseBridge.indices()[0], 27);
        assert_eq!(Group::NoseBridge.indices()[3], 30);
        assert_eq!(Group::NoseTip.indices()[2], 33);
        assert_eq!(Group::TopLip.indices()[9], 62);
        assert_eq!(Group::BottomLip.indices()[9], 66);
        let total: usize = Group::ALL.iter().map(|g| g.indices().len()).sum();
        assert_eq!(total, 72);
    }

    #[test]
    fn non_finite_points_are_rejected_by_index() {
        let mut pts = [Vec2::ZERO; COUNT];
        assert!(Landmarks::new(pts).is_ok());
        pts[41] = Vec2::new(f32::NAN, 0.0);
        assert_eq!(Landmarks::new(pts), Err(41));
        pts[41] = Vec2::new(0.0, f32::INFINITY);
        assert_eq!(Landmarks::new(pts), Err(41));
    }
}
