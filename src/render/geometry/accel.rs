//! Ray tracing against all shapes of a scene: one obvhs `CwBvh` over triangles and spheres,
//! made from the binary BVH of [`super::bvh_build`].
//!
//! Two layouts, chosen by the scene's size:
//! - **Inline**, for scenes of up to [`INLINE_PRIMITIVES_UP_TO`] triangles and spheres: a copy
//!   of each primitive in BVH order (64 bytes: a triangle's three vertices), which a ray reads
//!   in one cache line.
//! - **Compact**, for larger ones: a primitive is a reference into its shape (12 bytes), and a
//!   ray reads the triangle's vertices from the shape's mesh, where a fur strand's or a mesh's
//!   shared vertices are stored once. A mesh whose triangles come in pairs that share an edge
//!   ([`Mesh::paired`]: a fur ribbon's segments) gives one primitive per pair, which halves the
//!   BVH and its build's peak (obvhs's 8-wide conversion holds 7 decisions per binary node).
//!
//! The inline copy made path tracing the bunny 5-8% faster than references (docs/PERFORMANCE.md,
//! "Geometry memory"); it is worth its 64 bytes a triangle only while the scene is small.
use glam::{Vec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use rayon::prelude::*;

use super::bvh_build::build_bvh2;
use super::{Geometry, Mesh, Shape, SurfaceHit, orthogonal_tangent};

/// Primitives per `CwBvh` leaf (obvhs's own builders use at most 3).
const MAX_PRIMS_PER_LEAF: u32 = 3;

/// Scenes with at most this many primitives hold a copy of each in BVH order (at most 256 MiB).
pub const INLINE_PRIMITIVES_UP_TO: usize = 1 << 22;

/// A primitive as a ray reads it in the inline layout.
#[derive(Clone, Copy, Debug)]
enum Prim {
    Tri(Triangle),
    Sphere { center: Vec3A, radius: f32 },
}

impl Prim {
    #[inline]
    fn intersect(&self, ray: &Ray) -> f32 {
        match self {
            Prim::Tri(t) => t.intersect(ray),
            Prim::Sphere { center, radius } => intersect_sphere(ray, *center, *radius),
        }
    }
}

/// A primitive as the shape's triangle `first` (and `first + 1` when `pair`), or the shape's
/// sphere.
#[derive(Clone, Copy, Debug)]
struct PrimRef {
    shape: u32,
    first: u32,
    pair: bool,
}

/// Where a ray hit, before the surface is worked out.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    prim: u32,
}

pub struct Accel {
    bvh: CwBvh,
    /// The primitives in BVH order, so that a leaf's ids index them directly.
    refs: Vec<PrimRef>,
    /// Their copies, in the same order, in the inline layout.
    inline: Option<Vec<Prim>>,
    pub shapes: Vec<Shape>,
    bounds_min: Vec3,
    bounds_max: Vec3,
}

impl std::fmt::Debug for Accel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Accel").field("primitives", &self.refs.len()).finish_non_exhaustive()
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

/// Bytes per primitive at the peak of [`Accel::build`], beside the meshes: the phase that holds
/// the most of
/// - the BVH2 build: each primitive's box, centroid and index and two BVH2 nodes;
/// - obvhs's conversion to 8 wide: the BVH2, 7 decisions per BVH2 node, and the 8-wide nodes
///   (one per two primitives or more) with their index;
/// - the reordering: the references in both orders, the 8-wide nodes and the inline copies.
pub const BUILD_BYTES_PER_PRIMITIVE: usize = {
    use std::mem::size_of;
    let reference = size_of::<PrimRef>();
    let bvh2_node = size_of::<obvhs::bvh2::node::Bvh2Node>();
    let bvh2 = 2 * bvh2_node + 4;
    let cwbvh = size_of::<obvhs::cwbvh::node::CwBvhNode>() / 2 + 4;
    let build = size_of::<Aabb>() + size_of::<Vec3A>() + bvh2;
    let convert = bvh2 + 2 * 7 * size_of::<obvhs::cwbvh::bvh2_to_cwbvh::Decision>() + cwbvh;
    let reorder = 2 * reference + cwbvh + size_of::<Prim>();
    let peak = if build > convert { build } else { convert };
    if peak > reorder { peak } else { reorder }
};

impl Accel {
    pub fn build(shapes: Vec<Shape>) -> Accel {
        Accel::build_reporting(shapes, &|_, _| {})
    }

    /// [`Accel::build`], calling `progress(done, total)` as primitives are placed in the tree
    /// (`(0, total)` first).
    pub fn build_reporting(shapes: Vec<Shape>, progress: &(dyn Fn(usize, usize) + Sync)) -> Accel {
        Accel::build_laid_out(shapes, progress, INLINE_PRIMITIVES_UP_TO)
    }

    /// [`Accel::build`] in the compact layout whatever the size: the layout of a scene above
    /// [`INLINE_PRIMITIVES_UP_TO`], for tests and measurements at a small scale.
    pub fn build_compact(shapes: Vec<Shape>) -> Accel {
        Accel::build_laid_out(shapes, &|_, _| {}, 0)
    }

    /// [`Accel::build_reporting`], in the inline layout when there are at most `inline_up_to`
    /// primitives (each triangle of a paired mesh counted).
    fn build_laid_out(shapes: Vec<Shape>, progress: &(dyn Fn(usize, usize) + Sync), inline_up_to: usize) -> Accel {
        let triangles_and_spheres: usize = shapes.iter().map(|s| s.geometry.primitive_count()).sum();
        let compact = triangles_and_spheres > inline_up_to;
        let refs = primitive_refs(&shapes, compact);
        let boxes: Vec<Aabb> = refs.par_iter().map(|&r| primitive_box(&shapes, r)).collect();
        let (lo, hi) = boxes.iter().fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), b| (lo.min(b.min.into()), hi.max(b.max.into())));
        let (lo, hi) = if refs.is_empty() { (Vec3::ZERO, Vec3::ZERO) } else { (lo, hi) };
        progress(0, refs.len());
        // Made again after the conversion, whose peak is the build's: not held through it.
        drop(refs);
        let (bvh2, _) = build_bvh2(&boxes, progress);
        drop(boxes);
        let mut bvh = bvh2_to_cwbvh(&bvh2, MAX_PRIMS_PER_LEAF, true, false);
        drop(bvh2);
        // obvhs reserves a node per primitive; a tree uses about one per five.
        bvh.nodes.shrink_to_fit();
        let input_order = primitive_refs(&shapes, compact);
        let refs: Vec<PrimRef> = bvh.primitive_indices.iter().map(|&i| input_order[i as usize]).collect();
        drop(input_order);
        // The references are in BVH order now: a leaf's ids index them, and nothing reads the
        // permutation again.
        bvh.primitive_indices = Vec::new();
        let inline = (!compact).then(|| refs.iter().map(|&r| inline_prim(&shapes, r)).collect());
        Accel { bvh, refs, inline, shapes, bounds_min: lo, bounds_max: hi }
    }

    pub fn primitive_count(&self) -> usize {
        self.refs.len()
    }

    /// The triangles of every mesh (a fur ribbon segment's two among them: one primitive).
    pub fn triangle_count(&self) -> usize {
        self.shapes.iter().map(|s| if let Geometry::Mesh(m) = &s.geometry { m.indices.len() } else { 0 }).sum()
    }

    /// Bytes held for tracing and shading: BVH nodes, the primitives' references in BVH order
    /// (and their inline copies), and the shapes' vertex and index arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of_val;
        let meshes: usize = self.shapes.iter().map(|s| s.geometry.memory_bytes()).sum();
        size_of_val(self.bvh.nodes.as_slice()) + size_of_val(self.bvh.primitive_indices.as_slice()) + size_of_val(self.refs.as_slice()) + self.inline.as_ref().map_or(0, |p| size_of_val(p.as_slice())) + meshes
    }

    /// The bounding box of the whole scene.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.bounds_min, self.bounds_max)
    }

    /// Length of the scene's bounding-box diagonal (the unit of scene-relative tolerances).
    pub fn diagonal(&self) -> f32 {
        (self.bounds_max - self.bounds_min).length()
    }

    /// The ray's distance to primitive `id` (in BVH order), read from its shape.
    #[inline]
    fn intersect_shared(&self, ray: &Ray, id: usize) -> f32 {
        let r = self.refs[id];
        match &self.shapes[r.shape as usize].geometry {
            Geometry::Mesh(m) => {
                let t = triangle(m, r.first).intersect(ray);
                if r.pair { t.min(triangle(m, r.first + 1).intersect(ray)) } else { t }
            }
            Geometry::Sphere(s) => intersect_sphere(ray, s.center.into(), s.radius),
        }
    }

    /// The closest hit along `o + t d` for t in (0, tmax).
    pub fn closest(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Hit> {
        if self.refs.is_empty() {
            return None;
        }
        let ray = make_ray(o, d, tmax);
        let mut hit = RayHit::none();
        let found = match &self.inline {
            Some(prims) => self.bvh.ray_traverse(ray, &mut hit, |r, id| prims[id].intersect(r)),
            None => self.bvh.ray_traverse(ray, &mut hit, |r, id| self.intersect_shared(r, id)),
        };
        found.then_some(Hit { t: hit.t, prim: hit.primitive_id })
    }

    /// Whether anything blocks `o + t d` for t in (0, tmax).
    pub fn occluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        if self.refs.is_empty() {
            return false;
        }
        let ray = make_ray(o, d, tmax);
        let missed = match &self.inline {
            Some(prims) => self.bvh.ray_traverse_miss(ray, |r, id| prims[id].intersect(r)),
            None => self.bvh.ray_traverse_miss(ray, |r, id| self.intersect_shared(r, id)),
        };
        !missed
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
                let mut index = r.first;
                if r.pair {
                    // The hit is on whichever of the two triangles gives its distance.
                    let ray = make_ray(o, d, f32::INFINITY);
                    if triangle(m, r.first + 1).intersect(&ray).to_bits() == hit.t.to_bits() {
                        index += 1;
                    }
                }
                let [i0, i1, i2] = m.indices[index as usize].map(|k| k as usize);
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

/// Triangle `index` of `m`, as obvhs intersects it.
#[inline]
fn triangle(m: &Mesh, index: u32) -> Triangle {
    let [v0, v1, v2] = m.indices[index as usize].map(|k| Vec3A::from(m.positions[k as usize]));
    Triangle { v0, v1, v2 }
}

/// The box around one primitive.
fn primitive_box(shapes: &[Shape], r: PrimRef) -> Aabb {
    match &shapes[r.shape as usize].geometry {
        Geometry::Mesh(m) if r.pair => obvhs::Boundable::aabb(&triangle(m, r.first)).union(&obvhs::Boundable::aabb(&triangle(m, r.first + 1))),
        Geometry::Mesh(m) => obvhs::Boundable::aabb(&triangle(m, r.first)),
        Geometry::Sphere(s) => {
            let (c, radius) = (Vec3A::from(s.center), Vec3A::splat(s.radius));
            Aabb::new(c - radius, c + radius)
        }
    }
}

/// The primitives of `shapes` in input order: a paired mesh's quads as one each in the compact
/// layout.
fn primitive_refs(shapes: &[Shape], compact: bool) -> Vec<PrimRef> {
    let mut refs = Vec::new();
    for (s, geometry) in shapes.iter().map(|s| &s.geometry).enumerate() {
        let shape = s as u32;
        match geometry {
            Geometry::Mesh(m) if compact && m.paired => {
                let n = m.indices.len() as u32;
                refs.extend((0..n).step_by(2).map(|first| PrimRef { shape, first, pair: first + 1 < n }));
            }
            Geometry::Mesh(m) => refs.extend((0..m.indices.len() as u32).map(|first| PrimRef { shape, first, pair: false })),
            Geometry::Sphere(_) => refs.push(PrimRef { shape, first: 0, pair: false }),
        }
    }
    refs
}

/// The inline copy of one primitive.
fn inline_prim(shapes: &[Shape], r: PrimRef) -> Prim {
    match &shapes[r.shape as usize].geometry {
        Geometry::Mesh(m) => Prim::Tri(triangle(m, r.first)),
        Geometry::Sphere(s) => Prim::Sphere { center: s.center.into(), radius: s.radius },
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
    use crate::render::geometry::Sphere;
    use crate::render::sampling::Rng;

    fn shape(geometry: Geometry) -> Shape {
        Shape { name: "s".into(), geometry, material: 0, emission: None }
    }

    #[test]
    fn both_layouts_find_the_brute_force_hit() {
        let mut rng = Rng::new(1, 0, 0);
        let mut shapes = Vec::new();
        for k in 0..60 {
            let c = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - 2.0;
            let mut m = Mesh::cube();
            m.transform(&glam::Mat4::from_scale_rotation_translation(Vec3::splat(0.1 + 0.2 * rng.uniform()), glam::Quat::from_rotation_y(rng.uniform() * 6.0), c));
            // A cube's faces are consecutive pairs of triangles; half of them are held as pairs.
            m.paired = k % 2 == 0;
            shapes.push(shape(Geometry::Mesh(m)));
        }
        let mut base = Mesh::rectangle();
        base.transform(&glam::Mat4::from_scale(Vec3::splat(2.0)));
        let fur = crate::render::geometry::fur::grow(&base, &crate::render::geometry::fur::FurParams { strands: 3000, length: 1.0, width: 0.05, segments: 4, droop: 0.3, seed: 1 });
        assert!(fur.paired);
        shapes.push(shape(Geometry::Mesh(fur)));
        shapes.push(shape(Geometry::Sphere(Sphere { center: Vec3::new(0.5, 0.2, -0.3), radius: 0.4 })));
        let inline = Accel::build_laid_out(shapes.clone(), &|_, _| {}, usize::MAX);
        let compact = Accel::build_laid_out(shapes, &|_, _| {}, 0);
        assert!(inline.inline.is_some() && compact.inline.is_none());
        assert!(compact.primitive_count() < inline.primitive_count(), "pairs are one primitive each");
        let (mut hits, mut ties) = (0, 0);
        for k in 0..4000 {
            let mut r = Rng::new(2, 0, k);
            let o = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 6.0 - 3.0;
            let d = (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0).normalize();
            let ray = Ray::new_inf(o.into(), d.into());
            let mut best = f32::INFINITY;
            for i in 0..compact.primitive_count() {
                best = best.min(compact.intersect_shared(&ray, i));
            }
            for accel in [&inline, &compact] {
                match accel.closest(o, d, f32::INFINITY) {
                    Some(h) => assert_eq!(h.t.to_bits(), best.to_bits(), "ray {k}: {} vs {best}", h.t),
                    None => assert!(best.is_infinite(), "ray {k}: missed, brute force hit at {best}"),
                }
                assert_eq!(accel.occluded(o, d, f32::INFINITY), best.is_finite());
            }
            // The same surface, unless the ray met two triangles at one distance (an edge).
            if let (Some(a), Some(b)) = (inline.trace(o, d), compact.trace(o, d)) {
                hits += 1;
                if a.ng == b.ng {
                    assert_eq!((a.p, a.n, a.uv, a.shape, a.front), (b.p, b.n, b.uv, b.shape, b.front), "ray {k}");
                } else {
                    ties += 1;
                }
            }
        }
        assert!(hits > 1000 && ties * 100 <= hits, "{hits} hits, {ties} on edges");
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
