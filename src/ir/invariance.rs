//! Whether a shader's value is unchanged when the normal, the view and the light direction
//! are rotated together: `s1(R N, R I, R L) = s1(N, I, L)` for every rotation `R`, in exact
//! arithmetic. Such a shader's importance function at a point depends only on the angle
//! between its view and its normal, so one function per bin of that angle, built once in a
//! frame of the normal, serves every point (`render::importance::table`).
//!
//! The analysis is conservative: a shader passes only if it reads no input but `N`, `I` and
//! `L`, and uses those *geometric* vectors only through operations that commute with
//! rotations: sums and differences of geometric vectors, negation, scaling by a scalar (a
//! splat or a constant vector of three equal components), `normalize`, `length`, phis of two
//! geometric vectors on an invariant condition, and dot products in the form the `dot`
//! lowering makes (a componentwise product of two geometric vectors whose three components
//! are summed as `(x + y) + z`, and nothing else reads). Everything computed from invariant
//! values (constants, parameters, textures and noise of invariant scalars, dot products,
//! lengths) is invariant. A component of a geometric vector, a geometric vector mixed with a
//! constant or a colour, a `min`, `abs` or noise of one, or a geometric result fails the
//! shader. Rounding is not invariant: the frame change of a point moves s1 by a few ulps of
//! its conditioning, which the table's users accept (see there).

use crate::abi::Input;

use super::{BinOp, Inst, Program, Stmt, UnOp, Value};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Unchanged by the rotation.
    Invariant,
    /// Rotated with the frame.
    Geometric,
    /// `a * b` componentwise, both geometric: only its components may be read.
    Product(Value),
    /// Component `k` of a product.
    Term(Value, u8),
    /// `term 0 + term 1` of a product (either order).
    Pair(Value),
    /// None of the above: the shader is not invariant.
    Broken,
}

/// Whether `program`'s result is invariant under a common rotation of `N`, `I` and `L` (see
/// the module docs).
pub fn is_rotation_invariant(program: &Program) -> bool {
    let mut kinds: Vec<Kind> = Vec::with_capacity(program.values.len());
    for (index, data) in program.values.iter().enumerate() {
        let operands = data.inst.operands();
        // Definitions come before uses; anything else is not analysed.
        let kind = if operands.iter().any(|o| o.index() >= index) { Kind::Broken } else { kind_of(program, Value(index as u32), &data.inst, &kinds) };
        kinds.push(kind);
    }
    let conditions_invariant = conditions(&program.body).iter().all(|c| kinds[c.index()] == Kind::Invariant);
    let nothing_broken = kinds.iter().all(|k| *k != Kind::Broken);
    nothing_broken && conditions_invariant && kinds[program.result.index()] == Kind::Invariant && no_stray_products(program, &kinds)
}

fn kind_of(program: &Program, this: Value, inst: &Inst, kinds: &[Kind]) -> Kind {
    use Kind::*;
    let k = |v: &Value| kinds[v.index()];
    let invariant = |vs: &[Value]| vs.iter().all(|v| k(v) == Invariant);
    match inst {
        Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_) | Inst::Param(_) => Invariant,
        Inst::Input(Input::N | Input::I | Input::L) => Geometric,
        Inst::Input(_) => Broken,
        Inst::Normalize(a) if k(a) == Geometric => Geometric,
        Inst::Length(a) if k(a) == Geometric => Invariant,
        Inst::Unary(UnOp::Neg, a) if k(a) == Geometric => Geometric,
        Inst::Binary(BinOp::Add | BinOp::Sub, a, b) if k(a) == Geometric && k(b) == Geometric => Geometric,
        Inst::Binary(BinOp::Mul, a, b) if k(a) == Geometric && k(b) == Geometric => Product(this),
        Inst::Binary(BinOp::Mul, a, b) if (k(a) == Geometric && is_scalar_splat(program, *b, kinds)) || (k(b) == Geometric && is_scalar_splat(program, *a, kinds)) => Geometric,
        Inst::Binary(BinOp::Div, a, b) if k(a) == Geometric && is_scalar_splat(program, *b, kinds) => Geometric,
        Inst::Extract(a, c) => match k(a) {
            Product(m) => Term(m, *c),
            Invariant => Invariant,
            _ => Broken,
        },
        Inst::Binary(BinOp::Add, a, b) => match (k(a), k(b)) {
            (Term(m, i), Term(n, j)) if m == n && ((i, j) == (0, 1) || (i, j) == (1, 0)) => Pair(m),
            (Pair(m), Term(n, 2)) | (Term(n, 2), Pair(m)) if m == n => Invariant,
            (Invariant, Invariant) => Invariant,
            _ => Broken,
        },
        Inst::Phi { cond, then_value, else_value } if k(cond) == Invariant && k(then_value) == Geometric && k(else_value) == Geometric => Geometric,
        // Annotations of a dot product (or length bound): what they say of `d` is about the
        // value itself, whatever the vectors it came from.
        Inst::AssumeDotUnit(d, _, _, nb) if k(d) == Invariant && k(nb) == Invariant => Invariant,
        _ if invariant(&inst.operands()) => Invariant,
        _ => Broken,
    }
}

/// `v` is the same invariant scalar in each component: a splat of an invariant float, or a
/// constant vector of three equal components.
fn is_scalar_splat(program: &Program, v: Value, kinds: &[Kind]) -> bool {
    match program.inst(v) {
        Inst::Splat(s) => kinds[s.index()] == Kind::Invariant,
        Inst::ConstVec([x, y, z]) => x == y && y == z,
        _ => false,
    }
}

/// A product, term or pair read by anything but the dot pattern made its reader `Broken`
/// already, and the caller checks that none is the result or a condition. What is left is a
/// product whose dot product is never completed (a term or pair that nothing reads, which
/// DCE would have removed): refused too, so that every product is a whole dot product.
fn no_stray_products(program: &Program, kinds: &[Kind]) -> bool {
    let mut completed = vec![false; program.values.len()];
    for data in &program.values {
        if let Inst::Binary(BinOp::Add, a, b) = data.inst {
            for (x, y) in [(a, b), (b, a)] {
                if let (Kind::Pair(m), Kind::Term(n, 2)) = (kinds[x.index()], kinds[y.index()]) {
                    if m == n {
                        completed[m.index()] = true;
                    }
                }
            }
        }
    }
    kinds.iter().all(|k| match k {
        Kind::Pair(m) | Kind::Term(m, _) | Kind::Product(m) => completed[m.index()],
        _ => true,
    })
}

fn conditions(body: &[Stmt]) -> Vec<Value> {
    let mut out = Vec::new();
    for s in body {
        if let Stmt::If(i) = s {
            out.push(i.cond);
            out.extend(conditions(&i.then_body));
            out.extend(conditions(&i.else_body));
        }
    }
    out
}
