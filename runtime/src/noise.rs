//! Gradient noise (Perlin's "improved noise": quintic fade, 12 edge gradients), 1-D and 3-D,
//! with values in [0, 1], and its interval bounds.
//!
//! # Point semantics
//! `noise3(p) = clamp(0.5 + 0.5 * n(p), 0, 1)` and `noise1(x) = clamp(0.5 + n1(x), 0, 1)`,
//! evaluated in f64 on the exact inputs and rounded to f32 once. A non-finite coordinate
//! (NaN or ±inf) is treated as 0, so noise is never NaN and always in [0, 1].
//! `vnoise(p)` is `(N(p + o0), N(p + o1), N(p + o2))` for three fixed offsets, the sums taken
//! in f64.
//!
//! # The Lipschitz bound (proof)
//! Inside one lattice cell, with fractional coordinates `(x, y, z) ∈ [0,1]³`,
//! `n = Σ_c W_c d_c` over the 8 corners `c`, where `W_c` is a product of `s(·)` or `1 - s(·)`
//! factors (`s(t) = 6t⁵ - 15t⁴ + 10t³`, so `Σ_c W_c = 1`, `W_c >= 0`) and
//! `d_c = g_c · (p - c)` with `g_c` having two entries ±1 and one 0. Every offset component is
//! in [-1, 1], so `|d_c| <= 2`, and `|g_c,x| <= 1`. Then
//! `∂n/∂x = Σ_c W_c g_c,x + Σ_{pairs} s'(x) W_yz (d_c1 - d_c0)`, with the pairs of corners
//! differing only in x (their y/z weights `W_yz` sum to 1) and `0 <= s'(x) = 30x²(1-x)² <= 30/16`.
//! Hence `|∂n/∂x| <= 1 + (30/16)·4 = 8.5`, and the same for y and z. The fade makes `n`
//! continuous (indeed C²) across cells, so along any segment
//! `|n(p) - n(q)| <= 8.5 · ‖p - q‖₁` and `|noise3(p) - noise3(q)| <= 4.25 · ‖p - q‖₁`
//! (before clamping, and clamping is 1-Lipschitz).
//! In 1-D, `n1 = (1-s) g0 x + s g1 (x-1)` with `|g| <= 1`:
//! `n1' = s'(g1(x-1) - g0 x) + (1-s) g0 + s g1`, so `|n1'| <= (30/16)(|x-1| + |x|) + 1 = 2.875`.
//!
//! # Interval bound
//! For a box with centre `c` and half-widths `h`: `[N(c) - L·Σh - 2ε, N(c) + L·Σh + 2ε] ∩ [0,1]`
//! rounded outward, where `N(c)` is the same f64 evaluation at the centre and `ε = 1e-12`
//! bounds the f64 evaluation error (at most a few hundred roundings of quantities of size
//! below 8, i.e. below 1e-13). Non-finite or possibly-NaN boxes, and wide boxes, give [0, 1].

use crate::interval::{Box3, Interval, down_f64, up_f64};

const fn make_perm() -> [u8; 256] {
    let mut p = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        p[i] = i as u8;
        i += 1;
    }
    // Fisher-Yates with a fixed xorshift generator: deterministic forever.
    let mut state: u32 = 0x9E37_79B9;
    let mut i = 255;
    while i > 0 {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        let j = (state % (i as u32 + 1)) as usize;
        let t = p[i];
        p[i] = p[j];
        p[j] = t;
        i -= 1;
    }
    p
}

static PERM: [u8; 256] = make_perm();

/// Lipschitz constant of `noise3` w.r.t. the L1 norm (see the module docs).
pub const LIPSCHITZ3: f64 = 4.25;
/// Lipschitz constant of `noise1`.
pub const LIPSCHITZ1: f64 = 2.875;
/// Bound on the f64 evaluation error of one noise value.
const EVAL_ERR: f64 = 1e-12;

/// Offsets added (in f64) to the input of the three `vnoise` channels.
pub const VNOISE_OFFSETS: [[f64; 3]; 3] = [
    [0.0, 0.0, 0.0],
    [31.416_015_625, -47.853_515_625, 12.792_968_75],
    [-23.718_75, 71.113_281_25, -53.390_625],
];

#[inline]
fn lattice(x: f64) -> (usize, f64) {
    let f = x.floor();
    // rem_euclid is exact in f64; the result is an integer in [0, 256).
    let i = f.rem_euclid(256.0);
    let i = if (0.0..256.0).contains(&i) { i as usize } else { 0 };
    (i & 255, x - f)
}

#[inline]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn lerp(t: f64, a: f64, b: f64) -> f64 {
    a + t * (b - a)
}

#[inline]
fn hash3(x: usize, y: usize, z: usize) -> u8 {
    let a = PERM[x & 255] as usize;
    let b = PERM[(a + y) & 255] as usize;
    PERM[(b + z) & 255]
}

#[inline]
fn grad3(h: u8, x: f64, y: f64, z: f64) -> f64 {
    match h & 15 {
        0 | 12 => x + y,
        1 | 13 => -x + y,
        2 => x - y,
        3 => -x - y,
        4 => x + z,
        5 => -x + z,
        6 => x - z,
        7 => -x - z,
        8 => y + z,
        9 | 14 => -y + z,
        10 => y - z,
        _ => -y - z,
    }
}

/// Raw 3-D Perlin noise in f64 (about [-1, 1]). Input must be finite.
pub fn perlin3(x: f64, y: f64, z: f64) -> f64 {
    let (xi, fx) = lattice(x);
    let (yi, fy) = lattice(y);
    let (zi, fz) = lattice(z);
    let (u, v, w) = (fade(fx), fade(fy), fade(fz));
    let g = |i: usize, j: usize, k: usize| {
        let h = hash3(xi + i, yi + j, zi + k);
        grad3(h, fx - i as f64, fy - j as f64, fz - k as f64)
    };
    let x00 = lerp(u, g(0, 0, 0), g(1, 0, 0));
    let x10 = lerp(u, g(0, 1, 0), g(1, 1, 0));
    let x01 = lerp(u, g(0, 0, 1), g(1, 0, 1));
    let x11 = lerp(u, g(0, 1, 1), g(1, 1, 1));
    lerp(w, lerp(v, x00, x10), lerp(v, x01, x11))
}

/// Raw 1-D gradient noise in f64 (in about [-0.5, 0.5]). Input must be finite.
pub fn perlin1(x: f64) -> f64 {
    let (xi, fx) = lattice(x);
    let grad = |i: usize| (PERM[(xi + i) & 255] & 15) as f64 / 7.5 - 1.0;
    lerp(fade(fx), grad(0) * fx, grad(1) * (fx - 1.0))
}

#[inline]
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() { x } else { 0.0 }
}

#[inline]
fn clamp01(x: f64) -> f64 {
    x.max(0.0).min(1.0)
}

/// 1-D noise in [0, 1], unrounded f64 (non-finite input treated as 0).
pub fn noise1_f64(x: f64) -> f64 {
    clamp01(0.5 + perlin1(finite_or_zero(x)))
}

/// Unclamped 3-D noise value `0.5 + 0.5 n` at an f64 point (finite).
#[inline]
fn noise3_raw(p: [f64; 3]) -> f64 {
    0.5 + 0.5 * perlin3(p[0], p[1], p[2])
}

/// 3-D noise in [0, 1] at an f64 point, unrounded (non-finite coordinates treated as 0).
pub fn noise3_f64(p: [f64; 3]) -> f64 {
    clamp01(noise3_raw([finite_or_zero(p[0]), finite_or_zero(p[1]), finite_or_zero(p[2])]))
}

fn sanitize(p: [f32; 3]) -> [f64; 3] {
    [finite_or_zero(p[0] as f64), finite_or_zero(p[1] as f64), finite_or_zero(p[2] as f64)]
}

/// Point `noise3`, rounded once.
pub fn noise3_point(p: [f32; 3]) -> f32 {
    clamp01(noise3_raw(sanitize(p))) as f32
}

/// Point `vnoise`: channel k is the noise at `p + VNOISE_OFFSETS[k]` (sums in f64).
pub fn vnoise_point(p: [f32; 3]) -> [f32; 3] {
    let q = sanitize(p);
    let ch = |k: usize| {
        let o = VNOISE_OFFSETS[k];
        clamp01(noise3_raw([q[0] + o[0], q[1] + o[1], q[2] + o[2]])) as f32
    };
    [ch(0), ch(1), ch(2)]
}

/// `[v - r, v + r] ∩ [0, 1]`, rounded outward.
fn around(v: f64, r: f64) -> Interval {
    if !(r < 1.0) || !v.is_finite() {
        return Interval::UNIT;
    }
    let lo = clamp01((v - r).next_down());
    let hi = clamp01((v + r).next_up());
    Interval { lo: down_f64(lo), hi: up_f64(hi), nan: false }
}

/// Centre and (rounded-up) half-width of an interval, or None if it is not finite.
fn centre(i: Interval) -> Option<(f64, f64)> {
    if i.nan || !i.is_finite() {
        return None;
    }
    let (lo, hi) = (i.lo as f64, i.hi as f64);
    let c = 0.5 * lo + 0.5 * hi;
    let h = (hi - c).max(c - lo).max(0.0);
    // Each subtraction may round: bump by a relative and an absolute ulp.
    let h = (h * (1.0 + 1e-15) + (c.abs() + h) * 1e-15).next_up();
    Some((c, h))
}

/// Interval `noise1`.
pub fn noise1_ival(x: Interval) -> Interval {
    match centre(x) {
        None => Interval::UNIT,
        Some((c, h)) => around(noise1_f64(c), LIPSCHITZ1 * h * (1.0 + 1e-12) + 2.0 * EVAL_ERR),
    }
}

fn noise3_offset(b: &Box3, o: [f64; 3]) -> Interval {
    let mut c = [0.0; 3];
    let mut hsum = 0.0;
    for k in 0..3 {
        let Some((ck, hk)) = centre(b[k]) else { return Interval::UNIT };
        // The point adds the offset in f64 (one rounding), and so do we: slack for both.
        let slack = if o[k] == 0.0 { 0.0 } else { (ck.abs() + hk + o[k].abs()) * 2f64.powi(-51) };
        c[k] = ck + o[k];
        hsum += hk + slack;
    }
    around(clamp01(noise3_raw(c)), LIPSCHITZ3 * hsum * (1.0 + 1e-12) + 2.0 * EVAL_ERR)
}

/// Interval `noise3`.
pub fn noise3_ival(b: Box3) -> Interval {
    noise3_offset(&b, VNOISE_OFFSETS[0])
}

/// Interval `vnoise`.
pub fn vnoise_ival(b: Box3) -> Box3 {
    [noise3_offset(&b, VNOISE_OFFSETS[0]), noise3_offset(&b, VNOISE_OFFSETS[1]), noise3_offset(&b, VNOISE_OFFSETS[2])]
}
