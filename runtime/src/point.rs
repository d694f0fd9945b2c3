//! Point semantics: what the point shader `s1` computes, identically on the interpreter and
//! the JIT. The interval functions in [`crate::ival`] enclose exactly these functions.
//!
//! * `add sub mul div sqrt abs neg floor ceil sq` are plain IEEE binary32 operations
//!   (`sq(x)` is `x * x`).
//! * `min`/`max` are IEEE minNum/maxNum (`f32::min`/`f32::max`): `min(NaN, 1) = 1`.
//! * `sign(x)` is `x > 0 ? 1 : (x < 0 ? -1 : 0)`, so `sign(NaN) = 0`.
//! * `step(edge, x)` is `x < edge ? 0 : 1`, so a NaN on either side gives 1.
//! * `modulo(a, b)` is `a - b * floor(a / b)` as three f32 operations in that order (no fma).
//! * `exp log sin cos tan asin acos atan atan2 pow` evaluate the f64 std function on the
//!   exact f64 value of the f32 inputs and round to nearest f32 once (`pow` is `f64::powf`,
//!   so `pow(NaN, 0) = 1`, `pow(1, NaN) = 1`, `pow(-8, 1/3) = NaN`).
//! * `smoothstep`, `length`, `normalize`, noise and texture lookups are computed in f64 and
//!   rounded once; see each function.
//! * Comparisons are IEEE: anything compared with NaN is false, except `ne`, which is true.

use crate::noise;

#[inline] pub fn neg(x: f32) -> f32 { -x }
#[inline] pub fn abs(x: f32) -> f32 { x.abs() }
#[inline] pub fn floor(x: f32) -> f32 { x.floor() }
#[inline] pub fn ceil(x: f32) -> f32 { x.ceil() }
#[inline] pub fn sqrt(x: f32) -> f32 { x.sqrt() }
#[inline] pub fn sq(x: f32) -> f32 { x * x }
#[inline] pub fn add(a: f32, b: f32) -> f32 { a + b }
#[inline] pub fn sub(a: f32, b: f32) -> f32 { a - b }
#[inline] pub fn mul(a: f32, b: f32) -> f32 { a * b }
#[inline] pub fn div(a: f32, b: f32) -> f32 { a / b }
/// IEEE minNum: a NaN operand is ignored.
#[inline] pub fn min(a: f32, b: f32) -> f32 { a.min(b) }
/// IEEE maxNum: a NaN operand is ignored.
#[inline] pub fn max(a: f32, b: f32) -> f32 { a.max(b) }

/// `x > 0 ? 1 : (x < 0 ? -1 : 0)`; `sign(NaN) = 0`, `sign(-0) = 0`.
#[inline]
pub fn sign(x: f32) -> f32 {
    if x > 0.0 { 1.0 } else if x < 0.0 { -1.0 } else { 0.0 }
}

/// `x < edge ? 0 : 1`.
#[inline]
pub fn step(edge: f32, x: f32) -> f32 {
    if x < edge { 0.0 } else { 1.0 }
}

/// `a - b * floor(a / b)`, three f32 operations in this order.
#[inline]
pub fn modulo(a: f32, b: f32) -> f32 {
    let q = (a / b).floor();
    let p = b * q;
    a - p
}

#[inline] pub fn exp(x: f32) -> f32 { (x as f64).exp() as f32 }
#[inline] pub fn log(x: f32) -> f32 { (x as f64).ln() as f32 }
#[inline] pub fn sin(x: f32) -> f32 { (x as f64).sin() as f32 }
#[inline] pub fn cos(x: f32) -> f32 { (x as f64).cos() as f32 }
#[inline] pub fn tan(x: f32) -> f32 { (x as f64).tan() as f32 }
#[inline] pub fn asin(x: f32) -> f32 { (x as f64).asin() as f32 }
#[inline] pub fn acos(x: f32) -> f32 { (x as f64).acos() as f32 }
#[inline] pub fn atan(x: f32) -> f32 { (x as f64).atan() as f32 }
/// Two-argument arctangent `atan(y, x)`, in f64, rounded once.
#[inline] pub fn atan2(y: f32, x: f32) -> f32 { (y as f64).atan2(x as f64) as f32 }
/// `f64::powf` on the exact inputs, rounded once.
#[inline] pub fn pow(x: f32, y: f32) -> f32 { (x as f64).powf(y as f64) as f32 }

/// f64 core of [`smoothstep`] (unrounded): `t = clamp((x-e0)/(e1-e0), 0, 1)` with
/// `clamp = minNum(maxNum(t, 0), 1)` (so a NaN `t` gives 0), then `t*t*(3-2t)`.
#[inline]
pub fn smoothstep_f64(e0: f32, e1: f32, x: f32) -> f64 {
    let t = (x as f64 - e0 as f64) / (e1 as f64 - e0 as f64);
    let t = t.max(0.0).min(1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Hermite smoothstep, computed in f64 and rounded once. Never NaN; always in [0, 1].
#[inline]
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    smoothstep_f64(e0, e1, x) as f32
}

/// Squared length in f64 (exact squares, two rounded additions).
#[inline]
pub(crate) fn len2_f64(v: [f32; 3]) -> f64 {
    let (x, y, z) = (v[0] as f64, v[1] as f64, v[2] as f64);
    x * x + y * y + z * z
}

/// `sqrt(x² + y² + z²)` in f64, rounded once. Inf if a component is infinite (and none NaN).
#[inline]
pub fn length(v: [f32; 3]) -> f32 {
    len2_f64(v).sqrt() as f32
}

/// `v / length(v)` per component in f64 (the length is not rounded to f32), each rounded
/// once. The zero vector (either zero sign) normalizes to `(0, 0, 0)` (the OSL convention).
/// With an infinite component the f64 formula gives `inf/inf = NaN` for the infinite
/// components and `±0` for the finite ones; a NaN component makes every component NaN.
/// Every non-NaN result lies in [-1, 1].
#[inline]
pub fn normalize(v: [f32; 3]) -> [f32; 3] {
    let l = len2_f64(v).sqrt();
    if l == 0.0 {
        return [0.0; 3];
    }
    [(v[0] as f64 / l) as f32, (v[1] as f64 / l) as f32, (v[2] as f64 / l) as f32]
}

/// 1-D gradient noise in [0, 1] (see [`crate::noise`]).
#[inline] pub fn noise1(x: f32) -> f32 { noise::noise1_f64(x as f64) as f32 }
/// 3-D gradient noise in [0, 1] (see [`crate::noise`]).
#[inline] pub fn noise3(p: [f32; 3]) -> f32 { noise::noise3_point(p) }
/// Three decorrelated 3-D noises (see [`crate::noise`]).
#[inline] pub fn vnoise(p: [f32; 3]) -> [f32; 3] { noise::vnoise_point(p) }

#[inline] pub fn lt(a: f32, b: f32) -> bool { a < b }
#[inline] pub fn le(a: f32, b: f32) -> bool { a <= b }
#[inline] pub fn gt(a: f32, b: f32) -> bool { a > b }
#[inline] pub fn ge(a: f32, b: f32) -> bool { a >= b }
#[inline] pub fn eq(a: f32, b: f32) -> bool { a == b }
#[inline] pub fn ne(a: f32, b: f32) -> bool { a != b }
