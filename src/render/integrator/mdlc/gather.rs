//! A pixel's gather points and their tree: one root per material (s3 bounds one shader and
//! one parameter set); below it, top-down median splits on (position, c * normal) with c =
//! scene diagonal / 8. Each node holds the boxes of every shader input over its points, the
//! summed strength, and cones of normals, view and mirror directions.
//!
//! Representatives: a node's gather point is drawn in proportion to strength for each light
//! representative separately (a hash of the pixel's salt, the node and the light), not once
//! per node. With one representative per node every pair on that node samples the same
//! point, and their errors add up instead of averaging out (a defocused pixel whose one
//! point sits in shadow darkens every unrefined pair at once).

use shadecut_runtime::{Box3, Interval};

use crate::abi::BoxInputs;
use crate::render::integrator::lightcuts::analytic::Receivers;
use crate::render::integrator::lightcuts::bounds::{Aabb, Cone};
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::{Rng, choose_by_weight};

pub const NO_CHILD: u32 = u32::MAX;
pub const NO_HULLS: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
pub struct GatherPoint {
    pub sp: ShadingPoint,
    pub material: u32,
    /// Weight of the point in the pixel (1 / eye rays for the box filter).
    pub strength: f32,
    /// The light-representative salt of the point's eye ray (a pixel with one gather point
    /// is the lightcut of that eye ray).
    pub salt: u64,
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
    /// A leaf's gather point (interior nodes draw theirs per light: `GatherTree::rep_for`).
    pub point: u32,
    pub children: [u32; 2],
    pub material: u32,
    pub count: u32,
    /// Where the node's hulls start in [`GatherTree::hulls`] (`NO_HULLS` without).
    pub hulls: u32,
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
    /// Seeds the per-light representative draws (from the pixel's random stream).
    pub salt: u64,
    /// Each node's hulls of its points' surface values (`lift::cluster`), in its material's
    /// layout, for the materials the cut bounds from hulls.
    pub hulls: Vec<f32>,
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
    /// `rng` draws the representatives (deterministic per pixel). `hulls_of(material)` is the
    /// material whose hulls the nodes of that material's root hold, if any.
    pub fn build<'m>(points: Vec<GatherPoint>, scene_diagonal: f32, rng: &mut Rng, hulls_of: &dyn Fn(u32) -> Option<&'m Material>) -> GatherTree {
        let salt = ((rng.uniform().to_bits() as u64) << 32) | rng.uniform().to_bits() as u64;
        let mut tree = GatherTree { points, nodes: Vec::new(), roots: Vec::new(), salt, hulls: Vec::new() };
        let mut materials: Vec<u32> = tree.points.iter().map(|g| g.material).collect();
        materials.sort_unstable();
        materials.dedup();
        let c = scene_diagonal / 8.0;
        for m in materials {
            let mut idx: Vec<u32> = (0..tree.points.len() as u32).filter(|&i| tree.points[i as usize].material == m).collect();
            let root = tree.build_node(&mut idx, c, hulls_of(m));
            tree.roots.push(root);
        }
        tree
    }

    fn build_node(&mut self, idx: &mut [u32], c: f32, mat: Option<&Material>) -> u32 {
        if idx.len() == 1 {
            let hulls = match mat {
                // The cluster bound holds for direction inputs of length at most 1 + 2^-21
                // (`ir::Inst::AssumeAbsUnit`); a point without them is bounded by s2 instead.
                Some(_) if !self.points[idx[0] as usize].sp.has_unit_directions() => NO_HULLS,
                Some(m) => {
                    let at = self.hulls.len();
                    self.hulls.resize(at + m.cluster_hulls_len(), 0.0);
                    m.cluster_hulls_at(&self.points[idx[0] as usize].sp, &mut self.hulls[at..]);
                    at as u32
                }
                None => NO_HULLS,
            };
            let g = &self.points[idx[0] as usize];
            let x = &g.sp.inputs;
            let inputs = BoxInputs { p: point_box(x.p), n: point_box(x.n), ng: point_box(x.ng), i: point_box(x.i), l: point_box(x.l), dpdu: point_box(x.dpdu), s: Interval::point(x.s), t: Interval::point(x.t) };
            self.nodes.push(GatherNode { p: Aabb::point(g.sp.p), inputs, ng: Cone::of(g.sp.ng), receivers: Receivers::at(&g.sp), strength: g.strength, point: idx[0], children: [NO_CHILD; 2], material: g.material, count: 1, hulls });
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
        let a = self.build_node(left, c, mat);
        let b = self.build_node(right, c, mat);
        let (na, nb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let hulls = match mat {
            Some(_) if na.hulls == NO_HULLS || nb.hulls == NO_HULLS => NO_HULLS,
            Some(m) => {
                let (at, n) = (self.hulls.len(), m.cluster_hulls_len());
                self.hulls.extend_from_within(na.hulls as usize..na.hulls as usize + n);
                let (head, tail) = self.hulls.split_at_mut(at);
                m.merge_cluster_hulls(tail, &head[nb.hulls as usize..nb.hulls as usize + n]);
                at as u32
            }
            None => NO_HULLS,
        };
        self.nodes.push(GatherNode {
            p: na.p.union(&nb.p),
            inputs: hull_inputs(&na.inputs, &nb.inputs),
            ng: na.ng.union(&nb.ng),
            receivers: na.receivers.union(&nb.receivers),
            strength: na.strength + nb.strength,
            point: NO_CHILD,
            children: [a, b],
            material: na.material,
            count: na.count + nb.count,
            hulls,
        });
        self.nodes.len() as u32 - 1
    }

    /// Which child holds the node's representative for the light representative `light`:
    /// the first with probability strength_a / (strength_a + strength_b).
    pub fn rep_child_for(&self, node: u32, light: u32) -> usize {
        let n = &self.nodes[node as usize];
        let (sa, sb) = (self.nodes[n.children[0] as usize].strength as f64, self.nodes[n.children[1] as usize].strength as f64);
        choose_by_weight(mix64(self.salt ^ ((node as u64) << 32 | light as u64)), sa, sb)
    }

    /// The node's representative gather point for the light representative `light`: a
    /// descent by `rep_child_for`, so the chosen child of a refined pair keeps the point.
    pub fn rep_for(&self, mut node: u32, light: u32) -> u32 {
        loop {
            let n = &self.nodes[node as usize];
            if n.is_leaf() {
                return n.point;
            }
            node = n.children[self.rep_child_for(node, light)];
        }
    }

    /// A node's hulls (`mat` is its material; empty without hulls).
    pub fn hulls_of(&self, node: &GatherNode, mat: &Material) -> &[f32] {
        if node.hulls == NO_HULLS { &[] } else { &self.hulls[node.hulls as usize..node.hulls as usize + mat.cluster_hulls_len()] }
    }

    /// Indices of the gather points below a node.
    pub fn points_below(&self, node: u32, out: &mut Vec<u32>) {
        let n = &self.nodes[node as usize];
        if n.is_leaf() {
            out.push(n.point);
        } else {
            self.points_below(n.children[0], out);
            self.points_below(n.children[1], out);
        }
    }
}

/// SplitMix64's finalizer: a well-mixed 64-bit hash.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Total strength of a set of points (for tests).
pub fn total_strength(points: &[GatherPoint]) -> f32 {
    points.iter().map(|g| g.strength).sum()
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::abi::PointInputs;

    fn point_with(n: [f32; 3]) -> ShadingPoint {
        let inputs = PointInputs { n, ng: n, ..PointInputs::default() };
        ShadingPoint { inputs, p: Vec3::ZERO, n: Vec3::from_array(n), ng: Vec3::from_array(n) }
    }

    #[test]
    fn unit_directions_are_told_from_longer_ones() {
        let mut r = Rng::new(3, 0, 0);
        for _ in 0..1000 {
            let v = (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0).normalize_or_zero();
            assert!(point_with(v.to_array()).has_unit_directions(), "{v:?}");
        }
        assert!(point_with([0.0; 3]).has_unit_directions(), "the zero vector (a degenerate triangle's normal) is short enough");
        assert!(!point_with([1.0 + 2e-6, 0.0, 0.0]).has_unit_directions());
        assert!(!point_with([f32::NAN, 0.0, 0.0]).has_unit_directions());
    }
}
