//! The point meaning of every instruction on constant operands: what s1 computes, and what
//! the builder folds constants with (so folding never changes a value). Operations come from
//! the built-in table ([`super::builtin`]).

use shadecut_runtime::{Texture, point};

use super::{BoolOp, Inst};

/// A constant: the point value of a float, vector or boolean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointValue {
    Float(f32),
    Vec3([f32; 3]),
    Bool(bool),
}

/// Point semantics of one instruction on constant operands (also used for folding).
/// `None` for instructions that are not functions of their operands alone (inputs, params, phis).
pub fn eval_point_inst(inst: &Inst, ops: &[PointValue], textures: &[Texture]) -> Option<PointValue> {
    use PointValue::{Bool, Float, Vec3};
    Some(match (inst, ops) {
        (Inst::Const(x), _) => Float(*x),
        (Inst::ConstVec(x), _) => Vec3(*x),
        (Inst::ConstBool(b), _) => Bool(*b),
        (Inst::Unary(op, _), [Float(x)]) => Float((op.row().point)(*x)),
        (Inst::Unary(op, _), [Vec3(x)]) => Vec3(x.map(op.row().point)),
        (Inst::Binary(op, ..), [Float(a), Float(b)]) => Float((op.row().point)(*a, *b)),
        (Inst::Binary(op, ..), [Vec3(a), Vec3(b)]) => Vec3([0, 1, 2].map(|k| (op.row().point)(a[k], b[k]))),
        (Inst::Smoothstep(..), [Float(a), Float(b), Float(x)]) => Float(point::smoothstep(*a, *b, *x)),
        (Inst::Smoothstep(..), [Vec3(a), Vec3(b), Vec3(x)]) => Vec3([0, 1, 2].map(|k| point::smoothstep(a[k], b[k], x[k]))),
        (Inst::Length(_), [Vec3(v)]) => Float(point::length(*v)),
        (Inst::Normalize(_), [Vec3(v)]) => Vec3(point::normalize(*v)),
        (Inst::Noise(_), [Float(x)]) => Float(point::noise1(*x)),
        (Inst::Noise(_), [Vec3(v)]) => Float(point::noise3(*v)),
        (Inst::VNoise(_), [Vec3(v)]) => Vec3(point::vnoise(*v)),
        (Inst::Texture(index, ..), [Float(s), Float(t)]) => Vec3(textures.get(*index as usize)?.sample(*s, *t)),
        (Inst::MakeVec(..), [Float(x), Float(y), Float(z)]) => Vec3([*x, *y, *z]),
        (Inst::Extract(_, k), [Vec3(v)]) => Float(v[*k as usize]),
        (Inst::Splat(_), [Float(x)]) => Vec3([*x; 3]),
        (Inst::Assume(..), [Float(x)]) => Float(*x),
        (Inst::AssumeAbs(..) | Inst::AssumeAbsUnit(..), [Float(x), _]) => Float(*x),
        (Inst::AssumeMix(..) | Inst::AssumeDotUnit(..), [Float(x), _, _, _]) => Float(*x),
        (Inst::Cmp(op, ..), [Float(a), Float(b)]) => Bool((op.row().point)(*a, *b)),
        (Inst::BoolOp(BoolOp::And, ..), [Bool(a), Bool(b)]) => Bool(*a && *b),
        (Inst::BoolOp(BoolOp::Or, ..), [Bool(a), Bool(b)]) => Bool(*a || *b),
        (Inst::Not(_), [Bool(a)]) => Bool(!*a),
        _ => return None,
    })
}

