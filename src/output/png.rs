//! 8-bit sRGB PNG output of a [`Film`]'s beauty through a documented view transform, with
//! optional (straight) alpha, written atomically.

use std::path::Path;

use glam::{Vec3, Vec4};
use image::ImageEncoder;

use crate::output::atomic;
pub use crate::output::exr::ImageWriteError;
use crate::render::Film;

/// How linear scene radiance becomes display values before the sRGB encoding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tonemap {
    /// Clamp each channel to [0, 1]: exact for values in range, so analytic tests can read pixels.
    #[default]
    None,
    /// Krzysztof Narkowicz's fit of the ACES reference rendering transform (2016, "ACES Filmic
    /// Tone Mapping Curve"): `x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14)` per channel, which
    /// rolls highlights off smoothly instead of clipping them.
    Filmic,
}

impl Tonemap {
    /// The display-linear value of a scene-linear one, in [0, 1].
    #[must_use]
    pub fn apply(self, x: f32) -> f32 {
        let x = if x.is_finite() { x.max(0.0) } else { 0.0 };
        match self {
            Tonemap::None => x.min(1.0),
            Tonemap::Filmic => (x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0),
        }
    }
}

/// Which channels a PNG keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Channels {
    /// Colour only: alpha is dropped (opaque renders).
    #[default]
    Rgb,
    /// Colour and straight alpha (transparent backgrounds).
    Rgba,
}

impl Channels {
    /// Bytes per pixel.
    #[must_use]
    pub const fn count(self) -> usize {
        match self {
            Channels::Rgb => 3,
            Channels::Rgba => 4,
        }
    }

    /// [`Channels::Rgba`] for a render with a transparent background, else [`Channels::Rgb`].
    #[must_use]
    pub fn of(settings: &crate::render::Settings) -> Self {
        if settings.transparent {
            Channels::Rgba
        } else {
            Channels::Rgb
        }
    }
}

/// The sRGB transfer function (IEC 61966-2-1), display-linear [0, 1] → 8-bit code.
#[must_use]
pub fn srgb_encode(linear: f32) -> u8 {
    let l = linear.clamp(0.0, 1.0);
    let v = if l <= 0.003_130_8 { 12.92 * l } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
    (v * 255.0 + 0.5) as u8
}

/// The 8-bit pixel of a premultiplied linear RGBA value: RGB un-premultiplied, tonemapped and
/// sRGB-encoded; alpha linear.
#[must_use]
pub fn encode_pixel(rgba: Vec4, tonemap: Tonemap) -> [u8; 4] {
    let alpha = rgba.w.clamp(0.0, 1.0);
    let rgb: Vec3 = if alpha > 0.0 { rgba.truncate() / alpha } else { Vec3::ZERO };
    let c = rgb.to_array().map(|x| srgb_encode(tonemap.apply(x)));
    [c[0], c[1], c[2], (alpha * 255.0 + 0.5) as u8]
}

/// Encodes the beauty as PNG bytes with `channels`.
///
/// # Errors
/// The encoder failed.
pub fn encode(film: &Film, tonemap: Tonemap, channels: Channels) -> Result<Vec<u8>, String> {
    let count = channels.count();
    let mut data = Vec::with_capacity(film.beauty.len() * count);
    for &p in &film.beauty {
        data.extend_from_slice(&encode_pixel(p, tonemap)[..count]);
    }
    let color = match channels {
        Channels::Rgb => image::ExtendedColorType::Rgb8,
        Channels::Rgba => image::ExtendedColorType::Rgba8,
    };
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(&data, film.width_px, film.height_px, color)
        .map_err(|e| e.to_string())?;
    Ok(bytes)
}

/// Writes the beauty to `path` atomically.
///
/// # Errors
/// Encoding failed, or the file could not be written.
pub fn write(path: &Path, film: &Film, tonemap: Tonemap, channels: Channels) -> Result<(), ImageWriteError> {
    let bytes = encode(film, tonemap, channels)
        .map_err(|message| ImageWriteError::Encode { path: path.to_path_buf(), message })?;
    atomic::write(path, &bytes)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_functions_hit_their_published_points() {
        assert_eq!(srgb_encode(0.0), 0);
        assert_eq!(srgb_encode(1.0), 255);
        // sRGB mid-grey: linear 0.2140 encodes to 0.5 (code 128 after rounding 127.5).
        assert_eq!(srgb_encode(0.214), 127);
        assert_eq!(srgb_encode(0.2159), 128);
        assert_eq!(Tonemap::None.apply(2.0), 1.0);
        assert!(Tonemap::Filmic.apply(0.18) > 0.2 && Tonemap::Filmic.apply(0.18) < 0.3);
        // The fit reaches 1 near x = 8 and is clamped beyond; at 2 it is 10.1 / 11.04.
        assert!((Tonemap::Filmic.apply(2.0) - 10.1 / 11.04).abs() < 1e-5);
        assert_eq!(Tonemap::Filmic.apply(10.0), 1.0);
        assert_eq!(encode_pixel(Vec4::new(0.5, 0.5, 0.5, 0.5), Tonemap::None), [255, 255, 255, 128]);
        assert_eq!(encode_pixel(Vec4::ZERO, Tonemap::Filmic), [0, 0, 0, 0]);
    }
}
