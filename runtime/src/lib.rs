//! # shadecut-runtime
//!
//! The numeric runtime that shadecut's compiled shaders call: the point semantics of every
//! built-in ([`point`]), their interval ("bounding") versions ([`ival`]), gradient noise
//! ([`noise`]) and min/max-mip-mapped textures ([`texture`]).
//!
//! ## The soundness contract
//! For every built-in `f` and input intervals `X₁..Xₙ`, `ival::f(X₁..Xₙ)` returns an
//! [`Interval`] `R` such that for all f32 inputs `xᵢ ∈ Xᵢ` (where an interval holding 0 holds
//! both `+0` and `-0`, and an input interval with `nan = true` may also be NaN):
//! * if `point::f(x₁..xₙ)` is not NaN, it lies in `[R.lo, R.hi]`, and so does the exact real
//!   value of `f` at the `xᵢ` (when it is defined);
//! * if it is NaN, `R.nan` is set.
//!
//! `R.lo <= R.hi` always, bounds are never NaN, and may be infinite. When every point value is
//! NaN the result is [`Interval::NAN_ONLY`] (`nan = true`, placeholder range `[0, 0]`).
//! `point(NaN)` is `NAN_ONLY` too.
//!
//! ## Why the bounds hold (proof sketch)
//! 1. **Rounding without MXCSR.** Sums use TwoSum: `s = fl(a+b)` and its exact error `e`; the
//!    lower bound steps one ulp down iff `e < 0` (mirror for the upper). Products of two f32
//!    values are exact in f64; quotients and square roots in f64 are correctly rounded, and
//!    since 53 >= 2·24 + 2 the f64 result equals an f32 value only if the exact result does;
//!    so converting outward (`down_f64`/`up_f64`) bounds the exact value. f64-then-convert is
//!    never used for sums (double rounding). Length, normalize and integer powers compute
//!    in round-to-nearest f64 with a proven relative error bound, widened to a window that
//!    holds the exact value; where no f32 value lies in the window, its ends' outward f32
//!    roundings are the exact value's (the tightest bounds). Otherwise they take the exact
//!    path: f64 error-free transformations (TwoSum, fma residuals) for directed rounding.
//! 2. **Libm.** glibc's double `exp log sin cos tan asin acos atan atan2 pow` are within 1 ulp;
//!    we widen each f64 result by 2 ulps before converting outward, except for IEEE special
//!    values that are exact (`exp(0) = 1`, `log(1) = 0`, `pow(x, 0) = 1`, ...). Monotone
//!    functions are bounded at the endpoints; `sin`/`cos` add ±1 when an extremum may lie
//!    inside (decided conservatively), `tan` is entire when a pole may lie inside, `atan2`
//!    is `[-π, π]` across the cut and bounded at corners elsewhere.
//! 3. **From exact to point values (the key lemma).** Let `v` be the exact real value and
//!    `[lo, hi]` an f32 enclosure of it. The point functions compute some f64 `p` with
//!    `|p - v| <= 2^-50 |v|` (one libm call or a few f64 operations on exact f32 inputs)
//!    and return `fl32(p)`. Rounding to nearest is monotone and fixes f32 values, and the
//!    f32 neighbours of `lo` are at relative distance >= 2^-24 ≫ 2^-50; hence if `p` falls
//!    just outside `[lo, hi]` it still rounds to `lo` (or `hi`), and otherwise
//!    `lo = fl32(lo) <= fl32(p) <= fl32(hi) = hi`. (Overflow: an exact value above
//!    `f32::MAX` gives `hi = inf`.) So an outward-rounded f32 enclosure of the exact real
//!    range contains the point value. For plain f32 ops (`+ - * /`, `sqrt`), the point value
//!    is `fl32(v)` itself, covered by the same argument.
//! 4. **NaN.** Each op sets `nan` when an input may be NaN (for ops that propagate it) or
//!    when a NaN-producing input lies in the box (`sqrt` of negatives, `0 · inf`,
//!    `inf - inf`, `0/0`, `inf/inf`, `log` of negatives, `asin` outside [-1, 1], `pow` of a
//!    negative base with a non-integer exponent, `sin(inf)`...). Ops that can turn NaN into a
//!    number cover that: `min`/`max` (minNum/maxNum) hull in the other operand, `sign(NaN)`
//!    and `step` give numbers, `pow(NaN, 0) = pow(1, NaN) = 1`, comparisons with NaN are false.
//! 5. **Compositions** of sound enclosures are sound; the interpreter's phi is [`Interval::hull`].
//!
//! Nothing in this crate panics on any input (texture loading reports errors as values).

// `!(a < b)` and `x.max(0).min(1)` are deliberate: they decide what NaN does.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::manual_clamp)]

pub mod abi;
pub mod interval;
pub mod ival;
pub mod noise;
pub mod point;
pub mod settings;
pub mod texture;
pub mod tri;

pub use interval::{Box3, Interval, down_f64, libm_hi, libm_lo, two_sum, up_f64};
pub use texture::{Texture, TextureError};
pub use tri::Tri;
