//! Bounds over clusters of lights: the distance and light-cosine parts of `G_ub`, and the box
//! of unit directions a material bound (s2, or a hand-written one) is taken over.
//!
//! Everything here is an upper bound of what the exact per-light code computes in f32, so a
//! small relative inflation ([`INFLATE`]) covers the rounding of that f32 code.

use glam::{DVec3, Vec3};
use shadecut_runtime::{Box3, Interval};

/// Relative slack added to bounds computed in f64, covering the f32 rounding of the exact
/// per-light evaluation (a few ulps of 2^-24).
pub const INFLATE: f64 = 1e-5;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb { lo: Vec3::splat(f32::INFINITY), hi: Vec3::splat(f32::NEG_INFINITY) };

    pub fn point(p: Vec3) -> Aabb {
        Aabb { lo: p, hi: p }
    }

    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }

    pub fn diagonal(&self) -> f32 {
        (self.hi - self.lo).max(Vec3::ZERO).length()
    }

}

fn minsq(a: f64, b: f64) -> f64 {
    if a <= 0.0 && 0.0 <= b { 0.0 } else { (a * a).min(b * b) }
}

fn maxsq(a: f64, b: f64) -> f64 {
    (a * a).max(b * b)
}

/// The largest `v_z / |v|` over the box `[lo, hi]` of vectors (the lightcuts cosine
/// primitive; exact for an axis-aligned box). 1 when the box touches the origin.
pub fn cos_ub_z(lo: DVec3, hi: DVec3) -> f64 {
    if lo.cmple(DVec3::ZERO).all() && hi.cmpge(DVec3::ZERO).all() {
        return 1.0;
    }
    let z = hi.z;
    let lateral = if z > 0.0 { minsq(lo.x, hi.x) + minsq(lo.y, hi.y) } else { maxsq(lo.x, hi.x) + maxsq(lo.y, hi.y) };
    cos_at(z, lateral)
}

/// `z / |v|` at its largest over vectors with z component `z` and a lateral squared length
/// of `lateral`: the cosine primitive once its lateral term is chosen (1 at the origin).
#[inline]
fn cos_at(z: f64, lateral: f64) -> f64 {
    let r2 = lateral + z * z;
    // The quotient is taken either way (branch-free, so that lanes of it pack); at r2 = 0
    // it is not used.
    let c = (z / r2.sqrt()).clamp(-1.0, 1.0);
    if r2 > 0.0 { c } else { 1.0 }
}

/// The tight box of `{v / |v| : v in [lo, hi]}`, per component (max of `v_k/|v|` by the
/// cosine primitive with axis k; min by the negated box), inflated by [`INFLATE`] to cover
/// f32 normalization, within [-1, 1]. The whole cube when the box contains the origin.
/// Computes what `cos_ub_z` on the six permuted and negated boxes computes, bit for bit, with
/// each component's smallest and largest square found once.
pub fn normalized_box(lo: DVec3, hi: DVec3) -> Box3 {
    let slack = INFLATE * 0.1 + 1e-7;
    // A component's ends, widened by the slack and rounded outward to f32, within [-1, 1].
    let lower = |min: f64| f32_toward((min - slack).max(-1.0), false).max(-1.0);
    let upper = |max: f64| f32_toward((max + slack).min(1.0), true).min(1.0);
    if lo.cmple(DVec3::ZERO).all() && hi.cmpge(DVec3::ZERO).all() {
        return [Interval::new(lower(-1.0), upper(1.0)); 3];
    }
    let (lo, hi) = (lo.to_array(), hi.to_array());
    let near: [f64; 3] = std::array::from_fn(|k| minsq(lo[k], hi[k]));
    let far: [f64; 3] = std::array::from_fn(|k| maxsq(lo[k], hi[k]));
    // The six cosine primitives as lanes: lane k the largest v_k / |v|, lane k + 3 the largest
    // of the negated box (whose top end is -lo_k), so that the square roots and quotients
    // are packed instructions. A lane leans towards its axis when its z is positive, away
    // from it otherwise.
    let mut z = [0.0; 6];
    let mut lateral = [0.0; 6];
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        z[k] = hi[k];
        z[k + 3] = -lo[k];
        for m in [k, k + 3] {
            lateral[m] = if z[m] > 0.0 { near[i] + near[j] } else { far[i] + far[j] };
        }
    }
    let mut cos = [0.0; 6];
    for m in 0..6 {
        cos[m] = cos_at(z[m], lateral[m]);
    }
    let mut ends = [0.0f32; 6];
    for m in 0..3 {
        ends[m] = lower(-cos[m + 3]);
        ends[m + 3] = upper(cos[m]);
    }
    std::array::from_fn(|k| Interval::new(ends[k], ends[k + 3]))
}

/// The runtime's `up_f64` (`up`) or `down_f64`: the smallest f32 at least `x`, or the largest at most
/// (NaN to the infinite end), bit for bit, without branches, so that the six conversions of a
/// normalized box pack too.
#[inline]
fn f32_toward(x: f64, up: bool) -> f32 {
    let r = x as f32;
    let off = if up { (r as f64) < x } else { (r as f64) > x };
    // One step from r towards x: a larger magnitude stepping up from a positive or down from a
    // negative (infinities included), a smaller one otherwise; from a zero, the least subnormal.
    let bits = r.to_bits();
    let stepped = if r == 0.0 {
        if up { 1 } else { 0x8000_0001 }
    } else if (r > 0.0) == up {
        bits.wrapping_add(1)
    } else {
        bits.wrapping_sub(1)
    };
    let v = if off { f32::from_bits(stepped) } else { r };
    match (x.is_nan(), up) {
        (true, true) => f32::INFINITY,
        (true, false) => f32::NEG_INFINITY,
        _ => v,
    }
}

/// Express the box `[lo, hi]` in an orthonormal frame whose z axis is `axis`, as the AABB of
/// its transformed corners: the image of the centre plus or minus the absolute rotation of
/// the half extent (the same box as the eight corners' AABB, in a third of the work).
pub fn box_in_frame(lo: DVec3, hi: DVec3, axis: DVec3) -> (DVec3, DVec3) {
    let (t, b) = basis64(axis);
    let (c, e) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let centre = DVec3::new(c.dot(t), c.dot(b), c.dot(axis));
    let extent = DVec3::new(e.dot(t.abs()), e.dot(b.abs()), e.dot(axis.abs()));
    let (l, h) = (centre - extent, centre + extent);
    // The rotation's own rounding: widen by a relative ulp-scale margin.
    let m = (l.abs().max(h.abs())).max_element() * 1e-12;
    (l - DVec3::splat(m), h + DVec3::splat(m))
}

/// Whether every vector of the box `[lo, hi]` lies below the plane through the origin with
/// normal `n` by a cosine of at least `margin` (`n . v <= -margin |n| |v|`): the exact
/// largest `n . v` over the box (its support function) against `margin` times the largest
/// `|n| |v|`.
pub fn below_plane(n: DVec3, lo: DVec3, hi: DVec3, margin: f64) -> bool {
    let support = (n * lo).max(n * hi);
    let longest = lo.abs().max(hi.abs()).length();
    support.x + support.y + support.z <= -margin * n.length() * longest
}

/// An orthonormal basis around a unit vector (Duff et al.), in f64.
pub fn basis64(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), DVec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// Upper bound of `cos(axis, v)` over the box of vectors: the smaller of the box-in-frame
/// bound and the bounding-sphere cone bound (§1.5 of the algorithm notes: min of both is
/// tighter than either).
pub fn cos_ub(axis: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let (l, h) = box_in_frame(lo, hi, axis);
    let by_box = cos_ub_z(l, h);
    // Bounding sphere of the box: centre c, radius r; if |c| > r the directions lie in a cone
    // of half-angle asin(r / |c|) about c.
    let c = 0.5 * (lo + hi);
    let r = 0.5 * (hi - lo).length();
    let dc = c.length();
    let by_sphere = if dc > r * (1.0 + 1e-9) && dc > 0.0 {
        let cos_c = (axis.dot(c) / dc).clamp(-1.0, 1.0);
        let sin_c = (1.0 - cos_c * cos_c).max(0.0).sqrt();
        let sin_b = (r / dc).min(1.0);
        let cos_b = (1.0 - sin_b * sin_b).max(0.0).sqrt();
        // cos(max(0, theta_c - theta_b)).
        if cos_c >= cos_b { 1.0 } else { cos_c * cos_b + sin_c * sin_b }
    } else {
        1.0
    };
    by_box.min(by_sphere)
}

/// The largest f32 at most `x` (a cone's cos rounded up would shrink it: near 1 one f32
/// step is an angle of 3e-4 rad).
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

/// A cone of directions: unit axis and cos of the half-angle (-1: the whole sphere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub axis: Vec3,
    pub cos_half: f32,
}

impl Cone {
    pub const SPHERE: Cone = Cone { axis: Vec3::Z, cos_half: -1.0 };

    pub fn of(axis: Vec3) -> Cone {
        Cone { axis, cos_half: 1.0 }
    }

    /// The smallest cone holding both (pbrt-v4's DirectionCone union).
    pub fn union(&self, o: &Cone) -> Cone {
        if self.cos_half <= -1.0 || o.cos_half <= -1.0 {
            return Cone::SPHERE;
        }
        let (a, b) = (self.axis.as_dvec3().normalize(), o.axis.as_dvec3().normalize());
        let theta_a = (self.cos_half as f64).clamp(-1.0, 1.0).acos();
        let theta_b = (o.cos_half as f64).clamp(-1.0, 1.0).acos();
        // atan2 of (|a x b|, a.b): acos of a dot near 1 loses half the digits, and nearly
        // parallel axes (a flat wall's normals) are the common case.
        let theta_d = a.cross(b).length().atan2(a.dot(b));
        if (theta_d + theta_b).min(std::f64::consts::PI) <= theta_a {
            return *self;
        }
        if (theta_d + theta_a).min(std::f64::consts::PI) <= theta_b {
            return *o;
        }
        let theta_o = (theta_a + theta_d + theta_b) / 2.0;
        if theta_o >= std::f64::consts::PI {
            return Cone::SPHERE;
        }
        let w = a.cross(b);
        if w.length_squared() < 1e-24 {
            return Cone::SPHERE;
        }
        let rot = theta_o - theta_a;
        let axis = glam::DQuat::from_axis_angle(w.normalize(), rot) * a;
        // Widen a little for the rounding of the rotation.
        let cos_half = ((theta_o + 1e-6).min(std::f64::consts::PI)).cos();
        Cone { axis: axis.normalize().as_vec3(), cos_half: f32_down(cos_half) }
    }

    /// Upper bound of `cos(n, w)` for a normal `n` in the cone and a direction `w` in the box
    /// of vectors `[lo, hi]`: `cos(max(0, theta_min - half))`.
    pub fn cos_ub_over_box(&self, lo: DVec3, hi: DVec3) -> f64 {
        if self.cos_half <= 0.0 {
            return 1.0;
        }
        let c = cos_ub(self.axis.as_dvec3().normalize(), lo, hi);
        let cb = self.cos_half as f64;
        let sb = (1.0 - cb * cb).max(0.0).sqrt();
        if c >= cb {
            return 1.0;
        }
        let sc = (1.0 - c * c).max(0.0).sqrt();
        (c * cb + sc * sb).min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampling::Rng;
    use shadecut_runtime::{down_f64, up_f64};

    /// The branch-free conversion is the runtime's, bit for bit: zeros of both signs,
    /// subnormals, the ends of the f32 range, infinities, NaN, values on and beside f32
    /// numbers and between them, and random f64 bits.
    #[test]
    fn the_branch_free_outward_conversion_is_the_runtimes() {
        let mut xs: Vec<f64> = vec![0.0, -0.0, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MIN_POSITIVE, 1e-300, -1e-300, 1.0, -1.0];
        for f in [f32::MAX, f32::MIN_POSITIVE, 1e-45, 1e-40, 0.5, 1.0, 3.0e38] {
            let f = f as f64;
            for x in [f, -f, f * (1.0 + 1e-12), f * (1.0 - 1e-12), -f * (1.0 + 1e-12), f * 1.5, f * 2.0] {
                xs.push(x);
            }
        }
        let mut r = Rng::new(3, 1, 4);
        for _ in 0..200_000 {
            let bits = ((r.uniform() as f64 * 4294967296.0) as u64) << 32 | (r.uniform() as f64 * 4294967296.0) as u64;
            xs.push(f64::from_bits(bits));
            xs.push((r.uniform() as f64 - 0.5) * 2.5);
        }
        for x in xs {
            assert_eq!(f32_toward(x, true).to_bits(), up_f64(x).to_bits(), "up of {x:e}");
            assert_eq!(f32_toward(x, false).to_bits(), down_f64(x).to_bits(), "down of {x:e}");
        }
    }

    fn rand_box(r: &mut Rng) -> (DVec3, DVec3) {
        let c = DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 4.0 - 2.0;
        let e = DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 0.8;
        (c - e, c + e)
    }

    fn sample(r: &mut Rng, lo: DVec3, hi: DVec3) -> DVec3 {
        // Corners and faces matter: pick each coordinate at an end a third of the time.
        let pick = |r: &mut Rng, a: f64, b: f64| {
            let u = r.uniform();
            if u < 0.17 { a } else if u < 0.34 { b } else { a + (b - a) * r.uniform() as f64 }
        };
        DVec3::new(pick(r, lo.x, hi.x), pick(r, lo.y, hi.y), pick(r, lo.z, hi.z))
    }

    #[test]
    fn normalized_box_contains_every_f32_normalized_sample_and_is_tight() {
        let mut r = Rng::new(11, 0, 0);
        let mut slack_sum = 0.0;
        let mut n_boxes = 0;
        for _ in 0..500 {
            let (lo, hi) = rand_box(&mut r);
            let b = normalized_box(lo, hi);
            let mut seen_max = [-2.0f32; 3];
            for _ in 0..400 {
                let v = sample(&mut r, lo, hi).as_vec3();
                if v.length() == 0.0 {
                    continue;
                }
                let u = v.normalize();
                for k in 0..3 {
                    assert!(b[k].lo <= u[k] && u[k] <= b[k].hi, "component {k} of {u:?} outside {:?} for box {lo:?} {hi:?}", b[k]);
                    seen_max[k] = seen_max[k].max(u[k]);
                }
            }
            if !(lo.cmple(DVec3::ZERO).all() && hi.cmpge(DVec3::ZERO).all()) {
                for k in 0..3 {
                    slack_sum += (b[k].hi - seen_max[k]) as f64;
                }
                n_boxes += 3;
            }
        }
        // Sampling with corners and faces gets within a small distance of the exact maximum.
        assert!(slack_sum / (n_boxes as f64) < 0.01, "mean gap {}", slack_sum / n_boxes as f64);
    }

    /// A box said to lie below a plane does, for every sampled vector (by the f32 test the
    /// per-light code makes), and the test is exact up to its margin: a box whose support
    /// reaches above the plane is never said to lie below it.
    #[test]
    fn below_plane_holds_for_every_vector_of_the_box() {
        let mut r = Rng::new(15, 0, 0);
        let mut below = 0;
        for _ in 0..4000 {
            let (lo, hi) = rand_box(&mut r);
            let n = (DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0).normalize();
            let corner_max = (0..8).map(|c| DVec3::new(if c & 1 == 0 { lo.x } else { hi.x }, if c & 2 == 0 { lo.y } else { hi.y }, if c & 4 == 0 { lo.z } else { hi.z })).map(|v| n.dot(v)).fold(f64::NEG_INFINITY, f64::max);
            if !below_plane(n, lo, hi, 1e-6) {
                continue;
            }
            below += 1;
            assert!(corner_max < 0.0, "a corner of {lo:?} {hi:?} lies above the plane of {n:?}");
            for _ in 0..100 {
                let v = sample(&mut r, lo, hi);
                assert!(v.as_vec3().dot(n.as_vec3()) <= 0.0, "{v:?} of {lo:?} {hi:?} above the plane of {n:?}");
            }
        }
        assert!(below > 500, "only {below} of 4000 boxes were below their plane");
    }

    #[test]
    fn cosine_bounds_hold_for_cones_and_boxes() {
        let mut r = Rng::new(12, 0, 0);
        for _ in 0..400 {
            let (lo, hi) = rand_box(&mut r);
            let axis = (DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64) * 2.0 - 1.0).normalize();
            let ub = cos_ub(axis, lo, hi);
            for _ in 0..200 {
                let v = sample(&mut r, lo, hi);
                if v.length() > 0.0 {
                    assert!(axis.dot(v.normalize()) <= ub + 1e-12);
                }
            }
        }
    }

    #[test]
    fn cone_union_contains_both_and_bound_covers_members() {
        let mut r = Rng::new(13, 0, 0);
        for _ in 0..300 {
            let mut dirs = Vec::new();
            let base = (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0).normalize();
            let mut cone = Cone::of(base);
            dirs.push(base);
            for _ in 0..5 {
                let d = (base + (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0) * 0.7).normalize();
                cone = cone.union(&Cone::of(d));
                dirs.push(d);
            }
            for d in &dirs {
                if cone.cos_half > -1.0 {
                    assert!(d.dot(cone.axis) >= cone.cos_half - 1e-5, "{d:?} outside {cone:?}");
                }
            }
            let (lo, hi) = rand_box(&mut r);
            let ub = cone.cos_ub_over_box(lo, hi);
            for d in &dirs {
                for _ in 0..30 {
                    let v = sample(&mut r, lo, hi);
                    if v.length() > 0.0 {
                        assert!(d.as_dvec3().dot(v.normalize()) <= ub + 1e-6);
                    }
                }
            }
        }
    }

    /// Nearly parallel members (a flat wall's normals, a sharp view cone): every member lies
    /// inside the union with no tolerance, measured by the robust angle in f64.
    #[test]
    fn cone_union_holds_nearly_parallel_directions_exactly() {
        let angle = |a: DVec3, b: DVec3| a.cross(b).length().atan2(a.dot(b));
        let mut r = Rng::new(14, 0, 0);
        for trial in 0..2000 {
            let spread = [1e-7f32, 1e-6, 1e-5, 1e-4, 1e-3][trial % 5];
            let base = (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0).normalize();
            let mut cone = Cone::of(base);
            let mut dirs = vec![base];
            for _ in 0..6 {
                let d = (base + (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0) * spread).normalize();
                cone = cone.union(&Cone::of(d));
                dirs.push(d);
            }
            let half = (cone.cos_half as f64).acos();
            for d in &dirs {
                let a = angle(d.as_dvec3().normalize(), cone.axis.as_dvec3().normalize());
                assert!(a <= half, "spread {spread}: member at {a} outside half-angle {half}");
            }
        }
    }
}
