//! Generated fur: strands grown on a base mesh as thin triangle ribbons, with texture
//! coordinate u along the strand so that dPdu (what a hair shader such as Kajiya-Kay uses as
//! the fibre tangent) follows the strand.

use glam::{Vec2, Vec3};

use super::Mesh;
use crate::render::sampling::{Distribution1D, Rng, basis, mix64, triangle_barycentric};

#[derive(Clone, Copy, Debug)]
pub struct FurParams {
    pub strands: u32,
    pub length: f32,
    pub width: f32,
    pub segments: u32,
    /// How far strands bend down (towards -y) at the tip, as a fraction of their length.
    pub droop: f32,
    pub seed: u64,
}

/// The ribbons of `p.strands` strands rooted on `base` (area-uniform), leaving along the
/// interpolated normal with a random tilt and bending down under `droop`.
pub fn grow(base: &Mesh, p: &FurParams) -> Mesh {
    let areas: Vec<f32> = base.indices.iter().map(|t| base.triangle_area(t)).collect();
    let pick = Distribution1D::new(&areas);
    let segs = p.segments.max(1);
    let mut out = Mesh { paired: true, ..Mesh::default() };
    out.positions.reserve((p.strands * (2 * segs + 2)) as usize);
    out.uvs.reserve((p.strands * (2 * segs + 2)) as usize);
    out.indices.reserve((p.strands * 2 * segs) as usize);
    for k in 0..p.strands as u64 {
        let mut rng = Rng::new(p.seed, mix64(0xf0f0), k);
        let (ti, rem) = pick.sample(rng.uniform());
        let t = base.indices[ti];
        let b = triangle_barycentric(Vec2::new(rem, rng.uniform()));
        let [a0, a1, a2] = t.map(|i| base.positions[i as usize]);
        let root = a0 * (1.0 - b.x - b.y) + a1 * b.x + a2 * b.y;
        let ng = (a1 - a0).cross(a2 - a0).normalize_or_zero();
        let n = if base.normals.is_empty() {
            ng
        } else {
            let [n0, n1, n2] = t.map(|i| base.normals[i as usize]);
            (n0 * (1.0 - b.x - b.y) + n1 * b.x + n2 * b.y).normalize_or(ng)
        };
        let (tu, tv) = basis(n);
        let tilt = 0.35 * rng.uniform();
        let phi = std::f32::consts::TAU * rng.uniform();
        let dir0 = (n + (tu * phi.cos() + tv * phi.sin()) * tilt).normalize();
        // Ribbon width direction: across the strand, at a random angle about it.
        let (su, sv) = basis(dir0);
        let psi = std::f32::consts::TAU * rng.uniform();
        let side = (su * psi.cos() + sv * psi.sin()) * (0.5 * p.width);
        let len = p.length * (0.75 + 0.5 * rng.uniform());
        let base_index = out.positions.len() as u32;
        let mut pos = root;
        let mut dir = dir0;
        for s in 0..=segs {
            let u = s as f32 / segs as f32;
            // Taper to a point-like tip.
            let w = 1.0 - 0.8 * u;
            out.positions.push(pos - side * w);
            out.positions.push(pos + side * w);
            out.uvs.push(Vec2::new(u, 0.0));
            out.uvs.push(Vec2::new(u, 1.0));
            dir = (dir - Vec3::Y * (p.droop * 2.0 / segs as f32)).normalize();
            pos += dir * (len / segs as f32);
        }
        for s in 0..segs {
            let i = base_index + 2 * s;
            out.indices.push([i, i + 2, i + 3]);
            out.indices.push([i, i + 3, i + 1]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strands_have_their_triangles_and_dpdu_along_the_strand() {
        let mut base = Mesh::rectangle();
        base.transform(&glam::Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2));
        let p = FurParams { strands: 100, length: 0.2, width: 0.004, segments: 4, droop: 0.0, seed: 3 };
        let fur = grow(&base, &p);
        assert_eq!(fur.indices.len(), 100 * 2 * 4);
        assert_eq!(fur.positions.len(), 100 * 10);
        // Along u: from the root at y = 0 upwards (the base faces +y, no droop).
        for s in 0..100 {
            let root = fur.positions[s * 10];
            let tip = fur.positions[s * 10 + 8];
            assert!(root.y.abs() < 1e-3 && tip.y > 0.1, "{root:?} {tip:?}");
        }
        let again = grow(&base, &p);
        assert_eq!(fur.positions, again.positions, "deterministic");
    }
}
