//! Lights: area emitters (emissive shapes), point lights, the sun and the environment, with
//! next-event sampling for the path tracer; [`vpl`] turns them into virtual point lights.

pub mod env;
pub mod vpl;

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use super::geometry::accel::Accel;
use super::geometry::{Geometry, offset_scale};
use super::sampling::{Distribution1D, luminance, triangle_barycentric};
pub use env::EnvMap;

/// An emitting triangle of an area light, in world space.
#[derive(Clone, Copy, Debug)]
pub struct EmitterTriangle {
    pub v0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    /// Unit normal of the emitting (front) side.
    pub n: Vec3,
}

#[derive(Debug)]
pub enum Light {
    /// An emissive shape: radiance `radiance` from its front side.
    Area { shape: u32, radiance: Vec3, triangles: Vec<EmitterTriangle>, pick: Distribution1D, area: f32, sphere: Option<(Vec3, f32)> },
    Point { position: Vec3, intensity: Vec3 },
    /// Parallel light arriving from `direction` (unit, from the scene towards the sun) with
    /// irradiance `irradiance` on a surface facing it.
    Sun { direction: Vec3, irradiance: Vec3 },
    Environment(EnvMap),
}

/// A sampled light direction at a shading point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the shading point towards the light.
    pub wi: Vec3,
    /// Distance to the sampled point (infinite for the sun and the environment).
    pub distance: f32,
    /// Radiance (area, environment) or irradiance-like value (point, sun) arriving along wi,
    /// already divided by the solid-angle density for area and environment samples.
    pub weight: Vec3,
    /// Solid-angle density of this direction under light sampling times the probability of
    /// choosing this light (0 for delta lights: no MIS).
    pub pdf: f32,
    /// The light's own point, offset off its surface (area lights), for the shadow ray.
    pub point: Option<Vec3>,
}

impl LightSample {
    /// Whether nothing blocks the shadow ray from `from` (just off the shading point) to the
    /// sampled light: to its point (area lights) or along `wi` to infinity.
    pub fn unoccluded(&self, accel: &Accel, from: Vec3) -> bool {
        match self.point {
            Some(q) => accel.visible(from, q),
            None => !accel.occluded(from, self.wi, f32::INFINITY),
        }
    }
}

#[derive(Debug, Default)]
pub struct Lights {
    pub lights: Vec<Light>,
    /// Light selection for next-event estimation, proportional to estimated power.
    select: Option<Distribution1D>,
    /// For each shape, the area light it is (if any).
    shape_light: Vec<Option<u32>>,
    /// Index of the environment light, if any.
    pub environment: Option<u32>,
}

impl Lights {
    /// Area lights come from the emissive shapes of `accel`; `others` are point, sun and
    /// environment lights. `scene_radius` sizes the power estimate of infinite lights.
    pub fn new(accel: &Accel, others: Vec<Light>) -> Lights {
        let mut lights = Vec::new();
        let mut shape_light = vec![None; accel.shapes.len()];
        for (s, shape) in accel.shapes.iter().enumerate() {
            let Some(radiance) = shape.emission else { continue };
            if radiance.max_element() <= 0.0 {
                continue;
            }
            let (triangles, sphere) = match &shape.geometry {
                Geometry::Mesh(m) => {
                    let tris = m
                        .indices
                        .iter()
                        .map(|t| {
                            let [a, b, c] = t.map(|k| m.positions[k as usize]);
                            EmitterTriangle { v0: a, e1: b - a, e2: c - a, n: (b - a).cross(c - a).normalize_or_zero() }
                        })
                        .collect::<Vec<_>>();
                    (tris, None)
                }
                Geometry::Sphere(sp) => (Vec::new(), Some((sp.center, sp.radius))),
            };
            let (pick, area) = if let Some((_, r)) = sphere {
                (Distribution1D::new(&[1.0]), 4.0 * PI * r * r)
            } else {
                let areas: Vec<f32> = triangles.iter().map(|t| 0.5 * t.e1.cross(t.e2).length()).collect();
                (Distribution1D::new(&areas), areas.iter().sum())
            };
            if !(area > 0.0) {
                continue;
            }
            shape_light[s] = Some(lights.len() as u32);
            lights.push(Light::Area { shape: s as u32, radiance, triangles, pick, area, sphere });
        }
        let mut environment = None;
        for l in others {
            if matches!(l, Light::Environment(_)) {
                environment = Some(lights.len() as u32);
            }
            lights.push(l);
        }
        let radius = 0.5 * accel.diagonal().max(1e-6);
        let powers: Vec<f32> = lights.iter().map(|l| l.power_estimate(radius)).collect();
        let select = if lights.is_empty() { None } else { Some(Distribution1D::new(&powers)) };
        Lights { lights, select, shape_light, environment }
    }

    pub fn is_empty(&self) -> bool {
        self.lights.is_empty()
    }

    /// The area light a shape is, if it emits.
    pub fn light_of_shape(&self, shape: u32) -> Option<u32> {
        self.shape_light.get(shape as usize).copied().flatten()
    }

    /// A light drawn in proportion to estimated power (as next-event estimation draws
    /// them) and its probability; `None` without lights.
    pub fn select_by_power(&self, u: f32) -> Option<(usize, f32)> {
        let select = self.select.as_ref()?;
        let (k, _) = select.sample(u);
        let pmf = select.pmf(k);
        if pmf > 0.0 { Some((k, pmf)) } else { None }
    }

    pub fn select_pmf(&self, light: u32) -> f32 {
        self.select.as_ref().map_or(0.0, |d| d.pmf(light as usize))
    }

    pub fn env(&self) -> Option<&EnvMap> {
        self.environment.map(|i| match &self.lights[i as usize] {
            Light::Environment(e) => e,
            _ => unreachable!("the environment index names an environment light"),
        })
    }

    /// Next-event estimation: picks a light by power and samples a direction towards it
    /// from `p`. `u_pick` picks the light; `u` samples on it.
    pub fn sample(&self, p: Vec3, u_pick: f32, u: Vec2) -> Option<LightSample> {
        let (k, pmf) = self.select_by_power(u_pick)?;
        let mut s = self.lights[k].sample(p, u)?;
        s.weight /= pmf;
        s.pdf *= pmf;
        Some(s)
    }

    /// Next-event estimation's choice of lights for a scene: every light when there are 2 to
    /// [`EVERY_LIGHT_MAX`], which takes out the variance of the choice (on scenes/glossy.toml,
    /// a bright sun and a small light reflected in the same glossy lobes, most of the
    /// image's variance: docs/PERFORMANCE.md); else one by power (with one light the two are
    /// the same estimator, and this one keeps the images of one-light scenes as they were).
    pub fn next_event_strategy(&self) -> NextEvent {
        if (2..=EVERY_LIGHT_MAX).contains(&self.lights.len()) { NextEvent::EveryLight } else { NextEvent::OneByPower }
    }

    /// The probability that next-event estimation under `strategy` samples light `light`.
    fn inclusion(&self, light: u32, strategy: NextEvent) -> f32 {
        match strategy {
            NextEvent::EveryLight => 1.0,
            NextEvent::OneByPower => self.select_pmf(light),
        }
    }

    /// Density (solid angle, times the probability that `strategy` samples this light) with
    /// which next-event estimation would pick direction `wi` from `p` reaching `q` on area
    /// light `light` (for MIS).
    pub fn pdf_area(&self, light: u32, p: Vec3, q: Vec3, nq: Vec3, strategy: NextEvent) -> f32 {
        let Light::Area { area, .. } = &self.lights[light as usize] else { return 0.0 };
        let d = q - p;
        let dist2 = d.length_squared();
        let cos = (-d.normalize()).dot(nq);
        if cos <= 0.0 {
            return 0.0;
        }
        self.inclusion(light, strategy) * dist2 / (cos * area)
    }

    /// Density of sampling the environment in direction `wi` under `strategy`.
    pub fn pdf_env(&self, wi: Vec3, strategy: NextEvent) -> f32 {
        match (self.environment, self.env()) {
            (Some(i), Some(e)) => self.inclusion(i, strategy) * e.pdf(wi),
            _ => 0.0,
        }
    }
}

/// Scenes with at most this many lights sample each of them at every vertex.
pub const EVERY_LIGHT_MAX: usize = 8;

/// How next-event estimation chooses the lights it samples at a vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NextEvent {
    /// One light, drawn in proportion to estimated power ([`Lights::sample`]).
    OneByPower,
    /// Every light, one sample each ([`Light::sample`]).
    EveryLight,
}

impl Light {
    /// Luminance of emitted power (infinite lights: as if on a disk of the scene's radius).
    pub fn power_estimate(&self, radius: f32) -> f32 {
        match self {
            Light::Area { radiance, area, .. } => luminance(*radiance) * PI * area,
            Light::Point { intensity, .. } => luminance(*intensity) * 4.0 * PI,
            Light::Sun { irradiance, .. } => luminance(*irradiance) * PI * radius * radius,
            Light::Environment(e) => e.mean_luminance() * 4.0 * PI * PI * radius * radius,
        }
    }

    pub fn is_delta(&self) -> bool {
        matches!(self, Light::Point { .. } | Light::Sun { .. })
    }

    /// A point on an area light: position, front normal, and the area density (1 / area).
    pub fn sample_point(&self, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        let Light::Area { triangles, pick, area, sphere, .. } = self else { return None };
        if let Some((c, r)) = sphere {
            let z = 1.0 - 2.0 * u.x;
            let phi = 2.0 * PI * u.y;
            let s = (1.0 - z * z).max(0.0).sqrt();
            let n = Vec3::new(s * phi.cos(), s * phi.sin(), z);
            return Some((*c + n * *r, n, 1.0 / area));
        }
        let (i, rem) = pick.sample(u.x);
        let t = &triangles[i];
        let b = triangle_barycentric(Vec2::new(rem, u.y));
        Some((t.v0 + t.e1 * b.x + t.e2 * b.y, t.n, 1.0 / area))
    }

    pub fn sample(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        match self {
            Light::Area { radiance, .. } => {
                let (q, nq, pdf_area) = self.sample_point(u)?;
                let d = q - p;
                let dist2 = d.length_squared();
                let dist = dist2.sqrt();
                if !(dist > 0.0) {
                    return None;
                }
                let wi = d / dist;
                let cos = (-wi).dot(nq);
                if cos <= 0.0 {
                    return None;
                }
                let pdf = pdf_area * dist2 / cos;
                let point = q + nq * offset_scale(q);
                Some(LightSample { wi, distance: dist, weight: *radiance / pdf, pdf, point: Some(point) })
            }
            Light::Point { position, intensity } => {
                let d = *position - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0) {
                    return None;
                }
                let dist = dist2.sqrt();
                Some(LightSample { wi: d / dist, distance: dist, weight: *intensity / dist2, pdf: 0.0, point: Some(*position) })
            }
            Light::Sun { direction, irradiance } => Some(LightSample { wi: *direction, distance: f32::INFINITY, weight: *irradiance, pdf: 0.0, point: None }),
            Light::Environment(e) => {
                let (wi, pdf) = e.sample(u);
                if !(pdf > 0.0) {
                    return None;
                }
                Some(LightSample { wi, distance: f32::INFINITY, weight: e.radiance(wi) / pdf, pdf, point: None })
            }
        }
    }
}
