//! The bundled avatar through the loader: its size and targets, and the fast anchor path agreeing
//! with the full morph on real data.

use std::path::Path;

use yanimoji::avatar::{self, MorphWeights};
use yanimoji::{Blendshape, Weights};

#[test]
fn the_bundled_avatar_loads_and_its_anchors_follow_the_full_morph() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("avatars/yanimoji-head.glb");
    let avatar = avatar::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(avatar.topology().triangles.len() >= 10_000);
    let targets = avatar.morph_targets();
    assert_eq!(targets.len(), 51);
    for (target, shape) in targets.iter().zip(Blendshape::ALL) {
        assert_eq!(target.blendshape, Some(shape), "{}", target.name);
    }
    let anchors = avatar.landmark_anchors().expect("68 anchors");
    // A spread of weights over every shape, distinct per shape, some negative.
    let weights =
        MorphWeights::from(Weights::from_array(std::array::from_fn(|i| ((i * 37) % 11) as f32 / 10.0 - 0.2)));
    let posed = avatar.morph(&weights);
    let fast = avatar.morph_anchors(&weights).unwrap();
    for (j, (anchor, p)) in anchors.iter().zip(fast).enumerate() {
        let [a, b, c] =
            avatar.topology().triangles[anchor.triangle as usize].map(|v| posed.positions[v as usize]);
        let slow = anchor.barycentric.x * a + anchor.barycentric.y * b + anchor.barycentric.z * c;
        assert!((slow - p).length() < 1e-6, "anchor {j}: {p} vs {slow}");
    }
    assert!(posed.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4), "unit normals");
}
