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
    perlin3_cell([xi, yi, zi], fx, fy, fz)
}

/// The polynomial of the lattice cell with (wrapped) corner indices `c` at fractional
/// coordinates `(fx, fy, fz)`: [`perlin3`] without the lattice step (the same operations).
#[inline]
fn perlin3_cell(c: [usize; 3], fx: f64, fy: f64, fz: f64) -> f64 {
    let [xi, yi, zi] = c;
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
    let lip = around(clamp01(noise3_raw(c)), LIPSCHITZ3 * hsum * (1.0 + 1e-12) + 2.0 * EVAL_ERR);
    match noise3_pieces(b, o) {
        Some(p) => crate::ival::assume(lip, p.lo, p.hi),
        None => lip,
    }
}

/// Interval `noise3`.
pub fn noise3_ival(b: Box3) -> Interval {
    noise3_offset(&b, VNOISE_OFFSETS[0])
}

/// Interval `vnoise`.
pub fn vnoise_ival(b: Box3) -> Box3 {
    [noise3_offset(&b, VNOISE_OFFSETS[0]), noise3_offset(&b, VNOISE_OFFSETS[1]), noise3_offset(&b, VNOISE_OFFSETS[2])]
}

// ---------------------------------------------------------------------------------------
// Piecewise bounds (the `noise_pieces` setting)
//
// A box is cut at the lattice cells it covers (at most `noise_pieces` cells, else the
// Lipschitz bound alone), then pieces are halved along their widest side until there are
// `noise_pieces` of them. Inside one cell, `n` is the polynomial of `perlin3` in the
// fractional coordinates, and each piece gets the intersection of three enclosures:
// - the natural interval extension of that formula (fade is increasing on [0, 1], each
//   corner's gradient dot product is linear, so both are exact over the piece; the lerps are
//   interval arithmetic);
// - the mean-value form `n(c) + Σ_k G_k [-h_k, h_k]`, `G_k` an interval extension of `∂n/∂x_k`
//   over the piece computed alongside (forward differentiation of the same lerps, with
//   `fade' (t) = 30 t² (1 - t)²`), valid because `n` is C¹ inside the cell;
// - the Lipschitz bound of the piece.
// The arithmetic is f64 rounded to nearest on quantities of size below 8 in at most a few
// hundred operations, whose error (below 1e-13) and the point evaluation's (EVAL_ERR) are
// covered by `PIECE_ERR`. The fractional ranges are exact: `x - floor(x)` is exact in f64.

const PIECE_ERR: f64 = 1e-11;

/// An f64 interval, rounded to nearest (errors covered by [`PIECE_ERR`]).
#[derive(Clone, Copy, Debug)]
struct R {
    lo: f64,
    hi: f64,
}

impl R {
    const ZERO: R = R { lo: 0.0, hi: 0.0 };
    fn pt(x: f64) -> R {
        R { lo: x, hi: x }
    }
    fn add(self, o: R) -> R {
        R { lo: self.lo + o.lo, hi: self.hi + o.hi }
    }
    fn sub(self, o: R) -> R {
        R { lo: self.lo - o.hi, hi: self.hi - o.lo }
    }
    fn neg(self) -> R {
        R { lo: -self.hi, hi: -self.lo }
    }
    fn mul(self, o: R) -> R {
        let p = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi];
        R { lo: p[0].min(p[1]).min(p[2]).min(p[3]), hi: p[0].max(p[1]).max(p[2]).max(p[3]) }
    }
    fn meet(self, o: R) -> R {
        R { lo: self.lo.max(o.lo), hi: self.hi.min(o.hi) }
    }
    fn hull(self, o: R) -> R {
        R { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }
}

/// A value and its three partial derivatives, each an interval over the piece.
#[derive(Clone, Copy, Debug)]
struct D {
    v: R,
    d: [R; 3],
}

/// `a + t (b - a)`, with `t` a fade of axis `axis` (derivative `dt` along it only).
fn lerp_d(t: R, dt: R, axis: usize, a: D, b: D) -> D {
    let diff = b.v.sub(a.v);
    let mut d = [R::ZERO; 3];
    for (k, dk) in d.iter_mut().enumerate() {
        let mut x = a.d[k].add(t.mul(b.d[k].sub(a.d[k])));
        if k == axis {
            x = x.add(dt.mul(diff));
        }
        *dk = x;
    }
    D { v: a.v.add(t.mul(diff)), d }
}

/// Fade and its derivative over `[t0, t1] ⊆ [0, 1]`.
fn fade_r(f: R) -> (R, R) {
    let g = |t: f64| t * (1.0 - t);
    let (g0, g1) = (g(f.lo), g(f.hi));
    let gmax = if f.lo <= 0.5 && 0.5 <= f.hi { 0.25 } else { g0.max(g1) };
    let gmin = g0.min(g1).max(0.0);
    (R { lo: fade(f.lo), hi: fade(f.hi) }, R { lo: 30.0 * gmin * gmin, hi: 30.0 * gmax * gmax })
}

/// The gradient dot product of corner hash `h` with offset ranges `(x, y, z)`: exact, since
/// each coordinate appears once.
fn grad_d(h: u8, x: R, y: R, z: R) -> D {
    let (p, m, o) = (R::pt(1.0), R::pt(-1.0), R::ZERO);
    let (v, d) = match h & 15 {
        0 | 12 => (x.add(y), [p, p, o]),
        1 | 13 => (x.neg().add(y), [m, p, o]),
        2 => (x.sub(y), [p, m, o]),
        3 => (x.neg().sub(y), [m, m, o]),
        4 => (x.add(z), [p, o, p]),
        5 => (x.neg().add(z), [m, o, p]),
        6 => (x.sub(z), [p, o, m]),
        7 => (x.neg().sub(z), [m, o, m]),
        8 => (y.add(z), [o, p, p]),
        9 | 14 => (y.neg().add(z), [o, m, p]),
        10 => (y.sub(z), [o, p, m]),
        _ => (y.neg().sub(z), [o, m, m]),
    };
    D { v, d }
}

/// Enclosure of raw `perlin3` over one piece: cell corner `cell` (integers), fractional
/// ranges `f` (inside [0, 1]).
fn piece_bound(cell: [f64; 3], f: [R; 3]) -> R {
    let (xi, _) = lattice(cell[0]);
    let (yi, _) = lattice(cell[1]);
    let (zi, _) = lattice(cell[2]);
    let (u, du) = fade_r(f[0]);
    let (v, dv) = fade_r(f[1]);
    let (w, dw) = fade_r(f[2]);
    let g = |i: usize, j: usize, k: usize| {
        let h = hash3(xi + i, yi + j, zi + k);
        grad_d(h, f[0].sub(R::pt(i as f64)), f[1].sub(R::pt(j as f64)), f[2].sub(R::pt(k as f64)))
    };
    let x00 = lerp_d(u, du, 0, g(0, 0, 0), g(1, 0, 0));
    let x10 = lerp_d(u, du, 0, g(0, 1, 0), g(1, 1, 0));
    let x01 = lerp_d(u, du, 0, g(0, 0, 1), g(1, 0, 1));
    let x11 = lerp_d(u, du, 0, g(0, 1, 1), g(1, 1, 1));
    let y0 = lerp_d(v, dv, 1, x00, x10);
    let y1 = lerp_d(v, dv, 1, x01, x11);
    let n = lerp_d(w, dw, 2, y0, y1);
    // Mean value form and Lipschitz bound around the piece's centre.
    let c = [0.5 * (f[0].lo + f[0].hi), 0.5 * (f[1].lo + f[1].hi), 0.5 * (f[2].lo + f[2].hi)];
    // This cell's polynomial at the centre (not `perlin3(cell + c)`: that sum may round).
    let nc = perlin3_cell([xi, yi, zi], c[0], c[1], c[2]);
    let mut mv = R::pt(nc);
    let mut hsum = 0.0;
    for k in 0..3 {
        let h = (f[k].hi - c[k]).max(c[k] - f[k].lo);
        hsum += h;
        mv = mv.add(n.d[k].mul(R { lo: -h, hi: h }));
    }
    let lip = R { lo: nc - 8.5 * hsum, hi: nc + 8.5 * hsum };
    n.v.meet(mv).meet(lip)
}

/// Enclosure of raw `perlin3` over the box `[lo, hi]` (finite f64 coordinates) by at most
/// `cap` pieces, or None when the box covers more than `cap` cells.
fn pieces_bound(lo: [f64; 3], hi: [f64; 3], cap: usize) -> Option<R> {
    let (c0, c1) = (lo.map(f64::floor), hi.map(f64::floor));
    let mut count = 1.0;
    for k in 0..3 {
        count *= c1[k] - c0[k] + 1.0;
    }
    if !(count <= cap as f64) {
        return None;
    }
    let mut pieces: Vec<([f64; 3], [R; 3])> = Vec::with_capacity(cap);
    let mut cell = c0;
    loop {
        let f = [0, 1, 2].map(|k| R { lo: (lo[k] - cell[k]).max(0.0), hi: (hi[k] - cell[k]).min(1.0) });
        pieces.push((cell, f));
        // next cell, x fastest
        let mut k = 0;
        loop {
            if k == 3 {
                break;
            }
            if cell[k] < c1[k] {
                cell[k] += 1.0;
                break;
            }
            cell[k] = c0[k];
            k += 1;
        }
        if k == 3 {
            break;
        }
    }
    while pieces.len() < cap {
        let width = |f: &[R; 3]| (0..3).map(|k| (f[k].hi - f[k].lo, k)).fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
        let (i, (w, axis)) = pieces.iter().enumerate().map(|(i, p)| (i, width(&p.1))).fold((0, (0.0, 0)), |a, b| if b.1.0 > a.1.0 { b } else { a });
        if !(w > 1e-9) {
            break;
        }
        let (cell, f) = pieces[i];
        let m = 0.5 * (f[axis].lo + f[axis].hi);
        let (mut a, mut b) = (f, f);
        a[axis].hi = m;
        b[axis].lo = m;
        pieces[i] = (cell, a);
        pieces.push((cell, b));
    }
    let mut out: Option<R> = None;
    for (cell, f) in pieces {
        let r = piece_bound(cell, f);
        out = Some(out.map_or(r, |o| o.hull(r)));
    }
    out
}

/// The piecewise enclosure of `noise3` (offset `o` added in f64, as the point does: rounding
/// is monotone, so the point's coordinates lie between the rounded sums at the box's ends),
/// or None when the setting is off or the box is not finite or too large.
fn noise3_pieces(b: &Box3, o: [f64; 3]) -> Option<Interval> {
    let cap = crate::settings::noise_pieces() as usize;
    if cap == 0 {
        return None;
    }
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for k in 0..3 {
        if b[k].nan || !b[k].is_finite() {
            return None;
        }
        lo[k] = b[k].lo as f64 + o[k];
        hi[k] = b[k].hi as f64 + o[k];
    }
    let r = pieces_bound(lo, hi, cap)?;
    let lo = clamp01(0.5 + 0.5 * r.lo - PIECE_ERR);
    let hi = clamp01(0.5 + 0.5 * r.hi + PIECE_ERR);
    if !(lo <= hi) {
        return None;
    }
    Some(Interval { lo: down_f64(lo), hi: up_f64(hi), nan: false })
}
