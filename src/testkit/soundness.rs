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
            let x = rng.range(i.lo, i.hi);
            x.clamp(i.lo, i.hi)
        }
    }
}

/// A point inside the boxes: the `k`-th of a sequence that starts at corners, then goes random.
pub fn sample_inside(rng: &mut Rng, b: &BoxInputs, k: usize) -> PointInputs {
    let corner = |rng: &mut Rng, bit: usize| if k < 16 { Some((k >> (bit % 4)) & 1 == 1) } else { rng.next_u64().is_multiple_of(8).then(|| rng.next_u64() & 1 == 1) };
    let vec = |rng: &mut Rng, v: [Interval; 3], base: usize| [0, 1, 2].map(|j| {
        let c = corner(rng, base + j);
        pick(rng, v[j], c)
    });
    let p = vec(rng, b.p, 0);
    let n = vec(rng, b.n, 1);
    let ng = vec(rng, b.ng, 2);
    let i = vec(rng, b.i, 3);
    let l = vec(rng, b.l, 0);
    let dpdu = vec(rng, b.dpdu, 1);
    let cs = corner(rng, 2);
    let s = pick(rng, b.s, cs);
    let ct = corner(rng, 3);
    let t = pick(rng, b.t, ct);
    PointInputs { p, n, ng, i, l, dpdu, s, t }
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

/// Evaluates the bound over `boxes` and `samples` points inside; returns the report or the first
/// violation (a NaN bound counts as one).
pub fn check_box(shader: &Shader, variant: Variant, boxes: &BoxInputs, params: &[[f32; 3]], samples: usize, rng: &mut Rng) -> Result<BoxReport, Box<Violation>> {
    let lifting = shader.lifting(variant);
    let bounds = interp::eval_bounds(&shader.program, lifting, boxes, params, &shader.textures);
    let (lo, hi) = bounds.unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    let mut report = BoxReport { lo, hi, sampled_min: [f32::INFINITY; 3], sampled_max: [f32::NEG_INFINITY; 3] };
    for k in 0..samples {
        let point = sample_inside(rng, boxes, k);
        let value = interp::eval_point(&shader.program, &point, params, &shader.textures);
        let bad = (0..3).any(|c| lo[c].is_nan() || hi[c].is_nan() || (!value[c].is_nan() && (value[c] < lo[c] || value[c] > hi[c])));
        if bad {
            return Err(Box::new(Violation { variant, boxes: *boxes, point, value, lo, hi }));
        }
        for (c, &v) in value.iter().enumerate() {
            if !v.is_nan() {
                report.sampled_min[c] = report.sampled_min[c].min(v);
                report.sampled_max[c] = report.sampled_max[c].max(v);
            }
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
