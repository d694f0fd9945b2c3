//! What accuracy costs in time: renders one scene with lightcuts and/or multidimensional
//! lightcuts (`mdlc`) at several error thresholds and with `brute` (every VPL), and compares
//! each image with a reference (the brute render unless one is given). Both cut integrators
//! read the same `lightcuts` settings (error, max cut, bounds), so their rows compare at equal
//! thresholds and, through the plot, at equal image error. [`run_sweep`] does the renders;
//! [`markdown`], [`csv`] and [`plot`] turn the result into a table and a picture;
//! [`write_outputs`] writes them all.
//!
//! Fairness: the scene is loaded once, so every run shares the shaders JIT-compiled at load.
//! A warm-up render of a small crop with each swept integrator runs first (it compiles the
//! bounding variant s2, and s3 for mdlc when the crop has pixels with several gather points,
//! and touches the code and data every run uses) and is not reported. The times reported
//! are the "render <integrator>" phases of [`crate::render::job::render`]; the total adds
//! that job's VPL generation, light tree and bound compilation.

use std::path::{Path, PathBuf};
use std::time::Duration;

use glam::Vec3;

use super::film::metrics::{ImageError, compare};
use super::film::{Aov, Film, Window};
use super::job::{self, JobOptions};
use super::scene::{BoundsKind, IntegratorKind, Scene};
use super::stats::Stats;

/// The font of the plot's text, embedded so that no system font is needed
/// (assets/fonts/LICENSE-DejaVu.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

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
    /// The warm-up left s3 compiled (mdlc, with pixels of several gather points in the crop).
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

    fn has_mdlc(&self) -> bool {
        self.integrators.contains(&IntegratorKind::Mdlc)
    }

    /// `lightcuts`, `lightcuts and mdlc`, ...
    fn swept_names(&self) -> String {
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
fn run_one(scene: &Scene, repeat: u32, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Run, String> {
    let window = Window::full(scene.render.width, scene.render.height);
    let aovs: &[Aov] = if is_swept(scene.render.integrator) { &[Aov::CutSize] } else { &[] };
    let phase = format!("render {}", scene.render.integrator.name());
    let mut best: Option<Run> = None;
    for _ in 0..repeat.max(1) {
        let mut stats = Stats::default();
        let film = job::render(scene, window, aovs, &JobOptions::default(), progress, &mut stats)?;
        let render_seconds = stats.phases.iter().filter(|(n, _)| *n == phase).map(|(_, t)| seconds(*t)).sum();
        let total_seconds = stats.phases.iter().map(|(_, t)| seconds(*t)).sum();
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

/// Renders brute, then each of `options.integrators` at each of `options.errors`, on `scene`
/// (whose `render.integrator` and `lightcuts.error` it changes and puts back). `log` gets one
/// line per render; `progress(done, total)` the tiles of the current one.
pub fn run_sweep(scene: &mut Scene, options: &SweepOptions, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<SweepResult, String> {
    if options.integrators.is_empty() {
        return Err("no integrator to sweep (expected lightcuts and/or mdlc)".into());
    }
    if let Some(k) = options.integrators.iter().find(|k| !is_swept(**k)) {
        return Err(format!("`{}` has no error threshold to sweep (expected lightcuts and/or mdlc)", k.name()));
    }
    if let Some((_, k)) = options.integrators.iter().enumerate().find(|(i, k)| options.integrators[..*i].contains(k)) {
        return Err(format!("`{}` is listed twice among the swept integrators", k.name()));
    }
    if options.errors.is_empty() {
        return Err("no error thresholds to sweep".into());
    }
    if let Some(e) = options.errors.iter().find(|e| !(**e >= 0.0 && e.is_finite())) {
        return Err(format!("error threshold {e}: must be a non-negative number"));
    }
    let (w, h) = (scene.render.width, scene.render.height);
    if let Some(r) = &options.reference
        && r.len() != (w as usize) * (h as usize)
    {
        return Err(format!("the reference has {} pixels but the scene renders {w}x{h}", r.len()));
    }
    if let Some(dir) = &options.exr_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the directory: {e}", dir.display()))?;
    }
    let saved = (scene.render.integrator, scene.lightcuts.error);
    let result = sweep(scene, options, log, progress);
    (scene.render.integrator, scene.lightcuts.error) = saved;
    result
}

fn sweep(scene: &mut Scene, options: &SweepOptions, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<SweepResult, String> {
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
        // mdlc compiles s3 inside its render, at the first pixel with several gather points.
        for &kind in &options.integrators {
            scene.render.integrator = kind;
            let mut stats = Stats::default();
            job::render(scene, window, &[], &JobOptions::default(), &quiet, &mut stats)?;
            warm_up_s3 |= stats.variants.iter().any(|(_, v)| v == "s3");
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
                let name = match error {
                    Some(e) => format!("{}-{e}.exr", kind.name()),
                    None => format!("{}.exr", kind.name()),
                };
                let path = dir.join(name);
                super::film::exr::write(&path, &run.film)?;
                Some(path)
            }
            None => None,
        };
        let count = |k: &str| run.stats.counts.get(k).copied().unwrap_or(0) as f64;
        rows.push(SweepRow {
            integrator: *kind,
            error: *error,
            render_seconds: run.render_seconds,
            total_seconds: run.total_seconds,
            speedup: if run.render_seconds > 0.0 { brute_seconds / run.render_seconds } else { f64::INFINITY },
            cut_size_mean: run.stats.values.get("cut_size_mean").copied(),
            max_cut_fraction: run.stats.values.get("max_cut_fraction").copied(),
            shadow_rays_per_pixel: count("shadow_rays") / pixels,
            s1_per_pixel: count("shader_evals_s1") / pixels,
            s2_per_pixel: count("shader_evals_s2") / pixels,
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
        vpls: first.counts.get("vpls").copied().unwrap_or(0),
        vpls_direct: first.counts.get("vpls_direct").copied().unwrap_or(0),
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

fn bounds_name(b: BoundsKind) -> &'static str {
    match b {
        BoundsKind::Interval => "interval",
        BoundsKind::Analytic => "analytic",
    }
}

fn sci(v: f64) -> String {
    if v == 0.0 { "0".into() } else { format!("{v:.3e}") }
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "—".to_string(), f)
}

/// The table alone (GitHub Markdown).
pub fn markdown_table(r: &SweepResult) -> String {
    let pct = 100.0 * r.threshold;
    // mdlc's bound evaluations are s2 and s3 in one counter.
    let bounds = if r.has_mdlc() { "s2 + s3 evals / px" } else { "s2 evals / px" };
    let mut s = format!(
        "| integrator | error threshold | render (s) | total (s) | speed-up vs brute | mean cut size | max-cut fraction | shadow rays / px | s1 evals / px | {bounds} | RMSE | mean relative error | % pixels > {pct}% rel. error |\n|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n"
    );
    for row in &r.rows {
        let e = &row.image_error;
        s += &format!(
            "| {} | {} | {:.3} | {:.3} | {:.2}× | {} | {} | {:.1} | {:.1} | {:.1} | {} | {} | {:.2} |\n",
            row.integrator.name(),
            row.error.map_or_else(|| "—".to_string(), |e| format!("{e}")),
            row.render_seconds,
            row.total_seconds,
            row.speedup,
            opt(row.cut_size_mean, |v| format!("{v:.1}")),
            opt(row.max_cut_fraction, |v| format!("{:.2}%", 100.0 * v)),
            row.shadow_rays_per_pixel,
            row.s1_per_pixel,
            row.s2_per_pixel,
            sci(e.rmse),
            sci(e.mean_relative),
            100.0 * e.fraction_above,
        );
    }
    s
}

/// The report: what was rendered and how it was measured, then the table.
pub fn markdown(r: &SweepResult) -> String {
    let long: Vec<&str> = r.integrators.iter().map(|k| if *k == IntegratorKind::Mdlc { "multidimensional lightcuts (mdlc)" } else { k.name() }).collect();
    let what = long.join(" and ");
    let what = what.get(..1).map_or(String::new(), str::to_uppercase) + what.get(1..).unwrap_or("");
    let mut s = format!("# {what} accuracy/time sweep: {}\n\n", r.scene);
    if let Some(c) = &r.command {
        s += &format!("```\n{c}\n```\n\n");
    }
    s += &format!(
        "- {}x{} pixels, {} spp, {} VPLs ({} direct, {} indirect), the same VPLs for every row; {} bounds `{}`, max cut {}; {} render thread{}.\n",
        r.width,
        r.height,
        r.spp,
        r.vpls,
        r.vpls_direct,
        r.vpls - r.vpls_direct,
        if r.has_mdlc() { "lightcuts and mdlc share the lightcuts settings:" } else { "lightcuts" },
        bounds_name(r.bounds),
        r.max_cut,
        r.threads,
        if r.threads == 1 { "" } else { "s" }
    );
    let possessive: Vec<String> = r.integrators.iter().map(|k| if k.name().ends_with('s') { format!("{}'", k.name()) } else { format!("{}'s", k.name()) }).collect();
    let possessive = match possessive.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
    };
    s += &match &r.reference_name {
        Some(n) => format!("- Reference: {n}. The brute row's error is what the VPL approximation itself costs.\n"),
        None => format!(
            "- Reference: the brute render (every VPL at every gather point), so its own error is 0 by construction and {possessive} error {} the cut approximation alone.\n",
            if r.integrators.len() > 1 { "is in each case" } else { "is" }
        ),
    };
    let phases: Vec<String> = r.integrators.iter().chain(std::iter::once(&IntegratorKind::Brute)).map(|k| format!("`render {}`", k.name())).collect();
    s += &format!(
        "- Times: wall clock of the {} phase{}; total adds the job's VPL generation, light tree and s2 compilation. Speed-up is brute's render time over the row's.\n",
        phases.join(" / "),
        if r.repeat > 1 { format!(", the fastest of {} runs", r.repeat) } else { String::new() }
    );
    // One eye ray per pixel: mdlc is lightcuts, and never needs s3.
    let s3 = r.has_mdlc() && r.spp > 1;
    s += &match (r.warm_up_seconds, r.integrators.as_slice()) {
        (Some(t), [IntegratorKind::Lightcuts]) => format!("- The scene was loaded once, so every row shares the shaders JIT-compiled at load; a discarded warm-up lightcuts render of a small crop ({t:.2} s) ran first and compiled s2, so no row pays for compilation.\n"),
        (Some(t), _) => format!(
            "- The scene was loaded once, so every row shares the shaders JIT-compiled at load; discarded warm-up renders of a small crop with {} ({t:.2} s in all) ran first and compiled s2{}.\n",
            r.swept_names(),
            match (s3, r.warm_up_s3) {
                (true, true) => " and s3 (mdlc compiles it at the first pixel with several gather points), so no row pays for compilation",
                (true, false) => " but not s3 (no crop pixel had several gather points), so the first mdlc row's render time includes compiling s3",
                (false, _) => ", so no row pays for compilation",
            }
        ),
        (None, _) => format!(
            "- The scene was loaded once, so every row shares the shaders JIT-compiled at load; no warm-up ran, so the first {} row's total includes compiling s2{}.\n",
            r.integrators.first().map_or("", |k| k.name()),
            if s3 { ", and the first mdlc row's render time includes compiling s3 (mdlc compiles it lazily, while rendering)" } else { "" }
        ),
    };
    if r.has_mdlc() {
        s += "- mdlc cuts all of a pixel's gather points at once: its cut size counts (gather node, light node) pairs per pixel (a pixel with a single gather point is a plain lightcut and counts lights), lightcuts' counts lights per gather point, so equal cut sizes are not equal work. mdlc's bound evaluations (s2 + s3 column) are s2 and s3 together, one counter.\n";
    }
    s += &format!(
        "- Errors against the reference: RMSE over pixels and channels; relative error |ΔY| / Y of luminance per pixel, over pixels whose reference luminance exceeds {}; the last column counts pixels above {} relative error.\n\n",
        r.floor, r.threshold
    );
    s += &markdown_table(r);
    s
}

/// One line per row; empty fields where a value does not apply (brute's threshold and cuts).
/// `s2_evals_per_pixel` counts s3 evaluations too on mdlc's lines.
pub fn csv(r: &SweepResult) -> String {
    let mut s = String::from("integrator,error_threshold,render_seconds,total_seconds,speedup,cut_size_mean,max_cut_fraction,shadow_rays_per_pixel,s1_evals_per_pixel,s2_evals_per_pixel,rmse,mean_relative_error,fraction_above_threshold,threshold\n");
    let o = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for row in &r.rows {
        let e = &row.image_error;
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            row.integrator.name(),
            row.error.map_or(String::new(), |e| e.to_string()),
            row.render_seconds,
            row.total_seconds,
            row.speedup,
            o(row.cut_size_mean),
            o(row.max_cut_fraction),
            row.shadow_rays_per_pixel,
            row.s1_per_pixel,
            row.s2_per_pixel,
            e.rmse,
            e.mean_relative,
            e.fraction_above,
            r.threshold
        );
    }
    s
}

fn register_font() -> Result<(), String> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err("the embedded plot font does not load".into()) }
}

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (960, 640);

/// Render time (x, log) against image error (y, log): RMSE and mean relative error of each
/// swept integrator (lightcuts solid blue/orange, mdlc dashed green/purple), points labelled
/// with their thresholds, brute marked. Returns 8-bit RGB, `PLOT_SIZE`.
pub fn plot(r: &SweepResult) -> Result<Vec<u8>, String> {
    use plotters::prelude::*;
    register_font()?;
    let (width, height) = PLOT_SIZE;
    let mut buf = vec![255u8; (width * height * 3) as usize];
    let err = |e: &dyn std::fmt::Display| format!("sweep plot: {e}");
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;

        let brute = r.brute();
        let times: Vec<f64> = r.rows.iter().map(|row| row.render_seconds).filter(|t| *t > 0.0 && t.is_finite()).collect();
        let errors: Vec<f64> = r.rows.iter().flat_map(|row| [row.image_error.rmse, row.image_error.mean_relative]).filter(|e| *e > 0.0 && e.is_finite()).collect();
        let (tmin, tmax) = times.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
        let (tmin, tmax) = if times.is_empty() { (1e-3, 1.0) } else { (tmin / 1.6, tmax * 1.6) };
        let (emin, emax) = errors.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
        let (emin, emax) = if errors.is_empty() { (1e-4, 1.0) } else { (emin / 2.0, emax * 2.0) };

        let caption = format!("{}: render time vs image error ({}x{}, {} spp, {} VPLs)", r.scene, r.width, r.height, r.spp, r.vpls);
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d((tmin..tmax).log_scale(), (emin..emax).log_scale())
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("render time (s, log scale)")
            .y_desc(match r.reference_name {
                Some(_) => "error vs reference (log scale)",
                None => "error vs brute (log scale)",
            })
            .x_labels(8)
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(&e))?;

        let red = RGBColor(200, 30, 30);
        let label_style = ("sans-serif", 14).into_font().color(&BLACK);
        type Metric = fn(&ImageError) -> f64;
        for &kind in &r.integrators {
            let mut rows: Vec<&SweepRow> = r.rows.iter().filter(|row| row.integrator == kind && row.error.is_some()).collect();
            rows.sort_by(|a, b| a.error.partial_cmp(&b.error).unwrap_or(std::cmp::Ordering::Equal));
            // mdlc: other colours, dashed lines, threshold labels on the left of its points.
            let mdlc = kind == IntegratorKind::Mdlc;
            let (rmse_colour, relative_colour) = if mdlc { (RGBColor(44, 160, 44), RGBColor(148, 103, 189)) } else { (RGBColor(31, 119, 180), RGBColor(230, 120, 20)) };
            let series: [(&str, RGBColor, Metric); 2] = [("RMSE", rmse_colour, |e| e.rmse), ("mean relative error", relative_colour, |e| e.mean_relative)];
            for (k, (name, colour, metric)) in series.into_iter().enumerate() {
                let pts: Vec<(f64, f64, String)> = rows.iter().map(|row| (row.render_seconds, metric(&row.image_error), row.label())).filter(|(t, e, _)| *t > 0.0 && *e > 0.0 && e.is_finite()).collect();
                let line = pts.iter().map(|(t, e, _)| (*t, *e));
                let drawn = if mdlc { chart.draw_series(DashedLineSeries::new(line, 10, 5, colour.stroke_width(2))) } else { chart.draw_series(LineSeries::new(line, colour.stroke_width(2))) };
                drawn.map_err(|e| err(&e))?.label(format!("{}: {name}", kind.name())).legend(move |(x, y)| {
                    // Dashed for mdlc; the same solid line twice otherwise.
                    let [(a0, b0), (a1, b1)] = if mdlc { [(0, 9), (15, 24)] } else { [(0, 24), (0, 24)] };
                    EmptyElement::at((x, y)) + PathElement::new(vec![(a0, 0), (b0, 0)], colour.stroke_width(2)) + PathElement::new(vec![(a1, 0), (b1, 0)], colour.stroke_width(2))
                });
                match (mdlc, k) {
                    (false, 0) => chart.draw_series(pts.iter().map(|(t, e, _)| Circle::new((*t, *e), 5, colour.filled()))),
                    (false, _) => chart.draw_series(pts.iter().map(|(t, e, _)| TriangleMarker::new((*t, *e), 6, colour.filled()))),
                    (true, 0) => chart.draw_series(pts.iter().map(|(t, e, _)| EmptyElement::at((*t, *e)) + Rectangle::new([(-5, -5), (5, 5)], colour.filled()))),
                    (true, _) => chart.draw_series(pts.iter().map(|(t, e, _)| TriangleMarker::new((*t, *e), 6, colour.stroke_width(2)))),
                }
                .map_err(|e| err(&e))?;
                let dy = if k == 0 { -20 } else { 6 };
                chart
                    .draw_series(pts.iter().map(|(t, e, l)| {
                        let text = format!("ε={l}");
                        // About 8 pixels a character at 14 px.
                        let dx = if mdlc { -9 - 8 * text.chars().count() as i32 } else { 7 };
                        EmptyElement::at((*t, *e)) + Text::new(text, (dx, dy), label_style.clone())
                    }))
                    .map_err(|e| err(&e))?;
            }
        }
        if let Some(b) = brute {
            let t = b.render_seconds;
            if t > 0.0 {
                chart
                    .draw_series(DashedLineSeries::new(vec![(t, emin), (t, emax)], 8, 6, red.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(match r.reference_name {
                        Some(_) => "brute (every VPL)",
                        None => "brute (every VPL; the reference, error 0)",
                    })
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], red.stroke_width(2)));
                let mut marks = Vec::new();
                for (metric, dy) in [(b.image_error.rmse, -20), (b.image_error.mean_relative, 6)] {
                    if metric > 0.0 && metric.is_finite() {
                        marks.push((metric, dy));
                    }
                }
                chart.draw_series(marks.iter().map(|(e, _)| Cross::new((t, *e), 7, red.stroke_width(3)))).map_err(|e| err(&e))?;
                chart
                    .draw_series(std::iter::once(EmptyElement::at((t, emax)) + Text::new(format!("brute {t:.2} s"), (-110, 8), ("sans-serif", 15).into_font().color(&red))))
                    .map_err(|e| err(&e))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}

/// A tick label: three significant digits at most, no trailing zeros.
fn short(v: f64) -> String {
    let digits = if v <= 0.0 { 0 } else { (2 - v.log10().floor() as i32).clamp(0, 9) as usize };
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// The plot as a PNG, compressed hard (it goes into docs/).
fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: cannot write: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Best);
    enc.set_filter(png::FilterType::Paeth);
    let mut w = enc.write_header().map_err(|e| fail(&e))?;
    w.write_image_data(rgb).map_err(|e| fail(&e))?;
    w.finish().map_err(|e| fail(&e))
}

/// Writes `sweep.csv`, `sweep.md` and `sweep.png` into `dir`.
pub fn write_outputs(r: &SweepResult, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the directory: {e}", dir.display()))?;
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    write("sweep.csv", csv(r))?;
    write("sweep.md", markdown(r))?;
    let pixels = plot(r)?;
    write_png(&dir.join("sweep.png"), PLOT_SIZE.0, PLOT_SIZE.1, &pixels)
}
