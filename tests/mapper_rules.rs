//! Every one of the seed's 29 rule outputs and our 7 extension rules, one at a time on the
//! hand-made face: moving only the landmarks its rule reads makes it respond, on the subject's side
//! they belong to (image-right is the subject's left), while its mirror, or the output it is most
//! easily confused with, stays at exactly 0. An `_L`/`_R` swap or a rule reading the wrong points
//! fails here. The seed's 29 are checked as written (`--seed-strict`) too, and there our
//! extensions stay at 0.

mod mapper_common;

use glam::Vec3;
use mapper_common as face;
use yanimoji::blendshape::Blendshape as B;
use yanimoji::mapper::features::measure;
use yanimoji::mapper::profile::{ALL_RULES, EXTENSION_OUTPUTS, RULE_OUTPUTS};
use yanimoji::mapper::seed::LIP_GAP_PER_CHIN;
use yanimoji::mapper::{MapperOutput, Profile, Seed, Smoothing};
use yanimoji::Weights;

fn map(points: &[Vec3; 68]) -> MapperOutput {
    let seed = Seed::new(&Profile::default(), &face::calibration(), &Smoothing::None).unwrap();
    seed.map_features(&seed.measure(&face::project(points, 0.0, 0.0, 0.0)))
}

/// [`map`] with the seed exactly as written.
fn map_strict(points: &[Vec3; 68]) -> MapperOutput {
    let seed = Seed::new(&Profile::default(), &face::calibration(), &Smoothing::None).unwrap().strict();
    seed.map_features(&seed.measure(&face::project(points, 0.0, 0.0, 0.0)))
}

fn moved(indices: &[usize], dx: f32, dy: f32) -> [Vec3; 68] {
    face::moved(&face::neutral(), indices, Vec3::new(dx, dy, 0.0))
}

/// What is wrong: `shape` reads `at_least` or less, or an output in `zero` is not exactly 0.
fn check(w: &Weights, shape: B, at_least: f32, zero: &[B]) -> Option<String> {
    if w[shape] <= at_least {
        return Some(format!("{shape} = {} (want > {at_least}): {w:?}", w[shape]));
    }
    let moved: Vec<String> =
        zero.iter().filter(|&&o| w[o] != 0.0).map(|o| format!("{o} = {}", w[*o])).collect();
    (!moved.is_empty()).then(|| format!("beside {shape} = {}: {}", w[shape], moved.join(", ")))
}

/// The cases, one per rule output: the motion and what must respond and stay still.
fn cases() -> Vec<(B, [Vec3; 68], f32, Vec<B>)> {
    let n = face::neutral();
    vec![
        // Eyes: upper lid down (blink), up (wide); lower lid up (squint). 42–47 is the subject's left.
        (B::EyeBlinkL, moved(&[43, 44], 0.0, 9.5), 0.9, vec![B::EyeBlinkR, B::EyeUpL]),
        (B::EyeBlinkR, moved(&[37, 38], 0.0, 9.5), 0.9, vec![B::EyeBlinkL, B::EyeUpR]),
        (B::EyeSquintL, moved(&[46, 47], 0.0, -3.0), 0.3, vec![B::EyeSquintR, B::EyeBlinkL]),
        (B::EyeSquintR, moved(&[40, 41], 0.0, -3.0), 0.3, vec![B::EyeSquintL, B::EyeBlinkR]),
        (B::EyeUpL, moved(&[43, 44], 0.0, -2.0), 0.3, vec![B::EyeUpR, B::EyeBlinkL]),
        (B::EyeUpR, moved(&[37, 38], 0.0, -2.0), 0.3, vec![B::EyeUpL, B::EyeBlinkR]),
        // Brows 22–26 are the subject's left.
        (B::BrowsDL, moved(&[22, 23, 24, 25, 26], 0.0, 4.0), 0.3, vec![B::BrowsDR, B::BrowsUL]),
        (B::BrowsDR, moved(&[17, 18, 19, 20, 21], 0.0, 4.0), 0.3, vec![B::BrowsDL, B::BrowsUR]),
        (B::BrowsUL, moved(&[22, 23, 24, 25, 26], 0.0, -6.0), 0.3, vec![B::BrowsUR, B::BrowsDL, B::BrowsUC]),
        (B::BrowsUR, moved(&[17, 18, 19, 20, 21], 0.0, -6.0), 0.3, vec![B::BrowsUL, B::BrowsDR, B::BrowsUC]),
        // Jaw: opening; dropping with the lips kept together; sideways (image-right = subject's left).
        (B::JawOpen, avatar_jaw_open(&n), 0.3, vec![B::LipsTogether, B::JawLeft, B::JawRight]),
        (B::LipsTogether, lips_together(&n), 0.3, vec![B::JawOpen, B::LipsFunnel]),
        (B::JawLeft, jaw_sideways(6.0), 0.3, vec![B::JawRight, B::MouthLeft, B::MouthRight]),
        (B::JawRight, jaw_sideways(-6.0), 0.3, vec![B::JawLeft, B::MouthLeft, B::MouthRight]),
        // Lips: upper lip 52 / 50 up towards the nostril wing, lower lip 56 / 58 down towards the chin.
        (B::LipsUpperUpL, moved(&[52], 0.0, -6.0), 0.3, vec![B::LipsUpperUpR, B::SneerL, B::ChinUpperRaise]),
        (B::LipsUpperUpR, moved(&[50], 0.0, -6.0), 0.3, vec![B::LipsUpperUpL, B::SneerR, B::ChinUpperRaise]),
        (B::LipsLowerDownL, moved(&[56], 0.0, 12.0), 0.3, vec![B::LipsLowerDownR, B::JawOpen]),
        (B::LipsLowerDownR, moved(&[58], 0.0, 12.0), 0.3, vec![B::LipsLowerDownL, B::JawOpen]),
        // Lip thickness: 51 down onto 62 (upper lip rolls in), 57 up onto 66 (lower).
        (B::LipsUpperClose, moved(&[51], 0.0, 3.0), 0.3, vec![B::LipsLowerClose]),
        (B::LipsLowerClose, moved(&[57], 0.0, -3.0), 0.3, vec![B::LipsUpperClose]),
        // Corners: 54 is the subject's left; out and up smiles, down frowns.
        (B::MouthSmileL, face::corner_image_right(&n, 6.0, 3.0), 0.3, vec![B::MouthSmileR, B::MouthFrownL]),
        (B::MouthSmileR, face::corner_image_left(&n, 6.0, 3.0), 0.3, vec![B::MouthSmileL, B::MouthFrownR]),
        (B::MouthFrownL, face::corner_image_right(&n, 0.0, -5.0), 0.3, vec![B::MouthFrownR, B::MouthSmileL]),
        (B::MouthFrownR, face::corner_image_left(&n, 0.0, -5.0), 0.3, vec![B::MouthFrownL, B::MouthSmileR]),
        // Funnel: the mouth narrows and opens (§3.7).
        (B::LipsFunnel, funnel(&n), 0.3, vec![B::MouthSmileL, B::MouthSmileR]),
        // The whole mouth sideways, jaw still: image-right is the subject's left.
        (B::MouthLeft, moved(&(48..68).collect::<Vec<_>>(), 6.0, 0.0), 0.3, vec![B::MouthRight, B::JawLeft]),
        (
            B::MouthRight,
            moved(&(48..68).collect::<Vec<_>>(), -6.0, 0.0),
            0.3,
            vec![B::MouthLeft, B::JawRight],
        ),
        // Sneer: the nostril wing 35 / 31 up towards the inner eye corner 42 / 39.
        (B::SneerL, moved(&[35], -1.0, -4.0), 0.3, vec![B::SneerR, B::LipsUpperUpL]),
        (B::SneerR, moved(&[31], 1.0, -4.0), 0.3, vec![B::SneerL, B::LipsUpperUpR]),
        // Our extensions. The inner brow ends 21 and 22 up together.
        (B::BrowsUC, moved(&[21, 22], 0.0, -3.0), 0.3, vec![B::BrowsDL, B::BrowsDR]),
        // The lower jaw line widening (4, 5 image-left; 11, 12 image-right), the chin still.
        (B::JawFwd, jaw_wider(3.0), 0.3, vec![B::JawOpen, B::JawLeft, B::JawRight, B::LipsTogether]),
        // A corner with its lip side (53–55 / 49, 59) out, not up: stretch, not smile.
        (
            B::LipsStretchL,
            moved(&[53, 54, 55], 6.0, 0.0),
            0.3,
            vec![B::LipsStretchR, B::MouthSmileL, B::Puff],
        ),
        (
            B::LipsStretchR,
            moved(&[48, 49, 59], -6.0, 0.0),
            0.3,
            vec![B::LipsStretchL, B::MouthSmileR, B::Puff],
        ),
        // The lip sides in, the lips closed: pucker, not funnel.
        (B::LipsPucker, pucker(&n), 0.3, vec![B::LipsFunnel, B::Puff]),
        // The whole upper lip (50–52) up: not one side's LipsUpperUp.
        (
            B::ChinUpperRaise,
            moved(&[50, 51, 52], 0.0, -3.0),
            0.3,
            vec![B::LipsUpperClose, B::SneerL, B::SneerR],
        ),
        // Both corners out, the lip beside them still: puff, not stretch.
        (B::Puff, puffed(&n), 0.3, vec![B::LipsStretchL, B::LipsStretchR, B::MouthSmileL, B::MouthSmileR]),
    ]
}

/// The lower jaw line 4, 5 / 11, 12 out by `dx` each side.
fn jaw_wider(dx: f32) -> [Vec3; 68] {
    let p = moved(&[4, 5], -dx, 0.0);
    face::moved(&p, &[11, 12], Vec3::new(dx, 0.0, 0.0))
}

/// The lip sides 49, 59 and 53, 55 in by 4 each.
fn pucker(n: &[Vec3; 68]) -> [Vec3; 68] {
    let p = face::moved(n, &[49, 59], Vec3::new(4.0, 0.0, 0.0));
    face::moved(&p, &[53, 55], Vec3::new(-4.0, 0.0, 0.0))
}

/// Both corners 48 / 54 out by 6.
fn puffed(n: &[Vec3; 68]) -> [Vec3; 68] {
    let p = face::moved(n, &[48], Vec3::new(-6.0, 0.0, 0.0));
    face::moved(&p, &[54], Vec3::new(6.0, 0.0, 0.0))
}

/// The lips 16 apart, the chin and jaw line dropping 16 / [`LIP_GAP_PER_CHIN`] as the bundled
/// avatar's JawOpen does (our pucker rule discounts an opening beyond that as a funnel's).
fn avatar_jaw_open(n: &[Vec3; 68]) -> [Vec3; 68] {
    let jaw = face::jaw_open(n, 16.0 / LIP_GAP_PER_CHIN);
    face::moved(&jaw, &[55, 56, 57, 58, 59, 65, 66, 67], Vec3::new(0.0, 16.0 - 16.0 / LIP_GAP_PER_CHIN, 0.0))
}

/// Chin and lower jaw line down by 16, the lips not parting (they stretch with it).
fn lips_together(n: &[Vec3; 68]) -> [Vec3; 68] {
    let mut p = *n;
    for (i, q) in p.iter_mut().enumerate().take(13).skip(4) {
        q.y += 16.0 * (1.0 - ((i as f32 - 8.0) / 5.0).abs());
    }
    p
}

/// The chin and the lower face sideways by `dx`, the mouth following it.
fn jaw_sideways(dx: f32) -> [Vec3; 68] {
    let jaw = moved(&[6, 7, 8, 9, 10, 55, 56, 57, 58, 59, 65, 66, 67], dx, 0.0);
    face::moved(&jaw, &[48, 54, 60, 64], Vec3::new(dx / 2.0, 0.0, 0.0))
}

/// Corners in by 4 each and the lips apart by 8: a round opening.
fn funnel(n: &[Vec3; 68]) -> [Vec3; 68] {
    let p = face::moved(n, &[48, 60], Vec3::new(4.0, 0.0, 0.0));
    let p = face::moved(&p, &[54, 64], Vec3::new(-4.0, 0.0, 0.0));
    let p = face::moved(&p, &[61, 62, 63, 50, 51, 52], Vec3::new(0.0, -4.0, 0.0));
    face::moved(&p, &[65, 66, 67, 56, 57, 58], Vec3::new(0.0, 4.0, 0.0))
}

#[test]
fn every_rule_output_responds_to_its_own_landmarks_on_its_own_side() {
    let cases = cases();
    let mut covered: Vec<B> = cases.iter().map(|c| c.0).collect();
    covered.sort_by_key(|b| b.index());
    let mut all = ALL_RULES.to_vec();
    all.sort_by_key(|b| b.index());
    assert_eq!(covered, all, "one case per rule output");
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|(shape, points, at_least, zero)| check(&map(points).weights, *shape, *at_least, zero))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn as_written_the_seed_rules_respond_and_our_extensions_stay_zero() {
    let failures: Vec<String> = cases()
        .iter()
        .filter(|c| RULE_OUTPUTS.contains(&c.0))
        .filter_map(|(shape, points, at_least, zero)| {
            let w = map_strict(points).weights;
            // Strict, BrowsU_C and LipsPucker are bound (§3.9), the rest of ours held at 0.
            let ours: Vec<B> = EXTENSION_OUTPUTS
                .iter()
                .copied()
                .filter(|b| !matches!(b, B::BrowsUC | B::LipsPucker))
                .collect();
            let zero: Vec<B> =
                zero.iter().copied().filter(|b| !EXTENSION_OUTPUTS.contains(b)).chain(ours).collect();
            check(&w, *shape, *at_least, &zero).map(|e| format!("strict: {e}"))
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Our extension cases read nothing of ours strict.
    for (shape, points, _, _) in cases().iter().filter(|c| !RULE_OUTPUTS.contains(&c.0)) {
        let w = map_strict(points).weights;
        for b in EXTENSION_OUTPUTS.iter().filter(|b| !matches!(b, B::BrowsUC | B::LipsPucker)) {
            assert_eq!(w[*b], 0.0, "strict, the {shape} case reads {b} = {}", w[*b]);
        }
    }
}

#[test]
fn a_pucker_or_a_jaw_opening_alone_is_no_funnel() {
    let n = face::neutral();
    let pucker = face::moved(&n, &[48, 60], Vec3::new(4.0, 0.0, 0.0));
    let pucker = face::moved(&pucker, &[54, 64], Vec3::new(-4.0, 0.0, 0.0));
    let w = map(&pucker).weights;
    assert_eq!(w[B::LipsFunnel], 0.0, "narrowing without opening: {w:?}");
    let w = map(&face::jaw_open(&n, 16.0)).weights;
    assert!(w[B::JawOpen] > 0.3 && w[B::LipsFunnel] == 0.0, "opening without narrowing: {w:?}");
    let w = map(&funnel(&n)).weights;
    assert!(w[B::LipsFunnel] > 0.3 && w[B::LipsPucker] == 0.0, "our pucker rule on a funnel: {w:?}");
    let w = map_strict(&funnel(&n)).weights;
    assert!(w[B::LipsFunnel] > 0.3 && w[B::LipsPucker] == w[B::LipsFunnel] / 2.0, "strict: {w:?}");
}

#[test]
fn opening_the_jaw_leaves_the_pitch_alone() {
    // Eq. 14 subtracts the mouth opening from the face length, so the chin dropping with the jaw
    // does not read as the head tipping up (without it: −6° at this opening).
    for amount in [8.0, 16.0, 24.0] {
        let seed = Seed::new(&Profile::default(), &face::calibration(), &Smoothing::None).unwrap();
        let lm = face::project(&face::jaw_open(&face::neutral(), amount), 0.0, 0.0, 0.0);
        let out = seed.map_features(&measure(&lm));
        assert!(out.weights[B::JawOpen] > 0.0);
        assert!(out.pose.pitch.abs() < 0.5, "jaw open {amount}: pitch {}", out.pose.pitch);
    }
}
