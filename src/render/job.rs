//! One render of a scene: makes what the chosen integrator needs (VPLs, light tree,
//! bounding variants) and nothing else, runs it, and records every phase in the stats.
//! Every bounding variant the integrator will call is compiled here, before the first
//! pixel, so one that does not compile fails the render with the shader's file and the JIT
//! error instead of turning into a bound during it.

use std::collections::HashSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::budget::{BudgetError, MemoryBudget};
use super::film::{Aov, Film, FilmError, Window};
use super::integrator::lightcuts::cut::{BoundMode, CutSettings};
use super::integrator::lightcuts::tree::{LightTree, Node, RepDraws};
use super::light::vpl::Vpl;
use super::integrator::{self, PixelIntegrator, brute::Brute, lightcuts::Lightcuts, mdlc::Mdlc, path::PathTracer};
use super::material::{Material, VariantError};
use super::scene::{BoundsKind, BsdfSampling, GatherBounds, IntegratorKind, Representatives, Scene, SceneError};
use super::stats::{RenderCounters, Stats, add};
use crate::abi::Variant;

/// Why a render did not happen or its image was not written. The text is the message the
/// command line prints.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A bounding variant the integrator needs does not compile.
    #[error(transparent)]
    Variant(#[from] VariantError),
    #[error(transparent)]
    Film(#[from] FilmError),
    #[error(transparent)]
    Budget(#[from] BudgetError),
    /// The caller's interrupt flag was set during the render (look's pass under way when a
    /// change arrives); the image is incomplete and not returned.
    #[error("the render was interrupted")]
    Interrupted,
}

/// Options of one render beyond the scene file.
#[derive(Clone, Copy, Debug, Default)]
pub struct JobOptions<'a> {
    pub check_bounds: bool,
    /// When set, the render stops at its next tile and returns [`RenderError::Interrupted`].
    pub interrupt: Option<&'a AtomicBool>,
}

impl JobOptions<'_> {
    /// Whether the caller's interrupt flag is set.
    fn interrupted(&self) -> bool {
        self.interrupt.is_some_and(|i| i.load(Ordering::Relaxed))
    }
}

pub fn cut_settings(scene: &Scene, options: &JobOptions) -> CutSettings {
    CutSettings {
        error: scene.lightcuts.error,
        max_cut: scene.lightcuts.max_cut,
        bounds: match scene.lightcuts.bounds {
            BoundsKind::Interval => BoundMode::Interval,
            BoundsKind::Analytic => BoundMode::Analytic,
        },
        check_bounds: options.check_bounds,
        spread: scene.lightcuts.spread,
        pixel_draws: scene.lightcuts.representatives == Representatives::Pixel,
        gather_hulls: scene.lightcuts.gather_bounds == GatherBounds::Hulls,
    }
}

/// Runs `compile` (named `name` in the stats) for every shader that some material bounds
/// with its shader, once per shader, and lists each in the stats.
fn prepare(scene: &Scene, mode: BoundMode, name: &str, compile: impl Fn(&Material) -> Result<(), VariantError>, stats: &mut Stats) -> Result<(), VariantError> {
    prepare_if(scene, mode, name, |_| true, compile, stats)
}

/// [`prepare`] for the materials `wanted` accepts.
fn prepare_if(scene: &Scene, mode: BoundMode, name: &str, wanted: impl Fn(&Material) -> bool, compile: impl Fn(&Material) -> Result<(), VariantError>, stats: &mut Stats) -> Result<(), VariantError> {
    let mut seen = HashSet::new();
    for m in &scene.materials {
        if mode.bounds_with_shader(m) && wanted(m) && seen.insert(Arc::as_ptr(&m.shader)) {
            compile(m)?;
            stats.variant_compiled(&m.shader.shader().file, name);
        }
    }
    Ok(())
}

/// The bounding variants the integrators call: s2 for unit inputs (`JitShader::bound_s2_unit`:
/// the photon mapper's importance functions, and the cut integrators' single receivers:
/// lightcuts' shading points, mdlc's gather leaves) and s2 (the path tracer's probe, and
/// points without unit directions); for mdlc with several eye rays per pixel, the cluster
/// split's functions for its gather clusters. With `gather_bounds = "boxes"`, s2 for single
/// receivers and s3 for mdlc's clusters instead. The path tracer's bounds sampling builds
/// over the cluster of each pixel's hits. The view-binned importance tables
/// (`render.view_tables`) of the photon mapper and of the path tracer's bounds sampling take
/// s3 for unit inputs, for the shaders `ir::invariance` accepts.
fn prepare_bounds(scene: &Scene, kind: IntegratorKind, mode: BoundMode, stats: &mut Stats) -> Result<(), VariantError> {
    let t = Instant::now();
    prepare(scene, mode, Variant::S2.name(), |m| m.prepare(Variant::S2), stats)?;
    if kind == IntegratorKind::Path {
        prepare(scene, mode, "cluster", Material::prepare_cluster, stats)?;
    }
    let cuts = matches!(kind, IntegratorKind::Lightcuts | IntegratorKind::Mdlc);
    if kind == IntegratorKind::Photon || (cuts && scene.lightcuts.gather_bounds == GatherBounds::Hulls) {
        // Importance functions, and the cuts' single receivers (`CutSettings::gather_hulls`).
        prepare(scene, mode, "s2-unit", Material::prepare_s2_unit, stats)?;
    }
    if scene.render.view_tables && (kind == IntegratorKind::Photon || (kind == IntegratorKind::Path && scene.render.bsdf_sampling == BsdfSampling::Bounds)) {
        // The view-binned importance tables' bins, for the shaders that allow them.
        prepare_if(scene, mode, "s3-unit", Material::is_rotation_invariant, Material::prepare_s3_unit, stats)?;
    }
    if kind == IntegratorKind::Mdlc && scene.render.spp > 1 {
        if scene.lightcuts.gather_bounds == GatherBounds::Hulls {
            prepare(scene, mode, "cluster", Material::prepare_cluster, stats)?;
        } else {
            prepare(scene, mode, Variant::S3.name(), |m| m.prepare(Variant::S3), stats)?;
        }
    }
    stats.phase("compile bounds", t.elapsed());
    Ok(())
}

/// Renders `window`; `progress(done, total)` is called as tiles finish.
/// Refuses a render whose film or VPLs (with their light tree) would not fit the memory
/// budget, before allocating them.
fn check_memory(scene: &Scene, window: Window, aovs: &[Aov], budget: &MemoryBudget) -> Result<(), BudgetError> {
    let channels: usize = aovs.iter().map(|a| a.channels().len()).sum();
    // The film, and its copy into the EXR's channels when it is written.
    let pixel_bytes = 2 * (std::mem::size_of::<glam::Vec3>() + 4 * channels);
    budget.check(format!("{}: the film ({} pixels with {} AOV channels)", scene.path.display(), window.pixels(), channels), window.pixels() as u128, pixel_bytes as u128)?;
    let kind = scene.render.integrator;
    if matches!(kind, IntegratorKind::Brute | IntegratorKind::Lightcuts | IntegratorKind::Mdlc) {
        let v = scene.vpl_settings();
        let count = v.direct as u128 + scene.lights.lights.len() as u128 + v.indirect_paths as u128 * v.max_depth.saturating_sub(1) as u128;
        let tree = if kind == IntegratorKind::Brute { 0 } else { 2 * std::mem::size_of::<Node>() + RepDraws::BYTES_PER_LIGHT };
        budget.check(format!("{}: {count} VPLs (vpl.direct {}, {} lights, vpl.indirect {} paths of up to {} VPLs each){}", scene.path.display(), v.direct, scene.lights.lights.len(), v.indirect_paths, v.max_depth.saturating_sub(1), if tree > 0 { " and their light tree" } else { "" }), count, (std::mem::size_of::<Vpl>() + tree) as u128)?;
    }
    Ok(())
}

pub fn render(scene: &Scene, window: Window, aovs: &[Aov], options: &JobOptions, progress: &(dyn Fn(usize, usize) + Sync), stats: &mut Stats) -> Result<Film, RenderError> {
    let kind = scene.render.integrator;
    check_memory(scene, window, aovs, &MemoryBudget::of_machine())?;
    if kind == IntegratorKind::Photon {
        // Photon tracing and the render record their own phases (maps, passes).
        prepare_bounds(scene, kind, BoundMode::Interval, stats)?;
        let (film, counters) = integrator::photon::render(scene, window, aovs, &MemoryBudget::of_machine(), progress, options.interrupt, stats)?;
        if options.interrupted() {
            return Err(RenderError::Interrupted);
        }
        record_render(scene, window, &counters, stats);
        return Ok(film);
    }
    let vpls = if matches!(kind, IntegratorKind::Brute | IntegratorKind::Lightcuts | IntegratorKind::Mdlc) {
        let t = Instant::now();
        let v = scene.vpls();
        stats.phase("vpls", t.elapsed());
        add(&mut stats.counts.vpls, v.vpls.len() as u64);
        add(&mut stats.counts.vpls_direct, v.direct_count() as u64);
        add(&mut stats.counts.vpls_indirect, (v.vpls.len() - v.direct_count()) as u64);
        Some(v)
    } else {
        None
    };
    let tree;
    let integrator: Box<dyn PixelIntegrator + '_> = match kind {
        IntegratorKind::Path => {
            if scene.render.bsdf_sampling == BsdfSampling::Bounds {
                prepare_bounds(scene, kind, BoundMode::Interval, stats)?;
            }
            let path = PathTracer::for_scene(scene);
            if scene.render.bsdf_sampling == BsdfSampling::Bounds {
                add(&mut stats.counts.bounds_sampled_materials, path.bounds_sampled.iter().filter(|&&b| b).count() as u64);
            }
            Box::new(path)
        }
        IntegratorKind::Photon => unreachable!("photon renders return above"),
        IntegratorKind::Brute => Box::new(Brute { vpls: vpls.as_ref().expect("made above") }),
        IntegratorKind::Lightcuts | IntegratorKind::Mdlc => {
            let settings = cut_settings(scene, options);
            let v = vpls.expect("made above");
            let t = Instant::now();
            tree = LightTree::build(v.vpls, v.min_distance, scene.accel.diagonal(), scene.render.seed);
            stats.phase("light tree", t.elapsed());
            add(&mut stats.counts.light_tree_nodes, tree.nodes.len() as u64);
            prepare_bounds(scene, kind, settings.bounds, stats)?;
            if kind == IntegratorKind::Mdlc { Box::new(Mdlc { tree: &tree, settings }) } else { Box::new(Lightcuts { tree: &tree, settings }) }
        }
    };
    let t = Instant::now();
    let (film, counters) = integrator::render(scene, integrator.as_ref(), window, aovs, progress, options.interrupt);
    if options.interrupted() {
        return Err(RenderError::Interrupted);
    }
    stats.phase(&format!("render {}", kind.name()), t.elapsed());
    record_render(scene, window, &counters, stats);
    Ok(film)
}

/// The counters of the render and the per-pixel values derived from them.
fn record_render(scene: &Scene, window: Window, counters: &RenderCounters, stats: &mut Stats) {
    counters.record(stats);
    add(&mut stats.counts.pixels, window.pixels() as u64);
    let per_pixel = |n: u64| n as f64 / window.pixels().max(1) as f64;
    stats.values.shadow_rays_per_pixel = Some(per_pixel(counters.shadow_rays));
    stats.values.s1_evals_per_pixel = Some(per_pixel(counters.shader_evals));
    stats.values.s2_evals_per_pixel = Some(per_pixel(counters.bound_evals));
    add(&mut stats.counts.spp, scene.render.spp as u64);
    if scene.camera.has_lens() {
        add(&mut stats.counts.lens_samples, counters.camera_rays);
    }
}
