//! glTF metallic-roughness materials and decoded textures, as plain data for the renderer.

use glam::{Vec2, Vec4};

/// A glTF 2.0 metallic-roughness material. `Material::default()` is the spec's default material
/// (white, metallic 1, roughness 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name, or empty.
    pub name: String,
    /// Linear RGBA base colour factor.
    pub base_color_factor: Vec4,
    /// Index into `Avatar::textures` of the base colour texture (sRGB-decoded to linear).
    pub base_color_texture: Option<usize>,
    /// Metallic factor in [0, 1].
    pub metallic: f32,
    /// Perceptual roughness in [0, 1].
    pub roughness: f32,
    /// Whether back faces are shaded as front faces.
    pub double_sided: bool,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            name: String::new(),
            base_color_factor: Vec4::ONE,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            double_sided: false,
        }
    }
}

/// A decoded texture: linear RGBA texels, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width × height` linear RGBA texels.
    pub texels: Vec<Vec4>,
}

impl Texture {
    /// Bilinear lookup with wrap-around (glTF's default REPEAT sampler); `uv` with v down the image.
    #[must_use]
    pub fn sample(&self, uv: Vec2) -> Vec4 {
        let (w, h) = (self.width as f32, self.height as f32);
        let x = uv.x.rem_euclid(1.0) * w - 0.5;
        let y = uv.y.rem_euclid(1.0) * h - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |ix: f32, iy: f32| {
            let ix = (ix as i64).rem_euclid(i64::from(self.width)) as usize;
            let iy = (iy as i64).rem_euclid(i64::from(self.height)) as usize;
            self.texels[iy * self.width as usize + ix]
        };
        let top = texel(x0, y0).lerp(texel(x0 + 1.0, y0), fx);
        let bottom = texel(x0, y0 + 1.0).lerp(texel(x0 + 1.0, y0 + 1.0), fx);
        top.lerp(bottom, fy)
    }
}
