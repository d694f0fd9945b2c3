//! The reference interpreter: runs a [`Program`] in the point variant (every value a binary32
//! point) or a bounding variant (values marked by [`crate::lift`] are intervals, boxes and
//! tri-state booleans). It is the oracle the JIT is tested against, so it stays simple: one
//! `match` per instruction, calling the same runtime functions the compiled code calls.

use shadecut_runtime::{Box3, Interval, Texture, Tri, ival, point};

use super::{BinOp, BoolOp, CmpOp, Inst, Input, Program, Stmt, UnOp, Value};
use crate::lift::Lifting;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointValue {
    Float(f32),
    Vec3([f32; 3]),
    Bool(bool),
}

/// The predefined inputs at one shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointInputs {
    pub p: [f32; 3],
    pub n: [f32; 3],
    pub ng: [f32; 3],
    pub i: [f32; 3],
    pub l: [f32; 3],
    pub dpdu: [f32; 3],
    pub s: f32,
    pub t: f32,
}

impl Default for PointInputs {
    /// The defaults of `shadecut eval`: P at the origin, N = Ng = +z, I = -z, L = +z, dPdu = +x.
    fn default() -> Self {
        PointInputs { p: [0.0; 3], n: [0.0, 0.0, 1.0], ng: [0.0, 0.0, 1.0], i: [0.0, 0.0, -1.0], l: [0.0, 0.0, 1.0], dpdu: [1.0, 0.0, 0.0], s: 0.0, t: 0.0 }
    }
}

impl PointInputs {
    pub fn get(&self, input: Input) -> PointValue {
        match input {
            Input::P => PointValue::Vec3(self.p),
            Input::N => PointValue::Vec3(self.n),
            Input::Ng => PointValue::Vec3(self.ng),
            Input::I => PointValue::Vec3(self.i),
            Input::L => PointValue::Vec3(self.l),
            Input::DPdu => PointValue::Vec3(self.dpdu),
            Input::S => PointValue::Float(self.s),
            Input::T => PointValue::Float(self.t),
        }
    }
}

/// The predefined inputs as boxes (a point input is a degenerate box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxInputs {
    pub p: Box3,
    pub n: Box3,
    pub ng: Box3,
    pub i: Box3,
    pub l: Box3,
    pub dpdu: Box3,
    pub s: Interval,
    pub t: Interval,
}

impl BoxInputs {
    pub fn from_point(x: &PointInputs) -> Self {
        let b = |v: [f32; 3]| v.map(Interval::point);
        BoxInputs { p: b(x.p), n: b(x.n), ng: b(x.ng), i: b(x.i), l: b(x.l), dpdu: b(x.dpdu), s: Interval::point(x.s), t: Interval::point(x.t) }
    }

    pub fn get(&self, input: Input) -> LiftedValue {
        match input {
            Input::P => LiftedValue::Box(self.p),
            Input::N => LiftedValue::Box(self.n),
            Input::Ng => LiftedValue::Box(self.ng),
            Input::I => LiftedValue::Box(self.i),
            Input::L => LiftedValue::Box(self.l),
            Input::DPdu => LiftedValue::Box(self.dpdu),
            Input::S => LiftedValue::Interval(self.s),
            Input::T => LiftedValue::Interval(self.t),
        }
    }

    /// The lower corner of every box: a point inside the boxes.
    pub fn lower_corner(&self) -> PointInputs {
        let lo = |b: Box3| b.map(|i| i.lo);
        PointInputs { p: lo(self.p), n: lo(self.n), ng: lo(self.ng), i: lo(self.i), l: lo(self.l), dpdu: lo(self.dpdu), s: self.s.lo, t: self.t.lo }
    }
}

fn unary(op: UnOp, x: f32) -> f32 {
    match op {
        UnOp::Neg => point::neg(x),
        UnOp::Abs => point::abs(x),
        UnOp::Floor => point::floor(x),
        UnOp::Ceil => point::ceil(x),
        UnOp::Sign => point::sign(x),
        UnOp::Sqrt => point::sqrt(x),
        UnOp::Exp => point::exp(x),
        UnOp::Log => point::log(x),
        UnOp::Sin => point::sin(x),
        UnOp::Cos => point::cos(x),
        UnOp::Tan => point::tan(x),
        UnOp::Asin => point::asin(x),
        UnOp::Acos => point::acos(x),
        UnOp::Atan => point::atan(x),
        UnOp::Sq => point::sq(x),
    }
}

fn binary(op: BinOp, a: f32, b: f32) -> f32 {
    match op {
        BinOp::Add => point::add(a, b),
        BinOp::Sub => point::sub(a, b),
        BinOp::Mul => point::mul(a, b),
        BinOp::Div => point::div(a, b),
        BinOp::Min => point::min(a, b),
        BinOp::Max => point::max(a, b),
        BinOp::Mod => point::modulo(a, b),
        BinOp::Pow => point::pow(a, b),
        BinOp::Atan2 => point::atan2(a, b),
        BinOp::Step => point::step(a, b),
    }
}

fn compare(op: CmpOp, a: f32, b: f32) -> bool {
    match op {
        CmpOp::Lt => point::lt(a, b),
        CmpOp::Le => point::le(a, b),
        CmpOp::Gt => point::gt(a, b),
        CmpOp::Ge => point::ge(a, b),
        CmpOp::Eq => point::eq(a, b),
        CmpOp::Ne => point::ne(a, b),
    }
}

fn iunary(op: UnOp, x: Interval) -> Interval {
    match op {
        UnOp::Neg => ival::neg(x),
        UnOp::Abs => ival::abs(x),
        UnOp::Floor => ival::floor(x),
        UnOp::Ceil => ival::ceil(x),
        UnOp::Sign => ival::sign(x),
        UnOp::Sqrt => ival::sqrt(x),
        UnOp::Exp => ival::exp(x),
        UnOp::Log => ival::log(x),
        UnOp::Sin => ival::sin(x),
        UnOp::Cos => ival::cos(x),
        UnOp::Tan => ival::tan(x),
        UnOp::Asin => ival::asin(x),
        UnOp::Acos => ival::acos(x),
        UnOp::Atan => ival::atan(x),
        UnOp::Sq => ival::sq(x),
    }
}

fn ibinary(op: BinOp, a: Interval, b: Interval) -> Interval {
    match op {
        BinOp::Add => ival::add(a, b),
        BinOp::Sub => ival::sub(a, b),
        BinOp::Mul => ival::mul(a, b),
        BinOp::Div => ival::div(a, b),
        BinOp::Min => ival::min(a, b),
        BinOp::Max => ival::max(a, b),
        BinOp::Mod => ival::modulo(a, b),
        BinOp::Pow => ival::pow(a, b),
        BinOp::Atan2 => ival::atan2(a, b),
        BinOp::Step => ival::step(a, b),
    }
}

fn icompare(op: CmpOp, a: Interval, b: Interval) -> Tri {
    match op {
        CmpOp::Lt => ival::lt(a, b),
        CmpOp::Le => ival::le(a, b),
        CmpOp::Gt => ival::gt(a, b),
        CmpOp::Ge => ival::ge(a, b),
        CmpOp::Eq => ival::eq(a, b),
        CmpOp::Ne => ival::ne(a, b),
    }
}

fn zip3<T: Copy, U>(a: [T; 3], b: [T; 3], f: impl Fn(T, T) -> U) -> [U; 3] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}

/// Point semantics of one instruction on constant operands (also used for folding).
/// `None` for instructions that are not functions of their operands alone (inputs, params, phis).
pub fn eval_point_inst(inst: &Inst, ops: &[PointValue], textures: &[Texture]) -> Option<PointValue> {
    use PointValue::{Bool, Float, Vec3};
    Some(match (inst, ops) {
        (Inst::Const(x), _) => Float(*x),
        (Inst::ConstVec(x), _) => Vec3(*x),
        (Inst::ConstBool(b), _) => Bool(*b),
        (Inst::Unary(op, _), [Float(x)]) => Float(unary(*op, *x)),
        (Inst::Unary(op, _), [Vec3(x)]) => Vec3(x.map(|c| unary(*op, c))),
        (Inst::Binary(op, ..), [Float(a), Float(b)]) => Float(binary(*op, *a, *b)),
        (Inst::Binary(op, ..), [Vec3(a), Vec3(b)]) => Vec3(zip3(*a, *b, |x, y| binary(*op, x, y))),
        (Inst::Smoothstep(..), [Float(a), Float(b), Float(x)]) => Float(point::smoothstep(*a, *b, *x)),
        (Inst::Smoothstep(..), [Vec3(a), Vec3(b), Vec3(x)]) => Vec3([0, 1, 2].map(|k| point::smoothstep(a[k], b[k], x[k]))),
        (Inst::Length(_), [Vec3(v)]) => Float(point::length(*v)),
        (Inst::Normalize(_), [Vec3(v)]) => Vec3(point::normalize(*v)),
        (Inst::Noise(_), [Float(x)]) => Float(point::noise1(*x)),
        (Inst::Noise(_), [Vec3(v)]) => Float(point::noise3(*v)),
        (Inst::VNoise(_), [Vec3(v)]) => Vec3(point::vnoise(*v)),
        (Inst::Texture(index, ..), [Float(s), Float(t)]) => Vec3(textures.get(*index as usize)?.sample(*s, *t)),
        (Inst::MakeVec(..), [Float(x), Float(y), Float(z)]) => Vec3([*x, *y, *z]),
        (Inst::Extract(_, k), [Vec3(v)]) => Float(v[*k as usize]),
        (Inst::Splat(_), [Float(x)]) => Vec3([*x; 3]),
        (Inst::Assume(..), [Float(x)]) => Float(*x),
        (Inst::Cmp(op, ..), [Float(a), Float(b)]) => Bool(compare(*op, *a, *b)),
        (Inst::BoolOp(BoolOp::And, ..), [Bool(a), Bool(b)]) => Bool(*a && *b),
        (Inst::BoolOp(BoolOp::Or, ..), [Bool(a), Bool(b)]) => Bool(*a || *b),
        (Inst::Not(_), [Bool(a)]) => Bool(!*a),
        _ => return None,
    })
}

/// Parameter values bound for one material instance: three components each (a float uses [0]).
pub type ParamValues = [[f32; 3]];

fn param_point(program: &Program, params: &ParamValues, index: u32) -> PointValue {
    let info = &program.params[index as usize];
    let value = params.get(index as usize).copied().unwrap_or(info.default);
    match info.ty {
        super::Ty::Float => PointValue::Float(value[0]),
        _ => PointValue::Vec3(value),
    }
}

/// Runs the point variant s1. Values of untaken branches are never computed.
pub fn eval_point(program: &Program, inputs: &PointInputs, params: &ParamValues, textures: &[Texture]) -> [f32; 3] {
    let mut values: Vec<Option<PointValue>> = vec![None; program.values.len()];
    run_point(program, &program.body, inputs, params, textures, &mut values);
    match values[program.result.index()] {
        Some(PointValue::Vec3(c)) => c,
        Some(PointValue::Float(x)) => [x; 3],
        _ => [f32::NAN; 3],
    }
}

fn run_point(program: &Program, body: &[Stmt], inputs: &PointInputs, params: &ParamValues, textures: &[Texture], values: &mut [Option<PointValue>]) {
    for stmt in body {
        match stmt {
            Stmt::Def(v) => {
                let inst = program.inst(*v);
                let result = match inst {
                    Inst::Input(input) => Some(inputs.get(*input)),
                    Inst::Param(index) => Some(param_point(program, params, *index)),
                    _ => {
                        let ops: Option<Vec<PointValue>> = inst.operands().iter().map(|o| values[o.index()]).collect();
                        ops.and_then(|ops| eval_point_inst(inst, &ops, textures))
                    }
                };
                values[v.index()] = result;
            }
            Stmt::If(branch) => {
                let taken = matches!(values[branch.cond.index()], Some(PointValue::Bool(true)));
                run_point(program, if taken { &branch.then_body } else { &branch.else_body }, inputs, params, textures, values);
                for phi in &branch.phis {
                    if let Inst::Phi { then_value, else_value, .. } = program.inst(*phi) {
                        values[phi.index()] = values[if taken { then_value } else { else_value }.index()];
                    }
                }
            }
        }
    }
}

/// A value in a bounding variant: points where nothing lifted flows in, intervals elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LiftedValue {
    Float(f32),
    Vec3([f32; 3]),
    Bool(bool),
    Interval(Interval),
    Box(Box3),
    Tri(Tri),
}

impl LiftedValue {
    fn from_point(p: PointValue) -> Self {
        match p {
            PointValue::Float(x) => LiftedValue::Float(x),
            PointValue::Vec3(v) => LiftedValue::Vec3(v),
            PointValue::Bool(b) => LiftedValue::Bool(b),
        }
    }

    fn as_point(self) -> Option<PointValue> {
        match self {
            LiftedValue::Float(x) => Some(PointValue::Float(x)),
            LiftedValue::Vec3(v) => Some(PointValue::Vec3(v)),
            LiftedValue::Bool(b) => Some(PointValue::Bool(b)),
            _ => None,
        }
    }

    fn interval(self) -> Option<Interval> {
        match self {
            LiftedValue::Float(x) => Some(Interval::point(x)),
            LiftedValue::Interval(i) => Some(i),
            _ => None,
        }
    }

    fn boxed(self) -> Option<Box3> {
        match self {
            LiftedValue::Vec3(v) => Some(v.map(Interval::point)),
            LiftedValue::Box(b) => Some(b),
            _ => None,
        }
    }

    fn tri(self) -> Option<Tri> {
        match self {
            LiftedValue::Bool(b) => Some(Tri::from_bool(b)),
            LiftedValue::Tri(t) => Some(t),
            _ => None,
        }
    }

    /// The union of two values of one type (an undecided phi).
    fn hull(self, other: LiftedValue) -> Option<LiftedValue> {
        Some(match (self, other) {
            (LiftedValue::Bool(_) | LiftedValue::Tri(_), _) => LiftedValue::Tri(self.tri()?.union(other.tri()?)),
            (LiftedValue::Float(_) | LiftedValue::Interval(_), _) => LiftedValue::Interval(Interval::hull(self.interval()?, other.interval()?)),
            (LiftedValue::Vec3(_) | LiftedValue::Box(_), _) => {
                let (a, b) = (self.boxed()?, other.boxed()?);
                LiftedValue::Box(zip3(a, b, Interval::hull))
            }
        })
    }

    /// The value as a bound: `[lo, hi]` per component.
    pub fn bounds(self) -> Option<([f32; 3], [f32; 3])> {
        match self {
            LiftedValue::Float(_) | LiftedValue::Interval(_) => {
                let i = self.interval()?;
                Some(([i.lo; 3], [i.hi; 3]))
            }
            LiftedValue::Vec3(_) | LiftedValue::Box(_) => {
                let b = self.boxed()?;
                Some((b.map(|i| i.lo), b.map(|i| i.hi)))
            }
            _ => None,
        }
    }
}

/// Interval semantics of one lifted instruction. Operands that are points are promoted.
fn eval_lifted_inst(inst: &Inst, ops: &[LiftedValue], textures: &[Texture]) -> Option<LiftedValue> {
    use LiftedValue as L;
    let is_vec = |v: &L| matches!(v, L::Vec3(_) | L::Box(_));
    Some(match inst {
        Inst::Unary(op, _) => {
            if is_vec(&ops[0]) {
                L::Box(ops[0].boxed()?.map(|c| iunary(*op, c)))
            } else {
                L::Interval(iunary(*op, ops[0].interval()?))
            }
        }
        Inst::Binary(op, ..) => {
            if is_vec(&ops[0]) {
                L::Box(zip3(ops[0].boxed()?, ops[1].boxed()?, |a, b| ibinary(*op, a, b)))
            } else {
                L::Interval(ibinary(*op, ops[0].interval()?, ops[1].interval()?))
            }
        }
        Inst::Smoothstep(..) => {
            if is_vec(&ops[0]) {
                let (a, b, x) = (ops[0].boxed()?, ops[1].boxed()?, ops[2].boxed()?);
                L::Box([0, 1, 2].map(|k| ival::smoothstep(a[k], b[k], x[k])))
            } else {
                L::Interval(ival::smoothstep(ops[0].interval()?, ops[1].interval()?, ops[2].interval()?))
            }
        }
        Inst::Length(_) => L::Interval(ival::length(ops[0].boxed()?)),
        Inst::Normalize(_) => L::Box(ival::normalize(ops[0].boxed()?)),
        Inst::Noise(_) => {
            if is_vec(&ops[0]) {
                L::Interval(ival::noise3(ops[0].boxed()?))
            } else {
                L::Interval(ival::noise1(ops[0].interval()?))
            }
        }
        Inst::VNoise(_) => L::Box(ival::vnoise(ops[0].boxed()?)),
        Inst::Texture(index, ..) => L::Box(textures.get(*index as usize)?.bound(ops[0].interval()?, ops[1].interval()?)),
        Inst::MakeVec(..) => L::Box([ops[0].interval()?, ops[1].interval()?, ops[2].interval()?]),
        Inst::Extract(_, k) => L::Interval(ops[0].boxed()?[*k as usize]),
        Inst::Splat(_) => L::Box([ops[0].interval()?; 3]),
        Inst::Assume(_, lo, hi) => L::Interval(ival::assume(ops[0].interval()?, *lo, *hi)),
        Inst::Cmp(op, ..) => L::Tri(icompare(*op, ops[0].interval()?, ops[1].interval()?)),
        Inst::BoolOp(BoolOp::And, ..) => L::Tri(ops[0].tri()?.and(ops[1].tri()?)),
        Inst::BoolOp(BoolOp::Or, ..) => L::Tri(ops[0].tri()?.or(ops[1].tri()?)),
        Inst::Not(_) => L::Tri(ops[0].tri()?.not()),
        Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_) | Inst::Input(_) | Inst::Param(_) | Inst::Phi { .. } => return None,
    })
}

/// Runs a bounding variant: returns `(lo, hi)` per colour channel, or `None` if the program is
/// malformed (the verifier rules that out for compiled programs).
pub fn eval_bounds(program: &Program, lifting: &Lifting, inputs: &BoxInputs, params: &ParamValues, textures: &[Texture]) -> Option<([f32; 3], [f32; 3])> {
    let corner = inputs.lower_corner();
    let mut values: Vec<Option<LiftedValue>> = vec![None; program.values.len()];
    let mut run = LiftedRun { program, lifting, inputs, corner: &corner, params, textures, values: &mut values };
    run.body(&program.body);
    values[program.result.index()]?.bounds()
}

struct LiftedRun<'a> {
    program: &'a Program,
    lifting: &'a Lifting,
    inputs: &'a BoxInputs,
    /// Inputs that are not lifted are points: the box's lower corner (the box is a point there).
    corner: &'a PointInputs,
    params: &'a ParamValues,
    textures: &'a [Texture],
    values: &'a mut Vec<Option<LiftedValue>>,
}

impl LiftedRun<'_> {
    fn body(&mut self, body: &[Stmt]) {
        for stmt in body {
            match stmt {
                Stmt::Def(v) => {
                    let value = self.def(*v);
                    self.values[v.index()] = value;
                }
                Stmt::If(branch) => {
                    let cond = self.values[branch.cond.index()].and_then(LiftedValue::tri);
                    let (run_then, run_else) = match cond {
                        Some(Tri::True) => (true, false),
                        Some(Tri::False) => (false, true),
                        _ => (true, true),
                    };
                    if run_then {
                        self.body(&branch.then_body);
                    }
                    if run_else {
                        self.body(&branch.else_body);
                    }
                    for phi in &branch.phis {
                        let Inst::Phi { then_value, else_value, .. } = *self.program.inst(*phi) else { continue };
                        let (a, b) = (self.values[then_value.index()], self.values[else_value.index()]);
                        let merged = match (run_then, run_else) {
                            (true, false) => a,
                            (false, true) => b,
                            _ => a.zip(b).and_then(|(a, b)| a.hull(b)),
                        };
                        // A lifted phi must hold a lifted value even when one side was a point.
                        self.values[phi.index()] = merged.map(|m| if self.lifting.is_lifted(*phi) { promote(m) } else { m });
                    }
                }
            }
        }
    }

    fn def(&mut self, v: Value) -> Option<LiftedValue> {
        let inst = self.program.inst(v);
        let lifted = self.lifting.is_lifted(v);
        match inst {
            Inst::Input(input) => Some(if lifted { self.inputs.get(*input) } else { LiftedValue::from_point(self.corner.get(*input)) }),
            Inst::Param(index) => Some(LiftedValue::from_point(param_point(self.program, self.params, *index))),
            _ => {
                let ops: Option<Vec<LiftedValue>> = inst.operands().iter().map(|o| self.values[o.index()]).collect();
                let ops = ops?;
                if lifted {
                    eval_lifted_inst(inst, &ops, self.textures)
                } else {
                    let points: Option<Vec<PointValue>> = ops.into_iter().map(LiftedValue::as_point).collect();
                    eval_point_inst(inst, &points?, self.textures).map(LiftedValue::from_point)
                }
            }
        }
    }
}

fn promote(v: LiftedValue) -> LiftedValue {
    match v {
        LiftedValue::Float(x) => LiftedValue::Interval(Interval::point(x)),
        LiftedValue::Vec3(x) => LiftedValue::Box(x.map(Interval::point)),
        LiftedValue::Bool(b) => LiftedValue::Tri(Tri::from_bool(b)),
        other => other,
    }
}
