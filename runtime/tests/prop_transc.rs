//! Property tests of the libm-based and vector interval operations. Oracle: the f64 std
//! function at the exact inputs, assumed within one f64 ulp of the exact value (the stated
//! care margin: a bound must clear the f64 value by at least one f64 ulp unless it is an
//! exact special value), plus the point functions at many points.

mod common;
use common::*;
use num_bigint::BigInt;
use num_rational::BigRational;
use proptest::prelude::*;
use shadecut_runtime::{Box3, Interval, ival, point};

fn cfg() -> ProptestConfig {
    ProptestConfig { cases: 10000, ..ProptestConfig::default() }
}

fn check_libm1(iop: fn(Interval) -> Interval, pop: fn(f32) -> f32, f: fn(f64) -> f64, a: Interval, us: &[f64]) -> Result<Interval, TestCaseError> {
    let r = iop(a);
    well_formed(r)?;
    for x in pts(a, us) {
        let v = pop(x);
        prop_assert!(covers(r, v), "op({a:?}) = {r:?} misses point op({x:e}) = {v:e}");
        let e = f(x as f64);
        if !e.is_nan() {
            prop_assert!(f64_in(r, e), "op({a:?}) = {r:?} too close to/misses the f64 value {e:e} at {x:e}");
        }
    }
    Ok(r)
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn exp_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::exp, point::exp, f64::exp, a, &us)?; }
    #[test]
    fn log_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::log, point::log, f64::ln, a, &us)?; }
    #[test]
    fn sin_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::sin, point::sin, f64::sin, a, &us)?; }
    #[test]
    fn cos_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::cos, point::cos, f64::cos, a, &us)?; }
    #[test]
    fn tan_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::tan, point::tan, f64::tan, a, &us)?; }
    #[test]
    fn asin_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::asin, point::asin, f64::asin, a, &us)?; }
    #[test]
    fn acos_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::acos, point::acos, f64::acos, a, &us)?; }
    #[test]
    fn atan_sound(a in mixed_interval(), us in fracs()) { check_libm1(ival::atan, point::atan, f64::atan, a, &us)?; }

    #[test]
    fn trig_small_intervals(c in -100.0f32..100.0, w in 0.0f32..7.0, us in fracs()) {
        let a = Interval { lo: c, hi: c + w, nan: false };
        let s = check_libm1(ival::sin, point::sin, f64::sin, a, &us)?;
        let k = check_libm1(ival::cos, point::cos, f64::cos, a, &us)?;
        check_libm1(ival::tan, point::tan, f64::tan, a, &us)?;
        prop_assert!(s.lo >= -1.0 && s.hi <= 1.0 && k.lo >= -1.0 && k.hi <= 1.0);
        // dense scan for the extrema
        for i in 0..=200 {
            let x = (c as f64 + w as f64 * i as f64 / 200.0) as f32;
            if a.contains(x) {
                prop_assert!(covers(s, point::sin(x)) && covers(k, point::cos(x)));
            }
        }
    }

    #[test]
    fn atan2_sound(y in mixed_interval(), x in mixed_interval(), us in fracs()) {
        let r = ival::atan2(y, x);
        well_formed(r)?;
        for py in pts(y, &us) {
            for px in pts(x, &us) {
                let v = point::atan2(py, px);
                prop_assert!(covers(r, v), "atan2({y:?}, {x:?}) = {r:?} misses atan2({py:e}, {px:e}) = {v:e}");
                let e = (py as f64).atan2(px as f64);
                prop_assert!(f64_in(r, e), "atan2 {r:?} vs f64 {e:e} at ({py:e}, {px:e})");
            }
        }
    }

    #[test]
    fn pow_sound(x in mixed_interval(), y in prop_oneof![mixed_interval(), (-12i32..12).prop_map(|n| Interval::point(n as f32)), (-2.0f32..2.0).prop_map(Interval::point)], us in fracs()) {
        let r = ival::pow(x, y);
        well_formed(r)?;
        for px in pts(x, &us) {
            for py in pts(y, &us) {
                let v = point::pow(px, py);
                prop_assert!(covers(r, v), "pow({x:?}, {y:?}) = {r:?} misses pow({px:e}, {py:e}) = {v:e}");
                let e = (px as f64).powf(py as f64);
                if !e.is_nan() && !(y.is_point() && py == py.trunc()) {
                    prop_assert!(f64_in(r, e), "pow {r:?} vs f64 {e:e} at ({px:e}, {py:e})");
                }
            }
        }
    }

    #[test]
    fn pow_sound_zero_edged_bases(a in any_f32(), kind in 0u8..4, y in prop_oneof![mixed_interval(), (-9i32..9).prop_map(|n| Interval::point(n as f32))], us in fracs()) {
        let a = a.abs();
        let x = match kind { 0 => Interval::new(-0.0, a), 1 => Interval::new(0.0, a), 2 => Interval::new(-a, -0.0), _ => Interval::new(-a, a) };
        let r = ival::pow(x, y);
        well_formed(r)?;
        for px in pts(x, &us) {
            for py in pts(y, &us) {
                let v = point::pow(px, py);
                prop_assert!(covers(r, v), "pow({x:?}, {y:?}) = {r:?} misses pow({px:e}, {py:e}) = {v:e}");
            }
        }
    }

    #[test]
    fn pow_int_exact(x in mixed_interval(), n in -6i32..=6, us in fracs()) {
        // exact rational powers for integer exponents
        let r = ival::pow(x, Interval::point(n as f32));
        well_formed(r)?;
        for px in pts(x, &us).into_iter().filter(|v| v.is_finite()) {
            if n < 0 && px == 0.0 { continue; }
            let b = rat(px);
            let mut e = BigRational::from_integer(BigInt::from(1));
            for _ in 0..n.unsigned_abs() { e = &e * &b; }
            if n < 0 { e = e.recip(); }
            prop_assert!(rat_in(r, &e), "pow({x:?}, {n}) = {r:?} misses the exact power of {px:e}");
        }
    }

    #[test]
    fn smoothstep_sound(e0 in mixed_interval(), e1 in mixed_interval(), x in mixed_interval(), us in fracs()) {
        let r = ival::smoothstep(e0, e1, x);
        well_formed(r)?;
        prop_assert!(!r.nan && r.lo >= 0.0 && r.hi <= 1.0);
        let u3: Vec<f64> = us.iter().take(3).copied().collect();
        for a in pts(e0, &u3) { for b in pts(e1, &u3) { for v in pts(x, &u3) {
            let p = point::smoothstep(a, b, v);
            prop_assert!(covers(r, p), "smoothstep({e0:?},{e1:?},{x:?}) = {r:?} misses {p:e} at ({a:e},{b:e},{v:e})");
        }}}
    }

    #[test]
    fn smoothstep_point_edges(x in small_interval(), us in fracs()) {
        let (e0, e1) = (Interval::point(-1.0), Interval::point(2.5));
        let r = ival::smoothstep(e0, e1, x);
        for v in pts(x, &us) {
            prop_assert!(covers(r, point::smoothstep(-1.0, 2.5, v)));
        }
        // tight for point edges: width close to the true variation
        let a = point::smoothstep(-1.0, 2.5, x.lo) as f64;
        let b = point::smoothstep(-1.0, 2.5, x.hi) as f64;
        prop_assert!((r.hi as f64 - r.lo as f64) <= (b - a).abs() + 1e-6);
    }

    #[test]
    fn length_sound(b in box3(), us in fracs()) {
        let r = ival::length(b);
        well_formed(r)?;
        prop_assert!(r.lo >= 0.0);
        for p in box_pts(b, &us) {
            let v = point::length(p);
            prop_assert!(covers(r, v), "length({b:?}) = {r:?} misses {v:e} at {p:?}");
        }
    }

    #[test]
    fn dot_sound(a in box3(), b in small_box3(), us in fracs()) {
        let r = ival::dot(a, b);
        well_formed(r)?;
        let pa = box_pts(a, &us);
        let pb = box_pts(b, &us);
        for (i, p) in pa.iter().enumerate().step_by(3) {
            let q = pb[i % pb.len()];
            let v = point::add(point::add(point::mul(p[0], q[0]), point::mul(p[1], q[1])), point::mul(p[2], q[2]));
            prop_assert!(covers(r, v));
        }
    }

    #[test]
    fn normalize_sound(b in prop_oneof![box3(), small_box3()], us in fracs()) {
        let r = ival::normalize(b);
        for c in r { well_formed(c)?; prop_assert!(c.lo >= -1.0 && c.hi <= 1.0); }
        for p in box_pts(b, &us) {
            let v = point::normalize(p);
            for k in 0..3 {
                prop_assert!(covers(r[k], v[k]), "normalize({b:?})[{k}] = {:?} misses {:e} at {p:?}", r[k], v[k]);
            }
        }
    }
}

/// The exact real normalize of a small integer vector, checked with rationals: the squared
/// component is `x² / (x²+y²+z²)` and must lie between the squared bounds (with signs).
#[test]
fn normalize_exact_rational() {
    let mut state = 12345u32;
    let mut next = || { state ^= state << 13; state ^= state >> 17; state ^= state << 5; (state % 41) as i32 - 20 };
    for _ in 0..3000 {
        let v = [next() as f32, next() as f32, next() as f32];
        let b: Box3 = v.map(Interval::point);
        let r = ival::normalize(b);
        let n2: i64 = v.iter().map(|&x| (x as i64) * (x as i64)).sum();
        for k in 0..3 {
            let x = v[k] as i64;
            if n2 == 0 { assert!(r[k].contains(0.0)); continue; }
            let e2 = BigRational::new(BigInt::from(x * x), BigInt::from(n2));
            let (lo, hi) = (r[k].lo, r[k].hi);
            if x > 0 {
                assert!(lo <= 0.0 || rat(lo) * rat(lo) <= e2, "{v:?} {r:?}");
                assert!(e2 <= rat(hi) * rat(hi), "{v:?} {r:?}");
            } else if x < 0 {
                assert!(hi >= 0.0 || rat(hi) * rat(hi) <= e2, "{v:?} {r:?}");
                assert!(e2 <= rat(lo) * rat(lo), "{v:?} {r:?}");
            } else {
                assert!(r[k].contains(0.0));
            }
        }
    }
}
