//! Cube-map geometry for the importance function: faces, cells on a face, the exact solid
//! angle of a cell, the box of unit directions over a cell, and sampling a cell exactly in
//! proportion to solid angle.
//!
//! Face `f` has the major axis `a = f / 2` and the sign `-` when `f` is odd. A point `(u, v)`
//! of its plane (at distance 1, `u, v` in `[-1, 1]`) is the direction with component `a` equal
//! to the sign, component `(a + 1) % 3` equal to `u` and `(a + 2) % 3` equal to `v`. No
//! rotation is involved, so a box of directions over a cell is exact per world axis.

use glam::{DVec3, Vec3};
use shadecut_runtime::{Box3, Interval, ival};

/// Absolute slack added to every side of a cell's direction box (clamped to `[-1, 1]`): it
/// covers an f32 `normalize` of a point of the cell, a couple of ulps off the exact unit
/// vector, so a direction computed either way stays inside the box the cell was bounded over.
pub const DIRBOX_SLACK: f32 = 4.0 * f32::EPSILON;

/// A rectangle `[u0, u1] x [v0, v1]` on cube face `face`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    pub face: u8,
    pub u0: f32,
    pub u1: f32,
    pub v0: f32,
    pub v1: f32,
}

impl Cell {
    /// The whole face `face` (0..6).
    pub fn face(face: u8) -> Cell {
        Cell { face, u0: -1.0, u1: 1.0, v0: -1.0, v1: 1.0 }
    }

    /// The four quadrants, in the order (low u, low v), (high u, low v), (low u, high v),
    /// (high u, high v): child `i` has high u iff `i & 1`, high v iff `i & 2`. The midpoints
    /// are exact (dyadic cells in f32).
    pub fn split(&self) -> [Cell; 4] {
        let (um, vm) = (0.5 * (self.u0 + self.u1), 0.5 * (self.v0 + self.v1));
        let c = |i: usize| Cell {
            face: self.face,
            u0: if i & 1 == 0 { self.u0 } else { um },
            u1: if i & 1 == 0 { um } else { self.u1 },
            v0: if i & 2 == 0 { self.v0 } else { vm },
            v1: if i & 2 == 0 { vm } else { self.v1 },
        };
        [c(0), c(1), c(2), c(3)]
    }

    /// Which child of [`Cell::split`] holds the plane point `(u, v)` (ties go high).
    pub fn child_of(&self, u: f32, v: f32) -> usize {
        let (um, vm) = (0.5 * (self.u0 + self.u1), 0.5 * (self.v0 + self.v1));
        usize::from(u >= um) | (usize::from(v >= vm) << 1)
    }

    /// The exact solid angle: `F(u1,v1) - F(u0,v1) - F(u1,v0) + F(u0,v0)` with
    /// `F(u, v) = atan(u v / sqrt(1 + u^2 + v^2))` (a whole face: `4 atan(1/sqrt 3) = 2 pi / 3`).
    pub fn solid_angle(&self) -> f64 {
        let (u0, u1, v0, v1) = self.bounds64();
        area_f(u1, v1) - area_f(u0, v1) - area_f(u1, v0) + area_f(u0, v0)
    }

    /// `(u0, u1, v0, v1)` in f64.
    pub fn bounds64(&self) -> (f64, f64, f64, f64) {
        (self.u0 as f64, self.u1 as f64, self.v0 as f64, self.v1 as f64)
    }

    /// The box of unit directions over the cell: the runtime's tight normalize
    /// ([`ival::normalize`], exact per component and rounded outward) of the degenerate box
    /// `[u0,u1] x [v0,v1] x [1,1]`, mapped to world axes by the face's permutation and sign,
    /// widened by [`DIRBOX_SLACK`] within `[-1, 1]`. It contains every direction of the cell.
    pub fn direction_box(&self) -> Box3 {
        let local = ival::normalize([Interval::new(self.u0, self.u1), Interval::new(self.v0, self.v1), Interval::ONE]);
        let (a, negative) = face_axis(self.face);
        let mut out = [Interval::ZERO; 3];
        out[a] = if negative { Interval::new(-local[2].hi, -local[2].lo) } else { local[2] };
        out[(a + 1) % 3] = local[0];
        out[(a + 2) % 3] = local[1];
        out.map(|i| Interval::new((i.lo - DIRBOX_SLACK).max(-1.0), (i.hi + DIRBOX_SLACK).min(1.0)))
    }

    /// A plane point of the cell drawn exactly in proportion to solid angle from `xi` in
    /// `[0, 1)^2` (inversion, no rejection): `u` from the marginal `G(u) = F(u, v1) - F(u, v0)`
    /// by safeguarded Newton in f64 (bisection whenever a step leaves the bracket), then `v`
    /// from the conditional in closed form: with `a^2 = 1 + u^2`,
    /// `h(v) = v / (a^2 sqrt(a^2 + v^2))` is its cdf up to a constant and
    /// `h(v) = t` solves to `v = s a / sqrt(1 - s^2)` with `s = t a^2`.
    pub fn sample(&self, xi: [f64; 2]) -> (f64, f64) {
        let (u0, u1, v0, v1) = self.bounds64();
        let g = |u: f64| area_f(u, v1) - area_f(u, v0);
        let dg = |u: f64| cond_h(u, v1) - cond_h(u, v0);
        let target = g(u0) + xi[0].clamp(0.0, 1.0) * (g(u1) - g(u0));
        let (mut lo, mut hi) = (u0, u1);
        let mut u = u0 + xi[0].clamp(0.0, 1.0) * (u1 - u0);
        for _ in 0..100 {
            let e = g(u) - target;
            if e == 0.0 {
                break;
            }
            if e > 0.0 { hi = u } else { lo = u }
            let d = dg(u);
            let mut next = u - e / d;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - u).abs() <= 1e-15 * (1.0 + u.abs()) || hi - lo <= 1e-15 * (1.0 + u.abs());
            u = next;
            if done {
                break;
            }
        }
        let u = u.clamp(u0, u1);
        let a2 = 1.0 + u * u;
        let t = cond_h(u, v0) + xi[1].clamp(0.0, 1.0) * (cond_h(u, v1) - cond_h(u, v0));
        let s = (t * a2).clamp(-1.0, 1.0);
        let v = if s.abs() < 1.0 { s * a2.sqrt() / (1.0 - s * s).sqrt() } else if s > 0.0 { v1 } else { v0 };
        (u, v.clamp(v0, v1))
    }
}

/// `F(u, v) = atan(u v / sqrt(1 + u^2 + v^2))`: the solid angle of `[0, u] x [0, v]`.
pub fn area_f(u: f64, v: f64) -> f64 {
    (u * v / (1.0 + u * u + v * v).sqrt()).atan()
}

/// `dF/du = v / ((1 + u^2) sqrt(1 + u^2 + v^2))`.
fn cond_h(u: f64, v: f64) -> f64 {
    let a2 = 1.0 + u * u;
    v / (a2 * (a2 + v * v).sqrt())
}

/// The major axis of face `face` and whether it is the negative one.
pub fn face_axis(face: u8) -> (usize, bool) {
    (usize::from(face / 2), face % 2 == 1)
}

/// The (unnormalized) world vector of the plane point `(u, v)` of face `face`.
pub fn to_world(face: u8, u: f64, v: f64) -> DVec3 {
    let (a, negative) = face_axis(face);
    let mut w = DVec3::ZERO;
    w[a] = if negative { -1.0 } else { 1.0 };
    w[(a + 1) % 3] = u;
    w[(a + 2) % 3] = v;
    w
}

/// The face and plane point of direction `d` (the largest |component|, ties to the lower
/// axis), `(u, v)` clamped to `[-1, 1]`. `None` for a zero or not finite vector.
pub fn to_face(d: Vec3) -> Option<(u8, f32, f32)> {
    if !d.is_finite() {
        return None;
    }
    let m = d.abs();
    let a = if m.x >= m.y && m.x >= m.z { 0 } else if m.y >= m.z { 1 } else { 2 };
    if m[a] <= 0.0 {
        return None;
    }
    let face = 2 * a as u8 + u8::from(d[a] < 0.0);
    let (u, v) = (d[(a + 1) % 3] / m[a], d[(a + 2) % 3] / m[a]);
    Some((face, u.clamp(-1.0, 1.0), v.clamp(-1.0, 1.0)))
}

