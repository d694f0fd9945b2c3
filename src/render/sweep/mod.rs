//! What accuracy costs in time: renders one scene with lightcuts and/or multidimensional
//! lightcuts (`mdlc`) at several error thresholds and with `brute` (every VPL), and compares
//! each image with a reference (the brute render unless one is given). Both cut integrators
//! read the same `lightcuts` settings (error, max cut, bounds), so their rows compare at equal
//! thresholds and, through the plot, at equal image error. [`run_sweep`] does the renders
//! and returns a [`SweepResult`]; the top-level `report` module turns it into the table, the CSV
//! and the plot. [`convergence`] is the other kind of sweep, for integrators whose accuracy
//! is a count (photons, passes) rather than a threshold, each row beside the path tracer at
//! equal time.
//!
//! Fairness: the scene is loaded once, so every run shares the shaders JIT-compiled at load.
//! A warm-up render of a small crop with each swept integrator runs first (it compiles the
//! bounding variant s2, and s3 for mdlc with several eye rays per pixel, and touches the
//! code and data every run uses) and is not reported. The times reported
//! are the "render <integrator>" phases of [`crate::render::job::render`]; the total adds
//! that job's VPL generation, light tree and bound compilation.

pub mod convergence;

use std::path::PathBuf;
use std::time::Duration;

use glam::Vec3;

use super::film::metrics::{ImageError, compare};
use super::film::{Aov, Film, FilmError, Window};
use super::job::{self, JobOptions, RenderError};
use super::scene::{BoundsKind, IntegratorKind, Scene};
use super::stats::Stats;

/// Why a sweep did not run to the end. The text is the message the command line prints.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("no integrator to sweep (expected lightcuts and/or mdlc)")]
    NoIntegrator,
    #[error("`{}` has no error threshold to sweep (expected lightcuts and/or mdlc)", .0.name())]
    NotSwept(IntegratorKind),
    #[error("`{}` is listed twice among the swept integrators", .0.name())]
    Twice(IntegratorKind),
    #[error("no values of `{0}` to sweep")]
    NoValues(String),
    #[error("the path tracer is swept: there is no other path render to put beside it (use --no-equal-time)")]
    PathBesidePath,
    #[error("`{0}`: a swept key or value may hold only letters, digits and `._+-` (it names the EXR files), and may not start with `.`")]
    NotPlain(String),
    #[error("`{0}` changes the image size, and every render of a sweep is compared with one reference: set it with --set")]
    ImageSize(String),
    #[error("`{0}` is set by the sweep (the swept integrator is --integrator, the path renders are its own): sweep another key")]
    SetBySweep(String),
    #[error("`{key}` is set by {flag} for every render: drop {flag} to sweep it")]
    SetByFlag { key: String, flag: &'static str },
    #[error("--reference-spp {0}: the path reference needs at least 1 sample per pixel and at most 2^24 = {max}", max = crate::render::sampling::MAX_SPP)]
    ReferenceSpp(u32),
    #[error("no error thresholds to sweep")]
    NoThresholds,
    #[error("error threshold {0}: must be a finite number >= 0")]
    BadThreshold(f32),
    #[error("error threshold {0}: duplicate value (each threshold is rendered once)")]
    DuplicateThreshold(f32),
    #[error("`{key}={value}`: duplicate value (each value of the swept key is rendered once)")]
    DuplicateValue { key: String, value: String },
    #[error("the reference has {pixels} pixels but the scene renders {width}x{height}")]
    ReferenceSize { pixels: usize, width: u32, height: u32 },
    #[error("{}: cannot create the directory: {source}", .dir.display())]
    CreateDir { dir: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Film(#[from] FilmError),
}

#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The integrators whose thresholds are swept, in this order: `Lightcuts` and/or `Mdlc`.
    pub integrators: Vec<IntegratorKind>,
    /// Error thresholds, rendered in this order (after brute) for each swept integrator.
    pub errors: Vec<f32>,
    /// The reference image (linear RGB, the scene's full size); `None`: the brute render.
    pub reference: Option<Vec<Vec3>>,
    /// Where the reference came from, for the report.
    pub reference_name: Option<String>,
    /// Renders of each setting; the fastest render phase is reported.
    pub repeat: u32,
    /// A discarded render of a small crop with each swept integrator before the measured ones.
    pub warm_up: bool,
    /// Relative error above which a pixel counts as off (the "% pixels above" column).
    pub threshold: f64,
    /// Reference luminance below which a pixel's relative error is not taken.
    pub floor: f32,
    /// Where each render's EXR goes (`None`: not written).
    pub exr_dir: Option<PathBuf>,
    /// The command line, shown in the report.
    pub command: Option<String>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions { integrators: vec![IntegratorKind::Lightcuts], errors: vec![0.005, 0.01, 0.02, 0.05, 0.1], reference: None, reference_name: None, repeat: 1, warm_up: true, threshold: 0.02, floor: 1e-3, exr_dir: None, command: None }
    }
}

/// One render of the sweep.
#[derive(Clone, Debug)]
pub struct SweepRow {
    pub integrator: IntegratorKind,
    /// The error threshold (`None` for brute).
    pub error: Option<f32>,
    /// The "render <integrator>" phase (fastest of the repeats), seconds.
    pub render_seconds: f64,
    /// The whole job: VPLs, light tree, bound compilation and render, seconds.
    pub total_seconds: f64,
    /// Brute's render time over this one's.
    pub speedup: f64,
    /// Lightcuts: lights per gather point; mdlc: (gather node, light node) pairs per pixel
    /// cut over several gather points, lights per pixel with a single one.
    pub cut_size_mean: Option<f64>,
    pub max_cut_fraction: Option<f64>,
    pub shadow_rays_per_pixel: f64,
    pub s1_per_pixel: f64,
    /// Bound evaluations: s2, and for mdlc s3 too (one counter for both).
    pub s2_per_pixel: f64,
    /// Against the reference.
    pub image_error: ImageError,
    pub exr: Option<PathBuf>,
}

impl SweepRow {
    /// The threshold (the integrator's name for brute): what the plot writes beside a point of
    /// its integrator's line.
    pub fn label(&self) -> String {
        match self.error {
            Some(e) => format!("{e}"),
            None => self.integrator.name().to_string(),
        }
    }
}

#[derive(Clone, Debug)]
pub struct SweepResult {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub vpls: u64,
    pub vpls_direct: u64,
    pub bounds: BoundsKind,
    pub max_cut: u32,
    pub threads: usize,
    /// `None`: the brute row is the reference.
    pub reference_name: Option<String>,
    pub warm_up_seconds: Option<f64>,
    /// The warm-up compiled s3 (mdlc with several eye rays per pixel, and a material
    /// bounded by its shader).
    pub warm_up_s3: bool,
    pub repeat: u32,
    pub threshold: f64,
    pub floor: f32,
    pub command: Option<String>,
    /// The swept integrators, in the order given.
    pub integrators: Vec<IntegratorKind>,
    /// Brute first, then each swept integrator in turn, at the thresholds in the order given.
    pub rows: Vec<SweepRow>,
}

impl SweepResult {
    pub fn brute(&self) -> Option<&SweepRow> {
        self.rows.iter().find(|r| r.integrator == IntegratorKind::Brute)
    }

    pub fn has_mdlc(&self) -> bool {
        self.integrators.contains(&IntegratorKind::Mdlc)
    }

    /// `lightcuts`, `lightcuts and mdlc`, ...
    pub fn swept_names(&self) -> String {
        let names: Vec<&str> = self.integrators.iter().map(|k| k.name()).collect();
        match names.split_last() {
            Some((last, [])) => last.to_string(),
            Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
            None => String::new(),
        }
    }
}

fn seconds(d: Duration) -> f64 {
    d.as_secs_f64()
}

struct Run {
    film: Film,
    render_seconds: f64,
    total_seconds: f64,
    stats: Stats,
}

/// One setting, `repeat` times; keeps the fastest render phase (the images are the same:
/// renders are deterministic).
fn run_one(scene: &Scene, repeat: u32, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Run, RenderError> {
    let window = Window::full(scene.render.width, scene.render.height);
    let aovs: &[Aov] = if is_swept(scene.render.integrator) { &[Aov::CutSize] } else { &[] };
    let phase = format!("render {}", scene.render.integrator.name());
    let mut best: Option<Run> = None;
    for _ in 0..repeat.max(1) {
        let mut stats = Stats::default();
        let film = job::render(scene, window, aovs, &JobOptions::default(), progress, &mut stats)?;
        let render_seconds = stats.phase_seconds(&phase);
        let total_seconds = stats.total_phase_seconds();
        if best.as_ref().is_none_or(|b| render_seconds < b.render_seconds) {
            best = Some(Run { film, render_seconds, total_seconds, stats });
        }
    }
    Ok(best.expect("at least one run"))
}

/// The integrators that have an error threshold to sweep.
fn is_swept(kind: IntegratorKind) -> bool {
    matches!(kind, IntegratorKind::Lightcuts | IntegratorKind::Mdlc)
}

/// The swept error thresholds: at least one, each finite, >= 0 and given once.
pub fn check_thresholds(errors: &[f32]) -> Result<(), SweepError> {
    if errors.is_empty() {
        return Err(SweepError::NoThresholds);
    }
    if let Some(e) = errors.iter().find(|e| !(**e >= 0.0 && e.is_finite())) {
        return Err(SweepError::BadThreshold(*e));
    }
    // A threshold given twice named the same EXR twice, and was refused as an overwrite.
    if let Some((_, e)) = errors.iter().enumerate().find(|(i, e)| errors[..*i].contains(e)) {
        return Err(SweepError::DuplicateThreshold(*e));
    }
    Ok(())
}

/// Renders brute, then each of `options.integrators` at each of `options.errors`, on `scene`
/// (whose `render.integrator` and `lightcuts.error` it changes and puts back). `log` gets one
/// line per render; `progress(done, total)` the tiles of the current one.
pub fn run_sweep(scene: &mut Scene, options: &SweepOptions, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<SweepResult, SweepError> {
    if options.integrators.is_empty() {
        return Err(SweepError::NoIntegrator);
    }
    if let Some(k) = options.integrators.iter().find(|k| !is_swept(**k)) {
        return Err(SweepError::NotSwept(*k));
    }
    if let Some((_, k)) = options.integrators.iter().enumerate().find(|(i, k)| options.integrators[..*i].contains(k)) {
        return Err(SweepError::Twice(*k));
    }
    check_thresholds(&options.errors)?;
    let (w, h) = (scene.render.width, scene.render.height);
    if let Some(r) = &options.reference
        && r.len() != (w as usize) * (h as usize)
    {
        return Err(SweepError::ReferenceSize { pixels: r.len(), width: w, height: h });
    }
    if let Some(dir) = &options.exr_dir {
        std::fs::create_dir_all(dir).map_err(|source| SweepError::CreateDir { dir: dir.clone(), source })?;
    }
    let saved = (scene.render.integrator, scene.lightcuts.error);
    let result = sweep(scene, options, log, progress);
    (scene.render.integrator, scene.lightcuts.error) = saved;
    result
}

/// The file name of one run's EXR in the output directory: `brute.exr`, `lightcuts-0.01.exr`.
pub fn exr_name(kind: IntegratorKind, error: Option<f32>) -> String {
    match error {
        Some(e) => format!("{}-{e}.exr", kind.name()),
        None => format!("{}.exr", kind.name()),
    }
}

fn sweep(scene: &mut Scene, options: &SweepOptions, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<SweepResult, SweepError> {
    let (w, h) = (scene.render.width, scene.render.height);
    let pixels = (w as f64) * (h as f64);
    let quiet = |_: usize, _: usize| {};

    let mut warm_up_seconds = None;
    let mut warm_up_s3 = false;
    if options.warm_up {
        let (cw, ch) = (w.min(16), h.min(16));
        let (x0, y0) = ((w - cw) / 2, (h - ch) / 2);
        let window = Window { x0, y0, x1: x0 + cw, y1: y0 + ch };
        scene.lightcuts.error = options.errors.iter().copied().fold(0.0, f32::max);
        let t = std::time::Instant::now();
        for &kind in &options.integrators {
            scene.render.integrator = kind;
            let mut stats = Stats::default();
            job::render(scene, window, &[], &JobOptions::default(), &quiet, &mut stats)?;
            warm_up_s3 |= stats.compiled("s3");
        }
        warm_up_seconds = Some(seconds(t.elapsed()));
        let names: Vec<&str> = options.integrators.iter().map(|k| k.name()).collect();
        log(&format!("warm-up: {} on a {cw}x{ch} crop, {:.2} s", names.join(", "), warm_up_seconds.unwrap_or(0.0)));
    }

    let mut settings: Vec<(IntegratorKind, Option<f32>)> = vec![(IntegratorKind::Brute, None)];
    for &kind in &options.integrators {
        settings.extend(options.errors.iter().map(|&e| (kind, Some(e))));
    }
    let mut runs = Vec::new();
    for (kind, error) in settings {
        scene.render.integrator = kind;
        if let Some(e) = error {
            scene.lightcuts.error = e;
        }
        let what = match error {
            Some(e) => format!("{} error {e}", kind.name()),
            None => kind.name().to_string(),
        };
        log(&format!("rendering {what} ({w}x{h}, {} spp)...", scene.render.spp));
        let run = run_one(scene, options.repeat, progress)?;
        log(&format!("  {what}: render {:.2} s, total {:.2} s", run.render_seconds, run.total_seconds));
        runs.push((kind, error, run));
    }

    let reference: &[Vec3] = match &options.reference {
        Some(r) => r,
        None => &runs[0].2.film.rgb,
    };
    let brute_seconds = runs[0].2.render_seconds;
    let mut rows = Vec::new();
    for (kind, error, run) in &runs {
        let exr = match &options.exr_dir {
            Some(dir) => {
                let path = dir.join(exr_name(*kind, *error));
                super::film::exr::write(&path, &run.film)?;
                Some(path)
            }
            None => None,
        };
        let counts = &run.stats.counts;
        let per_pixel = |n: Option<u64>| n.unwrap_or(0) as f64 / pixels;
        rows.push(SweepRow {
            integrator: *kind,
            error: *error,
            render_seconds: run.render_seconds,
            total_seconds: run.total_seconds,
            speedup: if run.render_seconds > 0.0 { brute_seconds / run.render_seconds } else { f64::INFINITY },
            cut_size_mean: run.stats.values.cut_size_mean,
            max_cut_fraction: run.stats.values.max_cut_fraction,
            shadow_rays_per_pixel: per_pixel(counts.shadow_rays),
            s1_per_pixel: per_pixel(counts.shader_evals_s1),
            s2_per_pixel: per_pixel(counts.shader_evals_s2),
            image_error: compare(&run.film.rgb, reference, options.threshold, options.floor),
            exr,
        });
    }
    let first = &runs[0].2.stats;
    Ok(SweepResult {
        scene: scene.path.display().to_string(),
        width: w,
        height: h,
        spp: scene.render.spp,
        vpls: first.counts.vpls.unwrap_or(0),
        vpls_direct: first.counts.vpls_direct.unwrap_or(0),
        bounds: scene.lightcuts.bounds,
        max_cut: scene.lightcuts.max_cut,
        threads: rayon::current_num_threads(),
        reference_name: options.reference.as_ref().map(|_| options.reference_name.clone().unwrap_or_else(|| "the given reference".into())),
        warm_up_seconds,
        warm_up_s3,
        repeat: options.repeat.max(1),
        threshold: options.threshold,
        floor: options.floor,
        command: options.command.clone(),
        integrators: options.integrators.clone(),
        rows,
    })
}
