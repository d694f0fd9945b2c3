//! A generator of random, well-typed shader SOURCE TEXT for differential and soundness testing
//! (tests and fuzz targets): helpers, every built-in, nested `if`/`else`, `?:`, early returns,
//! unrollable `for` loops, component assignment, compound assignment, broadcasts.
//!
//! Randomness comes from an [`Entropy`]: a seeded [`Rng`] or fuzzer bytes (exhausted bytes read
//! as zeros, which always picks the first, simplest alternative, so generation terminates).
//! Every program is meant to compile: a compile error on generated text is a bug in the
//! generator or in the compiler. Textures are named relative to `shaders/` (pass that
//! directory as the base directory).

use std::sync::LazyLock;

use super::soundness::Rng;
use crate::ir::builtin::{self, Lowering, Special};

/// Where the generator's choices come from.
pub enum Entropy<'a> {
    Rng(Rng),
    Bytes { data: &'a [u8], pos: usize },
}

impl Entropy<'_> {
    pub fn below(&mut self, n: u32) -> u32 {
        if n <= 1 {
            return 0;
        }
        match self {
            Entropy::Rng(r) => (r.next_u64() % n as u64) as u32,
            Entropy::Bytes { data, pos } => {
                let b = data.get(*pos).copied().unwrap_or(0);
                *pos += 1;
                b as u32 % n
            }
        }
    }

    fn chance(&mut self, one_in: u32) -> bool {
        self.below(one_in) == 0
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum T {
    F,
    V,
}

struct Scope {
    vars: Vec<(String, T)>,
}

struct Gen<'a, 'e> {
    e: &'a mut Entropy<'e>,
    out: String,
    next_name: usize,
    helpers: Vec<(String, Vec<T>, T)>,
    /// Inside a helper: no textures (helpers are plain functions too, but keep them small).
    in_helper: bool,
}

const LITERALS: [&str; 14] = ["0", "1", "2", "0.5", "0.25", "3", "-1", "1e-3", "1e3", ".75", "10", "0.1", "PI", "-0.0"];
/// Built-ins of one float, from the table: every unary operation, and `atan`, `radians`,
/// `degrees`, `noise` (so a new unary built-in is generated without a change here).
fn f_unary() -> &'static [&'static str] {
    static NAMES: LazyLock<Vec<&'static str>> = LazyLock::new(|| {
        builtin::FUNCTIONS
            .iter()
            .filter(|f| matches!(f.lowering, Lowering::Unary(_) | Lowering::Special(Special::Atan | Special::Scale(_) | Special::Noise)))
            .map(|f| f.name)
            .collect()
    });
    &NAMES
}

/// Built-ins of two floats, from the table: every binary operation, and two-argument `atan`.
fn f_binary() -> &'static [&'static str] {
    static NAMES: LazyLock<Vec<&'static str>> =
        LazyLock::new(|| builtin::FUNCTIONS.iter().filter(|f| matches!(f.lowering, Lowering::Binary(_) | Lowering::Special(Special::Atan))).map(|f| f.name).collect());
    &NAMES
}
/// Vector built-ins of one vector: a subset whose domains random vectors mostly meet.
const V_UNARY: [&str; 9] = ["abs", "floor", "normalize", "sqrt", "sin", "vnoise", "sign", "exp", "cos"];
const F_INPUTS: [&str; 2] = ["S", "T"];
const V_INPUTS: [&str; 6] = ["P", "N", "Ng", "I", "L", "dPdu"];
const TEXTURES: [&str; 2] = ["textures/albedo.png", "textures/aniso.png"];

impl Gen<'_, '_> {
    fn pick<'s>(&mut self, items: &[&'s str]) -> &'s str {
        items[self.e.below(items.len() as u32) as usize]
    }

    fn fresh(&mut self) -> String {
        self.next_name += 1;
        format!("x{}", self.next_name)
    }

    fn var(&mut self, scope: &Scope, ty: T) -> Option<String> {
        let candidates: Vec<&String> = scope.vars.iter().filter(|(_, t)| *t == ty).map(|(n, _)| n).collect();
        if candidates.is_empty() {
            return None;
        }
        Some(candidates[self.e.below(candidates.len() as u32) as usize].clone())
    }

    fn leaf(&mut self, scope: &Scope, ty: T) -> String {
        match (ty, self.e.below(3)) {
            (T::F, 0) => self.pick(&LITERALS).to_string(),
            (T::F, 1) => self.var(scope, T::F).unwrap_or_else(|| self.pick(&F_INPUTS).to_string()),
            (T::F, _) => self.pick(&F_INPUTS).to_string(),
            (T::V, 0) => self.var(scope, T::V).unwrap_or_else(|| "N".to_string()),
            (T::V, 1) => self.pick(&V_INPUTS).to_string(),
            (T::V, _) => format!("color({})", self.pick(&LITERALS)),
        }
    }

    fn expr(&mut self, scope: &Scope, ty: T, depth: u32) -> String {
        if depth == 0 || self.e.chance(4) {
            return self.leaf(scope, ty);
        }
        let d = depth - 1;
        match ty {
            T::F => match self.e.below(16) {
                0 => format!("({} {} {})", self.expr(scope, T::F, d), self.pick(&["+", "-", "*", "/"]), self.expr(scope, T::F, d)),
                1 => format!("-{}", self.expr(scope, T::F, d)),
                2 => format!("{}({})", self.pick(f_unary()), self.expr(scope, T::F, d)),
                3 => format!("{}({}, {})", self.pick(f_binary()), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                4 => format!("dot({}, {})", self.expr(scope, T::V, d), self.expr(scope, T::V, d)),
                5 => format!("{}({})", self.pick(&["length", "noise"]), self.expr(scope, T::V, d)),
                6 => format!("distance({}, {})", self.expr(scope, T::V, d), self.expr(scope, T::V, d)),
                7 => format!("{}.{}", self.vec_atom(scope, d), self.pick(&["x", "y", "z", "r", "g", "b"])),
                8 => format!("clamp({}, {}, {})", self.expr(scope, T::F, d), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                9 => format!("mix({}, {}, {})", self.expr(scope, T::F, d), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                10 => format!("smoothstep({}, {}, {})", self.expr(scope, T::F, d), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                11 => format!("({} ? {} : {})", self.cond(scope, d), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                12 => self.helper_call(scope, T::F, d),
                _ => self.leaf(scope, T::F),
            },
            T::V => match self.e.below(16) {
                0 => format!("({} {} {})", self.expr(scope, T::V, d), self.pick(&["+", "-", "*", "/"]), self.expr(scope, T::V, d)),
                1 => format!("({} {} {})", self.expr(scope, T::V, d), self.pick(&["+", "-", "*", "/"]), self.expr(scope, T::F, d)),
                2 => format!("({} * {})", self.expr(scope, T::F, d), self.expr(scope, T::V, d)),
                3 => format!("{}({})", self.pick(&V_UNARY), self.expr(scope, T::V, d)),
                4 => format!("cross({}, {})", self.expr(scope, T::V, d), self.expr(scope, T::V, d)),
                5 => format!("{}({}, {})", self.pick(&["reflect", "faceforward", "min", "max", "pow", "mod", "step"]), self.expr(scope, T::V, d), self.expr(scope, T::V, d)),
                6 => format!("{}({}, {}, {})", self.pick(&["color", "vector", "point", "normal"]), self.expr(scope, T::F, d), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                7 => format!("vector({})", self.expr(scope, T::F, d)),
                8 if !self.in_helper => format!("texture(\"{}\", {}, {})", self.pick(&TEXTURES), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                9 => format!("mix({}, {}, {})", self.expr(scope, T::V, d), self.expr(scope, T::V, d), self.expr(scope, T::F, d)),
                10 => format!("clamp({}, {}, {})", self.expr(scope, T::V, d), self.expr(scope, T::F, d), self.expr(scope, T::F, d)),
                11 => format!("({} ? {} : {})", self.cond(scope, d), self.expr(scope, T::V, d), self.expr(scope, T::V, d)),
                12 => self.helper_call(scope, T::V, d),
                13 => format!("-{}", self.expr(scope, T::V, d)),
                14 => format!("smoothstep({}, {}, {})", self.expr(scope, T::V, d), self.expr(scope, T::V, d), self.expr(scope, T::V, d)),
                _ => self.leaf(scope, T::V),
            },
        }
    }

    fn vec_atom(&mut self, scope: &Scope, d: u32) -> String {
        if self.e.chance(2) { self.leaf(scope, T::V) } else { format!("({})", self.expr(scope, T::V, d)) }
    }

    fn cond(&mut self, scope: &Scope, depth: u32) -> String {
        let d = depth.saturating_sub(1);
        match self.e.below(6) {
            0 if depth > 0 => format!("({} && {})", self.cond(scope, d), self.cond(scope, d)),
            1 if depth > 0 => format!("({} || {})", self.cond(scope, d), self.cond(scope, d)),
            2 if depth > 0 => format!("!({})", self.cond(scope, d)),
            _ => format!("{} {} {}", self.expr(scope, T::F, d), self.pick(&["<", "<=", ">", ">=", "==", "!="]), self.expr(scope, T::F, d)),
        }
    }

    fn helper_call(&mut self, scope: &Scope, ty: T, d: u32) -> String {
        let matching: Vec<(String, Vec<T>)> = self.helpers.iter().filter(|h| h.2 == ty).map(|h| (h.0.clone(), h.1.clone())).collect();
        if matching.is_empty() {
            return self.leaf(scope, ty);
        }
        let (name, params) = matching[self.e.below(matching.len() as u32) as usize].clone();
        let args: Vec<String> = params.iter().map(|&t| self.expr(scope, t, d)).collect();
        format!("{name}({})", args.join(", "))
    }

    fn indent(&mut self, level: usize) {
        for _ in 0..level {
            self.out.push_str("    ");
        }
    }

    fn line(&mut self, level: usize, text: &str) {
        self.indent(level);
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn ty_name(&mut self, ty: T) -> &'static str {
        match ty {
            T::F => "float",
            T::V => ["vector", "color", "point", "normal"][self.e.below(4) as usize % 4],
        }
    }

    /// A block of statements; `ret` is the function's return type.
    fn block(&mut self, scope: &mut Scope, level: usize, nest: u32, count: u32, ret: T) {
        let base = scope.vars.len();
        for _ in 0..count {
            self.stmt(scope, level, nest, ret);
        }
        scope.vars.truncate(base);
    }

    fn stmt(&mut self, scope: &mut Scope, level: usize, nest: u32, ret: T) {
        let choice = self.e.below(11);
        match choice {
            0..=2 => {
                let ty = if self.e.chance(2) { T::F } else { T::V };
                let name = self.fresh();
                let tn = self.ty_name(ty);
                let text = if self.e.chance(8) { format!("{tn} {name};") } else { format!("{tn} {name} = {};", self.expr(scope, ty, 3)) };
                self.line(level, &text);
                scope.vars.push((name, ty));
            }
            3 | 4 => {
                let ty = if self.e.chance(2) { T::F } else { T::V };
                if let Some(name) = self.var(scope, ty).filter(|n| n.starts_with('x')) {
                    let op = self.pick(&["=", "+=", "-=", "*=", "/="]);
                    let rhs_ty = if ty == T::V && self.e.chance(3) { T::F } else { ty };
                    let text = format!("{name} {op} {};", self.expr(scope, rhs_ty, 3));
                    self.line(level, &text);
                } else {
                    let text = format!("float {} = {};", self.fresh(), self.expr(scope, T::F, 2));
                    self.line(level, &text);
                }
            }
            5 => {
                if let Some(name) = self.var(scope, T::V).filter(|n| n.starts_with('x')) {
                    let c = self.pick(&["x", "y", "z", "r", "g", "b"]);
                    let text = format!("{name}.{c} = {};", self.expr(scope, T::F, 2));
                    self.line(level, &text);
                }
            }
            6 | 7 if nest > 0 => {
                let c = self.cond(scope, 2);
                self.line(level, &format!("if ({c}) {{"));
                let n = 1 + self.e.below(3);
                self.block(scope, level + 1, nest - 1, n, ret);
                if self.e.chance(2) {
                    self.line(level, "} else {");
                    let n = 1 + self.e.below(3);
                    self.block(scope, level + 1, nest - 1, n, ret);
                }
                self.line(level, "}");
            }
            8 if nest > 0 => {
                let (start, bound, step) = [("0", "< 3", "+= 1"), ("1", "<= 4", "+= 1.5"), ("4", "> 0", "-= 2"), ("0", "< 1", "+= 0.25"), ("2", ">= -1", "-= 1")]
                    [self.e.below(5) as usize];
                let i = self.fresh().replacen('x', "i", 1);
                let (cmp, bnd) = bound.split_once(' ').unwrap_or(("<", "3"));
                self.line(level, &format!("for (float {i} = {start}; {i} {cmp} {bnd}; {i} {step}) {{"));
                scope.vars.push((i, T::F));
                let n = 1 + self.e.below(2);
                self.block(scope, level + 1, nest - 1, n, ret);
                scope.vars.pop();
                self.line(level, "}");
            }
            9 if nest > 0 && level > 1 => {
                // An early return, inside a branch or loop.
                let text = format!("return {};", self.expr(scope, ret, 3));
                self.line(level, &text);
            }
            _ => {
                let ty = if self.e.chance(2) { T::F } else { T::V };
                let name = self.fresh();
                let tn = self.ty_name(ty);
                let text = format!("{tn} {name} = {};", self.expr(scope, ty, 2));
                self.line(level, &text);
                scope.vars.push((name, ty));
            }
        }
    }

    fn helper(&mut self, index: usize) {
        let ret = if self.e.chance(2) { T::F } else { T::V };
        let nparams = 1 + self.e.below(3);
        let mut scope = Scope { vars: Vec::new() };
        let mut params = Vec::new();
        let mut texts = Vec::new();
        for _ in 0..nparams {
            let ty = if self.e.chance(2) { T::F } else { T::V };
            let name = self.fresh();
            let tn = self.ty_name(ty);
            texts.push(format!("{tn} {name}"));
            scope.vars.push((name, ty));
            params.push(ty);
        }
        let name = format!("helper{index}");
        let rn = self.ty_name(ret);
        self.out.push_str(&format!("{rn} {name}({})\n{{\n", texts.join(", ")));
        self.in_helper = true;
        let n = 1 + self.e.below(3);
        self.block_keep(&mut scope, 1, 1, n, ret);
        let mut text = self.expr(&scope, ret, 3);
        for (name, t) in scope.vars.iter().rev().take(4) {
            if *t == ret || ret == T::V {
                text = format!("{text} + {name}");
            }
        }
        self.line(1, &format!("return {text};"));
        self.out.push_str("}\n\n");
        self.in_helper = false;
        self.helpers.push((name, params, ret));
    }

    /// Like [`Self::block`] but the declarations stay visible (for the final return).
    fn block_keep(&mut self, scope: &mut Scope, level: usize, nest: u32, count: u32, ret: T) {
        for _ in 0..count {
            self.stmt(scope, level, nest, ret);
        }
    }
}

/// One random shader: a few helpers, then the shader with two parameters.
pub fn shader_source(e: &mut Entropy) -> String {
    let mut g = Gen { e, out: String::from("// generated by shadecut::testgen\n"), next_name: 0, helpers: Vec::new(), in_helper: false };
    for i in 0..g.e.below(3) {
        g.helper(i as usize);
    }
    g.out.push_str("color generated(float k = 0.5, color tint = color(0.2, 0.4, 0.6))\n{\n");
    let mut scope = Scope { vars: vec![("k".into(), T::F), ("tint".into(), T::V)] };
    let n = 2 + g.e.below(8);
    g.block_keep(&mut scope, 1, 3, n, T::V);
    // Return a mix of the live variables, so that most of the program matters.
    let mut ret = g.expr(&scope, T::V, 3);
    for (name, _) in scope.vars.iter().rev().take(6) {
        ret = format!("{ret} + {name}");
    }
    g.line(1, &format!("return {ret};"));
    g.out.push_str("}\n");
    g.out
}

/// A shader from a seed.
pub fn shader_from_seed(seed: u64) -> String {
    shader_source(&mut Entropy::Rng(Rng::new(seed)))
}

/// A shader from fuzzer bytes.
pub fn shader_from_bytes(data: &[u8]) -> String {
    shader_source(&mut Entropy::Bytes { data, pos: 0 })
}
