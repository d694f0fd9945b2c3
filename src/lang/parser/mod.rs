//! Source text -> [`ast::File`], with every syntax error found and a partial tree for the rest.
//!
//! Three passes over the text:
//!
//! 1. A cheap hand-written scan ([`scan`]) cuts the text into tokens, records where whitespace
//!    and comments are, and measures nesting depth. Input nested more than [`MAX_NESTING`]
//!    levels, or with a chain of more than [`MAX_CHAIN`] binary operators and `.` components
//!    in one expression, is rejected here with one diagnostic, before any recursive code runs. The parser loops over
//!    a chain; the later stages (lowering, printing, even `Drop` of the tree) recurse once per
//!    link of its left-deep tree, which they do on the compiler's big stack
//!    ([`crate::stack`]).
//! 2. The chumsky grammar ([`item::file`]) parses the `&str` directly (no token stream). Every
//!    token eats the whitespace and comments *after* it, so a node starts at its first token.
//!    Recovery: a bad expression in parentheses becomes `ExprKind::Error`, a bad statement is
//!    skipped to its `;` (or to before the `}` of its block) and becomes `StmtKind::Error`, a
//!    bad function is skipped up to and including its `{ ... }` body.
//! 3. Spans are trimmed of the trailing whitespace/comments the grammar consumed, so every
//!    node's span covers exactly its text, and chumsky's errors become [`Diagnostic`]s that say
//!    what was expected and what token was found ("expected `;`, found `}`").
//!
//! What this module does not do: resolve names, check types, fold constants, or reject
//! semantically odd statements such as `a + b;` (that is the checker's job).
//!
//! Depth accounting (the scan's over-approximation of how deeply any recursive code will go):
//! each open `(` or `{`, each `if`/`for` whose body is not yet closed (a braceless chain
//! `if (a) if (b) ...` and an `else if` ladder both grow it), and each operator (`?`, unary,
//! binary, `.x`) since the start of the current expression list (`;` or `,`) count one level.
//! 256 levels is far beyond hand-written shaders. The grammar is recursive and relies on
//! chumsky's default `stacker` feature, which moves deep recursion to heap-allocated stack
//! segments: measured at depth 256 in a debug build (opt-level 0) the parse needs at most
//! ~130 KiB of thread stack (without stacker it would need ~11 MiB at opt-level 0, ~1 MiB at
//! opt-level 1). The limit is what keeps the *other* recursive code safe: the span trimming
//! here, `Drop` of the tree, and every later pass over it. Tests: `tests/parser.rs`,
//! `depth_limit_*` and `too_deep_*`.
//!
//! Layout, in pass order: [`mod@scan`] (pass 1); [`tokens`] (the grammar's lexical layer),
//! [`recovery`] (what the recovery paths skip), [`expr`], [`stmt`] and [`item`] (functions,
//! parameters, the file) for pass 2; [`trim`] and [`report`] for pass 3.
//!
//! [`ast::File`]: crate::lang::ast::File

mod expr;
mod item;
mod recovery;
mod report;
mod scan;
mod stmt;
mod tokens;
mod trim;

use chumsky::prelude::*;

use super::ast::File;
use super::diagnostic::Diagnostic;
use scan::{Tok, scan};
use trim::Trim;

/// Deepest nesting accepted (see the module doc for what counts as a level).
pub const MAX_NESTING: usize = 256;

/// Longest chain of binary operators and components in one expression (`a + b + ... `, a
/// flat chain, which is not nesting). The tree is left-deep, one level per link, and every
/// stage after the parser handles this many on its stack (tests/parser.rs, tests/lower.rs).
pub const MAX_CHAIN: usize = 100_000;

/// Parses a whole file. Always returns a tree (possibly partial, with `Error` nodes where
/// recovery skipped text) and every diagnostic found, in source order.
pub fn parse(source: &str) -> (File, Vec<Diagnostic>) {
    let scanned = scan(source);
    if let Some(d) = scanned.too_deep {
        return (
            File {
                functions: Vec::new(),
            },
            vec![d],
        );
    }
    let (file, errors) = item::file().parse(source).into_output_errors();
    let mut file = file.unwrap_or(File {
        functions: Vec::new(),
    });
    let trim = Trim {
        trivia: &scanned.trivia,
    };
    trim.file(&mut file);
    let mut diagnostics: Vec<Diagnostic> = errors
        .into_iter()
        .map(|e| report::to_diagnostic(source, &scanned, e))
        .collect();
    // An unterminated comment swallows the rest of the file: what is missing at the end follows.
    if scanned
        .lexical
        .iter()
        .any(|d| d.message == "unterminated comment")
    {
        diagnostics.retain(|d| !d.message.ends_with("found end of file"));
    }
    // An unterminated string swallows the closing `)` or `;` of its statement: the error that
    // follows up to the end of that statement is a consequence.
    for d in scanned
        .lexical
        .iter()
        .filter(|d| d.message == "unterminated string")
    {
        let i = scanned
            .tokens
            .partition_point(|(_, r)| r.start < d.span.end);
        let end = scanned.tokens[i..]
            .iter()
            .find(|(k, r)| *k == Tok::Punct && matches!(&source[r.clone()], ";" | "}"))
            .map_or(source.len(), |(_, r)| r.end);
        diagnostics.retain(|p| !(d.span.start <= p.span.start && p.span.start < end));
    }
    diagnostics.extend(scanned.lexical);
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
    diagnostics.dedup_by(|a, b| a.span == b.span && a.message == b.message);
    (file, diagnostics)
}

pub const KEYWORDS: [&str; 12] = [
    "if", "else", "for", "return", "float", "vector", "color", "point", "normal", "surface",
    "void", "output",
];

pub fn is_keyword(word: &str) -> bool {
    KEYWORDS.contains(&word)
}
