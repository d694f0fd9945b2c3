//! Random well-typed shaders from `shadecut::testkit::testgen` (source text, through the whole
//! compiler): the JIT equals the interpreter bitwise in s1, s2 and s3, and point values at
//! points inside random boxes lie inside the JIT's s2/s3 bounds, which are never NaN.

#![allow(clippy::nonminimal_bool, clippy::field_reassign_with_default)]

mod common;

use shadecut::compile::compile_source;
use shadecut::jit::JitShader;
use shadecut::abi::Variant;
use shadecut::testkit::diff;
use shadecut::testkit::soundness::{Rng, random_boxes, random_point, sample_inside};
use shadecut::testkit::testgen;

const PROGRAMS: u64 = 300;

#[test]
fn generated_shaders_compile_and_agree() {
    let dir = common::root().join("shaders");
    let mut failures = Vec::new();
    let mut finite = 0usize;
    for seed in 0..PROGRAMS {
        let source = testgen::shader_from_seed(seed);
        let shader = match compile_source(&format!("gen{seed}.sl"), &source, Some(&dir)) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("seed {seed} does not compile:\n{source}\n{e}"));
                continue;
            }
        };
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let params = jit.shader().default_params();
        let mut rng = Rng::new(seed);
        for _ in 0..20 {
            let x = random_point(&mut rng);
            finite += jit.eval(&x, &params).iter().filter(|c| c.is_finite()).count();
            if let Err(e) = diff::check_point(&jit, &x, &params) {
                failures.push(format!("seed {seed}: {e}\n{source}"));
                break;
            }
        }
        'variants: for variant in [Variant::S2, Variant::S3] {
            for _ in 0..12 {
                let boxes = random_boxes(&mut rng, variant);
                if let Err(e) = diff::check_bounds(&jit, variant, &boxes, &params) {
                    failures.push(format!("seed {seed}: {e}\n{source}"));
                    break 'variants;
                }
                let (lo, hi) = jit.bounds(variant, &boxes, &params).unwrap();
                if lo.iter().chain(&hi).any(|b| b.is_nan()) {
                    failures.push(format!("seed {seed}: {} NaN bound {lo:?} {hi:?} on {boxes:?}\n{source}", variant.name()));
                    break 'variants;
                }
                for k in 0..24 {
                    let x = sample_inside(&mut rng, &boxes, k);
                    let v = jit.eval(&x, &params);
                    if (0..3).any(|c| !v[c].is_nan() && !(lo[c] <= v[c] && v[c] <= hi[c])) {
                        failures.push(format!("seed {seed}: {} unsound: s1({x:?}) = {v:?} not in {lo:?}..{hi:?} (boxes {boxes:?})\n{source}", variant.name()));
                        break 'variants;
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
    assert!(finite > (PROGRAMS as usize) * 20, "too few finite values: {finite}");
}

#[test]
fn generator_is_deterministic_and_varied() {
    assert_eq!(testgen::shader_from_seed(7), testgen::shader_from_seed(7));
    let texts: std::collections::HashSet<String> = (0..50).map(testgen::shader_from_seed).collect();
    assert!(texts.len() > 45);
    let all: String = (0..200).map(testgen::shader_from_seed).collect();
    for needle in ["if (", "else", "for (", "?", "return", "helper", "texture(", "vnoise(", "smoothstep(", "faceforward(", "+=", ".x =", "&&"] {
        assert!(all.contains(needle), "the generator never emits {needle}");
    }
    // Fuzzer bytes: any input gives a program, empty input the simplest one.
    assert!(testgen::shader_from_bytes(&[]).contains("color generated"));
}

/// Deep nesting (the JIT's generator then runs on the big compiler stack): nested ifs on
/// lifted conditions, 100 levels, still bitwise equal to the interpreter.
#[test]
fn deeply_nested_shader_agrees() {
    let depth = 100;
    let mut src = String::from("color deep(float k = 0.5)\n{\n    float a = 0;\n");
    for d in 0..depth {
        src.push_str(&format!("if (L.x * {d}.5 < k + S) {{ a += dot(N, L) * {d}; \n"));
    }
    for _ in 0..depth {
        src.push_str("} else { a -= 1; }\n");
    }
    src.push_str("    return color(a, a * a, sin(a));\n}\n");
    let shader = compile_source("deep.sl", &src, None).unwrap_or_else(|e| panic!("{e}"));
    let jit = JitShader::new(shader).unwrap();
    let params = jit.shader().default_params();
    let mut rng = Rng::new(3);
    for _ in 0..50 {
        let x = random_point(&mut rng);
        shadecut::stack::with_big_stack(|| diff::check_point(&jit, &x, &params)).unwrap();
        for variant in [Variant::S2, Variant::S3] {
            let boxes = random_boxes(&mut rng, variant);
            shadecut::stack::with_big_stack(|| diff::check_bounds(&jit, variant, &boxes, &params)).unwrap();
        }
    }
}
