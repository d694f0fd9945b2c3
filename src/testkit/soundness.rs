//! Checking bounds against point values: random input boxes, points sampled inside them
//! (corners included), and the containment test `lo <= s1(x) <= hi`. Shared by the test suite,
//! the tightness report and the fuzz targets, so all of them check the same thing.
//!
//! The oracle here is the point shader itself, evaluated by the interpreter in binary32: the
//! contract is that the bound contains every non-NaN value s1 returns inside the box.

use shadecut_runtime::Interval;

use crate::compile::Shader;
use crate::abi::{BoxInputs, PointInputs, Variant};
use crate::interp;

/// A small deterministic generator (SplitMix64): tests must not depend on a crate's stream.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    pub fn direction(&mut self) -> [f32; 3] {
        loop {
            let v = [self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0)];
            let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if len2 > 1e-4 && len2 <= 1.0 {
                let len = len2.sqrt();
                return v.map(|c| c / len);
            }
        }
    }

    /// A box size spanning several orders of magnitude: tiny boxes test tightness near points,
    /// large ones test the far-from-linear regime.
    pub fn half_width(&mut self) -> f32 {
        10f32.powf(self.range(-4.0, 0.0))
    }
}

/// A plausible shading point: N facing the viewer, L anywhere.
pub fn random_point(rng: &mut Rng) -> PointInputs {
    let n = rng.direction();
    let mut i = rng.direction();
    if i[0] * n[0] + i[1] * n[1] + i[2] * n[2] > 0.0 {
        i = i.map(|c| -c);
    }
    PointInputs { p: [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)], n, ng: n, i, l: rng.direction(), dpdu: rng.direction(), s: rng.unit(), t: rng.unit() }
}

fn around(c: f32, h: f32) -> Interval {
    let (lo, hi) = (c - h, c + h);
    Interval::new(lo.min(hi), lo.max(hi))
}

fn box_around(v: [f32; 3], h: f32) -> [Interval; 3] {
    v.map(|c| around(c, h))
}

/// Boxes for `variant` around a random point: in s2 only L is a box.
pub fn random_boxes(rng: &mut Rng, variant: Variant) -> BoxInputs {
    let x = random_point(rng);
    let mut b = BoxInputs::from_point(&x);
    b.l = box_around(x.l, rng.half_width());
    if variant == Variant::S3 {
        b.p = box_around(x.p, rng.half_width());
        b.n = box_around(x.n, rng.half_width() * 0.5);
        b.ng = b.n;
        b.i = box_around(x.i, rng.half_width() * 0.5);
        b.dpdu = box_around(x.dpdu, rng.half_width() * 0.5);
        b.s = around(x.s, rng.half_width());
        b.t = around(x.t, rng.half_width());
    }
    b
}

fn pick(rng: &mut Rng, i: Interval, corner: Option<bool>) -> f32 {
    match corner {
        Some(false) => i.lo,
        Some(true) => i.hi,
        None => {
            // Weighted, not `lo + (hi - lo) u`: `hi - lo` may overflow. `[-inf, inf]` gives NaN:
            // then a finite value inside.
            let u = rng.unit();
            let x = i.lo * (1.0 - u) + i.hi * u;
            let x = if !x.is_nan() { x } else if i.has_zero() { 0.0 } else if i.lo.is_finite() { i.lo } else { i.hi };
            x.clamp(i.lo, i.hi)
        }
    }
}

/// A point inside the boxes: the `k`-th of a sequence that starts with the two extreme
/// corners, then corners with an independent lo/hi choice per dimension (`k < 16`), then random
/// points with one dimension in eight at a corner.
pub fn sample_inside(rng: &mut Rng, b: &BoxInputs, k: usize) -> PointInputs {
    let choose = |rng: &mut Rng, i: Interval| {
        let corner = match k {
            0 => Some(false),
            1 => Some(true),
            2..16 => Some(rng.next_u64() & 1 == 1),
            _ => rng.next_u64().is_multiple_of(8).then(|| rng.next_u64() & 1 == 1),
        };
        pick(rng, i, corner)
    };
    map_dims(b, |i| choose(rng, i))
}

/// The 20 scalar inputs of a box set, in a fixed order (P, N, Ng, I, L, dPdu, S, T).
pub fn dims(b: &BoxInputs) -> [Interval; 20] {
    let mut out = [Interval::ZERO; 20];
    for (v, bx) in [b.p, b.n, b.ng, b.i, b.l, b.dpdu].iter().enumerate() {
        out[3 * v..3 * v + 3].copy_from_slice(bx);
    }
    out[18] = b.s;
    out[19] = b.t;
    out
}

/// The boxes with the scalar inputs `d`, in the order of [`dims`].
pub fn from_dims(d: [Interval; 20]) -> BoxInputs {
    let vec = |k: usize| [d[k], d[k + 1], d[k + 2]];
    BoxInputs { p: vec(0), n: vec(3), ng: vec(6), i: vec(9), l: vec(12), dpdu: vec(15), s: d[18], t: d[19] }
}

/// The point with the scalar inputs `v`, in the order of [`dims`].
pub fn point_from_dims(v: [f32; 20]) -> PointInputs {
    let vec = |k: usize| [v[k], v[k + 1], v[k + 2]];
    PointInputs { p: vec(0), n: vec(3), ng: vec(6), i: vec(9), l: vec(12), dpdu: vec(15), s: v[18], t: v[19] }
}

/// A point built by choosing one value per scalar input, in the order of [`dims`].
pub fn map_dims(b: &BoxInputs, mut f: impl FnMut(Interval) -> f32) -> PointInputs {
    point_from_dims(dims(b).map(&mut f))
}

/// Does `variant` lift the scalar input `k` (in the order of [`dims`])? s2 lifts L only.
fn lifts(variant: Variant, k: usize) -> bool {
    variant == Variant::S3 || (variant == Variant::S2 && (12..15).contains(&k))
}

/// Values that break careless enclosures: signed zeros, the smallest subnormal and others,
/// the smallest normal, tiny and huge magnitudes (squares that underflow or overflow), the
/// largest finite value and infinity, next to ordinary ones.
pub const HARD_MAGNITUDES: [f32; 22] = [
    0.0, 1e-45, 1e-40, 5.877472e-39, f32::MIN_POSITIVE, 1e-30, 1e-20, 1e-10, 1e-5, 1e-3, 0.1, 0.5, 0.99999994, 1.0, 1.0000001, 2.0, 1e3, 1e10, 1e19, 1e30, f32::MAX, f32::INFINITY,
];

/// One hard value: a magnitude from [`HARD_MAGNITUDES`] or a log-uniform one over the whole
/// f32 range (subnormal to near overflow), with a random sign (so `-0` too).
pub fn hard_value(rng: &mut Rng) -> f32 {
    let m = if rng.next_u64().is_multiple_of(3) { 10f32.powf(rng.range(-45.0, 38.5)) } else { HARD_MAGNITUDES[(rng.next_u64() % HARD_MAGNITUDES.len() as u64) as usize] };
    if rng.next_u64() & 1 == 1 { -m } else { m }
}

/// One hard interval: a hard point, the hull of two hard values (so spans across zero, from
/// subnormal to huge, up to infinity), `[-0, +0]`, a one-ulp box, or an ordinary small box.
pub fn hard_interval(rng: &mut Rng, ordinary: f32) -> Interval {
    match rng.next_u64() % 6 {
        0 => Interval::point(hard_value(rng)),
        1 | 2 => {
            let (a, b) = (hard_value(rng), hard_value(rng));
            Interval::new(a.min(b), a.max(b))
        }
        3 => Interval::new(-0.0, 0.0),
        4 => Interval::new(ordinary, ordinary.next_up()),
        _ => around(ordinary, rng.half_width()),
    }
}

/// Boxes of hard inputs for `variant`: each scalar input independently ordinary (a box around
/// a shading point's value, as in [`random_boxes`]) or hard ([`hard_interval`]), so vectors are
/// in general not unit, and N, I and L need not face any particular way. Inputs a variant does
/// not lift are points (hard or ordinary values).
pub fn hard_boxes(rng: &mut Rng, variant: Variant) -> BoxInputs {
    let ordinary = random_boxes(rng, variant);
    let hard_share = rng.range(0.1, 0.9);
    let mut ds = dims(&ordinary);
    for (k, d) in ds.iter_mut().enumerate() {
        if rng.unit() < hard_share {
            let h = hard_interval(rng, d.lo);
            *d = if lifts(variant, k) { h } else { Interval::point(pick(rng, h, None)) };
        }
    }
    let mut b = from_dims(ds);
    if rng.unit() < 0.3 {
        coincide(rng, &mut b, variant);
    }
    b
}

/// Makes two inputs coincide where the library's shaders have their singular or peak
/// configurations: a tangent along the normal (a degenerate Gram-Schmidt frame), the light
/// at the mirror direction (lobe peaks, `pow(1, n)`), along the normal or the view ray,
/// normal incidence. The copied box is the original one (negated where needed), so in s3
/// both inputs range over the same box.
fn coincide(rng: &mut Rng, b: &mut BoxInputs, variant: Variant) {
    let neg = |v: [Interval; 3]| v.map(|i| Interval::new(-i.hi, -i.lo));
    let mirror = {
        let (i, n) = (b.i.map(|c| c.lo), b.n.map(|c| c.lo));
        let d = i[0] * n[0] + i[1] * n[1] + i[2] * n[2];
        [0, 1, 2].map(|k| Interval::point(i[k] - 2.0 * d * n[k]))
    };
    match rng.next_u64() % 6 {
        0 => b.dpdu = b.n,
        1 => b.dpdu = neg(b.n),
        2 => b.l = mirror,
        3 => b.l = b.n,
        4 => b.l = neg(b.i),
        _ => b.i = neg(b.n),
    }
    if variant != Variant::S3 {
        // Only L is a box in s2: the others must stay points.
        let point = |v: [Interval; 3]| v.map(|i| Interval::point(i.lo));
        (b.dpdu, b.i) = (point(b.dpdu), point(b.i));
    }
}

/// A value of `i` chosen for a hard point: a bound, a zero of either sign when the interval
/// holds 0 (it then stands for both), the neighbour of a bound, a hard value inside, or a
/// uniform one.
fn pick_hard(rng: &mut Rng, i: Interval) -> f32 {
    match rng.next_u64() % 8 {
        0 => i.lo,
        1 => i.hi,
        2 if i.has_zero() => if rng.next_u64() & 1 == 1 { 0.0 } else { -0.0 },
        3 => i.lo.next_up().min(i.hi),
        4 => i.hi.next_down().max(i.lo),
        5 => {
            let h = hard_value(rng);
            if i.contains(h) { h } else { pick(rng, i, None) }
        }
        _ => pick(rng, i, None),
    }
}

/// Points inside `b` for `variant`: every corner when at most `max_enumerated` dimensions
/// have two ends (a non-degenerate interval, or one holding 0, whose ends are then -0 and
/// +0), each dimension chosen independently; otherwise the two extreme corners and
/// `2^max_enumerated - 2` seeded corners with independent per-dimension choices. Then
/// `extra` points mixing bounds, zeros, neighbours of bounds and interior values per
/// dimension. Dimensions the variant does not lift stay at their (point) value.
pub fn hard_points(rng: &mut Rng, b: &BoxInputs, variant: Variant, max_enumerated: u32, extra: usize) -> Vec<PointInputs> {
    let ds = dims(b);
    let two_ended: Vec<usize> = (0..20).filter(|&k| lifts(variant, k) && (ds[k].lo != ds[k].hi || ds[k].has_zero())).collect();
    // The ends of dimension `k`: its bounds, or -0 and +0 for a zero point.
    let end = |k: usize, hi: bool| {
        let i = ds[k];
        if i.lo == i.hi && i.has_zero() { if hi { 0.0 } else { -0.0 } } else if hi { i.hi } else { i.lo }
    };
    // The corner taking the high end in the dimensions whose bit is set in `bits`.
    let corner = |bits: &dyn Fn(usize) -> bool| {
        let mut v = ds.map(|i| i.lo);
        for (j, &k) in two_ended.iter().enumerate() {
            v[k] = end(k, bits(j));
        }
        point_from_dims(v)
    };
    let mut out = Vec::new();
    let d = two_ended.len() as u32;
    if d <= max_enumerated {
        out.extend((0..1u64 << d).map(|m| corner(&|j| (m >> j) & 1 == 1)));
    } else {
        out.push(corner(&|_| false));
        out.push(corner(&|_| true));
        for _ in 2..1u64 << max_enumerated {
            let m = [rng.next_u64(), rng.next_u64()];
            out.push(corner(&|j| (m[j / 64] >> (j % 64)) & 1 == 1));
        }
    }
    for _ in 0..extra {
        let mut v = ds.map(|i| i.lo);
        for k in 0..20 {
            if lifts(variant, k) {
                v[k] = pick_hard(rng, ds[k]);
            }
        }
        out.push(point_from_dims(v));
    }
    out
}

/// One containment failure, with everything needed to reproduce it.
#[derive(Clone, Debug)]
pub struct Violation {
    pub variant: Variant,
    pub boxes: BoxInputs,
    pub point: PointInputs,
    pub value: [f32; 3],
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

/// What one box taught us: the bound, and the range of the values sampled inside it.
#[derive(Clone, Debug)]
pub struct BoxReport {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
    pub sampled_min: [f32; 3],
    pub sampled_max: [f32; 3],
}

impl BoxReport {
    /// A report of the bound `(lo, hi)` with nothing sampled yet.
    pub fn new(lo: [f32; 3], hi: [f32; 3]) -> BoxReport {
        BoxReport { lo, hi, sampled_min: [f32::INFINITY; 3], sampled_max: [f32::NEG_INFINITY; 3] }
    }

    /// Records a point value; `false` if the bound misses it (a NaN bound misses every value,
    /// a NaN value is contained).
    pub fn record(&mut self, value: [f32; 3]) -> bool {
        let (lo, hi) = (self.lo, self.hi);
        if (0..3).any(|c| lo[c].is_nan() || hi[c].is_nan() || (!value[c].is_nan() && (value[c] < lo[c] || value[c] > hi[c]))) {
            return false;
        }
        for (c, &v) in value.iter().enumerate() {
            if !v.is_nan() {
                self.sampled_min[c] = self.sampled_min[c].min(v);
                self.sampled_max[c] = self.sampled_max[c].max(v);
            }
        }
        true
    }
}

/// Evaluates the bound over `boxes` and `samples` points inside; returns the report or the first
/// violation (a NaN bound counts as one).
pub fn check_box(shader: &Shader, variant: Variant, boxes: &BoxInputs, params: &[[f32; 3]], samples: usize, rng: &mut Rng) -> Result<BoxReport, Box<Violation>> {
    let points: Vec<PointInputs> = (0..samples).map(|k| sample_inside(rng, boxes, k)).collect();
    check_points(shader, variant, boxes, params, &points)
}

/// [`check_box`] on given points (which must lie inside `boxes`).
pub fn check_points(shader: &Shader, variant: Variant, boxes: &BoxInputs, params: &[[f32; 3]], points: &[PointInputs]) -> Result<BoxReport, Box<Violation>> {
    let lifting = shader.lifting(variant);
    let bounds = interp::eval_bounds(&shader.program, lifting, boxes, params, &shader.textures);
    let (lo, hi) = bounds.unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    let mut report = BoxReport::new(lo, hi);
    for &point in points {
        let value = interp::eval_point(&shader.program, &point, params, &shader.textures);
        if !report.record(value) {
            return Err(Box::new(Violation { variant, boxes: *boxes, point, value, lo, hi }));
        }
    }
    Ok(report)
}

/// Bound width over sampled range, per channel where the sampled range is not degenerate.
pub fn tightness_ratios(report: &BoxReport) -> Vec<f64> {
    (0..3)
        .filter_map(|c| {
            let range = report.sampled_max[c] as f64 - report.sampled_min[c] as f64;
            let width = report.hi[c] as f64 - report.lo[c] as f64;
            (range > 1e-6 && width.is_finite()).then(|| width / range)
        })
        .collect()
}

pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    Some(values[values.len() / 2])
}
