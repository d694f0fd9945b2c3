//! The syntax tree of a shader file, exactly as written: no names resolved, no types checked.
//!
//! Every node carries the byte span of its source text, so every later stage can point at the
//! text it complains about. A node that failed to parse is an `Error` node: the parser recovers
//! past it, and later stages skip it silently (its diagnostic was already reported).

use std::ops::Range;

/// Byte offsets into the source text.
pub type Span = Range<usize>;

#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    pub node: T,
    pub span: Span,
}

impl<T> Spanned<T> {
    pub fn new(node: T, span: Span) -> Self {
        Spanned { node, span }
    }
}

/// The written types. `color`, `point`, `normal`, `surface` are all `vector`; the distinction is
/// kept only for printing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TypeName {
    Float,
    Vector,
    Color,
    Point,
    Normal,
    Surface,
    /// `void` is accepted as a helper's return type: such a helper returns nothing.
    Void,
}

impl TypeName {
    pub fn is_vector(self) -> bool {
        matches!(self, TypeName::Vector | TypeName::Color | TypeName::Point | TypeName::Normal | TypeName::Surface)
    }
}

/// A whole file: its functions in source order. The last one is the shader.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub functions: Vec<Function>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    pub return_type: Spanned<TypeName>,
    pub name: Spanned<String>,
    pub params: Vec<Param>,
    pub body: Spanned<Block>,
    pub span: Span,
}

/// A function parameter. For the shader (the last function) `default` is the parameter's default
/// value; for helpers it is optional and unused.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub ty: Spanned<TypeName>,
    pub name: Spanned<String>,
    pub default: Option<Expr>,
    /// `output` helper parameters (RenderMan style) are written back to the caller's variable.
    pub output: bool,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub stmts: Vec<Stmt>,
}

pub type Stmt = Spanned<StmtKind>;

#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `float a = e, b;` declares one or more variables of one type.
    Decl { ty: Spanned<TypeName>, vars: Vec<(Spanned<String>, Option<Expr>)> },
    /// `target op= value;` where op is `=`, `+=`, `-=`, `*=` or `/=`.
    Assign { target: LValue, op: AssignOp, value: Expr },
    /// An expression evaluated for its effect (a call to a helper with `output` parameters).
    Expr(Expr),
    Block(Block),
    If { cond: Expr, then_branch: Box<Stmt>, else_branch: Option<Box<Stmt>> },
    /// `for (init; cond; step) body`. `init` is a declaration or an assignment.
    For { init: Option<Box<Stmt>>, cond: Option<Expr>, step: Option<Box<Stmt>>, body: Box<Stmt> },
    Return(Option<Expr>),
    /// `;` alone.
    Empty,
    /// A statement that failed to parse; already reported.
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LValue {
    pub name: Spanned<String>,
    /// `v.x = e`: the component index 0, 1 or 2.
    pub component: Option<Spanned<u8>>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssignOp {
    Set,
    Add,
    Sub,
    Mul,
    Div,
}

pub type Expr = Spanned<ExprKind>;

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Number(f64),
    /// Only as a texture name.
    String(String),
    Name(String),
    /// Calls to helpers, built-ins and the constructors `color(...)`, `vector(...)` etc.
    Call { callee: Spanned<String>, args: Vec<Expr> },
    /// `e.x`, `e.g`: the component index 0, 1 or 2.
    Component { base: Box<Expr>, index: Spanned<u8> },
    Unary { op: UnaryOp, operand: Box<Expr> },
    Binary { op: BinaryOp, lhs: Box<Expr>, rhs: Box<Expr> },
    Ternary { cond: Box<Expr>, then_value: Box<Expr>, else_value: Box<Expr> },
    /// An expression that failed to parse; already reported.
    Error,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnaryOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinaryOp {
    Mul,
    Div,
    Add,
    Sub,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinaryOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::And => "&&",
            BinaryOp::Or => "||",
        }
    }
}
