//! The interval type and the rounding helpers every bounding operation is built on.
//!
//! No function here (or anywhere in this crate) changes the floating-point control
//! register: directed rounding is emulated. Addition uses TwoSum's exact error term to
//! decide whether the round-to-nearest sum must be stepped one ulp outward; products,
//! quotients and square roots are computed in f64 and converted outward to f32
//! ([`down_f64`], [`up_f64`]); libm results get an extra widening of two f64 ulps
//! ([`libm_lo`], [`libm_hi`]).

/// A closed interval `[lo, hi]` over the extended reals plus a flag `nan` meaning "the point
/// value may be NaN".
///
/// * `[lo, hi]` encloses every **non-NaN** value the point computation can produce; it never
///   contains a NaN bound and always has `lo <= hi`. `lo` may be `-inf`, `hi` may be `+inf`, and
///   `[inf, inf]` is a legal interval (the point value is `inf`).
/// * 0 inside `[lo, hi]` means that both `+0` and `-0` are possible.
/// * When every point value is NaN (for example `sqrt([-4, -1])`) the interval is
///   [`Interval::NAN_ONLY`]: `nan = true` with the placeholder range `[0, 0]`. The placeholder is
///   never a value anyone sees; it only keeps the invariants (and it is sound: the range part
///   then encloses an empty set).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f32,
    pub hi: f32,
    pub nan: bool,
}

/// A box: one interval per component of a vector.
pub type Box3 = [Interval; 3];

impl Interval {
    /// Every extended real, no NaN.
    pub const ENTIRE: Interval = Interval { lo: f32::NEG_INFINITY, hi: f32::INFINITY, nan: false };
    /// Every extended real, and NaN too: the "know nothing" value.
    pub const ANY: Interval = Interval { lo: f32::NEG_INFINITY, hi: f32::INFINITY, nan: true };
    /// Only NaN is possible (placeholder range `[0, 0]`).
    pub const NAN_ONLY: Interval = Interval { lo: 0.0, hi: 0.0, nan: true };
    /// `[0, 0]`.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0, nan: false };
    /// `[1, 1]`.
    pub const ONE: Interval = Interval { lo: 1.0, hi: 1.0, nan: false };
    /// `[0, 1]`.
    pub const UNIT: Interval = Interval { lo: 0.0, hi: 1.0, nan: false };

    /// The degenerate interval holding exactly `x`. A NaN `x` gives [`Interval::NAN_ONLY`].
    /// `point(-0.0)` is `[-0, -0]`, which (like every interval holding 0) stands for both zeros.
    #[inline]
    pub fn point(x: f32) -> Interval {
        if x.is_nan() { Interval::NAN_ONLY } else { Interval { lo: x, hi: x, nan: false } }
    }

    /// `[lo, hi]` with `nan = false`. Panics in debug builds unless `lo <= hi` (so NaN bounds
    /// panic too); in release builds bad bounds give the sound fallback [`Interval::ANY`].
    #[inline]
    pub fn new(lo: f32, hi: f32) -> Interval {
        debug_assert!(lo <= hi, "Interval::new({lo}, {hi}): need lo <= hi and no NaN");
        Interval::try_new(lo, hi).unwrap_or(Interval::ANY)
    }

    /// `Some([lo, hi])` if `lo <= hi` (no NaN), else `None`.
    #[inline]
    pub fn try_new(lo: f32, hi: f32) -> Option<Interval> {
        if lo <= hi { Some(Interval { lo, hi, nan: false }) } else { None }
    }

    /// The same range with the NaN flag set to `nan`.
    #[inline]
    pub fn with_nan(self, nan: bool) -> Interval {
        Interval { nan, ..self }
    }

    /// The phi union: the smallest interval holding both (NaN possible if it is for either).
    #[inline]
    pub fn hull(self, other: Interval) -> Interval {
        Interval {
            lo: if other.lo < self.lo { other.lo } else { self.lo },
            hi: if other.hi > self.hi { other.hi } else { self.hi },
            nan: self.nan || other.nan,
        }
    }

    /// Is `x` a possible value? A NaN `x` is contained iff the NaN flag is set; otherwise
    /// the test is a float comparison (so `-0` and `+0` are both in `[0, 1]`).
    #[inline]
    pub fn contains(self, x: f32) -> bool {
        if x.is_nan() { self.nan } else { self.lo <= x && x <= self.hi }
    }

    /// `hi - lo` rounded up (0 for a degenerate interval, also `[inf, inf]`).
    #[inline]
    pub fn width(self) -> f32 {
        if self.lo == self.hi { 0.0 } else { up_f64(self.hi as f64 - self.lo as f64) }
    }

    /// Is this a single value (and not possibly NaN)?
    #[inline]
    pub fn is_point(self) -> bool {
        self.lo == self.hi && !self.nan
    }

    /// Does the range (ignoring the NaN flag) contain 0 (and so both zeros)?
    #[inline]
    pub fn has_zero(self) -> bool {
        self.lo <= 0.0 && 0.0 <= self.hi
    }

    /// Are both bounds finite?
    #[inline]
    pub fn is_finite(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// Midpoint in f64 (finite intervals only give a meaningful value).
    #[inline]
    pub fn mid_f64(self) -> f64 {
        0.5 * (self.lo as f64) + 0.5 * (self.hi as f64)
    }

    /// Intersection of two enclosures of the same quantity. Both are sound, so the result is
    /// sound; if the ranges are disjoint (which only happens when every point value is NaN),
    /// the result is NaN-only.
    #[inline]
    pub fn intersect(self, other: Interval) -> Interval {
        let lo = if other.lo > self.lo { other.lo } else { self.lo };
        let hi = if other.hi < self.hi { other.hi } else { self.hi };
        let nan = self.nan && other.nan;
        if lo <= hi { Interval { lo, hi, nan } } else { Interval::NAN_ONLY }
    }
}

/// The largest f32 `<=` `x` ("convert outward" for a lower bound). NaN gives `-inf`.
#[inline]
pub fn down_f64(x: f64) -> f32 {
    if x.is_nan() {
        return f32::NEG_INFINITY;
    }
    let r = x as f32;
    if (r as f64) > x { r.next_down() } else { r }
}

/// The smallest f32 `>=` `x` ("convert outward" for an upper bound). NaN gives `+inf`.
#[inline]
pub fn up_f64(x: f64) -> f32 {
    if x.is_nan() {
        return f32::INFINITY;
    }
    let r = x as f32;
    if (r as f64) < x { r.next_up() } else { r }
}

/// Knuth's TwoSum: `s = fl(a + b)` and `e` with `a + b = s + e` exactly (when no overflow
/// happens; on overflow `e` is NaN or infinite).
#[inline]
pub fn two_sum(a: f32, b: f32) -> (f32, f32) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

/// Lower bound of the exact sum `a + b` (neither NaN, not `inf + -inf`).
#[inline]
pub(crate) fn add_down(a: f32, b: f32) -> f32 {
    let s = a + b;
    if a.is_infinite() || b.is_infinite() {
        return s; // exact
    }
    let (_, e) = two_sum(a, b);
    // e < 0: the rounded sum is above the exact one. A non-finite e (overflow) also steps.
    if e >= 0.0 { s } else { s.next_down() }
}

/// Upper bound of the exact sum `a + b`.
#[inline]
pub(crate) fn add_up(a: f32, b: f32) -> f32 {
    let s = a + b;
    if a.is_infinite() || b.is_infinite() {
        return s;
    }
    let (_, e) = two_sum(a, b);
    if e <= 0.0 { s } else { s.next_up() }
}

/// Two f64 ulps below `x`: an enclosure of the exact value of a libm result
/// (glibc's double functions are documented and measured to be within 1 ulp; we take 2).
#[inline]
pub(crate) fn widen_down(x: f64) -> f64 {
    if x == f64::NEG_INFINITY { x } else { x.next_down().next_down() }
}

/// Two f64 ulps above `x`.
#[inline]
pub(crate) fn widen_up(x: f64) -> f64 {
    if x == f64::INFINITY { x } else { x.next_up().next_up() }
}

/// f32 lower bound of the exact value that the libm result `x` approximates.
#[inline]
pub fn libm_lo(x: f64) -> f32 {
    down_f64(widen_down(x))
}

/// f32 upper bound of the exact value that the libm result `x` approximates.
#[inline]
pub fn libm_hi(x: f64) -> f32 {
    up_f64(widen_up(x))
}

/// Relative widening of an f64 value known to be within relative error `eps` of an exact
/// value: returns bounds (in f64) of the exact value.
#[inline]
pub(crate) fn rel_down(x: f64, eps: f64) -> f64 {
    if x.is_infinite() {
        return if x > 0.0 { f64::MAX } else { x };
    }
    let d = x.abs() * eps + f64::from_bits(1); // + tiniest, covers underflow
    (x - d).next_down()
}

#[inline]
pub(crate) fn rel_up(x: f64, eps: f64) -> f64 {
    if x.is_infinite() {
        return if x < 0.0 { -f64::MAX } else { x };
    }
    let d = x.abs() * eps + f64::from_bits(1);
    (x + d).next_up()
}

/// Build an interval from possibly-unordered f64 bounds that are already outward; NaN is
/// treated as "unbounded" on that side.
#[inline]
pub(crate) fn from_f64_bounds(lo: f64, hi: f64, nan: bool) -> Interval {
    let lo = down_f64(lo);
    let hi = up_f64(hi);
    if lo <= hi { Interval { lo, hi, nan } } else { Interval { lo: hi, hi: lo, nan } }
}

/// `a * b - p` exactly, for `p = fl(a * b)` finite with `|p| >= 1e-270`: what `a.mul_add(b,
/// -p)` gives, without its library call (there is no fma instruction in a baseline x86-64
/// build). Dekker's product splits each factor into 26-bit halves whose products are exact;
/// with `|p| >= 1e-270` even the low halves' product is a normal number, so nothing
/// underflows. Factors or products near overflow take the fma.
#[inline]
pub(crate) fn product_error(a: f64, b: f64, p: f64) -> f64 {
    const SPLIT_MAX: f64 = 1e290; // 134217729 * a and the half products stay finite
    if cfg!(target_feature = "fma") || a.abs() > SPLIT_MAX || b.abs() > SPLIT_MAX || p.abs() > SPLIT_MAX {
        return a.mul_add(b, -p);
    }
    let split = |x: f64| {
        let c = 134_217_729.0 * x; // 2^27 + 1
        let hi = c - (c - x);
        (hi, x - hi)
    };
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (((ah * bh - p) + ah * bl) + al * bh) + al * bl
}

/// Is the integer-valued `n` odd? (`n.rem_euclid(2.0) != 0.0` without fmod's library call;
/// doubles of magnitude 2^53 and beyond are all even.)
#[inline]
pub(crate) fn is_odd_integer(n: f64) -> bool {
    n.abs() < 9_007_199_254_740_992.0 && (n as i64) & 1 != 0
}

#[cfg(test)]
mod tests {
    use super::{is_odd_integer, product_error};

    /// SplitMix64, for reproducible doubles.
    fn next(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    #[test]
    fn the_product_error_is_the_fma_residual() {
        let mut state = 7;
        let mut checked = 0;
        for k in 0..200_000 {
            // Random bits over the whole range, every fourth pair f32 values (as pow's are).
            let (a, b) = if k % 4 == 0 {
                (f32::from_bits(next(&mut state) as u32).abs() as f64, f32::from_bits(next(&mut state) as u32).abs() as f64)
            } else {
                (f64::from_bits(next(&mut state) >> 1), f64::from_bits(next(&mut state) >> 1))
            };
            let p = a * b;
            if !p.is_finite() || p < 1e-270 || a.is_nan() || b.is_nan() {
                continue;
            }
            let (got, want) = (product_error(a, b, p), a.mul_add(b, -p));
            assert!(got.to_bits() == want.to_bits() || (got == 0.0 && want == 0.0), "{a:e} * {b:e}: {got:e}, fma {want:e}");
            checked += 1;
        }
        assert!(checked > 50_000, "only {checked} pairs in range");
    }

    #[test]
    fn odd_integers_are_those_rem_euclid_finds() {
        for n in [0.0, -0.0, 1.0, -1.0, 2.0, -3.0, 16_777_215.0, 16_777_216.0, 9_007_199_254_740_991.0, 9_007_199_254_740_992.0, -9_007_199_254_740_991.0, 1e300, f64::MAX] {
            assert_eq!(is_odd_integer(n), n.rem_euclid(2.0) != 0.0, "{n}");
        }
    }
}
