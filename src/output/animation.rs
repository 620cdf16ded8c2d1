//! Animated previews of a rendered sequence: APNG (lossless, the same 8-bit sRGB pixels as each
//! frame's PNG) and GIF (256-colour palette per frame), encoded in memory for an atomic write.

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, RgbaImage};

use crate::output::png::{encode_pixel, Channels, Tonemap};
use crate::render::Film;

/// A sequence's frames as 8-bit sRGB RGBA, all one size.
#[derive(Clone, Debug, Default)]
pub struct Frames {
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
    /// Display time of each frame, milliseconds (at least 1).
    pub delay_ms: u32,
    /// RGBA bytes of each frame, row-major from the top.
    pub rgba: Vec<Vec<u8>>,
}

impl Frames {
    /// No frames yet, each to be shown for `delay_ms`.
    #[must_use]
    pub fn new(width_px: u32, height_px: u32, delay_ms: u32) -> Self {
        Self { width_px, height_px, delay_ms: delay_ms.max(1), rgba: Vec::new() }
    }

    /// Adds `film`'s beauty through the PNG writer's view transform and sRGB encoding.
    ///
    /// # Errors
    /// The film is not the size of the first.
    pub fn push(&mut self, film: &Film, tonemap: Tonemap) -> Result<(), String> {
        if (film.width_px, film.height_px) != (self.width_px, self.height_px) {
            return Err(format!(
                "frame {} is {}x{}, the animation is {}x{} (every frame must be one size)",
                self.rgba.len(),
                film.width_px,
                film.height_px,
                self.width_px,
                self.height_px
            ));
        }
        self.rgba.push(film.beauty.iter().flat_map(|&p| encode_pixel(p, tonemap)).collect());
        Ok(())
    }
}

/// An APNG of `frames`, looping forever, with `channels` (as the single-frame PNG writer has them), so each frame's pixels equal that frame's PNG.
///
/// # Errors
/// No frames, or the encoder failed.
pub fn encode_apng(frames: &Frames, channels: Channels) -> Result<Vec<u8>, String> {
    if frames.rgba.is_empty() {
        return Err("an animation needs at least one frame".into());
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, frames.width_px, frames.height_px);
    encoder.set_color(match channels {
        Channels::Rgb => png::ColorType::Rgb,
        Channels::Rgba => png::ColorType::Rgba,
    });
    encoder.set_depth(png::BitDepth::Eight);
    let err = |e: png::EncodingError| e.to_string();
    encoder.set_animated(frames.rgba.len() as u32, 0).map_err(err)?;
    let (num, den) = delay_fraction(frames.delay_ms);
    encoder.set_frame_delay(num, den).map_err(err)?;
    let mut writer = encoder.write_header().map_err(err)?;
    for rgba in &frames.rgba {
        let data: Vec<u8> = if channels == Channels::Rgba {
            rgba.clone()
        } else {
            rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
        };
        writer.write_image_data(&data).map_err(err)?;
    }
    writer.finish().map_err(err)?;
    Ok(bytes)
}

/// A frame delay of `ms` milliseconds as APNG's 16-bit fraction of a second.
fn delay_fraction(ms: u32) -> (u16, u16) {
    match u16::try_from(ms) {
        Ok(ms) => (ms, 1000),
        Err(_) => (u16::try_from(ms.div_ceil(1000)).unwrap_or(u16::MAX), 1),
    }
}

/// A GIF of `frames`, looping forever. GIF keeps 256 colours a frame (the `image` crate's NeuQuant
/// quantizer, deterministic) and delays in hundredths of a second.
///
/// # Errors
/// No frames, or the encoder failed.
pub fn encode_gif(frames: &Frames) -> Result<Vec<u8>, String> {
    if frames.rgba.is_empty() {
        return Err("an animation needs at least one frame".into());
    }
    let mut bytes = Vec::new();
    {
        let mut encoder = GifEncoder::new_with_speed(&mut bytes, 10);
        encoder.set_repeat(Repeat::Infinite).map_err(|e| e.to_string())?;
        let delay = Delay::from_numer_denom_ms(frames.delay_ms, 1);
        let images = frames.rgba.iter().map(|rgba| {
            let image = RgbaImage::from_raw(frames.width_px, frames.height_px, rgba.clone())
                .expect("Frames::push keeps every frame the animation's size");
            image::Frame::from_parts(image, 0, 0, delay)
        });
        encoder.encode_frames(images).map_err(|e| e.to_string())?;
    }
    Ok(bytes)
}
