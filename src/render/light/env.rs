//! Environment lighting from a lat-long (equirectangular) map, importance-sampled by
//! luminance.
//!
//! Mapping (documented in docs/SCENES.md): direction d (world, +y up) -> u = 0.5 +
//! atan2(d.x, -d.z) / 2pi, v = acos(d.y) / pi; u runs left to right, v top (zenith) to bottom.
//! The map is piecewise constant per texel, so sampling and lookup agree exactly.

use std::f32::consts::PI;
use std::path::Path;

use glam::{Vec2, Vec3};
use shadecut_runtime::texture::{Texture, TextureError};

use crate::render::sampling::{Distribution1D, luminance};

/// Bytes per texel of the map beside its image: the scaled texel (12) and its entry in a
/// row's f64 CDF (8), plus the row's f32 weights while the CDF is built (4).
const BYTES_PER_TEXEL: usize = 12 + 8 + 4;

pub struct EnvMap {
    width: usize,
    height: usize,
    texels: Vec<Vec3>,
    /// Row marginal and per-row conditionals of luminance x sin(theta).
    rows: Distribution1D,
    cols: Vec<Distribution1D>,
    pub scale: f32,
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EnvMap({}x{}, scale {})", self.width, self.height, self.scale)
    }
}

impl EnvMap {
    pub fn load(path: &Path, scale: f32) -> Result<EnvMap, TextureError> {
        EnvMap::load_within(path, scale, u64::MAX)
    }

    /// [`EnvMap::load`], refusing (before decoding) a map that would need more than `limit`
    /// bytes with its image.
    pub fn load_within(path: &Path, scale: f32, limit: u64) -> Result<EnvMap, TextureError> {
        let tex = Texture::load_within(path, limit, BYTES_PER_TEXEL as u64)?;
        let (w, h) = (tex.width(), tex.height());
        let texels = (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).map(|(i, j)| Vec3::from_array(tex.texel(i, j)) * scale).collect();
        Ok(EnvMap::from_texels(w, h, texels, scale))
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.width * self.height * BYTES_PER_TEXEL
    }

    /// `texels` already multiplied by `scale`.
    pub fn from_texels(width: usize, height: usize, texels: Vec<Vec3>, scale: f32) -> EnvMap {
        let mut cols = Vec::with_capacity(height);
        let mut row_weights = Vec::with_capacity(height);
        for j in 0..height {
            let sin_theta = (PI * (j as f32 + 0.5) / height as f32).sin();
            let w: Vec<f32> = (0..width).map(|i| luminance(texels[j * width + i]).max(0.0) * sin_theta).collect();
            let d = Distribution1D::new(&w);
            row_weights.push(d.total() as f32);
            cols.push(d);
        }
        EnvMap { width, height, texels, rows: Distribution1D::new(&row_weights), cols, scale }
    }

    fn texel_of(&self, d: Vec3) -> (usize, usize) {
        let uv = dir_to_uv(d);
        let i = ((uv.x * self.width as f32) as usize).min(self.width - 1);
        let j = ((uv.y * self.height as f32) as usize).min(self.height - 1);
        (i, j)
    }

    /// Radiance arriving from direction `d` (unit, pointing away from the scene).
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let (i, j) = self.texel_of(d);
        self.texels[j * self.width + i]
    }

    /// A direction drawn in proportion to luminance, with its solid-angle density.
    pub fn sample(&self, u: Vec2) -> (Vec3, f32) {
        let (j, rv) = self.rows.sample(u.y);
        let (i, ru) = self.cols[j].sample(u.x);
        let uv = Vec2::new((i as f32 + ru) / self.width as f32, (j as f32 + rv) / self.height as f32);
        let d = uv_to_dir(uv);
        (d, self.pdf(d))
    }

    /// Solid-angle density of [`EnvMap::sample`] at `d`.
    pub fn pdf(&self, d: Vec3) -> f32 {
        let (i, j) = self.texel_of(d);
        let p_uv = self.rows.pmf(j) * self.cols[j].pmf(i) * (self.width * self.height) as f32;
        // Uniform in (u, v) inside the texel, and dω = 2π² sinθ du dv. sinθ from x and z:
        // 1 - y² rounds to 0 within 3e-4 rad of the poles (a zero or wrong density there).
        let sin_theta = (d.x * d.x + d.z * d.z).sqrt();
        if sin_theta > 0.0 { p_uv / (2.0 * PI * PI * sin_theta) } else { 0.0 }
    }

    /// Mean radiance over the sphere (for light selection).
    pub fn mean_luminance(&self) -> f32 {
        let mut sum = 0.0f64;
        let mut wsum = 0.0f64;
        for j in 0..self.height {
            let s = (PI * (j as f32 + 0.5) / self.height as f32).sin() as f64;
            for i in 0..self.width {
                sum += luminance(self.texels[j * self.width + i]) as f64 * s;
                wsum += s;
            }
        }
        if wsum > 0.0 { (sum / wsum) as f32 } else { 0.0 }
    }
}

pub fn dir_to_uv(d: Vec3) -> Vec2 {
    let u = 0.5 + d.x.atan2(-d.z) / (2.0 * PI);
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    Vec2::new(u.clamp(0.0, 1.0), v.clamp(0.0, 1.0))
}

pub fn uv_to_dir(uv: Vec2) -> Vec3 {
    let phi = (uv.x - 0.5) * 2.0 * PI;
    let theta = uv.y * PI;
    let (st, ct) = theta.sin_cos();
    Vec3::new(st * phi.sin(), ct, -st * phi.cos())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampling::Rng;

    #[test]
    fn uv_round_trip() {
        for &(u, v) in &[(0.1f32, 0.2f32), (0.5, 0.5), (0.9, 0.8), (0.26, 0.01)] {
            let d = uv_to_dir(Vec2::new(u, v));
            let back = dir_to_uv(d);
            assert!((back - Vec2::new(u, v)).length() < 1e-5, "{u},{v} -> {back:?}");
        }
    }

    /// The estimator radiance / pdf of sampled directions integrates the map: it must give
    /// the same integral as uniform sphere sampling.
    #[test]
    fn importance_sampling_is_unbiased() {
        let (w, h) = (16, 8);
        let texels: Vec<Vec3> = (0..w * h).map(|k| Vec3::splat(if k % 5 == 0 { 10.0 } else { 0.5 + (k % 3) as f32 })).collect();
        let env = EnvMap::from_texels(w, h, texels, 1.0);
        let mut rng = Rng::new(3, 0, 0);
        let n = 200_000;
        let mut is = 0.0f64;
        let mut uni = 0.0f64;
        for _ in 0..n {
            let (d, pdf) = env.sample(rng.uniform2());
            assert!(pdf > 0.0);
            is += (env.radiance(d).x / pdf) as f64;
            let z = 1.0 - 2.0 * rng.uniform();
            let phi = 2.0 * PI * rng.uniform();
            let r = (1.0 - z * z).max(0.0).sqrt();
            uni += (env.radiance(Vec3::new(r * phi.cos(), z, r * phi.sin())).x * 4.0 * PI) as f64;
        }
        let (is, uni) = (is / n as f64, uni / n as f64);
        assert!((is - uni).abs() / uni < 0.02, "importance {is} vs uniform {uni}");
    }
}
