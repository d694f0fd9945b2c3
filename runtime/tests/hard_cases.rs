#![allow(clippy::approx_constant)]
//! One named test per hard case of the bounding semantics.

use shadecut_runtime::{Box3, Interval, Tri, ival, point};

const INF: f32 = f32::INFINITY;
const NINF: f32 = f32::NEG_INFINITY;

fn iv(lo: f32, hi: f32) -> Interval {
    Interval::new(lo, hi)
}

/// Well formed, and holds every point value at the given inputs.
fn holds(r: Interval, vals: &[f32]) {
    assert!(!r.lo.is_nan() && !r.hi.is_nan() && r.lo <= r.hi, "{r:?}");
    for &v in vals {
        if v.is_nan() {
            assert!(r.nan, "{r:?} lacks the NaN flag");
        } else {
            assert!(r.lo <= v && v <= r.hi, "{r:?} misses {v:e}");
        }
    }
}

/// Point values of a unary op on a grid of the interval plus zeros and ends.
fn grid(x: Interval, n: usize) -> Vec<f32> {
    let mut v = vec![x.lo, x.hi];
    if x.has_zero() {
        v.extend([0.0, -0.0]);
    }
    let (l, h) = (x.lo.max(-f32::MAX) as f64, x.hi.min(f32::MAX) as f64);
    for i in 0..=n {
        let p = (l + (h - l) * i as f64 / n as f64) as f32;
        if x.contains(p) {
            v.push(p);
        }
    }
    v
}

fn map1(x: Interval, f: fn(f32) -> f32) -> Vec<f32> {
    grid(x, 1000).into_iter().map(f).collect()
}

fn finite(r: Interval) {
    assert!(r.lo.is_finite() && r.hi.is_finite(), "expected finite bounds: {r:?}");
}

#[test]
fn div_by_interval_containing_zero() {
    // 1/[0,1]: 1/+0 = +inf and 1/-0 = -inf, so entire
    let r = ival::div(iv(1.0, 1.0), iv(0.0, 1.0));
    assert_eq!((r.lo, r.hi, r.nan), (NINF, INF, false));
    holds(r, &[1.0 / 0.0, 1.0 / -0.0, 1.0, 2.0]);
    // [-1,1]/[-1,1]: entire, NaN from 0/0
    let r = ival::div(iv(-1.0, 1.0), iv(-1.0, 1.0));
    assert_eq!((r.lo, r.hi, r.nan), (NINF, INF, true));
    // 0/[0,1] = [0,0] with NaN (0/0)
    let r = ival::div(iv(0.0, 0.0), iv(0.0, 1.0));
    assert_eq!((r.lo, r.hi, r.nan), (0.0, 0.0, true));
    // [1,2]/[-0,-0]: both zero signs
    let r = ival::div(iv(1.0, 2.0), iv(-0.0, -0.0));
    holds(r, &[INF, NINF]);
    // 0/0 only: NaN only
    assert!(ival::div(iv(0.0, 0.0), iv(0.0, 0.0)).nan);
}

#[test]
fn div_tight_away_from_zero() {
    let r = ival::div(iv(1.0, 2.0), iv(4.0, 8.0));
    assert_eq!((r.lo, r.hi), (0.125, 0.5));
    let r = ival::div(iv(1.0, 1.0), iv(3.0, 3.0));
    assert!(r.lo < r.hi && r.lo.next_up() == r.hi, "1/3 tight: {r:?}");
}

#[test]
fn sqrt_crossing_zero() {
    let r = ival::sqrt(iv(-1.0, 4.0));
    assert_eq!((r.lo, r.hi, r.nan), (0.0, 2.0, true));
    holds(r, &map1(iv(-1.0, 4.0), point::sqrt));
    let r = ival::sqrt(iv(-4.0, -1.0));
    assert!(r.nan && r.lo <= r.hi);
    let r = ival::sqrt(iv(-0.0, -0.0));
    assert!(!r.nan && r.contains(-0.0));
}

#[test]
fn log_crossing_zero() {
    let r = ival::log(iv(-1.0, 1.0));
    assert_eq!((r.lo, r.hi, r.nan), (NINF, 0.0, true));
    let r = ival::log(iv(0.5, 2.0));
    finite(r);
    holds(r, &map1(iv(0.5, 2.0), point::log));
    assert!(ival::log(iv(-2.0, -1.0)).nan);
    let r = ival::log(iv(-0.0, -0.0)); // log(-0) = -inf
    assert_eq!((r.lo, r.hi, r.nan), (NINF, NINF, false));
}

#[test]
fn pow_crossing_zero_base() {
    // non-integer exponent: negative bases are NaN
    let x = iv(-1.0, 4.0);
    let r = ival::pow(x, Interval::point(0.5));
    assert!(r.nan);
    assert!(r.lo <= 0.0 && r.hi >= 2.0 && r.hi < 2.001, "{r:?}");
    holds(r, &map1(x, |v| point::pow(v, 0.5)));
    // negative exponent with a zero base: +inf (and -inf for odd integers via -0)
    let r = ival::pow(iv(0.0, 1.0), iv(-1.5, -0.5));
    holds(r, &[INF, 1.0]);
    let r = ival::pow(iv(0.0, 1.0), iv(-1.5, -0.5)); // holds y = -1: pow(-0, -1) = -inf
    assert_eq!(r.lo, NINF);
    assert_eq!(point::pow(-0.0, -1.0), NINF);
    // a -0 lower end must not turn the +0 corner into -inf only
    let r = ival::pow(iv(-0.0, 10.0), iv(-7.0, -1.0));
    holds(r, &[point::pow(0.0, -7.0), point::pow(-0.0, -7.0), point::pow(-0.0, -6.9999995), point::pow(10.0, -1.0)]);
    assert_eq!((r.lo, r.hi), (NINF, INF));
}

#[test]
fn asin_acos_outside_domain() {
    let x = iv(-2.0, 0.5);
    let a = ival::asin(x);
    let c = ival::acos(x);
    assert!(a.nan && c.nan);
    finite(a);
    finite(c);
    holds(a, &map1(x, point::asin));
    holds(c, &map1(x, point::acos));
    assert!(a.lo <= -std::f32::consts::FRAC_PI_2 && a.lo > -1.5708 - 1e-5);
    assert!(c.hi >= std::f32::consts::PI && c.hi < 3.1416);
    assert!(ival::asin(iv(1.5, 2.0)).nan);
    let c = ival::acos(iv(1.0, 1.0));
    assert_eq!((c.lo, c.hi), (0.0, 0.0));
}

#[test]
fn exp_overflow() {
    let r = ival::exp(iv(89.0, 100.0));
    assert_eq!(r.hi, INF);
    assert!(r.lo == f32::MAX && !r.nan);
    holds(r, &[point::exp(89.0), point::exp(100.0)]);
    let r = ival::exp(iv(NINF, 0.0));
    assert_eq!((r.lo, r.hi), (0.0, 1.0));
    let r = ival::exp(iv(-1000.0, -800.0)); // underflow to 0, never negative
    assert!(r.lo == 0.0 && r.hi > 0.0 && r.hi < 1e-30);
}

#[test]
fn tan_across_poles() {
    let r = ival::tan(iv(1.0, 2.0)); // holds pi/2
    assert_eq!((r.lo, r.hi, r.nan), (NINF, INF, false));
    let r = ival::tan(iv(-1.0, 1.0));
    finite(r);
    holds(r, &map1(iv(-1.0, 1.0), point::tan));
    let r = ival::tan(iv(0.0, INF));
    assert!(r.nan && r.lo == NINF && r.hi == INF);
    // the f32 values nearest pi/2 are not poles: finite, huge
    let h = std::f32::consts::FRAC_PI_2;
    let r = ival::tan(Interval::point(h));
    finite(r);
    holds(r, &[point::tan(h)]);
}

#[test]
fn atan2_across_branch_cut() {
    let r = ival::atan2(iv(-1.0, 1.0), iv(-2.0, -1.0));
    assert!(r.lo <= -std::f32::consts::PI && r.hi >= std::f32::consts::PI && r.lo > -3.1416 && r.hi < 3.1416);
    holds(r, &[point::atan2(0.0, -1.0), point::atan2(-0.0, -1.0)]);
    // y = ±0 and x < 0: both ±pi
    let r = ival::atan2(iv(0.0, 0.0), iv(-1.0, -1.0));
    holds(r, &[std::f32::consts::PI, -std::f32::consts::PI]);
    // x = ±0 with y = ±0
    let r = ival::atan2(iv(0.0, 0.0), iv(0.0, 0.0));
    holds(r, &[point::atan2(0.0, -0.0), point::atan2(-0.0, -0.0), point::atan2(0.0, 0.0)]);
    // away from the cut: tight-ish, corners
    let r = ival::atan2(iv(1.0, 2.0), iv(1.0, 2.0));
    assert!(r.lo < 0.4637 && r.lo > 0.4636 && r.hi > 1.1071 && r.hi < 1.1072, "{r:?}");
    // straddling the positive x axis is not a cut
    let r = ival::atan2(iv(-1.0, 1.0), iv(1.0, 2.0));
    assert!(r.hi < 0.786 && r.lo > -0.786);
}

#[test]
fn floor_ceil_at_discontinuities() {
    let x = iv(0.99999994, 1.0);
    assert_eq!(ival::floor(x), iv(0.0, 1.0));
    assert_eq!(ival::ceil(iv(1.0, 1.0000001)), iv(1.0, 2.0));
    assert_eq!(ival::floor(iv(-0.5, -0.0)), iv(-1.0, -0.0));
    holds(ival::floor(iv(-0.5, -0.0)), &[point::floor(-0.5), point::floor(-0.0)]);
}

#[test]
fn mod_at_discontinuities() {
    let x = iv(0.9, 1.1);
    let r = ival::modulo(x, Interval::point(1.0));
    holds(r, &map1(x, |a| point::modulo(a, 1.0)));
    finite(r);
    assert!(r.lo > -1e-5 && r.hi < 1.00001, "{r:?}");
    // a tiny negative a: the f32 result rounds to b itself
    let v = point::modulo(-1e-10, 1.0);
    assert_eq!(v, 1.0);
    let r = ival::modulo(iv(-1e-10, 0.5), Interval::point(1.0));
    holds(r, &[v, 0.5, 0.0]);
    // negative divisor: range (b, 0]
    let r = ival::modulo(iv(0.9, 1.1), Interval::point(-1.0));
    holds(r, &map1(iv(0.9, 1.1), |a| point::modulo(a, -1.0)));
    assert!(r.lo > -1.00001 && r.hi < 1e-5);
    // divisor interval holding 0: NaN possible
    assert!(ival::modulo(iv(1.0, 2.0), iv(-1.0, 1.0)).nan);
}

#[test]
fn step_at_discontinuity() {
    assert_eq!(ival::step(Interval::point(0.0), iv(-1.0, 1.0)), iv(0.0, 1.0));
    assert_eq!(ival::step(Interval::point(0.0), iv(0.0, 1.0)), iv(1.0, 1.0));
    assert_eq!(ival::step(Interval::point(0.0), iv(-0.0, 1.0)), iv(1.0, 1.0)); // -0 < 0 is false
    assert_eq!(ival::step(Interval::point(0.0), iv(-1.0, -1e-45)), iv(0.0, 0.0));
    // NaN: x < edge is false, so 1
    let r = ival::step(Interval::point(0.0), iv(-2.0, -1.0).with_nan(true));
    assert_eq!(r, iv(0.0, 1.0));
    assert_eq!(point::step(0.0, f32::NAN), 1.0);
}

#[test]
fn sign_at_discontinuity() {
    assert_eq!(ival::sign(iv(-0.0, 0.0)), iv(0.0, 0.0));
    assert_eq!(ival::sign(iv(0.0, 1.0)), iv(0.0, 1.0));
    assert_eq!(ival::sign(iv(-1.0, 1.0)), iv(-1.0, 1.0));
    assert_eq!(ival::sign(iv(1e-45, 1.0)), iv(1.0, 1.0));
    // sign(NaN) = 0: a NaN-possible input adds 0, and the result is never NaN
    let r = ival::sign(iv(1.0, 2.0).with_nan(true));
    assert_eq!(r, iv(0.0, 1.0));
    assert_eq!(point::sign(f32::NAN), 0.0);
}

#[test]
fn zero_times_inf() {
    let r = ival::mul(iv(0.0, 0.0), iv(INF, INF));
    assert!(r.nan);
    let r = ival::mul(iv(0.0, 1.0), iv(1.0, INF));
    assert_eq!((r.lo, r.hi, r.nan), (0.0, INF, true));
    holds(r, &[0.0, INF, f32::NAN]);
    let r = ival::mul(iv(0.0, 1.0), iv(INF, INF)); // 0*inf NaN, x*inf = inf
    assert_eq!((r.lo, r.hi, r.nan), (INF, INF, true));
    let r = ival::mul(iv(-1.0, 0.0), iv(INF, INF));
    assert_eq!((r.lo, r.hi, r.nan), (NINF, NINF, true));
    // [0,0] * entire: 0 * finite = 0 is possible, 0 * ±inf is NaN
    let r = ival::mul(iv(0.0, 0.0), Interval::ENTIRE);
    assert_eq!((r.lo, r.hi, r.nan), (0.0, 0.0, true));
    holds(r, &[point::mul(0.0, 5.0), point::mul(-0.0, -3.0), point::mul(0.0, INF)]);
    // inf - inf
    let r = ival::sub(iv(INF, INF), iv(INF, INF));
    assert!(r.nan);
    let r = ival::add(iv(1.0, INF), iv(NINF, 1.0));
    assert!(r.nan && r.lo == NINF && r.hi == INF);
}

fn b3(a: [(f32, f32); 3]) -> Box3 {
    a.map(|(l, h)| iv(l, h))
}

#[test]
fn length_of_box_containing_zero() {
    let b = b3([(-1.0, 2.0), (-3.0, 0.0), (0.0, 0.0)]);
    let r = ival::length(b);
    assert_eq!(r.lo, 0.0);
    assert!(r.hi >= 13f32.sqrt() && r.hi <= 13f32.sqrt().next_up(), "{r:?}");
    assert_eq!(ival::length(b3([(3.0, 3.0), (4.0, 4.0), (0.0, 0.0)])), iv(5.0, 5.0));
    assert_eq!(point::length([0.0, -0.0, 0.0]), 0.0);
}

#[test]
fn normalize_of_box_containing_zero() {
    let b = b3([(-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)]);
    let r = ival::normalize(b);
    for c in r {
        assert_eq!(c, iv(-1.0, 1.0));
    }
    // box touching the origin from the positive octant: components in [0, 1]
    let r = ival::normalize(b3([(0.0, 1.0), (0.0, 1.0), (0.0, 1.0)]));
    for c in r {
        assert_eq!(c, iv(0.0, 1.0));
    }
    assert_eq!(point::normalize([0.0, -0.0, 0.0]), [0.0, 0.0, 0.0]);
    assert_eq!(point::normalize([0.0, 0.0, 0.0]), [0.0; 3]);
    // a point box is (nearly) exact
    let r = ival::normalize(b3([(3.0, 3.0), (0.0, 0.0), (-4.0, -4.0)]));
    assert!(r[0].contains(0.6) && r[0].width() <= 1e-7);
    assert_eq!(r[1], iv(0.0, 0.0));
    assert!(r[2].contains(-0.8));
    assert_eq!(ival::normalize(b3([(2.0, 2.0), (0.0, 0.0), (0.0, 0.0)]))[0], iv(1.0, 1.0));
}

#[test]
fn dot_of_boxes_containing_zero() {
    let a = b3([(-1.0, 1.0), (0.0, 2.0), (-0.0, 0.0)]);
    let b = b3([(-1.0, 1.0), (-1.0, 1.0), (INF, INF)]);
    let r = ival::dot(a, b); // 0 * inf in the z term
    assert!(r.nan);
    let b = b3([(-1.0, 1.0), (-1.0, 1.0), (5.0, 5.0)]);
    let r = ival::dot(a, b);
    assert_eq!(r, iv(-3.0, 3.0));
    let v = point::add(point::add(point::mul(1.0, -1.0), point::mul(2.0, -1.0)), point::mul(-0.0, 5.0));
    holds(r, &[v]);
}

#[test]
fn pow_interval_exponent() {
    let r = ival::pow(iv(2.0, 4.0), iv(0.5, 2.0));
    assert!(r.lo <= 2f32.sqrt() && r.lo > 1.414 && r.hi >= 16.0 && r.hi < 16.0001, "{r:?}");
    let r = ival::pow(iv(0.25, 0.5), iv(-1.0, 2.0)); // base < 1: decreasing in y
    assert!(r.lo <= 0.0625 && r.hi >= 4.0 && r.hi < 4.001);
    // negative base, exponent interval holding integers: values +-|x|^n and NaN
    let r = ival::pow(iv(-2.0, -1.0), iv(1.0, 2.0));
    assert!(r.nan);
    holds(r, &[-2.0, -1.0, 4.0, 1.0]);
    let r = ival::pow(iv(-2.0, -1.0), iv(0.25, 0.75)); // no integer: only NaN
    assert!(r.nan);
    // pow(1, NaN) = 1 and pow(NaN, 0) = 1
    let r = ival::pow(iv(1.0, 1.0), iv(2.0, 3.0).with_nan(true));
    holds(r, &[1.0, f32::NAN]);
    let r = ival::pow(iv(5.0, 6.0).with_nan(true), iv(0.0, 1.0));
    holds(r, &[1.0]);
    assert_eq!(ival::pow(Interval::NAN_ONLY, Interval::point(0.0)), iv(1.0, 1.0));
}

#[test]
fn pow_constant_exponent_tight() {
    assert_eq!(ival::pow(iv(-1.0, 2.0), Interval::point(2.0)), iv(0.0, 4.0));
    assert_eq!(ival::pow(iv(-1.0, 2.0), Interval::point(3.0)), iv(-1.0, 8.0));
    assert_eq!(ival::pow(iv(-3.0, -2.0), Interval::point(2.0)), iv(4.0, 9.0));
    assert_eq!(ival::pow(iv(2.0, 4.0), Interval::point(-2.0)), iv(0.0625, 0.25));
    assert_eq!(ival::pow(iv(-4.0, -2.0), Interval::point(-2.0)), iv(0.0625, 0.25));
    assert_eq!(ival::pow(iv(-4.0, -2.0), Interval::point(-1.0)), iv(-0.5, -0.25));
    let r = ival::pow(iv(-1.0, 2.0), Interval::point(-2.0)); // 0 inside: [min, inf]
    assert_eq!((r.lo, r.hi), (0.25, INF));
    let r = ival::pow(iv(-1.0, 2.0), Interval::point(-1.0)); // ±0 give ±inf
    assert_eq!((r.lo, r.hi), (NINF, INF));
    assert_eq!(ival::pow(iv(-5.0, 5.0), Interval::point(0.0)), iv(1.0, 1.0));
    let r = ival::pow(iv(1.1, 1.1), Interval::point(3.0));
    assert!(r.lo.next_up() >= r.hi && r.contains(point::pow(1.1, 3.0)));
}

#[test]
fn pow_exponent_5000() {
    let n = Interval::point(5000.0);
    let r = ival::pow(iv(-1.5, 1.5), n);
    assert_eq!((r.lo, r.hi, r.nan), (0.0, INF, false));
    holds(r, &[point::pow(1.5, 5000.0), point::pow(-1.5, 5000.0), point::pow(0.5, 5000.0)]);
    let r = ival::pow(iv(0.5, 0.9), n); // underflow: [0, tiny]
    assert!(!r.nan && r.lo == 0.0 && r.hi <= 1e-44);
    let r = ival::pow(iv(1.0, 1.0001), n);
    assert!(!r.nan && r.lo == 1.0 && r.hi > 1.6 && r.hi < 1.7, "{r:?}");
    holds(r, &[point::pow(1.0001, 5000.0)]);
    let r = ival::pow(iv(-1.0001, -1.0), Interval::point(5001.0));
    assert!(r.hi == -1.0 && r.lo < -1.6 && r.lo > -1.7, "{r:?}");
    let r = ival::pow(iv(2.0, 3.0), Interval::point(-5000.0));
    assert!(r.lo == 0.0 && r.hi <= 1e-44 && !r.nan);
}

#[test]
fn signed_zeros() {
    let z = iv(-0.0, 0.0);
    assert!(z.contains(0.0) && z.contains(-0.0));
    let r = ival::div(Interval::point(1.0), Interval::point(-0.0));
    holds(r, &[INF, NINF]);
    assert_eq!(ival::abs(iv(-0.0, -0.0)).hi, 0.0);
    let r = ival::atan2(iv(-0.0, -0.0), iv(-1.0, -1.0));
    holds(r, &[std::f32::consts::PI, -std::f32::consts::PI]);
    assert_eq!(ival::mul(iv(-0.0, -0.0), iv(-1.0, 1.0)), iv(0.0, 0.0));
    assert_eq!(ival::sqrt(iv(-0.0, 0.0)), iv(0.0, 0.0));
    assert_eq!(ival::lt(Interval::point(-0.0), Interval::point(0.0)), Tri::False);
    assert_eq!(ival::eq(Interval::point(-0.0), Interval::point(0.0)), Tri::True);
}

#[test]
fn subnormals() {
    let t = f32::from_bits(1); // 1e-45
    let r = ival::mul(Interval::point(t), Interval::point(0.5)); // 0.5e-45 rounds to 0 or t
    holds(r, &[point::mul(t, 0.5)]);
    assert!(r.lo == 0.0 && r.hi == t);
    let r = ival::add(Interval::point(t), Interval::point(t));
    assert_eq!(r, Interval::point(2.0 * t)); // exact
    let r = ival::sqrt(Interval::point(t));
    holds(r, &[point::sqrt(t)]);
    let r = ival::div(Interval::point(t), Interval::point(3.0));
    assert!(r.lo == 0.0 && r.hi == t);
    let r = ival::sq(Interval::point(t));
    assert!(r.lo == 0.0 && r.hi == t);
    let r = ival::exp(Interval::point(t));
    assert!(r.contains(1.0) && r.lo < 1.0 || r.lo == 1.0);
    let r = ival::sin(iv(-t, t));
    holds(r, &[point::sin(t), point::sin(-t)]);
    assert!(r.hi < 1e-40);
}

#[test]
fn infinite_endpoints() {
    let all = iv(NINF, INF);
    let r = ival::add(iv(1.0, INF), iv(1.0, 2.0));
    assert_eq!((r.lo, r.hi, r.nan), (2.0, INF, false));
    let r = ival::exp(all);
    assert_eq!((r.lo, r.hi), (0.0, INF));
    let r = ival::atan(all);
    assert!(r.lo <= -std::f32::consts::FRAC_PI_2 && r.hi >= std::f32::consts::FRAC_PI_2 && r.hi < 1.5708);
    let r = ival::sin(all);
    assert_eq!((r.lo, r.hi, r.nan), (-1.0, 1.0, true));
    let r = ival::sqrt(iv(4.0, INF));
    assert_eq!((r.lo, r.hi), (2.0, INF));
    let r = ival::div(iv(1.0, 1.0), iv(1.0, INF));
    assert_eq!((r.lo, r.hi), (0.0, 1.0));
    let r = ival::div(iv(INF, INF), iv(INF, INF));
    assert!(r.nan);
    let r = ival::log(iv(1.0, INF));
    assert_eq!((r.lo, r.hi), (0.0, INF));
    let r = ival::length([all, Interval::ZERO, Interval::ZERO]);
    assert_eq!((r.lo, r.hi), (0.0, INF));
    let r = ival::smoothstep(Interval::point(0.0), Interval::point(1.0), all);
    assert_eq!((r.lo, r.hi, r.nan), (0.0, 1.0, false));
    let n = ival::normalize([iv(INF, INF), Interval::ONE, Interval::ONE]);
    holds(n[0], &point::normalize([INF, 1.0, 1.0])[..1]);
    holds(n[1], &point::normalize([INF, 1.0, 1.0])[1..2]);
    let r = ival::mul(iv(NINF, NINF), iv(-2.0, -1.0));
    assert_eq!((r.lo, r.hi, r.nan), (INF, INF, false));
}

#[test]
fn nan_propagation_and_recovery() {
    let n = Interval::point(f32::NAN);
    assert_eq!(n, Interval::NAN_ONLY);
    assert!(n.contains(f32::NAN) && !iv(0.0, 1.0).contains(f32::NAN));
    // min(NaN, b) = b
    let r = ival::min(iv(0.0, 1.0).with_nan(true), iv(5.0, 6.0));
    assert!(!r.nan && r.contains(5.0) && r.contains(6.0) && r.contains(0.0));
    assert_eq!(point::min(f32::NAN, 1.0), 1.0);
    // comparisons with a possible NaN may be false
    assert_eq!(ival::lt(iv(0.0, 1.0).with_nan(true), iv(2.0, 3.0)), Tri::Both);
    assert_eq!(ival::ne(iv(0.0, 0.0).with_nan(true), iv(0.0, 0.0)), Tri::Both);
    assert_eq!(ival::ne(iv(0.0, 1.0).with_nan(true), iv(2.0, 3.0)), Tri::True);
    // smoothstep never NaN: t = NaN -> 0
    assert_eq!(point::smoothstep(1.0, 1.0, 1.0), 0.0);
    let r = ival::smoothstep(Interval::point(1.0), Interval::point(1.0), Interval::point(1.0));
    assert!(!r.nan && r.contains(0.0));
}

#[test]
fn sin_cos_extrema_inside() {
    let r = ival::sin(iv(1.0, 2.0)); // holds pi/2
    assert_eq!(r.hi, 1.0);
    assert!(r.lo <= point::sin(1.0) && r.lo > 0.84);
    let r = ival::cos(iv(3.0, 3.5)); // holds pi
    assert_eq!(r.lo, -1.0);
    let r = ival::cos(iv(0.0, 0.0));
    assert_eq!(r, iv(1.0, 1.0));
    let r = ival::sin(iv(0.1, 0.2));
    assert!(r.lo > 0.0998 && r.hi < 0.1987);
}
