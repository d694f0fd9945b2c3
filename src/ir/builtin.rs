//! The one table of built-ins. Each row says, once, everything the pipeline needs to know:
//!
//! - [`FUNCTIONS`]: the name a shader calls, its argument count and how lowering turns it into
//!   SSA ([`Lowering`]): one IR operation, or a short expansion into several
//!   (`clamp(x, lo, hi)` is `min(max(x, lo), hi)`).
//! - [`UNARY`], [`BINARY`], [`COMPARE`]: for each IR operation, the name `--emit` prints, the
//!   point function (the meaning of s1, and what folding computes), the interval function (the
//!   meaning of s2/s3), and the runtime symbols compiled code calls (`None` where the code
//!   generator emits the operation inline).
//!
//! Lowering ([`super::lower`]), folding ([`super::fold`]), the printer ([`super::print`]), the
//! interpreter, the code generator, the fuzz targets and the random shader generator read these
//! rows; none of them names an operation's runtime function itself. Symbols must exist in
//! `shadecut_runtime::abi::SYMBOLS` (a test checks every one).
//!
//! Operations with a shape of their own (`smoothstep`, `length`, `normalize`, `noise`,
//! `vnoise`, `texture`) are instructions of their own ([`super::Inst`]); their rows are in
//! [`SPECIAL`] for the same reasons.

use shadecut_runtime::{Interval, Tri, ival, point};

use super::{BinOp, CmpOp, UnOp};

/// How a call of a built-in function becomes SSA.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lowering {
    /// One [`super::Inst::Unary`], float or vector (componentwise).
    Unary(UnOp),
    /// One [`super::Inst::Binary`], operands broadcast to one type.
    Binary(BinOp),
    /// A construct of its own, lowered by `lower::calls`.
    Special(Special),
}

/// Built-ins that are not a single unary or binary operation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Special {
    /// `color(x)`, `vector(x, y, z)`, ...: splat a float, pass a vector, or make one of three.
    Vector,
    /// `float(x)`.
    Float,
    /// `atan(y)` or `atan(y, x)`.
    Atan,
    /// A multiplication by a constant factor.
    Scale(f32),
    Clamp,
    Mix,
    Smoothstep,
    Dot,
    Cross,
    Length,
    Normalize,
    Distance,
    Reflect,
    Faceforward,
    Noise,
    VNoise,
    Texture,
}

/// A built-in function as shaders call it.
#[derive(Clone, Copy, Debug)]
pub struct Function {
    pub name: &'static str,
    /// The number of arguments; `None` when it varies (constructors, `atan`) and lowering checks.
    pub arity: Option<usize>,
    pub lowering: Lowering,
}

const fn f(name: &'static str, arity: usize, lowering: Lowering) -> Function {
    Function { name, arity: Some(arity), lowering }
}

const fn vararg(name: &'static str, lowering: Lowering) -> Function {
    Function { name, arity: None, lowering }
}

use Lowering::{Binary as B, Special as S, Unary as U};

/// Every built-in function of the language (LANGUAGE.md §built-ins).
pub const FUNCTIONS: &[Function] = &[
    vararg("color", S(Special::Vector)),
    vararg("vector", S(Special::Vector)),
    vararg("point", S(Special::Vector)),
    vararg("normal", S(Special::Vector)),
    vararg("surface", S(Special::Vector)),
    vararg("float", S(Special::Float)),
    f("abs", 1, U(UnOp::Abs)),
    f("floor", 1, U(UnOp::Floor)),
    f("ceil", 1, U(UnOp::Ceil)),
    f("sign", 1, U(UnOp::Sign)),
    f("sqrt", 1, U(UnOp::Sqrt)),
    f("exp", 1, U(UnOp::Exp)),
    f("log", 1, U(UnOp::Log)),
    f("sin", 1, U(UnOp::Sin)),
    f("cos", 1, U(UnOp::Cos)),
    f("tan", 1, U(UnOp::Tan)),
    f("asin", 1, U(UnOp::Asin)),
    f("acos", 1, U(UnOp::Acos)),
    vararg("atan", S(Special::Atan)),
    f("radians", 1, S(Special::Scale(std::f32::consts::PI / 180.0))),
    f("degrees", 1, S(Special::Scale(180.0 / std::f32::consts::PI))),
    f("min", 2, B(BinOp::Min)),
    f("max", 2, B(BinOp::Max)),
    f("mod", 2, B(BinOp::Mod)),
    f("pow", 2, B(BinOp::Pow)),
    f("step", 2, B(BinOp::Step)),
    f("clamp", 3, S(Special::Clamp)),
    f("mix", 3, S(Special::Mix)),
    f("smoothstep", 3, S(Special::Smoothstep)),
    f("dot", 2, S(Special::Dot)),
    f("cross", 2, S(Special::Cross)),
    f("length", 1, S(Special::Length)),
    f("normalize", 1, S(Special::Normalize)),
    f("distance", 2, S(Special::Distance)),
    f("reflect", 2, S(Special::Reflect)),
    f("faceforward", 2, S(Special::Faceforward)),
    f("noise", 1, S(Special::Noise)),
    f("vnoise", 1, S(Special::VNoise)),
    // Checked by lowering itself: its first argument is a string, not a value.
    vararg("texture", S(Special::Texture)),
];

/// The built-in function called `name`.
pub fn function(name: &str) -> Option<&'static Function> {
    FUNCTIONS.iter().find(|f| f.name == name)
}

/// A unary IR operation.
#[derive(Clone, Copy, Debug)]
pub struct UnaryRow {
    pub op: UnOp,
    /// As `--emit` prints it.
    pub name: &'static str,
    pub point: fn(f32) -> f32,
    pub interval: fn(Interval) -> Interval,
    /// The runtime function s1 calls; `None`: emitted inline.
    pub point_symbol: Option<&'static str>,
    /// The runtime function s2/s3 call (compiled code may inline the common case).
    pub interval_symbol: &'static str,
}

const fn un(op: UnOp, name: &'static str, point: fn(f32) -> f32, interval: fn(Interval) -> Interval, point_symbol: Option<&'static str>, interval_symbol: &'static str) -> UnaryRow {
    UnaryRow { op, name, point, interval, point_symbol, interval_symbol }
}

/// Every unary operation, in [`UnOp`] order.
pub const UNARY: &[UnaryRow] = &[
    un(UnOp::Neg, "neg", point::neg, ival::neg, None, "rt_neg_i"),
    un(UnOp::Abs, "abs", point::abs, ival::abs, None, "rt_abs_i"),
    un(UnOp::Floor, "floor", point::floor, ival::floor, None, "rt_floor_i"),
    un(UnOp::Ceil, "ceil", point::ceil, ival::ceil, None, "rt_ceil_i"),
    un(UnOp::Sign, "sign", point::sign, ival::sign, None, "rt_sign_i"),
    un(UnOp::Sqrt, "sqrt", point::sqrt, ival::sqrt, None, "rt_sqrt_i"),
    un(UnOp::Exp, "exp", point::exp, ival::exp, Some("rt_exp_f"), "rt_exp_i"),
    un(UnOp::Log, "log", point::log, ival::log, Some("rt_log_f"), "rt_log_i"),
    un(UnOp::Sin, "sin", point::sin, ival::sin, Some("rt_sin_f"), "rt_sin_i"),
    un(UnOp::Cos, "cos", point::cos, ival::cos, Some("rt_cos_f"), "rt_cos_i"),
    un(UnOp::Tan, "tan", point::tan, ival::tan, Some("rt_tan_f"), "rt_tan_i"),
    un(UnOp::Asin, "asin", point::asin, ival::asin, Some("rt_asin_f"), "rt_asin_i"),
    un(UnOp::Acos, "acos", point::acos, ival::acos, Some("rt_acos_f"), "rt_acos_i"),
    un(UnOp::Atan, "atan", point::atan, ival::atan, Some("rt_atan_f"), "rt_atan_i"),
    un(UnOp::Sq, "sq", point::sq, ival::sq, None, "rt_sq_i"),
];

/// A binary IR operation.
#[derive(Clone, Copy, Debug)]
pub struct BinaryRow {
    pub op: BinOp,
    pub name: &'static str,
    pub point: fn(f32, f32) -> f32,
    pub interval: fn(Interval, Interval) -> Interval,
    pub point_symbol: Option<&'static str>,
    pub interval_symbol: &'static str,
}

const fn bin(op: BinOp, name: &'static str, point: fn(f32, f32) -> f32, interval: fn(Interval, Interval) -> Interval, point_symbol: Option<&'static str>, interval_symbol: &'static str) -> BinaryRow {
    BinaryRow { op, name, point, interval, point_symbol, interval_symbol }
}

/// Every binary operation, in [`BinOp`] order.
pub const BINARY: &[BinaryRow] = &[
    bin(BinOp::Add, "add", point::add, ival::add, None, "rt_add_ii"),
    bin(BinOp::Sub, "sub", point::sub, ival::sub, None, "rt_sub_ii"),
    bin(BinOp::Mul, "mul", point::mul, ival::mul, None, "rt_mul_ii"),
    bin(BinOp::Div, "div", point::div, ival::div, None, "rt_div_ii"),
    bin(BinOp::Min, "min", point::min, ival::min, None, "rt_min_ii"),
    bin(BinOp::Max, "max", point::max, ival::max, None, "rt_max_ii"),
    bin(BinOp::Mod, "mod", point::modulo, ival::modulo, None, "rt_mod_ii"),
    bin(BinOp::Pow, "pow", point::pow, ival::pow, Some("rt_pow_ff"), "rt_pow_ii"),
    bin(BinOp::Atan2, "atan2", point::atan2, ival::atan2, Some("rt_atan2_ff"), "rt_atan2_ii"),
    bin(BinOp::Step, "step", point::step, ival::step, None, "rt_step_ii"),
];

/// A comparison: a boolean of two floats, a tri-state of two intervals. Always inline in
/// compiled code (a few compares and selects).
#[derive(Clone, Copy, Debug)]
pub struct CompareRow {
    pub op: CmpOp,
    pub name: &'static str,
    pub point: fn(f32, f32) -> bool,
    pub interval: fn(Interval, Interval) -> Tri,
}

const fn cmp(op: CmpOp, name: &'static str, point: fn(f32, f32) -> bool, interval: fn(Interval, Interval) -> Tri) -> CompareRow {
    CompareRow { op, name, point, interval }
}

/// Every comparison, in [`CmpOp`] order.
pub const COMPARE: &[CompareRow] = &[
    cmp(CmpOp::Lt, "lt", point::lt, ival::lt),
    cmp(CmpOp::Le, "le", point::le, ival::le),
    cmp(CmpOp::Gt, "gt", point::gt, ival::gt),
    cmp(CmpOp::Ge, "ge", point::ge, ival::ge),
    cmp(CmpOp::Eq, "eq", point::eq, ival::eq),
    cmp(CmpOp::Ne, "ne", point::ne, ival::ne),
];

/// The operations with a shape of their own: name and runtime symbols, per operand form.
#[derive(Clone, Copy, Debug)]
pub struct SpecialRow {
    pub name: &'static str,
    /// Runtime functions s1 calls (point operands), by operand form.
    pub point_symbols: &'static [&'static str],
    /// Runtime functions s2/s3 call (lifted operands), by operand form.
    pub interval_symbols: &'static [&'static str],
}

pub const SMOOTHSTEP: SpecialRow = SpecialRow { name: "smoothstep", point_symbols: &["rt_smoothstep_fff"], interval_symbols: &["rt_smoothstep_iii"] };
/// Inline in s1 (f64, the order `point::length` uses).
pub const LENGTH: SpecialRow = SpecialRow { name: "length", point_symbols: &[], interval_symbols: &["rt_length_b"] };
/// Inline in s1 (f64, the order `point::normalize` uses).
pub const NORMALIZE: SpecialRow = SpecialRow { name: "normalize", point_symbols: &[], interval_symbols: &["rt_normalize_b"] };
/// Float operand first, then vector.
pub const NOISE: SpecialRow = SpecialRow { name: "noise", point_symbols: &["rt_noise_f", "rt_noise_v"], interval_symbols: &["rt_noise_i", "rt_noise_b"] };
pub const VNOISE: SpecialRow = SpecialRow { name: "vnoise", point_symbols: &["rt_vnoise_v"], interval_symbols: &["rt_vnoise_b"] };
pub const TEXTURE: SpecialRow = SpecialRow { name: "texture", point_symbols: &["rt_texture_ff"], interval_symbols: &["rt_texture_ii"] };
/// `assume v in [lo, hi]`: pass-through in s1, an intersection in s2/s3.
pub const ASSUME: SpecialRow = SpecialRow { name: "assume", point_symbols: &[], interval_symbols: &["rt_assume_ii"] };

/// `assume |v| <= m`: pass-through in s1, an intersection with `[-m.hi, m.hi]` in s2/s3.
pub const ASSUME_ABS: SpecialRow = SpecialRow { name: "assume_abs", point_symbols: &[], interval_symbols: &["rt_assume_abs_ii"] };

/// `assume m = mix(a, b, t)`: pass-through in s1, an intersection with the range of the mix
/// expression over the operands' intervals in s2/s3.
pub const ASSUME_MIX: SpecialRow = SpecialRow { name: "assume_mix", point_symbols: &[], interval_symbols: &["rt_assume_mix_iiii"] };

pub const SPECIAL: &[SpecialRow] = &[SMOOTHSTEP, LENGTH, NORMALIZE, NOISE, VNOISE, TEXTURE, ASSUME, ASSUME_ABS, ASSUME_MIX];

impl UnOp {
    pub fn row(self) -> &'static UnaryRow {
        &UNARY[self as usize]
    }
}

impl BinOp {
    pub fn row(self) -> &'static BinaryRow {
        &BINARY[self as usize]
    }
}

impl CmpOp {
    pub fn row(self) -> &'static CompareRow {
        &COMPARE[self as usize]
    }
}

/// Every runtime symbol the table names (for the check against the runtime's symbol table).
pub fn symbols() -> Vec<&'static str> {
    let mut out = Vec::new();
    for r in UNARY {
        out.extend(r.point_symbol);
        out.push(r.interval_symbol);
    }
    for r in BINARY {
        out.extend(r.point_symbol);
        out.push(r.interval_symbol);
    }
    for r in SPECIAL {
        out.extend(r.point_symbols);
        out.extend(r.interval_symbols);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_in_enum_order() {
        assert!(UNARY.iter().enumerate().all(|(k, r)| r.op as usize == k));
        assert!(BINARY.iter().enumerate().all(|(k, r)| r.op as usize == k));
        assert!(COMPARE.iter().enumerate().all(|(k, r)| r.op as usize == k));
    }

    #[test]
    fn every_symbol_is_registered_with_the_runtime() {
        let registered: Vec<&str> = shadecut_runtime::abi::SYMBOLS.iter().map(|s| s.name).collect();
        let missing: Vec<&str> = symbols().into_iter().filter(|s| !registered.contains(s)).collect();
        assert!(missing.is_empty(), "symbols not in shadecut_runtime::abi::SYMBOLS: {missing:?}");
    }

    #[test]
    fn function_names_are_unique() {
        for (k, a) in FUNCTIONS.iter().enumerate() {
            assert!(FUNCTIONS[k + 1..].iter().all(|b| b.name != a.name), "{} twice", a.name);
        }
    }
}
