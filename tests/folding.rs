//! Constant folding never changes a value: an expression over literals (folded at compile time)
//! gives the same bits as the same expression over parameters holding those values (evaluated
//! at run time by the interpreter), for every built-in and awkward arguments.

use shadecut::compile::compile_source;
use shadecut::abi::PointInputs;
use shadecut::interp::eval_point;
use shadecut::ir::{Inst, Stmt};

/// `{k}` stands for the k-th argument.
const CASES: &[(&str, &[f32])] = &[
    ("{0} + {1}", &[0.1, 0.2]),
    ("{0} - {1} * {2}", &[1.0, 3.0, 0.333_333_34]),
    ("{0} / {1}", &[1.0, 0.0]),
    ("{0} / {1}", &[0.0, 0.0]),
    ("sqrt({0})", &[2.0]),
    ("sqrt({0})", &[-1.0]),
    ("pow({0}, {1})", &[0.7, 3.3]),
    ("pow({0}, {1})", &[-2.0, 3.0]),
    ("pow({0}, {1})", &[-2.0, 0.5]),
    ("pow({0}, {1})", &[0.999, 5000.0]),
    ("exp({0})", &[89.0]),
    ("log({0})", &[1e-30]),
    ("sin({0}) + cos({0})", &[100.5]),
    ("tan({0})", &[1.570_796_4]),
    ("asin({0}) + acos({0})", &[0.3]),
    ("atan({0}) + atan({0}, {1})", &[-0.5, -2.0]),
    ("mod({0}, {1})", &[-7.5, 2.0]),
    ("mod({0}, {1})", &[-1e-10, 1.0]),
    ("floor({0}) + ceil({0}) + sign({0})", &[-2.5]),
    ("step({0}, {1}) + smoothstep({0}, {2}, {1})", &[0.2, 0.5, 0.8]),
    ("smoothstep({0}, {0}, {0})", &[0.5]),
    ("clamp({0}, {1}, {2}) + mix({1}, {2}, {0})", &[0.7, 0.1, 0.4]),
    ("min({0}, {1}) + max({0}, {1}) + abs({1})", &[0.5, -3.0]),
    ("radians({0}) + degrees({0})", &[45.0]),
    ("length(vector({0}, {1}, {2}))", &[1e-30, 2e-30, 3e-30]),
    ("normalize(vector({0}, {1}, {2})).y", &[1.0, 2.0, 3.0]),
    ("normalize(vector({0})).x", &[0.0]),
    ("dot(vector({0}, {1}, {2}), vector({2}, {1}, {0}))", &[0.1, 0.2, 0.3]),
    ("cross(vector({0}, {1}, {2}), vector({2}, {0}, {1})).z", &[0.1, 0.2, 0.3]),
    ("distance(vector({0}), vector({1}))", &[0.25, -1.5]),
    ("reflect(vector({0}, {1}, {2}), vector(0, 0, 1)).z", &[0.3, 0.4, -0.5]),
    ("faceforward(vector(0, 0, 1), vector({0}, {1}, {2})).z", &[0.3, 0.4, 0.5]),
    ("noise({0}) + noise(vector({0}, {1}, {2}))", &[1.7, -3.2, 0.5]),
    ("vnoise(vector({0}, {1}, {2})).z", &[1.7, -3.2, 0.5]),
    ("{0} > {1} ? {0} : {1} * 2", &[0.3, 0.7]),
    ("{0} * {0}", &[-1.5]),
];

fn literal(x: f32) -> String {
    // Shortest round-trip text: the parser reads it back as exactly `x`.
    if x < 0.0 { format!("({x:?})") } else { format!("{x:?}") }
}

fn substitute(template: &str, args: &[String]) -> String {
    let mut text = template.to_string();
    for (k, a) in args.iter().enumerate() {
        text = text.replace(&format!("{{{k}}}"), a);
    }
    text
}

#[test]
fn folding_matches_run_time_evaluation() {
    for (template, values) in CASES {
        let literals: Vec<String> = values.iter().map(|&x| literal(x)).collect();
        let names: Vec<String> = (0..values.len()).map(|k| format!("p{k}")).collect();
        let folded_src = format!("color f() {{ return color({}); }}", substitute(template, &literals));
        let params: Vec<String> = names.iter().zip(&literals).map(|(n, l)| format!("float {n} = {l}")).collect();
        let runtime_src = format!("color f({}) {{ return color({}); }}", params.join(", "), substitute(template, &names));
        let folded = compile_source("folded.sl", &folded_src, None).unwrap_or_else(|e| panic!("{e}"));
        let runtime = compile_source("runtime.sl", &runtime_src, None).unwrap_or_else(|e| panic!("{e}"));
        // The folded program is a single constant: nothing is left to evaluate at run time.
        let only_constants = folded.program.body.iter().all(|s| matches!(s, Stmt::Def(v) if matches!(folded.program.inst(*v), Inst::Const(_) | Inst::ConstVec(_))));
        assert!(only_constants, "`{template}` did not fold:\n{}", shadecut::ir::print::print(&folded.program));
        let x = PointInputs::default();
        let a = eval_point(&folded.program, &x, &[], &[]);
        let b = eval_point(&runtime.program, &x, &runtime.default_params(), &[]);
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "`{template}` with {values:?}: folded {a:?}, run time {b:?}");
    }
}
