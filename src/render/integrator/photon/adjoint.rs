//! A photon's scattering with the adjoint BSDF, and the probe that finds the materials for
//! which it differs from the eye's.
//!
//! **The rule.** s1 is `f_r(ωo = -I, ωi = L) · cos(N, L)`: light arriving from `L` and
//! leaving towards the viewer. A photon that arrived travelling along `d` and leaves along
//! `wo` needs `f_r(ωi = -d, ωo = wo)`, i.e. the viewer at `wo` (`I = -wo`) and the light at
//! `-d` (`L = -d`): s1 then carries the *arrival's* cosine. The flux a photon stands for is
//! spread over the surface with the geometric cosine of its arrival, and the photon it
//! becomes is spread with that of its departure, so the factor on its power is
//! `s1(I = -wo, L = -d) · |Ng·wo| / |Ng·d| / pdf(wo)` (Veach 1997, §5.3: the adjoint with
//! shading normals). This is the same light transport the path tracer estimates with s1 at
//! every vertex, for any shader; the cosine divided out is the geometric one, so a shader
//! that bends its own normal (a normal map) is not approximated. Within [`COS_MIN`] of
//! grazing the division is clamped, as in the radiance estimate.
//!
//! **What still depends on reciprocity.** The importance function bounds s1 over boxes of
//! `L` at a fixed `I`; at a photon hit it is built with `I = d` and its `L` samples `wo`,
//! which is in proportion to `f_r(wo → -d) · cos(wo)`: the right density only for a
//! reciprocal shader. [`is_reciprocal`] probes each material at load; the photon mapper
//! mixes cosine sampling into the density of the others ([`MIX_COSINE`]), so every
//! direction the adjoint BSDF reflects into can be drawn (the estimate stays unbiased),
//! though the bound `Z` no longer limits the power they carry.

use glam::Vec3;

use super::eye::eval_counted;
use super::map::COS_MIN;
use crate::abi::PointInputs;
use crate::render::importance::Importance;
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::{Rng, cosine_hemisphere};
use crate::render::stats::RenderCounters;

/// The share of cosine samples in a non-reciprocal material's scattering density.
pub const MIX_COSINE: f32 = 0.5;

/// The factor `s1(I = -wo, L = -d) · |Ng·wo| / |Ng·d|` (the module docs) of a photon that
/// arrived at `sp` travelling along `d` and leaves along `wo`, counted; `None` for a not
/// finite s1 value.
pub fn scattered(mat: &Material, sp: &ShadingPoint, d: Vec3, wo: Vec3, c: &mut RenderCounters) -> Option<Vec3> {
    let mut seen_from_wo = *sp;
    seen_from_wo.inputs.i = (-wo).to_array();
    let f = eval_counted(mat, &seen_from_wo, -d, c)?;
    Some(f * (sp.ng.dot(wo).abs() / sp.ng.dot(d).abs().max(COS_MIN)))
}

/// Direction pairs the probe compares, per probe point.
const PROBE_PAIRS: u64 = 24;

/// Relative difference of `f_r(a → b)` and `f_r(b → a)` above which a material is not
/// reciprocal: far above the rounding of a reciprocal shader's s1 (a Phong lobe of exponent
/// 10^4 amplifies its cosines' rounding to about 10^-3), far below what a non-reciprocal
/// term changes (tests/brdf_reference.rs: more than half of all swaps differ).
const RECIPROCITY_TOLERANCE: f32 = 2e-2;

/// Whether `f_r(a → b) = f_r(b → a)` (s1 divided by its cosine, the viewer and the light
/// swapped) on fixed direction pairs above a flat surface at a few points and texture
/// coordinates, within [`RECIPROCITY_TOLERANCE`]. Deterministic; a material that differs
/// only elsewhere is taken as reciprocal.
pub fn is_reciprocal(mat: &Material) -> bool {
    let mut rng = Rng::new(0x7ec1_9a0c, 0, 0);
    for k in 0..PROBE_PAIRS {
        let (a, b) = (upper_direction(&mut rng), upper_direction(&mut rng));
        // Every third pair is a mirror pair, where glossy lobes peak.
        let b = if k % 3 == 0 { Vec3::new(-a.x, -a.y, a.z) } else { b };
        let at = Vec3::new(0.37, 0.11, 0.23) * k as f32;
        let inputs = PointInputs { p: at.to_array(), n: [0.0, 0.0, 1.0], ng: [0.0, 0.0, 1.0], i: [0.0; 3], l: [0.0; 3], dpdu: [1.0, 0.0, 0.0], s: rng.uniform(), t: rng.uniform() };
        let sp = ShadingPoint { inputs, p: at, n: Vec3::Z, ng: Vec3::Z };
        let f = |from: Vec3, to: Vec3| {
            let mut x = sp;
            x.inputs.i = (-to).to_array();
            mat.eval(&x, from) / from.z
        };
        let (ab, ba) = (f(a, b), f(b, a));
        if !(ab.is_finite() && ba.is_finite()) {
            continue;
        }
        let scale = ab.abs().max(ba.abs()).max_element();
        if (ab - ba).abs().max_element() > RECIPROCITY_TOLERANCE * scale + 1e-6 {
            return false;
        }
    }
    true
}

/// A direction above the surface `z = 0`, at least 6° from grazing.
fn upper_direction(rng: &mut Rng) -> Vec3 {
    let z = 0.1 + 0.9 * rng.uniform();
    let phi = std::f32::consts::TAU * rng.uniform();
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A direction for a photon leaving a non-reciprocal material: from the importance function
/// `imp` (built with `I = d`) or, with probability [`MIX_COSINE`], by cosine sampling about
/// the shading normal; its pdf is the mixture's. `None` below the geometric surface or where
/// neither density reaches.
pub fn sample_mixed(imp: &Importance, sp: &ShadingPoint, rng: &mut Rng) -> Option<(Vec3, f32)> {
    let wo = if rng.uniform() < MIX_COSINE { cosine_hemisphere(sp.n, rng.uniform2()) } else { imp.sample([rng.uniform(), rng.uniform()]).0 };
    let pdf = MIX_COSINE * wo.dot(sp.n).max(0.0) / std::f32::consts::PI + (1.0 - MIX_COSINE) * imp.pdf(wo);
    (pdf > 0.0 && wo.dot(sp.ng) > 0.0).then_some((wo, pdf))
}
