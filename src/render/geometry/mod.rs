//! Geometry: the shapes a scene is made of, as triangle meshes and analytic spheres, and the
//! BVH ([`accel`]) that traces rays against them.

pub mod accel;
pub mod bvh_build;
pub mod fur;
pub mod generated;
pub mod mesh;

use glam::{Mat4, Vec2, Vec3};

/// A triangle mesh in world space. `normals` and `uvs` are per vertex, or empty.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub indices: Vec<[u32; 3]>,
    /// Triangles `2k` and `2k + 1` are the two halves of one quad (a fur ribbon's segment, a
    /// grid's cell), so a large scene's BVH may hold them as one primitive (`accel`). Any
    /// pairing is correct; this one keeps the pair's box tight.
    pub paired: bool,
}

impl Mesh {
    /// Applies `m` to positions and (by the inverse transpose) to normals.
    pub fn transform(&mut self, m: &Mat4) {
        let normal_m = m.inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = normal_m.transform_vector3(*n).normalize_or_zero();
        }
        // A mirroring transform flips the winding, hence the front side: keep it.
        if m.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// The canonical rectangle [-1,1]^2 in the z = 0 plane, normal +z, uv (0,0) at (-1,-1).
    pub fn rectangle() -> Mesh {
        let positions = vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 0.0), Vec3::new(-1.0, 1.0, 0.0)];
        Mesh { positions, normals: vec![], uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)], indices: vec![[0, 1, 2], [0, 2, 3]], paired: false }
    }

    /// A planar quad from four corners given counter-clockwise around its front normal.
    pub fn quad(corners: [Vec3; 4]) -> Mesh {
        Mesh { positions: corners.to_vec(), normals: vec![], uvs: vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)], indices: vec![[0, 1, 2], [0, 2, 3]], paired: false }
    }

    /// The canonical cube [-1,1]^3 with outward normals, four vertices per face.
    pub fn cube() -> Mesh {
        let mut mesh = Mesh::default();
        for axis in 0..3 {
            for sign in [-1.0f32, 1.0] {
                let mut n = Vec3::ZERO;
                n[axis] = sign;
                // u, v span the face so that u x v = n (counter-clockwise seen from outside).
                let u = {
                    let mut u = Vec3::ZERO;
                    u[(axis + 1) % 3] = 1.0;
                    u
                };
                let v = n.cross(u);
                let base = mesh.positions.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    mesh.positions.push(n + u * a + v * b);
                    mesh.uvs.push(Vec2::new((a + 1.0) / 2.0, (b + 1.0) / 2.0));
                }
                mesh.indices.push([base, base + 1, base + 2]);
                mesh.indices.push([base, base + 2, base + 3]);
            }
        }
        mesh
    }

    /// Total surface area.
    pub fn area(&self) -> f32 {
        self.indices.iter().map(|t| self.triangle_area(t)).sum()
    }

    pub fn triangle_area(&self, t: &[u32; 3]) -> f32 {
        let [a, b, c] = t.map(|i| self.positions[i as usize]);
        0.5 * (b - a).cross(c - a).length()
    }
}

/// An analytic sphere (outward normals).
#[derive(Clone, Copy, Debug)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

#[derive(Clone, Debug)]
pub enum Geometry {
    Mesh(Mesh),
    Sphere(Sphere),
}

/// The largest coordinate magnitude a scene may have. The BVH builder (obvhs) squares extents
/// into surface areas in f32, and a box of scale 1e19 made it index out of bounds; 1e12 leaves
/// six orders of magnitude below that, and far more than any scene's precision needs.
pub const MAX_COORDINATE: f32 = 1e12;

impl Geometry {
    /// The largest coordinate magnitude of the geometry (a sphere's centre plus radius).
    pub fn max_abs_coordinate(&self) -> f32 {
        match self {
            Geometry::Mesh(m) => m.positions.iter().map(|p| p.abs().max_element()).fold(0.0, f32::max),
            Geometry::Sphere(s) => s.center.abs().max_element() + s.radius,
        }
    }

    /// Primitives the BVH holds for it: triangles, or one sphere.
    pub fn primitive_count(&self) -> usize {
        match self {
            Geometry::Mesh(m) => m.indices.len(),
            Geometry::Sphere(_) => 1,
        }
    }

    /// Bytes of its vertex and index arrays.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of_val;
        match self {
            Geometry::Mesh(m) => size_of_val(m.positions.as_slice()) + size_of_val(m.normals.as_slice()) + size_of_val(m.uvs.as_slice()) + size_of_val(m.indices.as_slice()),
            Geometry::Sphere(_) => 0,
        }
    }
}

/// One shape of the scene: its geometry, its material and (for an area light) its emitted
/// radiance, from the front side only.
#[derive(Clone, Debug)]
pub struct Shape {
    pub name: String,
    pub geometry: Geometry,
    pub material: u32,
    pub emission: Option<Vec3>,
}

/// The local surface at a ray hit, in the frame the shaders see.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub t: f32,
    pub p: Vec3,
    /// Geometric normal on the front side of the surface.
    pub ng: Vec3,
    /// Shading normal (interpolated), on the same side as `ng`.
    pub n: Vec3,
    /// Unit tangent along increasing u, orthogonal to `n`.
    pub dpdu: Vec3,
    pub uv: Vec2,
    pub shape: u32,
    /// The ray arrived at the front side.
    pub front: bool,
}

impl SurfaceHit {
    /// A point just off the surface on the side of `towards`, to start a ray from.
    pub fn spawn_point(&self, towards: Vec3) -> Vec3 {
        let side = if towards.dot(self.ng) >= 0.0 { self.ng } else { -self.ng };
        self.p + side * offset_scale(self.p)
    }
}

/// How far to move a ray origin off a surface: relative to the magnitude of the position,
/// so it stays above the rounding error of the hit point at any scene scale.
pub fn offset_scale(p: Vec3) -> f32 {
    1e-4 * (1.0 + p.abs().max_element()) * 0.5
}

/// An orthonormal tangent for a frame that has no parameterization.
pub fn any_tangent(n: Vec3) -> Vec3 {
    crate::render::sampling::basis(n).0
}

/// Gram-Schmidt: `t` made orthogonal to `n` and normalized, or any tangent when degenerate.
pub fn orthogonal_tangent(t: Vec3, n: Vec3) -> Vec3 {
    let t = t - n * n.dot(t);
    let len = t.length();
    if len > 1e-6 && len.is_finite() { t / len } else { any_tangent(n) }
}
