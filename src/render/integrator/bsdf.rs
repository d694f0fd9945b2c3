//! The path tracer's BSDF-side sampling at one vertex: cosine-weighted about the shading
//! normal, or from the importance function of the shader's bound
//! ([`crate::render::importance`]), used both for the BSDF sample and for the density the
//! next-event MIS weight needs.
//!
//! **One build per pixel and material.** A build costs tens to hundreds of bound calls, each
//! tens of s1 calls, while a whole cosine path costs a few: built at every vertex it costs
//! more than its lower variance saves (docs/PERFORMANCE.md, "Importance sampling in the path
//! tracer"). So the importance function is built only for the camera's hits, once per pixel
//! and material, over the cluster of that pixel's hit points on that material
//! ([`FirstVertex`]): the cluster bound of their hulls is above s1 at every one of them,
//! so the function is a valid density for each (positive wherever its s1 is), and the
//! pixel's samples share its cost. Deeper vertices sample by cosine. Given the pixel's eye
//! rays, each sample's directions are drawn independently from a fixed density, so each
//! estimate stays unbiased.
//!
//! Which materials get the importance function is decided once per render
//! ([`choose_materials`]): where the bound says cosine sampling is already about as good
//! (a diffuse-like material), the build would cost bound calls for nothing, so those
//! materials keep cosine sampling. The choice is per material, fixed before the first pixel
//! and independent of the random numbers.
//!
//! Densities are in solid angle over the whole sphere. Cosine sampling has density 0 below
//! the shading normal; the importance function has a positive density wherever its bound is
//! positive, also below the geometric normal, where s1 contributes nothing: such a sample
//! ends the path (its contribution is 0), as a cosine sample there does.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use crate::render::importance::table::Binned;
use crate::render::importance::{BuildSettings, ImportanceFunction};
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::{Rng, cosine_hemisphere};

/// The sampling strategy at one vertex.
#[derive(Clone, Copy)]
pub enum VertexSampling<'a> {
    Cosine,
    Bounds(&'a ImportanceFunction),
    /// The material's view-binned importance function, in the vertex's frame.
    Binned(Binned<'a>),
}

impl VertexSampling<'_> {
    /// The density in solid angle of sampling `wi` (unit) at `sp`.
    pub fn pdf(&self, sp: &ShadingPoint, wi: Vec3) -> f32 {
        match self {
            VertexSampling::Cosine => wi.dot(sp.n).max(0.0) / PI,
            VertexSampling::Bounds(f) => f.pdf(wi),
            VertexSampling::Binned(b) => b.pdf(wi),
        }
    }

    /// A direction and its density, from `u` in `[0, 1)^2`.
    pub fn sample(&self, sp: &ShadingPoint, u: Vec2) -> (Vec3, f32) {
        match self {
            VertexSampling::Cosine => {
                let wi = cosine_hemisphere(sp.n, u);
                (wi, wi.dot(sp.n).max(0.0) / PI)
            }
            VertexSampling::Bounds(f) => f.sample(u.to_array()),
            VertexSampling::Binned(b) => b.sample(u.to_array()),
        }
    }
}

/// The importance functions of one pixel's first vertices: for each material sampled with
/// bounds that the pixel's eye rays hit, one function over the cluster of its hit points.
#[derive(Default)]
pub struct FirstVertex {
    functions: Vec<(u32, ImportanceFunction)>,
    evaluations: u32,
}

impl FirstVertex {
    /// Builds the functions for `points`, the (material index, shading point) of the
    /// pixel's camera hits; points of materials not in `sampled` are skipped. Needs
    /// [`Material::prepare_cluster`] on the sampled materials.
    pub fn build(materials: &[Material], sampled: &[bool], points: &[(u32, ShadingPoint)], settings: &BuildSettings) -> FirstVertex {
        let mut clusters: Vec<(u32, Vec<f32>)> = Vec::new();
        let mut scratch = Vec::new();
        for (m, sp) in points.iter().filter(|(m, _)| sampled[*m as usize]) {
            let material = &materials[*m as usize];
            match clusters.iter_mut().find(|(k, _)| k == m) {
                Some((_, hulls)) => {
                    scratch.resize(hulls.len(), 0.0);
                    material.cluster_hulls_at(sp, &mut scratch);
                    material.merge_cluster_hulls(hulls, &scratch);
                }
                None => {
                    let mut hulls = vec![0.0; material.cluster_hulls_len()];
                    material.cluster_hulls_at(sp, &mut hulls);
                    clusters.push((*m, hulls));
                }
            }
        }
        let functions: Vec<(u32, ImportanceFunction)> = clusters.iter().map(|(m, hulls)| (*m, ImportanceFunction::build_cluster(&materials[*m as usize], hulls, settings))).collect();
        let evaluations = functions.iter().map(|(_, f)| f.evaluations()).sum();
        FirstVertex { functions, evaluations }
    }

    /// How a first vertex on `material` samples.
    pub fn sampling(&self, material: u32) -> VertexSampling<'_> {
        self.functions.iter().find(|(m, _)| *m == material).map_or(VertexSampling::Cosine, |(_, f)| VertexSampling::Bounds(f))
    }

    /// The bound calls the builds made.
    pub fn evaluations(&self) -> u32 {
        self.evaluations
    }
}

/// The importance function's advantage a material needs to get it: the estimated variance
/// of one cosine-sampled weight over that of one importance-sampled weight, at the probe
/// points ([`variance_ratio`]), must exceed this. A variance criterion, not a cost one: a
/// build at [`super::path::PATH_IMPORTANCE`] costs about as much as 25-100 whole cosine
/// paths on scenes/glossy.toml (an s2 call costs 30-50 s1 calls), and no material of that
/// scene gains that much per sample, so a cost threshold would turn `bounds` into `cosine`
/// everywhere (docs/PERFORMANCE.md, "Importance sampling in the path tracer").
pub const MIN_VARIANCE_RATIO: f64 = 2.0;

/// For each material, whether the path tracer samples it with the importance function
/// (`bounds` sampling): those whose [`variance_ratio`] exceeds [`MIN_VARIANCE_RATIO`].
/// Needs `Material::prepare(Variant::S2)` on every material.
pub fn choose_materials(materials: &[Material], settings: &BuildSettings) -> Vec<bool> {
    materials.iter().map(|m| variance_ratio(m, settings) > MIN_VARIANCE_RATIO).collect()
}

/// Views of the probe, in degrees from the normal.
const PROBE_VIEWS: [f32; 4] = [0.0, 35.0, 60.0, 80.0];
const PROBE_SAMPLES: u32 = 1024;

/// Variance of the cosine-sampled weight `π s1 / cos` over that of the importance-sampled
/// weight `s1 / pdf` (max channel), summed over probe shading points (normal +z, tangent
/// +x, views [`PROBE_VIEWS`]). Both second moments are estimated from the same importance
/// samples, which cover sharp lobes that a grid or cosine samples would miss:
/// `E_cos[w²] = ∫ π s1² / cos dω` and `E_imp[w²] = ∫ s1² / pdf dω`. A diffuse material
/// gives about 0 (its cosine weight is constant); `+inf` when only the importance weight
/// has no variance.
pub fn variance_ratio(m: &Material, settings: &BuildSettings) -> f64 {
    let mut rng = Rng::new(0x5eed, 0xb5df, 0);
    let (mut var_cos, mut var_imp) = (0.0f64, 0.0f64);
    for (k, deg) in PROBE_VIEWS.iter().enumerate() {
        let sp = probe_point(deg.to_radians(), k as f32 * 0.25);
        // By s2 whether or not s2 for unit inputs is compiled (a render that compiles it must
        // not change the next one's choice).
        let f = ImportanceFunction::build_with(settings, |l| m.bound_s2(&sp, l));
        let (mut m1, mut m2_imp, mut m2_cos) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..PROBE_SAMPLES {
            let (wi, pdf) = f.sample(rng.uniform2().to_array());
            let cos = wi.dot(sp.n);
            if !(pdf > 0.0) || cos <= 0.0 {
                continue;
            }
            let s1 = m.eval(&sp, wi).max_element() as f64;
            if !s1.is_finite() {
                continue;
            }
            let w = s1 / pdf as f64;
            m1 += w;
            m2_imp += w * w;
            m2_cos += std::f64::consts::PI * s1 * s1 / (cos as f64 * pdf as f64);
        }
        let n = PROBE_SAMPLES as f64;
        let mean = m1 / n;
        var_imp += (m2_imp / n - mean * mean).max(0.0);
        var_cos += (m2_cos / n - mean * mean).max(0.0);
    }
    if var_imp > 0.0 { var_cos / var_imp } else if var_cos > 0.0 { f64::INFINITY } else { 0.0 }
}

/// A shading point at the origin with normal +z, tangent +x, seen from `theta` off the
/// normal (in the xz plane), texture coordinates (`st`, `st`).
fn probe_point(theta: f32, st: f32) -> ShadingPoint {
    ShadingPoint::probe(theta, 0.5 + st, 0.5 - st)
}
