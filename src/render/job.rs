//! One render of a scene: makes what the chosen integrator needs (VPLs, light tree,
//! bounding variants) and nothing else, runs it, and records every phase in the stats.

use std::time::Instant;

use super::film::{Aov, Film, Window};
use super::integrator::{self, PixelIntegrator, brute::Brute, lightcuts::Lightcuts, mdlc::Mdlc, path::PathTracer};
use super::light::vpl;
use super::lightcuts::cut::{BoundMode, CutSettings};
use super::lightcuts::tree::LightTree;
use super::scene::{BoundsKind, IntegratorKind, Scene};
use super::stats::Stats;
use crate::abi::Variant;

/// Options of one render beyond the scene file.
#[derive(Clone, Copy, Debug, Default)]
pub struct JobOptions {
    pub check_bounds: bool,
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
    }
}

/// Renders `window`; `progress(done, total)` is called as tiles finish.
pub fn render(scene: &Scene, window: Window, aovs: &[Aov], options: &JobOptions, progress: &(dyn Fn(usize, usize) + Sync), stats: &mut Stats) -> Result<Film, String> {
    let kind = scene.render.integrator;
    let vpls = if matches!(kind, IntegratorKind::Brute | IntegratorKind::Lightcuts | IntegratorKind::Mdlc) {
        let t = Instant::now();
        let v = vpl::generate(scene);
        stats.phase("vpls", t.elapsed());
        stats.count("vpls", v.vpls.len() as u64);
        stats.count("vpls_direct", v.direct_count() as u64);
        stats.count("vpls_indirect", (v.vpls.len() - v.direct_count()) as u64);
        Some(v)
    } else {
        None
    };
    let tree;
    let integrator: Box<dyn PixelIntegrator + '_> = match kind {
        IntegratorKind::Path => Box::new(PathTracer::for_scene(scene)),
        IntegratorKind::Brute => Box::new(Brute { vpls: vpls.as_ref().expect("made above") }),
        IntegratorKind::Lightcuts | IntegratorKind::Mdlc => {
            let settings = cut_settings(scene, options);
            let v = vpls.expect("made above");
            let t = Instant::now();
            tree = LightTree::build(v.vpls, v.min_distance, scene.accel.diagonal(), scene.render.seed);
            stats.phase("light tree", t.elapsed());
            stats.count("light_tree_nodes", tree.nodes.len() as u64);
            // s2 is needed by every material whose bound is not hand-written.
            let t = Instant::now();
            let mut seen = std::collections::HashSet::new();
            for m in &scene.materials {
                let needs_s2 = settings.bounds == BoundMode::Interval || m.analytic.is_none();
                if needs_s2 && seen.insert(std::sync::Arc::as_ptr(&m.shader)) {
                    m.shader.prepare(Variant::S2).map_err(|e| format!("{}: JIT error in {}: {}", m.shader.shader().file, e.variant, e.message))?;
                    stats.variant_compiled(&m.shader.shader().file, "s2");
                }
            }
            stats.phase("compile bounds", t.elapsed());
            if kind == IntegratorKind::Mdlc { Box::new(Mdlc { tree: &tree, settings }) } else { Box::new(Lightcuts { tree: &tree, settings }) }
        }
    };
    let t = Instant::now();
    let (film, counters) = integrator::render(scene, integrator.as_ref(), window, aovs, progress);
    stats.phase(&format!("render {}", kind.name()), t.elapsed());
    // s3 compiles on first use: only when some pixel had several gather points.
    let mut seen = std::collections::HashSet::new();
    for m in &scene.materials {
        if seen.insert(std::sync::Arc::as_ptr(&m.shader)) && m.shader.stats(Variant::S3).is_some() {
            stats.variant_compiled(&m.shader.shader().file, "s3");
        }
    }
    counters.record(stats);
    stats.count("pixels", window.pixels() as u64);
    let per_pixel = |n: u64| n as f64 / window.pixels().max(1) as f64;
    stats.value("shadow_rays_per_pixel", per_pixel(counters.shadow_rays));
    stats.value("s1_evals_per_pixel", per_pixel(counters.shader_evals));
    stats.value("s2_evals_per_pixel", per_pixel(counters.bound_evals));
    stats.count("spp", scene.render.spp as u64);
    if scene.camera.has_lens() {
        stats.count("lens_samples", counters.camera_rays);
    }
    Ok(film)
}
