//! JIT vs interpreter on every library shader: s1 at many random (and special) points, s2 and
//! s3 on many random boxes, with default and random parameters. Bitwise equality (any NaN
//! equals any NaN). Also: parameters are run-time inputs (no recompilation), lazy variants.

#![allow(clippy::nonminimal_bool, clippy::field_reassign_with_default)]

mod common;

use shadecut::compile::compile_file;
use shadecut::abi::PointInputs;
use shadecut::jit::JitShader;
use shadecut::abi::Variant;
use shadecut::testkit::diff;
use shadecut::testkit::soundness::{Rng, random_boxes, random_point, sample_inside};

fn special_points() -> Vec<PointInputs> {
    let mut out = vec![PointInputs::default()];
    let mut x = PointInputs::default();
    x.l = [0.0, -0.0, -1.0];
    out.push(x);
    x.l = [1.0, 0.0, 0.0];
    x.n = [0.0, 0.0, -0.0];
    out.push(x);
    x.i = [0.0, 0.0, 0.0];
    x.l = [f32::NAN, 0.0, 1.0];
    out.push(x);
    x.l = [f32::INFINITY, 0.0, f32::NEG_INFINITY];
    out.push(x);
    out
}

#[test]
fn library_s1_agrees_bitwise() {
    let mut failures = Vec::new();
    for shader in common::library() {
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
        let mut rng = Rng::new(11);
        let mut points = special_points();
        points.extend((0..2000).map(|_| random_point(&mut rng)));
        for (k, x) in points.iter().enumerate() {
            let params = common::random_params(jit.shader(), &mut rng, k);
            if let Err(e) = diff::check_point(&jit, x, &params) {
                failures.push(e);
                break;
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn bounds_agree(variant: Variant) {
    let mut failures = Vec::new();
    for shader in common::library() {
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
        assert!(jit.stats(variant).is_none(), "bounding variants are compiled lazily");
        let mut rng = Rng::new(23);
        for k in 0..600 {
            let boxes = random_boxes(&mut rng, variant);
            let params = common::random_params(jit.shader(), &mut rng, k);
            if let Err(e) = diff::check_bounds(&jit, variant, &boxes, &params) {
                failures.push(e);
                break;
            }
            // And the points inside the box, evaluated by the JIT, lie inside the JIT's bound.
            let (lo, hi) = jit.bounds(variant, &boxes, &params).unwrap();
            for j in 0..4 {
                let x = sample_inside(&mut rng, &boxes, j);
                let v = jit.eval(&x, &params);
                if (0..3).any(|c| !v[c].is_nan() && !(lo[c] <= v[c] && v[c] <= hi[c])) {
                    failures.push(format!("{}: {} unsound at {x:?}: {v:?} not in {lo:?}..{hi:?}", jit.shader().file, variant.name()));
                }
            }
        }
        assert!(jit.stats(variant).is_some());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn library_s2_agrees_bitwise() {
    bounds_agree(Variant::S2);
}

#[test]
fn library_s3_agrees_bitwise() {
    bounds_agree(Variant::S3);
}

#[test]
fn parameters_are_run_time_inputs() {
    let shader = compile_file(&common::root().join("shaders/diffuse.sl")).unwrap();
    let jit = JitShader::new(shader).unwrap();
    let x = PointInputs::default();
    let a = jit.eval(&x, &[[0.2, 0.5, 0.7]]);
    let b = jit.eval(&x, &[[0.4, 1.0, 1.4]]);
    assert_eq!(b, a.map(|c| c * 2.0));
    // Missing parameters take their defaults, as in the interpreter.
    assert_eq!(jit.eval(&x, &[]), jit.eval(&x, &jit.shader().default_params()));
}

/// A shader of `n` chained ternaries (an unrolled loop).
fn ternary_chain(n: usize) -> shadecut::compile::Shader {
    let source = format!(
        "color chain() {{\n    point x = P;\n    for (float i = 0; i < {n}; i += 1) {{\n        x = x * 2 + (S < 0.5 ? x : P);\n    }}\n    return x;\n}}\n"
    );
    shadecut::compile::compile_source("chain.sl", &source, None).unwrap()
}

/// Cranelift's optimizer grows the code of a chain of ifs with the square of its length (a
/// fuzzer's shader: 938 KB of s1 from 2,918 IR instructions, 773 ms to compile); s1 of a long
/// chain must stay near the size of its IR, as the library's shaders are (3-13 bytes each).
#[test]
fn s1_code_of_a_long_chain_of_ifs_stays_proportional_to_its_ir() {
    use shadecut::jit::{JitOptions, compile_only};
    for n in [16, 64] {
        let stats = compile_only(&ternary_chain(n), Variant::S1, JitOptions::default()).unwrap();
        let per_inst = stats.code_size as f64 / stats.clif_insts as f64;
        assert!(per_inst < 20.0, "{n} ifs: {} bytes of code from {} IR instructions ({per_inst:.1} each)", stats.code_size, stats.clif_insts);
    }
    for name in ["uber", "ggx"] {
        let shader = compile_file(&common::root().join(format!("shaders/{name}.sl"))).unwrap();
        let stats = compile_only(&shader, Variant::S1, JitOptions::default()).unwrap();
        assert!((stats.code_size as f64 / stats.clif_insts as f64) < 20.0, "{name}: {stats:?}");
    }
}
