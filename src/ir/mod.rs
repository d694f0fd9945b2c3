//! The SSA intermediate representation of one shader, after inlining, unrolling and folding.
//!
//! Rules (checked by [`verify`]):
//! - Every value is defined exactly once, by one [`Inst`], and has one [`Ty`]. Values live in one
//!   arena ([`Program::values`]) addressed by [`Value`] ids; nothing is ever mutated after it is
//!   built, except that passes build new programs.
//! - Instructions are pure. Control flow is structured: a body is a list of [`Stmt`]s; an
//!   [`IfStmt`] owns a `then` and an `else` body and the phis that merge them. A phi carries its
//!   condition, `phi(cond, a, b)`, as in the bounding-shaders design: the point shader picks one
//!   side, a bounding variant whose condition is undecided takes the union of both.
//! - A value may be used only where it is defined: earlier in the same body or in an enclosing
//!   body. A phi's `then_value` comes from its if's `then` body (or from outside), `else_value`
//!   likewise from the `else` body.
//! - Vector operations are componentwise; mixing a float and a vector needs an explicit
//!   [`Inst::Splat`]. Booleans exist only as conditions: comparisons, `and`/`or`/`not`, phis.
//! - Parameters are run-time inputs ([`Inst::Param`]): never folded, never lifted.

pub mod builder;
pub mod builtin;
pub mod dce;
pub mod fold;
pub mod invariance;
pub mod lower;
pub mod print;
pub mod verify;

use std::fmt;

/// A value's id: an index into [`Program::values`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Value(pub u32);

impl Value {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "v{}", self.0)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ty {
    Float,
    Vec3,
    Bool,
}

pub use crate::abi::Input;

impl Input {
    pub fn ty(self) -> Ty {
        if self.is_vector() { Ty::Vec3 } else { Ty::Float }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnOp {
    Neg,
    Abs,
    Floor,
    Ceil,
    Sign,
    Sqrt,
    Exp,
    Log,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    /// `x * x` of one value: a tight square (never negative) in the bounding variants.
    Sq,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
    /// `a - b * floor(a / b)`.
    Mod,
    Pow,
    Atan2,
    /// `step(edge, x)`: 0 where `x < edge`, else 1.
    Step,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BoolOp {
    And,
    Or,
}

/// One instruction. Operand types are fixed per variant (see [`verify`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Inst {
    Const(f32),
    ConstVec([f32; 3]),
    /// A constant boolean (a folded comparison).
    ConstBool(bool),
    Input(Input),
    /// The shader parameter with this index into [`Program::params`].
    Param(u32),
    /// Float or vector (componentwise).
    Unary(UnOp, Value),
    /// Both operands of one type, float or vector (componentwise).
    Binary(BinOp, Value, Value),
    /// `smoothstep(e0, e1, x)`, all of one type.
    Smoothstep(Value, Value, Value),
    /// Vector -> float.
    Length(Value),
    /// Vector -> vector.
    Normalize(Value),
    /// Float -> float noise in [0, 1], or vector -> float.
    Noise(Value),
    /// Vector -> vector of three decorrelated noises.
    VNoise(Value),
    /// Filtered texture lookup: texture index into [`Program::textures`], `s`, `t` floats.
    Texture(u32, Value, Value),
    /// Three floats -> vector.
    MakeVec(Value, Value, Value),
    /// Component 0, 1 or 2 of a vector.
    Extract(Value, u8),
    /// Float -> vector with three equal components.
    Splat(Value),
    /// A range the operand's point value is proven to lie in (or be NaN), e.g. a dot product
    /// of two normalized vectors: s1 passes the value through, the bounding variants intersect
    /// their interval with the range. Only the compiler emits it, with a proof in a comment.
    Assume(Value, f32, f32),
    /// `|value| <= bound` (or the value is NaN), with the bound an f32 value computed by the
    /// program: e.g. a dot product of a normalized vector with any vector `a`, bounded by
    /// `length(a)` (Cauchy-Schwarz). s1 passes the value through; the bounding variants
    /// intersect its interval with `[-bound.hi, bound.hi]` (no change when the bound may be
    /// NaN). Only the compiler emits it, with a proof in a comment.
    AssumeAbs(Value, Value),
    /// [`Inst::AssumeAbs`] proven only for inputs the language contract calls normalized: the
    /// direction inputs `N Ng I L dPdu` of length at most 1 + 2^-21. s1, s2 and s3 pass the
    /// value through (they bound every box member, unit or not); a bound used only on such
    /// inputs, the cluster bound of `lift::cluster`, intersects as `AssumeAbs` does.
    AssumeAbsUnit(Value, Value),
    /// `assume d = dot(a, b)` with `|a| <= 1 + 2^-21` and `|b| <= nb` (operands `d, a, b,
    /// nb`), proven, like [`Inst::AssumeAbsUnit`], only for the contract's unit inputs: `d` is
    /// the binary32 `(a0 b0 + a1 b1) + a2 b2` the `dot` lowering made. s1, s2 and s3 pass `d`
    /// through; the cluster bound intersects its interval with what the distance between the
    /// boxes of `a` and `b` allows (`ival::assume_dot`): `a . b = (|a|^2 + |b|^2 - |a - b|^2) / 2`.
    /// Interval arithmetic takes each product's extreme apart, as if a box corner (of length
    /// up to 1.2 for a cluster's mirror directions) were a member, and a glossy exponent
    /// turns that into a bound many times the lobe.
    AssumeDotUnit(Value, Value, Value, Value),
    /// `assume m = mix(a, b, t)`: `m` is the binary32 `a * (1 - t) + b * t` that `mix` lowers
    /// to (four rounded operations on these operands). s1 passes `m` through; the bounding
    /// variants intersect its interval with the range of that expression over `a × b × t`
    /// (`ival::assume_mix`), which interval arithmetic on the four operations (`t` twice)
    /// loses. Only the `mix` lowering emits it.
    AssumeMix(Value, Value, Value, Value),
    /// Floats -> bool.
    Cmp(CmpOp, Value, Value),
    BoolOp(BoolOp, Value, Value),
    Not(Value),
    /// Defined only in [`IfStmt::phis`]: the `then` value where `cond` holds, else the other.
    Phi { cond: Value, then_value: Value, else_value: Value },
}

impl Inst {
    /// The values this instruction reads, in order.
    pub fn operands(&self) -> Vec<Value> {
        match *self {
            Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_) | Inst::Input(_) | Inst::Param(_) => Vec::new(),
            Inst::Unary(_, a)
            | Inst::Length(a)
            | Inst::Normalize(a)
            | Inst::Noise(a)
            | Inst::VNoise(a)
            | Inst::Extract(a, _)
            | Inst::Splat(a)
            | Inst::Assume(a, ..)
            | Inst::Not(a) => vec![a],
            Inst::Binary(_, a, b) | Inst::Cmp(_, a, b) | Inst::BoolOp(_, a, b) | Inst::Texture(_, a, b) | Inst::AssumeAbs(a, b) | Inst::AssumeAbsUnit(a, b) => vec![a, b],
            Inst::Smoothstep(a, b, c) | Inst::MakeVec(a, b, c) => vec![a, b, c],
            Inst::AssumeMix(m, a, b, t) | Inst::AssumeDotUnit(m, a, b, t) => vec![m, a, b, t],
            Inst::Phi { cond, then_value, else_value } => vec![cond, then_value, else_value],
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct ValueData {
    pub inst: Inst,
    pub ty: Ty,
}

/// A statement of a body: define a value, or branch.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    Def(Value),
    If(Box<IfStmt>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct IfStmt {
    pub cond: Value,
    pub then_body: Vec<Stmt>,
    pub else_body: Vec<Stmt>,
    /// Values defined by [`Inst::Phi`] with this if's `cond`, available after the if.
    pub phis: Vec<Value>,
}

/// A shader parameter: a run-time input bound per material instance.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamInfo {
    pub name: String,
    pub ty: Ty,
    /// The default value, three equal components for a float.
    pub default: [f32; 3],
}

/// A texture the shader reads, by its path relative to the shader file.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureRef {
    pub name: String,
    /// Byte span of the string literal that named it first (for load errors).
    pub span: std::ops::Range<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    pub name: String,
    pub values: Vec<ValueData>,
    pub body: Vec<Stmt>,
    /// The shader's result, a vector (a colour).
    pub result: Value,
    pub params: Vec<ParamInfo>,
    pub textures: Vec<TextureRef>,
}

impl Program {
    pub fn inst(&self, v: Value) -> &Inst {
        &self.values[v.index()].inst
    }

    pub fn ty(&self, v: Value) -> Ty {
        self.values[v.index()].ty
    }

    /// Number of defined values reachable from the body (what the instruction limit counts).
    pub fn instruction_count(&self) -> usize {
        fn count(body: &[Stmt]) -> usize {
            body.iter()
                .map(|s| match s {
                    Stmt::Def(_) => 1,
                    Stmt::If(i) => 1 + i.phis.len() + count(&i.then_body) + count(&i.else_body),
                })
                .sum()
        }
        count(&self.body)
    }
}
