//! Evaluates one compiled variant of one shader in a loop, on `check --bench`'s inputs, so a
//! profiler sees that variant alone (`check --bench` times all three in one process).
//!
//! Run: `cargo run --release --example eval_loop -- shaders/phong.sl s2 [seconds] [calls|inline|nofallback]`,
//! e.g. under `perf record -g`. With `nofallback` it also prints the share of evaluations the
//! inline fast path bailed on.

use std::hint::black_box;
use std::time::{Duration, Instant};

use shadecut::abi::Variant;
use shadecut::compile::compile_file;
use shadecut::jit::{IntervalCode, JitOptions, JitShader};
use shadecut::jit::bench::BenchInputs;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(variant)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: eval_loop SHADER.sl s1|s2|s3 [seconds]");
        std::process::exit(2);
    };
    let seconds: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let variant = match variant.as_str() {
        "s1" => Variant::S1,
        "s2" => Variant::S2,
        _ => Variant::S3,
    };
    let shader = compile_file(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let params = shader.default_params();
    let interval_code = match args.get(4).map(String::as_str) {
        Some("calls") => IntervalCode::Calls,
        Some("nofallback") => IntervalCode::InlineNoFallback,
        _ => IntervalCode::Inline,
    };
    let jit = JitShader::with_options(std::sync::Arc::new(shader), JitOptions { interval_code }).expect("jit");
    jit.prepare(variant).expect("compiles");
    let inputs = BenchInputs::new(shadecut::jit::bench::BENCH_SEED);
    if interval_code == IntervalCode::InlineNoFallback && variant != Variant::S1 {
        let bailed = inputs
            .points
            .iter()
            .zip(inputs.s2.iter().zip(&inputs.s3))
            .filter(|(x, b)| {
                let r = if variant == Variant::S2 { jit.bound_s2_prepared(x, &b.0.l, &params) } else { jit.bound_s3_prepared(b.1, &params) };
                format!("{r:?}").contains("NaN")
            })
            .count();
        println!("bailed on {bailed} of {} inputs", inputs.points.len());
    }
    let start = Instant::now();
    let mut evals = 0usize;
    while start.elapsed() < Duration::from_secs_f64(seconds) {
        for (x, b) in inputs.points.iter().zip(inputs.s2.iter().zip(&inputs.s3)) {
            match variant {
                Variant::S1 => drop(black_box(jit.eval(black_box(x), &params))),
                Variant::S2 => drop(black_box(jit.bound_s2_prepared(black_box(x), black_box(&b.0.l), &params))),
                Variant::S3 => drop(black_box(jit.bound_s3_prepared(black_box(b.1), &params))),
            }
        }
        evals += inputs.points.len();
    }
    println!("{:.1} ns per evaluation", start.elapsed().as_secs_f64() * 1e9 / evals as f64);
}
