//! Tidy checks on the source text (rust-analyzer's "tidy" tests are the model), for the
//! shape docs/ARCHITECTURE.md promises: no file in src/ over 700 lines, no function over 150,
//! and only the command line prints. Each check has a self-test on made-up text, so it
//! provably can fail.

use std::path::{Path, PathBuf};

#[path = "common/source_paths.rs"]
mod source_paths;

const MAX_FILE_LINES: usize = 700;
const MAX_FUNCTION_LINES: usize = 150;

fn sources() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).expect("src/ is readable").map(|e| e.expect("entry").path()).collect();
        entries.sort();
        for path in entries {
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).expect("source is UTF-8");
                out.push((path, text));
            }
        }
    }
    let mut out = Vec::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &mut out);
    assert!(out.len() > 20, "found only {} files under src/", out.len());
    out
}

/// Functions longer than the limit: (first line, length). A function runs from its `fn` line
/// to the first line that is its indentation followed by `}` (rustfmt's layout).
fn long_functions(text: &str, limit: usize) -> Vec<(usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        let mut rest = trimmed;
        for prefix in ["pub(crate) ", "pub(super) ", "pub ", "const ", "unsafe ", "extern \"C\" "] {
            rest = rest.strip_prefix(prefix).unwrap_or(rest);
        }
        if !rest.starts_with("fn ") || line.trim_end().ends_with(';') {
            continue;
        }
        let close = format!("{indent}}}");
        if let Some(end) = lines[i + 1..].iter().position(|l| *l == close) {
            let length = end + 2;
            if length > limit {
                out.push((i + 1, length));
            }
        }
    }
    out
}

/// Lines that print to the terminal (comments aside).
fn printing_lines(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with("//"))
        .filter(|(_, l)| ["println!", "eprintln!", "print!(", "eprint!("].iter().any(|m| l.contains(m)))
        .map(|(i, _)| i + 1)
        .collect()
}

fn relative(path: &Path) -> String {
    path.strip_prefix(env!("CARGO_MANIFEST_DIR")).unwrap_or(path).display().to_string()
}

#[test]
fn no_source_file_is_over_the_limit() {
    let long: Vec<String> = sources().iter().filter(|(_, t)| t.lines().count() > MAX_FILE_LINES).map(|(p, t)| format!("{}: {} lines", relative(p), t.lines().count())).collect();
    assert!(long.is_empty(), "files over {MAX_FILE_LINES} lines (split them by job):\n{}", long.join("\n"));
}

#[test]
fn no_function_is_over_the_limit() {
    let mut long = Vec::new();
    for (path, text) in sources() {
        for (line, length) in long_functions(&text, MAX_FUNCTION_LINES) {
            long.push(format!("{}:{line}: {length} lines", relative(&path)));
        }
    }
    assert!(long.is_empty(), "functions over {MAX_FUNCTION_LINES} lines:\n{}", long.join("\n"));
}

#[test]
fn only_the_command_line_prints() {
    let mut found = Vec::new();
    for (path, text) in sources() {
        let name = relative(&path);
        if name.starts_with("src/cli/") || name == "src/main.rs" {
            continue;
        }
        found.extend(printing_lines(&text).into_iter().map(|line| format!("{name}:{line}")));
    }
    assert!(found.is_empty(), "printing outside src/cli (return the text instead):\n{}", found.join("\n"));
}

/// The interpreter is the oracle: the code it checks, and what runs on that code, must not
/// lean on it (a bug shared by both would then go unseen). Every path of a file is resolved
/// as tests/layering.rs resolves it (`use crate::{interp, ..}`, `super::super::interp`,
/// `self::` in an in-line module, in-line paths), so any spelling of the module is caught.
#[test]
fn neither_the_jit_nor_the_renderer_uses_the_interpreter() {
    let sources = source_paths::read_sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    let found = interpreter_uses(&sources, &["jit", "render", "report"]);
    assert!(found.is_empty(), "the interpreter used outside the tests' side:\n{}", found.join("\n"));
}

/// `file:line` of every path into `interp` in the files of the top-level modules `under`.
fn interpreter_uses(sources: &[(String, String)], under: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for (path, text) in sources {
        let module = source_paths::file_module(path);
        if !module.first().is_some_and(|top| under.contains(&top.as_str())) {
            continue;
        }
        for used in source_paths::uses(&module, text) {
            if used.path.first().is_some_and(|m| m == "interp") {
                found.push(format!("{path}:{}", used.line));
            }
        }
    }
    found
}

#[test]
fn the_checks_find_what_they_look_for() {
    // Every spelling of a path into `interp`, and what only looks like one.
    let text = r#"//! see crate::interp
use crate::interp::eval_point;
use crate::{ir, interp};
const S: &str = "crate::interp";
use crate::{
    lang::ast,
    interp as oracle,
};
fn f() { super::super::interp::run(); self::interp::x(); }
mod t { use super::super::super::super::interp::Y; }
use super::interp_like::Z;
"#;
    let files = [("src/render/integrator/path.rs".to_string(), text.to_string()), ("src/interp/mod.rs".to_string(), text.to_string())];
    // From render::integrator::path, `super::super::interp` is render::interp and `self::interp`
    // its own child, not the oracle; four `super`s from the in-line `mod t` are the oracle.
    let found = interpreter_uses(&files, &["jit", "render", "report"]);
    assert_eq!(found, ["src/render/integrator/path.rs:2", "src/render/integrator/path.rs:3", "src/render/integrator/path.rs:7", "src/render/integrator/path.rs:10"]);
    let jit = [("src/jit/codegen/point.rs".to_string(), "use super::super::super::interp::eval;\nfn g() { crate::interp::h() }\n".to_string())];
    assert_eq!(interpreter_uses(&jit, &["jit"]), ["src/jit/codegen/point.rs:1", "src/jit/codegen/point.rs:2"]);
    let body: String = (0..151).map(|k| format!("    let x{k} = {k};\n")).collect();
    let text = format!("impl A {{\n    pub(super) fn long(&self) {{\n{body}    }}\n\n    fn short() {{\n    }}\n}}\nfn decl();\n");
    assert_eq!(long_functions(&text, MAX_FUNCTION_LINES), vec![(2, 153)]);
    assert_eq!(printing_lines("fn f() {\n    // println!(\"in a comment\")\n    eprintln!(\"x\");\n}\n"), vec![3]);
}
