//! Pass 3b: chumsky's errors become [`Diagnostic`]s that say what was expected and what token
//! was found ("expected `;`, found `}`"), with notes for common mistakes.

use std::ops::Range;

use chumsky::error::{RichPattern, RichReason};

use super::is_keyword;
use super::scan::{Scanned, Tok, next_token};
use super::tokens::PErr;
use crate::lang::diagnostic::{self, Diagnostic};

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

pub(super) fn to_diagnostic(src: &str, scanned: &Scanned, err: PErr<'_>) -> Diagnostic {
    let at = err.span().start.min(src.len());
    match err.reason() {
        RichReason::Custom(c) => {
            let mut d = Diagnostic::new(err.span().into_range(), c.message.clone())
                .with_label(c.label.clone());
            d.notes = c.notes.clone();
            d
        }
        RichReason::ExpectedFound { expected, .. } => {
            expected_found(src, scanned, at, expected_words(expected))
        }
    }
}

/// The words for `expected` that a message lists, in [`EXPECTED_ORDER`].
fn expected_words(expected: &[RichPattern<'_, char>]) -> Vec<&'static str> {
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
    words
}

/// "expected X, found Y", placed where the writer will look, with notes for common mistakes.
fn expected_found(src: &str, scanned: &Scanned, at: usize, words: Vec<&'static str>) -> Diagnostic {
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
    let found_text = &src[found_span.clone()];
    d.notes
        .extend(hints(src, scanned, at, &words, found_text, found_kind));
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

/// Notes for mistakes that the expected-found message alone does not explain.
fn hints(
    src: &str,
    scanned: &Scanned,
    at: usize,
    words: &[&str],
    found_text: &str,
    found_kind: Option<Tok>,
) -> Vec<String> {
    let mut notes = Vec::new();
    const TYPES: &str =
        "the types are `float`, `vector`, `color`, `point`, `normal`, `surface` and `void`";
    let prev_text = previous_token(scanned, at).map_or("", |r| &src[r.clone()]);
    if found_kind == Some(Tok::Ident) {
        if is_keyword(found_text) && (words.contains(&"name") || words.contains(&"expression")) {
            notes.push(format!(
                "`{found_text}` is a keyword and cannot be used as a name"
            ));
        } else if words.first() == Some(&"type") || words.first() == Some(&"function") {
            notes.push(TYPES.into());
        } else if words.contains(&"`=`")
            && !is_keyword(prev_text)
            && prev_text.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        {
            notes.push(format!("`{prev_text}` is not a type: {TYPES}"));
        }
    }
    match found_text {
        "=" if !words.contains(&"`=`") => {
            notes.push("`=` assigns, and only as a statement; to compare, write `==`".into())
        }
        "&" | "|" => notes.push("the logical operators are `&&`, `||` and `!`".into()),
        t if found_kind == Some(Tok::Other)
            && !t.is_ascii()
            && t.chars().all(char::is_alphabetic) =>
        {
            notes.push("names are made of ASCII letters, digits and `_`".into())
        }
        _ => {}
    }
    if words == ["`(`"] && matches!(found_text, "=" | ";" | ",") {
        notes.push(
            "a file holds only functions: declare variables inside a function, and shader \
             parameters in the shader's parameter list"
                .into(),
        );
    }
    notes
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
