//! `lightcuts`: the gather point of each eye ray (as `brute`), lit by a lightcut over the
//! scene's VPLs instead of the full sum.

use glam::Vec3;

use super::Integrator;
use super::brute::first_hit;
use crate::render::film::FirstHit;
use crate::render::lightcuts::cut::{CutSettings, lightcut};
use crate::render::lightcuts::tree::LightTree;
use crate::render::sampling::Rng;
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

pub struct Lightcuts<'a> {
    pub tree: &'a LightTree,
    pub settings: CutSettings,
}

impl Integrator for Lightcuts<'_> {
    fn radiance(&self, scene: &Scene, o: Vec3, d: Vec3, _rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        let (mut l, gather) = first_hit(scene, o, d, c, first);
        if let Some((sp, m)) = gather {
            let cut = lightcut(scene, self.tree, &sp, &scene.materials[m as usize], &self.settings, c);
            l += cut.radiance;
            first.cut_size = cut.size as f32;
        }
        l
    }
}
