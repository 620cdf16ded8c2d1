//! A take as a glTF animation: the avatar's `.glb` with one animation added, morph weights on the
//! node of every mesh with targets and the head pose as rotation and translation of a new pivot
//! node, so any glTF player replays what the mapper recovered.
//!
//! The default scene's root nodes move under two new nodes, `yanimoji head pivot` (translation
//! `pivot + t`, rotation `R`, both animated) and its child `yanimoji head pivot offset`
//! (translation `−pivot`), so a vertex `p` lands at `R (p − pivot) + pivot + t`: exactly
//! [`HeadPose::transform_about`], the renderer's pose. At rest the two cancel and the scene is
//! unchanged. Everything else in the file is kept as it was (the JSON is edited as JSON); the new
//! data is appended to the BIN chunk. Samplers are LINEAR; times are the keyframes' `t` in seconds.

use std::path::Path;

use glam::Vec3;
use serde_json::{json, Value};

use super::load::read_glb;
use super::{glb_bytes, Avatar, LoadError};
use crate::{HeadPose, Weights};

/// One keyframe of a take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyframe {
    /// Time in seconds, ≥ 0, strictly increasing along the take.
    pub t_s: f64,
    /// The 51 weights.
    pub weights: Weights,
    /// The head pose.
    pub pose: HeadPose,
}

/// glTF's FLOAT component type.
const FLOAT: u32 = 5126;

/// The `.glb` at `path` (loaded as `avatar`) with `keys` as its animation named `name`.
///
/// # Errors
/// The file is not a `.glb` whose buffer 0 is its BIN chunk, its default scene's roots are shared
/// with another scene, or the keys are empty, negative or not strictly increasing as `f32` seconds.
pub fn animate(path: &Path, avatar: &Avatar, keys: &[Keyframe], name: &str) -> Result<Vec<u8>, LoadError> {
    build(path, avatar, keys, name).map_err(|problem| LoadError { path: path.to_path_buf(), problem })
}

fn build(path: &Path, avatar: &Avatar, keys: &[Keyframe], name: &str) -> Result<Vec<u8>, String> {
    let times = key_times(keys)?;
    let (json, bin) = read_glb(path)?;
    let mut root: Value = serde_json::from_slice(&json).map_err(|e| format!("JSON chunk: {e}"))?;
    let mut out = Output { bin: buffer_zero(&mut root, bin)?, views: Vec::new(), accessors: Vec::new() };
    let pivot = avatar
        .head_pivot()
        .or_else(|| avatar.morph(&Default::default()).bounds().map(|(lo, hi)| 0.5 * (lo + hi)))
        .unwrap_or(Vec3::ZERO);
    let pivot_node = add_pivot_nodes(&mut root, pivot)?;

    let first_accessor = array_len(&root, "accessors");
    let time_accessor = out.floats(&times, "SCALAR", times.len(), MinMax::Written);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut sampler = |output: usize| {
        samplers.push(json!({"input": first_accessor + time_accessor, "output": first_accessor + output, "interpolation": "LINEAR"}));
        samplers.len() - 1
    };
    let rotations: Vec<f32> = keys.iter().flat_map(|k| k.pose.rotation().to_array()).collect();
    let translations: Vec<f32> = keys.iter().flat_map(|k| (pivot + k.pose.translation).to_array()).collect();
    let r = sampler(out.floats(&rotations, "VEC4", keys.len(), MinMax::Omitted));
    channels.push(json!({"sampler": r, "target": {"node": pivot_node, "path": "rotation"}}));
    let t = sampler(out.floats(&translations, "VEC3", keys.len(), MinMax::Omitted));
    channels.push(json!({"sampler": t, "target": {"node": pivot_node, "path": "translation"}}));

    let mut per_mesh: Vec<(usize, usize)> = Vec::new();
    for instance in avatar.mesh_instances() {
        let mut targets: Vec<_> = avatar.morph_targets().iter().filter(|t| t.mesh == instance.mesh).collect();
        if targets.is_empty() {
            continue;
        }
        targets.sort_by_key(|t| t.index);
        let output = match per_mesh.iter().find(|(mesh, _)| *mesh == instance.mesh) {
            Some(&(_, s)) => s,
            None => {
                let values: Vec<f32> = keys
                    .iter()
                    .flat_map(|k| targets.iter().map(|t| t.blendshape.map_or(0.0, |b| k.weights[b])))
                    .collect();
                let s = sampler(out.floats(&values, "SCALAR", values.len(), MinMax::Omitted));
                per_mesh.push((instance.mesh, s));
                s
            }
        };
        channels.push(json!({"sampler": output, "target": {"node": instance.node, "path": "weights"}}));
    }
    out.commit(&mut root)?;
    push(&mut root, "animations", json!({"name": name, "samplers": samplers, "channels": channels}))?;
    let json = serde_json::to_vec(&root).map_err(|e| e.to_string())?;
    Ok(glb_bytes(&json, &out.bin))
}

/// The keys' times as `f32` seconds, checked.
fn key_times(keys: &[Keyframe]) -> Result<Vec<f32>, String> {
    if keys.is_empty() {
        return Err("the take has no keyframes".into());
    }
    let times: Vec<f32> = keys.iter().map(|k| k.t_s as f32).collect();
    for (i, (&t, k)) in times.iter().zip(keys).enumerate() {
        if !t.is_finite() || t < 0.0 {
            return Err(format!("keyframe {i}: t = {} s (glTF keyframe times are finite and >= 0)", k.t_s));
        }
        if i > 0 && t <= times[i - 1] {
            return Err(format!("keyframe {i}: t = {} s does not increase (as f32 seconds)", k.t_s));
        }
    }
    Ok(times)
}

/// Buffer 0's bytes, trimmed to its `byteLength`; creates the buffer when the file has none.
fn buffer_zero(root: &mut Value, bin: Option<Vec<u8>>) -> Result<Vec<u8>, String> {
    match root.get("buffers").and_then(Value::as_array).and_then(|b| b.first()) {
        None => {
            push(root, "buffers", json!({"byteLength": 0}))?;
            Ok(Vec::new())
        }
        Some(buffer) if buffer.get("uri").is_some() => {
            Err("buffer 0 is an external or data URI; animate needs the data in the .glb's BIN chunk".into())
        }
        Some(buffer) => {
            let length = buffer.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize;
            let mut bin = bin.ok_or("buffer 0 refers to a BIN chunk, and there is none")?;
            bin.truncate(length);
            Ok(bin)
        }
    }
}

/// Puts the default scene's roots under the two pivot nodes; returns the animated one's index.
fn add_pivot_nodes(root: &mut Value, pivot: Vec3) -> Result<usize, String> {
    let scene = root.get("scene").and_then(Value::as_u64).unwrap_or(0) as usize;
    let roots = root
        .pointer(&format!("/scenes/{scene}/nodes"))
        .cloned()
        .ok_or_else(|| format!("scene {scene} has no nodes"))?;
    let listed = |s: &Value| s.get("nodes").and_then(Value::as_array).cloned().unwrap_or_default();
    let scenes = root.get("scenes").and_then(Value::as_array).cloned().unwrap_or_default();
    for (i, other) in scenes.iter().enumerate().filter(|(i, _)| *i != scene) {
        if listed(other).iter().any(|n| roots.as_array().is_some_and(|r| r.contains(n))) {
            return Err(format!("scene {i} shares root nodes with the default scene {scene}"));
        }
    }
    let offset = push(
        root,
        "nodes",
        json!({"name": "yanimoji head pivot offset", "translation": (-pivot).to_array(), "children": roots}),
    )?;
    let animated = push(
        root,
        "nodes",
        json!({"name": "yanimoji head pivot", "translation": pivot.to_array(), "children": [offset]}),
    )?;
    root["scenes"][scene]["nodes"] = json!([animated]);
    Ok(animated)
}

fn array_len(root: &Value, key: &str) -> usize {
    root.get(key).and_then(Value::as_array).map_or(0, Vec::len)
}

/// Appends `item` to the top-level array `key` (created when absent); its index.
fn push(root: &mut Value, key: &str, item: Value) -> Result<usize, String> {
    let object = root.as_object_mut().ok_or("the JSON chunk is not an object")?;
    let array = object
        .entry(key)
        .or_insert_with(|| json!([]))
        .as_array_mut()
        .ok_or(format!("`{key}` is not an array"))?;
    array.push(item);
    Ok(array.len() - 1)
}

/// New buffer views and accessors, numbered from 0 until [`Output::commit`] appends them.
struct Output {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

/// Whether an accessor states its `min`/`max`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MinMax {
    /// Bounds written.
    Written,
    /// No bounds.
    Omitted,
}

impl Output {
    /// An accessor of `values` (`count` elements of `kind`), with min/max when `bounds` says (a
    /// sampler's input needs them). Returns its index among the new accessors.
    fn floats(&mut self, values: &[f32], kind: &str, count: usize, bounds: MinMax) -> usize {
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let offset = self.bin.len();
        self.bin.extend(values.iter().flat_map(|v| v.to_le_bytes()));
        self.views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": values.len() * 4}));
        let mut accessor =
            json!({"bufferView": self.views.len() - 1, "componentType": FLOAT, "count": count, "type": kind});
        if bounds == MinMax::Written {
            let (lo, hi) = values.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            accessor["min"] = json!([lo]);
            accessor["max"] = json!([hi]);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// Appends the views and accessors (renumbered) and sets buffer 0's length.
    fn commit(&mut self, root: &mut Value) -> Result<(), String> {
        let first_view = array_len(root, "bufferViews");
        for view in self.views.drain(..) {
            push(root, "bufferViews", view)?;
        }
        for mut accessor in self.accessors.drain(..) {
            let view = accessor["bufferView"].as_u64().unwrap_or(0) as usize;
            accessor["bufferView"] = json!(first_view + view);
            push(root, "accessors", accessor)?;
        }
        root["buffers"][0]["byteLength"] = json!(self.bin.len());
        Ok(())
    }
}
