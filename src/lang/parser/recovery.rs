//! What the recovery paths skip over: single tokens, and balanced `( ... )` and `{ ... }`
//! groups, treating strings and comments as opaque.

use chumsky::prelude::*;

use super::tokens::{Ex, comment, string_lit, ws};

/// A token as the recovery skippers see it: a comment, a string, or one char outside `stops`.
pub(super) fn skip_token<'a>(stops: &'static str) -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    choice((comment(), string_lit().ignored(), none_of(stops).ignored()))
}

/// A balanced `( ... )` group containing none of `stops` outside strings and comments.
pub(super) fn paren_group<'a>(stops: &'static str) -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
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
pub(super) fn brace_group<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    recursive(|group| {
        just('{')
            .then(choice((group, skip_token("{}\""))).repeated())
            .then(just('}').ignored().or(end()))
            .ignored()
            .then_ignore(ws())
    })
}
