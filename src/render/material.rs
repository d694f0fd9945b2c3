//! Materials: a compiled shader with one set of parameter values, and the shading frame the
//! renderer hands to it. [`Material`] is the integrators' one way to a shader: `eval` (s1)
//! and the bounds `bound_s2` / `bound_s3`, which a render prepares before it starts
//! ([`Material::prepare`]), so a bounding variant that does not compile fails the render up
//! front and never turns into a bound during it.

use std::sync::Arc;

use glam::Vec3;
use shadecut_runtime::Box3;

use super::geometry::SurfaceHit;
use crate::abi::{BoxInputs, PointInputs, Variant};
use crate::jit::{JitError, JitShader};

/// A bounding variant of a material's shader that the JIT could not compile.
#[derive(Clone, Debug, thiserror::Error)]
#[error("{file}: JIT error in {}: {}", .error.variant, .error.message)]
pub struct VariantError {
    /// The shader file.
    pub file: String,
    pub error: JitError,
}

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
    pub fn new(name: &str, shader: &crate::compile::Shader, params: &[[f32; 3]]) -> Result<AnalyticModel, AnalyticError> {
        let get = |p: &'static str| -> Result<[f32; 3], AnalyticError> { shader.param_index(p).map(|i| params[i]).ok_or_else(|| AnalyticError::MissingParam { model: name.to_string(), param: p, file: shader.file.clone() }) };
        let v = |p| get(p).map(Vec3::from_array);
        let f = |p| get(p).map(|x| x[0]);
        match name {
            "diffuse" => Ok(AnalyticModel::Diffuse { kd: v("Kd")? }),
            "phong" => Ok(AnalyticModel::Phong { kd: v("Kd")?, ks: v("Ks")?, exponent: f("exponent")? }),
            "ward" => Ok(AnalyticModel::Ward { kd: v("Kd")?, ks: v("Ks")?, alpha_x: f("alpha_x")?, alpha_y: f("alpha_y")? }),
            other => Err(AnalyticError::Unknown(other.to_string())),
        }
    }
}

/// A material's `analytic` model that does not fit its shader.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AnalyticError {
    #[error("analytic model `{model}` needs a shader parameter `{param}`, which {file} does not have")]
    MissingParam { model: String, param: &'static str, file: String },
    #[error("unknown analytic model `{0}` (expected diffuse, phong or ward)")]
    Unknown(String),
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

    /// Whether the direction inputs (N, Ng, I, dPdu) have length at most 1 + 2^-21, as the
    /// cluster bound's unit-input facts need (the renderer normalizes them).
    pub fn has_unit_directions(&self) -> bool {
        let x = &self.inputs;
        [x.n, x.ng, x.i, x.dpdu].iter().all(|v| (v[0] as f64).mul_add(v[0] as f64, (v[1] as f64).mul_add(v[1] as f64, v[2] as f64 * v[2] as f64)) <= (1.0 + f64::powi(2.0, -21)).powi(2))
    }

    /// A ray origin just off the surface, on the side of direction `towards`.
    pub fn spawn(&self, towards: Vec3) -> Vec3 {
        let side = if towards.dot(self.ng) >= 0.0 { self.ng } else { -self.ng };
        self.p + side * super::geometry::offset_scale(self.p)
    }
}

impl ShadingPoint {
    /// A canonical point: at the origin, normal `+z`, tangent `+x`, seen from `theta` off the
    /// normal in the xz plane, texture coordinates `(s, t)` (the probes that decide how a
    /// material is sampled).
    pub fn probe(theta: f32, s: f32, t: f32) -> ShadingPoint {
        let n = Vec3::Z;
        let v = Vec3::new(theta.sin(), 0.0, theta.cos());
        let inputs = PointInputs { p: [0.0; 3], n: n.to_array(), ng: n.to_array(), i: (-v).to_array(), l: n.to_array(), dpdu: Vec3::X.to_array(), s, t };
        ShadingPoint { inputs, p: Vec3::ZERO, n, ng: n }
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

    /// Compiles the bounding variant `variant` of the material's shader (shared by the
    /// materials that use the same shader) if it is not compiled yet. A render calls it for
    /// every variant its integrator will use, before the first pixel.
    pub fn prepare(&self, variant: Variant) -> Result<(), VariantError> {
        self.shader.prepare(variant).map_err(|error| VariantError { file: self.shader.shader().file.clone(), error })
    }

    /// s2's upper bound per channel over the light-direction box `l` at the shading point.
    /// Needs [`Material::prepare`]`(Variant::S2)` first: without it this panics, naming the
    /// shader (a bug in the render's set-up, not a condition of the input), instead of
    /// compiling in the middle of a render or returning a made-up bound.
    #[inline]
    pub fn bound_s2(&self, sp: &ShadingPoint, l: &Box3) -> Vec3 {
        match self.shader.bound_s2_prepared(&sp.inputs, l, &self.params) {
            Some((_, hi)) => Vec3::from_array(hi),
            None => self.unprepared(Variant::S2),
        }
    }

    /// s3's upper bound per channel over the boxes `x` of every input. Needs
    /// [`Material::prepare`]`(Variant::S3)` first (see [`Material::bound_s2`]).
    #[inline]
    pub fn bound_s3(&self, x: &BoxInputs) -> Vec3 {
        match self.shader.bound_s3_prepared(x, &self.params) {
            Some((_, hi)) => Vec3::from_array(hi),
            None => self.unprepared(Variant::S3),
        }
    }

    /// Compiles s2 for unit inputs (`JitShader::bound_s2_unit`), for the cut integrators'
    /// receivers and the importance functions, if it is not compiled yet.
    pub fn prepare_s2_unit(&self) -> Result<(), VariantError> {
        self.shader.prepare_s2_unit().map_err(|error| VariantError { file: self.shader.shader().file.clone(), error })
    }

    /// Whether s2 for unit inputs is compiled (and so [`Material::bound_s2_unit`] usable).
    pub fn has_s2_unit(&self) -> bool {
        self.shader.s2_unit_stats().is_some()
    }

    /// s2 for unit inputs: s2's upper bound per channel with the unit-input facts, for a point
    /// whose directions are unit (`ShadingPoint::has_unit_directions`, checked by the caller)
    /// and unit light directions in `l`. Needs [`Material::prepare_s2_unit`] first.
    #[inline]
    pub fn bound_s2_unit(&self, sp: &ShadingPoint, l: &Box3) -> Vec3 {
        match self.shader.bound_s2_unit_prepared(&sp.inputs, l, &self.params) {
            Some((_, hi)) => Vec3::from_array(hi),
            None => panic!("material `{}` ({}): s2 for unit inputs used without Material::prepare_s2_unit", self.name, self.shader.shader().file),
        }
    }

    /// Whether the shader's value is unchanged by a common rotation of `N`, `I` and `L`
    /// (`ir::invariance`): the condition of the view-binned importance tables.
    pub fn is_rotation_invariant(&self) -> bool {
        crate::ir::invariance::is_rotation_invariant(&self.shader.shader().program)
    }

    /// Compiles s3 for unit inputs (`JitShader::bound_s3_unit`), for the view-binned
    /// importance tables, if it is not compiled yet.
    pub fn prepare_s3_unit(&self) -> Result<(), VariantError> {
        self.shader.prepare_s3_unit().map_err(|error| VariantError { file: self.shader.shader().file.clone(), error })
    }

    /// s3 for unit inputs: the upper bound per channel over the unit members of `x`'s boxes
    /// with the light box `l`. Needs [`Material::prepare_s3_unit`] first.
    #[inline]
    pub fn bound_s3_unit(&self, x: &BoxInputs, l: &Box3) -> Vec3 {
        let mut b = *x;
        b.l = *l;
        match self.shader.bound_s3_unit_prepared(&b, &self.params) {
            Some((_, hi)) => Vec3::from_array(hi),
            None => panic!("material `{}` ({}): s3 for unit inputs used without Material::prepare_s3_unit", self.name, self.shader.shader().file),
        }
    }

    /// Compiles the cluster split's functions of the material's shader (`lift::cluster`), for
    /// mdlc's gather-cluster bounds, if they are not compiled yet.
    pub fn prepare_cluster(&self) -> Result<(), VariantError> {
        self.shader.prepare_cluster().map_err(|error| VariantError { file: self.shader.shader().file.clone(), error })
    }

    /// f32 in the hulls of the shader's cluster split.
    pub fn cluster_hulls_len(&self) -> usize {
        self.shader.shader().cluster_split().hulls_len
    }

    /// Writes the hulls of one shading point (its surface values, exact) to `hulls`. Needs
    /// [`Material::prepare_cluster`] first (see [`Material::bound_s2`]).
    pub fn cluster_hulls_at(&self, sp: &ShadingPoint, hulls: &mut [f32]) {
        let split = self.shader.shader().cluster_split();
        let mut values = vec![0.0; split.values_len];
        if self.shader.cluster_values_prepared(&sp.inputs, &self.params, &mut values).is_none() {
            self.unprepared_cluster();
        }
        split.hull_of_values(&values, hulls);
    }

    /// `into` becomes the hull of both clusters' hulls.
    pub fn merge_cluster_hulls(&self, into: &mut [f32], other: &[f32]) {
        self.shader.shader().cluster_split().merge_hulls(into, other);
    }

    /// The upper bound per channel over the cluster whose hulls are `hulls` and the
    /// light-direction box `l`. Needs [`Material::prepare_cluster`] first.
    #[inline]
    pub fn bound_cluster(&self, hulls: &[f32], l: &Box3) -> Vec3 {
        match self.shader.bound_cluster_prepared(hulls, l, &self.params) {
            Some((_, hi)) => Vec3::from_array(hi),
            None => self.unprepared_cluster(),
        }
    }

    #[cold]
    #[inline(never)]
    fn unprepared_cluster(&self) -> ! {
        panic!("material `{}` ({}): the cluster bound used without Material::prepare_cluster", self.name, self.shader.shader().file)
    }

    #[cold]
    #[inline(never)]
    fn unprepared(&self, variant: Variant) -> ! {
        panic!("material `{}` ({}): {} used without Material::prepare", self.name, self.shader.shader().file, variant.name())
    }

    /// The albedo AOV: pi times s1 for light along the shading normal (Kd for a diffuse
    /// material).
    pub fn albedo(&self, sp: &ShadingPoint) -> Vec3 {
        self.eval(sp, sp.n) * std::f32::consts::PI
    }
}
