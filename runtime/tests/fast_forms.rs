//! The fast forms of `length`, `normalize` and integer `pow` (round-to-nearest f64 and an
//! error window, `ival.rs`) against their exact paths (directed rounding throughout), on
//! random and adversarial inputs. Each bound must
//! - enclose the exact real value (checked with rationals),
//! - be no looser than the exact path's, and
//! - where it differs from it, be the tightest f32 bound of the exact value (so the exact
//!   path was one f32 ulp looser there; the fast form is never looser).
//!
//! The adversarial inputs put the exact value within a few f64 ulps of an f32 value, where a
//! window too small for the rounding errors would round to the wrong side.

mod common;
use common::*;
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;
use proptest::prelude::*;
use shadecut_runtime::{Box3, Interval, ival};
use std::cmp::Ordering;

fn cfg() -> ProptestConfig {
    ProptestConfig { cases: 20000, ..ProptestConfig::default() }
}

/// How one bound of the fast form relates to the exact path's and to the exact value.
/// `cmp_exact(F)` orders an f32 `F` against the exact value; `upper` says which bound.
fn check_bound(what: &str, fast: f32, exact_path: f32, upper: bool, cmp_exact: impl Fn(f32) -> Ordering) -> Result<(), TestCaseError> {
    let encloses = |f: f32| if upper { cmp_exact(f) != Ordering::Less } else { cmp_exact(f) != Ordering::Greater };
    prop_assert!(encloses(fast), "{what}: fast bound {fast:e} (upper: {upper}) misses the exact value");
    prop_assert!(encloses(exact_path), "{what}: exact-path bound {exact_path:e} misses the exact value");
    let no_looser = if upper { fast <= exact_path } else { fast >= exact_path };
    prop_assert!(no_looser, "{what}: fast {fast:e} looser than the exact path's {exact_path:e} (upper: {upper})");
    if fast != exact_path {
        // Only a tightest bound may differ: its inward neighbour no longer encloses.
        let inward = if upper { fast.next_down() } else { fast.next_up() };
        prop_assert!(!encloses(inward), "{what}: fast {fast:e} differs from {exact_path:e} but is not the tightest");
        let outward = if upper { fast.next_up() } else { fast.next_down() };
        prop_assert!(outward == exact_path, "{what}: {fast:e} and {exact_path:e} are more than one ulp apart");
    }
    Ok(())
}

fn sq(x: &BigRational) -> BigRational {
    x * x
}

/// Exact smallest and largest square over an interval.
fn sq_range(c: Interval) -> (BigRational, BigRational) {
    let (l, h) = (sq(&rat(c.lo)), sq(&rat(c.hi)));
    let hi = if l > h { l.clone() } else { h.clone() };
    let lo = if c.has_zero() { zero_rat() } else if l < h { l } else { h };
    (lo, hi)
}

/// `F` against `sqrt(s)`.
fn cmp_sqrt(f: f32, s: &BigRational) -> Ordering {
    if f == f32::INFINITY {
        Ordering::Greater
    } else if f < 0.0 {
        Ordering::Less
    } else {
        sq(&rat(f)).cmp(s)
    }
}

/// `F` against `a / sqrt(a² + s)` (0 for `a = 0`).
fn cmp_nf(f: f32, a: f32, s: &BigRational) -> Ordering {
    let (fr, ar) = (rat(f), rat(a));
    if a == 0.0 {
        return fr.cmp(&zero_rat());
    }
    // |F| against |f|: F²(a²+s) against a².
    let mag = (sq(&fr) * (sq(&ar) + s)).cmp(&sq(&ar));
    match (a > 0.0, f > 0.0, f < 0.0) {
        (true, true, _) => mag,
        (true, false, _) => Ordering::Less,
        (false, _, true) => mag.reverse(),
        (false, _, false) => Ordering::Greater,
    }
}

fn check_length(b: Box3) -> Result<(), TestCaseError> {
    let (fast, exact) = (ival::length(b), ival::length_exact(b));
    prop_assert_eq!(fast.nan, exact.nan);
    if !b.iter().all(|c| c.is_finite()) {
        prop_assert_eq!((fast.lo, fast.hi), (exact.lo, exact.hi));
        return Ok(());
    }
    let s = b.map(sq_range);
    let s_lo = &s[0].0 + &s[1].0 + &s[2].0;
    let s_hi = &s[0].1 + &s[1].1 + &s[2].1;
    check_bound(&format!("length({b:?}).lo"), fast.lo, exact.lo, false, |f| cmp_sqrt(f, &s_lo))?;
    check_bound(&format!("length({b:?}).hi"), fast.hi, exact.hi, true, |f| cmp_sqrt(f, &s_hi))
}

fn check_normalize(b: Box3) -> Result<(), TestCaseError> {
    let (fast, exact) = (ival::normalize(b), ival::normalize_exact(b));
    if !b.iter().all(|c| c.is_finite()) {
        prop_assert_eq!(fast, exact);
        return Ok(());
    }
    let s = b.map(sq_range);
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (s_min, s_max) = (&s[i].0 + &s[j].0, &s[i].1 + &s[j].1);
        let c = b[k];
        // The extreme corners (ival::normalize's doc): the upper bound of a positive end
        // with the smallest squares, of a negative end with the largest; mirrored below.
        let hi_s = if c.hi > 0.0 { &s_min } else { &s_max };
        let lo_s = if c.lo > 0.0 { &s_max } else { &s_min };
        prop_assert_eq!(fast[k].nan, exact[k].nan);
        check_bound(&format!("normalize({b:?})[{k}].lo"), fast[k].lo, exact[k].lo, false, |f| cmp_nf(f, c.lo, lo_s))?;
        check_bound(&format!("normalize({b:?})[{k}].hi"), fast[k].hi, exact[k].hi, true, |f| cmp_nf(f, c.hi, hi_s))?;
    }
    Ok(())
}

/// `|f| = mantissa · 2^exponent` for a finite f32.
fn dyadic(f: f32) -> (BigInt, i64) {
    let bits = f.abs().to_bits();
    let (e, m) = (bits >> 23, bits & 0x7f_ffff);
    if e == 0 { (BigInt::from(m), -149) } else { (BigInt::from(m | 0x80_0000), e as i64 - 150) }
}

/// `X·2^x` against `Y·2^y` (nonnegative integers).
fn cmp_scaled(x: &BigInt, xe: i64, y: &BigInt, ye: i64) -> Ordering {
    if xe >= ye { (x << (xe - ye) as usize).cmp(y) } else { x.cmp(&(y << (ye - xe) as usize)) }
}

/// `e^n` exactly for a finite `e` (`e != 0` when `n < 0`): its sign, and its magnitude
/// `M^k · 2^(E·k)` (`recip`: the reciprocal of that), so that large powers need no gcd.
struct ExactPow {
    neg: bool,
    mag: BigInt,
    exp: i64,
    recip: bool,
}

fn exact_pow(e: f32, n: i32) -> ExactPow {
    let (m, x) = dyadic(e);
    let k = n.unsigned_abs();
    ExactPow { neg: e < 0.0 && k % 2 == 1, mag: num_traits::pow(m, k as usize), exp: x * k as i64, recip: n < 0 }
}

/// Order of two exact powers with the same exponent (so the same `recip`).
fn cmp_exact(a: &ExactPow, b: &ExactPow) -> Ordering {
    let sign = |v: &ExactPow| if v.mag.is_zero() { 0 } else if v.neg { -1 } else { 1 };
    if sign(a) != sign(b) || sign(a) == 0 {
        return sign(a).cmp(&sign(b));
    }
    let mag = cmp_scaled(&a.mag, a.exp, &b.mag, b.exp);
    let mag = if a.recip { mag.reverse() } else { mag };
    if sign(a) > 0 { mag } else { mag.reverse() }
}

/// Extended-real order of an f32 against an exact power.
fn cmp_pow(f: f32, v: &ExactPow) -> Ordering {
    if f.is_infinite() {
        return if f > 0.0 { Ordering::Greater } else { Ordering::Less };
    }
    let v_zero = v.mag.is_zero();
    let (f_sign, v_sign) = (if f > 0.0 { 1 } else if f < 0.0 { -1 } else { 0 }, if v_zero { 0 } else if v.neg { -1 } else { 1 });
    if f_sign != v_sign || f_sign == 0 {
        return f_sign.cmp(&v_sign);
    }
    let (a, ae) = dyadic(f);
    let mag = if v.recip { cmp_scaled(&(&a * &v.mag), ae + v.exp, &BigInt::from(1), 0) } else { cmp_scaled(&a, ae, &v.mag, v.exp) };
    if f_sign > 0 { mag } else { mag.reverse() }
}

/// `pow(x, n)` against `pow_int_exact`, each bound against the exact power at the end that
/// gives it (pieces of the monotone `x^n`).
fn check_pow(x: Interval, n: i32) -> Result<(), TestCaseError> {
    // (n = 0 is not an integer power in `pow`: it returns 1 before looking at `x`.)
    prop_assume!(n != 0);
    let y = Interval::point(n as f32);
    let (fast, exact) = (ival::pow(x, y), ival::pow_int_exact(x, n as f32));
    prop_assert_eq!(fast.nan, exact.nan);
    // Which end the bound comes from, and whether it is exactly representable with rationals
    // (finite ends; 0 with a negative exponent gives an infinite bound, same on both paths).
    let ends = [x.lo, x.hi];
    let finite = ends.iter().all(|e| e.is_finite() && (n > 0 || *e != 0.0));
    if !finite || (n < 0 && x.has_zero()) {
        prop_assert_eq!((fast.lo, fast.hi), (exact.lo, exact.hi), "pow({:?}, {})", x, n);
        return Ok(());
    }
    let vals: Vec<ExactPow> = ends.iter().map(|&e| exact_pow(e, n)).collect();
    let first_smaller = cmp_exact(&vals[0], &vals[1]) != Ordering::Greater;
    let (lo_v, hi_v) = if first_smaller { (&vals[0], &vals[1]) } else { (&vals[1], &vals[0]) };
    // An even power over a base straddling 0 has its minimum 0 at the base 0.
    let zero = ExactPow { neg: false, mag: BigInt::zero(), exp: 0, recip: false };
    let lo_v = if n > 0 && n % 2 == 0 && x.lo < 0.0 && x.hi > 0.0 { &zero } else { lo_v };
    check_bound(&format!("pow({x:?}, {n}).lo"), fast.lo, exact.lo, false, |f| cmp_pow(f, lo_v))?;
    check_bound(&format!("pow({x:?}, {n}).hi"), fast.hi, exact.hi, true, |f| cmp_pow(f, hi_v))
}

/// Moderate, huge, tiny and subnormal magnitudes of either sign.
fn wide_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -4.0f32..4.0,
        1 => (-40i32..40, 1.0f32..2.0, any::<bool>()).prop_map(|(e, m, s)| { let v = m * 2f32.powi(e); if s { -v } else { v } }),
        1 => (1u32..0x0080_0000).prop_map(f32::from_bits),
        1 => (1e30f32..f32::MAX).prop_map(|v| -v),
        1 => Just(0.0f32),
        1 => Just(-0.0f32),
    ]
}

fn wide_interval() -> impl Strategy<Value = Interval> {
    (wide_f32(), wide_f32(), 0u8..4).prop_map(|(a, b, deg)| {
        if deg == 0 { Interval::point(a) } else if a <= b { Interval::new(a, b) } else { Interval::new(b, a) }
    })
}

/// Boxes around unit directions near an axis (cosines near 1: the others' squares tiny).
fn near_axis_box() -> impl Strategy<Value = Box3> {
    (0usize..3, -1e-3f32..1e-3, -1e-3f32..1e-3, 0.0f32..1e-4, any::<bool>()).prop_map(|(axis, u, v, w, neg)| {
        let mut b = [Interval::point(u), Interval::point(v), Interval::point(v)];
        b[(axis + 1) % 3] = Interval::new(u, u + w);
        b[(axis + 2) % 3] = Interval::new(v - w, v);
        b[axis] = if neg { Interval::new(-1.0, -1.0 + w) } else { Interval::new(1.0 - w, 1.0) };
        b
    })
}

/// A point `(a, y, z)` whose normalized first component is within a few f64 ulps of
/// `1 - j·2^-24` (an f32 value) for `j` in 1..2^12, and `z` moved by `dz` ulps to put it on
/// either side: `y² + z²` is the sum of squares that gives that value exactly, `y` taking
/// the most of it and `z` (on a finer grid) the rest.
fn near_f32_normalize(j: u32, scale: i32, dz: i32) -> Box3 {
    let f = 1.0 - j as f64 * 2f64.powi(-24);
    let s = 1.0 / (f * f) - 1.0;
    let y = (s.sqrt() as f32).next_down();
    let rest = (s - (y as f64) * (y as f64)).max(0.0);
    let mut z = rest.sqrt() as f32;
    for _ in 0..dz.unsigned_abs() {
        z = if dz > 0 { z.next_up() } else { z.next_down() };
    }
    let k = 2f32.powi(scale);
    [1.0f32, y, z].map(|c| Interval::point(c * k))
}

/// A point `(x, y, 0)` whose length is within a few f64 ulps of the f32 `x`: `y² ≈ x²·t`
/// with `t` near `2^-52` (so `x² + y²` lands at or next to an f64 tie of `sqrt`).
fn near_f32_length(x: f32, t: f64) -> Box3 {
    let y = ((x as f64) * t.sqrt()) as f32;
    [Interval::point(x), Interval::point(y), Interval::point(0.0)]
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn length_fast_matches_exact(b in prop_oneof![box3(), small_box3(), [wide_interval(), wide_interval(), wide_interval()], near_axis_box()]) {
        check_length(b)?;
    }

    #[test]
    fn normalize_fast_matches_exact(b in prop_oneof![box3(), small_box3(), [wide_interval(), wide_interval(), wide_interval()], near_axis_box()]) {
        check_normalize(b)?;
    }

    #[test]
    fn pow_int_fast_matches_exact(x in prop_oneof![mixed_interval(), wide_interval()], n in prop_oneof![-12i32..=12, -200i32..=200, Just(1000), Just(-777)]) {
        check_pow(x, n)?;
    }

    #[test]
    fn normalize_near_f32_values(j in 1u32..4096, scale in -60i32..60, dz in -6i32..=6) {
        check_normalize(near_f32_normalize(j, scale, dz))?;
    }

    #[test]
    fn length_near_f32_values(x in prop_oneof![0.5f32..1.0, 1e-30f32..1e30], t in 0.5f64..8.0) {
        check_length(near_f32_length(x, t * 2f64.powi(-52)))?;
    }
}

proptest! {
    // Each case multiplies numbers of up to 1.6 million bits.
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Bases near 1 to large powers: the longest chains of roundings, values on every scale.
    #[test]
    fn pow_int_fast_large_exponents(d in -4000i32..4000, w in 0u32..3, n in prop_oneof![1000i32..=5000, Just(65536), Just(-65536), Just(65537)]) {
        let lo = 1.0f32 + d as f32 * 2f32.powi(-23);
        let mut hi = lo;
        for _ in 0..w { hi = hi.next_up(); }
        check_pow(Interval::new(lo, hi), n)?;
    }
}

/// Exact f32 results and the ends of the fast forms' ranges: zeros, ±1, exact powers, f64
/// overflow and underflow of `pow`, the largest and smallest f32 values.
#[test]
fn fast_forms_at_exact_and_extreme_values() {
    let p = Interval::point;
    let run = |r: Result<(), TestCaseError>| r.unwrap_or_else(|e| panic!("{e}"));
    for b in [
        [p(3.0), p(4.0), p(0.0)],
        [p(0.0), p(0.0), p(0.0)],
        [Interval::new(-0.0, 0.0), p(-0.0), Interval::new(0.0, 1.0)],
        [p(2.0), p(0.0), p(0.0)],
        [p(-2.0), Interval::new(-1.0, 1.0), p(0.0)],
        [p(f32::MAX), p(f32::MAX), p(-f32::MAX)],
        [p(f32::from_bits(1)), p(0.0), p(f32::from_bits(1))],
        [p(f32::from_bits(1)), p(f32::MAX), p(0.0)],
        [Interval::new(-f32::MAX, f32::MAX), p(1.0), p(1e-40)],
    ] {
        run(check_length(b));
        run(check_normalize(b));
    }
    for (x, n) in [
        (p(2.0), 3), (p(0.5), -4), (p(-3.0), 5), (p(1e30), 11), (p(1e30), -11), (p(1e-30), 11),
        (p(1e-30), -11), (p(1e-45), 2), (p(f32::MAX), 2), (p(f32::MAX), -1), (Interval::new(-1.0, 1.0), 7),
        (Interval::new(0.999, 1.001), 65536), (Interval::new(-2.0, 0.5), 1024),
    ] {
        run(check_pow(x, n));
    }
}

/// Powers near 1 to large exponents whose exact value lies within 2^-42 relative of an f32
/// value (found with f64 `powf`, within an f64 ulp of exact): the binary exponentiation's
/// k roundings, amplified by the squarings, reach about `k·2^-53 / 3` there, so a window
/// that did not cover them would round some of these to the wrong side.
#[test]
fn pow_int_near_f32_values() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut found = 0;
    for _ in 0..10_000_000 {
        // |log2 m| < 128 / 65536: every power here stays a normal f32.
        let m = 1.0f32 + (rng.range(-0.00134, 0.00134) as f32);
        let k = rng.range(20000.0, 65536.0) as i32;
        let n = if rng.next() < 0.5 { k } else { -k };
        let v = (m as f64).powf(n as f64);
        let near = v as f32 as f64;
        if ((near - v) / v).abs() < 2f64.powi(-42) {
            found += 1;
            check_pow(Interval::point(m), n).unwrap_or_else(|e| panic!("{e}"));
        }
    }
    assert!(found >= 20, "only {found} powers near f32 values");
}
