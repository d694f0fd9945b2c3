//! The tightening of s3 (issue 15): the `mix` fact and the runtime settings of the noise and
//! texture bounds (`shadecut_runtime::settings`). Every setting must stay sound on every
//! library shader (random and hard boxes, against the interpreter's point values) and keep
//! the JIT and the interpreter bit-identical. One test changes the process-wide settings, so
//! it is the only test in this binary that evaluates bounds under them.

mod common;

use shadecut::abi::{BoxInputs, PointInputs, Variant};
use shadecut::compile::compile_source;
use shadecut::jit::JitShader;
use shadecut::testkit::diff;
use shadecut::testkit::soundness::{Rng, check_box, check_points, hard_boxes, hard_points, random_boxes};
use shadecut_runtime::Interval;
use shadecut_runtime::settings::{self, Tightening};

const SETTINGS: [Tightening; 4] = [
    Tightening::OFF,
    Tightening::DEFAULT,
    Tightening { noise_pieces: 64, texture_exact: 4096, texture_nodes: 256 },
    Tightening { noise_pieces: 2, texture_exact: 4, texture_nodes: 1 },
];

#[test]
fn every_setting_is_sound_and_bit_identical_on_the_library() {
    let saved = settings::get();
    let mut failures = Vec::new();
    let jits: Vec<JitShader> = common::library().into_iter().map(|s| JitShader::new(s).unwrap_or_else(|e| panic!("{e}"))).collect();
    for (n, t) in SETTINGS.iter().enumerate() {
        settings::set(*t);
        for jit in &jits {
            let shader = jit.shader();
            let mut rng = Rng::new(40 + n as u64);
            for k in 0..150 {
                let params = common::random_params(shader, &mut rng, k);
                let b = random_boxes(&mut rng, Variant::S3);
                if let Err(v) = check_box(shader, Variant::S3, &b, &params, 48, &mut rng) {
                    failures.push(format!("{t:?} {}: {v:?}", shader.file));
                    break;
                }
                let h = hard_boxes(&mut rng, Variant::S3);
                let points = hard_points(&mut rng, &h, Variant::S3, 6, 24);
                if let Err(v) = check_points(shader, Variant::S3, &h, &params, &points) {
                    failures.push(format!("{t:?} {}: hard box {k}: {v:?}", shader.file));
                    break;
                }
                for bx in [&b, &h] {
                    for variant in [Variant::S2, Variant::S3] {
                        if let Err(e) = diff::check_bounds(jit, variant, bx, &params) {
                            failures.push(format!("{t:?}: {e}"));
                        }
                    }
                }
            }
        }
    }
    settings::set(saved);
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
}

/// `mix(a, b, t)` with an interval weight is bounded by the range of the expression, not by
/// interval arithmetic meeting `t` twice (which reaches down to 0 for mix(0.05, 0.5, [0, 1])),
/// on float and vector operands, in the interpreter and the JIT alike; and the point values
/// stay inside.
#[test]
fn mix_of_an_interval_weight_is_bounded_by_its_range() {
    let src = "color f(float lo = 0.05, float hi = 0.5) { float w = clamp(S, 0, 1); float a = mix(lo, hi, w); \
               color c = mix(color(lo, 0.2, -1), color(hi, 0.9, 3), T); return color(a, c.y, c.z); }";
    let shader = compile_source("mix.sl", src, None).unwrap_or_else(|e| panic!("{e}"));
    let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
    let params = jit.shader().default_params();
    let mut b = BoxInputs::from_point(&PointInputs::default());
    b.s = Interval::new(-0.5, 2.0);
    b.t = Interval::new(0.0, 1.0);
    let (lo, hi) = jit.bounds(Variant::S3, &b, &params).unwrap_or_else(|e| panic!("{e}"));
    diff::check_bounds(&jit, Variant::S3, &b, &params).unwrap_or_else(|e| panic!("{e}"));
    let close = |x: f32, want: f32| (x - want).abs() <= 1e-6 * (1.0 + want.abs());
    assert!(close(lo[0], 0.05) && close(hi[0], 0.5), "mix(0.05, 0.5, [0, 1]) bounded by [{}, {}]", lo[0], hi[0]);
    assert!(close(lo[1], 0.2) && close(hi[1], 0.9), "mix(0.2, 0.9, [0, 1]) bounded by [{}, {}]", lo[1], hi[1]);
    assert!(close(lo[2], -1.0) && close(hi[2], 3.0), "mix(-1, 3, [0, 1]) bounded by [{}, {}]", lo[2], hi[2]);
    let mut rng = Rng::new(9);
    check_box(jit.shader(), Variant::S3, &b, &params, 200, &mut rng).unwrap_or_else(|v| panic!("{v:?}"));
}
