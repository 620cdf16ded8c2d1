//! glTF materials to [`Material`]s, decoding the base colour textures they use (sRGB → linear).

use std::collections::BTreeMap;
use std::path::Path;

use glam::Vec4;

use super::accessor::view_bytes;
use super::document::read_uri;
use crate::avatar::{Material, Texture};
use crate::input::Cap;

/// Largest texture side accepted, in texels.
pub const MAX_TEXTURE_SIDE: u32 = 8192;
/// Largest texture accepted, in texels (16 Mi: 256 MiB once decoded to linear RGBA f32).
pub const MAX_TEXTURE_TEXELS: u64 = 1 << 24;

/// Every glTF material in file order, and the decoded base colour textures they reference.
pub(super) fn read(
    document: &gltf::Document,
    buffers: &[Vec<u8>],
    base_dir: &Path,
) -> Result<(Vec<Material>, Vec<Texture>), String> {
    let mut textures = Vec::new();
    // glTF image index → index into `textures`, so an image shared by two materials decodes once.
    let mut decoded: BTreeMap<usize, usize> = BTreeMap::new();
    let mut materials = Vec::new();
    for material in document.materials() {
        let label = match material.name() {
            Some(name) => format!("material {} ({name:?})", material.index().unwrap_or(0)),
            None => format!("material {}", material.index().unwrap_or(0)),
        };
        let pbr = material.pbr_metallic_roughness();
        let factor = Vec4::from_array(pbr.base_color_factor());
        let (metallic, roughness) = (pbr.metallic_factor(), pbr.roughness_factor());
        if !factor.is_finite() || !metallic.is_finite() || !roughness.is_finite() {
            return Err(format!("{label}: factors are not finite"));
        }
        let base_color_texture = match pbr.base_color_texture() {
            None => None,
            Some(info) => {
                let image = info.texture().source();
                let slot = match decoded.get(&image.index()) {
                    Some(&slot) => slot,
                    None => {
                        let texture = decode(&image, buffers, base_dir)
                            .map_err(|e| format!("{label}: base colour image {}: {e}", image.index()))?;
                        textures.push(texture);
                        decoded.insert(image.index(), textures.len() - 1);
                        textures.len() - 1
                    }
                };
                Some(slot)
            }
        };
        materials.push(Material {
            name: material.name().unwrap_or_default().to_owned(),
            base_color_factor: factor,
            base_color_texture,
            metallic: metallic.clamp(0.0, 1.0),
            roughness: roughness.clamp(0.0, 1.0),
            double_sided: material.double_sided(),
        });
    }
    Ok((materials, textures))
}

/// The sRGB transfer function's inverse (IEC 61966-2-1).
fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn decode(image: &gltf::Image<'_>, buffers: &[Vec<u8>], base_dir: &Path) -> Result<Texture, String> {
    let bytes = match image.source() {
        gltf::image::Source::View { view, .. } => view_bytes(&view, buffers)?.to_vec(),
        gltf::image::Source::Uri { uri, .. } => read_uri(uri, base_dir, Cap::Image)?,
    };
    let decoded = crate::input::picture::decode(&bytes, MAX_TEXTURE_SIDE, MAX_TEXTURE_TEXELS)?;
    let rgba = decoded.to_rgba32f();
    let texels = rgba
        .pixels()
        .map(|p| Vec4::new(srgb_to_linear(p[0]), srgb_to_linear(p[1]), srgb_to_linear(p[2]), p[3]))
        .collect();
    Ok(Texture { width: rgba.width(), height: rgba.height(), texels })
}
