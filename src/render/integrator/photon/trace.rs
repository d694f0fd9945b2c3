//! Photon tracing: photons leave the lights (chosen in proportion to power, emitted as the
//! VPL light paths are, [`crate::render::light::vpl::emit`]), scatter by the importance
//! function of the shader at every hit, and are stored where the map's kind says.
//!
//! **Scattering** (ALGORITHMS.md §5.2, with the adjoint BSDF of [`super::adjoint`]): at a
//! hit reached travelling along `d`, a direction `wo` is drawn from the importance function
//! built with `I = d` (its `L` is the direction the photon leaves along; for a
//! non-reciprocal material mixed with cosine sampling, [`super::adjoint::sample_mixed`]),
//! and the factor on the power is [`super::adjoint::scattered`] over the pdf. The photon
//! continues with probability `q = min(1, Z)` (1 for a non-reciprocal material, whose `Z`
//! bounds nothing) and then, by Russian roulette on what is left, with probability
//! `p = min(1, max channel of factor / (pdf q))`; its power is multiplied by
//! `factor / (pdf q p)`. So a photon's power never grows while `Z <= 1` and its largest
//! channel stays what it was (Jensen's constant power); a loose bound (`Z > 1`) lets it grow
//! by at most `Z`, which is why the stats report the distribution of `Z`. Photons do not
//! pass below the geometric surface (no transmission).
//!
//! **Storage.** A photon stores its position, power, the unit direction back towards where
//! it came from (`wi`) and the shading normal of the side it arrived on. It is never stored
//! on a *sharp* material (its radiance there would be a useless blur of a lobe; camera and
//! gather paths go through sharp surfaces by sampling instead). [`MapKind`] says which
//! non-sharp hits keep one.
//!
//! **Not finite powers.** A photon whose power is not finite (a flux or a scattering factor
//! that overflowed, or NaN) is dropped at its next hit, and counted ([`TraceCounts::nan_photons`],
//! `nan_photons` in the stats).
//!
//! **Determinism.** Photon `k` of pass `pass` draws from its own generator
//! (`Rng::new(seed, stream, (pass << 32) | k)`), chunks of photons run in parallel and are
//! concatenated in order, so the maps and counts are the same for any thread count.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use super::adjoint::{sample_mixed, scattered};
use super::aim::{Target, emit_towards};
use super::eye::{cosine_direction, sample_direction};
use crate::render::importance::table::{ViewTable, ViewTables};
use crate::render::importance::{BuildSettings, Importance};
use crate::render::light::vpl::emit;
use crate::render::material::{Material, ShadingPoint};
use crate::render::sampling::{Rng, stream};
use crate::render::scene::Scene;
use crate::render::stats::RenderCounters;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photon {
    pub position: Vec3,
    pub power: Vec3,
    /// Unit direction from the photon's position back towards where it came from.
    pub wi: Vec3,
    /// The shading normal on the side the photon arrived on.
    pub normal: Vec3,
}

/// Which hits of a photon path keep a photon.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    /// Every non-sharp hit (Jensen's global map, looked up at final-gather hits).
    Global,
    /// The first non-sharp hit after one sharp bounce or more, and then the path ends;
    /// paths whose first hit is not sharp end there with nothing stored.
    Caustic,
    /// Every non-sharp hit but the first (progressive mode: direct light is sampled at the
    /// visible point instead).
    Indirect,
}

/// How photons are traced.
#[derive(Clone, Copy, Debug)]
pub struct TraceSettings {
    pub kind: MapKind,
    /// Photons shot.
    pub photons: u32,
    /// Hits a photon path has at most (`render.max_depth`).
    pub max_depth: u32,
    pub build: BuildSettings,
    /// The importance function's settings on sharp materials ([`super::SHARP_REFINEMENTS`]).
    pub build_sharp: BuildSettings,
    /// Which pass this is (progressive mode; 0 otherwise): part of every photon's stream index.
    pub pass: u32,
    /// Where photons are aimed ([`super::aim`]); `None`: emitted as the lights emit.
    pub target: Option<Target>,
}

/// What tracing needs to know of each material (indexed as the scene's materials).
#[derive(Clone, Copy, Debug)]
pub struct Roles<'a> {
    /// Never stored on; traced through ([`super::classify`]).
    pub sharp: &'a [bool],
    /// Left by cosine sampling ([`super::cosine_sampled`]).
    pub cosine: &'a [bool],
    /// Found reciprocal by [`super::adjoint::is_reciprocal`].
    pub reciprocal: &'a [bool],
    /// View-binned importance functions, where a material has them.
    pub tables: &'a ViewTables,
}

/// What tracing did, for the stats.
#[derive(Clone, Debug, Default)]
pub struct TraceCounts {
    pub shot: u64,
    /// Scattering events (an importance function built for each but the cosine ones).
    pub scatters: u64,
    /// Those of them by cosine sampling.
    pub cosine_scatters: u64,
    /// s2 calls of those builds (`bound_evals`), s1 calls and not finite s1 values.
    pub calls: RenderCounters,
    /// `Z` of every scattering event with a bounded importance function (the first
    /// [`Z_KEPT`]), and the count of unbounded ones.
    pub z: Vec<f32>,
    pub unbounded: u64,
    /// Photon paths dropped because their power was not finite (an emitted flux or a
    /// scattering factor that overflowed or was NaN): nothing of them is stored.
    pub nan_photons: u64,
}

impl TraceCounts {
    pub fn add(&mut self, o: TraceCounts) {
        self.shot += o.shot;
        self.scatters += o.scatters;
        self.cosine_scatters += o.cosine_scatters;
        self.calls.add(&o.calls);
        let room = Z_KEPT.saturating_sub(self.z.len());
        self.z.extend(o.z.into_iter().take(room));
        self.unbounded += o.unbounded;
        self.nan_photons += o.nan_photons;
    }
}

/// `Z` values kept for the statistics (the first ones, in photon order).
pub const Z_KEPT: usize = 1 << 22;

/// Photons per parallel work item: the unit of the fixed order.
const CHUNK: u64 = 1024;

/// Traces `settings.photons` photons through `scene`, each material in its [`Roles`]. Each
/// photon's power is its light's flux over (selection probability × photons shot), so a map's powers sum to an unbiased estimate of the flux it receives.
/// `progress(done)` is called from the workers with the photons traced so far as chunks
/// finish (not in order: the counts it is given may arrive out of order).
pub fn trace(scene: &Scene, roles: Roles, settings: &TraceSettings, progress: &(dyn Fn(u64) + Sync)) -> (Vec<Photon>, TraceCounts) {
    let n = settings.photons as u64;
    let done = AtomicU64::new(0);
    let chunks: Vec<(Vec<Photon>, TraceCounts)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut counts = TraceCounts::default();
            let end = ((c + 1) * CHUNK).min(n);
            for k in c * CHUNK..end {
                trace_one(scene, roles, settings, k, &mut out, &mut counts);
            }
            progress(done.fetch_add(end - c * CHUNK, Ordering::Relaxed) + end - c * CHUNK);
            (out, counts)
        })
        .collect();
    let mut photons = Vec::new();
    let mut counts = TraceCounts { shot: n, ..TraceCounts::default() };
    for (p, c) in chunks {
        photons.extend(p);
        counts.add(c);
    }
    (photons, counts)
}

fn trace_one(scene: &Scene, roles: Roles, settings: &TraceSettings, k: u64, out: &mut Vec<Photon>, counts: &mut TraceCounts) {
    let tag = if settings.kind == MapKind::Caustic { stream::PHOTON_CAUSTIC } else { stream::PHOTON };
    let mut rng = Rng::new(scene.render.seed, tag, ((settings.pass as u64) << 32) | k);
    let lights = &scene.lights;
    let Some((li, pmf)) = lights.select_by_power(rng.uniform()) else { return };
    let radius = 0.5 * scene.accel.diagonal().max(1e-6);
    let (lo, hi) = scene.accel.bounds();
    let light = &lights.lights[li];
    let emitted = match &settings.target {
        Some(target) => emit_towards(scene, light, target, &mut rng),
        None => emit(light, &mut rng, radius, 0.5 * (lo + hi)),
    };
    let Some((mut o, mut d, flux)) = emitted else { return };
    let mut power = flux / (pmf * settings.photons as f32);
    let mut sharp_bounces = 0u32;
    for depth in 0..settings.max_depth.max(1) {
        // A power that is not finite stays so: the path is dropped, and counted.
        if !power.is_finite() {
            counts.nan_photons += 1;
            break;
        }
        let Some(hit) = scene.accel.trace(o, d) else { break };
        let material = scene.accel.shapes[hit.shape as usize].material as usize;
        let mat = &scene.materials[material];
        let Some(sp) = ShadingPoint::new(&hit, d, mat.two_sided) else { break };
        let is_sharp = roles.sharp[material];
        if !is_sharp {
            let keep = match settings.kind {
                MapKind::Global => true,
                MapKind::Caustic => sharp_bounces > 0,
                MapKind::Indirect => depth > 0,
            };
            if keep && power.max_element() > 0.0 {
                out.push(Photon { position: hit.p, power, wi: -d, normal: sp.n });
            }
            if settings.kind == MapKind::Caustic {
                break;
            }
        } else {
            sharp_bounces += 1;
        }
        let build = if is_sharp { &settings.build_sharp } else { &settings.build };
        let event = Event { mat, table: roles.tables.get(material), sp: &sp, d, reciprocal: roles.reciprocal[material] };
        let scattered = if roles.cosine[material] { scatter_cosine(&event, &mut rng, counts) } else { scatter(&event, build, &mut rng, counts) };
        let Some((wo, factor)) = scattered else { break };
        power *= factor;
        o = sp.spawn(wo);
        d = wo;
    }
}

/// A photon at a hit: its material and its view-binned table if it has one, the shading
/// point, the direction it arrived travelling along, and whether the material is reciprocal.
struct Event<'a> {
    mat: &'a Material,
    table: Option<&'a ViewTable>,
    sp: &'a ShadingPoint,
    d: Vec3,
    reciprocal: bool,
}

/// Russian roulette on the largest channel of `factor` (the power's factor before it): the
/// direction and the factor that keeps the estimate unbiased, or `None` when absorbed.
fn roulette(wo: Vec3, factor: Vec3, rng: &mut Rng) -> Option<(Vec3, Vec3)> {
    let p = factor.max_element().min(1.0);
    if !(p > 0.0) || rng.uniform() >= p {
        return None;
    }
    Some((wo, factor / p))
}

/// A scattering event by cosine sampling about the shading normal (a material whose
/// importance function would remove little variance: [`super::cosine_sampled`]): the factor
/// is the adjoint s1 over the pdf, with Russian roulette on its largest channel; no s2
/// call, no `Z`.
fn scatter_cosine(e: &Event, rng: &mut Rng, counts: &mut TraceCounts) -> Option<(Vec3, Vec3)> {
    counts.scatters += 1;
    counts.cosine_scatters += 1;
    let (wo, pdf) = cosine_direction(e.sp, rng)?;
    let f = scattered(e.mat, e.sp, e.d, wo, &mut counts.calls)?;
    roulette(wo, f / pdf, rng)
}

/// One scattering event: the outgoing direction and the factor on the photon's power, or
/// `None` when the photon is absorbed (see the module docs for the rule).
fn scatter(e: &Event, build: &BuildSettings, rng: &mut Rng, counts: &mut TraceCounts) -> Option<(Vec3, Vec3)> {
    let (imp, made) = Importance::at(e.mat, e.table, e.sp, build);
    counts.scatters += 1;
    counts.calls.bound_evals += made as u64;
    let z = imp.z();
    if imp.is_bounded() {
        counts.z.push(z as f32);
    } else {
        counts.unbounded += 1;
    }
    let q = if z.is_finite() && e.reciprocal { z.min(1.0) as f32 } else { 1.0 };
    if !(q > 0.0) || rng.uniform() >= q {
        return None;
    }
    let (wo, pdf) = if e.reciprocal { sample_direction(&imp, e.sp, rng)? } else { sample_mixed(&imp, e.sp, rng)? };
    let f = scattered(e.mat, e.sp, e.d, wo, &mut counts.calls)?;
    if !(f.max_element() > 0.0) {
        return None;
    }
    roulette(wo, f / (pdf * q), rng)
}
