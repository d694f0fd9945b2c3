//! f64 arithmetic that carries, next to each value, a bound on how far a binary32 evaluation
//! of the same formula can be from it (a running error bound, Wilkinson's method; Higham,
//! "Accuracy and Stability of Numerical Algorithms", 2nd ed., 3.3).
//!
//! Every value `E { v, e }` is the exact real value `v` of a sub-formula at the (exact) f32
//! inputs, and `e` bounds `|computed - v|` for ANY binary32 evaluation that performs each
//! operation with one rounding (relative error at most `U = 2^-24`, plus an absolute
//! `2^-149` per operation for underflow) on operands within their own bounds. The bounds are
//! not first-order estimates: every rule below is a worst case over the operand ranges
//! `[v - e, v + e]` (the `a.e * b.e` term of a product, the smallest divisor of a quotient,
//! the largest slope of a power or an exponential over the range). Libm-based point
//! functions (`pow`, `exp`, `sin`, `acos`) and the f64 `normalize` of the runtime round once
//! to f32 after a far more accurate f64 result, so they are within these bounds too.
//!
//! Independence: nothing here calls the compiler, the interpreter or the JIT; the only
//! shared code is the noise and texture lookups, whose VALUES the references take from the
//! runtime's point functions (they are checked by runtime/tests/noise_texture.rs).
#![allow(dead_code)]

use std::ops::{Add, Mul, Neg, Sub};

/// The unit roundoff of binary32, and the absolute error of one underflowing rounding.
pub const U: f64 = 1.0 / 16_777_216.0;
const TINY: f64 = 1.401298464324817e-45;

#[derive(Clone, Copy, Debug)]
pub struct E {
    pub v: f64,
    pub e: f64,
}

/// A rounding of the exact result `v` on top of the propagated error `e`.
fn rounded(v: f64, e: f64) -> E {
    E { v, e: e + U * (v.abs() + e) + TINY }
}

/// An exact input (an f32 input or parameter value).
pub fn x(v: f32) -> E {
    E { v: v as f64, e: 0.0 }
}

/// A decimal constant of the shader (`PI`, `1e-4`, `0.04`), rounded to f32 by the compiler.
pub fn k(v: f64) -> E {
    E { v, e: U * v.abs() }
}

pub const ZERO: E = E { v: 0.0, e: 0.0 };

impl Add for E {
    type Output = E;
    fn add(self, b: E) -> E {
        rounded(self.v + b.v, self.e + b.e)
    }
}

impl Sub for E {
    type Output = E;
    fn sub(self, b: E) -> E {
        rounded(self.v - b.v, self.e + b.e)
    }
}

impl Mul for E {
    type Output = E;
    fn mul(self, b: E) -> E {
        rounded(self.v * b.v, self.v.abs() * b.e + b.v.abs() * self.e + self.e * b.e)
    }
}

impl Neg for E {
    type Output = E;
    fn neg(self) -> E {
        E { v: -self.v, e: self.e }
    }
}

impl E {
    /// `self / b`; an infinite bound when the divisor's range holds 0.
    pub fn div(self, b: E) -> E {
        let q = self.v / b.v;
        let d = b.v.abs() - b.e;
        if d <= 0.0 {
            return E { v: q, e: f64::INFINITY };
        }
        rounded(q, (self.e + q.abs() * b.e) / d)
    }

    pub fn sqrt(self) -> E {
        let v = self.v.max(0.0).sqrt();
        // |sqrt(a) - sqrt(b)| = |a - b| / (sqrt(a) + sqrt(b)) <= sqrt(|a - b|).
        let e = if self.e == 0.0 { 0.0 } else { (self.e / (v + (self.v - self.e).max(0.0).sqrt())).min(self.e.sqrt()) };
        rounded(v, e)
    }

    pub fn abs(self) -> E {
        E { v: self.v.abs(), e: self.e }
    }

    /// `max` and `min` are 1-Lipschitz and exact: no rounding.
    pub fn max(self, b: E) -> E {
        E { v: self.v.max(b.v), e: self.e.max(b.e) }
    }

    pub fn min(self, b: E) -> E {
        E { v: self.v.min(b.v), e: self.e.max(b.e) }
    }

    pub fn clamp(self, lo: E, hi: E) -> E {
        self.max(lo).min(hi)
    }

    /// `self^n` for `self >= 0` and an exact exponent: the slope over the range is at most
    /// `n (v + e)^(n - 1)` for `n >= 1`; for `0 < n < 1`, `x^n` is n-Hölder with constant 1.
    pub fn powf(self, n: E) -> E {
        assert!(n.e == 0.0 && n.v > 0.0, "exact positive exponents only");
        let (b, n) = (self.v.max(0.0), n.v);
        let e = if n >= 1.0 { n * (b + self.e).powf(n - 1.0) * self.e } else { self.e.powf(n) };
        rounded(b.powf(n), e)
    }

    pub fn exp(self) -> E {
        rounded(self.v.exp(), (self.v + self.e).exp() * self.e)
    }

    /// `sin`, `cos`: 1-Lipschitz.
    pub fn sin(self) -> E {
        rounded(self.v.sin(), self.e.min(2.0))
    }

    pub fn cos(self) -> E {
        rounded(self.v.cos(), self.e.min(2.0))
    }

    /// `acos` of a value in [-1, 1] (clamped): `|acos a - acos b| <= (PI / sqrt 2) sqrt|a - b|`
    /// near the ends, `|a - b| / sqrt(1 - m^2)` where `m` is the largest magnitude in range.
    pub fn acos(self) -> E {
        let c = self.v.clamp(-1.0, 1.0);
        let m = (c.abs() + self.e).min(1.0);
        let slope = if m < 1.0 { self.e / (1.0 - m * m).sqrt() } else { f64::INFINITY };
        rounded(c.acos(), slope.min(std::f64::consts::PI / std::f64::consts::SQRT_2 * self.e.sqrt()))
    }

    /// Is the sign of the binary32 value certain (so a branch on `self <= 0` is decided)?
    pub fn sign_certain(self) -> bool {
        self.v.abs() > self.e
    }

    /// The distance to the nearest integer is more than the error (floor is decided).
    pub fn floor_certain(self) -> bool {
        (self.v - self.v.round()).abs() > self.e
    }

    pub fn floor(self) -> E {
        E { v: self.v.floor(), e: 0.0 }
    }
}

pub type V3 = [E; 3];

pub fn v3(a: [f32; 3]) -> V3 {
    a.map(x)
}

pub fn dot(a: V3, b: V3) -> E {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn add3(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn sub3(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn scale3(a: V3, s: E) -> V3 {
    a.map(|c| c * s)
}

pub fn neg3(a: V3) -> V3 {
    a.map(|c| -c)
}

pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub fn normalize(a: V3) -> V3 {
    let len = dot(a, a).sqrt();
    a.map(|c| c.div(len))
}

/// `mix(a, b, t) = a (1 - t) + b t` (the language contract).
pub fn mix(a: E, b: E, t: E) -> E {
    a * (x(1.0) - t) + b * t
}

/// `smoothstep(e0, e1, x)`: `t = clamp((x - e0) / (e1 - e0), 0, 1)`, `t^2 (3 - 2t)`.
pub fn smoothstep(e0: E, e1: E, v: E) -> E {
    let t = (v - e0).div(e1 - e0).clamp(ZERO, x(1.0));
    t * t * (x(3.0) - x(2.0) * t)
}

/// Schlick's weight `m^5`, `m = clamp(1 - cos, 0, 1)` (five factors, so three products).
pub fn schlick_weight(cos: E) -> E {
    let m = (x(1.0) - cos).clamp(ZERO, x(1.0));
    let m2 = m * m;
    m2 * m2 * m
}

/// Schlick's Fresnel, `f0 + (1 - f0) m^5`.
pub fn schlick(f0: E, cos: E) -> E {
    f0 + (x(1.0) - f0) * schlick_weight(cos)
}
