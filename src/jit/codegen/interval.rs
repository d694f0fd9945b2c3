//! Interval (lifted) operations: `-`, `min`/`max`, the comparisons and the tri-state logic
//! always inline; the arithmetic of [`super::inline`] and `length`/`normalize` of
//! [`super::vector`] inline in a variant's fast path; everything else calls into the runtime.

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{self, InstBuilder, MemFlagsData, StackSlotData, StackSlotKind, types};
use cranelift_module::Module;

use crate::ir::{BinOp, BoolOp, CmpOp, Inst, UnOp, builtin};

use super::Gen;
use super::repr::{CV, Iv};

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    fn iv_args(i: Iv, args: &mut Vec<ir::Value>) {
        args.extend([i.lo, i.hi, i.nan]);
    }

    fn ival_unary(&mut self, op: UnOp, x: Iv) -> Result<Iv, String> {
        if op == UnOp::Neg {
            // Exact and tiny: -hi, -lo.
            return Ok(Iv { lo: self.b.ins().fneg(x.hi), hi: self.b.ins().fneg(x.lo), nan: x.nan });
        }
        if self.bail.is_some() {
            if let Some(r) = self.inline_unary(op, x) {
                return Ok(r);
            }
        }
        let name = op.row().interval_symbol;
        self.call_iv(name, vec![x.lo, x.hi, x.nan])
    }

    /// `ival::min` / `ival::max` inline: componentwise minNum/maxNum of the bounds (as
    /// `point_binary`, Rust's `f32::min`/`max`), then the hull with the other side when one
    /// side may be NaN, NaN flag only when both may be.
    fn inline_min_max(&mut self, op: BinOp, a: Iv, b: Iv) -> Result<Iv, String> {
        let lo = self.point_binary(op, a.lo, b.lo)?;
        let hi = self.point_binary(op, a.hi, b.hi)?;
        let zero = self.i8c(0);
        let r = Iv { lo, hi, nan: zero };
        let h = self.hull_iv(r, b);
        let r = Iv { lo: self.b.ins().select(a.nan, h.lo, r.lo), hi: self.b.ins().select(a.nan, h.hi, r.hi), nan: zero };
        let h = self.hull_iv(r, a);
        let lo = self.b.ins().select(b.nan, h.lo, r.lo);
        let hi = self.b.ins().select(b.nan, h.hi, r.hi);
        let nan = self.b.ins().band(a.nan, b.nan);
        Ok(Iv { lo, hi, nan })
    }

    /// `ival::lt` (`strict`) or `ival::le` inline: true when `a.hi < b.lo` (`<=`), false when
    /// `a.lo >= b.hi` (`>`), else both; a possible NaN turns true into both.
    fn inline_lt_le(&mut self, a: Iv, b: Iv, strict: bool) -> ir::Value {
        let (tc, fc) = if strict { (FloatCC::LessThan, FloatCC::GreaterThanOrEqual) } else { (FloatCC::LessThanOrEqual, FloatCC::GreaterThan) };
        let t = self.b.ins().fcmp(tc, a.hi, b.lo);
        let f = self.b.ins().fcmp(fc, a.lo, b.hi);
        let nan = self.b.ins().bor(a.nan, b.nan);
        let (c0, c1, c2) = (self.i8c(0), self.i8c(1), self.i8c(2));
        let tv = self.b.ins().select(nan, c2, c1);
        let r = self.b.ins().select(f, c0, c2);
        self.b.ins().select(t, tv, r)
    }

    /// `ival::eq` inline (`ne` is its tri negation): false when disjoint, true when both are
    /// the same point (both if NaN is possible), else both.
    fn inline_eq(&mut self, a: Iv, b: Iv, ne: bool) -> ir::Value {
        let d1 = self.b.ins().fcmp(FloatCC::LessThan, a.hi, b.lo);
        let d2 = self.b.ins().fcmp(FloatCC::LessThan, b.hi, a.lo);
        let disjoint = self.b.ins().bor(d1, d2);
        let pa = self.b.ins().fcmp(FloatCC::Equal, a.lo, a.hi);
        let pb = self.b.ins().fcmp(FloatCC::Equal, b.lo, b.hi);
        let pab = self.b.ins().fcmp(FloatCC::Equal, a.lo, b.lo);
        let same = self.b.ins().band(pa, pb);
        let same = self.b.ins().band(same, pab);
        let nan = self.b.ins().bor(a.nan, b.nan);
        let (yes, no) = if ne { (0, 1) } else { (1, 0) };
        let (cy, cn, c2) = (self.i8c(yes), self.i8c(no), self.i8c(2));
        let tv = self.b.ins().select(nan, c2, cy);
        let r = self.b.ins().select(same, tv, c2);
        self.b.ins().select(disjoint, cn, r)
    }

    fn ival_binary(&mut self, op: BinOp, a: Iv, b: Iv) -> Result<Iv, String> {
        if self.bail.is_some() {
            if let Some(r) = self.inline_binary(op, a, b) {
                return Ok(r);
            }
        }
        if matches!(op, BinOp::Min | BinOp::Max) {
            return self.inline_min_max(op, a, b);
        }
        let name = op.row().interval_symbol;
        let mut args = Vec::with_capacity(7);
        Self::iv_args(a, &mut args);
        Self::iv_args(b, &mut args);
        self.call_iv(name, args)
    }

    /// Stores intervals as `lo, hi, nan` f32 triples (nan 0.0 or 1.0) in a stack slot of their
    /// own, for a runtime function with more operands than registers; returns its address.
    fn store_intervals(&mut self, xs: &[Iv]) -> ir::Value {
        let slot = self.b.create_sized_stack_slot(StackSlotData::new(StackSlotKind::ExplicitSlot, 12 * xs.len() as u32, 4));
        let base = self.b.ins().stack_addr(self.ptr, slot, 0);
        for (k, x) in xs.iter().enumerate() {
            let off = 12 * k as i32;
            let flag = self.b.ins().uextend(types::I32, x.nan);
            let flag = self.b.ins().fcvt_from_uint(types::F32, flag);
            for (v, o) in [(x.lo, off), (x.hi, off + 4), (flag, off + 8)] {
                self.b.ins().store(MemFlagsData::trusted(), v, base, o);
            }
        }
        base
    }

    fn box_args(x: [Iv; 3]) -> Vec<ir::Value> {
        let mut args = Vec::with_capacity(10);
        for c in x {
            Self::iv_args(c, &mut args);
        }
        args
    }

    /// `length` and `normalize` inline ([`super::vector`]) in the fast path, unless the input
    /// may well be infinite (where the inline forms would bail).
    fn inlines_vector_op(&self, v: CV) -> bool {
        self.bail.is_some() && !self.may_be_infinite(v)
    }

    fn is_vec(v: &CV) -> bool {
        matches!(v, CV::V(_) | CV::X(_))
    }

    pub(super) fn lifted_inst(&mut self, inst: &Inst, ops: &[CV]) -> Result<CV, String> {
        Ok(match inst {
            Inst::Unary(op, _) => self.lifted_unary(*op, ops)?,
            Inst::Binary(op, ..) => self.lifted_binary(*op, ops)?,
            Inst::Smoothstep(..) => self.lifted_smoothstep(ops)?,
            Inst::Length(_) => {
                let x = self.to_box(ops[0])?;
                if self.inlines_vector_op(ops[0]) {
                    CV::I(self.inline_length(x))
                } else {
                    CV::I(self.call_iv(builtin::LENGTH.interval_symbols[0], Self::box_args(x))?)
                }
            }
            Inst::Normalize(_) => {
                let x = self.to_box(ops[0])?;
                if self.inlines_vector_op(ops[0]) {
                    CV::X(self.inline_normalize(x))
                } else {
                    CV::X(self.call_box(builtin::NORMALIZE.interval_symbols[0], Self::box_args(x))?)
                }
            }
            Inst::Noise(_) => self.lifted_noise(ops)?,
            Inst::VNoise(_) => {
                let x = self.to_box(ops[0])?;
                CV::X(self.call_box(builtin::VNOISE.interval_symbols[0], Self::box_args(x))?)
            }
            Inst::Texture(index, ..) => self.lifted_texture(*index, ops)?,
            Inst::MakeVec(..) => CV::X([self.to_iv(ops[0])?, self.to_iv(ops[1])?, self.to_iv(ops[2])?]),
            Inst::Extract(_, k) => CV::I(self.to_box(ops[0])?[(*k as usize).min(2)]),
            Inst::Splat(_) => CV::X([self.to_iv(ops[0])?; 3]),
            Inst::Assume(_, lo, hi) => self.lifted_assume(*lo, *hi, ops)?,
            Inst::AssumeAbs(..) | Inst::AssumeAbsUnit(..) if self.bail.is_some() => {
                let (x, bound) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
                CV::I(self.inline_assume_abs(x, bound))
            }
            Inst::AssumeAbs(..) | Inst::AssumeAbsUnit(..) => {
                let (x, bound) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
                let mut args = Vec::with_capacity(6);
                Self::iv_args(x, &mut args);
                Self::iv_args(bound, &mut args);
                CV::I(self.call_iv(builtin::ASSUME_ABS.interval_symbols[0], args)?)
            }
            Inst::AssumeDotUnit(..) => {
                // Reached only where the function applies it (`control`: the cluster bound).
                let (d, a, b, nb) = (self.to_iv(ops[0])?, self.to_box(ops[1])?, self.to_box(ops[2])?, self.to_iv(ops[3])?);
                if self.bail.is_some() {
                    CV::I(self.inline_assume_dot(d, a, b, nb))
                } else {
                    let args = self.store_intervals(&[d, a[0], a[1], a[2], b[0], b[1], b[2], nb]);
                    CV::I(self.call_iv("rt_assume_dot", vec![args])?)
                }
            }
            Inst::AssumeMix(..) => {
                let mut args = Vec::with_capacity(12);
                for o in &ops[..4] {
                    let i = self.to_iv(*o)?;
                    Self::iv_args(i, &mut args);
                }
                CV::I(self.call_iv(builtin::ASSUME_MIX.interval_symbols[0], args)?)
            }
            Inst::Cmp(op, ..) => self.lifted_cmp(*op, ops)?,
            Inst::BoolOp(op, ..) => self.tri_bool_op(*op, ops)?,
            Inst::Not(_) => self.tri_not(ops)?,
            Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_) | Inst::Input(_) | Inst::Param(_) | Inst::Phi { .. } => {
                return Err(format!("{inst:?} cannot be lifted"));
            }
        })
    }

    fn lifted_unary(&mut self, op: UnOp, ops: &[CV]) -> Result<CV, String> {
        Ok(if Self::is_vec(&ops[0]) {
            let x = self.to_box(ops[0])?;
            CV::X([self.ival_unary(op, x[0])?, self.ival_unary(op, x[1])?, self.ival_unary(op, x[2])?])
        } else {
            let x = self.to_iv(ops[0])?;
            CV::I(self.ival_unary(op, x)?)
        })
    }

    fn lifted_binary(&mut self, op: BinOp, ops: &[CV]) -> Result<CV, String> {
        Ok(if Self::is_vec(&ops[0]) {
            let (a, b) = (self.to_box(ops[0])?, self.to_box(ops[1])?);
            CV::X([self.ival_binary(op, a[0], b[0])?, self.ival_binary(op, a[1], b[1])?, self.ival_binary(op, a[2], b[2])?])
        } else {
            let (a, b) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
            CV::I(self.ival_binary(op, a, b)?)
        })
    }

    fn lifted_smoothstep(&mut self, ops: &[CV]) -> Result<CV, String> {
        Ok(if Self::is_vec(&ops[0]) {
            let (a, b, x) = (self.to_box(ops[0])?, self.to_box(ops[1])?, self.to_box(ops[2])?);
            let mut r = Vec::new();
            for k in 0..3 {
                let mut args = Vec::new();
                for i in [a[k], b[k], x[k]] {
                    Self::iv_args(i, &mut args);
                }
                r.push(self.call_iv(builtin::SMOOTHSTEP.interval_symbols[0], args)?);
            }
            CV::X([r[0], r[1], r[2]])
        } else {
            let mut args = Vec::new();
            for o in &ops[..3] {
                let i = self.to_iv(*o)?;
                Self::iv_args(i, &mut args);
            }
            CV::I(self.call_iv(builtin::SMOOTHSTEP.interval_symbols[0], args)?)
        })
    }

    fn lifted_noise(&mut self, ops: &[CV]) -> Result<CV, String> {
        Ok(if Self::is_vec(&ops[0]) {
            let x = self.to_box(ops[0])?;
            CV::I(self.call_iv(builtin::NOISE.interval_symbols[1], Self::box_args(x))?)
        } else {
            let x = self.to_iv(ops[0])?;
            CV::I(self.call_iv(builtin::NOISE.interval_symbols[0], vec![x.lo, x.hi, x.nan])?)
        })
    }

    fn lifted_texture(&mut self, index: u32, ops: &[CV]) -> Result<CV, String> {
        let (s, t) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
        let idx = self.b.ins().iconst(types::I32, index as i64);
        let mut args = vec![self.textures, idx];
        Self::iv_args(s, &mut args);
        Self::iv_args(t, &mut args);
        Ok(CV::X(self.call_box(builtin::TEXTURE.interval_symbols[0], args)?))
    }

    fn lifted_assume(&mut self, lo: f32, hi: f32, ops: &[CV]) -> Result<CV, String> {
        let x = self.to_iv(ops[0])?;
        let range = Iv { lo: self.f32c(lo), hi: self.f32c(hi), nan: self.i8c(0) };
        let mut args = Vec::with_capacity(7);
        Self::iv_args(x, &mut args);
        Self::iv_args(range, &mut args);
        Ok(CV::I(self.call_iv(builtin::ASSUME.interval_symbols[0], args)?))
    }

    fn lifted_cmp(&mut self, op: CmpOp, ops: &[CV]) -> Result<CV, String> {
        let (a, b) = (self.to_iv(ops[0])?, self.to_iv(ops[1])?);
        Ok(CV::T(match op {
            CmpOp::Lt => self.inline_lt_le(a, b, true),
            CmpOp::Le => self.inline_lt_le(a, b, false),
            CmpOp::Gt => self.inline_lt_le(b, a, true),
            CmpOp::Ge => self.inline_lt_le(b, a, false),
            CmpOp::Eq => self.inline_eq(a, b, false),
            CmpOp::Ne => self.inline_eq(a, b, true),
        }))
    }

    /// Tri-state `and`/`or`.
    fn tri_bool_op(&mut self, op: BoolOp, ops: &[CV]) -> Result<CV, String> {
        let (a, b) = (self.to_tri(ops[0])?, self.to_tri(ops[1])?);
        // and: a true -> b; b true -> a; else false if either is, else both.
        // or:  mirror with false and true swapped.
        let (unit, absorb) = match op {
            BoolOp::And => (1, 0),
            BoolOp::Or => (0, 1),
        };
        let a_unit = self.b.ins().icmp_imm_u(IntCC::Equal, a, unit);
        let b_unit = self.b.ins().icmp_imm_u(IntCC::Equal, b, unit);
        let a_abs = self.b.ins().icmp_imm_u(IntCC::Equal, a, absorb);
        let b_abs = self.b.ins().icmp_imm_u(IntCC::Equal, b, absorb);
        let any_abs = self.b.ins().bor(a_abs, b_abs);
        let absorbing = self.i8c(absorb);
        let both = self.i8c(2);
        let r = self.b.ins().select(any_abs, absorbing, both);
        let r = self.b.ins().select(b_unit, a, r);
        Ok(CV::T(self.b.ins().select(a_unit, b, r)))
    }

    /// Tri-state `not`: both stays both.
    fn tri_not(&mut self, ops: &[CV]) -> Result<CV, String> {
        let a = self.to_tri(ops[0])?;
        let is_both = self.b.ins().icmp_imm_u(IntCC::Equal, a, 2);
        let flipped = self.b.ins().bxor_imm_u(a, 1);
        Ok(CV::T(self.b.ins().select(is_both, a, flipped)))
    }
}
