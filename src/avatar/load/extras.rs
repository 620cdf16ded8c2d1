//! The mesh `extras` yanimoji reads: `targetNames` (morph target names), and on the face mesh
//! `landmarks` (68 surface anchors) and `headPivot` (the neck pivot, model space).

use glam::Vec3;
use serde_json::Value;

/// Tolerance on a barycentric triple's sum: files store them as decimal JSON.
const BARYCENTRIC_SUM_TOLERANCE: f32 = 1e-3;

/// What a mesh's extras say.
pub(super) struct MeshExtras {
    pub target_names: Option<Vec<String>>,
    pub face: Option<FaceExtras>,
}

/// A face mesh's anchors and pivot, as stored (before flattening).
pub(super) struct FaceExtras {
    /// `(primitive, triangle within it, barycentric)` × 68.
    pub anchors: Option<Vec<(usize, usize, Vec3)>>,
    pub head_pivot: Option<Vec3>,
}

/// Parses the raw extras JSON (absent extras are fine).
pub(super) fn parse(raw: &gltf::json::Extras) -> Result<MeshExtras, String> {
    let Some(raw) = raw else { return Ok(MeshExtras { target_names: None, face: None }) };
    let value: Value = crate::input::json::parse(raw.get()).map_err(|e| format!("not JSON: {e}"))?;
    let target_names = match value.get("targetNames") {
        None => None,
        Some(Value::Array(names)) => Some(
            names
                .iter()
                .enumerate()
                .map(|(i, n)| {
                    n.as_str().map(str::to_owned).ok_or_else(|| format!("targetNames[{i}] is not a string"))
                })
                .collect::<Result<_, _>>()?,
        ),
        Some(_) => return Err("targetNames is not an array".into()),
    };
    let anchors = value.get("landmarks").map(parse_anchors).transpose()?;
    let head_pivot = value.get("headPivot").map(parse_pivot).transpose()?;
    let face = (anchors.is_some() || head_pivot.is_some()).then_some(FaceExtras { anchors, head_pivot });
    Ok(MeshExtras { target_names, face })
}

fn finite_triple(value: &Value) -> Option<Vec3> {
    let items = value.as_array().filter(|a| a.len() == 3)?;
    let v: Vec<f32> = items.iter().map(crate::input::number::json_f32).collect::<Option<_>>()?;
    let v = Vec3::new(v[0], v[1], v[2]);
    v.is_finite().then_some(v)
}

fn parse_pivot(value: &Value) -> Result<Vec3, String> {
    finite_triple(value).ok_or_else(|| format!("headPivot {value} is not three finite numbers"))
}

fn parse_anchors(value: &Value) -> Result<Vec<(usize, usize, Vec3)>, String> {
    let items = value.as_array().ok_or("landmarks is not an array")?;
    if items.len() != 68 {
        return Err(format!("landmarks has {} entries, expected 68", items.len()));
    }
    let index = |item: &Value, key: &str, i: usize| {
        item.get(key)
            .and_then(Value::as_u64)
            .map(|v| v as usize)
            .ok_or_else(|| format!("landmarks[{i}].{key} is missing or not a non-negative integer"))
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let primitive = index(item, "primitive", i)?;
            let triangle = index(item, "triangle", i)?;
            let raw = item.get("barycentric").unwrap_or(&Value::Null);
            let barycentric = finite_triple(raw)
                .ok_or_else(|| format!("landmarks[{i}].barycentric {raw} is not three finite numbers"))?;
            let sum = barycentric.x + barycentric.y + barycentric.z;
            if (sum - 1.0).abs() > BARYCENTRIC_SUM_TOLERANCE {
                return Err(format!("landmarks[{i}].barycentric sums to {sum}, expected 1"));
            }
            Ok((primitive, triangle, barycentric))
        })
        .collect()
}

impl FaceExtras {
    /// Checks the anchors' primitive and triangle indices against the mesh just read, given as
    /// the triangle count of each primitive.
    pub(super) fn check(self, triangle_counts: &[usize]) -> Result<Self, String> {
        for (i, &(primitive, triangle, _)) in self.anchors.iter().flatten().enumerate() {
            let Some(&triangles) = triangle_counts.get(primitive) else {
                return Err(format!(
                    "landmarks[{i}].primitive {primitive} is out of range (the mesh has {} primitives)",
                    triangle_counts.len()
                ));
            };
            if triangle >= triangles {
                return Err(format!(
                    "landmarks[{i}].triangle {triangle} is out of range (primitive {primitive} has {triangles} triangles)"
                ));
            }
        }
        Ok(self)
    }
}
