//! Virtual point lights (instant radiosity): the lights of a scene turned into many point
//! lights that `brute` (and lightcuts) sum over.
//!
//! - Area lights give oriented VPLs sampled on the emitter: intensity `Le * A / n` along the
//!   normal, falling off with the cosine.
//! - Point lights stay omni lights; the sun is one directional VPL; the environment gives
//!   directional VPLs importance-sampled by luminance.
//! - Indirect VPLs (only when the scene asks for indirect light): light paths start on the
//!   lights with their power, bounce with cosine sampling and s1 as the reflectance
//!   (throughput `s1 * pi / cos`, Russian roulette), and leave at every hit an oriented VPL
//!   that re-emits the reflected energy as a diffuse surface: intensity `flux * albedo / pi`,
//!   with the directional albedo (the hemispherical integral of s1 for the arriving light)
//!   estimated from 16 stratified cosine samples; `flux * Kd / pi` exactly for a diffuse
//!   material. The direction of glossy reflection at a VPL is lost (its energy is kept), the
//!   standard many-light approximation.
//! - Clamping: the distance in `1 / d^2` is floored at `min_distance * scene diagonal`, so
//!   the contribution of a VPL next to a gather point stays bounded (biased darker in
//!   corners; the same clamp goes into any bound on it).

use std::f32::consts::PI;

use glam::Vec3;
use rayon::prelude::*;

use super::{Light, Lights};
use crate::render::geometry::accel::Accel;
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::{Distribution1D, Rng, basis, cosine_hemisphere, stream};

/// What VPL generation reads from the scene's settings.
#[derive(Clone, Copy, Debug)]
pub struct VplSettings {
    /// VPLs sampled on the area lights and the environment (`vpl.direct`).
    pub direct: u32,
    /// Light paths traced for indirect VPLs; 0 when the scene is direct light only.
    pub indirect_paths: u32,
    /// Bounces of a light path at most (`render.max_depth`).
    pub max_depth: u32,
    /// The distance floor as a fraction of the scene diagonal (`vpl.min_distance`).
    pub min_distance: f32,
}

/// What a light path needs of the scene: where rays hit and what the hit shape is made of
/// (`materials` indexed by the shapes' material numbers).
struct World<'a> {
    accel: &'a Accel,
    materials: &'a [Material],
}

impl World<'_> {
    fn material_of_shape(&self, shape: u32) -> &Material {
        &self.materials[self.accel.shapes[shape as usize].material as usize]
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VplKind {
    /// Cosine emission about a unit normal.
    Oriented { normal: Vec3 },
    /// Equal intensity in every direction.
    Omni,
    /// Parallel light arriving from `direction` (unit, towards the light); `intensity` is
    /// the irradiance on a surface facing it.
    Directional { direction: Vec3 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vpl {
    pub position: Vec3,
    pub kind: VplKind,
    pub intensity: Vec3,
    /// 0 for VPLs on the lights, 1 and up for the bounces of light paths.
    pub bounce: u32,
}

#[derive(Clone, Debug, Default)]
pub struct VplSet {
    pub vpls: Vec<Vpl>,
    /// The floor on distances, in scene units.
    pub min_distance: f32,
}

impl VplSet {
    pub fn direct_count(&self) -> usize {
        self.vpls.iter().filter(|v| v.bounce == 0).count()
    }
}

impl Vpl {
    /// Unit direction from `p` towards the light, its distance (infinite for directional
    /// lights) and the geometric factor `G` with the clamp: the light's cosine over the
    /// floored squared distance (1 for directional lights). The light arriving along the
    /// direction is `intensity * G`.
    #[inline]
    pub fn geometry(&self, p: Vec3, min_distance: f32) -> Option<(Vec3, f32, f32)> {
        match self.kind {
            VplKind::Directional { direction } => Some((direction, f32::INFINITY, 1.0)),
            VplKind::Omni | VplKind::Oriented { .. } => {
                let d = self.position - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                let dist = dist2.sqrt();
                let wi = d / dist;
                let cos = match self.kind {
                    VplKind::Oriented { normal } => (-wi).dot(normal),
                    _ => 1.0,
                };
                if cos <= 0.0 {
                    return None;
                }
                Some((wi, dist, cos / dist2.max(min_distance * min_distance)))
            }
        }
    }
}

/// Number of samples for each light in proportion to `weights`, at least one for a light
/// of non-zero weight (so no light is dropped).
fn allocate(total: u32, weights: &[f32]) -> Vec<u32> {
    let sum: f64 = weights.iter().map(|&w| w.max(0.0) as f64).sum();
    weights.iter().map(|&w| if w > 0.0 && sum > 0.0 { ((total as f64 * w as f64 / sum).round() as u32).max(1) } else { 0 }).collect()
}

/// Generates the VPLs of the `lights` in the scene `accel` (whose shapes' materials are
/// `materials`): deterministic for the seed (each VPL and each light path has its own
/// generator), in a fixed order.
pub fn generate(accel: &Accel, lights: &Lights, materials: &[Material], settings: &VplSettings, seed: u64) -> VplSet {
    let radius = 0.5 * accel.diagonal().max(1e-6);
    let (lo, hi) = accel.bounds();
    let center = 0.5 * (lo + hi);
    let mut vpls = Vec::new();
    // Direct: sampled lights share `vpl.direct` in proportion to power.
    let sampled: Vec<f32> = lights.lights.iter().map(|l| if matches!(l, Light::Area { .. } | Light::Environment(_)) { l.power_estimate(radius) } else { 0.0 }).collect();
    let counts = allocate(settings.direct, &sampled);
    let mut index = 0u64;
    for (k, light) in lights.lights.iter().enumerate() {
        match light {
            Light::Point { position, intensity } => vpls.push(Vpl { position: *position, kind: VplKind::Omni, intensity: *intensity, bounce: 0 }),
            Light::Sun { direction, irradiance } => vpls.push(Vpl { position: center + *direction * radius * 4.0, kind: VplKind::Directional { direction: *direction }, intensity: *irradiance, bounce: 0 }),
            Light::Area { radiance, area, .. } => {
                let n = counts[k];
                for _ in 0..n {
                    let mut rng = Rng::new(seed, stream::VPL_DIRECT, index);
                    index += 1;
                    if let Some((q, nq, _)) = light.sample_point(rng.uniform2()) {
                        vpls.push(Vpl { position: q, kind: VplKind::Oriented { normal: nq }, intensity: *radiance * (*area / n as f32), bounce: 0 });
                    }
                }
            }
            Light::Environment(env) => {
                let n = counts[k];
                for _ in 0..n {
                    let mut rng = Rng::new(seed, stream::VPL_DIRECT, index);
                    index += 1;
                    let (dir, pdf) = env.sample(rng.uniform2());
                    if pdf > 0.0 {
                        vpls.push(Vpl { position: center + dir * radius * 4.0, kind: VplKind::Directional { direction: dir }, intensity: env.radiance(dir) / (pdf * n as f32), bounce: 0 });
                    }
                }
            }
        }
    }
    if settings.indirect_paths > 0 {
        vpls.extend(indirect(&World { accel, materials }, lights, settings, seed, radius, center));
    }
    VplSet { vpls, min_distance: settings.min_distance * accel.diagonal() }
}

/// Cosine-sampled directions per indirect VPL for its albedo estimate.
const ALBEDO_SAMPLES: u32 = 16;

/// The directional albedo for light arriving along the shading point's `I`: the integral of
/// s1 over the hemisphere, estimated with stratified cosine-weighted samples (exactly Kd for
/// a diffuse material, whatever the samples). The VPL re-emits this energy as a diffuse
/// surface would; taking s1 at one direction instead would put a glossy lobe's peak into
/// every direction.
fn directional_albedo(mat: &Material, sp: &ShadingPoint, rng: &mut Rng) -> Vec3 {
    let n = ALBEDO_SAMPLES;
    let side = (n as f32).sqrt() as u32;
    let mut sum = Vec3::ZERO;
    for k in 0..n {
        let (i, j) = (k % side, k / side);
        let u = glam::Vec2::new((i as f32 + rng.uniform()) / side as f32, (j as f32 + rng.uniform()) / side as f32);
        let wi = cosine_hemisphere(sp.n, u);
        let cos = wi.dot(sp.n);
        if cos > 0.0 {
            let f = mat.eval(sp, wi);
            if f.is_finite() {
                sum += f * (PI / cos);
            }
        }
    }
    sum / n as f32
}

/// Starts a light path from `light` (shared with the photon tracer): origin, direction,
/// and the light's whole flux carried by this one path (area: `Le * pi * A` with cosine
/// emission; point: `I * 4 pi`; sun and environment: from a disk of the scene's `radius`
/// facing the light, outside the scene).
pub fn emit(light: &Light, rng: &mut Rng, radius: f32, center: Vec3) -> Option<(Vec3, Vec3, Vec3)> {
    match light {
        Light::Area { radiance, area, .. } => {
            let (q, nq, _) = light.sample_point(rng.uniform2())?;
            let d = cosine_hemisphere(nq, rng.uniform2());
            Some((q + nq * crate::render::geometry::offset_scale(q), d, *radiance * PI * *area))
        }
        Light::Point { position, intensity } => {
            let z = 1.0 - 2.0 * rng.uniform();
            let phi = 2.0 * PI * rng.uniform();
            let r = (1.0 - z * z).max(0.0).sqrt();
            Some((*position, Vec3::new(r * phi.cos(), r * phi.sin(), z), *intensity * 4.0 * PI))
        }
        Light::Sun { direction, irradiance } => {
            let (o, flux) = disk_origin(*direction, rng, radius, center);
            Some((o, -*direction, *irradiance * flux))
        }
        Light::Environment(env) => {
            let (dir, pdf) = env.sample(rng.uniform2());
            if !(pdf > 0.0) {
                return None;
            }
            let (o, flux) = disk_origin(dir, rng, radius, center);
            Some((o, -dir, env.radiance(dir) * (flux / pdf)))
        }
    }
}

/// A point on the disk of the scene's radius facing `dir`, outside the scene; the disk area.
fn disk_origin(dir: Vec3, rng: &mut Rng, radius: f32, center: Vec3) -> (Vec3, f32) {
    let (t, b) = basis(dir);
    let d = crate::render::sampling::concentric_disk(rng.uniform2()) * radius;
    (center + dir * (2.0 * radius) + t * d.x + b * d.y, PI * radius * radius)
}

fn indirect(world: &World, lights: &Lights, settings: &VplSettings, seed: u64, radius: f32, center: Vec3) -> Vec<Vpl> {
    let paths = settings.indirect_paths;
    let powers: Vec<f32> = lights.lights.iter().map(|l| l.power_estimate(radius)).collect();
    let pick = Distribution1D::new(&powers);
    // A scene without lights has no light paths (sampling an empty distribution is a bug; the
    // scene_file fuzz target found it).
    if pick.is_empty() {
        return Vec::new();
    }
    let max_bounces = settings.max_depth.max(1);
    let per_path: Vec<Vec<Vpl>> = (0..paths as u64)
        .into_par_iter()
        .map(|k| {
            let mut out = Vec::new();
            let mut rng = Rng::new(seed, stream::VPL_INDIRECT, k);
            let (li, _) = pick.sample(rng.uniform());
            let pmf = pick.pmf(li);
            if !(pmf > 0.0) {
                return out;
            }
            let Some((mut o, mut d, flux)) = emit(&lights.lights[li], &mut rng, radius, center) else { return out };
            let mut flux = flux / (pmf * paths as f32);
            // Each hit of the path is lit by `flux` and re-emits towards the gather points,
            // which is the light's (bounce)th bounce; max_bounces - 1 bounces are left after
            // the gather point's own.
            for bounce in 1..max_bounces {
                let Some(hit) = world.accel.trace(o, d) else { break };
                let mat = world.material_of_shape(hit.shape);
                let Some(sp) = ShadingPoint::new(&hit, d, mat.two_sided) else { break };
                let intensity = flux * directional_albedo(mat, &sp, &mut rng) / PI;
                if intensity.is_finite() && intensity.max_element() > 0.0 {
                    out.push(Vpl { position: sp.spawn(-d), kind: VplKind::Oriented { normal: sp.n }, intensity, bounce });
                }
                let wi = cosine_hemisphere(sp.n, rng.uniform2());
                let cos = wi.dot(sp.n);
                if !(cos > 0.0) || wi.dot(sp.ng) <= 0.0 {
                    break;
                }
                let f = mat.eval(&sp, wi);
                let throughput = f * (PI / cos);
                if !throughput.is_finite() {
                    break;
                }
                let p = throughput.max_element().min(1.0);
                if !(p > 0.0) || rng.uniform() >= p {
                    break;
                }
                flux *= throughput / p;
                o = sp.spawn(wi);
                d = wi;
            }
            out
        })
        .collect();
    per_path.into_iter().flatten().collect()
}
