//! The reference path tracer: unbiased, next-event estimation towards area lights, sun and
//! environment combined with BSDF-side sampling by multiple importance sampling (power
//! heuristic), Russian roulette; s1 is the BRDF times the cosine. The BSDF side is sampled
//! by cosine or, with `render.bsdf_sampling = "bounds"`, on the materials where it pays:
//! at every vertex from the material's view-binned importance functions where its shader
//! allows them ([`crate::render::importance::table`]: built once per bin of view angles and
//! shared, so a vertex costs a lookup), else at the camera's hits from the importance
//! function built once per pixel and material ([`super::bsdf`]) and by cosine deeper; every
//! MIS weight uses the density of the strategy the vertex used.

use glam::Vec3;

use super::bsdf::{FirstVertex, VertexSampling, choose_materials};
use super::{Integrator, eye_ray, record_first, render_pixel, render_pixel_with};
use crate::render::film::FirstHit;
use crate::render::geometry::accel::Hit;
use crate::render::importance::BuildSettings;
use crate::render::importance::table::ViewTables;
use crate::render::light::{LightSample, NextEvent};
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::{Rng, power_heuristic};
use crate::render::scene::{BsdfSampling, Scene};
use crate::render::stats::RenderCounters;

pub struct PathTracer {
    /// Bounces of light: 1 = direct light only.
    pub max_bounces: u32,
    /// How the importance function of a pixel's hits is built (bounds sampling).
    pub importance: BuildSettings,
    /// Per material: sampled with the importance function at the camera's hits (else by
    /// cosine).
    pub bounds_sampled: Vec<bool>,
    /// Which lights next-event estimation samples at a vertex.
    pub next_event: NextEvent,
    /// The bounds-sampled materials' view-binned importance functions, where their shaders
    /// allow them: those materials sample from them at every vertex.
    pub tables: ViewTables,
}

/// The view-binned tables' settings in the path tracer: one build a bin serves every vertex
/// of the bin's views, so it can afford 64 refinements where a per-pixel build could not
/// afford 4. Measured on scenes/glossy.toml (docs/PERFORMANCE.md, "View-binned importance
/// functions"): MSE x time 1.43x cosine's at 64 spp with 64 refinements, 1.18x with 256 (whose
/// bins cost four times as much to build, and came out only 6% tighter there).
pub const PATH_TABLE_IMPORTANCE: BuildSettings = BuildSettings { initial_depth: 1, refinements: 64, max_depth: 20 };

/// The importance function's settings in the path tracer: the six faces and 4 refinements,
/// 22 bound calls per pixel and material, which gave the lowest MSE × time of the settings
/// measured on scenes/glossy.toml (initial depth 0 with K = 4, depth 1 with K = 4 and with
/// K = 64), measured by hand on 2026-12-17 with `cargo run --release --example
/// bsdf_sampling -- REF.exr --cosine-spp 256 --bounds-spp 64`: docs/PERFORMANCE.md, section
/// "MSE × time on scenes/glossy.toml". No test measures it.
pub const PATH_IMPORTANCE: BuildSettings = BuildSettings { initial_depth: 0, refinements: 4, max_depth: 20 };

/// Rounds below this start Russian roulette.
const RR_START: u32 = 3;

impl PathTracer {
    /// The path tracer the scene asks for. With `bounds` sampling every material's s2 must
    /// be prepared (`Material::prepare`), as `render::job` does.
    pub fn for_scene(scene: &Scene) -> PathTracer {
        let importance = PATH_IMPORTANCE;
        let bounds_sampled = match scene.render.bsdf_sampling {
            BsdfSampling::Cosine => vec![false; scene.materials.len()],
            BsdfSampling::Bounds => choose_materials(&scene.materials, &importance),
        };
        PathTracer::with_bounds_sampled(scene, bounds_sampled, importance)
    }

    /// The path tracer of the scene with `bounds_sampled` sampled from bounds (and their
    /// view-binned tables with `render.view_tables`), built with `importance` where they have
    /// no table.
    pub fn with_bounds_sampled(scene: &Scene, bounds_sampled: Vec<bool>, importance: BuildSettings) -> PathTracer {
        let max_bounces = if scene.render.indirect { scene.render.max_depth.max(1) } else { 1 };
        let tables = if scene.render.view_tables { ViewTables::for_materials(&scene.materials, |m| bounds_sampled[m].then_some(PATH_TABLE_IMPORTANCE)) } else { ViewTables::none() };
        PathTracer { max_bounces, importance, bounds_sampled, next_event: scene.lights.next_event_strategy(), tables }
    }

    /// Whether some bounds-sampled material has no table, so that the camera's hits on it
    /// share a per-pixel build.
    fn builds_first_vertex(&self) -> bool {
        self.bounds_sampled.iter().enumerate().any(|(m, &b)| b && self.tables.get(m).is_none())
    }

    /// The importance functions of the first vertices of eye rays `(origin, direction,
    /// first hit)`.
    pub fn first_vertex(&self, scene: &Scene, rays: &[(Vec3, Vec3, Option<Hit>)], c: &mut RenderCounters) -> FirstVertex {
        let points: Vec<(u32, ShadingPoint)> = rays
            .iter()
            .filter_map(|&(o, d, hit)| {
                let s = scene.accel.surface(o, d, hit?);
                let m = scene.accel.shapes[s.shape as usize].material;
                let sampled = self.bounds_sampled[m as usize] && self.tables.get(m as usize).is_none();
                sampled.then(|| ShadingPoint::new(&s, d, scene.materials[m as usize].two_sided).map(|sp| (m, sp))).flatten()
            })
            .collect();
        let fv = FirstVertex::build(&scene.materials, &self.bounds_sampled, &points, &self.importance);
        c.bound_evals += fv.evaluations() as u64;
        fv
    }

    /// Light sample `ls` at `sp`, if it contributes: s1 towards it and its MIS weight
    /// (the caller multiplies `beta * f * ls.weight * w`, in that order, as before this was
    /// a function: one-light images keep their bits).
    fn light_sample(&self, scene: &Scene, mat: &Material, sp: &ShadingPoint, sampling: VertexSampling, ls: &LightSample, c: &mut RenderCounters) -> Option<(Vec3, f32)> {
        if ls.wi.dot(sp.ng) <= 0.0 {
            return None;
        }
        c.shader_evals += 1;
        let f = mat.eval(sp, ls.wi);
        if !f.is_finite() {
            c.nan_samples += 1;
            return None;
        }
        if f.max_element() <= 0.0 {
            return None;
        }
        c.shadow_rays += 1;
        if !ls.unoccluded(&scene.accel, sp.spawn(ls.wi)) {
            return None;
        }
        let w = if ls.pdf > 0.0 { power_heuristic(ls.pdf, sampling.pdf(sp, ls.wi)) } else { 1.0 };
        Some((f, w))
    }

    /// Radiance along the eye ray from `o` along `d`, whose first hit is `first_hit`; the
    /// camera's hit samples as `fv` says (built over a cluster of hits that holds this one).
    #[allow(clippy::too_many_arguments)]
    pub fn trace(&self, scene: &Scene, mut o: Vec3, mut d: Vec3, first_hit: Option<Hit>, fv: &FirstVertex, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        let lights = &scene.lights;
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        // The previous vertex and the density its BSDF sample had (None: camera ray).
        let mut prev: Option<(Vec3, f32)> = None;
        for depth in 0..=self.max_bounces {
            c.closest_rays += 1;
            let hit = if depth == 0 { first_hit } else { scene.accel.closest(o, d, f32::INFINITY) };
            let Some(hit) = hit else {
                if let Some(env) = lights.env() {
                    let w = prev.map_or(1.0, |(_, pdf_b)| power_heuristic(pdf_b, lights.pdf_env(d, self.next_event)));
                    l += beta * env.radiance(d) * w;
                }
                break;
            };
            let s = scene.accel.surface(o, d, hit);
            let shape = &scene.accel.shapes[s.shape as usize];
            if let (Some(le), true) = (shape.emission, s.front) {
                let w = match (prev, lights.light_of_shape(s.shape)) {
                    (None, _) | (_, None) => 1.0,
                    (Some((pp, pdf_b)), Some(light)) => power_heuristic(pdf_b, lights.pdf_area(light, pp, s.p, s.ng, self.next_event)),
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
            let sampling = match self.tables.get(shape.material as usize).and_then(|t| t.at(mat, &sp)) {
                Some((binned, made)) => {
                    c.bound_evals += made as u64;
                    VertexSampling::Binned(binned)
                }
                None if depth == 0 => fv.sampling(shape.material),
                None => VertexSampling::Cosine,
            };
            // Next-event estimation.
            match self.next_event {
                NextEvent::OneByPower => {
                    if let Some(ls) = lights.sample(sp.p, rng.uniform(), rng.uniform2()) {
                        if let Some((f, w)) = self.light_sample(scene, mat, &sp, sampling, &ls, c) {
                            l += beta * f * ls.weight * w;
                        }
                    }
                }
                NextEvent::EveryLight => {
                    for light in &lights.lights {
                        if let Some(ls) = light.sample(sp.p, rng.uniform2()) {
                            if let Some((f, w)) = self.light_sample(scene, mat, &sp, sampling, &ls, c) {
                                l += beta * f * ls.weight * w;
                            }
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

impl Integrator for PathTracer {
    /// A lone eye ray: its first vertex is a cluster of one point.
    fn radiance(&self, scene: &Scene, o: Vec3, d: Vec3, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        let hit = scene.accel.closest(o, d, f32::INFINITY);
        let fv = if self.builds_first_vertex() { self.first_vertex(scene, &[(o, d, hit)], c) } else { FirstVertex::default() };
        self.trace(scene, o, d, hit, &fv, rng, c, first)
    }

    /// With bounds sampling, the pixel's eye rays are traced to their first hits first, so
    /// that one importance function per material serves all of them.
    fn pixel(&self, scene: &Scene, x: u32, y: u32, albedo: bool, counters: &mut RenderCounters) -> (Vec3, FirstHit, u32) {
        if !self.builds_first_vertex() {
            return render_pixel(scene, self, x, y, albedo, counters);
        }
        let rays: Vec<(Vec3, Vec3, Option<Hit>)> = (0..scene.render.spp)
            .map(|s| {
                let (o, d, _) = eye_ray(scene, x, y, s);
                (o, d, scene.accel.closest(o, d, f32::INFINITY))
            })
            .collect();
        let fv = self.first_vertex(scene, &rays, counters);
        render_pixel_with(scene, x, y, albedo, counters, |s, o, d, rng, c, first| self.trace(scene, o, d, rays[s as usize].2, &fv, rng, c, first))
    }
}
