//! shadecut: a shading-language compiler that derives interval bounds of shaders.
//!
//! Data flows one way: source -> [`lang`] (AST) -> [`ir`] (SSA) -> [`lift`] (lifted SSA) ->
//! [`interp`] (the reference) / [`jit`] (machine code) -> [`render`] (integrators). [`abi`]
//! holds what every stage agrees a shader reads; docs/ARCHITECTURE.md gives the layer order
//! that tests/layering.rs enforces.

pub mod abi;
pub mod stack;
pub mod budget;
pub mod output;
pub mod lang;
pub mod ir;
pub mod lift;
pub mod interp;
pub mod compile;
pub mod jit;
pub mod render;
pub mod report;
pub mod look;
// Test support (random shaders, soundness and differential checks, the fuzz checks): only for
// tests, benches, examples and the fuzz crate, which enable the feature.
#[cfg(feature = "testkit")]
pub mod testkit;
