//! Semantic errors of the lowering (names, types, recursion, loops, limits): each bad shader in
//! `tests/lower/bad/` has its rendered diagnostics committed beside it (`BLESS=1` rewrites), and
//! the limit cases are generated here.

mod common;

use shadecut::compile::compile_source;
use shadecut::ir::builder::MAX_INSTRUCTIONS;
use shadecut::ir::lower::{MAX_LOWERING_STEPS, lower_counting};
use shadecut::lang::parser::parse;

fn diagnostics(name: &str, text: &str) -> String {
    match compile_source(name, text, None) {
        Ok(_) => "compiled without error\n".to_string(),
        Err(e) => e.render(false),
    }
}

#[test]
fn bad_shaders_report_located_errors() {
    let dir = common::root().join("tests/lower/bad");
    let files = common::shader_files(&dir);
    assert!(files.len() >= 15, "expected the bad-shader cases in {}", dir.display());
    let results = files
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let out = diagnostics(&name, &text);
            if !out.contains(&format!("{name}:")) || out.starts_with("compiled") {
                return Err(format!("{name}: expected a located error, got:\n{out}"));
            }
            common::golden(&path.with_extension("expected"), &out)
        })
        .collect();
    common::check_all(results);
}

fn loop_shader(iterations: usize) -> String {
    format!("color f() {{ float s = 0; for (float i = 0; i < {iterations}; i += 1) s += L.x; return color(s); }}")
}

#[test]
fn loop_of_1024_iterations_compiles() {
    assert!(compile_source("loop.sl", &loop_shader(1024), None).is_ok());
}

#[test]
fn loop_of_1025_iterations_is_an_error() {
    let out = diagnostics("loop.sl", &loop_shader(1025));
    assert!(out.contains("loop.sl:1:26: error: more than 1024 loop iterations"), "{out}");
}

#[test]
fn nested_loops_count_all_iterations() {
    let text = "color f() { float s = 0; for (float i = 0; i < 40; i += 1) for (float j = 0; j < 30; j += 1) s += L.x; return color(s); }";
    let out = diagnostics("nested.sl", text);
    assert!(out.contains("more than 1024 loop iterations"), "{out}");
}

#[test]
fn exponential_inlining_hits_the_instruction_limit() {
    // Each helper calls the previous one twice: 2^40 calls if nothing stopped it.
    let mut text = String::from("float h0(float x) { return sin(x) + x; }\n");
    for k in 1..=40 {
        text.push_str(&format!("float h{k}(float x) {{ return h{}(x) * h{}(x + 1); }}\n", k - 1, k - 1));
    }
    text.push_str("color f() { return color(h40(L.x)); }\n");
    let out = diagnostics("big.sl", &text);
    assert!(out.contains("shader too large"), "{out}");
    // A work budget, not a clock: lowering stops at a limit, and once it has, each frame
    // still on the stack makes at most one more limit check on its way out. The recursion is
    // at most 41 inlined calls deep with a few statement and expression frames each: far
    // fewer than 1000 checks after the limit.
    let (file, parse_errors) = parse(&text);
    assert!(parse_errors.is_empty());
    let (program, _, work) = lower_counting(&file);
    assert!(program.is_none());
    assert!(work.steps <= MAX_LOWERING_STEPS + 1, "{work:?}");
    assert!(work.instructions <= MAX_INSTRUCTIONS + 1000, "{work:?}");
    assert!(work.checks <= work.steps + 1000, "lowering went on after the limit: {work:?}");
}

#[test]
fn many_distinct_instructions_hit_the_instruction_limit() {
    // 1000 iterations, each unrolled into a few hundred distinct instructions.
    let mut body = String::new();
    for k in 0..100 {
        body.push_str(&format!("s = s * sin(s + {k}) + i;\n"));
    }
    let text = format!("color f() {{ float s = L.x; for (float i = 0; i < 1000; i += 1) {{ {body} }} return color(s); }}");
    let out = diagnostics("wide.sl", &text);
    assert!(out.contains("shader too large: more than 200000 instructions"), "{out}");
}

#[test]
fn unit_loop_counter_is_a_constant_so_early_return_inside_loops_works() {
    let text = "color f() { for (float i = 0; i < 1000; i += 1) { if (L.x > i / 1000) return color(i); } return color(-1); }";
    assert!(compile_source("loop_return.sl", text, None).is_ok(), "{}", diagnostics("loop_return.sl", text));
}
