//! The cut at one gather point: start from the tree roots, repeatedly replace the cluster
//! with the largest error bound `M_ub * G_ub * I` by its children, until every bound is
//! below `error * total estimate` (luminance on both sides) and the cut's spread (below) is
//! within the threshold, or the cut reaches `max_cut`. Representatives are the tree's (one
//! draw for the frame) or, with `lightcuts.representatives = "pixel"`, drawn per cut
//! (`LightTree::rep_for`, from the cut's salt).
//!
//! The spread rule (`lightcuts.spread`, 0 turns it off): a cluster's estimate lies between 0
//! and its bound `b`, so over the draw of its representative its variance is at most
//! `b^2 / 4`, and the clusters of a cut draw independently (disjoint subtrees; with per-pixel
//! draws mdlc's pairs split on the gather side draw again under salts of their own; with the
//! frame's draws they share one light and it is an approximation). `sqrt(sum b^2 / 4)` then bounds the standard deviation of the cut's sum;
//! with `spread` > 0, [`Stopping`] also refines until that is within
//! `sqrt(spread) * error * total` (a pixel averaging `n` independent cuts allows each `n`
//! times the variance). The per-cluster rule alone does not bound the sum: the 130-500 pairs
//! of tableau-dof's diffuse pixels at 256 eye rays, each within 2% of the pixel, left two of
//! its 4x4 crops 2.6-2.8% off on average; spread 4 brings every crop under 1%. The bound is
//! a worst case (a light either hidden or not), so the cut pays for loose bounds: with s3
//! over gather boxes it took about 2x the pairs on the glossy crops. With the cluster bound
//! the gather bounds are tight, and spread 8 with per-pixel draws is the default: every
//! tableau-dof crop within 1.2% (docs/PERFORMANCE.md).

use glam::{DVec3, Vec3};
use shadecut_runtime::Box3;

use super::analytic::{self, Directions, Receivers};
use super::bounds::{INFLATE, below_plane, normalized_box};
use super::heap::{CutHeap, HeapId, Keyed};
use super::tree::{ClusterKind, LightTree, Node};
use crate::render::integrator::vpl_eval::unit_contribution;
use crate::render::sampling::luminance;
use crate::render::material::{Material, ShadingPoint};
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundMode {
    /// The shader's s2 variant over the box of light directions.
    Interval,
    /// Hand-written bounds for materials that declare an analytic model (s2 otherwise).
    Analytic,
}

impl BoundMode {
    /// Whether the cut integrators bound `m` with its shader (s2, and over mdlc's gather
    /// clusters the cluster bound or s3) rather than a hand-written bound.
    pub fn bounds_with_shader(self, m: &Material) -> bool {
        self == BoundMode::Interval || m.analytic.is_none()
    }
}

#[derive(Clone, Copy, Debug)]
pub struct CutSettings {
    /// Relative error threshold (0.02: 2% of the total, Weber's law).
    pub error: f32,
    pub max_cut: u32,
    pub bounds: BoundMode,
    /// Debug: check every cluster bound against the exact sum over its lights.
    pub check_bounds: bool,
    /// The spread rule's variance budget per pixel, in units of `(error * total)^2`
    /// ([`Stopping`]; 0: the per-cluster rule alone).
    pub spread: f32,
    /// Light representatives drawn per cut (per eye ray for lightcuts, per pixel for mdlc)
    /// with per-channel unbiased weights, rather than the tree's one draw for the frame.
    pub pixel_draws: bool,
    /// mdlc's gather clusters are bounded from their points' hulls (`lift::cluster`), not
    /// by s3 over their input boxes; and a single receiver (lightcuts' shading point, mdlc's
    /// gather leaf) with unit directions by s2 for unit inputs (`JitShader::bound_s2_unit`),
    /// not s2: the same code with the unit-input facts, which s2 (sound for every member of
    /// the box of light directions, unit or not) cannot apply.
    pub gather_hulls: bool,
}

impl Default for CutSettings {
    fn default() -> Self {
        CutSettings { error: 0.02, max_cut: 1000, bounds: BoundMode::Interval, check_bounds: false, spread: 8.0, pixel_draws: true, gather_hulls: true }
    }
}

/// An entry of a cut's max-heap: a cluster (lightcuts: a light-tree node; multidimensional
/// lightcuts: a (gather node, light node) pair, `Id`) with its estimate and error bound.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CutEntry<Id> {
    pub key: f32,
    pub id: Id,
    /// The representative's contribution per unit weight (s1 x G x V).
    pub unit: Vec3,
    pub estimate: Vec3,
    /// The bound per unit weight the key was made from: the cluster's own (`tight`), or its
    /// parent's, which holds too (the cluster's boxes lie in the parent's) and costs
    /// nothing; it is made tight when the entry reaches the top of the heap.
    pub bound: Vec3,
    pub tight: bool,
    /// The light representative the unit contribution was taken at (an index into the
    /// tree's VPLs).
    pub rep: u32,
    /// The salt that representative was drawn with (mdlc: per pair; lightcuts: the cut's).
    pub salt: u64,
}

type Entry = CutEntry<u32>;

impl<Id: HeapId> Keyed for CutEntry<Id> {
    type Id = Id;
    fn key(&self) -> f32 {
        self.key
    }
    fn id(&self) -> Id {
        self.id
    }
}

/// The heap key: the luminance of the bound times the cluster's weight (NaN counts as
/// infinite, so such a cluster is refined).
pub(crate) fn key_of(bound: Vec3, weight: Vec3) -> f32 {
    let k = luminance(bound * weight);
    if k.is_nan() { f32::INFINITY } else { k }
}

/// The representative of `node` in a cut with the salt `salt`: the cut's own draw
/// (`LightTree::rep_for`) with per-pixel draws, else the tree's draw for the frame.
pub(crate) fn draw(tree: &LightTree, node: u32, salt: u64, s: &CutSettings) -> u32 {
    if s.pixel_draws { tree.rep_for(node, salt) } else { tree.nodes[node as usize].rep }
}

/// [`draw`] for child `k` of the inner node `node`, from the node's own fields
/// (`LightTree::rep_for_child`: the same light as `draw` of the child).
pub(crate) fn draw_child(tree: &LightTree, node: u32, k: usize, salt: u64, s: &CutSettings) -> u32 {
    let n = &tree.nodes[node as usize];
    if s.pixel_draws { tree.rep_for_child(node, k, salt) } else { tree.nodes[n.children[k] as usize].rep }
}

/// When an inner node enters a cut: starts loading what the draw for its child without the
/// representative `rep` reads, so that the draw finds it in cache if the node is refined.
pub(crate) fn prefetch_other_draw(tree: &LightTree, node: u32, rep: u32, salt: u64, s: &CutSettings) {
    if s.pixel_draws {
        tree.prefetch_child_draw(node, 1 - tree.child_holding(node, rep), salt);
    }
}

/// The weight of `node`'s representative `rep`: per channel unbiased
/// (`LightTree::rep_weight`) with per-pixel draws, else the node's intensity (as every
/// public implementation, unbiased only where a cluster's lights share a chromaticity).
pub(crate) fn rep_weight(tree: &LightTree, node: u32, rep: u32, s: &CutSettings) -> Vec3 {
    if s.pixel_draws { tree.rep_weight(node, rep) } else { tree.nodes[node as usize].intensity }
}

/// When a cut stops: the per-cluster rule (the largest key within `error * total`) and the
/// spread rule (the sum of key^2 / 4 over the cut within `spread * (error * total)^2`;
/// `spread` 0 turns it off). Keys are luminances of bound x weight. The sum is kept in one
/// bucket per binary exponent of the key, each emptied to exactly 0 when its last key
/// leaves: a single running sum kept the rounding residue of the root's huge key and never
/// fell below the budget (glossy pixels refined to their budget). Infinite keys are counted
/// apart. The sum runs over the buckets from the lowest to the highest that may be non-empty
/// (the others hold exactly 0, which adds nothing): summing all 256 at every step was 8% of
/// a Cornell lightcuts render.
pub(crate) struct Stopping {
    error: f64,
    spread: f64,
    sums: [f64; 256],
    counts: [u32; 256],
    infinite: u32,
    /// Every non-empty bucket lies in `lowest ..= highest` (empty: `lowest > highest`).
    lowest: usize,
    highest: usize,
}

impl Stopping {
    pub fn new(error: f32, spread: f64) -> Stopping {
        Stopping { error: error as f64, spread, sums: [0.0; 256], counts: [0; 256], infinite: 0, lowest: 255, highest: 0 }
    }

    fn bucket(key: f32) -> usize {
        ((key.to_bits() >> 23) & 0xff) as usize
    }

    pub fn add(&mut self, key: f32) {
        if !key.is_finite() {
            self.infinite += 1;
        } else if key > 0.0 {
            let e = Self::bucket(key);
            self.sums[e] += 0.25 * (key as f64) * (key as f64);
            self.counts[e] += 1;
            self.lowest = self.lowest.min(e);
            self.highest = self.highest.max(e);
        }
    }

    pub fn remove(&mut self, key: f32) {
        if !key.is_finite() {
            self.infinite -= 1;
        } else if key > 0.0 {
            let e = Self::bucket(key);
            self.counts[e] -= 1;
            self.sums[e] = if self.counts[e] == 0 { 0.0 } else { (self.sums[e] - 0.25 * (key as f64) * (key as f64)).max(0.0) };
            while self.highest > self.lowest && self.counts[self.highest] == 0 {
                self.highest -= 1;
            }
            while self.lowest < self.highest && self.counts[self.lowest] == 0 {
                self.lowest += 1;
            }
        }
    }

    /// The per-cluster threshold `error * total`.
    pub fn threshold(&self, total: DVec3) -> f64 {
        self.error * luminance(total.as_vec3()).max(0.0) as f64
    }

    /// Whether the cut whose largest key is `top` may stop at the estimate `total`.
    pub fn done(&self, top: f32, total: DVec3) -> bool {
        if top == 0.0 {
            return true;
        }
        let t = self.threshold(total);
        if top as f64 > t {
            return false;
        }
        self.spread <= 0.0 || (self.infinite == 0 && self.variance_bound() <= self.spread * t * t)
    }

    /// The sum of key^2 / 4 over the cut's finite keys.
    fn variance_bound(&self) -> f64 {
        if self.lowest > self.highest { 0.0 } else { self.sums[self.lowest..=self.highest].iter().sum() }
    }
}

/// The geometric half of a cluster bound, for receivers in the box `[rlo, rhi]` (one shading
/// point: `rlo == rhi`): the box of vectors from the receivers to the cluster's lights and
/// `G_ub`, the clamped inverse square distance times the lights' cosine bound (infinite when
/// a receiver lies in the cluster's box and nothing clamps); `None` when every light faces
/// away from every receiver.
pub(crate) fn light_geometry(node: &Node, tree: &LightTree, rlo: DVec3, rhi: DVec3) -> Option<(DVec3, DVec3, f64)> {
    let (lo, hi) = (node.bounds.lo.as_dvec3(), node.bounds.hi.as_dvec3());
    if node.kind == ClusterKind::Directional {
        return Some((lo, hi, 1.0));
    }
    let d2 = (rlo - hi).max(lo - rhi).max(DVec3::ZERO).length_squared().max((tree.min_distance as f64).powi(2));
    let mut g = if d2 > 0.0 { (1.0 + INFLATE) / d2 } else { f64::INFINITY };
    if node.kind == ClusterKind::Oriented {
        // The lights' cosine towards the receivers: vectors from the box to them.
        let cos_l = node.cone.cos_ub_over_box(rlo - hi, rhi - lo);
        if cos_l <= -1e-6 {
            return None;
        }
        g *= (cos_l.max(0.0) + 1e-6).min(1.0);
    }
    Some((lo - rhi, hi - rlo, g))
}

/// `M_ub * G_ub` per channel, with `G_ub` inflated for its f32 conversion; 0 x inf (a zero
/// material bound for a receiver inside the box) is 0: no light leaves.
pub(crate) fn times_geometry(m: Vec3, g: f64) -> Vec3 {
    let gf = if g.is_finite() { (g * (1.0 + INFLATE)) as f32 } else { f32::INFINITY };
    m.to_array().map(|x| if x == 0.0 { 0.0 } else { x * gf }).into()
}

/// The bound per unit intensity of a cluster at the shading point: `M_ub * G_ub` per
/// channel. `unit`: the point is bounded by s2 for unit inputs ([`unit_receiver`]).
pub fn cluster_bound(node: &Node, tree: &LightTree, sp: &ShadingPoint, mat: &Material, mode: BoundMode, unit: bool, c: &mut RenderCounters) -> Vec3 {
    let x = sp.p.as_dvec3();
    let Some((dlo, dhi, g)) = light_geometry(node, tree, x, x) else { return Vec3::ZERO };
    // One-sided receiver: directions below the geometric surface contribute nothing.
    if below_plane(Vec3::from_array(sp.inputs.ng).as_dvec3(), dlo, dhi, 1e-6) {
        return Vec3::ZERO;
    }
    // Directional clusters hold unit vectors, which normalizing leaves as they are, so the
    // normalized box of their box contains every one of them too.
    let unit_box: Box3 = normalized_box(dlo, dhi);
    let m = material_bound(sp, mat, mode, &Directions { lo: dlo, hi: dhi, unit: unit_box }, unit, c);
    times_geometry(m, g)
}

/// `M_ub`: s2 for unit inputs, or s2 (or the hand-written bound), at least 0 (a negative s1
/// is clamped by nobody, so an all-negative bound still bounds it above: keep it at 0 only
/// when below).
fn material_bound(sp: &ShadingPoint, mat: &Material, mode: BoundMode, dirs: &Directions, unit: bool, c: &mut RenderCounters) -> Vec3 {
    if let (BoundMode::Analytic, Some(model)) = (mode, &mat.analytic) {
        return analytic::bound(model, &Receivers::at(sp), dirs);
    }
    c.bound_evals += 1;
    if unit { mat.bound_s2_unit(sp, &dirs.unit).max(Vec3::ZERO) } else { mat.bound_s2(sp, &dirs.unit).max(Vec3::ZERO) }
}

/// Whether a single receiver is bounded by s2 for unit inputs (`CutSettings::gather_hulls`):
/// its material is bounded by its shader, that variant is compiled and the point's
/// directions are unit; s2 otherwise.
pub(crate) fn unit_receiver(sp: &ShadingPoint, mat: &Material, s: &CutSettings) -> bool {
    s.gather_hulls && s.bounds.bounds_with_shader(mat) && mat.has_s2_unit() && sp.has_unit_directions()
}

/// Debug (`--check-bounds`): the exact contribution without visibility of every light below
/// `node_id` at every receiver, compared with the bound per unit intensity; counts a
/// violation for each (receiver, light) whose s1 x G exceeds it. Pairs without geometry
/// (the receiver at the light or behind an oriented one), below the receiver's horizon or
/// with a non-finite s1 are skipped and not counted as checks.
pub(crate) fn check_bound(tree: &LightTree, node_id: u32, bound: Vec3, receivers: &[(&ShadingPoint, &Material)], c: &mut RenderCounters) {
    let mut stack = vec![node_id];
    while let Some(n) = stack.pop() {
        let node = &tree.nodes[n as usize];
        if !node.is_leaf() {
            stack.extend(node.children);
            continue;
        }
        let vpl = &tree.vpls[node.rep as usize];
        for &(sp, mat) in receivers {
            let Some((wi, _, g)) = vpl.geometry(sp.p, tree.min_distance) else { continue };
            if wi.dot(sp.ng) <= 0.0 {
                continue;
            }
            let f = mat.eval(sp, wi);
            if !f.is_finite() {
                continue;
            }
            // Only a (receiver, light) pair that was compared with the bound is a check.
            c.bound_checks += 1;
            let v = f * g;
            if v.x > bound.x || v.y > bound.y || v.z > bound.z {
                c.bound_violations += 1;
            }
        }
    }
}

/// The outcome at one gather point.
#[derive(Clone, Copy, Debug)]
pub struct Cut {
    pub radiance: Vec3,
    pub size: u32,
}

#[allow(clippy::too_many_arguments)]
fn evaluate(scene: &Scene, tree: &LightTree, (node_id, rep, salt): (u32, u32, u64), unit: Option<Vec3>, parent_bound: Option<Vec3>, (sp, mat, unit_inputs): (&ShadingPoint, &Material, bool), s: &CutSettings, c: &mut RenderCounters) -> Entry {
    let node = &tree.nodes[node_id as usize];
    if !node.is_leaf() {
        prefetch_other_draw(tree, node_id, rep, salt, s);
    }
    let unit = unit.unwrap_or_else(|| unit_contribution(scene, sp, mat, &tree.vpls[rep as usize], tree.min_distance, c));
    let estimate = unit * rep_weight(tree, node_id, rep, s);
    if node.is_leaf() {
        return Entry { key: 0.0, id: node_id, unit, estimate, bound: Vec3::ZERO, tight: true, rep, salt: 0 };
    }
    match parent_bound {
        Some(b) => Entry { key: key_of(b, node.intensity), id: node_id, unit, estimate, bound: b, tight: false, rep, salt: 0 },
        None => {
            let b = tight_bound(tree, node_id, (sp, mat, unit_inputs), s, c);
            Entry { key: key_of(b, node.intensity), id: node_id, unit, estimate, bound: b, tight: true, rep, salt: 0 }
        }
    }
}

fn tight_bound(tree: &LightTree, node_id: u32, (sp, mat, unit_inputs): (&ShadingPoint, &Material, bool), s: &CutSettings, c: &mut RenderCounters) -> Vec3 {
    let b = cluster_bound(&tree.nodes[node_id as usize], tree, sp, mat, s.bounds, unit_inputs, c);
    if s.check_bounds {
        check_bound(tree, node_id, b, &[(sp, mat)], c);
    }
    b
}

/// Lightcuts at one shading point, its representatives drawn from `salt`. The pixel averages
/// `cuts_per_pixel` independent cuts like it (lightcuts: one per eye ray), so each may have
/// that many times the pixel's variance budget (`CutSettings::spread`).
#[allow(clippy::too_many_arguments)]
pub fn lightcut(scene: &Scene, tree: &LightTree, sp: &ShadingPoint, mat: &Material, s: &CutSettings, salt: u64, cuts_per_pixel: u32, c: &mut RenderCounters) -> Cut {
    let mut heap = CutHeap::with_capacity((s.max_cut as usize).min(tree.vpls.len()).min(1 << 16) + 4);
    let mut total = DVec3::ZERO;
    let mut stop = Stopping::new(s.error, s.spread as f64 * cuts_per_pixel.max(1) as f64);
    let receiver = (sp, mat, unit_receiver(sp, mat, s));
    for &r in &tree.roots {
        let e = evaluate(scene, tree, (r, draw(tree, r, salt, s), salt), None, None, receiver, s, c);
        total += e.estimate.as_dvec3();
        stop.add(e.key);
        heap.push(e);
    }
    let mut size = heap.len() as u32;
    while let Some(top_key) = heap.peek_key() {
        if stop.done(top_key, total) {
            break;
        }
        if size >= s.max_cut {
            c.max_cut_hits += 1;
            break;
        }
        let Some(mut top) = heap.pop() else { break };
        let node = tree.nodes[top.id as usize];
        // The other child's representative is drawn, and its light loaded, before the
        // tight bound: the bound's arithmetic hides the load (wasted when the tightened
        // cluster is put back unrefined, 15% of the draws on the Cornell box).
        let k = tree.child_holding(top.id, top.rep);
        let (shared, other) = (node.children[k], node.children[1 - k]);
        let other_rep = draw_child(tree, top.id, 1 - k, salt, s);
        tree.prefetch_light(other_rep);
        if !top.tight {
            // Tighten the inherited bound; refine only if the cluster's own bound still asks.
            let b = tight_bound(tree, top.id, receiver, s, c).min(top.bound);
            stop.remove(top.key);
            top.bound = b;
            top.key = key_of(b, node.intensity);
            top.tight = true;
            stop.add(top.key);
            if top.key as f64 <= stop.threshold(total) {
                heap.push(top);
                continue;
            }
        }
        let a = evaluate(scene, tree, (shared, top.rep, salt), Some(top.unit), Some(top.bound), receiver, s, c);
        let b = evaluate(scene, tree, (other, other_rep, salt), None, Some(top.bound), receiver, s, c);
        total += a.estimate.as_dvec3() + b.estimate.as_dvec3() - top.estimate.as_dvec3();
        stop.remove(top.key);
        stop.add(a.key);
        stop.add(b.key);
        heap.push(a);
        heap.push(b);
        size += 1;
    }
    // Sum the cut afresh: the running total drifts by rounding.
    let radiance: DVec3 = heap.iter().map(|e| e.estimate.as_dvec3()).sum();
    c.gather_points += 1;
    c.cut_size_sum += size as u64;
    c.cut_size_max = c.cut_size_max.max(size as u64);
    Cut { radiance: radiance.as_vec3(), size }
}

#[cfg(test)]
mod tests {
    use super::Stopping;
    use crate::render::sampling::Rng;

    /// The spread rule's sum over the buckets that may be non-empty is the sum over all 256,
    /// bit for bit, through random adds and removes of keys over many binary exponents
    /// (zeros and infinities among them), down to an empty cut.
    #[test]
    fn the_spread_sum_over_the_live_buckets_is_the_sum_over_all() {
        let mut r = Rng::new(21, 0, 0);
        let mut stop = Stopping::new(0.02, 8.0);
        let mut keys: Vec<f32> = Vec::new();
        for step in 0..20_000 {
            let remove = !keys.is_empty() && (step >= 15_000 || r.uniform() < 0.45);
            if step >= 15_000 && keys.is_empty() {
                break;
            }
            if remove {
                let k = keys.swap_remove((r.uniform() * keys.len() as f32) as usize % keys.len());
                stop.remove(k);
            } else {
                let u = r.uniform();
                let k = if u < 0.02 { 0.0 } else if u < 0.03 { f32::INFINITY } else { 2f32.powf(r.uniform() * 120.0 - 60.0) * (1.0 + r.uniform()) };
                keys.push(k);
                stop.add(k);
            }
            let all: f64 = stop.sums.iter().sum();
            assert_eq!(stop.variance_bound().to_bits(), all.to_bits(), "step {step}: {} against {all}", stop.variance_bound());
        }
        assert!(keys.is_empty() && stop.variance_bound() == 0.0);
    }
}
