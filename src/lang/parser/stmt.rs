//! Statements: blocks, `if`, `for`, `return`, declarations, assignments and expression
//! statements, with recovery that skips a bad statement to its `;` or its block's `}`.

use chumsky::prelude::*;

use super::recovery::{brace_group, paren_group, skip_token};
use super::tokens::{Ex, component, kw, name_token, spanned, sym, type_name, ws};
use crate::lang::ast::*;

/// One statement (recursively, the statements inside it); `expr` is the expression grammar.
pub(super) fn statement<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone + 'a,
) -> impl Parser<'a, &'a str, Stmt, Ex<'a>> + Clone {
    let semi = sym(";", "`;`");
    let assign = assignment(expr.clone());
    let decl = declaration(expr.clone());

    recursive(|stmt| {
        let block = sym("{", "`{`")
            .ignore_then(stmt.clone().repeated().collect::<Vec<Stmt>>())
            .then_ignore(sym("}", "`}`"))
            .map(|stmts| StmtKind::Block(Block { stmts }));
        let if_stmt = if_statement(expr.clone(), stmt.clone());
        let for_stmt = for_statement(expr.clone(), decl.clone(), assign.clone(), stmt);
        let return_stmt = kw("return", "`return`")
            .ignore_then(expr.clone().or_not())
            .then_ignore(semi.clone())
            .map(StmtKind::Return);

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
            skip_statement().map_with(|_, e| spanned(StmtKind::Error, e.span())),
        ))
        .boxed()
    })
}

/// `x = e`, `v.y += e`...; without the `;` (a `for` step has none).
fn assignment<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, StmtKind, Ex<'a>> + Clone {
    let lvalue = name_token()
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
    lvalue.then(assign_op).then(expr).map(
        |(((name, component, span), op), value)| match component {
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
        },
    )
}

/// `float a, b = e`; without the `;` (a `for` init has its own).
fn declaration<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, StmtKind, Ex<'a>> + Clone {
    type_name()
        .then(
            name_token()
                .then(sym("=", "`=`").ignore_then(expr).or_not())
                .separated_by(sym(",", "`,`"))
                .at_least(1)
                .collect(),
        )
        .map(|(ty, vars)| StmtKind::Decl { ty, vars })
}

/// `if (cond) stmt [else stmt]`; a bad condition becomes an Error node spanning its parentheses.
fn if_statement<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
    stmt: impl Parser<'a, &'a str, Stmt, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, StmtKind, Ex<'a>> + Clone {
    let cond = expr
        .delimited_by(sym("(", "`(`"), sym(")", "`)`"))
        .recover_with(via_parser(
            paren_group("(){};\"").map_with(|_, e| spanned(ExprKind::Error, e.span())),
        ));
    kw("if", "`if`")
        .ignore_then(cond)
        .then(stmt.clone())
        .then(kw("else", "~`else`").ignore_then(stmt).or_not())
        .map(
            |((cond, then_branch), else_branch): ((Expr, Stmt), Option<Stmt>)| StmtKind::If {
                cond,
                then_branch: Box::new(then_branch),
                else_branch: else_branch.map(Box::new),
            },
        )
}

/// `for (init; cond; step) stmt`; a bad header becomes an Error condition and no init or step.
fn for_statement<'a>(
    expr: impl Parser<'a, &'a str, Expr, Ex<'a>> + Clone,
    decl: impl Parser<'a, &'a str, StmtKind, Ex<'a>> + Clone,
    assign: impl Parser<'a, &'a str, StmtKind, Ex<'a>> + Clone,
    stmt: impl Parser<'a, &'a str, Stmt, Ex<'a>> + Clone,
) -> impl Parser<'a, &'a str, StmtKind, Ex<'a>> + Clone {
    let semi = sym(";", "`;`");
    let init = choice((decl, assign.clone()))
        .map_with(|n, e| spanned(n, e.span()))
        .map(Box::new);
    let step = assign.map_with(|n, e| spanned(n, e.span())).map(Box::new);
    type Header = (Option<Box<Stmt>>, Option<Expr>, Option<Box<Stmt>>);
    let header = init
        .or_not()
        .then_ignore(semi.clone())
        .then(expr.or_not())
        .then_ignore(semi)
        .then(step.or_not())
        .map(|((init, cond), step)| (init, cond, step))
        .delimited_by(sym("(", "`(`"), sym(")", "`)`"))
        .recover_with(via_parser(paren_group("(){}\"").map_with(
            |_, e| -> Header { (None, Some(spanned(ExprKind::Error, e.span())), None) },
        )));
    kw("for", "`for`").ignore_then(header).then(stmt).map(
        |((init, cond, step), body): (Header, Stmt)| StmtKind::For {
            init,
            cond,
            step,
            body: Box::new(body),
        },
    )
}

/// Skips a bad statement: to and including its `;`, or through a `{ ... }`, or up to (not
/// including) the `}` that closes the enclosing block. Always at least one char.
fn skip_statement<'a>() -> impl Parser<'a, &'a str, (), Ex<'a>> + Clone {
    let semi = sym(";", "`;`");
    choice((
        semi.clone().ignored(),
        brace_group(),
        skip_token(";{}\"")
            .then_ignore(ws())
            .repeated()
            .at_least(1)
            .then(choice((semi.ignored(), brace_group())).or_not())
            .ignored(),
    ))
}
