//! The renderer: scenes, geometry, lights, integrators and film. It calls shaders only
//! through their compiled variants ([`crate::jit::JitShader`]).

pub use crate::budget;
pub mod camera;
pub mod film;
pub mod geometry;
pub mod importance;
pub mod integrator;
pub mod job;
pub mod light;
pub mod material;
pub mod sampling;
pub mod scene;
pub mod stats;
pub mod sweep;
