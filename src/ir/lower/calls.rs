//! Calls: helpers are inlined; built-ins are looked up in the table ([`crate::ir::builtin`])
//! and lowered to the instructions they expand to.
//!
//! Each built-in pushes its instructions in a fixed order: value numbers follow push order, so
//! the order is part of the SSA output.

use super::names::ty_word;
use super::{Lowerer, Typed};
use crate::ir::builder::Builder;
use crate::ir::fold::PointValue;
use crate::ir::builtin::{self, Lowering, Special};
use crate::ir::{BinOp, CmpOp, Input, Inst, TextureRef, Ty, UnOp, Value};
use crate::lang::ast::{self, ExprKind, Span};

/// A built-in call whose arguments all lowered: its name, the argument expressions (for their
/// spans and count) and their typed values.
struct BuiltinCall<'c, 'a> {
    name: &'c str,
    args: &'a [ast::Expr],
    typed: &'c [Typed],
    span: &'c Span,
}

impl<'a> Lowerer<'a> {
    pub(super) fn call(&mut self, callee: &'a ast::Spanned<String>, args: &'a [ast::Expr], span: &Span) -> Result<Option<Typed>, ()> {
        let name = callee.node.as_str();
        if name == self.shader_name {
            self.error(callee.span.clone(), format!("`{name}` is the shader (the last function of the file) and cannot be called"));
            return Err(());
        }
        if let Some(&f) = self.helpers.get(name) {
            return self.inline(f, args, span);
        }
        if name == "texture" {
            return self.texture(args, span).map(Some).ok_or(());
        }
        // Arguments are lowered first; errors in several of them are all reported.
        let lowered: Vec<Option<Typed>> = args.iter().map(|a| self.value(a)).collect();
        let Some(function) = builtin::function(name) else {
            self.error(callee.span.clone(), format!("unknown function `{name}`"));
            return Err(());
        };
        let mut typed = Vec::with_capacity(lowered.len());
        for t in lowered {
            typed.push(t.ok_or(())?);
        }
        let call = BuiltinCall { name, args, typed: &typed, span };
        if let Some(n) = function.arity {
            self.arity(&call, n)?;
        }
        let result = match function.lowering {
            Lowering::Unary(op) => {
                let (v, ty) = typed[0];
                (self.push(Inst::Unary(op, v), ty), ty)
            }
            Lowering::Binary(op) => {
                let (ty, [a, b]) = self.unify([typed[0], typed[1]]);
                (self.push(Inst::Binary(op, a, b), ty), ty)
            }
            Lowering::Special(special) => self.special(special, &call)?,
        };
        Ok(Some(result))
    }

    /// The built-ins that are not one unary or binary operation, by group.
    fn special(&mut self, special: Special, call: &BuiltinCall<'_, 'a>) -> Result<Typed, ()> {
        match special {
            Special::Vector | Special::Float => self.constructor(special, call),
            Special::Atan | Special::Scale(_) => self.unary_math(special, call),
            Special::Clamp | Special::Mix | Special::Smoothstep => self.ternary_math(special, call),
            Special::Dot | Special::Cross | Special::Length | Special::Normalize | Special::Distance | Special::Reflect | Special::Faceforward => self.geometric(special, call),
            Special::Noise | Special::VNoise => self.noise(special, call),
            // Lowered before its arguments: the first is a string, not a value.
            Special::Texture => unreachable!("texture is lowered by `texture`"),
        }
    }

    /// Checks that a built-in got `n` arguments.
    fn arity(&mut self, call: &BuiltinCall<'_, 'a>, n: usize) -> Result<(), ()> {
        if call.args.len() == n {
            Ok(())
        } else {
            self.error(call.span.clone(), format!("`{}` takes {n} argument(s), found {}", call.name, call.args.len()));
            Err(())
        }
    }

    /// `color`, `vector`, `point`, `normal`, `surface` and `float`.
    fn constructor(&mut self, special: Special, call: &BuiltinCall<'_, 'a>) -> Result<Typed, ()> {
        let (name, t, span) = (call.name, call.typed, call.span);
        let result = match special {
            Special::Float => match t {
                [(v, Ty::Float)] => (*v, Ty::Float),
                _ => {
                    self.error(span.clone(), "`float(...)` takes one float");
                    return Err(());
                }
            },
            // color, vector, point, normal, surface
            _ => match t {
                [(v, Ty::Float)] => (self.push(Inst::Splat(*v), Ty::Vec3), Ty::Vec3),
                [(v, Ty::Vec3)] => (*v, Ty::Vec3),
                [(x, Ty::Float), (y, Ty::Float), (z, Ty::Float)] => (self.push(Inst::MakeVec(*x, *y, *z), Ty::Vec3), Ty::Vec3),
                _ => {
                    self.error(span.clone(), format!("`{name}(...)` takes one float, one vector, or three floats"));
                    return Err(());
                }
            },
        };
        Ok(result)
    }

    /// `atan` of one or two values, and multiplications by a constant (`radians`, `degrees`).
    fn unary_math(&mut self, special: Special, call: &BuiltinCall<'_, 'a>) -> Result<Typed, ()> {
        let t = call.typed;
        let result = match special {
            Special::Scale(factor) => {
                let (v, ty) = t[0];
                let k = self.constant(PointValue::Float(factor));
                let (ty, [v, k]) = self.unify([(v, ty), (k, Ty::Float)]);
                (self.push(Inst::Binary(BinOp::Mul, v, k), ty), ty)
            }
            // atan
            _ => match t {
                [(v, ty)] => (self.push(Inst::Unary(UnOp::Atan, *v), *ty), *ty),
                [y, x] => {
                    let (ty, [y, x]) = self.unify([*y, *x]);
                    (self.push(Inst::Binary(BinOp::Atan2, y, x), ty), ty)
                }
                _ => {
                    self.error(call.span.clone(), format!("`atan` takes 1 or 2 arguments, found {}", call.args.len()));
                    return Err(());
                }
            },
        };
        Ok(result)
    }

    /// Functions of three floats or vectors, broadcast to one type.
    fn ternary_math(&mut self, special: Special, call: &BuiltinCall<'_, 'a>) -> Result<Typed, ()> {
        let t = call.typed;
        let result = match special {
            Special::Clamp => {
                let (ty, [x, lo, hi]) = self.unify([t[0], t[1], t[2]]);
                let low = self.push(Inst::Binary(BinOp::Max, x, lo), ty);
                (self.push(Inst::Binary(BinOp::Min, low, hi), ty), ty)
            }
            Special::Mix => {
                let (ty, [a, b, w]) = self.unify([t[0], t[1], t[2]]);
                let one = match ty {
                    Ty::Vec3 => self.constant(PointValue::Vec3([1.0; 3])),
                    _ => self.constant(PointValue::Float(1.0)),
                };
                let rest = self.push(Inst::Binary(BinOp::Sub, one, w), ty);
                let left = self.push(Inst::Binary(BinOp::Mul, a, rest), ty);
                let right = self.push(Inst::Binary(BinOp::Mul, b, w), ty);
                let m = self.push(Inst::Binary(BinOp::Add, left, right), ty);
                (self.assume_mix(ty, m, a, b, w), ty)
            }
            // smoothstep
            _ => {
                let (ty, [e0, e1, x]) = self.unify([t[0], t[1], t[2]]);
                (self.push(Inst::Smoothstep(e0, e1, x), ty), ty)
            }
        };
        Ok(result)
    }

    /// Functions of vectors only: products, lengths, reflection and facing.
    fn geometric(&mut self, special: Special, call: &BuiltinCall<'_, 'a>) -> Result<Typed, ()> {
        let (args, t) = (call.args, call.typed);
        let result = match special {
            Special::Dot => {
                let a = self.expect_vector(t[0], &args[0].span)?;
                let b = self.expect_vector(t[1], &args[1].span)?;
                (self.dot(a, b), Ty::Float)
            }
            Special::Cross => {
                let a = self.expect_vector(t[0], &args[0].span)?;
                let b = self.expect_vector(t[1], &args[1].span)?;
                (self.cross(a, b), Ty::Vec3)
            }
            Special::Length | Special::Normalize => {
                let v = self.expect_vector(t[0], &args[0].span)?;
                if special == Special::Length { (self.push(Inst::Length(v), Ty::Float), Ty::Float) } else { (self.push(Inst::Normalize(v), Ty::Vec3), Ty::Vec3) }
            }
            Special::Distance => {
                let a = self.expect_vector(t[0], &args[0].span)?;
                let b = self.expect_vector(t[1], &args[1].span)?;
                let d = self.push(Inst::Binary(BinOp::Sub, a, b), Ty::Vec3);
                (self.push(Inst::Length(d), Ty::Float), Ty::Float)
            }
            Special::Reflect => {
                // reflect(I, N) = I - 2 * dot(N, I) * N
                let i = self.expect_vector(t[0], &args[0].span)?;
                let n = self.expect_vector(t[1], &args[1].span)?;
                let d = self.dot(n, i);
                let two = self.constant(PointValue::Float(2.0));
                let s = self.push(Inst::Binary(BinOp::Mul, two, d), Ty::Float);
                let s = self.push(Inst::Splat(s), Ty::Vec3);
                let sn = self.push(Inst::Binary(BinOp::Mul, s, n), Ty::Vec3);
                (self.push(Inst::Binary(BinOp::Sub, i, sn), Ty::Vec3), Ty::Vec3)
            }
            Special::Faceforward => {
                let n = self.expect_vector(t[0], &args[0].span)?;
                let i = self.expect_vector(t[1], &args[1].span)?;
                (self.faceforward(n, i), Ty::Vec3)
            }
            other => unreachable!("{other:?} is not a geometric built-in"),
        };
        Ok(result)
    }

    /// faceforward(N, I) = dot(I, N) < 0 ? N : -N
    fn faceforward(&mut self, n: Value, i: Value) -> Value {
        let d = self.dot(i, n);
        let zero = self.zero(Ty::Float);
        let c = self.push(Inst::Cmp(CmpOp::Lt, d, zero), Ty::Bool);
        match self.b.const_bool(c) {
            Some(true) => n,
            Some(false) => self.push(Inst::Unary(UnOp::Neg, n), Ty::Vec3),
            None => {
                self.b.begin_body();
                let then_body = self.b.end_body();
                self.b.begin_body();
                let neg = self.push(Inst::Unary(UnOp::Neg, n), Ty::Vec3);
                let else_body = self.b.end_body();
                self.b.push_if(c, then_body, else_body, &[(Ty::Vec3, n, neg)])[0]
            }
        }
    }

    /// `noise` (of a float or a vector) and `vnoise` (of a vector, a float broadcast).
    fn noise(&mut self, special: Special, call: &BuiltinCall<'_, 'a>) -> Result<Typed, ()> {
        let t = call.typed;
        let result = match special {
            Special::Noise => (self.push(Inst::Noise(t[0].0), Ty::Float), Ty::Float),
            Special::VNoise => {
                let v = self.convert(t[0].0, t[0].1, Ty::Vec3, &call.args[0].span).ok_or(())?;
                (self.push(Inst::VNoise(v), Ty::Vec3), Ty::Vec3)
            }
            other => unreachable!("{other:?} is not a noise built-in"),
        };
        Ok(result)
    }

    pub(super) fn expect_vector(&mut self, (v, t): Typed, span: &Span) -> Result<Value, ()> {
        if t == Ty::Vec3 {
            Ok(v)
        } else {
            self.error(span.clone(), format!("expected a vector, found {}", ty_word(t)));
            Err(())
        }
    }

    /// `m`, the lowering of `mix(a, b, t)`, with the fact [`Inst::AssumeMix`] (per component
    /// for vectors). Nothing to add when `m` or the weight is a constant: a constant `t` meets
    /// no interval twice.
    fn assume_mix(&mut self, ty: Ty, m: Value, a: Value, b: Value, t: Value) -> Value {
        if self.b.constant(m).is_some() || self.b.constant(t).is_some() {
            return m;
        }
        if ty != Ty::Vec3 {
            return self.push(Inst::AssumeMix(m, a, b, t), Ty::Float);
        }
        let [x, y, z] = [0u8, 1, 2].map(|k| {
            let [mk, ak, bk, tk] = [m, a, b, t].map(|v| self.push(Inst::Extract(v, k), Ty::Float));
            self.push(Inst::AssumeMix(mk, ak, bk, tk), Ty::Float)
        });
        self.push(Inst::MakeVec(x, y, z), Ty::Vec3)
    }

    pub(super) fn dot(&mut self, a: Value, b: Value) -> Value {
        let m = self.push(Inst::Binary(BinOp::Mul, a, b), Ty::Vec3);
        let [x, y, z] = [0u8, 1, 2].map(|k| self.push(Inst::Extract(m, k), Ty::Float));
        let xy = self.push(Inst::Binary(BinOp::Add, x, y), Ty::Float);
        let mut d = self.push(Inst::Binary(BinOp::Add, xy, z), Ty::Float);
        let (unit_a, unit_b) = (self.is_unit_bounded(a), self.is_unit_bounded(b));
        let (contract_a, contract_b) = (unit_a || self.is_contract_unit(a), unit_b || self.is_contract_unit(b));
        if unit_a && unit_b {
            // Interval arithmetic loses that both are unit vectors (their box dot product can
            // reach 3), which a glossy exponent then amplifies. The binary32 fact: each
            // normalized component is a correct rounding of an f64 value with relative error
            // below 2^-50, so |a|, |b| <= 1 + 2^-24 (plus 2^-50); the f32 dot of three products
            // errs by at most gamma_3 * sum|a_i b_i| <= 3.0000002 * 2^-24 * |a||b|
            // (Cauchy-Schwarz), so |dot| < 1 + 5.1 * 2^-24 < 1 + 2^-20, subnormal products
            // adding at most 3 * 2^-150 more. NaN (from infinite components) stays NaN.
            let bound = 1.0 + f32::powi(2.0, -20);
            d = self.push(Inst::Assume(d, -bound, bound), Ty::Float);
            return self.assume_dot_unit(d, a, b, None);
        }
        let mut length_b = None;
        if unit_a != unit_b {
            // One unit vector u (|u| <= 1 + 2^-24 + 2^-50, as above) and any vector v, e.g.
            // dot(N, normalize(L + V)): the box of the normalized vector reaches past the
            // sphere, so the interval dot product can exceed |v|, where a microfacet
            // distribution's denominator reaches 0 or a glossy power explodes. The f32 dot
            // errs by at most gamma_3 sum|u_i v_i| <= 3.0000002 * 2^-24 |u||v| plus at most
            // 3 * 2^-150 from subnormal products, so |dot| <= |v| (1 + 4.01 * 2^-24) + 2^-147.5.
            // `length` rounds the exact f64 length once to f32 (relative 2^-24, or absolute
            // 2^-150 below the normal range); the bound |v| (1 + 2^-19) + 2^-140 computed in
            // f32 (or outward in the bounding variants) then exceeds |dot| with 27 * 2^-24 of
            // relative and 2^-141 of absolute margin. An infinite or NaN length bounds nothing.
            let bound = self.length_bound(if unit_a { b } else { a });
            d = self.push(Inst::AssumeAbs(d, bound), Ty::Float);
            length_b = Some(bound);
        }
        // The contract's unit inputs (`AssumeAbsUnit`: |u| <= 1 + 2^-21 for N, Ng, I, L, dPdu),
        // which only a bound used on such inputs applies. With both unit, |dot| <=
        // (1 + 2^-21)^2 (1 + 3.0000002 * 2^-24) + 3 * 2^-150 < 1 + 19.1 * 2^-24 < 1 + 2^-19.
        // With one, |dot| <= |v| (1 + 2^-21)(1 + 3.0000002 * 2^-24) + 2^-148.4 <= |v| (1 +
        // 11.01 * 2^-24) + 2^-148.4, which the bound above exceeds with 18 * 2^-24 of margin.
        if contract_a && contract_b {
            let bound = self.constant(PointValue::Float(1.0 + f32::powi(2.0, -19)));
            d = self.push(Inst::AssumeAbsUnit(d, bound), Ty::Float);
            return self.assume_dot_unit(d, a, b, None);
        }
        if contract_a != contract_b {
            let (u, v) = if contract_a { (a, b) } else { (b, a) };
            let bound = match length_b {
                Some(bound) => bound,
                None => {
                    let bound = self.length_bound(v);
                    d = self.push(Inst::AssumeAbsUnit(d, bound), Ty::Float);
                    bound
                }
            };
            // `bound` exceeds |v| (`length_bound`), and |u| <= 1 + 2^-21 on unit inputs.
            return self.assume_dot_unit(d, u, v, Some(bound));
        }
        d
    }

    /// `d = dot(u, v)` with the distance fact [`Inst::AssumeDotUnit`] for the cluster bound:
    /// `|u| <= 1 + 2^-21` on the contract's unit inputs (normalized vectors: 1 + 2^-24 +
    /// 2^-50), and `|v|` at most `v_length` (`length_bound`), or 1 + 2^-21 when `v` is unit
    /// too (`None`).
    fn assume_dot_unit(&mut self, d: Value, u: Value, v: Value, v_length: Option<Value>) -> Value {
        let nb = match v_length {
            Some(bound) => bound,
            None => self.constant(PointValue::Float(1.0 + f32::powi(2.0, -21))),
        };
        self.push(Inst::AssumeDotUnit(d, u, v, nb), Ty::Float)
    }

    /// `length(v) * (1 + 2^-19) + 2^-140`: what a dot product of `v` with a unit vector is
    /// bounded by (see `dot`).
    fn length_bound(&mut self, v: Value) -> Value {
        let length = self.push(Inst::Length(v), Ty::Float);
        let scale = self.constant(PointValue::Float(1.0 + f32::powi(2.0, -19)));
        let slack = self.constant(PointValue::Float(f32::powi(2.0, -140)));
        let scaled = self.push(Inst::Binary(BinOp::Mul, length, scale), Ty::Float);
        self.push(Inst::Binary(BinOp::Add, scaled, slack), Ty::Float)
    }

    /// Whether `v` is a direction input the language contract calls normalized (`N`, `Ng`,
    /// `I`, `L`, `dPdu`), its negation, or a phi of such, or [`Self::is_unit_bounded`].
    fn is_contract_unit(&self, v: Value) -> bool {
        fn check(b: &Builder, v: Value, depth: u32) -> bool {
            depth < 8
                && match *b.inst(v) {
                    Inst::Input(input) => !matches!(input, Input::P | Input::S | Input::T),
                    Inst::Normalize(_) => true,
                    Inst::Unary(UnOp::Neg, a) => check(b, a, depth + 1),
                    Inst::Phi { then_value, else_value, .. } => check(b, then_value, depth + 1) && check(b, else_value, depth + 1),
                    _ => false,
                }
        }
        check(&self.b, v, 0)
    }

    /// Whether `v`'s binary32 value is known to have length at most 1 + 2^-24: a normalize
    /// result, its negation, or a phi of such (as `faceforward` makes). Looks a few levels deep.
    pub(super) fn is_unit_bounded(&self, v: Value) -> bool {
        fn check(b: &Builder, v: Value, depth: u32) -> bool {
            depth < 8
                && match *b.inst(v) {
                    Inst::Normalize(_) => true,
                    Inst::Unary(UnOp::Neg, a) => check(b, a, depth + 1),
                    Inst::Phi { then_value, else_value, .. } => check(b, then_value, depth + 1) && check(b, else_value, depth + 1),
                    _ => false,
                }
        }
        check(&self.b, v, 0)
    }

    pub(super) fn cross(&mut self, a: Value, b: Value) -> Value {
        let [ax, ay, az] = [0u8, 1, 2].map(|k| self.push(Inst::Extract(a, k), Ty::Float));
        let [bx, by, bz] = [0u8, 1, 2].map(|k| self.push(Inst::Extract(b, k), Ty::Float));
        let mut component = |p: Value, q: Value, r: Value, s: Value| {
            let left = self.push(Inst::Binary(BinOp::Mul, p, q), Ty::Float);
            let right = self.push(Inst::Binary(BinOp::Mul, r, s), Ty::Float);
            self.push(Inst::Binary(BinOp::Sub, left, right), Ty::Float)
        };
        let x = component(ay, bz, az, by);
        let y = component(az, bx, ax, bz);
        let z = component(ax, by, ay, bx);
        self.push(Inst::MakeVec(x, y, z), Ty::Vec3)
    }

    pub(super) fn texture(&mut self, args: &'a [ast::Expr], span: &Span) -> Option<Typed> {
        if args.len() != 3 {
            self.error(span.clone(), format!("`texture` takes 3 arguments (\"name\", s, t), found {}", args.len()));
            return None;
        }
        let ExprKind::String(name) = &args[0].node else {
            self.error(args[0].span.clone(), "the first argument of `texture` must be a string: the texture's file name");
            return None;
        };
        let s = self.value_of_type(&args[1], Ty::Float);
        let t = self.value_of_type(&args[2], Ty::Float);
        let index = match self.textures.iter().position(|r| r.name == *name) {
            Some(i) => i,
            None => {
                self.textures.push(TextureRef { name: name.clone(), span: args[0].span.clone() });
                self.textures.len() - 1
            }
        };
        Some((self.push(Inst::Texture(index as u32, s?, t?), Ty::Vec3), Ty::Vec3))
    }
}
