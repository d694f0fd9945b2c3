//! Generated objects: closed, smooth triangle meshes made from a few numbers (an object kind,
//! a level of detail and a seed) instead of a file, so that a scene can hold hundreds of
//! thousands of triangles that nothing has to store or download (scenes/tableau-paper.toml).
//!
//! Every object is a tessellated parametric surface `p(u, v)` on a grid of `2 detail` columns
//! (u, around the y axis, wrapping) by `detail` rows (v): a `sphere`, a `blob` (a sphere
//! displaced by random bumps: a lumpy, bunny-like body), a `vase` (a closed solid of
//! revolution with a random profile and ribs) and a `torus` (lying flat, with a random ripple
//! of its tube). Rows 0 and `detail` of the sphere, blob and vase are poles (one point each),
//! where each quad keeps only its one non-degenerate triangle.
//!
//! Invariants: the same parameters give the same triangles bit for bit (one sequential pass,
//! f32 arithmetic in a fixed order, the seeded [`Rng`]); the triangle count depends on the
//! kind and the detail only ([`triangle_count`], checked against the memory budget before
//! anything is made); the winding is counter-clockwise seen from outside (the front side);
//! vertex normals are the area-weighted face normals summed over every copy of a vertex
//! (the seam column and the poles are duplicated for their texture coordinates, not for
//! their normals), so the shading is smooth across the seam; `S` = u runs around the y axis,
//! so `dPdu` is the brushing direction of an anisotropic material; the object stands on
//! y = 0 (its lowest vertex), its axis the y axis.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

use super::Mesh;
use crate::render::sampling::{Rng, mix64};

/// The kinds of generated object.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Object {
    /// The unit sphere (radius 1, centre (0, 1, 0)); the seed changes nothing.
    Sphere,
    /// The unit sphere displaced along its normals by twelve random bumps and dents.
    Blob,
    /// A closed vase of revolution: random lip, neck, belly and foot radii, height 2, ribs.
    Vase,
    /// A torus of major radius 1 lying in the xz plane, its tube's radius rippling.
    Torus,
}

impl Object {
    pub const NAMES: [&'static str; 4] = ["sphere", "blob", "vase", "torus"];

    pub fn parse(name: &str) -> Option<Object> {
        match name {
            "sphere" => Some(Object::Sphere),
            "blob" => Some(Object::Blob),
            "vase" => Some(Object::Vase),
            "torus" => Some(Object::Torus),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        Object::NAMES[self as usize]
    }

    /// Whether the first and last rows are poles (else v wraps, as on the torus).
    fn has_poles(self) -> bool {
        self != Object::Torus
    }
}

/// The smallest and largest `detail`: 3 rows make the coarsest closed object; 2048 makes
/// about 16.8 million triangles.
pub const DETAIL_RANGE: std::ops::RangeInclusive<u32> = 3..=2048;

/// What a generated object is made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GeneratedParams {
    pub object: Object,
    /// Rows of the grid (v); there are twice as many columns (u).
    pub detail: u32,
    pub seed: u64,
}

/// The number of triangles [`generate`] makes: 4 d (d - 1) with poles, 4 d² for the torus.
pub fn triangle_count(object: Object, detail: u32) -> u64 {
    let d = detail as u64;
    if object.has_poles() { 4 * d * (d.saturating_sub(1)) } else { 4 * d * d }
}

/// The number of vertices [`generate`] makes: (2 d + 1) (d + 1).
pub fn vertex_count(detail: u32) -> u64 {
    let d = detail as u64;
    (2 * d + 1) * (d + 1)
}

/// The object's mesh in object space (see the module doc). `p.detail` must lie in
/// [`DETAIL_RANGE`] (the scene loader checks it); a smaller one is raised to 3.
pub fn generate(p: &GeneratedParams) -> Mesh {
    let d = p.detail.max(*DETAIL_RANGE.start()) as usize;
    let (nu, nv) = (2 * d, d);
    let surface = Surface::new(p);
    let mut mesh = Mesh::default();
    mesh.positions.reserve((nu + 1) * (nv + 1));
    mesh.uvs.reserve((nu + 1) * (nv + 1));
    for j in 0..=nv {
        let v = j as f32 / nv as f32;
        for i in 0..=nu {
            let u = i as f32 / nu as f32;
            // The seam column repeats column 0 exactly, and a pole row is one point.
            let (us, vs) = (if i == nu { 0.0 } else { u }, v);
            let at_pole = p.object.has_poles() && (j == 0 || j == nv);
            mesh.positions.push(surface.point(if at_pole { 0.0 } else { us }, vs));
            mesh.uvs.push(Vec2::new(u, v));
        }
    }
    let index = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    mesh.indices.reserve(triangle_count(p.object, d as u32) as usize);
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, e) = (index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j + 1));
            let top_pole = p.object.has_poles() && j == 0;
            let bottom_pole = p.object.has_poles() && j == nv - 1;
            if !top_pole {
                mesh.indices.push([a, b, c]);
            }
            if !bottom_pole {
                mesh.indices.push([a, c, e]);
            }
        }
    }
    // A cell's two triangles are consecutive (a pole cell has one, which pairs it with a
    // neighbour's: still correct).
    mesh.paired = true;
    mesh.normals = welded_normals(&mesh, nu, nv, p.object.has_poles());
    stand_on_floor(&mut mesh);
    mesh
}

/// Vertex normals: area-weighted face normals summed per welded vertex (the seam column is
/// column 0, a pole row one vertex, and on the torus the last row is row 0), then copied back
/// to every duplicate.
fn welded_normals(mesh: &Mesh, nu: usize, nv: usize, poles: bool) -> Vec<Vec3> {
    let weld = |k: usize| -> usize {
        let (i, j) = (k % (nu + 1), k / (nu + 1));
        let j = if !poles && j == nv { 0 } else { j };
        if poles && (j == 0 || j == nv) { j * nu } else { j * nu + i % nu }
    };
    let mut sum = vec![Vec3::ZERO; nu * (nv + 1)];
    for t in &mesh.indices {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &k in t {
            sum[weld(k as usize)] += n;
        }
    }
    (0..mesh.positions.len()).map(|k| sum[weld(k)].normalize_or(Vec3::Y)).collect()
}

/// Moves the mesh up or down so that its lowest vertex is at y = 0.
fn stand_on_floor(mesh: &mut Mesh) {
    let low = mesh.positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    if low.is_finite() {
        for p in &mut mesh.positions {
            p.y -= low;
        }
    }
}

/// One random bump of the blob: `height * exp((cos(angle to axis) - 1) / width)`.
#[derive(Clone, Copy, Debug)]
struct Bump {
    axis: Vec3,
    height: f32,
    width: f32,
}

/// The random choices of one object, drawn once from the seed.
#[derive(Clone, Debug)]
enum Surface {
    Sphere,
    Blob { bumps: Vec<Bump> },
    /// Radii at the profile's knots (lip, neck, belly, foot), the belly's height along the
    /// profile, and the ribs (count and depth).
    Vase { radii: [f32; 4], belly: f32, ribs: f32, rib_depth: f32 },
    /// The tube's radius, its ripple (waves around the ring, depth and phase).
    Torus { tube: f32, waves: f32, depth: f32, phase: f32 },
}

impl Surface {
    fn new(p: &GeneratedParams) -> Surface {
        let mut rng = Rng::new(p.seed, mix64(0x6e6e_7261_7465_6400 ^ p.object as u64), 0);
        let mut range = |lo: f32, hi: f32| lo + (hi - lo) * rng.uniform();
        match p.object {
            Object::Sphere => Surface::Sphere,
            Object::Blob => {
                let bumps = (0..12)
                    .map(|k| {
                        let (z, phi) = (range(-1.0, 1.0), range(0.0, TAU));
                        let r = (1.0 - z * z).max(0.0).sqrt();
                        // The first four are the big lobes (body, head, ears); the rest small.
                        let height = if k < 4 { range(0.15, 0.45) } else { range(-0.12, 0.18) };
                        Bump { axis: Vec3::new(r * phi.cos(), z, r * phi.sin()), height, width: range(0.06, 0.35) }
                    })
                    .collect();
                Surface::Blob { bumps }
            }
            Object::Vase => {
                let radii = [range(0.25, 0.4), range(0.14, 0.26), range(0.45, 0.7), range(0.3, 0.45)];
                Surface::Vase { radii, belly: range(0.5, 0.75), ribs: range(8.0, 24.0).floor(), rib_depth: range(0.0, 0.015) }
            }
            Object::Torus => Surface::Torus { tube: range(0.25, 0.4), waves: range(3.0, 9.0).floor(), depth: range(0.05, 0.2), phase: range(0.0, TAU) },
        }
    }

    /// The point at (u, v) in [0, 1]²: u around the y axis, v from the top (0) down (1); on
    /// the torus v goes around the tube.
    fn point(&self, u: f32, v: f32) -> Vec3 {
        let phi = TAU * u;
        let (sp, cp) = phi.sin_cos();
        match self {
            Surface::Sphere | Surface::Blob { .. } => {
                let (st, ct) = (PI * v).sin_cos();
                let dir = Vec3::new(st * cp, ct, st * sp);
                let r = match self {
                    Surface::Blob { bumps } => (1.0 + bumps.iter().map(|b| b.height * ((dir.dot(b.axis) - 1.0) / b.width).exp()).sum::<f32>()).max(0.3),
                    _ => 1.0,
                };
                dir * r
            }
            Surface::Vase { radii, belly, ribs, rib_depth } => {
                // Knots along the profile: lip at the top, neck, belly, foot at the bottom,
                // joined by smoothsteps (zero slope at each knot).
                let knots = [(0.0, radii[0]), (0.15, radii[1]), (*belly, radii[2]), (1.0, radii[3])];
                let k = knots.windows(2).position(|w| v <= w[1].0).unwrap_or(2);
                let ((t0, r0), (t1, r1)) = (knots[k], knots[k + 1]);
                let s = ((v - t0) / (t1 - t0)).clamp(0.0, 1.0);
                let body = r0 + (r1 - r0) * s * s * (3.0 - 2.0 * s);
                // Quarter-round rims: the top and bottom close flat, without a crease.
                let e = 0.03;
                let rim = |x: f32| {
                    let x = (x / e).min(1.0);
                    (x * (2.0 - x)).sqrt()
                };
                let radius = (body + rib_depth * (ribs * phi).cos()) * rim(v) * rim(1.0 - v);
                Vec3::new(radius * cp, 2.0 * (1.0 - v), radius * sp)
            }
            Surface::Torus { tube, waves, depth, phase } => {
                let r = tube * (1.0 + depth * (waves * phi + phase).sin());
                let (sq, cq) = (TAU * v).sin_cos();
                let ring = 1.0 + r * cq;
                Vec3::new(ring * cp, -r * sq, ring * sp)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn each_object() -> impl Iterator<Item = Object> {
        Object::NAMES.iter().map(|n| Object::parse(n).unwrap())
    }

    #[test]
    fn counts_match_the_closed_forms_and_faces_point_outwards() {
        for object in each_object() {
            for detail in [3, 4, 17] {
                let m = generate(&GeneratedParams { object, detail, seed: 5 });
                assert_eq!(m.indices.len() as u64, triangle_count(object, detail), "{object:?} {detail}");
                assert_eq!(m.positions.len() as u64, vertex_count(detail));
                assert_eq!((m.normals.len(), m.uvs.len()), (m.positions.len(), m.positions.len()));
            }
            // Outwards: a positive enclosed volume; and (the blob is not star-shaped about
            // its axis) faces away from the axis point at their height, or from the ring.
            let m = generate(&GeneratedParams { object, detail: 40, seed: 5 });
            let volume: f32 = m.indices.iter().map(|t| t.map(|i| m.positions[i as usize])).map(|[a, b, c]| a.dot(b.cross(c)) / 6.0).sum();
            assert!(volume > 0.0, "{object:?}: volume {volume}");
            let centre_y = m.positions.iter().map(|p| p.y).fold(0.0, f32::max) / 2.0;
            let mut outward = 0;
            for t in &m.indices {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                let centroid = (a + b + c) / 3.0;
                let ng = (b - a).cross(c - a);
                let inner = match object {
                    Object::Torus => Vec3::new(centroid.x, 0.0, centroid.z).normalize_or_zero() + Vec3::Y * centre_y,
                    _ => Vec3::new(0.0, centroid.y, 0.0),
                };
                outward += (ng.dot(centroid - inner) > 0.0) as usize;
                assert!(ng.length() > 0.0, "{object:?}: a degenerate triangle");
            }
            if object != Object::Blob {
                assert!(outward as f32 > 0.97 * m.indices.len() as f32, "{object:?}: {outward} of {} face outwards", m.indices.len());
            }
            let low = m.positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
            assert_eq!(low, 0.0, "{object:?} stands on y = 0");
        }
    }

    #[test]
    fn the_seam_is_smooth() {
        let m = generate(&GeneratedParams { object: Object::Blob, detail: 8, seed: 1 });
        for j in 0..=8usize {
            let (first, last) = (j * 17, j * 17 + 16);
            assert_eq!(m.positions[first], m.positions[last]);
            assert_eq!(m.normals[first], m.normals[last]);
        }
    }
}
