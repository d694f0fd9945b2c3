//! The photon integrator (Jensen's two passes, ALGORITHMS.md §5.1, with the shader's
//! importance function of §5.2 for every sampled direction), and its progressive mode.
//!
//! - [`trace`]: photons from every light kind, importance-sampled scattering with the
//!   power rule and Russian roulette; [`map`]: the kd-tree maps and the radiance estimate;
//!   [`eye`]: eye paths, direct light, final gathering; [`sppm`]: progressive passes.
//! - **Sharp materials.** A material is *sharp* when its importance function, built at a
//!   probe point (normal +z, the viewer at 0°, 45° and 75°), has a peak density above
//!   [`SHARP_PEAK`] per steradian (a diffuse bound peaks near `1/π`; a Phong exponent of 100
//!   near 16, of 1000 near 160). Photons are never stored on sharp materials, eye and gather
//!   paths go through them by sampling, and the caustic map (paths light → sharp → non-sharp)
//!   is built only when some material is sharp and `photon.caustic_photons > 0`. The stats
//!   say which materials were found sharp and whether the caustic map was built. Without
//!   it, gather rays through sharp surfaces count the emission they reach (area lights, the
//!   environment), but no ray reaches a point or sun light: their caustics are missing, and
//!   the stats (`caustics_lost_delta_lights`) and the command line say so.
//! - **Reciprocity.** Photons scatter by the adjoint BSDF ([`adjoint`]); which materials are
//!   not reciprocal, and so sample a mixed density, is in the stats.
//! - **One pass** (`photon.passes = 1`): the global map (every non-sharp photon hit) and the
//!   caustic map; at each eye ray's visible point: direct light by light sampling, the
//!   caustic map's estimate, and `photon.gather_rays` per pixel final-gather rays spread
//!   over the pixel's eye rays (see [`gather_share`]) with the global map at their hits.
//! - **Progressive** (`passes > 1`): [`sppm`].

pub mod adjoint;
pub mod aim;
pub mod eye;
pub mod map;
pub mod sppm;
pub mod trace;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::Vec3;

use self::eye::{EyeSettings, direct, gather, visible_point};
use self::map::{BYTES_PER_PHOTON, PhotonMap};
use self::trace::{MapKind, Roles, TraceCounts, TraceSettings};
use super::{PixelIntegrator, render_pixel_with};
use crate::abi::PointInputs;
use crate::budget::{BudgetError, MemoryBudget};
use crate::render::film::{Aov, Film, FirstHit, Window};
use crate::render::importance::table::ViewTables;
use crate::render::importance::{BuildSettings, ImportanceFunction};
use crate::render::light::Light;
use crate::render::material::{Material, ShadingPoint};
use crate::render::scene::{PhotonSampling, Scene};
use crate::render::stats::{RenderCounters, Stats, add};

/// Peak importance density (per steradian) above which a material is sharp.
pub const SHARP_PEAK: f64 = 20.0;

/// Refinements of the importance function on sharp materials at least: a narrow lobe needs
/// small cells, and bounds that are not finite near the horizon (GGX's) are refined first.
pub const SHARP_REFINEMENTS: u32 = 256;

/// The largest radius of an estimate, as a fraction of the scene's diagonal.
pub const MAX_RADIUS: f32 = 0.1;

/// Refinements of the probe that decides sharpness (at least this many, so a narrow
/// lobe is resolved).
const PROBE_REFINEMENTS: u32 = 64;

/// The importance function's peak density for `mat` at the probe point (module docs).
pub fn peak_density(mat: &Material, build: &BuildSettings) -> f64 {
    let settings = BuildSettings { refinements: build.refinements.max(PROBE_REFINEMENTS), ..*build };
    let mut peak = 0.0f64;
    for degrees in [0.0f32, 45.0, 75.0] {
        let (s, c) = degrees.to_radians().sin_cos();
        let inputs = PointInputs { i: [s, 0.0, -c], s: 0.5, t: 0.5, ..PointInputs::default() };
        let sp = ShadingPoint { inputs, p: Vec3::ZERO, n: Vec3::Z, ng: Vec3::Z };
        let imp = ImportanceFunction::build(mat, &sp, &settings);
        for i in 0..imp.leaf_count() {
            peak = peak.max(imp.leaf(i).pdf);
        }
    }
    peak
}

/// The photon settings of a scene, as the integrator reads them.
#[derive(Clone, Debug)]
pub struct PhotonSettings {
    pub photons: u32,
    pub caustic_photons: u32,
    pub k: u32,
    pub gather_rays: u32,
    pub passes: u32,
    pub build: BuildSettings,
    pub build_sharp: BuildSettings,
    pub max_depth: u32,
    pub max_radius: f32,
    pub sampling: PhotonSampling,
}

impl PhotonSettings {
    pub fn of_scene(scene: &Scene) -> PhotonSettings {
        let p = &scene.photon;
        let build = BuildSettings { refinements: p.refinements, ..BuildSettings::default() };
        let max_depth = if scene.render.indirect { scene.render.max_depth.max(1) } else { 1 };
        let build_sharp = BuildSettings { refinements: p.refinements.max(SHARP_REFINEMENTS), ..build };
        PhotonSettings { photons: p.photons, caustic_photons: p.caustic_photons, k: p.k, gather_rays: p.gather_rays, passes: p.passes, build, build_sharp, max_depth, max_radius: MAX_RADIUS * scene.accel.diagonal().max(1e-6), sampling: p.sampling }
    }
}

/// Which materials are sharp (indexed as the scene's materials), with the decision in the
/// stats.
pub fn classify(scene: &Scene, build: &BuildSettings, stats: &mut Stats) -> Vec<bool> {
    let mut sharp = Vec::with_capacity(scene.materials.len());
    let mut named = Vec::new();
    for m in &scene.materials {
        let peak = peak_density(m, build);
        sharp.push(peak > SHARP_PEAK);
        if peak > SHARP_PEAK {
            named.push(format!("{} (peak {peak:.0}/sr)", m.name));
        }
    }
    add(&mut stats.counts.sharp_materials, named.len() as u64);
    let text = if named.is_empty() { format!("none (no importance peak above {SHARP_PEAK}/sr)") } else { named.join(", ") };
    stats.note("sharp materials", text);
    sharp
}

/// For each material, whether photons and gather rays leave it by cosine sampling instead of
/// its importance function. With `photon.sampling = "auto"`: the non-sharp materials whose
/// importance function removes at most [`super::bsdf::MIN_VARIANCE_RATIO`] of a cosine
/// sample's variance ([`super::bsdf::variance_ratio`], the path tracer's probe), such as
/// diffuse ones, where cosine sampling is already nearly proportional to s1; they cost no s2
/// call per event. With `"bounds"`: none. The choice is in the stats.
pub fn cosine_sampled(scene: &Scene, settings: &PhotonSettings, sharp: &[bool], stats: &mut Stats) -> Vec<bool> {
    let cosine: Vec<bool> = match settings.sampling {
        PhotonSampling::Bounds => vec![false; scene.materials.len()],
        PhotonSampling::Auto => scene.materials.iter().zip(sharp).map(|(m, &s)| !s && super::bsdf::variance_ratio(m, &settings.build) <= super::bsdf::MIN_VARIANCE_RATIO).collect(),
    };
    let named: Vec<&str> = scene.materials.iter().zip(&cosine).filter(|(_, c)| **c).map(|(m, _)| m.name.as_str()).collect();
    add(&mut stats.counts.photon_cosine_materials, named.len() as u64);
    stats.note("cosine-sampled materials", if named.is_empty() { "none".to_string() } else { named.join(", ") });
    cosine
}

/// For each material, whether it is reciprocal ([`adjoint::is_reciprocal`]), with the
/// non-reciprocal ones in the stats: photons leaving them sample a density mixed with cosine
/// sampling, whose power `Z` does not bound.
pub fn reciprocity(scene: &Scene, stats: &mut Stats) -> Vec<bool> {
    let reciprocal: Vec<bool> = scene.materials.iter().map(adjoint::is_reciprocal).collect();
    let named: Vec<&str> = scene.materials.iter().zip(&reciprocal).filter(|(_, r)| !**r).map(|(m, _)| m.name.as_str()).collect();
    add(&mut stats.counts.non_reciprocal_materials, named.len() as u64);
    let text = if named.is_empty() { "none".to_string() } else { format!("{} (photons scatter by the adjoint BSDF, drawn half from the importance function built for the other direction and half by cosine sampling; Z does not bound their power)", named.join(", ")) };
    stats.note("non-reciprocal materials", text);
    reciprocal
}

/// The view-binned importance tables (`render.view_tables`) of the materials that photons
/// and gather rays leave by their importance function: sharp ones with
/// [`PhotonSettings::build_sharp`], others with [`PhotonSettings::build`].
/// Tables that could outgrow the memory budget once every bin is built are not made (points
/// build their own, as with `view_tables = false`), and the note says so.
pub fn view_tables(scene: &Scene, settings: &PhotonSettings, sharp: &[bool], cosine: &[bool], budget: &MemoryBudget, stats: &mut Stats) -> ViewTables {
    if !scene.render.view_tables {
        return ViewTables::none();
    }
    let tables = ViewTables::for_materials(&scene.materials, |m| (!cosine[m]).then_some(if sharp[m] { settings.build_sharp } else { settings.build }));
    if let Err(e) = budget.check(format!("{}: view-binned importance tables", scene.path.display()), tables.max_bytes() as u128, 1) {
        stats.note("view-binned importance budget", format!("off: {e}"));
        return ViewTables::none();
    }
    tables
}

/// Records which materials have view-binned tables and how many bins they built.
pub fn record_tables(scene: &Scene, tables: &ViewTables, stats: &mut Stats) {
    let summary = tables.summary(&scene.materials);
    add(&mut stats.counts.view_table_bins, summary.iter().map(|(_, b)| *b as u64).sum());
    let text = if summary.is_empty() { "none".to_string() } else { summary.iter().map(|(m, b)| format!("{m} ({b} of {} bins built)", crate::render::importance::table::BINS)).collect::<Vec<_>>().join(", ") };
    stats.note("view-binned importance", text);
}

/// Mean, 99th percentile (nearest rank) and count of the `Z` values.
pub fn z_summary(z: &mut [f32]) -> Option<(f64, f64)> {
    if z.is_empty() {
        return None;
    }
    let mean = z.iter().map(|&v| v as f64).sum::<f64>() / z.len() as f64;
    let rank = ((0.99 * z.len() as f64).ceil() as usize).clamp(1, z.len()) - 1;
    let (_, p99, _) = z.select_nth_unstable_by(rank, f32::total_cmp);
    Some((mean, *p99 as f64))
}

/// Traces one map's photons and builds the map, recording its phases (`photons NAME`,
/// `photon map NAME`) and counts; `progress(done)` as [`trace::trace`] calls it.
pub fn build_map(scene: &Scene, roles: Roles, settings: &TraceSettings, name: &str, all: &mut TraceCounts, stats: &mut Stats, progress: &(dyn Fn(u64) + Sync)) -> PhotonMap {
    let t = Instant::now();
    let (photons, counts) = trace::trace(scene, roles, settings, progress);
    stats.phase(&format!("photons {name}"), t.elapsed());
    let (shot, stored) = if settings.kind == MapKind::Caustic { (&mut stats.counts.caustic_photons_shot, &mut stats.counts.caustic_photons_stored) } else { (&mut stats.counts.photons_shot, &mut stats.counts.photons_stored) };
    add(shot, counts.shot);
    add(stored, photons.len() as u64);
    all.add(counts);
    let t = Instant::now();
    let map = PhotonMap::build(photons);
    stats.phase(&format!("photon map {name}"), t.elapsed());
    map
}

/// Records what all photon tracing did: scattering events, s2 calls per event, `Z`.
pub fn record_tracing(all: &mut TraceCounts, stats: &mut Stats) {
    add(&mut stats.counts.photon_scatters, all.scatters);
    add(&mut stats.counts.photon_z_unbounded, all.unbounded);
    add(&mut stats.counts.photon_cosine_scatters, all.cosine_scatters);
    add(&mut stats.counts.shader_evals_s2, all.calls.bound_evals);
    add(&mut stats.counts.nan_samples, all.calls.nan_samples);
    add(&mut stats.counts.nan_photons, all.nan_photons);
    if all.scatters > 0 {
        stats.values.photon_s2_evals_per_scatter = Some(all.calls.bound_evals as f64 / all.scatters as f64);
    }
    if let Some((mean, p99)) = z_summary(&mut all.z) {
        stats.values.photon_z_mean = Some(mean);
        stats.values.photon_z_p99 = Some(p99);
    }
}

/// Refuses photon maps that would not fit the memory budget: each path stores at most
/// `max_depth` photons.
pub fn check_memory(scene: &Scene, settings: &PhotonSettings, budget: &MemoryBudget) -> Result<(), BudgetError> {
    let paths = settings.photons as u128 + settings.caustic_photons as u128;
    let count = paths * settings.max_depth as u128;
    budget.check(format!("{}: photon maps of up to {count} photons (photon.photons {} + photon.caustic_photons {} paths of up to {} hits)", scene.path.display(), settings.photons, settings.caustic_photons, settings.max_depth), count, BYTES_PER_PHOTON)
}

/// The one-pass photon mapper: maps made, eye rays rendered per pixel.
pub struct PhotonMapper<'a> {
    pub settings: &'a PhotonSettings,
    pub sharp: &'a [bool],
    pub cosine: &'a [bool],
    pub tables: &'a ViewTables,
    pub global: &'a PhotonMap,
    pub caustic: Option<&'a PhotonMap>,
}

/// How many gather rays eye sample `s` of `spp` casts when a pixel has `total`, and the
/// weight of its gathered light: the rays are dealt out as evenly as possible; with fewer
/// rays than eye samples only the first `total` samples gather, each weighted
/// `spp / total` (the jittered eye rays make each one an unbiased sample of the pixel).
pub fn gather_share(total: u32, spp: u32, s: u32) -> (u32, f32) {
    if total >= spp {
        (total / spp + u32::from(s < total % spp), 1.0)
    } else if s < total {
        (1, spp as f32 / total as f32)
    } else {
        (0, 0.0)
    }
}

impl PhotonMapper<'_> {
    fn eye(&self) -> EyeSettings<'_> {
        EyeSettings { sharp: self.sharp, cosine: self.cosine, build: self.settings.build, build_sharp: self.settings.build_sharp, max_depth: self.settings.max_depth, k: self.settings.k, max_radius: self.settings.max_radius, tables: self.tables }
    }
}

impl PixelIntegrator for PhotonMapper<'_> {
    fn render_pixel(&self, scene: &Scene, x: u32, y: u32, albedo: bool, c: &mut RenderCounters) -> (Vec3, FirstHit, u32) {
        let eye = self.eye();
        render_pixel_with(scene, x, y, albedo, c, |s, o, d, rng, c, first| {
            let (mut l, vp) = visible_point(scene, &eye, o, d, rng, c, first);
            if let Some(vp) = vp {
                let mut at = direct(scene, vp.mat, &vp.sp, rng, c);
                if let Some(caustic) = self.caustic {
                    at += caustic.radiance(vp.mat, &vp.sp, self.settings.k, self.settings.max_radius, c);
                }
                let (n, weight) = gather_share(self.settings.gather_rays, scene.render.spp, s);
                if n > 0 && self.settings.max_depth > 1 {
                    at += weight * gather(scene, &eye, self.global, self.caustic.is_some(), &vp, n, rng, c);
                }
                l += vp.beta * at;
            }
            l
        })
    }
}

/// Renders `window` with the photon integrator (the bounding variant s2 prepared), each
/// phase in the stats; the progressive mode when `photon.passes > 1`. `progress(done, total)`
/// covers photon tracing and rendering, a photon path weighing as an eye or gather ray.
/// `interrupt` stops the eye pass at its next tile (the photon maps, and SPPM's passes, run
/// to their end).
#[allow(clippy::too_many_arguments)]
pub fn render(scene: &Scene, window: Window, aovs: &[Aov], budget: &MemoryBudget, progress: &(dyn Fn(usize, usize) + Sync), interrupt: Option<&AtomicBool>, stats: &mut Stats) -> Result<(Film, RenderCounters), BudgetError> {
    let settings = PhotonSettings::of_scene(scene);
    check_memory(scene, &settings, budget)?;
    let t = Instant::now();
    let sharp = classify(scene, &settings.build, stats);
    let cosine = cosine_sampled(scene, &settings, &sharp, stats);
    let reciprocal = reciprocity(scene, stats);
    stats.phase("photon sharpness", t.elapsed());
    let t = Instant::now();
    let tables = view_tables(scene, &settings, &sharp, &cosine, budget, stats);
    stats.phase("view-binned importance probe", t.elapsed());
    let roles = Roles { sharp: &sharp, cosine: &cosine, reciprocal: &reciprocal, tables: &tables };
    if settings.passes > 1 {
        let out = sppm::render(scene, &settings, roles, window, aovs, progress, stats);
        record_tables(scene, &tables, stats);
        return Ok(out);
    }
    let mut all = TraceCounts::default();
    // Direct light only: the visible points need no map (light sampling is the whole answer).
    let global_kind = TraceSettings { kind: MapKind::Global, photons: settings.photons, max_depth: settings.max_depth, build: settings.build, build_sharp: settings.build_sharp, pass: 0, target: None };
    let wants_global = settings.max_depth > 1;
    let wants_caustics = sharp.iter().any(|&s| s) && settings.caustic_photons > 0 && settings.max_depth > 1;
    // One progress for the whole job: a photon path counts as much as an eye or gather ray.
    let global_photons = if wants_global { settings.photons as u64 } else { 0 };
    let traced = global_photons + if wants_caustics { settings.caustic_photons as u64 } else { 0 };
    let gather = if wants_global { settings.gather_rays as u64 } else { 0 };
    let eye_rays = window.pixels() as u64 * (scene.render.spp as u64 + gather);
    let total = (traced + eye_rays) as usize;
    let global = if wants_global { build_map(scene, roles, &global_kind, "global", &mut all, stats, &|d| progress(d as usize, total)) } else { PhotonMap::build(Vec::new()) };
    let caustic = wants_caustics.then(|| build_map(scene, roles, &TraceSettings { kind: MapKind::Caustic, photons: settings.caustic_photons, target: aim::sharp_target(scene, &sharp), ..global_kind }, "caustic", &mut all, stats, &|d| progress((global_photons + d) as usize, total)));
    add(&mut stats.counts.caustic_map, u64::from(caustic.is_some()));
    let decision = caustic_decision(scene, &sharp, &settings, caustic.as_ref(), stats);
    stats.note("caustic map", decision);
    record_tracing(&mut all, stats);
    add(&mut stats.counts.photon_passes, 1);
    let mapper = PhotonMapper { settings: &settings, sharp: &sharp, cosine: &cosine, tables: &tables, global: &global, caustic: caustic.as_ref() };
    let t = Instant::now();
    let tiles = |done: usize, of: usize| progress(traced as usize + (eye_rays as u128 * done as u128 / of.max(1) as u128) as usize, total);
    let out = super::render(scene, &mapper, window, aovs, &tiles, interrupt);
    stats.phase("render photon", t.elapsed());
    record_tables(scene, &tables, stats);
    Ok(out)
}

/// The point and sun lights of the scene: their light reaches no ray, so their caustics
/// exist only in a caustic map.
pub fn delta_lights(scene: &Scene) -> usize {
    scene.lights.lights.iter().filter(|l| matches!(l, Light::Point { .. } | Light::Sun { .. })).count()
}

fn caustic_decision(scene: &Scene, sharp: &[bool], settings: &PhotonSettings, map: Option<&PhotonMap>, stats: &mut Stats) -> String {
    match map {
        Some(m) => format!("built: {} photons stored of {} shot", m.len(), settings.caustic_photons),
        None if !sharp.iter().any(|&s| s) => "not built: no sharp material".to_string(),
        None if settings.max_depth <= 1 => "not built: direct light only".to_string(),
        None => {
            let delta = delta_lights(scene);
            add(&mut stats.counts.caustics_lost_delta_lights, delta as u64);
            let lost = if delta > 0 { format!("; the caustics of the scene's {delta} point and sun lights are missing (no ray reaches a delta light): set photon.caustic_photons") } else { String::new() };
            format!("not built: photon.caustic_photons = 0 (gather rays through sharp surfaces count the emission of area lights and the environment they reach){lost}")
        }
    }
}
