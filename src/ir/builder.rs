//! Building a [`Program`]: appends instructions to the current body, folds constants (with the
//! same point semantics the interpreter uses, so folding never changes a value), and shares
//! identical pure instructions within a scope (so `dot(N, L) * dot(N, L)` becomes one square).

use std::collections::HashMap;

use super::fold::{PointValue, eval_point_inst};
use super::{IfStmt, Inst, Stmt, Ty, Value, ValueData};

/// Largest number of instructions a shader may have after inlining and unrolling.
pub const MAX_INSTRUCTIONS: usize = 200_000;

pub struct Builder {
    pub values: Vec<ValueData>,
    bodies: Vec<Vec<Stmt>>,
    /// One table per open body: an instruction defined in a branch is not visible after it.
    shared: Vec<HashMap<String, Value>>,
}

impl Default for Builder {
    fn default() -> Self {
        Self::new()
    }
}

impl Builder {
    pub fn new() -> Self {
        Builder { values: Vec::new(), bodies: vec![Vec::new()], shared: vec![HashMap::new()] }
    }

    /// Instructions built so far.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    pub fn over_limit(&self) -> bool {
        self.values.len() > MAX_INSTRUCTIONS
    }

    pub fn inst(&self, v: Value) -> &Inst {
        &self.values[v.index()].inst
    }

    pub fn ty(&self, v: Value) -> Ty {
        self.values[v.index()].ty
    }

    pub fn constant(&self, v: Value) -> Option<PointValue> {
        match *self.inst(v) {
            Inst::Const(x) => Some(PointValue::Float(x)),
            Inst::ConstVec(x) => Some(PointValue::Vec3(x)),
            Inst::ConstBool(b) => Some(PointValue::Bool(b)),
            _ => None,
        }
    }

    pub fn const_bool(&self, v: Value) -> Option<bool> {
        match *self.inst(v) {
            Inst::ConstBool(b) => Some(b),
            _ => None,
        }
    }

    fn define(&mut self, inst: Inst, ty: Ty) -> Value {
        let v = Value(self.values.len() as u32);
        self.values.push(ValueData { inst, ty });
        v
    }

    /// Adds a pure instruction to the current body, folded and shared where possible.
    pub fn push(&mut self, inst: Inst, ty: Ty) -> Value {
        let inst = self.simplify(inst);
        let inst = match inst {
            Ok(inst) => inst,
            Err(existing) => return existing,
        };
        if let Some(folded) = self.fold(&inst) {
            return self.push_constant(folded);
        }
        self.push_shared(inst, ty)
    }

    fn push_shared(&mut self, inst: Inst, ty: Ty) -> Value {
        let key = format!("{inst:?}");
        for table in self.shared.iter().rev() {
            if let Some(&v) = table.get(&key) {
                return v;
            }
        }
        let v = self.define(inst, ty);
        self.bodies.last_mut().expect("a body is always open").push(Stmt::Def(v));
        self.shared.last_mut().expect("a table is always open").insert(key, v);
        v
    }

    pub fn push_constant(&mut self, c: PointValue) -> Value {
        match c {
            PointValue::Float(x) => self.push_shared(Inst::Const(x), Ty::Float),
            PointValue::Vec3(x) => self.push_shared(Inst::ConstVec(x), Ty::Vec3),
            PointValue::Bool(b) => self.push_shared(Inst::ConstBool(b), Ty::Bool),
        }
    }

    /// Rewrites that keep every variant's value: `Err(v)` means "use the existing value `v`".
    fn simplify(&self, inst: Inst) -> Result<Inst, Value> {
        match inst {
            Inst::Binary(super::BinOp::Mul, a, b) if a == b => Ok(Inst::Unary(super::UnOp::Sq, a)),
            Inst::Extract(v, i) => match *self.inst(v) {
                Inst::MakeVec(x, y, z) => Err([x, y, z][i as usize]),
                Inst::Splat(x) => Err(x),
                _ => Ok(inst),
            },
            Inst::Not(a) => match *self.inst(a) {
                Inst::Not(b) => Err(b),
                _ => Ok(inst),
            },
            _ => Ok(inst),
        }
    }

    fn fold(&self, inst: &Inst) -> Option<PointValue> {
        if matches!(inst, Inst::Input(_) | Inst::Param(_) | Inst::Texture(..) | Inst::Phi { .. }) {
            return None;
        }
        if matches!(inst, Inst::Const(_) | Inst::ConstVec(_) | Inst::ConstBool(_)) {
            return None;
        }
        let operands = inst.operands();
        let mut values = Vec::with_capacity(operands.len());
        for v in operands {
            values.push(self.constant(v)?);
        }
        eval_point_inst(inst, &values, &[])
    }

    /// Opens a branch body; its statements go there until [`Builder::end_body`].
    pub fn begin_body(&mut self) {
        self.bodies.push(Vec::new());
        self.shared.push(HashMap::new());
    }

    /// Opens a body that was already ended, to append to it (its shared table starts empty).
    pub fn reopen_body(&mut self, body: Vec<Stmt>) {
        self.bodies.push(body);
        self.shared.push(HashMap::new());
    }

    pub fn end_body(&mut self) -> Vec<Stmt> {
        self.shared.pop();
        self.bodies.pop().expect("begin_body and end_body pair up")
    }

    /// Emits an if with its two bodies and one phi per `(ty, then_value, else_value)`; returns
    /// the merged values. Phis whose sides agree, or whose condition is constant, fold away.
    pub fn push_if(&mut self, cond: Value, then_body: Vec<Stmt>, else_body: Vec<Stmt>, merges: &[(Ty, Value, Value)]) -> Vec<Value> {
        let mut results = Vec::with_capacity(merges.len());
        let mut phis = Vec::new();
        for &(ty, then_value, else_value) in merges {
            if then_value == else_value {
                results.push(then_value);
                continue;
            }
            if ty == Ty::Bool {
                match (self.const_bool(then_value), self.const_bool(else_value)) {
                    (Some(true), Some(false)) => {
                        results.push(cond);
                        continue;
                    }
                    (Some(false), Some(true)) => {
                        // Defined before the if, so it is visible here.
                        let v = self.push(Inst::Not(cond), Ty::Bool);
                        results.push(v);
                        continue;
                    }
                    _ => {}
                }
            }
            let v = self.define(Inst::Phi { cond, then_value, else_value }, ty);
            phis.push(v);
            results.push(v);
        }
        let empty = then_body.is_empty() && else_body.is_empty();
        if !(empty && phis.is_empty()) {
            let body = self.bodies.last_mut().expect("a body is always open");
            body.push(Stmt::If(Box::new(IfStmt { cond, then_body, else_body, phis })));
        }
        results
    }

    /// The finished top-level body.
    pub fn finish(mut self) -> (Vec<ValueData>, Vec<Stmt>) {
        let body = self.bodies.pop().unwrap_or_default();
        (self.values, body)
    }
}
