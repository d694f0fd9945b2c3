//! `brute`: every gather point (the first hit of each eye ray) against every VPL, each with
//! its own shadow ray. Exact for the VPL set: the answer lightcuts approximates.

use glam::Vec3;

use super::Integrator;
use super::vpl_eval::{first_hit, unit_contribution};
use crate::render::film::FirstHit;
use crate::render::light::vpl::VplSet;
use crate::render::sampling::Rng;
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

pub struct Brute<'a> {
    pub vpls: &'a VplSet,
}

impl Integrator for Brute<'_> {
    fn radiance(&self, scene: &Scene, o: Vec3, d: Vec3, _rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        let (mut l, gather) = first_hit(scene, o, d, c, first);
        if let Some((sp, m)) = gather {
            let mat = &scene.materials[m as usize];
            for vpl in &self.vpls.vpls {
                l += unit_contribution(scene, &sp, mat, vpl, self.vpls.min_distance, c) * vpl.intensity;
            }
        }
        l
    }
}
