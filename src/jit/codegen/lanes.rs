//! An interval's two bounds handled in one SIMD register: the outward conversion of a pair of
//! f64 bounds to f32, and the directed sums of an addition. Each is the scalar form of
//! [`super::inline`] done on both lanes at once (the same bits: the same roundings, compares
//! and integer steps), in about half the instructions, because the scalar forms' compares,
//! flag moves and integer steps are per bound.

use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{self, ConstantData, Endianness, InstBuilder, MemFlagsData, types};
use cranelift_module::Module;

use super::Gen;

/// Lane 0 of a `[lo, hi]` vector is negated (`-0.0` xor) where one rounding rule is to serve
/// both bounds: `down(lo) = -up(-lo)`, bit for bit (zeros included: `up(-0) = -0`,
/// `up(+0) = +0`, and a tiny `x` goes to the same subnormal either way).
pub(super) const F64_NEG_LANE0: [f64; 2] = [-0.0, 0.0];
const F32_NEG_LANE0: [f32; 4] = [-0.0, 0.0, 0.0, 0.0];

fn bytes_f64(v: [f64; 2]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn bytes_f32(v: [f32; 4]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn bytes_i32(v: [i32; 4]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl<'a, 'b, M: Module> Gen<'a, 'b, M> {
    fn vconst(&mut self, ty: ir::Type, bytes: Vec<u8>) -> ir::Value {
        let c = self.b.func.dfg.constants.insert(ConstantData::from(bytes));
        self.b.ins().vconst(ty, c)
    }

    /// Reinterprets a vector as another lane type (no instruction).
    pub(super) fn lanes_as(&mut self, ty: ir::Type, v: ir::Value) -> ir::Value {
        self.b.ins().bitcast(ty, MemFlagsData::new().with_endianness(Endianness::Little), v)
    }

    /// Steps the f32 lanes of `r` one ulp towards `+inf` where `mask` (an `i32x4` of 0 / -1)
    /// is set: `bits + ((sign | 1) & mask)`, as the scalar `step_if` going up.
    fn step_up_lanes(&mut self, r: ir::Value, mask: ir::Value) -> ir::Value {
        let bits = self.lanes_as(types::I32X4, r);
        let sign = self.b.ins().sshr_imm_u(bits, 31);
        let one = self.vconst(types::I32X4, bytes_i32([1; 4]));
        let dir = self.b.ins().bor(sign, one);
        let dir = self.b.ins().band(dir, mask);
        let bits = self.b.ins().iadd(bits, dir);
        self.lanes_as(types::F32X4, bits)
    }

    /// f64 bounds `[lo, hi]` converted outward to f32: `down_f64(lo)` and `up_f64(hi)`, each
    /// the nearest f32 stepped one ulp outward if it went inward (as the runtime's
    /// `down_f64` / `up_f64` and `step_if`). Lane 0 carries `-lo`, so both lanes round up.
    pub(super) fn outward(&mut self, lo: ir::Value, hi: ir::Value) -> (ir::Value, ir::Value) {
        let v = self.b.ins().scalar_to_vector(types::F64X2, lo);
        let v = self.b.ins().insertlane(v, hi, 1);
        let neg = self.vconst(types::F64X2, bytes_f64(F64_NEG_LANE0));
        let v = self.b.ins().bxor(v, neg);
        let r = self.up_lanes(v);
        self.unpair_negated(r)
    }

    /// `up_f64` of both lanes of an `f64x2`, in lanes 0 and 1 of an `f32x4`.
    fn up_lanes(&mut self, v: ir::Value) -> ir::Value {
        let r = self.b.ins().fvdemote(v);
        let r64 = self.b.ins().fvpromote_low(r);
        let inward = self.b.ins().fcmp(FloatCC::LessThan, r64, v);
        // The 64-bit lane masks, narrowed to the f32 lanes 0 and 1 (one `pshufd`).
        let bytes = self.lanes_as(types::I8X16, inward);
        let pick: Vec<u8> = [0u8, 1, 2, 3, 8, 9, 10, 11, 0, 1, 2, 3, 8, 9, 10, 11].to_vec();
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(pick));
        let bytes = self.b.ins().shuffle(bytes, bytes, imm);
        let mask = self.lanes_as(types::I32X4, bytes);
        self.step_up_lanes(r, mask)
    }

    /// `(-lane 0, lane 1)` of an `f32x4`: a `[-lo, hi]` pair's bounds.
    fn unpair_negated(&mut self, r: ir::Value) -> (ir::Value, ir::Value) {
        let neg = self.vconst(types::F32X4, bytes_f32(F32_NEG_LANE0));
        let r = self.b.ins().bxor(r, neg);
        (self.b.ins().extractlane(r, 0), self.b.ins().extractlane(r, 1))
    }

    /// The runtime's window decision (`ival::up_in`) on both lanes of a `[-lo, hi]` pair:
    /// each lane's bound is `up_f64(x)`, and the fast path bails unless it is `>= y` in both
    /// lanes (else an f32 value lies in the window and the runtime takes its exact path).
    /// Lane 0 carries the lower bound's window negated: `down_in(wl, wh) = -up_in(-wh, -wl)`.
    pub(super) fn up_in_lanes(&mut self, x: ir::Value, y: ir::Value) -> (ir::Value, ir::Value) {
        let r = self.up_lanes(x);
        let r64 = self.b.ins().fvpromote_low(r);
        let short = self.b.ins().fcmp(FloatCC::LessThan, r64, y);
        let any = self.b.ins().vany_true(short);
        self.bail_if(any);
        self.unpair_negated(r)
    }

    /// A constant `f64x2`.
    pub(super) fn f64x2c(&mut self, v: [f64; 2]) -> ir::Value {
        self.vconst(types::F64X2, bytes_f64(v))
    }

    /// `[lo, hi]` in lanes 0 and 1 of an `f32x4`.
    pub(super) fn pair(&mut self, lo: ir::Value, hi: ir::Value) -> ir::Value {
        let v = self.b.ins().scalar_to_vector(types::F32X4, lo);
        self.b.ins().insertlane(v, hi, 1)
    }

    /// `[a_lo + b_lo, a_hi + b_hi]` directed outward, for finite bounds: `add_down` and
    /// `add_up` as the scalar `directed_sum`, i.e. the nearest sums stepped one ulp outward
    /// where TwoSum's error says they went inward. Lane 0 is negated around the step so that
    /// both lanes step up (inexact sums are never zero, so `-up(-s)` is `down(s)` bit for
    /// bit), and its error is negated so that both lanes test `e > 0` (or unordered, as the
    /// scalar form, which steps a NaN error: an overflow, which then fails the finite check).
    pub(super) fn directed_sum_pair(&mut self, a: (ir::Value, ir::Value), b: (ir::Value, ir::Value)) -> (ir::Value, ir::Value) {
        let va = self.pair(a.0, a.1);
        let vb = self.pair(b.0, b.1);
        let s = self.b.ins().fadd(va, vb);
        let bb = self.b.ins().fsub(s, va);
        let t = self.b.ins().fsub(s, bb);
        let t = self.b.ins().fsub(va, t);
        let u = self.b.ins().fsub(vb, bb);
        let e = self.b.ins().fadd(t, u);
        let neg = self.vconst(types::F32X4, bytes_f32(F32_NEG_LANE0));
        let e = self.b.ins().bxor(e, neg);
        let zero = self.vconst(types::F32X4, bytes_f32([0.0; 4]));
        let inexact = self.b.ins().fcmp(FloatCC::UnorderedOrGreaterThan, e, zero);
        let s = self.b.ins().bxor(s, neg);
        let r = self.step_up_lanes(s, inexact);
        let r = self.b.ins().bxor(r, neg);
        (self.b.ins().extractlane(r, 0), self.b.ins().extractlane(r, 1))
    }
}
