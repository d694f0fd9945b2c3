//! The file: functions with their parameter lists and bodies; a bad function is skipped
//! through its body.

use chumsky::prelude::*;

use super::expr::expression;
use super::recovery::{brace_group, paren_group, skip_token};
use super::stmt::statement;
use super::tokens::{Ex, kw, name_token, spanned, sym, type_name, ws};
use crate::lang::ast::*;

/// The whole grammar: a file of functions, from leading whitespace to the end of the text.
pub(super) fn file<'a>() -> impl Parser<'a, &'a str, File, Ex<'a>> {
    let expr = expression();
    let stmt = statement(expr.clone());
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
        function(expr, stmt)
            .recover_with(via_parser(skip_function))
            .repeated()
            .collect::<Vec<Option<Function>>>(),
    )
    .then_ignore(end())
    .map(|functions| File {
        functions: functions.into_iter().flatten().collect(),
    })
}

/// `type name(params) { body }`, as `Some` (the recovery gives `None`).
fn function<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
    stmt: impl Parser<'a, &'a str, Stmt, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, Option<Function>, Ex<'a>> + Clone {
    let body = sym("{", "`{`")
        .ignore_then(stmt.repeated().collect::<Vec<Stmt>>())
        .then_ignore(sym("}", "`}`"))
        .map_with(|stmts, e| spanned(Block { stmts }, e.span()));

    type_name()
        .then(name_token())
        .then(params(expr))
        .then(body)
        .map_with(|(((return_type, name), params), body), e| Function {
            return_type,
            name,
            params,
            body,
            span: e.span().into_range(),
        })
        .map(Some)
        .labelled("function")
}

/// `([output] type name [= default], ...)`, separated by `,` or `;`; a bad list is skipped and
/// gives no parameters.
fn params<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, Vec<Param>, Ex<'a>> + Clone {
    let param = kw("output", "~`output`")
        .or_not()
        .then(type_name())
        .then(name_token())
        .then(sym("=", "`=`").ignore_then(expr).or_not())
        .map_with(|(((output, ty), name), default), e| Param {
            ty,
            name,
            default,
            output: output.is_some(),
            span: e.span().into_range(),
        });
    let separator = choice((sym(",", "`,`"), sym(";", "`;`")));
    param
        .separated_by(separator)
        .allow_trailing()
        .collect::<Vec<_>>()
        .delimited_by(sym("(", "`(`"), sym(")", "`)`"))
        .recover_with(via_parser(paren_group("(){}\"").to(Vec::new())))
}
