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
//! Semantics are those of `interp`, bit for bit: point arithmetic is single IEEE
//! instructions (never fused), `min`/`max` are emulated as IEEE minNum/maxNum the way Rust's
//! `f32::min`/`max` compile on x86-64 (`a` is returned when `b` is not strictly smaller, `b`
//! when `a` is NaN), `length`/`normalize` are inlined in f64 in the order `point::` uses,
//! interval `min`/`max` and the comparisons are always inlined (a few compares and selects, as
//! `ival::min`/`max`/`lt`/`le`/`gt`/`ge`/`eq`/`ne`, NaN flags included). With
//! [`super::IntervalCode::Inline`] a bounding variant inlines the arithmetic of [`inline`]
//! (exact wherever it does not bail) and, when it bailed, returns what the same variant
//! compiled with calls computes (compiled on the first bail, `jit::fallback`). Everything
//! else calls `shadecut_runtime::abi`.
//!
//! By job: this module holds the entry point, the input layout and the calls into the runtime;
//! [`repr`] the value representation and conversions, [`control`] statements and ifs, [`point`]
//! the point ops, [`interval`] the interval ops, [`inline`] the inline interval arithmetic and
//! [`vector`] the inline `length` and `normalize`.

#![allow(clippy::wrong_self_convention, clippy::needless_range_loop)]

mod cluster;
mod control;
mod inline;
mod interval;
mod lanes;
mod point;
mod repr;
mod vector;

use std::collections::{HashMap, HashSet};

use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{self, AbiParam, InstBuilder, MemFlagsData, StackSlotData, StackSlotKind, types};
use cranelift_frontend::{FunctionBuilder, Variable};
use cranelift_module::{FuncId, Module};
use shadecut_runtime::abi::{self, AbiTy};

use crate::abi::{PointInputs, Variant};
use crate::ir::{Input, Program, Ty, Value};
use crate::lift::Lifting;

use repr::{CV, Iv};

pub use cluster::{Cluster, ClusterRole, HULLS_BASE};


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

/// What a fast path does when its inline arithmetic bailed.
#[derive(Clone, Copy, Debug)]
pub enum Fallback {
    /// Returns what `func` (the imported `jit::fallback` entry) gives when called with
    /// `context` (its `CallsFallback`'s address) and this function's arguments: the variant
    /// compiled with calls.
    Call { func: FuncId, context: i64 },
    /// Returns NaN bounds: for tests, which then see which evaluations the fast path kept.
    Nan,
}

/// The inline fast path's record of whether it left its exact domain (see [`inline`]).
#[derive(Clone, Copy)]
struct Bail {
    /// Set (`i8` 1) where an operation was not exact.
    flag: Variable,
    /// The sum of the widths of the bounds checked finite: not finite if one was not.
    widths: Variable,
}

pub struct Gen<'a, 'b, M: Module> {
    pub b: FunctionBuilder<'b>,
    pub module: &'a mut M,
    pub imports: &'a Imports,
    pub program: &'a Program,
    pub lifting: &'a Lifting,
    pub mode: Variant,
    vals: Vec<Option<CV>>,
    refs: HashMap<&'static str, ir::FuncRef>,
    inputs: ir::Value,
    params: ir::Value,
    textures: ir::Value,
    out: ir::Value,
    /// When emitting one of the cluster split's functions.
    cluster: Option<Cluster<'a>>,
    /// Whether the function applies the unit-input facts (`Gen::bounds_unit_inputs`).
    unit_inputs: bool,
    /// The values the function uses (`cluster::needed_values`); the others are not emitted.
    needed: Vec<bool>,
    slot: ir::StackSlot,
    ptr: ir::Type,
    /// The fast path's bail state (see [`inline`]); `None` in an all-calls function.
    bail: Option<Bail>,
    /// Bounds the fast path has checked finite where the code now is (see [`inline`]).
    finite: HashSet<ir::Value>,
    /// Bounds made by an infinity-aware inline op, which may well be infinite (see [`inline`]).
    maybe_infinite: HashSet<ir::Value>,
}

fn mem() -> MemFlagsData {
    MemFlagsData::trusted()
}

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    /// Emits the whole function: signature `(inputs, params, textures, out)`. With `fallback`
    /// it is the inline fast path, which returns what `fallback` gives whenever its inline
    /// arithmetic bailed; without, every interval op but a few calls the runtime.
    /// With `cluster`, one of the cluster split's functions instead (`cluster`).
    #[allow(clippy::too_many_arguments)]
    pub fn emit(b: FunctionBuilder<'b>, module: &'a mut M, imports: &'a Imports, program: &'a Program, lifting: &'a Lifting, fallback: Option<Fallback>, cluster: Option<Cluster<'a>>, unit_inputs: bool) -> Result<(), String> {
        let mode = lifting.variant;
        let ptr = module.target_config().pointer_type();
        let mut b = b;
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        b.seal_block(entry);
        let p = b.block_params(entry).to_vec();
        let slot = b.create_sized_stack_slot(StackSlotData::new(StackSlotKind::ExplicitSlot, 48, 4));
        let bail = fallback.map(|_| {
            let flag = b.declare_var(types::I8);
            let zero = b.ins().iconst(types::I8, 0);
            b.def_var(flag, zero);
            let widths = b.declare_var(types::F32);
            let zero = b.ins().f32const(0.0);
            b.def_var(widths, zero);
            Bail { flag, widths }
        });
        let mut g = Gen { b, module, imports, program, lifting, mode, vals: vec![None; program.values.len()], refs: HashMap::new(), inputs: p[0], params: p[1], textures: p[2], out: p[3], cluster, unit_inputs, needed: cluster::needed_values(program, cluster, unit_inputs), slot, ptr, bail, finite: HashSet::new(), maybe_infinite: HashSet::new() };
        g.body(&program.body)?;
        if cluster.is_some_and(|c| c.role == ClusterRole::Values) {
            // The frontier is stored where it is defined.
            g.b.ins().return_(&[]);
            g.b.seal_all_blocks();
            let config = g.module.target_config();
            g.b.finalize(config);
            return Ok(());
        }
        let result = g.get(program.result)?;
        let out = p[3];
        if let (Some(bail), Some(fallback)) = (bail, fallback) {
            // No check of the result itself: every inline value was exact where it was made
            // (see `inline`), and calls, merges and selects keep exactness.
            g.fall_back_if_bailed(bail, fallback, &p);
        }
        match (mode, result) {
            (Variant::S1, CV::F(x)) => g.store_color(out, [x; 3]),
            (Variant::S1, CV::V(v)) => g.store_color(out, v),
            (Variant::S1, _) => return Err("the result is not a colour".into()),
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

    /// When the bail flag is set: call the fallback on the same arguments and return;
    /// otherwise go on to store this function's result.
    fn fall_back_if_bailed(&mut self, bail: Bail, fallback: Fallback, args: &[ir::Value]) {
        let flag = self.b.use_var(bail.flag);
        // A bound checked finite was not (see `bail_unless_finite`).
        let sum = self.b.use_var(bail.widths);
        let inf = self.f32c(f32::INFINITY);
        let bad = self.b.ins().fcmp(FloatCC::UnorderedOrGreaterThanOrEqual, sum, inf);
        let flag = self.b.ins().bor(flag, bad);
        let slow = self.b.create_block();
        let fast = self.b.create_block();
        self.b.ins().brif(flag, slow, &[], fast, &[]);
        self.b.set_cold_block(slow);
        self.b.switch_to_block(slow);
        self.b.seal_block(slow);
        match fallback {
            Fallback::Call { func, context } => {
                let f = self.module.declare_func_in_func(func, self.b.func);
                let ctx = self.b.ins().iconst(self.ptr, context);
                self.b.ins().call(f, &[ctx, args[0], args[1], args[2], args[3]]);
            }
            Fallback::Nan => {
                let nan = self.f32c(f32::NAN);
                for k in 0..6 {
                    self.b.ins().store(mem(), nan, args[3], 4 * k);
                }
            }
        }
        self.b.ins().return_(&[]);
        self.b.switch_to_block(fast);
        self.b.seal_block(fast);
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
        self.lifting.is_lifted(v)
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

    fn call_vec(&mut self, name: &'static str, mut args: Vec<ir::Value>) -> Result<[ir::Value; 3], String> {
        let out = self.slot_addr();
        args.push(out);
        self.call(name, &args)?;
        Ok([0, 1, 2].map(|c| self.load_f(out, 4 * c)))
    }

    fn f32c(&mut self, x: f32) -> ir::Value {
        self.b.ins().f32const(x)
    }

    fn i8c(&mut self, x: i64) -> ir::Value {
        self.b.ins().iconst(types::I8, x)
    }

    // ---------------------------------------------------------------------------------
    // Inputs and parameters, in the layout of the module docs.

    fn input(&mut self, input: Input, lifted: bool) -> CV {
        let base = input_base(input);
        let n = if input.ty() == Ty::Float { 1 } else { 3 };
        let inputs = self.inputs;
        let comps: Vec<CV> = (0..n)
            .map(|c| {
                let k = base + c;
                match (self.mode, lifted) {
                    (Variant::S1, _) => CV::F(self.load_f(inputs, point_inputs_offset(k) as i32)),
                    (Variant::S2, false) => CV::F(self.load_f(inputs, 4 * k as i32)),
                    (Variant::S2, true) => {
                        // Only L is lifted in s2: its box follows the point inputs.
                        let off = (POINT_INPUTS + 3 * c) as i32 * 4;
                        CV::I(self.load_iv_f32(inputs, off))
                    }
                    (Variant::S3, true) => CV::I(self.load_iv_f32(inputs, (3 * k) as i32 * 4)),
                    (Variant::S3, false) => CV::F(self.load_f(inputs, (3 * k) as i32 * 4)),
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
}
