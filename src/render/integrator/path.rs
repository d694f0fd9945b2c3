//! The reference path tracer: unbiased, next-event estimation towards area lights, sun and
//! environment combined with BSDF-side sampling by multiple importance sampling (power
//! heuristic), Russian roulette; s1 is the BRDF times the cosine. The BSDF side is sampled
//! by cosine or, with `render.bsdf_sampling = "bounds"`, from the importance function of
//! the shader's s2 bound on the materials where it pays ([`super::bsdf`]); every MIS weight
//! uses the density of the strategy the vertex used.

use glam::Vec3;

use super::bsdf::{VertexSampling, choose_materials};
use super::{Integrator, record_first};
use crate::render::film::FirstHit;
use crate::render::importance::BuildSettings;
use crate::render::material::ShadingPoint;
use crate::render::sampling::{Rng, power_heuristic};
use crate::render::scene::{BsdfSampling, Scene};
use crate::render::stats::RenderCounters;

pub struct PathTracer {
    /// Bounces of light: 1 = direct light only.
    pub max_bounces: u32,
    /// How the importance function is built (bounds sampling).
    pub importance: BuildSettings,
    /// Per material: sampled with the importance function (else by cosine).
    pub bounds_sampled: Vec<bool>,
    /// Vertices at this depth and deeper sample by cosine (1: only the camera's hit builds;
    /// `for_scene` sets no limit). For measurements (examples/bsdf_sampling.rs).
    pub bounds_depth: u32,
}

/// The importance function's settings in the path tracer: the six faces and 4 refinements,
/// 22 s2 calls per vertex, which gave the lowest MSE × time of the settings measured on
/// scenes/glossy.toml (docs/PERFORMANCE.md, "Importance sampling in the path tracer").
pub const PATH_IMPORTANCE: BuildSettings = BuildSettings { initial_depth: 0, refinements: 4, max_depth: 20 };

impl PathTracer {
    /// The path tracer the scene asks for. With `bounds` sampling every material's s2 must
    /// be prepared (`Material::prepare`), as `render::job` does.
    pub fn for_scene(scene: &Scene) -> PathTracer {
        let max_bounces = if scene.render.indirect { scene.render.max_depth.max(1) } else { 1 };
        let importance = PATH_IMPORTANCE;
        let bounds_sampled = match scene.render.bsdf_sampling {
            BsdfSampling::Cosine => vec![false; scene.materials.len()],
            BsdfSampling::Bounds => choose_materials(&scene.materials, &importance),
        };
        PathTracer { max_bounces, importance, bounds_sampled, bounds_depth: u32::MAX }
    }
}

/// Rounds below this start Russian roulette.
const RR_START: u32 = 3;

impl Integrator for PathTracer {
    fn radiance(&self, scene: &Scene, mut o: Vec3, mut d: Vec3, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        let lights = &scene.lights;
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        // The previous vertex and the density its BSDF sample had (None: camera ray).
        let mut prev: Option<(Vec3, f32)> = None;
        for depth in 0..=self.max_bounces {
            c.closest_rays += 1;
            let Some(hit) = scene.accel.closest(o, d, f32::INFINITY) else {
                if let Some(env) = lights.env() {
                    let w = prev.map_or(1.0, |(_, pdf_b)| power_heuristic(pdf_b, lights.pdf_env(d)));
                    l += beta * env.radiance(d) * w;
                }
                break;
            };
            let s = scene.accel.surface(o, d, hit);
            let shape = &scene.accel.shapes[s.shape as usize];
            if let (Some(le), true) = (shape.emission, s.front) {
                let w = match (prev, lights.light_of_shape(s.shape)) {
                    (None, _) | (_, None) => 1.0,
                    (Some((pp, pdf_b)), Some(light)) => power_heuristic(pdf_b, lights.pdf_area(light, pp, s.p, s.ng)),
                };
                l += beta * le * w;
            }
            let mat = &scene.materials[shape.material as usize];
            let sp = ShadingPoint::new(&s, d, mat.two_sided);
            if depth == 0 {
                record_first(first, scene, &s, sp.as_ref());
            }
            let Some(sp) = sp else { break };
            if depth == self.max_bounces {
                break;
            }
            let bounds = (depth < self.bounds_depth && self.bounds_sampled[shape.material as usize]).then_some(&self.importance);
            let (sampling, s2_calls) = VertexSampling::at(mat, &sp, bounds);
            c.bound_evals += s2_calls as u64;
            // Next-event estimation.
            if let Some(ls) = lights.sample(sp.p, rng.uniform(), rng.uniform2()) {
                if ls.wi.dot(sp.ng) > 0.0 {
                    c.shader_evals += 1;
                    let f = mat.eval(&sp, ls.wi);
                    if !f.is_finite() {
                        c.nan_samples += 1;
                    } else if f.max_element() > 0.0 {
                        c.shadow_rays += 1;
                        let from = sp.spawn(ls.wi);
                        let visible = match ls.point {
                            Some(q) => scene.accel.visible(from, q),
                            None => !scene.accel.occluded(from, ls.wi, f32::INFINITY),
                        };
                        if visible {
                            let w = if ls.pdf > 0.0 { power_heuristic(ls.pdf, sampling.pdf(&sp, ls.wi)) } else { 1.0 };
                            l += beta * f * ls.weight * w;
                        }
                    }
                }
            }
            // BSDF-side sample.
            let (wi, pdf) = sampling.sample(&sp, rng.uniform2());
            if !(pdf > 0.0) || wi.dot(sp.ng) <= 0.0 {
                break;
            }
            c.shader_evals += 1;
            let f = mat.eval(&sp, wi);
            if !f.is_finite() {
                c.nan_samples += 1;
                break;
            }
            beta *= f / pdf;
            if beta.max_element() <= 0.0 {
                break;
            }
            if depth + 1 >= RR_START {
                let p = beta.max_element().min(0.95);
                if rng.uniform() >= p {
                    break;
                }
                beta /= p;
            }
            o = sp.spawn(wi);
            d = wi;
            prev = Some((sp.p, pdf));
        }
        l
    }
}
