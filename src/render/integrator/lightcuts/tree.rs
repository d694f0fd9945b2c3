//! The light tree: omni, oriented and directional VPLs clustered separately (one root per
//! kind). Built top-down: each node splits its lights at the spatial midpoint of the widest
//! of six dimensions, position and `c * normal` (c = the scene diagonal for oriented lights,
//! so orientation spread counts like spatial extent; directional lights cluster on their
//! directions). Midpoints, not medians: a median cuts through dense groups (a wall's VPLs
//! near a corner) and leaves clusters whose boxes span both sides; on the Cornell box the
//! median tree put 40% of a crop's gather points at the maximum cut. Every node holds its box, its orientation cone, its summed intensity and a
//! representative drawn in proportion to intensity, deterministic for the seed.
//!
//! With `lightcuts.representatives = "pixel"` the cuts do not use that build-time
//! representative: each cut draws its own ([`LightTree::rep_for`]) from a salt of its own
//! (lightcuts: per eye ray; mdlc: per pixel),
//! by a descent that takes a child with probability in proportion to its luminance, so a
//! node's light is `j` with probability `lum(I_j) / lum(I_node)` and the child on the path
//! keeps its parent's light (refinement reuses its contribution). With one draw per node
//! for the whole frame, neighbouring pixels shared every representative and their errors
//! did not average out: on tableau-dof's 4x4 crop 30,40 (lightcuts, 16 eye rays, 2%) the
//! crop's mean was off by -3.6% at seed 0, and by -2.2% to +6.4% over seeds 1 to 8 (the sign
//! is the draw's).

use glam::Vec3;

use super::bounds::{Aabb, Cone};
use crate::render::light::vpl::{Vpl, VplKind};
use crate::render::sampling::{Rng, choose_by_weight, luminance, mix64, stream};

pub const NO_CHILD: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClusterKind {
    Omni,
    Oriented,
    Directional,
}

#[derive(Clone, Copy, Debug)]
pub struct Node {
    /// Positions (omni, oriented) or directions (directional) of the lights below.
    pub bounds: Aabb,
    /// Orientation cone of oriented lights (the whole sphere otherwise).
    pub cone: Cone,
    pub intensity: Vec3,
    /// Index of the representative light in [`LightTree::vpls`].
    pub rep: u32,
    pub children: [u32; 2],
    /// Which child shares this node's representative.
    pub rep_child: u8,
    pub kind: ClusterKind,
    /// Number of lights below.
    pub count: u32,
}

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.children[0] == NO_CHILD
    }
}

#[derive(Clone, Debug, Default)]
pub struct LightTree {
    pub nodes: Vec<Node>,
    pub roots: Vec<u32>,
    pub vpls: Vec<Vpl>,
    pub min_distance: f32,
    /// The leaf node of each VPL (`NO_CHILD` for a VPL left out of the tree). A subtree's
    /// nodes are numbered contiguously (depth first): node `n` holds the nodes
    /// `n .. n + 2 * count - 1`.
    pub leaf_of: Vec<u32>,
}

fn kind_of(v: &Vpl) -> ClusterKind {
    match v.kind {
        VplKind::Omni => ClusterKind::Omni,
        VplKind::Oriented { .. } => ClusterKind::Oriented,
        VplKind::Directional { .. } => ClusterKind::Directional,
    }
}

/// The point a light is clustered by.
fn point_of(v: &Vpl) -> Vec3 {
    match v.kind {
        VplKind::Directional { direction } => direction,
        _ => v.position,
    }
}

impl LightTree {
    /// `scene_diagonal` weighs orientation against position for oriented lights.
    pub fn build(vpls: Vec<Vpl>, min_distance: f32, scene_diagonal: f32, seed: u64) -> LightTree {
        let mut tree = LightTree { nodes: Vec::with_capacity(2 * vpls.len()), roots: Vec::new(), leaf_of: vec![NO_CHILD; vpls.len()], vpls, min_distance };
        for kind in [ClusterKind::Oriented, ClusterKind::Omni, ClusterKind::Directional] {
            let mut idx: Vec<u32> = (0..tree.vpls.len() as u32).filter(|&i| kind_of(&tree.vpls[i as usize]) == kind && luminance(tree.vpls[i as usize].intensity) > 0.0).collect();
            if idx.is_empty() {
                continue;
            }
            let c = if kind == ClusterKind::Oriented { scene_diagonal } else { 0.0 };
            let root = tree.build_node(&mut idx, kind, c, seed);
            tree.roots.push(root);
        }
        for (id, n) in tree.nodes.iter().enumerate() {
            if n.is_leaf() {
                tree.leaf_of[n.rep as usize] = id as u32;
            }
        }
        tree
    }

    fn leaf(&self, i: u32, kind: ClusterKind) -> Node {
        let v = &self.vpls[i as usize];
        let cone = match v.kind {
            VplKind::Oriented { normal } => Cone::of(normal),
            _ => Cone::SPHERE,
        };
        Node { bounds: Aabb::point(point_of(v)), cone, intensity: v.intensity, rep: i, children: [NO_CHILD; 2], rep_child: 0, kind, count: 1 }
    }

    /// Builds the subtree over `idx` and returns its node index. Iterative over an explicit
    /// stack (a million lights must not recurse a million deep if a split degenerates).
    fn build_node(&mut self, idx: &mut [u32], kind: ClusterKind, c: f32, seed: u64) -> u32 {
        // Work items: (start, end, parent node, which child slot).
        enum Task {
            Split { start: usize, end: usize, slot: Option<(u32, usize)> },
            Finish { node: u32 },
        }
        let mut stack = vec![Task::Split { start: 0, end: idx.len(), slot: None }];
        let mut root = NO_CHILD;
        while let Some(task) = stack.pop() {
            match task {
                Task::Split { start, end, slot } => {
                    let id = self.nodes.len() as u32;
                    if end - start == 1 {
                        let n = self.leaf(idx[start], kind);
                        self.nodes.push(n);
                    } else {
                        let mid = self.split(&mut idx[start..end], kind, c) + start;
                        let placeholder = Node { bounds: Aabb::EMPTY, cone: Cone::SPHERE, intensity: Vec3::ZERO, rep: 0, children: [NO_CHILD; 2], rep_child: 0, kind, count: (end - start) as u32 };
                        self.nodes.push(placeholder);
                        stack.push(Task::Finish { node: id });
                        stack.push(Task::Split { start: mid, end, slot: Some((id, 1)) });
                        stack.push(Task::Split { start, end: mid, slot: Some((id, 0)) });
                    }
                    match slot {
                        Some((parent, k)) => self.nodes[parent as usize].children[k] = id,
                        None => root = id,
                    }
                }
                Task::Finish { node } => self.finish(node, seed),
            }
        }
        root
    }

    /// Reorders `idx` and returns the split point: the midpoint of the widest dimension (the
    /// median when all lights fall on one side of it).
    fn split(&self, idx: &mut [u32], kind: ClusterKind, c: f32) -> usize {
        let coords = |i: u32| -> [f32; 6] {
            let v = &self.vpls[i as usize];
            let p = point_of(v);
            let n = match (kind, v.kind) {
                (ClusterKind::Oriented, VplKind::Oriented { normal }) => normal * c,
                _ => Vec3::ZERO,
            };
            [p.x, p.y, p.z, n.x, n.y, n.z]
        };
        let mut lo = [f32::INFINITY; 6];
        let mut hi = [f32::NEG_INFINITY; 6];
        for &i in idx.iter() {
            let x = coords(i);
            for k in 0..6 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        let axis = (0..6).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
        // Spatial midpoint of the widest axis; the median when one side would be empty.
        let m = 0.5 * (lo[axis] + hi[axis]);
        let mut k = 0;
        for j in 0..idx.len() {
            if coords(idx[j])[axis] < m {
                idx.swap(j, k);
                k += 1;
            }
        }
        if k > 0 && k < idx.len() {
            return k;
        }
        let mid = idx.len() / 2;
        // Ties broken by index, so the order is deterministic.
        idx.select_nth_unstable_by(mid, |&a, &b| coords(a)[axis].total_cmp(&coords(b)[axis]).then(a.cmp(&b)));
        mid
    }

    /// Fills in an inner node from its two finished children.
    fn finish(&mut self, id: u32, seed: u64) {
        let [a, b] = self.nodes[id as usize].children;
        let (na, nb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let (la, lb) = (luminance(na.intensity) as f64, luminance(nb.intensity) as f64);
        let mut rng = Rng::new(seed, stream::LIGHT_TREE, id as u64);
        let take_a = lb <= 0.0 || (la > 0.0 && (rng.uniform() as f64) < la / (la + lb));
        let node = &mut self.nodes[id as usize];
        node.bounds = na.bounds.union(&nb.bounds);
        node.cone = na.cone.union(&nb.cone);
        node.intensity = na.intensity + nb.intensity;
        node.rep = if take_a { na.rep } else { nb.rep };
        node.rep_child = if take_a { 0 } else { 1 };
    }

    /// Which child of the inner node `node` holds its representative in the draw `salt`:
    /// the first with probability `lum(I_a) / (lum(I_a) + lum(I_b))`.
    pub fn rep_child_for(&self, node: u32, salt: u64) -> usize {
        let n = &self.nodes[node as usize];
        let (la, lb) = (luminance(self.nodes[n.children[0] as usize].intensity) as f64, luminance(self.nodes[n.children[1] as usize].intensity) as f64);
        choose_by_weight(mix64(salt ^ mix64((node as u64).wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15))), la, lb)
    }

    /// The representative light of `node` in the draw `salt` (an index into `vpls`): a
    /// descent by [`Self::rep_child_for`], so `P(j) = lum(I_j) / lum(I_node)` and the child
    /// that the descent passes through has the same representative.
    pub fn rep_for(&self, mut node: u32, salt: u64) -> u32 {
        loop {
            let n = &self.nodes[node as usize];
            if n.is_leaf() {
                return n.rep;
            }
            node = n.children[self.rep_child_for(node, salt)];
        }
    }

    /// Which child of the inner node `node` holds the light `rep` (below `node`): the child
    /// that keeps it as its representative when the node is refined, whichever way it was
    /// drawn.
    pub fn child_holding(&self, node: u32, rep: u32) -> usize {
        let leaf = self.leaf_of[rep as usize];
        let a = self.nodes[node as usize].children[0];
        if leaf >= a && leaf < a + 2 * self.nodes[a as usize].count - 1 { 0 } else { 1 }
    }

    /// The weight of the representative `rep` of `node` in the cluster estimate
    /// `contribution(rep) * weight`: `I_rep * lum(I_node) / lum(I_rep)`, which makes the
    /// estimate unbiased in every channel under the draw by luminance (`I_node`, the
    /// weight every public implementation uses, is unbiased only where the lights of a
    /// cluster share one chromaticity: the area lights' VPLs and those off the orange
    /// table, in one oriented cluster, are not). A leaf's weight is its intensity.
    pub fn rep_weight(&self, node: u32, rep: u32) -> Vec3 {
        let n = &self.nodes[node as usize];
        let i = self.vpls[rep as usize].intensity;
        if n.is_leaf() {
            return i;
        }
        i * (luminance(n.intensity) / luminance(i))
    }

    pub fn len(&self) -> usize {
        self.vpls.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vpls.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_vpls(n: usize) -> Vec<Vpl> {
        (0..n as u64)
            .map(|k| {
                let mut r = Rng::new(5, 9, k);
                let p = Vec3::new(r.uniform(), r.uniform(), r.uniform());
                let nrm = (Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0).normalize();
                let kind = match k % 3 {
                    0 => VplKind::Oriented { normal: nrm },
                    1 => VplKind::Omni,
                    _ => VplKind::Directional { direction: nrm },
                };
                Vpl { position: p, kind, intensity: Vec3::new(r.uniform(), r.uniform(), r.uniform()) + 0.01, bounce: 0 }
            })
            .collect()
    }

    #[test]
    fn nodes_cover_their_lights_and_sum_their_intensity() {
        let tree = LightTree::build(random_vpls(3001), 0.0, 1.7, 1);
        assert_eq!(tree.roots.len(), 3);
        // Walk every node and collect its lights.
        fn lights(t: &LightTree, n: u32, out: &mut Vec<u32>) {
            let node = &t.nodes[n as usize];
            if node.is_leaf() {
                out.push(node.rep);
            } else {
                lights(t, node.children[0], out);
                lights(t, node.children[1], out);
            }
        }
        let mut total = 0;
        for id in 0..tree.nodes.len() as u32 {
            let node = &tree.nodes[id as usize];
            let mut ls = Vec::new();
            lights(&tree, id, &mut ls);
            assert_eq!(ls.len() as u32, node.count);
            assert!(ls.contains(&node.rep), "the representative is one of the node's lights");
            let sum: Vec3 = ls.iter().map(|&i| tree.vpls[i as usize].intensity).sum();
            assert!((sum - node.intensity).abs().max_element() <= 1e-3 * sum.max_element());
            for &i in &ls {
                let v = &tree.vpls[i as usize];
                let p = point_of(v);
                assert!(p.cmpge(node.bounds.lo).all() && p.cmple(node.bounds.hi).all());
                if let VplKind::Oriented { normal } = v.kind {
                    assert!(node.cone.cos_half <= -1.0 || normal.dot(node.cone.axis) >= node.cone.cos_half - 1e-5);
                }
            }
            if !node.is_leaf() {
                let shared = node.children[node.rep_child as usize];
                assert_eq!(tree.nodes[shared as usize].rep, node.rep);
            }
            if tree.roots.contains(&id) {
                total += node.count;
            }
        }
        assert_eq!(total, 3001);
    }

    #[test]
    fn per_cut_representatives_follow_luminance_and_keep_to_their_child() {
        let tree = LightTree::build(random_vpls(301), 0.0, 1.7, 3);
        let root = tree.roots[0];
        let below = |t: &LightTree, n: u32| -> Vec<u32> {
            let mut out = Vec::new();
            let mut stack = vec![n];
            while let Some(k) = stack.pop() {
                let node = &t.nodes[k as usize];
                if node.is_leaf() { out.push(node.rep) } else { stack.extend(node.children) }
            }
            out
        };
        let lights = below(&tree, root);
        let draws = 200_000u64;
        let mut hits = vec![0u64; tree.vpls.len()];
        for salt in 0..draws {
            let salt = mix64(salt.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 77);
            let r = tree.rep_for(root, salt);
            hits[r as usize] += 1;
            // The child the descent goes through keeps the representative.
            let k = tree.rep_child_for(root, salt);
            assert_eq!(tree.rep_for(tree.nodes[root as usize].children[k], salt), r);
            assert_eq!(tree.child_holding(root, r), k);
        }
        // Each light's share against lum(I_j) / lum(I_root), within 5 standard deviations.
        let total = luminance(tree.nodes[root as usize].intensity) as f64;
        for &j in &lights {
            let p = luminance(tree.vpls[j as usize].intensity) as f64 / total;
            let sd = (p * (1.0 - p) / draws as f64).sqrt();
            let f = hits[j as usize] as f64 / draws as f64;
            assert!((f - p).abs() <= 5.0 * sd + 1e-9, "light {j}: drawn {f}, expected {p}");
        }
        // The weight makes the estimate unbiased per channel: sum_j P(j) w_j = I_root.
        let mean: Vec3 = lights.iter().map(|&j| tree.rep_weight(root, j) * (luminance(tree.vpls[j as usize].intensity) / total as f32)).sum();
        let want = tree.nodes[root as usize].intensity;
        assert!((mean - want).abs().max_element() <= 1e-3 * want.max_element(), "{mean} vs {want}");
    }

    #[test]
    fn the_same_seed_builds_the_same_tree() {
        let a = LightTree::build(random_vpls(500), 0.0, 1.0, 7);
        let b = LightTree::build(random_vpls(500), 0.0, 1.0, 7);
        assert_eq!(a.nodes.iter().map(|n| n.rep).collect::<Vec<_>>(), b.nodes.iter().map(|n| n.rep).collect::<Vec<_>>());
    }
}
