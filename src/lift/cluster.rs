//! The split of a program for bounds over a cluster of shading points (multidimensional
//! lightcuts' gather clusters): a per-value choice of abstract domain beyond the paper's
//! boxes of inputs.
//!
//! s3 over a cluster lifts the inputs to boxes and recomputes every value from them, so a
//! value built from several inputs (`reflect(I, N)`, a tangent frame) loses what correlates
//! the inputs at the actual points: a box of normals and a box of views give a far wider box
//! of mirror directions than the points' mirror directions span. But a cluster bound has to
//! hold only for the cluster's points, and every value that does not depend on `L` has one
//! exact binary32 value per point. So the split sorts values into three kinds:
//! - **uniform**: no input flows in (constants, parameters): a point, as in s1;
//! - **surface**: inputs other than `L` flow in, `L` does not: one value per point. The
//!   surface values a light value reads (and surface branch conditions and results) form the
//!   *frontier*: the cluster's hull of each, an interval over the points' exact values, is
//!   what the bound reads in their place. The other surface values are not computed at all;
//! - **light**: `L` flows in: an interval, computed from the frontier hulls and `L`'s box
//!   by the s2 operations.
//!
//! Soundness: at each point of the cluster and each `l` in the box, s1 computes every
//! frontier value exactly as the cluster's value function does (the same binary32 operations
//! on the same operands: values are pure, so computing a surface value of an untaken branch
//! changes nothing), so it lies in the hull; the light values are the interval operations of
//! s2 on enclosures of their operands; so the bound encloses s1, as s2's does.
//!
//! Two compiled functions implement it (`jit`): the *values* function, s1 restricted to the
//! surface and uniform values with both sides of every branch computed and the frontier
//! written out, and the *bound* function, s2 with the frontier read in. The layouts:
//! - values: each frontier value's point components in slot order: a float or bool is one
//!   f32 (a bool 0.0 or 1.0), a vector three;
//! - hulls: each frontier value's components as `lo, hi, nan` triples (nan 0.0 or 1.0): a
//!   float one, a vector three, a bool one triple whose `lo` is the tri-state code (0 false,
//!   1 true, 2 both) and whose other two are 0. [`ClusterSplit::hull_of_values`] and
//!   [`ClusterSplit::merge_hulls`] build them.

use crate::abi::{Input, Variant};
use crate::ir::verify::{ProgramId, VerifiedProgram};
use crate::ir::{Inst, Program, Stmt, Ty, Value};

use super::Lifting;

/// What a value depends on (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    Uniform,
    Surface,
    Light,
}

/// One frontier value and where it lives in the two layouts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub value: Value,
    pub ty: Ty,
    /// Offset in f32 of its point components in the values layout.
    pub point_offset: usize,
    /// Offset in f32 of its first triple in the hulls layout.
    pub hull_offset: usize,
}

impl Slot {
    /// Components: 3 for a vector, else 1.
    pub fn components(&self) -> usize {
        if self.ty == Ty::Vec3 { 3 } else { 1 }
    }
}

/// The split of one program (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterSplit {
    program: ProgramId,
    kinds: Vec<Kind>,
    /// The slot index of each frontier value.
    slot_of: Vec<Option<u32>>,
    pub slots: Vec<Slot>,
    /// f32 in the values layout.
    pub values_len: usize,
    /// f32 in the hulls layout.
    pub hulls_len: usize,
    /// The bound function's marks: light and frontier values are intervals (variant s2, so
    /// `L` is its box).
    pub lifting: Lifting,
}

impl ClusterSplit {
    pub fn is_for(&self, program: &VerifiedProgram) -> bool {
        self.program == program.id()
    }

    pub fn kind(&self, v: Value) -> Kind {
        self.kinds.get(v.index()).copied().unwrap_or(Kind::Light)
    }

    pub fn slot(&self, v: Value) -> Option<&Slot> {
        self.slot_of.get(v.index()).copied().flatten().map(|k| &self.slots[k as usize])
    }

    /// Whether the bound function computes or reads `v`: light and uniform values are
    /// computed, frontier values read; other surface values are never needed.
    pub fn in_bound(&self, v: Value) -> bool {
        self.kind(v) != Kind::Surface || self.slot(v).is_some()
    }

    /// The hulls of one point's frontier values (`values` in the values layout): each a
    /// degenerate interval (NaN gives the runtime's NaN-only interval, `[0, 0]` flagged).
    pub fn hull_of_values(&self, values: &[f32], hulls: &mut [f32]) {
        for s in &self.slots {
            for c in 0..s.components() {
                let x = values[s.point_offset + c];
                let h = &mut hulls[s.hull_offset + 3 * c..s.hull_offset + 3 * c + 3];
                if s.ty == Ty::Bool {
                    h.copy_from_slice(&[if x != 0.0 { 1.0 } else { 0.0 }, 0.0, 0.0]);
                } else if x.is_nan() {
                    h.copy_from_slice(&[0.0, 0.0, 1.0]);
                } else {
                    h.copy_from_slice(&[x, x, 0.0]);
                }
            }
        }
    }

    /// `into` becomes the hull of itself and `other` (both in the hulls layout).
    pub fn merge_hulls(&self, into: &mut [f32], other: &[f32]) {
        for s in &self.slots {
            for c in 0..s.components() {
                let k = s.hull_offset + 3 * c;
                if s.ty == Ty::Bool {
                    if into[k] != other[k] {
                        into[k] = 2.0;
                    }
                } else {
                    // The runtime's phi union, `Interval::hull`.
                    if other[k] < into[k] {
                        into[k] = other[k];
                    }
                    if other[k + 1] > into[k + 1] {
                        into[k + 1] = other[k + 1];
                    }
                    into[k + 2] = into[k + 2].max(other[k + 2]);
                }
            }
        }
    }
}

/// Splits `program` (see the module docs).
pub fn split(program: &VerifiedProgram) -> ClusterSplit {
    let mut kinds = vec![Kind::Uniform; program.values.len()];
    classify(program, &program.body, &mut kinds);
    let mut frontier = vec![false; program.values.len()];
    mark_frontier(program, &program.body, &kinds, &mut frontier);
    if kinds[program.result.index()] == Kind::Surface {
        frontier[program.result.index()] = true;
    }
    let mut slot_of = vec![None; program.values.len()];
    let mut slots = Vec::new();
    let (mut values_len, mut hulls_len) = (0, 0);
    for (i, _) in frontier.iter().enumerate().filter(|(_, f)| **f) {
        let value = Value(i as u32);
        let ty = program.ty(value);
        let slot = Slot { value, ty, point_offset: values_len, hull_offset: hulls_len };
        values_len += slot.components();
        hulls_len += 3 * slot.components();
        slot_of[i] = Some(slots.len() as u32);
        slots.push(slot);
    }
    let lifted = (0..program.values.len()).map(|i| kinds[i] == Kind::Light || frontier[i]).collect();
    let lifting = Lifting { variant: Variant::S2, program: program.id(), lifted };
    ClusterSplit { program: program.id(), kinds, slot_of, slots, values_len, hulls_len, lifting }
}

fn classify(program: &Program, body: &[Stmt], kinds: &mut [Kind]) {
    let of = |inst: &Inst, kinds: &[Kind]| match inst {
        Inst::Input(Input::L) => Kind::Light,
        Inst::Input(_) => Kind::Surface,
        _ => inst.operands().iter().map(|o| kinds[o.index()]).max().unwrap_or(Kind::Uniform),
    };
    for stmt in body {
        match stmt {
            Stmt::Def(v) => kinds[v.index()] = of(program.inst(*v), kinds),
            Stmt::If(branch) => {
                classify(program, &branch.then_body, kinds);
                classify(program, &branch.else_body, kinds);
                for phi in &branch.phis {
                    kinds[phi.index()] = of(program.inst(*phi), kinds);
                }
            }
        }
    }
}

/// Surface values read by light values, and the surface conditions of branches with a light
/// phi (light values inside a branch without one are dead after it, so the bound skips it).
fn mark_frontier(program: &Program, body: &[Stmt], kinds: &[Kind], frontier: &mut [bool]) {
    let read_by_light = |v: Value, frontier: &mut [bool]| {
        if kinds[v.index()] == Kind::Light {
            for o in program.inst(v).operands() {
                if kinds[o.index()] == Kind::Surface {
                    frontier[o.index()] = true;
                }
            }
        }
    };
    for stmt in body {
        match stmt {
            Stmt::Def(v) => read_by_light(*v, frontier),
            Stmt::If(branch) => {
                mark_frontier(program, &branch.then_body, kinds, frontier);
                mark_frontier(program, &branch.else_body, kinds, frontier);
                for phi in &branch.phis {
                    read_by_light(*phi, frontier);
                }
                if kinds[branch.cond.index()] == Kind::Surface && branch.phis.iter().any(|p| kinds[p.index()] == Kind::Light) {
                    frontier[branch.cond.index()] = true;
                }
            }
        }
    }
}
