//! Pass 3a: trims the trailing whitespace and comments the grammar consumed off every span,
//! so each node's span covers exactly its text.

use std::ops::Range;

use crate::lang::ast::*;

/// Moves each span's end back over the whitespace and comments the grammar ate after it.
pub(super) struct Trim<'t> {
    pub(super) trivia: &'t [Range<usize>],
}

impl Trim<'_> {
    fn span(&self, span: &mut Span) {
        let i = self.trivia.partition_point(|r| r.end < span.end);
        if let Some(r) = self.trivia.get(i)
            && r.start < span.end
            && span.end <= r.end
        {
            span.end = r.start.max(span.start);
        }
    }

    pub(super) fn file(&self, file: &mut File) {
        for f in &mut file.functions {
            self.span(&mut f.span);
            self.span(&mut f.return_type.span);
            self.span(&mut f.name.span);
            for p in &mut f.params {
                self.span(&mut p.span);
                self.span(&mut p.ty.span);
                self.span(&mut p.name.span);
                if let Some(d) = &mut p.default {
                    self.expr(d);
                }
            }
            self.span(&mut f.body.span);
            self.block(&mut f.body.node);
        }
    }

    fn block(&self, block: &mut Block) {
        for s in &mut block.stmts {
            self.stmt(s);
        }
    }

    fn stmt(&self, stmt: &mut Stmt) {
        self.span(&mut stmt.span);
        match &mut stmt.node {
            StmtKind::Decl { ty, vars } => {
                self.span(&mut ty.span);
                for (name, init) in vars {
                    self.span(&mut name.span);
                    if let Some(e) = init {
                        self.expr(e);
                    }
                }
            }
            StmtKind::Assign { target, value, .. } => {
                self.span(&mut target.span);
                self.span(&mut target.name.span);
                if let Some(c) = &mut target.component {
                    self.span(&mut c.span);
                }
                self.expr(value);
            }
            StmtKind::Expr(e) => self.expr(e),
            StmtKind::Block(b) => self.block(b),
            StmtKind::If {
                cond,
                then_branch,
                else_branch,
            } => {
                self.expr(cond);
                self.stmt(then_branch);
                if let Some(s) = else_branch {
                    self.stmt(s);
                }
            }
            StmtKind::For {
                init,
                cond,
                step,
                body,
            } => {
                if let Some(s) = init {
                    self.stmt(s);
                }
                if let Some(e) = cond {
                    self.expr(e);
                }
                if let Some(s) = step {
                    self.stmt(s);
                }
                self.stmt(body);
            }
            StmtKind::Return(e) => {
                if let Some(e) = e {
                    self.expr(e);
                }
            }
            StmtKind::Empty | StmtKind::Error => {}
        }
    }

    fn expr(&self, expr: &mut Expr) {
        self.span(&mut expr.span);
        match &mut expr.node {
            ExprKind::Call { callee, args } => {
                self.span(&mut callee.span);
                for a in args {
                    self.expr(a);
                }
            }
            ExprKind::Component { base, index } => {
                self.expr(base);
                self.span(&mut index.span);
            }
            ExprKind::Unary { operand, .. } => self.expr(operand),
            ExprKind::Binary { lhs, rhs, .. } => {
                self.expr(lhs);
                self.expr(rhs);
            }
            ExprKind::Ternary {
                cond,
                then_value,
                else_value,
            } => {
                self.expr(cond);
                self.expr(then_value);
                self.expr(else_value);
            }
            ExprKind::Number(_) | ExprKind::String(_) | ExprKind::Name(_) | ExprKind::Error => {}
        }
    }
}
