//! A pixel's gather points and their tree: one root per material (s3 bounds one shader and
//! one parameter set); below it, top-down median splits on (position, c * normal) with c =
//! scene diagonal / 8. Each node holds the boxes of every shader input over its points, the
//! summed strength, cones of normals, view and mirror directions, and a representative
//! drawn in proportion to strength.

use shadecut_runtime::{Box3, Interval};

use crate::ir::interp::BoxInputs;
use crate::render::lightcuts::analytic::Receivers;
use crate::render::lightcuts::bounds::{Aabb, Cone};
use crate::render::material::ShadingPoint;
use crate::render::sampling::Rng;

pub const NO_CHILD: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
pub struct GatherPoint {
    pub sp: ShadingPoint,
    pub material: u32,
    /// Weight of the point in the pixel (1 / eye rays for the box filter).
    pub strength: f32,
}

#[derive(Clone, Copy, Debug)]
pub struct GatherNode {
    pub p: Aabb,
    /// Every shader input over the node's points (L is filled in per pair).
    pub inputs: BoxInputs,
    /// Cones of the points' geometric normals (the one-sided cull of a pair).
    pub ng: Cone,
    /// Normal, view and mirror cones for the hand-written bounds.
    pub receivers: Receivers,
    pub strength: f32,
    /// Index of the representative gather point.
    pub rep: u32,
    pub children: [u32; 2],
    pub rep_child: u8,
    pub material: u32,
    pub count: u32,
}

impl GatherNode {
    pub fn is_leaf(&self) -> bool {
        self.children[0] == NO_CHILD
    }
}

#[derive(Clone, Debug, Default)]
pub struct GatherTree {
    pub points: Vec<GatherPoint>,
    pub nodes: Vec<GatherNode>,
    pub roots: Vec<u32>,
}

fn point_box(v: [f32; 3]) -> Box3 {
    v.map(Interval::point)
}

fn hull3(a: Box3, b: Box3) -> Box3 {
    [a[0].hull(b[0]), a[1].hull(b[1]), a[2].hull(b[2])]
}

fn hull_inputs(a: &BoxInputs, b: &BoxInputs) -> BoxInputs {
    BoxInputs { p: hull3(a.p, b.p), n: hull3(a.n, b.n), ng: hull3(a.ng, b.ng), i: hull3(a.i, b.i), l: a.l, dpdu: hull3(a.dpdu, b.dpdu), s: a.s.hull(b.s), t: a.t.hull(b.t) }
}

impl GatherTree {
    /// `rng` draws the representatives (deterministic per pixel).
    pub fn build(points: Vec<GatherPoint>, scene_diagonal: f32, rng: &mut Rng) -> GatherTree {
        let mut tree = GatherTree { points, nodes: Vec::new(), roots: Vec::new() };
        let mut materials: Vec<u32> = tree.points.iter().map(|g| g.material).collect();
        materials.sort_unstable();
        materials.dedup();
        let c = scene_diagonal / 8.0;
        for m in materials {
            let mut idx: Vec<u32> = (0..tree.points.len() as u32).filter(|&i| tree.points[i as usize].material == m).collect();
            let root = tree.build_node(&mut idx, c, rng);
            tree.roots.push(root);
        }
        tree
    }

    fn build_node(&mut self, idx: &mut [u32], c: f32, rng: &mut Rng) -> u32 {
        if idx.len() == 1 {
            let g = &self.points[idx[0] as usize];
            let x = &g.sp.inputs;
            let inputs = BoxInputs { p: point_box(x.p), n: point_box(x.n), ng: point_box(x.ng), i: point_box(x.i), l: point_box(x.l), dpdu: point_box(x.dpdu), s: Interval::point(x.s), t: Interval::point(x.t) };
            self.nodes.push(GatherNode { p: Aabb::point(g.sp.p), inputs, ng: Cone::of(g.sp.ng), receivers: Receivers::at(&g.sp), strength: g.strength, rep: idx[0], children: [NO_CHILD; 2], rep_child: 0, material: g.material, count: 1 });
            return self.nodes.len() as u32 - 1;
        }
        // A pixel holds at most a few thousand points: recursion depth is log2 of that.
        let coords = |g: &GatherPoint| -> [f32; 6] {
            let (p, n) = (g.sp.p, g.sp.n * c);
            [p.x, p.y, p.z, n.x, n.y, n.z]
        };
        let mut lo = [f32::INFINITY; 6];
        let mut hi = [f32::NEG_INFINITY; 6];
        for &i in idx.iter() {
            let x = coords(&self.points[i as usize]);
            for k in 0..6 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        let axis = (0..6).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
        let mid = idx.len() / 2;
        let pts = &self.points;
        idx.select_nth_unstable_by(mid, |&a, &b| coords(&pts[a as usize])[axis].total_cmp(&coords(&pts[b as usize])[axis]).then(a.cmp(&b)));
        let (left, right) = idx.split_at_mut(mid);
        let a = self.build_node(left, c, rng);
        let b = self.build_node(right, c, rng);
        let (na, nb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let sa = na.strength as f64;
        let sb = nb.strength as f64;
        let take_a = sb <= 0.0 || (sa > 0.0 && (rng.uniform() as f64) < sa / (sa + sb));
        self.nodes.push(GatherNode {
            p: na.p.union(&nb.p),
            inputs: hull_inputs(&na.inputs, &nb.inputs),
            ng: na.ng.union(&nb.ng),
            receivers: na.receivers.union(&nb.receivers),
            strength: na.strength + nb.strength,
            rep: if take_a { na.rep } else { nb.rep },
            children: [a, b],
            rep_child: if take_a { 0 } else { 1 },
            material: na.material,
            count: na.count + nb.count,
        });
        self.nodes.len() as u32 - 1
    }

    /// Indices of the gather points below a node.
    pub fn points_below(&self, node: u32, out: &mut Vec<u32>) {
        let n = &self.nodes[node as usize];
        if n.is_leaf() {
            out.push(n.rep);
        } else {
            self.points_below(n.children[0], out);
            self.points_below(n.children[1], out);
        }
    }
}

/// Total strength of a set of points (for tests).
pub fn total_strength(points: &[GatherPoint]) -> f32 {
    points.iter().map(|g| g.strength).sum()
}

