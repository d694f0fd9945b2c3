//! Rust source read as paths, for the source-text checks (tests/layering.rs, tests/tidy.rs):
//! every `crate::`, `super::`, `self::` and `shadecut::` path of a file, in `use` items
//! (groups, `pub use`, several lines) and in-line, resolved to a path from the crate root;
//! comments and string literals blanked first. Included by `#[path]`, not through `common`.
#![allow(dead_code)]

use std::path::Path;

/// Every .rs file under `dir`, as (`src/...` path with `/`, text), sorted by path.
pub fn read_sources(dir: &Path) -> Vec<(String, String)> {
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

/// The module a source file is: `src/a/b.rs` and `src/a/b/mod.rs` are `a::b`; lib.rs and
/// main.rs are the crate root.
pub fn file_module(path: &str) -> Vec<String> {
    let rel = path.strip_prefix("src/").unwrap_or(path).trim_end_matches(".rs");
    let mut parts: Vec<String> = rel.split('/').map(str::to_string).collect();
    if matches!(parts.last().map(String::as_str), Some("mod")) || matches!(rel, "lib" | "main") {
        parts.pop();
    }
    parts
}

/// One path used by a file: absolute (from the crate root), and where its last segment is.
#[derive(Debug)]
pub struct Use {
    pub path: Vec<String>,
    pub line: usize,
}

#[derive(Debug)]
pub struct Token {
    pub text: String,
    pub line: usize,
}

pub const PATH_STARTS: &[&str] = &["crate", "super", "self", "shadecut"];

/// The `crate::`, `super::`, `self::` and `shadecut::` paths in a file of module `module`,
/// resolved to absolute paths; `super` and `self` inside an in-line `mod x { .. }` are
/// relative to `module::x`.
pub fn uses(module: &[String], text: &str) -> Vec<Use> {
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
pub fn use_tree(tokens: &[Token], mut i: usize, prefix: Vec<String>, leaves: &mut Vec<(Vec<String>, usize)>) -> usize {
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
pub fn resolve(here: &[String], raw: &[String]) -> Vec<String> {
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

pub fn is_ident(word: &str) -> bool {
    word.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_')
}

pub fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Identifiers, numbers, `::`, and every other character on its own, each with its line.
pub fn tokenize(chars: &[char]) -> Vec<Token> {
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
pub fn blank_comments_and_literals(text: &str) -> Vec<char> {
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

pub fn block_comment_end(chars: &[char], start: usize) -> usize {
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

pub fn string_end(chars: &[char], start: usize) -> usize {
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
pub fn raw_string_end(chars: &[char], start: usize) -> Option<usize> {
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
