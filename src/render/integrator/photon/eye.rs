//! The camera side of the photon integrator: eye paths through sharp surfaces to the first
//! non-sharp hit (the *visible point*), direct light there by light sampling, and final
//! gathering with importance-sampled gather rays whose hits are looked up in the global
//! map.
//!
//! **What counts each light path once.**
//! - Emission (area lights, the environment) seen by the camera directly or through sharp
//!   bounces: counted on the eye path (no light sampling happens at sharp vertices).
//! - Direct light at the visible point: light sampling only; a gather ray that reaches an
//!   emitter straight away adds nothing.
//! - Light reaching the visible point through sharp surfaces (caustics): from the caustic
//!   map when there is one, and then gather rays through sharp surfaces add no emission;
//!   without a caustic map, those gather rays count the emission they reach.
//! - Everything else arrives from a non-sharp surface, whose outgoing radiance is the
//!   global map's estimate at the gather ray's (first non-sharp) hit.

use glam::Vec3;

use super::map::PhotonMap;
use crate::render::film::FirstHit;
use crate::render::importance::table::{ViewTable, ViewTables};
use crate::render::importance::{BuildSettings, Importance};
use crate::render::integrator::record_first;
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::Rng;
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

/// What the eye side needs of the set-up.
#[derive(Clone, Copy, Debug)]
pub struct EyeSettings<'a> {
    /// `sharp[m]`: material `m` is traced through, never looked up.
    pub sharp: &'a [bool],
    /// `cosine[m]`: gather rays leave material `m` by cosine sampling ([`super::cosine_sampled`]).
    pub cosine: &'a [bool],
    pub build: BuildSettings,
    /// The importance function's settings on sharp materials.
    pub build_sharp: BuildSettings,
    /// Sharp bounces of an eye or gather path at most.
    pub max_depth: u32,
    pub k: u32,
    pub max_radius: f32,
    /// The materials' view-binned importance functions, where they have them.
    pub tables: &'a ViewTables,
}

/// The first non-sharp hit of an eye path, and the path's throughput to it.
pub struct VisiblePoint<'a> {
    pub sp: ShadingPoint,
    pub mat: &'a Material,
    pub beta: Vec3,
    /// Whether gather rays leave it by cosine sampling.
    pub cosine: bool,
    /// Its material's view-binned importance functions, if it has them.
    pub table: Option<&'a ViewTable>,
}

/// s1 at `sp` for light from `l`, counted; `None` (counted as not finite) for a NaN or
/// infinite value.
pub fn eval_counted(mat: &Material, sp: &ShadingPoint, l: Vec3, c: &mut RenderCounters) -> Option<Vec3> {
    c.shader_evals += 1;
    let f = mat.eval(sp, l);
    if f.is_finite() {
        Some(f)
    } else {
        c.nan_samples += 1;
        None
    }
}

/// A direction drawn from `imp` (built at `sp`), its pdf and s1 there; `None` for a
/// direction of zero pdf, below the geometric surface, or a not finite or zero s1.
pub fn sample_eval(imp: &Importance, mat: &Material, sp: &ShadingPoint, rng: &mut Rng, c: &mut RenderCounters) -> Option<(Vec3, f32, Vec3)> {
    let (dir, pdf) = sample_direction(imp, sp, rng)?;
    let f = eval_counted(mat, sp, dir, c)?;
    if f.max_element() > 0.0 { Some((dir, pdf, f)) } else { None }
}

/// A direction drawn from `imp` (built at `sp`) and its pdf; `None` for a direction of zero
/// pdf or below the geometric surface.
pub fn sample_direction(imp: &Importance, sp: &ShadingPoint, rng: &mut Rng) -> Option<(Vec3, f32)> {
    let s = imp.sample_leaf([rng.uniform(), rng.uniform()]);
    (s.pdf > 0.0 && s.dir.dot(sp.ng) > 0.0).then_some((s.dir, s.pdf))
}

/// A direction by cosine sampling about the shading normal and its pdf; `None` below the
/// geometric surface.
pub fn cosine_direction(sp: &ShadingPoint, rng: &mut Rng) -> Option<(Vec3, f32)> {
    let wi = crate::render::sampling::cosine_hemisphere(sp.n, rng.uniform2());
    let pdf = wi.dot(sp.n).max(0.0) / std::f32::consts::PI;
    (pdf > 0.0 && wi.dot(sp.ng) > 0.0).then_some((wi, pdf))
}

/// Continues a path at a sharp vertex: the next direction and the throughput factor
/// `s1 / pdf`, or `None` when the path ends.
fn sample_sharp(mat: &Material, table: Option<&ViewTable>, sp: &ShadingPoint, build: &BuildSettings, rng: &mut Rng, c: &mut RenderCounters) -> Option<(Vec3, Vec3)> {
    let (imp, made) = Importance::at(mat, table, sp, build);
    c.bound_evals += made as u64;
    let (dir, pdf, f) = sample_eval(&imp, mat, sp, rng, c)?;
    Some((dir, f / pdf))
}

/// Follows the ray `(o, d)` through sharp surfaces. Returns the emission the path saw
/// (weighted by its throughput) where `count_emission(bounce)` says it counts, and its
/// first non-sharp hit, if it reaches one. Fills `first` at the first hit (eye paths).
fn walk<'s>(scene: &'s Scene, eye: &EyeSettings<'s>, mut o: Vec3, mut d: Vec3, count_emission: &dyn Fn(u32) -> bool, rng: &mut Rng, c: &mut RenderCounters, mut first: Option<&mut FirstHit>) -> (Vec3, Option<VisiblePoint<'s>>) {
    let mut beta = Vec3::ONE;
    let mut l = Vec3::ZERO;
    for bounce in 0..=eye.max_depth {
        c.closest_rays += 1;
        let Some(hit) = scene.accel.closest(o, d, f32::INFINITY) else {
            if let (Some(env), true) = (scene.lights.env(), count_emission(bounce)) {
                l += beta * env.radiance(d);
            }
            break;
        };
        let s = scene.accel.surface(o, d, hit);
        let shape = &scene.accel.shapes[s.shape as usize];
        if let (Some(le), true) = (shape.emission, s.front && count_emission(bounce)) {
            l += beta * le;
        }
        let m = shape.material as usize;
        let mat = &scene.materials[m];
        let sp = ShadingPoint::new(&s, d, mat.two_sided);
        if let (Some(first), 0) = (first.as_deref_mut(), bounce) {
            record_first(first, scene, &s, sp.as_ref());
        }
        let Some(sp) = sp else { break };
        if !eye.sharp[m] {
            return (l, Some(VisiblePoint { sp, mat, beta, cosine: eye.cosine[m], table: eye.tables.get(m) }));
        }
        if bounce == eye.max_depth {
            break;
        }
        let Some((wi, w)) = sample_sharp(mat, eye.tables.get(m), &sp, &eye.build_sharp, rng, c) else { break };
        beta *= w;
        o = sp.spawn(wi);
        d = wi;
    }
    (l, None)
}

/// Follows the eye ray `(o, d)` through sharp surfaces: the emission it saw on the way
/// (all of it counts) and its visible point. Fills `first`.
pub fn visible_point<'s>(scene: &'s Scene, eye: &EyeSettings<'s>, o: Vec3, d: Vec3, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> (Vec3, Option<VisiblePoint<'s>>) {
    walk(scene, eye, o, d, &|_| true, rng, c, Some(first))
}

/// Direct light at `sp` by light sampling (one sample, lights chosen by power; no MIS: the
/// other strategies never count direct emission at a visible point).
pub fn direct(scene: &Scene, mat: &Material, sp: &ShadingPoint, rng: &mut Rng, c: &mut RenderCounters) -> Vec3 {
    let (u_pick, u) = (rng.uniform(), rng.uniform2());
    let Some(ls) = scene.lights.sample(sp.p, u_pick, u) else { return Vec3::ZERO };
    if ls.wi.dot(sp.ng) <= 0.0 {
        return Vec3::ZERO;
    }
    let Some(f) = eval_counted(mat, sp, ls.wi, c) else { return Vec3::ZERO };
    if f.max_element() <= 0.0 {
        return Vec3::ZERO;
    }
    c.shadow_rays += 1;
    if ls.unoccluded(&scene.accel, sp.spawn(ls.wi)) { f * ls.weight } else { Vec3::ZERO }
}

/// The indirect light at the visible point from `n` gather rays drawn from its importance
/// function, or by cosine sampling on a material whose importance function would remove
/// little variance (their mean).
pub fn gather(scene: &Scene, eye: &EyeSettings, global: &PhotonMap, caustics_mapped: bool, vp: &VisiblePoint, n: u32, rng: &mut Rng, c: &mut RenderCounters) -> Vec3 {
    if n == 0 {
        return Vec3::ZERO;
    }
    if vp.cosine {
        let mut sum = Vec3::ZERO;
        for _ in 0..n {
            let Some((dir, pdf)) = cosine_direction(&vp.sp, rng) else { continue };
            let Some(f) = eval_counted(vp.mat, &vp.sp, dir, c) else { continue };
            if f.max_element() > 0.0 {
                sum += f / pdf * gather_ray(scene, eye, global, caustics_mapped, vp.sp.spawn(dir), dir, rng, c);
            }
        }
        return sum / n as f32;
    }
    let (imp, made) = Importance::at(vp.mat, vp.table, &vp.sp, &eye.build);
    c.bound_evals += made as u64;
    let mut sum = Vec3::ZERO;
    for _ in 0..n {
        if let Some((dir, pdf, f)) = sample_eval(&imp, vp.mat, &vp.sp, rng, c) {
            sum += f / pdf * gather_ray(scene, eye, global, caustics_mapped, vp.sp.spawn(dir), dir, rng, c);
        }
    }
    sum / n as f32
}

/// The radiance arriving back along one gather ray: the global map at its first non-sharp
/// hit, through sharp surfaces (with their emission when the caustics are not mapped).
fn gather_ray(scene: &Scene, eye: &EyeSettings, global: &PhotonMap, caustics_mapped: bool, o: Vec3, d: Vec3, rng: &mut Rng, c: &mut RenderCounters) -> Vec3 {
    let (l, vp) = walk(scene, eye, o, d, &|bounce| bounce > 0 && !caustics_mapped, rng, c, None);
    match vp {
        Some(vp) => l + vp.beta * global.radiance(vp.mat, &vp.sp, eye.k, eye.max_radius, c),
        None => l,
    }
}
