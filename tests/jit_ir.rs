//! JIT vs interpreter on random SSA programs built directly with `ir::builder` (no parser):
//! every instruction, every operand kind, nested ifs on point and tri conditions, special
//! values (±0, ±inf, NaN). Bitwise equality in s1, s2 and s3.

#![allow(clippy::nonminimal_bool, clippy::field_reassign_with_default)]

use shadecut::compile::Shader;
use shadecut::ir::builder::Builder;
use shadecut::abi::{BoxInputs, PointInputs};
use shadecut::ir::{BinOp, BoolOp, CmpOp, Inst, Input, ParamInfo, Program, TextureRef, Ty, UnOp, Value};
use shadecut::jit::{IntervalCode, JitOptions, JitShader};
use shadecut::abi::Variant;
use shadecut::testkit::diff;
use shadecut::testkit::soundness::{Rng, random_boxes, random_point};
use shadecut_runtime::{Interval, Texture};

const UNOPS: [UnOp; 15] = [
    UnOp::Neg, UnOp::Abs, UnOp::Floor, UnOp::Ceil, UnOp::Sign, UnOp::Sqrt, UnOp::Exp, UnOp::Log, UnOp::Sin, UnOp::Cos, UnOp::Tan, UnOp::Asin, UnOp::Acos, UnOp::Atan,
    UnOp::Sq,
];
const BINOPS: [BinOp; 10] = [BinOp::Add, BinOp::Sub, BinOp::Mul, BinOp::Div, BinOp::Min, BinOp::Max, BinOp::Mod, BinOp::Pow, BinOp::Atan2, BinOp::Step];
const CMPS: [CmpOp; 6] = [CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge, CmpOp::Eq, CmpOp::Ne];
const SPECIAL: [f32; 12] = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 3.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 1e-30, -7.25];

#[derive(Clone, Default)]
struct Pools {
    f: Vec<Value>,
    v: Vec<Value>,
    b: Vec<Value>,
}

struct Gen<'r> {
    rng: &'r mut Rng,
    b: Builder,
}

impl Gen<'_> {
    fn pick(&mut self, pool: &[Value]) -> Value {
        pool[(self.rng.next_u64() % pool.len() as u64) as usize]
    }

    fn below(&mut self, n: u64) -> u64 {
        self.rng.next_u64() % n
    }

    fn push(&mut self, pools: &mut Pools, inst: Inst, ty: Ty) {
        let v = self.b.push(inst, ty);
        match self.b.ty(v) {
            Ty::Float => pools.f.push(v),
            Ty::Vec3 => pools.v.push(v),
            Ty::Bool => pools.b.push(v),
        }
    }

    fn inst(&mut self, pools: &mut Pools) {
        let vec = self.below(3) == 0;
        match self.below(16) {
            0 | 1 => {
                let op = UNOPS[self.below(UNOPS.len() as u64) as usize];
                if vec {
                    let a = self.pick(&pools.v);
                    self.push(pools, Inst::Unary(op, a), Ty::Vec3);
                } else {
                    let a = self.pick(&pools.f);
                    self.push(pools, Inst::Unary(op, a), Ty::Float);
                }
            }
            2..=4 => {
                let op = BINOPS[self.below(BINOPS.len() as u64) as usize];
                if vec {
                    let (a, c) = (self.pick(&pools.v), self.pick(&pools.v));
                    self.push(pools, Inst::Binary(op, a, c), Ty::Vec3);
                } else {
                    let (a, c) = (self.pick(&pools.f), self.pick(&pools.f));
                    self.push(pools, Inst::Binary(op, a, c), Ty::Float);
                }
            }
            5 => {
                if vec {
                    let (a, c, x) = (self.pick(&pools.v), self.pick(&pools.v), self.pick(&pools.v));
                    self.push(pools, Inst::Smoothstep(a, c, x), Ty::Vec3);
                } else {
                    let (a, c, x) = (self.pick(&pools.f), self.pick(&pools.f), self.pick(&pools.f));
                    self.push(pools, Inst::Smoothstep(a, c, x), Ty::Float);
                }
            }
            6 => {
                let a = self.pick(&pools.v);
                match self.below(5) {
                    0 => self.push(pools, Inst::Length(a), Ty::Float),
                    1 => self.push(pools, Inst::Normalize(a), Ty::Vec3),
                    2 => self.push(pools, Inst::Noise(a), Ty::Float),
                    3 => self.push(pools, Inst::VNoise(a), Ty::Vec3),
                    _ => {
                        let f = self.pick(&pools.f);
                        self.push(pools, Inst::Noise(f), Ty::Float)
                    }
                }
            }
            7 => {
                let (s, t) = (self.pick(&pools.f), self.pick(&pools.f));
                self.push(pools, Inst::Texture(0, s, t), Ty::Vec3);
            }
            8 => {
                let (x, y, z) = (self.pick(&pools.f), self.pick(&pools.f), self.pick(&pools.f));
                self.push(pools, Inst::MakeVec(x, y, z), Ty::Vec3);
            }
            9 => {
                let v = self.pick(&pools.v);
                let k = self.below(3) as u8;
                self.push(pools, Inst::Extract(v, k), Ty::Float);
            }
            10 => {
                let f = self.pick(&pools.f);
                self.push(pools, Inst::Splat(f), Ty::Vec3);
            }
            11 | 12 => {
                let op = CMPS[self.below(6) as usize];
                let (a, c) = (self.pick(&pools.f), self.pick(&pools.f));
                self.push(pools, Inst::Cmp(op, a, c), Ty::Bool);
            }
            13 => {
                let (a, c) = (self.pick(&pools.b), self.pick(&pools.b));
                let op = if self.below(2) == 0 { BoolOp::And } else { BoolOp::Or };
                self.push(pools, Inst::BoolOp(op, a, c), Ty::Bool);
            }
            14 => {
                let a = self.pick(&pools.b);
                self.push(pools, Inst::Not(a), Ty::Bool);
            }
            _ => {
                let x = SPECIAL[self.below(SPECIAL.len() as u64) as usize];
                self.push(pools, Inst::Const(x), Ty::Float);
            }
        }
    }

    fn body(&mut self, pools: &mut Pools, n: usize, depth: usize) {
        for _ in 0..n {
            if depth < 4 && self.below(8) == 0 {
                self.branch(pools, depth);
            } else {
                self.inst(pools);
            }
        }
    }

    fn branch(&mut self, pools: &mut Pools, depth: usize) {
        let cond = self.pick(&pools.b);
        let n = 1 + self.below(6) as usize;
        self.b.begin_body();
        let mut then_pools = pools.clone();
        self.body(&mut then_pools, n, depth + 1);
        let then_body = self.b.end_body();
        self.b.begin_body();
        let mut else_pools = pools.clone();
        self.body(&mut else_pools, n, depth + 1);
        let else_body = self.b.end_body();
        let mut merges = Vec::new();
        for _ in 0..1 + self.below(4) {
            let (ty, t, e) = match self.below(3) {
                0 => (Ty::Float, self.pick(&then_pools.f), self.pick(&else_pools.f)),
                1 => (Ty::Vec3, self.pick(&then_pools.v), self.pick(&else_pools.v)),
                _ => (Ty::Bool, self.pick(&then_pools.b), self.pick(&else_pools.b)),
            };
            merges.push((ty, t, e));
        }
        let results = self.b.push_if(cond, then_body, else_body, &merges);
        for (r, (ty, ..)) in results.into_iter().zip(merges) {
            match ty {
                Ty::Float => pools.f.push(r),
                Ty::Vec3 => pools.v.push(r),
                Ty::Bool => pools.b.push(r),
            }
        }
    }
}

fn texture() -> Texture {
    let texels: Vec<[f32; 3]> = (0..16).map(|i| [i as f32 / 16.0, 1.0 - i as f32 / 16.0, (i % 3) as f32 * 0.4]).collect();
    Texture::from_rgb(4, 4, texels).expect("a 4x4 texture")
}

fn random_program(seed: u64) -> Shader {
    let mut rng = Rng::new(seed);
    let mut g = Gen { rng: &mut rng, b: Builder::new() };
    let mut pools = Pools::default();
    for input in Input::ALL {
        let v = g.b.push(Inst::Input(input), input.ty());
        if input.ty() == Ty::Float { pools.f.push(v) } else { pools.v.push(v) }
    }
    let params = vec![
        ParamInfo { name: "k".into(), ty: Ty::Float, default: [0.25; 3] },
        ParamInfo { name: "c".into(), ty: Ty::Vec3, default: [0.1, 0.6, 0.9] },
    ];
    let pk = g.b.push(Inst::Param(0), Ty::Float);
    pools.f.push(pk);
    let pc = g.b.push(Inst::Param(1), Ty::Vec3);
    pools.v.push(pc);
    let one = g.b.push(Inst::Const(1.0), Ty::Float);
    pools.f.push(one);
    let n_l = g.b.push(Inst::Cmp(CmpOp::Lt, pools.f[0], pk), Ty::Bool);
    pools.b.push(n_l);
    let n = 10 + g.below(40) as usize;
    g.body(&mut pools, n, 0);
    // The result mixes several late values so that most of the program is live.
    let mut acc = *pools.v.last().expect("vectors exist");
    for _ in 0..3 {
        let x = g.pick(&pools.v);
        acc = g.b.push(Inst::Binary(BinOp::Add, acc, x), Ty::Vec3);
    }
    let (values, body) = g.b.finish();
    let program = Program { name: format!("random{seed}"), values, body, result: acc, params, textures: vec![TextureRef { name: "t.png".into(), span: 0..0 }] };
    let program = shadecut::ir::verify::verify(program).expect("generated programs verify");
    Shader::from_program(&format!("random-ir-{seed}"), program, vec![texture()])
}

fn special_points(rng: &mut Rng) -> Vec<PointInputs> {
    let mut points = vec![PointInputs::default()];
    let mut x = PointInputs::default();
    x.l = [-0.0, 0.0, -1.0];
    x.p = [0.0, -0.0, f32::INFINITY];
    points.push(x);
    for _ in 0..4 {
        let mut x = random_point(rng);
        let k = (rng.next_u64() % 3) as usize;
        x.n[k] = -0.0;
        x.l[(k + 1) % 3] = 0.0;
        x.s = -0.0;
        points.push(x);
    }
    points
}

#[test]
fn random_ir_programs_agree_bitwise() {
    let mut failures = Vec::new();
    let (mut tri_ifs, mut finite) = (0, 0);
    for seed in 0..150u64 {
        let shader = random_program(seed);
        tri_ifs += lifted_ifs(&shader, &shader.program.body);
        // Every third seed with all-calls interval code, the others inline (the default).
        let options = JitOptions { interval_code: if seed % 3 == 0 { IntervalCode::Calls } else { IntervalCode::Inline } };
        let jit = match JitShader::with_options(std::sync::Arc::new(shader), options) {
            Ok(j) => j,
            Err(e) => {
                failures.push(format!("seed {seed}: {e}"));
                continue;
            }
        };
        let mut rng = Rng::new(seed ^ 0xabc);
        let params = jit.shader().default_params();
        let mut points = special_points(&mut rng);
        points.extend((0..30).map(|_| random_point(&mut rng)));
        for x in &points {
            finite += jit.eval(x, &params).iter().filter(|c| c.is_finite()).count();
            if let Err(e) = diff::check_point(&jit, x, &params) {
                failures.push(format!("seed {seed}: {e}"));
                break;
            }
        }
        for variant in [Variant::S2, Variant::S3] {
            for k in 0..30 {
                let mut b = random_boxes(&mut rng, variant);
                if k == 0 {
                    b = BoxInputs::from_point(&points[1]);
                    b.l = [Interval::new(-0.5, 0.0), Interval::new(-0.0, 0.0), Interval { lo: -1.0, hi: 1.0, nan: true }];
                }
                if let Err(e) = diff::check_bounds(&jit, variant, &b, &params) {
                    failures.push(format!("seed {seed}: {e}"));
                    break;
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
    // The generator must exercise what matters: undecided branches and finite results.
    assert!(tri_ifs > 50, "only {tri_ifs} ifs on lifted conditions");
    assert!(finite > 1000, "only {finite} finite s1 channels");
}

fn lifted_ifs(shader: &Shader, body: &[shadecut::ir::Stmt]) -> usize {
    body.iter()
        .map(|s| match s {
            shadecut::ir::Stmt::If(i) => {
                usize::from(shader.lifting(Variant::S3).is_lifted(i.cond)) + lifted_ifs(shader, &i.then_body) + lifted_ifs(shader, &i.else_body)
            }
            _ => 0,
        })
        .sum()
}

/// The inlined interval add/sub against the runtime on extreme bounds: overflow, subnormals,
/// infinities (the slow path), signed zeros, NaN flags.
#[test]
fn inline_interval_add_and_sub_match_the_runtime() {
    let mut b = Builder::new();
    let l = b.push(Inst::Input(Input::L), Ty::Vec3);
    let x = b.push(Inst::Extract(l, 0), Ty::Float);
    let y = b.push(Inst::Extract(l, 1), Ty::Float);
    let z = b.push(Inst::Extract(l, 2), Ty::Float);
    let s = b.push(Inst::Binary(BinOp::Add, x, y), Ty::Float);
    let d = b.push(Inst::Binary(BinOp::Sub, x, z), Ty::Float);
    let c = b.push(Inst::Const(f32::MAX), Ty::Float);
    let e = b.push(Inst::Binary(BinOp::Add, y, c), Ty::Float);
    let r = b.push(Inst::MakeVec(s, d, e), Ty::Vec3);
    let (values, body) = b.finish();
    let program = Program { name: "adds".into(), values, body, result: r, params: vec![], textures: vec![] };
    let options = JitOptions::default();
    let jit = JitShader::with_options(std::sync::Arc::new(Shader::from_program("adds", shadecut::ir::verify::verify(program).expect("verifies"), vec![])), options).unwrap();
    let ends = [0.0, -0.0, 1.0, -1.0, 1e-45, -1e-45, 1.1754942e-38, f32::MAX, -f32::MAX, 3.4e38, -3.4e38, f32::INFINITY, f32::NEG_INFINITY, 0.1, 1e8, -1e-8, 16777217.0, 0.3];
    let mut rng = Rng::new(99);
    let mut failures = Vec::new();
    for k in 0..20000 {
        let mut iv = || {
            let (a, b) = if k % 3 == 0 {
                (ends[(rng.next_u64() % ends.len() as u64) as usize], ends[(rng.next_u64() % ends.len() as u64) as usize])
            } else {
                let f = |r: &mut Rng| f32::from_bits(r.next_u64() as u32);
                let (a, b) = (f(&mut rng), f(&mut rng));
                (if a.is_nan() { 0.0 } else { a }, if b.is_nan() { 1.0 } else { b })
            };
            Interval { lo: a.min(b), hi: a.max(b), nan: rng.next_u64() % 5 == 0 }
        };
        let mut boxes = BoxInputs::from_point(&PointInputs::default());
        boxes.l = [iv(), iv(), iv()];
        if let Err(e) = diff::check_bounds(&jit, Variant::S2, &boxes, &[]) {
            failures.push(e);
            if failures.len() > 5 {
                break;
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Extreme intervals for the inlined-op tests: ±0, ±inf, subnormals, huge and degenerate
/// bounds (a third of the time both ends from a list, so equal ends are common), NaN flags.
fn extreme_interval(rng: &mut Rng, k: usize) -> Interval {
    let ends = [0.0, -0.0, 1.0, -1.0, 1e-45, -1e-45, 1.1754942e-38, f32::MAX, -f32::MAX, f32::INFINITY, f32::NEG_INFINITY, 0.1, 2.0, -2.0, 0.3];
    let (a, b) = match k % 3 {
        0 => (ends[(rng.next_u64() % ends.len() as u64) as usize], ends[(rng.next_u64() % ends.len() as u64) as usize]),
        1 => {
            let a = ends[(rng.next_u64() % ends.len() as u64) as usize];
            (a, a)
        }
        _ => {
            let f = |r: &mut Rng| f32::from_bits(r.next_u64() as u32);
            let (a, b) = (f(rng), f(rng));
            (if a.is_nan() { 0.0 } else { a }, if b.is_nan() { 1.0 } else { b })
        }
    };
    Interval { lo: a.min(b), hi: a.max(b), nan: rng.next_u64() % 4 == 0 }
}

/// Runs `program` in s2 and s3 on extreme boxes for `l` against the interpreter.
fn check_extreme(name: &str, program: Program, seed: u64) {
    check_extreme_with(name, program, seed, JitOptions::default(), 6000);
}

/// [`check_extreme`] with JIT options and a number of boxes.
fn check_extreme_with(name: &str, program: Program, seed: u64, options: JitOptions, boxes_count: usize) {
    let jit = JitShader::with_options(std::sync::Arc::new(Shader::from_program(name, shadecut::ir::verify::verify(program).expect("verifies"), vec![])), options).unwrap();
    let mut rng = Rng::new(seed);
    let mut failures = Vec::new();
    for k in 0..boxes_count {
        let mut boxes = BoxInputs::from_point(&PointInputs::default());
        boxes.l = [extreme_interval(&mut rng, k), extreme_interval(&mut rng, k / 3), extreme_interval(&mut rng, k / 9)];
        for variant in [Variant::S2, Variant::S3] {
            if let Err(e) = diff::check_bounds(&jit, variant, &boxes, &[]) {
                failures.push(e);
            }
        }
        if failures.len() > 5 {
            break;
        }
    }
    assert!(failures.is_empty(), "{name}: {}", failures.join("\n"));
}

/// The inlined interval comparisons (tri results, observed through a lifted if whose phi is
/// `z` when true, `-z - 1` when false and their hull when both) against the runtime.
#[test]
fn inline_interval_comparisons_match_the_runtime() {
    for (i, op) in CMPS.into_iter().enumerate() {
        let mut b = Builder::new();
        let l = b.push(Inst::Input(Input::L), Ty::Vec3);
        let x = b.push(Inst::Extract(l, 0), Ty::Float);
        let y = b.push(Inst::Extract(l, 1), Ty::Float);
        let z = b.push(Inst::Extract(l, 2), Ty::Float);
        let c = b.push(Inst::Cmp(op, x, y), Ty::Bool);
        let c2 = b.push(Inst::Cmp(op, y, z), Ty::Bool);
        let one = b.push(Inst::Const(1.0), Ty::Float);
        let nz = b.push(Inst::Unary(UnOp::Neg, z), Ty::Float);
        let w = b.push(Inst::Binary(BinOp::Sub, nz, one), Ty::Float);
        let p = b.push_if(c, vec![], vec![], &[(Ty::Float, z, w)])[0];
        let two = b.push(Inst::Const(2.0), Ty::Float);
        let q = b.push_if(c2, vec![], vec![], &[(Ty::Float, two, one)])[0];
        let r = b.push(Inst::MakeVec(p, q, x), Ty::Vec3);
        let (values, body) = b.finish();
        let program = Program { name: "cmps".into(), values, body, result: r, params: vec![], textures: vec![] };
        check_extreme("cmps", program, 7 + i as u64);
    }
}

/// The inlined interval min/max (minNum/maxNum bounds, hull with the other side under a NaN
/// flag; the flag itself observed through a second min/max) against the runtime.
#[test]
fn inline_interval_min_max_match_the_runtime() {
    for (i, op) in [BinOp::Min, BinOp::Max].into_iter().enumerate() {
        let mut b = Builder::new();
        let l = b.push(Inst::Input(Input::L), Ty::Vec3);
        let x = b.push(Inst::Extract(l, 0), Ty::Float);
        let y = b.push(Inst::Extract(l, 1), Ty::Float);
        let z = b.push(Inst::Extract(l, 2), Ty::Float);
        let m = b.push(Inst::Binary(op, x, y), Ty::Float);
        let n = b.push(Inst::Binary(op, z, m), Ty::Float);
        let other = if op == BinOp::Min { BinOp::Max } else { BinOp::Min };
        let o = b.push(Inst::Binary(other, m, z), Ty::Float);
        let r = b.push(Inst::MakeVec(m, n, o), Ty::Vec3);
        let (values, body) = b.finish();
        let program = Program { name: "minmax".into(), values, body, result: r, params: vec![], textures: vec![] };
        check_extreme("minmax", program, 17 + i as u64);
    }
}

/// The inlined interval mul (`JitOptions::inline_interval_add`) against the runtime on
/// extreme bounds: signed zeros, subnormal and overflowing products, infinities (the slow
/// path), NaN flags (observed through a following max).
#[test]
fn inline_interval_mul_matches_the_runtime() {
    let mut b = Builder::new();
    let l = b.push(Inst::Input(Input::L), Ty::Vec3);
    let x = b.push(Inst::Extract(l, 0), Ty::Float);
    let y = b.push(Inst::Extract(l, 1), Ty::Float);
    let z = b.push(Inst::Extract(l, 2), Ty::Float);
    let p = b.push(Inst::Binary(BinOp::Mul, x, y), Ty::Float);
    let q = b.push(Inst::Binary(BinOp::Mul, z, x), Ty::Float);
    let m = b.push(Inst::Binary(BinOp::Max, p, z), Ty::Float);
    let r = b.push(Inst::MakeVec(p, q, m), Ty::Vec3);
    let (values, body) = b.finish();
    let program = Program { name: "muls".into(), values, body, result: r, params: vec![], textures: vec![] };
    check_extreme_with("muls", program, 123, JitOptions::default(), 20000);
}
