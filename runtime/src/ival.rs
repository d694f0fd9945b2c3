//! Interval versions of every [`crate::point`] function (same names), on [`Interval`] and
//! [`Box3`]; comparisons return [`Tri`].
//!
//! Each function returns an enclosure of every non-NaN value the point function returns
//! for inputs in the input intervals (and of the exact real value), with `nan` set when the
//! point value may be NaN. See the crate docs for the rounding argument.

use crate::interval::{is_odd_integer, product_error, 
    Box3, Interval, add_down, add_up, down_f64, from_f64_bounds, libm_hi, libm_lo, rel_down, rel_up, up_f64,
};
use crate::noise;
use crate::tri::Tri;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

const INF: f32 = f32::INFINITY;
const NINF: f32 = f32::NEG_INFINITY;

// ---------------------------------------------------------------------------------------
// f64 directed rounding by error-free transformations (no MXCSR changes).

/// Lower bound of a + b (f64, no NaN inputs, not inf + -inf).
#[inline]
fn add_down64(a: f64, b: f64) -> f64 {
    let s = a + b;
    if a.is_infinite() || b.is_infinite() {
        return s;
    }
    if s.is_infinite() {
        return if s > 0.0 { f64::MAX } else { s };
    }
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    if e >= 0.0 { s } else { s.next_down() }
}

#[inline]
fn add_up64(a: f64, b: f64) -> f64 {
    -add_down64(-a, -b)
}

/// Tiny results: the fma residual may underflow, so step unconditionally there.
const TINY64: f64 = 1e-270;

/// Lower bound of a * b for a, b >= 0.
#[inline]
fn mul_down64(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        return 0.0;
    }
    let p = a * b;
    if p.is_infinite() {
        return if a.is_infinite() || b.is_infinite() { p } else { f64::MAX };
    }
    if p < TINY64 {
        return p.next_down().max(0.0);
    }
    let e = product_error(a, b, p);
    if e >= 0.0 { p } else { p.next_down() }
}

/// Upper bound of a * b for a, b >= 0.
#[inline]
fn mul_up64(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 {
        return 0.0;
    }
    let p = a * b;
    if p.is_infinite() {
        return p;
    }
    if p < TINY64 {
        return p.next_up();
    }
    let e = product_error(a, b, p);
    if e <= 0.0 { p } else { p.next_up() }
}

/// Lower bound of a / d for a >= 0, d > 0 (finite or inf).
#[inline]
fn div_down64(a: f64, d: f64) -> f64 {
    if a == 0.0 || d == f64::INFINITY {
        return if a.is_infinite() { f64::MAX } else { 0.0 };
    }
    let q = a / d;
    if q.is_infinite() {
        return if a.is_infinite() { q } else { f64::MAX };
    }
    if q < TINY64 || a < TINY64 {
        return q.next_down().max(0.0);
    }
    // residual q*d - a; > 0 means q is above the exact quotient
    let e = q.mul_add(d, -a);
    if e <= 0.0 { q } else { q.next_down() }
}

/// Upper bound of a / d for a >= 0, d > 0.
#[inline]
fn div_up64(a: f64, d: f64) -> f64 {
    if a == 0.0 {
        return 0.0;
    }
    if d == f64::INFINITY {
        return if a.is_infinite() { f64::INFINITY } else { 0.0 };
    }
    let q = a / d;
    if q.is_infinite() {
        return q;
    }
    if q < TINY64 || a < TINY64 {
        return q.next_up();
    }
    let e = q.mul_add(d, -a);
    if e >= 0.0 { q } else { q.next_up() }
}

/// Lower bound of sqrt(s), s >= 0.
#[inline]
fn sqrt_down64(s: f64) -> f64 {
    let r = s.sqrt();
    if s == 0.0 || s.is_infinite() {
        return r;
    }
    if s < TINY64 {
        return r.next_down().max(0.0);
    }
    let e = r.mul_add(r, -s);
    if e <= 0.0 { r } else { r.next_down() }
}

/// Upper bound of sqrt(s), s >= 0.
#[inline]
fn sqrt_up64(s: f64) -> f64 {
    let r = s.sqrt();
    if s == 0.0 || s.is_infinite() {
        return r;
    }
    if s < TINY64 {
        return r.next_up();
    }
    let e = r.mul_add(r, -s);
    if e >= 0.0 { r } else { r.next_up() }
}

/// Bounds of v^k for v >= 0 (f64, exactly an f32 value), k >= 1, by binary exponentiation
/// with directed products. Overflow gives `[MAX, inf]`, underflow `[0, tiny]`.
fn pow_mag_bounds(v: f64, k: u128) -> (f64, f64) {
    if v == 0.0 || v == 1.0 || v.is_infinite() {
        return (v, v);
    }
    let (mut rl, mut rh) = (1.0f64, 1.0f64);
    let (mut bl, mut bh) = (v, v);
    let mut k = k;
    loop {
        if k & 1 == 1 {
            rl = mul_down64(rl, bl);
            rh = mul_up64(rh, bh);
        }
        k >>= 1;
        if k == 0 {
            break;
        }
        bl = mul_down64(bl, bl);
        bh = mul_up64(bh, bh);
        // Saturated: the rest cannot change the outcome's f32 image.
        if bl >= f64::MAX && bh == f64::INFINITY {
            return (f64::MAX, f64::INFINITY);
        }
    }
    (rl, rh)
}

// ---------------------------------------------------------------------------------------
// Fast forms: round-to-nearest f64 and an error window (used by `length`, `normalize` and
// integer `pow`).
//
// A value `q` computed in round-to-nearest f64 with a proven relative error bound lies, with
// the exact real value `x`, in the window `[q - eps·|q|, q + eps·|q|]` once `eps` exceeds that
// bound plus the window's own two roundings (each at most 2^-53 relative: `w = fl(|q|·eps)`
// is within 2^-53 of `|q|·eps`, and `fl(q ± w)` within 2^-53 of `q ± w`, so `eps` larger
// than the error bound by 3·2^-53 suffices). When no f32 value lies inside the window, every
// real in it has the same outward f32 roundings, so those of the window's ends are those of
// `x`: the tightest f32 bounds of `x`, which no sound f32 bound can undercut, so never looser
// than the exact (directed-rounding) path and equal to it wherever that one is tightest.
// When an f32 value lies inside (about 2^24·2·eps of the cases, and whenever `x` itself is
// an f32 value other than a window of width 0), [`up_in`] / [`down_in`] say so and the
// caller takes the exact path.

/// Which form computes `length`, `normalize` and integer `pow`: the fast form with the exact
/// path as its fallback (what every caller uses), or the exact path alone (its tests' oracle).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Path {
    Fast,
    Exact,
}

/// Relative error window of `length` and `normalize` (about 9·2^-53; their round-to-nearest
/// forms are within 2.01·2^-53 and 3.01·2^-53 of exact, see each).
pub const SQRT_EPS: f64 = 1e-15;

/// The largest f64 below 1.
pub const ONE_BELOW: f64 = 1.0 - f64::EPSILON / 2.0;

/// The window `[q - eps·|q|, q + eps·|q|]` (see above).
#[inline]
fn window(q: f64, eps: f64) -> (f64, f64) {
    let w = q.abs() * eps;
    (q - w, q + w)
}

/// `up(x)` (the smallest f32 `>= x`) for any real `x` in `[wl, wh]`, if they all share it
/// (no f32 value in `[wl, wh)`).
#[inline]
fn up_in(wl: f64, wh: f64) -> Option<f32> {
    let u = up_f64(wl);
    if u as f64 >= wh { Some(u) } else { None }
}

/// `down(x)` for any real `x` in `[wl, wh]`, if they all share it (no f32 value in `(wl, wh]`).
#[inline]
fn down_in(wl: f64, wh: f64) -> Option<f32> {
    let d = down_f64(wh);
    if d as f64 <= wl { Some(d) } else { None }
}

// ---------------------------------------------------------------------------------------
// Small helpers.

#[inline]
fn ival(lo: f32, hi: f32, nan: bool) -> Interval {
    if lo <= hi { Interval { lo, hi, nan } } else { Interval { lo: hi, hi: lo, nan } }
}

/// Accumulates the hull of value ranges (an empty accumulator is "NaN only").
#[derive(Clone, Copy)]
struct Acc {
    lo: f32,
    hi: f32,
    any: bool,
    nan: bool,
}

impl Acc {
    fn new(nan: bool) -> Acc {
        Acc { lo: INF, hi: NINF, any: false, nan }
    }
    fn add(&mut self, lo: f32, hi: f32) {
        if lo < self.lo {
            self.lo = lo;
        }
        if hi > self.hi {
            self.hi = hi;
        }
        self.any = true;
    }
    fn add_f64(&mut self, lo: f64, hi: f64) {
        self.add(down_f64(lo), up_f64(hi));
    }
    fn finish(self) -> Interval {
        if self.any && self.lo <= self.hi {
            Interval { lo: self.lo, hi: self.hi, nan: self.nan }
        } else {
            Interval::NAN_ONLY
        }
    }
}

/// Bounds (f32) of the exact value of a libm function whose f64 result is `v`; `exact` when
/// the result is known to be exact (special values).
#[inline]
fn libm_pair(v: f64, exact: bool) -> (f32, f32) {
    if exact { (down_f64(v), up_f64(v)) } else { (libm_lo(v), libm_hi(v)) }
}

/// Does an interval hold a non-infinite value?
#[inline]
fn has_finite(x: Interval) -> bool {
    x.lo < x.hi || x.lo.is_finite()
}

// ---------------------------------------------------------------------------------------
// Basic arithmetic.

/// `-x` (exact).
#[inline]
pub fn neg(x: Interval) -> Interval {
    Interval { lo: -x.hi, hi: -x.lo, nan: x.nan }
}

/// `|x|` (exact).
pub fn abs(x: Interval) -> Interval {
    if x.lo >= 0.0 {
        x
    } else if x.hi <= 0.0 {
        neg(x)
    } else {
        Interval { lo: 0.0, hi: (-x.lo).max(x.hi), nan: x.nan }
    }
}

pub fn floor(x: Interval) -> Interval {
    ival(x.lo.floor(), x.hi.floor(), x.nan)
}

pub fn ceil(x: Interval) -> Interval {
    ival(x.lo.ceil(), x.hi.ceil(), x.nan)
}

/// `sign`: never NaN (`sign(NaN) = 0`).
pub fn sign(x: Interval) -> Interval {
    let mut acc = Acc::new(false);
    if x.hi > 0.0 {
        acc.add(1.0, 1.0);
    }
    if x.lo < 0.0 {
        acc.add(-1.0, -1.0);
    }
    if x.has_zero() || x.nan {
        acc.add(0.0, 0.0);
    }
    if !acc.any {
        return Interval::ZERO;
    }
    acc.finish()
}

/// `step(edge, x) = x < edge ? 0 : 1`; never NaN (a NaN operand gives 1).
pub fn step(edge: Interval, x: Interval) -> Interval {
    let may0 = x.lo < edge.hi;
    let may1 = x.hi >= edge.lo || x.nan || edge.nan;
    match (may0, may1) {
        (true, false) => Interval::ZERO,
        (false, true) => Interval::ONE,
        _ => Interval::UNIT,
    }
}

/// `a + b`: round-to-nearest sum stepped outward only when TwoSum says it is inexact.
pub fn add(a: Interval, b: Interval) -> Interval {
    let nan = a.nan || b.nan || (a.hi == INF && b.lo == NINF) || (a.lo == NINF && b.hi == INF);
    // Lower bound; `inf + -inf` at the lower corner means one side is the point {+inf}.
    let lo = if a.lo == NINF && b.lo == INF {
        if a.hi > NINF { Some(INF) } else { None }
    } else if a.lo == INF && b.lo == NINF {
        if b.hi > NINF { Some(INF) } else { None }
    } else {
        Some(add_down(a.lo, b.lo))
    };
    let hi = if a.hi == INF && b.hi == NINF {
        if a.lo < INF { Some(NINF) } else { None }
    } else if a.hi == NINF && b.hi == INF {
        if b.lo < INF { Some(NINF) } else { None }
    } else {
        Some(add_up(a.hi, b.hi))
    };
    match (lo, hi) {
        (Some(lo), Some(hi)) if lo <= hi => Interval { lo, hi, nan },
        _ => Interval::NAN_ONLY,
    }
}

/// `a - b` (= `a + (-b)` exactly, also in IEEE).
pub fn sub(a: Interval, b: Interval) -> Interval {
    add(a, neg(b))
}

/// `a * b`: corner products are exact in f64, then converted outward. A `0 * inf` corner
/// is NaN for the point op; it contributes 0 when the infinite side also has finite values
/// (those multiply the 0 to 0) and nothing otherwise.
#[inline]
pub fn mul(a: Interval, b: Interval) -> Interval {
    if !(a.nan || b.nan) && a.lo.is_finite() && a.hi.is_finite() && b.lo.is_finite() && b.hi.is_finite() {
        // The common case, without the infinity cases: the same products in the same order
        // as below (so the same bits, signed zeros included), each exact in f64.
        let (al, ah, bl, bh) = (a.lo as f64, a.hi as f64, b.lo as f64, b.hi as f64);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for p in [al * bl, al * bh, ah * bl, ah * bh] {
            fold_corner(&mut lo, &mut hi, p);
        }
        return Interval { lo: down_f64(lo), hi: up_f64(hi), nan: false };
    }
    let nan = a.nan
        || b.nan
        || (a.has_zero() && (b.lo == NINF || b.hi == INF))
        || (b.has_zero() && (a.lo == NINF || a.hi == INF));
    let (afin, bfin) = (has_finite(a), has_finite(b));
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut any = false;
    for x in [a.lo, a.hi] {
        for y in [b.lo, b.hi] {
            let p = if x == 0.0 && y.is_infinite() {
                if bfin { Some(0.0) } else { None }
            } else if y == 0.0 && x.is_infinite() {
                if afin { Some(0.0) } else { None }
            } else {
                Some(x as f64 * y as f64)
            };
            if let Some(p) = p {
                any = true;
                fold_corner(&mut lo, &mut hi, p);
            }
        }
    }
    if !any {
        return Interval::NAN_ONLY;
    }
    Interval { lo: down_f64(lo), hi: up_f64(hi), nan }
}

/// Folds a corner value into a running min and max, the first of equal values kept (so
/// which zero a `[-0, +0]` tie gives is fixed by the corner order, not by how the compiler
/// lowers `f64::min`, which may return either; the JIT's inline code folds the same way).
#[inline]
fn fold_corner(lo: &mut f64, hi: &mut f64, p: f64) {
    if p < *lo {
        *lo = p;
    }
    if p > *hi {
        *hi = p;
    }
}

/// `x * x` of one value: tight (never negative).
pub fn sq(x: Interval) -> Interval {
    let (l, h) = (x.lo as f64, x.hi as f64);
    let (lo, hi) = if x.lo >= 0.0 {
        (l * l, h * h)
    } else if x.hi <= 0.0 {
        (h * h, l * l)
    } else {
        (0.0, (l * l).max(h * h))
    };
    Interval { lo: down_f64(lo), hi: up_f64(hi), nan: x.nan }
}

/// `a / b`. If `b` holds 0 (so both zero signs), any nonzero `a` can give both `-inf` and
/// `+inf`, so the result is entire; `[0,0] / b` is `[0, 0]` (NaN possible from `0/0`).
pub fn div(a: Interval, b: Interval) -> Interval {
    let a_inf = a.lo == NINF || a.hi == INF;
    let b_inf = b.lo == NINF || b.hi == INF;
    if b.has_zero() {
        let nan = a.nan || b.nan || a.has_zero() || (a_inf && b_inf);
        if a.lo == 0.0 && a.hi == 0.0 {
            if b.lo == 0.0 && b.hi == 0.0 {
                return Interval::NAN_ONLY;
            }
            return Interval { lo: 0.0, hi: 0.0, nan };
        }
        return Interval { lo: NINF, hi: INF, nan };
    }
    let nan = a.nan || b.nan || (a_inf && b_inf);
    let (afin, bfin) = (has_finite(a), has_finite(b));
    let mut acc = Acc::new(nan);
    for x in [a.lo, a.hi] {
        for y in [b.lo, b.hi] {
            if x.is_infinite() && y.is_infinite() {
                // inf/inf is NaN; nearby: finite/inf = ±0, inf/finite = ±inf
                if afin {
                    acc.add(0.0, 0.0);
                }
                if bfin {
                    let s = if (x > 0.0) == (y > 0.0) { INF } else { NINF };
                    acc.add(s, s);
                }
            } else {
                let q = x as f64 / y as f64;
                acc.add_f64(q, q);
            }
        }
    }
    acc.finish()
}

/// minNum: if `a` may be NaN the result may be any value of `b`, and vice versa.
pub fn min(a: Interval, b: Interval) -> Interval {
    let mut r = Interval { lo: a.lo.min(b.lo), hi: a.hi.min(b.hi), nan: false };
    if a.nan {
        r = r.hull(b);
    }
    if b.nan {
        r = r.hull(a);
    }
    r.with_nan(a.nan && b.nan)
}

/// maxNum, see [`min`].
pub fn max(a: Interval, b: Interval) -> Interval {
    let mut r = Interval { lo: a.lo.max(b.lo), hi: a.hi.max(b.hi), nan: false };
    if a.nan {
        r = r.hull(b);
    }
    if b.nan {
        r = r.hull(a);
    }
    r.with_nan(a.nan && b.nan)
}

/// `sqrt`: NaN for negative inputs; `sqrt(-0) = -0`.
pub fn sqrt(x: Interval) -> Interval {
    if x.hi < 0.0 {
        return Interval::NAN_ONLY;
    }
    let nan = x.nan || x.lo < 0.0;
    let l = if x.lo < 0.0 { 0.0 } else { x.lo as f64 };
    Interval { lo: down_f64(l.sqrt()), hi: up_f64((x.hi as f64).sqrt()), nan }
}

/// `mod(a, b) = a - b * floor(a / b)` in f32. The composed interval form is always sound;
/// for finite `a` and a finite `b` of one sign it is intersected with the rounding-aware
/// range `[-δ, b.hi + δ]` (or `[b.lo - δ, δ]`), where `δ = 2^-22 (max|a| + max|b|) + 2^-140`
/// bounds the three roundings. The intersection is only used when no f32 operation can
/// overflow (`max|a| + max|b| < 1e30` and `max|a| < 1e30 · min|b|`).
///
/// Derivation (b > 0): `q = fl(a/b)` is within `2^-24|a/b| + 2^-150` of `a/b`, and
/// `f = floor(q) <= q < f + 1`, so `-2^-24|a| - 2^-150 b <= a - b f < b + 2^-24|a| + 2^-150 b`;
/// `fl(b f)` moves by at most `2^-24(|a| + 2b) + 2^-150`, and the final rounding is monotone.
pub fn modulo(a: Interval, b: Interval) -> Interval {
    let q = floor(div(a, b));
    let r = sub(a, mul(b, q));
    if a.is_finite() && b.is_finite() && !b.has_zero() {
        let m = (a.lo as f64).abs().max((a.hi as f64).abs());
        let bm = (b.lo as f64).abs().max((b.hi as f64).abs());
        let bmin = (b.lo as f64).abs().min((b.hi as f64).abs());
        // no overflow anywhere in the three f32 operations
        if m + bm < 1e30 && m < bmin * 1e30 {
            let d = (m + bm) * 2f64.powi(-22) + 2f64.powi(-140);
            let tight = if b.lo > 0.0 {
                Interval { lo: down_f64(-d), hi: up_f64(b.hi as f64 + d), nan: true }
            } else {
                Interval { lo: down_f64(b.lo as f64 - d), hi: up_f64(d), nan: true }
            };
            return r.intersect(tight);
        }
    }
    r
}

// ---------------------------------------------------------------------------------------
// Transcendentals (f64 libm, two-ulp widening, outward conversion).

/// `exp`: increasing; overflow gives `hi = inf` (and `lo = MAX`).
pub fn exp(x: Interval) -> Interval {
    let f = |v: f32| -> (f32, f32) {
        if v == 0.0 {
            (1.0, 1.0)
        } else if v == NINF {
            (0.0, 0.0)
        } else if v == INF {
            (INF, INF)
        } else {
            let (l, h) = libm_pair((v as f64).exp(), false);
            (l.max(0.0), h)
        }
    };
    Interval { lo: f(x.lo).0, hi: f(x.hi).1, nan: x.nan }
}

/// `log`: NaN below 0; `log(±0) = -inf`.
pub fn log(x: Interval) -> Interval {
    if x.hi < 0.0 {
        return Interval::NAN_ONLY;
    }
    let nan = x.nan || x.lo < 0.0;
    let f = |v: f32| -> (f32, f32) {
        if v <= 0.0 {
            (NINF, NINF)
        } else if v == 1.0 {
            (0.0, 0.0)
        } else if v == INF {
            (INF, INF)
        } else {
            libm_pair((v as f64).ln(), false)
        }
    };
    let l = if x.lo < 0.0 { 0.0 } else { x.lo };
    Interval { lo: f(l).0, hi: f(x.hi).1, nan }
}

/// May `[lo, hi]` contain `c + 2πk·(period/2π)` for an integer k? Conservative (errs to "yes").
fn may_contain(lo: f64, hi: f64, c: f64, period: f64) -> bool {
    let tl = (lo - c) / period;
    let th = (hi - c) / period;
    let eps = 1e-13 * (1.0 + tl.abs().max(th.abs()));
    (tl - eps).ceil() <= (th + eps).floor()
}

fn sin_cos(x: Interval, is_sin: bool) -> Interval {
    let nan = x.nan || x.lo.is_infinite() || x.hi.is_infinite();
    if x.lo.is_infinite() && x.lo == x.hi {
        return Interval::NAN_ONLY;
    }
    if !x.is_finite() || (x.hi as f64 - x.lo as f64) >= 6.3 {
        return Interval { lo: -1.0, hi: 1.0, nan };
    }
    let (l, h) = (x.lo as f64, x.hi as f64);
    let f = |v: f64| -> (f32, f32) {
        if is_sin {
            libm_pair(v.sin(), v == 0.0)
        } else {
            libm_pair(v.cos(), v == 0.0)
        }
    };
    let (a, b) = (f(l), f(h));
    let mut lo = a.0.min(b.0);
    let mut hi = a.1.max(b.1);
    if x.lo < x.hi {
        let cmax = if is_sin { FRAC_PI_2 } else { 0.0 };
        if may_contain(l, h, cmax, TAU) {
            hi = 1.0;
        }
        if may_contain(l, h, cmax + PI, TAU) {
            lo = -1.0;
        }
    }
    Interval { lo: lo.max(-1.0), hi: hi.min(1.0), nan }
}

pub fn sin(x: Interval) -> Interval {
    sin_cos(x, true)
}

pub fn cos(x: Interval) -> Interval {
    sin_cos(x, false)
}

/// `tan`: entire across a pole (NaN only from NaN or infinite inputs).
pub fn tan(x: Interval) -> Interval {
    let nan = x.nan || x.lo.is_infinite() || x.hi.is_infinite();
    if x.lo.is_infinite() && x.lo == x.hi {
        return Interval::NAN_ONLY;
    }
    if !x.is_finite() || (x.hi as f64 - x.lo as f64) >= 3.2 {
        return Interval { lo: NINF, hi: INF, nan };
    }
    let (l, h) = (x.lo as f64, x.hi as f64);
    if x.lo < x.hi && may_contain(l, h, FRAC_PI_2, PI) {
        return Interval { lo: NINF, hi: INF, nan };
    }
    let lo = libm_pair(l.tan(), l == 0.0).0;
    let hi = libm_pair(h.tan(), h == 0.0).1;
    ival(lo, hi, nan)
}

/// `asin`: NaN outside [-1, 1].
pub fn asin(x: Interval) -> Interval {
    if x.hi < -1.0 || x.lo > 1.0 {
        return Interval::NAN_ONLY;
    }
    let nan = x.nan || x.lo < -1.0 || x.hi > 1.0;
    let l = x.lo.max(-1.0) as f64;
    let h = x.hi.min(1.0) as f64;
    ival(libm_pair(l.asin(), l == 0.0).0, libm_pair(h.asin(), h == 0.0).1, nan)
}

/// `acos`: decreasing, NaN outside [-1, 1].
pub fn acos(x: Interval) -> Interval {
    if x.hi < -1.0 || x.lo > 1.0 {
        return Interval::NAN_ONLY;
    }
    let nan = x.nan || x.lo < -1.0 || x.hi > 1.0;
    let l = x.lo.max(-1.0) as f64;
    let h = x.hi.min(1.0) as f64;
    ival(libm_pair(h.acos(), h == 1.0).0.max(0.0), libm_pair(l.acos(), l == 1.0).1, nan)
}

/// `atan`: increasing, `atan(±inf) = ±π/2`.
pub fn atan(x: Interval) -> Interval {
    let (l, h) = (x.lo as f64, x.hi as f64);
    ival(libm_pair(l.atan(), l == 0.0).0, libm_pair(h.atan(), h == 0.0).1, x.nan)
}

/// Upper bound of π as an f32 (3.1415927).
fn pi_up() -> f32 {
    up_f64(PI.next_up())
}

/// `atan(y, x)`. Across the branch cut (some `x <= 0`, which includes `x = -0`, with `y`
/// holding 0, so both `±π`) the result is `[-π, π]` rounded outward; otherwise the angle
/// of a box that avoids the cut is extreme at corners.
pub fn atan2(y: Interval, x: Interval) -> Interval {
    let nan = y.nan || x.nan;
    let p = pi_up();
    if x.lo <= 0.0 && y.has_zero() {
        return Interval { lo: -p, hi: p, nan };
    }
    let mut acc = Acc::new(nan);
    for yc in [y.lo, y.hi] {
        for xc in [x.lo, x.hi] {
            let v = (yc as f64).atan2(xc as f64);
            let (l, h) = libm_pair(v, yc == 0.0 && xc > 0.0);
            acc.add(l, h);
        }
    }
    let r = acc.finish();
    Interval { lo: r.lo.max(-p), hi: r.hi.min(p), nan }
}

// ---------------------------------------------------------------------------------------
// pow

/// Is the f64 powf result for these (non-NaN) operands exact by IEEE's special cases?
fn pow_exact(x: f64, y: f64) -> bool {
    x == 0.0 || x == 1.0 || x.is_infinite() || y == 0.0 || y.is_infinite()
}

/// Bounds of `m^y` for `m >= 0` (magnitudes) over the corners of `[ml, mh] × [yl, yh]`:
/// `m^y` is monotone in each argument on the extended domain, so corners suffice.
fn mag_corners(acc: &mut Acc, ml: f32, mh: f32, yl: f32, yh: f32) {
    for m in [ml, mh] {
        for yc in [yl, yh] {
            let (mf, yf) = (m as f64, yc as f64);
            let v = mf.powf(yf);
            let (l, h) = libm_pair(v, pow_exact(mf, yf));
            acc.add(l.max(0.0), h);
        }
    }
}

/// Does `[a, b]` hold an odd integer that is an f32 value?
fn has_odd_int(a: f32, b: f32) -> bool {
    let lim = 16_777_216.0f64; // 2^24: f32 integers at or beyond are even
    let lo = (a as f64).max(-lim);
    let hi = (b as f64).min(lim);
    if !(lo <= hi) {
        return false;
    }
    let mut k = lo.ceil();
    if !is_odd_integer(k) {
        k += 1.0;
    }
    k <= hi
}

/// Does `[a, b]` hold an even integer f32 value, or ±inf?
fn has_even_int_or_inf(a: f32, b: f32) -> bool {
    if a == NINF || b == INF || a <= -16_777_216.0 || b >= 16_777_216.0 {
        return true;
    }
    let mut k = (a as f64).ceil();
    if is_odd_integer(k) {
        k += 1.0;
    }
    k <= b as f64
}

/// Exponents up to this take the fast form of `e^n` (its window is `(k+4)·2^-52` relative,
/// so the exact path gets about `(k+4)·2^-27` of the cases).
const POW_FAST_MAX_K: f64 = 65536.0;

/// Fast form of `[down, up]` of `m^n` for an f32 magnitude `m >= 0` and a nonzero integer
/// `n` with `|n| = k <= POW_FAST_MAX_K`: binary exponentiation in round-to-nearest f64 (the
/// order of [`pow_mag_bounds`]), `1 / r` for `n < 0`, then the window (`None`: exact path).
///
/// Error bound (u = 2^-53): the j-th base is `b_j = fl(b_{j-1}²) = m^(2^j)·(1+η_j)` with
/// `(1+η_j) = (1+η_{j-1})²(1+δ)`, so `|1+η_j|` lies between `(1∓u)^(2^j-1)`; the result
/// multiplies the bases of the set bits of `k` with one rounding per product after the first
/// (`1·b` is exact), `Σ(2^j - 1) + (popcount - 1) = k - 1` factors `(1±u)` in all, and the
/// reciprocal one more: `|q - m^n| <= γ_k·m^n`, `γ_k = ku/(1-ku) < 1.001·ku` for
/// `k <= 2^16`. The window's `(2k+8)u` covers that plus its own roundings. All of it holds
/// only without underflow or overflow: every intermediate lies between 1 and `r`, so a
/// normal `r` (within `2^±1000`) proves there was none.
fn pow_int_mag_fast(m: f32, n: f64) -> Option<(f32, f32)> {
    let k = n.abs();
    if !(k <= POW_FAST_MAX_K) || m == 0.0 || m == 1.0 || !m.is_finite() {
        return None;
    }
    let mut j = k as u32;
    let (mut r, mut b) = (1.0f64, m as f64);
    loop {
        if j & 1 == 1 {
            r *= b;
        }
        j >>= 1;
        if j == 0 {
            break;
        }
        b *= b;
    }
    const NORMAL: std::ops::RangeInclusive<f64> = 9.332636185032189e-302..=1.0715086071862673e301; // 2^-1000, 2^1000
    if !NORMAL.contains(&r) {
        return None;
    }
    let q = if n < 0.0 { 1.0 / r } else { r };
    let (wl, wh) = window(q, (k + 4.0) * f64::EPSILON);
    Some((down_in(wl, wh)?, up_in(wl, wh)?))
}

/// Exact path of `[down, up]` of `m^n` (`m >= 0`, integer `n != 0`): directed binary
/// exponentiation and quotient.
fn pow_int_mag_exact(m: f32, n: f64) -> (f32, f32) {
    // (Through u64 when it fits: the direct u128 conversion is a library call.)
    let k = if n.abs() < 1.8e19 { n.abs() as u64 as u128 } else { n.abs() as u128 };
    let (ml, mh) = pow_mag_bounds(m as f64, k);
    let (ml, mh) = if n < 0.0 {
        // 1 / m
        let lo = if mh == 0.0 { f64::INFINITY } else { div_down64(1.0, mh) };
        let hi = if ml == 0.0 { f64::INFINITY } else { div_up64(1.0, ml) };
        (lo, hi)
    } else {
        (ml, mh)
    };
    (down_f64(ml).max(0.0), up_f64(mh))
}

/// Enclosure of `e^n` for an endpoint `e` and a nonzero integer `n`, by the fast form where
/// it decides the bounds (`path`), else the exact path.
fn pow_int_endpoint(e: f32, n: f64, path: Path) -> (f32, f32) {
    let m = e.abs();
    let fast = if path == Path::Fast { pow_int_mag_fast(m, n) } else { None };
    let (l, h) = fast.unwrap_or_else(|| pow_int_mag_exact(m, n));
    if e < 0.0 && is_odd_integer(n) { (-h, -l) } else { (l, h) }
}

/// `pow(x, n)` for a point integer exponent `n != 0`: exact monotone pieces.
fn pow_int(x: Interval, n: f64, path: Path) -> Interval {
    let nan = x.nan;
    let odd = is_odd_integer(n);
    let pl = pow_int_endpoint(x.lo, n, path);
    let ph = pow_int_endpoint(x.hi, n, path);
    if n > 0.0 {
        if odd || x.lo >= 0.0 {
            ival(pl.0, ph.1, nan)
        } else if x.hi <= 0.0 {
            ival(ph.0, pl.1, nan)
        } else {
            ival(0.0, pl.1.max(ph.1), nan)
        }
    } else if !x.has_zero() {
        if odd || x.lo > 0.0 {
            ival(ph.0, pl.1, nan) // decreasing on each side of 0
        } else {
            ival(pl.0, ph.1, nan) // even, negative base: increasing
        }
    } else if odd {
        Interval { lo: NINF, hi: INF, nan } // ±0 give ±inf
    } else {
        ival(pl.0.min(ph.0), INF, nan)
    }
}

/// `pow(x, y)` (`f64::powf` semantics).
///
/// * point integer exponent: exact monotone pieces (`pow([-1,2], 2) = [0, 4]`), directed
///   binary exponentiation, so huge exponents overflow to `inf` / underflow to 0 soundly;
///   `pow(x, 0) = 1` even for NaN `x`.
/// * otherwise, nonnegative bases: corners of `[max(lo,0), hi] × y` (monotone in each
///   argument on the extended domain); if 0 is a possible base (so also -0) and `y` holds a
///   negative odd integer, `-inf` is possible.
/// * negative bases: NaN for non-integer `y`; for integer `y` the magnitude `|x|^y` is
///   bounded by corners and the sign is `+` for even `y` (and ±inf, and for base `-inf`)
///   and `-` for odd `y`.
/// * `pow(1, NaN) = 1` and `pow(NaN, 0) = 1` are covered.
pub fn pow(x: Interval, y: Interval) -> Interval {
    if y.is_point() {
        let n = y.lo;
        if n == 0.0 {
            return Interval::ONE;
        }
        if n.is_finite() && n == n.trunc() {
            return pow_int(x, n as f64, Path::Fast);
        }
    }
    let mut acc = Acc::new(x.nan || y.nan);
    if y.nan && x.contains(1.0) {
        acc.add(1.0, 1.0);
    }
    if x.nan && y.has_zero() {
        acc.add(1.0, 1.0);
    }
    // Nonnegative part (bases +0 and -0 behave alike except for negative odd exponents).
    if x.hi >= 0.0 {
        // +0 (not -0) at the corner: -0 only differs for negative odd exponents, below
        let xl = if x.lo <= 0.0 { 0.0 } else { x.lo };
        mag_corners(&mut acc, xl, x.hi, y.lo, y.hi);
        if x.has_zero() && y.lo < 0.0 && has_odd_int(y.lo, y.hi.min(-1.0)) {
            acc.add(NINF, NINF); // pow(-0, negative odd) = -inf
        }
    }
    // Negative part.
    if x.lo < 0.0 {
        let ml = if x.hi < 0.0 { -x.hi } else { 0.0 };
        let mh = -x.lo;
        let y_nonint = x.hi > NINF && (y.lo < y.hi || (y.lo.is_finite() && y.lo != y.lo.trunc()));
        if y_nonint {
            acc.nan = true;
        }
        let odd = has_odd_int(y.lo, y.hi);
        let even = has_even_int_or_inf(y.lo, y.hi) || x.lo == NINF;
        if odd || even {
            let mut m = Acc::new(false);
            mag_corners(&mut m, ml, mh, y.lo, y.hi);
            if m.any {
                if even {
                    acc.add(m.lo, m.hi);
                }
                if odd {
                    acc.add(-m.hi, -m.lo);
                }
            }
        }
    }
    acc.finish()
}

/// `pow(x, n)` for an integer `n != 0` by the exact path alone (directed rounding
/// throughout): the fast form's fallback, whole, for the tests that compare the two.
pub fn pow_int_exact(x: Interval, n: f32) -> Interval {
    pow_int(x, n as f64, Path::Exact)
}

// ---------------------------------------------------------------------------------------
// smoothstep, vectors

/// `smoothstep(e0, e1, x)`: never NaN, inside [0, 1]. `t` is bounded by interval ops (which
/// enclose the exact real `t`); the point's f64 `t` is within relative 4·2^-53 of it, so a
/// relative widening of 1e-15 covers it; clamp and `t²(3-2t)` are monotone.
pub fn smoothstep(e0: Interval, e1: Interval, x: Interval) -> Interval {
    let t = div(sub(x, e0), sub(e1, e0));
    let widen_lo = |v: f32| if v.is_finite() { rel_down(v as f64, 1e-15) } else { v as f64 };
    let widen_hi = |v: f32| if v.is_finite() { rel_up(v as f64, 1e-15) } else { v as f64 };
    let clamp = |v: f64| v.max(0.0).min(1.0);
    let mut cl = clamp(widen_lo(t.lo));
    let ch = clamp(widen_hi(t.hi));
    if t.nan {
        cl = 0.0;
    }
    let h = |c: f64| c * c * (3.0 - 2.0 * c);
    let lo = if cl == 0.0 { 0.0 } else { rel_down(h(cl), 1e-15).max(0.0) };
    let hi = if ch == 1.0 { 1.0 } else { rel_up(h(ch), 1e-15).min(1.0) };
    from_f64_bounds(lo, hi, false)
}

/// Bounds (f64) of the exact x² range of one component: (min, max).
fn sq_range64(x: Interval) -> (f64, f64) {
    let (l, h) = (x.lo as f64, x.hi as f64);
    if x.lo >= 0.0 {
        (l * l, h * h)
    } else if x.hi <= 0.0 {
        (h * h, l * l)
    } else {
        (0.0, (l * l).max(h * h))
    }
}

/// `length` of a box: square root of the sum of the tight squares, by the fast form (round-
/// to-nearest f64 and a window) where it decides each bound, else directed f64 rounding.
///
/// Fast form's error bound (u = 2^-53): the squares of f32 values are exact in f64 and
/// nonnegative, so the two rounded additions give `s(1+θ)`, `|θ| <= 2u + u²`, and the
/// rounded square root `sqrt(s)·(1+θ)^½·(1+δ)`: within `2.01u` relative. With finite f32
/// inputs `s <= 3·f32::MAX²` and each nonzero square `>= 2^-298`: no overflow or underflow.
pub fn length(b: Box3) -> Interval {
    length_by(b, Path::Fast)
}

/// [`length`] by the exact path alone (for the tests that compare the two forms).
pub fn length_exact(b: Box3) -> Interval {
    length_by(b, Path::Exact)
}

fn length_by(b: Box3, path: Path) -> Interval {
    let nan = b.iter().any(|c| c.nan);
    let s: [(f64, f64); 3] = b.map(sq_range64);
    let fast = path == Path::Fast && b.iter().all(|c| c.is_finite());
    // One nonzero square (common for the smallest: two components across 0) is its sum
    // exactly, and its root the f32 magnitude exactly: no window (it would hold that f32).
    let window_of = |t: [f64; 3]| {
        let q = (t[0] + t[1] + t[2]).sqrt();
        if t.iter().filter(|&&x| x == 0.0).count() >= 2 { (q, q) } else { window(q, SQRT_EPS) }
    };
    let lo = fast.then(|| window_of([s[0].0, s[1].0, s[2].0])).and_then(|(wl, wh)| down_in(wl, wh));
    let hi = fast.then(|| window_of([s[0].1, s[1].1, s[2].1])).and_then(|(wl, wh)| up_in(wl, wh));
    let lo = lo.unwrap_or_else(|| down_f64(sqrt_down64(add_down64(add_down64(s[0].0, s[1].0), s[2].0))));
    let hi = hi.unwrap_or_else(|| up_f64(sqrt_up64(add_up64(add_up64(s[0].1, s[1].1), s[2].1))));
    Interval { lo, hi, nan }
}

/// `dot(a, b)` in the composed form `a.x*b.x + a.y*b.y + a.z*b.z` (left to right).
pub fn dot(a: Box3, b: Box3) -> Interval {
    add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))
}

/// The naive normalize: each component divided by the interval length.
pub fn normalize_naive(b: Box3) -> Box3 {
    let l = length(b);
    let r = [div(b[0], l), div(b[1], l), div(b[2], l)];
    // the zero vector normalizes to 0
    if b.iter().all(|c| c.has_zero()) { r.map(|c| c.hull(Interval::ZERO)) } else { r }
}

/// `f(a, s) = a / sqrt(a² + s)` bounds for an f32 `a` (finite) and a sum-of-squares `s`
/// (f64, exactly bounded by the caller), by directed rounding. `up` selects the bound.
fn nf(a: f32, s_lo: f64, s_hi: f64, up: bool) -> f64 {
    let af = (a as f64).abs();
    if a == 0.0 {
        return 0.0;
    }
    let a2 = af * af; // exact
    // For a > 0 the upper bound uses the smallest s, the lower the largest; mirrored for a < 0.
    let mag_up = (a > 0.0) == up; // want an upper bound of |f|?
    if mag_up {
        // |f| upper: smallest s, denominator rounded down
        let d = sqrt_down64(add_down64(a2, s_lo));
        let q = div_up64(af, d).min(1.0);
        if a > 0.0 { q } else { -q }
    } else {
        let d = sqrt_up64(add_up64(a2, s_hi));
        let q = div_down64(af, d).min(1.0);
        if a > 0.0 { q } else { -q }
    }
}

/// Fast form of [`nf`], rounded outward to f32 (`None`: take the exact path), where `s_lo`
/// and `s_hi` are the round-to-nearest sums of the other components' exact extreme squares.
///
/// Error bound (u = 2^-53): `s_rn = s(1+δ0)`, so `fl(a² + s_rn) = (a²+s)(1+θ)(1+δ1)` with
/// `|θ| <= u` (as `s <= a²+s`); the square root and the quotient add one rounding each:
/// `q = |f|·(1+δ3) / ((1+θ)(1+δ1))^½ / (1+δ2)`, within `3.01u` of `|f|`. f32 inputs keep
/// every value normal (`a² >= 2^-298`, `a²+s <= 3·f32::MAX²`, `q >= 2^-149 / 2^129`).
/// `s = 0` (only when both squares are 0) makes every step exact: `q = |a|/|a| = 1`, no
/// window. Otherwise `|f| < 1`, and since no f32 lies in `(ONE_BELOW, 1)`, `|f|` rounds
/// (up or down) as `min(|f|, ONE_BELOW)` does, which lies in the window capped there: so
/// the cap keeps near-1 cosines (`s` tiny against `a²`) off the exact path.
fn nf_fast(a: f32, s_lo: f64, s_hi: f64, up: bool) -> Option<f32> {
    if a == 0.0 {
        return Some(0.0);
    }
    let mag_up = (a > 0.0) == up;
    let s = if mag_up { s_lo } else { s_hi };
    let af = (a as f64).abs();
    let q = af / (af * af + s).sqrt();
    let (wl, wh) = if s == 0.0 { (q, q) } else { window(q, SQRT_EPS) };
    let wh = wh.min(if s == 0.0 { 1.0 } else { ONE_BELOW });
    let m = if mag_up { up_in(wl, wh)? } else { down_in(wl, wh)? };
    Some(if a > 0.0 { m } else { -m })
}

/// Tight `normalize` of a box. Component k of `v/|v|` is increasing in `v_k`; for `v_k > 0`
/// it decreases with the other components' squares `s`, for `v_k < 0` it increases. So
/// `hi_k = f(hi(v_k), s_min)` if `hi(v_k) > 0` else `f(hi(v_k), s_max)`, and mirrored for
/// `lo_k`, with `f(a, s) = a / sqrt(a² + s)`, `f(0, s) = 0` (the zero-vector convention).
/// A box with an infinite bound gives `[-1, 1]` with NaN possible (`inf/inf`). Each bound by
/// the fast form ([`nf_fast`]) where it decides it, else by directed rounding ([`nf`]).
pub fn normalize(b: Box3) -> Box3 {
    normalize_by(b, Path::Fast)
}

/// [`normalize`] by the exact path alone (for the tests that compare the two forms).
pub fn normalize_exact(b: Box3) -> Box3 {
    normalize_by(b, Path::Exact)
}

fn normalize_by(b: Box3, path: Path) -> Box3 {
    let nan = b.iter().any(|c| c.nan);
    if !b.iter().all(|c| c.is_finite()) {
        return [Interval { lo: -1.0, hi: 1.0, nan: true }; 3];
    }
    let s: [(f64, f64); 3] = b.map(sq_range64);
    let mut out = [Interval::ZERO; 3];
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let bound = |a: f32, up: bool| {
            let fast = if path == Path::Fast { nf_fast(a, s[i].0 + s[j].0, s[i].1 + s[j].1, up) } else { None };
            fast.unwrap_or_else(|| {
                let v = nf(a, add_down64(s[i].0, s[j].0), add_up64(s[i].1, s[j].1), up);
                if up { up_f64(v) } else { down_f64(v) }
            })
        };
        let c = b[k];
        out[k] = ival(bound(c.lo, false).max(-1.0), bound(c.hi, true).min(1.0), nan);
    }
    out
}

// ---------------------------------------------------------------------------------------
// Noise

pub fn noise1(x: Interval) -> Interval {
    noise::noise1_ival(x)
}

pub fn noise3(p: Box3) -> Interval {
    noise::noise3_ival(p)
}

pub fn vnoise(p: Box3) -> Box3 {
    noise::vnoise_ival(p)
}

// ---------------------------------------------------------------------------------------
// Comparisons

#[inline]
fn with_nan(t: Tri, nan: bool) -> Tri {
    if nan && t == Tri::True { Tri::Both } else { t }
}

pub fn lt(a: Interval, b: Interval) -> Tri {
    let t = if a.hi < b.lo {
        Tri::True
    } else if a.lo >= b.hi {
        Tri::False
    } else {
        Tri::Both
    };
    with_nan(t, a.nan || b.nan)
}

pub fn le(a: Interval, b: Interval) -> Tri {
    let t = if a.hi <= b.lo {
        Tri::True
    } else if a.lo > b.hi {
        Tri::False
    } else {
        Tri::Both
    };
    with_nan(t, a.nan || b.nan)
}

pub fn gt(a: Interval, b: Interval) -> Tri {
    lt(b, a)
}

pub fn ge(a: Interval, b: Interval) -> Tri {
    le(b, a)
}

pub fn eq(a: Interval, b: Interval) -> Tri {
    let t = if a.hi < b.lo || b.hi < a.lo {
        Tri::False
    } else if a.lo == a.hi && b.lo == b.hi && a.lo == b.lo {
        Tri::True
    } else {
        Tri::Both
    };
    with_nan(t, a.nan || b.nan)
}

/// `!=`: true whenever NaN is possible.
pub fn ne(a: Interval, b: Interval) -> Tri {
    eq(a, b).not()
}

// ---------------------------------------------------------------------------------------
// Boxes

/// The degenerate box of a point vector.
pub fn point3(v: [f32; 3]) -> Box3 {
    v.map(Interval::point)
}

/// Componentwise hull.
pub fn hull3(a: Box3, b: Box3) -> Box3 {
    [a[0].hull(b[0]), a[1].hull(b[1]), a[2].hull(b[2])]
}

/// Does the box contain the point (componentwise [`Interval::contains`])?
pub fn contains3(b: Box3, v: [f32; 3]) -> bool {
    b[0].contains(v[0]) && b[1].contains(v[1]) && b[2].contains(v[2])
}

/// Narrows `x` to `[lo, hi]`, a range the point value is known (proven by the caller) to lie
/// in unless it is NaN. Sound whenever that fact holds: every non-NaN value is in both. An
/// empty intersection cannot happen for a true fact; `x` is returned unchanged then.
pub fn assume(x: Interval, lo: f32, hi: f32) -> Interval {
    let l = if lo > x.lo { lo } else { x.lo };
    let h = if hi < x.hi { hi } else { x.hi };
    if l <= h { Interval { lo: l, hi: h, nan: x.nan } } else { x }
}

/// Narrows `x` to `[-bound.hi, bound.hi]`, where `|x| <= bound` is known (proven by the caller)
/// for the point values unless `x` is NaN. A bound that may be NaN, or is not at least 0,
/// bounds nothing: `x` is returned unchanged.
pub fn assume_abs(x: Interval, bound: Interval) -> Interval {
    if bound.nan || !(bound.hi >= 0.0) {
        return x;
    }
    assume(x, -bound.hi, bound.hi)
}

/// Narrows `d`, the binary32 dot product `(a0 b0 + a1 b1) + a2 b2` of a vector `a` with
/// `|a| <= 1 + 2^-21` and a vector `b` with `|b| <= nb` (both proven by the caller: the
/// contract's unit inputs, normalized vectors, and `length`'s bound of the other), to what the
/// distance between the boxes `a` and `b` lie in allows. Interval arithmetic bounds each
/// product apart, which is the dot product at a box corner: for two boxes around unit
/// vectors 0.1 rad apart that is about 1.1, where the real largest is cos(0.1) = 0.995.
///
/// Proof. For real vectors `a . b = (|a|^2 + |b|^2 - |a - b|^2) / 2` and `-(a . b) =
/// (|a|^2 + |b|^2 - |a + b|^2) / 2`; with each component in its interval, `|a - b|^2` is at
/// least `near`, the sum over the components of the squared gap between the intervals of
/// `a_k` and `b_k` (0 where they meet), and `|a + b|^2` at least `far`, the same for `a_k`
/// and `-b_k`. So the exact dot product lies in `[-(S - far) / 2, (S - near) / 2]` with
/// `S = (1 + 2^-21)^2 + nb^2`. The binary32 value differs from it by at most
/// `gamma_3 sum |a_k b_k| + 3 * 2^-150 <= 3.0000002 * 2^-24 |a| |b| + 3 * 2^-150` (two
/// additions and a product per term; three subnormal products; Cauchy-Schwarz). The gaps,
/// squares and sums are computed in f64 on the f32 ends (each operation relative 2^-53 on
/// terms at most `2 S` when the fact holds: `near <= |a - b|^2 <= 2 S`), which an absolute
/// `2^-40 S` covers; the ends are converted outward.
///
/// A NaN or infinite end of a box, or a possibly NaN `nb` or one beyond 2^100 (where the
/// binary32 products could overflow, which the error bound above does not cover), narrows
/// nothing; `d`'s NaN flag is kept.
pub fn assume_dot(d: Interval, a: Box3, b: Box3, nb: Interval) -> Interval {
    const RA: f64 = 1.0 + 1.0 / 2_097_152.0;
    if nb.nan || !(nb.hi >= 0.0 && nb.hi <= f32::powi(2.0, 100)) {
        return d;
    }
    if !a.iter().chain(b.iter()).all(|i| i.lo.is_finite() && i.hi.is_finite()) {
        return d;
    }
    let rb = nb.hi as f64;
    let (mut near, mut far) = (0.0f64, 0.0f64);
    for k in 0..3 {
        let (al, ah, bl, bh) = (a[k].lo as f64, a[k].hi as f64, b[k].lo as f64, b[k].hi as f64);
        let gap = (al - bh).max(bl - ah).max(0.0);
        let opposite = (al + bl).max(-ah - bh).max(0.0);
        near += gap * gap;
        far += opposite * opposite;
    }
    let s = RA * RA + rb * rb;
    let rounding = 3.000_000_2 * f64::powi(2.0, -24) * RA * rb + 3.0 * f64::powi(2.0, -150) + s * f64::powi(2.0, -40);
    let hi = (s - near) / 2.0 + rounding;
    let lo = -(s - far) / 2.0 - rounding;
    assume(d, down_f64(lo), up_f64(hi))
}

/// Narrows `m`, the binary32 value of `mix(a, b, t)` as s1 computes it (`u = 1 - t`,
/// `p = a * u`, `q = b * t`, `m = p + q`: four rounded operations), to the range of that
/// expression over `a × b × t`. Interval arithmetic on those four operations meets `t` twice
/// and loses their correlation: with `a, b > 0` its lower bound is `a (1 - t.hi) + b t.lo`
/// instead of `min(a, b)`-ish, so `mix(0.05, 0.5, [0, 1])` reaches down to 0.
///
/// Proof. The real value `f = a (1 - t) + b t` is linear in each of `a`, `b`, `t` separately,
/// so over a box its extremes are at the 8 vertices. The binary32 value differs from `f` by
/// at most `3.02 · 2^-24 · S + 2^-147` with `S = |a| |1 - t| + |b| |t|`: with
/// `|fl(x) - x| <= 2^-24 |x| + 2^-150` for each rounding (no overflow), `u` errs relatively by
/// 2^-24 (it is never subnormal), `p` by `2 · 2^-24 + 2^-48` plus 2^-150, `q` by 2^-24 plus
/// 2^-150, and the sum adds `2^-24 |p + q| + 2^-150`, `|p + q| <= S (1 + 2^-23)`; so the
/// error is below `(3 · 2^-24 + 4 · 2^-48) S + 4 · 2^-150`. `S` is largest at the box's
/// extremes (`max |a| · max |1 - t| + max |b| · max |t|`, `|1 - t|` being convex), and when it
/// stays below `f32::MAX / 2` none of the four operations overflows. The vertex values and `S`
/// are computed in f64 on the exact f32 inputs with a relative error below `2^-50 S`, which
/// the `0.02 · 2^-24 S` of margin covers. The result is outward rounded.
///
/// Possibly-NaN or unbounded operands, or a possible overflow, narrow nothing.
pub fn assume_mix(m: Interval, a: Interval, b: Interval, t: Interval) -> Interval {
    if a.nan || b.nan || t.nan || !a.is_finite() || !b.is_finite() || !t.is_finite() {
        return m;
    }
    let (a0, a1, b0, b1, t0, t1) = (a.lo as f64, a.hi as f64, b.lo as f64, b.hi as f64, t.lo as f64, t.hi as f64);
    let s = a0.abs().max(a1.abs()) * (1.0 - t0).abs().max((1.0 - t1).abs()) + b0.abs().max(b1.abs()) * t0.abs().max(t1.abs());
    if !(s < f32::MAX as f64 * 0.5) {
        return m;
    }
    let err = s * (3.02 * f64::powi(2.0, -24)) + f64::powi(2.0, -147);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in [a0, a1] {
        for y in [b0, b1] {
            for w in [t0, t1] {
                let v = x * (1.0 - w) + y * w;
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    assume(m, down_f64(lo - err), up_f64(hi + err))
}
