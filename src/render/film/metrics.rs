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
    /// Fraction of (counted) pixels whose relative error exceeds the given threshold (a NaN
    /// error counts as above it).
    pub fraction_above: f64,
    /// Relative difference of the image means per channel.
    pub mean_difference: [f64; 3],
    /// Pixels whose relative error was taken: those with reference luminance above `floor`
    /// (a NaN reference pixel is not). Zero means the relative figures compared nothing.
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
            // NaN (a NaN pixel in the image) is an error above every threshold.
            if !(rel <= threshold) {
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

/// Relative error of block means: the image and the reference are averaged over
/// `block`×`block` tiles (the last row and column of tiles may be smaller), and each tile's
/// relative luminance error is taken where the reference tile's mean luminance exceeds
/// `floor`. Block means average out pixel noise, so this shows bias (a shifted or blurred
/// image) that the per-pixel figures hide under noise.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BlockError {
    pub mean_relative: f64,
    pub max_relative: f64,
    /// Tiles whose relative error was taken.
    pub blocks_counted: usize,
}

/// [`BlockError`] of `image` against `reference`, both `width` pixels wide and of the same size.
pub fn block_error(image: &[Vec3], reference: &[Vec3], width: usize, block: usize, floor: f32) -> BlockError {
    assert_eq!(image.len(), reference.len(), "images of different sizes");
    let (width, block) = (width.max(1), block.max(1));
    let height = image.len() / width;
    let (mut sum, mut max, mut counted) = (0.0f64, 0.0f64, 0usize);
    for by in (0..height).step_by(block) {
        for bx in (0..width).step_by(block) {
            let (mut a, mut b) = (0.0f64, 0.0f64);
            let mut n = 0usize;
            for y in by..(by + block).min(height) {
                for x in bx..(bx + block).min(width) {
                    a += luminance(image[y * width + x]) as f64;
                    b += luminance(reference[y * width + x]) as f64;
                    n += 1;
                }
            }
            let (a, b) = (a / n as f64, b / n as f64);
            if b > floor as f64 {
                let rel = (a - b).abs() / b;
                // A NaN tile is an error larger than any other.
                let rel = if rel.is_nan() { f64::INFINITY } else { rel };
                sum += rel;
                max = max.max(rel);
                counted += 1;
            }
        }
    }
    BlockError { mean_relative: sum / counted.max(1) as f64, max_relative: max, blocks_counted: counted }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gray(v: f32) -> Vec3 {
        Vec3::splat(v)
    }

    /// Luminance of a gray pixel is its value (the Rec. 709 weights sum to 1) up to f32
    /// rounding, so the expected figures below are worked out by hand on the values.
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-6 * b.abs().max(1.0)
    }

    const REFERENCE: [f32; 4] = [1.0, 2.0, 0.0005, 4.0];
    const IMAGE: [f32; 4] = [1.1, 2.0, 0.5, 3.0];

    #[test]
    fn hand_computed_errors() {
        let (a, b) = (IMAGE.map(gray), REFERENCE.map(gray));
        let e = compare(&a, &b, 0.2, 1e-3);
        // Pixel 2's reference (0.0005) is below the floor: three pixels have relative errors
        // 0.1, 0 and 0.25; only the last is above 0.2.
        assert_eq!(e.pixels_counted, 3, "{e:?}");
        assert!(close(e.mean_relative, (0.1 + 0.0 + 0.25) / 3.0), "{e:?}");
        assert!(close(e.fraction_above, 1.0 / 3.0), "{e:?}");
        // RMSE over all 4 pixels and 3 channels: per-channel differences 0.1, 0, 0.4995, 1.
        let rmse = ((3.0 * (0.01 + 0.4995f64 * 0.4995 + 1.0)) / 12.0).sqrt();
        assert!(close(e.rmse, rmse), "{e:?} vs {rmse}");
        // Means: 6.6 against 7.0005 in every channel.
        for d in e.mean_difference {
            assert!(close(d, (6.6 - 7.0005) / 7.0005), "{e:?}");
        }
        // A lower threshold counts the 0.1 error too; a higher one neither.
        assert!(close(compare(&a, &b, 0.05, 1e-3).fraction_above, 2.0 / 3.0));
        assert_eq!(compare(&a, &b, 0.3, 1e-3).fraction_above, 0.0);
    }

    #[test]
    fn the_floor_leaves_out_dark_reference_pixels() {
        let (a, b) = (IMAGE.map(gray), REFERENCE.map(gray));
        // Only the references 2 and 4 are above 1.5: errors 0 and 0.25.
        let e = compare(&a, &b, 0.2, 1.5);
        assert_eq!(e.pixels_counted, 2, "{e:?}");
        assert!(close(e.mean_relative, 0.125), "{e:?}");
        assert!(close(e.fraction_above, 0.5), "{e:?}");
        // The floor does not touch the RMSE or the means.
        let all = compare(&a, &b, 0.2, 1e-3);
        assert_eq!((e.rmse, e.mean_difference), (all.rmse, all.mean_difference));
        // Above every reference: nothing is counted, and the relative figures say 0.
        let none = compare(&a, &b, 0.2, 10.0);
        assert_eq!((none.pixels_counted, none.mean_relative, none.fraction_above), (0, 0.0, 0.0));
    }

    #[test]
    fn nan_pixels_are_errors_not_skipped() {
        let b = REFERENCE.map(gray);
        let mut a = REFERENCE.map(gray);
        a[0] = Vec3::new(f32::NAN, 1.0, 1.0);
        let e = compare(&a, &b, 0.2, 1e-3);
        // A NaN in the image is counted, above the threshold, and poisons the means.
        assert_eq!(e.pixels_counted, 3, "{e:?}");
        assert!(close(e.fraction_above, 1.0 / 3.0), "{e:?}");
        assert!(e.mean_relative.is_nan() && e.rmse.is_nan(), "{e:?}");
        assert!(e.mean_difference[0].is_nan() && close(e.mean_difference[1], 0.0), "{e:?}");
        // A NaN in the reference has no relative error to take: it is not counted.
        let e = compare(&b, &a, 0.2, 1e-3);
        assert_eq!(e.pixels_counted, 2, "{e:?}");
        assert!(e.rmse.is_nan(), "{e:?}");
        assert_eq!(e.fraction_above, 0.0, "{e:?}");
    }

    #[test]
    fn identical_and_empty_images() {
        let b = REFERENCE.map(gray);
        let e = compare(&b, &b, 0.0, 1e-3);
        assert_eq!(e, ImageError { pixels_counted: 3, ..ImageError::default() });
        let e = compare(&[], &[], 0.02, 1e-3);
        assert_eq!(e, ImageError::default(), "an empty comparison counts nothing");
    }

    #[test]
    fn block_means_hide_noise_but_not_bias() {
        // A 4x2 image in two 2x2 tiles: tile 0 is noise around the reference (mean exact),
        // tile 1 is 10% high everywhere.
        let reference = [1.0, 1.0, 2.0, 2.0, 1.0, 1.0, 2.0, 2.0].map(gray);
        let image = [0.5, 1.5, 2.2, 2.2, 1.5, 0.5, 2.2, 2.2].map(gray);
        let e = block_error(&image, &reference, 4, 2, 1e-3);
        assert_eq!(e.blocks_counted, 2, "{e:?}");
        assert!(close(e.max_relative, 0.1), "{e:?}");
        assert!(close(e.mean_relative, 0.05), "{e:?}");
        // Per pixel the noise shows: the mean relative error is far above the blocks'.
        assert!(compare(&image, &reference, 0.2, 1e-3).mean_relative > 0.2);
        // Edge tiles are smaller (3 wide: tiles of 2 and 1 columns); dark tiles are left out.
        let e = block_error(&[gray(1.0), gray(2.0), gray(0.0)], &[gray(1.0), gray(1.0), gray(0.0)], 3, 2, 1e-3);
        assert_eq!(e.blocks_counted, 1, "{e:?}");
        assert!(close(e.max_relative, 0.5), "{e:?}");
        // A NaN tile is the largest error.
        let e = block_error(&[gray(f32::NAN)], &[gray(1.0)], 1, 8, 1e-3);
        assert_eq!(e.max_relative, f64::INFINITY);
    }
}
