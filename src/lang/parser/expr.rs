//! Expressions: atoms (numbers, strings, names, calls, constructors, parentheses), the pratt
//! operators (components, unary, binary), and the ternary `?:` on top.

use chumsky::input::MapExtra;
use chumsky::pratt::{infix, left, postfix, prefix};
use chumsky::prelude::*;

use super::recovery::paren_group;
use super::tokens::{Ex, component, kw, name_token, number, spanned, string_lit, sym, ws};
use crate::lang::ast::Spanned;
use crate::lang::ast::*;

/// The full expression grammar, one recursive parser shared by every statement and parameter.
pub(super) fn expression<'a>() -> impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone {
    recursive(|expr| {
        let op = |s: &'static str| sym(s, "~operator");
        operators(atom(expr.clone()))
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

/// What the operators apply to; `expr` is the recursive whole, for arguments and parentheses.
fn atom<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone {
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
    let name_or_call = name_token()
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

    choice((number, string, name_or_call, constructor))
        .map_with(|n, e| spanned(n, e.span()))
        .or(paren)
        .labelled("expression")
}

/// `.x` components, unary `-` `!`, and the binary operators by precedence, over `atom`.
fn operators<'a>(
    atom: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone {
    let op = |s: &'static str| sym(s, "~operator");
    let binary = |l: Expr, op: BinaryOp, r: Expr, e: &mut MapExtra<'a, '_, &'a str, Ex<'a>>| {
        spanned(
            ExprKind::Binary {
                op,
                lhs: Box::new(l),
                rhs: Box::new(r),
            },
            e.span(),
        )
    };
    atom.pratt((
        postfix(
            8,
            component().labelled("~operator"),
            |base: Expr, c: Option<Spanned<u8>>, e: &mut MapExtra<'a, '_, &'a str, Ex<'a>>| {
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
            |op: UnaryOp, operand: Expr, e: &mut MapExtra<'a, '_, &'a str, Ex<'a>>| {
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
    ))
}
