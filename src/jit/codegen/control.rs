//! Statements: definitions dispatched to the point or interval ops, and structured ifs turned
//! into blocks, with their phis merged as the parent module docs describe.

use cranelift_codegen::ir::condcodes::IntCC;
use cranelift_codegen::ir::{self, InstBuilder, types};
use cranelift_module::Module;

use crate::ir::{IfStmt, Inst, Stmt, Value};

use super::Gen;
use super::repr::{self, CV, Repr, block_args, flatten};

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    pub(super) fn body(&mut self, body: &[Stmt]) -> Result<(), String> {
        for stmt in body {
            match stmt {
                Stmt::Def(v) => {
                    let cv = match self.skipped_or_read(*v) {
                        Some(cv) => cv,
                        None => Some(self.def(*v)?),
                    };
                    self.vals[v.index()] = cv;
                    if let Some(cv) = cv {
                        self.store_frontier(*v, cv);
                    }
                }
                Stmt::If(branch) => self.branch(branch)?,
            }
        }
        Ok(())
    }

    fn phi_sides(&self, phi: Value) -> Result<(Value, Value), String> {
        match *self.program.inst(phi) {
            Inst::Phi { then_value, else_value, .. } => Ok((then_value, else_value)),
            _ => Err(format!("{phi} in an if's phis is not a phi")),
        }
    }

    fn phi_repr(&self, phi: Value) -> Repr {
        Repr::of(self.program.ty(phi), self.lifted(phi))
    }

    /// The side values of the phis, converted to each phi's representation, flattened.
    fn side_args(&mut self, phis: &[Value], then_side: bool) -> Result<Vec<ir::Value>, String> {
        let mut args = Vec::new();
        for &phi in phis {
            let (t, e) = self.phi_sides(phi)?;
            let v = self.get(if then_side { t } else { e })?;
            let r = self.phi_repr(phi);
            let cv = self.convert(v, r)?;
            flatten(cv, &mut args);
        }
        Ok(args)
    }

    fn dummy_args(&mut self, phis: &[Value]) -> Vec<ir::Value> {
        let mut args = Vec::new();
        for &phi in phis {
            for &t in self.phi_repr(phi).types() {
                args.push(if t == types::F32 { self.f32c(0.0) } else { self.i8c(0) });
            }
        }
        args
    }

    fn add_params(&mut self, block: ir::Block, phis: &[Value]) -> Vec<ir::Value> {
        let mut params = Vec::new();
        for &phi in phis {
            for &t in self.phi_repr(phi).types() {
                params.push(self.b.append_block_param(block, t));
            }
        }
        params
    }

    fn unflatten(&self, phis: &[Value], params: &[ir::Value]) -> Vec<CV> {
        let mut k = 0;
        let mut out = Vec::with_capacity(phis.len());
        for &phi in phis {
            let r = self.phi_repr(phi);
            let n = r.types().len();
            out.push(repr::unflatten(r, &params[k..k + n]));
            k += n;
        }
        out
    }

    fn branch(&mut self, branch: &IfStmt) -> Result<(), String> {
        if self.cluster_branch(branch)? {
            return Ok(());
        }
        let cond = self.get(branch.cond)?;
        let phis = &self.merged_phis(branch);
        match cond {
            CV::B(c) => {
                let then_block = self.b.create_block();
                let else_block = self.b.create_block();
                let join = self.b.create_block();
                let params = self.add_params(join, phis);
                self.b.ins().brif(c, then_block, &[], else_block, &[]);
                self.b.switch_to_block(then_block);
                self.b.seal_block(then_block);
                self.scoped(|g| g.body(&branch.then_body))?;
                let args = block_args(&self.side_args(phis, true)?);
                self.b.ins().jump(join, &args);
                self.b.switch_to_block(else_block);
                self.b.seal_block(else_block);
                self.scoped(|g| g.body(&branch.else_body))?;
                let args = block_args(&self.side_args(phis, false)?);
                self.b.ins().jump(join, &args);
                self.b.switch_to_block(join);
                self.b.seal_block(join);
                for (phi, cv) in phis.iter().zip(self.unflatten(phis, &params)) {
                    self.merged(*phi, cv)?;
                }
            }
            CV::T(t) => {
                let then_block = self.b.create_block();
                let mid = self.b.create_block();
                let else_block = self.b.create_block();
                let join = self.b.create_block();
                let mid_a = self.add_params(mid, phis);
                let join_a = self.add_params(join, phis);
                let join_b = self.add_params(join, phis);
                let run_then = self.b.ins().icmp_imm_u(IntCC::NotEqual, t, 0);
                let run_else = self.b.ins().icmp_imm_u(IntCC::NotEqual, t, 1);
                let dummies = block_args(&self.dummy_args(phis));
                self.b.ins().brif(run_then, then_block, &[], mid, &dummies);
                self.b.switch_to_block(then_block);
                self.b.seal_block(then_block);
                self.scoped(|g| g.body(&branch.then_body))?;
                let a = block_args(&self.side_args(phis, true)?);
                self.b.ins().jump(mid, &a);
                self.b.switch_to_block(mid);
                self.b.seal_block(mid);
                let mut pass: Vec<ir::Value> = mid_a.clone();
                pass.extend(self.dummy_args(phis));
                let pass = block_args(&pass);
                self.b.ins().brif(run_else, else_block, &[], join, &pass);
                self.b.switch_to_block(else_block);
                self.b.seal_block(else_block);
                self.scoped(|g| g.body(&branch.else_body))?;
                let mut ab: Vec<ir::Value> = mid_a.clone();
                ab.extend(self.side_args(phis, false)?);
                let ab = block_args(&ab);
                self.b.ins().jump(join, &ab);
                self.b.switch_to_block(join);
                self.b.seal_block(join);
                let both = self.b.ins().icmp_imm_u(IntCC::Equal, t, 2);
                let only_then = self.b.ins().icmp_imm_u(IntCC::Equal, t, 1);
                let av = self.unflatten(phis, &join_a);
                let bv = self.unflatten(phis, &join_b);
                for ((phi, a), bb) in phis.iter().zip(av).zip(bv) {
                    let h = self.hull(a, bb)?;
                    let one = self.select_cv(only_then, a, bb)?;
                    let m = self.select_cv(both, h, one)?;
                    self.merged(*phi, m)?;
                }
            }
            _ => return Err(format!("the condition {} is not a boolean", branch.cond)),
        }
        self.load_frontier_phis(branch);
        Ok(())
    }

    /// Defines a phi's merged value; possibly infinite if a side is.
    fn merged(&mut self, phi: Value, cv: CV) -> Result<(), String> {
        let (t, e) = self.phi_sides(phi)?;
        let (t, e) = (self.get(t)?, self.get(e)?);
        if self.may_be_infinite(t) || self.may_be_infinite(e) {
            self.mark_may_be_infinite(cv);
        }
        self.vals[phi.index()] = Some(cv);
        Ok(())
    }

    fn def(&mut self, v: Value) -> Result<CV, String> {
        let inst = self.program.inst(v).clone();
        let lifted = self.lifted(v);
        match inst {
            Inst::Input(input) => Ok(self.input(input, lifted)),
            Inst::Param(index) => Ok(self.param(index)),
            Inst::Phi { .. } => Err(format!("{v}: a phi outside an if's phis")),
            // Passed through where not applied; its bound is then not computed at all.
            Inst::AssumeAbsUnit(x, _) | Inst::AssumeDotUnit(x, ..) if !self.bounds_unit_inputs() => {
                let x = self.get(x)?;
                if lifted { Ok(CV::I(self.to_iv(x)?)) } else { Ok(x) }
            }
            _ => {
                let ops: Result<Vec<CV>, String> = inst.operands().iter().map(|o| self.get(*o)).collect();
                let ops = ops?;
                if !lifted {
                    return self.point_inst(&inst, &ops);
                }
                let r = self.lifted_inst(&inst, &ops)?;
                // What a possibly infinite value feeds (a negation, min, max, call) may be
                // infinite too: later inline ops take their infinity-aware form for it.
                if ops.iter().any(|&o| self.may_be_infinite(o)) {
                    self.mark_may_be_infinite(r);
                }
                Ok(r)
            }
        }
    }
}
