//! View-binned importance functions: built once per bin of view angles and material, shared
//! by every shading point of the material (photon scattering, eye and gather paths, path
//! vertices), instead of one build per point.
//!
//! **Why it holds.** A shader that reads only `N`, `I` and `L`, through operations that
//! commute with rotations (`ir::invariance`), has `s1(R N, R I, R L) = s1(N, I, L)`. In the
//! frame of a point (`z` the normal, `x` the view's part across it) the normal is `+z` and the
//! view `V = -I` is `(sin θ, 0, cos θ)`: s1 depends on `θ` alone. A bin `[θ0, θ1]` (of
//! [`BINS`] over `[0, π]`) gets one importance function, built by s3 for unit inputs over the
//! box of the bin's views (the box of `(sin θ, 0, cos θ)` for `θ` in the bin, rounded
//! outward), the normal `+z` exactly, and each cell's light directions: its value bounds s1
//! in that frame for every view of the bin and every unit direction of the cell (s3's
//! soundness, over the boxes' unit members). A point samples `L` in its frame and rotates it
//! to the world; the density is the same (rotations keep solid angle).
//!
//! **What is approximate.** The world s1 equals the frame's in exact arithmetic; in binary32
//! they differ by the rounding of the frame change, a few ulps times the shader's conditioning
//! (near a sharp GGX peak the distribution's relative slope is about `4 / α²`). So a weight
//! `s1 / pdf` may pass `Z` by that much (tests/importance_table.rs measures it), and a cell
//! bounded by 0 in the frame (s1 exactly 0: below the horizon) may hold a direction of the
//! world where s1 is a rounding above 0, which such a sample then misses. Neither moves an
//! estimate by more than rounding. The point-built function ([`super::ImportanceFunction::build`])
//! has no such caveat; callers that need a strict bound keep it.
//!
//! **When a table is used.** Only for shaders that pass the analysis, at points whose
//! directions are unit, and only if a probe finds the bins about as tight as point builds
//! ([`ViewTable::for_material`]): where a value built from the view (Phong's mirror direction
//! `reflect(I, N)`) loses its correlation with `L` over a box of views, a bin's bound is far
//! looser than a point's (Phong 800: 35x at 256 bins over `[0, π/2]`), and points keep
//! their own builds.
//!
//! **Determinism.** A bin is built on first use (`OnceLock`), from the bin alone, so its
//! function is the same whichever thread or point asks first; the number of calls a bin's
//! build made is counted once, by the caller that built it.

use std::sync::OnceLock;

use glam::Vec3;
use shadecut_runtime::{Box3, Interval};

use super::{BuildSettings, ImportanceFunction, ImportanceSample};
use crate::abi::BoxInputs;
use crate::render::material::{Material, ShadingPoint};

/// Bins of the view angle over `[0, π]` (512 over the front hemisphere of views: 0.18°
/// each; docs/PERFORMANCE.md has the tightness against the count).
pub const BINS: usize = 1024;

/// Views of the probe that decides whether a material gets a table, in degrees.
const PROBE_VIEWS: [f64; 4] = [1.0, 35.0, 60.0, 80.0];
/// A bin's `Z` may be at most this many times a point build's at the probe views.
pub const MAX_LOOSENESS: f64 = 1.5;

/// A material's view-binned importance functions (see the module docs).
#[derive(Debug)]
pub struct ViewTable {
    settings: BuildSettings,
    bins: Vec<OnceLock<ImportanceFunction>>,
}

/// The frame of a point: rows `x`, `y`, `z` (world to frame), and the bin of its view.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    x: Vec3,
    y: Vec3,
    z: Vec3,
    bin: usize,
}

/// The bin of the view angle `theta` (radians, in `[0, π]`).
fn bin_of(theta: f64) -> usize {
    ((theta / std::f64::consts::PI * BINS as f64) as usize).min(BINS - 1)
}

impl Frame {
    /// The frame of `sp`: `z` its shading normal, `x` the part of its view `-I` across the
    /// normal (any direction across it when the view is along the normal); `None` for a
    /// point whose directions are not unit, or a degenerate one.
    pub fn at(sp: &ShadingPoint) -> Option<Frame> {
        if !sp.has_unit_directions() {
            return None;
        }
        let z = sp.n;
        let v = -Vec3::from_array(sp.inputs.i);
        let across = v - v.dot(z) * z;
        let x = if across.length_squared() > 1e-12 { across.normalize() } else { z.any_orthonormal_vector() };
        let y = z.cross(x);
        let theta = (v.dot(x).max(0.0) as f64).atan2(v.dot(z) as f64);
        if !theta.is_finite() {
            return None;
        }
        Some(Frame { x, y, z, bin: bin_of(theta) })
    }

    pub fn to_frame(&self, w: Vec3) -> Vec3 {
        Vec3::new(self.x.dot(w), self.y.dot(w), self.z.dot(w))
    }

    pub fn to_world(&self, f: Vec3) -> Vec3 {
        f.x * self.x + f.y * self.y + f.z * self.z
    }

    pub fn bin(&self) -> usize {
        self.bin
    }
}

/// One point's importance function from its material's table: the bin's function, read in
/// the point's frame.
#[derive(Clone, Copy)]
pub struct Binned<'a> {
    pub function: &'a ImportanceFunction,
    pub frame: Frame,
}

impl Binned<'_> {
    /// A world direction drawn from `u`, with its pdf (as [`Binned::pdf`] gives it) and the
    /// bin function's leaf.
    pub fn sample_leaf(&self, u: [f32; 2]) -> ImportanceSample {
        let s = self.function.sample_leaf(u);
        let dir = self.frame.to_world(s.dir);
        ImportanceSample { dir, pdf: self.pdf(dir), leaf: s.leaf }
    }

    /// [`Binned::sample_leaf`]'s direction and pdf.
    pub fn sample(&self, u: [f32; 2]) -> (Vec3, f32) {
        let s = self.sample_leaf(u);
        (s.dir, s.pdf)
    }

    /// The pdf in solid angle of the world direction `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.function.pdf(self.frame.to_frame(dir))
    }
}

impl ViewTable {
    /// A table for `material` built with `settings`, if its shader passes
    /// `ir::invariance`, s3 and s2 for unit inputs compile, and the probe finds the bins
    /// within [`MAX_LOOSENESS`] of point builds by s2 for unit inputs (the probe's bins stay
    /// built). Needs
    /// `Material::prepare(Variant::S2)` (the probe's point builds).
    pub fn for_material(material: &Material, settings: &BuildSettings) -> Option<ViewTable> {
        // The point builds to compare with are the tightest there are: by s2 for unit inputs
        // (by s2 alone, Phong 800's are 1e7 times looser, and any bin would look tight).
        if !material.is_rotation_invariant() || material.prepare_s3_unit().is_err() || material.prepare_s2_unit().is_err() {
            return None;
        }
        let table = ViewTable { settings: *settings, bins: (0..BINS).map(|_| OnceLock::new()).collect() };
        for deg in PROBE_VIEWS {
            let theta = deg.to_radians();
            let bin = bin_of(theta);
            let sp = ShadingPoint::probe(theta as f32, 0.0, 0.0);
            let point = ImportanceFunction::build(material, &sp, settings);
            let (binned, _) = table.bin(material, bin);
            let looser = binned.z() / point.z();
            if !(looser <= MAX_LOOSENESS) {
                return None;
            }
        }
        Some(table)
    }

    /// The importance function at `sp` from the table, and the bound calls its bin's build
    /// made now (0 once built); `None` where the table does not apply (not unit directions).
    pub fn at<'a>(&'a self, material: &Material, sp: &ShadingPoint) -> Option<(Binned<'a>, u32)> {
        let frame = Frame::at(sp)?;
        let (function, evaluations) = self.bin(material, frame.bin);
        Some((Binned { function, frame }, evaluations))
    }

    /// Bin `b`'s function, built now if it was not, and the calls that build made.
    fn bin(&self, material: &Material, b: usize) -> (&ImportanceFunction, u32) {
        let mut made = 0;
        let f = self.bins[b].get_or_init(|| {
            let views = view_box(b);
            let f = ImportanceFunction::build_with(&self.settings, |l| material.bound_s3_unit(&views, l));
            made = f.evaluations();
            f
        });
        (f, made)
    }

    /// The most bytes the table holds once every bin is built.
    pub fn max_bytes(&self) -> u64 {
        BINS as u64 * ImportanceFunction::max_bytes(&self.settings)
    }

    /// How many bins are built.
    pub fn built(&self) -> usize {
        self.bins.iter().filter(|b| b.get().is_some()).count()
    }
}

/// The s3 inputs of bin `b`: the normal `+z` (and `Ng` with it), `I` over [`views`] of the
/// bin's angles; the light box is set per cell. The inputs the shader does not read (the
/// analysis refused any other) are points.
fn view_box(b: usize) -> BoxInputs {
    let step = std::f64::consts::PI / BINS as f64;
    let point = |v: [f32; 3]| v.map(Interval::point);
    let i = views(b as f64 * step, (b + 1) as f64 * step);
    BoxInputs { p: point([0.0; 3]), n: point([0.0, 0.0, 1.0]), ng: point([0.0, 0.0, 1.0]), i, l: point([0.0, 0.0, 1.0]), dpdu: point([1.0, 0.0, 0.0]), s: Interval::point(0.0), t: Interval::point(0.0) }
}

/// The box of `I = -V` for the views `V = (sin θ, 0, cos θ)`, `θ` in `[t0, t1]` within
/// `[0, π]`, rounded outward.
pub fn views(t0: f64, t1: f64) -> Box3 {
    let (s0, s1) = (t0.sin(), t1.sin());
    let mut sin = (s0.min(s1), s0.max(s1));
    if t0 < std::f64::consts::FRAC_PI_2 && std::f64::consts::FRAC_PI_2 < t1 {
        sin.1 = 1.0;
    }
    let cos = (t1.cos(), t0.cos());
    // -V, outward: the negation of [lo, hi] is [-hi, -lo].
    [Interval::new(-up(sin.1), -down(sin.0)), Interval::point(0.0), Interval::new(-up(cos.1), -down(cos.0))]
}

fn down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

fn up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { f.next_up() } else { f }
}

/// The view-binned tables of a scene's materials (indexed as its materials; `None`: points
/// of that material build their own).
#[derive(Debug, Default)]
pub struct ViewTables {
    tables: Vec<Option<ViewTable>>,
}

impl ViewTables {
    /// A table for each material `m` that `settings(m)` gives settings for and
    /// [`ViewTable::for_material`] accepts.
    pub fn for_materials(materials: &[Material], settings: impl Fn(usize) -> Option<BuildSettings>) -> ViewTables {
        ViewTables { tables: materials.iter().enumerate().map(|(m, material)| settings(m).and_then(|s| ViewTable::for_material(material, &s))).collect() }
    }

    /// None at all (every point builds its own).
    pub fn none() -> ViewTables {
        ViewTables::default()
    }

    /// The most bytes the tables hold once every bin is built.
    pub fn max_bytes(&self) -> u64 {
        self.tables.iter().flatten().map(ViewTable::max_bytes).sum()
    }

    pub fn get(&self, material: usize) -> Option<&ViewTable> {
        self.tables.get(material).and_then(Option::as_ref)
    }

    /// The materials with a table, and how many bins each has built so far.
    pub fn summary(&self, materials: &[Material]) -> Vec<(String, usize)> {
        self.tables.iter().zip(materials).filter_map(|(t, m)| t.as_ref().map(|t| (m.name.clone(), t.built()))).collect()
    }
}
