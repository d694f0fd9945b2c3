//! The product-graph cut of one pixel: pairs (gather node, light node), refined on the
//! largest error bound `M_ub * G_ub * S_g * I_l`; a pair is refined on the side with the
//! larger cluster (never a leaf side), until every bound is below `error * pixel estimate`
//! (luminance) and, with the spread rule, the bound on the standard deviation of the cut's
//! sum too (`lightcuts::cut::Stopping`; with per-pixel draws the pairs draw their light
//! representatives from the pixel's salt, so it holds per pixel), or the cut has `max_cut`
//! pairs per gather point.

use glam::{DVec3, Vec3};

use super::gather::{GatherTree, NO_HULLS};
use crate::render::integrator::vpl_eval::unit_contribution;
use crate::render::sampling::mix64;
use crate::render::integrator::lightcuts::bounds::normalized_box;
use crate::render::integrator::lightcuts::analytic::{self, Directions};
use crate::render::integrator::lightcuts::heap::CutHeap;
use crate::render::integrator::lightcuts::cut::{BoundMode, CutEntry, CutSettings, Stopping, check_bound, cluster_bound, draw, draw_child, key_of, prefetch_other_draw, light_geometry, rep_weight, times_geometry};
use crate::render::integrator::lightcuts::tree::{ClusterKind, LightTree, Node};
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

/// A (gather node, light node) pair in the cut.
type Pair = CutEntry<(u32, u32)>;

/// The bound per unit strength and intensity of a pair whose gather side has several
/// points: the shader's bound over the box of directions between the gather box and the
/// light box, from the gather node's hulls (`lift::cluster`) or by s3 over its input boxes
/// (or the hand-written bound over the node's cones), times the box-to-box geometric bound.
fn pair_bound(scene: &Scene, gt: &GatherTree, g: u32, lnode: &Node, tree: &LightTree, s: &CutSettings, c: &mut RenderCounters) -> Vec3 {
    let gn = &gt.nodes[g as usize];
    let Some((dlo, dhi, geo)) = light_geometry(lnode, tree, gn.p.lo.as_dvec3(), gn.p.hi.as_dvec3()) else { return Vec3::ZERO };
    // One-sided receivers: directions below every point's geometric surface give nothing.
    if gn.ng.cos_ub_over_box(dlo, dhi) <= -1e-6 {
        return Vec3::ZERO;
    }
    let unit = normalized_box(dlo, dhi);
    let mat = &scene.materials[gn.material as usize];
    let m = match (s.bounds, &mat.analytic) {
        (BoundMode::Analytic, Some(model)) => analytic::bound(model, &gn.receivers, &Directions { lo: dlo, hi: dhi, unit }),
        _ if gn.hulls != NO_HULLS => {
            c.bound_evals += 1;
            mat.bound_cluster(gt.hulls_of(gn, mat), &unit).max(Vec3::ZERO)
        }
        // A point whose directions are not unit (see `ShadingPoint::has_unit_directions`): s2 at
        // each point, which holds for any inputs.
        _ if s.gather_hulls => {
            let mut points = Vec::new();
            gt.points_below(g, &mut points);
            c.bound_evals += points.len() as u64;
            points.iter().fold(Vec3::ZERO, |m, &i| m.max(mat.bound_s2(&gt.points[i as usize].sp, &unit)))
        }
        _ => {
            let mut inputs = gn.inputs;
            inputs.l = unit;
            c.bound_evals += 1;
            mat.bound_s3(&inputs).max(Vec3::ZERO)
        }
    };
    times_geometry(m, geo)
}

/// Debug: every (gather point, light) below the pair against the bound per unit.
fn check_pair(gt: &GatherTree, g: u32, tree: &LightTree, l: u32, bound: Vec3, scene: &Scene, c: &mut RenderCounters) {
    let mut gps = Vec::new();
    gt.points_below(g, &mut gps);
    let receivers: Vec<_> = gps.iter().map(|&i| &gt.points[i as usize]).map(|gp| (&gp.sp, &scene.materials[gp.material as usize])).collect();
    check_bound(tree, l, bound, &receivers, c);
}

/// The pair's own bound per unit strength and intensity.
fn tight_bound(scene: &Scene, gt: &GatherTree, g: u32, tree: &LightTree, l: u32, s: &CutSettings, c: &mut RenderCounters) -> Vec3 {
    let gn = &gt.nodes[g as usize];
    let ln = &tree.nodes[l as usize];
    let b = if gn.is_leaf() {
        let gp = &gt.points[gn.point as usize];
        let mat = &scene.materials[gp.material as usize];
        // A leaf has hulls exactly where its material is bounded from hulls and its point's
        // directions are unit (`GatherTree::build`): what `unit_receiver` would find again.
        let unit = gn.hulls != NO_HULLS && mat.has_s2_unit();
        cluster_bound(ln, tree, &gp.sp, mat, s.bounds, unit, c)
    } else {
        pair_bound(scene, gt, g, ln, tree, s, c)
    };
    if s.check_bounds {
        check_pair(gt, g, tree, l, b, scene, c);
    }
    b
}

#[allow(clippy::too_many_arguments)]
fn evaluate(scene: &Scene, gt: &GatherTree, g: u32, tree: &LightTree, l: u32, (rep, salt): (u32, u64), unit: Option<Vec3>, parent_bound: Option<Vec3>, s: &CutSettings, c: &mut RenderCounters) -> Pair {
    let gn = &gt.nodes[g as usize];
    let ln = &tree.nodes[l as usize];
    let gp = &gt.points[gt.rep_for(g, rep) as usize];
    let mat = &scene.materials[gp.material as usize];
    if !ln.is_leaf() {
        prefetch_other_draw(tree, l, rep, salt, s);
    }
    let unit = unit.unwrap_or_else(|| unit_contribution(scene, &gp.sp, mat, &tree.vpls[rep as usize], tree.min_distance, c));
    let estimate = unit * (rep_weight(tree, l, rep, s) * gn.strength);
    if gn.is_leaf() && ln.is_leaf() {
        return Pair { key: 0.0, id: (g, l), unit, estimate, bound: Vec3::ZERO, tight: true, rep, salt };
    }
    let (bound, tight) = match parent_bound {
        Some(b) => (b, false),
        None => (tight_bound(scene, gt, g, tree, l, s, c), true),
    };
    Pair { key: key_of(bound, ln.intensity * gn.strength), id: (g, l), unit, estimate, bound, tight, rep, salt }
}

/// Which side of a pair to refine: the one with the larger cluster, never a leaf.
fn refine_light(gt: &GatherTree, g: u32, tree: &LightTree, l: u32) -> bool {
    let gn = &gt.nodes[g as usize];
    let ln = &tree.nodes[l as usize];
    if gn.is_leaf() {
        return true;
    }
    if ln.is_leaf() {
        return false;
    }
    match ln.kind {
        // Directions against directions: a directional cluster's bound does not depend on
        // where the gather points are (G is 1, L the same for all), only on the spread of
        // its directions and of the inputs the shader sees (normals, views, tangents). It
        // used to be scaled by scene diagonal / 8 against the gather box, which on a scene
        // with a large ground plane refined every sky cluster down to single lights first.
        ClusterKind::Directional => {
            let x = &gn.inputs;
            let spread = [x.n, x.i, x.dpdu].iter().map(|b| Vec3::new(b[0].width(), b[1].width(), b[2].width()).length()).fold(0.0f32, f32::max);
            ln.bounds.diagonal() >= spread
        }
        // Positions against positions (the MDLC paper's rule). Adding the gather side's
        // normal and view spread was tried: on tableau-dof it cut the pairs of a 64x48 frame
        // by a third at a little more error, but on the bench crop it took 46% more pairs
        // for 50% more error.
        _ => ln.bounds.diagonal() >= gn.p.diagonal(),
    }
}

/// The pixel's sum over all (gather point, light) pairs, approximated by the cut, the light
/// representatives drawn from `salt`. Returns the radiance and the number of pairs in the
/// cut.
pub fn product_cut(scene: &Scene, gt: &GatherTree, tree: &LightTree, salt: u64, s: &CutSettings, c: &mut RenderCounters) -> (Vec3, u32) {
    let mut heap = CutHeap::with_capacity(gt.roots.len() * tree.roots.len());
    let mut total = DVec3::ZERO;
    let mut stop = Stopping::new(s.error, s.spread as f64);
    for &g in &gt.roots {
        for &l in &tree.roots {
            let p = evaluate(scene, gt, g, tree, l, (draw(tree, l, salt, s), salt), None, None, s, c);
            total += p.estimate.as_dvec3();
            stop.add(p.key);
            heap.push(p);
        }
    }
    // The budget of the per-eye-ray lightcuts this replaces: max_cut per gather point. A
    // fixed max_cut per pixel starved glossy defocused pixels (their gather clusters bound
    // loosely) and left them dark: 8.8% of a tableau-dof frame at max cut, RMSE 5x lightcuts'.
    let budget = s.max_cut as u64 * gt.points.len().max(1) as u64;
    let mut size = heap.len() as u32;
    while let Some(top_key) = heap.peek_key() {
        if stop.done(top_key, total) {
            break;
        }
        if size as u64 >= budget {
            c.max_cut_hits += 1;
            break;
        }
        let Some(mut top) = heap.pop() else { break };
        let (g, l) = top.id;
        if !top.tight {
            let b = tight_bound(scene, gt, g, tree, l, s, c).min(top.bound);
            let weight = tree.nodes[l as usize].intensity * gt.nodes[g as usize].strength;
            stop.remove(top.key);
            top.bound = b;
            top.key = key_of(b, weight);
            top.tight = true;
            stop.add(top.key);
            if top.key as f64 <= stop.threshold(total) {
                heap.push(top);
                continue;
            }
        }
        let pb = Some(top.bound);
        let (a, b) = if refine_light(gt, g, tree, l) {
            let ln = &tree.nodes[l as usize];
            let k = tree.child_holding(l, top.rep);
            let (shared, other) = (ln.children[k], ln.children[1 - k]);
            let drawn = (draw_child(tree, l, 1 - k, top.salt, s), top.salt);
            (evaluate(scene, gt, g, tree, shared, (top.rep, top.salt), Some(top.unit), pb, s, c), evaluate(scene, gt, g, tree, other, drawn, None, pb, s, c))
        } else {
            // Per-pixel draws: the gather child without the pair's point draws a light of its
            // own under a salt of its own. With the parent's light for both (the frame's
            // draws), their errors go together. Measured on tableau-dof's 12x12 test crop
            // (16 eye rays, seeds 0-3, mean relative error against brute): shared 2.06%,
            // independent 1.87%. Drawing the second light stratified against the first (half
            // a period away in the light node's luminance distribution) measured 1.81% there
            // but was worse on the glossy 4x4 crops at 256 eye rays (seeds 0-2: 118,88 2.18%
            // against 1.76%; 100,60 1.58% against 1.33%), so it is not used.
            let gn = &gt.nodes[g as usize];
            let k = gt.rep_child_for(g, top.rep);
            let (shared, other) = (gn.children[k], gn.children[1 - k]);
            let drawn = if s.pixel_draws {
                let salt = mix64(top.salt ^ mix64(other as u64 ^ 0x6a09_e667_f3bc_c909));
                (draw(tree, l, salt, s), salt)
            } else {
                (top.rep, top.salt)
            };
            (evaluate(scene, gt, shared, tree, l, (top.rep, top.salt), Some(top.unit), pb, s, c), evaluate(scene, gt, other, tree, l, drawn, None, pb, s, c))
        };
        total += a.estimate.as_dvec3() + b.estimate.as_dvec3() - top.estimate.as_dvec3();
        stop.remove(top.key);
        stop.add(a.key);
        stop.add(b.key);
        heap.push(a);
        heap.push(b);
        size += 1;
    }
    let radiance: DVec3 = heap.iter().map(|p| p.estimate.as_dvec3()).sum();
    (radiance.as_vec3(), size)
}
