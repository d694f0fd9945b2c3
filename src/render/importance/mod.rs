//! The importance function (the 2009 method, docs: ALGORITHMS.md §5.2): a piecewise-constant
//! upper bound `U(ω) >= s1(x, ω)` over the whole sphere of light directions at one shading
//! point, built from the shader's s2 bound, and sampled exactly, so that the Monte Carlo
//! weight `s1 / pdf` of every sample is at most `Z = ∫ U dω`.
//!
//! **Convention.** The shader's s1 is the BRDF *times the cosine* `N·L` for light arriving
//! from the unit direction `L` (towards the light), seen by the viewer along `I` (eye
//! towards P, in the [`ShadingPoint`]). The importance function holds `I` fixed and samples
//! `L` in proportion to the bound of s1 over `L`. **Reciprocity, for the photon mapper:** to
//! scatter a photon that arrived at P travelling along `d`, give the shader the photon's
//! arrival as the viewer (`I = d`, so `-I` points back to where the photon came from) and
//! the candidate outgoing direction as `L`; the sampled `L` is the direction the photon
//! leaves along. With a reciprocal BRDF this is the same density as for an eye path; the
//! cosine in s1 is then the cosine at the outgoing side, which is the one photon power
//! needs (`f_r |cos θ_out| / pdf`). Photon power (§5.2): continue with probability
//! `q = min(1, Z)` and scale by `s1 / (pdf q)`, which is at most `max(1, Z)`.
//!
//! **Construction.** Six cube-map faces, each the root of a quadtree
//! ([`cube`]: face `f` has the major axis `f / 2`, negative when `f` is odd). The faces are
//! split [`BuildSettings::initial_depth`] times, every resulting leaf is bounded, then
//! [`BuildSettings::refinements`] times the leaf of largest `U·Ω` is popped from a binary
//! heap and split into four, and the four are bounded. A cell's value is
//! `U = max over the three channels of s2(x, dirbox(cell)).hi`, clamped at 0 (max over
//! channels, not luminance: then `U >= s1` in every channel, and one importance function
//! serves every channel). The direction box is the runtime's tight normalize of the cell
//! (exact per axis, outward rounded, plus [`cube::DIRBOX_SLACK`]); the solid angle is the
//! closed form of [`cube::Cell::solid_angle`]. A build makes exactly
//! `6 · 4^initial_depth + 4 · refinements` s2 calls (fewer only if every leaf has reached
//! [`BuildSettings::max_depth`]).
//!
//! **Not finite bounds.** A NaN or `+inf` channel makes the cell's value `+inf`, which sorts
//! first in the heap: such cells are refined before any finite one. A leaf still infinite
//! after the refinements is *unbounded*: [`ImportanceFunction::z`] is then `+inf`,
//! [`ImportanceFunction::is_bounded`] false, and for sampling each unbounded leaf is given
//! the value of the largest finite leaf (or 1 when there is none): a uniform-by-solid-angle
//! component over the unbounded region, so the pdf stays finite and positive there, but the
//! weight bound `Z` no longer holds. If every value is 0 (the bound says s1 is 0 in every
//! direction), sampling is uniform over the sphere (`pdf = 1 / 4π`; every weight is 0).
//!
//! **Sampling.** A leaf is chosen with probability `U_c Ω_c / Z` from an f64 cdf over the
//! leaves (f64 rather than [`super::sampling::Distribution1D`]'s f32 weights, which would
//! underflow for very unequal leaves and give a positive-bound cell pdf 0), `u[0]` is
//! remapped into the chosen bin, and a direction is drawn in the cell *exactly in
//! proportion to solid angle* ([`cube::Cell::sample`]), so the pdf is `U_c / Z` in solid
//! angle. Hence `s1 / pdf <= Z`, tighter than the `Z (r_max / r_min)^3` of uniform-area
//! sampling that §5.2 states first. With f32 inputs the leaf choice and the in-cell
//! coordinate share `u[0]`'s 24 bits.

pub mod cube;
pub mod table;

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use glam::Vec3;
use shadecut_runtime::Box3;

use super::material::{Material, ShadingPoint};
pub use cube::Cell;

/// How an importance function is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildSettings {
    /// How many times every face is split before the first bound (0: the 6 faces).
    pub initial_depth: u32,
    /// K: the greedy splits of the leaf with the largest value × solid angle.
    pub refinements: u32,
    /// Leaves at this depth are not split again (cells `2^-max_depth` of a face wide).
    pub max_depth: u32,
}

impl Default for BuildSettings {
    /// A starting point, not a measured optimum: 24 cells, 64 refinements (280 leaves,
    /// 280 s2 calls).
    fn default() -> BuildSettings {
        BuildSettings { initial_depth: 1, refinements: 64, max_depth: 20 }
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    cell: Cell,
    depth: u32,
    /// `U`, at least 0, `+inf` for a not finite bound; 0 for interior nodes.
    value: f32,
    solid_angle: f64,
    /// Index of the first of four children, or 0 for a leaf (node 0 is a root).
    children: u32,
    /// The leaf's index into the leaf tables (leaves only).
    leaf: u32,
}

/// A leaf as the tests and statistics see it.
#[derive(Clone, Copy, Debug)]
pub struct Leaf {
    pub cell: Cell,
    /// `U_c` (`+inf` for an unbounded leaf).
    pub value: f32,
    pub solid_angle: f64,
    /// The pdf in solid angle of directions in the leaf.
    pub pdf: f64,
    pub direction_box: Box3,
}

/// A sample: the direction, its pdf in solid angle (as [`ImportanceFunction::pdf`] gives
/// it) and the leaf it was drawn in.
#[derive(Clone, Copy, Debug)]
pub struct ImportanceSample {
    pub dir: Vec3,
    pub pdf: f32,
    pub leaf: usize,
}

/// The importance function at one shading point; see the module docs.
#[derive(Clone, Debug)]
pub struct ImportanceFunction {
    nodes: Vec<Node>,
    /// Node index of each leaf.
    leaves: Vec<u32>,
    /// Cumulative probabilities over the leaves, `cdf[0] = 0`, `cdf[n] = 1`.
    cdf: Vec<f64>,
    /// pdf in solid angle per leaf.
    density: Vec<f64>,
    z: f64,
    evaluations: u32,
    unbounded: u32,
}

/// Heap entry: key `U·Ω` (`+inf` first), ties to the lower node index.
#[derive(PartialEq)]
struct Key(f64, u32);

impl Eq for Key {}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Key) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Key {
    fn cmp(&self, other: &Key) -> Ordering {
        self.0.total_cmp(&other.0).then(other.1.cmp(&self.1))
    }
}

/// The value of a cell from s2's per-channel upper bound: the largest channel, at least 0,
/// `+inf` if any channel is NaN or `+inf`.
pub fn cell_value(hi: Vec3) -> f32 {
    hi.to_array().iter().fold(0.0f32, |m, &c| if c.is_nan() { f32::INFINITY } else { m.max(c) })
}

impl ImportanceFunction {
    /// Builds the importance function of `material` at `sp`: by s2 for unit inputs when it
    /// is compiled ([`Material::prepare_s2_unit`]) and the point's directions are unit (the
    /// unit-input facts: a dot product of unit vectors within 1, and within what the distance
    /// between their boxes allows, where s2's box corners reach past the sphere and a glossy
    /// power explodes), else by s2. Needs [`Material::prepare`]`(Variant::S2)` first (else
    /// [`Material::bound_s2`] panics).
    pub fn build(material: &Material, sp: &ShadingPoint, settings: &BuildSettings) -> ImportanceFunction {
        if material.has_s2_unit() && sp.has_unit_directions() {
            ImportanceFunction::build_with(settings, |l| material.bound_s2_unit(sp, l))
        } else {
            ImportanceFunction::build_with(settings, |l| material.bound_s2(sp, l))
        }
    }

    /// The importance function of `material` over every shading point of a cluster whose
    /// hulls are `hulls` ([`Material::cluster_hulls_at`], merged): one upper bound, and so
    /// one valid density, for all of them. Needs [`Material::prepare_cluster`] first.
    pub fn build_cluster(material: &Material, hulls: &[f32], settings: &BuildSettings) -> ImportanceFunction {
        ImportanceFunction::build_with(settings, |l| material.bound_cluster(hulls, l))
    }

    /// The construction of the module docs, with `bound(l)` the per-channel upper bound of
    /// s1 over the light-direction box `l` (one bound call per cell bounded).
    pub fn build_with(settings: &BuildSettings, mut bound: impl FnMut(&Box3) -> Vec3) -> ImportanceFunction {
        let mut nodes: Vec<Node> = (0..6).map(|f| node(Cell::face(f), 0)).collect();
        let mut evaluations = 0u32;
        let mut eval = |n: &mut Node| {
            n.value = cell_value(bound(&n.cell.direction_box()));
            evaluations += 1;
        };
        let mut frontier: Vec<u32> = (0..6).collect();
        for _ in 0..settings.initial_depth.min(settings.max_depth) {
            frontier = frontier.iter().flat_map(|&i| split(&mut nodes, i)).collect();
        }
        let mut heap = BinaryHeap::new();
        for &i in &frontier {
            eval(&mut nodes[i as usize]);
            push(&mut heap, &nodes, i, settings.max_depth);
        }
        for _ in 0..settings.refinements {
            let Some(Key(_, i)) = heap.pop() else { break };
            for c in split(&mut nodes, i) {
                eval(&mut nodes[c as usize]);
                push(&mut heap, &nodes, c, settings.max_depth);
            }
        }
        finish(nodes, evaluations)
    }

    /// The most bytes a function built with `settings` holds: its nodes (`6 · 4^d + 4K`),
    /// and per leaf (`6 · 4^d + 3K` at most) its index, cdf entry and density.
    pub fn max_bytes(settings: &BuildSettings) -> u64 {
        let cells = 6 * 4u64.pow(settings.initial_depth.min(settings.max_depth).min(12));
        let nodes = cells + 4 * settings.refinements as u64 + 6;
        let leaves = cells + 3 * settings.refinements as u64;
        nodes * std::mem::size_of::<Node>() as u64 + leaves * (4 + 8 + 8) + 8
    }

    /// A direction drawn from `u` in `[0, 1)^2`, and its pdf in solid angle.
    pub fn sample(&self, u: [f32; 2]) -> (Vec3, f32) {
        let s = self.sample_leaf(u);
        (s.dir, s.pdf)
    }

    /// [`ImportanceFunction::sample`] with the leaf the direction was drawn in. The pdf is
    /// the one of the leaf [`ImportanceFunction::pdf`] finds for the direction (the drawn
    /// leaf but for a direction rounded onto a neighbour's edge), so the two always agree.
    /// The pdf is 0 only if the direction rounded into a leaf whose bound is 0, where s1 is
    /// 0 too: callers take a zero pdf as a zero weight.
    pub fn sample_leaf(&self, u: [f32; 2]) -> ImportanceSample {
        let x = (u[0] as f64).clamp(0.0, 1.0);
        let n = self.leaves.len();
        let mut i = self.cdf[1..].partition_point(|&c| c <= x).min(n - 1);
        while i > 0 && self.cdf[i + 1] <= self.cdf[i] {
            i -= 1; // u at the very top, past trailing empty bins
        }
        let width = self.cdf[i + 1] - self.cdf[i];
        let rem = if width > 0.0 { ((x - self.cdf[i]) / width).clamp(0.0, 1.0) } else { 0.5 };
        let cell = self.nodes[self.leaves[i] as usize].cell;
        let (cu, cv) = cell.sample([rem, u[1] as f64]);
        let dir = cube::to_world(cell.face, cu, cv).normalize().as_vec3();
        ImportanceSample { dir, pdf: self.pdf(dir), leaf: i }
    }

    /// The pdf in solid angle of sampling direction `dir` (any length; 0 for a zero or not
    /// finite vector).
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.locate(dir).map_or(0.0, |i| self.density[i] as f32)
    }

    /// The leaf holding direction `dir`.
    pub fn locate(&self, dir: Vec3) -> Option<usize> {
        let (face, u, v) = cube::to_face(dir)?;
        let mut n = &self.nodes[usize::from(face)];
        while n.children != 0 {
            n = &self.nodes[n.children as usize + n.cell.child_of(u, v)];
        }
        Some(n.leaf as usize)
    }

    /// `Z = Σ U_c Ω_c`, the integral of the bound (`+inf` if a leaf is unbounded).
    pub fn z(&self) -> f64 {
        self.z
    }

    /// Whether every leaf's value is finite (then `s1 / pdf <= z()` for every sample).
    pub fn is_bounded(&self) -> bool {
        self.unbounded == 0
    }

    /// The leaves whose bound stayed infinite.
    pub fn unbounded_leaves(&self) -> u32 {
        self.unbounded
    }

    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// How many s2 calls the build made.
    pub fn evaluations(&self) -> u32 {
        self.evaluations
    }

    /// Leaf `i` (as [`ImportanceFunction::locate`] and [`ImportanceSample::leaf`] number them).
    pub fn leaf(&self, i: usize) -> Leaf {
        let n = &self.nodes[self.leaves[i] as usize];
        Leaf { cell: n.cell, value: n.value, solid_angle: n.solid_angle, pdf: self.density[i], direction_box: n.cell.direction_box() }
    }

    /// The probability of choosing leaf `i`.
    pub fn leaf_probability(&self, i: usize) -> f64 {
        self.cdf[i + 1] - self.cdf[i]
    }
}

/// An importance function at one point: built there, or its material's view-binned table's
/// bin read in the point's frame ([`table`]).
pub enum Importance<'a> {
    Point(ImportanceFunction),
    Binned(table::Binned<'a>),
}

impl<'a> Importance<'a> {
    /// From `table` where it applies at `sp` (unit directions), else built at `sp` with
    /// `settings`; and the bound calls made now (a point build's, or a bin's first build).
    pub fn at(material: &Material, table: Option<&'a table::ViewTable>, sp: &ShadingPoint, settings: &BuildSettings) -> (Importance<'a>, u32) {
        if let Some((binned, made)) = table.and_then(|t| t.at(material, sp)) {
            return (Importance::Binned(binned), made);
        }
        let f = ImportanceFunction::build(material, sp, settings);
        let made = f.evaluations();
        (Importance::Point(f), made)
    }

    /// See [`ImportanceFunction::sample_leaf`]; the direction is a world one.
    pub fn sample_leaf(&self, u: [f32; 2]) -> ImportanceSample {
        match self {
            Importance::Point(f) => f.sample_leaf(u),
            Importance::Binned(b) => b.sample_leaf(u),
        }
    }

    pub fn sample(&self, u: [f32; 2]) -> (Vec3, f32) {
        let s = self.sample_leaf(u);
        (s.dir, s.pdf)
    }

    /// The pdf in solid angle of the world direction `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        match self {
            Importance::Point(f) => f.pdf(dir),
            Importance::Binned(b) => b.pdf(dir),
        }
    }

    fn function(&self) -> &ImportanceFunction {
        match self {
            Importance::Point(f) => f,
            Importance::Binned(b) => b.function,
        }
    }

    /// `Z` (for a table's bin, up to the rounding the [`table`] docs describe).
    pub fn z(&self) -> f64 {
        self.function().z()
    }

    pub fn is_bounded(&self) -> bool {
        self.function().is_bounded()
    }
}

fn node(cell: Cell, depth: u32) -> Node {
    Node { cell, depth, value: 0.0, solid_angle: cell.solid_angle(), children: 0, leaf: 0 }
}

/// Splits node `i` into four (unbounded) children; returns their indices.
fn split(nodes: &mut Vec<Node>, i: u32) -> [u32; 4] {
    let first = nodes.len() as u32;
    let parent = nodes[i as usize];
    nodes.extend(parent.cell.split().map(|c| node(c, parent.depth + 1)));
    nodes[i as usize].children = first;
    nodes[i as usize].value = 0.0;
    [first, first + 1, first + 2, first + 3]
}

fn push(heap: &mut BinaryHeap<Key>, nodes: &[Node], i: u32, max_depth: u32) {
    let n = &nodes[i as usize];
    if n.depth < max_depth {
        let key = if n.value.is_finite() { n.value as f64 * n.solid_angle } else { f64::INFINITY };
        heap.push(Key(key, i));
    }
}

/// The leaf tables, Z, and the sampling values (see the module docs for unbounded leaves
/// and the all-zero case).
fn finish(mut nodes: Vec<Node>, evaluations: u32) -> ImportanceFunction {
    let leaves: Vec<u32> = (0..nodes.len() as u32).filter(|&i| nodes[i as usize].children == 0).collect();
    for (k, &i) in leaves.iter().enumerate() {
        nodes[i as usize].leaf = k as u32;
    }
    let leaf_nodes: Vec<&Node> = leaves.iter().map(|&i| &nodes[i as usize]).collect();
    let unbounded = leaf_nodes.iter().filter(|n| !n.value.is_finite()).count() as u32;
    let z: f64 = leaf_nodes.iter().map(|n| if n.value.is_finite() { n.value as f64 * n.solid_angle } else { f64::INFINITY }).sum();
    let largest = leaf_nodes.iter().map(|n| n.value).filter(|v| v.is_finite()).fold(0.0f32, f32::max);
    let substitute = if largest > 0.0 { largest as f64 } else { 1.0 };
    let mut values: Vec<f64> = leaf_nodes.iter().map(|n| if n.value.is_finite() { n.value as f64 } else { substitute }).collect();
    let mut total: f64 = values.iter().zip(&leaf_nodes).map(|(v, n)| v * n.solid_angle).sum();
    if total <= 0.0 {
        values.iter_mut().for_each(|v| *v = 1.0);
        total = leaf_nodes.iter().map(|n| n.solid_angle).sum();
    }
    let mut cdf = Vec::with_capacity(values.len() + 1);
    let mut sum = 0.0;
    cdf.push(0.0);
    for (v, n) in values.iter().zip(&leaf_nodes) {
        sum += v * n.solid_angle;
        cdf.push(sum / total);
    }
    *cdf.last_mut().unwrap() = 1.0;
    let density = values.iter().map(|v| v / total).collect();
    ImportanceFunction { nodes, leaves, cdf, density, z, evaluations, unbounded }
}

