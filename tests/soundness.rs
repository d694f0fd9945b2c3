//! For every shader of the library: random boxes (from tiny to large), points sampled inside
//! them with the corners first, and the point values must lie inside the s2 and s3 bounds.
//! Parameters are drawn too, since a material instance can bind any values.

mod common;

use shadecut::abi::Variant;
use shadecut::testkit::soundness::{Rng, check_box, random_boxes};

const BOXES: usize = 600;
const SAMPLES: usize = 64;

fn check_variant(variant: Variant, seed: u64) {
    let mut failures = Vec::new();
    for shader in common::library() {
        let mut rng = Rng::new(seed);
        for k in 0..BOXES {
            let boxes = random_boxes(&mut rng, variant);
            let params = common::random_params(&shader, &mut rng, k);
            if let Err(v) = check_box(&shader, variant, &boxes, &params, SAMPLES, &mut rng) {
                failures.push(format!("{}: {v:?} with params {params:?}", shader.file));
                break;
            }
        }
    }
    assert!(failures.is_empty(), "{} unsound shader(s):\n{}", failures.len(), failures.join("\n\n"));
}

#[test]
fn s2_bounds_contain_point_values_for_every_library_shader() {
    check_variant(Variant::S2, 2);
}

#[test]
fn s3_bounds_contain_point_values_for_every_library_shader() {
    check_variant(Variant::S3, 3);
}

#[test]
fn s2_of_a_degenerate_box_is_the_point_value() {
    // A box that is a single point must bound exactly that point's value (up to rounding).
    let mut rng = Rng::new(7);
    for shader in common::library() {
        let params = shader.default_params();
        for _ in 0..20 {
            let x = shadecut::testkit::soundness::random_point(&mut rng);
            let boxes = shadecut::abi::BoxInputs::from_point(&x);
            let report = check_box(&shader, Variant::S2, &boxes, &params, 1, &mut rng).unwrap_or_else(|v| panic!("{}: {v:?}", shader.file));
            for c in 0..3 {
                let (lo, hi) = (report.lo[c], report.hi[c]);
                let v = report.sampled_min[c];
                if v.is_finite() {
                    // Within a few ulps of relative width: the intervals are outward-rounded points.
                    let tol = 1e-4 * v.abs().max(1e-3);
                    assert!(hi - lo <= tol, "{}: point box gave [{lo}, {hi}] around {v}", shader.file);
                }
            }
        }
    }
}

#[test]
fn dot_of_normalized_vectors_stays_within_the_assumed_range() {
    // The compiler's `assume` for dot(normalize a, normalize b) claims |s1| <= 1 + 2^-20; check
    // the binary32 point computation on vectors of every magnitude, subnormal to huge.
    let shader = shadecut::compile::compile_source("unit.sl", "color f() { return color(dot(normalize(P), normalize(-Ng)), dot(normalize(P), normalize(P)), 0); }", None).unwrap_or_else(|e| panic!("{e}"));
    let bound = 1.0 + f32::powi(2.0, -20);
    let mut rng = Rng::new(99);
    let mut worst = 0f32;
    for _ in 0..200_000 {
        let mut x = shadecut::testkit::soundness::random_point(&mut rng);
        let scale = |rng: &mut Rng| 10f32.powf(rng.range(-44.0, 38.0));
        let (s, t) = (scale(&mut rng), scale(&mut rng));
        x.p = [rng.range(-1.0, 1.0) * s, rng.range(-1.0, 1.0) * s, rng.range(-1.0, 1.0) * s];
        x.ng = [rng.range(-1.0, 1.0) * t, rng.range(-1.0, 1.0) * t, rng.range(-1.0, 1.0) * t];
        if rng.next_u64() % 4 == 0 {
            x.ng = x.p.map(|c| -c);
        }
        let v = shadecut::interp::eval_point(&shader.program, &x, &[], &[]);
        for c in &v[..2] {
            assert!(c.is_nan() || c.abs() <= bound, "dot of normalized {:?}, {:?} = {c}", x.p, x.ng);
            if c.is_finite() {
                worst = worst.max(c.abs());
            }
        }
    }
    assert!(worst > 0.999, "the test should reach parallel vectors: {worst}");
}
