//! Multidimensional lightcuts (Walter et al. 2006): the gather points of all of a pixel's
//! eye rays ([`gather`]) and the VPLs are clustered together, and a cut through the product
//! of the gather tree and the light tree ([`cut`]) approximates the sum over every
//! (gather point, light) pair. Pair bounds come from the shaders' s3 variant over the
//! gather cluster's input boxes; a pair whose gather side is one point uses s2, and a pixel
//! with a single gather point is plain lightcuts.

pub mod cut;
pub mod gather;
