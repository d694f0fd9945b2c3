//! Which values of a program become intervals in a bounding variant.
//!
//! The model is OSL's derivative analysis: marks start at the lifted inputs and propagate
//! forward along uses, over-approximating on purpose. A value is lifted when any operand is;
//! a phi is lifted also when its condition is, because an undecided condition makes the phi a
//! union of both sides even if each side is a point. Everything else stays a binary32 point and
//! costs no more than in s1.
//!
//! Worked example (s2, only `L` lifted): in `max(dot(N, L), 0) * Kd`, `N` and `Kd` are points,
//! `dot(N, L)` is an interval because `L` is, the `max` and the product are intervals. Were a
//! value wrongly left a point, the variant would compute it from one corner of the box and the
//! bound could miss values: so when in doubt, lift. Over-lifting only costs speed and never
//! soundness, since a point is the degenerate interval.

use crate::ir::{Inst, Input, Program, Stmt, Ty, Value};

/// The bounding variants of the design.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    /// s2(x, Lbox): only the light direction is a box.
    S2,
    /// s3(Xbox, Lbox): every predefined input is a box.
    S3,
}

impl Variant {
    pub fn name(self) -> &'static str {
        match self {
            Variant::S2 => "s2",
            Variant::S3 => "s3",
        }
    }

    pub fn lifts(self, input: Input) -> bool {
        match self {
            Variant::S2 => input == Input::L,
            Variant::S3 => true,
        }
    }
}

/// The result of the lifting analysis: one mark per value.
#[derive(Clone, Debug, PartialEq)]
pub struct Lifting {
    pub variant: Variant,
    lifted: Vec<bool>,
}

impl Lifting {
    pub fn is_lifted(&self, v: Value) -> bool {
        self.lifted.get(v.index()).copied().unwrap_or(true)
    }

    /// The type a value has in this variant, as printed by `--emit s2|s3`.
    pub fn type_name(&self, program: &Program, v: Value) -> &'static str {
        match (program.ty(v), self.is_lifted(v)) {
            (Ty::Float, false) => "float",
            (Ty::Vec3, false) => "vec",
            (Ty::Bool, false) => "bool",
            (Ty::Float, true) => "interval",
            (Ty::Vec3, true) => "box",
            (Ty::Bool, true) => "tri",
        }
    }

    pub fn lifted_count(&self) -> usize {
        self.lifted.iter().filter(|&&l| l).count()
    }
}

/// Marks the values of `program` that depend on the inputs `variant` lifts.
/// Bodies are in definition order, so one forward walk sees every operand before its use.
pub fn lift(program: &Program, variant: Variant) -> Lifting {
    let mut lifted = vec![false; program.values.len()];
    mark(program, &program.body, variant, &mut lifted);
    Lifting { variant, lifted }
}

fn mark(program: &Program, body: &[Stmt], variant: Variant, lifted: &mut [bool]) {
    for stmt in body {
        match stmt {
            Stmt::Def(v) => lifted[v.index()] = is_lifted_inst(program.inst(*v), variant, lifted),
            Stmt::If(branch) => {
                mark(program, &branch.then_body, variant, lifted);
                mark(program, &branch.else_body, variant, lifted);
                for phi in &branch.phis {
                    lifted[phi.index()] = is_lifted_inst(program.inst(*phi), variant, lifted);
                }
            }
        }
    }
}

fn is_lifted_inst(inst: &Inst, variant: Variant, lifted: &[bool]) -> bool {
    match inst {
        Inst::Input(input) => variant.lifts(*input),
        Inst::Param(_) => false,
        // A phi's operands include its condition: an undecided condition means a union.
        _ => inst.operands().iter().any(|o| lifted[o.index()]),
    }
}
