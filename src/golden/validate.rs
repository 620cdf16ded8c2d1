//! Checks a golden case before anything renders, so the manifest cannot defeat the gate: names
//! safe as file names, finite non-negative tolerances with a stated reason, at least one sample,
//! finite weights within [0, 1] and angles within ±180°, and images within the size caps.

use crate::avatar::MorphWeights;
use crate::blendshape::{Blendshape, WeightsError};
use crate::compare::Tolerance;

use super::error::CaseError;

use super::case::{Case, CaseKind, OutputKind};

/// Longest side of any image a case renders (a render, a sheet tile), in pixels.
pub const MAX_SIDE_PX: u32 = 8192;
/// Most pixels a case may produce in one image (a render, or a whole sheet): 16 Mi, 64 MiB as
/// 8-bit RGBA and about 1 GiB as the film's f32 layers.
pub const MAX_PIXELS: u64 = 1 << 24;
/// Most samples per pixel.
pub const MAX_SPP: u32 = 4096;
/// Most round-trip samples in a round-trip sheet (three tiles each).
pub const MAX_ROUNDTRIP_SAMPLES: u32 = 64;
pub use super::case::MAX_NAME_CHARS;

/// A case's weights: the preset's (if any) with its `weights` list (`NAME=VALUE` or
/// `INDEX=VALUE` items) set over them, every value a finite number in [0, 1].
///
/// # Errors
/// An item that is not `NAME=VALUE`, an unknown name, or a value that is not finite or out of
/// range; the message quotes the list.
pub fn weights(case: &Case) -> Result<MorphWeights, CaseError> {
    let base = case.preset.map(|p| MorphWeights::from(p.weights())).unwrap_or_default();
    let list = case.weights.as_deref().unwrap_or("");
    let quoted = |e: WeightsError| CaseError::Field {
        case: case.name.clone(),
        problem: format!("weights = {list:?}: {e}"),
    };
    let weights = base.overlaid(list).map_err(quoted)?;
    weights.check_unit_range().map_err(quoted)?;
    Ok(weights)
}

fn name(case: &Case) -> Result<(), CaseError> {
    let n = &case.name;
    if n.is_empty() {
        return Err(CaseError::EmptyName);
    }
    if n.chars().count() > MAX_NAME_CHARS
        || !n.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
    {
        return Err(CaseError::BadName(n.clone()));
    }
    Ok(())
}

fn tolerance(t: &Tolerance) -> Result<(), String> {
    let fields = [
        ("max_channel_diff", f64::from(t.max_channel_diff)),
        ("max_failing_fraction", t.max_failing_fraction),
        ("hard_cap", f64::from(t.hard_cap)),
        ("max_mean_diff", t.max_mean_diff),
    ];
    let flip = t.flip_mean.map(|f| ("flip_mean", f64::from(f)));
    for (field, value) in fields.into_iter().chain(flip) {
        if !(value.is_finite() && value >= 0.0) {
            return Err(format!("tolerance {field} = {value}: must be a finite number ≥ 0"));
        }
    }
    if t.max_failing_fraction > 1.0 {
        return Err(format!(
            "tolerance max_failing_fraction = {}: must be at most 1",
            t.max_failing_fraction
        ));
    }
    Ok(())
}

/// The pixels of the one image `case` produces.
fn pixels(case: &Case) -> u64 {
    let tile = u64::from(case.size[0]) * u64::from(case.size[1]);
    let tiles = match case.kind {
        CaseKind::Render | CaseKind::RenderCommand => 1,
        CaseKind::Sheet => Blendshape::COUNT as u64,
        CaseKind::RoundtripSheet => 3 * u64::from(case.count.unwrap_or(3)),
    };
    tile.saturating_mul(tiles)
}

/// Checks everything about `case` that can be checked without rendering.
///
/// # Errors
/// The first problem found, naming the field.
pub fn case(case: &Case) -> Result<(), CaseError> {
    name(case)?;
    let at = |problem: String| CaseError::Field { case: case.name.clone(), problem };
    if let Some(t) = &case.tolerance {
        if t.reason.trim().is_empty() {
            return Err(at("a tolerance override needs a non-empty `reason`".into()));
        }
        tolerance(&t.tolerance).map_err(at)?;
    }
    if !(1..=MAX_SPP).contains(&case.spp) {
        return Err(at(format!("spp = {}: must be 1 to {MAX_SPP}", case.spp)));
    }
    for (field, angle) in [("yaw", case.yaw), ("pitch", case.pitch), ("roll", case.roll)] {
        if !(angle.is_finite() && angle.abs() <= 180.0) {
            return Err(at(format!("{field} = {angle}: must be a finite angle within ±180°")));
        }
    }
    weights(case)?;
    let [w, h] = case.size;
    if !(1..=MAX_SIDE_PX).contains(&w) || !(1..=MAX_SIDE_PX).contains(&h) {
        return Err(at(format!("size = [{w}, {h}]: each side must be 1 to {MAX_SIDE_PX} pixels")));
    }
    if pixels(case) > MAX_PIXELS {
        return Err(at(format!(
            "size = [{w}, {h}] makes {} pixels, over the cap of {MAX_PIXELS}",
            pixels(case)
        )));
    }
    match (case.kind, case.count) {
        (CaseKind::Sheet, Some(c)) if !(1..=Blendshape::COUNT as u32).contains(&c) => {
            return Err(at(format!("count = {c}: a sheet has 1 to {} columns", Blendshape::COUNT)));
        }
        (CaseKind::RoundtripSheet, Some(c)) if !(1..=MAX_ROUNDTRIP_SAMPLES).contains(&c) => {
            return Err(at(format!(
                "count = {c}: a round-trip sheet has 1 to {MAX_ROUNDTRIP_SAMPLES} samples"
            )));
        }
        _ => {}
    }
    let frame = matches!(case.kind, CaseKind::Render | CaseKind::RenderCommand);
    if !frame && case.output != OutputKind::Png {
        return Err(at("sheets are PNG cases".into()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::manifest::Manifest;

    /// The problem a one-case manifest with the extra TOML `lines` is refused for.
    fn refused(lines: &str) -> String {
        let text = format!("[[case]]\nname = \"a\"\n{lines}\n");
        let manifest: Manifest = toml::from_str(&text).unwrap();
        super::case(&manifest.cases[0]).unwrap_err().to_string()
    }

    #[test]
    fn tolerances_must_be_finite_non_negative_and_explained() {
        assert!(refused("tolerance = { max_failing_fraction = nan, reason = \"x\" }")
            .contains("max_failing_fraction"));
        assert!(refused("tolerance = { hard_cap = -1.0, reason = \"x\" }").contains("hard_cap"));
        assert!(refused("tolerance = { max_mean_diff = inf, reason = \"x\" }").contains("max_mean_diff"));
        assert!(refused("tolerance = { flip_mean = nan, reason = \"x\" }").contains("flip_mean"));
        assert!(refused("tolerance = { max_failing_fraction = 2.0, reason = \"x\" }").contains("at most 1"));
        assert!(refused("tolerance = { hard_cap = 3.0, reason = \"\" }").contains("reason"));
        assert!(refused("tolerance = { hard_cap = 3.0, reason = \"   \" }").contains("reason"));
    }

    #[test]
    fn spp_weights_angles_and_sizes_are_checked() {
        assert!(refused("spp = 0").contains("spp = 0"));
        assert!(refused("weights = \"JawOpen=NaN\"").contains("JawOpen=NaN"));
        assert!(refused("weights = \"JawOpen=1e39\"").contains("finite"));
        assert!(refused("weights = \"JawOpen=1.5\"").contains("outside"));
        assert!(refused("weights = \"0=-0.5\"").contains("outside"));
        assert!(refused("yaw = nan").contains("yaw"));
        assert!(refused("roll = 1e39").contains("roll"));
        assert!(refused("pitch = 200.0").contains("pitch"));
        assert!(refused("size = [100000, 100000]").contains("8192"));
        assert!(refused("size = [0, 10]").contains("size"));
        assert!(refused("size = [8192, 8192]").contains("cap"));
        assert!(refused("kind = \"sheet\"\nsize = [1024, 1024]").contains("cap"));
        assert!(refused("kind = \"sheet\"\ncount = 0").contains("columns"));
        assert!(refused("kind = \"roundtrip_sheet\"\nsize = [8, 8]\ncount = 1000").contains("samples"));
    }

    #[test]
    fn the_shipped_manifest_passes() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("golden/manifest.toml");
        let manifest = Manifest::read(&path).unwrap();
        assert!(manifest.cases.len() > 10);
    }

    #[test]
    fn names_must_be_plain_file_names() {
        let named = |n: &str| {
            let manifest: Manifest = toml::from_str(&format!("[[case]]\nname = {n:?}\n")).unwrap();
            super::case(&manifest.cases[0]).map_err(|e| e.to_string())
        };
        assert!(named("").unwrap_err().contains("empty"));
        assert!(named("../escape").is_err());
        assert!(named("a/b").is_err());
        assert!(named(".hidden").is_err());
        assert!(named("ok_name-2").is_ok());
    }
}
