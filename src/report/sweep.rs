//! The sweep's report: the Markdown table and the text around it (`sweep.md`), the CSV
//! (`sweep.csv`) and the plot (`sweep.png`, [`super::plot`]), made from the
//! [`SweepResult`] that [`crate::render::sweep::run_sweep`] returns.

use std::path::{Path, PathBuf};

use super::plot::{PLOT_SIZE, plot, write_png};
use crate::render::scene::{BoundsKind, IntegratorKind};
use crate::render::sweep::SweepResult;

/// Why a report could not be written. The text is the message the command line prints.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}: cannot create the directory: {source}", .dir.display())]
    CreateDir { dir: PathBuf, source: std::io::Error },
    /// A file that cannot be written: `PATH: cannot write: why`.
    #[error("{}: cannot write: {why}", .path.display())]
    Write { path: PathBuf, why: String },
    /// The plot could not be drawn.
    #[error("sweep plot: {0}")]
    Plot(String),
    #[error("the embedded plot font does not load")]
    Font,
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
                (true, true) => " and s3 (mdlc compiles it before rendering when pixels have several eye rays), so no row pays for compilation",
                (true, false) => " but not s3 (no material is bounded by its shader), so no row pays for compilation",
                (false, _) => ", so no row pays for compilation",
            }
        ),
        (None, _) => format!(
            "- The scene was loaded once, so every row shares the shaders JIT-compiled at load; no warm-up ran, so the first {} row's total includes compiling s2{}.\n",
            r.integrators.first().map_or("", |k| k.name()),
            if s3 { ", and the first mdlc row's total includes compiling s3" } else { "" }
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

/// Writes `sweep.csv`, `sweep.md` and `sweep.png` into `dir`.
pub fn write_outputs(r: &SweepResult, dir: &Path) -> Result<(), ReportError> {
    write_report(dir, csv(r), markdown(r), plot(r)?)
}

/// Writes a sweep's `sweep.csv`, `sweep.md` and `sweep.png` (`PLOT_SIZE` RGB) into `dir`.
pub fn write_report(dir: &Path, csv: String, markdown: String, plot_rgb: Vec<u8>) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir { dir: dir.to_path_buf(), source })?;
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        crate::output::write_bytes_atomically(&path, text.as_bytes()).map_err(|e| ReportError::Write { path, why: e.to_string() })
    };
    write("sweep.csv", csv)?;
    write("sweep.md", markdown)?;
    write_png(&dir.join("sweep.png"), PLOT_SIZE.0, PLOT_SIZE.1, &plot_rgb)
}
