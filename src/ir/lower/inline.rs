//! Helper functions inlined at their calls (recursion is refused) and loops unrolled.

use super::names::{ty_of, ty_word};
use super::{FnContext, Lowerer, Scope, Slot, Typed, MAX_LOOP_ITERATIONS};
use crate::ir::fold::PointValue;
use crate::ir::{Ty, Value};
use crate::lang::ast::{self, ExprKind, Function, Span};
use crate::lang::diagnostic::Diagnostic;

impl<'a> Lowerer<'a> {
    pub(super) fn inline(&mut self, f: &'a Function, args: &'a [ast::Expr], call_span: &Span) -> Result<Option<Typed>, ()> {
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


    pub(super) fn unroll(&mut self, parts: &LoopParts<'a>) {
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
}

pub(super) struct LoopParts<'a> {
    pub(super) span: Span,
    pub(super) cond: Option<&'a ast::Expr>,
    pub(super) step: Option<&'a ast::Stmt>,
    pub(super) body: &'a ast::Stmt,
}
