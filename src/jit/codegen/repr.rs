//! How an SSA value is held in the generated code ([`CV`], see the parent module docs), the
//! block-parameter shapes of phis ([`Repr`]), and the conversions, hulls and selects between
//! them.

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{self, BlockArg, InstBuilder, types};
use cranelift_module::Module;

use crate::ir::Ty;

use super::Gen;

#[derive(Clone, Copy, Debug)]
pub(super) struct Iv {
    pub(super) lo: ir::Value,
    pub(super) hi: ir::Value,
    pub(super) nan: ir::Value,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum CV {
    F(ir::Value),
    V([ir::Value; 3]),
    B(ir::Value),
    I(Iv),
    X([Iv; 3]),
    T(ir::Value),
}

/// What the phi/variable slots look like: used to build block parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Repr {
    F,
    V,
    B,
    I,
    X,
    T,
}

impl Repr {
    pub(super) fn of(ty: Ty, lifted: bool) -> Repr {
        match (ty, lifted) {
            (Ty::Float, false) => Repr::F,
            (Ty::Vec3, false) => Repr::V,
            (Ty::Bool, false) => Repr::B,
            (Ty::Float, true) => Repr::I,
            (Ty::Vec3, true) => Repr::X,
            (Ty::Bool, true) => Repr::T,
        }
    }

    pub(super) fn types(self) -> &'static [ir::Type] {
        use types::{F32, I8};
        match self {
            Repr::F => &[F32],
            Repr::V => &[F32, F32, F32],
            Repr::B | Repr::T => &[I8],
            Repr::I => &[F32, F32, I8],
            Repr::X => &[F32, F32, I8, F32, F32, I8, F32, F32, I8],
        }
    }
}

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    pub(super) fn isnan(&mut self, x: ir::Value) -> ir::Value {
        self.b.ins().fcmp(FloatCC::Unordered, x, x)
    }

    /// `Interval::point(x)`: NaN gives `NAN_ONLY` = `[0, 0]` flagged.
    pub(super) fn promote_f(&mut self, x: ir::Value) -> Iv {
        if let Some(c) = self.const_f32(x).filter(|c| !c.is_nan()) {
            // A constant is its own interval (and its check is done now, at compile time).
            if c.is_finite() {
                self.finite.insert(x);
            }
            let nan = self.i8c(0);
            return Iv { lo: x, hi: x, nan };
        }
        let nan = self.isnan(x);
        let zero = self.f32c(0.0);
        let lo = self.b.ins().select(nan, zero, x);
        Iv { lo, hi: lo, nan }
    }

    pub(super) fn to_iv(&mut self, v: CV) -> Result<Iv, String> {
        match v {
            CV::F(x) => Ok(self.promote_f(x)),
            CV::I(i) => Ok(i),
            _ => Err("expected a float".into()),
        }
    }

    pub(super) fn to_box(&mut self, v: CV) -> Result<[Iv; 3], String> {
        match v {
            CV::V(x) => Ok(x.map(|c| self.promote_f(c))),
            CV::X(x) => Ok(x),
            _ => Err("expected a vector".into()),
        }
    }

    pub(super) fn to_tri(&mut self, v: CV) -> Result<ir::Value, String> {
        match v {
            CV::B(b) | CV::T(b) => Ok(b),
            _ => Err("expected a boolean".into()),
        }
    }

    pub(super) fn convert(&mut self, v: CV, r: Repr) -> Result<CV, String> {
        Ok(match (v, r) {
            (CV::F(_), Repr::F) | (CV::V(_), Repr::V) | (CV::B(_), Repr::B) | (CV::I(_), Repr::I) | (CV::X(_), Repr::X) | (CV::T(_), Repr::T) => v,
            (_, Repr::I) => CV::I(self.to_iv(v)?),
            (_, Repr::X) => CV::X(self.to_box(v)?),
            (_, Repr::T) => CV::T(self.to_tri(v)?),
            _ => return Err(format!("cannot merge {v:?} into {r:?}")),
        })
    }

    pub(super) fn hull_iv(&mut self, a: Iv, b: Iv) -> Iv {
        let lo = self.min_of(b.lo, a.lo);
        let hi = self.max_of(b.hi, a.hi);
        let nan = self.b.ins().bor(a.nan, b.nan);
        Iv { lo, hi, nan }
    }

    pub(super) fn hull(&mut self, a: CV, b: CV) -> Result<CV, String> {
        Ok(match (a, b) {
            (CV::I(x), CV::I(y)) => CV::I(self.hull_iv(x, y)),
            (CV::X(x), CV::X(y)) => CV::X([0, 1, 2].map(|c| self.hull_iv(x[c], y[c]))),
            (CV::T(x), CV::T(y)) => {
                let eq = self.b.ins().icmp(IntCC::Equal, x, y);
                let two = self.i8c(2);
                CV::T(self.b.ins().select(eq, x, two))
            }
            _ => return Err("a phi on a tri condition is not lifted".into()),
        })
    }

    fn sel_iv(&mut self, c: ir::Value, a: Iv, b: Iv) -> Iv {
        Iv { lo: self.b.ins().select(c, a.lo, b.lo), hi: self.b.ins().select(c, a.hi, b.hi), nan: self.b.ins().select(c, a.nan, b.nan) }
    }

    pub(super) fn select_cv(&mut self, c: ir::Value, a: CV, b: CV) -> Result<CV, String> {
        Ok(match (a, b) {
            (CV::I(x), CV::I(y)) => CV::I(self.sel_iv(c, x, y)),
            (CV::X(x), CV::X(y)) => CV::X([0, 1, 2].map(|k| self.sel_iv(c, x[k], y[k]))),
            (CV::T(x), CV::T(y)) => CV::T(self.b.ins().select(c, x, y)),
            (CV::B(x), CV::B(y)) => CV::B(self.b.ins().select(c, x, y)),
            (CV::F(x), CV::F(y)) => CV::F(self.b.ins().select(c, x, y)),
            (CV::V(x), CV::V(y)) => CV::V([0, 1, 2].map(|k| self.b.ins().select(c, x[k], y[k]))),
            _ => return Err("mismatched phi sides".into()),
        })
    }
}

pub(super) fn flatten(cv: CV, out: &mut Vec<ir::Value>) {
    match cv {
        CV::F(x) | CV::B(x) | CV::T(x) => out.push(x),
        CV::V(v) => out.extend(v),
        CV::I(i) => out.extend([i.lo, i.hi, i.nan]),
        CV::X(x) => {
            for i in x {
                out.extend([i.lo, i.hi, i.nan]);
            }
        }
    }
}

pub(super) fn unflatten(r: Repr, p: &[ir::Value]) -> CV {
    let iv = |k: usize| Iv { lo: p[k], hi: p[k + 1], nan: p[k + 2] };
    match r {
        Repr::F => CV::F(p[0]),
        Repr::V => CV::V([p[0], p[1], p[2]]),
        Repr::B => CV::B(p[0]),
        Repr::T => CV::T(p[0]),
        Repr::I => CV::I(iv(0)),
        Repr::X => CV::X([iv(0), iv(3), iv(6)]),
    }
}

pub(super) fn block_args(values: &[ir::Value]) -> Vec<BlockArg> {
    values.iter().map(|&v| BlockArg::Value(v)).collect()
}
