//! The IR verifier: checks the rules written in [`crate::ir`]'s module docs. Tests run it after
//! every pass; a failure is a compiler bug, never a user error.
//!
//! Its output is the proof the later stages require: a [`VerifiedProgram`] can only be made
//! here, and the lifting pass, the interpreter and the JIT take nothing else.

use std::sync::atomic::{AtomicU64, Ordering};

use super::{Inst, Program, Stmt, Ty, Value};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("IR verifier: {0}")]
pub struct VerifyError(pub String);

/// Which verified program a lifting was computed for (unique per [`verify`] call).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ProgramId(u64);

/// A program that passed [`verify`]. Read-only: a pass that changes it must verify again.
#[derive(Debug, Clone)]
pub struct VerifiedProgram {
    program: Program,
    id: ProgramId,
}

impl VerifiedProgram {
    pub fn id(&self) -> ProgramId {
        self.id
    }

}

impl std::ops::Deref for VerifiedProgram {
    type Target = Program;

    fn deref(&self) -> &Program {
        &self.program
    }
}

impl PartialEq for VerifiedProgram {
    /// Equal programs, whichever verification made them.
    fn eq(&self, other: &Self) -> bool {
        self.program == other.program
    }
}

/// Checks `program` and hands it back as the proof the later stages take.
pub fn verify(program: Program) -> Result<VerifiedProgram, VerifyError> {
    static NEXT_ID: AtomicU64 = AtomicU64::new(0);
    check(&program)?;
    Ok(VerifiedProgram { program, id: ProgramId(NEXT_ID.fetch_add(1, Ordering::Relaxed)) })
}

/// Checks the IR's rules without taking the program (tests run it after every pass).
pub fn check(program: &Program) -> Result<(), VerifyError> {
    let mut state = State { program, visible: vec![false; program.values.len()], defined: vec![false; program.values.len()] };
    state.body(&program.body)?;
    if !state.visible.get(program.result.index()).copied().unwrap_or(false) {
        return Err(VerifyError(format!("result {} is not defined at the top level", program.result)));
    }
    if program.ty(program.result) != Ty::Vec3 {
        return Err(VerifyError("the result must be a vector".into()));
    }
    Ok(())
}

struct State<'a> {
    program: &'a Program,
    /// Defined and in scope here.
    visible: Vec<bool>,
    /// Defined anywhere so far (each value once).
    defined: Vec<bool>,
}

impl State<'_> {
    fn define(&mut self, v: Value) -> Result<(), VerifyError> {
        let i = v.index();
        if i >= self.defined.len() {
            return Err(VerifyError(format!("{v} is out of range")));
        }
        if self.defined[i] {
            return Err(VerifyError(format!("{v} is defined twice")));
        }
        self.defined[i] = true;
        self.visible[i] = true;
        Ok(())
    }

    fn use_value(&self, v: Value, at: Value) -> Result<Ty, VerifyError> {
        if !self.visible.get(v.index()).copied().unwrap_or(false) {
            return Err(VerifyError(format!("{at} uses {v}, which is not defined where it is used")));
        }
        Ok(self.program.ty(v))
    }

    /// Runs `f` in a nested body; values defined there are not visible afterwards.
    fn nested(&mut self, body: &[Stmt]) -> Result<Vec<bool>, VerifyError> {
        let saved = self.visible.clone();
        self.body(body)?;
        Ok(std::mem::replace(&mut self.visible, saved))
    }

    fn body(&mut self, body: &[Stmt]) -> Result<(), VerifyError> {
        for stmt in body {
            match stmt {
                Stmt::Def(v) => {
                    if matches!(self.program.inst(*v), Inst::Phi { .. }) {
                        return Err(VerifyError(format!("{v}: a phi outside an if")));
                    }
                    self.check(*v)?;
                    self.define(*v)?;
                }
                Stmt::If(branch) => {
                    if self.use_value(branch.cond, branch.cond)? != Ty::Bool {
                        return Err(VerifyError(format!("if condition {} is not a bool", branch.cond)));
                    }
                    let in_then = self.nested(&branch.then_body)?;
                    let in_else = self.nested(&branch.else_body)?;
                    for &phi in &branch.phis {
                        let Inst::Phi { cond, then_value, else_value } = *self.program.inst(phi) else {
                            return Err(VerifyError(format!("{phi} is listed as a phi but is not one")));
                        };
                        if cond != branch.cond {
                            return Err(VerifyError(format!("{phi} carries condition {cond}, its if has {}", branch.cond)));
                        }
                        for (side, visible, v) in [("then", &in_then, then_value), ("else", &in_else, else_value)] {
                            if !visible.get(v.index()).copied().unwrap_or(false) {
                                return Err(VerifyError(format!("{phi}: its {side} value {v} is not visible in the {side} body")));
                            }
                            if self.program.ty(v) != self.program.ty(phi) {
                                return Err(VerifyError(format!("{phi}: {side} value {v} has another type")));
                            }
                        }
                        self.define(phi)?;
                    }
                }
            }
        }
        Ok(())
    }

    fn check(&self, v: Value) -> Result<(), VerifyError> {
        let inst = self.program.inst(v);
        let ty = self.program.ty(v);
        let mut operand_tys = Vec::new();
        for o in inst.operands() {
            operand_tys.push(self.use_value(o, v)?);
        }
        let numeric = |t: Ty| t == Ty::Float || t == Ty::Vec3;
        let ok = match (inst, operand_tys.as_slice()) {
            (Inst::Const(_), []) => ty == Ty::Float,
            (Inst::ConstVec(_), []) => ty == Ty::Vec3,
            (Inst::ConstBool(_), []) => ty == Ty::Bool,
            (Inst::Input(i), []) => ty == i.ty(),
            (Inst::Param(i), []) => self.program.params.get(*i as usize).is_some_and(|p| p.ty == ty),
            (Inst::Unary(..), [a]) => numeric(*a) && *a == ty,
            (Inst::Binary(..), [a, b]) => numeric(*a) && a == b && *a == ty,
            (Inst::Smoothstep(..), [a, b, c]) => numeric(*a) && a == b && b == c && *a == ty,
            (Inst::Length(_), [Ty::Vec3]) => ty == Ty::Float,
            (Inst::Normalize(_), [Ty::Vec3]) | (Inst::VNoise(_), [Ty::Vec3]) => ty == Ty::Vec3,
            (Inst::Noise(_), [a]) => numeric(*a) && ty == Ty::Float,
            (Inst::Texture(k, ..), [Ty::Float, Ty::Float]) => ty == Ty::Vec3 && (*k as usize) < self.program.textures.len(),
            (Inst::MakeVec(..), [Ty::Float, Ty::Float, Ty::Float]) => ty == Ty::Vec3,
            (Inst::Extract(_, k), [Ty::Vec3]) => ty == Ty::Float && *k < 3,
            (Inst::Splat(_), [Ty::Float]) => ty == Ty::Vec3,
            (Inst::Assume(_, lo, hi), [Ty::Float]) => ty == Ty::Float && lo <= hi,
            (Inst::AssumeAbs(..) | Inst::AssumeAbsUnit(..), [Ty::Float, Ty::Float]) => ty == Ty::Float,
            (Inst::AssumeMix(..), [Ty::Float, Ty::Float, Ty::Float, Ty::Float]) => ty == Ty::Float,
            (Inst::AssumeDotUnit(..), [Ty::Float, Ty::Vec3, Ty::Vec3, Ty::Float]) => ty == Ty::Float,
            (Inst::Cmp(..), [Ty::Float, Ty::Float]) => ty == Ty::Bool,
            (Inst::BoolOp(..), [Ty::Bool, Ty::Bool]) => ty == Ty::Bool,
            (Inst::Not(_), [Ty::Bool]) => ty == Ty::Bool,
            _ => false,
        };
        if ok { Ok(()) } else { Err(VerifyError(format!("{v} = {inst:?} has ill-typed operands {operand_tys:?} or result {ty:?}"))) }
    }
}
