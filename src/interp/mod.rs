//! The reference interpreter: runs a [`Program`] in the point variant (every value a binary32
//! point) or a bounding variant (values marked by [`crate::lift`] are intervals, boxes and
//! tri-state booleans). It is the oracle the JIT is tested against, so it stays simple: one
//! `match` per instruction, calling the same runtime functions the compiled code calls.

use shadecut_runtime::{Box3, Interval, Texture, Tri, ival};

use crate::abi::{BoxInputs, Input, PointInputs};
use crate::ir::fold::eval_point_inst;
pub use crate::ir::fold::PointValue;
use crate::ir::verify::VerifiedProgram;
use crate::ir::{BoolOp, Inst, Program, Stmt, Ty, Value};
use crate::lift::Lifting;
use crate::lift::cluster::{ClusterSplit, Kind, Slot};

/// A point input's value.
fn point_input(x: &PointInputs, input: Input) -> PointValue {
    match input {
        Input::P => PointValue::Vec3(x.p),
        Input::N => PointValue::Vec3(x.n),
        Input::Ng => PointValue::Vec3(x.ng),
        Input::I => PointValue::Vec3(x.i),
        Input::L => PointValue::Vec3(x.l),
        Input::DPdu => PointValue::Vec3(x.dpdu),
        Input::S => PointValue::Float(x.s),
        Input::T => PointValue::Float(x.t),
    }
}

/// A boxed input's value.
fn box_input(x: &BoxInputs, input: Input) -> LiftedValue {
    match input {
        Input::P => LiftedValue::Box(x.p),
        Input::N => LiftedValue::Box(x.n),
        Input::Ng => LiftedValue::Box(x.ng),
        Input::I => LiftedValue::Box(x.i),
        Input::L => LiftedValue::Box(x.l),
        Input::DPdu => LiftedValue::Box(x.dpdu),
        Input::S => LiftedValue::Interval(x.s),
        Input::T => LiftedValue::Interval(x.t),
    }
}

fn zip3<T: Copy, U>(a: [T; 3], b: [T; 3], f: impl Fn(T, T) -> U) -> [U; 3] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}

/// Parameter values bound for one material instance: three components each (a float uses [0]).
pub type ParamValues = [[f32; 3]];

fn param_point(program: &Program, params: &ParamValues, index: u32) -> PointValue {
    let info = &program.params[index as usize];
    let value = params.get(index as usize).copied().unwrap_or(info.default);
    match info.ty {
        Ty::Float => PointValue::Float(value[0]),
        _ => PointValue::Vec3(value),
    }
}

/// Runs the point variant s1. Values of untaken branches are never computed.
pub fn eval_point(program: &VerifiedProgram, inputs: &PointInputs, params: &ParamValues, textures: &[Texture]) -> [f32; 3] {
    let mut values: Vec<Option<PointValue>> = vec![None; program.values.len()];
    run_point(program, &program.body, inputs, params, textures, &mut values);
    match values[program.result.index()] {
        Some(PointValue::Vec3(c)) => c,
        Some(PointValue::Float(x)) => [x; 3],
        _ => [f32::NAN; 3],
    }
}

/// The point value of the definition `v` from its operands' values (`None` if one is missing).
fn point_def(program: &Program, v: Value, inputs: &PointInputs, params: &ParamValues, textures: &[Texture], values: &[Option<PointValue>]) -> Option<PointValue> {
    let inst = program.inst(v);
    match inst {
        Inst::Input(input) => Some(point_input(inputs, *input)),
        Inst::Param(index) => Some(param_point(program, params, *index)),
        _ => {
            let ops: Option<Vec<PointValue>> = inst.operands().iter().map(|o| values[o.index()]).collect();
            ops.and_then(|ops| eval_point_inst(inst, &ops, textures))
        }
    }
}

fn run_point(program: &Program, body: &[Stmt], inputs: &PointInputs, params: &ParamValues, textures: &[Texture], values: &mut [Option<PointValue>]) {
    for stmt in body {
        match stmt {
            Stmt::Def(v) => values[v.index()] = point_def(program, *v, inputs, params, textures, values),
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
                L::Box(ops[0].boxed()?.map(|c| (op.row().interval)(c)))
            } else {
                L::Interval((op.row().interval)(ops[0].interval()?))
            }
        }
        Inst::Binary(op, ..) => {
            if is_vec(&ops[0]) {
                L::Box(zip3(ops[0].boxed()?, ops[1].boxed()?, op.row().interval))
            } else {
                L::Interval((op.row().interval)(ops[0].interval()?, ops[1].interval()?))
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
        Inst::AssumeAbs(..) => L::Interval(ival::assume_abs(ops[0].interval()?, ops[1].interval()?)),
        // The bounding variants bound every box member, unit or not (see `LiftedRun::def`).
        Inst::AssumeAbsUnit(..) | Inst::AssumeDotUnit(..) => L::Interval(ops[0].interval()?),
        Inst::AssumeMix(..) => L::Interval(ival::assume_mix(ops[0].interval()?, ops[1].interval()?, ops[2].interval()?, ops[3].interval()?)),
        Inst::Cmp(op, ..) => L::Tri((op.row().interval)(ops[0].interval()?, ops[1].interval()?)),
        Inst::BoolOp(BoolOp::And, ..) => L::Tri(ops[0].tri()?.and(ops[1].tri()?)),
        Inst::BoolOp(BoolOp::Or, ..) => L::Tri(ops[0].tri()?.or(ops[1].tri()?)),
        Inst::Not(_) => L::Tri(ops[0].tri()?.not()),
        Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_) | Inst::Input(_) | Inst::Param(_) | Inst::Phi { .. } => return None,
    })
}

/// Runs a bounding variant: returns `(lo, hi)` per colour channel, or `None` if the program is
/// malformed (the verifier rules that out for compiled programs).
pub fn eval_bounds(program: &VerifiedProgram, lifting: &Lifting, inputs: &BoxInputs, params: &ParamValues, textures: &[Texture]) -> Option<([f32; 3], [f32; 3])> {
    eval_bounds_with(program, lifting, inputs, params, textures, false)
}

/// [`eval_bounds`] with the unit-input facts applied (`AssumeAbsUnit`, `AssumeDotUnit`): a
/// bound only for inputs whose directions, and light directions, are unit vectors
/// (`JitShader::bound_s2_unit`).
pub fn eval_bounds_unit(program: &VerifiedProgram, lifting: &Lifting, inputs: &BoxInputs, params: &ParamValues, textures: &[Texture]) -> Option<([f32; 3], [f32; 3])> {
    eval_bounds_with(program, lifting, inputs, params, textures, true)
}

fn eval_bounds_with(program: &VerifiedProgram, lifting: &Lifting, inputs: &BoxInputs, params: &ParamValues, textures: &[Texture], unit_inputs: bool) -> Option<([f32; 3], [f32; 3])> {
    assert!(lifting.is_for(program), "a lifting used with another program");
    let program: &Program = program;
    let corner = inputs.lower_corner();
    let mut values: Vec<Option<LiftedValue>> = vec![None; program.values.len()];
    let mut run = LiftedRun { program, lifting, inputs, corner: &corner, params, textures, values: &mut values, cluster: None, unit_inputs };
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
    /// For the cluster bound: the split and the frontier's hulls (see `lift::cluster`).
    cluster: Option<(&'a ClusterSplit, &'a [f32])>,
    /// Whether the unit-input facts apply: the cluster bound, and s2 for unit inputs.
    unit_inputs: bool,
}

impl LiftedRun<'_> {
    /// In the cluster bound, a frontier value's hull (`Some(Some(..))`) or a surface value
    /// it never needs (`Some(None)`); `None` elsewhere.
    fn from_cluster(&self, v: Value) -> Option<Option<LiftedValue>> {
        let (split, hulls) = self.cluster?;
        if let Some(slot) = split.slot(v) {
            return Some(Some(read_hull(slot, hulls)));
        }
        (!split.in_bound(v)).then_some(None)
    }

    fn body(&mut self, body: &[Stmt]) {
        for stmt in body {
            match stmt {
                Stmt::Def(v) => {
                    let value = match self.from_cluster(*v) {
                        Some(value) => value,
                        None => self.def(*v),
                    };
                    self.values[v.index()] = value;
                }
                Stmt::If(branch) => {
                    let cond = self.values[branch.cond.index()].and_then(LiftedValue::tri);
                    if cond.is_none() && self.cluster.is_some() {
                        // A surface condition the cluster bound does not need: so is the branch.
                        for phi in &branch.phis {
                            self.values[phi.index()] = self.from_cluster(*phi).flatten();
                        }
                        continue;
                    }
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
                        if let Some(value) = self.from_cluster(*phi) {
                            self.values[phi.index()] = value;
                            continue;
                        }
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
            Inst::Input(input) => Some(if lifted { box_input(self.inputs, *input) } else { LiftedValue::from_point(point_input(self.corner, *input)) }),
            Inst::Param(index) => Some(LiftedValue::from_point(param_point(self.program, self.params, *index))),
            _ => {
                let ops: Option<Vec<LiftedValue>> = inst.operands().iter().map(|o| self.values[o.index()]).collect();
                let ops = ops?;
                if lifted && matches!(inst, Inst::AssumeAbsUnit(..)) && self.unit_inputs {
                    // The cluster bound is used on unit inputs alone.
                    Some(LiftedValue::Interval(ival::assume_abs(ops[0].interval()?, ops[1].interval()?)))
                } else if lifted && matches!(inst, Inst::AssumeDotUnit(..)) && self.unit_inputs {
                    Some(LiftedValue::Interval(ival::assume_dot(ops[0].interval()?, ops[1].boxed()?, ops[2].boxed()?, ops[3].interval()?)))
                } else if lifted {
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

/// A frontier value's hull in the hulls layout of `lift::cluster`.
fn read_hull(slot: &Slot, hulls: &[f32]) -> LiftedValue {
    let iv = |c: usize| {
        let h = &hulls[slot.hull_offset + 3 * c..];
        Interval { lo: h[0], hi: h[1], nan: h[2] != 0.0 }
    };
    match slot.ty {
        Ty::Bool => LiftedValue::Tri(match hulls[slot.hull_offset] as u8 {
            0 => Tri::False,
            1 => Tri::True,
            _ => Tri::Both,
        }),
        Ty::Float => LiftedValue::Interval(iv(0)),
        Ty::Vec3 => LiftedValue::Box([iv(0), iv(1), iv(2)]),
    }
}

/// The cluster split's values function at one point: every uniform and surface value, both
/// sides of every branch (values are pure), and the frontier's point components in the values
/// layout of `lift::cluster`.
pub fn eval_cluster_values(program: &VerifiedProgram, split: &ClusterSplit, inputs: &PointInputs, params: &ParamValues, textures: &[Texture]) -> Vec<f32> {
    assert!(split.is_for(program), "a cluster split used with another program");
    fn run(program: &Program, split: &ClusterSplit, body: &[Stmt], inputs: &PointInputs, params: &ParamValues, textures: &[Texture], values: &mut [Option<PointValue>]) {
        for stmt in body {
            match stmt {
                Stmt::Def(v) if split.kind(*v) != Kind::Light => values[v.index()] = point_def(program, *v, inputs, params, textures, values),
                Stmt::Def(_) => {}
                Stmt::If(branch) => {
                    run(program, split, &branch.then_body, inputs, params, textures, values);
                    run(program, split, &branch.else_body, inputs, params, textures, values);
                    for phi in branch.phis.iter().filter(|p| split.kind(**p) != Kind::Light) {
                        if let Inst::Phi { cond, then_value, else_value } = *program.inst(*phi) {
                            let taken = matches!(values[cond.index()], Some(PointValue::Bool(true)));
                            values[phi.index()] = values[if taken { then_value } else { else_value }.index()];
                        }
                    }
                }
            }
        }
    }
    let mut values = vec![None; program.values.len()];
    run(program, split, &program.body, inputs, params, textures, &mut values);
    let mut out = vec![f32::NAN; split.values_len];
    for slot in &split.slots {
        let v = &mut out[slot.point_offset..slot.point_offset + slot.components()];
        match values[slot.value.index()] {
            Some(PointValue::Float(x)) => v[0] = x,
            Some(PointValue::Bool(b)) => v[0] = if b { 1.0 } else { 0.0 },
            Some(PointValue::Vec3(x)) => v.copy_from_slice(&x),
            None => {}
        }
    }
    out
}

/// The cluster split's bound function: s1's bound over the points whose frontier hulls are
/// `hulls` (hulls layout of `lift::cluster`) and the light directions in `l`.
pub fn eval_cluster_bounds(program: &VerifiedProgram, split: &ClusterSplit, hulls: &[f32], l: &Box3, params: &ParamValues, textures: &[Texture]) -> Option<([f32; 3], [f32; 3])> {
    assert!(split.is_for(program), "a cluster split used with another program");
    let program: &Program = program;
    let mut inputs = BoxInputs::from_point(&PointInputs::default());
    inputs.l = *l;
    let corner = inputs.lower_corner();
    let mut values: Vec<Option<LiftedValue>> = vec![None; program.values.len()];
    let mut run = LiftedRun { program, lifting: &split.lifting, inputs: &inputs, corner: &corner, params, textures, values: &mut values, cluster: Some((split, hulls)), unit_inputs: true };
    run.body(&program.body);
    values[program.result.index()]?.bounds()
}
