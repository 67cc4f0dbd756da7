//! Linear RGB images: the EXR the renderer writes and `compare` reads, and the sRGB PNG
//! preview.

use crate::sys::atomic_file::write_atomically_by;
use anyhow::{Context, Result, bail};
use std::io::BufWriter;
use std::path::Path;

/// A linear-RGB f32 image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixel values, `width * height` of them.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// An all-black image.
    pub fn black(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    /// The pixel at (x, y).
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Sets the pixel at (x, y).
    pub fn set(&mut self, x: u32, y: u32, value: [f32; 3]) {
        self.pixels[y as usize * self.width as usize + x as usize] = value;
    }

    /// Per-channel mean over all pixels.
    pub fn mean(&self) -> [f64; 3] {
        let mut sum = [0.0f64; 3];
        for p in &self.pixels {
            for c in 0..3 {
                sum[c] += f64::from(p[c]);
            }
        }
        sum.map(|s| s / self.pixels.len().max(1) as f64)
    }

    /// Writes a linear RGB f32 OpenEXR file.
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        exr::prelude::write_rgb_file(path, self.width as usize, self.height as usize, |x, y| {
            let p = self.pixels[y * self.width as usize + x];
            (p[0], p[1], p[2])
        })
        .with_context(|| format!("cannot write {}", path.display()))
    }

    /// Reads the first RGB(A) layer of an OpenEXR file.
    pub fn read_exr(path: &Path) -> Result<Self> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        check_decoded_size(&bytes)
            .with_context(|| format!("cannot read EXR file {}", path.display()))?;
        use exr::prelude::{ReadChannels, ReadLayers};
        // Decoded from the bytes already read for the size check, not read again.
        let image = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .rgba_channels(
                |resolution, _| Image::black(resolution.width() as u32, resolution.height() as u32),
                |image: &mut Image, position, (r, g, b, _a): (f32, f32, f32, f32)| {
                    image.set(position.x() as u32, position.y() as u32, [r, g, b]);
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(bytes))
            .with_context(|| format!("cannot read EXR file {}", path.display()))?;
        Ok(image.layer_data.channel_data.pixels)
    }

    /// Reads the channels `{layer}.R`, `{layer}.G`, `{layer}.B` of an OpenEXR file's first
    /// layer (the `variance` layer wavepath writes, say), or `None` if it has none.
    pub fn read_exr_layer(path: &Path, layer: &str) -> Result<Option<Self>> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let data = decode_exr_layer(&bytes)
            .with_context(|| format!("cannot read EXR file {}", path.display()))?;
        let channel = |c: &str| {
            let name = format!("{layer}.{c}");
            data.channel_data
                .list
                .iter()
                .find(|ch| ch.name.to_string() == name)
                .map(|ch| ch.sample_data.values_as_f32().collect::<Vec<f32>>())
        };
        let (Some(r), Some(g), Some(b)) = (channel("R"), channel("G"), channel("B")) else {
            return Ok(None);
        };
        let (width, height) = (data.size.width() as u32, data.size.height() as u32);
        let pixels = (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect();
        Ok(Some(Self {
            width,
            height,
            pixels,
        }))
    }

    /// Writes an 8-bit sRGB PNG preview (values clamped to [0, 1], then sRGB-encoded).
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let bytes: Vec<u8> = self
            .pixels
            .iter()
            .flat_map(|p| p.map(encode_srgb))
            .collect();
        write_srgb8_png(path, self.width, self.height, &bytes)
    }

    /// Fails unless `other` has the same resolution.
    pub fn check_same_size(&self, other: &Image) -> Result<()> {
        if (self.width, self.height) != (other.width, other.height) {
            bail!(
                "images differ in size: {}x{} vs {}x{}",
                self.width,
                self.height,
                other.width,
                other.height
            );
        }
        Ok(())
    }
}

/// The most bytes one byte of an EXR file can decompress to: deflate (ZIP) tops out at about
/// 1032 : 1, and the other lossless codecs below that.
const MAX_EXPANSION: u128 = 1100;

/// Fails if the header of the EXR file `bytes` declares more pixel data than a file of that
/// length can hold. The decoder allocates what the header declares before reading any
/// pixel, so without this a corrupted or hostile 400-byte header asking for 10^11 bytes
/// aborts the process (found by fuzz/film_exr).
pub fn check_decoded_size(bytes: &[u8]) -> Result<()> {
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .context("cannot decode the EXR header")?;
    let declared: u128 = meta
        .headers
        .iter()
        .map(|h| {
            h.layer_size.width() as u128
                * h.layer_size.height() as u128
                * h.channels.bytes_per_pixel as u128
        })
        .sum();
    let limit = MAX_EXPANSION * bytes.len() as u128 + 65_536;
    if declared > limit {
        bail!(
            "its header declares {declared} bytes of pixels, more than a file of {} bytes can \
             hold (truncated or corrupted?)",
            bytes.len()
        );
    }
    Ok(())
}

/// The first valid layer of an OpenEXR file's bytes, with all its channels and attributes.
pub fn decode_exr_layer(
    bytes: &[u8],
) -> Result<exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>> {
    use exr::prelude::{ReadChannels, ReadLayers};
    check_decoded_size(bytes)?;
    Ok(exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))?
        .layer_data)
}

/// A linear value as an 8-bit sRGB code (IEC 61966-2-1 transfer function).
pub fn encode_srgb(linear: f32) -> u8 {
    let v = if linear.is_nan() {
        0.0
    } else {
        linear.clamp(0.0, 1.0)
    };
    let encoded = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (encoded * 255.0 + 0.5) as u8
}

/// Writes `bytes` (8-bit sRGB, RGB, row by row from the top) as a PNG, atomically
/// ([`write_atomically_by`]): a kill or a full disk leaves the old file or none, never a
/// truncated one, and a failed write is an error.
pub fn write_srgb8_png(path: &Path, width: u32, height: u32, bytes: &[u8]) -> Result<()> {
    write_atomically_by(path, |file| {
        let mut encoder = png::Encoder::new(BufWriter::new(file), width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(bytes)?;
        // Finishing flushes the buffer into the file, so its errors are the write's.
        writer.finish()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_endpoints_and_midpoint() {
        assert_eq!(encode_srgb(0.0), 0);
        assert_eq!(encode_srgb(1.0), 255);
        // Code 128 is ((128/255 + 0.055) / 1.055)^2.4 = 0.215 86 linear.
        assert_eq!(encode_srgb(0.215_86), 128);
        assert_eq!(encode_srgb(f32::NAN), 0);
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("a.exr");
        let mut image = Image::black(3, 2);
        image.set(2, 1, [1.5, -0.25, 1e-7]);
        image.set(0, 0, [18.387, 13.9873, 6.75357]);
        image.write_exr(&path).expect("write");
        assert_eq!(Image::read_exr(&path).expect("read"), image);
    }
}
