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

use std::collections::HashMap;

use super::builder::Builder;
use super::{BinOp, BoolOp, CmpOp, Inst, Input, ParamInfo, Program, TextureRef, Ty, UnOp, Value};
use crate::ir::fold::PointValue;
use crate::lang::ast::{self, AssignOp, BinaryOp, ExprKind, Function, Span, StmtKind, TypeName, UnaryOp};
use crate::lang::diagnostic::Diagnostic;

/// Loops are unrolled; a shader may run at most this many iterations in all.
pub const MAX_LOOP_ITERATIONS: usize = 1024;

/// Statements and expressions lowered, counting every inlined copy: bounds the work of
/// lowering even when sharing keeps the instruction count small (e.g. helpers calling helpers).
pub const MAX_LOWERING_STEPS: usize = 2_000_000;

/// Lowers the last function of `file` (the shader), inlining the others where called.
pub fn lower(file: &ast::File) -> (Option<Program>, Vec<Diagnostic>) {
    let Some(shader) = file.functions.last() else {
        return (None, vec![Diagnostic::new(0..0, "no shader found: a shader file needs at least one function (the last one is the shader)")]);
    };
    let mut lowerer = Lowerer::new(file, shader);
    let program = lowerer.shader(shader);
    let mut diagnostics = lowerer.diagnostics;
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
    diagnostics.dedup();
    if diagnostics.is_empty() { (program, diagnostics) } else { (None, diagnostics) }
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
    params: Vec<ParamInfo>,
    textures: Vec<TextureRef>,
    /// Set once a limit is hit: lowering stops at once, the limit's diagnostic says why.
    aborted: bool,
    placeholder: Value,
}

type Typed = (Value, Ty);

fn ty_of(t: TypeName) -> Option<Ty> {
    match t {
        TypeName::Float => Some(Ty::Float),
        TypeName::Void => None,
        _ => Some(Ty::Vec3),
    }
}

fn ty_word(t: Ty) -> &'static str {
    match t {
        Ty::Float => "a float",
        Ty::Vec3 => "a vector",
        Ty::Bool => "a condition",
    }
}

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

    fn new_slot(&mut self, ty: Ty, value: Value) -> Slot {
        let slot = self.slot_ty.len();
        self.slot_ty.push(ty);
        if self.slots.len() <= slot {
            self.slots.resize(slot + 1, self.placeholder);
        }
        self.slots[slot] = value;
        slot
    }

    fn context(&self) -> &FnContext<'a> {
        self.contexts.last().expect("lowering always runs inside a function")
    }

    fn context_mut(&mut self) -> &mut FnContext<'a> {
        self.contexts.last_mut().expect("lowering always runs inside a function")
    }

    fn push_scope(&mut self) {
        self.context_mut().scopes.push(Scope { names: Vec::new() });
    }

    fn pop_scope(&mut self) {
        self.context_mut().scopes.pop();
    }

    fn declare(&mut self, name: &ast::Spanned<String>, ty: Ty, value: Value) {
        let exists = self.context().scopes.last().is_some_and(|s| s.names.iter().any(|(n, _)| *n == name.node));
        if exists {
            self.error(name.span.clone(), format!("`{}` is already declared in this block", name.node));
            return;
        }
        let slot = self.new_slot(ty, value);
        if let Some(scope) = self.context_mut().scopes.last_mut() {
            scope.names.push((name.node.clone(), slot));
        }
    }

    fn lookup(&self, name: &str) -> Option<Slot> {
        self.context().scopes.iter().rev().find_map(|s| s.names.iter().rev().find(|(n, _)| n == name).map(|&(_, slot)| slot))
    }

    // ---- control flow helpers ---------------------------------------------------------------

    /// Lowers `then_f` and `else_f` as the two sides of an if on `cond` and merges every
    /// variable that existed before it.
    fn branch(&mut self, cond: Value, then_f: impl FnOnce(&mut Self), else_f: impl FnOnce(&mut Self)) {
        let before = self.slots.clone();
        let existing = before.len();
        self.b.begin_body();
        then_f(self);
        let then_body = self.b.end_body();
        let then_slots = std::mem::replace(&mut self.slots, before.clone());
        self.b.begin_body();
        else_f(self);
        let else_body = self.b.end_body();
        let else_slots = std::mem::replace(&mut self.slots, before);
        let mut merges = Vec::new();
        let mut merged_slots = Vec::new();
        for slot in 0..existing {
            if then_slots[slot] != else_slots[slot] {
                merges.push((self.slot_ty[slot], then_slots[slot], else_slots[slot]));
                merged_slots.push(slot);
            }
        }
        let results = self.b.push_if(cond, then_body, else_body, &merges);
        for (slot, value) in merged_slots.into_iter().zip(results) {
            self.slots[slot] = value;
        }
        // Slots declared inside the branches are out of scope now; keep the vector long enough.
        if self.slots.len() < self.slot_ty.len() {
            self.slots.resize(self.slot_ty.len(), self.placeholder);
        }
    }

    /// Lowers code that can never run (after a return, or a branch folded away): its errors
    /// still count, its instructions and assignments are thrown away.
    fn dead(&mut self, f: impl FnOnce(&mut Self)) {
        let before = self.slots.clone();
        self.b.begin_body();
        f(self);
        self.b.end_body();
        self.slots = before;
        if self.slots.len() < self.slot_ty.len() {
            self.slots.resize(self.slot_ty.len(), self.placeholder);
        }
    }

    /// Lowers `rest` where the current function may already have returned (`flag` undecided):
    /// as `if (flag) {} else { rest }`, knowing inside that it has not returned yet.
    fn guarded(&mut self, flag: Value, rest: impl FnOnce(&mut Self)) {
        let slot = self.context().returned;
        self.branch(
            flag,
            |this| {
                let yes = this.constant(PointValue::Bool(true));
                this.slots[slot] = yes;
            },
            |this| {
                let no = this.constant(PointValue::Bool(false));
                this.slots[slot] = no;
                rest(this);
            },
        );
    }

    fn returned_flag(&self) -> Value {
        self.slots[self.context().returned]
    }

    fn check_limits(&mut self, span: &Span) -> bool {
        if self.aborted {
            return false;
        }
        self.steps += 1;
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

    fn inline(&mut self, f: &'a Function, args: &'a [ast::Expr], call_span: &Span) -> Result<Option<Typed>, ()> {
        if let Some(pos) = self.contexts.iter().position(|c| c.name == f.name.node) {
            let chain: Vec<&str> = self.contexts[pos..].iter().map(|c| c.name).chain([f.name.node.as_str()]).collect();
            self.diagnostics.push(
                Diagnostic::new(call_span.clone(), format!("recursive call to `{}`: helpers are inlined, so recursion is not allowed", f.name.node))
                    .with_label("this call recurses")
                    .with_note(format!("call chain: {}", chain.join(" -> "))),
            );
            return Err(());
        }
        if args.len() > f.params.len() {
            self.error(call_span.clone(), format!("`{}` takes {} argument(s), found {}", f.name.node, f.params.len(), args.len()));
            return Err(());
        }
        // Arguments are evaluated in the caller's scope.
        let mut bound = Vec::with_capacity(f.params.len());
        let mut outputs = Vec::new();
        for (k, param) in f.params.iter().enumerate() {
            let Some(ty) = ty_of(param.ty.node) else {
                self.error(param.ty.span.clone(), "a parameter cannot be `void`");
                return Err(());
            };
            let value = match (args.get(k), &param.default) {
                (Some(arg), _) => {
                    if param.output {
                        match &arg.node {
                            ExprKind::Name(name) if self.lookup(name).is_some() => {
                                let slot = self.lookup(name).unwrap_or_default();
                                if self.slot_ty[slot] != ty {
                                    self.error(arg.span.clone(), format!("output argument must be {}, the type of `{}`", ty_word(ty), param.name.node));
                                    return Err(());
                                }
                                outputs.push((k, slot));
                            }
                            _ => {
                                self.error(arg.span.clone(), format!("output parameter `{}` needs a variable as its argument", param.name.node));
                                return Err(());
                            }
                        }
                    }
                    self.value_of_type(arg, ty).ok_or(())?
                }
                (None, Some(default)) => self.value_of_type(default, ty).ok_or(())?,
                (None, None) => {
                    self.error(call_span.clone(), format!("`{}` takes {} argument(s), found {}", f.name.node, f.params.len(), args.len()));
                    return Err(());
                }
            };
            bound.push((ty, value));
        }
        let result_ty = ty_of(f.return_type.node);
        let returned = self.constant(PointValue::Bool(false));
        let zero = self.zero(result_ty.unwrap_or(Ty::Float));
        let returned_slot = self.new_slot(Ty::Bool, returned);
        let result_slot = self.new_slot(result_ty.unwrap_or(Ty::Float), zero);
        self.contexts.push(FnContext { name: &f.name.node, scopes: vec![Scope { names: Vec::new() }], returned: returned_slot, result: result_slot, result_ty });
        let mut param_slots = Vec::new();
        for (param, (ty, value)) in f.params.iter().zip(bound) {
            self.declare(&param.name, ty, value);
            param_slots.push(self.lookup(&param.name.node));
        }
        self.stmts(&f.body.node.stmts);
        let result = self.slots[result_slot];
        let written: Vec<(Slot, Value)> = outputs.iter().filter_map(|&(k, caller_slot)| param_slots[k].map(|s| (caller_slot, self.slots[s]))).collect();
        self.contexts.pop();
        for (slot, value) in written {
            self.slots[slot] = value;
        }
        Ok(result_ty.map(|ty| (result, ty)))
    }

    // ---- statements --------------------------------------------------------------------------

    /// Lowers a statement list, guarding whatever follows a possible early return.
    fn stmts(&mut self, stmts: &'a [ast::Stmt]) {
        for (k, stmt) in stmts.iter().enumerate() {
            self.stmt(stmt);
            if self.aborted {
                return;
            }
            let rest = &stmts[k + 1..];
            if rest.is_empty() {
                return;
            }
            let flag = self.returned_flag();
            match self.b.const_bool(flag) {
                Some(false) => {}
                Some(true) => {
                    // Checked as if reachable, so the dead tail is walked once, not nested.
                    self.dead(|this| {
                        let not_yet = this.constant(PointValue::Bool(false));
                        let slot = this.context().returned;
                        this.slots[slot] = not_yet;
                        this.stmts(rest);
                    });
                    return;
                }
                None => {
                    self.guarded(flag, |this| this.stmts(rest));
                    return;
                }
            }
        }
    }

    fn scoped_stmt(&mut self, stmt: &'a ast::Stmt) {
        self.push_scope();
        self.stmt(stmt);
        self.pop_scope();
    }

    fn stmt(&mut self, stmt: &'a ast::Stmt) {
        if !self.check_limits(&stmt.span) {
            return;
        }
        match &stmt.node {
            StmtKind::Decl { ty, vars } => {
                let Some(t) = ty_of(ty.node) else {
                    self.error(ty.span.clone(), "a variable cannot be `void`");
                    return;
                };
                for (name, init) in vars {
                    let value = match init {
                        Some(e) => match self.value_of_type(e, t) {
                            Some(v) => v,
                            None => self.zero(t),
                        },
                        None => self.zero(t),
                    };
                    self.declare(name, t, value);
                }
            }
            StmtKind::Assign { target, op, value } => self.assign(target, *op, value),
            StmtKind::Expr(e) => {
                if let ExprKind::Call { callee, args } = &e.node {
                    let _ = self.call(callee, args, &e.span);
                } else {
                    let _ = self.expr(e);
                }
            }
            StmtKind::Block(block) => {
                self.push_scope();
                self.stmts(&block.stmts);
                self.pop_scope();
            }
            StmtKind::If { cond, then_branch, else_branch } => {
                let Some(c) = self.cond(cond) else { return };
                match self.b.const_bool(c) {
                    Some(true) => {
                        self.scoped_stmt(then_branch);
                        if let Some(e) = else_branch {
                            self.dead(|this| this.scoped_stmt(e));
                        }
                    }
                    Some(false) => {
                        self.dead(|this| this.scoped_stmt(then_branch));
                        if let Some(e) = else_branch {
                            self.scoped_stmt(e);
                        }
                    }
                    None => self.branch(
                        c,
                        |this| this.scoped_stmt(then_branch),
                        |this| {
                            if let Some(e) = else_branch {
                                this.scoped_stmt(e);
                            }
                        },
                    ),
                }
            }
            StmtKind::For { init, cond, step, body } => {
                self.push_scope();
                if let Some(init) = init {
                    self.stmt(init);
                }
                let parts = LoopParts { span: stmt.span.clone(), cond: cond.as_ref(), step: step.as_deref(), body };
                self.unroll(&parts);
                self.pop_scope();
            }
            StmtKind::Return(value) => {
                let result_ty = self.context().result_ty;
                let result_slot = self.context().result;
                match (value, result_ty) {
                    (Some(e), Some(t)) => {
                        if let Some(v) = self.value_of_type(e, t) {
                            self.slots[result_slot] = v;
                        }
                    }
                    (None, None) => {}
                    (Some(e), None) => self.error(e.span.clone(), "a `void` function cannot return a value"),
                    (None, Some(t)) => self.error(stmt.span.clone(), format!("`return` needs a value: this function returns {}", ty_word(t))),
                }
                let flag = self.constant(PointValue::Bool(true));
                let returned_slot = self.context().returned;
                self.slots[returned_slot] = flag;
            }
            StmtKind::Empty | StmtKind::Error => {}
        }
    }

    fn unroll(&mut self, parts: &LoopParts<'a>) {
        loop {
            if !self.check_limits(&parts.span) {
                return;
            }
            let go = match parts.cond {
                None => true,
                Some(c) => {
                    let Some(v) = self.cond(c) else { return };
                    match self.b.const_bool(v) {
                        Some(go) => go,
                        None => {
                            self.error(c.span.clone(), "loop condition is not known at compile time: loops are unrolled, so the bounds and step must be constants");
                            return;
                        }
                    }
                }
            };
            if !go {
                return;
            }
            self.iterations += 1;
            if self.iterations > MAX_LOOP_ITERATIONS {
                self.error(parts.span.clone(), format!("more than {MAX_LOOP_ITERATIONS} loop iterations in one shader (loops are unrolled)"));
                self.aborted = true;
                return;
            }
            self.scoped_stmt(parts.body);
            let flag = self.returned_flag();
            match self.b.const_bool(flag) {
                Some(false) => {
                    if let Some(step) = parts.step {
                        self.stmt(step);
                    }
                }
                Some(true) => return,
                None => {
                    self.guarded(flag, |this| {
                        if let Some(step) = parts.step {
                            this.stmt(step);
                        }
                        this.unroll(parts);
                    });
                    return;
                }
            }
        }
    }

    fn assign(&mut self, target: &'a ast::LValue, op: AssignOp, value: &'a ast::Expr) {
        let name = &target.name.node;
        let Some(slot) = self.lookup(name) else {
            if Input::from_name(name).is_some() || name == "PI" {
                self.error(target.name.span.clone(), format!("`{name}` is a predefined input and cannot be assigned"));
            } else {
                self.error(target.name.span.clone(), format!("unknown variable `{name}`"));
            }
            return;
        };
        let var_ty = self.slot_ty[slot];
        let current = self.slots[slot];
        let (current_part, part_ty) = match &target.component {
            None => (current, var_ty),
            Some(k) => {
                if var_ty != Ty::Vec3 {
                    self.error(k.span.clone(), format!("`{name}` is a float and has no components"));
                    return;
                }
                (self.push(Inst::Extract(current, k.node), Ty::Float), Ty::Float)
            }
        };
        let new_part = match op {
            AssignOp::Set => self.value_of_type(value, part_ty),
            AssignOp::Add | AssignOp::Sub | AssignOp::Mul | AssignOp::Div => {
                let bin = match op {
                    AssignOp::Add => BinOp::Add,
                    AssignOp::Sub => BinOp::Sub,
                    AssignOp::Mul => BinOp::Mul,
                    _ => BinOp::Div,
                };
                self.value_of_type(value, part_ty).map(|rhs| self.push(Inst::Binary(bin, current_part, rhs), part_ty))
            }
        };
        let Some(new_part) = new_part else { return };
        let new_value = match &target.component {
            None => new_part,
            Some(k) => {
                let mut parts = [0u8, 1, 2].map(|i| if i == k.node { new_part } else { self.placeholder });
                for i in 0..3u8 {
                    if i != k.node {
                        parts[i as usize] = self.push(Inst::Extract(current, i), Ty::Float);
                    }
                }
                self.push(Inst::MakeVec(parts[0], parts[1], parts[2]), Ty::Vec3)
            }
        };
        self.slots[slot] = new_value;
    }

    // ---- expressions -------------------------------------------------------------------------

    /// An expression converted to `ty` (a float broadcasts to a vector).
    fn value_of_type(&mut self, e: &'a ast::Expr, ty: Ty) -> Option<Value> {
        let (v, t) = self.value(e)?;
        self.convert(v, t, ty, &e.span)
    }

    fn convert(&mut self, v: Value, from: Ty, to: Ty, span: &Span) -> Option<Value> {
        match (from, to) {
            _ if from == to => Some(v),
            (Ty::Float, Ty::Vec3) => Some(self.push(Inst::Splat(v), Ty::Vec3)),
            _ => {
                self.error(span.clone(), format!("expected {}, found {}", ty_word(to), ty_word(from)));
                None
            }
        }
    }

    /// An expression used as a value (not a condition).
    fn value(&mut self, e: &'a ast::Expr) -> Option<Typed> {
        let (v, t) = self.expr(e)?;
        if t == Ty::Bool {
            self.error(e.span.clone(), "a comparison can only be used as a condition (in `if`, `for` or `?:`)");
            return None;
        }
        Some((v, t))
    }

    /// An expression used as a condition: a boolean, or a float compared with 0 (C style).
    fn cond(&mut self, e: &'a ast::Expr) -> Option<Value> {
        let (v, t) = self.expr(e)?;
        match t {
            Ty::Bool => Some(v),
            Ty::Float => {
                let zero = self.zero(Ty::Float);
                Some(self.push(Inst::Cmp(CmpOp::Ne, v, zero), Ty::Bool))
            }
            Ty::Vec3 => {
                self.error(e.span.clone(), "expected a condition, found a vector");
                None
            }
        }
    }

    fn expr(&mut self, e: &'a ast::Expr) -> Option<Typed> {
        if !self.check_limits(&e.span) {
            return None;
        }
        match &e.node {
            ExprKind::Number(x) => Some((self.constant(PointValue::Float(*x as f32)), Ty::Float)),
            ExprKind::String(_) => {
                self.error(e.span.clone(), "a string can only name a texture, as the first argument of `texture`");
                None
            }
            ExprKind::Name(name) => self.name(name, &e.span),
            ExprKind::Call { callee, args } => match self.call(callee, args, &e.span) {
                Ok(Some(t)) => Some(t),
                Ok(None) => {
                    self.error(e.span.clone(), format!("`{}` returns nothing (`void`), so it has no value", callee.node));
                    None
                }
                Err(()) => None,
            },
            ExprKind::Component { base, index } => {
                let (v, t) = self.value(base)?;
                if t != Ty::Vec3 {
                    self.error(index.span.clone(), "a float has no components");
                    return None;
                }
                Some((self.push(Inst::Extract(v, index.node), Ty::Float), Ty::Float))
            }
            ExprKind::Unary { op: UnaryOp::Neg, operand } => {
                let (v, t) = self.value(operand)?;
                Some((self.push(Inst::Unary(UnOp::Neg, v), t), t))
            }
            ExprKind::Unary { op: UnaryOp::Not, operand } => {
                let c = self.cond(operand)?;
                Some((self.push(Inst::Not(c), Ty::Bool), Ty::Bool))
            }
            ExprKind::Binary { op, lhs, rhs } => self.binary(*op, lhs, rhs, &e.span),
            ExprKind::Ternary { cond, then_value, else_value } => self.ternary(cond, then_value, else_value),
            ExprKind::Error => None,
        }
    }

    fn name(&mut self, name: &str, span: &Span) -> Option<Typed> {
        if let Some(slot) = self.lookup(name) {
            return Some((self.slots[slot], self.slot_ty[slot]));
        }
        if let Some(input) = Input::from_name(name) {
            return Some((self.push(Inst::Input(input), input.ty()), input.ty()));
        }
        if name == "PI" {
            return Some((self.constant(PointValue::Float(std::f32::consts::PI)), Ty::Float));
        }
        let message = if self.helpers.contains_key(name) || BUILTINS.contains(&name) {
            format!("`{name}` is a function; call it with `{name}(...)`")
        } else {
            format!("unknown name `{name}`")
        };
        self.error(span.clone(), message);
        None
    }

    fn binary(&mut self, op: BinaryOp, lhs: &'a ast::Expr, rhs: &'a ast::Expr, span: &Span) -> Option<Typed> {
        match op {
            BinaryOp::And | BinaryOp::Or => {
                let a = self.cond(lhs);
                let b = self.cond(rhs);
                let bool_op = if op == BinaryOp::And { BoolOp::And } else { BoolOp::Or };
                Some((self.push(Inst::BoolOp(bool_op, a?, b?), Ty::Bool), Ty::Bool))
            }
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge | BinaryOp::Eq | BinaryOp::Ne => {
                let a = self.value(lhs);
                let b = self.value(rhs);
                let ((a, ta), (b, tb)) = (a?, b?);
                let cmp = match op {
                    BinaryOp::Lt => CmpOp::Lt,
                    BinaryOp::Le => CmpOp::Le,
                    BinaryOp::Gt => CmpOp::Gt,
                    BinaryOp::Ge => CmpOp::Ge,
                    BinaryOp::Eq => CmpOp::Eq,
                    _ => CmpOp::Ne,
                };
                if ta == Ty::Float && tb == Ty::Float {
                    return Some((self.push(Inst::Cmp(cmp, a, b), Ty::Bool), Ty::Bool));
                }
                if !matches!(cmp, CmpOp::Eq | CmpOp::Ne) {
                    self.error(span.clone(), format!("`{}` compares floats; a vector can only be compared with `==` or `!=`", op.symbol()));
                    return None;
                }
                // Vectors are equal when every component is.
                let a = self.convert(a, ta, Ty::Vec3, &lhs.span)?;
                let b = self.convert(b, tb, Ty::Vec3, &rhs.span)?;
                let parts: Vec<Value> = (0..3u8)
                    .map(|k| {
                        let x = self.push(Inst::Extract(a, k), Ty::Float);
                        let y = self.push(Inst::Extract(b, k), Ty::Float);
                        self.push(Inst::Cmp(cmp, x, y), Ty::Bool)
                    })
                    .collect();
                let join = if cmp == CmpOp::Eq { BoolOp::And } else { BoolOp::Or };
                let first = self.push(Inst::BoolOp(join, parts[0], parts[1]), Ty::Bool);
                Some((self.push(Inst::BoolOp(join, first, parts[2]), Ty::Bool), Ty::Bool))
            }
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div => {
                let a = self.value(lhs);
                let b = self.value(rhs);
                let (a, b) = (a?, b?);
                let bin = match op {
                    BinaryOp::Add => BinOp::Add,
                    BinaryOp::Sub => BinOp::Sub,
                    BinaryOp::Mul => BinOp::Mul,
                    _ => BinOp::Div,
                };
                let (ty, [a, b]) = self.unify([a, b]);
                Some((self.push(Inst::Binary(bin, a, b), ty), ty))
            }
        }
    }

    /// Broadcasts floats to vectors when any operand is a vector.
    fn unify<const K: usize>(&mut self, operands: [Typed; K]) -> (Ty, [Value; K]) {
        let ty = if operands.iter().any(|&(_, t)| t == Ty::Vec3) { Ty::Vec3 } else { Ty::Float };
        let values = operands.map(|(v, t)| if t == ty { v } else { self.push(Inst::Splat(v), Ty::Vec3) });
        (ty, values)
    }

    fn ternary(&mut self, cond: &'a ast::Expr, then_value: &'a ast::Expr, else_value: &'a ast::Expr) -> Option<Typed> {
        let c = self.cond(cond)?;
        match self.b.const_bool(c) {
            Some(true) => {
                self.dead(|this| {
                    this.value(else_value);
                });
                return self.value(then_value);
            }
            Some(false) => {
                self.dead(|this| {
                    this.value(then_value);
                });
                return self.value(else_value);
            }
            None => {}
        }
        self.b.begin_body();
        let a = self.value(then_value);
        let mut then_body = self.b.end_body();
        self.b.begin_body();
        let b = self.value(else_value);
        let mut else_body = self.b.end_body();
        let ((mut a, ta), (mut b, tb)) = (a?, b?);
        let ty = if ta == Ty::Vec3 || tb == Ty::Vec3 { Ty::Vec3 } else { Ty::Float };
        // Broadcast inside the side that needs it, so it is computed only there.
        if ta != ty {
            self.b.reopen_body(then_body);
            a = self.push(Inst::Splat(a), Ty::Vec3);
            then_body = self.b.end_body();
        }
        if tb != ty {
            self.b.reopen_body(else_body);
            b = self.push(Inst::Splat(b), Ty::Vec3);
            else_body = self.b.end_body();
        }
        let merged = self.b.push_if(c, then_body, else_body, &[(ty, a, b)]);
        Some((merged[0], ty))
    }

    // ---- calls -------------------------------------------------------------------------------

    fn call(&mut self, callee: &'a ast::Spanned<String>, args: &'a [ast::Expr], span: &Span) -> Result<Option<Typed>, ()> {
        let name = callee.node.as_str();
        if name == self.shader_name {
            self.error(callee.span.clone(), format!("`{name}` is the shader (the last function of the file) and cannot be called"));
            return Err(());
        }
        if let Some(&f) = self.helpers.get(name) {
            return self.inline(f, args, span);
        }
        if name == "texture" {
            return self.texture(args, span).map(Some).ok_or(());
        }
        let arity = |this: &mut Self, n: usize| -> Result<(), ()> {
            if args.len() == n {
                Ok(())
            } else {
                this.error(span.clone(), format!("`{name}` takes {n} argument(s), found {}", args.len()));
                Err(())
            }
        };
        // Arguments are lowered first; errors in several of them are all reported.
        let lowered: Vec<Option<Typed>> = args.iter().map(|a| self.value(a)).collect();
        let builtin = BUILTINS.contains(&name) || matches!(name, "color" | "vector" | "point" | "normal" | "surface" | "float");
        if !builtin {
            self.error(callee.span.clone(), format!("unknown function `{name}`"));
            return Err(());
        }
        let mut typed = Vec::with_capacity(lowered.len());
        for t in lowered {
            typed.push(t.ok_or(())?);
        }
        let t = &typed;
        let result = match name {
            "color" | "vector" | "point" | "normal" | "surface" => match t.as_slice() {
                [(v, Ty::Float)] => (self.push(Inst::Splat(*v), Ty::Vec3), Ty::Vec3),
                [(v, Ty::Vec3)] => (*v, Ty::Vec3),
                [(x, Ty::Float), (y, Ty::Float), (z, Ty::Float)] => (self.push(Inst::MakeVec(*x, *y, *z), Ty::Vec3), Ty::Vec3),
                _ => {
                    self.error(span.clone(), format!("`{name}(...)` takes one float, one vector, or three floats"));
                    return Err(());
                }
            },
            "float" => match t.as_slice() {
                [(v, Ty::Float)] => (*v, Ty::Float),
                _ => {
                    self.error(span.clone(), "`float(...)` takes one float");
                    return Err(());
                }
            },
            "abs" | "floor" | "ceil" | "sign" | "sqrt" | "exp" | "log" | "sin" | "cos" | "tan" | "asin" | "acos" => {
                arity(self, 1)?;
                let op = match name {
                    "abs" => UnOp::Abs,
                    "floor" => UnOp::Floor,
                    "ceil" => UnOp::Ceil,
                    "sign" => UnOp::Sign,
                    "sqrt" => UnOp::Sqrt,
                    "exp" => UnOp::Exp,
                    "log" => UnOp::Log,
                    "sin" => UnOp::Sin,
                    "cos" => UnOp::Cos,
                    "tan" => UnOp::Tan,
                    "asin" => UnOp::Asin,
                    _ => UnOp::Acos,
                };
                let (v, ty) = t[0];
                (self.push(Inst::Unary(op, v), ty), ty)
            }
            "atan" => match t.as_slice() {
                [(v, ty)] => (self.push(Inst::Unary(UnOp::Atan, *v), *ty), *ty),
                [y, x] => {
                    let (ty, [y, x]) = self.unify([*y, *x]);
                    (self.push(Inst::Binary(BinOp::Atan2, y, x), ty), ty)
                }
                _ => {
                    self.error(span.clone(), format!("`atan` takes 1 or 2 arguments, found {}", args.len()));
                    return Err(());
                }
            },
            "radians" | "degrees" => {
                arity(self, 1)?;
                let factor = if name == "radians" { std::f32::consts::PI / 180.0 } else { 180.0 / std::f32::consts::PI };
                let (v, ty) = t[0];
                let k = self.constant(PointValue::Float(factor));
                let (ty, [v, k]) = self.unify([(v, ty), (k, Ty::Float)]);
                (self.push(Inst::Binary(BinOp::Mul, v, k), ty), ty)
            }
            "min" | "max" | "mod" | "pow" | "step" => {
                arity(self, 2)?;
                let op = match name {
                    "min" => BinOp::Min,
                    "max" => BinOp::Max,
                    "mod" => BinOp::Mod,
                    "pow" => BinOp::Pow,
                    _ => BinOp::Step,
                };
                let (ty, [a, b]) = self.unify([t[0], t[1]]);
                (self.push(Inst::Binary(op, a, b), ty), ty)
            }
            "clamp" => {
                arity(self, 3)?;
                let (ty, [x, lo, hi]) = self.unify([t[0], t[1], t[2]]);
                let low = self.push(Inst::Binary(BinOp::Max, x, lo), ty);
                (self.push(Inst::Binary(BinOp::Min, low, hi), ty), ty)
            }
            "mix" => {
                arity(self, 3)?;
                let (ty, [a, b, w]) = self.unify([t[0], t[1], t[2]]);
                let one = match ty {
                    Ty::Vec3 => self.constant(PointValue::Vec3([1.0; 3])),
                    _ => self.constant(PointValue::Float(1.0)),
                };
                let rest = self.push(Inst::Binary(BinOp::Sub, one, w), ty);
                let left = self.push(Inst::Binary(BinOp::Mul, a, rest), ty);
                let right = self.push(Inst::Binary(BinOp::Mul, b, w), ty);
                (self.push(Inst::Binary(BinOp::Add, left, right), ty), ty)
            }
            "smoothstep" => {
                arity(self, 3)?;
                let (ty, [e0, e1, x]) = self.unify([t[0], t[1], t[2]]);
                (self.push(Inst::Smoothstep(e0, e1, x), ty), ty)
            }
            "dot" => {
                arity(self, 2)?;
                let a = self.expect_vector(t[0], &args[0].span)?;
                let b = self.expect_vector(t[1], &args[1].span)?;
                (self.dot(a, b), Ty::Float)
            }
            "cross" => {
                arity(self, 2)?;
                let a = self.expect_vector(t[0], &args[0].span)?;
                let b = self.expect_vector(t[1], &args[1].span)?;
                (self.cross(a, b), Ty::Vec3)
            }
            "length" | "normalize" => {
                arity(self, 1)?;
                let v = self.expect_vector(t[0], &args[0].span)?;
                if name == "length" { (self.push(Inst::Length(v), Ty::Float), Ty::Float) } else { (self.push(Inst::Normalize(v), Ty::Vec3), Ty::Vec3) }
            }
            "distance" => {
                arity(self, 2)?;
                let a = self.expect_vector(t[0], &args[0].span)?;
                let b = self.expect_vector(t[1], &args[1].span)?;
                let d = self.push(Inst::Binary(BinOp::Sub, a, b), Ty::Vec3);
                (self.push(Inst::Length(d), Ty::Float), Ty::Float)
            }
            "reflect" => {
                // reflect(I, N) = I - 2 * dot(N, I) * N
                arity(self, 2)?;
                let i = self.expect_vector(t[0], &args[0].span)?;
                let n = self.expect_vector(t[1], &args[1].span)?;
                let d = self.dot(n, i);
                let two = self.constant(PointValue::Float(2.0));
                let s = self.push(Inst::Binary(BinOp::Mul, two, d), Ty::Float);
                let s = self.push(Inst::Splat(s), Ty::Vec3);
                let sn = self.push(Inst::Binary(BinOp::Mul, s, n), Ty::Vec3);
                (self.push(Inst::Binary(BinOp::Sub, i, sn), Ty::Vec3), Ty::Vec3)
            }
            "faceforward" => {
                // faceforward(N, I) = dot(I, N) < 0 ? N : -N
                arity(self, 2)?;
                let n = self.expect_vector(t[0], &args[0].span)?;
                let i = self.expect_vector(t[1], &args[1].span)?;
                let d = self.dot(i, n);
                let zero = self.zero(Ty::Float);
                let c = self.push(Inst::Cmp(CmpOp::Lt, d, zero), Ty::Bool);
                match self.b.const_bool(c) {
                    Some(true) => (n, Ty::Vec3),
                    Some(false) => (self.push(Inst::Unary(UnOp::Neg, n), Ty::Vec3), Ty::Vec3),
                    None => {
                        self.b.begin_body();
                        let then_body = self.b.end_body();
                        self.b.begin_body();
                        let neg = self.push(Inst::Unary(UnOp::Neg, n), Ty::Vec3);
                        let else_body = self.b.end_body();
                        (self.b.push_if(c, then_body, else_body, &[(Ty::Vec3, n, neg)])[0], Ty::Vec3)
                    }
                }
            }
            "noise" => {
                arity(self, 1)?;
                (self.push(Inst::Noise(t[0].0), Ty::Float), Ty::Float)
            }
            "vnoise" => {
                arity(self, 1)?;
                let v = self.convert(t[0].0, t[0].1, Ty::Vec3, &args[0].span).ok_or(())?;
                (self.push(Inst::VNoise(v), Ty::Vec3), Ty::Vec3)
            }
            _ => {
                self.error(callee.span.clone(), format!("unknown function `{name}`"));
                return Err(());
            }
        };
        Ok(Some(result))
    }

    fn expect_vector(&mut self, (v, t): Typed, span: &Span) -> Result<Value, ()> {
        if t == Ty::Vec3 {
            Ok(v)
        } else {
            self.error(span.clone(), format!("expected a vector, found {}", ty_word(t)));
            Err(())
        }
    }

    fn dot(&mut self, a: Value, b: Value) -> Value {
        let m = self.push(Inst::Binary(BinOp::Mul, a, b), Ty::Vec3);
        let [x, y, z] = [0u8, 1, 2].map(|k| self.push(Inst::Extract(m, k), Ty::Float));
        let xy = self.push(Inst::Binary(BinOp::Add, x, y), Ty::Float);
        let d = self.push(Inst::Binary(BinOp::Add, xy, z), Ty::Float);
        if self.is_unit_bounded(a) && self.is_unit_bounded(b) {
            // Interval arithmetic loses that both are unit vectors (their box dot product can
            // reach 3), which a glossy exponent then amplifies. The binary32 fact: each
            // normalized component is a correct rounding of an f64 value with relative error
            // below 2^-50, so |a|, |b| <= 1 + 2^-24 (plus 2^-50); the f32 dot of three products
            // errs by at most gamma_3 * sum|a_i b_i| <= 3.0000002 * 2^-24 * |a||b|
            // (Cauchy-Schwarz), so |dot| < 1 + 5.1 * 2^-24 < 1 + 2^-20, subnormal products
            // adding at most 3 * 2^-150 more. NaN (from infinite components) stays NaN.
            let bound = 1.0 + f32::powi(2.0, -20);
            return self.push(Inst::Assume(d, -bound, bound), Ty::Float);
        }
        d
    }

    /// Whether `v`'s binary32 value is known to have length at most 1 + 2^-24: a normalize
    /// result, its negation, or a phi of such (as `faceforward` makes). Looks a few levels deep.
    fn is_unit_bounded(&self, v: Value) -> bool {
        fn check(b: &Builder, v: Value, depth: u32) -> bool {
            depth < 8
                && match *b.inst(v) {
                    Inst::Normalize(_) => true,
                    Inst::Unary(UnOp::Neg, a) => check(b, a, depth + 1),
                    Inst::Phi { then_value, else_value, .. } => check(b, then_value, depth + 1) && check(b, else_value, depth + 1),
                    _ => false,
                }
        }
        check(&self.b, v, 0)
    }

    fn cross(&mut self, a: Value, b: Value) -> Value {
        let [ax, ay, az] = [0u8, 1, 2].map(|k| self.push(Inst::Extract(a, k), Ty::Float));
        let [bx, by, bz] = [0u8, 1, 2].map(|k| self.push(Inst::Extract(b, k), Ty::Float));
        let mut component = |p: Value, q: Value, r: Value, s: Value| {
            let left = self.push(Inst::Binary(BinOp::Mul, p, q), Ty::Float);
            let right = self.push(Inst::Binary(BinOp::Mul, r, s), Ty::Float);
            self.push(Inst::Binary(BinOp::Sub, left, right), Ty::Float)
        };
        let x = component(ay, bz, az, by);
        let y = component(az, bx, ax, bz);
        let z = component(ax, by, ay, bx);
        self.push(Inst::MakeVec(x, y, z), Ty::Vec3)
    }

    fn texture(&mut self, args: &'a [ast::Expr], span: &Span) -> Option<Typed> {
        if args.len() != 3 {
            self.error(span.clone(), format!("`texture` takes 3 arguments (\"name\", s, t), found {}", args.len()));
            return None;
        }
        let ExprKind::String(name) = &args[0].node else {
            self.error(args[0].span.clone(), "the first argument of `texture` must be a string: the texture's file name");
            return None;
        };
        let s = self.value_of_type(&args[1], Ty::Float);
        let t = self.value_of_type(&args[2], Ty::Float);
        let index = match self.textures.iter().position(|r| r.name == *name) {
            Some(i) => i,
            None => {
                self.textures.push(TextureRef { name: name.clone(), span: args[0].span.clone() });
                self.textures.len() - 1
            }
        };
        Some((self.push(Inst::Texture(index as u32, s?, t?), Ty::Vec3), Ty::Vec3))
    }
}

struct LoopParts<'a> {
    span: Span,
    cond: Option<&'a ast::Expr>,
    step: Option<&'a ast::Stmt>,
    body: &'a ast::Stmt,
}

/// Names of the built-in functions (constructors and `texture` aside).
pub const BUILTINS: &[&str] = &[
    "abs", "min", "max", "clamp", "mix", "step", "smoothstep", "floor", "ceil", "mod", "sign", "sqrt", "pow", "exp", "log", "sin", "cos", "tan", "asin", "acos", "atan", "radians", "degrees", "dot", "cross",
    "length", "distance", "normalize", "reflect", "faceforward", "noise", "vnoise", "texture",
];
