//! Caustic photons aimed at the sharp objects (Jensen's projection maps, in their simplest
//! form: a bounding sphere). A photon leaves its light towards the sphere around every
//! shape of a sharp material, and its power is divided by the density of that choice, so
//! the caustic map stays an unbiased flux estimate of the paths that start towards the
//! sphere, which are all the caustic paths there are (a caustic path's first hit is sharp).
//!
//! - Area lights: a point drawn on the light by area, a direction uniform in the cone
//!   subtending the sphere (all directions when the point is inside it); power
//!   `Le cos θ A / (pdf_cone N)`, nothing when the direction is behind the emitter.
//! - Point lights: the same cone; power `I / (pdf_cone N)`.
//! - Sun and environment: parallel photons from a disk of the sphere's radius facing the
//!   light, outside the scene: power `E π R² / N` (environment: `L(ω) / pdf(ω) π R² / N`).

use std::f32::consts::PI;

use glam::Vec3;

use crate::render::geometry::{Geometry, offset_scale};
use crate::render::light::Light;
use crate::render::sampling::{Rng, basis, concentric_disk};
use crate::render::scene::Scene;

/// A sphere around a set of shapes.
#[derive(Clone, Copy, Debug)]
pub struct Target {
    pub center: Vec3,
    pub radius: f32,
}

/// The bounding sphere of the shapes whose material is sharp (`None` when there are none).
pub fn sharp_target(scene: &Scene, sharp: &[bool]) -> Option<Target> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for shape in scene.accel.shapes.iter().filter(|s| sharp[s.material as usize]) {
        match &shape.geometry {
            Geometry::Mesh(m) => {
                for &p in &m.positions {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
            Geometry::Sphere(s) => {
                lo = lo.min(s.center - Vec3::splat(s.radius));
                hi = hi.max(s.center + Vec3::splat(s.radius));
            }
        }
    }
    if !(lo.x <= hi.x) {
        return None;
    }
    let center = 0.5 * (lo + hi);
    Some(Target { center, radius: (0.5 * (hi - lo).length()).max(1e-6) * (1.0 + 1e-4) })
}

/// A direction from `p` towards the target sphere and its solid-angle density.
fn towards(p: Vec3, target: &Target, rng: &mut Rng) -> (Vec3, f32) {
    let to = target.center - p;
    let d2 = to.length_squared();
    let (u1, u2) = (rng.uniform(), rng.uniform());
    let phi = 2.0 * PI * u2;
    if d2 <= target.radius * target.radius {
        let z = 1.0 - 2.0 * u1;
        let r = (1.0 - z * z).max(0.0).sqrt();
        return (Vec3::new(r * phi.cos(), r * phi.sin(), z), 1.0 / (4.0 * PI));
    }
    let cos_max = (1.0 - target.radius * target.radius / d2).max(0.0).sqrt();
    let cos = 1.0 - u1 * (1.0 - cos_max);
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let w = to / d2.sqrt();
    let (t, b) = basis(w);
    ((t * phi.cos() * sin + b * phi.sin() * sin + w * cos).normalize(), 1.0 / (2.0 * PI * (1.0 - cos_max)).max(f32::MIN_POSITIVE))
}

/// Starts a caustic photon from `light` towards `target`: origin, direction, and the flux
/// it carries for one photon shot (to be divided by the number shot and the light's
/// selection probability).
pub fn emit_towards(scene: &Scene, light: &Light, target: &Target, rng: &mut Rng) -> Option<(Vec3, Vec3, Vec3)> {
    match light {
        Light::Area { radiance, area, .. } => {
            let (q, nq, _) = light.sample_point(rng.uniform2())?;
            let (d, pdf) = towards(q, target, rng);
            let cos = d.dot(nq);
            if cos <= 0.0 {
                return None;
            }
            Some((q + nq * offset_scale(q), d, *radiance * (cos * *area / pdf)))
        }
        Light::Point { position, intensity } => {
            let (d, pdf) = towards(*position, target, rng);
            Some((*position, d, *intensity / pdf))
        }
        Light::Sun { direction, irradiance } => Some(parallel(scene, *direction, target, rng, *irradiance)),
        Light::Environment(env) => {
            let (dir, pdf) = env.sample(rng.uniform2());
            if !(pdf > 0.0) {
                return None;
            }
            Some(parallel(scene, dir, target, rng, env.radiance(dir) / pdf))
        }
    }
}

/// A parallel photon arriving from `dir` through the disk of the target's radius facing it,
/// starting outside the scene; `irradiance` times the disk's area.
fn parallel(scene: &Scene, dir: Vec3, target: &Target, rng: &mut Rng, irradiance: Vec3) -> (Vec3, Vec3, Vec3) {
    let (lo, hi) = scene.accel.bounds();
    let outside = 0.5 * (hi - lo).length() * 2.0 + (target.center - 0.5 * (lo + hi)).length();
    let (t, b) = basis(dir);
    let d = concentric_disk(rng.uniform2()) * target.radius;
    let o = target.center + dir * outside + t * d.x + b * d.y;
    (o, -dir, irradiance * (PI * target.radius * target.radius))
}
