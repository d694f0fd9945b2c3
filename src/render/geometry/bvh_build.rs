//! The binary BVH under the scene's `CwBvh`: top-down binned SAH splits, with a bound on the
//! work whatever the input.
//!
//! obvhs's own builder (PLOC) merges only pairs of neighbours that choose each other; on
//! identical boxes every choice ties, and on boxes nested in Morton order every node chooses
//! its smaller neighbour, so one pair merged per pass and a build was quadratic (40,000
//! identical triangles took 42.6 s). Here every level of splits costs O(n): at most
//! [`MAX_SAH_DEPTH`] levels split by SAH, and a range that SAH cannot split (all centroids at
//! one point) or that is that deep is split at its median, so the build is
//! O(n (MAX_SAH_DEPTH + log n)). obvhs then makes the 8-wide `CwBvh` from it.
//!
//! The top levels are split on the calling thread until every range is at most
//! [`SUBTREE`] primitives; those subtrees are built on rayon's threads, each into nodes of its
//! own, and joined after. A range's split depends on its primitives alone, so the tree is the
//! same whatever the thread count (`tests`: node for node).

use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::{Bvh2, DEFAULT_MAX_STACK_DEPTH};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// SAH levels before a range is split at its median: as deep as a balanced tree over 2^32
/// primitives, so only a run of lopsided splits reaches it. It also bounds the depth, which
/// obvhs's 8-wide traversal needs below 32 levels of its own (its stack drops entries past that).
pub const MAX_SAH_DEPTH: usize = 32;
const BINS: usize = 16;
/// Primitives between two progress reports.
const PROGRESS_STEP: usize = 1 << 16;
/// The largest range built as one subtree on one thread (below it, a split's cost is too small
/// to share out).
const SUBTREE: usize = 1 << 15;

/// Work done by a build, to check its bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BuildWork {
    /// Primitives visited summed over every split range (the build's cost, O(n log n)).
    pub primitive_visits: u64,
    /// The deepest leaf.
    pub depth: usize,
}

/// A range of primitives waiting to become the subtree at `node`.
#[derive(Clone, Copy, Debug)]
struct Task {
    node: usize,
    start: usize,
    end: usize,
    depth: usize,
}

/// Builds a BVH2 with one primitive per leaf over `boxes`; `progress(done, total)` is called
/// every [`PROGRESS_STEP`] primitives placed in leaves, with `done` increasing.
pub fn build_bvh2(boxes: &[Aabb], progress: &(dyn Fn(usize, usize) + Sync)) -> (Bvh2, BuildWork) {
    build_bvh2_shared(boxes, progress, boxes.len() > 4 * SUBTREE)
}

/// [`build_bvh2`], with its subtrees on rayon's threads when `parallel`.
fn build_bvh2_shared(boxes: &[Aabb], progress: &(dyn Fn(usize, usize) + Sync), parallel: bool) -> (Bvh2, BuildWork) {
    let n = boxes.len();
    let mut bvh = Bvh2 { primitive_indices: (0..n as u32).collect(), ..Bvh2::default() };
    let mut work = BuildWork::default();
    if n == 0 {
        return (bvh, work);
    }
    let centroids: Vec<Vec3A> = boxes.par_iter().map(|b| b.center()).collect();
    let placed = Placed { done: AtomicUsize::new(0), reported: AtomicUsize::new(0), total: n, progress };
    bvh.nodes.reserve(2 * n - 1);
    bvh.nodes.push(Bvh2Node::default());
    // The top, here: ranges of at most SUBTREE primitives are left for the threads.
    let mut subtrees = Vec::new();
    build_ranges(&mut bvh.nodes, &mut bvh.primitive_indices, 0, boxes, &centroids, vec![Task { node: 0, start: 0, end: n, depth: 0 }], if parallel { SUBTREE } else { 0 }, &mut work, &mut subtrees, &placed);
    // The subtrees, each into nodes of its own (its root first), over disjoint index ranges.
    subtrees.sort_by_key(|t: &Task| t.start);
    let mut slices = Vec::with_capacity(subtrees.len());
    let mut rest: &mut [u32] = &mut bvh.primitive_indices;
    let mut at = 0;
    for t in &subtrees {
        let (_, tail) = rest.split_at_mut(t.start - at);
        let (mine, tail) = tail.split_at_mut(t.end - t.start);
        slices.push(mine);
        (rest, at) = (tail, t.end);
    }
    let built: Vec<(Vec<Bvh2Node>, BuildWork)> = subtrees
        .par_iter()
        .zip(slices)
        .map(|(t, indices)| {
            // Sized for the subtree at once (a binary tree over m primitives has at most
            // 2m - 1 nodes): grown by doubling on rayon's threads, the vectors' reallocations
            // left the build's resident peak to the threads' timing (149-161 bytes a triangle
            // on the fur test, run to run).
            let mut nodes = Vec::with_capacity(2 * (t.end - t.start));
            nodes.push(Bvh2Node::default());
            let (mut w, mut none) = (BuildWork::default(), Vec::new());
            let root = Task { node: 0, start: 0, end: t.end - t.start, depth: t.depth };
            build_ranges(&mut nodes, indices, t.start, boxes, &centroids, vec![root], 0, &mut w, &mut none, &placed);
            (nodes, w)
        })
        .collect();
    // Joined in order: a subtree's root into the node its parent left for it, the rest after
    // the nodes so far. Every pair then starts at an odd index, as obvhs requires: the count
    // before it is always odd (the root and whole pairs).
    for (t, (nodes, w)) in subtrees.iter().zip(built) {
        work.primitive_visits += w.primitive_visits;
        work.depth = work.depth.max(w.depth);
        let offset = bvh.nodes.len() as u32;
        let place = |node: Bvh2Node| if node.prim_count == 0 { Bvh2Node { first_index: offset + node.first_index - 1, ..node } } else { node };
        bvh.nodes[t.node] = place(nodes[0]);
        bvh.nodes.extend(nodes[1..].iter().map(|&node| place(node)));
    }
    bvh.max_depth = DEFAULT_MAX_STACK_DEPTH.max(work.depth + 1);
    bvh.children_are_ordered_after_parents = true;
    (bvh, work)
}

/// The progress of the leaves placed, from any thread.
struct Placed<'a> {
    done: AtomicUsize,
    /// The largest count reported: a report never goes back.
    reported: AtomicUsize,
    total: usize,
    progress: &'a (dyn Fn(usize, usize) + Sync),
}

impl Placed<'_> {
    fn one(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if (done % PROGRESS_STEP == 0 || done == self.total) && self.reported.fetch_max(done, Ordering::Relaxed) < done {
            (self.progress)(done, self.total);
        }
    }
}

/// Builds the subtrees of `tasks` into `nodes`, whose `indices` are the primitives from
/// `base` on (leaves name primitives by their place in the whole index array). A range of at
/// most `leave` primitives (if `leave` > 0) is not built but pushed on `left` for later.
#[allow(clippy::too_many_arguments)]
fn build_ranges(nodes: &mut Vec<Bvh2Node>, indices: &mut [u32], base: usize, boxes: &[Aabb], centroids: &[Vec3A], mut tasks: Vec<Task>, leave: usize, work: &mut BuildWork, left: &mut Vec<Task>, placed: &Placed) {
    while let Some(task) = tasks.pop() {
        if task.end - task.start <= leave {
            left.push(task);
            continue;
        }
        let range = &mut indices[task.start..task.end];
        let bounds = range.iter().fold(Aabb::empty(), |b, &i| b.union(&boxes[i as usize]));
        work.primitive_visits += range.len() as u64;
        work.depth = work.depth.max(task.depth);
        if range.len() == 1 {
            nodes[task.node] = Bvh2Node::new(bounds, 1, (base + task.start) as u32);
            placed.one();
            continue;
        }
        let split = if task.depth < MAX_SAH_DEPTH { sah_split(range, boxes, centroids) } else { None };
        let mid = split.unwrap_or_else(|| median_split(range, centroids));
        // Children are a pair at an odd index, left first, as obvhs's Bvh2 requires.
        let left_child = nodes.len();
        nodes.push(Bvh2Node::default());
        nodes.push(Bvh2Node::default());
        nodes[task.node] = Bvh2Node::new(bounds, 0, left_child as u32);
        let depth = task.depth + 1;
        tasks.push(Task { node: left_child + 1, start: task.start + mid, end: task.end, depth });
        tasks.push(Task { node: left_child, start: task.start, end: task.start + mid, depth });
    }
}

/// The SAH's best of [`BINS`] - 1 planes across the widest axis of the centroids, with the
/// indices partitioned at it; `None` when the centroids coincide on that axis.
fn sah_split(indices: &mut [u32], boxes: &[Aabb], centroids: &[Vec3A]) -> Option<usize> {
    let cb = indices.iter().fold(Aabb::empty(), |mut b, &i| *b.extend(centroids[i as usize]));
    let axis = cb.largest_axis();
    let (lo, extent) = (cb.min[axis], cb.max[axis] - cb.min[axis]);
    if !(extent > 0.0) {
        return None;
    }
    let scale = BINS as f32 / extent;
    let bin_of = |i: u32| (((centroids[i as usize][axis] - lo) * scale) as usize).min(BINS - 1);
    let mut bins = [(Aabb::empty(), 0usize); BINS];
    for &i in indices.iter() {
        let bin = &mut bins[bin_of(i)];
        bin.0 = bin.0.union(&boxes[i as usize]);
        bin.1 += 1;
    }
    // Cost of a plane after bin k: area times count on each side (the constant terms drop).
    let mut right_cost = [0.0f32; BINS];
    let (mut b, mut count) = (Aabb::empty(), 0);
    for k in (1..BINS).rev() {
        b = b.union(&bins[k].0);
        count += bins[k].1;
        right_cost[k] = if count == 0 { f32::INFINITY } else { b.half_area() * count as f32 };
    }
    let (mut b, mut count) = (Aabb::empty(), 0);
    let mut best = (f32::INFINITY, 0);
    for k in 0..BINS - 1 {
        b = b.union(&bins[k].0);
        count += bins[k].1;
        let cost = if count == 0 { f32::INFINITY } else { b.half_area() * count as f32 + right_cost[k + 1] };
        if cost < best.0 {
            best = (cost, k);
        }
    }
    if !best.0.is_finite() {
        return None;
    }
    let mut mid = 0;
    for j in 0..indices.len() {
        if bin_of(indices[j]) <= best.1 {
            indices.swap(j, mid);
            mid += 1;
        }
    }
    Some(mid)
}

/// Halves the range by count at the median centroid on the widest axis (in place, O(n)).
fn median_split(indices: &mut [u32], centroids: &[Vec3A]) -> usize {
    let cb = indices.iter().fold(Aabb::empty(), |mut b, &i| *b.extend(centroids[i as usize]));
    let axis = cb.largest_axis();
    let mid = indices.len() / 2;
    indices.select_nth_unstable_by(mid, |&a, &b| centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]));
    mid
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;

    /// Boxes on which PLOC merged one pair per pass: identical ones, ones nested in order of
    /// size, and ones spaced exponentially (SAH's most lopsided splits).
    fn degenerate(n: usize) -> Vec<(&'static str, Vec<Aabb>)> {
        let unit = |lo: Vec3A, size: f32| Aabb::new(lo, lo + Vec3A::splat(size));
        vec![
            ("identical", (0..n).map(|_| unit(Vec3A::ZERO, 1.0)).collect()),
            ("nested", (0..n).map(|i| unit(Vec3A::ZERO, 1.0 + i as f32 * 1e-3)).collect()),
            ("exponential", (0..n).map(|i| unit(Vec3A::new(1.0002f32.powi(i as i32), 0.0, 0.0), 0.01)).collect()),
        ]
    }

    #[test]
    fn the_work_is_n_log_n_on_degenerate_boxes() {
        let n = 50_000;
        let levels = MAX_SAH_DEPTH + (n as f64).log2().ceil() as usize + 1;
        for (name, boxes) in degenerate(n) {
            let (bvh, work) = build_bvh2(&boxes, &|_, _| {});
            assert!(work.depth <= levels, "{name}: depth {}", work.depth);
            assert!(work.primitive_visits <= (n * levels) as u64, "{name}: {} visits", work.primitive_visits);
            assert_eq!(bvh.nodes.len(), 2 * n - 1, "{name}");
            let mut seen: Vec<u32> = bvh.primitive_indices.clone();
            seen.sort_unstable();
            assert!(seen.iter().copied().eq(0..n as u32), "{name}: every primitive once");
        }
    }

    #[test]
    fn the_8_wide_tree_fits_its_traversal_stack() {
        // obvhs's traversal stack holds 32 entries and silently overwrites its top beyond
        // that (lost hits); `validate` asserts the depth is below it.
        for (_, boxes) in degenerate(20_000) {
            let (bvh, _) = build_bvh2(&boxes, &|_, _| {});
            bvh.validate(&boxes, false, false);
            bvh2_to_cwbvh(&bvh, 3, true, false).validate(&boxes, false);
        }
    }

    /// The tree in depth-first order from its root: each node's box bits and, for a leaf, its
    /// primitive (the node layout left out).
    fn canonical(bvh: &Bvh2) -> Vec<([u32; 6], Option<u32>)> {
        let (mut out, mut stack) = (Vec::new(), vec![0usize]);
        while let Some(k) = stack.pop() {
            let node = &bvh.nodes[k];
            let b = node.aabb();
            let bits = [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z].map(f32::to_bits);
            if node.prim_count == 0 {
                out.push((bits, None));
                stack.push(node.first_index as usize + 1);
                stack.push(node.first_index as usize);
            } else {
                out.push((bits, Some(bvh.primitive_indices[node.first_index as usize])));
            }
        }
        out
    }

    #[test]
    fn subtrees_on_threads_make_the_same_tree() {
        let mut boxes = Vec::new();
        let mut x = 0x9e37_79b9u32;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x as f32 / u32::MAX as f32
        };
        for _ in 0..6 * SUBTREE {
            let lo = Vec3A::new(next(), next(), next()) * 100.0;
            boxes.push(Aabb::new(lo, lo + Vec3A::new(next(), next(), next())));
        }
        // A cluster of identical boxes too: median splits below the SAH's reach.
        boxes.extend((0..SUBTREE).map(|_| Aabb::new(Vec3A::splat(7.0), Vec3A::splat(8.0))));
        let (one, w1) = build_bvh2_shared(&boxes, &|_, _| {}, false);
        let (shared, w2) = build_bvh2_shared(&boxes, &|_, _| {}, true);
        assert_eq!(canonical(&one), canonical(&shared));
        assert_eq!(w1, w2);
        assert_eq!(shared.nodes.len(), 2 * boxes.len() - 1);
        shared.validate(&boxes, false, false);
        let reports = std::sync::Mutex::new(Vec::new());
        build_bvh2_shared(&boxes, &|done, total| reports.lock().unwrap().push((done, total)), true);
        let reports = reports.into_inner().unwrap();
        assert!(reports.windows(2).all(|w| w[0].0 < w[1].0), "progress never goes back: {reports:?}");
        assert_eq!(reports.last(), Some(&(boxes.len(), boxes.len())));
    }

    #[test]
    fn progress_reaches_the_total() {
        let boxes: Vec<Aabb> = (0..3 * PROGRESS_STEP / 2).map(|i| Aabb::new(Vec3A::splat(i as f32), Vec3A::splat(i as f32 + 0.5))).collect();
        let calls = std::sync::Mutex::new(Vec::new());
        build_bvh2(&boxes, &|done, total| calls.lock().unwrap().push((done, total)));
        assert_eq!(calls.into_inner().unwrap(), [(PROGRESS_STEP, boxes.len()), (boxes.len(), boxes.len())]);
    }
}
