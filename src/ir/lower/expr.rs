//! Expressions: literals, names, components, unary, binary and ternary operators.

use super::{Lowerer, Typed};
use crate::ir::fold::PointValue;
use crate::ir::{BinOp, BoolOp, CmpOp, Inst, Ty, UnOp, Value};
use crate::lang::ast::{self, BinaryOp, ExprKind, Span, UnaryOp};

impl<'a> Lowerer<'a> {
    pub(super) fn expr(&mut self, e: &'a ast::Expr) -> Option<Typed> {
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

    pub(super) fn binary(&mut self, op: BinaryOp, lhs: &'a ast::Expr, rhs: &'a ast::Expr, span: &Span) -> Option<Typed> {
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


    pub(super) fn ternary(&mut self, cond: &'a ast::Expr, then_value: &'a ast::Expr, else_value: &'a ast::Expr) -> Option<Typed> {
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
}
