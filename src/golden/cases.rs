//! Produces a golden case's actual image: a frame through the sheets' tile renderer (PNG, or EXR
//! with AOVs), an expression sheet, or a round-trip sheet.

use std::path::Path;

use crate::avatar::{self, observability, Avatar, MorphWeights};
use crate::blendshape::Blendshape;
use crate::face::{Generator, Identity};
use crate::mapper::solve::SolveSettings;
use crate::output::{atomic, exr, png};
use crate::pose::HeadPose;
use crate::render::{Integrator, Settings};
use crate::report::{self, MapperConfig, RoundTripSpec};
use crate::sheet::{self, expression, TileRenderer};

use super::manifest::{Case, CaseKind, OutputKind};

fn weights_of(case: &Case) -> Result<MorphWeights, String> {
    super::validate::weights(case)
}

fn settings_of(case: &Case) -> Result<Settings, String> {
    let integrator = match case.integrator.as_str() {
        "direct" => Integrator::Direct,
        "path" => Integrator::Path,
        other => return Err(format!("integrator `{other}`: expected direct or path")),
    };
    Ok(Settings { samples_per_pixel: case.spp, integrator, ..Settings::default() })
}

fn classes(avatar: &Avatar) -> [observability::ObservabilityClass; Blendshape::COUNT] {
    observability::observability(avatar)
        .map_or([observability::ObservabilityClass::Unobservable; Blendshape::COUNT], |t| t.classes())
}

/// Renders `case` (avatar path relative to `root`) into `out`.
///
/// # Errors
/// The avatar does not load, or the case is malformed or cannot render.
pub fn produce(case: &Case, root: &Path, out: &Path) -> Result<(), String> {
    super::validate::case(case)?;
    let avatar = avatar::load(&root.join(&case.avatar)).map_err(|e| e.to_string())?;
    let generator = Generator::from_avatar(&avatar).ok();
    let [w, h] = case.size;
    let mut renderer = TileRenderer::new(&avatar, generator.as_ref(), w, h, settings_of(case)?);
    let pixmap = match case.kind {
        CaseKind::Render => {
            let pose = HeadPose::from_degrees(case.yaw, case.pitch, case.roll);
            let film = renderer
                .render_film(&weights_of(case)?, &pose, &Identity::NEUTRAL)
                .map_err(|e| e.to_string())?;
            return match case.output {
                OutputKind::Png => {
                    png::write(out, &film, png::Tonemap::None, false).map_err(|e| e.to_string())
                }
                OutputKind::Exr => exr::write(out, &film, exr::ExrPrecision::Half).map_err(|e| e.to_string()),
            };
        }
        CaseKind::Sheet => {
            let columns = case.count.unwrap_or(8);
            sheet::render_sheet(
                &mut renderer,
                &expression::blendshape_entries(&Blendshape::ALL),
                columns,
                false,
                &|_| {},
            )
            .map_err(|e| e.to_string())?
            .pixmap
        }
        CaseKind::RoundtripSheet => {
            let generator =
                generator.as_ref().ok_or("a round-trip sheet needs an avatar with landmark anchors")?;
            let count = case.count.unwrap_or(3) as usize;
            let spec = RoundTripSpec { count, samples_per_identity: count, ..RoundTripSpec::default() };
            let result = report::run(
                generator,
                &classes(&avatar),
                &spec,
                &MapperConfig::Solve(SolveSettings::default()),
            )
            .map_err(|e| e.to_string())?;
            sheet::render_roundtrip_sheet(&mut renderer, &result.samples, None, &|_| {})
                .map_err(|e| e.to_string())?
        }
    };
    if case.output != OutputKind::Png {
        return Err("sheets are PNG cases".into());
    }
    let bytes = pixmap.encode_png().map_err(|e| e.to_string())?;
    atomic::write(out, &bytes).map_err(|e| e.to_string())
}
