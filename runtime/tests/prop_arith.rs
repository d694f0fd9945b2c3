//! Property tests of the basic interval operations against exact rational arithmetic and
//! against the point functions evaluated at many points of the inputs.

mod common;
use common::*;
use proptest::prelude::*;
use shadecut_runtime::{Interval, Tri, ival, point};

fn cfg() -> ProptestConfig {
    ProptestConfig { cases: 3000, ..ProptestConfig::default() }
}

type P2 = fn(f32, f32) -> f32;
type I2 = fn(Interval, Interval) -> Interval;

/// (b) and (c) for a binary op.
fn check2(iop: I2, pop: P2, a: Interval, b: Interval, us: &[f64]) -> Result<Interval, TestCaseError> {
    let r = iop(a, b);
    well_formed(r)?;
    for x in pts(a, us) {
        for y in pts(b, &us.iter().rev().copied().collect::<Vec<_>>()) {
            let v = pop(x, y);
            prop_assert!(covers(r, v), "op({a:?}, {b:?}) = {r:?} misses point op({x:e}, {y:e}) = {v:e}");
        }
    }
    Ok(r)
}

fn check1(iop: fn(Interval) -> Interval, pop: fn(f32) -> f32, a: Interval, us: &[f64]) -> Result<Interval, TestCaseError> {
    let r = iop(a);
    well_formed(r)?;
    for x in pts(a, us) {
        let v = pop(x);
        prop_assert!(covers(r, v), "op({a:?}) = {r:?} misses point op({x:e}) = {v:e}");
    }
    Ok(r)
}

/// (a): exact rational results for finite inputs.
fn check_exact2(r: Interval, a: Interval, b: Interval, us: &[f64], f: impl Fn(&num_rational::BigRational, &num_rational::BigRational) -> Option<num_rational::BigRational>) -> Result<(), TestCaseError> {
    for x in pts(a, us).into_iter().filter(|x| x.is_finite()) {
        for y in pts(b, us).into_iter().filter(|y| y.is_finite()) {
            if let Some(e) = f(&rat(x), &rat(y)) {
                prop_assert!(rat_in(r, &e), "{r:?} misses the exact value for ({x:e}, {y:e})");
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn add_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let r = check2(ival::add, point::add, a, b, &us)?;
        check_exact2(r, a, b, &us, |x, y| Some(x + y))?;
    }

    #[test]
    fn sub_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let r = check2(ival::sub, point::sub, a, b, &us)?;
        check_exact2(r, a, b, &us, |x, y| Some(x - y))?;
    }

    #[test]
    fn mul_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let r = check2(ival::mul, point::mul, a, b, &us)?;
        check_exact2(r, a, b, &us, |x, y| Some(x * y))?;
    }

    #[test]
    fn div_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let r = check2(ival::div, point::div, a, b, &us)?;
        check_exact2(r, a, b, &us, |x, y| if *y == zero_rat() { None } else { Some(x / y) })?;
    }

    #[test]
    fn add_tight_on_finite(a in -1e6f32..1e6, b in -1e-3f32..1e-3) {
        // TwoSum only steps when the rounded sum is inexact: the result is the tightest f32 interval.
        let r = ival::add(Interval::point(a), Interval::point(b));
        let e = rat(a) + rat(b);
        prop_assert!(rat_in(r, &e));
        prop_assert!(r.lo == r.hi || (r.lo.next_up() == r.hi && rat(r.lo) < e && e < rat(r.hi)));
    }

    #[test]
    fn sqrt_sound(a in mixed_interval(), us in fracs()) {
        let r = check1(ival::sqrt, point::sqrt, a, &us)?;
        for x in pts(a, &us).into_iter().filter(|x| x.is_finite() && *x >= 0.0) {
            let e = rat(x);
            // lo <= sqrt(x) <= hi  <=>  lo <= 0 or lo² <= x, and x <= hi²
            prop_assert!(r.lo <= 0.0 || rat(r.lo) * rat(r.lo) <= e, "{r:?} lo too high for sqrt({x:e})");
            prop_assert!(r.hi == f32::INFINITY || e <= rat(r.hi) * rat(r.hi), "{r:?} hi too low for sqrt({x:e})");
        }
    }

    #[test]
    fn sq_sound(a in mixed_interval(), us in fracs()) {
        let r = check1(ival::sq, point::sq, a, &us)?;
        prop_assert!(r.lo >= 0.0);
        for x in pts(a, &us).into_iter().filter(|x| x.is_finite()) {
            prop_assert!(rat_in(r, &(rat(x) * rat(x))));
        }
    }

    #[test]
    fn unary_exact_ops_sound(a in mixed_interval(), us in fracs()) {
        check1(ival::neg, point::neg, a, &us)?;
        check1(ival::abs, point::abs, a, &us)?;
        check1(ival::floor, point::floor, a, &us)?;
        check1(ival::ceil, point::ceil, a, &us)?;
        let s = check1(ival::sign, point::sign, a, &us)?;
        prop_assert!(!s.nan);
    }

    #[test]
    fn min_max_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        check2(ival::min, point::min, a, b, &us)?;
        check2(ival::max, point::max, a, b, &us)?;
    }

    #[test]
    fn step_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let r = check2(ival::step, point::step, a, b, &us)?;
        prop_assert!(!r.nan);
    }

    #[test]
    fn modulo_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        check2(ival::modulo, point::modulo, a, b, &us)?;
    }

    #[test]
    fn modulo_sound_moderate(a in -100.0f32..100.0, w in 0.0f32..10.0, b in 0.1f32..5.0, neg in any::<bool>(), us in fracs()) {
        let a = Interval { lo: a, hi: a + w, nan: false };
        let b = if neg { Interval::point(-b) } else { Interval::point(b) };
        let r = check2(ival::modulo, point::modulo, a, b, &us)?;
        // the tight range: within [-δ, b + δ] (or mirrored), so at most |b| + tiny wide
        prop_assert!((r.hi as f64 - r.lo as f64) <= (b.lo.abs() as f64) * 1.001 + 1e-4, "{r:?}");
        // exact real mod
        for x in pts(a, &us).into_iter() {
            let (xr, br) = (rat(x), rat(b.lo));
            let q = (&xr / &br).floor();
            prop_assert!(rat_in(r, &(&xr - &br * q)));
        }
    }

    #[test]
    fn comparisons_sound(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let ops: [(fn(Interval, Interval) -> Tri, fn(f32, f32) -> bool); 6] = [
            (ival::lt, point::lt), (ival::le, point::le), (ival::gt, point::gt),
            (ival::ge, point::ge), (ival::eq, point::eq), (ival::ne, point::ne),
        ];
        for (iop, pop) in ops {
            let t = iop(a, b);
            for x in pts(a, &us) {
                for y in pts(b, &us) {
                    let v = pop(x, y);
                    prop_assert!(t == Tri::Both || t == Tri::from_bool(v), "{t:?} for {a:?} vs {b:?} but point ({x:e}, {y:e}) gives {v}");
                }
            }
        }
    }

    #[test]
    fn hull_and_tri(a in mixed_interval(), b in mixed_interval(), us in fracs()) {
        let h = a.hull(b);
        well_formed(h)?;
        for x in pts(a, &us).into_iter().chain(pts(b, &us)) {
            prop_assert!(h.contains(x));
        }
    }
}

#[test]
fn tri_tables() {
    use Tri::*;
    let all = [False, True, Both];
    let set = |t: Tri| match t { False => vec![false], True => vec![true], Both => vec![false, true] };
    for a in all {
        let mut n: Vec<bool> = set(a).iter().map(|b| !b).collect();
        n.sort();
        assert_eq!(set(a.not()), n);
        for b in all {
            for (op, f) in [(Tri::and as fn(Tri, Tri) -> Tri, (|x, y| x && y) as fn(bool, bool) -> bool), (Tri::or, |x, y| x || y)] {
                let mut outs = vec![];
                for x in set(a) { for y in set(b) { outs.push(f(x, y)); } }
                outs.sort(); outs.dedup();
                assert_eq!(set(op(a, b)), outs, "{a:?} {b:?}");
            }
            let mut u = set(a); u.extend(set(b)); u.sort(); u.dedup();
            assert_eq!(set(a.union(b)), u);
        }
    }
    assert_eq!(Tri::from_bool(true), True);
    assert_eq!(Tri::from_bool(false), False);
}
