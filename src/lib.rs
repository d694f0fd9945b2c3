//! shadecut: a shading-language compiler that derives interval bounds of shaders.
//!
//! Data flows one way: source -> [`lang`] (AST) -> [`ir`] (SSA) -> [`lift`] (lifted SSA) ->
//! interpreter / JIT -> integrators.

pub mod lang;
pub mod compile;
pub mod ir;
pub mod lift;
pub mod jit;
pub mod render;
// Test support (random shaders, soundness and differential checks, the fuzz checks): only for
// tests, benches, examples and the fuzz crate, which enable the feature.
#[cfg(feature = "testkit")]
pub mod testkit;
