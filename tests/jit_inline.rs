//! The inline interval arithmetic of the bounding variants against the interpreter, bit for
//! bit, on hard intervals: ±0, ±inf, subnormals, overflow, spans across 0, NaN flags (seen
//! through a following `max`, which hulls with the other side under a flag).
//!
//! Three codes per program: `Inline` (the default: inline, with the all-calls rerun when the
//! inline code bails), `Calls`, and `InlineNoFallback`, which returns NaN bounds where the
//! inline code bailed, so what it computed itself is seen: wherever it kept an evaluation it
//! must equal the interpreter, and it must keep most ordinary ones (else nothing here tests
//! it). Programs cover the finite form of each op (operands checked finite), the
//! infinity-aware form (downstream of a division by an interval), point operands, and the
//! inline `length` and `normalize`.

use shadecut::abi::{BoxInputs, PointInputs, Variant};
use shadecut::compile::Shader;
use shadecut::interp;
use shadecut::ir::builder::Builder;
use shadecut::ir::{BinOp, CmpOp, Inst, Input, Program, Ty, UnOp, Value};
use shadecut::jit::{IntervalCode, JitOptions, JitShader};
use shadecut::testkit::diff::same;
use shadecut::testkit::soundness::{Rng, hard_interval};
use shadecut_runtime::Interval;
use std::sync::Arc;

const INLINE_BINOPS: [BinOp; 4] = [BinOp::Add, BinOp::Sub, BinOp::Mul, BinOp::Div];
const INLINE_UNOPS: [UnOp; 5] = [UnOp::Abs, UnOp::Sq, UnOp::Sqrt, UnOp::Floor, UnOp::Ceil];

/// Builds `[f(x, y, z), max(f(x, y, z), z), g]` from the components of the lifted `L` (and,
/// for point operands, of the point `N` in s2).
fn program(name: &str, body: impl FnOnce(&mut Builder, [Value; 3], [Value; 3]) -> (Value, Value)) -> Arc<Shader> {
    let mut b = Builder::new();
    let l = b.push(Inst::Input(Input::L), Ty::Vec3);
    let n = b.push(Inst::Input(Input::N), Ty::Vec3);
    let xs = [0, 1, 2].map(|k| b.push(Inst::Extract(l, k), Ty::Float));
    let ns = [0, 1, 2].map(|k| b.push(Inst::Extract(n, k), Ty::Float));
    let (f, g) = body(&mut b, xs, ns);
    let m = b.push(Inst::Binary(BinOp::Max, f, xs[2]), Ty::Float);
    let r = b.push(Inst::MakeVec(f, m, g), Ty::Vec3);
    let (values, body) = b.finish();
    let program = Program { name: name.into(), values, body, result: r, params: vec![], textures: vec![] };
    Arc::new(Shader::from_program(name, shadecut::ir::verify::verify(program).expect("verifies"), vec![]))
}

/// The programs: each inline op on intervals, on a point and an interval, and downstream of
/// a division (the infinity-aware forms), and each unary op both ways.
fn programs() -> Vec<Arc<Shader>> {
    let mut out = Vec::new();
    for op in INLINE_BINOPS {
        out.push(program(&format!("{op:?}"), |b, [x, y, z], [p, ..]| {
            let f = b.push(Inst::Binary(op, x, y), Ty::Float);
            let g = b.push(Inst::Binary(op, p, z), Ty::Float);
            (f, g)
        }));
        out.push(program(&format!("{op:?}-point-right"), |b, [x, _, z], [p, q, _]| {
            let f = b.push(Inst::Binary(op, x, p), Ty::Float);
            let c = b.push(Inst::Const(0.75), Ty::Float);
            let g = b.push(Inst::Binary(op, z, c), Ty::Float);
            let g = b.push(Inst::Binary(op, g, q), Ty::Float);
            (f, g)
        }));
        out.push(program(&format!("{op:?}-after-div"), |b, [x, y, z], _| {
            let q = b.push(Inst::Binary(BinOp::Div, x, y), Ty::Float);
            let f = b.push(Inst::Binary(op, q, z), Ty::Float);
            let g = b.push(Inst::Binary(op, z, q), Ty::Float);
            (f, g)
        }));
    }
    // Possibly infinite values through a negation, min/max and a phi (point and tri ifs).
    out.push(program("through-neg-min-max", |b, [x, y, z], _| {
        let q = b.push(Inst::Binary(BinOp::Div, x, y), Ty::Float);
        let n = b.push(Inst::Unary(UnOp::Neg, q), Ty::Float);
        let m = b.push(Inst::Binary(BinOp::Max, n, z), Ty::Float);
        let f = b.push(Inst::Binary(BinOp::Mul, m, y), Ty::Float);
        let k = b.push(Inst::Binary(BinOp::Min, q, z), Ty::Float);
        let g = b.push(Inst::Binary(BinOp::Sub, k, x), Ty::Float);
        (f, g)
    }));
    out.push(program("through-phis", |b, [x, y, z], [p, ..]| {
        let q = b.push(Inst::Binary(BinOp::Div, x, y), Ty::Float);
        let lifted = b.push(Inst::Cmp(CmpOp::Lt, x, z), Ty::Bool);
        let t = b.push_if(lifted, vec![], vec![], &[(Ty::Float, q, z)])[0];
        let f = b.push(Inst::Binary(BinOp::Add, t, z), Ty::Float);
        let zero = b.push(Inst::Const(0.0), Ty::Float);
        let point = b.push(Inst::Cmp(CmpOp::Lt, p, zero), Ty::Bool);
        let u = b.push_if(point, vec![], vec![], &[(Ty::Float, q, y)])[0];
        let g = b.push(Inst::Binary(BinOp::Mul, u, t), Ty::Float);
        (f, g)
    }));
    vector_programs(&mut out);
    for op in INLINE_UNOPS {
        out.push(program(&format!("{op:?}"), |b, [x, y, z], _| {
            let f = b.push(Inst::Unary(op, x), Ty::Float);
            let s = b.push(Inst::Binary(BinOp::Mul, y, z), Ty::Float);
            let g = b.push(Inst::Unary(op, s), Ty::Float);
            (f, g)
        }));
        out.push(program(&format!("{op:?}-after-div"), |b, [x, y, z], _| {
            let q = b.push(Inst::Binary(BinOp::Div, x, y), Ty::Float);
            let f = b.push(Inst::Unary(op, q), Ty::Float);
            let g = b.push(Inst::Binary(BinOp::Add, f, z), Ty::Float);
            (f, g)
        }));
    }
    out
}

/// `length` and `normalize` (inline in f64 lanes) of the lifted `L`, of `L + N` (a box and a
/// point), and after a division (possibly infinite inputs, which keep the call); each
/// component of a normalized box is seen in one of the programs.
fn vector_programs(out: &mut Vec<Arc<Shader>>) {
    fn vec3(b: &mut Builder, [x, y, z]: [Value; 3]) -> Value {
        b.push(Inst::MakeVec(x, y, z), Ty::Vec3)
    }
    fn plus_n(b: &mut Builder, xs: [Value; 3], ns: [Value; 3]) -> Value {
        let (v, n) = (vec3(b, xs), vec3(b, ns));
        b.push(Inst::Binary(BinOp::Add, v, n), Ty::Vec3)
    }
    fn after_div(b: &mut Builder, [x, y, z]: [Value; 3]) -> Value {
        let q = b.push(Inst::Binary(BinOp::Div, x, y), Ty::Float);
        vec3(b, [q, y, z])
    }
    out.push(program("length", |b, xs, ns| {
        let v = vec3(b, xs);
        let f = b.push(Inst::Length(v), Ty::Float);
        let w = plus_n(b, xs, ns);
        (f, b.push(Inst::Length(w), Ty::Float))
    }));
    out.push(program("length-after-div", |b, xs, _| {
        let v = after_div(b, xs);
        let f = b.push(Inst::Length(v), Ty::Float);
        let g = b.push(Inst::Binary(BinOp::Add, f, xs[2]), Ty::Float);
        (f, g)
    }));
    for k in 0..3u8 {
        out.push(program(&format!("normalize-{k}"), |b, xs, ns| {
            let v = vec3(b, xs);
            let n = b.push(Inst::Normalize(v), Ty::Vec3);
            let f = b.push(Inst::Extract(n, k), Ty::Float);
            let w = plus_n(b, xs, ns);
            let m = b.push(Inst::Normalize(w), Ty::Vec3);
            (f, b.push(Inst::Extract(m, (k + 1) % 3), Ty::Float))
        }));
    }
    out.push(program("normalize-after-div", |b, xs, _| {
        let v = after_div(b, xs);
        let n = b.push(Inst::Normalize(v), Ty::Vec3);
        let f = b.push(Inst::Extract(n, 0), Ty::Float);
        (f, b.push(Inst::Extract(n, 2), Ty::Float))
    }));
}

fn jit(shader: &Arc<Shader>, interval_code: IntervalCode) -> JitShader {
    JitShader::with_options(shader.clone(), JitOptions { interval_code }).expect("compiles")
}

/// Boxes with `L` from `interval` and `N` a point from `point`.
fn boxes(rng: &mut Rng, interval: impl Fn(&mut Rng) -> Interval, point: impl Fn(&mut Rng) -> f32) -> BoxInputs {
    let mut p = PointInputs::default();
    p.n = [point(rng), point(rng), point(rng)];
    let mut b = BoxInputs::from_point(&p);
    b.l = [interval(rng), interval(rng), interval(rng)];
    b
}

fn hard(rng: &mut Rng) -> Interval {
    let ordinary = rng.range(-3.0, 3.0);
    let mut i = hard_interval(rng, ordinary);
    i.nan = rng.next_u64() % 4 == 0;
    i
}

fn hard_point(rng: &mut Rng) -> f32 {
    hard(rng).lo
}

fn ordinary(rng: &mut Rng) -> Interval {
    let (a, b) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
    Interval { lo: a.min(b), hi: a.max(b), nan: rng.next_u64() % 8 == 0 }
}

fn ordinary_point(rng: &mut Rng) -> f32 {
    rng.range(-4.0, 4.0)
}

fn same6(a: ([f32; 3], [f32; 3]), b: ([f32; 3], [f32; 3])) -> bool {
    (0..3).all(|k| same(a.0[k], b.0[k]) && same(a.1[k], b.1[k]))
}

/// Checks one program on `count` boxes from `make`; returns how many evaluations the inline
/// code kept (of s2 and s3 each).
fn check(shader: &Arc<Shader>, count: usize, seed: u64, make: &dyn Fn(&mut Rng) -> BoxInputs, failures: &mut Vec<String>) -> (usize, usize) {
    let codes = [IntervalCode::Inline, IntervalCode::Calls, IntervalCode::InlineNoFallback].map(|c| (c, jit(shader, c)));
    let mut rng = Rng::new(seed);
    let (mut kept, mut total) = (0, 0);
    for _ in 0..count {
        let b = make(&mut rng);
        for variant in [Variant::S2, Variant::S3] {
            let want = interp::eval_bounds(&shader.program, shader.lifting(variant), &b, &[], &[]).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
            for (code, j) in &codes {
                let got = j.bounds(variant, &b, &[]).expect("runs");
                let bailed = got.0.iter().chain(&got.1).all(|v| v.is_nan());
                if *code == IntervalCode::InlineNoFallback {
                    total += 1;
                    if bailed {
                        continue;
                    }
                    kept += 1;
                }
                if !same6(want, got) && failures.len() < 10 {
                    failures.push(format!("{} {} {code:?} on L = {:?}, N = {:?}: interpreter {want:?}, JIT {got:?}", shader.file, variant.name(), b.l, b.n));
                }
            }
        }
    }
    (kept, total)
}

#[test]
fn inline_arithmetic_equals_the_interpreter_on_hard_intervals() {
    let mut failures = Vec::new();
    let mut kept_hard = 0;
    for (i, shader) in programs().iter().enumerate() {
        let (kept, _) = check(shader, 1500, 100 + i as u64, &|r| boxes(r, hard, hard_point), &mut failures);
        kept_hard += kept;
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Hard inputs often bail (an infinite input, a NaN corner), but not always.
    assert!(kept_hard > 10_000, "the inline code kept only {kept_hard} evaluations of hard inputs");
}

#[test]
fn inline_arithmetic_keeps_most_ordinary_evaluations_and_equals_the_interpreter() {
    let mut failures = Vec::new();
    for (i, shader) in programs().iter().enumerate() {
        let (kept, total) = check(shader, 400, 900 + i as u64, &|r| boxes(r, ordinary, ordinary_point), &mut failures);
        // Only `sqrt` of a wholly negative interval bails on ordinary inputs.
        let floor = if shader.file.contains("Sqrt") { total / 4 } else { total * 9 / 10 };
        assert!(kept >= floor, "{}: the inline code kept {kept} of {total} ordinary evaluations", shader.file);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// An evaluation that bails runs the variant compiled with calls, compiled on the first bail
/// (also when two threads bail at once): the results are the interpreter's and every bail is
/// counted.
#[test]
fn bailed_evaluations_get_the_calls_code_compiled_on_first_use() {
    // `x * 1e38` is finite for |x| <= 3.4; its product with 1e38 again overflows: a bail.
    let shader = program("overflow", |b, [x, y, _], _| {
        let c = b.push(Inst::Const(1e38), Ty::Float);
        let f = b.push(Inst::Binary(BinOp::Mul, x, c), Ty::Float);
        let f = b.push(Inst::Binary(BinOp::Mul, f, c), Ty::Float);
        let g = b.push(Inst::Binary(BinOp::Add, y, c), Ty::Float);
        (f, g)
    });
    let j = jit(&shader, IntervalCode::Inline);
    j.prepare(Variant::S2).expect("compiles");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(2);
    let per_thread = 200;
    let failures: Vec<String> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let (j, shader) = (&j, &shader);
                scope.spawn(move || {
                    let mut rng = Rng::new(40 + t as u64);
                    let mut failures = Vec::new();
                    for _ in 0..per_thread {
                        let b = boxes(&mut rng, ordinary, ordinary_point);
                        let want = interp::eval_bounds(&shader.program, shader.lifting(Variant::S2), &b, &[], &[]).expect("evaluates");
                        let got = j.bounds(Variant::S2, &b, &[]).expect("runs");
                        if !same6(want, got) {
                            failures.push(format!("{:?}: interpreter {want:?}, JIT {got:?}", b.l));
                        }
                    }
                    failures
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("no panic")).collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(j.fallbacks(Variant::S2), (threads * per_thread) as u64, "every evaluation bailed and was counted");
}
