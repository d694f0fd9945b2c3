//! JIT benchmarks (`cargo bench --bench jit`):
//! - compile time per variant for every library shader, and the über-shader's three variants;
//! - s1 per-evaluation time of diffuse/phong/ward/ggx vs the same materials hand-written in Rust;
//! - s2 and s3 vs s1; the interpreter vs the JIT.
//!
//! Before the criterion groups, a summary prints the ratios, all measured in this one run
//! (median of several timed rounds over the same 1024 random shading points).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group};
use shadecut::compile::{Shader, compile_file};
use shadecut::abi::{BoxInputs, PointInputs};
use shadecut::interp;
use shadecut::jit::{self, IntervalCode, JitOptions, JitShader};
use shadecut::abi::Variant;
use shadecut::testkit::soundness::{Rng, random_boxes, random_point};
use shadecut_runtime::point;

mod common;

fn shader_path(name: &str) -> PathBuf {
    common::root().join("shaders").join(format!("{name}.sl"))
}

fn load(name: &str) -> Shader {
    compile_file(&shader_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn library() -> Vec<(String, Shader)> {
    let mut names: Vec<String> = std::fs::read_dir(common::root().join("shaders"))
        .expect("shaders/")
        .filter_map(|e| e.ok())
        .filter_map(|e| e.path().file_stem().filter(|_| e.path().extension().is_some_and(|x| x == "sl")).map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    names.into_iter().map(|n| (n.clone(), load(&n))).collect()
}

fn points() -> Vec<PointInputs> {
    let mut rng = Rng::new(5);
    (0..1024).map(|_| random_point(&mut rng)).collect()
}

fn boxes(variant: Variant) -> Vec<BoxInputs> {
    let mut rng = Rng::new(6);
    (0..1024).map(|_| random_boxes(&mut rng, variant)).collect()
}

// ---------------------------------------------------------------------------------------
// The same materials hand-written in Rust, with the shaders' formulas and semantics (f32
// arithmetic; pow/exp as the runtime's point functions, as the shaders define them).

type V3 = [f32; 3];
fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: V3, s: f32) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn neg(a: V3) -> V3 {
    [-a[0], -a[1], -a[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
const PI: f32 = std::f32::consts::PI;

#[inline(never)]
fn rust_diffuse(x: &PointInputs, p: &[[f32; 3]]) -> V3 {
    let c = dot(x.n, x.l).max(0.0);
    [p[0][0] * c / PI, p[0][1] * c / PI, p[0][2] * c / PI]
}

#[inline(never)]
fn rust_phong(x: &PointInputs, p: &[[f32; 3]]) -> V3 {
    let (kd, ks, e) = (p[0], p[1], p[2][0]);
    let ndl = dot(x.n, x.l);
    if ndl <= 0.0 {
        return [0.0; 3];
    }
    let r = sub(x.i, scale(x.n, 2.0 * dot(x.n, x.i)));
    let rdl = dot(r, x.l).max(0.0);
    let lobe = (e + 2.0) / (2.0 * PI) * point::pow(rdl, e);
    [0, 1, 2].map(|k| (kd[k] / PI + ks[k] * lobe) * ndl)
}

#[inline(never)]
fn rust_ward(x: &PointInputs, p: &[[f32; 3]]) -> V3 {
    let (kd, ks, ax, ay) = (p[0], p[1], p[2][0], p[3][0]);
    let ndl = dot(x.n, x.l);
    if ndl <= 0.0 {
        return [0.0; 3];
    }
    let ndv = (-dot(x.n, x.i)).max(1e-4);
    let t = sub(x.dpdu, scale(x.n, dot(x.dpdu, x.n)));
    let tx = scale(t, 1.0 / point::length(t));
    let ty = cross(x.n, tx);
    let h = sub(x.l, x.i);
    let hx = dot(h, tx) / ax;
    let hy = dot(h, ty) / ay;
    let hn = dot(h, x.n).max(1e-4);
    let e = -(hx * hx + hy * hy) / (hn * hn);
    let spec = point::exp(e) * (ndl / ndv).sqrt() / (4.0 * PI * ax * ay);
    [0, 1, 2].map(|k| kd[k] / PI * ndl + ks[k] * spec)
}

#[inline(never)]
fn rust_ggx(x: &PointInputs, p: &[[f32; 3]]) -> V3 {
    let (rough, f0, kd) = (p[0][0], p[1], p[2]);
    let ndl = dot(x.n, x.l);
    if ndl <= 0.0 {
        return [0.0; 3];
    }
    let v = neg(x.i);
    let ndv = dot(x.n, v).max(1e-4);
    let hv = add(x.l, v);
    let h = scale(hv, 1.0 / point::length(hv));
    let ndh = dot(x.n, h).max(0.0);
    let vdh = dot(v, h).max(0.0);
    let a = (rough * rough).max(1e-3);
    let a2 = a * a;
    let m = (1.0 - vdh).clamp(0.0, 1.0);
    let m2 = m * m;
    let w = m2 * m2 * m;
    let d = ndh * ndh * (a2 - 1.0) + 1.0;
    let dd = a2 / (PI * d * d);
    let gl = ndv * (ndl * ndl * (1.0 - a2) + a2).sqrt();
    let gv = ndl * (ndv * ndv * (1.0 - a2) + a2).sqrt();
    let vis = 0.5 / (gl + gv);
    [0, 1, 2].map(|k| {
        let f = f0[k] + (1.0 - f0[k]) * w;
        (kd[k] * (1.0 - f) / PI + f * (dd * vis)) * ndl
    })
}

type RustShader = fn(&PointInputs, &[[f32; 3]]) -> V3;
const MATERIALS: [(&str, RustShader); 4] = [("diffuse", rust_diffuse), ("phong", rust_phong), ("ward", rust_ward), ("ggx", rust_ggx)];

// ---------------------------------------------------------------------------------------
// The summary: ratios from one run.

/// Median over rounds of the time per call of `f` over all items (in ns, as f64 seconds).
fn per_call<T>(items: &[T], rounds: usize, mut f: impl FnMut(&T)) -> f64 {
    let mut times: Vec<f64> = (0..rounds)
        .map(|_| {
            let start = Instant::now();
            for it in items {
                f(it);
            }
            start.elapsed().as_secs_f64() * 1e9 / items.len() as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn ns(d: f64) -> f64 {
    d
}

fn summary() {
    let pts = points();
    println!("\n== shadecut JIT summary (one run; median of rounds over 1024 random points) ==");
    println!("\n-- compile time per variant (IR build + Cranelift + finalize) --");
    println!("{:<18} {:>9} {:>9} {:>9} {:>9}  code bytes s1/s2/s3", "shader", "s1 ms", "s2 ms", "s3 ms", "total ms");
    for (name, shader) in library() {
        let mut best = [f64::INFINITY; 3];
        let mut size = [0usize; 3];
        for _ in 0..5 {
            for (k, v) in Variant::ALL.into_iter().enumerate() {
                let s = jit::compile_only(&shader, v, JitOptions::default()).expect("compiles");
                best[k] = best[k].min(s.compile_time.as_secs_f64() * 1e3);
                size[k] = s.code_size;
            }
        }
        println!("{name:<18} {:>9.3} {:>9.3} {:>9.3} {:>9.3}  {}/{}/{}", best[0], best[1], best[2], best.iter().sum::<f64>(), size[0], size[1], size[2]);
    }
    println!("\n-- s1 per evaluation: JIT vs hand-written Rust --");
    for (name, rust) in MATERIALS {
        let jit = JitShader::new(load(name)).expect("jit");
        let params = jit.shader().default_params();
        // Check they compute the same thing before timing them.
        let mut max_rel = 0.0f64;
        for x in &pts {
            let (a, b) = (jit.eval(x, &params), rust(x, &params));
            for k in 0..3 {
                let d = (a[k] as f64 - b[k] as f64).abs() / (b[k].abs() as f64).max(1e-6);
                if d.is_finite() {
                    max_rel = max_rel.max(d);
                }
            }
        }
        let tj = per_call(&pts, 41, |x| {
            black_box(jit.eval(black_box(x), black_box(&params)));
        });
        let tr = per_call(&pts, 41, |x| {
            black_box(rust(black_box(x), black_box(&params)));
        });
        println!("{name:<10} JIT {:>7.2} ns  Rust {:>7.2} ns  JIT/Rust {:>5.2}x  (max rel. diff of values {max_rel:.1e})", ns(tj), ns(tr), ns(tj) / ns(tr));
    }
    println!("\n-- s2, s3 vs s1 (JIT), and interpreter vs JIT --");
    let b2 = boxes(Variant::S2);
    let b3 = boxes(Variant::S3);
    for name in ["diffuse", "phong", "ward", "ggx", "uber"] {
        let jit = JitShader::new(load(name)).expect("jit");
        let sh = load(name);
        let params = jit.shader().default_params();
        jit.prepare(Variant::S2).expect("s2");
        jit.prepare(Variant::S3).expect("s3");
        let t1 = per_call(&pts, 21, |x| {
            black_box(jit.eval(black_box(x), &params));
        });
        let t2 = per_call(&b2, 21, |b| {
            black_box(jit.bounds(Variant::S2, black_box(b), &params).ok());
        });
        let t3 = per_call(&b3, 21, |b| {
            black_box(jit.bounds(Variant::S3, black_box(b), &params).ok());
        });
        let i1 = per_call(&pts, 5, |x| {
            black_box(interp::eval_point(&sh.program, black_box(x), &params, &sh.textures));
        });
        let l2 = sh.lifting(Variant::S2);
        let i2 = per_call(&b2, 5, |b| {
            black_box(interp::eval_bounds(&sh.program, l2, black_box(b), &params, &sh.textures));
        });
        println!(
            "{name:<8} s1 {:>7.1} ns  s2 {:>7.1} ns ({:>4.1}x s1)  s3 {:>7.1} ns ({:>4.1}x s1)  | interp s1 {:>8.1} ns ({:>5.1}x JIT)  interp s2 {:>8.1} ns ({:>5.1}x JIT)",
            ns(t1),
            ns(t2),
            ns(t2) / ns(t1),
            ns(t3),
            ns(t3) / ns(t1),
            ns(i1),
            ns(i1) / ns(t1),
            ns(i2),
            ns(i2) / ns(t2)
        );
    }
    println!("\n-- inline interval arithmetic (IntervalCode::Inline, the default) vs runtime calls --");
    for name in ["phong", "ggx", "uber"] {
        let mut row = Vec::new();
        for code in [IntervalCode::Calls, IntervalCode::Inline] {
            let options = JitOptions { interval_code: code };
            let sh = std::sync::Arc::new(load(name));
            let compile: f64 = (0..5)
                .map(|_| Variant::BOUNDING.iter().map(|&v| jit::compile_only(&sh, v, options).expect("compiles").compile_time.as_secs_f64() * 1e3).sum::<f64>())
                .fold(f64::INFINITY, f64::min);
            let j = JitShader::with_options(sh, options).expect("jit");
            let params = j.shader().default_params();
            j.prepare(Variant::S2).expect("s2");
            let t2 = per_call(&b2, 21, |b| {
                black_box(j.bounds(Variant::S2, black_box(b), &params).ok());
            });
            row.push((compile, t2));
        }
        println!(
            "{name:<8} calls: s2+s3 compile {:>6.2} ms, s2 {:>7.1} ns | inline: {:>6.2} ms ({:.1}x), s2 {:>7.1} ns ({:.2}x)",
            row[0].0,
            row[0].1,
            row[1].0,
            row[1].0 / row[0].0,
            row[1].1,
            row[1].1 / row[0].1
        );
    }
    println!();
}

// ---------------------------------------------------------------------------------------
// Criterion groups (for regression tracking; the summary above has the ratios).

fn bench_compile(c: &mut Criterion) {
    let mut g = c.benchmark_group("compile");
    g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_millis(800));
    for (name, shader) in library() {
        for v in Variant::ALL {
            let vname = v.name();
            g.bench_function(format!("{name}/{vname}"), |b| b.iter(|| jit::compile_only(&shader, v, JitOptions::default()).expect("compiles")));
        }
    }
    let uber = load("uber");
    g.bench_function("uber/all_three", |b| {
        b.iter(|| {
            for v in Variant::ALL {
                jit::compile_only(&uber, v, JitOptions::default()).expect("compiles");
            }
        })
    });
    g.finish();
}

fn bench_eval(c: &mut Criterion) {
    let pts = points();
    let mut g = c.benchmark_group("s1");
    g.throughput(Throughput::Elements(pts.len() as u64)).sample_size(20).measurement_time(Duration::from_secs(1));
    for (name, rust) in MATERIALS {
        let jit = JitShader::new(load(name)).expect("jit");
        let params = jit.shader().default_params();
        g.bench_function(format!("{name}/jit"), |b| b.iter(|| pts.iter().for_each(|x| { black_box(jit.eval(black_box(x), &params)); })));
        g.bench_function(format!("{name}/rust"), |b| b.iter(|| pts.iter().for_each(|x| { black_box(rust(black_box(x), &params)); })));
        let sh = load(name);
        g.bench_function(format!("{name}/interp"), |b| b.iter(|| pts.iter().for_each(|x| { black_box(interp::eval_point(&sh.program, x, &params, &sh.textures)); })));
    }
    g.finish();
    let mut g = c.benchmark_group("bounds");
    let (b2, b3) = (boxes(Variant::S2), boxes(Variant::S3));
    g.throughput(Throughput::Elements(b2.len() as u64)).sample_size(20).measurement_time(Duration::from_secs(1));
    for name in ["diffuse", "phong", "ward", "ggx", "uber"] {
        let jit = JitShader::new(load(name)).expect("jit");
        let params = jit.shader().default_params();
        g.bench_function(format!("{name}/s2"), |b| b.iter(|| b2.iter().for_each(|x| { black_box(jit.bounds(Variant::S2, x, &params).ok()); })));
        g.bench_function(format!("{name}/s3"), |b| b.iter(|| b3.iter().for_each(|x| { black_box(jit.bounds(Variant::S3, x, &params).ok()); })));
    }
    g.finish();
}

criterion_group!(benches, bench_compile, bench_eval);

fn main() {
    common::summary_then_criterion(summary, benches);
}
