//! `yanimoji avatar build|info`: make the bundled avatar, or describe any glTF avatar.

use std::path::PathBuf;

use clap::Subcommand;

use super::avatar_info::InfoFormat;
use super::Outcome;

/// The `avatar` subcommands.
#[derive(Debug, Subcommand)]
pub enum AvatarCommand {
    /// Build the bundled procedural avatar and write it as a .glb file.
    Build {
        /// Where to write the .glb.
        #[arg(long)]
        out: PathBuf,
    },
    /// Describe an avatar: meshes, triangles, morph targets, landmark anchors, observability.
    Info {
        /// The .gltf or .glb file.
        path: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Also render each blendshape at weight 1 (frontal, neutral identity), run dlib's detector
        /// on it, and give the detected points' displacement and class beside the anchors'.
        #[arg(long)]
        detector: bool,
        /// With --detector: dlib's 68-point model [default: $YANIMOJI_DLIB_MODEL, else
        /// /usr/share/dlib/shape_predictor_68_face_landmarks.dat].
        #[arg(long, requires = "detector")]
        model: Option<PathBuf>,
    },
}

/// Runs an `avatar` subcommand.
pub fn run(command: AvatarCommand) -> anyhow::Result<Outcome> {
    match command {
        AvatarCommand::Build { out } => {
            yanimoji::output::distinct::check(&[], &[("--out", &out)])?;
            yanimoji::output::atomic::write(&out, &yanimoji::avatar::build::build())?;
            println!("wrote {}", out.display());
            Ok(Outcome::Ok)
        }
        AvatarCommand::Info { path, json, detector, model } => {
            let format = if json { InfoFormat::Json } else { InfoFormat::Text };
            super::avatar_info::run(&path, format, detector.then_some(model.as_deref()))
        }
    }
}
