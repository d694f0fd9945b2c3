//! SSA -> Cranelift IR for one variant of one shader.
//!
//! Representation of each SSA value in the generated code ([`CV`]):
//! - a point float is one `f32`, a point vector three, a point boolean an `i8` 0/1 — the same in
//!   s1 and for every value the lifting pass left unlifted in s2/s3;
//! - a lifted float is an interval: `lo: f32, hi: f32, nan: i8` (0/1); a lifted vector a box of
//!   three intervals; a lifted boolean a tri-state `i8` (0 false, 1 true, 2 both, the encoding
//!   of [`shadecut_runtime::Tri`], so a point boolean *is* a tri).
//!
//! Structured ifs become blocks. A point condition branches; a tri condition runs the `then`
//! body unless the condition is surely false, then the `else` body unless it is surely true,
//! each exactly once in the code (no duplication, so nesting stays linear), and merges each phi
//! with `select`s: the hull when both ran, else the side that ran — exactly
//! `interp::LiftedRun::body`.
//!
//! Semantics are those of `ir::interp`, bit for bit: point arithmetic is single IEEE
//! instructions (never fused), `min`/`max` are emulated as IEEE minNum/maxNum the way Rust's
//! `f32::min`/`max` compile on x86-64 (`a` is returned when `b` is not strictly smaller, `b`
//! when `a` is NaN), `length`/`normalize` are inlined in f64 in the order `point::` uses,
//! with [`super::JitOptions::inline_interval_add`] interval `+`/`-` and `*` are inlined when
//! every bound is finite (TwoSum, as `ival::add`; exact f64 products converted outward, as
//! `ival::mul`; the infinite cases call the runtime), interval
//! `min`/`max` and the comparisons are always inlined (a few compares and selects, as
//! `ival::min`/`max`/`lt`/`le`/`gt`/`ge`/`eq`/`ne`, NaN flags included), and everything else
//! calls `shadecut_runtime::abi`.

#![allow(clippy::wrong_self_convention, clippy::needless_range_loop)]

use std::collections::HashMap;

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{self, AbiParam, BlockArg, InstBuilder, MemFlagsData, StackSlotData, StackSlotKind, types};
use cranelift_frontend::FunctionBuilder;
use cranelift_module::{FuncId, Module};
use shadecut_runtime::abi::{self, AbiTy};

use crate::abi::PointInputs;
use crate::ir::{BinOp, BoolOp, CmpOp, IfStmt, Inst, Input, Program, Stmt, Ty, UnOp, Value};
use crate::lift::{Lifting, Variant};

/// Where the inputs are, per variant (see `jit` module docs for the layout).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    S1,
    S2,
    S3,
}

impl Mode {
    pub fn of(variant: Option<Variant>) -> Mode {
        match variant {
            None | Some(Variant::S1) => Mode::S1,
            Some(Variant::S2) => Mode::S2,
            Some(Variant::S3) => Mode::S3,
        }
    }
}

/// Number of f32 of the point inputs `P N Ng I L dPdu S T`.
pub const POINT_INPUTS: usize = 20;
/// Offset (in f32) of each input's first component in the point layout.
pub fn input_base(input: Input) -> usize {
    match input {
        Input::P => 0,
        Input::N => 3,
        Input::Ng => 6,
        Input::I => 9,
        Input::L => 12,
        Input::DPdu => 15,
        Input::S => 18,
        Input::T => 19,
    }
}

/// Byte offset of point-input component `k` (of the 20) inside a [`PointInputs`]: s1 reads the
/// caller's struct in place, wherever Rust put its fields.
pub fn point_inputs_offset(k: usize) -> usize {
    use std::mem::offset_of;
    let (field, c) = match k {
        0..=2 => (offset_of!(PointInputs, p), k),
        3..=5 => (offset_of!(PointInputs, n), k - 3),
        6..=8 => (offset_of!(PointInputs, ng), k - 6),
        9..=11 => (offset_of!(PointInputs, i), k - 9),
        12..=14 => (offset_of!(PointInputs, l), k - 12),
        15..=17 => (offset_of!(PointInputs, dpdu), k - 15),
        18 => (offset_of!(PointInputs, s), 0),
        _ => (offset_of!(PointInputs, t), 0),
    };
    field + 4 * c
}

#[derive(Clone, Copy, Debug)]
struct Iv {
    lo: ir::Value,
    hi: ir::Value,
    nan: ir::Value,
}

#[derive(Clone, Copy, Debug)]
enum CV {
    F(ir::Value),
    V([ir::Value; 3]),
    B(ir::Value),
    I(Iv),
    X([Iv; 3]),
    T(ir::Value),
}

/// What the phi/variable slots look like: used to build block parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Repr {
    F,
    V,
    B,
    I,
    X,
    T,
}

impl Repr {
    fn of(ty: Ty, lifted: bool) -> Repr {
        match (ty, lifted) {
            (Ty::Float, false) => Repr::F,
            (Ty::Vec3, false) => Repr::V,
            (Ty::Bool, false) => Repr::B,
            (Ty::Float, true) => Repr::I,
            (Ty::Vec3, true) => Repr::X,
            (Ty::Bool, true) => Repr::T,
        }
    }

    fn types(self) -> &'static [ir::Type] {
        use types::{F32, I8};
        match self {
            Repr::F => &[F32],
            Repr::V => &[F32, F32, F32],
            Repr::B | Repr::T => &[I8],
            Repr::I => &[F32, F32, I8],
            Repr::X => &[F32, F32, I8, F32, F32, I8, F32, F32, I8],
        }
    }
}

pub struct Imports {
    ids: HashMap<&'static str, FuncId>,
}

impl Imports {
    /// Declares every symbol of the runtime's table in `module`.
    pub fn declare(module: &mut impl Module) -> Result<Imports, String> {
        let mut ids = HashMap::new();
        let ptr = module.target_config().pointer_type();
        for s in abi::SYMBOLS {
            let mut sig = module.make_signature();
            let param = |t: AbiTy| match t {
                AbiTy::F32 => AbiParam::new(types::F32),
                AbiTy::U8 => AbiParam::new(types::I8).uext(),
                AbiTy::U32 => AbiParam::new(types::I32).uext(),
                AbiTy::Ptr => AbiParam::new(ptr),
            };
            sig.params.extend(s.params.iter().map(|&t| param(t)));
            if let Some(r) = s.ret {
                sig.returns.push(param(r));
            }
            let id = module.declare_function(s.name, cranelift_module::Linkage::Import, &sig).map_err(|e| e.to_string())?;
            ids.insert(s.name, id);
        }
        Ok(Imports { ids })
    }
}

pub struct Gen<'a, 'b, M: Module> {
    pub b: FunctionBuilder<'b>,
    pub module: &'a mut M,
    pub imports: &'a Imports,
    pub program: &'a Program,
    pub lifting: Option<&'a Lifting>,
    pub mode: Mode,
    vals: Vec<Option<CV>>,
    refs: HashMap<&'static str, ir::FuncRef>,
    inputs: ir::Value,
    params: ir::Value,
    textures: ir::Value,
    slot: ir::StackSlot,
    ptr: ir::Type,
    /// Inline the hot interval operations (add, sub, mul) instead of calling the runtime.
    inline: bool,
}

fn mem() -> MemFlagsData {
    MemFlagsData::trusted()
}

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    /// Emits the whole function: signature `(inputs, params, textures, out)`.
    pub fn emit(b: FunctionBuilder<'b>, module: &'a mut M, imports: &'a Imports, program: &'a Program, lifting: Option<&'a Lifting>, options: super::JitOptions) -> Result<(), String> {
        let mode = Mode::of(lifting.map(|l| l.variant));
        let ptr = module.target_config().pointer_type();
        let mut b = b;
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        b.seal_block(entry);
        let p = b.block_params(entry).to_vec();
        let slot = b.create_sized_stack_slot(StackSlotData::new(StackSlotKind::ExplicitSlot, 48, 4));
        let mut g = Gen { b, module, imports, program, lifting, mode, vals: vec![None; program.values.len()], refs: HashMap::new(), inputs: p[0], params: p[1], textures: p[2], slot, ptr, inline: options.inline_interval_add };
        g.body(&program.body)?;
        let result = g.get(program.result)?;
        let out = p[3];
        match (mode, result) {
            (Mode::S1, CV::F(x)) => g.store_color(out, [x; 3]),
            (Mode::S1, CV::V(v)) => g.store_color(out, v),
            (Mode::S1, _) => return Err("the result is not a colour".into()),
            (_, r) => {
                let bx = match r {
                    CV::F(x) => {
                        let i = g.promote_f(x);
                        [i; 3]
                    }
                    CV::I(i) => [i; 3],
                    CV::V(_) | CV::X(_) => g.to_box(r)?,
                    _ => return Err("the result is not a colour".into()),
                };
                for c in 0..3 {
                    g.b.ins().store(mem(), bx[c].lo, out, 4 * c as i32);
                    g.b.ins().store(mem(), bx[c].hi, out, 12 + 4 * c as i32);
                }
            }
        }
        g.b.ins().return_(&[]);
        g.b.seal_all_blocks();
        let config = g.module.target_config();
        g.b.finalize(config);
        Ok(())
    }

    /// s1's colour as one 16-byte store (lanes r, g, b, 0): a caller reading the colour back
    /// with wide loads then gets it by store forwarding instead of stalling on three stores.
    fn store_color(&mut self, out: ir::Value, v: [ir::Value; 3]) {
        let zero = self.f32c(0.0);
        let mut x = self.b.ins().scalar_to_vector(types::F32X4, v[0]);
        for (lane, c) in [(1u8, v[1]), (2, v[2]), (3, zero)] {
            x = self.b.ins().insertlane(x, c, lane);
        }
        self.b.ins().store(mem(), x, out, 0);
    }

    fn lifted(&self, v: Value) -> bool {
        self.lifting.is_some_and(|l| l.is_lifted(v))
    }

    fn get(&self, v: Value) -> Result<CV, String> {
        self.vals.get(v.index()).copied().flatten().ok_or_else(|| format!("{v} used before it is defined"))
    }

    fn func(&mut self, name: &'static str) -> Result<ir::FuncRef, String> {
        if let Some(f) = self.refs.get(name) {
            return Ok(*f);
        }
        let id = *self.imports.ids.get(name).ok_or_else(|| format!("runtime symbol {name} missing from the table"))?;
        let f = self.module.declare_func_in_func(id, self.b.func);
        self.refs.insert(name, f);
        Ok(f)
    }

    fn call(&mut self, name: &'static str, args: &[ir::Value]) -> Result<Option<ir::Value>, String> {
        let f = self.func(name)?;
        let inst = self.b.ins().call(f, args);
        Ok(self.b.inst_results(inst).first().copied())
    }

    fn call1(&mut self, name: &'static str, args: &[ir::Value]) -> Result<ir::Value, String> {
        self.call(name, args)?.ok_or_else(|| format!("{name} returns nothing"))
    }

    fn slot_addr(&mut self) -> ir::Value {
        self.b.ins().stack_addr(self.ptr, self.slot, 0)
    }

    fn load_f(&mut self, base: ir::Value, offset: i32) -> ir::Value {
        self.b.ins().load(types::F32, mem(), base, offset)
    }

    /// Calls an interval-returning wrapper with an out pointer; reads the interval back.
    fn call_iv(&mut self, name: &'static str, mut args: Vec<ir::Value>) -> Result<Iv, String> {
        let out = self.slot_addr();
        args.push(out);
        self.call(name, &args)?;
        Ok(self.read_iv(out, 0))
    }

    fn read_iv(&mut self, base: ir::Value, offset: i32) -> Iv {
        let lo = self.load_f(base, offset);
        let hi = self.load_f(base, offset + 4);
        let nan = self.b.ins().load(types::I8, mem(), base, offset + 8);
        Iv { lo, hi, nan }
    }

    fn call_box(&mut self, name: &'static str, mut args: Vec<ir::Value>) -> Result<[Iv; 3], String> {
        let out = self.slot_addr();
        args.push(out);
        self.call(name, &args)?;
        Ok([0, 1, 2].map(|c| self.read_iv(out, 12 * c)))
    }

    fn f32c(&mut self, x: f32) -> ir::Value {
        self.b.ins().f32const(x)
    }

    fn i8c(&mut self, x: i64) -> ir::Value {
        self.b.ins().iconst(types::I8, x)
    }

    // ---------------------------------------------------------------------------------
    // Statements.

    fn body(&mut self, body: &[Stmt]) -> Result<(), String> {
        for stmt in body {
            match stmt {
                Stmt::Def(v) => {
                    let cv = self.def(*v)?;
                    self.vals[v.index()] = Some(cv);
                }
                Stmt::If(branch) => self.branch(branch)?,
            }
        }
        Ok(())
    }

    fn phi_sides(&self, phi: Value) -> Result<(Value, Value), String> {
        match *self.program.inst(phi) {
            Inst::Phi { then_value, else_value, .. } => Ok((then_value, else_value)),
            _ => Err(format!("{phi} in an if's phis is not a phi")),
        }
    }

    fn phi_repr(&self, phi: Value) -> Repr {
        Repr::of(self.program.ty(phi), self.lifted(phi))
    }

    /// The side values of the phis, converted to each phi's representation, flattened.
    fn side_args(&mut self, phis: &[Value], then_side: bool) -> Result<Vec<ir::Value>, String> {
        let mut args = Vec::new();
        for &phi in phis {
            let (t, e) = self.phi_sides(phi)?;
            let v = self.get(if then_side { t } else { e })?;
            let r = self.phi_repr(phi);
            let cv = self.convert(v, r)?;
            flatten(cv, &mut args);
        }
        Ok(args)
    }

    fn dummy_args(&mut self, phis: &[Value]) -> Vec<ir::Value> {
        let mut args = Vec::new();
        for &phi in phis {
            for &t in self.phi_repr(phi).types() {
                args.push(if t == types::F32 { self.f32c(0.0) } else { self.i8c(0) });
            }
        }
        args
    }

    fn add_params(&mut self, block: ir::Block, phis: &[Value]) -> Vec<ir::Value> {
        let mut params = Vec::new();
        for &phi in phis {
            for &t in self.phi_repr(phi).types() {
                params.push(self.b.append_block_param(block, t));
            }
        }
        params
    }

    fn unflatten(&self, phis: &[Value], params: &[ir::Value]) -> Vec<CV> {
        let mut k = 0;
        let mut out = Vec::with_capacity(phis.len());
        for &phi in phis {
            let r = self.phi_repr(phi);
            let n = r.types().len();
            out.push(unflatten(r, &params[k..k + n]));
            k += n;
        }
        out
    }

    fn branch(&mut self, branch: &IfStmt) -> Result<(), String> {
        let cond = self.get(branch.cond)?;
        let phis = &branch.phis;
        match cond {
            CV::B(c) => {
                let then_block = self.b.create_block();
                let else_block = self.b.create_block();
                let join = self.b.create_block();
                let params = self.add_params(join, phis);
                self.b.ins().brif(c, then_block, &[], else_block, &[]);
                self.b.switch_to_block(then_block);
                self.b.seal_block(then_block);
                self.body(&branch.then_body)?;
                let args = block_args(&self.side_args(phis, true)?);
                self.b.ins().jump(join, &args);
                self.b.switch_to_block(else_block);
                self.b.seal_block(else_block);
                self.body(&branch.else_body)?;
                let args = block_args(&self.side_args(phis, false)?);
                self.b.ins().jump(join, &args);
                self.b.switch_to_block(join);
                self.b.seal_block(join);
                for (phi, cv) in phis.iter().zip(self.unflatten(phis, &params)) {
                    self.vals[phi.index()] = Some(cv);
                }
            }
            CV::T(t) => {
                let then_block = self.b.create_block();
                let mid = self.b.create_block();
                let else_block = self.b.create_block();
                let join = self.b.create_block();
                let mid_a = self.add_params(mid, phis);
                let join_a = self.add_params(join, phis);
                let join_b = self.add_params(join, phis);
                let run_then = self.b.ins().icmp_imm_u(IntCC::NotEqual, t, 0);
                let run_else = self.b.ins().icmp_imm_u(IntCC::NotEqual, t, 1);
                let dummies = block_args(&self.dummy_args(phis));
                self.b.ins().brif(run_then, then_block, &[], mid, &dummies);
                self.b.switch_to_block(then_block);
                self.b.seal_block(then_block);
                self.body(&branch.then_body)?;
                let a = block_args(&self.side_args(phis, true)?);
                self.b.ins().jump(mid, &a);
                self.b.switch_to_block(mid);
                self.b.seal_block(mid);
                let mut pass: Vec<ir::Value> = mid_a.clone();
                pass.extend(self.dummy_args(phis));
                let pass = block_args(&pass);
                self.b.ins().brif(run_else, else_block, &[], join, &pass);
                self.b.switch_to_block(else_block);
                self.b.seal_block(else_block);
                self.body(&branch.else_body)?;
                let mut ab: Vec<ir::Value> = mid_a.clone();
                ab.extend(self.side_args(phis, false)?);
                let ab = block_args(&ab);
                self.b.ins().jump(join, &ab);
                self.b.switch_to_block(join);
                self.b.seal_block(join);
                let both = self.b.ins().icmp_imm_u(IntCC::Equal, t, 2);
                let only_then = self.b.ins().icmp_imm_u(IntCC::Equal, t, 1);
                let av = self.unflatten(phis, &join_a);
                let bv = self.unflatten(phis, &join_b);
                for ((phi, a), bb) in phis.iter().zip(av).zip(bv) {
                    let h = self.hull(a, bb)?;
                    let one = self.select_cv(only_then, a, bb)?;
                    let m = self.select_cv(both, h, one)?;
                    self.vals[phi.index()] = Some(m);
                }
            }
            _ => return Err(format!("the condition {} is not a boolean", branch.cond)),
        }
        Ok(())
    }

    // ---------------------------------------------------------------------------------
    // Conversions between representations.

    fn isnan(&mut self, x: ir::Value) -> ir::Value {
        self.b.ins().fcmp(FloatCC::Unordered, x, x)
    }

    /// `Interval::point(x)`: NaN gives `NAN_ONLY` = `[0, 0]` flagged.
    fn promote_f(&mut self, x: ir::Value) -> Iv {
        let nan = self.isnan(x);
        let zero = self.f32c(0.0);
        let lo = self.b.ins().select(nan, zero, x);
        Iv { lo, hi: lo, nan }
    }

    fn to_iv(&mut self, v: CV) -> Result<Iv, String> {
        match v {
            CV::F(x) => Ok(self.promote_f(x)),
            CV::I(i) => Ok(i),
            _ => Err("expected a float".into()),
        }
    }

    fn to_box(&mut self, v: CV) -> Result<[Iv; 3], String> {
        match v {
            CV::V(x) => Ok(x.map(|c| self.promote_f(c))),
            CV::X(x) => Ok(x),
            _ => Err("expected a vector".into()),
        }
    }

    fn to_tri(&mut self, v: CV) -> Result<ir::Value, String> {
        match v {
            CV::B(b) | CV::T(b) => Ok(b),
            _ => Err("expected a boolean".into()),
        }
    }

    fn convert(&mut self, v: CV, r: Repr) -> Result<CV, String> {
        Ok(match (v, r) {
            (CV::F(_), Repr::F) | (CV::V(_), Repr::V) | (CV::B(_), Repr::B) | (CV::I(_), Repr::I) | (CV::X(_), Repr::X) | (CV::T(_), Repr::T) => v,
            (_, Repr::I) => CV::I(self.to_iv(v)?),
            (_, Repr::X) => CV::X(self.to_box(v)?),
            (_, Repr::T) => CV::T(self.to_tri(v)?),
            _ => return Err(format!("cannot merge {v:?} into {r:?}")),
        })
    }

    fn hull_iv(&mut self, a: Iv, b: Iv) -> Iv {
        let lt = self.b.ins().fcmp(FloatCC::LessThan, b.lo, a.lo);
        let lo = self.b.ins().select(lt, b.lo, a.lo);
        let gt = self.b.ins().fcmp(FloatCC::GreaterThan, b.hi, a.hi);
        let hi = self.b.ins().select(gt, b.hi, a.hi);
        let nan = self.b.ins().bor(a.nan, b.nan);
        Iv { lo, hi, nan }
    }

    fn hull(&mut self, a: CV, b: CV) -> Result<CV, String> {
        Ok(match (a, b) {
            (CV::I(x), CV::I(y)) => CV::I(self.hull_iv(x, y)),
            (CV::X(x), CV::X(y)) => CV::X([0, 1, 2].map(|c| self.hull_iv(x[c], y[c]))),
            (CV::T(x), CV::T(y)) => {
                let eq = self.b.ins().icmp(IntCC::Equal, x, y);
                let two = self.i8c(2);
                CV::T(self.b.ins().select(eq, x, two))
            }
            _ => return Err("a phi on a tri condition is not lifted".into()),
        })
    }

    fn sel_iv(&mut self, c: ir::Value, a: Iv, b: Iv) -> Iv {
        Iv { lo: self.b.ins().select(c, a.lo, b.lo), hi: self.b.ins().select(c, a.hi, b.hi), nan: self.b.ins().select(c, a.nan, b.nan) }
    }

    fn select_cv(&mut self, c: ir::Value, a: CV, b: CV) -> Result<CV, String> {
        Ok(match (a, b) {
            (CV::I(x), CV::I(y)) => CV::I(self.sel_iv(c, x, y)),
            (CV::X(x), CV::X(y)) => CV::X([0, 1, 2].map(|k| self.sel_iv(c, x[k], y[k]))),
            (CV::T(x), CV::T(y)) => CV::T(self.b.ins().select(c, x, y)),
            _ => return Err("mismatched phi sides".into()),
        })
    }

    // ---------------------------------------------------------------------------------
    // Instructions.

    fn def(&mut self, v: Value) -> Result<CV, String> {
        let inst = self.program.inst(v).clone();
        let lifted = self.lifted(v);
        match inst {
            Inst::Input(input) => Ok(self.input(input, lifted)),
            Inst::Param(index) => Ok(self.param(index)),
            Inst::Phi { .. } => Err(format!("{v}: a phi outside an if's phis")),
            _ => {
                let ops: Result<Vec<CV>, String> = inst.operands().iter().map(|o| self.get(*o)).collect();
                let ops = ops?;
                if lifted { self.lifted_inst(&inst, &ops) } else { self.point_inst(&inst, &ops) }
            }
        }
    }

    fn input(&mut self, input: Input, lifted: bool) -> CV {
        let base = input_base(input);
        let n = if input.ty() == Ty::Float { 1 } else { 3 };
        let inputs = self.inputs;
        let comps: Vec<CV> = (0..n)
            .map(|c| {
                let k = base + c;
                match (self.mode, lifted) {
                    (Mode::S1, _) => CV::F(self.load_f(inputs, point_inputs_offset(k) as i32)),
                    (Mode::S2, false) => CV::F(self.load_f(inputs, 4 * k as i32)),
                    (Mode::S2, true) => {
                        // Only L is lifted in s2: its box follows the point inputs.
                        let off = (POINT_INPUTS + 3 * c) as i32 * 4;
                        CV::I(self.load_iv_f32(inputs, off))
                    }
                    (Mode::S3, true) => CV::I(self.load_iv_f32(inputs, (3 * k) as i32 * 4)),
                    (Mode::S3, false) => CV::F(self.load_f(inputs, (3 * k) as i32 * 4)),
                }
            })
            .collect();
        match (n, comps.as_slice()) {
            (1, [c]) => *c,
            (_, [CV::F(x), CV::F(y), CV::F(z)]) => CV::V([*x, *y, *z]),
            (_, [CV::I(x), CV::I(y), CV::I(z)]) => CV::X([*x, *y, *z]),
            _ => unreachable!("inputs have one or three components of one kind"),
        }
    }

    /// An interval stored as three f32: `lo, hi, nan` (nan is 0.0 or 1.0).
    fn load_iv_f32(&mut self, base: ir::Value, off: i32) -> Iv {
        let lo = self.load_f(base, off);
        let hi = self.load_f(base, off + 4);
        let flag = self.load_f(base, off + 8);
        let zero = self.f32c(0.0);
        let nan = self.b.ins().fcmp(FloatCC::NotEqual, flag, zero);
        Iv { lo, hi, nan }
    }

    fn param(&mut self, index: u32) -> CV {
        let params = self.params;
        let base = 12 * index as i32;
        match self.program.params.get(index as usize).map(|p| p.ty) {
            Some(Ty::Float) => CV::F(self.load_f(params, base)),
            _ => CV::V([0, 1, 2].map(|c| self.load_f(params, base + 4 * c))),
        }
    }

    fn point_unary(&mut self, op: UnOp, x: ir::Value) -> Result<ir::Value, String> {
        Ok(match op {
            UnOp::Neg => self.b.ins().fneg(x),
            UnOp::Abs => self.b.ins().fabs(x),
            UnOp::Floor => self.b.ins().floor(x),
            UnOp::Ceil => self.b.ins().ceil(x),
            UnOp::Sqrt => self.b.ins().sqrt(x),
            UnOp::Sq => self.b.ins().fmul(x, x),
            UnOp::Sign => {
                let zero = self.f32c(0.0);
                let one = self.f32c(1.0);
                let m1 = self.f32c(-1.0);
                let gt = self.b.ins().fcmp(FloatCC::GreaterThan, x, zero);
                let lt = self.b.ins().fcmp(FloatCC::LessThan, x, zero);
                let neg = self.b.ins().select(lt, m1, zero);
                self.b.ins().select(gt, one, neg)
            }
            UnOp::Exp => self.call1("rt_exp_f", &[x])?,
            UnOp::Log => self.call1("rt_log_f", &[x])?,
            UnOp::Sin => self.call1("rt_sin_f", &[x])?,
            UnOp::Cos => self.call1("rt_cos_f", &[x])?,
            UnOp::Tan => self.call1("rt_tan_f", &[x])?,
            UnOp::Asin => self.call1("rt_asin_f", &[x])?,
            UnOp::Acos => self.call1("rt_acos_f", &[x])?,
            UnOp::Atan => self.call1("rt_atan_f", &[x])?,
        })
    }

    fn point_binary(&mut self, op: BinOp, a: ir::Value, b: ir::Value) -> Result<ir::Value, String> {
        Ok(match op {
            BinOp::Add => self.b.ins().fadd(a, b),
            BinOp::Sub => self.b.ins().fsub(a, b),
            BinOp::Mul => self.b.ins().fmul(a, b),
            BinOp::Div => self.b.ins().fdiv(a, b),
            // minNum as Rust's f32::min compiles: b if b < a, else a; b if a is NaN.
            BinOp::Min => {
                let lt = self.b.ins().fcmp(FloatCC::LessThan, b, a);
                let m = self.b.ins().select(lt, b, a);
                let an = self.isnan(a);
                self.b.ins().select(an, b, m)
            }
            BinOp::Max => {
                let gt = self.b.ins().fcmp(FloatCC::GreaterThan, b, a);
                let m = self.b.ins().select(gt, b, a);
                let an = self.isnan(a);
                self.b.ins().select(an, b, m)
            }
            BinOp::Mod => {
                let q = self.b.ins().fdiv(a, b);
                let q = self.b.ins().floor(q);
                let p = self.b.ins().fmul(b, q);
                self.b.ins().fsub(a, p)
            }
            BinOp::Pow => self.call1("rt_pow_ff", &[a, b])?,
            BinOp::Atan2 => self.call1("rt_atan2_ff", &[a, b])?,
            BinOp::Step => {
                // step(edge = a, x = b) = b < a ? 0 : 1
                let lt = self.b.ins().fcmp(FloatCC::LessThan, b, a);
                let zero = self.f32c(0.0);
                let one = self.f32c(1.0);
                self.b.ins().select(lt, zero, one)
            }
        })
    }

    fn len_f64(&mut self, v: [ir::Value; 3]) -> ir::Value {
        let d = v.map(|c| self.b.ins().fpromote(types::F64, c));
        let x2 = self.b.ins().fmul(d[0], d[0]);
        let y2 = self.b.ins().fmul(d[1], d[1]);
        let z2 = self.b.ins().fmul(d[2], d[2]);
        let s = self.b.ins().fadd(x2, y2);
        let s = self.b.ins().fadd(s, z2);
        self.b.ins().sqrt(s)
    }

    fn point_inst(&mut self, inst: &Inst, ops: &[CV]) -> Result<CV, String> {
        use CV::{B, F, V};
        Ok(match (inst, ops) {
            (Inst::Const(x), _) => F(self.f32c(*x)),
            (Inst::ConstVec(x), _) => V(x.map(|c| self.f32c(c))),
            (Inst::ConstBool(b), _) => B(self.i8c(*b as i64)),
            (Inst::Unary(op, _), [F(x)]) => F(self.point_unary(*op, *x)?),
            (Inst::Unary(op, _), [V(x)]) => V([self.point_unary(*op, x[0])?, self.point_unary(*op, x[1])?, self.point_unary(*op, x[2])?]),
            (Inst::Binary(op, ..), [F(a), F(b)]) => F(self.point_binary(*op, *a, *b)?),
            (Inst::Binary(op, ..), [V(a), V(b)]) => {
                V([self.point_binary(*op, a[0], b[0])?, self.point_binary(*op, a[1], b[1])?, self.point_binary(*op, a[2], b[2])?])
            }
            (Inst::Smoothstep(..), [F(a), F(b), F(x)]) => F(self.call1("rt_smoothstep_fff", &[*a, *b, *x])?),
            (Inst::Smoothstep(..), [V(a), V(b), V(x)]) => {
                let mut r = [a[0]; 3];
                for k in 0..3 {
                    r[k] = self.call1("rt_smoothstep_fff", &[a[k], b[k], x[k]])?;
                }
                V(r)
            }
            (Inst::Length(_), [V(v)]) => {
                let l = self.len_f64(*v);
                F(self.b.ins().fdemote(types::F32, l))
            }
            (Inst::Normalize(_), [V(v)]) => {
                let l = self.len_f64(*v);
                let zero64 = self.b.ins().f64const(0.0);
                let is0 = self.b.ins().fcmp(FloatCC::Equal, l, zero64);
                let zero = self.f32c(0.0);
                V(v.map(|c| {
                    let d = self.b.ins().fpromote(types::F64, c);
                    let q = self.b.ins().fdiv(d, l);
                    let q = self.b.ins().fdemote(types::F32, q);
                    self.b.ins().select(is0, zero, q)
                }))
            }
            (Inst::Noise(_), [F(x)]) => F(self.call1("rt_noise_f", &[*x])?),
            (Inst::Noise(_), [V(v)]) => F(self.call1("rt_noise_v", v)?),
            (Inst::VNoise(_), [V(v)]) => V(self.call_vec("rt_vnoise_v", v.to_vec())?),
            (Inst::Texture(index, ..), [F(s), F(t)]) => {
                let idx = self.b.ins().iconst(types::I32, *index as i64);
                V(self.call_vec("rt_texture_ff", vec![self.textures, idx, *s, *t])?)
            }
            (Inst::MakeVec(..), [F(x), F(y), F(z)]) => V([*x, *y, *z]),
            (Inst::Extract(_, k), [V(v)]) => F(v[(*k as usize).min(2)]),
            (Inst::Splat(_), [F(x)]) => V([*x; 3]),
            (Inst::Assume(..), [F(x)]) => F(*x),
            (Inst::Cmp(op, ..), [F(a), F(b)]) => {
                let cc = match op {
                    CmpOp::Lt => FloatCC::LessThan,
                    CmpOp::Le => FloatCC::LessThanOrEqual,
                    CmpOp::Gt => FloatCC::GreaterThan,
                    CmpOp::Ge => FloatCC::GreaterThanOrEqual,
                    CmpOp::Eq => FloatCC::Equal,
                    CmpOp::Ne => FloatCC::NotEqual,
                };
                B(self.b.ins().fcmp(cc, *a, *b))
            }
            (Inst::BoolOp(BoolOp::And, ..), [B(a), B(b)]) => B(self.b.ins().band(*a, *b)),
            (Inst::BoolOp(BoolOp::Or, ..), [B(a), B(b)]) => B(self.b.ins().bor(*a, *b)),
            (Inst::Not(_), [B(a)]) => B(self.b.ins().bxor_imm_u(*a, 1)),
            _ => return Err(format!("cannot compile {inst:?} on these operands")),
        })
    }

    fn call_vec(&mut self, name: &'static str, mut args: Vec<ir::Value>) -> Result<[ir::Value; 3], String> {
        let out = self.slot_addr();
        args.push(out);
        self.call(name, &args)?;
        Ok([0, 1, 2].map(|c| self.load_f(out, 4 * c)))
    }

    fn iv_args(i: Iv, args: &mut Vec<ir::Value>) {
        args.extend([i.lo, i.hi, i.nan]);
    }

    fn ival_unary(&mut self, op: UnOp, x: Iv) -> Result<Iv, String> {
        if op == UnOp::Neg {
            // Exact and tiny: -hi, -lo.
            return Ok(Iv { lo: self.b.ins().fneg(x.hi), hi: self.b.ins().fneg(x.lo), nan: x.nan });
        }
        let name = match op {
            UnOp::Neg => "rt_neg_i",
            UnOp::Abs => "rt_abs_i",
            UnOp::Floor => "rt_floor_i",
            UnOp::Ceil => "rt_ceil_i",
            UnOp::Sign => "rt_sign_i",
            UnOp::Sqrt => "rt_sqrt_i",
            UnOp::Exp => "rt_exp_i",
            UnOp::Log => "rt_log_i",
            UnOp::Sin => "rt_sin_i",
            UnOp::Cos => "rt_cos_i",
            UnOp::Tan => "rt_tan_i",
            UnOp::Asin => "rt_asin_i",
            UnOp::Acos => "rt_acos_i",
            UnOp::Atan => "rt_atan_i",
            UnOp::Sq => "rt_sq_i",
        };
        self.call_iv(name, vec![x.lo, x.hi, x.nan])
    }

    /// `f32::next_up` in 11 instructions (checked exhaustively against Rust in the toolchain
    /// notes): step the bits towards +inf; ±0 -> the smallest subnormal; +inf and NaN stay.
    fn next_up(&mut self, x: ir::Value) -> ir::Value {
        let bits = self.b.ins().bitcast(types::I32, MemFlagsData::new(), x);
        let sign = self.b.ins().sshr_imm_u(bits, 31);
        let step = self.b.ins().bor_imm_u(sign, 1);
        let r = self.b.ins().iadd(bits, step);
        let zero = self.f32c(0.0);
        let is0 = self.b.ins().fcmp(FloatCC::Equal, x, zero);
        let tiny = self.b.ins().iconst(types::I32, 1);
        let r = self.b.ins().select(is0, tiny, r);
        let inf = self.f32c(f32::INFINITY);
        let keep = self.b.ins().fcmp(FloatCC::UnorderedOrEqual, x, inf);
        let r = self.b.ins().select(keep, bits, r);
        self.b.ins().bitcast(types::F32, MemFlagsData::new(), r)
    }

    fn next_down(&mut self, x: ir::Value) -> ir::Value {
        let n = self.b.ins().fneg(x);
        let u = self.next_up(n);
        self.b.ins().fneg(u)
    }

    /// The TwoSum error of `a + b` (as `shadecut_runtime::two_sum`, operation for operation).
    fn two_sum_err(&mut self, a: ir::Value, b: ir::Value, s: ir::Value) -> ir::Value {
        let bb = self.b.ins().fsub(s, a);
        let t = self.b.ins().fsub(s, bb);
        let t = self.b.ins().fsub(a, t);
        let u = self.b.ins().fsub(b, bb);
        self.b.ins().fadd(t, u)
    }

    /// Interval `a + b` or `a - b`, inline when every bound is finite (then `ival::add` is
    /// exactly: round-to-nearest sums, stepped one ulp outward when TwoSum says inexact, NaN
    /// flag the union), through the runtime otherwise (the infinite cases).
    fn inline_add(&mut self, a: Iv, b: Iv, sub: bool) -> Result<Iv, String> {
        self.finite_fast_path(a, b, if sub { "rt_sub_ii" } else { "rt_add_ii" }, |g| {
            let (blo, bhi) = if sub { (g.b.ins().fneg(b.hi), g.b.ins().fneg(b.lo)) } else { (b.lo, b.hi) };
            let zero = g.f32c(0.0);
            let s_lo = g.b.ins().fadd(a.lo, blo);
            let e_lo = g.two_sum_err(a.lo, blo, s_lo);
            let keep_lo = g.b.ins().fcmp(FloatCC::GreaterThanOrEqual, e_lo, zero);
            let down = g.next_down(s_lo);
            let lo = g.b.ins().select(keep_lo, s_lo, down);
            let s_hi = g.b.ins().fadd(a.hi, bhi);
            let e_hi = g.two_sum_err(a.hi, bhi, s_hi);
            let keep_hi = g.b.ins().fcmp(FloatCC::LessThanOrEqual, e_hi, zero);
            let up = g.next_up(s_hi);
            let hi = g.b.ins().select(keep_hi, s_hi, up);
            let nan = g.b.ins().bor(a.nan, b.nan);
            Ok(Iv { lo, hi, nan })
        })
    }

    /// `ival::min` / `ival::max` inline: componentwise minNum/maxNum of the bounds (as
    /// `point_binary`, Rust's `f32::min`/`max`), then the hull with the other side when one
    /// side may be NaN, NaN flag only when both may be.
    fn inline_min_max(&mut self, op: BinOp, a: Iv, b: Iv) -> Result<Iv, String> {
        let lo = self.point_binary(op, a.lo, b.lo)?;
        let hi = self.point_binary(op, a.hi, b.hi)?;
        let zero = self.i8c(0);
        let r = Iv { lo, hi, nan: zero };
        let h = self.hull_iv(r, b);
        let r = Iv { lo: self.b.ins().select(a.nan, h.lo, r.lo), hi: self.b.ins().select(a.nan, h.hi, r.hi), nan: zero };
        let h = self.hull_iv(r, a);
        let lo = self.b.ins().select(b.nan, h.lo, r.lo);
        let hi = self.b.ins().select(b.nan, h.hi, r.hi);
        let nan = self.b.ins().band(a.nan, b.nan);
        Ok(Iv { lo, hi, nan })
    }

    /// `ival::lt` (`strict`) or `ival::le` inline: true when `a.hi < b.lo` (`<=`), false when
    /// `a.lo >= b.hi` (`>`), else both; a possible NaN turns true into both.
    fn inline_lt_le(&mut self, a: Iv, b: Iv, strict: bool) -> ir::Value {
        let (tc, fc) = if strict { (FloatCC::LessThan, FloatCC::GreaterThanOrEqual) } else { (FloatCC::LessThanOrEqual, FloatCC::GreaterThan) };
        let t = self.b.ins().fcmp(tc, a.hi, b.lo);
        let f = self.b.ins().fcmp(fc, a.lo, b.hi);
        let nan = self.b.ins().bor(a.nan, b.nan);
        let (c0, c1, c2) = (self.i8c(0), self.i8c(1), self.i8c(2));
        let tv = self.b.ins().select(nan, c2, c1);
        let r = self.b.ins().select(f, c0, c2);
        self.b.ins().select(t, tv, r)
    }

    /// `ival::eq` inline (`ne` is its tri negation): false when disjoint, true when both are
    /// the same point (both if NaN is possible), else both.
    fn inline_eq(&mut self, a: Iv, b: Iv, ne: bool) -> ir::Value {
        let d1 = self.b.ins().fcmp(FloatCC::LessThan, a.hi, b.lo);
        let d2 = self.b.ins().fcmp(FloatCC::LessThan, b.hi, a.lo);
        let disjoint = self.b.ins().bor(d1, d2);
        let pa = self.b.ins().fcmp(FloatCC::Equal, a.lo, a.hi);
        let pb = self.b.ins().fcmp(FloatCC::Equal, b.lo, b.hi);
        let pab = self.b.ins().fcmp(FloatCC::Equal, a.lo, b.lo);
        let same = self.b.ins().band(pa, pb);
        let same = self.b.ins().band(same, pab);
        let nan = self.b.ins().bor(a.nan, b.nan);
        let (yes, no) = if ne { (0, 1) } else { (1, 0) };
        let (cy, cn, c2) = (self.i8c(yes), self.i8c(no), self.i8c(2));
        let tv = self.b.ins().select(nan, c2, cy);
        let r = self.b.ins().select(same, tv, c2);
        self.b.ins().select(disjoint, cn, r)
    }

    /// Interval `a * b` inline when every bound is finite (then `ival::mul` is exactly: the
    /// four exact f64 products, their min and max folded in the same order, converted outward
    /// to f32, NaN flag the union), through the runtime otherwise (`0 * inf` and overflow
    /// cases).
    fn inline_mul(&mut self, a: Iv, b: Iv) -> Result<Iv, String> {
        self.finite_fast_path(a, b, "rt_mul_ii", |g| {
            let ext = |g: &mut Self, x: ir::Value| g.b.ins().fpromote(types::F64, x);
            let (al, ah, bl, bh) = (ext(g, a.lo), ext(g, a.hi), ext(g, b.lo), ext(g, b.hi));
            let mut lo = None;
            let mut hi = None;
            for (x, y) in [(al, bl), (al, bh), (ah, bl), (ah, bh)] {
                let p = g.b.ins().fmul(x, y);
                lo = Some(match lo {
                    None => p,
                    Some(l) => {
                        let lt = g.b.ins().fcmp(FloatCC::LessThan, p, l);
                        g.b.ins().select(lt, p, l)
                    }
                });
                hi = Some(match hi {
                    None => p,
                    Some(h) => {
                        let gt = g.b.ins().fcmp(FloatCC::GreaterThan, p, h);
                        g.b.ins().select(gt, p, h)
                    }
                });
            }
            let (lo, hi) = (lo.ok_or("no products")?, hi.ok_or("no products")?);
            // down_f64 / up_f64: round to nearest, then one step outward if that went inward.
            let rl = g.b.ins().fdemote(types::F32, lo);
            let rl64 = g.b.ins().fpromote(types::F64, rl);
            let inward = g.b.ins().fcmp(FloatCC::GreaterThan, rl64, lo);
            let dn = g.next_down(rl);
            let lo = g.b.ins().select(inward, dn, rl);
            let rh = g.b.ins().fdemote(types::F32, hi);
            let rh64 = g.b.ins().fpromote(types::F64, rh);
            let inward = g.b.ins().fcmp(FloatCC::LessThan, rh64, hi);
            let up = g.next_up(rh);
            let hi = g.b.ins().select(inward, up, rh);
            let nan = g.b.ins().bor(a.nan, b.nan);
            Ok(Iv { lo, hi, nan })
        })
    }

    /// Emits `fast` (which may assume every bound of `a` and `b` is finite) behind a check of
    /// exactly that, and the runtime call `name` otherwise; returns the merged result.
    fn finite_fast_path(&mut self, a: Iv, b: Iv, name: &'static str, fast: impl FnOnce(&mut Self) -> Result<Iv, String>) -> Result<Iv, String> {
        let inf = self.f32c(f32::INFINITY);
        let mut all = None;
        for x in [a.lo, a.hi, b.lo, b.hi] {
            let m = self.b.ins().fabs(x);
            let f = self.b.ins().fcmp(FloatCC::LessThan, m, inf);
            all = Some(match all {
                None => f,
                Some(acc) => self.b.ins().band(acc, f),
            });
        }
        let all = all.ok_or("no bounds")?;
        let fast_block = self.b.create_block();
        let slow = self.b.create_block();
        let join = self.b.create_block();
        let lo_p = self.b.append_block_param(join, types::F32);
        let hi_p = self.b.append_block_param(join, types::F32);
        let nan_p = self.b.append_block_param(join, types::I8);
        self.b.ins().brif(all, fast_block, &[], slow, &[]);
        self.b.set_cold_block(slow);

        self.b.switch_to_block(fast_block);
        self.b.seal_block(fast_block);
        let r = fast(self)?;
        self.b.ins().jump(join, &block_args(&[r.lo, r.hi, r.nan]));

        self.b.switch_to_block(slow);
        self.b.seal_block(slow);
        let mut args = Vec::with_capacity(7);
        Self::iv_args(a, &mut args);
        Self::iv_args(b, &mut args);
        let r = self.call_iv(name, args)?;
        self.b.ins().jump(join, &block_args(&[r.lo, r.hi, r.nan]));

        self.b.switch_to_block(join);
        self.b.seal_block(join);
        Ok(Iv { lo: lo_p, hi: hi_p, nan: nan_p })
    }

    fn ival_binary(&mut self, op: BinOp, a: Iv, b: Iv) -> Result<Iv, String> {
        if self.inline && matches!(op, BinOp::Add | BinOp::Sub) {
            return self.inline_add(a, b, op == BinOp::Sub);
        }
        if self.inline && op == BinOp::Mul {
            return self.inline_mul(a, b);
        }
        if matches!(op, BinOp::Min | BinOp::Max) {
            return self.inline_min_max(op, a, b);
        }
        let name = match op {
            BinOp::Add => "rt_add_ii",
            BinOp::Sub => "rt_sub_ii",
            BinOp::Mul => "rt_mul_ii",
            BinOp::Div => "rt_div_ii",
            BinOp::Min | BinOp::Max => unreachable!("inlined above"),
            BinOp::Mod => "rt_mod_ii",
            BinOp::Pow => "rt_pow_ii",
            BinOp::Atan2 => "rt_atan2_ii",
            BinOp::Step => "rt_step_ii",
        };
        let mut args = Vec::with_capacity(7);
        Self::iv_args(a, &mut args);
        Self::iv_args(b, &mut args);
        self.call_iv(name, args)
    }

    fn box_args(x: [Iv; 3]) -> Vec<ir::Value> {
        let mut args = Vec::with_capacity(10);
        for c in x {
            Self::iv_args(c, &mut args);
        }
        args
    }

    fn is_vec(v: &CV) -> bool {
        matches!(v, CV::V(_) | CV::X(_))
    }

    fn lifted_inst(&mut self, inst: &Inst, ops: &[CV]) -> Result<CV, String> {
        Ok(match inst {
            Inst::Unary(op, _) => {
                if Self::is_vec(&ops[0]) {
                    let x = self.to_box(ops[0])?;
                    CV::X([self.ival_unary(*op, x[0])?, self.ival_unary(*op, x[1])?, self.ival_unary(*op, x[2])?])
                } else {
                    let x = self.to_iv(ops[0])?;
                    CV::I(self.ival_unary(*op, x)?)
                }
            }
            Inst::Binary(op, ..) => {
                if Self::is_vec(&ops[0]) {
                    let (a, b) = (self.to_box(ops[0])?, self.to_box(ops[1])?);
                    CV::X([self.ival_binary(*op, a[0], b[0])?, self.ival_binary(*op, a[1], b[1])?, self.ival_binary(*op, a[2], b[2])?])
                } else {
                    let (a, b) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
                    CV::I(self.ival_binary(*op, a, b)?)
                }
            }
            Inst::Smoothstep(..) => {
                if Self::is_vec(&ops[0]) {
                    let (a, b, x) = (self.to_box(ops[0])?, self.to_box(ops[1])?, self.to_box(ops[2])?);
                    let mut r = Vec::new();
                    for k in 0..3 {
                        let mut args = Vec::new();
                        for i in [a[k], b[k], x[k]] {
                            Self::iv_args(i, &mut args);
                        }
                        r.push(self.call_iv("rt_smoothstep_iii", args)?);
                    }
                    CV::X([r[0], r[1], r[2]])
                } else {
                    let mut args = Vec::new();
                    for o in &ops[..3] {
                        let i = self.to_iv(*o)?;
                        Self::iv_args(i, &mut args);
                    }
                    CV::I(self.call_iv("rt_smoothstep_iii", args)?)
                }
            }
            Inst::Length(_) => {
                let x = self.to_box(ops[0])?;
                CV::I(self.call_iv("rt_length_b", Self::box_args(x))?)
            }
            Inst::Normalize(_) => {
                let x = self.to_box(ops[0])?;
                CV::X(self.call_box("rt_normalize_b", Self::box_args(x))?)
            }
            Inst::Noise(_) => {
                if Self::is_vec(&ops[0]) {
                    let x = self.to_box(ops[0])?;
                    CV::I(self.call_iv("rt_noise_b", Self::box_args(x))?)
                } else {
                    let x = self.to_iv(ops[0])?;
                    CV::I(self.call_iv("rt_noise_i", vec![x.lo, x.hi, x.nan])?)
                }
            }
            Inst::VNoise(_) => {
                let x = self.to_box(ops[0])?;
                CV::X(self.call_box("rt_vnoise_b", Self::box_args(x))?)
            }
            Inst::Texture(index, ..) => {
                let (s, t) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
                let idx = self.b.ins().iconst(types::I32, *index as i64);
                let mut args = vec![self.textures, idx];
                Self::iv_args(s, &mut args);
                Self::iv_args(t, &mut args);
                CV::X(self.call_box("rt_texture_ii", args)?)
            }
            Inst::MakeVec(..) => CV::X([self.to_iv(ops[0])?, self.to_iv(ops[1])?, self.to_iv(ops[2])?]),
            Inst::Extract(_, k) => CV::I(self.to_box(ops[0])?[(*k as usize).min(2)]),
            Inst::Splat(_) => CV::X([self.to_iv(ops[0])?; 3]),
            Inst::Assume(_, lo, hi) => {
                let x = self.to_iv(ops[0])?;
                let range = Iv { lo: self.f32c(*lo), hi: self.f32c(*hi), nan: self.i8c(0) };
                let mut args = Vec::with_capacity(7);
                Self::iv_args(x, &mut args);
                Self::iv_args(range, &mut args);
                CV::I(self.call_iv("rt_assume_ii", args)?)
            }
            Inst::Cmp(op, ..) => {
                let (a, b) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
                CV::T(match op {
                    CmpOp::Lt => self.inline_lt_le(a, b, true),
                    CmpOp::Le => self.inline_lt_le(a, b, false),
                    CmpOp::Gt => self.inline_lt_le(b, a, true),
                    CmpOp::Ge => self.inline_lt_le(b, a, false),
                    CmpOp::Eq => self.inline_eq(a, b, false),
                    CmpOp::Ne => self.inline_eq(a, b, true),
                })
            }
            Inst::BoolOp(op, ..) => {
                let (a, b) = (self.to_tri(ops[0])?, self.to_tri(ops[1])?);
                // and: a true -> b; b true -> a; else false if either is, else both.
                // or:  mirror with false and true swapped.
                let (unit, absorb) = match op {
                    BoolOp::And => (1, 0),
                    BoolOp::Or => (0, 1),
                };
                let a_unit = self.b.ins().icmp_imm_u(IntCC::Equal, a, unit);
                let b_unit = self.b.ins().icmp_imm_u(IntCC::Equal, b, unit);
                let a_abs = self.b.ins().icmp_imm_u(IntCC::Equal, a, absorb);
                let b_abs = self.b.ins().icmp_imm_u(IntCC::Equal, b, absorb);
                let any_abs = self.b.ins().bor(a_abs, b_abs);
                let absorbing = self.i8c(absorb);
                let both = self.i8c(2);
                let r = self.b.ins().select(any_abs, absorbing, both);
                let r = self.b.ins().select(b_unit, a, r);
                CV::T(self.b.ins().select(a_unit, b, r))
            }
            Inst::Not(_) => {
                let a = self.to_tri(ops[0])?;
                let is_both = self.b.ins().icmp_imm_u(IntCC::Equal, a, 2);
                let flipped = self.b.ins().bxor_imm_u(a, 1);
                CV::T(self.b.ins().select(is_both, a, flipped))
            }
            Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_) | Inst::Input(_) | Inst::Param(_) | Inst::Phi { .. } => {
                return Err(format!("{inst:?} cannot be lifted"));
            }
        })
    }
}

fn flatten(cv: CV, out: &mut Vec<ir::Value>) {
    match cv {
        CV::F(x) | CV::B(x) | CV::T(x) => out.push(x),
        CV::V(v) => out.extend(v),
        CV::I(i) => out.extend([i.lo, i.hi, i.nan]),
        CV::X(x) => {
            for i in x {
                out.extend([i.lo, i.hi, i.nan]);
            }
        }
    }
}

fn unflatten(r: Repr, p: &[ir::Value]) -> CV {
    let iv = |k: usize| Iv { lo: p[k], hi: p[k + 1], nan: p[k + 2] };
    match r {
        Repr::F => CV::F(p[0]),
        Repr::V => CV::V([p[0], p[1], p[2]]),
        Repr::B => CV::B(p[0]),
        Repr::T => CV::T(p[0]),
        Repr::I => CV::I(iv(0)),
        Repr::X => CV::X([iv(0), iv(3), iv(6)]),
    }
}

fn block_args(values: &[ir::Value]) -> Vec<BlockArg> {
    values.iter().map(|&v| BlockArg::Value(v)).collect()
}
