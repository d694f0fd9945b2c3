//! shadecut: a shading-language compiler that derives interval bounds of shaders.
//!
//! Data flows one way: source -> [`lang`] (AST) -> [`ir`] (SSA) -> [`lift`] (lifted SSA) ->
//! interpreter / JIT -> integrators.

pub mod lang;
pub mod compile;
pub mod ir;
pub mod lift;
pub mod soundness;
pub mod jit;
pub mod testgen;
pub mod render;
pub mod report;
