//! Generates the small textures used by the standard shader library (`shaders/textures/`).
//!
//! Deterministic: the same bytes on every run and machine (no randomness, no clock), so the
//! committed PNGs can always be regenerated with
//!
//! ```text
//! cargo run --release --example make_textures
//! ```
//!
//! Both textures are 64x64 RGB, 8 bits per channel, and tile seamlessly (the shading language
//! repeats textures in s and t). They are laid out as 4x4 tiles of 16x16 texels with a 1-texel
//! grout line at the low edge of each tile:
//!
//! - `albedo.png` (sRGB colour): brushed-metal tiles alternating a warm and a cool tint, with
//!   streaks along s, and dark grout.
//! - `aniso.png` (data, not colour): r and g are the Ward roughness factors along the tangent and
//!   the bitangent (tiles alternate between "brushed along s" and "brushed along t"), b is the
//!   specular mask (1 on the tiles, low on the grout).

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

const SIZE: u32 = 64;
const TILE: u32 = 16;

/// A 32-bit integer hash (Wang/Jenkins style mixing), used as deterministic "noise".
fn hash(mut x: u32) -> u32 {
    x = (x ^ 61) ^ (x >> 16);
    x = x.wrapping_mul(9);
    x ^= x >> 4;
    x = x.wrapping_mul(0x27d4_eb2d);
    x ^= x >> 15;
    x
}

/// A value in [0, 1) from two integer coordinates and a seed.
fn rand01(a: u32, b: u32, seed: u32) -> f32 {
    let h = hash(a.wrapping_mul(73_856_093) ^ b.wrapping_mul(19_349_663) ^ seed.wrapping_mul(83_492_791));
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// Periodic 1-D value noise along `x` (period SIZE), smooth, in [0, 1).
fn streak(x: u32, row: u32, seed: u32) -> f32 {
    let cell = 8; // one value every 8 texels
    let i0 = x / cell;
    let i1 = (i0 + 1) % (SIZE / cell);
    let f = (x % cell) as f32 / cell as f32;
    let f = f * f * (3.0 - 2.0 * f);
    let a = rand01(i0, row, seed);
    let b = rand01(i1, row, seed);
    a + (b - a) * f
}

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn is_grout(x: u32, y: u32) -> bool {
    x % TILE == 0 || y % TILE == 0
}

fn tile_parity(x: u32, y: u32) -> u32 {
    (x / TILE + y / TILE) % 2
}

fn albedo() -> Vec<u8> {
    let mut data = Vec::with_capacity((SIZE * SIZE * 3) as usize);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let rgb = if is_grout(x, y) {
                [0.08, 0.07, 0.06]
            } else {
                let (tx, ty) = (x / TILE, y / TILE);
                let brushed_along_s = tile_parity(x, y) == 0;
                // streaks run along the brushing direction
                let s = if brushed_along_s { streak(x, y, 1) } else { streak(y, x, 2) };
                let tile_shade = 0.9 + 0.1 * rand01(tx, ty, 3);
                let shade = tile_shade * (0.8 + 0.2 * s);
                if brushed_along_s {
                    [0.85 * shade, 0.7 * shade, 0.5 * shade] // warm (brass-like)
                } else {
                    [0.6 * shade, 0.66 * shade, 0.72 * shade] // cool (steel-like)
                }
            };
            data.extend(rgb.iter().map(|&c| to_u8(c)));
        }
    }
    data
}

fn aniso() -> Vec<u8> {
    let mut data = Vec::with_capacity((SIZE * SIZE * 3) as usize);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let rgb = if is_grout(x, y) {
                [1.0, 1.0, 0.1] // rough and barely specular
            } else {
                let wobble = 0.1 * rand01(x / 4, y / 4, 4);
                if tile_parity(x, y) == 0 {
                    [0.1 + wobble, 0.7 + wobble, 1.0] // smooth along s, rough along t
                } else {
                    [0.7 + wobble, 0.1 + wobble, 0.9]
                }
            };
            data.extend(rgb.iter().map(|&c| to_u8(c)));
        }
    }
    data
}

fn write_png(path: &Path, data: &[u8], srgb: bool) -> Result<(), Box<dyn std::error::Error>> {
    let file = BufWriter::new(File::create(path)?);
    let mut encoder = png::Encoder::new(file, SIZE, SIZE);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    if srgb {
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    }
    let mut writer = encoder.write_header()?;
    writer.write_image_data(data)?;
    writer.finish()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders").join("textures");
    std::fs::create_dir_all(&dir)?;
    write_png(&dir.join("albedo.png"), &albedo(), true)?;
    write_png(&dir.join("aniso.png"), &aniso(), false)?;
    println!("wrote albedo.png and aniso.png to {}", dir.display());
    Ok(())
}
