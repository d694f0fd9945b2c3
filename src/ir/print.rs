//! Text form of the SSA, for `--emit ssa|s2|s3` and snapshot tests. One line per value:
//! `v7: interval = mul v3, v6`; bodies are indented under `if`/`else`.

use std::fmt::Write;

use super::{BinOp, BoolOp, CmpOp, Inst, Program, Stmt, Ty, UnOp};
use crate::lift::Lifting;

fn number(x: f32) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

fn ty_name(ty: Ty) -> &'static str {
    match ty {
        Ty::Float => "float",
        Ty::Vec3 => "vec",
        Ty::Bool => "bool",
    }
}

fn unop(op: UnOp) -> &'static str {
    match op {
        UnOp::Neg => "neg",
        UnOp::Abs => "abs",
        UnOp::Floor => "floor",
        UnOp::Ceil => "ceil",
        UnOp::Sign => "sign",
        UnOp::Sqrt => "sqrt",
        UnOp::Exp => "exp",
        UnOp::Log => "log",
        UnOp::Sin => "sin",
        UnOp::Cos => "cos",
        UnOp::Tan => "tan",
        UnOp::Asin => "asin",
        UnOp::Acos => "acos",
        UnOp::Atan => "atan",
        UnOp::Sq => "sq",
    }
}

fn binop(op: BinOp) -> &'static str {
    match op {
        BinOp::Add => "add",
        BinOp::Sub => "sub",
        BinOp::Mul => "mul",
        BinOp::Div => "div",
        BinOp::Min => "min",
        BinOp::Max => "max",
        BinOp::Mod => "mod",
        BinOp::Pow => "pow",
        BinOp::Atan2 => "atan2",
        BinOp::Step => "step",
    }
}

fn cmpop(op: CmpOp) -> &'static str {
    match op {
        CmpOp::Lt => "lt",
        CmpOp::Le => "le",
        CmpOp::Gt => "gt",
        CmpOp::Ge => "ge",
        CmpOp::Eq => "eq",
        CmpOp::Ne => "ne",
    }
}

fn inst_text(program: &Program, inst: &Inst) -> String {
    match inst {
        Inst::Const(x) => format!("const {}", number(*x)),
        Inst::ConstVec(v) => format!("const ({}, {}, {})", number(v[0]), number(v[1]), number(v[2])),
        Inst::ConstBool(b) => format!("const {b}"),
        Inst::Input(i) => format!("input {}", i.name()),
        Inst::Param(i) => format!("param {}", program.params.get(*i as usize).map_or("?", |p| p.name.as_str())),
        Inst::Unary(op, a) => format!("{} {a}", unop(*op)),
        Inst::Binary(op, a, b) => format!("{} {a}, {b}", binop(*op)),
        Inst::Smoothstep(a, b, c) => format!("smoothstep {a}, {b}, {c}"),
        Inst::Length(a) => format!("length {a}"),
        Inst::Normalize(a) => format!("normalize {a}"),
        Inst::Noise(a) => format!("noise {a}"),
        Inst::VNoise(a) => format!("vnoise {a}"),
        Inst::Texture(k, s, t) => format!("texture {:?}, {s}, {t}", program.textures.get(*k as usize).map_or("?", |r| r.name.as_str())),
        Inst::MakeVec(a, b, c) => format!("vec {a}, {b}, {c}"),
        Inst::Extract(a, k) => format!("extract {a}.{}", ["x", "y", "z"][*k as usize % 3]),
        Inst::Splat(a) => format!("splat {a}"),
        Inst::Assume(a, lo, hi) => format!("assume {a} in [{}, {}]", number(*lo), number(*hi)),
        Inst::Cmp(op, a, b) => format!("{} {a}, {b}", cmpop(*op)),
        Inst::BoolOp(BoolOp::And, a, b) => format!("and {a}, {b}"),
        Inst::BoolOp(BoolOp::Or, a, b) => format!("or {a}, {b}"),
        Inst::Not(a) => format!("not {a}"),
        Inst::Phi { cond, then_value, else_value } => format!("phi({cond}, {then_value}, {else_value})"),
    }
}

/// Prints the program; with a lifting, every value shows its variant type.
pub fn print(program: &Program, lifting: Option<&Lifting>) -> String {
    let mut out = String::new();
    let variant = lifting.map_or("s1", |l| l.variant.name());
    let params: Vec<String> = program
        .params
        .iter()
        .map(|p| match p.ty {
            Ty::Float => format!("float {} = {}", p.name, number(p.default[0])),
            _ => format!("vec {} = ({}, {}, {})", p.name, number(p.default[0]), number(p.default[1]), number(p.default[2])),
        })
        .collect();
    let _ = writeln!(out, "shader {} [{variant}] ({})", program.name, params.join(", "));
    body(program, lifting, &program.body, 1, &mut out);
    let _ = writeln!(out, "  return {}", program.result);
    out
}

fn body(program: &Program, lifting: Option<&Lifting>, stmts: &[Stmt], depth: usize, out: &mut String) {
    let pad = "  ".repeat(depth);
    let ty = |v| lifting.map_or(ty_name(program.ty(v)), |l| l.type_name(program, v));
    for stmt in stmts {
        match stmt {
            Stmt::Def(v) => {
                let _ = writeln!(out, "{pad}{v}: {} = {}", ty(*v), inst_text(program, program.inst(*v)));
            }
            Stmt::If(branch) => {
                let _ = writeln!(out, "{pad}if {} {{", branch.cond);
                body(program, lifting, &branch.then_body, depth + 1, out);
                let _ = writeln!(out, "{pad}}} else {{");
                body(program, lifting, &branch.else_body, depth + 1, out);
                let _ = writeln!(out, "{pad}}}");
                for phi in &branch.phis {
                    let _ = writeln!(out, "{pad}{phi}: {} = {}", ty(*phi), inst_text(program, program.inst(*phi)));
                }
            }
        }
    }
}
