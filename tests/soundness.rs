//! For every shader of the library: random boxes (from tiny to large), points sampled inside
//! them with the corners first, and the point values must lie inside the s2 and s3 bounds.
//! Parameters are drawn too, since a material instance can bind any values.

mod common;

use shadecut::abi::Variant;
use shadecut::jit::JitShader;
use shadecut::testkit::diff;
use shadecut::testkit::soundness::{Rng, check_box, check_points, hard_boxes, hard_points, random_boxes};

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

/// Hard inputs (`hard_boxes`: signed zeros, subnormals, tiny and huge magnitudes, infinities,
/// non-unit vectors, boxes across zero; `hard_points`: every corner with each dimension
/// chosen independently, or a seeded set of them in s3, then bounds, zeros of both signs,
/// neighbours of bounds and interior values) with extreme parameters (`extreme_params`).
/// The interpreter's bound must contain the interpreter's point values, and the JIT must
/// agree with the interpreter bit for bit on the same boxes and points, which makes the
/// JIT's bound contain the JIT's point values too.
fn check_hard(variant: Variant, seed: u64, boxes: usize, max_enumerated: u32, extra: usize) {
    let mut failures = Vec::new();
    let mut report = Vec::new();
    for shader in common::library() {
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
        let shader = jit.shader();
        let mut rng = Rng::new(seed);
        // Coverage: channels with a finite, non-degenerate bound whose box produced a number
        // (the cases where a bound can be wrong by a little), and point values that are numbers.
        let (mut finite_bounds, mut values, mut numbers) = (0usize, 0usize, 0usize);
        for k in 0..boxes {
            let b = hard_boxes(&mut rng, variant);
            let params = if k % 4 == 0 { common::random_params(shader, &mut rng, k) } else { common::extreme_params(shader, &mut rng) };
            let points = hard_points(&mut rng, &b, variant, max_enumerated, extra);
            match check_points(shader, variant, &b, &params, &points) {
                Err(v) => {
                    failures.push(format!("{}: box {k}: {v:?} with params {params:?}", shader.file));
                    break;
                }
                Ok(r) => {
                    finite_bounds += (0..3).filter(|&c| r.lo[c].is_finite() && r.hi[c].is_finite() && r.lo[c] < r.hi[c] && r.sampled_min[c] <= r.sampled_max[c]).count();
                }
            }
            for x in &points {
                let v = jit.eval(x, &params);
                values += 3;
                numbers += v.iter().filter(|c| !c.is_nan()).count();
            }
            let jit_differs = diff::check_bounds(&jit, variant, &b, &params).err().or_else(|| points.iter().find_map(|x| diff::check_point(&jit, x, &params).err()));
            if let Some(e) = jit_differs {
                failures.push(format!("box {k}: {e} with params {params:?}"));
                break;
            }
        }
        let share = |a: usize, b: usize| a as f64 / b as f64;
        report.push(format!("{}: {:.0}% of channels with a finite, non-degenerate bound; {:.0}% of point values are numbers", shader.file, 100.0 * share(finite_bounds, 3 * boxes), 100.0 * share(numbers, values)));
        assert!(share(finite_bounds, 3 * boxes) > 0.2 && share(numbers, values) > 0.5, "hard inputs that test little: {}", report.last().unwrap());
    }
    eprintln!("{} on hard inputs:\n{}", variant.name(), report.join("\n"));
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
}

#[test]
fn s2_bounds_hold_on_hard_inputs_and_extreme_parameters() {
    // L has three dimensions: all 8 corners (with -0 and +0 for a zero), then 24 more.
    check_hard(Variant::S2, 21, 1600, 3, 24);
}

#[test]
fn s3_bounds_hold_on_hard_inputs_and_extreme_parameters() {
    // Up to 20 dimensions: the two extreme corners and 62 seeded ones, then 64 more points.
    check_hard(Variant::S3, 31, 800, 6, 64);
}

#[test]
fn hard_points_enumerate_independent_corners() {
    use shadecut::testkit::soundness::dims;
    // The sampler itself: in s2 with three two-ended dimensions every one of the 8 corners
    // appears, and in s3 the seeded corners vary each dimension on its own (the old `bit % 4`
    // tied the 20 dimensions to 4 patterns).
    let mut rng = Rng::new(5);
    let mut b = shadecut::abi::BoxInputs::from_point(&shadecut::testkit::soundness::random_point(&mut rng));
    b.l = [shadecut_runtime::Interval::new(-1.0, 1.0), shadecut_runtime::Interval::new(0.0, 0.0), shadecut_runtime::Interval::new(0.25, 0.5)];
    let pts = hard_points(&mut rng, &b, Variant::S2, 3, 0);
    let mut seen: Vec<[u32; 3]> = pts.iter().map(|x| x.l.map(f32::to_bits)).collect();
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 8, "{seen:?}");
    let b3 = shadecut::testkit::soundness::from_dims([shadecut_runtime::Interval::new(1.0, 2.0); 20]);
    let pts = hard_points(&mut rng, &b3, Variant::S3, 6, 0);
    let patterns: Vec<u32> = pts.iter().map(|x| dims(&shadecut::abi::BoxInputs::from_point(x)).iter().enumerate().map(|(k, i)| u32::from(i.lo == 2.0) << k).sum()).collect();
    let mut distinct = patterns.clone();
    distinct.sort();
    distinct.dedup();
    // 62 random 20-bit patterns: a repeat has probability 62^2 / 2^21 = 0.2%.
    assert!(distinct.len() >= 62, "corner patterns repeat: {} distinct", distinct.len());
    for k in 0..20 {
        for j in 0..k {
            assert!(patterns.iter().any(|p| (p >> k & 1) != (p >> j & 1)), "dimensions {j} and {k} always share a corner");
        }
    }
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

#[test]
fn dot_with_one_normalized_vector_stays_within_the_assumed_length_bound() {
    // The compiler's `assume |dot(v, normalize w)| <= length(v) (1 + 2^-19) + 2^-140`: check the
    // binary32 point computation on vectors of every magnitude, subnormal to huge, parallel
    // ones included (where the dot product reaches the bound). The shader's own dot carries
    // the assume, which s1 passes through; the bound is computed as the compiler does.
    let source = "color f() { return color(dot(P, normalize(Ng)), length(P) * 1.0000019073486328 + 7.174648137343064e-43, dot(normalize(Ng), P)); }";
    let shader = shadecut::compile::compile_source("unit1.sl", source, None).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = Rng::new(98);
    let mut closest = f32::INFINITY;
    for _ in 0..200_000 {
        let mut x = shadecut::testkit::soundness::random_point(&mut rng);
        let scale = |rng: &mut Rng| 10f32.powf(rng.range(-46.0, 39.0));
        let (s, t) = (scale(&mut rng), scale(&mut rng));
        x.p = [rng.range(-1.0, 1.0) * s, rng.range(-1.0, 1.0) * s, rng.range(-1.0, 1.0) * s];
        x.ng = [rng.range(-1.0, 1.0) * t, rng.range(-1.0, 1.0) * t, rng.range(-1.0, 1.0) * t];
        match rng.next_u64() % 4 {
            0 => x.ng = x.p.map(|c| c * t),
            1 => x.ng = x.p.map(|c| -c),
            _ => {}
        }
        let [d, bound, d2] = shadecut::interp::eval_point(&shader.program, &x, &[], &[]);
        for d in [d, d2] {
            assert!(d.is_nan() || bound.is_nan() || d.abs() <= bound, "dot({:?}, normalize {:?}) = {d} above the bound {bound}", x.p, x.ng);
            if d.is_finite() && d != 0.0 && bound.is_finite() {
                closest = closest.min((bound - d.abs()) / bound);
            }
        }
    }
    assert!(closest < 1e-5, "the test should reach parallel vectors, where |dot| meets the bound: {closest}");
}

/// Microfacet and Blinn-Phong lobes written the usual way, dot(N, normalize(L + V)) with N
/// not normalized by the shader: s2 and s3 bounds (now narrowed by the length assume) hold
/// on random and hard boxes, and the JIT agrees with the interpreter bit for bit.
#[test]
fn bounds_of_half_vector_lobes_hold_with_the_length_assume() {
    let source = "color f(float a2 = 0.01, float e = 200) {
        vector H = normalize(L - I);
        float nh = max(dot(N, H), 0);
        float d = nh * nh * (a2 - 1) + 1;
        return color(a2 / (d * d), pow(nh, e), dot(H, P));
    }";
    let shader = shadecut::compile::compile_source("half_vector.sl", source, None).unwrap_or_else(|e| panic!("{e}"));
    let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
    let shader = jit.shader();
    let mut rng = Rng::new(77);
    let mut finite = 0usize;
    for variant in [Variant::S2, Variant::S3] {
        for k in 0..3000 {
            let b = if k % 2 == 0 { random_boxes(&mut rng, variant) } else { hard_boxes(&mut rng, variant) };
            let params = if k % 3 == 0 { common::extreme_params(shader, &mut rng) } else { shader.default_params() };
            let points = hard_points(&mut rng, &b, variant, 3, 24);
            let r = check_points(shader, variant, &b, &params, &points).unwrap_or_else(|v| panic!("{}: box {k}: {v:?} with {params:?}", variant.name()));
            finite += r.hi.iter().filter(|h| h.is_finite()).count();
            if let Some(e) = diff::check_bounds(&jit, variant, &b, &params).err() {
                panic!("{}: box {k}: {e}", variant.name());
            }
        }
    }
    assert!(finite > 3 * 3000, "the boxes test little: {finite} finite upper bounds");
}
