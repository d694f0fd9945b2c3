//! The grammar's lexical layer: tokens as chumsky primitives (following [`next_token`]'s
//! rules), whitespace and comments, punctuation, keywords, names, types, numbers, strings and
//! `.x` components, plus the error type every grammar parser shares.

use std::ops::Range;

use chumsky::prelude::*;

use super::is_keyword;
use super::scan::{Tok, next_token};
use crate::lang::ast::Spanned;
use crate::lang::ast::*;

/// The payload of errors the grammar raises itself (bad component, unterminated string...).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Custom {
    pub(super) message: String,
    pub(super) label: String,
    pub(super) notes: Vec<String>,
}

pub(super) type PErr<'a> = Rich<'a, char, SimpleSpan, Custom>;
pub(super) type Ex<'a> = extra::Err<PErr<'a>>;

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

pub(super) fn comment<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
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
pub(super) fn ws<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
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
pub(super) fn sym<'a>(
    s: &'static str,
    label: &'static str,
) -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    token(Tok::Punct, move |t| (t == s).then_some(()))
        .ignored()
        .labelled(label)
        .then_ignore(ws())
}

pub(super) fn kw<'a>(
    word: &'static str,
    label: &'static str,
) -> impl Parser<'a, &'a str, Span, Ex<'a>> + Clone {
    token(Tok::Ident, move |t| (t == word).then_some(()))
        .map(|(_, span)| span)
        .labelled(label)
        .then_ignore(ws())
}

/// A string literal's value. Its errors (unterminated, unknown escape) are the scanner's.
pub(super) fn string_lit<'a>() -> impl Parser<'a, &'a str, String, Ex<'a>> + Clone {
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

pub(super) fn name_token<'a>() -> impl Parser<'a, &'a str, Spanned<String>, Ex<'a>> + Clone {
    token(Tok::Ident, |t| (!is_keyword(t)).then(|| t.to_string()))
        .map(|(name, span)| Spanned::new(name, span))
        .labelled("name")
        .then_ignore(ws())
}

pub(super) fn type_name<'a>() -> impl Parser<'a, &'a str, Spanned<TypeName>, Ex<'a>> + Clone {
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

pub(super) fn number<'a>() -> impl Parser<'a, &'a str, ExprKind, Ex<'a>> + Clone {
    // The scanner's number rule is a subset of Rust's float syntax, so parsing cannot fail.
    token(Tok::Number, |t| {
        Some(ExprKind::Number(t.parse::<f64>().unwrap_or(f64::NAN)))
    })
    .map(|(n, _)| n)
    .then_ignore(ws())
}

/// `.x .y .z` / `.r .g .b`; anything else is reported and gives `None`.
pub(super) fn component<'a>() -> impl Parser<'a, &'a str, Option<Spanned<u8>>, Ex<'a>> + Clone {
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

pub(super) fn spanned<T>(node: T, span: SimpleSpan) -> Spanned<T> {
    Spanned::new(node, span.into_range())
}
