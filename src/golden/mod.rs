//! Golden-image regression tests: render every case of `golden/manifest.toml`, compare it with its
//! blessed image, write the artifacts a person reviews, and bless new goldens on request.

mod case;
pub mod cases;
pub mod error;
pub mod manifest;
mod report;
pub mod validate;

pub use error::{CaseError, GoldenError};
pub use manifest::{Case, CaseKind, Manifest, OutputKind};

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::compare::{self, Comparison, Raster, Verdict};
use crate::output::atomic;

/// Renders a case's image into the given file (its extension says PNG or EXR).
pub type Producer<'a> = dyn Fn(&Case, &Path) -> Result<(), GoldenError> + Sync + 'a;

/// The result of checking one case.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    /// The case name.
    pub name: String,
    /// `identical`, `within_tolerance`, `different`, or absent when the case errored.
    pub verdict: Option<Verdict>,
    /// The measurements, when both images existed.
    pub comparison: Option<Comparison>,
    /// Why the case could not be compared (render failure, missing golden, unreadable file).
    pub error: Option<String>,
    /// Where the artifacts are.
    pub artifacts: PathBuf,
}

impl CaseResult {
    /// Passed: identical or within tolerance.
    #[must_use]
    pub fn passed(&self) -> bool {
        matches!(self.verdict, Some(Verdict::Identical | Verdict::WithinTolerance))
    }
}

/// A whole check run.
#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    /// One entry per case checked.
    pub cases: Vec<CaseResult>,
    /// Golden files that no case references.
    pub unreferenced: Vec<PathBuf>,
}

impl CheckReport {
    /// 0 when every case passed, 1 when some differ, 2 when some could not be checked.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        if self.cases.iter().any(|c| c.error.is_some()) {
            2
        } else if self.cases.iter().all(CaseResult::passed) {
            0
        } else {
            1
        }
    }
}

/// Checks one case: render into `out_dir/<case>/actual.<ext>`, compare with the golden, and write
/// `expected.png`, `diff.png` (heat map) and `strip.png` (expected | mask | actual) beside it.
#[must_use]
pub fn check_case(case: &Case, golden_dir: &Path, out_dir: &Path, produce: &Producer<'_>) -> CaseResult {
    let artifacts = out_dir.join(&case.name);
    let failed = |error: String| CaseResult {
        name: case.name.clone(),
        verdict: None,
        comparison: None,
        error: Some(error),
        artifacts: artifacts.clone(),
    };
    if let Err(e) = std::fs::create_dir_all(&artifacts) {
        return failed(format!("{}: {e}", artifacts.display()));
    }
    let ext = case.output.extension();
    let actual_path = artifacts.join(format!("actual.{ext}"));
    if let Err(e) = produce(case, &actual_path) {
        return failed(format!("rendering failed: {e}"));
    }
    let golden_path = case.golden_path(golden_dir);
    if !golden_path.exists() {
        return failed(format!(
            "golden {} is missing (bless it after checking the image by eye)",
            golden_path.display()
        ));
    }
    let (expected, actual) = match (Raster::read(&golden_path), Raster::read(&actual_path)) {
        (Ok(e), Ok(a)) => (e, a),
        (Err(e), _) | (_, Err(e)) => return failed(e.to_string()),
    };
    let tolerance = case.tolerance();
    let comparison = compare::compare(&expected, &actual, &tolerance);
    if let Err(e) = write_visuals(&artifacts, &expected, &actual, tolerance.max_channel_diff) {
        return failed(e.to_string());
    }
    CaseResult {
        name: case.name.clone(),
        verdict: Some(comparison.verdict()),
        comparison: Some(comparison),
        error: None,
        artifacts,
    }
}

fn write_visuals(
    dir: &Path,
    expected: &Raster,
    actual: &Raster,
    max_channel_diff: f32,
) -> Result<(), GoldenError> {
    let png = |name: &str, w: usize, h: usize, rgba: &[u8]| -> Result<(), GoldenError> {
        let bytes = encode_png(w as u32, h as u32, rgba)?;
        Ok(atomic::write(&dir.join(name), &bytes)?)
    };
    png("expected.png", expected.width, expected.height, &expected.to_display_rgba8())?;
    png("actual_view.png", actual.width, actual.height, &actual.to_display_rgba8())?;
    if (expected.width, expected.height) == (actual.width, actual.height) {
        png(
            "diff.png",
            expected.width,
            expected.height,
            &compare::difference_heat_map(expected, actual, 32.0),
        )?;
        let (w, h, strip) = compare::expected_mask_actual_strip(expected, actual, max_channel_diff);
        png("strip.png", w, h, &strip)?;
    }
    Ok(())
}

/// Encodes 8-bit RGBA pixels as PNG bytes.
///
/// # Errors
/// The pixel buffer does not match the size.
pub fn encode_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, GoldenError> {
    let image = image::RgbaImage::from_raw(width, height, rgba.to_vec())
        .ok_or_else(|| GoldenError::Png("pixel buffer does not match the size".into()))?;
    let mut bytes = Vec::new();
    image
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| GoldenError::Png(e.to_string()))?;
    Ok(bytes)
}

/// The same pixels re-encoded with the strongest PNG compression: goldens compare by decoded
/// pixels, so only their size changes (the repository keeps them small).
fn recompress_png(bytes: &[u8]) -> Result<Vec<u8>, GoldenError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let png = |e: image::ImageError| GoldenError::Png(e.to_string());
    let decoded = image::load_from_memory_with_format(bytes, image::ImageFormat::Png).map_err(png)?;
    let mut out = Vec::new();
    let encoder = PngEncoder::new_with_quality(&mut out, CompressionType::Best, FilterType::Adaptive);
    decoded.write_with_encoder(encoder).map_err(png)?;
    Ok(out)
}

/// Checks `cases`, then writes `results.json` and `report.html` into `out_dir`.
///
/// # Errors
/// The output directory cannot be written.
pub fn check(
    manifest: &Manifest,
    cases: &[&Case],
    golden_dir: &Path,
    out_dir: &Path,
    produce: &Producer<'_>,
) -> Result<CheckReport, GoldenError> {
    std::fs::create_dir_all(out_dir).map_err(GoldenError::io(out_dir))?;
    let results = cases.iter().map(|case| check_case(case, golden_dir, out_dir, produce)).collect();
    let report = CheckReport { cases: results, unreferenced: manifest.unreferenced(golden_dir) };
    let json = serde_json::to_vec_pretty(&report)?;
    atomic::write(&out_dir.join("results.json"), &json)?;
    let html = report::html(&report);
    atomic::write(&out_dir.join("report.html"), html.as_bytes())?;
    Ok(report)
}

/// What blessing one case did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Blessed {
    /// A golden that did not exist was written.
    Created(PathBuf),
    /// A golden whose pixels changed was rewritten.
    Updated(PathBuf),
    /// The render matched the golden exactly; nothing written.
    Unchanged(PathBuf),
}

/// Renders `cases` and writes their goldens. Refused when the environment variable `CI` is set.
///
/// # Errors
/// Under CI, or when a render or a write fails.
pub fn bless(
    cases: &[&Case],
    golden_dir: &Path,
    scratch_dir: &Path,
    produce: &Producer<'_>,
) -> Result<Vec<Blessed>, GoldenError> {
    if std::env::var_os("CI").is_some() {
        return Err(GoldenError::BlessUnderCi);
    }
    std::fs::create_dir_all(scratch_dir).map_err(GoldenError::io(scratch_dir))?;
    let mut done = Vec::new();
    for case in cases {
        let ext = case.output.extension();
        let fresh = scratch_dir.join(format!("{}.bless.{ext}", case.name));
        produce(case, &fresh)
            .map_err(|e| GoldenError::Bless { case: case.name.clone(), source: Box::new(e) })?;
        let golden = case.golden_path(golden_dir);
        let outcome = match (Raster::read(&golden), Raster::read(&fresh)) {
            (Ok(old), Ok(new)) if compare::compare(&old, &new, &compare::Tolerance::default()).identical => {
                Blessed::Unchanged(golden)
            }
            (Ok(_), _) => Blessed::Updated(golden),
            (Err(_), _) => Blessed::Created(golden),
        };
        if !matches!(outcome, Blessed::Unchanged(_)) {
            let bytes = std::fs::read(&fresh).map_err(GoldenError::io(&fresh))?;
            let bytes = if case.output == OutputKind::Png { recompress_png(&bytes)? } else { bytes };
            atomic::write(&case.golden_path(golden_dir), &bytes)?;
        }
        let _ = std::fs::remove_file(&fresh);
        done.push(outcome);
    }
    Ok(done)
}
