//! Statements and control flow: blocks, ifs (folded or branched with merging phis), early
//! returns as guarded continuations, and assignments.

use super::inline::LoopParts;
use super::names::{ty_of, ty_word};
use super::Lowerer;
use crate::ir::fold::PointValue;
use crate::ir::{BinOp, Inst, Input, Ty, Value};
use crate::lang::ast::{self, AssignOp, ExprKind, StmtKind};

impl<'a> Lowerer<'a> {
    /// variable that existed before it.
    pub(super) fn branch(&mut self, cond: Value, then_f: impl FnOnce(&mut Self), else_f: impl FnOnce(&mut Self)) {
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
    pub(super) fn dead(&mut self, f: impl FnOnce(&mut Self)) {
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
    pub(super) fn guarded(&mut self, flag: Value, rest: impl FnOnce(&mut Self)) {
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

    pub(super) fn returned_flag(&self) -> Value {
        self.slots[self.context().returned]
    }

    pub(super) fn stmts(&mut self, stmts: &'a [ast::Stmt]) {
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

    pub(super) fn scoped_stmt(&mut self, stmt: &'a ast::Stmt) {
        self.push_scope();
        self.stmt(stmt);
        self.pop_scope();
    }

    pub(super) fn stmt(&mut self, stmt: &'a ast::Stmt) {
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

    pub(super) fn assign(&mut self, target: &'a ast::LValue, op: AssignOp, value: &'a ast::Expr) {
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

}
