//! The layering rule, checked on the source text in rust-analyzer's "tidy" spirit: a module
//! may use its own layer and the layers below it, never a layer above. Every `crate::`,
//! `super::`, `self::` and (from the binary) `shadecut::` path under src/ counts, in `use` items
//! (groups, `pub use`, several lines) and in-line (`crate::compile::with_big_stack(..)`) alike;
//! comments and string literals do not. Paths naming a child module without a prefix are not
//! read: a child is in its parent's layer, or below a layer's own root (see [`rank`]). The
//! reading and resolving of paths is tests/common/source_paths.rs, shared with tests/tidy.rs.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;

#[path = "common/source_paths.rs"]
mod source_paths;

use source_paths::{file_module, read_sources, uses};

/// The layers, bottom to top; modules in one row may use each other. docs/ARCHITECTURE.md
/// states the same order. A module with `inner` rows orders its own submodules the same way.
/// The crate roots (lib.rs, main.rs) sit above every layer.
const LAYERS: &[&[Module]] = &[
    &[Module::leaf("abi"), Module::leaf("stack"), Module::leaf("budget"), Module::leaf("output")],
    &[Module::leaf("lang")],
    &[Module::leaf("ir")],
    &[Module::leaf("lift")],
    &[Module::leaf("interp")],
    &[Module::leaf("compile")],
    &[Module::leaf("jit")],
    &[Module {
        name: "render",
        inner: &[&["sampling", "camera", "geometry", "film", "stats"], &["material"], &["importance"], &["light"], &["scene"], &["integrator"], &["job", "sweep"]],
    }],
    &[Module::leaf("report")],
    &[Module::leaf("look")],
    &[Module::leaf("testkit")],
    &[Module::leaf("cli")],
];

/// A top-level module of the table, with its submodules' own order (bottom to top) if any.
struct Module {
    name: &'static str,
    inner: &'static [&'static [&'static str]],
}

impl Module {
    const fn leaf(name: &'static str) -> Module {
        Module { name, inner: &[] }
    }
}

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let sources = read_sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"));
    assert!(sources.len() > 10, "found only {} files under src/", sources.len());
    let found = check(&sources);
    let list: Vec<String> = found.iter().map(|v| v.to_string()).collect();
    assert!(found.is_empty(), "{} layering violations (the table is LAYERS in tests/layering.rs):\n{}", found.len(), list.join("\n"));
}

#[test]
fn the_checker_reports_a_use_from_a_layer_above() {
    let found = check(&[source("src/ir/foo.rs", "use crate::render::scene::Scene;\n")]);
    assert_eq!(found.len(), 1, "{found:#?}");
    let message = found[0].to_string();
    assert!(message.starts_with("src/ir/foo.rs:1: ir::foo") && message.contains("render::scene"), "{message}");
}

#[test]
fn the_checker_reads_groups_super_and_in_line_paths_but_not_comments_or_strings() {
    let text = r#"
// use crate::render::job::Job;
/* crate::cli::main() /* nested */ crate::cli::main() */
const S: &str = "crate::render::sweep";
const C: char = '"';
pub use crate::{
    lang::ast,
    render::{scene::Scene, self as r},
};
fn f<'a>(x: &'a str) { crate::jit::compile_only(x); }
pub(crate) struct T;
mod tests {
    use super::*;
}
"#;
    let found = check(&[source("src/lift/mod.rs", text)]);
    let lines: Vec<(usize, &str)> = found.iter().map(|v| match v {
        Violation::Upward { line, to, .. } => (*line, to.as_str()),
        Violation::NoLayer { module, .. } => (0, module.as_str()),
    }).collect();
    assert_eq!(lines, [(8, "render::scene"), (8, "render"), (10, "jit")], "{found:#?}");

    let up_two = check(&[source("src/render/integrator/path.rs", "use super::super::sweep::Sweep;\nuse super::super::light::Light;\n")]);
    assert_eq!(up_two.len(), 1, "{up_two:#?}");
    let to_root = check(&[source("src/render/light/mod.rs", "use crate::render::Thing;\n"), source("src/render/mod.rs", "pub mod light;\n")]);
    assert_eq!(to_root.len(), 1, "a layer's submodules sit below its root: {to_root:#?}");
    let roots = check(&[source("src/lib.rs", "pub mod lang;\nuse crate::cli::x;\n"), source("src/main.rs", "use shadecut::render::job;\n")]);
    assert!(roots.is_empty(), "{roots:#?}");
    let new = check(&[source("src/newthing.rs", "use crate::lang::ast;\n"), source("src/jit/x.rs", "use crate::newthing::y;\n")]);
    assert_eq!(new.len(), 1, "{new:#?}");
    assert_eq!(new[0].to_string(), "module newthing has no layer (first seen in src/newthing.rs)");
}

fn source(path: &str, text: &str) -> (String, String) {
    (path.to_string(), text.to_string())
}

#[derive(Debug)]
enum Violation {
    Upward { file: String, line: usize, from: String, to: String, from_rank: Rank, to_rank: Rank },
    NoLayer { module: String, place: String },
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Violation::Upward { file, line, from, to, from_rank, to_rank } => {
                write!(f, "{file}:{line}: {from} ({from_rank}) uses {to} ({to_rank}), a layer above its own")
            }
            Violation::NoLayer { module, place } => write!(f, "module {module} has no layer (first seen in {place})"),
        }
    }
}

/// A module's place in [`LAYERS`]: its row, and its row within its layer's `inner` table (0 if
/// the layer has none). A layer's root module (`render` itself) sits above its submodules, as
/// the crate roots sit above every layer: it assembles them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Rank {
    top: &'static str,
    outer: usize,
    inner: usize,
}

impl Rank {
    fn is_above(self, other: Rank) -> bool {
        self.outer > other.outer || (self.top == other.top && self.inner > other.inner)
    }
}

impl fmt::Display for Rank {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.outer == LAYERS.len() {
            return write!(f, "crate root");
        }
        write!(f, "layer {} `{}`", self.outer, self.top)?;
        match module_named(self.top) {
            Some((_, m)) if !m.inner.is_empty() && self.inner < m.inner.len() => write!(f, ", sublayer {}", self.inner),
            Some((_, m)) if !m.inner.is_empty() => write!(f, ", its root"),
            _ => Ok(()),
        }
    }
}

fn module_named(name: &str) -> Option<(usize, &'static Module)> {
    LAYERS.iter().enumerate().find_map(|(row, modules)| modules.iter().find(|m| m.name == name).map(|m| (row, m)))
}

/// The rank of a module path (`[]` is a crate root), or the first part of it the table lacks.
fn rank(module: &[String]) -> Result<Rank, String> {
    let Some(top) = module.first() else { return Ok(Rank { top: "", outer: LAYERS.len(), inner: 0 }) };
    let (outer, m) = module_named(top).ok_or_else(|| top.clone())?;
    let inner = match module.get(1) {
        _ if m.inner.is_empty() => 0,
        None => m.inner.len(),
        Some(sub) => m.inner.iter().position(|row| row.contains(&sub.as_str())).ok_or_else(|| format!("{top}::{sub}"))?,
    };
    Ok(Rank { top: m.name, outer, inner })
}

/// Whether the table names `module` (a layer, or a submodule in its layer's `inner` table).
fn table_names(module: &[String]) -> bool {
    match module {
        [top] => module_named(top).is_some(),
        [top, sub] => module_named(top).is_some_and(|(_, m)| m.inner.iter().any(|row| row.contains(&sub.as_str()))),
        _ => false,
    }
}

/// Every layering violation in `sources` (path, text): each use of a layer above, and each
/// module (a file's, or one used) the table has no layer for, once.
fn check(sources: &[(String, String)]) -> Vec<Violation> {
    let mut known: BTreeSet<Vec<String>> = BTreeSet::new();
    for (path, _) in sources {
        let module = file_module(path);
        for len in 1..=module.len() {
            known.insert(module[..len].to_vec());
        }
    }
    // Files first, so a module without a layer is named by its own file where it has one.
    let mut unlayered: BTreeMap<String, String> = BTreeMap::new();
    for (path, _) in sources {
        if let Err(module) = rank(&file_module(path)) {
            unlayered.entry(module).or_insert_with(|| path.clone());
        }
    }
    let mut found = Vec::new();
    for (path, text) in sources {
        let from = file_module(path);
        let Ok(from_rank) = rank(&from) else { continue };
        for used in uses(&from, text) {
            let to = module_prefix(&used.path, &known);
            match rank(&to) {
                Ok(to_rank) if to_rank.is_above(from_rank) => found.push(Violation::Upward {
                    file: path.clone(),
                    line: used.line,
                    from: from.join("::"),
                    to: to.join("::"),
                    from_rank,
                    to_rank,
                }),
                Ok(_) => {}
                Err(module) => {
                    unlayered.entry(module).or_insert_with(|| format!("{path}:{}", used.line));
                }
            }
        }
    }
    found.extend(unlayered.into_iter().map(|(module, place)| Violation::NoLayer { module, place }));
    found
}

/// The longest prefix of an absolute path that is a module: one of the files, or named in
/// the table (so a check on a few in-memory files still knows `render::scene`).
fn module_prefix(path: &[String], known: &BTreeSet<Vec<String>>) -> Vec<String> {
    let mut len = 0;
    while len < path.len() && (known.contains(&path[..=len]) || table_names(&path[..=len])) {
        len += 1;
    }
    path[..len].to_vec()
}

