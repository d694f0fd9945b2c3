//! The PNG preview: sRGB, clamped to [0, 1], 8 bit. For viewing only; the EXR is the data.

use std::io::BufWriter;
use std::path::Path;

use glam::Vec3;

pub fn srgb_encode(linear: f32) -> u8 {
    let c = if linear.is_finite() { linear.clamp(0.0, 1.0) } else { 0.0 };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

/// Writes `rgb` (row-major, `width x height`, linear) as an sRGB PNG.
pub fn write_rgb(path: &Path, width: u32, height: u32, rgb: &[Vec3]) -> Result<(), String> {
    let bytes: Vec<u8> = rgb.iter().flat_map(|c| [srgb_encode(c.x), srgb_encode(c.y), srgb_encode(c.z)]).collect();
    write_bytes(path, width, height, &bytes)
}

/// Writes 8-bit RGB bytes as a PNG.
pub fn write_bytes(path: &Path, width: u32, height: u32, bytes: &[u8]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut w = enc.write_header().map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    w.write_image_data(bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    w.finish().map_err(|e| format!("{}: cannot write: {e}", path.display()))
}
