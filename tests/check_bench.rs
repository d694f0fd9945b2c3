//! `shadecut check FILE --bench`: one JSON line per variant with its compile time and cost
//! per evaluation, on fixed seeded inputs.

mod common;

use std::process::Command;

use shadecut::abi::Variant;
use shadecut::jit::bench::{BenchInputs, INPUTS};

fn check_bench(file: &str) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shadecut")).current_dir(common::root()).args(["check", file, "--bench"]).output().expect("the shadecut binary runs")
}

#[test]
fn bench_prints_one_json_line_per_variant() {
    let out = check_bench("shaders/phong.sl");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l}: {e}"))).collect();
    let variants: Vec<&str> = lines.iter().map(|v| v["variant"].as_str().unwrap_or("?")).collect();
    let mut expected: Vec<&str> = Variant::ALL.map(|v| v.name()).to_vec();
    expected.push("s2-unit");
    assert_eq!(variants, expected, "{stdout}");
    for v in &lines {
        for key in ["compile_ms", "eval_ns"] {
            let x = v[key].as_f64().unwrap_or(f64::NAN);
            assert!(x > 0.0 && x.is_finite(), "{key} in {v}");
        }
        // Phong's inline bounds never leave for the interpreter on these inputs (s1 has none).
        assert_eq!(v["fallbacks"].as_u64(), Some(0), "fallbacks in {v}");
        assert_eq!(v.as_object().map(|o| o.len()), Some(4), "exactly variant, compile_ms, eval_ns, fallbacks: {v}");
    }
}

#[test]
fn bench_of_a_shader_that_does_not_compile_reports_its_diagnostics() {
    let out = check_bench("tests/lower/bad/texture_device.sl");
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty(), "no JSON for a shader that does not compile");
    assert!(String::from_utf8_lossy(&out.stderr).contains("texture_device.sl"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// The inputs are a lit shading point's: unit normal, view arriving from the front, light
/// above the surface; boxes contain their points; the set is the same for a seed.
#[test]
fn bench_inputs_are_lit_shading_points_and_repeat_for_a_seed() {
    let a = BenchInputs::new(7);
    assert_eq!(a.points.len(), INPUTS);
    let dot = |u: [f32; 3], v: [f32; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    for ((x, s2), s3) in a.points.iter().zip(&a.s2).zip(&a.s3) {
        assert!((dot(x.n, x.n) - 1.0).abs() < 1e-5, "{x:?}");
        assert!(dot(x.l, x.n) >= 0.0 && dot(x.i, x.n) <= 0.0, "{x:?}");
        for (k, c) in x.l.iter().enumerate() {
            assert!(s2.l[k].lo <= *c && *c <= s2.l[k].hi && s3.l[k].lo <= *c && *c <= s3.l[k].hi);
        }
        for (k, c) in x.p.iter().enumerate() {
            assert!(s2.p[k].lo == *c && s2.p[k].hi == *c, "s2 takes P at the point");
            assert!(s3.p[k].lo < *c && *c < s3.p[k].hi, "s3 bounds over a box of P");
        }
    }
    let b = BenchInputs::new(7);
    assert_eq!(format!("{:?}", a.points), format!("{:?}", b.points));
    assert_ne!(format!("{:?}", a.points), format!("{:?}", BenchInputs::new(8).points));
}

/// A product that overflows f32 leaves the inline interval code on every input: `fallbacks`
/// counts each such evaluation of one pass, of s2, s3 and s2 for unit inputs (s1 has no
/// interval code).
#[test]
fn bench_counts_the_evaluations_that_fell_back_to_the_calls() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let file = dir.path().join("overflow.sl");
    std::fs::write(&file, "color f() { float d = dot(N, L); return color(d * 1e38 * 1e38); }\n").expect("writes");
    let out = check_bench(file.to_str().expect("a UTF-8 path"));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let fallbacks: Vec<u64> = stdout.lines().map(|l| serde_json::from_str::<serde_json::Value>(l).expect("JSON")["fallbacks"].as_u64().expect("a count")).collect();
    assert_eq!(fallbacks, [0, INPUTS as u64, INPUTS as u64, INPUTS as u64], "{stdout}");
}
