//! Box jitter: the shape predictor averaged over a small grid of shifted and scaled face boxes,
//! on the image and on its mirror image.
//!
//! dlib's regression trees split on differences of single grey pixels against fixed
//! thresholds. On smooth, untextured skin many of those differences are a grey level or two, so a
//! change far below what the eye sees (another render seed at 400 samples per pixel, 0.2 grey
//! levels RMS) flips splits and moves the points by 0.008 interocular distances on average, about
//! as far as a blendshape at full weight moves most of them. The same flips happen when the box
//! moves by a pixel, and they are close to independent from one box to the next, so the mean over
//! a grid of nearby boxes keeps what the face decides and averages away what the box decides. The
//! mirror image reads other pixels for every split, so its flips are more independent still; its
//! points come back mirrored, each onto its partner (point 36, the image-left eye's outer corner,
//! is the mirror's 45).

use glam::{DVec2, Vec2};

use super::{FaceBox, GreyImage, ShapePredictor};

/// A grid step is this fraction of the box's side (at least a pixel): 2 px on the round trip's
/// 186 px boxes, well inside the spread of dlib's own detections around a face (about 8 %).
const STEP_PER_SIDE: f64 = 1.0 / 90.0;

/// How a face's points are predicted: dlib's single prediction in its box, or the mean over
/// `(2k + 1)³` boxes, shifted by up to `k` steps each way in x and y and grown or shrunk by up to
/// `k` steps on every side, each on the image and on its mirror image.
/// # Example
/// ```
/// use yanimoji::detect::BoxJitter;
/// assert_eq!(BoxJitter::NONE.predictions(), 1);
/// assert_eq!(BoxJitter::new(1).predictions(), 54);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BoxJitter {
    steps: u32,
}

impl BoxJitter {
    /// dlib's own points: one prediction in the given box.
    pub const NONE: BoxJitter = BoxJitter { steps: 0 };
    /// One step each way (54 predictions): the command line's default, which the round trip's
    /// saved detections and the shipped detector profile use.
    pub const STABLE: BoxJitter = BoxJitter { steps: 1 };
    /// The largest grid accepted (`2 × 9³` = 1458 predictions).
    pub const MAX_STEPS: u32 = 4;

    /// `steps` each way (clamped to [`BoxJitter::MAX_STEPS`]).
    #[must_use]
    pub fn new(steps: u32) -> Self {
        Self { steps: steps.min(Self::MAX_STEPS) }
    }

    /// Steps each way.
    #[must_use]
    pub fn steps(self) -> u32 {
        self.steps
    }

    /// Predictions averaged per face.
    #[must_use]
    pub fn predictions(self) -> usize {
        if self.steps == 0 {
            1
        } else {
            2 * (2 * self.steps as usize + 1).pow(3)
        }
    }

    /// The boxes predicted in on the image (the mirror image's are their mirrors), for `face`, in a
    /// fixed order.
    #[must_use]
    pub fn boxes(self, face: FaceBox) -> Vec<FaceBox> {
        let k = i64::from(self.steps);
        let side = face.width().max(face.height()) as f64;
        let step = ((side * STEP_PER_SIDE).round() as i64).max(1);
        let mut out = Vec::with_capacity((2 * k as usize + 1).pow(3));
        for grow in -k..=k {
            for dy in -k..=k {
                for dx in -k..=k {
                    let (x, y, g) = (dx * step, dy * step, grow * step);
                    let moved = FaceBox {
                        left: face.left + x - g,
                        top: face.top + y - g,
                        right: face.right + x + g,
                        bottom: face.bottom + y + g,
                    };
                    if !moved.is_empty() {
                        out.push(moved);
                    }
                }
            }
        }
        out
    }

    /// The points in `face` on `image`: dlib's, or their mean over the grid on the image and its
    /// mirror (summed in `f64` in a fixed order, so the result does not depend on threads).
    #[must_use]
    pub fn predict(self, predictor: &ShapePredictor, image: &GreyImage, face: FaceBox) -> Vec<Vec2> {
        let boxes = self.boxes(face);
        if self.steps == 0 || boxes.is_empty() {
            return predictor.predict(image, face);
        }
        let parts = predictor.parts();
        let partner = mirror_partners(parts);
        let mirrored = mirror(image);
        // dlib's coordinates are pixel centres: column x mirrors to `last - x`.
        let last = image.width as i64 - 1;
        let mut sum = vec![DVec2::ZERO; parts];
        for b in &boxes {
            for (s, p) in sum.iter_mut().zip(predictor.predict(image, *b)) {
                *s += p.as_dvec2();
            }
            let flipped =
                FaceBox { left: last - b.right, top: b.top, right: last - b.left, bottom: b.bottom };
            let points = predictor.predict(&mirrored, flipped);
            for (s, &j) in sum.iter_mut().zip(&partner) {
                let p = points[j].as_dvec2();
                *s += DVec2::new(last as f64 - p.x, p.y);
            }
        }
        let n = (2 * boxes.len()) as f64;
        sum.into_iter().map(|s| (s / n).as_vec2()).collect()
    }
}

/// `image` mirrored left to right.
fn mirror(image: &GreyImage) -> GreyImage {
    let mut pixels = image.pixels.clone();
    if image.width > 0 {
        for row in pixels.chunks_exact_mut(image.width) {
            row.reverse();
        }
    }
    GreyImage { width: image.width, height: image.height, pixels }
}

/// For each of the 68 points, the point that lands on it when the face is mirrored (iBUG 300-W's
/// layout: the jaw runs 0–16 from image-left to image-right, brows 17–21 and 22–26, the nose's
/// bridge 27–30 on the midline, nostrils 31–35, eyes 36–41 and 42–47, lips 48–67). Another
/// model's points keep their own index.
fn mirror_partners(parts: usize) -> Vec<usize> {
    if parts != 68 {
        return (0..parts).collect();
    }
    let mut partner: Vec<usize> = (0..68).collect();
    let mut pair = |a: usize, b: usize| {
        partner[a] = b;
        partner[b] = a;
    };
    for i in 0..8 {
        pair(i, 16 - i);
    }
    for i in 0..5 {
        pair(17 + i, 26 - i);
    }
    pair(31, 35);
    pair(32, 34);
    for (a, b) in [(36, 45), (37, 44), (38, 43), (39, 42), (40, 47), (41, 46)] {
        pair(a, b);
    }
    for (a, b) in [(48, 54), (49, 53), (50, 52), (55, 59), (56, 58), (60, 64), (61, 63), (65, 67)] {
        pair(a, b);
    }
    partner
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_centred_on_the_box_and_scales_with_it() {
        let face = FaceBox { left: 100, top: 50, right: 279, bottom: 229 };
        let boxes = BoxJitter::new(1).boxes(face);
        assert_eq!(boxes.len(), 27);
        assert!(boxes.contains(&face));
        // 180 px: 2 px steps; the mean box is the box itself.
        let mean = |f: fn(&FaceBox) -> i64| boxes.iter().map(f).sum::<i64>() / 27;
        assert_eq!((mean(|b| b.left), mean(|b| b.top), mean(|b| b.right)), (100, 50, 279));
        assert_eq!(boxes.iter().map(|b| b.left).min(), Some(96));
        let small = FaceBox { left: 0, top: 0, right: 9, bottom: 9 };
        assert_eq!(BoxJitter::new(1).boxes(small).iter().map(|b| b.left).min(), Some(-2));
        assert_eq!(BoxJitter::new(9).steps(), BoxJitter::MAX_STEPS);
    }

    #[test]
    fn mirror_partners_pair_every_point_once_and_keep_the_midline() {
        let partner = mirror_partners(68);
        assert!((0..68).all(|i| partner[partner[i]] == i));
        let fixed: Vec<usize> = (0..68).filter(|&i| partner[i] == i).collect();
        assert_eq!(fixed, vec![8, 27, 28, 29, 30, 33, 51, 57, 62, 66]);
        assert_eq!((partner[0], partner[17], partner[36], partner[48], partner[61]), (16, 26, 45, 54, 63));
        assert_eq!(mirror_partners(5), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn mirroring_twice_gives_the_image_back() {
        let image = GreyImage { width: 3, height: 2, pixels: vec![1, 2, 3, 4, 5, 6] };
        assert_eq!(mirror(&image).pixels, vec![3, 2, 1, 6, 5, 4]);
        assert_eq!(mirror(&mirror(&image)), image);
    }

    #[test]
    fn a_box_too_small_to_shrink_keeps_the_boxes_that_exist() {
        let tiny = FaceBox { left: 5, top: 5, right: 5, bottom: 5 };
        let boxes = BoxJitter::new(1).boxes(tiny);
        assert!(!boxes.is_empty() && boxes.len() < 27);
        assert!(boxes.iter().all(|b| !b.is_empty()));
    }
}
