//! Lightcuts (Walter et al. 2005) with material bounds from the compiler's s2 variant or,
//! for comparison, hand-written analytic bounds: a light tree over the VPLs ([`tree`]),
//! bounds per cluster ([`bounds`], [`analytic`]) and the per-gather-point cut ([`cut`]).
//!
//! `lightcuts`: the gather point of each eye ray (as `brute`), lit by a lightcut over the
//! scene's VPLs instead of the full sum.

pub mod analytic;
pub mod bounds;
pub mod cut;
pub(crate) mod heap;
pub mod tree;

use glam::Vec3;

use super::Integrator;
use super::vpl_eval::first_hit;
use crate::render::film::FirstHit;
use crate::render::integrator::lightcuts::cut::{CutSettings, lightcut};
use crate::render::integrator::lightcuts::tree::LightTree;
use crate::render::sampling::Rng;
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

pub struct Lightcuts<'a> {
    pub tree: &'a LightTree,
    pub settings: CutSettings,
}

impl Integrator for Lightcuts<'_> {
    /// With per-pixel draws the eye ray's cut draws its light representatives from `rng`
    /// (one salt per eye ray); its variance budget is `spp` times a pixel's, as the pixel
    /// averages `spp` such cuts.
    fn radiance(&self, scene: &Scene, o: Vec3, d: Vec3, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        let salt = rng.next_u64();
        let (mut l, gather) = first_hit(scene, o, d, c, first);
        if let Some((sp, m)) = gather {
            let cut = lightcut(scene, self.tree, &sp, &scene.materials[m as usize], &self.settings, salt, scene.render.spp, c);
            l += cut.radiance;
            first.cut_size = cut.size as f32;
        }
        l
    }
}
