//! Sparse random expressions that respect the exclusions between antagonist blendshapes.
//!
//! Exclusions (a shape is never drawn together with its antagonist):
//! - smile vs frown on the same side (AU12 and AU15 pull the same corner up and down);
//! - blink vs wide on the same eye (AU45 closes the lid AU5 retracts);
//! - gaze up vs down and in vs out on the same eye (one eyeball, one direction);
//! - outer brow raise vs brow lower on the same side (AU2 vs AU4);
//! - jaw left vs jaw right, mouth left vs mouth right;
//! - pucker vs stretch on either side (AU18 narrows the mouth AU20 widens);
//! - puff vs jaw open and vs funnel (AU34 needs sealed lips).

use crate::blendshape::{Blendshape, Weights};

use super::rng::{stream, Draws};

/// The antagonist pairs, each listed once.
pub const EXCLUSIONS: [(Blendshape, Blendshape); 16] = {
    use Blendshape::*;
    [
        (MouthSmileL, MouthFrownL),
        (MouthSmileR, MouthFrownR),
        (EyeBlinkL, EyeOpenL),
        (EyeBlinkR, EyeOpenR),
        (EyeUpL, EyeDownL),
        (EyeUpR, EyeDownR),
        (EyeInL, EyeOutL),
        (EyeInR, EyeOutR),
        (BrowsUL, BrowsDL),
        (BrowsUR, BrowsDR),
        (JawLeft, JawRight),
        (MouthLeft, MouthRight),
        (LipsPucker, LipsStretchL),
        (LipsPucker, LipsStretchR),
        (Puff, JawOpen),
        (Puff, LipsFunnel),
    ]
};

/// Whether `a` and `b` may be active together.
#[must_use]
pub fn compatible(a: Blendshape, b: Blendshape) -> bool {
    a != b && !EXCLUSIONS.iter().any(|&(x, y)| (x, y) == (a, b) || (x, y) == (b, a))
}

/// How random expressions are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomExpression {
    /// At most this many active shapes (at least one is always drawn).
    pub max_active: usize,
    /// Active weights are uniform in [min_weight, max_weight].
    pub min_weight: f32,
    /// See `min_weight`.
    pub max_weight: f32,
}

impl Default for RandomExpression {
    fn default() -> Self {
        Self { max_active: 4, min_weight: 0.2, max_weight: 1.0 }
    }
}

impl RandomExpression {
    /// Expression number `index` under `seed`: 1..=max_active shapes in a random order, each
    /// skipped when it conflicts with one already chosen, with uniform weights.
    #[must_use]
    pub fn draw(&self, seed: u64, index: u64) -> Weights {
        // 64 draws per expression keep expressions independent of each other's draw counts.
        let mut draws = Draws::new(seed, stream::EXPRESSION, index * 64);
        let wanted = 1 + draws.below(self.max_active.max(1) as u64) as usize;
        let mut order = Blendshape::ALL;
        // Partial Fisher–Yates: stops once `wanted` compatible shapes are in.
        let mut chosen: [Option<Blendshape>; Blendshape::COUNT] = [None; Blendshape::COUNT];
        let mut count = 0;
        let mut weights = Weights::NEUTRAL;
        for i in 0..order.len() {
            if count == wanted {
                break;
            }
            let j = i + draws.below((order.len() - i) as u64) as usize;
            order.swap(i, j);
            let shape = order[i];
            if chosen[..count].iter().flatten().all(|&c| compatible(c, shape)) {
                chosen[count] = Some(shape);
                count += 1;
                weights[shape] = draws.range(f64::from(self.min_weight), f64::from(self.max_weight)) as f32;
            }
        }
        weights
    }
}

/// Whether a weight set violates none of the exclusions.
#[must_use]
pub fn respects_exclusions(weights: &Weights) -> bool {
    EXCLUSIONS.iter().all(|&(a, b)| weights[a] == 0.0 || weights[b] == 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_sparse_in_range_deterministic_and_respect_exclusions() {
        let spec = RandomExpression::default();
        let mut seen = [0u32; Blendshape::COUNT];
        for i in 0..5_000 {
            let w = spec.draw(42, i);
            assert_eq!(w, spec.draw(42, i));
            let active = w.nonzero().count();
            assert!((1..=4).contains(&active), "{w:?}");
            assert!(w.nonzero().all(|(_, v)| (0.2..=1.0).contains(&v)));
            assert!(respects_exclusions(&w), "{w:?}");
            for (b, _) in w.nonzero() {
                seen[b.index()] += 1;
            }
        }
        // Every shape gets drawn (about 5000 · 2.5 / 51 ≈ 245 times each).
        assert!(seen.iter().all(|&n| n > 120), "{seen:?}");
        assert_ne!(spec.draw(42, 0), spec.draw(43, 0));
    }

    #[test]
    fn exclusions_are_symmetric_and_detected() {
        use Blendshape::*;
        assert!(!compatible(MouthSmileL, MouthFrownL));
        assert!(!compatible(MouthFrownL, MouthSmileL));
        assert!(compatible(MouthSmileL, MouthFrownR), "opposite sides may differ");
        assert!(!compatible(EyeBlinkR, EyeOpenR));
        let bad = Weights::NEUTRAL.with(EyeBlinkL, 1.0).with(EyeOpenL, 0.5);
        assert!(!respects_exclusions(&bad));
    }
}
