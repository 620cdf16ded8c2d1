//! Turns `image` crate pictures into the grey image the detectors read, as dlib converts pixels.

use super::types::GreyImage;

impl GreyImage {
    /// Converts an RGB image the way dlib does when Python hands it an RGB `uint8` array: each
    /// grey value is `(red + green + blue) / 3`, rounded down (dlib's `assign_pixel` from
    /// `rgb_pixel` to `unsigned char`, which `get_pixel_intensity` uses).
    #[must_use]
    pub fn from_rgb(image: &image::RgbImage) -> Self {
        let pixels = image.pixels().map(|p| rgb_intensity(p.0)).collect();
        Self { width: image.width() as usize, height: image.height() as usize, pixels }
    }

    /// Wraps an 8-bit grey image unchanged.
    #[must_use]
    pub fn from_luma(image: &image::GrayImage) -> Self {
        Self {
            width: image.width() as usize,
            height: image.height() as usize,
            pixels: image.as_raw().clone(),
        }
    }
}

/// dlib's unweighted channel mean, truncated (dlib/pixel.h, grey from rgb).
fn rgb_intensity([red, green, blue]: [u8; 3]) -> u8 {
    // The sum is at most 765, so the quotient is at most 255.
    ((u16::from(red) + u16::from(green) + u16::from(blue)) / 3) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_is_the_truncated_channel_mean() {
        assert_eq!(rgb_intensity([0, 0, 0]), 0);
        assert_eq!(rgb_intensity([255, 255, 255]), 255);
        assert_eq!(rgb_intensity([255, 0, 0]), 85);
        assert_eq!(rgb_intensity([1, 1, 0]), 0);
        assert_eq!(rgb_intensity([2, 2, 1]), 1);
        assert_eq!(rgb_intensity([10, 20, 31]), 20);
        assert_eq!(rgb_intensity([255, 255, 254]), 254);
    }

    #[test]
    fn rgb_image_keeps_row_major_layout() {
        let image = image::RgbImage::from_fn(3, 2, |x, y| image::Rgb([(x * 30) as u8, (y * 90) as u8, 3]));
        let grey = GreyImage::from_rgb(&image);
        assert_eq!((grey.width, grey.height), (3, 2));
        assert_eq!(grey.pixels, vec![1, 11, 21, 31, 41, 51]);
    }

    #[test]
    fn luma_image_is_copied() {
        let image = image::GrayImage::from_fn(2, 2, |x, y| image::Luma([(x + 2 * y) as u8]));
        let grey = GreyImage::from_luma(&image);
        assert_eq!((grey.width, grey.height, grey.pixels), (2, 2, vec![0, 1, 2, 3]));
    }

    #[test]
    fn empty_images_convert() {
        assert!(GreyImage::from_rgb(&image::RgbImage::new(0, 0)).pixels.is_empty());
        assert!(GreyImage::from_luma(&image::GrayImage::new(0, 5)).pixels.is_empty());
    }
}
