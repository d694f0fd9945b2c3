//! Test support, compiled only with the `testkit` feature: the tests, benches, examples and
//! the fuzz crate enable it (the first three through the self dev-dependency in Cargo.toml), so
//! the product library does not carry it.
//!
//! - [`soundness`]: random boxes, points inside them, the containment check, tightness ratios.
//! - [`testgen`]: random well-typed shader source text.
//! - [`diff`]: the JIT against the interpreter, bit for bit.
//! - [`cluster`]: the cluster split's functions against the interpreter, and its bound.
//! - [`fuzzing`]: the checks behind the fuzz targets.
//! - [`scene_fuzz`]: the check behind the `scene_file` fuzz target.

pub mod cluster;
pub mod diff;
pub mod fuzzing;
pub mod scene_fuzz;
pub mod soundness;
pub mod testgen;
