//! Source text -> [`ast::File`], with every syntax error found and a partial tree for the rest.
//!
//! Three passes over the text:
//!
//! 1. A cheap hand-written scan ([`scan`]) cuts the text into tokens, records where whitespace
//!    and comments are, and measures nesting depth. Input nested more than [`MAX_NESTING`]
//!    levels is rejected here with one diagnostic, before any recursive code runs, so later
//!    stages (lowering, printing, even `Drop` of the tree) never recurse deeper than that.
//! 2. The chumsky grammar ([`grammar`]) parses the `&str` directly (no token stream). Every
//!    token eats the whitespace and comments *after* it, so a node starts at its first token.
//!    Recovery: a bad expression in parentheses becomes [`ExprKind::Error`], a bad statement is
//!    skipped to its `;` (or to before the `}` of its block) and becomes [`StmtKind::Error`], a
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

use std::ops::Range;

use chumsky::error::{RichPattern, RichReason};
use chumsky::pratt::{infix, left, postfix, prefix};
use chumsky::prelude::*;

use super::ast::Spanned;
use super::ast::*;
use super::diagnostic::{self, Diagnostic};

/// Deepest nesting accepted (see the module doc for what counts as a level).
pub const MAX_NESTING: usize = 256;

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
    let (file, errors) = grammar().parse(source).into_output_errors();
    let mut file = file.unwrap_or(File {
        functions: Vec::new(),
    });
    let trim = Trim {
        trivia: &scanned.trivia,
    };
    trim.file(&mut file);
    let mut diagnostics: Vec<Diagnostic> = errors
        .into_iter()
        .map(|e| to_diagnostic(source, &scanned, e))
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

// ---------------------------------------------------------------------------------------------
// Pass 1: the scan.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tok {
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
fn next_token(src: &str, pos: usize) -> (Tok, usize) {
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

struct Scanned {
    /// Unterminated comments and strings, unknown escapes.
    lexical: Vec<Diagnostic>,
    /// Whitespace and comment ranges, sorted, adjacent ones merged.
    trivia: Vec<Range<usize>>,
    /// Every other token's `(start, end)` in order (used to describe what an error found).
    tokens: Vec<(Tok, Range<usize>)>,
    too_deep: Option<Diagnostic>,
}

#[derive(Clone, Copy, Default)]
struct Frame {
    /// `if`/`for` statements whose body has not ended yet.
    stmts: usize,
    /// Operators since the start of the current expression (`;` or `,` resets it).
    ops: usize,
}

fn scan(src: &str) -> Scanned {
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
            }
            (Tok::Punct, ":") => {}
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

// ---------------------------------------------------------------------------------------------
// Pass 2: the grammar.

/// The payload of errors the grammar raises itself (bad component, unterminated string...).
#[derive(Clone, Debug, Default, PartialEq)]
struct Custom {
    message: String,
    label: String,
    notes: Vec<String>,
}

type PErr<'a> = Rich<'a, char, SimpleSpan, Custom>;
type Ex<'a> = extra::Err<PErr<'a>>;

fn custom_error<'a>(
    span: Range<usize>,
    message: &str,
    label: &str,
    note: Option<&str>,
) -> PErr<'a> {
    let c = Custom {
        message: message.into(),
        label: label.into(),
        notes: note.into_iter().map(String::from).collect(),
    };
    Rich::custom(SimpleSpan::from(span), c)
}

fn comment<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    let line = just("//").then(none_of('\n').repeated()).ignored();
    let block = just("/*")
        .then(any().and_is(just("*/").not()).repeated())
        .then(just("*/").or_not())
        .ignored();
    line.or(block)
}

/// One token of kind `kind` whose text `accept` maps to an output, as a primitive: it never
/// fails partway into a token, so an error is always reported at a token's start (where the
/// labels apply), never inside `==` or `1e`. The token rules are [`next_token`]'s.
fn token<'a, O: 'a>(
    kind: Tok,
    accept: impl Fn(&'a str) -> Option<O> + Clone + 'a,
) -> impl Parser<'a, &'a str, (O, Span), Ex<'a>> + Clone {
    custom(move |inp| {
        let before = inp.cursor();
        let rest: &'a str = inp.slice_from(&before..);
        let start: SimpleSpan = inp.span_since(&before);
        let start = start.start;
        if !rest.is_empty() {
            let (k, end) = next_token(rest, 0);
            if k == kind
                && let Some(out) = accept(&rest[..end])
            {
                for _ in rest[..end].chars() {
                    inp.skip();
                }
                return Ok((out, start..start + end));
            }
        }
        Err(Rich::custom(
            SimpleSpan::from(start..start),
            Custom::default(),
        ))
    })
}

/// Whitespace and comments (possibly none). An unterminated `/*` is reported at its start.
fn ws<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    custom(|inp| {
        let before = inp.cursor();
        let rest: &'a str = inp.slice_from(&before..);
        let start: SimpleSpan = inp.span_since(&before);
        let start = start.start;
        let mut pos = 0;
        while pos < rest.len() {
            let (kind, end) = next_token(rest, pos);
            if kind != Tok::Trivia {
                break;
            }
            let text = &rest[pos..end];
            if text.starts_with("/*") && (text.len() < 4 || !text.ends_with("*/")) {
                let at = start + pos;
                inp.emit(custom_error(
                    at..at + 2,
                    "unterminated comment",
                    "this `/*` has no matching `*/`",
                    None,
                ));
            }
            pos = end;
        }
        for _ in rest[..pos].chars() {
            inp.skip();
        }
        Ok(())
    })
}

/// Punctuation `s` (the whole token: `<` does not match the start of `<=`), then whitespace.
fn sym<'a>(s: &'static str, label: &'static str) -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    token(Tok::Punct, move |t| (t == s).then_some(()))
        .ignored()
        .labelled(label)
        .then_ignore(ws())
}

fn kw<'a>(
    word: &'static str,
    label: &'static str,
) -> impl Parser<'a, &'a str, Span, Ex<'a>> + Clone {
    token(Tok::Ident, move |t| (t == word).then_some(()))
        .map(|(_, span)| span)
        .labelled(label)
        .then_ignore(ws())
}

/// A string literal's value. Its errors (unterminated, unknown escape) are the scanner's.
fn string_lit<'a>() -> impl Parser<'a, &'a str, String, Ex<'a>> + Clone {
    let escape = just('\\')
        .ignore_then(none_of('\n').or_not())
        .map(|c| match c {
            Some('n') => "\n".to_string(),
            Some('t') => "\t".to_string(),
            Some(c @ ('"' | '\\')) => c.to_string(),
            Some(c) => format!("\\{c}"),
            None => "\\".to_string(),
        });
    just('"')
        .ignore_then(
            choice((escape, none_of("\"\\\n").map(String::from)))
                .repeated()
                .collect::<Vec<String>>()
                .map(|v| v.concat()),
        )
        .then_ignore(just('"').or_not())
}

fn name_token<'a>() -> impl Parser<'a, &'a str, Spanned<String>, Ex<'a>> + Clone {
    token(Tok::Ident, |t| (!is_keyword(t)).then(|| t.to_string()))
        .map(|(name, span)| Spanned::new(name, span))
        .labelled("name")
        .then_ignore(ws())
}

fn type_name<'a>() -> impl Parser<'a, &'a str, Spanned<TypeName>, Ex<'a>> + Clone {
    token(Tok::Ident, |t| {
        Some(match t {
            "float" => TypeName::Float,
            "vector" => TypeName::Vector,
            "color" => TypeName::Color,
            "point" => TypeName::Point,
            "normal" => TypeName::Normal,
            "surface" => TypeName::Surface,
            "void" => TypeName::Void,
            _ => return None,
        })
    })
    .map(|(t, span)| Spanned::new(t, span))
    .labelled("type")
    .then_ignore(ws())
}

fn number<'a>() -> impl Parser<'a, &'a str, ExprKind, Ex<'a>> + Clone {
    // The scanner's number rule is a subset of Rust's float syntax, so parsing cannot fail.
    token(Tok::Number, |t| {
        Some(ExprKind::Number(t.parse::<f64>().unwrap_or(f64::NAN)))
    })
    .map(|(n, _)| n)
    .then_ignore(ws())
}

/// `.x .y .z` / `.r .g .b`; anything else is reported and gives `None`.
fn component<'a>() -> impl Parser<'a, &'a str, Option<Spanned<u8>>, Ex<'a>> + Clone {
    sym(".", "`.`")
        .ignore_then(token(Tok::Ident, Some).labelled("component"))
        .validate(|(s, span): (&str, Span), _, emitter| {
            let index = match s {
                "x" | "r" => 0,
                "y" | "g" => 1,
                "z" | "b" => 2,
                _ => {
                    let note = if s.len() > 1 && s.chars().all(|c| "xyzrgb".contains(c)) {
                        "swizzles are not supported: take one component at a time, e.g. `color(v.y, v.x, v.z)`"
                    } else {
                        "the components are `.x`, `.y`, `.z` (or `.r`, `.g`, `.b`)"
                    };
                    emitter.emit(custom_error(
                        span.start - 1..span.end,
                        &format!("unknown component `.{s}`"),
                        "expected `.x`, `.y`, `.z`, `.r`, `.g` or `.b`",
                        Some(note),
                    ));
                    return None;
                }
            };
            Some(Spanned::new(index, span))
        })
        .then_ignore(ws())
}

/// A token as the recovery skippers see it: a comment, a string, or one char outside `stops`.
fn skip_token<'a>(stops: &'static str) -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    choice((comment(), string_lit().ignored(), none_of(stops).ignored()))
}

/// A balanced `( ... )` group containing none of `stops` outside strings and comments.
fn paren_group<'a>(stops: &'static str) -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    recursive(move |group| {
        just('(')
            .then(choice((group, skip_token(stops))).repeated())
            .then(just(')'))
            .ignored()
            .then_ignore(ws())
    })
}

/// A balanced `{ ... }` group; an unclosed one runs to the end of the file. (Stopping short
/// there would let every enclosing level re-parse the same text: exponential time.)
fn brace_group<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    recursive(|group| {
        just('{')
            .then(choice((group, skip_token("{}\""))).repeated())
            .then(just('}').ignored().or(end()))
            .ignored()
            .then_ignore(ws())
    })
}

fn spanned<T>(node: T, span: SimpleSpan) -> Spanned<T> {
    Spanned::new(node, span.into_range())
}

fn expression<'a>() -> impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone {
    recursive(|expr| {
        let lparen = sym("(", "`(`");
        let rparen = sym(")", "`)`");
        let comma = sym(",", "`,`");

        let number = number();
        let string = string_lit().map(ExprKind::String).then_ignore(ws());

        let call = |(callee, args): (Spanned<String>, Option<Vec<Expr>>)| match args {
            Some(args) => ExprKind::Call { callee, args },
            None => ExprKind::Error,
        };
        // `None` when the argument list was bad and skipped: the call becomes an Error node.
        // After a name, `(` continues it like an operator would: not worth listing in errors.
        let call_args = expr
            .clone()
            .separated_by(comma)
            .collect::<Vec<_>>()
            .delimited_by(sym("(", "~`(`"), rparen.clone())
            .map(Some)
            .recover_with(via_parser(paren_group("(){};\"").to(None)));
        let name_or_call =
            name_token()
                .then(call_args.clone().or_not())
                .map(move |(name, args)| match args {
                    None => ExprKind::Name(name.node),
                    Some(args) => call((name, args)),
                });
        let constructor = choice((
            kw("float", "`float`").to("float"),
            kw("vector", "`vector`").to("vector"),
            kw("color", "`color`").to("color"),
            kw("point", "`point`").to("point"),
            kw("normal", "`normal`").to("normal"),
        ))
        .map_with(|s: &str, e| {
            let span: SimpleSpan = e.span();
            Spanned::new(s.to_string(), span.into_range())
        })
        .then(call_args.clone())
        .map(call);
        // `(e)` keeps the span of `e`; a bad one becomes an Error node spanning the parentheses.
        let paren = expr
            .clone()
            .delimited_by(lparen, rparen)
            .recover_with(via_parser(
                paren_group("(){};\"").map_with(|_, e| spanned(ExprKind::Error, e.span())),
            ));

        let atom = choice((number, string, name_or_call, constructor))
            .map_with(|n, e| spanned(n, e.span()))
            .or(paren)
            .labelled("expression");

        let op = |s: &'static str| sym(s, "~operator");
        let binary =
            |l: Expr,
             op: BinaryOp,
             r: Expr,
             e: &mut chumsky::input::MapExtra<'a, '_, &'a str, Ex<'a>>| {
                spanned(
                    ExprKind::Binary {
                        op,
                        lhs: Box::new(l),
                        rhs: Box::new(r),
                    },
                    e.span(),
                )
            };
        let operators = atom.pratt((
            postfix(
                8,
                component().labelled("~operator"),
                |base: Expr,
                 c: Option<Spanned<u8>>,
                 e: &mut chumsky::input::MapExtra<'a, '_, &'a str, Ex<'a>>| {
                    let kind = match c {
                        Some(index) => ExprKind::Component {
                            base: Box::new(base),
                            index,
                        },
                        None => ExprKind::Error,
                    };
                    spanned(kind, e.span())
                },
            ),
            prefix(
                7,
                choice((op("-").to(UnaryOp::Neg), op("!").to(UnaryOp::Not))).labelled("expression"),
                |op: UnaryOp,
                 operand: Expr,
                 e: &mut chumsky::input::MapExtra<'a, '_, &'a str, Ex<'a>>| {
                    spanned(
                        ExprKind::Unary {
                            op,
                            operand: Box::new(operand),
                        },
                        e.span(),
                    )
                },
            ),
            infix(
                left(6),
                choice((op("*").to(BinaryOp::Mul), op("/").to(BinaryOp::Div))),
                binary,
            ),
            infix(
                left(5),
                choice((op("+").to(BinaryOp::Add), op("-").to(BinaryOp::Sub))),
                binary,
            ),
            infix(
                left(4),
                choice((
                    op("<=").to(BinaryOp::Le),
                    op(">=").to(BinaryOp::Ge),
                    op("==").to(BinaryOp::Eq),
                    op("!=").to(BinaryOp::Ne),
                    op("<").to(BinaryOp::Lt),
                    op(">").to(BinaryOp::Gt),
                )),
                binary,
            ),
            infix(left(3), op("&&").to(BinaryOp::And), binary),
            infix(left(2), op("||").to(BinaryOp::Or), binary),
        ));

        operators
            .then(
                op("?")
                    .ignore_then(expr.clone())
                    .then_ignore(sym(":", "`:`"))
                    .then(expr)
                    .or_not(),
            )
            .map_with(|(cond, rest), e| match rest {
                None => cond,
                Some((then_value, else_value)) => spanned(
                    ExprKind::Ternary {
                        cond: Box::new(cond),
                        then_value: Box::new(then_value),
                        else_value: Box::new(else_value),
                    },
                    e.span(),
                ),
            })
            .labelled("expression")
            .boxed()
    })
}

fn grammar<'a>() -> impl Parser<'a, &'a str, File, Ex<'a>> {
    let expr = expression();
    let semi = sym(";", "`;`");
    let comma = sym(",", "`,`");
    let lparen = sym("(", "`(`");
    let rparen = sym(")", "`)`");
    let name = name_token();
    let ty = type_name();

    let lvalue = name
        .clone()
        .then(component().or_not())
        .map_with(|(name, component), e| (name, component, e.span().into_range()));
    let assign_op = choice((
        sym("+=", "`=`").to(AssignOp::Add),
        sym("-=", "`=`").to(AssignOp::Sub),
        sym("*=", "`=`").to(AssignOp::Mul),
        sym("/=", "`=`").to(AssignOp::Div),
        sym("=", "`=`").to(AssignOp::Set),
    ));
    // `v.w = e` was reported by `component`; the statement becomes an Error node.
    let assign =
        lvalue
            .then(assign_op)
            .then(expr.clone())
            .map(|(((name, component, span), op), value)| match component {
                Some(None) => StmtKind::Error,
                component => StmtKind::Assign {
                    target: LValue {
                        name,
                        component: component.flatten(),
                        span,
                    },
                    op,
                    value,
                },
            });
    let decl = ty
        .clone()
        .then(
            name.clone()
                .then(sym("=", "`=`").ignore_then(expr.clone()).or_not())
                .separated_by(comma.clone())
                .at_least(1)
                .collect(),
        )
        .map(|(ty, vars)| StmtKind::Decl { ty, vars });

    let stmt = recursive(|stmt| {
        let block = sym("{", "`{`")
            .ignore_then(stmt.clone().repeated().collect::<Vec<Stmt>>())
            .then_ignore(sym("}", "`}`"))
            .map(|stmts| StmtKind::Block(Block { stmts }));
        let cond = expr
            .clone()
            .delimited_by(lparen.clone(), rparen.clone())
            .recover_with(via_parser(
                paren_group("(){};\"").map_with(|_, e| spanned(ExprKind::Error, e.span())),
            ));
        let if_stmt = kw("if", "`if`")
            .ignore_then(cond)
            .then(stmt.clone())
            .then(kw("else", "~`else`").ignore_then(stmt.clone()).or_not())
            .map(
                |((cond, then_branch), else_branch): ((Expr, Stmt), Option<Stmt>)| StmtKind::If {
                    cond,
                    then_branch: Box::new(then_branch),
                    else_branch: else_branch.map(Box::new),
                },
            );
        let init = choice((decl.clone(), assign.clone()))
            .map_with(|n, e| spanned(n, e.span()))
            .map(Box::new);
        let step = assign
            .clone()
            .map_with(|n, e| spanned(n, e.span()))
            .map(Box::new);
        type Header = (Option<Box<Stmt>>, Option<Expr>, Option<Box<Stmt>>);
        let header = init
            .or_not()
            .then_ignore(semi.clone())
            .then(expr.clone().or_not())
            .then_ignore(semi.clone())
            .then(step.or_not())
            .map(|((init, cond), step)| (init, cond, step))
            .delimited_by(lparen.clone(), rparen.clone())
            .recover_with(via_parser(paren_group("(){}\"").map_with(
                |_, e| -> Header { (None, Some(spanned(ExprKind::Error, e.span())), None) },
            )));
        let for_stmt = kw("for", "`for`")
            .ignore_then(header)
            .then(stmt.clone())
            .map(|((init, cond, step), body): (Header, Stmt)| StmtKind::For {
                init,
                cond,
                step,
                body: Box::new(body),
            });
        let return_stmt = kw("return", "`return`")
            .ignore_then(expr.clone().or_not())
            .then_ignore(semi.clone())
            .map(StmtKind::Return);

        // Skip a bad statement: to and including its `;`, or through a `{ ... }`, or up to
        // (not including) the `}` that closes the enclosing block. Always at least one char.
        let skip = choice((
            semi.clone().ignored(),
            brace_group(),
            skip_token(";{}\"")
                .then_ignore(ws())
                .repeated()
                .at_least(1)
                .then(choice((semi.clone().ignored(), brace_group())).or_not())
                .ignored(),
        ));

        choice((
            block,
            if_stmt,
            for_stmt,
            return_stmt,
            semi.clone().to(StmtKind::Empty),
            decl.clone().then_ignore(semi.clone()),
            assign.clone().then_ignore(semi.clone()),
            expr.clone().map(StmtKind::Expr).then_ignore(semi.clone()),
        ))
        .map_with(|n, e| spanned(n, e.span()))
        .labelled("statement")
        .recover_with(via_parser(
            skip.map_with(|_, e| spanned(StmtKind::Error, e.span())),
        ))
        .boxed()
    });

    let body = sym("{", "`{`")
        .ignore_then(stmt.repeated().collect::<Vec<Stmt>>())
        .then_ignore(sym("}", "`}`"))
        .map_with(|stmts, e| spanned(Block { stmts }, e.span()));

    let param = kw("output", "~`output`")
        .or_not()
        .then(ty.clone())
        .then(name.clone())
        .then(sym("=", "`=`").ignore_then(expr).or_not())
        .map_with(|(((output, ty), name), default), e| Param {
            ty,
            name,
            default,
            output: output.is_some(),
            span: e.span().into_range(),
        });
    let separator = choice((comma, semi));
    let params = param
        .separated_by(separator)
        .allow_trailing()
        .collect::<Vec<_>>()
        .delimited_by(lparen, rparen)
        .recover_with(via_parser(paren_group("(){}\"").to(Vec::new())));

    let function = ty
        .then(name)
        .then(params)
        .then(body)
        .map_with(|(((return_type, name), params), body), e| Function {
            return_type,
            name,
            params,
            body,
            span: e.span().into_range(),
        })
        .map(Some)
        .labelled("function");
    // A bad function is skipped through its body, or through a `;` where its body is missing
    // (or to the end of the file).
    let skip_function = skip_token("{;\"")
        .then_ignore(ws())
        .repeated()
        .then(choice((brace_group(), sym(";", "`;`"), end())))
        .to_slice()
        .filter(|s: &&str| !s.is_empty())
        .to(None);

    ws().ignore_then(
        function
            .recover_with(via_parser(skip_function))
            .repeated()
            .collect::<Vec<Option<Function>>>(),
    )
    .then_ignore(end())
    .map(|functions| File {
        functions: functions.into_iter().flatten().collect(),
    })
}

// ---------------------------------------------------------------------------------------------
// Pass 3: spans and diagnostics.

/// Moves each span's end back over the whitespace and comments the grammar ate after it.
struct Trim<'t> {
    trivia: &'t [Range<usize>],
}

impl Trim<'_> {
    fn span(&self, span: &mut Span) {
        let i = self.trivia.partition_point(|r| r.end < span.end);
        if let Some(r) = self.trivia.get(i)
            && r.start < span.end
            && span.end <= r.end
        {
            span.end = r.start.max(span.start);
        }
    }

    fn file(&self, file: &mut File) {
        for f in &mut file.functions {
            self.span(&mut f.span);
            self.span(&mut f.return_type.span);
            self.span(&mut f.name.span);
            for p in &mut f.params {
                self.span(&mut p.span);
                self.span(&mut p.ty.span);
                self.span(&mut p.name.span);
                if let Some(d) = &mut p.default {
                    self.expr(d);
                }
            }
            self.span(&mut f.body.span);
            self.block(&mut f.body.node);
        }
    }

    fn block(&self, block: &mut Block) {
        for s in &mut block.stmts {
            self.stmt(s);
        }
    }

    fn stmt(&self, stmt: &mut Stmt) {
        self.span(&mut stmt.span);
        match &mut stmt.node {
            StmtKind::Decl { ty, vars } => {
                self.span(&mut ty.span);
                for (name, init) in vars {
                    self.span(&mut name.span);
                    if let Some(e) = init {
                        self.expr(e);
                    }
                }
            }
            StmtKind::Assign { target, value, .. } => {
                self.span(&mut target.span);
                self.span(&mut target.name.span);
                if let Some(c) = &mut target.component {
                    self.span(&mut c.span);
                }
                self.expr(value);
            }
            StmtKind::Expr(e) => self.expr(e),
            StmtKind::Block(b) => self.block(b),
            StmtKind::If {
                cond,
                then_branch,
                else_branch,
            } => {
                self.expr(cond);
                self.stmt(then_branch);
                if let Some(s) = else_branch {
                    self.stmt(s);
                }
            }
            StmtKind::For {
                init,
                cond,
                step,
                body,
            } => {
                if let Some(s) = init {
                    self.stmt(s);
                }
                if let Some(e) = cond {
                    self.expr(e);
                }
                if let Some(s) = step {
                    self.stmt(s);
                }
                self.stmt(body);
            }
            StmtKind::Return(e) => {
                if let Some(e) = e {
                    self.expr(e);
                }
            }
            StmtKind::Empty | StmtKind::Error => {}
        }
    }

    fn expr(&self, expr: &mut Expr) {
        self.span(&mut expr.span);
        match &mut expr.node {
            ExprKind::Call { callee, args } => {
                self.span(&mut callee.span);
                for a in args {
                    self.expr(a);
                }
            }
            ExprKind::Component { base, index } => {
                self.expr(base);
                self.span(&mut index.span);
            }
            ExprKind::Unary { operand, .. } => self.expr(operand),
            ExprKind::Binary { lhs, rhs, .. } => {
                self.expr(lhs);
                self.expr(rhs);
            }
            ExprKind::Ternary {
                cond,
                then_value,
                else_value,
            } => {
                self.expr(cond);
                self.expr(then_value);
                self.expr(else_value);
            }
            ExprKind::Number(_) | ExprKind::String(_) | ExprKind::Name(_) | ExprKind::Error => {}
        }
    }
}

/// Words for what the grammar expected, in the order a message lists them. A label starting
/// with `~` is weak: it names a way to continue what came before (an operator after an
/// expression, `(` after a name); it is listed only when nothing else was expected.
const EXPECTED_ORDER: [&str; 22] = [
    "expression",
    "statement",
    "function",
    "type",
    "name",
    "component",
    "`;`",
    "`,`",
    "`)`",
    "`(`",
    "`{`",
    "`}`",
    "`=`",
    "`:`",
    "`if`",
    "`else`",
    "`for`",
    "`return`",
    "`output`",
    "operator",
    "end of file",
    "`float`",
];

fn to_diagnostic(src: &str, scanned: &Scanned, err: PErr<'_>) -> Diagnostic {
    let at = err.span().start.min(src.len());
    match err.reason() {
        RichReason::Custom(c) => {
            let mut d = Diagnostic::new(err.span().into_range(), c.message.clone())
                .with_label(c.label.clone());
            d.notes = c.notes.clone();
            d
        }
        RichReason::ExpectedFound { expected, .. } => {
            let mut words: Vec<&str> = Vec::new();
            let mut weak: Vec<&str> = Vec::new();
            for pattern in expected {
                let (word, is_weak) = match pattern {
                    RichPattern::Label(l) => {
                        let l = l.as_ref();
                        let w = l.strip_prefix('~').unwrap_or(l);
                        (
                            EXPECTED_ORDER.iter().copied().find(|o| *o == w),
                            l.starts_with('~'),
                        )
                    }
                    RichPattern::EndOfInput => (Some("end of file"), false),
                    _ => (None, false),
                };
                if let Some(w) = word {
                    let list = if is_weak { &mut weak } else { &mut words };
                    if !list.contains(&w) {
                        list.push(w);
                    }
                }
            }
            // After a complete expression an operator could always continue it; saying so
            // only adds noise next to the `;` or `)` the writer most likely forgot.
            if words.is_empty() {
                words = weak;
            }
            // Constructor keywords are expressions; listing them is noise.
            if words.contains(&"expression") {
                words.retain(|w| *w != "`float`");
            }
            words.sort_by_key(|w| EXPECTED_ORDER.iter().position(|o| o == w));
            let expected = match words.as_slice() {
                [] => "something else".to_string(),
                [one] => one.to_string(),
                [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
            };
            let (found, found_span, found_kind) = describe_token(src, scanned, at);
            let mut d = Diagnostic::new(
                found_span.clone(),
                format!("expected {expected}, found {found}"),
            )
            .with_label(format!("expected {expected}"));
            // A missing `;` at the end of a line is reported after the previous token, where
            // it belongs, rather than at the start of the next line.
            if words.first() == Some(&"`;`")
                && let Some(prev) = previous_token(scanned, at)
                && src[prev.end..found_span.start].contains('\n')
            {
                d.span = prev.clone();
                d.label = format!("expected {expected} after this");
            }
            const TYPES: &str =
                "the types are `float`, `vector`, `color`, `point`, `normal`, `surface` and `void`";
            let found_text = &src[found_span.clone()];
            let prev_text = previous_token(scanned, at).map_or("", |r| &src[r.clone()]);
            if found_kind == Some(Tok::Ident) {
                if is_keyword(found_text)
                    && (words.contains(&"name") || words.contains(&"expression"))
                {
                    d.notes.push(format!(
                        "`{found_text}` is a keyword and cannot be used as a name"
                    ));
                } else if words.first() == Some(&"type") || words.first() == Some(&"function") {
                    d.notes.push(TYPES.into());
                } else if words.contains(&"`=`")
                    && !is_keyword(prev_text)
                    && prev_text.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                {
                    d.notes
                        .push(format!("`{prev_text}` is not a type: {TYPES}"));
                }
            }
            match found_text {
                "=" if !words.contains(&"`=`") => d
                    .notes
                    .push("`=` assigns, and only as a statement; to compare, write `==`".into()),
                "&" | "|" => d
                    .notes
                    .push("the logical operators are `&&`, `||` and `!`".into()),
                t if found_kind == Some(Tok::Other)
                    && !t.is_ascii()
                    && t.chars().all(char::is_alphabetic) =>
                {
                    d.notes
                        .push("names are made of ASCII letters, digits and `_`".into())
                }
                _ => {}
            }
            if words == ["`(`"] && matches!(found_text, "=" | ";" | ",") {
                d.notes.push(
                    "a file holds only functions: declare variables inside a function, and shader \
                     parameters in the shader's parameter list"
                        .into(),
                );
            }
            // At the end of the file, point at the last token, and at the block left open.
            if found_kind.is_none() {
                if let Some(prev) = previous_token(scanned, at) {
                    d.span = prev.clone();
                    d.label = format!("expected {expected} after this");
                }
                if let Some(open) = unclosed_brace(src, scanned) {
                    let (line, _) = diagnostic::line_col(src, open);
                    d.notes
                        .push(format!("the `{{` on line {line} is never closed"));
                }
            }
            d
        }
    }
}

/// The innermost `{` left open at the end of the file.
fn unclosed_brace(src: &str, scanned: &Scanned) -> Option<usize> {
    let mut open = Vec::new();
    for (kind, r) in &scanned.tokens {
        match (kind, &src[r.clone()]) {
            (Tok::Punct, "{") => open.push(r.start),
            (Tok::Punct, "}") => {
                open.pop();
            }
            _ => {}
        }
    }
    open.pop()
}

fn previous_token(scanned: &Scanned, at: usize) -> Option<&Range<usize>> {
    let i = scanned.tokens.partition_point(|(_, r)| r.start < at);
    i.checked_sub(1).map(|i| &scanned.tokens[i].1)
}

/// How a message names the token starting at `at`: "`}`", "keyword `if`", "end of file"...
fn describe_token(src: &str, scanned: &Scanned, at: usize) -> (String, Range<usize>, Option<Tok>) {
    // An error can point inside trivia only at an unterminated construct; use the next token.
    let mut at = at;
    while !src.is_char_boundary(at) {
        at -= 1;
    }
    if at >= src.len() {
        return ("end of file".into(), src.len()..src.len(), None);
    }
    let i = scanned.tokens.partition_point(|(_, r)| r.end <= at);
    let (kind, range) = match scanned.tokens.get(i) {
        Some((kind, r)) if r.start <= at => (*kind, at..r.end),
        _ => {
            let (kind, end) = next_token(src, at);
            (kind, at..end)
        }
    };
    let text = &src[range.clone()];
    let shown: String = if text.chars().count() > 24 {
        text.chars().take(20).collect::<String>() + "..."
    } else {
        text.to_string()
    };
    let description = match kind {
        Tok::Ident if is_keyword(text) => format!("keyword `{shown}`"),
        Tok::Str => "a string".into(),
        Tok::Number => format!("number `{shown}`"),
        Tok::Other => {
            let c = text.chars().next().unwrap_or(' ');
            if c.is_control() || c.is_whitespace() {
                format!("character {c:?}")
            } else {
                format!("`{c}`")
            }
        }
        Tok::Trivia => "a comment".into(),
        _ => format!("`{shown}`"),
    };
    (description, range, Some(kind))
}
