//! Names and types: variable slots and scopes, declarations and lookup, and the conversions
//! (a float broadcast to a vector) between the types of values.

use super::{FnContext, Lowerer, Scope, Slot, Typed};
use crate::ir::builtin::{self, Lowering, Special};
use crate::ir::fold::PointValue;
use crate::ir::{CmpOp, Inst, Input, Ty, Value};
use crate::lang::ast::{self, Span, TypeName};

pub(super) fn ty_of(t: TypeName) -> Option<Ty> {
    match t {
        TypeName::Float => Some(Ty::Float),
        TypeName::Void => None,
        _ => Some(Ty::Vec3),
    }
}

pub(super) fn ty_word(t: Ty) -> &'static str {
    match t {
        Ty::Float => "a float",
        Ty::Vec3 => "a vector",
        Ty::Bool => "a condition",
    }
}

impl<'a> Lowerer<'a> {
    pub(super) fn new_slot(&mut self, ty: Ty, value: Value) -> Slot {
        let slot = self.slot_ty.len();
        self.slot_ty.push(ty);
        if self.slots.len() <= slot {
            self.slots.resize(slot + 1, self.placeholder);
        }
        self.slots[slot] = value;
        slot
    }

    pub(super) fn context(&self) -> &FnContext<'a> {
        self.contexts.last().expect("lowering always runs inside a function")
    }

    pub(super) fn context_mut(&mut self) -> &mut FnContext<'a> {
        self.contexts.last_mut().expect("lowering always runs inside a function")
    }

    pub(super) fn push_scope(&mut self) {
        self.context_mut().scopes.push(Scope { names: Vec::new() });
    }

    pub(super) fn pop_scope(&mut self) {
        self.context_mut().scopes.pop();
    }

    pub(super) fn declare(&mut self, name: &ast::Spanned<String>, ty: Ty, value: Value) {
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

    pub(super) fn lookup(&self, name: &str) -> Option<Slot> {
        self.context().scopes.iter().rev().find_map(|s| s.names.iter().rev().find(|(n, _)| n == name).map(|&(_, slot)| slot))
    }

    // ---- control flow helpers ---------------------------------------------------------------

    pub(super) fn name(&mut self, name: &str, span: &Span) -> Option<Typed> {
        if let Some(slot) = self.lookup(name) {
            return Some((self.slots[slot], self.slot_ty[slot]));
        }
        if let Some(input) = Input::from_name(name) {
            return Some((self.push(Inst::Input(input), input.ty()), input.ty()));
        }
        if name == "PI" {
            return Some((self.constant(PointValue::Float(std::f32::consts::PI)), Ty::Float));
        }
        let message = if self.helpers.contains_key(name) || builtin::function(name).is_some_and(|f| !matches!(f.lowering, Lowering::Special(Special::Vector | Special::Float))) {
            format!("`{name}` is a function; call it with `{name}(...)`")
        } else {
            format!("unknown name `{name}`")
        };
        self.error(span.clone(), message);
        None
    }

    /// An expression converted to `ty` (a float broadcasts to a vector).
    pub(super) fn value_of_type(&mut self, e: &'a ast::Expr, ty: Ty) -> Option<Value> {
        let (v, t) = self.value(e)?;
        self.convert(v, t, ty, &e.span)
    }

    pub(super) fn convert(&mut self, v: Value, from: Ty, to: Ty, span: &Span) -> Option<Value> {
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
    pub(super) fn value(&mut self, e: &'a ast::Expr) -> Option<Typed> {
        let (v, t) = self.expr(e)?;
        if t == Ty::Bool {
            self.error(e.span.clone(), "a comparison can only be used as a condition (in `if`, `for` or `?:`)");
            return None;
        }
        Some((v, t))
    }

    /// An expression used as a condition: a boolean, or a float compared with 0 (C style).
    pub(super) fn cond(&mut self, e: &'a ast::Expr) -> Option<Value> {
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

    /// Broadcasts floats to vectors when any operand is a vector.
    pub(super) fn unify<const K: usize>(&mut self, operands: [Typed; K]) -> (Ty, [Value; K]) {
        let ty = if operands.iter().any(|&(_, t)| t == Ty::Vec3) { Ty::Vec3 } else { Ty::Float };
        let values = operands.map(|(v, t)| if t == ty { v } else { self.push(Inst::Splat(v), Ty::Vec3) });
        (ty, values)
    }
}
