//! The detector's plain data: a face box in dlib's convention, a grey image, a detection.
//!
//! This file and its siblings in `detect/` use only each other and external crates, so they can
//! also be compiled on their own.

/// A face rectangle as dlib's `rectangle`: integer pixel bounds, **inclusive** (`right` and
/// `bottom` are the last pixel inside), in dlib's pixel convention (pixel centres at integers).
/// # Example
/// ```
/// let face = yanimoji::FaceBox { left: 10, top: 20, right: 109, bottom: 119 };
/// assert_eq!((face.width(), face.height(), face.is_empty()), (100, 100, false));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FaceBox {
    /// First column inside.
    pub left: i64,
    /// First row inside.
    pub top: i64,
    /// Last column inside.
    pub right: i64,
    /// Last row inside.
    pub bottom: i64,
}

impl FaceBox {
    /// Width in pixels (`right - left + 1`, as dlib's `width()`).
    #[must_use]
    pub fn width(&self) -> i64 {
        self.right - self.left + 1
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> i64 {
        self.bottom - self.top + 1
    }

    /// Whether the box holds at least one pixel.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.right < self.left || self.bottom < self.top
    }
}

/// An 8-bit grey image, row-major, as dlib's `array2d<unsigned char>`.
/// # Example
/// ```
/// let rgb = image::RgbImage::from_pixel(3, 2, image::Rgb([255, 255, 255]));
/// let grey = yanimoji::GreyImage::from_rgb(&rgb);
/// assert_eq!((grey.width, grey.height, grey.pixels[0]), (3, 2, 255));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GreyImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width × height` intensities, row by row.
    pub pixels: Vec<u8>,
}

/// One face found by the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// The face rectangle, in the input image's pixels.
    pub face: FaceBox,
    /// The detection score (dlib's `detection_confidence`).
    pub score: f64,
    /// Which of the detector's filters found it (dlib's `weight_index`: 0 front, 1 left, 2
    /// right, 3 and 4 front rotated).
    pub filter: usize,
}
