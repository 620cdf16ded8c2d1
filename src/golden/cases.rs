//! Produces a golden case's actual image: a frame through the sheets' tile renderer (PNG, or EXR
//! with AOVs), a frame as `yanimoji render` frames and writes it, an expression sheet, or a
//! round-trip sheet.

use std::path::Path;

use crate::avatar::{self, observability, Avatar, MorphWeights};
use crate::blendshape::Blendshape;
use crate::face::{Generator, Identity};
use crate::mapper::solve::SolveSettings;
use crate::output::{atomic, exr, png};
use crate::pose::HeadPose;
use crate::render::{framing, Film, Frame, Renderer, Settings};
use crate::report::{self, MapperConfig, RoundTripSpec};
use crate::sheet::{self, expression, LandmarkOverlay, TileRenderer};

use super::case::{Case, CaseKind, OutputKind};
use super::error::GoldenError;

/// The settings `yanimoji render --spp N --integrator I` uses for a case (the command's other
/// defaults are `Settings::default()`'s).
fn settings_of(case: &Case) -> Settings {
    Settings { samples_per_pixel: case.spp, integrator: case.integrator, ..Settings::default() }
}

fn classes(avatar: &Avatar) -> [observability::ObservabilityClass; Blendshape::COUNT] {
    observability::observability(avatar)
        .map_or([observability::ObservabilityClass::Unobservable; Blendshape::COUNT], |t| t.classes())
}

/// Writes a frame as `yanimoji render` does: PNG without tonemapping (RGB unless the background
/// is transparent), or half-float EXR.
fn write_frame(case: &Case, film: &Film, settings: &Settings, out: &Path) -> Result<(), GoldenError> {
    match case.output {
        OutputKind::Png => png::write(out, film, png::Tonemap::None, png::Channels::of(settings))?,
        OutputKind::Exr => exr::write(out, film, exr::ExrPrecision::Half)?,
    }
    Ok(())
}

/// A frame through `yanimoji render`'s own path: its default camera (the neutral mesh framed by
/// [`framing::avatar_camera`]), the frame [`Renderer`] and the command's writer.
fn render_command_frame(case: &Case, avatar: &Avatar, out: &Path) -> Result<(), GoldenError> {
    let [w, h] = case.size;
    let neutral = avatar.morph(&MorphWeights::default());
    let camera = framing::avatar_camera(&neutral, w, h, None)
        .ok_or_else(|| GoldenError::Unsupported("the avatar has no vertices".into()))?;
    let settings = settings_of(case);
    let mut renderer = Renderer::new(avatar, camera, settings.clone());
    let pose = HeadPose::from_degrees(case.yaw, case.pitch, case.roll);
    let weights = super::validate::weights(case)?;
    let film = renderer.render(&Frame::new(&weights).posed(pose), None)?;
    write_frame(case, &film, &settings, out)
}

/// Renders `case` (avatar path relative to `root`) into `out`.
///
/// # Errors
/// The avatar does not load, or the case is malformed or cannot render.
pub fn produce(case: &Case, root: &Path, out: &Path) -> Result<(), GoldenError> {
    super::validate::case(case)?;
    let avatar = avatar::load(&root.join(&case.avatar))?;
    if case.kind == CaseKind::RenderCommand {
        return render_command_frame(case, &avatar, out);
    }
    let generator = Generator::from_avatar(&avatar).ok();
    let [w, h] = case.size;
    let settings = settings_of(case);
    let mut renderer = TileRenderer::new(&avatar, generator.as_ref(), w, h, settings.clone());
    let pixmap = match case.kind {
        CaseKind::Render | CaseKind::RenderCommand => {
            let pose = HeadPose::from_degrees(case.yaw, case.pitch, case.roll);
            let film = renderer.render_film(&super::validate::weights(case)?, &pose, &Identity::NEUTRAL)?;
            return write_frame(case, &film, &settings, out);
        }
        CaseKind::Sheet => {
            let columns = case.count.unwrap_or(8);
            let entries = expression::blendshape_entries(&Blendshape::ALL);
            sheet::render_sheet(&mut renderer, &entries, columns, LandmarkOverlay::Hidden, &|_| {})?.pixmap
        }
        CaseKind::RoundtripSheet => {
            let generator = generator.as_ref().ok_or_else(|| {
                GoldenError::Unsupported("a round-trip sheet needs an avatar with landmark anchors".into())
            })?;
            let count = case.count.unwrap_or(3) as usize;
            let spec = RoundTripSpec { count, samples_per_identity: count, ..RoundTripSpec::default() };
            let result = report::run(
                generator,
                &classes(&avatar),
                &spec,
                &MapperConfig::Solve(SolveSettings::default()),
            )
            .map_err(|e| GoldenError::RoundTrip(e.to_string()))?;
            sheet::render_roundtrip_sheet(&mut renderer, &result.samples, None, &|_| {})?
        }
    };
    if case.output != OutputKind::Png {
        return Err(GoldenError::Unsupported("sheets are PNG cases".into()));
    }
    let bytes = pixmap.encode_png().map_err(|e| GoldenError::Png(e.to_string()))?;
    Ok(atomic::write(out, &bytes)?)
}
