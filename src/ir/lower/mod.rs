//! Lowering a parsed file to SSA: names resolved, types checked and broadcast, helpers inlined,
//! loops unrolled, constants folded, early returns turned into guarded continuations.
//!
//! How early returns work: every function invocation has two hidden variables, `returned` (a
//! boolean) and `result`. `return e` sets them. After each statement, if `returned` is known to
//! be true the rest of the block is dead; if it is undecided (a return inside a branch), the rest
//! of the block is lowered inside `if (returned) {} else { rest }`, whose phis merge every
//! variable. In a bounding variant that phi is a union when the branch condition is undecided,
//! which is exactly the design's semantics for early returns. `result` starts at zero, which is
//! what falling off the end returns.

mod calls;
mod control;
mod expr;
mod inline;
mod names;

use std::collections::HashMap;

use super::builder::Builder;
use super::{Inst, ParamInfo, Program, TextureRef, Ty, Value};
use crate::ir::fold::PointValue;
use crate::lang::ast::{self, Function, Span, TypeName};
use crate::lang::diagnostic::Diagnostic;
use names::ty_of;


/// Loops are unrolled; a shader may run at most this many iterations in all.
pub const MAX_LOOP_ITERATIONS: usize = 1024;

/// Statements and expressions lowered, counting every inlined copy: bounds the work of
/// lowering even when sharing keeps the instruction count small (e.g. helpers calling helpers).
pub const MAX_LOWERING_STEPS: usize = 2_000_000;

/// Lowers the last function of `file` (the shader), inlining the others where called.
pub fn lower(file: &ast::File) -> (Option<Program>, Vec<Diagnostic>) {
    let (program, diagnostics, _) = lower_counting(file);
    (program, diagnostics)
}

/// How much work one lowering did: what the limits bound, for tests that hold lowering to a
/// budget instead of a wall-clock time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoweringWork {
    /// Statements and expressions lowered (what [`MAX_LOWERING_STEPS`] bounds).
    pub steps: usize,
    /// Every limit check, including those after a limit was hit (each then returns at once).
    pub checks: usize,
    /// Instructions in the builder at the last limit check (what `MAX_INSTRUCTIONS` bounds).
    pub instructions: usize,
}

/// [`lower`], and how much work it did.
pub fn lower_counting(file: &ast::File) -> (Option<Program>, Vec<Diagnostic>, LoweringWork) {
    let Some(shader) = file.functions.last() else {
        return (None, vec![Diagnostic::new(0..0, "no shader found: a shader file needs at least one function (the last one is the shader)")], LoweringWork::default());
    };
    let mut lowerer = Lowerer::new(file, shader);
    let program = lowerer.shader(shader);
    let work = lowerer.work;
    let mut diagnostics = lowerer.diagnostics;
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
    diagnostics.dedup();
    if diagnostics.is_empty() { (program, diagnostics, work) } else { (None, diagnostics, work) }
}

type Slot = usize;

struct Scope {
    names: Vec<(String, Slot)>,
}

struct FnContext<'a> {
    name: &'a str,
    scopes: Vec<Scope>,
    returned: Slot,
    result: Slot,
    /// `None` for `void` helpers.
    result_ty: Option<Ty>,
}

struct Lowerer<'a> {
    helpers: HashMap<&'a str, &'a Function>,
    shader_name: &'a str,
    b: Builder,
    diagnostics: Vec<Diagnostic>,
    /// The current SSA value of every variable slot.
    slots: Vec<Value>,
    slot_ty: Vec<Ty>,
    contexts: Vec<FnContext<'a>>,
    iterations: usize,
    steps: usize,
    work: LoweringWork,
    params: Vec<ParamInfo>,
    textures: Vec<TextureRef>,
    /// Set once a limit is hit: lowering stops at once, the limit's diagnostic says why.
    aborted: bool,
    placeholder: Value,
}

type Typed = (Value, Ty);

impl<'a> Lowerer<'a> {
    fn new(file: &'a ast::File, shader: &'a Function) -> Self {
        let mut b = Builder::new();
        let placeholder = b.push_constant(PointValue::Float(0.0));
        let mut lowerer = Lowerer {
            helpers: HashMap::new(),
            shader_name: &shader.name.node,
            b,
            diagnostics: Vec::new(),
            slots: Vec::new(),
            slot_ty: Vec::new(),
            contexts: Vec::new(),
            iterations: 0,
            steps: 0,
            work: LoweringWork::default(),
            params: Vec::new(),
            textures: Vec::new(),
            aborted: false,
            placeholder,
        };
        let mut seen: HashMap<&str, &Function> = HashMap::new();
        for f in &file.functions {
            if seen.contains_key(f.name.node.as_str()) {
                lowerer.error(f.name.span.clone(), format!("function `{}` is defined twice", f.name.node));
                continue;
            }
            seen.insert(&f.name.node, f);
        }
        let count = file.functions.len();
        for f in &file.functions[..count - 1] {
            lowerer.helpers.entry(&f.name.node).or_insert(f);
        }
        lowerer
    }

    fn error(&mut self, span: Span, message: impl Into<String>) {
        self.diagnostics.push(Diagnostic::new(span, message));
    }

    fn constant(&mut self, c: PointValue) -> Value {
        self.b.push_constant(c)
    }

    fn zero(&mut self, ty: Ty) -> Value {
        match ty {
            Ty::Float => self.constant(PointValue::Float(0.0)),
            Ty::Vec3 => self.constant(PointValue::Vec3([0.0; 3])),
            Ty::Bool => self.constant(PointValue::Bool(false)),
        }
    }

    fn push(&mut self, inst: Inst, ty: Ty) -> Value {
        self.b.push(inst, ty)
    }

    // ---- variables ------------------------------------------------------------------------
    fn check_limits(&mut self, span: &Span) -> bool {
        self.work.checks += 1;
        self.work.instructions = self.b.len();
        if self.aborted {
            return false;
        }
        self.steps += 1;
        self.work.steps = self.steps;
        if self.steps > MAX_LOWERING_STEPS {
            self.error(span.clone(), format!("shader too large: inlining and unrolling expand it past {MAX_LOWERING_STEPS} steps"));
            self.aborted = true;
            return false;
        }
        if self.b.over_limit() {
            self.error(
                span.clone(),
                format!("shader too large: more than {} instructions after inlining and unrolling", super::builder::MAX_INSTRUCTIONS),
            );
            self.aborted = true;
            return false;
        }
        true
    }

    // ---- functions ---------------------------------------------------------------------------

    fn shader(&mut self, f: &'a Function) -> Option<Program> {
        let returned = self.constant(PointValue::Bool(false));
        let result_ty = match f.return_type.node {
            TypeName::Void => {
                self.error(f.return_type.span.clone(), "the shader (the last function) must return a `color`, not `void`");
                Ty::Vec3
            }
            _ => Ty::Vec3,
        };
        let zero = self.zero(result_ty);
        let returned_slot = self.new_slot(Ty::Bool, returned);
        let result_slot = self.new_slot(result_ty, zero);
        self.contexts.push(FnContext { name: &f.name.node, scopes: vec![Scope { names: Vec::new() }], returned: returned_slot, result: result_slot, result_ty: Some(result_ty) });
        for param in &f.params {
            let Some(ty) = ty_of(param.ty.node) else {
                self.error(param.ty.span.clone(), "a parameter cannot be `void`");
                continue;
            };
            let default = match &param.default {
                None => [0.0; 3],
                Some(e) => self.constant_default(e, ty).unwrap_or([0.0; 3]),
            };
            let index = self.params.len() as u32;
            self.params.push(ParamInfo { name: param.name.node.clone(), ty, default });
            let value = self.push(Inst::Param(index), ty);
            self.declare(&param.name, ty, value);
        }
        self.stmts(&f.body.node.stmts);
        let result = self.slots[result_slot];
        self.contexts.pop();
        if !self.diagnostics.is_empty() {
            return None;
        }
        let b = std::mem::take(&mut self.b);
        let (values, body) = b.finish();
        let program = Program { name: f.name.node.clone(), values, body, result, params: std::mem::take(&mut self.params), textures: std::mem::take(&mut self.textures) };
        Some(super::dce::eliminate_dead_code(program))
    }

    /// A parameter default must fold to a constant.
    fn constant_default(&mut self, e: &'a ast::Expr, ty: Ty) -> Option<[f32; 3]> {
        let mut out = None;
        self.dead(|this| {
            let Some(v) = this.value_of_type(e, ty) else { return };
            match this.b.constant(v) {
                Some(PointValue::Float(x)) => out = Some([x; 3]),
                Some(PointValue::Vec3(x)) => out = Some(x),
                _ => this.error(e.span.clone(), "a parameter default must be a constant expression"),
            }
        });
        out
    }
}
