//! Text form of the SSA, for `--emit ssa|s2|s3` and snapshot tests. One line per value:
//! `v7: interval = mul v3, v6`; bodies are indented under `if`/`else`.

use std::fmt::Write;

use super::{BoolOp, Inst, Program, Stmt, Ty, Value};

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

fn inst_text(program: &Program, inst: &Inst) -> String {
    match inst {
        Inst::Const(x) => format!("const {}", number(*x)),
        Inst::ConstVec(v) => format!("const ({}, {}, {})", number(v[0]), number(v[1]), number(v[2])),
        Inst::ConstBool(b) => format!("const {b}"),
        Inst::Input(i) => format!("input {}", i.name()),
        Inst::Param(i) => format!("param {}", program.params.get(*i as usize).map_or("?", |p| p.name.as_str())),
        Inst::Unary(op, a) => format!("{} {a}", op.row().name),
        Inst::Binary(op, a, b) => format!("{} {a}, {b}", op.row().name),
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
        Inst::AssumeAbs(a, m) => format!("assume |{a}| <= {m}"),
        Inst::AssumeAbsUnit(a, m) => format!("assume |{a}| <= {m} for unit inputs"),
        Inst::AssumeMix(m, a, b, t) => format!("assume {m} = mix({a}, {b}, {t})"),
        Inst::AssumeDotUnit(d, a, b, nb) => format!("assume {d} = dot({a}, {b}), |{b}| <= {nb} for unit inputs"),
        Inst::Cmp(op, a, b) => format!("{} {a}, {b}", op.row().name),
        Inst::BoolOp(BoolOp::And, a, b) => format!("and {a}, {b}"),
        Inst::BoolOp(BoolOp::Or, a, b) => format!("or {a}, {b}"),
        Inst::Not(a) => format!("not {a}"),
        Inst::Phi { cond, then_value, else_value } => format!("phi({cond}, {then_value}, {else_value})"),
    }
}

/// Prints the point program (s1): every value with its type.
pub fn print(program: &Program) -> String {
    print_typed(program, "s1", &|v| ty_name(program.ty(v)))
}

/// Prints the program for `variant`, each value with the type `type_of` gives it (the lifting
/// pass prints s2/s3 this way).
pub fn print_typed(program: &Program, variant: &str, type_of: &dyn Fn(Value) -> &'static str) -> String {
    let mut out = String::new();
    let params: Vec<String> = program
        .params
        .iter()
        .map(|p| match p.ty {
            Ty::Float => format!("float {} = {}", p.name, number(p.default[0])),
            _ => format!("vec {} = ({}, {}, {})", p.name, number(p.default[0]), number(p.default[1]), number(p.default[2])),
        })
        .collect();
    let _ = writeln!(out, "shader {} [{variant}] ({})", program.name, params.join(", "));
    body(program, type_of, &program.body, 1, &mut out);
    let _ = writeln!(out, "  return {}", program.result);
    out
}

fn body(program: &Program, ty: &dyn Fn(Value) -> &'static str, stmts: &[Stmt], depth: usize, out: &mut String) {
    let pad = "  ".repeat(depth);
    for stmt in stmts {
        match stmt {
            Stmt::Def(v) => {
                let _ = writeln!(out, "{pad}{v}: {} = {}", ty(*v), inst_text(program, program.inst(*v)));
            }
            Stmt::If(branch) => {
                let _ = writeln!(out, "{pad}if {} {{", branch.cond);
                body(program, ty, &branch.then_body, depth + 1, out);
                let _ = writeln!(out, "{pad}}} else {{");
                body(program, ty, &branch.else_body, depth + 1, out);
                let _ = writeln!(out, "{pad}}}");
                for phi in &branch.phis {
                    let _ = writeln!(out, "{pad}{phi}: {} = {}", ty(*phi), inst_text(program, program.inst(*phi)));
                }
            }
        }
    }
}
