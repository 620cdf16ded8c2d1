//! OpenEXR output of a [`Film`]: one part, linear RGBA plus AOV channels with the conventional
//! names (`R G B A`, `Z`, `N.X N.Y N.Z`, `albedo.R albedo.G albedo.B`, `id`), written atomically.
//!
//! Colour, normal and albedo are half floats unless `float` is asked for; `Z` is always f32
//! (half's 11-bit mantissa gives millimetre steps at arm's length, too coarse for depth
//! compositing) and `id` is a 32-bit unsigned integer (material index + 1, 0 = background).

use std::io::Cursor;
use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec, WritableImage,
};
use half::f16;

use crate::output::atomic;
use crate::render::Film;

/// Why an image file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ImageWriteError {
    /// Encoding failed.
    #[error("{path}: could not encode: {message}")]
    Encode {
        /// The target file.
        path: std::path::PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] atomic::WriteError),
}

/// Sample precision of the colour-like channels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExrPrecision {
    /// 16-bit half floats (OpenEXR's usual choice for colour).
    #[default]
    Half,
    /// 32-bit floats.
    Float,
}

fn samples(values: impl Iterator<Item = f32>, precision: ExrPrecision) -> FlatSamples {
    match precision {
        ExrPrecision::Half => FlatSamples::F16(values.map(f16::from_f32).collect()),
        ExrPrecision::Float => FlatSamples::F32(values.collect()),
    }
}

/// Encodes `film` as an EXR file in memory.
///
/// # Errors
/// The encoder failed (it should not for a valid film).
pub fn encode(film: &Film, precision: ExrPrecision) -> Result<Vec<u8>, String> {
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    let beauty = &film.beauty;
    for (name, lane) in [("R", 0), ("G", 1), ("B", 2), ("A", 3)] {
        channels.push(AnyChannel::new(name, samples(beauty.iter().map(|p| p[lane]), precision)));
    }
    channels.push(AnyChannel::new("Z", FlatSamples::F32(film.depth.clone())));
    for (name, lane) in [("N.X", 0), ("N.Y", 1), ("N.Z", 2)] {
        channels.push(AnyChannel::new(name, samples(film.normal.iter().map(|n| n[lane]), precision)));
    }
    for (name, lane) in [("albedo.R", 0), ("albedo.G", 1), ("albedo.B", 2)] {
        channels.push(AnyChannel::new(name, samples(film.albedo.iter().map(|a| a[lane]), precision)));
    }
    channels.push(AnyChannel::new("id", FlatSamples::U32(film.material_id.clone())));
    let size = (film.width_px as usize, film.height_px as usize);
    let layer = Layer::new(
        size,
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut bytes = Cursor::new(Vec::new());
    Image::from_layer(layer).write().to_buffered(&mut bytes).map_err(|e| e.to_string())?;
    Ok(bytes.into_inner())
}

/// Writes `film` to `path` atomically.
///
/// # Errors
/// Encoding failed, or the file could not be written (missing directory, permissions).
pub fn write(path: &Path, film: &Film, precision: ExrPrecision) -> Result<(), ImageWriteError> {
    let bytes = encode(film, precision)
        .map_err(|message| ImageWriteError::Encode { path: path.to_path_buf(), message })?;
    atomic::write(path, &bytes)?;
    Ok(())
}
