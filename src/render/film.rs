//! The film: linear RGBA beauty (premultiplied alpha) plus the AOV layers, row-major, top row first.

use glam::{Vec3, Vec4};

/// A rendered frame. Background pixels have depth `+∞`, normal and albedo zero, id 0.
/// # Example
/// [`Renderer`](crate::render::Renderer) makes one from an avatar; `output::{png, exr}::write` save it.
/// ```
/// let film = yanimoji::Film::new(4, 2);
/// assert_eq!((film.beauty.len(), film.depth[film.index(3, 1)]), (8, f32::INFINITY));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width_px: u32,
    /// Height in pixels.
    pub height_px: u32,
    /// Linear scene-referred RGB with coverage alpha (RGB premultiplied by alpha).
    pub beauty: Vec<Vec4>,
    /// Camera-space depth along the viewing axis (OpenEXR `Z`), in metres, at the pixel centre.
    pub depth: Vec<f32>,
    /// World-space unit shading normal facing the camera, at the pixel centre.
    pub normal: Vec<Vec3>,
    /// Linear base colour (factor × texture × vertex colour), at the pixel centre.
    pub albedo: Vec<Vec3>,
    /// Material index + 1 at the pixel centre; 0 for background.
    pub material_id: Vec<u32>,
}

/// The AOV values of one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelAovs {
    /// See [`Film::depth`].
    pub depth: f32,
    /// See [`Film::normal`].
    pub normal: Vec3,
    /// See [`Film::albedo`].
    pub albedo: Vec3,
    /// See [`Film::material_id`].
    pub material_id: u32,
}

impl PixelAovs {
    /// What a pixel that sees no geometry records.
    pub const BACKGROUND: PixelAovs =
        PixelAovs { depth: f32::INFINITY, normal: Vec3::ZERO, albedo: Vec3::ZERO, material_id: 0 };
}

impl Film {
    /// A film of the given size, every pixel background.
    #[must_use]
    pub fn new(width_px: u32, height_px: u32) -> Self {
        let n = width_px as usize * height_px as usize;
        Self {
            width_px,
            height_px,
            beauty: vec![Vec4::ZERO; n],
            depth: vec![f32::INFINITY; n],
            normal: vec![Vec3::ZERO; n],
            albedo: vec![Vec3::ZERO; n],
            material_id: vec![0; n],
        }
    }

    /// Row-major index of pixel (x, y).
    #[must_use]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width_px as usize + x as usize
    }

    /// Stores one finished pixel.
    pub fn set(&mut self, x: u32, y: u32, beauty: Vec4, aovs: PixelAovs) {
        let i = self.index(x, y);
        self.beauty[i] = beauty;
        self.depth[i] = aovs.depth;
        self.normal[i] = aovs.normal;
        self.albedo[i] = aovs.albedo;
        self.material_id[i] = aovs.material_id;
    }
}
