//! What the VPL integrators (brute, lightcuts, mdlc) share below them: the gather point an
//! eye ray finds, and one VPL's contribution there.

use glam::Vec3;

use super::record_first;
use crate::render::film::FirstHit;
use crate::render::light::vpl::Vpl;
use crate::render::material::{Material, ShadingPoint};
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

/// The contribution of one VPL at a shading point per unit of its intensity (s1 times the
/// geometric factor times visibility), or `None` when it is zero without a shadow ray.
#[inline]
pub fn unit_contribution(scene: &Scene, sp: &ShadingPoint, mat: &Material, vpl: &Vpl, min_distance: f32, c: &mut RenderCounters) -> Vec3 {
    let Some((wi, dist, g)) = vpl.geometry(sp.p, min_distance) else { return Vec3::ZERO };
    if wi.dot(sp.ng) <= 0.0 {
        return Vec3::ZERO;
    }
    c.shader_evals += 1;
    let f = mat.eval(sp, wi);
    if !f.is_finite() {
        c.nan_samples += 1;
        return Vec3::ZERO;
    }
    let unit = f * g;
    if unit.max_element() <= 0.0 {
        return Vec3::ZERO;
    }
    c.shadow_rays += 1;
    let from = sp.spawn(wi);
    let visible = if dist.is_finite() { scene.accel.visible(from, vpl.position) } else { !scene.accel.occluded(from, wi, f32::INFINITY) };
    if visible { unit } else { Vec3::ZERO }
}

/// What the eye sees at the first hit that is not VPL light: emission, or the environment
/// on a miss. Returns the shading point to gather at, if there is one.
pub fn first_hit(scene: &Scene, o: Vec3, d: Vec3, c: &mut RenderCounters, first: &mut FirstHit) -> (Vec3, Option<(ShadingPoint, u32)>) {
    c.closest_rays += 1;
    let Some(hit) = scene.accel.closest(o, d, f32::INFINITY) else {
        return (scene.lights.env().map_or(Vec3::ZERO, |e| e.radiance(d)), None);
    };
    let s = scene.accel.surface(o, d, hit);
    let shape = &scene.accel.shapes[s.shape as usize];
    let emitted = match (shape.emission, s.front) {
        (Some(le), true) => le,
        _ => Vec3::ZERO,
    };
    let mat = &scene.materials[shape.material as usize];
    let sp = ShadingPoint::new(&s, d, mat.two_sided);
    record_first(first, scene, &s, sp.as_ref());
    (emitted, sp.map(|sp| (sp, shape.material)))
}
