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
//! (lightcuts: per eye ray; mdlc: per pixel), so a node's light is `j` with probability
//! `lum(I_j) / lum(I_node)`; the child holding a refined node's light keeps it (the cut
//! reuses its contribution) and only the other child draws. With one draw per node for the
//! whole frame, neighbouring pixels shared every representative and their errors did not
//! average out: on tableau-dof's 4x4 crop 30,40 (lightcuts, 16 eye rays, 2%) the crop's mean
//! was off by -3.6% at seed 0, and by -2.2% to +6.4% over seeds 1 to 8 (the sign is the
//! draw's).
//!
//! A draw is one hashed uniform number and a binary search of the node's range of a prefix
//! sum of luminance over the leaves in depth-first order (a subtree's leaves are contiguous
//! there): a few reads of one compact array. It replaced a descent that hashed a choice at
//! every level and read three 72-byte nodes per level, 38% of a Cornell lightcuts render.

use glam::Vec3;

use super::bounds::{Aabb, Cone};
use crate::render::light::vpl::{Vpl, VplKind};
use crate::render::sampling::{Rng, luminance, mix64, stream};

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
    /// The index in [`LightTree::vpls`] of the first light below: the tree's lights are
    /// stored in depth-first leaf order, so the lights below are `first .. first + count`.
    pub first: u32,
    /// The first light of the second child (`first + count` for a leaf): the first child's
    /// lights are `first .. split`, the second's `split .. first + count`.
    pub split: u32,
    /// The prefix sums of luminance ([`RepDraws`]) at `first`, `split` and `first + count`:
    /// a refined node draws its children's representatives from its own line of memory,
    /// without first loading the child (a node of a random subtree, out of cache).
    pub prefix: [f64; 3],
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
    /// The per-cut draws' tables ([`RepDraws`]).
    pub draws: RepDraws,
}

/// What a per-cut draw reads: the prefix sums of the luminances of the tree's lights in
/// their (depth-first leaf) order, `cum[k]` the sum over the first `k`, and a guide table
/// over the whole sum: `guide[g]` starts at the light whose prefix interval holds
/// `g * total / (guide.len() - 1)` (Chen's indexed search) and carries the prefix sums of
/// that light and the next five, so a draw whose point falls in one of those six lights (on
/// the Cornell box 98% of them: there are as many guide entries as lights, but 45% of the
/// draws fall past an entry's first light) reads one cache line, and the others search only
/// the lights between two guide entries.
#[derive(Clone, Debug, Default)]
pub struct RepDraws {
    cum: Vec<f64>,
    guide: Vec<Guide>,
    /// Guide slots per unit of the prefix sums (`slots / total`): a product per draw where a
    /// quotient was. The guide only narrows the search, so its slot's rounding changes no draw.
    slot_scale: f64,
}

/// How many lights a guide entry resolves by itself.
const GUIDE_SPAN: usize = 6;

/// A guide entry, one cache line: the light `k` and `sums[i] = cum[k + i]` (infinite past
/// the last light), the prefix intervals of the lights `k .. k + GUIDE_SPAN`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Guide {
    k: u32,
    sums: [f64; GUIDE_SPAN + 1],
}

impl RepDraws {
    /// What the tables take per light (a prefix sum and a guide entry; the memory budget
    /// counts it with the light tree).
    pub const BYTES_PER_LIGHT: usize = std::mem::size_of::<f64>() + std::mem::size_of::<Guide>();

    fn build(lights: &[Vpl]) -> RepDraws {
        let mut cum = Vec::with_capacity(lights.len() + 1);
        cum.push(0.0);
        for v in lights {
            cum.push(cum[cum.len() - 1] + luminance(v.intensity) as f64);
        }
        let n = lights.len();
        let total = cum[n];
        let mut guide = Vec::with_capacity(n + 1);
        let mut k = 0;
        for g in 0..=n {
            let x = g as f64 * total / n.max(1) as f64;
            while k + 1 < n && cum[k + 1] <= x {
                k += 1;
            }
            let sums = std::array::from_fn(|i| cum.get(k + i).copied().unwrap_or(f64::INFINITY));
            guide.push(Guide { k: k as u32, sums });
        }
        let slot_scale = if total > 0.0 { n.max(1) as f64 / total } else { 0.0 };
        RepDraws { cum, guide, slot_scale }
    }

    /// The light of the draw at `t` in `a .. b` if the guide entry `g` holds it: the `j` with
    /// `cum[j] <= t < cum[j + 1]` among the entry's lights (as the search below finds it).
    #[inline]
    fn in_entry(&self, a: usize, b: usize, t: f64, g: usize) -> Option<u32> {
        let e = &self.guide[g];
        if !(e.sums[0] <= t && t < e.sums[GUIDE_SPAN]) {
            return None;
        }
        let past = e.sums[1..GUIDE_SPAN].iter().filter(|&&c| c <= t).count();
        let j = e.k as usize + past;
        (a <= j && j < b).then_some(j as u32)
    }

    /// The guide entry a draw at `t` starts from.
    fn guide_at(&self, t: f64) -> usize {
        let slots = self.guide.len() - 1;
        ((t * self.slot_scale) as usize).min(slots.max(1) - 1)
    }

    /// The light `k` in `a .. b` with `cum[k] <= t < cum[k + 1]`, for
    /// `t = cum[a] + u * (cum[b] - cum[a])` and `u` uniform in `[0, 1)`: light `k` with
    /// probability proportional to its luminance (one of zero luminance is never drawn).
    /// The guide table narrows the search; where its rounding would leave `k` outside the
    /// narrowed range, the whole range is searched.
    #[cfg(test)]
    fn pick(&self, a: usize, b: usize, u: f64) -> u32 {
        self.pick_at(a, b, Self::point(self.cum[a], self.cum[b], u))
    }

    /// The draw's point in the prefix sums for a range whose sums at its ends are `ca` and
    /// `cb` (`cum[a]`, `cum[b]`).
    #[inline]
    fn point(ca: f64, cb: f64, u: f64) -> f64 {
        ca + u * (cb - ca)
    }

    /// [`Self::pick`] from the draw's point `t`.
    fn pick_at(&self, a: usize, b: usize, t: f64) -> u32 {
        let g = self.guide_at(t);
        self.in_entry(a, b, t, g).unwrap_or_else(|| self.search(a, b, t, g))
    }

    /// [`Self::pick`] when the guide entry's own light is not the answer.
    fn search(&self, a: usize, b: usize, t: f64, g: usize) -> u32 {
        let lo = (self.guide[g].k as usize).max(a);
        let hi = (self.guide[g + 1].k as usize).min(b - 1);
        let (lo, hi) = if lo <= hi && self.cum[lo] <= t && t < self.cum[hi + 1] { (lo, hi) } else { (a, b - 1) };
        let k = lo + self.cum[lo + 1..=hi].partition_point(|&c| c <= t);
        k.min(b - 1) as u32
    }
}

/// A hint to load `x`'s cache line (nothing elsewhere than x86-64).
#[inline]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing the program sees, and `x` is a live reference.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((x as *const T).cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// The uniform number in `[0, 1)` a per-cut draw of `node` uses: one hash of `(salt, node)`.
#[inline]
fn draw_uniform(node: u32, salt: u64) -> f64 {
    let h = mix64(salt ^ mix64((node as u64).wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15)));
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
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
        let mut tree = LightTree { nodes: Vec::with_capacity(2 * vpls.len()), roots: Vec::new(), vpls, min_distance, draws: RepDraws::default() };
        for kind in [ClusterKind::Oriented, ClusterKind::Omni, ClusterKind::Directional] {
            let mut idx: Vec<u32> = (0..tree.vpls.len() as u32).filter(|&i| kind_of(&tree.vpls[i as usize]) == kind && luminance(tree.vpls[i as usize].intensity) > 0.0).collect();
            if idx.is_empty() {
                continue;
            }
            let c = if kind == ClusterKind::Oriented { scene_diagonal } else { 0.0 };
            let root = tree.build_node(&mut idx, kind, c, seed);
            tree.roots.push(root);
        }
        tree.store_in_leaf_order();
        tree.draws = RepDraws::build(&tree.vpls);
        let cum = &tree.draws.cum;
        for n in &mut tree.nodes {
            n.prefix = [cum[n.first as usize], cum[n.split as usize], cum[(n.first + n.count) as usize]];
        }
        tree
    }

    /// Reorders the lights into depth-first leaf order (the nodes are numbered depth first),
    /// so that a subtree's lights are one run of [`Self::vpls`], then those left out of the
    /// tree (no luminance), and renumbers every node's representative.
    fn store_in_leaf_order(&mut self) {
        let mut order: Vec<u32> = self.nodes.iter().filter(|n| n.is_leaf()).map(|n| n.rep).collect();
        let mut new_index = vec![u32::MAX; self.vpls.len()];
        for (k, &i) in order.iter().enumerate() {
            new_index[i as usize] = k as u32;
        }
        for i in 0..self.vpls.len() as u32 {
            if new_index[i as usize] == u32::MAX {
                new_index[i as usize] = order.len() as u32;
                order.push(i);
            }
        }
        self.vpls = order.iter().map(|&i| self.vpls[i as usize]).collect();
        let mut next = 0;
        for n in &mut self.nodes {
            n.rep = new_index[n.rep as usize];
            n.first = next;
            if n.is_leaf() {
                next += 1;
            }
        }
        for i in 0..self.nodes.len() {
            let n = self.nodes[i];
            self.nodes[i].split = if n.is_leaf() { n.first + 1 } else { self.nodes[n.children[1] as usize].first };
        }
    }

    fn leaf(&self, i: u32, kind: ClusterKind) -> Node {
        let v = &self.vpls[i as usize];
        let cone = match v.kind {
            VplKind::Oriented { normal } => Cone::of(normal),
            _ => Cone::SPHERE,
        };
        Node { bounds: Aabb::point(point_of(v)), cone, intensity: v.intensity, rep: i, children: [NO_CHILD; 2], rep_child: 0, kind, count: 1, first: 0, split: 0, prefix: [0.0; 3] }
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
                        let placeholder = Node { bounds: Aabb::EMPTY, cone: Cone::SPHERE, intensity: Vec3::ZERO, rep: 0, children: [NO_CHILD; 2], rep_child: 0, kind, count: (end - start) as u32, first: 0, split: 0, prefix: [0.0; 3] };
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

    /// The representative light of `node` in the draw `salt` (an index into `vpls`): light
    /// `j` with probability `lum(I_j) / lum(I_node)`, from one hash of `(salt, node)`.
    pub fn rep_for(&self, node: u32, salt: u64) -> u32 {
        let n = &self.nodes[node as usize];
        if n.is_leaf() {
            return n.rep;
        }
        let t = RepDraws::point(n.prefix[0], n.prefix[2], draw_uniform(node, salt));
        self.draws.pick_at(n.first as usize, (n.first + n.count) as usize, t)
    }

    /// The lights of child `k` of the inner node `n`, and the prefix sums at their ends.
    #[inline]
    fn child_range(n: &Node, k: usize) -> (u32, u32, f64, f64) {
        if k == 0 { (n.first, n.split, n.prefix[0], n.prefix[1]) } else { (n.split, n.first + n.count, n.prefix[1], n.prefix[2]) }
    }

    /// [`Self::rep_for`] of child `k` of the inner node `node`, the same light, read from the
    /// parent's own fields (and the draw tables) instead of the child's node.
    pub fn rep_for_child(&self, node: u32, k: usize, salt: u64) -> u32 {
        let n = &self.nodes[node as usize];
        let (a, b, ca, cb) = Self::child_range(n, k);
        if b - a == 1 {
            return a; // a leaf: its one light (lights are stored in leaf order)
        }
        self.draws.pick_at(a as usize, b as usize, RepDraws::point(ca, cb, draw_uniform(n.children[k], salt)))
    }

    /// Starts loading what [`Self::rep_for_child`] of `node`'s child `k` will read first (its
    /// guide entry), so that the draw, made when the node is refined, finds it in cache.
    #[inline]
    pub fn prefetch_child_draw(&self, node: u32, k: usize, salt: u64) {
        let n = &self.nodes[node as usize];
        let (a, b, ca, cb) = Self::child_range(n, k);
        if b - a > 1 {
            let t = RepDraws::point(ca, cb, draw_uniform(n.children[k], salt));
            prefetch(&self.draws.guide[self.draws.guide_at(t)]);
        }
    }

    /// Starts loading light `i` into the cache: a cut draws a representative, then does the
    /// arithmetic of a bound, then reads the light, and the load would stall it otherwise
    /// (the light is a random one of the whole set).
    #[inline]
    pub fn prefetch_light(&self, i: u32) {
        if let Some(v) = self.vpls.get(i as usize) {
            prefetch(v);
        }
    }

    /// Which child of the inner node `node` holds the light `rep` (below `node`): the child
    /// that keeps it as its representative when the node is refined, whichever way it was
    /// drawn.
    pub fn child_holding(&self, node: u32, rep: u32) -> usize {
        usize::from(rep >= self.nodes[node as usize].split)
    }

    /// The weight of the representative `rep` of `node` in the cluster estimate
    /// `contribution(rep) * weight`: `I_rep * lum(I_node) / lum(I_rep)`, which makes the
    /// estimate unbiased in every channel under [`Self::rep_for`] (up to the f32 rounding
    /// of the node's summed intensity; `I_node`, the weight every public implementation
    /// uses, is unbiased only where the lights of a cluster share one chromaticity: the area
    /// lights' VPLs and those off the orange table, in one oriented cluster, are not). A
    /// leaf's weight is its intensity.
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
            let mut run = ls.clone();
            run.sort();
            assert_eq!(run, (node.first..node.first + node.count).collect::<Vec<_>>(), "a node's lights are one run of the tree's lights");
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

    fn lights_below(t: &LightTree, n: u32) -> Vec<u32> {
        let mut out = Vec::new();
        let mut stack = vec![n];
        while let Some(k) = stack.pop() {
            let node = &t.nodes[k as usize];
            if node.is_leaf() { out.push(node.rep) } else { stack.extend(node.children) }
        }
        out
    }

    /// At every inner node of a small tree of lights of many colours: each light is drawn in
    /// proportion to its luminance, the child said to hold it does, and the weighted
    /// estimate of an arbitrary per-light contribution matches the exhaustive sum in every
    /// channel (within 5 standard errors of the draws' own spread).
    #[test]
    fn per_cut_draws_follow_luminance_and_their_estimate_is_unbiased_per_channel() {
        let tree = LightTree::build(random_vpls(181), 0.0, 1.7, 3);
        let contribution = |j: u32| {
            let mut r = Rng::new(17, 4, j as u64);
            Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 3.0
        };
        let draws = 40_000u64;
        let mut checked = 0;
        for node in 0..tree.nodes.len() as u32 {
            let n = tree.nodes[node as usize];
            if n.is_leaf() {
                continue;
            }
            let lights = lights_below(&tree, node);
            let mut hits = vec![0u64; tree.vpls.len()];
            let (mut sum, mut sum_sq) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
            for salt in 0..draws {
                let salt = mix64(salt.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 77);
                let r = tree.rep_for(node, salt);
                assert!(lights.contains(&r), "node {node} drew light {r}, not one of its own");
                let k = tree.child_holding(node, r);
                assert!(lights_below(&tree, n.children[k]).contains(&r), "child {k} of node {node} does not hold light {r}");
                hits[r as usize] += 1;
                let e = (tree.rep_weight(node, r) * contribution(r)).as_dvec3();
                sum += e;
                sum_sq += e * e;
            }
            let total: f64 = lights.iter().map(|&j| luminance(tree.vpls[j as usize].intensity) as f64).sum();
            for &j in &lights {
                let p = luminance(tree.vpls[j as usize].intensity) as f64 / total;
                let sd = (p * (1.0 - p) / draws as f64).sqrt();
                let f = hits[j as usize] as f64 / draws as f64;
                assert!((f - p).abs() <= 5.0 * sd + 1e-9, "node {node}, light {j}: drawn {f}, expected {p}");
            }
            let want: glam::DVec3 = lights.iter().map(|&j| (tree.vpls[j as usize].intensity * contribution(j)).as_dvec3()).sum();
            let mean = sum / draws as f64;
            let se = ((sum_sq / draws as f64 - mean * mean).max(glam::DVec3::ZERO) / draws as f64).powf(0.5);
            for c in 0..3 {
                assert!((mean[c] - want[c]).abs() <= 5.0 * se[c] + 1e-6 * want[c], "node {node}, channel {c}: mean {} against the exhaustive sum {}", mean[c], want[c]);
            }
            checked += 1;
        }
        assert_eq!(checked, 180 - 2, "every inner node of the three roots was checked");
    }

    /// `n` random lights whose luminances span `decades` decades, in turn.
    fn vpls_over_decades(n: usize, decades: i32) -> Vec<Vpl> {
        let mut vpls = random_vpls(n);
        for (k, v) in vpls.iter_mut().enumerate() {
            v.intensity *= 10f32.powi(k as i32 % decades - decades / 2);
        }
        vpls
    }

    /// The guide table only narrows the search: every draw, on every node of a tree whose
    /// luminances span eight decades (so that guide entries hold many dim lights), picks the
    /// light a binary search of the node's whole range picks.
    #[test]
    fn guided_draws_pick_what_a_whole_range_search_picks() {
        let tree = LightTree::build(vpls_over_decades(700, 9), 0.0, 1.7, 5);
        let d = &tree.draws;
        let (mut searched, mut past_first) = (0, 0);
        for n in &tree.nodes {
            let (a, b) = (n.first as usize, (n.first + n.count) as usize);
            for j in 0..300u64 {
                let u = match j {
                    0 => 0.0,
                    1 => 1.0 - f64::EPSILON / 2.0,
                    _ => (mix64(j ^ (a as u64) << 20) >> 11) as f64 * (1.0 / (1u64 << 53) as f64),
                };
                let t = d.cum[a] + u * (d.cum[b] - d.cum[a]);
                let whole = (a + d.cum[a + 1..b].partition_point(|&c| c <= t)).min(b - 1) as u32;
                assert_eq!(d.pick(a, b, u), whole, "node over {a}..{b}, u = {u}");
                let g = d.guide_at(t);
                match d.in_entry(a, b, t, g) {
                    Some(k) => {
                        assert_eq!(k, whole, "node over {a}..{b}, u = {u}: the guide entry's own answer");
                        past_first += usize::from(k != d.guide[g].k);
                    }
                    None => searched += 1,
                }
            }
        }
        assert!(searched > 1000, "only {searched} draws left the guide entry's lights: the search was hardly tried");
        assert!(past_first > 1000, "only {past_first} draws fell past the guide entry's first light: its other lights were hardly tried");
    }

    /// A refined node's draw for a child from the node's own fields is the child's own draw,
    /// light for light, and `child_holding` from the split point names the child whose
    /// lights hold the representative (the cut's results do not change with the layout).
    #[test]
    fn a_draw_from_the_parent_is_the_childs_own_draw() {
        let tree = LightTree::build(vpls_over_decades(900, 7), 0.0, 1.7, 11);
        let mut draws = 0;
        for node in 0..tree.nodes.len() as u32 {
            let n = tree.nodes[node as usize];
            if n.is_leaf() {
                continue;
            }
            for k in 0..2 {
                let child = n.children[k];
                for j in 0..64u64 {
                    let salt = mix64(j ^ (node as u64) << 24);
                    let r = tree.rep_for_child(node, k, salt);
                    assert_eq!(r, tree.rep_for(child, salt), "node {node}, child {k}, salt {salt}");
                    assert_eq!(tree.child_holding(node, r), k, "node {node}: light {r} of child {k}");
                    draws += 1;
                }
            }
        }
        assert!(draws > 100_000);
    }

    #[test]
    fn the_same_seed_builds_the_same_tree() {
        let a = LightTree::build(random_vpls(500), 0.0, 1.0, 7);
        let b = LightTree::build(random_vpls(500), 0.0, 1.0, 7);
        assert_eq!(a.nodes.iter().map(|n| n.rep).collect::<Vec<_>>(), b.nodes.iter().map(|n| n.rep).collect::<Vec<_>>());
    }
}
