//! Bounded image decoding: the header's size is checked against a pixel cap before anything is
//! decoded (a 494 KB PNG can declare 11000×11000 and decompress to gigabytes), and the decoder's
//! own allocations are capped too.

/// Longest side accepted by default, in pixels.
pub const MAX_SIDE_PX: u32 = 16384;

/// Decodes PNG or JPEG `bytes`, refusing from the header alone an image wider or taller than
/// `max_side_px` or holding more than `max_pixels`.
///
/// # Errors
/// The format is unknown, the image is over the caps, or decoding failed.
pub fn decode(bytes: &[u8], max_side_px: u32, max_pixels: u64) -> Result<image::DynamicImage, String> {
    let reader = || {
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("cannot read: {e}"))?;
        // The sides are checked below with a clearer message than the decoder's; this bounds the
        // decoder's own buffers (16-bit RGBA at most for PNG/JPEG).
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(max_pixels.saturating_mul(8).saturating_add(1 << 20));
        reader.limits(limits);
        Ok::<_, String>(reader)
    };
    let (width, height) = reader()?.into_dimensions().map_err(|e| format!("cannot decode: {e}"))?;
    if width > max_side_px || height > max_side_px || u64::from(width) * u64::from(height) > max_pixels {
        return Err(format!(
            "{width}×{height} pixels, over the cap of {max_pixels} pixels ({max_side_px} per side)"
        ));
    }
    reader()?.decode().map_err(|e| format!("cannot decode: {e}"))
}
