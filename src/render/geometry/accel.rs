//! Ray tracing against all shapes of a scene: one obvhs `CwBvh` over triangles and spheres,
//! made from the binary BVH of [`super::bvh_build`].

use glam::{Vec2, Vec3, Vec3A};
use obvhs::Boundable;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;

use super::bvh_build::build_bvh2;
use super::{Geometry, Shape, SurfaceHit, orthogonal_tangent};

/// Primitives per `CwBvh` leaf (obvhs's own builders use at most 3).
const MAX_PRIMS_PER_LEAF: u32 = 3;

/// A primitive as the BVH sees it.
#[derive(Clone, Copy, Debug)]
enum Prim {
    Tri(Triangle),
    Sphere { center: Vec3A, radius: f32 },
}

impl Boundable for Prim {
    fn aabb(&self) -> Aabb {
        match self {
            Prim::Tri(t) => t.aabb(),
            Prim::Sphere { center, radius } => Aabb::new(*center - Vec3A::splat(*radius), *center + Vec3A::splat(*radius)),
        }
    }
}

/// Which shape, and which triangle of it, a primitive is.
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    shape: u32,
    index: u32,
}

/// Where a ray hit, before the surface is worked out.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    prim: u32,
}

pub struct Accel {
    bvh: CwBvh,
    /// Primitives in BVH order, so a leaf's ids index them directly.
    prims: Vec<Prim>,
    refs: Vec<PrimRef>,
    pub shapes: Vec<Shape>,
    bounds_min: Vec3,
    bounds_max: Vec3,
}

impl std::fmt::Debug for Accel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Accel").field("primitives", &self.prims.len()).finish_non_exhaustive()
    }
}

/// The obvhs ray for `o + t d`, t in (0, tmax). A direction component of -0.0 is made +0.0:
/// obvhs takes the ray's octant from `d < 0` (false for -0.0) but its inverse direction from
/// the sign bit (negative), and with the two disagreeing the traversal misses everything
/// (e.g. every ray along `-Vec3::Y`, such as the light paths of a sun straight overhead).
#[inline]
fn make_ray(o: Vec3, d: Vec3, tmax: f32) -> Ray {
    let d = Vec3A::from(d) + Vec3A::ZERO;
    Ray::new(o.into(), d, 0.0, tmax)
}

/// Bytes per primitive at the peak of [`Accel::build`]: the primitive and its reference (in
/// input and in BVH order), its box and centroid, its index, two BVH2 nodes, and its share of
/// the 8-wide nodes (one per two primitives or more) and their index.
pub const BUILD_BYTES_PER_PRIMITIVE: usize = 2 * (std::mem::size_of::<Prim>() + std::mem::size_of::<PrimRef>())
    + std::mem::size_of::<Aabb>()
    + std::mem::size_of::<Vec3A>()
    + 4
    + 2 * std::mem::size_of::<obvhs::bvh2::node::Bvh2Node>()
    + std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>() / 2
    + 4;

impl Accel {
    pub fn build(shapes: Vec<Shape>) -> Accel {
        Accel::build_reporting(shapes, &|_, _| {})
    }

    /// [`Accel::build`], calling `progress(done, total)` as primitives are placed in the tree
    /// (`(0, total)` first).
    pub fn build_reporting(shapes: Vec<Shape>, progress: &dyn Fn(usize, usize)) -> Accel {
        let mut prims = Vec::new();
        let mut refs = Vec::new();
        for (s, shape) in shapes.iter().enumerate() {
            match &shape.geometry {
                Geometry::Mesh(m) => {
                    for (i, t) in m.indices.iter().enumerate() {
                        let [v0, v1, v2] = t.map(|k| Vec3A::from(m.positions[k as usize]));
                        prims.push(Prim::Tri(Triangle { v0, v1, v2 }));
                        refs.push(PrimRef { shape: s as u32, index: i as u32 });
                    }
                }
                Geometry::Sphere(sp) => {
                    prims.push(Prim::Sphere { center: sp.center.into(), radius: sp.radius });
                    refs.push(PrimRef { shape: s as u32, index: 0 });
                }
            }
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in &prims {
            let b = p.aabb();
            lo = lo.min(b.min.into());
            hi = hi.max(b.max.into());
        }
        if prims.is_empty() {
            (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
        }
        progress(0, prims.len());
        let boxes: Vec<Aabb> = prims.iter().map(Boundable::aabb).collect();
        let (bvh2, _) = build_bvh2(&boxes, progress);
        let bvh = bvh2_to_cwbvh(&bvh2, MAX_PRIMS_PER_LEAF, true, false);
        let order: Vec<usize> = bvh.primitive_indices.iter().map(|&i| i as usize).collect();
        let prims = order.iter().map(|&i| prims[i]).collect();
        let refs = order.iter().map(|&i| refs[i]).collect();
        Accel { bvh, prims, refs, shapes, bounds_min: lo, bounds_max: hi }
    }

    pub fn primitive_count(&self) -> usize {
        self.prims.len()
    }

    /// Bytes held for tracing and shading: BVH nodes and indices, the primitives in BVH
    /// order with their references, and the shapes' vertex and index arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of_val;
        let meshes: usize = self.shapes.iter().map(|s| s.geometry.memory_bytes()).sum();
        size_of_val(self.bvh.nodes.as_slice()) + size_of_val(self.bvh.primitive_indices.as_slice()) + size_of_val(self.prims.as_slice()) + size_of_val(self.refs.as_slice()) + meshes
    }

    /// The bounding box of the whole scene.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.bounds_min, self.bounds_max)
    }

    /// Length of the scene's bounding-box diagonal (the unit of scene-relative tolerances).
    pub fn diagonal(&self) -> f32 {
        (self.bounds_max - self.bounds_min).length()
    }

    #[inline]
    fn intersect_prim(&self, ray: &Ray, id: usize) -> f32 {
        match &self.prims[id] {
            Prim::Tri(t) => t.intersect(ray),
            Prim::Sphere { center, radius } => intersect_sphere(ray, *center, *radius),
        }
    }

    /// The closest hit along `o + t d` for t in (0, tmax).
    pub fn closest(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Hit> {
        if self.prims.is_empty() {
            return None;
        }
        let ray = make_ray(o, d, tmax);
        let mut hit = RayHit::none();
        if self.bvh.ray_traverse(ray, &mut hit, |r, id| self.intersect_prim(r, id)) { Some(Hit { t: hit.t, prim: hit.primitive_id }) } else { None }
    }

    /// Whether anything blocks `o + t d` for t in (0, tmax).
    pub fn occluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        if self.prims.is_empty() {
            return false;
        }
        let ray = make_ray(o, d, tmax);
        !self.bvh.ray_traverse_miss(ray, |r, id| self.intersect_prim(r, id))
    }

    /// Whether the segment between two points (already offset off their surfaces) is clear.
    pub fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let len = d.length();
        if !(len > 0.0) {
            return true;
        }
        !self.occluded(a, d / len, len * (1.0 - 1e-4))
    }

    /// The surface at a hit of the ray `o + t d`.
    pub fn surface(&self, o: Vec3, d: Vec3, hit: Hit) -> SurfaceHit {
        let r = self.refs[hit.prim as usize];
        let shape = &self.shapes[r.shape as usize];
        match &shape.geometry {
            Geometry::Sphere(sp) => {
                let p = o + d * hit.t;
                let ng = (p - sp.center).normalize();
                // Re-project onto the sphere: the hit point then carries no error along ng.
                let p = sp.center + ng * sp.radius;
                let phi = ng.z.atan2(ng.x);
                let u = (phi / std::f32::consts::TAU).rem_euclid(1.0);
                let v = ng.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
                let dpdu = orthogonal_tangent(Vec3::new(-ng.z, 0.0, ng.x), ng);
                SurfaceHit { t: hit.t, p, ng, n: ng, dpdu, uv: Vec2::new(u, v), shape: r.shape, front: d.dot(ng) < 0.0 }
            }
            Geometry::Mesh(m) => {
                let tri = m.indices[r.index as usize];
                let [i0, i1, i2] = tri.map(|k| k as usize);
                let (v0, v1, v2) = (m.positions[i0], m.positions[i1], m.positions[i2]);
                let (b1, b2) = barycentric(o, d, v0, v1, v2);
                let b0 = 1.0 - b1 - b2;
                let p = v0 * b0 + v1 * b1 + v2 * b2;
                let e1 = v1 - v0;
                let e2 = v2 - v0;
                let ng = e1.cross(e2).normalize_or_zero();
                let mut n = if m.normals.is_empty() { ng } else { (m.normals[i0] * b0 + m.normals[i1] * b1 + m.normals[i2] * b2).normalize_or_zero() };
                if n == Vec3::ZERO || !n.is_finite() {
                    n = ng;
                } else if n.dot(ng) < 0.0 {
                    // Vertex normals opposite the winding: the winding decides the front side.
                    n = -n;
                }
                let (uv, dpdu_raw) = if m.uvs.is_empty() {
                    (Vec2::new(b1, b2), e1)
                } else {
                    let (t0, t1, t2) = (m.uvs[i0], m.uvs[i1], m.uvs[i2]);
                    let (du1, du2) = (t1 - t0, t2 - t0);
                    let det = du1.x * du2.y - du1.y * du2.x;
                    let dpdu = if det.abs() > 1e-12 { (e1 * du2.y - e2 * du1.y) / det } else { e1 };
                    (t0 * b0 + t1 * b1 + t2 * b2, dpdu)
                };
                let dpdu = orthogonal_tangent(dpdu_raw, n);
                SurfaceHit { t: hit.t, p, ng, n, dpdu, uv, shape: r.shape, front: d.dot(ng) < 0.0 }
            }
        }
    }

    /// Closest hit and its surface.
    pub fn trace(&self, o: Vec3, d: Vec3) -> Option<SurfaceHit> {
        self.closest(o, d, f32::INFINITY).map(|h| self.surface(o, d, h))
    }
}

/// Barycentric weights (of v1, v2) of the point where the ray crosses the triangle's plane.
fn barycentric(o: Vec3, d: Vec3, v0: Vec3, v1: Vec3, v2: Vec3) -> (f32, f32) {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let pvec = d.cross(e2);
    let det = e1.dot(pvec);
    if det == 0.0 {
        return (0.0, 0.0);
    }
    let inv = 1.0 / det;
    let tvec = o - v0;
    let u = tvec.dot(pvec) * inv;
    let q = tvec.cross(e1);
    let v = d.dot(q) * inv;
    let u = u.clamp(0.0, 1.0);
    let v = v.clamp(0.0, 1.0 - u);
    (u, v)
}

/// Ray-sphere in f64 (the discriminant cancels badly in f32 for small spheres far away).
fn intersect_sphere(ray: &Ray, center: Vec3A, radius: f32) -> f32 {
    let o = (ray.origin - center).as_dvec3();
    let d = ray.direction.as_dvec3();
    let a = d.length_squared();
    let b = o.dot(d);
    let c = o.length_squared() - (radius as f64) * (radius as f64);
    let disc = b * b - a * c;
    if disc < 0.0 {
        return f32::INFINITY;
    }
    let s = disc.sqrt();
    // Stable roots: q = -(b + sign(b) s).
    let q = -(b + s.copysign(b));
    let (mut t0, mut t1) = (q / a, c / q);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    for t in [t0, t1] {
        let t = t as f32;
        if t > ray.tmin && t <= ray.tmax && t > 1e-5 * (1.0 + radius) {
            return t;
        }
    }
    f32::INFINITY
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::geometry::{Mesh, Sphere};
    use crate::render::sampling::Rng;

    fn shape(geometry: Geometry) -> Shape {
        Shape { name: "s".into(), geometry, material: 0, emission: None }
    }

    #[test]
    fn closest_hit_matches_brute_force() {
        let mut rng = Rng::new(1, 0, 0);
        let mut shapes = Vec::new();
        for _ in 0..60 {
            let c = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - 2.0;
            let mut m = Mesh::cube();
            m.transform(&glam::Mat4::from_scale_rotation_translation(Vec3::splat(0.1 + 0.2 * rng.uniform()), glam::Quat::from_rotation_y(rng.uniform() * 6.0), c));
            shapes.push(shape(Geometry::Mesh(m)));
        }
        shapes.push(shape(Geometry::Sphere(Sphere { center: Vec3::new(0.5, 0.2, -0.3), radius: 0.4 })));
        let accel = Accel::build(shapes.clone());
        for k in 0..2000 {
            let mut r = Rng::new(2, 0, k);
            let o = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 6.0 - 3.0;
            let d = (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0).normalize();
            let got = accel.closest(o, d, f32::INFINITY).map(|h| h.t);
            let ray = Ray::new_inf(o.into(), d.into());
            let mut best = f32::INFINITY;
            for (i, p) in accel.prims.iter().enumerate() {
                let _ = p;
                best = best.min(accel.intersect_prim(&ray, i));
            }
            match got {
                Some(t) => assert!((t - best).abs() <= 1e-5 * (1.0 + best), "ray {k}: {t} vs {best}"),
                None => assert!(best.is_infinite(), "ray {k}: missed, brute force hit at {best}"),
            }
            assert_eq!(accel.occluded(o, d, f32::INFINITY), best.is_finite());
        }
    }

    #[test]
    fn sphere_surface_is_on_the_sphere_with_outward_normal() {
        let accel = Accel::build(vec![shape(Geometry::Sphere(Sphere { center: Vec3::new(0.0, 0.0, -5.0), radius: 1.0 }))]);
        let s = accel.trace(Vec3::ZERO, Vec3::new(0.1, 0.05, -1.0).normalize()).expect("hit");
        assert!(((s.p - Vec3::new(0.0, 0.0, -5.0)).length() - 1.0).abs() < 1e-6);
        assert!(s.front && s.ng.z > 0.0);
        assert!(s.dpdu.dot(s.n).abs() < 1e-5);
    }

    #[test]
    fn quad_front_side_follows_the_winding() {
        let accel = Accel::build(vec![shape(Geometry::Mesh(Mesh::rectangle()))]);
        let from_front = accel.trace(Vec3::new(0.2, 0.1, 2.0), -Vec3::Z).expect("hit");
        assert!(from_front.front && from_front.ng == Vec3::Z);
        assert!((from_front.p - Vec3::new(0.2, 0.1, 0.0)).length() < 1e-6);
        let from_back = accel.trace(Vec3::new(0.2, 0.1, -2.0), Vec3::Z).expect("hit");
        assert!(!from_back.front);
        assert!(accel.trace(Vec3::new(1.5, 0.1, 2.0), -Vec3::Z).is_none());
    }
}
