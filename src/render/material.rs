//! Materials: a compiled shader with one set of parameter values, and the shading frame the
//! renderer hands to it.

use std::sync::Arc;

use glam::Vec3;

use super::geometry::SurfaceHit;
use crate::ir::interp::PointInputs;
use crate::jit::JitShader;

#[derive(Clone)]
pub struct Material {
    pub name: String,
    pub shader: Arc<JitShader>,
    /// Three values per shader parameter, in declaration order.
    pub params: Vec<[f32; 3]>,
    /// Whether the back side reflects too (with the normals flipped towards the viewer).
    pub two_sided: bool,
}

impl std::fmt::Debug for Material {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Material").field("name", &self.name).field("shader", &self.shader.shader().file).field("two_sided", &self.two_sided).finish()
    }
}

/// The shader inputs at a hit, seen along the ray direction `i` (eye towards P), with the
/// normals on the viewer's side. `None` for the back side of a one-sided surface, which
/// reflects nothing.
#[derive(Clone, Copy, Debug)]
pub struct ShadingPoint {
    pub inputs: PointInputs,
    pub p: Vec3,
    pub n: Vec3,
    pub ng: Vec3,
}

impl ShadingPoint {
    pub fn new(hit: &SurfaceHit, i: Vec3, two_sided: bool) -> Option<ShadingPoint> {
        let (n, ng) = if hit.front {
            (hit.n, hit.ng)
        } else if two_sided {
            (-hit.n, -hit.ng)
        } else {
            return None;
        };
        let inputs = PointInputs { p: hit.p.to_array(), n: n.to_array(), ng: ng.to_array(), i: i.to_array(), l: n.to_array(), dpdu: hit.dpdu.to_array(), s: hit.uv.x, t: hit.uv.y };
        Some(ShadingPoint { inputs, p: hit.p, n, ng })
    }

    /// A ray origin just off the surface, on the side of direction `towards`.
    pub fn spawn(&self, towards: Vec3) -> Vec3 {
        let side = if towards.dot(self.ng) >= 0.0 { self.ng } else { -self.ng };
        self.p + side * super::geometry::offset_scale(self.p)
    }
}

impl Material {
    /// s1: the BRDF times the cosine for light arriving from direction `l` (unit, towards
    /// the light). Not finite values are returned as they are: the caller counts them.
    #[inline]
    pub fn eval(&self, sp: &ShadingPoint, l: Vec3) -> Vec3 {
        let mut x = sp.inputs;
        x.l = l.to_array();
        Vec3::from_array(self.shader.eval(&x, &self.params))
    }

    /// The albedo AOV: pi times s1 for light along the shading normal (Kd for a diffuse
    /// material).
    pub fn albedo(&self, sp: &ShadingPoint) -> Vec3 {
        self.eval(sp, sp.n) * std::f32::consts::PI
    }
}
