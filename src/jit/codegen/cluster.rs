//! The cluster split's two functions (`lift::cluster`): the *values* function (s1's point
//! code for the uniform and surface values, both sides of every branch, the frontier stored
//! to `out` in the values layout) and the *bound* function (s2's code with each frontier
//! value read from its hull and the surface values it does not need left out).

use cranelift_codegen::ir::{self, InstBuilder, types};
use cranelift_module::Module;

use crate::ir::{IfStmt, Inst, Ty, Value};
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

    /// The phis of `branch` the code merges: in the bound function, its light and uniform
    /// ones (the frontier's are read, the other surface ones not needed).
    pub(super) fn merged_phis(&self, branch: &IfStmt) -> Vec<Value> {
        match self.cluster {
            Some(c) if c.role == ClusterRole::Bound => branch.phis.iter().copied().filter(|p| c.split.kind(*p) != Kind::Surface).collect(),
            _ => branch.phis.clone(),
        }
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
                for &phi in branch.phis.iter().filter(|p| c.split.kind(**p) != Kind::Light) {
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
