//! Image error metrics against a reference: what the accuracy/time sweep reports.

use glam::{DVec3, Vec3};

use crate::render::sampling::luminance;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImageError {
    /// Root mean square error over pixels and channels.
    pub rmse: f64,
    /// Mean over pixels of |luminance difference| / reference luminance (pixels whose
    /// reference luminance is below `floor` are left out).
    pub mean_relative: f64,
    /// Fraction of (counted) pixels whose relative error exceeds the given threshold.
    pub fraction_above: f64,
    /// Relative difference of the image means per channel.
    pub mean_difference: [f64; 3],
    pub pixels_counted: usize,
}

/// Compares `image` with `reference` (same size). `threshold` is the relative error whose
/// exceedance is counted; `floor` the smallest reference luminance a relative error is
/// taken at.
pub fn compare(image: &[Vec3], reference: &[Vec3], threshold: f64, floor: f32) -> ImageError {
    assert_eq!(image.len(), reference.len(), "images of different sizes");
    let n = image.len().max(1);
    let mut se = 0.0f64;
    let mut rel_sum = 0.0f64;
    let mut above = 0usize;
    let mut counted = 0usize;
    let (mut sum_a, mut sum_b) = (DVec3::ZERO, DVec3::ZERO);
    for (a, b) in image.iter().zip(reference) {
        let d = (*a - *b).as_dvec3();
        se += d.length_squared();
        sum_a += a.as_dvec3();
        sum_b += b.as_dvec3();
        let lb = luminance(*b);
        if lb > floor {
            let rel = ((luminance(*a) - lb).abs() / lb) as f64;
            rel_sum += rel;
            counted += 1;
            if rel > threshold {
                above += 1;
            }
        }
    }
    let md = (sum_a - sum_b) / sum_b.max(DVec3::splat(1e-300));
    ImageError {
        rmse: (se / (3 * n) as f64).sqrt(),
        mean_relative: rel_sum / counted.max(1) as f64,
        fraction_above: above as f64 / counted.max(1) as f64,
        mean_difference: md.to_array(),
        pixels_counted: counted,
    }
}
