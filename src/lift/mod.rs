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

pub mod cluster;

pub use crate::abi::Variant;
use crate::ir::verify::{ProgramId, VerifiedProgram};
use crate::ir::{Inst, Program, Stmt, Ty, Value, print};

/// The result of the lifting analysis: one mark per value.
#[derive(Clone, Debug, PartialEq)]
pub struct Lifting {
    pub variant: Variant,
    /// The program the marks belong to: value ids mean nothing in another.
    program: ProgramId,
    lifted: Vec<bool>,
}

impl Lifting {
    /// Whether these marks were computed for `program`.
    pub fn is_for(&self, program: &VerifiedProgram) -> bool {
        self.program == program.id()
    }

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
/// For s1 nothing is lifted.
pub fn lift(program: &VerifiedProgram, variant: Variant) -> Lifting {
    let mut lifted = vec![false; program.values.len()];
    mark(program, &program.body, variant, &mut lifted);
    Lifting { variant, program: program.id(), lifted }
}

/// `--emit s2|s3`: the program with each value's type in the lifting's variant.
pub fn print_lifted(program: &VerifiedProgram, lifting: &Lifting) -> String {
    assert!(lifting.is_for(program), "a lifting printed with another program");
    print::print_typed(program, lifting.variant.name(), &|v| lifting.type_name(program, v))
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
