//! `yanimoji animate`: the written `.glb` loads with the project's loader (unchanged at rest) and
//! with the `gltf` crate, and its animation, sampled LINEARly at every input time, gives back the
//! input's weights (by target name) and head pose within 1e-6; `synth`'s `truth` works as `map`'s
//! `weights` do; bad input exits 2 naming the line and writes nothing.

mod cli_support;

use cli_support::{ok, run, temp_dir};

use std::path::Path;

use glam::{Quat, Vec3};
use gltf::animation::util::ReadOutputs;
use gltf::animation::Property;
use serde_json::Value;
use yanimoji::avatar::{self, MorphWeights};
use yanimoji::{Blendshape, HeadPose};

/// A LINEAR sample of `values` (`stride` floats a key) at `t`.
fn sample(times: &[f32], values: &[f32], stride: usize, t: f32) -> Vec<f32> {
    let i = times.partition_point(|&k| k <= t).clamp(1, times.len() - 1) - 1;
    let (t0, t1) = (times[i], times[i + 1]);
    let u = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    (0..stride).map(|j| values[i * stride + j] * (1.0 - u) + values[(i + 1) * stride + j] * u).collect()
}

/// The key each channel's property animates: node, sampled times, values and stride.
struct Channel {
    node: usize,
    times: Vec<f32>,
    values: Vec<f32>,
    stride: usize,
}

fn channels(doc: &gltf::Document, buffers: &[gltf::buffer::Data], property: Property) -> Vec<Channel> {
    let animation = doc.animations().next().expect("one animation");
    assert_eq!(doc.animations().count(), 1);
    animation
        .channels()
        .filter(|c| c.target().property() == property)
        .map(|c| {
            assert_eq!(c.sampler().interpolation(), gltf::animation::Interpolation::Linear);
            let reader = c.reader(|b| Some(&buffers[b.index()]));
            let times: Vec<f32> = reader.read_inputs().unwrap().collect();
            let (values, stride): (Vec<f32>, usize) = match reader.read_outputs().unwrap() {
                ReadOutputs::Translations(it) | ReadOutputs::Scales(it) => (it.flatten().collect(), 3),
                ReadOutputs::Rotations(it) => (it.into_f32().flatten().collect(), 4),
                ReadOutputs::MorphTargetWeights(it) => {
                    let v: Vec<f32> = it.into_f32().collect();
                    let stride = v.len() / times.len();
                    (v, stride)
                }
            };
            Channel { node: c.target().node().index(), times, values, stride }
        })
        .collect()
}

/// The input lines' times, weights (`key`) and poses.
fn input(path: &Path, key: &str) -> Vec<(f32, Value, HeadPose)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            (
                v["t"].as_f64().unwrap() as f32,
                v[key].clone(),
                serde_json::from_value(v["pose"].clone()).unwrap(),
            )
        })
        .collect()
}

fn check_take(glb: &Path, lines: &[(f32, Value, HeadPose)]) {
    let bundled = avatar::load(Path::new(avatar::BUNDLED_PATH)).unwrap();
    let ours = avatar::load(glb).expect("the project's loader reads the take");
    assert_eq!(ours.morph_targets(), bundled.morph_targets());
    assert_eq!(ours.head_pivot(), bundled.head_pivot());
    let (a, b) = (ours.morph(&MorphWeights::default()), bundled.morph(&MorphWeights::default()));
    assert_eq!(a.positions, b.positions, "at rest the pivot nodes cancel exactly");
    let pivot = bundled.head_pivot().unwrap();

    let (doc, buffers, _) = gltf::import(glb).expect("the gltf crate reads the take");
    let weights = channels(&doc, &buffers, Property::MorphTargetWeights);
    assert_eq!(weights.len(), 1, "one face mesh node");
    let face = doc.nodes().nth(weights[0].node).unwrap();
    let mesh = face.mesh().expect("the weights channel targets the mesh's node");
    let names: Vec<String> = serde_json::from_str::<Value>(mesh.extras().as_ref().unwrap().get()).unwrap()
        ["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_owned())
        .collect();
    assert_eq!(weights[0].stride, names.len());
    assert_eq!(weights[0].stride, mesh.primitives().next().unwrap().morph_targets().count());
    let rotation = channels(&doc, &buffers, Property::Rotation);
    let translation = channels(&doc, &buffers, Property::Translation);
    assert_eq!((rotation.len(), translation.len()), (1, 1));
    let pivot_node = doc.nodes().nth(rotation[0].node).unwrap();
    assert_eq!(translation[0].node, pivot_node.index());
    assert_eq!(
        doc.default_scene().unwrap().nodes().map(|n| n.index()).collect::<Vec<_>>(),
        [pivot_node.index()]
    );
    let offset = pivot_node.children().next().unwrap();
    assert_eq!(Vec3::from(offset.transform().decomposed().0), -pivot);

    let mut moved = 0;
    let times: Vec<f32> = lines.iter().map(|l| l.0).collect();
    assert_eq!(weights[0].times, times);
    for (k, (t, w, pose)) in lines.iter().enumerate() {
        let got = sample(&weights[0].times, &weights[0].values, weights[0].stride, *t);
        for (name, value) in names.iter().zip(&got) {
            let shape = Blendshape::from_name(name).unwrap();
            let want = w[shape.seed_name()].as_f64().unwrap() as f32;
            assert!((value - want).abs() <= 1e-6, "{name} at t = {t}: {value} vs {want}");
            moved += usize::from(want > 0.05);
        }
        let q = sample(&rotation[0].times, &rotation[0].values, 4, *t);
        let (q, want) = (Quat::from_array([q[0], q[1], q[2], q[3]]), pose.rotation());
        assert!(q.dot(want).abs() >= 1.0 - 1e-6, "rotation at t = {t}: {q} vs {want}");
        let p = sample(&translation[0].times, &translation[0].values, 3, *t);
        assert!((Vec3::from_slice(&p) - (pivot + pose.translation)).abs().max_element() <= 1e-6);
        // Between keys the weights are the linear blend of their neighbours.
        if let Some((t1, w1, _)) = lines.get(k + 1) {
            let mid = sample(&weights[0].times, &weights[0].values, weights[0].stride, 0.5 * (t + t1));
            let jaw =
                names.iter().position(|n| Blendshape::from_name(n) == Some(Blendshape::JawOpen)).unwrap();
            let blend = 0.5 * (w["JawOpen"].as_f64().unwrap() + w1["JawOpen"].as_f64().unwrap()) as f32;
            assert!((mid[jaw] - blend).abs() <= 1e-5, "midpoint after t = {t}");
        }
    }
    assert!(moved > 10, "the take moves the face ({moved})");
    assert!(lines.iter().any(|l| l.2.yaw.abs() > 1.0), "and the head");
}

#[test]
fn a_mapped_take_and_a_synth_sequence_replay_their_weights_and_poses() {
    let dir = temp_dir("take");
    let (seq, weights) = (dir.path().join("seq.jsonl"), dir.path().join("w.jsonl"));
    ok(&run(&["synth", "--frames", "45", "--fps", "30", "--seed", "5", "--out", seq.to_str().unwrap()]));
    ok(&run(&["map", "--in", seq.to_str().unwrap(), "--out", weights.to_str().unwrap()]));
    let (mapped, truth) = (dir.path().join("mapped.glb"), dir.path().join("truth.glb"));
    ok(&run(&["animate", "--in", weights.to_str().unwrap(), "--out", mapped.to_str().unwrap()]));
    ok(&run(&["animate", "--in", seq.to_str().unwrap(), "--out", truth.to_str().unwrap()]));
    check_take(&mapped, &input(&weights, "weights"));
    check_take(&truth, &input(&seq, "truth"));
    let again = dir.path().join("again.glb");
    ok(&run(&["animate", "--in", weights.to_str().unwrap(), "--out", again.to_str().unwrap()]));
    assert_eq!(std::fs::read(&mapped).unwrap(), std::fs::read(&again).unwrap(), "deterministic");
}

#[test]
fn bad_keyframes_exit_2_naming_the_line_and_write_nothing() {
    let dir = temp_dir("bad");
    let out = dir.path().join("take.glb");
    for (text, expect) in [
        ("{\"t\":0.5,\"weights\":{}}\n{\"t\":0.25,\"weights\":{}}\n", ":2: t = 0.25 does not increase"),
        ("{\"t\":-1,\"weights\":{}}\n", ":1: t = -1"),
        ("{\"t\":0,\"pose\":{\"yaw\":1,\"pitch\":0,\"roll\":0}}\n", ":1: the line has neither"),
        ("{\"t\":0,\"weights\":{\"Nope\":1}}\n", "Nope"),
    ] {
        let input = dir.path().join("in.jsonl");
        std::fs::write(&input, text).unwrap();
        let result = run(&["animate", "--in", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{err}");
        assert!(err.contains(expect), "expected `{expect}` in {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists());
    }
}
