//! Shared strategies and checks for the runtime's property tests.
#![allow(dead_code)]

use num_bigint::BigInt;
use num_rational::BigRational;
use proptest::prelude::*;
use shadecut_runtime::{Box3, Interval};

/// f32 values mixing ordinary numbers, zeros, subnormals, huge values and infinities.
pub fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -10.0f32..10.0,
        2 => (-1000i32..1000).prop_map(|i| i as f32 * 0.5),
        2 => Just(0.0f32),
        1 => Just(-0.0f32),
        1 => (1u32..0x0080_0000, any::<bool>()).prop_map(|(b, s)| { let v = f32::from_bits(b); if s { -v } else { v } }),
        1 => (1e30f32..f32::MAX, any::<bool>()).prop_map(|(v, s)| if s { -v } else { v }),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
        1 => Just(1.0f32),
        1 => Just(-1.0f32),
        2 => any::<u32>().prop_filter_map("nan", |b| { let v = f32::from_bits(b); if v.is_nan() { None } else { Some(v) } }),
    ]
}

/// Intervals from two such values (sorted), often degenerate, sometimes possibly-NaN.
pub fn any_interval() -> impl Strategy<Value = Interval> {
    (any_f32(), any_f32(), 0u8..10, 0u8..12).prop_map(|(a, b, deg, nan)| {
        let (lo, hi) = if deg == 0 { (a, a) } else if a <= b { (a, b) } else { (b, a) };
        Interval { lo, hi, nan: nan == 0 }
    })
}

/// Narrow finite intervals around moderate values (where tightness and structure matter).
pub fn small_interval() -> impl Strategy<Value = Interval> {
    (-20.0f32..20.0, 0.0f32..2.0, 0u8..5).prop_map(|(c, w, deg)| {
        if deg == 0 { Interval::point(c) } else { Interval { lo: c, hi: c + w, nan: false } }
    })
}

pub fn mixed_interval() -> impl Strategy<Value = Interval> {
    prop_oneof![any_interval(), small_interval()]
}

pub fn fracs() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(0.0f64..1.0, 6)
}

/// Points inside `x` to test: endpoints, their neighbours, both zeros, interior values
/// (linear and log-scaled), and NaN when the flag is set.
pub fn pts(x: Interval, us: &[f64]) -> Vec<f32> {
    let mut v = vec![x.lo, x.hi];
    if x.lo < x.hi {
        v.push(x.lo.next_up());
        v.push(x.hi.next_down());
    }
    if x.has_zero() {
        v.push(0.0);
        v.push(-0.0);
    }
    for &u in us {
        let (l, h) = ((x.lo as f64).max(-f32::MAX as f64), (x.hi as f64).min(f32::MAX as f64));
        v.push((l + u * (h - l)) as f32);
        let m = 10f64.powf(u * 80.0 - 44.0) as f32;
        v.push(m);
        v.push(-m);
        v.push((u * 8.0 - 4.0) as f32);
    }
    let mut v: Vec<f32> = v.into_iter().filter(|&p| x.contains(p)).collect();
    if x.nan {
        v.push(f32::NAN);
    }
    v
}

/// Bounds are not NaN and ordered.
pub fn well_formed(r: Interval) -> Result<(), TestCaseError> {
    prop_assert!(!r.lo.is_nan() && !r.hi.is_nan(), "NaN bound in {r:?}");
    prop_assert!(r.lo <= r.hi, "lo > hi in {r:?}");
    Ok(())
}

/// The point value is inside the interval (or NaN with the flag).
pub fn covers(r: Interval, y: f32) -> bool {
    if y.is_nan() { r.nan } else { r.lo <= y && y <= r.hi }
}

pub fn rat(x: f32) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

pub fn rat_f64(x: f64) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

/// Is the exact rational `v` inside the extended interval bounds?
pub fn rat_in(r: Interval, v: &BigRational) -> bool {
    let lo_ok = r.lo == f32::NEG_INFINITY || (r.lo.is_finite() && rat(r.lo) <= *v);
    let hi_ok = r.hi == f32::INFINITY || (r.hi.is_finite() && *v <= rat(r.hi));
    lo_ok && hi_ok
}

pub fn zero_rat() -> BigRational {
    BigRational::from_integer(BigInt::from(0))
}

/// Is the (assumed within one f64 ulp of exact) value `v` consistent with the bounds?
/// Checks that the exact value, somewhere in `[v - 1ulp, v + 1ulp]`, can be in `[lo, hi]`
/// only if the whole one-ulp neighbourhood is: `lo <= v.next_down()` and `hi >= v.next_up()`
/// unless the bound is an exact special value equal to `v`.
pub fn f64_in(r: Interval, v: f64) -> bool {
    if v.is_nan() {
        return r.nan;
    }
    let lo_ok = (r.lo as f64) <= v.next_down() || (r.lo as f64) == v && exact_special(v);
    let hi_ok = (r.hi as f64) >= v.next_up() || (r.hi as f64) == v && exact_special(v);
    lo_ok && hi_ok
}

fn exact_special(v: f64) -> bool {
    v == 0.0 || v == 1.0 || v == -1.0 || v.is_infinite()
}

pub fn box3() -> impl Strategy<Value = Box3> {
    [mixed_interval(), mixed_interval(), mixed_interval()]
}

pub fn small_box3() -> impl Strategy<Value = Box3> {
    [small_interval(), small_interval(), small_interval()]
}

/// Points of a box: the corners (with zero signs) and random interior points.
pub fn box_pts(b: Box3, us: &[f64]) -> Vec<[f32; 3]> {
    let px = pts(b[0], us);
    let py = pts(b[1], &us.iter().map(|u| (u * 7.3).fract()).collect::<Vec<_>>());
    let pz = pts(b[2], &us.iter().map(|u| (u * 3.7).fract()).collect::<Vec<_>>());
    let mut v = Vec::new();
    for (i, &x) in px.iter().enumerate() {
        for (j, &y) in py.iter().enumerate() {
            for (k, &z) in pz.iter().enumerate() {
                // corners (first few of each) fully, the rest sparsely
                if (i < 6 && j < 6 && k < 6) || (i + j + k) % 7 == 0 {
                    v.push([x, y, z]);
                }
            }
        }
    }
    v
}

/// A small xorshift generator for the sampling tests (not proptest-driven).
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}
