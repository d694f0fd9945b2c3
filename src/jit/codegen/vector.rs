//! `length` and `normalize` inline in a bounding variant's fast path: the runtime's fast
//! forms (`ival::length`, `ival::normalize`: round-to-nearest f64 and an error window, the
//! same operations in the same order, so the same bits), each result's two bounds in the
//! lanes of one `f64x2` as `[-lo, hi]`, so that both round up. Where the runtime would take
//! its exact path (an f32 value inside a window) or a bound is not finite, the fast path bails
//! (see [`super::inline`]). Inputs that may well be infinite keep the call.

use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{self, InstBuilder, types};
use cranelift_module::Module;
use shadecut_runtime::ival::{ONE_BELOW, SQRT_EPS};

use super::Gen;
use super::lanes::F64_NEG_LANE0;
use super::repr::Iv;

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    fn pair64(&mut self, a: ir::Value, b: ir::Value) -> ir::Value {
        let v = self.b.ins().scalar_to_vector(types::F64X2, a);
        self.b.ins().insertlane(v, b, 1)
    }

    fn splat64(&mut self, x: f64) -> ir::Value {
        self.f64x2c([x, x])
    }

    /// `c ? x : y` lane by lane, for an `f64x2` compare `c`.
    fn select64(&mut self, c: ir::Value, x: ir::Value, y: ir::Value) -> ir::Value {
        let c = self.lanes_as(types::F64X2, c);
        self.b.ins().bitselect(c, x, y)
    }

    /// The squares' ranges of a box (checked finite), as the runtime's `sq_range64`.
    fn square_ranges(&mut self, x: [Iv; 3]) -> [(ir::Value, ir::Value); 3] {
        for c in x {
            self.bail_unless_finite(c);
        }
        x.map(|c| self.square_range(c))
    }

    /// `ival::length` by its fast form: `sqrt` of the two sums (in the runtime's order, both
    /// sums at once), the window `q ∓ q·SQRT_EPS` (none for one nonzero square), the lower
    /// bound `down_in` (lane 0, negated), the upper `up_in`.
    pub(super) fn inline_length(&mut self, x: [Iv; 3]) -> Iv {
        let s = self.square_ranges(x);
        let t = s.map(|(lo, hi)| self.pair64(lo, hi));
        let sums = self.b.ins().fadd(t[0], t[1]);
        let sums = self.b.ins().fadd(sums, t[2]);
        let q = self.b.ins().sqrt(sums);
        let eps = self.splat64(SQRT_EPS);
        let w = self.b.ins().fmul(q, eps);
        // No window where at most one square is nonzero: the masks are -1 per zero square.
        let zero = self.splat64(0.0);
        let zeros = t.map(|v| self.b.ins().fcmp(FloatCC::Equal, v, zero));
        let count = self.b.ins().iadd(zeros[0], zeros[1]);
        let count = self.b.ins().iadd(count, zeros[2]);
        let minus_two = self.b.ins().iconst(types::I64, -2);
        let minus_two = self.b.ins().splat(types::I64X2, minus_two);
        let exact = self.b.ins().icmp(ir::condcodes::IntCC::SignedLessThanOrEqual, count, minus_two);
        let w = self.select64(exact, zero, w);
        // [-q_lo, q_hi] ∓ w: lane 0 is `-(q + w)` and `-(q - w)`, the negated window (round to
        // nearest is symmetric, so these are the runtime's `wh` and `wl` negated, bit for bit).
        let neg = self.f64x2c(F64_NEG_LANE0);
        let signed = self.b.ins().bxor(q, neg);
        let xs = self.b.ins().fsub(signed, w);
        let ys = self.b.ins().fadd(signed, w);
        let (lo, hi) = self.up_in_lanes(xs, ys);
        let nan = self.b.ins().bor(x[0].nan, x[1].nan);
        let nan = self.b.ins().bor(nan, x[2].nan);
        Iv { lo, hi, nan }
    }

    /// `ival::normalize` by its fast form (`nf_fast`), one component's two bounds per `f64x2`:
    /// lane 0 the lower bound's end negated, lane 1 the upper's, so that each lane's `a` is
    /// the value whose bound rounds up. Per lane: `|f|` is bounded above (the smallest other
    /// squares) where `a > 0`, below (the largest) otherwise; `q = |a| / sqrt(a² + s)`, the
    /// window `q ∓ q·SQRT_EPS` (none when `s = 0`), capped at 1 (at `ONE_BELOW` when
    /// `s > 0`), signed as `a`; `a = 0`
    /// gives the runtime's `+0` bounds. The results lie in [-1, 1], so the runtime's clamps
    /// change nothing, and are finite.
    pub(super) fn inline_normalize(&mut self, x: [Iv; 3]) -> [Iv; 3] {
        let s = self.square_ranges(x);
        let neg = self.f64x2c(F64_NEG_LANE0);
        let zero = self.splat64(0.0);
        let (one, one_below) = (self.splat64(1.0), self.splat64(ONE_BELOW));
        let eps = self.splat64(SQRT_EPS);
        let sign_bit = self.splat64(-0.0);
        let nan = self.b.ins().bor(x[0].nan, x[1].nan);
        let nan = self.b.ins().bor(nan, x[2].nan);
        let mut out = x;
        for k in 0..3 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let s_lo = self.b.ins().fadd(s[i].0, s[j].0);
            let s_hi = self.b.ins().fadd(s[i].1, s[j].1);
            let (s_lo, s_hi) = (self.b.ins().splat(types::F64X2, s_lo), self.b.ins().splat(types::F64X2, s_hi));
            let ends = self.pair(x[k].lo, x[k].hi);
            let ends = self.b.ins().fvpromote_low(ends);
            let a = self.b.ins().bxor(ends, neg);
            let af = self.b.ins().fabs(a);
            let mag_up = self.b.ins().fcmp(FloatCC::GreaterThan, a, zero);
            let s = self.select64(mag_up, s_lo, s_hi);
            let a2 = self.b.ins().fmul(af, af);
            let d = self.b.ins().fadd(a2, s);
            let d = self.b.ins().sqrt(d);
            let q = self.b.ins().fdiv(af, d);
            let w = self.b.ins().fmul(q, eps);
            let exact = self.b.ins().fcmp(FloatCC::Equal, s, zero);
            let w = self.select64(exact, zero, w);
            let cap = self.select64(exact, one, one_below);
            let minus_cap = self.b.ins().fneg(cap);
            let a_sign = self.b.ins().band(a, sign_bit);
            let signed = self.b.ins().bor(q, a_sign);
            let xs = self.b.ins().fsub(signed, w);
            let xs = self.b.ins().fmax(xs, minus_cap);
            let ys = self.b.ins().fadd(signed, w);
            let ys = self.b.ins().fmin(ys, cap);
            let a_zero = self.b.ins().fcmp(FloatCC::Equal, af, zero);
            let xs = self.select64(a_zero, neg, xs);
            let ys = self.select64(a_zero, neg, ys);
            let (lo, hi) = self.up_in_lanes(xs, ys);
            self.finite.insert(lo);
            self.finite.insert(hi);
            out[k] = Iv { lo, hi, nan };
        }
        out
    }
}
