//! Constant folding never changes a value, and both the folded and the run-time value are the
//! right number. An expression over literals (folded at compile time) and the same expression
//! over parameters holding those values (evaluated at run time by the interpreter) must give
//! the same bits, and both must match a computation made here, independently of the compiler's
//! built-in table, for every built-in and awkward arguments:
//!
//! - `+ - * /` and `sqrt` are IEEE binary32 operations (LANGUAGE.md: "IEEE binary32 in the
//!   point shader"), so they are correctly rounded: the reference does each in f64 and rounds
//!   it to f32 once (exact in f64 for `*`; for `+ - / sqrt` f64 then f32 rounds correctly,
//!   since 53 >= 2 * 24 + 2), and the shader must give exactly those bits. Built-ins that the
//!   contract defines by a formula of such operations (`mod`, `mix`, `reflect`, `dot`, ...) are
//!   rounded after each operation of the formula, and must match exactly too; so must those
//!   that do not round at all (`floor`, `min`, `abs`, `step`, `?:`, ...).
//! - LANGUAGE.md states no accuracy for the transcendentals, nor for `smoothstep`, `length`
//!   and `normalize`. The project documents them (runtime `point.rs` and `lib.rs`) as the f64
//!   function of the exact inputs, within 2^-50 relative, rounded to f32 once. The reference
//!   is the f64 formula rounded once; two roundings of values that close to the same real
//!   number are equal or neighbours, so the shader must be within 1 ulp of it.
//! - `noise` has no independent formula here: it is only held to folding = run time and its
//!   [0, 1] range.

use shadecut::abi::PointInputs;
use shadecut::compile::compile_source;
use shadecut::interp::eval_point;
use shadecut::ir::{Inst, Stmt};

/// What the shader's value must be, given the reference `r`.
#[derive(Clone, Copy, Debug)]
enum Expect {
    /// The same bits (any NaN matches any NaN).
    Exact,
    /// At most this many units in the last place away (infinities and NaN exactly).
    Ulps(u32),
    /// No reference: a value in [0, 1].
    UnitRange,
}
use Expect::*;

/// Rounds to binary32 once.
fn r(x: f64) -> f64 {
    x as f32 as f64
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    // dot(a, b) = a.x * b.x + a.y * b.y + a.z * b.z, left to right, each operation rounded.
    r(r(r(a[0] * b[0]) + r(a[1] * b[1])) + r(a[2] * b[2]))
}

/// `{k}` stands for the k-th argument; the reference gets the arguments as exact f64 values.
type Reference = fn(&[f64]) -> f64;

const CASES: &[(&str, &[f32], Expect, Reference)] = &[
    ("{0} + {1}", &[0.1, 0.2], Exact, |a| r(a[0] + a[1])),
    ("{0} + {1}", &[1.0, 1e-30], Exact, |a| r(a[0] + a[1])),
    ("{0} - {1} * {2}", &[1.0, 3.0, 0.333_333_34], Exact, |a| r(a[0] - r(a[1] * a[2]))),
    ("{0} * {0}", &[-1.5], Exact, |a| r(a[0] * a[0])),
    ("{0} * {1}", &[3e38, 10.0], Exact, |a| r(a[0] * a[1])),
    ("{0} / {1}", &[1.0, 3.0], Exact, |a| r(a[0] / a[1])),
    ("{0} / {1}", &[1.0, 0.0], Exact, |a| r(a[0] / a[1])),
    ("{0} / {1}", &[0.0, 0.0], Exact, |a| r(a[0] / a[1])),
    ("sqrt({0})", &[2.0], Exact, |a| r(a[0].sqrt())),
    ("sqrt({0})", &[-1.0], Exact, |a| r(a[0].sqrt())),
    ("pow({0}, {1})", &[0.7, 3.3], Ulps(1), |a| r(a[0].powf(a[1]))),
    ("pow({0}, {1})", &[-2.0, 3.0], Ulps(1), |a| r(a[0].powf(a[1]))),
    ("pow({0}, {1})", &[-2.0, 0.5], Ulps(1), |a| r(a[0].powf(a[1]))),
    ("pow({0}, {1})", &[0.999, 5000.0], Ulps(1), |a| r(a[0].powf(a[1]))),
    ("exp({0})", &[89.0], Ulps(1), |a| r(a[0].exp())),
    ("exp({0})", &[-3.5], Ulps(1), |a| r(a[0].exp())),
    ("log({0})", &[1e-30], Ulps(1), |a| r(a[0].ln())),
    ("sin({0})", &[100.5], Ulps(1), |a| r(a[0].sin())),
    ("cos({0})", &[100.5], Ulps(1), |a| r(a[0].cos())),
    ("tan({0})", &[1.570_796_4], Ulps(1), |a| r(a[0].tan())),
    ("asin({0})", &[0.3], Ulps(1), |a| r(a[0].asin())),
    ("acos({0})", &[0.3], Ulps(1), |a| r(a[0].acos())),
    ("atan({0})", &[-0.5], Ulps(1), |a| r(a[0].atan())),
    ("atan({0}, {1})", &[-0.5, -2.0], Ulps(1), |a| r(a[0].atan2(a[1]))),
    ("atan({0}, {1})", &[1.0, 0.0], Ulps(1), |a| r(a[0].atan2(a[1]))),
    // mod(a, b) = a - b * floor(a / b)
    ("mod({0}, {1})", &[-7.5, 2.0], Exact, |a| r(a[0] - r(a[1] * r(a[0] / a[1]).floor()))),
    ("mod({0}, {1})", &[-1e-10, 1.0], Exact, |a| r(a[0] - r(a[1] * r(a[0] / a[1]).floor()))),
    ("mod({0}, {1})", &[5.3, -2.0], Exact, |a| r(a[0] - r(a[1] * r(a[0] / a[1]).floor()))),
    // b * floor(a / b) is inexact here: rounding it before the subtraction shows.
    ("mod({0}, {1})", &[10.1, 0.3], Exact, |a| r(a[0] - r(a[1] * r(a[0] / a[1]).floor()))),
    ("floor({0})", &[-2.5], Exact, |a| a[0].floor()),
    ("ceil({0})", &[-2.5], Exact, |a| a[0].ceil()),
    ("sign({0})", &[-2.5], Exact, |_| -1.0),
    ("sign({0})", &[0.0], Exact, |_| 0.0),
    ("step({0}, {1})", &[0.2, 0.5], Exact, |_| 1.0),
    ("step({0}, {1})", &[0.5, 0.2], Exact, |_| 0.0),
    // smoothstep: t = clamp((x - e0) / (e1 - e0), 0, 1), then t * t * (3 - 2 * t).
    ("smoothstep({0}, {2}, {1})", &[0.2, 0.5, 0.8], Ulps(1), |a| {
        let t = ((a[1] - a[0]) / (a[2] - a[0])).clamp(0.0, 1.0);
        r(t * t * (3.0 - 2.0 * t))
    }),
    ("smoothstep({0}, {1}, {2})", &[0.0, 1.0, 1.5], Exact, |_| 1.0),
    // clamp(x, lo, hi) = min(max(x, lo), hi)
    ("clamp({0}, {1}, {2})", &[0.7, 0.1, 0.4], Exact, |a| a[0].max(a[1]).min(a[2])),
    ("clamp({0}, {1}, {2})", &[-0.7, 0.1, 0.4], Exact, |a| a[0].max(a[1]).min(a[2])),
    // mix(a, b, t) = a * (1 - t) + b * t
    ("mix({1}, {2}, {0})", &[0.7, 0.1, 0.4], Exact, |a| r(r(a[1] * r(1.0 - a[0])) + r(a[2] * a[0]))),
    ("min({0}, {1})", &[0.5, -3.0], Exact, |a| a[0].min(a[1])),
    ("max({0}, {1})", &[0.5, -3.0], Exact, |a| a[0].max(a[1])),
    ("abs({0})", &[-3.0], Exact, |a| a[0].abs()),
    // radians and degrees: one multiplication by the binary32 constant π/180 (or 180/π).
    ("radians({0})", &[45.0], Exact, |a| r(a[0] * r(std::f64::consts::PI / 180.0))),
    ("degrees({0})", &[0.7], Exact, |a| r(a[0] * r(180.0 / std::f64::consts::PI))),
    ("length(vector({0}, {1}, {2}))", &[1e-30, 2e-30, 3e-30], Ulps(1), |a| r((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())),
    ("length(vector({0}, {1}, {2}))", &[3.0, 4.0, 12.0], Exact, |_| 13.0),
    ("normalize(vector({0}, {1}, {2})).y", &[1.0, 2.0, 3.0], Ulps(1), |a| r(a[1] / (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())),
    ("normalize(vector({0})).x", &[0.0], Exact, |_| 0.0),
    ("dot(vector({0}, {1}, {2}), vector({2}, {1}, {0}))", &[0.1, 0.2, 0.3], Exact, |a| dot([a[0], a[1], a[2]], [a[2], a[1], a[0]])),
    // cross(a, b).z = a.x * b.y - a.y * b.x
    ("cross(vector({0}, {1}, {2}), vector({2}, {0}, {1})).z", &[0.1, 0.2, 0.3], Exact, |a| r(r(a[0] * a[0]) - r(a[1] * a[2]))),
    // distance(a, b) = length(a - b), the difference rounded per component.
    ("distance(vector({0}), vector({1}))", &[0.25, -1.5], Ulps(1), |a| {
        let d = r(a[0] - a[1]);
        r((3.0 * d * d).sqrt())
    }),
    // reflect(I, N) = I - 2 * dot(N, I) * N
    ("reflect(vector({0}, {1}, {2}), vector(0, 0, 1)).z", &[0.3, 0.4, -0.5], Exact, |a| {
        let d = dot([0.0, 0.0, 1.0], [a[0], a[1], a[2]]);
        r(a[2] - r(r(2.0 * d) * 1.0))
    }),
    // faceforward(N, I) = dot(I, N) < 0 ? N : -N
    ("faceforward(vector(0, 0, 1), vector({0}, {1}, {2})).z", &[0.3, 0.4, 0.5], Exact, |a| if dot([a[0], a[1], a[2]], [0.0, 0.0, 1.0]) < 0.0 { 1.0 } else { -1.0 }),
    ("faceforward(vector(0, 0, 1), vector({0}, {1}, {2})).z", &[0.3, 0.4, -0.5], Exact, |a| if dot([a[0], a[1], a[2]], [0.0, 0.0, 1.0]) < 0.0 { 1.0 } else { -1.0 }),
    ("{0} > {1} ? {0} : {1} * 2", &[0.3, 0.7], Exact, |a| if a[0] > a[1] { a[0] } else { r(a[1] * 2.0) }),
    ("noise({0})", &[1.7], UnitRange, |_| f64::NAN),
    ("noise(vector({0}, {1}, {2}))", &[1.7, -3.2, 0.5], UnitRange, |_| f64::NAN),
    ("vnoise(vector({0}, {1}, {2})).z", &[1.7, -3.2, 0.5], UnitRange, |_| f64::NAN),
];

fn literal(x: f32) -> String {
    // Shortest round-trip text: the parser reads it back as exactly `x`.
    if x < 0.0 { format!("({x:?})") } else { format!("{x:?}") }
}

fn substitute(template: &str, args: &[String]) -> String {
    let mut text = template.to_string();
    for (k, a) in args.iter().enumerate() {
        text = text.replace(&format!("{{{k}}}"), a);
    }
    text
}

/// Position of `x` on the line of binary32 values (both zeros at 0), for ulp distances.
fn ordinal(x: f32) -> i64 {
    let bits = x.to_bits() as i32 as i64;
    if bits < 0 { -(bits & 0x7fff_ffff) } else { bits }
}

/// Whether `got` meets `expect` against the reference `want`.
fn meets(got: f32, want: f32, expect: Expect) -> bool {
    match expect {
        Exact => got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
        Ulps(n) if got.is_finite() && want.is_finite() => (ordinal(got) - ordinal(want)).unsigned_abs() <= n as u64,
        Ulps(_) => got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
        UnitRange => (0.0..=1.0).contains(&got),
    }
}

#[test]
fn folding_and_run_time_give_the_reference_value() {
    let mut failures = Vec::new();
    for &(template, values, expect, reference) in CASES {
        let literals: Vec<String> = values.iter().map(|&x| literal(x)).collect();
        let names: Vec<String> = (0..values.len()).map(|k| format!("p{k}")).collect();
        let folded_src = format!("color f() {{ return color({}); }}", substitute(template, &literals));
        let params: Vec<String> = names.iter().zip(&literals).map(|(n, l)| format!("float {n} = {l}")).collect();
        let runtime_src = format!("color f({}) {{ return color({}); }}", params.join(", "), substitute(template, &names));
        let folded = compile_source("folded.sl", &folded_src, None).unwrap_or_else(|e| panic!("{e}"));
        let runtime = compile_source("runtime.sl", &runtime_src, None).unwrap_or_else(|e| panic!("{e}"));
        // The folded program is a single constant: nothing is left to evaluate at run time.
        let only_constants = folded.program.body.iter().all(|s| matches!(s, Stmt::Def(v) if matches!(folded.program.inst(*v), Inst::Const(_) | Inst::ConstVec(_))));
        assert!(only_constants, "`{template}` did not fold:\n{}", shadecut::ir::print::print(&folded.program));
        let x = PointInputs::default();
        let a = eval_point(&folded.program, &x, &[], &[]);
        let b = eval_point(&runtime.program, &x, &runtime.default_params(), &[]);
        if a.map(f32::to_bits) != b.map(f32::to_bits) {
            failures.push(format!("`{template}` with {values:?}: folded {a:?}, run time {b:?}"));
        }
        let args: Vec<f64> = values.iter().map(|&v| v as f64).collect();
        let want = reference(&args) as f32;
        for (what, got) in [("folded", a[0]), ("run time", b[0])] {
            if !meets(got, want, expect) {
                failures.push(format!("`{template}` with {values:?}: {what} {got:?} ({:#010x}), reference {want:?} ({:#010x}), expected {expect:?}", got.to_bits(), want.to_bits()));
            }
        }
    }
    assert!(failures.is_empty(), "{} mismatches:\n{}", failures.len(), failures.join("\n"));
}
