//! Point (s1, and unlifted s2/s3) operations: single IEEE instructions, Rust's `f32::min`/`max`
//! emulated, `length`/`normalize` in f64, the rest calls into the runtime.

use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{self, InstBuilder, types};
use cranelift_module::Module;

use crate::ir::{BinOp, BoolOp, CmpOp, Inst, UnOp, builtin};

use super::Gen;
use super::repr::CV;

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    /// The runtime function of an operation the table says s1 calls.
    fn point_symbol(symbol: Option<&'static str>) -> Result<&'static str, String> {
        symbol.ok_or_else(|| "internal error: the built-in table names no point function for an operation s1 calls".to_string())
    }

    fn point_unary(&mut self, op: UnOp, x: ir::Value) -> Result<ir::Value, String> {
        Ok(match op {
            UnOp::Neg => self.b.ins().fneg(x),
            UnOp::Abs => self.b.ins().fabs(x),
            UnOp::Floor => self.b.ins().floor(x),
            UnOp::Ceil => self.b.ins().ceil(x),
            UnOp::Sqrt => self.b.ins().sqrt(x),
            UnOp::Sq => self.b.ins().fmul(x, x),
            UnOp::Sign => {
                let zero = self.f32c(0.0);
                let one = self.f32c(1.0);
                let m1 = self.f32c(-1.0);
                let gt = self.b.ins().fcmp(FloatCC::GreaterThan, x, zero);
                let lt = self.b.ins().fcmp(FloatCC::LessThan, x, zero);
                let neg = self.b.ins().select(lt, m1, zero);
                self.b.ins().select(gt, one, neg)
            }
            // The rest call the runtime function the table names.
            UnOp::Exp | UnOp::Log | UnOp::Sin | UnOp::Cos | UnOp::Tan | UnOp::Asin | UnOp::Acos | UnOp::Atan => self.call1(Self::point_symbol(op.row().point_symbol)?, &[x])?,
        })
    }

    pub(super) fn point_binary(&mut self, op: BinOp, a: ir::Value, b: ir::Value) -> Result<ir::Value, String> {
        Ok(match op {
            BinOp::Add => self.b.ins().fadd(a, b),
            BinOp::Sub => self.b.ins().fsub(a, b),
            BinOp::Mul => self.b.ins().fmul(a, b),
            BinOp::Div => self.b.ins().fdiv(a, b),
            // minNum as Rust's f32::min compiles: b if b < a, else a; b if a is NaN.
            BinOp::Min => {
                let lt = self.b.ins().fcmp(FloatCC::LessThan, b, a);
                let m = self.b.ins().select(lt, b, a);
                let an = self.isnan(a);
                self.b.ins().select(an, b, m)
            }
            BinOp::Max => {
                let gt = self.b.ins().fcmp(FloatCC::GreaterThan, b, a);
                let m = self.b.ins().select(gt, b, a);
                let an = self.isnan(a);
                self.b.ins().select(an, b, m)
            }
            BinOp::Mod => {
                let q = self.b.ins().fdiv(a, b);
                let q = self.b.ins().floor(q);
                let p = self.b.ins().fmul(b, q);
                self.b.ins().fsub(a, p)
            }
            BinOp::Pow | BinOp::Atan2 => self.call1(Self::point_symbol(op.row().point_symbol)?, &[a, b])?,
            BinOp::Step => {
                // step(edge = a, x = b) = b < a ? 0 : 1
                let lt = self.b.ins().fcmp(FloatCC::LessThan, b, a);
                let zero = self.f32c(0.0);
                let one = self.f32c(1.0);
                self.b.ins().select(lt, zero, one)
            }
        })
    }

    fn len_f64(&mut self, v: [ir::Value; 3]) -> ir::Value {
        let d = v.map(|c| self.b.ins().fpromote(types::F64, c));
        let x2 = self.b.ins().fmul(d[0], d[0]);
        let y2 = self.b.ins().fmul(d[1], d[1]);
        let z2 = self.b.ins().fmul(d[2], d[2]);
        let s = self.b.ins().fadd(x2, y2);
        let s = self.b.ins().fadd(s, z2);
        self.b.ins().sqrt(s)
    }

    pub(super) fn point_inst(&mut self, inst: &Inst, ops: &[CV]) -> Result<CV, String> {
        use CV::{B, F, V};
        Ok(match (inst, ops) {
            (Inst::Const(x), _) => F(self.f32c(*x)),
            (Inst::ConstVec(x), _) => V(x.map(|c| self.f32c(c))),
            (Inst::ConstBool(b), _) => B(self.i8c(*b as i64)),
            (Inst::Unary(op, _), [F(x)]) => F(self.point_unary(*op, *x)?),
            (Inst::Unary(op, _), [V(x)]) => V([self.point_unary(*op, x[0])?, self.point_unary(*op, x[1])?, self.point_unary(*op, x[2])?]),
            (Inst::Binary(op, ..), [F(a), F(b)]) => F(self.point_binary(*op, *a, *b)?),
            (Inst::Binary(op, ..), [V(a), V(b)]) => {
                V([self.point_binary(*op, a[0], b[0])?, self.point_binary(*op, a[1], b[1])?, self.point_binary(*op, a[2], b[2])?])
            }
            (Inst::Smoothstep(..), [F(a), F(b), F(x)]) => F(self.call1(builtin::SMOOTHSTEP.point_symbols[0], &[*a, *b, *x])?),
            (Inst::Smoothstep(..), [V(a), V(b), V(x)]) => {
                let mut r = [a[0]; 3];
                for k in 0..3 {
                    r[k] = self.call1(builtin::SMOOTHSTEP.point_symbols[0], &[a[k], b[k], x[k]])?;
                }
                V(r)
            }
            (Inst::Length(_), [V(v)]) => {
                let l = self.len_f64(*v);
                F(self.b.ins().fdemote(types::F32, l))
            }
            (Inst::Normalize(_), [V(v)]) => {
                let l = self.len_f64(*v);
                let zero64 = self.b.ins().f64const(0.0);
                let is0 = self.b.ins().fcmp(FloatCC::Equal, l, zero64);
                let zero = self.f32c(0.0);
                V(v.map(|c| {
                    let d = self.b.ins().fpromote(types::F64, c);
                    let q = self.b.ins().fdiv(d, l);
                    let q = self.b.ins().fdemote(types::F32, q);
                    self.b.ins().select(is0, zero, q)
                }))
            }
            (Inst::Noise(_), [F(x)]) => F(self.call1(builtin::NOISE.point_symbols[0], &[*x])?),
            (Inst::Noise(_), [V(v)]) => F(self.call1(builtin::NOISE.point_symbols[1], v)?),
            (Inst::VNoise(_), [V(v)]) => V(self.call_vec(builtin::VNOISE.point_symbols[0], v.to_vec())?),
            (Inst::Texture(index, ..), [F(s), F(t)]) => {
                let idx = self.b.ins().iconst(types::I32, *index as i64);
                V(self.call_vec(builtin::TEXTURE.point_symbols[0], vec![self.textures, idx, *s, *t])?)
            }
            (Inst::MakeVec(..), [F(x), F(y), F(z)]) => V([*x, *y, *z]),
            (Inst::Extract(_, k), [V(v)]) => F(v[(*k as usize).min(2)]),
            (Inst::Splat(_), [F(x)]) => V([*x; 3]),
            (Inst::Assume(..), [F(x)]) => F(*x),
            (Inst::AssumeAbs(..) | Inst::AssumeAbsUnit(..), [F(x), F(_)]) => F(*x),
            (Inst::AssumeMix(..) | Inst::AssumeDotUnit(..), [F(x), ..]) => F(*x),
            (Inst::Cmp(op, ..), [F(a), F(b)]) => {
                let cc = match op {
                    CmpOp::Lt => FloatCC::LessThan,
                    CmpOp::Le => FloatCC::LessThanOrEqual,
                    CmpOp::Gt => FloatCC::GreaterThan,
                    CmpOp::Ge => FloatCC::GreaterThanOrEqual,
                    CmpOp::Eq => FloatCC::Equal,
                    CmpOp::Ne => FloatCC::NotEqual,
                };
                B(self.b.ins().fcmp(cc, *a, *b))
            }
            (Inst::BoolOp(BoolOp::And, ..), [B(a), B(b)]) => B(self.b.ins().band(*a, *b)),
            (Inst::BoolOp(BoolOp::Or, ..), [B(a), B(b)]) => B(self.b.ins().bor(*a, *b)),
            (Inst::Not(_), [B(a)]) => B(self.b.ins().bxor_imm_u(*a, 1)),
            _ => return Err(format!("cannot compile {inst:?} on these operands")),
        })
    }
}
