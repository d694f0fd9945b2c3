//! Parser tests: one per construct of LANGUAGE.md (checked as an S-expression dump of the
//! tree), exact spans, recovery, golden diagnostics in `tests/parse/bad/` (`BLESS=1` rewrites
//! the `.expected` files), the nesting limit, long inputs, odd bytes, and the shader corpus.

use std::fmt::Write as _;
use std::path::Path;

use shadecut::lang::ast::*;
use shadecut::lang::diagnostic::{self, Diagnostic};
use shadecut::lang::parser::{MAX_CHAIN, MAX_NESTING, parse};

// ---------------------------------------------------------------------------------------------
// A compact dump of the tree: `(op args...)` for nodes, `{ ... }` for blocks.

fn dump_file(f: &File) -> String {
    let mut out = String::new();
    for (i, func) in f.functions.iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        let params: Vec<String> = func.params.iter().map(dump_param).collect();
        write!(
            out,
            "{:?} {}({}) {}",
            func.return_type.node,
            func.name.node,
            params.join(", "),
            dump_block(&func.body.node)
        )
        .unwrap();
    }
    out
}

fn dump_param(p: &Param) -> String {
    let mut s = String::new();
    if p.output {
        s.push_str("output ");
    }
    write!(s, "{:?} {}", p.ty.node, p.name.node).unwrap();
    if let Some(d) = &p.default {
        write!(s, "={}", dump_expr(d)).unwrap();
    }
    s
}

fn dump_block(b: &Block) -> String {
    let stmts: Vec<String> = b.stmts.iter().map(dump_stmt).collect();
    format!("{{{}}}", stmts.join(" "))
}

fn opt_stmt(s: &Option<Box<Stmt>>) -> String {
    s.as_ref().map_or("_".into(), |s| dump_stmt(s))
}

fn dump_stmt(s: &Stmt) -> String {
    match &s.node {
        StmtKind::Decl { ty, vars } => {
            let vars: Vec<String> = vars
                .iter()
                .map(|(n, e)| match e {
                    Some(e) => format!("{}={}", n.node, dump_expr(e)),
                    None => n.node.clone(),
                })
                .collect();
            format!("(decl {:?} {})", ty.node, vars.join(" "))
        }
        StmtKind::Assign { target, op, value } => {
            let op = match op {
                AssignOp::Set => "=",
                AssignOp::Add => "+=",
                AssignOp::Sub => "-=",
                AssignOp::Mul => "*=",
                AssignOp::Div => "/=",
            };
            let target = match &target.component {
                Some(c) => format!("{}.{}", target.name.node, c.node),
                None => target.name.node.clone(),
            };
            format!("({op} {target} {})", dump_expr(value))
        }
        StmtKind::Expr(e) => format!("(expr {})", dump_expr(e)),
        StmtKind::Block(b) => dump_block(b),
        StmtKind::If {
            cond,
            then_branch,
            else_branch,
        } => match else_branch {
            Some(e) => format!(
                "(if {} {} {})",
                dump_expr(cond),
                dump_stmt(then_branch),
                dump_stmt(e)
            ),
            None => format!("(if {} {})", dump_expr(cond), dump_stmt(then_branch)),
        },
        StmtKind::For {
            init,
            cond,
            step,
            body,
        } => format!(
            "(for {} {} {} {})",
            opt_stmt(init),
            cond.as_ref().map_or("_".into(), dump_expr),
            opt_stmt(step),
            dump_stmt(body)
        ),
        StmtKind::Return(Some(e)) => format!("(return {})", dump_expr(e)),
        StmtKind::Return(None) => "(return)".into(),
        StmtKind::Empty => ";".into(),
        StmtKind::Error => "<error>".into(),
    }
}

fn dump_expr(e: &Expr) -> String {
    match &e.node {
        ExprKind::Number(v) => format!("{v:?}"),
        ExprKind::String(s) => format!("{s:?}"),
        ExprKind::Name(n) => n.clone(),
        ExprKind::Call { callee, args } => {
            let args: Vec<String> = args.iter().map(dump_expr).collect();
            if args.is_empty() {
                format!("({})", callee.node)
            } else {
                format!("({} {})", callee.node, args.join(" "))
            }
        }
        ExprKind::Component { base, index } => format!("(. {} {})", dump_expr(base), index.node),
        ExprKind::Unary { op, operand } => {
            format!(
                "({} {})",
                if *op == UnaryOp::Neg { "-" } else { "!" },
                dump_expr(operand)
            )
        }
        ExprKind::Binary { op, lhs, rhs } => {
            format!("({} {} {})", op.symbol(), dump_expr(lhs), dump_expr(rhs))
        }
        ExprKind::Ternary {
            cond,
            then_value,
            else_value,
        } => {
            format!(
                "(? {} {} {})",
                dump_expr(cond),
                dump_expr(then_value),
                dump_expr(else_value)
            )
        }
        ExprKind::Error => "<error>".into(),
    }
}

fn render_all(file: &str, src: &str, ds: &[Diagnostic]) -> String {
    ds.iter()
        .map(|d| diagnostic::render(file, src, d, false))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Parses a whole file that must have no diagnostic and compares its dump.
fn check_file(src: &str, expected: &str) {
    let (f, ds) = parse(src);
    assert!(
        ds.is_empty(),
        "unexpected diagnostics:\n{}",
        render_all("t.sl", src, &ds)
    );
    assert_eq!(dump_file(&f), expected, "source: {src}");
}

/// Parses statements inside `void t() { ... }` and compares the dump of the body's statements.
fn check(stmts: &str, expected: &str) {
    let src = format!("void t() {{ {stmts} }}");
    let (f, ds) = parse(&src);
    assert!(
        ds.is_empty(),
        "unexpected diagnostics:\n{}",
        render_all("t.sl", &src, &ds)
    );
    let body: Vec<String> = f.functions[0]
        .body
        .node
        .stmts
        .iter()
        .map(dump_stmt)
        .collect();
    assert_eq!(body.join(" "), expected, "source: {stmts}");
}

/// Parses `x = <e>;` and compares the dump of the expression.
fn check_expr(e: &str, expected: &str) {
    check(&format!("x = {e};"), &format!("(= x {expected})"));
}

/// The diagnostics' headlines, one per line.
fn errors(src: &str) -> String {
    let (_, ds) = parse(src);
    ds.iter()
        .map(|d| diagnostic::headline("t.sl", src, d))
        .collect::<Vec<_>>()
        .join("\n")
}

// ---------------------------------------------------------------------------------------------
// Files, functions, parameters, types.

#[test]
fn file_of_functions_last_is_shader() {
    check_file(
        "float h(float a) { return a; }\ncolor s() { return color(h(1)); }",
        "Float h(Float a) {(return a)}\nColor s() {(return (color (h 1.0)))}",
    );
}

#[test]
fn empty_file_has_no_functions() {
    check_file("", "");
    check_file("  // only a comment\n /* and another */ ", "");
}

#[test]
fn every_type_name() {
    check_file(
        "void f(float a; vector b; color c; point d; normal e; surface g) {}",
        "Void f(Float a, Vector b, Color c, Point d, Normal e, Surface g) {}",
    );
    check_file("surface s() {}", "Surface s() {}");
}

#[test]
fn parameters_separated_by_commas_or_semicolons() {
    check_file(
        "color f(float Ks = .5, color Kd = color(1); float r = 0.1;) {}",
        "Color f(Float Ks=0.5, Color Kd=(color 1.0), Float r=0.1) {}",
    );
    check_file(
        "color f(float a; float b, float c) {}",
        "Color f(Float a, Float b, Float c) {}",
    );
}

#[test]
fn output_parameter() {
    check_file(
        "void h(output color c; float k) { c = k; }",
        "Void h(output Color c, Float k) {(= c k)}",
    );
}

#[test]
fn comments_are_whitespace() {
    check_file(
        "// line\ncolor /* inline */ f(/**/) { // to end\n return /* a */ 1 /* b */ ; } /* trailing */",
        "Color f() {(return 1.0)}",
    );
    check("x = 1 // not a division\n / 2;", "(= x (/ 1.0 2.0))");
}

// ---------------------------------------------------------------------------------------------
// Statements.

#[test]
fn declarations() {
    check("float a = 1;", "(decl Float a=1.0)");
    check("color c;", "(decl Color c)");
    check("float a = 1, b, c = a;", "(decl Float a=1.0 b c=a)");
    check(
        "vector v = vector(1, 2, 3);",
        "(decl Vector v=(vector 1.0 2.0 3.0))",
    );
}

#[test]
fn assignments() {
    check("x = 1;", "(= x 1.0)");
    check(
        "x += 1; x -= 2; x *= 3; x /= 4;",
        "(+= x 1.0) (-= x 2.0) (*= x 3.0) (/= x 4.0)",
    );
}

#[test]
fn component_assignment() {
    check(
        "v.x = 1; v.y = 2; v.z = 3;",
        "(= v.0 1.0) (= v.1 2.0) (= v.2 3.0)",
    );
    check(
        "c.r += 1; c.g -= 2; c.b *= 3;",
        "(+= c.0 1.0) (-= c.1 2.0) (*= c.2 3.0)",
    );
}

#[test]
fn expression_statements() {
    check("f(a, b);", "(expr (f a b))");
    check("g();", "(expr (g))");
}

#[test]
fn blocks() {
    check("{ x = 1; { y = 2; } }", "{(= x 1.0) {(= y 2.0)}}");
    check("{}", "{}");
}

#[test]
fn if_and_else() {
    check("if (a) x = 1;", "(if a (= x 1.0))");
    check(
        "if (a < b) { x = 1; } else x = 2;",
        "(if (< a b) {(= x 1.0)} (= x 2.0))",
    );
    check(
        "if (a) x = 1; else if (b) x = 2; else x = 3;",
        "(if a (= x 1.0) (if b (= x 2.0) (= x 3.0)))",
    );
}

#[test]
fn dangling_else_binds_to_nearest_if() {
    check(
        "if (a) if (b) x = 1; else x = 2;",
        "(if a (if b (= x 1.0) (= x 2.0)))",
    );
}

#[test]
fn for_loops() {
    check(
        "for (float i = 0; i < 4; i += 1) x += i;",
        "(for (decl Float i=0.0) (< i 4.0) (+= i 1.0) (+= x i))",
    );
    check(
        "for (i = 3; i >= 0; i -= 1) { }",
        "(for (= i 3.0) (>= i 0.0) (-= i 1.0) {})",
    );
    check("for (;;) ;", "(for _ _ _ ;)");
    check("for (; i <= 2;) x = 1;", "(for _ (<= i 2.0) _ (= x 1.0))");
}

#[test]
fn returns() {
    check("return;", "(return)");
    check("return x * 2;", "(return (* x 2.0))");
}

#[test]
fn empty_statement() {
    check(";;", "; ;");
}

// ---------------------------------------------------------------------------------------------
// Expressions.

#[test]
fn number_literals() {
    check_expr("1", "1.0");
    check_expr("0.5", "0.5");
    check_expr(".5", "0.5");
    check_expr("1e-3", "0.001");
    check_expr("1.e5", "100000.0");
    check_expr("2E+3", "2000.0");
    check_expr("2.", "2.0");
    check_expr("0.1", "0.1"); // stored as f64 parsed from the text, not via f32
    check_expr("1e400", "inf");
}

#[test]
fn string_literals() {
    check(
        "x = texture(\"wood.png\", S, T);",
        "(= x (texture \"wood.png\" S T))",
    );
    check_expr(r#""a\"b\\c""#, r#""a\"b\\c""#);
    check_expr(r#""tab\there\n""#, r#""tab\there\n""#);
    check_expr(r#""// not a comment /*""#, r#""// not a comment /*""#);
}

#[test]
fn names_and_calls() {
    check_expr("PI", "PI");
    check_expr("_a1", "_a1");
    check_expr("max(dot(N, L), 0)", "(max (dot N L) 0.0)");
    check_expr("f()", "(f)");
}

#[test]
fn constructors() {
    check_expr("color(0.5)", "(color 0.5)");
    check_expr("color(1, 2, 3)", "(color 1.0 2.0 3.0)");
    check_expr(
        "vector(x) + point(1) + normal(N) + float(2)",
        "(+ (+ (+ (vector x) (point 1.0)) (normal N)) (float 2.0))",
    );
}

#[test]
fn components() {
    check_expr("v.x + v.y + v.z", "(+ (+ (. v 0) (. v 1)) (. v 2))");
    check_expr("c.r * c.g * c.b", "(* (* (. c 0) (. c 1)) (. c 2))");
    check_expr("f(a).x", "(. (f a) 0)");
    check_expr("(a + b).y", "(. (+ a b) 1)");
    check_expr("-v.x", "(- (. v 0))");
}

#[test]
fn unary_operators() {
    check_expr("-x", "(- x)");
    check_expr("- -x", "(- (- x))");
    check_expr("!a", "(! a)");
    check_expr("-a * b", "(* (- a) b)");
    check_expr("a - -b", "(- a (- b))");
}

#[test]
fn multiplicative_binds_tighter_than_additive() {
    check_expr("a + b * c", "(+ a (* b c))");
    check_expr("a / b - c", "(- (/ a b) c)");
}

#[test]
fn binary_operators_are_left_associative() {
    check_expr("a - b - c", "(- (- a b) c)");
    check_expr("a / b / c", "(/ (/ a b) c)");
    check_expr("a < b < c", "(< (< a b) c)");
    check_expr("a && b && c", "(&& (&& a b) c)");
    check_expr("a || b || c", "(|| (|| a b) c)");
}

#[test]
fn comparisons() {
    check_expr("a < b", "(< a b)");
    check_expr("a <= b", "(<= a b)");
    check_expr("a > b", "(> a b)");
    check_expr("a >= b", "(>= a b)");
    check_expr("a == b", "(== a b)");
    check_expr("a != b", "(!= a b)");
    check_expr("a + 1 < b * 2", "(< (+ a 1.0) (* b 2.0))");
}

#[test]
fn logical_operators_precedence() {
    check_expr("a < b && c || d", "(|| (&& (< a b) c) d)");
    check_expr("a || b && c", "(|| a (&& b c))");
    check_expr("!a && b", "(&& (! a) b)");
}

#[test]
fn ternary_is_lowest_and_right_associative() {
    check_expr("c ? a : b", "(? c a b)");
    check_expr("a || b ? x + 1 : y", "(? (|| a b) (+ x 1.0) y)");
    check_expr("a ? b : c ? d : e", "(? a b (? c d e))");
    check_expr("a ? b ? c : d : e", "(? a (? b c d) e)");
}

#[test]
fn parentheses_override_precedence() {
    check_expr("(a + b) * c", "(* (+ a b) c)");
    check_expr("((a))", "a");
}

#[test]
fn keywords_are_not_identifiers_but_prefixes_are() {
    check(
        "float iffy = 1; float format = 2; float returned = 3;",
        "(decl Float iffy=1.0) (decl Float format=2.0) (decl Float returned=3.0)",
    );
    assert!(errors("void t() { float if = 1; }").contains("expected name, found keyword `if`"));
}

// ---------------------------------------------------------------------------------------------
// Spans.

/// Every node's text, as `kind: text` lines.
fn span_texts(src: &str) -> Vec<String> {
    fn expr(src: &str, e: &Expr, out: &mut Vec<String>) {
        out.push(format!("expr: {}", &src[e.span.clone()]));
        match &e.node {
            ExprKind::Call { callee, args } => {
                out.push(format!("callee: {}", &src[callee.span.clone()]));
                args.iter().for_each(|a| expr(src, a, out));
            }
            ExprKind::Component { base, index } => {
                expr(src, base, out);
                out.push(format!("index: {}", &src[index.span.clone()]));
            }
            ExprKind::Unary { operand, .. } => expr(src, operand, out),
            ExprKind::Binary { lhs, rhs, .. } => {
                expr(src, lhs, out);
                expr(src, rhs, out);
            }
            ExprKind::Ternary {
                cond,
                then_value,
                else_value,
            } => {
                expr(src, cond, out);
                expr(src, then_value, out);
                expr(src, else_value, out);
            }
            _ => {}
        }
    }
    fn stmt(src: &str, s: &Stmt, out: &mut Vec<String>) {
        out.push(format!("stmt: {}", &src[s.span.clone()]));
        match &s.node {
            StmtKind::Decl { ty, vars } => {
                out.push(format!("type: {}", &src[ty.span.clone()]));
                for (n, e) in vars {
                    out.push(format!("name: {}", &src[n.span.clone()]));
                    e.iter().for_each(|e| expr(src, e, out));
                }
            }
            StmtKind::Assign { target, value, .. } => {
                out.push(format!("lvalue: {}", &src[target.span.clone()]));
                out.push(format!("name: {}", &src[target.name.span.clone()]));
                target
                    .component
                    .iter()
                    .for_each(|c| out.push(format!("index: {}", &src[c.span.clone()])));
                expr(src, value, out);
            }
            StmtKind::Expr(e) => expr(src, e, out),
            StmtKind::Block(b) => b.stmts.iter().for_each(|s| stmt(src, s, out)),
            StmtKind::If {
                cond,
                then_branch,
                else_branch,
            } => {
                expr(src, cond, out);
                stmt(src, then_branch, out);
                else_branch.iter().for_each(|s| stmt(src, s, out));
            }
            StmtKind::For {
                init,
                cond,
                step,
                body,
            } => {
                init.iter().for_each(|s| stmt(src, s, out));
                cond.iter().for_each(|e| expr(src, e, out));
                step.iter().for_each(|s| stmt(src, s, out));
                stmt(src, body, out);
            }
            StmtKind::Return(e) => e.iter().for_each(|e| expr(src, e, out)),
            _ => {}
        }
    }
    let (f, ds) = parse(src);
    let mut out = Vec::new();
    for d in &ds {
        out.push(format!("error: {}", &src[d.span.clone()]));
    }
    for func in &f.functions {
        out.push(format!("function: {}", &src[func.span.clone()]));
        out.push(format!("type: {}", &src[func.return_type.span.clone()]));
        out.push(format!("name: {}", &src[func.name.span.clone()]));
        for p in &func.params {
            out.push(format!("param: {}", &src[p.span.clone()]));
            out.push(format!("type: {}", &src[p.ty.span.clone()]));
            out.push(format!("name: {}", &src[p.name.span.clone()]));
            p.default.iter().for_each(|e| expr(src, e, &mut out));
        }
        out.push(format!("body: {}", &src[func.body.span.clone()]));
        func.body
            .node
            .stmts
            .iter()
            .for_each(|s| stmt(src, s, &mut out));
    }
    out
}

#[test]
fn spans_cover_exactly_the_node_text() {
    let src = "  color  f ( output float a = 1 /* c */ ; color b )  // x\n{\n  v.x  +=  a * ( b - 1 ) ;  /* c */\n  if ( a ) { return ; }  \n  float q = c ? -d : e.y , r ;\n}  \n";
    let expected = [
        "function: color  f ( output float a = 1 /* c */ ; color b )  // x\n{\n  v.x  +=  a * ( b - 1 ) ;  /* c */\n  if ( a ) { return ; }  \n  float q = c ? -d : e.y , r ;\n}",
        "type: color",
        "name: f",
        "param: output float a = 1",
        "type: float",
        "name: a",
        "expr: 1",
        "param: color b",
        "type: color",
        "name: b",
        "body: {\n  v.x  +=  a * ( b - 1 ) ;  /* c */\n  if ( a ) { return ; }  \n  float q = c ? -d : e.y , r ;\n}",
        "stmt: v.x  +=  a * ( b - 1 ) ;",
        "lvalue: v.x",
        "name: v",
        "index: x",
        "expr: a * ( b - 1 )",
        "expr: a",
        "expr: b - 1",
        "expr: b",
        "expr: 1",
        "stmt: if ( a ) { return ; }",
        "expr: a",
        "stmt: { return ; }",
        "stmt: return ;",
        "stmt: float q = c ? -d : e.y , r ;",
        "type: float",
        "name: q",
        "expr: c ? -d : e.y",
        "expr: c",
        "expr: -d",
        "expr: d",
        "expr: e.y",
        "expr: e",
        "index: y",
        "name: r",
    ];
    assert_eq!(span_texts(src), expected);
}

#[test]
fn spans_of_for_and_calls() {
    let got = span_texts("void t() { for (float i = 0; i < 2; i += 1) f(i, \"s\"); }");
    let expected = [
        "function: void t() { for (float i = 0; i < 2; i += 1) f(i, \"s\"); }",
        "type: void",
        "name: t",
        "body: { for (float i = 0; i < 2; i += 1) f(i, \"s\"); }",
        "stmt: for (float i = 0; i < 2; i += 1) f(i, \"s\");",
        "stmt: float i = 0",
        "type: float",
        "name: i",
        "expr: 0",
        "expr: i < 2",
        "expr: i",
        "expr: 2",
        "stmt: i += 1",
        "lvalue: i",
        "name: i",
        "expr: 1",
        "stmt: f(i, \"s\");",
        "expr: f(i, \"s\")",
        "callee: f",
        "expr: i",
        "expr: \"s\"",
    ];
    assert_eq!(got, expected);
}

// ---------------------------------------------------------------------------------------------
// Recovery.

#[test]
fn several_errors_are_all_reported_and_good_functions_survive() {
    let src = "\
float good1(float a) { return a; }
color bad1() { x = 1 + ; y = 2; }
float good2() { return (1 + $); }
color bad2( { }
color bad3() { v.w = 1; z = f(,); return 0 }
color shader() { return color(good1(1)); }
";
    let (f, ds) = parse(src);
    let heads = errors(src);
    assert_eq!(
        heads,
        "\
t.sl:2:24: error: expected expression, found `;`
t.sl:3:29: error: expected expression, found `$`
t.sl:4:13: error: expected type or `)`, found `{`
t.sl:5:17: error: unknown component `.w`
t.sl:5:31: error: expected expression or `)`, found `,`
t.sl:5:44: error: expected `;`, found `}`",
        "{}",
        render_all("t.sl", src, &ds)
    );
    let names: Vec<&str> = f.functions.iter().map(|f| f.name.node.as_str()).collect();
    assert_eq!(names, ["good1", "bad1", "good2", "bad3", "shader"]);
    // The statements around an error are kept; the bad ones become Error nodes.
    assert_eq!(dump_block(&f.functions[1].body.node), "{<error> (= y 2.0)}");
    assert_eq!(dump_block(&f.functions[2].body.node), "{(return <error>)}");
    assert_eq!(
        dump_block(&f.functions[3].body.node),
        "{<error> (= z <error>) <error>}"
    );
    assert_eq!(
        dump_file(&File {
            functions: vec![f.functions[4].clone()]
        }),
        "Color shader() {(return (color (good1 1.0)))}"
    );
}

#[test]
fn bad_condition_keeps_the_if_statement() {
    let src = "void t() { if (a $ b) { x = 1; } else y = 2; }";
    let (f, ds) = parse(src);
    assert_eq!(ds.len(), 1);
    assert_eq!(
        dump_block(&f.functions[0].body.node),
        "{(if <error> {(= x 1.0)} (= y 2.0))}"
    );
}

#[test]
fn bad_for_header_keeps_the_body() {
    let src = "void t() { for (i = 0, i < 3, i += 1) { x = $; } }";
    let (f, ds) = parse(src);
    assert_eq!(ds.len(), 2, "{}", render_all("t.sl", src, &ds));
    assert_eq!(
        dump_block(&f.functions[0].body.node),
        "{(for _ <error> _ {<error>})}"
    );
}

#[test]
fn missing_body_does_not_swallow_the_next_function() {
    let src = "color f();\ncolor g() { return 1; }";
    let (f, ds) = parse(src);
    assert_eq!(errors(src), "t.sl:1:10: error: expected `{`, found `;`");
    assert_eq!(ds.len(), 1);
    assert_eq!(dump_file(&f), "Color g() {(return 1.0)}");
}

// ---------------------------------------------------------------------------------------------
// Golden diagnostics: tests/parse/bad/NAME.sl -> NAME.expected.

#[test]
fn golden_diagnostics() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/parse/bad");
    let bless = std::env::var("BLESS").is_ok_and(|v| v == "1");
    let mut sources: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "sl"))
        .collect();
    sources.sort();
    assert!(
        sources.len() >= 15,
        "only {} bad shaders in {}",
        sources.len(),
        dir.display()
    );
    let mut failures = Vec::new();
    for path in &sources {
        let name = path.file_name().unwrap().to_str().unwrap();
        let src = std::fs::read_to_string(path).unwrap();
        let (_, ds) = parse(&src);
        let got = render_all(name, &src, &ds) + "\n";
        let expected_path = path.with_extension("expected");
        if ds.is_empty() {
            failures.push(format!("{name}: no diagnostic for a bad shader"));
        }
        if bless {
            std::fs::write(&expected_path, &got).unwrap();
            continue;
        }
        let Ok(expected) = std::fs::read_to_string(&expected_path) else {
            failures.push(format!("{name}: no {} (BLESS=1 writes it)", expected_path.display()));
            continue;
        };
        if got != expected {
            failures.push(format!("{name}: diagnostics differ (BLESS=1 rewrites)\n--- expected\n{expected}--- got\n{got}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// Limits: deep nesting, long inputs, odd characters. Never a crash, panic or hang.

/// Runs `f` on a thread with `stack` bytes of stack (cargo's test threads have 2 MiB).
fn on_stack<T: Send + 'static>(stack: usize, f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(stack)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap()
}

fn nested_parens(n: usize) -> String {
    format!("void t() {{ x = {}1{}; }}", "(".repeat(n), ")".repeat(n))
}

fn nested_ifs(n: usize, braces: bool) -> String {
    let (open, close) = if braces { ("{ ", " }") } else { ("", "") };
    format!(
        "void t() {{ {} x = 1; {} }}",
        format!("if (a) {open}").repeat(n),
        close.repeat(n)
    )
}

fn assert_too_deep(src: &str, at: &str) {
    let (f, ds) = parse(src);
    assert_eq!(
        ds.len(),
        1,
        "{}",
        render_all("t.sl", src, &ds[..ds.len().min(3)])
    );
    let head = diagnostic::headline("t.sl", src, &ds[0]);
    assert_eq!(
        head,
        format!("t.sl:1:{at}: error: nesting too deep: more than {MAX_NESTING} levels")
    );
    assert!(f.functions.is_empty());
}

#[test]
fn too_deep_parentheses_4000() {
    let src = nested_parens(4000);
    // The 256th `(` is inside the function's `{` and is the 257th level.
    let col = "void t() { x = ".len() + MAX_NESTING;
    on_stack(2 << 20, move || assert_too_deep(&src, &col.to_string()));
}

#[test]
fn too_deep_ifs_20000_without_and_with_braces() {
    on_stack(2 << 20, || {
        let src = nested_ifs(20000, false);
        // `{` is level 1 and the 255th `if` level 256: its `(` is one too many.
        let col = "void t() { ".len() + "if (a) ".len() * (MAX_NESTING - 2) + "if (".len();
        assert_too_deep(&src, &col.to_string());
        let src = nested_ifs(20000, true);
        // Each `if (a) {` is two levels: after 127 of them the 128th `if` is level 256.
        let col = "void t() { ".len() + "if (a) { ".len() * 127 + "if (".len();
        assert_too_deep(&src, &col.to_string());
    });
}

#[test]
fn too_deep_other_chains() {
    on_stack(2 << 20, || {
        for src in [
            format!("void t() {{ x = {}1; }}", "-".repeat(20000)),
            format!("void t() {{ x = {}1; }}", "!".repeat(20000)),
            format!("void t() {{ x = {}1; }}", "a ? b : ".repeat(20000)),
            format!(
                "void t() {{ if (a) x = 1; {} }}",
                "else if (a) x = 1; ".repeat(20000)
            ),
            format!("void t() {{ {} }}", "for (;;) ".repeat(20000) + ";"),
            format!("void t() {{ x = {}; }}", "f(".repeat(20000)),
            "{".repeat(20000),
            format!("color f({}", "(".repeat(20000)),
        ] {
            let (_, ds) = parse(&src);
            assert_eq!(ds.len(), 1, "{}", &src[..40]);
            assert!(
                ds[0].message.starts_with("nesting too deep"),
                "{}",
                ds[0].message
            );
        }
    });
}

/// A flat chain of binary operators or components is not nesting: MAX_CHAIN links parse (on
/// the compiler's stack, as `compile` runs the parser; the left-deep tree is dropped there too),
/// one more is "expression too long", located at the extra operator. A flat sum of 257 terms
/// used to be "nesting too deep".
#[test]
fn flat_chains_up_to_max_chain_parse_and_one_more_is_refused() {
    for (link, op) in [(" + 1", "+"), (" * 1", "*"), (" && a", "&&"), (" < 1", "<"), (".x", ".")] {
        let at_limit = format!("void t() {{ x = v{}; }}", link.repeat(MAX_CHAIN));
        let (functions, count) = shadecut::stack::with_big_stack(move || {
            let (f, ds) = parse(&at_limit);
            (f.functions.len(), ds.len())
        });
        assert_eq!((functions, count), (1, 0), "{MAX_CHAIN} links of `{link}`");
        let over = format!("void t() {{ x = v{}; }}", link.repeat(MAX_CHAIN + 1));
        let (_, ds) = parse(&over);
        assert_eq!(ds.len(), 1, "{} links of `{link}`", MAX_CHAIN + 1);
        assert!(ds[0].message.starts_with(&format!("expression too long: more than {MAX_CHAIN} operators")), "{}", ds[0].message);
        // The message says what counts: a component is no operator.
        assert_eq!(ds[0].message, format!("expression too long: more than {MAX_CHAIN} operators and components in a row"));
        let what = if op == "." { "component" } else { "operator" };
        assert_eq!(ds[0].label, format!("{what} `{op}` number {}", MAX_CHAIN + 1));
        let at = "void t() { x = v".len() + link.len() * MAX_CHAIN + link.find(op).unwrap();
        assert_eq!(ds[0].span.start, at, "the extra `{op}`");
    }
    // ... and the README gives the limit as what is counted (it said "binary operators", and
    // `.x` components count as well: each is a level of the tree, as `+ b` is).
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap().split_whitespace().collect::<Vec<_>>().join(" ");
    let documented = format!("{} binary operators and `.` components in a row in one expression", MAX_CHAIN.to_string().as_bytes().rchunks(3).rev().map(|c| std::str::from_utf8(c).unwrap()).collect::<Vec<_>>().join(","));
    assert!(readme.contains(&documented), "README.md lacks `{documented}`");
    // The count is per expression: a `;` or `,` starts a new chain, and prefix operators and
    // brackets still count as nesting.
    let two = format!("void t() {{ x = v{0}; y = v{0}; z = f(v{0}, v{0}); }}", " + 1".repeat(MAX_CHAIN));
    let ds = shadecut::stack::with_big_stack(move || parse(&two).1);
    assert!(ds.is_empty(), "{}", ds[0].message);
    let (_, ds) = parse(&format!("void t() {{ x = 1 - {}1; }}", "-".repeat(MAX_NESTING)));
    assert!(ds[0].message.starts_with("nesting too deep"), "{}", ds[0].message);
}

/// Nesting up to the limit of every kind parses (the AST shape is checked at the leaf) on a
/// 2 MiB thread stack; the main thread's 8 MiB is then safe too.
#[test]
fn depth_limit_is_accepted_on_a_2mib_stack() {
    on_stack(2 << 20, || {
        let n = MAX_NESTING;
        let cases = [
            nested_parens(n - 1),
            nested_ifs(n - 2, false),
            nested_ifs((n - 2) / 2, true),
            format!("void t() {{ x = {}1; }}", "-".repeat(n - 1)),
            format!(
                "void t() {{ x = {}1{}; }}",
                "(-".repeat((n - 1) / 2),
                ")".repeat((n - 1) / 2)
            ),
            format!("void t() {{ x = 1{}; }}", " ? 1 : 1".repeat(n - 1)),
            format!("void t() {{ x = 1{}; }}", " + 1".repeat(n - 1)),
            format!(
                "void t() {{ x = {}1{}; }}",
                "f(".repeat(n - 1),
                ")".repeat(n - 1)
            ),
            format!(
                "void t() {{ if (a) x = 1; {} }}",
                "else if (a) x = 1; ".repeat(n - 3)
            ),
            format!("void t() {{ {}}}", "{".repeat(n - 1) + &"}".repeat(n - 1)),
        ];
        for src in cases {
            let (f, ds) = parse(&src);
            assert!(ds.is_empty(), "{}: {}", &src[..40], ds[0].message);
            assert_eq!(f.functions.len(), 1);
        }
        // One more level is rejected.
        let (_, ds) = parse(&nested_parens(n));
        assert_eq!(ds.len(), 1);
    });
}

/// The grammar is recursive; chumsky's `stacker` feature (on by default) moves deep recursion
/// onto heap-allocated stack segments. Measured at depth 256 in a debug build (opt-level 0):
/// at most ~130 KiB of thread stack with stacker, but up to ~11 MiB without it (~1 MiB at the
/// test profile's opt-level 1). This test fails (the process aborts with a stack overflow) if
/// stacker were ever turned off.
#[test]
fn depth_limit_needs_little_stack() {
    on_stack(512 << 10, || {
        let (_, ds) = parse(&nested_ifs(MAX_NESTING - 2, false));
        assert!(ds.is_empty());
        let (_, ds) = parse(&format!(
            "void t() {{ {}}}",
            "{".repeat(MAX_NESTING - 1) + &"}".repeat(MAX_NESTING - 1)
        ));
        assert!(ds.is_empty());
    });
}

/// At the limit, errors deep inside (recovery runs at every level) are still fine.
#[test]
fn depth_limit_with_errors_on_a_2mib_stack() {
    on_stack(2 << 20, || {
        let n = MAX_NESTING - 1;
        for src in [
            format!("void t() {{ x = {}1 ${}; }}", "(".repeat(n), ")".repeat(n)),
            format!("void t() {{ x = {}1;", "(".repeat(n)),
            format!(
                "void t() {{ {} x = ; {} }}",
                "if (a) { ".repeat(n / 2),
                "}".repeat(n / 2)
            ),
            format!("void t() {{ {} x = 1", "if (a) { ".repeat(n / 2)),
        ] {
            let (_, ds) = parse(&src);
            assert!(!ds.is_empty());
            assert!(
                ds.iter().all(|d| !d.message.starts_with("nesting")),
                "{}",
                ds[0].message
            );
        }
    });
}

// How fast these parse is measured by `cargo bench --bench parse`; the tests check what the
// parse gives, which a wall-clock limit on a shared machine could not.

#[test]
fn one_megabyte_function_parses_in_seconds() {
    let line = "    x = x + 1;\n";
    let src = format!("void t() {{\n{}}}\n", line.repeat((1 << 20) / line.len()));
    let (f, ds) = parse(&src);
    assert!(ds.is_empty());
    assert_eq!(f.functions[0].body.node.stmts.len(), (1 << 20) / line.len());
}

#[test]
fn one_megabyte_of_statements_outside_functions() {
    let src = "x = x + 1;\n".repeat((1 << 20) / 11);
    let (f, ds) = parse(&src);
    assert!(f.functions.is_empty());
    assert!(!ds.is_empty());
}

#[test]
fn one_megabyte_of_errors() {
    let src = format!("void t() {{\n{}}}\n", "    x = $;\n".repeat((1 << 20) / 11));
    let (_, ds) = parse(&src);
    assert_eq!(ds.len(), (1 << 20) / 11);
}

#[test]
fn long_comment_string_and_name() {
    for src in [
        format!("void t() {{ /*{}*/ }}", "x".repeat(1 << 20)),
        format!("void t() {{ x = \"{}\"; }}", "x".repeat(1 << 20)),
        format!("void t() {{ {} = 1; }}", "x".repeat(1 << 20)),
        format!("void t() {{ x = {}; }}", "9".repeat(1 << 20)),
    ] {
        let (_, ds) = parse(&src);
        assert!(ds.is_empty());
    }
}

#[test]
fn arbitrary_characters_never_panic() {
    let samples = [
        "void t() { x = é; }",
        "color café() {}",
        "void t() { x = 1 + \u{0}; }",
        "\u{feff}color f() {}",
        "void t() { x = \"ünïcødé\"; y = 🎨; }",
        "🎨🎨🎨",
        "void t() { x = 1; } \u{200b}",
        "void t() { v.é = 1; x = v.🎨; }",
        "/* é",
        "\"é",
        "void t() { x = \"\\é\"; }",
        "void t(",
        "void",
        "(",
        ")",
        "}",
        "\\",
        "void t() { x = 1.e; y = 1e+; z = .; }",
    ];
    for src in samples {
        let (_, ds) = parse(src);
        for d in &ds {
            assert!(
                src.is_char_boundary(d.span.start) && src.is_char_boundary(d.span.end),
                "{src:?}: {d:?}"
            );
            assert!(d.span.start <= d.span.end && d.span.end <= src.len());
            let _ = diagnostic::render("t.sl", src, d, false);
        }
    }
    // Every prefix and every single-character corruption of a real shader.
    let base = "color f(float a = .5; color c = color(1)) { if (a < 1 && !b) { c.r += -a * f(c, \"t\"); } else for (float i = 0; i < 2; i += 1) c = c ? a : b; return c; /* end */ }";
    let junk = [
        '$', '(', ')', '{', '}', ';', '"', '/', '*', 'é', '.', '=', '?', ':', ' ',
    ];
    for i in 0..=base.len() {
        if !base.is_char_boundary(i) {
            continue;
        }
        let _ = parse(&base[..i]);
        let _ = parse(&base[i..]);
        for j in junk {
            let mut s = base.to_string();
            s.insert(i, j);
            let (_, ds) = parse(&s);
            for d in &ds {
                assert!(
                    s.is_char_boundary(d.span.start) && s.is_char_boundary(d.span.end),
                    "{s:?}: {d:?}"
                );
                let _ = diagnostic::render("t.sl", &s, d, false);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The shader corpus: every shaders/*.sl parses with no diagnostic and exact spans.

#[test]
fn shader_corpus_parses_cleanly() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "sl"))
        .collect();
    paths.sort();
    // The library shaders the scenes and docs name; more may be added.
    let library = [
        "blinn_phong", "checker", "diffuse", "ggx", "glossy_normalmap", "hair", "marble", "phong",
        "textured_ward", "uber", "ward", "wood",
    ];
    for name in library {
        assert!(paths.iter().any(|p| p.file_stem().is_some_and(|s| s == name)), "shaders/{name}.sl is missing");
    }
    assert!(paths.len() >= library.len(), "only {} shaders in {}", paths.len(), dir.display());
    let mut failures = Vec::new();
    for path in &paths {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let src = std::fs::read_to_string(path).unwrap();
        let (f, ds) = parse(&src);
        if !ds.is_empty() {
            failures.push(render_all(&name, &src, &ds));
        } else if f.functions.is_empty() {
            failures.push(format!("{name}: no function"));
        }
        for text in span_texts(&src) {
            let (_, t) = text.split_once(": ").unwrap();
            if t.trim() != t || t.ends_with("*/") || t.is_empty() {
                failures.push(format!("{name}: span not exact: {text:?}"));
            }
        }
    }
    eprintln!("parsed {} shaders", paths.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
