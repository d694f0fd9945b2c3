//! Dead-code elimination: keeps only what the result depends on. Lowering leaves behind dead
//! values (unused parameters, folded branches, overwritten variables); removing them keeps the
//! printed SSA readable and the compiled code small.

use super::{Inst, Program, Stmt};

pub fn eliminate_dead_code(mut program: Program) -> Program {
    let mut live = vec![false; program.values.len()];
    live[program.result.index()] = true;
    mark(&program, &program.body, &mut live);
    let body = std::mem::take(&mut program.body);
    program.body = sweep(body, &live);
    program
}

/// Walks backwards, so a use is seen before its definition.
fn mark(program: &Program, body: &[Stmt], live: &mut [bool]) {
    for stmt in body.iter().rev() {
        match stmt {
            Stmt::Def(v) => {
                if live[v.index()] {
                    for o in program.inst(*v).operands() {
                        live[o.index()] = true;
                    }
                }
            }
            Stmt::If(branch) => {
                for phi in &branch.phis {
                    if live[phi.index()]
                        && let Inst::Phi { cond, then_value, else_value } = program.inst(*phi)
                    {
                        live[cond.index()] = true;
                        live[then_value.index()] = true;
                        live[else_value.index()] = true;
                    }
                }
                mark(program, &branch.then_body, live);
                mark(program, &branch.else_body, live);
            }
        }
    }
}

fn sweep(body: Vec<Stmt>, live: &[bool]) -> Vec<Stmt> {
    body.into_iter()
        .filter_map(|stmt| match stmt {
            Stmt::Def(v) => live[v.index()].then_some(Stmt::Def(v)),
            Stmt::If(mut branch) => {
                branch.phis.retain(|p| live[p.index()]);
                if branch.phis.is_empty() {
                    return None;
                }
                branch.then_body = sweep(std::mem::take(&mut branch.then_body), live);
                branch.else_body = sweep(std::mem::take(&mut branch.else_body), live);
                Some(Stmt::If(branch))
            }
        })
        .collect()
}
