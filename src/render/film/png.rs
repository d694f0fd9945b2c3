//! The PNG preview: sRGB, clamped to [0, 1], 8 bit. For viewing only; the EXR is the data.

use std::path::Path;

use glam::Vec3;

use super::FilmError;

pub fn srgb_encode(linear: f32) -> u8 {
    let c = if linear.is_finite() { linear.clamp(0.0, 1.0) } else { 0.0 };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

/// Writes `rgb` (row-major, `width x height`, linear) as an sRGB PNG.
pub fn write_rgb(path: &Path, width: u32, height: u32, rgb: &[Vec3]) -> Result<(), FilmError> {
    write_bytes(path, width, height, &srgb_bytes(rgb))
}

fn srgb_bytes(rgb: &[Vec3]) -> Vec<u8> {
    rgb.iter().flat_map(|c| [srgb_encode(c.x), srgb_encode(c.y), srgb_encode(c.z)]).collect()
}

/// Writes 8-bit RGB bytes as a PNG.
pub fn write_bytes(path: &Path, width: u32, height: u32, bytes: &[u8]) -> Result<(), FilmError> {
    crate::output::write_atomically(path, |file| encode(file, width, height, bytes)).map_err(|e| FilmError::io(path, "cannot write", e))
}

/// `rgb` as an sRGB PNG file's bytes, in memory (the look page's image).
pub fn encode_rgb(width: u32, height: u32, rgb: &[Vec3]) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    encode(&mut out, width, height, &srgb_bytes(rgb))?;
    Ok(out)
}

fn encode(file: impl std::io::Write, width: u32, height: u32, bytes: &[u8]) -> std::io::Result<()> {
    let mut enc = png::Encoder::new(file, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    w.write_image_data(bytes).map_err(std::io::Error::other)?;
    w.finish().map_err(std::io::Error::other)
}

/// A false-colour picture of one single-channel AOV (blue = smallest, red = largest, a
/// "turbo"-like ramp), as in the lightcuts papers' cut-size figures. Returns the range.
pub fn write_false_colour(path: &Path, film: &super::Film, aov: super::Aov) -> Result<(f32, f32), FilmError> {
    let data = film.aovs.iter().find(|(a, _)| *a == aov).map(|(_, c)| &c[0]).ok_or(FilmError::MissingAov(aov.name()))?;
    let lo = data.iter().copied().filter(|x| x.is_finite()).fold(f32::INFINITY, f32::min);
    let hi = data.iter().copied().filter(|x| x.is_finite()).fold(f32::NEG_INFINITY, f32::max);
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
    let bytes: Vec<u8> = data
        .iter()
        .flat_map(|&x| {
            let t = if hi > lo && x.is_finite() { ((x - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.0 };
            ramp(t)
        })
        .collect();
    write_bytes(path, film.window.width(), film.window.height(), &bytes)?;
    Ok((lo, hi))
}

/// Blue - cyan - green - yellow - red.
fn ramp(t: f32) -> [u8; 3] {
    let stops = [[0.19, 0.07, 0.23], [0.10, 0.55, 0.95], [0.15, 0.90, 0.55], [0.95, 0.85, 0.15], [0.80, 0.10, 0.05]];
    let x = t * (stops.len() - 1) as f32;
    let i = (x as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let c: [f32; 3] = std::array::from_fn(|k| stops[i][k] * (1.0 - f) + stops[i + 1][k] * f);
    c.map(|v| (v * 255.0 + 0.5) as u8)
}
