//! Random numbers and the sampling routines every integrator shares.
//!
//! Determinism: a [`Rng`] is seeded from (seed, stream, index) by hashing, never from the
//! thread that runs it, so an image is the same bits for any thread count or crop.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Rec. 709 luminance of linear RGB: what light selection, cut thresholds and image metrics
/// weigh colours by.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// SplitMix64 finalizer: a bijective 64-bit mix.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A hashed choice between two children by weight: 0 with probability `wa / (wa + wb)`
/// (always when `wb` is not positive, never when only `wa` is not), from the top 53 bits of
/// the hash `h` as a uniform number.
pub fn choose_by_weight(h: u64, wa: f64, wb: f64) -> usize {
    if wb <= 0.0 {
        return 0;
    }
    if wa <= 0.0 {
        return 1;
    }
    let u = (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    if u < wa / (wa + wb) { 0 } else { 1 }
}

/// Stream tags keep the random sequences of different phases apart.
pub mod stream {
    /// Eye samples, index `(pixel << SAMPLE_BITS) | sample` (see [`super::MAX_SPP`]).
    pub const CAMERA: u64 = 1;
    pub const VPL_DIRECT: u64 = 2;
    pub const VPL_INDIRECT: u64 = 3;
    pub const LIGHT_TREE: u64 = 4;
    pub const GATHER_TREE: u64 = 5;
    /// Photon paths (global or progressive map), index `(pass << 32) | photon`.
    pub const PHOTON: u64 = 6;
    /// Caustic photon paths, indexed as [`PHOTON`].
    pub const PHOTON_CAUSTIC: u64 = 7;
}

/// The bits of a pixel's eye-sample number in the camera stream's index.
pub const SAMPLE_BITS: u32 = 24;

/// The most eye rays per pixel a render draws (SPPM: over all its passes), for every
/// integrator: sample numbers from 2^24 on run into the next pixel's index, and the two
/// pixels would draw the same rays. The scene loader refuses `spp` above it.
pub const MAX_SPP: u32 = 1 << SAMPLE_BITS;

/// Why `spp` eye rays per pixel cannot be rendered (more than [`MAX_SPP`]), naming where the
/// number was `given` (e.g. `--spp 20000000`); `None` when they can.
pub fn too_many_samples(given: &str, spp: u32) -> Option<String> {
    (spp > MAX_SPP).then(|| format!("{given}: more than 2^24 = {MAX_SPP} eye rays per pixel; a pixel's samples are numbered in 24 bits, and more would draw the next pixel's rays"))
}

/// A small, fast generator (xoshiro128+ style state advanced by SplitMix64 steps).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// The generator for item `index` of stream `stream` under `seed`.
    pub fn new(seed: u64, stream: u64, index: u64) -> Rng {
        Rng { state: mix64(mix64(seed ^ mix64(stream.wrapping_mul(0x9e37_79b9_7f4a_7c15))) ^ index) }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform in [0, 1): 24 random bits, so 1.0 is never returned.
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    #[inline]
    pub fn uniform2(&mut self) -> Vec2 {
        let a = self.uniform();
        Vec2::new(a, self.uniform())
    }
}

/// An orthonormal basis around a unit vector (Duff et al. 2017: no division by a small
/// number, no special case at the poles).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// Concentric map of the unit square onto the unit disk (Shirley-Chiu).
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() { (o.x, PI / 4.0 * (o.y / o.x)) } else { (o.y, PI / 2.0 - PI / 4.0 * (o.x / o.y)) };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction about `n`; its density is `cos / PI`.
pub fn cosine_hemisphere(n: Vec3, u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    let (t, b) = basis(n);
    (t * d.x + b * d.y + n * z).normalize()
}

/// Uniform point on a triangle, as barycentric weights (b1, b2) of v1 and v2.
pub fn triangle_barycentric(u: Vec2) -> Vec2 {
    let s = u.x.sqrt();
    Vec2::new(1.0 - s, u.y * s)
}

/// Power heuristic with beta = 2 (Veach).
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let a = pdf_a * pdf_a;
    let b = pdf_b * pdf_b;
    if a + b > 0.0 && a.is_finite() { a / (a + b) } else if a.is_infinite() { 1.0 } else { 0.0 }
}

/// A piecewise-constant distribution over `n` bins of [0, 1).
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// Cumulative weights, `cdf[0] = 0`, `cdf[n] = 1`.
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution1D {
    /// Bins of zero weight are never sampled; all-zero weights sample uniformly.
    pub fn new(weights: &[f32]) -> Distribution1D {
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut sum = 0.0f64;
        cdf.push(0.0);
        for &w in weights {
            sum += if w.is_finite() && w > 0.0 { w as f64 } else { 0.0 };
            cdf.push(sum);
        }
        let total = sum;
        if total > 0.0 {
            cdf.iter_mut().for_each(|c| *c /= total);
        } else {
            let n = weights.len().max(1) as f64;
            cdf.iter_mut().enumerate().for_each(|(i, c)| *c = i as f64 / n);
        }
        Distribution1D { cdf, total }
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The sum of the weights.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of bin `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        (self.cdf[i + 1] - self.cdf[i]) as f32
    }

    /// A bin drawn with probability `pmf`, and `u` remapped to [0, 1) inside it.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let u = u as f64;
        // The first bin whose upper cdf exceeds u.
        let i = self.cdf[1..].partition_point(|&c| c <= u).min(self.len() - 1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let rem = if width > 0.0 { ((u - self.cdf[i]) / width).clamp(0.0, 1.0 - f64::EPSILON) } else { 0.5 };
        (i, rem as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_depends_on_every_key_and_not_on_order() {
        // All distinct, not only neighbours: `dedup` alone misses a repeat two indices apart.
        let a: Vec<u64> = (0..16).map(|i| Rng::new(7, 1, i).next_u64()).collect();
        let mut b = a.clone();
        b.sort_unstable();
        b.dedup();
        assert_eq!(a.len(), b.len(), "two indices gave the same first draw: {a:x?}");
        assert_ne!(Rng::new(7, 1, 0).next_u64(), Rng::new(8, 1, 0).next_u64());
        assert_ne!(Rng::new(7, 1, 0).next_u64(), Rng::new(7, 2, 0).next_u64());
        assert_eq!(Rng::new(7, 1, 3).next_u64(), Rng::new(7, 1, 3).next_u64());
    }

    #[test]
    fn uniform_stays_below_one() {
        let mut r = Rng::new(0, 0, 0);
        for _ in 0..100_000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
        }
    }

    #[test]
    fn basis_is_orthonormal_at_the_poles_too() {
        for n in [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.3, -0.4, 0.866).normalize(), Vec3::new(1e-8, 0.0, -1.0).normalize()] {
            let (t, b) = basis(n);
            for (x, y) in [(t, b), (t, n), (b, n)] {
                assert!(x.dot(y).abs() < 1e-5, "{n:?}");
            }
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn distribution_samples_in_proportion() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert_eq!(d.pmf(1), 0.0);
        let mut counts = [0usize; 3];
        let mut r = Rng::new(1, 2, 3);
        for _ in 0..40_000 {
            counts[d.sample(r.uniform()).0] += 1;
        }
        assert_eq!(counts[1], 0);
        let ratio = counts[2] as f64 / counts[0] as f64;
        assert!((ratio - 3.0).abs() < 0.15, "{ratio}");
    }
}
