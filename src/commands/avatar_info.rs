//! `yanimoji avatar info PATH [--json]`: what an avatar holds, and the observability table.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{json, Value};

use anyhow::Context;

use super::Outcome;
use yanimoji::avatar::observability::{observability, Observability, ObservabilityClass};
use yanimoji::avatar::{self, Avatar, MorphWeights};
use yanimoji::detect::{self, LandmarkDetector};
use yanimoji::face::Generator;
use yanimoji::report::detected::{
    detected_observability, neutral_sweep, DetectedRow, DetectorRig, NeutralSweep, GROUPS, SWEEP_PITCHES,
    SWEEP_YAWS,
};

/// How `avatar info` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InfoFormat {
    /// For people.
    Text,
    /// One JSON document.
    Json,
}

/// Loads `path` and prints its description, as text or JSON. With `detector` (`Some(model flag)`),
/// adds the detector's observability table.
pub fn run(path: &Path, format: InfoFormat, detector: Option<Option<&Path>>) -> anyhow::Result<Outcome> {
    let avatar = avatar::load(path)?;
    let table = observability(&avatar);
    let detected = match detector {
        None => None,
        Some(model) => Some(detected_table(&avatar, model)?),
    };
    let text = if format == InfoFormat::Json {
        let mut value = to_json(&avatar, table.as_ref());
        if let Some((rows, sweep)) = &detected {
            value["detector_observability"] = json!({"legend": legend(), "rows": rows});
            value["detector_neutral_sweep"] = json!(sweep);
        }
        serde_json::to_string_pretty(&value)? + "\n"
    } else {
        let mut text = to_text(&avatar, table.as_ref());
        if let Some((rows, sweep)) = &detected {
            text += &detected_text(rows, table.as_ref());
            text += &sweep_text(sweep);
        }
        text
    };
    print!("{text}");
    Ok(Outcome::Ok)
}

fn detected_table(avatar: &Avatar, model: Option<&Path>) -> anyhow::Result<(Vec<DetectedRow>, NeutralSweep)> {
    let generator = Generator::from_avatar(avatar)
        .with_context(|| format!("--detector: {} has no landmark anchors", avatar.source().display()))?;
    let detector = LandmarkDetector::new(detect::load_predictor(&detect::locate_model(model)?)?, 1)
        .with_box_jitter(detect::BoxJitter::STABLE);
    let rig = DetectorRig::new(avatar, &generator, &detector);
    let no_face =
        || format!("--detector: no face found on the neutral render of {}", avatar.source().display());
    let rows = detected_observability(&rig).with_context(no_face)?;
    let sweep = neutral_sweep(&rig, yanimoji::face::Contour::Outline).with_context(no_face)?;
    Ok((rows, sweep))
}

fn sweep_text(sweep: &NeutralSweep) -> String {
    let mut out = format!(
        "detector on the neutral face: detected points against the anchors, mean distance in IOD over \
         {} poses (yaw {:?}°, pitch {:?}°; {} without a face)\n",
        sweep.poses, SWEEP_YAWS, SWEEP_PITCHES, sweep.missed
    );
    let _ = writeln!(out, "  jaw line 0-16  {:.4}", sweep.jaw_iod);
    let _ = writeln!(out, "  points 17-67   {:.4}", sweep.inner_iod);
    for ((name, range), iod) in GROUPS.iter().zip(&sweep.groups.mean_iod) {
        let _ = writeln!(out, "  {name:<6} {:>2}-{:<2}  {iod:.4}", range.start, range.end - 1);
    }
    let points: Vec<String> =
        sweep.point_iod.iter().enumerate().map(|(i, v)| format!("{i}:{v:.3}")).collect();
    for chunk in points.chunks(12) {
        let _ = writeln!(out, "  {}", chunk.join(" "));
    }
    out
}

fn detected_text(rows: &[DetectedRow], anchors: Option<&Observability>) -> String {
    let mut out = String::from(
        "detector observability: detected-point displacement at weight 1 (frontal render, dlib), \
         in the detected neutral's IOD, beside the anchors'\n",
    );
    let _ = writeln!(out, "  {}", legend());
    let _ = writeln!(out, "  det  max/IOD  rms/IOD  anchors  max/IOD  shape");
    let mut rows: Vec<&DetectedRow> = rows.iter().collect();
    rows.sort_by(|a, b| b.max_iod.unwrap_or(-1.0).total_cmp(&a.max_iod.unwrap_or(-1.0)));
    for r in rows {
        let anchor = anchors.and_then(|t| t.rows.iter().find(|a| a.blendshape == Some(r.blendshape)));
        let value = |v: Option<f32>| v.map_or_else(|| "no face".to_owned(), |v| format!("{v:.4}"));
        let _ = writeln!(
            out,
            "  {:<3}  {:>7}  {:>7}  {:<7}  {:>7}  {}",
            r.class.letter(),
            value(r.max_iod),
            value(r.rms_iod),
            anchor.map_or('-', |a| a.class.letter()),
            value(anchor.map(|a| a.max_iod)),
            r.blendshape.seed_name()
        );
    }
    out
}

fn legend() -> String {
    let parts: Vec<String> =
        ObservabilityClass::THRESHOLDS.iter().map(|(class, t)| format!("{} ≥ {t}", class.letter())).collect();
    format!("class by max displacement per IOD: {}, U below", parts.join(", "))
}

fn to_json(avatar: &Avatar, table: Option<&Observability>) -> Value {
    let meshes: Vec<Value> = avatar
        .mesh_instances()
        .iter()
        .map(|m| {
            json!({"mesh": m.mesh, "node": m.node, "name": m.name, "primitives": m.primitives,
                   "triangles": m.triangles, "vertices": m.vertices})
        })
        .collect();
    let targets: Vec<Value> = avatar
        .morph_targets()
        .iter()
        .map(|t| {
            json!({"mesh": t.mesh, "index": t.index, "name": t.name,
                   "blendshape": t.blendshape.map(|b| b.seed_name())})
        })
        .collect();
    let table = table.map(|table| {
        let rows: Vec<Value> = table
            .rows
            .iter()
            .map(|r| {
                json!({"label": r.label, "blendshape": r.blendshape.map(|b| b.seed_name()),
                       "target_index": r.target_index, "max_iod": r.max_iod, "rms_iod": r.rms_iod,
                       "class": r.class.letter().to_string()})
            })
            .collect();
        let missing: Vec<&str> = table.missing.iter().map(|b| b.seed_name()).collect();
        json!({"interocular_distance_m": table.interocular_distance_m, "legend": legend(),
               "rows": rows, "missing": missing})
    });
    json!({
        "path": avatar.source().display().to_string(),
        "meshes": meshes,
        "triangles": avatar.topology().triangles.len(),
        "vertices": avatar.vertex_count(),
        "materials": avatar.materials().len(),
        "textures": avatar.textures().len(),
        "cameras": avatar.cameras().iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
        "morph_targets": targets,
        "landmark_anchors": avatar.landmark_anchors().map_or(0, |a| a.len()),
        "head_pivot": avatar.head_pivot().map(|p| p.to_array()),
        "bounds": avatar.morph(&MorphWeights::default()).bounds().map(|(lo, hi)| [lo.to_array(), hi.to_array()]),
        "observability": table,
    })
}

fn to_text(avatar: &Avatar, table: Option<&Observability>) -> String {
    let mut out = String::new();
    let instances = avatar.mesh_instances();
    let _ = writeln!(out, "avatar: {}", avatar.source().display());
    let _ = writeln!(
        out,
        "meshes: {} placed, {} triangles, {} vertices, {} materials, {} textures, {} cameras",
        instances.len(),
        avatar.topology().triangles.len(),
        avatar.vertex_count(),
        avatar.materials().len(),
        avatar.textures().len(),
        avatar.cameras().len()
    );
    if let Some((lo, hi)) = avatar.morph(&MorphWeights::default()).bounds() {
        let _ = writeln!(out, "bounds at neutral weights: {:.4?} .. {:.4?} m", lo.to_array(), hi.to_array());
    }
    for m in instances {
        let _ = writeln!(
            out,
            "  mesh {} {:?} (node {}): {} primitives, {} triangles, {} vertices",
            m.mesh, m.name, m.node, m.primitives, m.triangles, m.vertices
        );
    }
    let targets = avatar.morph_targets();
    let mapped = targets.iter().filter(|t| t.blendshape.is_some()).count();
    let _ = writeln!(out, "morph targets: {} ({mapped} mapped to blendshapes)", targets.len());
    for t in targets {
        let shape = t.blendshape.map_or("(unmapped, by index)", |b| b.seed_name());
        let _ = writeln!(out, "  mesh {} #{:<3} {:<24} → {shape}", t.mesh, t.index, t.name);
    }
    match (avatar.landmark_anchors(), avatar.head_pivot()) {
        (Some(_), Some(p)) => {
            let _ = writeln!(out, "landmark anchors: 68, head pivot [{:.4}, {:.4}, {:.4}]", p.x, p.y, p.z);
        }
        (Some(_), None) => {
            let _ = writeln!(out, "landmark anchors: 68, no head pivot");
        }
        (None, _) => {
            let _ = writeln!(out, "landmark anchors: none (no observability table)");
        }
    }
    if let Some(table) = table {
        let _ = writeln!(
            out,
            "observability: anchor displacement at weight 1, in interocular distances (IOD = {:.4} m)",
            table.interocular_distance_m
        );
        let _ = writeln!(out, "  {}", legend());
        let _ = writeln!(out, "  class  max/IOD  rms/IOD  shape");
        for r in &table.rows {
            let _ = writeln!(
                out,
                "  {:<5}  {:>7.4}  {:>7.4}  {}",
                r.class.letter(),
                r.max_iod,
                r.rms_iod,
                r.label
            );
        }
        if !table.missing.is_empty() {
            let names: Vec<&str> = table.missing.iter().map(|b| b.seed_name()).collect();
            let _ = writeln!(out, "  no target for: {}", names.join(", "));
        }
    }
    out
}
