//! The cluster split's two functions (`lift::cluster`): the *values* function (s1's point
//! code for the uniform and surface values, both sides of every branch, the frontier stored
//! to `out` in the values layout) and the *bound* function (s2's code with each frontier
//! value read from its hull and the surface values it does not need left out).

use cranelift_codegen::ir::{self, InstBuilder, types};
use cranelift_module::Module;

use crate::ir::{IfStmt, Inst, Program, Stmt, Ty, Value};
use crate::lift::cluster::{ClusterSplit, Kind, Slot};

use super::repr::CV;
use super::{Gen, POINT_INPUTS, mem};

/// Which of the split's functions a [`Gen`] emits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClusterRole {
    Values,
    Bound,
}

#[derive(Clone, Copy, Debug)]
pub struct Cluster<'a> {
    pub split: &'a ClusterSplit,
    pub role: ClusterRole,
}

/// Where the hulls start in the bound function's inputs: after s2's point inputs and `L`'s
/// box, which it reads where s2 does (its point inputs are never read).
pub const HULLS_BASE: usize = POINT_INPUTS + 9;

/// Which values the function uses (`needed[v]`): what flows into its result (the values
/// function: into the frontier), except an `AssumeAbsUnit`'s bound where the function does
/// not apply it, and in the bound function the operands of what it reads from hulls.
pub(super) fn needed_values(program: &Program, cluster: Option<Cluster>, unit_inputs: bool) -> Vec<bool> {
    let mut needed = vec![false; program.values.len()];
    match cluster {
        Some(c) if c.role == ClusterRole::Values => c.split.slots.iter().for_each(|s| needed[s.value.index()] = true),
        _ => needed[program.result.index()] = true,
    }
    let mark = |v: Value, needed: &mut [bool]| {
        if !needed[v.index()] || cluster.is_some_and(|c| c.role == ClusterRole::Bound && c.split.slot(v).is_some()) {
            return;
        }
        let inst = program.inst(v);
        let ops = inst.operands();
        let used = if matches!(inst, Inst::AssumeAbsUnit(..) | Inst::AssumeDotUnit(..)) && !unit_inputs { &ops[..1] } else { &ops[..] };
        for o in used {
            needed[o.index()] = true;
        }
    };
    fn walk(body: &[Stmt], needed: &mut [bool], mark: &dyn Fn(Value, &mut [bool])) {
        for stmt in body.iter().rev() {
            match stmt {
                Stmt::Def(v) => mark(*v, needed),
                Stmt::If(branch) => {
                    for phi in branch.phis.iter().rev() {
                        mark(*phi, needed);
                    }
                    walk(&branch.else_body, needed, mark);
                    walk(&branch.then_body, needed, mark);
                    needed[branch.cond.index()] = true;
                }
            }
        }
    }
    walk(&program.body, &mut needed, &mark);
    needed
}

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    /// What the split makes of `v` before it is defined: `Some(Some(hull))` for a frontier
    /// value in the bound, `Some(None)` for a value this function leaves out, `None` for one
    /// it defines as usual.
    pub(super) fn cluster_def(&mut self, v: Value) -> Option<Option<CV>> {
        let c = self.cluster?;
        match c.role {
            ClusterRole::Bound => match c.split.slot(v) {
                Some(slot) => Some(Some(self.load_hull(*slot))),
                None => (!c.split.in_bound(v)).then_some(None),
            },
            ClusterRole::Values => (c.split.kind(v) == Kind::Light).then_some(None),
        }
    }

    /// `Some(None)` for a value the function does not use (see [`needed_values`]), else what
    /// [`Self::cluster_def`] makes of it.
    pub(super) fn skipped_or_read(&mut self, v: Value) -> Option<Option<CV>> {
        if !self.needed[v.index()] {
            return Some(None);
        }
        self.cluster_def(v)
    }

    /// Whether this function bounds only inputs the contract calls normalized (it applies
    /// `AssumeAbsUnit` and `AssumeDotUnit`): the cluster bound, and s2 for unit inputs.
    pub(super) fn bounds_unit_inputs(&self) -> bool {
        self.unit_inputs
    }

    /// In the values function: stores `v` if it is a frontier value.
    pub(super) fn store_frontier(&mut self, v: Value, cv: CV) {
        let Some(c) = self.cluster.filter(|c| c.role == ClusterRole::Values) else { return };
        let Some(slot) = c.split.slot(v) else { return };
        let off = 4 * slot.point_offset as i32;
        let comps: Vec<ir::Value> = match cv {
            CV::F(x) => vec![x],
            CV::V(v) => v.to_vec(),
            CV::B(b) => {
                let w = self.b.ins().uextend(types::I32, b);
                vec![self.b.ins().fcvt_from_uint(types::F32, w)]
            }
            // The values function lifts nothing.
            CV::I(_) | CV::X(_) | CV::T(_) => return,
        };
        for (k, x) in comps.into_iter().enumerate() {
            self.b.ins().store(mem(), x, self.out, off + 4 * k as i32);
        }
    }

    fn load_hull(&mut self, slot: Slot) -> CV {
        let base = 4 * (HULLS_BASE + slot.hull_offset) as i32;
        let inputs = self.inputs;
        match slot.ty {
            Ty::Float => CV::I(self.load_iv_f32(inputs, base)),
            Ty::Vec3 => CV::X([0, 1, 2].map(|c| self.load_iv_f32(inputs, base + 12 * c))),
            Ty::Bool => {
                let code = self.load_f(inputs, base);
                let w = self.b.ins().fcvt_to_uint(types::I32, code);
                CV::T(self.b.ins().ireduce(types::I8, w))
            }
        }
    }

    /// The phis of `branch` the code merges: the needed ones, and in the bound function only
    /// its light and uniform ones (the frontier's are read, the other surface ones not needed).
    pub(super) fn merged_phis(&self, branch: &IfStmt) -> Vec<Value> {
        let bound = self.cluster.filter(|c| c.role == ClusterRole::Bound);
        branch.phis.iter().copied().filter(|p| self.needed[p.index()] && bound.is_none_or(|c| c.split.kind(*p) != Kind::Surface)).collect()
    }

    /// In the bound function: defines the branch's frontier phis from their hulls.
    pub(super) fn load_frontier_phis(&mut self, branch: &IfStmt) {
        let Some(c) = self.cluster.filter(|c| c.role == ClusterRole::Bound) else { return };
        for &phi in &branch.phis {
            if let Some(slot) = c.split.slot(phi) {
                self.vals[phi.index()] = Some(self.load_hull(*slot));
            }
        }
    }

    /// A branch in the split's functions, when it is not emitted as usual: in the values
    /// function both sides run and each phi selects; in the bound function a branch on a
    /// surface condition it left out is left out too. Returns whether it handled the branch.
    pub(super) fn cluster_branch(&mut self, branch: &IfStmt) -> Result<bool, String> {
        let Some(c) = self.cluster else { return Ok(false) };
        match c.role {
            ClusterRole::Bound => {
                if self.vals[branch.cond.index()].is_some() {
                    return Ok(false);
                }
                self.load_frontier_phis(branch);
                Ok(true)
            }
            ClusterRole::Values => {
                self.body(&branch.then_body)?;
                self.body(&branch.else_body)?;
                let phis: Vec<Value> = branch.phis.iter().copied().filter(|p| c.split.kind(*p) != Kind::Light && self.needed[p.index()]).collect();
                for phi in phis {
                    let Inst::Phi { cond, then_value, else_value } = *self.program.inst(phi) else { return Err(format!("{phi} is not a phi")) };
                    let (CV::B(k), a, e) = (self.get(cond)?, self.get(then_value)?, self.get(else_value)?) else { return Err(format!("{phi}: a point phi on a lifted condition")) };
                    let cv = self.select_cv(k, a, e)?;
                    self.vals[phi.index()] = Some(cv);
                    self.store_frontier(phi, cv);
                }
                Ok(true)
            }
        }
    }
}
