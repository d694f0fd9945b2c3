//! The layering rule, checked on the source text in rust-analyzer's "tidy" spirit: a module
//! may use its own layer and the layers below it, never a layer above. Every `crate::`,
//! `super::`, `self::` and (from the binary) `shadecut::` path under src/ counts, in `use` items
//! (groups, `pub use`, several lines) and in-line (`crate::compile::with_big_stack(..)`) alike;
//! comments and string literals do not. Paths naming a child module without a prefix are not
//! read: a child is in its parent's layer, or below a layer's own root (see [`rank`]).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;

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

/// Every .rs file under `dir`, as (`src/...` path with `/`, text), sorted by path.
fn read_sources(dir: &Path) -> Vec<(String, String)> {
    fn walk(dir: &Path, rel: &str, out: &mut Vec<(String, String)>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        entries.sort();
        for path in entries {
            let name = path.file_name().unwrap().to_str().unwrap().to_string();
            if path.is_dir() {
                walk(&path, &format!("{rel}/{name}"), out);
            } else if name.ends_with(".rs") {
                out.push((format!("{rel}/{name}"), std::fs::read_to_string(&path).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, "src", &mut out);
    out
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

/// The module a source file is: `src/a/b.rs` and `src/a/b/mod.rs` are `a::b`; lib.rs and
/// main.rs are the crate root.
fn file_module(path: &str) -> Vec<String> {
    let rel = path.strip_prefix("src/").unwrap_or(path).trim_end_matches(".rs");
    let mut parts: Vec<String> = rel.split('/').map(str::to_string).collect();
    if matches!(parts.last().map(String::as_str), Some("mod")) || matches!(rel, "lib" | "main") {
        parts.pop();
    }
    parts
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

/// One path used by a file: absolute (from the crate root), and where its last segment is.
#[derive(Debug)]
struct Use {
    path: Vec<String>,
    line: usize,
}

#[derive(Debug)]
struct Token {
    text: String,
    line: usize,
}

const PATH_STARTS: &[&str] = &["crate", "super", "self", "shadecut"];

/// The `crate::`, `super::`, `self::` and `shadecut::` paths in a file of module `module`,
/// resolved to absolute paths; `super` and `self` inside an in-line `mod x { .. }` are
/// relative to `module::x`.
fn uses(module: &[String], text: &str) -> Vec<Use> {
    let tokens = tokenize(&blank_comments_and_literals(text));
    let mut out = Vec::new();
    let mut depth = 0;
    let mut inline_mods: Vec<(String, usize)> = Vec::new();
    let mut opening_mod: Option<String> = None;
    let mut i = 0;
    while i < tokens.len() {
        let t = tokens[i].text.as_str();
        let next = |k: usize| tokens.get(i + k).map_or("", |t| t.text.as_str());
        let prev = if i == 0 { "" } else { tokens[i - 1].text.as_str() };
        if t == "mod" && next(2) == "{" {
            opening_mod = Some(next(1).to_string());
        } else if t == "{" {
            depth += 1;
            if let Some(name) = opening_mod.take() {
                inline_mods.push((name, depth));
            }
        } else if t == "}" {
            if inline_mods.last().is_some_and(|&(_, d)| d == depth) {
                inline_mods.pop();
            }
            depth -= 1;
        } else if PATH_STARTS.contains(&t) && next(1) == "::" && prev != "::" && prev != "." {
            let mut here: Vec<String> = module.to_vec();
            here.extend(inline_mods.iter().map(|(name, _)| name.clone()));
            let mut leaves = Vec::new();
            i = use_tree(&tokens, i, Vec::new(), &mut leaves);
            out.extend(leaves.into_iter().map(|(raw, line)| Use { path: resolve(&here, &raw), line }));
            continue;
        }
        i += 1;
    }
    out
}

/// Reads the use tree (or plain path) at `tokens[i]` below `prefix`: its leaves, each as raw
/// segments with the line of its last one. Returns the index after it.
fn use_tree(tokens: &[Token], mut i: usize, prefix: Vec<String>, leaves: &mut Vec<(Vec<String>, usize)>) -> usize {
    let text = |i: usize| tokens.get(i).map_or("", |t| t.text.as_str());
    let at_group_start = !prefix.is_empty();
    let mut segments = prefix;
    let mut line = tokens[i].line;
    loop {
        match text(i) {
            "{" => {
                i += 1;
                while !matches!(text(i), "}" | "") {
                    i = use_tree(tokens, i, segments.clone(), leaves);
                    if text(i) == "," {
                        i += 1;
                    }
                }
                return i + 1;
            }
            "*" => {
                leaves.push((segments, tokens[i].line));
                return i + 1;
            }
            // `use a::{self, b}`: `self` is `a` itself.
            "self" if at_group_start && text(i + 1) != "::" => {
                line = tokens[i].line;
                i += 1;
            }
            word if is_ident(word) => {
                segments.push(word.to_string());
                line = tokens[i].line;
                i += 1;
                if text(i) == "::" {
                    i += 1;
                    continue;
                }
            }
            _ => {}
        }
        if text(i) == "as" {
            i += 2;
        }
        leaves.push((segments, line));
        return i;
    }
}

/// A raw path (`crate::a`, `super::super::b`, `self::c`, `shadecut::d`) used in module `here`,
/// as a path from the crate root.
fn resolve(here: &[String], raw: &[String]) -> Vec<String> {
    let mut rest = raw.iter().peekable();
    let mut out: Vec<String> = match rest.next().map(String::as_str) {
        Some("self") => here.to_vec(),
        Some("super") => here[..here.len().saturating_sub(1)].to_vec(),
        _ => Vec::new(),
    };
    while rest.peek().is_some_and(|s| *s == "super") {
        rest.next();
        out.pop();
    }
    out.extend(rest.cloned());
    out
}

fn is_ident(word: &str) -> bool {
    word.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_')
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Identifiers, numbers, `::`, and every other character on its own, each with its line.
fn tokenize(chars: &[char]) -> Vec<Token> {
    let mut tokens = Vec::new();
    let mut line = 1;
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let start = i;
        if c == '\n' {
            line += 1;
            i += 1;
            continue;
        } else if c.is_whitespace() {
            i += 1;
            continue;
        } else if is_ident_char(c) {
            while i < chars.len() && is_ident_char(chars[i]) {
                i += 1;
            }
        } else if c == ':' && chars.get(i + 1) == Some(&':') {
            i += 2;
        } else {
            i += 1;
        }
        tokens.push(Token { text: chars[start..i].iter().collect(), line });
    }
    tokens
}

/// `text` with comments and the insides of string and character literals turned into
/// spaces; newlines stay, so line numbers still hold.
fn blank_comments_and_literals(text: &str) -> Vec<char> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = chars.clone();
    let at = |i: usize| chars.get(i).copied().unwrap_or('\0');
    let blank = |from: usize, to: usize, out: &mut Vec<char>| {
        for c in &mut out[from..to.min(chars.len())] {
            if *c != '\n' {
                *c = ' ';
            }
        }
    };
    let mut i = 0;
    while i < chars.len() {
        let end = if at(i) == '/' && at(i + 1) == '/' {
            (i..chars.len()).find(|&k| chars[k] == '\n').unwrap_or(chars.len())
        } else if at(i) == '/' && at(i + 1) == '*' {
            block_comment_end(&chars, i)
        } else if let Some(end) = raw_string_end(&chars, i) {
            end
        } else if at(i) == '"' {
            string_end(&chars, i)
        } else if at(i) == '\'' && at(i + 1) == '\\' {
            // An escaped character: `'\''`, `'\n'`, `'\u{..}'`.
            (i + 3..chars.len()).find(|&k| chars[k] == '\'').map_or(chars.len(), |k| k + 1)
        } else if at(i) == '\'' && at(i + 2) == '\'' {
            i + 3
        } else {
            // Code, or a lifetime.
            i += 1;
            continue;
        };
        blank(i, end, &mut out);
        i = end;
    }
    out
}

fn block_comment_end(chars: &[char], start: usize) -> usize {
    let mut depth = 0;
    let mut i = start;
    while i + 1 < chars.len() {
        if chars[i] == '/' && chars[i + 1] == '*' {
            depth += 1;
            i += 2;
        } else if chars[i] == '*' && chars[i + 1] == '/' {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i;
            }
        } else {
            i += 1;
        }
    }
    chars.len()
}

fn string_end(chars: &[char], start: usize) -> usize {
    let mut i = start + 1;
    while i < chars.len() {
        match chars[i] {
            '\\' => i += 2,
            '"' => return i + 1,
            _ => i += 1,
        }
    }
    chars.len()
}

/// The end of a raw string `r#".."#` (or `br".."`) starting at `start`, if one does.
fn raw_string_end(chars: &[char], start: usize) -> Option<usize> {
    let before = |k: usize| if k == 0 { None } else { chars.get(k - 1).copied() };
    let word_start = match before(start) {
        Some('b') => start - 1,
        _ => start,
    };
    if chars[start] != 'r' || before(word_start).is_some_and(is_ident_char) {
        return None;
    }
    let hashes = chars[start + 1..].iter().take_while(|&&c| c == '#').count();
    if chars.get(start + 1 + hashes) != Some(&'"') {
        return None;
    }
    let body = start + 2 + hashes;
    (body..chars.len())
        .find(|&k| chars[k] == '"' && chars[k + 1..].iter().take(hashes).filter(|&&c| c == '#').count() == hashes)
        .map(|k| k + 1 + hashes)
        .or(Some(chars.len()))
}
