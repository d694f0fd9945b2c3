//! The checks behind the fuzz targets in `fuzz/` (and the corpus replay in `tests/jit_fuzz.rs`):
//! each takes the fuzzer's bytes and returns `Err(description)` on a finding. They never
//! panic on their own; a panic inside is a finding too (the fuzzer reports it).
//!
//! - [`interval_soundness`]: bytes -> a generated well-typed shader ([`super::testgen`]),
//!   random boxes and points inside -> JIT s1 values inside the JIT's s2 and s3 bounds, bounds
//!   never NaN, and the JIT equal to the interpreter, both as compiled by default and as its
//!   inline interval code computes on its own (`IntervalCode::InlineNoFallback`, wherever
//!   that did not bail); and the cluster bound (`lift::cluster`) on clusters of unit-direction
//!   points, equal to the interpreter's and holding s1 at every point and light direction;
//!   and s3 for unit inputs over a bin of views about `+z` (the view-binned importance
//!   tables), equal to the interpreter's and holding s1 at unit views of the bin and unit
//!   light directions of the box.
//! - [`front_end`]: bytes as shader source -> the compiler returns (no panic, no hang, no stack
//!   overflow); whatever compiles also JIT-compiles and runs.
//! - [`intrinsics`]: every interval intrinsic, called through its C ABI wrapper, against an
//!   independent oracle (point values at endpoints and sampled points; exact f64 arithmetic
//!   for `+ - *`).

#![allow(clippy::type_complexity, clippy::nonminimal_bool)]

use std::path::Path;
use std::sync::LazyLock;

use shadecut_runtime::abi;
use shadecut_runtime::{Box3, Interval, Tri, point};

use super::soundness::{Rng, random_boxes, random_point, sample_inside};
use super::{cluster, diff, testgen};
use crate::compile;
use crate::ir::builtin;
use crate::abi::{PointInputs, Variant};
use crate::jit::{IntervalCode, JitOptions, JitShader};

fn seed_of(data: &[u8]) -> u64 {
    // FNV-1a: the boxes and points depend on every byte.
    data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// See the module docs. `shader_dir` is where generated texture names resolve (`shaders/`).
pub fn interval_soundness(data: &[u8], shader_dir: &Path) -> Result<(), String> {
    let source = testgen::shader_from_bytes(data);
    let shader = compile::compile_source("fuzz.sl", &source, Some(shader_dir)).map_err(|e| format!("generated shader does not compile:\n{source}\n{e}"))?;
    let shader = std::sync::Arc::new(shader);
    let jit = JitShader::from_arc(shader.clone()).map_err(|e| e.to_string())?;
    // The inline interval code on its own, without the all-calls rerun of its bails.
    let inline = JitShader::with_options(shader, JitOptions { interval_code: IntervalCode::InlineNoFallback }).map_err(|e| e.to_string())?;
    let params = jit.shader().default_params();
    let mut rng = Rng::new(seed_of(data));
    let x = random_point(&mut rng);
    diff::check_point(&jit, &x, &params).map_err(|e| format!("{e}\n{source}"))?;
    for variant in [Variant::S2, Variant::S3] {
        for _ in 0..3 {
            let boxes = random_boxes(&mut rng, variant);
            diff::check_bounds(&jit, variant, &boxes, &params).map_err(|e| format!("{e}\n{source}"))?;
            diff::check_inline(&inline, variant, &boxes, &params).map_err(|e| format!("{e}\n{source}"))?;
            let (lo, hi) = jit.bounds(variant, &boxes, &params).map_err(|e| e.to_string())?;
            if lo.iter().chain(&hi).any(|b| b.is_nan()) {
                return Err(format!("{} NaN bound {lo:?}..{hi:?} on {boxes:?}\n{source}", variant.name()));
            }
            for k in 0..20 {
                let x = sample_inside(&mut rng, &boxes, k);
                let v = jit.eval(&x, &params);
                if (0..3).any(|c| !v[c].is_nan() && !(lo[c] <= v[c] && v[c] <= hi[c])) {
                    return Err(format!("{} unsound: s1({x:?}) = {v:?} not in {lo:?}..{hi:?} on {boxes:?}\n{source}", variant.name()));
                }
            }
        }
    }
    // The cluster bound (`lift::cluster`), on a cluster of unit-direction points.
    for n in [1, 4] {
        let (points, l, dirs) = cluster::random_cluster(&mut rng, n);
        let r = cluster::check_cluster(&jit, &points, &l, &dirs, &params).map_err(|e| format!("{e}\n{source}"))?;
        if r.lo.iter().chain(&r.hi).any(|b| b.is_nan()) {
            return Err(format!("NaN cluster bound {:?}..{:?}\n{source}", r.lo, r.hi));
        }
    }
    view_bin(&jit, &mut rng, &params).map_err(|e| format!("{e}\n{source}"))
}

/// s3 for unit inputs (`JitShader::bound_s3_unit`) on a bin of views `I = -(sin θ, 0, cos θ)`
/// about the normal `+z` (`Ng` the same, `dPdu` `+x`, the rest a random point) and a box of
/// light directions: the JIT equals the interpreter, and s1 at unit members lies inside.
fn view_bin(jit: &JitShader, rng: &mut Rng, params: &[[f32; 3]]) -> Result<(), String> {
    let s = jit.shader();
    let theta = rng.range(0.0, 3.1) as f64;
    // A bin within [0, π], as the tables' are (past π the view box would not be ordered).
    let width = 10f64.powf(rng.range(-4.0, -0.5) as f64).min(std::f64::consts::PI - theta);
    let mut x = random_point(rng);
    x.n = [0.0, 0.0, 1.0];
    x.ng = x.n;
    x.dpdu = [1.0, 0.0, 0.0];
    let mut boxes = crate::abi::BoxInputs::from_point(&x);
    boxes.i = crate::render::importance::table::views(theta, theta + width);
    let centre = rng.direction();
    let spread = 10f32.powf(rng.range(-3.0, 0.0));
    boxes.l = [0, 1, 2].map(|c| Interval::new((centre[c] - spread).max(-1.0), (centre[c] + spread).min(1.0)));
    let want = crate::interp::eval_bounds_unit(&s.program, s.lifting(Variant::S3), &boxes, params, &s.textures).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    let got = jit.bound_s3_unit(&boxes, params).map_err(|e| e.to_string())?;
    let same = |a: [f32; 3], b: [f32; 3]| (0..3).all(|c| a[c].to_bits() == b[c].to_bits() || (a[c].is_nan() && b[c].is_nan()));
    if !(same(want.0, got.0) && same(want.1, got.1)) {
        return Err(format!("s3 for unit inputs on a view bin {boxes:?}: interpreter {want:?}, JIT {got:?}"));
    }
    for _ in 0..20 {
        let t = theta + width * rng.unit() as f64;
        let i = point::normalize([-(t.sin() as f32), 0.0, -(t.cos() as f32)]);
        let l = point::normalize([0, 1, 2].map(|c| centre[c] + spread * rng.range(-1.0, 1.0)));
        let inside = |v: [f32; 3], b: &Box3| (0..3).all(|c| b[c].lo <= v[c] && v[c] <= b[c].hi);
        if !inside(i, &boxes.i) || !inside(l, &boxes.l) {
            continue;
        }
        let v = jit.eval(&PointInputs { i, l, ..x }, params);
        if (0..3).any(|c| !v[c].is_nan() && !(v[c] <= got.1[c])) {
            return Err(format!("s3 for unit inputs unsound: s1 at view {i:?} light {l:?} = {v:?} above {:?} on {boxes:?}", got.1));
        }
    }
    Ok(())
}

/// See the module docs. Absolute texture paths are skipped (a name like `/dev/zero` would make
/// the texture loader read forever: a hazard of the file system, not of the compiler).
pub fn front_end(data: &[u8]) -> Result<(), String> {
    let Ok(text) = crate::lang::source::decode(data) else { return Ok(()) };
    if text.contains("\"/") || text.contains("\"\\") || text.contains("..") {
        return Ok(());
    }
    let dir = std::env::temp_dir().join("shadecut-fuzz-empty");
    let _ = std::fs::create_dir_all(&dir);
    let Ok(shader) = compile::compile_source("fuzz.sl", text, Some(&dir)) else { return Ok(()) };
    let jit = JitShader::new(shader).map_err(|e| format!("compiled but the JIT failed: {e}\n{text}"))?;
    let params = jit.shader().default_params();
    let x = PointInputs::default();
    diff::check_point(&jit, &x, &params)?;
    for v in [Variant::S2, Variant::S3] {
        jit.prepare(v).map_err(|e| format!("compiled but the JIT failed: {e}\n{text}"))?;
    }
    Ok(())
}

struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    fn float(&mut self) -> f32 {
        const SPECIAL: [f32; 16] = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, f32::MIN_POSITIVE, 1e-45, -1e30, 3.0, -0.5, 1e-7, 100.0];
        let tag = self.byte();
        if tag < 96 {
            SPECIAL[(tag % 16) as usize]
        } else {
            let bits = u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()]);
            let x = f32::from_bits(bits);
            if x.is_nan() { 0.0 } else { x }
        }
    }

    fn interval(&mut self) -> Interval {
        let (a, b) = (self.float(), self.float());
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        Interval { lo, hi, nan: self.byte() & 7 == 0 }
    }
}

/// Points of `i` to try: both ends, a few inside, NaN if the interval allows it.
fn samples(i: Interval, rng: &mut Rng) -> Vec<f32> {
    let mut out = vec![i.lo, i.hi];
    if i.lo <= 0.0 && 0.0 <= i.hi {
        out.extend([0.0, -0.0]);
    }
    for _ in 0..4 {
        let t = rng.unit() as f64;
        let x = (i.lo as f64 + t * (i.hi as f64 - i.lo as f64)) as f32;
        if x.is_finite() && i.lo <= x && x <= i.hi {
            out.push(x);
        }
        if i.lo < i.hi {
            out.push(i.lo.next_up().min(i.hi));
            out.push(i.hi.next_down().max(i.lo));
        }
    }
    if i.nan {
        out.push(f32::NAN);
    }
    out
}

fn contains(r: Interval, x: f32) -> bool {
    if x.is_nan() { r.nan } else { r.lo <= x && x <= r.hi }
}

fn well_formed(r: Interval) -> bool {
    !r.lo.is_nan() && !r.hi.is_nan() && r.lo <= r.hi
}

/// `lo <= a + b <= hi` exactly (a, b finite): the f64 sum plus its TwoSum error is exact.
fn sum_inside(r: Interval, a: f32, b: f32) -> bool {
    let (a, b) = (a as f64, b as f64);
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    let (lo, hi) = (r.lo as f64, r.hi as f64);
    let above_lo = lo < s || (lo == s && e >= 0.0);
    let below_hi = s < hi || (s == hi && e <= 0.0);
    above_lo && below_hi
}

type IvUnary = unsafe extern "C" fn(f32, f32, u8, *mut Interval);
type IvBinary = unsafe extern "C" fn(f32, f32, u8, f32, f32, u8, *mut Interval);
type IvCmp = extern "C" fn(f32, f32, u8, f32, f32, u8) -> u8;

/// The runtime wrapper the built-in table names for an operation, checked against the
/// signature the caller will call it with.
fn wrapper(symbol: &str, params: &[abi::AbiTy]) -> *const u8 {
    match abi::symbol(symbol) {
        Some(s) if s.params == params => s.addr,
        Some(_) => panic!("{symbol}: its signature is not the one the table's kind of operation has"),
        None => panic!("{symbol}: not in the runtime's symbol table"),
    }
}

use abi::AbiTy::{F32, Ptr, U8};

/// The unary operations of the built-in table, each with the interval wrapper compiled code
/// calls and the point function, plus the float noise. Order: the table's (corpus files
/// name operations by index).
fn unary_ops() -> Vec<(&'static str, IvUnary, fn(f32) -> f32)> {
    let mut ops: Vec<(&'static str, IvUnary, fn(f32) -> f32)> = builtin::UNARY
        .iter()
        .map(|r| {
            let addr = wrapper(r.interval_symbol, &[F32, F32, U8, Ptr]);
            // SAFETY: the address is the runtime function of exactly this signature (checked above).
            (r.name, unsafe { std::mem::transmute::<*const u8, IvUnary>(addr) }, r.point)
        })
        .collect();
    ops.push(("noise", abi::rt_noise_i, point::noise1));
    ops
}

/// The binary operations of the built-in table, as [`unary_ops`].
fn binary_ops() -> Vec<(&'static str, IvBinary, fn(f32, f32) -> f32)> {
    builtin::BINARY
        .iter()
        .map(|r| {
            let addr = wrapper(r.interval_symbol, &[F32, F32, U8, F32, F32, U8, Ptr]);
            // SAFETY: as in `unary_ops`.
            (r.name, unsafe { std::mem::transmute::<*const u8, IvBinary>(addr) }, r.point)
        })
        .collect()
}

/// The comparisons: the table's point functions, and the runtime's tri-state wrappers
/// `rt_<name>_ii` (the JIT inlines comparisons; the wrappers are the reference).
fn compare_ops() -> Vec<(&'static str, IvCmp, fn(f32, f32) -> bool)> {
    builtin::COMPARE
        .iter()
        .map(|r| {
            let addr = wrapper(&format!("rt_{}_ii", r.name), &[F32, F32, U8, F32, F32, U8]);
            // SAFETY: as in `unary_ops`.
            (r.name, unsafe { std::mem::transmute::<*const u8, IvCmp>(addr) }, r.point)
        })
        .collect()
}

fn call_unary(f: IvUnary, x: Interval) -> Interval {
    let mut out = Interval::ZERO;
    // SAFETY: `out` is a valid Interval for the wrapper to write.
    unsafe { f(x.lo, x.hi, x.nan as u8, &mut out) };
    out
}

fn call_binary(f: IvBinary, a: Interval, b: Interval) -> Interval {
    let mut out = Interval::ZERO;
    // SAFETY: as above.
    unsafe { f(a.lo, a.hi, a.nan as u8, b.lo, b.hi, b.nan as u8, &mut out) };
    out
}

fn call_box(f: unsafe extern "C" fn(f32, f32, u8, f32, f32, u8, f32, f32, u8, *mut Interval), b: Box3) -> Interval {
    let mut out = Interval::ZERO;
    // SAFETY: as above.
    unsafe { f(b[0].lo, b[0].hi, b[0].nan as u8, b[1].lo, b[1].hi, b[1].nan as u8, b[2].lo, b[2].hi, b[2].nan as u8, &mut out) };
    out
}

/// See the module docs: the first byte picks the intrinsic, the rest the intervals.
pub fn intrinsics(data: &[u8]) -> Result<(), String> {
    let mut bytes = Bytes { data, pos: 0 };
    // Looked up once per process, not per input.
    static UNARY: LazyLock<Vec<(&'static str, IvUnary, fn(f32) -> f32)>> = LazyLock::new(unary_ops);
    static BINARY: LazyLock<Vec<(&'static str, IvBinary, fn(f32, f32) -> f32)>> = LazyLock::new(binary_ops);
    static COMPARE: LazyLock<Vec<(&'static str, IvCmp, fn(f32, f32) -> bool)>> = LazyLock::new(compare_ops);
    let (unary, binary, compare) = (&*UNARY, &*BINARY, &*COMPARE);
    let op = bytes.byte() as usize % (unary.len() + binary.len() + compare.len() + 3);
    let a = bytes.interval();
    let b = bytes.interval();
    let c = bytes.interval();
    let mut rng = Rng::new(seed_of(data));
    let bad = |name: &str, r: Interval, what: String| Err(format!("{name}: {what} not in {r:?} (inputs {a:?} {b:?} {c:?})"));
    if op < unary.len() {
        let (name, f, p) = unary[op];
        let r = call_unary(f, a);
        if !well_formed(r) {
            return bad(name, r, "ill-formed result".into());
        }
        for x in samples(a, &mut rng) {
            let v = p(x);
            if !contains(r, v) {
                return bad(name, r, format!("{name}({x:e}) = {v:e}"));
            }
        }
        return Ok(());
    }
    let op = op - unary.len();
    if op < binary.len() {
        let (name, f, p) = binary[op];
        let r = call_binary(f, a, b);
        if !well_formed(r) {
            return bad(name, r, "ill-formed result".into());
        }
        let sb = samples(b, &mut rng);
        for x in samples(a, &mut rng) {
            for &y in &sb {
                let v = p(x, y);
                if !contains(r, v) {
                    return bad(name, r, format!("{name}({x:e}, {y:e}) = {v:e}"));
                }
                // Exact real results for + - * (finite operands, finite result range).
                let exact_ok = match name {
                    "add" if x.is_finite() && y.is_finite() && !v.is_infinite() => sum_inside(r, x, y),
                    "sub" if x.is_finite() && y.is_finite() && !v.is_infinite() => sum_inside(r, x, -y),
                    "mul" if x.is_finite() && y.is_finite() => {
                        let e = x as f64 * y as f64;
                        r.lo as f64 <= e && e <= r.hi as f64
                    }
                    _ => true,
                };
                if !exact_ok {
                    return bad(name, r, format!("the exact {name}({x:e}, {y:e})"));
                }
            }
        }
        return Ok(());
    }
    let op = op - binary.len();
    if op < compare.len() {
        let (name, f, p) = compare[op];
        let t = f(a.lo, a.hi, a.nan as u8, b.lo, b.hi, b.nan as u8);
        if t > 2 {
            return Err(format!("{name}: tri {t}"));
        }
        let sb = samples(b, &mut rng);
        for x in samples(a, &mut rng) {
            for &y in &sb {
                let v = p(x, y);
                let ok = if v { t != Tri::False as u8 } else { t != Tri::True as u8 };
                if !ok {
                    return Err(format!("{name}({x:e}, {y:e}) = {v} but the tri is {t} (inputs {a:?} {b:?})"));
                }
            }
        }
        return Ok(());
    }
    let op = op - compare.len();
    let bx = [a, b, c];
    let pts: Vec<[f32; 3]> = {
        let (sa, sb, sc) = (samples(a, &mut rng), samples(b, &mut rng), samples(c, &mut rng));
        (0..24).map(|k| [sa[k % sa.len()], sb[(k / 2) % sb.len()], sc[(k / 3) % sc.len()]]).collect()
    };
    match op {
        0 => {
            let r = call_box(abi::rt_length_b, bx);
            for v in &pts {
                if !well_formed(r) || !contains(r, point::length(*v)) {
                    return bad("length", r, format!("length({v:?}) = {}", point::length(*v)));
                }
            }
        }
        1 => {
            let mut out = [Interval::ZERO; 3];
            // SAFETY: `out` is a valid box to write.
            unsafe { abi::rt_normalize_b(a.lo, a.hi, a.nan as u8, b.lo, b.hi, b.nan as u8, c.lo, c.hi, c.nan as u8, &mut out) };
            for v in &pts {
                let n = point::normalize(*v);
                for k in 0..3 {
                    if !well_formed(out[k]) || !contains(out[k], n[k]) {
                        return bad("normalize", out[k], format!("normalize({v:?})[{k}] = {}", n[k]));
                    }
                }
            }
        }
        _ => {
            let mut out = Interval::ZERO;
            // SAFETY: as above.
            unsafe { abi::rt_smoothstep_iii(a.lo, a.hi, a.nan as u8, b.lo, b.hi, b.nan as u8, c.lo, c.hi, c.nan as u8, &mut out) };
            for v in &pts {
                let s = point::smoothstep(v[0], v[1], v[2]);
                if !well_formed(out) || !contains(out, s) {
                    return bad("smoothstep", out, format!("smoothstep({v:?}) = {s}"));
                }
            }
        }
    }
    Ok(())
}
