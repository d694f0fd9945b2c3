//! Multidimensional lightcuts (Walter et al. 2006): the gather points of all of a pixel's
//! eye rays ([`gather`]) and the VPLs are clustered together, and a cut through the product
//! of the gather tree and the light tree ([`cut`]) approximates the sum over every
//! (gather point, light) pair. Pair bounds come from the shaders' s3 variant over the
//! gather cluster's input boxes; a pair whose gather side is one point uses s2, and a pixel
//! with a single gather point is plain lightcuts.
//!
//! `mdlc`: multidimensional lightcuts over all of a pixel's eye rays. A pixel whose eye rays
//! found one gather point is plain lightcuts (s2); otherwise the product-graph cut (s3).

pub mod cut;
pub mod gather;

use glam::{DVec3, Vec3};

use super::vpl_eval::first_hit;
use super::{Integrator, accumulate_first, average_first, eye_ray, finite_or_count};
use super::lightcuts::Lightcuts;
use crate::render::film::FirstHit;
use crate::render::integrator::lightcuts::cut::{CutSettings, lightcut};
use crate::render::integrator::lightcuts::tree::LightTree;
use crate::render::integrator::mdlc::cut::product_cut;
use crate::render::integrator::mdlc::gather::{GatherPoint, GatherTree};
use crate::render::sampling::{Rng, stream};
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

pub struct Mdlc<'a> {
    pub tree: &'a LightTree,
    pub settings: CutSettings,
}

impl Integrator for Mdlc<'_> {
    /// One eye ray alone is a lightcut.
    fn radiance(&self, scene: &Scene, o: Vec3, d: Vec3, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        Lightcuts { tree: self.tree, settings: self.settings }.radiance(scene, o, d, rng, c, first)
    }

    fn pixel(&self, scene: &Scene, x: u32, y: u32, albedo: bool, c: &mut RenderCounters) -> (Vec3, FirstHit, u32) {
        let spp = scene.render.spp;
        let strength = 1.0 / spp as f32;
        let nan_before = c.nan_samples;
        let mut direct = DVec3::ZERO;
        let mut points = Vec::with_capacity(spp as usize);
        let mut first_sum = FirstHit::default();
        let mut hits = 0u32;
        for s in 0..spp {
            let (o, d, mut eye_rng) = eye_ray(scene, x, y, s);
            // The salt a lightcut of this eye ray alone would draw (see `Lightcuts`).
            let salt = eye_rng.next_u64();
            c.camera_rays += 1;
            let mut first = FirstHit { depth: f32::INFINITY, want_albedo: albedo, ..FirstHit::default() };
            let (emitted, gather) = first_hit(scene, o, d, c, &mut first);
            direct += finite_or_count(emitted, c).as_dvec3();
            accumulate_first(&mut first_sum, &mut hits, &first);
            if let Some((sp, material)) = gather {
                points.push(GatherPoint { sp, material, strength, salt });
            }
        }
        let mut radiance = direct / spp as f64;
        let pairs = match points.len() {
            0 => 0,
            1 => {
                let g = &points[0];
                // The pixel's one cut: its variance budget is the pixel's.
                let cut = lightcut(scene, self.tree, &g.sp, &scene.materials[g.material as usize], &self.settings, g.salt, 1, c);
                radiance += (cut.radiance * g.strength).as_dvec3();
                cut.size
            }
            _ => {
                let pixel = y as u64 * scene.render.width as u64 + x as u64;
                let mut rng = Rng::new(scene.render.seed, stream::GATHER_TREE, pixel);
                let s = &self.settings;
                let hulls_of = |m: u32| {
                    let mat = &scene.materials[m as usize];
                    (s.gather_hulls && s.bounds.bounds_with_shader(mat)).then_some(mat)
                };
                let gt = GatherTree::build(points, scene.accel.diagonal(), &mut rng, &hulls_of);
                let light_salt = rng.next_u64();
                let (l, pairs) = product_cut(scene, &gt, self.tree, light_salt, &self.settings, c);
                c.gather_points += 1;
                c.cut_size_sum += pairs as u64;
                c.cut_size_max = c.cut_size_max.max(pairs as u64);
                c.mdlc_pixels += 1;
                radiance += l.as_dvec3();
                pairs
            }
        };
        let mut first = average_first(&first_sum, hits, spp);
        first.cut_size = pairs as f32;
        let radiance = finite_or_count(radiance.as_vec3(), c);
        (radiance, first, (c.nan_samples - nan_before) as u32)
    }
}
