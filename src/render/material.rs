//! Materials: a compiled shader with one set of parameter values, and the shading frame the
//! renderer hands to it.

use std::sync::Arc;

use glam::Vec3;

use super::geometry::SurfaceHit;
use crate::abi::PointInputs;
use crate::jit::JitShader;

#[derive(Clone)]
pub struct Material {
    pub name: String,
    pub shader: Arc<JitShader>,
    /// Three values per shader parameter, in declaration order.
    pub params: Vec<[f32; 3]>,
    /// Whether the back side reflects too (with the normals flipped towards the viewer).
    pub two_sided: bool,
    /// The analytic model the material declares (`analytic = "..."` in the scene), for
    /// lightcuts with hand-written bounds.
    pub analytic: Option<AnalyticModel>,
}

/// A BRDF model with hand-derived bounds, and its parameter values (read from the
/// shader's parameters of the same names).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnalyticModel {
    /// shaders/diffuse.sl: `Kd`.
    Diffuse { kd: Vec3 },
    /// shaders/phong.sl: `Kd`, `Ks`, `exponent`.
    Phong { kd: Vec3, ks: Vec3, exponent: f32 },
    /// shaders/ward.sl: `Kd`, `Ks`, `alpha_x`, `alpha_y`.
    Ward { kd: Vec3, ks: Vec3, alpha_x: f32, alpha_y: f32 },
}

impl AnalyticModel {
    pub const NAMES: [&'static str; 3] = ["diffuse", "phong", "ward"];

    /// The model `name` with parameters taken from the shader's parameter values.
    pub fn new(name: &str, shader: &crate::compile::Shader, params: &[[f32; 3]]) -> Result<AnalyticModel, String> {
        let get = |p: &str| -> Result<[f32; 3], String> {
            shader.param_index(p).map(|i| params[i]).ok_or_else(|| format!("analytic model `{name}` needs a shader parameter `{p}`, which {} does not have", shader.file))
        };
        let v = |p: &str| get(p).map(Vec3::from_array);
        let f = |p: &str| get(p).map(|x| x[0]);
        match name {
            "diffuse" => Ok(AnalyticModel::Diffuse { kd: v("Kd")? }),
            "phong" => Ok(AnalyticModel::Phong { kd: v("Kd")?, ks: v("Ks")?, exponent: f("exponent")? }),
            "ward" => Ok(AnalyticModel::Ward { kd: v("Kd")?, ks: v("Ks")?, alpha_x: f("alpha_x")?, alpha_y: f("alpha_y")? }),
            other => Err(format!("unknown analytic model `{other}` (expected diffuse, phong or ward)")),
        }
    }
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
