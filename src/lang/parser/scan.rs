//! Pass 1: a cheap hand-written scan that cuts the text into tokens, records where whitespace
//! and comments are, reports lexical errors, and rejects input nested too deeply before any
//! recursive code runs.

use std::ops::Range;

use super::{MAX_CHAIN, MAX_NESTING};
use crate::lang::diagnostic::Diagnostic;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Tok {
    /// Whitespace or a comment.
    Trivia,
    Ident,
    Number,
    Str,
    Punct,
    /// Any other character (one char).
    Other,
}

const PUNCT2: [&str; 10] = ["<=", ">=", "==", "!=", "&&", "||", "+=", "-=", "*=", "/="];
const PUNCT1: &str = "(){};,.?:+-*/<>=!";

/// The token starting at `pos` (a char boundary below `src.len()`): its kind and end offset.
/// The rules match the grammar's exactly (the span trimming and the depth scan rely on it).
pub(super) fn next_token(src: &str, pos: usize) -> (Tok, usize) {
    let rest = &src[pos..];
    let bytes = rest.as_bytes();
    let Some(c) = rest.chars().next() else {
        return (Tok::Trivia, src.len());
    };
    if c.is_whitespace() {
        let len = rest
            .find(|c: char| !c.is_whitespace())
            .unwrap_or(rest.len());
        return (Tok::Trivia, pos + len);
    }
    if rest.starts_with("//") {
        return (Tok::Trivia, pos + rest.find('\n').unwrap_or(rest.len()));
    }
    if let Some(body) = rest.strip_prefix("/*") {
        return (
            Tok::Trivia,
            pos + body.find("*/").map_or(rest.len(), |i| i + 4),
        );
    }
    if c == '"' {
        let mut chars = rest.char_indices().skip(1);
        while let Some((i, ch)) = chars.next() {
            match ch {
                '"' => return (Tok::Str, pos + i + 1),
                '\n' => return (Tok::Str, pos + i),
                '\\' => {
                    if let Some((j, '\n')) = rest[i + 1..].char_indices().next() {
                        return (Tok::Str, pos + i + 1 + j);
                    }
                    chars.next();
                }
                _ => {}
            }
        }
        return (Tok::Str, src.len());
    }
    if c.is_ascii_alphabetic() || c == '_' {
        let len = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        return (Tok::Ident, pos + len);
    }
    let digits = |from: usize| {
        from + bytes[from..]
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count()
    };
    if c.is_ascii_digit() || (c == '.' && bytes.get(1).is_some_and(u8::is_ascii_digit)) {
        let mut i = digits(0);
        if bytes.get(i) == Some(&b'.') {
            i = digits(i + 1);
        }
        if matches!(bytes.get(i), Some(b'e' | b'E')) {
            let sign = usize::from(matches!(bytes.get(i + 1), Some(b'+' | b'-')));
            if bytes.get(i + 1 + sign).is_some_and(u8::is_ascii_digit) {
                i = digits(i + 1 + sign);
            }
        }
        return (Tok::Number, pos + i);
    }
    if PUNCT2.iter().any(|p| rest.starts_with(p)) {
        return (Tok::Punct, pos + 2);
    }
    if PUNCT1.contains(c) {
        return (Tok::Punct, pos + 1);
    }
    (Tok::Other, pos + c.len_utf8())
}

pub(super) struct Scanned {
    /// Unterminated comments and strings, unknown escapes.
    pub(super) lexical: Vec<Diagnostic>,
    /// Whitespace and comment ranges, sorted, adjacent ones merged.
    pub(super) trivia: Vec<Range<usize>>,
    /// Every other token's `(start, end)` in order (used to describe what an error found).
    pub(super) tokens: Vec<(Tok, Range<usize>)>,
    pub(super) too_deep: Option<Diagnostic>,
}

#[derive(Clone, Copy, Default)]
struct Frame {
    /// `if`/`for` statements whose body has not ended yet.
    stmts: usize,
    /// Prefix operators and `?` since the start of the current expression (`;` or `,` resets
    /// it): each nests what follows.
    ops: usize,
    /// Binary operators and components since the start of the current expression.
    chain: usize,
}

/// The binary operators and the component `.`, whose repetition is a flat chain.
fn is_chain_link(p: &str) -> bool {
    matches!(p, "*" | "/" | "+" | "-" | "<" | "<=" | ">" | ">=" | "==" | "!=" | "&&" | "||" | ".")
}

/// Whether the token before an operator ends an operand, so the operator is binary (`a - b`)
/// rather than prefix (`- b`, `(-b`, `= -b`, `return -b`).
fn ends_operand(before: Option<&(Tok, Range<usize>)>, src: &str) -> bool {
    match before {
        Some((Tok::Number | Tok::Str, _)) => true,
        // A constructor (`color(..)`) ends at its `)`; a keyword itself never ends an operand.
        Some((Tok::Ident, r)) => !super::is_keyword(&src[r.clone()]),
        Some((Tok::Punct, r)) => &src[r.clone()] == ")",
        _ => false,
    }
}

fn chain_error(range: Range<usize>, t: &str) -> Diagnostic {
    // Components count: `v.x.x...` grows the tree one level per `.x` as `a + b + ...` does.
    let what = if t == "." { "component" } else { "operator" };
    Diagnostic::new(range, format!("expression too long: more than {MAX_CHAIN} operators and components in a row"))
        .with_label(format!("{what} `{t}` number {}", MAX_CHAIN + 1))
        .with_note("split the expression with temporary variables")
}

pub(super) fn scan(src: &str) -> Scanned {
    let mut trivia: Vec<Range<usize>> = Vec::new();
    let mut tokens = Vec::new();
    let mut lexical = Vec::new();
    let mut pos = 0;
    while pos < src.len() {
        let (kind, end) = next_token(src, pos);
        lexical_errors(src, kind, pos..end, &mut lexical);
        if kind == Tok::Trivia {
            match trivia.last_mut() {
                Some(last) if last.end == pos => last.end = end,
                _ => trivia.push(pos..end),
            }
        } else {
            tokens.push((kind, pos..end));
        }
        pos = end;
    }
    let too_deep = nesting_error(src, &tokens);
    Scanned {
        lexical,
        trivia,
        tokens,
        too_deep,
    }
}

fn lexical_errors(src: &str, kind: Tok, range: Range<usize>, out: &mut Vec<Diagnostic>) {
    let text = &src[range.clone()];
    match kind {
        Tok::Trivia if text.starts_with("/*") && (text.len() < 4 || !text.ends_with("*/")) => {
            out.push(
                Diagnostic::new(range.start..range.start + 2, "unterminated comment")
                    .with_label("this `/*` has no matching `*/`"),
            );
        }
        Tok::Str => {
            let mut chars = text.char_indices().skip(1);
            let mut closed = false;
            while let Some((i, c)) = chars.next() {
                match c {
                    '"' => closed = true,
                    '\\' => match chars.next() {
                        Some((_, 'n' | 't' | '"' | '\\')) => {}
                        Some((j, e)) => out.push(
                            Diagnostic::new(
                                range.start + i..range.start + j + e.len_utf8(),
                                format!("unknown escape `\\{e}` in string"),
                            )
                            .with_label("unknown escape")
                            .with_note("the escapes are `\\\"`, `\\\\`, `\\n` and `\\t`; write paths with `/`"),
                        ),
                        None => {}
                    },
                    _ => {}
                }
            }
            if !closed {
                out.push(
                    Diagnostic::new(range, "unterminated string")
                        .with_label("this string has no closing `\"` on its line"),
                );
            }
        }
        _ => {}
    }
}

fn nesting_error(src: &str, tokens: &[(Tok, Range<usize>)]) -> Option<Diagnostic> {
    let text = |i: usize| tokens.get(i).map_or("", |(_, r)| &src[r.clone()]);
    let mut depth = 0usize;
    let mut frame = Frame::default();
    let mut outer: Vec<Frame> = Vec::new();
    for (i, (kind, range)) in tokens.iter().enumerate() {
        let t = &src[range.clone()];
        let mut deeper = false;
        match (kind, t) {
            (Tok::Punct, "(" | "{") => {
                outer.push(frame);
                frame = Frame::default();
                depth += 1;
                deeper = true;
            }
            (Tok::Punct, ")" | "}") => {
                if let Some(f) = outer.pop() {
                    depth -= 1 + frame.stmts + frame.ops;
                    frame = f;
                }
            }
            (Tok::Ident, "if" | "for") => {
                frame.stmts += 1;
                depth += 1;
                deeper = true;
            }
            (Tok::Punct, ";" | ",") => {
                depth -= frame.ops;
                frame.ops = 0;
                frame.chain = 0;
            }
            (Tok::Punct, ":") => {}
            // A binary operator or a component continues a left-associative chain: the tree
            // grows one level per link, but the parser loops over it, and the later stages
            // handle a chain of MAX_CHAIN links, so a chain is not nesting (a flat sum of 257
            // terms used to be "nesting too deep").
            (Tok::Punct, p) if is_chain_link(p) && ends_operand(i.checked_sub(1).map(|j| &tokens[j]), src) => {
                frame.chain += 1;
                if frame.chain > MAX_CHAIN {
                    return Some(chain_error(range.clone(), t));
                }
            }
            (Tok::Punct, p) if !p.ends_with('=') || matches!(p, "<=" | ">=" | "==" | "!=") => {
                frame.ops += 1;
                depth += 1;
                deeper = true;
            }
            _ => {}
        }
        // A statement ends at `;` or `}`; the `if`/`for` chain it closed ends with it unless an
        // `else` continues it (an `else if` ladder nests).
        if matches!(t, ";" | "}") && *kind == Tok::Punct && text(i + 1) != "else" {
            depth -= frame.stmts;
            frame.stmts = 0;
        }
        if deeper && depth > MAX_NESTING {
            let what = match t {
                "(" | "{" => format!("`{t}`"),
                "if" | "for" => format!("`{t}` statement"),
                _ => format!("operator `{t}`"),
            };
            return Some(
                Diagnostic::new(
                    range.clone(),
                    format!("nesting too deep: more than {MAX_NESTING} levels"),
                )
                .with_label(format!(
                    "this {what} is nested more than {MAX_NESTING} levels deep"
                ))
                .with_note(format!(
                    "shadecut accepts at most {MAX_NESTING} levels of brackets, nested statements \
                         and operators in one expression; split the code with helper functions or \
                         temporary variables"
                )),
            );
        }
    }
    None
}
