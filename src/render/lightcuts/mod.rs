//! Lightcuts (Walter et al. 2005) with material bounds from the compiler's s2 variant or,
//! for comparison, hand-written analytic bounds: a light tree over the VPLs ([`tree`]),
//! bounds per cluster ([`bounds`], [`analytic`]) and the per-gather-point cut ([`cut`]).

pub mod analytic;
pub mod bounds;
pub mod cut;
pub mod tree;
