//! What a shader costs: nanoseconds per evaluation of each compiled variant on a fixed set of
//! seeded inputs, for `shadecut check --bench` (users see what their shader costs; tools read
//! the JSON). `cargo bench --bench jit` stays the statistical view, beside hand-written Rust.
//!
//! The inputs are those of a shading point on a lit surface: a unit normal, a view direction
//! arriving at the surface from its front and a light direction above it (below the horizon
//! most shaders return 0 at once, which would flatter them); s2 bounds over light boxes
//! [`S2_HALF_WIDTH`] wide about the light direction, s3 over boxes of every input.

use std::hint::black_box;
use std::time::{Duration, Instant};

use shadecut_runtime::Interval;

use super::{JitError, JitShader};
use crate::abi::{BoxInputs, PointInputs, Variant};

/// The seed of `check --bench`'s inputs: the same set on every run and machine.
pub const BENCH_SEED: u64 = 2009;

/// Inputs per set: enough that the loop over them is not one input's cache-hot path.
pub const INPUTS: usize = 256;
/// Half the side of s2's light-direction boxes (and of s3's).
pub const S2_HALF_WIDTH: f32 = 0.1;
/// Half the side of s3's boxes of position, normal, view and texture coordinates.
pub const S3_HALF_WIDTH: f32 = 0.05;

/// The fixed inputs: points for s1, boxes for s2 and s3, from one seed.
#[derive(Clone, Debug)]
pub struct BenchInputs {
    pub points: Vec<PointInputs>,
    pub s2: Vec<BoxInputs>,
    pub s3: Vec<BoxInputs>,
}

/// SplitMix64: a small seeded generator, so the set is the same on every machine.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A unit direction, uniform over the sphere.
    fn direction(&mut self) -> [f32; 3] {
        let z = 1.0 - 2.0 * self.unit();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * self.unit();
        [r * phi.cos(), r * phi.sin(), z]
    }
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `v` flipped, if need be, to the side of `n` that `towards` says (+1 or -1).
fn to_side(v: [f32; 3], n: [f32; 3], towards: f32) -> [f32; 3] {
    if dot(v, n) * towards < 0.0 { v.map(|c| -c) } else { v }
}

fn around(c: f32, h: f32) -> Interval {
    Interval::new(c - h, c + h)
}

impl BenchInputs {
    pub fn new(seed: u64) -> BenchInputs {
        let mut rng = SplitMix(seed);
        let mut points = Vec::with_capacity(INPUTS);
        for _ in 0..INPUTS {
            let n = rng.direction();
            let p = [0; 3].map(|_| 4.0 * rng.unit() - 2.0);
            points.push(PointInputs { p, n, ng: n, i: to_side(rng.direction(), n, -1.0), l: to_side(rng.direction(), n, 1.0), dpdu: rng.direction(), s: rng.unit(), t: rng.unit() });
        }
        let boxes = |x: &PointInputs, all: bool| {
            let mut b = BoxInputs::from_point(x);
            b.l = x.l.map(|c| around(c, S2_HALF_WIDTH));
            if all {
                let h = S3_HALF_WIDTH;
                b.p = x.p.map(|c| around(c, h));
                b.n = x.n.map(|c| around(c, h));
                b.ng = b.n;
                b.i = x.i.map(|c| around(c, h));
                b.dpdu = x.dpdu.map(|c| around(c, h));
                b.s = around(x.s, h);
                b.t = around(x.t, h);
            }
            b
        };
        BenchInputs { s2: points.iter().map(|x| boxes(x, false)).collect(), s3: points.iter().map(|x| boxes(x, true)).collect(), points }
    }
}

/// One variant's cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VariantCost {
    /// `s1`, `s2`, `s3`, or `s2-unit`: s2 for unit inputs (`JitShader::bound_s2_unit`, what
    /// lightcuts' shading points, mdlc's gather leaves and the importance functions call).
    pub variant: &'static str,
    /// The JIT's compile time of the variant.
    pub compile_ms: f64,
    /// Nanoseconds per evaluation: the median of [`ROUNDS`] rounds over every input.
    pub eval_ns: f64,
    /// Of one pass over the inputs, the evaluations that left the inline interval code for
    /// the all-calls code (see `IntervalCode::Inline`).
    pub fallbacks: u64,
}

/// Timed rounds per variant; each runs over the inputs until at least [`ROUND_TIME`] passed.
pub const ROUNDS: usize = 5;
pub const ROUND_TIME: Duration = Duration::from_millis(40);

/// Nanoseconds per evaluation of `pass` (over every input): the median of [`ROUNDS`] rounds.
fn time_passes(pass: impl Fn()) -> f64 {
    let mut rounds: Vec<f64> = (0..ROUNDS)
        .map(|_| {
            let start = Instant::now();
            let mut evals = 0usize;
            while start.elapsed() < ROUND_TIME {
                pass();
                evals += INPUTS;
            }
            start.elapsed().as_secs_f64() * 1e9 / evals as f64
        })
        .collect();
    rounds.sort_by(f64::total_cmp);
    rounds[ROUNDS / 2]
}

/// Compiles (if need be) and times every variant of `jit` on `inputs` with `params`, then s2
/// for unit inputs on s2's inputs (the bench's directions are unit vectors).
pub fn measure(jit: &JitShader, inputs: &BenchInputs, params: &[[f32; 3]]) -> Result<Vec<VariantCost>, JitError> {
    let mut costs = Vec::new();
    for variant in Variant::ALL {
        jit.prepare(variant)?;
        let compile_ms = jit.stats(variant).map_or(0.0, |s| s.compile_time.as_secs_f64() * 1e3);
        let pass = || match variant {
            Variant::S1 => {
                for x in &inputs.points {
                    black_box(jit.eval(black_box(x), params));
                }
            }
            Variant::S2 => {
                for (x, b) in inputs.points.iter().zip(&inputs.s2) {
                    black_box(jit.bound_s2_prepared(black_box(x), black_box(&b.l), params));
                }
            }
            Variant::S3 => {
                for b in &inputs.s3 {
                    black_box(jit.bound_s3_prepared(black_box(b), params));
                }
            }
        };
        let before = jit.fallbacks(variant);
        pass();
        let fallbacks = jit.fallbacks(variant) - before;
        costs.push(VariantCost { variant: variant.name(), compile_ms, eval_ns: time_passes(pass), fallbacks });
    }
    jit.prepare_s2_unit()?;
    let pass = || {
        for (x, b) in inputs.points.iter().zip(&inputs.s2) {
            black_box(jit.bound_s2_unit_prepared(black_box(x), black_box(&b.l), params));
        }
    };
    let before = jit.s2_unit_stats().map_or(0, |s| s.1);
    pass();
    let (compile, after) = jit.s2_unit_stats().unwrap_or_default();
    costs.push(VariantCost { variant: "s2-unit", compile_ms: compile.as_secs_f64() * 1e3, eval_ns: time_passes(pass), fallbacks: after - before });
    Ok(costs)
}
