//! `yanimoji sheet`: the expression sheet (neutral + all 51 blendshapes, or the presets), or the
//! round-trip sheet (truth over recovered over their difference). Glue only.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use yanimoji::avatar::{self, observability};
use yanimoji::blendshape::Blendshape;
use yanimoji::detect::{self, LandmarkDetector};
use yanimoji::face::{Generator, Noise};
use yanimoji::mapper::solve::SolveSettings;
use yanimoji::output::{atomic, exr};
use yanimoji::render::{Film, Settings};
use yanimoji::report::detected::DetectorRig;
use yanimoji::report::{self, LandmarkSource, MapperConfig, RoundTripSpec};
use yanimoji::sheet::{self, expression, TileRenderer};

use super::render_input::parse_size;
use super::roundtrip::LandmarkChoice;
use super::Outcome;
use yanimoji::mapper::MapperKind;

/// Flags of `sheet`.
#[derive(Debug, Args)]
pub struct SheetArgs {
    /// The avatar.
    #[arg(long, default_value = yanimoji::avatar::BUNDLED_PATH)]
    pub avatar: PathBuf,
    /// The PNG to write.
    #[arg(long, default_value = "sheet.png")]
    pub out: PathBuf,
    /// Tile size WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "256x256")]
    pub tile: String,
    /// Tiles per row (the round-trip sheet has one column per sample).
    #[arg(long, default_value_t = 8)]
    pub columns: u32,
    /// Samples per pixel.
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// Only these blendshapes (seed or ARKit names, comma-separated) after the neutral tile.
    #[arg(long, conflicts_with_all = ["presets", "roundtrip"])]
    pub only: Option<String>,
    /// Lay out the expression presets instead of the blendshapes.
    #[arg(long, conflicts_with = "roundtrip")]
    pub presets: bool,
    /// Draw the generator's 68 landmarks on each tile (same camera). With --roundtrip: draw the
    /// points the mapper saw on the truth tiles, through the generator's camera; `detector` runs
    /// the round trip through dlib's detector on renders and draws the detected points.
    #[arg(long, value_enum, num_args = 0..=1, default_missing_value = "anchors")]
    pub landmarks: Option<LandmarkChoice>,
    /// With `--landmarks detector`: dlib's 68-point model [default: $YANIMOJI_DLIB_MODEL, else
    /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Also write the tiles' linear beauty as an EXR mosaic beside the PNG (same name, .exr).
    #[arg(long)]
    pub exr: bool,
    /// The round-trip sheet: truth renders, recovered renders and difference heat maps.
    #[arg(long)]
    pub roundtrip: bool,
    /// Round trip: which mapper.
    #[arg(long, value_enum, default_value_t = MapperKind::Solve)]
    pub mapper: MapperKind,
    /// Round trip: number of samples (columns).
    #[arg(long, default_value_t = 6)]
    pub count: usize,
    /// Round trip: seed of the samples.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Round trip: landmark noise σ in pixels.
    #[arg(long, default_value_t = 0.0)]
    pub noise_px: f32,
}

fn progress_bar(total: usize) -> ProgressBar {
    let bar = ProgressBar::hidden();
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("sheet [{bar:40}] {pos}/{len} tiles, {eta} left")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    bar.set_length(total as u64);
    bar
}

/// Runs `sheet`.
pub fn run(args: SheetArgs) -> anyhow::Result<Outcome> {
    let (tile_w, tile_h) = parse_size("--tile", &args.tile)?;
    if args.spp == 0 || args.spp > 1 << 16 {
        bail!("--spp {}: must be between 1 and 65536", args.spp);
    }
    if args.columns == 0 {
        bail!("--columns 0: at least one column is needed");
    }
    if args.roundtrip && !(1..=64).contains(&args.count) {
        bail!("--count {}: a round-trip sheet holds 1 to 64 samples", args.count);
    }
    if args.out.extension().and_then(|e| e.to_str()) != Some("png") {
        bail!("--out {}: the sheet is a .png file", args.out.display());
    }
    let mut inputs = vec![("--avatar", args.avatar.as_path())];
    inputs.extend(args.model.as_deref().map(|p| ("--model", p)));
    let exr_out = args.out.with_extension("exr");
    let mut outputs = vec![("--out", args.out.as_path())];
    if args.exr {
        outputs.push(("--exr", exr_out.as_path()));
    }
    yanimoji::output::distinct::check(&inputs, &outputs)?;
    let shapes: Vec<Blendshape> = match &args.only {
        Some(list) => list
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<Blendshape>())
            .collect::<Result<_, _>>()?,
        None => Blendshape::ALL.to_vec(),
    };
    // The cap on one image applies to the whole mosaic, not to each tile.
    let tiles = if args.roundtrip { 3 * args.count } else { shapes.len() } as u64;
    let mosaic = tiles.saturating_mul(u64::from(tile_w) * u64::from(tile_h));
    if mosaic > super::render_input::MAX_PIXELS {
        bail!(
            "--tile {}: {tiles} tiles make a {mosaic}-pixel sheet, over the cap of {} pixels",
            args.tile,
            super::render_input::MAX_PIXELS
        );
    }
    let avatar = avatar::load(&args.avatar)?;
    let generator = Generator::from_avatar(&avatar).ok();
    if args.landmarks == Some(LandmarkChoice::Detector) && !args.roundtrip {
        bail!("--landmarks detector: only with --roundtrip (expression tiles show the generator's points)");
    }
    if (args.landmarks.is_some() || args.roundtrip) && generator.is_none() {
        bail!("{}: has no landmark anchors (needed for --landmarks and --roundtrip)", args.avatar.display());
    }
    let settings = Settings { samples_per_pixel: args.spp, ..Settings::default() };
    let mut renderer = TileRenderer::new(&avatar, generator.as_ref(), tile_w, tile_h, settings);
    let pixmap = if args.roundtrip {
        let generator = generator.as_ref().context("checked above")?;
        let table = observability::observability(&avatar).context("no observability table")?;
        let classes = table.classes();
        let mapper = match args.mapper {
            MapperKind::Seed => MapperConfig::Seed {
                profile: Box::new(yanimoji::mapper::Profile::fitted()),
                variant: yanimoji::mapper::SeedVariant::PoseCompensated,
            },
            MapperKind::Solve => MapperConfig::Solve(SolveSettings::default()),
        };
        let spec = RoundTripSpec {
            count: args.count,
            seed: args.seed,
            noise: Noise::Pixels(args.noise_px),
            samples_per_identity: args.count,
            ..RoundTripSpec::default()
        };
        let result = match args.landmarks {
            Some(LandmarkChoice::Detector) => {
                let model = detect::locate_model(args.model.as_deref())?;
                let detector = LandmarkDetector::new(detect::load_predictor(&model)?, 1)
                    .with_box_jitter(detect::BoxJitter::STABLE);
                let rig = DetectorRig::new(&avatar, generator, &detector);
                report::run_from(generator, &classes, &spec, &mapper, LandmarkSource::Detector(&rig))?
            }
            _ => report::run(generator, &classes, &spec, &mapper)?,
        };
        let seen_through = args.landmarks.map(|_| *generator.camera());
        if let Some(camera) = seen_through {
            renderer = renderer.with_camera(camera.with_size(tile_w, tile_h));
        }
        let bar = progress_bar(3 * args.count);
        let pixmap =
            sheet::render_roundtrip_sheet(&mut renderer, &result.samples, seen_through.as_ref(), &|n| {
                bar.set_position(n as u64)
            })?;
        bar.finish_and_clear();
        pixmap
    } else {
        let entries =
            if args.presets { expression::preset_entries() } else { expression::blendshape_entries(&shapes) };
        let bar = progress_bar(entries.len());
        let overlay = if args.landmarks.is_some() {
            sheet::LandmarkOverlay::Drawn
        } else {
            sheet::LandmarkOverlay::Hidden
        };
        let sheet = sheet::render_sheet(&mut renderer, &entries, args.columns, overlay, &|n| {
            bar.set_position(n as u64)
        })?;
        bar.finish_and_clear();
        if args.exr {
            let beauty: Vec<_> = sheet.tiles.iter().map(|t| t.beauty.clone()).collect();
            let (w, h, mosaic) = expression::linear_mosaic(&beauty, tile_w, tile_h, args.columns);
            let mut film = Film::new(w, h);
            film.beauty = mosaic;
            exr::write(&args.out.with_extension("exr"), &film, exr::ExrPrecision::Half)?;
        }
        sheet.pixmap
    };
    let png = pixmap.encode_png().context("encoding the sheet")?;
    atomic::write(&args.out, &png)?;
    eprintln!("wrote {}", args.out.display());
    Ok(Outcome::Ok)
}
