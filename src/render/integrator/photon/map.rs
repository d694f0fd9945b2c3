//! A photon map: the stored photons and a balanced kd-tree over their positions (kiddo's
//! `ImmutableKdTree`), with the two estimates the integrator makes from it.
//!
//! **Radiance estimate** (Jensen): `L(x, ωo) ≈ Σ_p f_r(x, ω_p, ωo) ΔΦ_p w_p / (c π r²)`
//! over the k nearest photons within `max_radius`, with `r` the distance of the k-th (or
//! `max_radius` when fewer are found) and the cone filter `w_p = 1 − d_p / r`,
//! normalised by `c = 1 − 2/3` (so a uniform density is estimated without bias).
//!
//! **f without the cosine.** The shader's s1 is `f_r · (N·L)`; the estimate needs `f_r`
//! alone, so it takes `s1(L = ω_p) / max(N·ω_p, COS_MIN)` with the shading normal N the
//! shader was given (a shader that bends its own normal, as a normal map does, is divided
//! by the unbent cosine: an approximation). Photons arriving from below the shading
//! horizon (`N·ω_p <= 0`) add nothing; within `COS_MIN` of grazing the division is clamped
//! (slightly dark for those photons, which carry a negligible share of the flux), so a
//! rounding in s1 near grazing cannot blow up.
//!
//! **Surface filter.** Photons whose stored normal faces away from the query's
//! (`n_p · n < NORMAL_DOT_MIN`) do not count: the other side of a thin wall. Photons of a
//! perpendicular wall in a corner do count: they stand in for the part of the disc beyond
//! the corner. (Measured once, by hand, on 2026-12-17 for commit 966af67b, not by any test:
//! on the Cornell box at 100000 photons, off the light, rejecting them (`0.7`) made the
//! image 0.9% darker than the path tracer's, keeping them 0.2-1.2%. What a test checks of
//! the kept photons is tests/photon.rs's agreement with the path tracer on that box.)

use std::num::NonZero;

use glam::Vec3;
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;

use super::eye::eval_counted;
use super::trace::Photon;
use crate::render::material::{Material, ShadingPoint};
use crate::render::stats::RenderCounters;

/// Cosines below this are taken as this when the cosine is divided out of s1.
pub const COS_MIN: f32 = 1e-2;

/// A photon counts in an estimate only if its normal and the query's agree this well.
pub const NORMAL_DOT_MIN: f32 = 0.0;

/// Memory per stored photon: the photon, its position in the tree and its index.
pub const BYTES_PER_PHOTON: u128 = (std::mem::size_of::<Photon>() + 16) as u128;

pub struct PhotonMap {
    photons: Vec<Photon>,
    tree: Option<ImmutableKdTree<f32, u32, 3, 32>>,
}

impl std::fmt::Debug for PhotonMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PhotonMap({} photons)", self.photons.len())
    }
}

/// The photons near a point, as one estimate uses them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gathered {
    /// `Σ f_r ΔΦ` (times the filter weights for the radiance estimate).
    pub sum: Vec3,
    /// Photons that counted.
    pub count: u32,
}

impl PhotonMap {
    pub fn build(photons: Vec<Photon>) -> PhotonMap {
        let tree = if photons.is_empty() {
            None
        } else {
            let points: Vec<[f32; 3]> = photons.iter().map(|p| p.position.to_array()).collect();
            Some(ImmutableKdTree::new_from_slice(&points))
        };
        PhotonMap { photons, tree }
    }

    pub fn len(&self) -> usize {
        self.photons.len()
    }

    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    pub fn photons(&self) -> &[Photon] {
        &self.photons
    }

    /// `f_r ΔΦ` of one photon at `sp` (zero if it does not count there).
    fn contribution(&self, mat: &Material, sp: &ShadingPoint, p: &Photon, c: &mut RenderCounters) -> Option<Vec3> {
        if p.normal.dot(sp.n) < NORMAL_DOT_MIN {
            return None;
        }
        let cos = p.wi.dot(sp.n);
        if cos <= 0.0 {
            return None;
        }
        let s1 = eval_counted(mat, sp, p.wi, c)?;
        Some(s1 / cos.max(COS_MIN) * p.power)
    }

    /// The radiance estimate towards the viewer of `sp` from the `k` nearest photons within
    /// `max_radius` (see the module docs).
    pub fn radiance(&self, mat: &Material, sp: &ShadingPoint, k: u32, max_radius: f32, c: &mut RenderCounters) -> Vec3 {
        let Some(tree) = &self.tree else { return Vec3::ZERO };
        let k = NonZero::new(k.max(1) as usize).expect("at least 1");
        let found = tree.nearest_n_within::<SquaredEuclidean>(&sp.p.to_array(), max_radius * max_radius, k, true);
        if found.is_empty() {
            return Vec3::ZERO;
        }
        let r2 = if found.len() == k.get() { found[found.len() - 1].distance } else { max_radius * max_radius };
        if !(r2 > 0.0) {
            return Vec3::ZERO;
        }
        let r = r2.sqrt();
        let mut sum = Vec3::ZERO;
        for n in &found {
            let w = 1.0 - n.distance.sqrt() / r;
            if w > 0.0 {
                if let Some(v) = self.contribution(mat, sp, &self.photons[n.item as usize], c) {
                    sum += v * w;
                }
            }
        }
        sum / ((1.0 - 2.0 / 3.0) * std::f32::consts::PI * r2)
    }

    /// The distance of the k-th nearest photon (`max_radius` when there are fewer within it).
    pub fn kth_distance(&self, p: Vec3, k: u32, max_radius: f32) -> f32 {
        let Some(tree) = &self.tree else { return max_radius };
        let k = NonZero::new(k.max(1) as usize).expect("at least 1");
        let found = tree.nearest_n_within::<SquaredEuclidean>(&p.to_array(), max_radius * max_radius, k, true);
        if found.len() == k.get() { found[found.len() - 1].distance.sqrt().min(max_radius) } else { max_radius }
    }

    /// Every photon within `radius` of `sp` (progressive mode: a box kernel, no filter).
    pub fn within(&self, mat: &Material, sp: &ShadingPoint, radius: f32, c: &mut RenderCounters) -> Gathered {
        let Some(tree) = &self.tree else { return Gathered::default() };
        let mut found = tree.within_unsorted::<SquaredEuclidean>(&sp.p.to_array(), radius * radius);
        // The sum is in f32: a fixed order keeps it the same bits whatever the tree's layout.
        found.sort_unstable_by_key(|n| n.item);
        let mut g = Gathered::default();
        for n in &found {
            if let Some(v) = self.contribution(mat, sp, &self.photons[n.item as usize], c) {
                g.sum += v;
                g.count += 1;
            }
        }
        g
    }
}
