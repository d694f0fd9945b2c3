//! The error measures of issue 13 between an image and a reference (EXR files of the same
//! size): the mean per channel (relative to the reference's), and the relative error of the
//! luminance of 8x8-pixel block means (mean over the blocks, 95th percentile, maximum, and the
//! share of blocks above 3%), for docs/PERFORMANCE.md.
//!
//! Run: `cargo run --release --example block_error -- IMAGE.exr REFERENCE.exr`

use shadecut::render::film::exr;
use shadecut::render::sampling::luminance;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [image, reference] = args.as_slice() else {
        eprintln!("usage: block_error IMAGE.exr REFERENCE.exr");
        std::process::exit(2);
    };
    let read = |p: &str| exr::read(std::path::Path::new(p)).unwrap_or_else(|e| panic!("{e}"));
    let (a, b) = (read(image), read(reference));
    let (w, h) = (a.window.width() as usize, a.window.height() as usize);
    assert_eq!((w, h), (b.window.width() as usize, b.window.height() as usize), "the images differ in size");
    let (a, b) = (a.rgb().expect("RGB"), b.rgb().expect("RGB"));
    let mean = |v: &[glam::Vec3]| v.iter().fold(glam::DVec3::ZERO, |s, c| s + c.as_dvec3()) / v.len() as f64;
    let (ma, mb) = (mean(&a), mean(&b));
    let rel = (ma / mb - glam::DVec3::ONE) * 100.0;
    println!("mean: image {:.5} {:.5} {:.5}, reference {:.5} {:.5} {:.5}, difference {:+.2}% {:+.2}% {:+.2}%", ma.x, ma.y, ma.z, mb.x, mb.y, mb.z, rel.x, rel.y, rel.z);
    // Off the light: pixels whose reference luminance is below 2 (whether an eye ray hits
    // the light's edge dominates the mean of a small image).
    let off: Vec<(glam::Vec3, glam::Vec3)> = a.iter().zip(&b).filter(|(_, r)| luminance(**r) < 2.0).map(|(x, r)| (*x, *r)).collect();
    let (oa, ob) = (mean(&off.iter().map(|p| p.0).collect::<Vec<_>>()), mean(&off.iter().map(|p| p.1).collect::<Vec<_>>()));
    let orel = (oa / ob - glam::DVec3::ONE) * 100.0;
    println!("mean off the light ({} pixels): difference {:+.2}% {:+.2}% {:+.2}%", off.len(), orel.x, orel.y, orel.z);
    let mut errors = Vec::new();
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let (mut sa, mut sb) = (0.0f64, 0.0f64);
            for y in by * 8..by * 8 + 8 {
                for x in bx * 8..bx * 8 + 8 {
                    sa += luminance(a[y * w + x]) as f64;
                    sb += luminance(b[y * w + x]) as f64;
                }
            }
            if sb > 1e-3 * 64.0 {
                errors.push((sa / sb - 1.0).abs());
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let avg = errors.iter().sum::<f64>() / n as f64;
    let above = errors.iter().filter(|&&e| e > 0.03).count();
    println!("8x8 blocks: {n}, mean relative error {:.2}%, p95 {:.2}%, max {:.2}%, {above} above 3%", 100.0 * avg, 100.0 * errors[(n * 95 / 100).min(n - 1)], 100.0 * errors[n - 1]);
}
