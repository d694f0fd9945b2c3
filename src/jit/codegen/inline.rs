//! Inline interval arithmetic: `+ - * /`, `sq`, `sqrt`, `abs`, `floor` and `ceil` on registers,
//! branch-free, each exactly the bits of its `shadecut_runtime::ival` function. The finite
//! form's sums and every outward conversion work on both bounds at once ([`super::lanes`]).
//!
//! Two forms. The finite form, for operands checked finite, is exact when its result is
//! finite too (the common case). Where infinite bounds are common (a division by an interval,
//! which may hold 0, and what such a result feeds), the infinity-aware form is exact for
//! infinite bounds as well.
//!
//! Whatever neither form does exactly ORs "not exact" into one bail flag (a Cranelift
//! variable, so it flows through the ifs); at the end the function, when the flag is set,
//! calls the whole variant again compiled with runtime calls (`IntervalCode::Calls`, compiled
//! on the first bail by `jit::fallback`) and returns that. So the result is always the
//! runtime's, bit for bit: the inline code's results are used only for evaluations that
//! never left its exact domain. (A branch per operation to the runtime instead was measured
//! twice as slow: the calls' clobbered registers cost spills on the fast side as well.)
//!
//! What sets the flag: in the finite form a non-finite operand or result bound (those are
//! summed as widths, and the sum checked with the flag: `bail_unless_finite`) or a divisor
//! holding 0; in the infinity-aware form `inf - inf` and `inf / inf` corners, `0 * inf`
//! where the infinite side is a point, and `0 / [0, 0]`; in both `sqrt` of a wholly negative
//! interval, and a quotient corner below the smallest subnormal (there the runtime's choice
//! between `-0` and `+0` depends on the corner order, which the f64 min/max here does not
//! keep).

use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{self, InstBuilder, MemFlagsData, types};
use cranelift_module::Module;

use crate::ir::{BinOp, UnOp};

use super::Gen;
use super::repr::{CV, Iv};

/// An operation with an inline form.
#[derive(Clone, Copy)]
enum Op {
    Un(UnOp),
    Bin(BinOp),
}

/// f64 quotients of magnitude below this (and not zero) bail: the smallest subnormal f32.
/// Only such a corner converts outward to a zero it is not (`down` of a positive one is
/// `+0`, `up` of a negative one `-0`), and only a zero can differ in bits between converting
/// each corner (the runtime) and converting the f64 min and max (here): `down` and `up` are
/// monotone, so the values agree, and equal nonzero floats have equal bits.
const UNDERFLOW: f64 = f32::from_bits(1) as f64;

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    /// ORs `cond` (an `i8` 0/1) into the bail flag.
    pub(super) fn bail_if(&mut self, cond: ir::Value) {
        if let Some(bail) = self.bail {
            let old = self.b.use_var(bail.flag);
            let new = self.b.ins().bor(old, cond);
            self.b.def_var(bail.flag, new);
        }
    }

    /// Bails unless both bounds of `x` are finite: `hi - lo` is not finite for an infinite
    /// bound (nor for a finite pair whose difference overflows, which is merely cautious).
    /// The widths are summed, and the sum is checked once, before the result is returned
    /// (`Gen::fall_back_if_bailed`): a sum of widths is finite exactly when they all are
    /// (short of an overflow, cautious again; no width is `-inf` without a NaN or `+inf`
    /// beside it). That is two instructions a check instead of six (compare, flag, or), and
    /// measured 2-8% faster on ggx, uber and ward (`examples/eval_loop.rs`, alternating runs).
    /// Bounds already checked on the way here are not checked again.
    pub(super) fn bail_unless_finite(&mut self, x: Iv) {
        if self.finite.contains(&x.lo) && self.finite.contains(&x.hi) {
            return;
        }
        if let Some(bail) = self.bail {
            let width = self.b.ins().fsub(x.hi, x.lo);
            let sum = self.b.use_var(bail.widths);
            let sum = self.b.ins().fadd(sum, width);
            self.b.def_var(bail.widths, sum);
        }
        self.finite.insert(x.lo);
        self.finite.insert(x.hi);
    }

    /// The intervals of a lifted value (none for a point or boolean).
    fn intervals(v: &CV) -> &[Iv] {
        match v {
            CV::I(i) => std::slice::from_ref(i),
            CV::X(x) => x,
            _ => &[],
        }
    }

    /// Does `v` hold a bound made where infinities are common (see [`Self::inline_op`])?
    pub(super) fn may_be_infinite(&self, v: CV) -> bool {
        Self::intervals(&v).iter().any(|i| self.maybe_infinite.contains(&i.lo) || self.maybe_infinite.contains(&i.hi))
    }

    pub(super) fn mark_may_be_infinite(&mut self, v: CV) {
        for i in Self::intervals(&v) {
            self.maybe_infinite.insert(i.lo);
            self.maybe_infinite.insert(i.hi);
        }
    }

    /// The value of an `f32const`, if `x` is one.
    pub(super) fn const_f32(&self, x: ir::Value) -> Option<f32> {
        let ir::ValueDef::Result(inst, _) = self.b.func.dfg.value_def(x) else { return None };
        match self.b.func.dfg.insts[inst] {
            ir::InstructionData::UnaryIeee32 { opcode: ir::Opcode::F32const, imm } => Some(f32::from_bits(imm.bits())),
            _ => None,
        }
    }

    /// Emits `body` with the set of checked bounds restored afterwards: a check in one side
    /// of an if does not cover the other side or what follows.
    pub(super) fn scoped<T>(&mut self, body: impl FnOnce(&mut Self) -> T) -> T {
        let saved = self.finite.clone();
        let r = body(self);
        self.finite = saved;
        r
    }

    /// The inline form of a lifted unary op, when there is one.
    pub(super) fn inline_unary(&mut self, op: UnOp, x: Iv) -> Option<Iv> {
        matches!(op, UnOp::Abs | UnOp::Sq | UnOp::Sqrt | UnOp::Floor | UnOp::Ceil).then(|| self.inline_op(Op::Un(op), &[x]))
    }

    /// The inline form of a lifted binary op, when there is one.
    pub(super) fn inline_binary(&mut self, op: BinOp, a: Iv, b: Iv) -> Option<Iv> {
        matches!(op, BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div).then(|| self.inline_op(Op::Bin(op), &[a, b]))
    }

    /// Emits `op` inline, in one of two forms. The finite form assumes finite operands
    /// (checked, once each) and checks its result. The infinity-aware form is exact for
    /// infinite bounds too, bailing only where a corner is NaN (`inf - inf`, `0 * inf`,
    /// `inf / inf`: the runtime has special rules there); it is used where infinities are
    /// common: a division by an interval (which may hold 0) and whatever such a result
    /// feeds, whose results count as possibly infinite in turn.
    fn inline_op(&mut self, op: Op, x: &[Iv]) -> Iv {
        let may_be_infinite = x.iter().any(|&i| self.may_be_infinite(CV::I(i)));
        let lifted_divisor = matches!(op, Op::Bin(BinOp::Div)) && x[1].lo != x[1].hi;
        if !may_be_infinite && !lifted_divisor {
            for &i in x {
                self.bail_unless_finite(i);
            }
            if matches!(op, Op::Bin(BinOp::Div)) {
                let z = self.holds_zero(x[1]);
                self.bail_if(z);
            }
            let r = self.compute(op, x);
            self.bail_unless_finite(r);
            return r;
        }
        let r = match op {
            Op::Bin(BinOp::Add) => self.inf_add(x[0], x[1], false),
            Op::Bin(BinOp::Sub) => self.inf_add(x[0], x[1], true),
            Op::Bin(BinOp::Mul) => self.inf_mul(x[0], x[1]),
            Op::Bin(_) => self.inf_div(x[0], x[1]),
            // The unary forms are exact for infinite bounds as they are.
            Op::Un(_) => self.compute(op, x),
        };
        self.mark_may_be_infinite(CV::I(r));
        r
    }

    /// `lo <= 0 <= hi` (as `Interval::has_zero`).
    fn holds_zero(&mut self, x: Iv) -> ir::Value {
        let zero = self.f32c(0.0);
        let lo_le0 = self.b.ins().fcmp(FloatCC::LessThanOrEqual, x.lo, zero);
        let hi_ge0 = self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, x.hi, zero);
        self.b.ins().band(lo_le0, hi_ge0)
    }

    /// The arithmetic of `op` on operands known finite (a divisor known to lack 0).
    fn compute(&mut self, op: Op, x: &[Iv]) -> Iv {
        match op {
            Op::Un(UnOp::Abs) => self.inline_abs(x[0]),
            Op::Un(UnOp::Sq) => self.inline_sq(x[0]),
            Op::Un(UnOp::Sqrt) => self.inline_sqrt(x[0]),
            Op::Un(UnOp::Floor) => Iv { lo: self.b.ins().floor(x[0].lo), hi: self.b.ins().floor(x[0].hi), nan: x[0].nan },
            Op::Un(_) => Iv { lo: self.b.ins().ceil(x[0].lo), hi: self.b.ins().ceil(x[0].hi), nan: x[0].nan },
            Op::Bin(BinOp::Add) => self.inline_add(x[0], x[1], false),
            Op::Bin(BinOp::Sub) => self.inline_add(x[0], x[1], true),
            Op::Bin(BinOp::Mul) => self.inline_mul(x[0], x[1]),
            Op::Bin(_) => self.inline_div(x[0], x[1]),
        }
    }

    /// The TwoSum error of `a + b` (as `shadecut_runtime::two_sum`, operation for operation).
    fn two_sum_err(&mut self, a: ir::Value, b: ir::Value, s: ir::Value) -> ir::Value {
        let bb = self.b.ins().fsub(s, a);
        let t = self.b.ins().fsub(s, bb);
        let t = self.b.ins().fsub(a, t);
        let u = self.b.ins().fsub(b, bb);
        self.b.ins().fadd(t, u)
    }

    /// One f32 step away from zero... towards `-inf` for `down`, `+inf` otherwise, in five
    /// instructions: `bits ∓ (sign | 1)`. Only for values that are not the zero it would step
    /// across (`+0` down, `-0` up): the rounding that needs the step never yields those (a
    /// nearest rounding that went up is not `+0`: that rounding keeps the sign of a value
    /// below it). A NaN or wrapped result from an infinite value is not finite, so it bails.
    ///
    /// Only where `cond` (an `i8` 0/1) holds, `x` otherwise: the choice is made on the integer
    /// bits (`bits ∓ ((sign | 1) & -cond)`), because a select between two floats is a branch
    /// on x64 and whether a rounding went inward is a coin toss the predictor loses. Measured
    /// side by side (`cargo bench --bench jit`, medians of 7 runs): ggx s3 1007 -> 515 ns,
    /// ward s3 1144 -> 448 ns; a select here instead gave 788 and 745 ns.
    fn step_if(&mut self, x: ir::Value, down: bool, cond: ir::Value) -> ir::Value {
        let bits = self.b.ins().bitcast(types::I32, MemFlagsData::new(), x);
        let sign = self.b.ins().sshr_imm_u(bits, 31);
        let dir = self.b.ins().bor_imm_u(sign, 1);
        let c = self.b.ins().uextend(types::I32, cond);
        let mask = self.b.ins().ineg(c);
        let dir = self.b.ins().band(dir, mask);
        let r = if down { self.b.ins().isub(bits, dir) } else { self.b.ins().iadd(bits, dir) };
        self.b.ins().bitcast(types::F32, MemFlagsData::new(), r)
    }

    fn to_f64(&mut self, x: ir::Value) -> ir::Value {
        self.b.ins().fpromote(types::F64, x)
    }

    /// The bounds of `b` or, for a subtraction, of `-b`.
    fn addend(&mut self, b: Iv, sub: bool) -> (ir::Value, ir::Value) {
        if sub { (self.b.ins().fneg(b.hi), self.b.ins().fneg(b.lo)) } else { (b.lo, b.hi) }
    }

    /// One bound of a sum for any bounds, `add_down` (`down`) or `add_up`: the
    /// round-to-nearest sum, stepped one ulp outward when TwoSum says inexact (inexact sums
    /// are never zero, so `step` applies); an infinite operand makes the sum exact, a finite
    /// overflow steps inward from the infinity (as `next_down(inf)`) or stays at it, and
    /// `inf + -inf` (the runtime's special corners) bails. (The finite form's sums are
    /// [`Self::directed_sum_pair`].)
    fn directed_sum(&mut self, a: ir::Value, b: ir::Value, down: bool) -> ir::Value {
        let s = self.b.ins().fadd(a, b);
        let e = self.two_sum_err(a, b, s);
        let zero = self.f32c(0.0);
        let mut keep = self.b.ins().fcmp(if down { FloatCC::GreaterThanOrEqual } else { FloatCC::LessThanOrEqual }, e, zero);
        let is_nan = self.isnan(s);
        self.bail_if(is_nan);
        let stays = self.equals(s, if down { f32::NEG_INFINITY } else { f32::INFINITY });
        for c in [self.is_inf(a), self.is_inf(b), stays] {
            keep = self.b.ins().bor(keep, c);
        }
        let step = self.b.ins().bxor_imm_u(keep, 1);
        self.step_if(s, down, step)
    }

    /// `a + b` or `a - b` as `ival::add` for finite bounds: directed sums, NaN flag the union.
    fn inline_add(&mut self, a: Iv, b: Iv, sub: bool) -> Iv {
        let (blo, bhi) = self.addend(b, sub);
        let (lo, hi) = self.directed_sum_pair((a.lo, a.hi), (blo, bhi));
        let nan = self.union_nan(a, b, &[]);
        Iv { lo, hi, nan }
    }

    /// The f64 products (or, `quotients`, quotients) of the corners in the runtime's order,
    /// without the repeats of a point operand (a point's bounds are one value): the min/max
    /// fold over `[p, q, p, q]` or `[p, p, q, q]` picks what it picks over `[p, q]`.
    fn corner_values(&mut self, a: Iv, b: Iv, quotients: bool) -> Vec<ir::Value> {
        let (al, ah, bl, bh) = (self.to_f64(a.lo), self.to_f64(a.hi), self.to_f64(b.lo), self.to_f64(b.hi));
        let all = [(al, bl), (al, bh), (ah, bl), (ah, bh)];
        let pairs = match (a.lo == a.hi, b.lo == b.hi) {
            (true, true) => vec![all[0]],
            (true, false) => vec![all[0], all[1]],
            (false, true) => vec![all[0], all[2]],
            (false, false) => all.to_vec(),
        };
        pairs.into_iter().map(|(x, y)| if quotients { self.b.ins().fdiv(x, y) } else { self.b.ins().fmul(x, y) }).collect()
    }

    /// Is the f64 quotient `q` below the smallest subnormal f32 without being zero (see
    /// [`UNDERFLOW`])?
    fn underflows(&mut self, q: ir::Value) -> ir::Value {
        let tiny = self.b.ins().f64const(UNDERFLOW);
        let zero64 = self.b.ins().f64const(0.0);
        let m = self.b.ins().fabs(q);
        let small = self.b.ins().fcmp(FloatCC::LessThan, m, tiny);
        let nonzero = self.b.ins().fcmp(FloatCC::NotEqual, m, zero64);
        self.b.ins().band(small, nonzero)
    }

    /// The min (first of equals wins, as `lo = lo.min(p)` from `+inf`) and max of corner
    /// values, in order.
    fn fold_min_max(&mut self, corners: &[ir::Value]) -> (ir::Value, ir::Value) {
        let (mut lo, mut hi) = (corners[0], corners[0]);
        for &p in &corners[1..] {
            lo = self.min_of(p, lo);
            hi = self.max_of(p, hi);
        }
        (lo, hi)
    }

    /// `a * b` as `ival::mul`'s finite path: the four exact f64 products folded in the same
    /// order, converted outward.
    fn inline_mul(&mut self, a: Iv, b: Iv) -> Iv {
        let corners = self.corner_values(a, b, false);
        let (lo, hi) = self.fold_min_max(&corners);
        let (lo, hi) = self.outward(lo, hi);
        let nan = self.union_nan(a, b, &[]);
        Iv { lo, hi, nan }
    }

    /// `a / b` as `ival::div` for a divisor without 0: the four f64 quotients, each converted
    /// outward there; converting only the min and max is the same value, and the same bits
    /// unless a corner underflows (bailed).
    fn inline_div(&mut self, a: Iv, b: Iv) -> Iv {
        let corners = self.corner_values(a, b, true);
        for &q in &corners {
            let under = self.underflows(q);
            self.bail_if(under);
        }
        let (lo, hi) = self.fold_min_max(&corners);
        let (lo, hi) = self.outward(lo, hi);
        let nan = self.union_nan(a, b, &[]);
        Iv { lo, hi, nan }
    }

    /// `ival::sq`: exact f64 squares of the bounds, `[0, max]` across 0, converted outward.
    fn inline_sq(&mut self, x: Iv) -> Iv {
        let (lo, hi) = self.square_range(x);
        let (lo, hi) = self.outward(lo, hi);
        Iv { lo, hi, nan: x.nan }
    }

    /// The smallest and largest exact f64 square over `x` (the runtime's `sq_range64`).
    pub(super) fn square_range(&mut self, x: Iv) -> (ir::Value, ir::Value) {
        // Branch-free, in `maxsd`s (see `max_of`): the smallest square is that of
        // max(lo, -hi, 0) (lo on or above 0, -hi on or below, 0 across), the largest the
        // larger square. Squares are never -0, so these are the runtime's bits.
        let (l, h) = (self.to_f64(x.lo), self.to_f64(x.hi));
        let ll = self.b.ins().fmul(l, l);
        let hh = self.b.ins().fmul(h, h);
        let hi = self.max_of(hh, ll);
        let nh = self.b.ins().fneg(h);
        let zero64 = self.b.ins().f64const(0.0);
        let m = self.max_of(l, nh);
        let m = self.max_of(m, zero64);
        let lo = self.b.ins().fmul(m, m);
        (lo, hi)
    }

    /// `x < y ? x : y` (f32 or f64): the select shape x64 lowers to one `minss` / `minsd`,
    /// which makes exactly this choice (`y` for equals and NaN). Any other float select
    /// becomes a branch there.
    pub(super) fn min_of(&mut self, x: ir::Value, y: ir::Value) -> ir::Value {
        let lt = self.b.ins().fcmp(FloatCC::LessThan, x, y);
        self.b.ins().select(lt, x, y)
    }

    /// `x > y ? x : y` (f32 or f64), one `maxss` / `maxsd` (as [`Self::min_of`]).
    pub(super) fn max_of(&mut self, x: ir::Value, y: ir::Value) -> ir::Value {
        let gt = self.b.ins().fcmp(FloatCC::LessThan, y, x);
        self.b.ins().select(gt, x, y)
    }

    /// `ival::sqrt`: a negative lower bound is clamped to 0 and flags NaN; a wholly negative
    /// interval bails (the runtime's `NAN_ONLY`).
    fn inline_sqrt(&mut self, x: Iv) -> Iv {
        let zero = self.f32c(0.0);
        let all_neg = self.b.ins().fcmp(FloatCC::LessThan, x.hi, zero);
        self.bail_if(all_neg);
        let neg = self.b.ins().fcmp(FloatCC::LessThan, x.lo, zero);
        let nan = self.b.ins().bor(x.nan, neg);
        let l = self.b.ins().select(neg, zero, x.lo);
        let l = self.to_f64(l);
        let h = self.to_f64(x.hi);
        let sl = self.b.ins().sqrt(l);
        let sh = self.b.ins().sqrt(h);
        let (lo, hi) = self.outward(sl, sh);
        Iv { lo, hi, nan }
    }

    /// `ival::abs`: itself, its negation, or `[0, max(-lo, hi)]` across 0.
    fn inline_abs(&mut self, x: Iv) -> Iv {
        let zero = self.f32c(0.0);
        let nonneg = self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, x.lo, zero);
        let nonpos = self.b.ins().fcmp(FloatCC::LessThanOrEqual, x.hi, zero);
        let (nl, nh) = (self.b.ins().fneg(x.hi), self.b.ins().fneg(x.lo));
        let gt = self.b.ins().fcmp(FloatCC::GreaterThan, x.hi, nh);
        let top = self.b.ins().select(gt, x.hi, nh);
        let lo = self.b.ins().select(nonpos, nl, zero);
        let lo = self.b.ins().select(nonneg, x.lo, lo);
        let hi = self.b.ins().select(nonpos, nh, top);
        let hi = self.b.ins().select(nonneg, x.hi, hi);
        Iv { lo, hi, nan: x.nan }
    }

    /// `ival::assume_abs` inline, branch-free: `x` narrowed to `[-bound.hi, bound.hi]` where
    /// the bound is not NaN, at least 0, and meets `x` (`ival::assume`); `x` otherwise.
    pub(super) fn inline_assume_abs(&mut self, x: Iv, bound: Iv) -> Iv {
        let zero = self.f32c(0.0);
        let ge0 = self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, bound.hi, zero);
        let no_nan = self.b.ins().bxor_imm_u(bound.nan, 1);
        let ok = self.b.ins().band(ge0, no_nan);
        let lo = self.b.ins().fneg(bound.hi);
        self.narrow_to(x, lo, bound.hi, ok)
    }

    /// `ival::assume(x, lo, hi)` where `ok` (an `i8` 0/1) holds, `x` elsewhere:
    /// `l = lo > x.lo ? lo : x.lo`, `h = hi < x.hi ? hi : x.hi`, taken when `l <= h`.
    fn narrow_to(&mut self, x: Iv, lo: ir::Value, hi: ir::Value, ok: ir::Value) -> Iv {
        let l = self.max_of(lo, x.lo);
        let h = self.min_of(hi, x.hi);
        let meets = self.b.ins().fcmp(FloatCC::LessThanOrEqual, l, h);
        let take = self.b.ins().band(ok, meets);
        let lo = self.b.ins().select(take, l, x.lo);
        let hi = self.b.ins().select(take, h, x.hi);
        Iv { lo, hi, nan: x.nan }
    }

    /// `ival::assume_dot` inline, branch-free, operation for operation in f64 (the same
    /// order, so the same bits): the candidate range from the gaps between the boxes, taken
    /// only where `nb` is a finite bound up to 2^100 and every box end is finite, and only
    /// where it meets `d` (`ival::assume`); `d` otherwise. Measured: a call with its 24
    /// stores cost about 40-60 ns a dot product, the cluster bound of phong 2x s2.
    pub(super) fn inline_assume_dot(&mut self, d: Iv, a: [Iv; 3], b: [Iv; 3], nb: Iv) -> Iv {
        const RA: f64 = 1.0 + 1.0 / 2_097_152.0;
        let f64c = |g: &mut Self, x: f64| g.b.ins().f64const(x);
        // Which operands bound anything: finite ends, and 0 <= nb.hi <= 2^100 without NaN.
        let zero = self.f32c(0.0);
        let limit = self.f32c(f32::powi(2.0, 100));
        let ge0 = self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, nb.hi, zero);
        let le_limit = self.b.ins().fcmp(FloatCC::LessThanOrEqual, nb.hi, limit);
        let no_nan = self.b.ins().bxor_imm_u(nb.nan, 1);
        let mut ok = self.b.ins().band(ge0, le_limit);
        ok = self.b.ins().band(ok, no_nan);
        let inf = self.f32c(f32::INFINITY);
        for i in a.iter().chain(b.iter()) {
            for end in [i.lo, i.hi] {
                let m = self.b.ins().fabs(end);
                let finite = self.b.ins().fcmp(FloatCC::LessThan, m, inf);
                ok = self.b.ins().band(ok, finite);
            }
        }
        let zero64 = f64c(self, 0.0);
        let (mut near, mut far) = (zero64, zero64);
        for k in 0..3 {
            let (al, ah, bl, bh) = (self.to_f64(a[k].lo), self.to_f64(a[k].hi), self.to_f64(b[k].lo), self.to_f64(b[k].hi));
            // gap = max(max(al - bh, bl - ah), 0), opposite = max(max(al + bl, -ah - bh), 0),
            // as f64::max (no NaN here where `ok` holds).
            let g1 = self.b.ins().fsub(al, bh);
            let g2 = self.b.ins().fsub(bl, ah);
            let gap = self.max_of(g1, g2);
            let gap = self.max_of(gap, zero64);
            let o1 = self.b.ins().fadd(al, bl);
            let nah = self.b.ins().fneg(ah);
            let o2 = self.b.ins().fsub(nah, bh);
            let opposite = self.max_of(o1, o2);
            let opposite = self.max_of(opposite, zero64);
            let gg = self.b.ins().fmul(gap, gap);
            near = self.b.ins().fadd(near, gg);
            let oo = self.b.ins().fmul(opposite, opposite);
            far = self.b.ins().fadd(far, oo);
        }
        let rb = self.to_f64(nb.hi);
        let ra2 = f64c(self, RA * RA);
        let rb2 = self.b.ins().fmul(rb, rb);
        let s = self.b.ins().fadd(ra2, rb2);
        let k = f64c(self, 3.000_000_2 * f64::powi(2.0, -24) * RA);
        let r1 = self.b.ins().fmul(k, rb);
        let sub = f64c(self, 3.0 * f64::powi(2.0, -150));
        let r1 = self.b.ins().fadd(r1, sub);
        let tiny = f64c(self, f64::powi(2.0, -40));
        let r2 = self.b.ins().fmul(s, tiny);
        let rounding = self.b.ins().fadd(r1, r2);
        let two = f64c(self, 2.0);
        let hi = self.b.ins().fsub(s, near);
        let hi = self.b.ins().fdiv(hi, two);
        let hi = self.b.ins().fadd(hi, rounding);
        let lo = self.b.ins().fsub(s, far);
        let lo = self.b.ins().fneg(lo);
        let lo = self.b.ins().fdiv(lo, two);
        let lo = self.b.ins().fsub(lo, rounding);
        let (lo, hi) = self.outward(lo, hi);
        self.narrow_to(d, lo, hi, ok)
    }

    fn is_inf(&mut self, x: ir::Value) -> ir::Value {
        let m = self.b.ins().fabs(x);
        let inf = self.f32c(f32::INFINITY);
        self.b.ins().fcmp(FloatCC::Equal, m, inf)
    }

    fn equals(&mut self, x: ir::Value, c: f32) -> ir::Value {
        let k = self.f32c(c);
        self.b.ins().fcmp(FloatCC::Equal, x, k)
    }

    /// `ival::add` / `ival::sub` for any bounds.
    fn inf_add(&mut self, a: Iv, b: Iv, sub: bool) -> Iv {
        let (blo, bhi) = self.addend(b, sub);
        let lo = self.directed_sum(a.lo, blo, true);
        let hi = self.directed_sum(a.hi, bhi, false);
        // A NaN flag where an infinity meets its opposite inside the operands.
        let t1 = self.equals(a.hi, f32::INFINITY);
        let t2 = self.equals(blo, f32::NEG_INFINITY);
        let c1 = self.b.ins().band(t1, t2);
        let t3 = self.equals(a.lo, f32::NEG_INFINITY);
        let t4 = self.equals(bhi, f32::INFINITY);
        let c2 = self.b.ins().band(t3, t4);
        let nan = self.union_nan(a, b, &[c1, c2]);
        Iv { lo, hi, nan }
    }

    /// The NaN flag of a binary op: either operand's, or any of `extra` (the op's own
    /// sources of NaN inside the operands).
    fn union_nan(&mut self, a: Iv, b: Iv, extra: &[ir::Value]) -> ir::Value {
        let mut nan = self.b.ins().bor(a.nan, b.nan);
        for &c in extra {
            nan = self.b.ins().bor(nan, c);
        }
        nan
    }

    /// Does `x` have an infinite bound?
    fn has_inf(&mut self, x: Iv) -> ir::Value {
        let l = self.equals(x.lo, f32::NEG_INFINITY);
        let h = self.equals(x.hi, f32::INFINITY);
        self.b.ins().bor(l, h)
    }

    /// `ival::mul` for any bounds: the corner products (infinite ones exact); a `0 * inf`
    /// corner counts as `+0` when the infinite side also has finite values (which multiply
    /// the 0 to 0), and bails otherwise; NaN flagged where 0 meets an infinity inside the
    /// operands.
    fn inf_mul(&mut self, a: Iv, b: Iv) -> Iv {
        let products = self.corner_values(a, b, false);
        let zero64 = self.b.ins().f64const(0.0);
        let mut any_nan = self.i8c(0);
        let mut corners = Vec::with_capacity(products.len());
        for p in products {
            let n = self.b.ins().fcmp(FloatCC::Unordered, p, p);
            any_nan = self.b.ins().bor(any_nan, n);
            corners.push(self.b.ins().select(n, zero64, p));
        }
        let (pa, pb) = (self.infinite_point(a), self.infinite_point(b));
        let no_finite = self.b.ins().bor(pa, pb);
        let bad = self.b.ins().band(any_nan, no_finite);
        self.bail_if(bad);
        let (lo, hi) = self.fold_min_max(&corners);
        let (lo, hi) = self.outward(lo, hi);
        let (za, zb) = (self.holds_zero(a), self.holds_zero(b));
        let (ia, ib) = (self.has_inf(a), self.has_inf(b));
        let c1 = self.b.ins().band(za, ib);
        let c2 = self.b.ins().band(zb, ia);
        let nan = self.union_nan(a, b, &[c1, c2]);
        Iv { lo, hi, nan }
    }

    /// Is `x` the point 0 (either sign at either end)?
    fn zero_point(&mut self, x: Iv) -> ir::Value {
        let l = self.equals(x.lo, 0.0);
        let h = self.equals(x.hi, 0.0);
        self.b.ins().band(l, h)
    }

    /// Is `x` the point `+inf` or `-inf` (no finite value, as `!has_finite`)?
    fn infinite_point(&mut self, x: Iv) -> ir::Value {
        let same = self.b.ins().fcmp(FloatCC::Equal, x.lo, x.hi);
        let inf = self.is_inf(x.lo);
        self.b.ins().band(same, inf)
    }

    /// `ival::div` for any bounds. A divisor holding 0 gives everything (or `[0, 0]` for a
    /// zero dividend); otherwise the corner quotients as [`Self::inline_div`], bailing on
    /// `inf / inf` corners and `0 / 0`.
    fn inf_div(&mut self, a: Iv, b: Iv) -> Iv {
        let hz = self.holds_zero(b);
        let corners = self.corner_values(a, b, true);
        let not_hz = self.b.ins().bxor_imm_u(hz, 1);
        for &q in &corners {
            let n = self.b.ins().fcmp(FloatCC::Unordered, q, q);
            let under = self.underflows(q);
            let bad = self.b.ins().bor(n, under);
            let bad = self.b.ins().band(bad, not_hz);
            self.bail_if(bad);
        }
        let (qlo, qhi) = self.fold_min_max(&corners);
        let (qlo, qhi) = self.outward(qlo, qhi);
        // Divisor holding 0: `[0, 0]` for a zero dividend (`0 / [0, 0]` bails: NaN only),
        // else everything.
        let (a_zero, b_zero) = (self.zero_point(a), self.zero_point(b));
        let nan_only = self.b.ins().band(a_zero, b_zero);
        let nan_only = self.b.ins().band(nan_only, hz);
        self.bail_if(nan_only);
        let zero = self.f32c(0.0);
        let (ninf, inf) = (self.f32c(f32::NEG_INFINITY), self.f32c(f32::INFINITY));
        let all_lo = self.b.ins().select(a_zero, zero, ninf);
        let all_hi = self.b.ins().select(a_zero, zero, inf);
        let lo = self.b.ins().select(hz, all_lo, qlo);
        let hi = self.b.ins().select(hz, all_hi, qhi);
        // NaN flag: `x / 0` of a zero dividend, or an infinity by an infinity.
        let za = self.holds_zero(a);
        let (ia, ib) = (self.has_inf(a), self.has_inf(b));
        let both_inf = self.b.ins().band(ia, ib);
        let extra = self.b.ins().bor(za, both_inf);
        let extra = self.b.ins().band(extra, hz);
        let nan = self.union_nan(a, b, &[extra]);
        Iv { lo, hi, nan }
    }
}
