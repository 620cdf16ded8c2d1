//! Decoded images as named float channels, so PNG and EXR goldens compare by content, not bytes.

use std::path::Path;

/// An image decoded into named channels of `width × height` floats, row-major, top row first.
///
/// PNG channels are `R`, `G`, `B`, `A` holding the stored 8-bit code values divided by 255;
/// EXR channels keep their full names (`R`, `Z`, `N.X`, `albedo.R`, …) and linear values.
/// # Example
/// ```
/// let raster = yanimoji::Raster::from_rgba8(1, 1, &[255, 0, 0, 255]);
/// assert_eq!(raster.channel("R"), Some(&[1.0_f32][..]));
/// assert_eq!(raster.to_rgba8(), vec![255, 0, 0, 255]);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// How many channel units make one "level" of difference: 255 for 8-bit images (so tolerances
    /// read as code values), 1 for float images.
    pub levels_per_unit: f32,
    /// Channels sorted by name.
    pub channels: Vec<(String, Vec<f32>)>,
}

/// Why an image file could not be decoded.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct DecodeError {
    /// The file.
    pub path: std::path::PathBuf,
    /// What went wrong.
    pub problem: String,
}

/// Longest layer side [`Raster::read`] accepts in an EXR, pixels.
pub const MAX_EXR_SIDE_PX: usize = 16384;
/// Most samples (pixels × channels, all layers) [`Raster::read`] accepts in an EXR: 128 Mi, at
/// most 512 MiB once widened to `f32` (a 4096×4096 render with eight channels).
pub const MAX_EXR_SAMPLES: u64 = 1 << 27;

impl Raster {
    /// From 8-bit RGBA pixels.
    #[must_use]
    pub fn from_rgba8(width: usize, height: usize, rgba: &[u8]) -> Self {
        let channel = |c: usize| rgba.iter().skip(c).step_by(4).map(|&v| f32::from(v) / 255.0).collect();
        Self {
            width,
            height,
            levels_per_unit: 255.0,
            channels: ["A", "B", "G", "R"]
                .iter()
                .enumerate()
                .map(|(i, n)| (n.to_string(), channel(3 - i)))
                .collect(),
        }
    }

    /// Back to 8-bit RGBA (missing channels are 0, alpha 1).
    #[must_use]
    pub fn to_rgba8(&self) -> Vec<u8> {
        let get = |name: &str| self.channel(name);
        let (r, g, b, a) = (get("R"), get("G"), get("B"), get("A"));
        let code = |c: Option<&[f32]>, i: usize, default: f32| {
            let v = c.map_or(default, |c| c[i]);
            (v.clamp(0.0, 1.0) * 255.0).round() as u8
        };
        (0..self.width * self.height)
            .flat_map(|i| [code(r, i, 0.0), code(g, i, 0.0), code(b, i, 0.0), code(a, i, 1.0)])
            .collect()
    }

    /// 8-bit RGBA for looking at: 8-bit rasters as stored; float (EXR) rasters' colour channels
    /// sRGB-encoded from linear, clamped to [0, 1], NaN shown as 0.
    #[must_use]
    pub fn to_display_rgba8(&self) -> Vec<u8> {
        if self.levels_per_unit == 255.0 {
            return self.to_rgba8();
        }
        let encode = |v: f32| {
            let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
            if v <= 0.003_130_8 {
                12.92 * v
            } else {
                1.055 * v.powf(1.0 / 2.4) - 0.055
            }
        };
        let mut view = self.clone();
        for (name, values) in &mut view.channels {
            if name != "A" {
                values.iter_mut().for_each(|v| *v = encode(*v));
            }
        }
        view.to_rgba8()
    }

    /// The channel called `name`.
    #[must_use]
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }

    /// Reads a `.png` or `.exr` file.
    ///
    /// # Errors
    /// The file is missing, not decodable, or of another kind.
    pub fn read(path: &Path) -> Result<Self, DecodeError> {
        let err = |problem: String| DecodeError { path: path.to_path_buf(), problem };
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => {
                let bytes = crate::input::read_bytes(path, crate::input::Cap::Image)
                    .map_err(|e| err(e.to_string()))?;
                let image =
                    crate::input::picture::decode(&bytes, crate::input::picture::MAX_SIDE_PX, 1 << 28)
                        .map_err(err)?
                        .to_rgba8();
                let (w, h) = image.dimensions();
                Ok(Self::from_rgba8(w as usize, h as usize, image.as_raw()))
            }
            Some("exr") => {
                let bytes = crate::input::read_bytes(path, crate::input::Cap::Image)
                    .map_err(|e| err(e.to_string()))?;
                Self::read_exr(&bytes).map_err(err)
            }
            _ => Err(err("not a .png or .exr file".into())),
        }
    }

    /// Decodes an EXR, refusing from its headers alone an image whose layers are over
    /// [`MAX_EXR_SIDE_PX`] or hold more than [`MAX_EXR_SAMPLES`] samples: the decoder allocates
    /// every sample before reading any data, so a few hundred bytes declaring 100000×100000
    /// pixels would otherwise exhaust memory.
    fn read_exr(bytes: &[u8]) -> Result<Self, String> {
        use exr::prelude::*;
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
            .map_err(|e| e.to_string())?;
        let mut samples = 0u64;
        for header in meta.headers.iter() {
            let (w, h) = (header.layer_size.width(), header.layer_size.height());
            if w > MAX_EXR_SIDE_PX || h > MAX_EXR_SIDE_PX {
                return Err(format!("a layer of {w}×{h} pixels, over the cap of {MAX_EXR_SIDE_PX} per side"));
            }
            let channels = header.channels.list.len() as u64;
            samples = samples.saturating_add((w as u64 * h as u64).saturating_mul(channels));
        }
        if samples > MAX_EXR_SAMPLES {
            return Err(format!("{samples} samples in all, over the cap of {MAX_EXR_SAMPLES}"));
        }
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(bytes))
            .map_err(|e| e.to_string())?;
        let mut channels = Vec::new();
        let mut size = None;
        for layer in &image.layer_data {
            let (w, h) = (layer.size.width(), layer.size.height());
            if *size.get_or_insert((w, h)) != (w, h) {
                return Err("layers of different sizes".into());
            }
            let prefix = layer.attributes.layer_name.as_ref().map(|n| format!("{n}."));
            for channel in &layer.channel_data.list {
                let name = format!("{}{}", prefix.clone().unwrap_or_default(), channel.name);
                let values: Vec<f32> = match &channel.sample_data {
                    FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
                    FlatSamples::F32(v) => v.clone(),
                    FlatSamples::U32(v) => v.iter().map(|&x| x as f32).collect(),
                };
                channels.push((name, values));
            }
        }
        let (width, height) = size.ok_or("no layers")?;
        channels.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(Self { width, height, levels_per_unit: 1.0, channels })
    }
}
