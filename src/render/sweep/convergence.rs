//! What accuracy costs in time for an integrator whose accuracy is a count rather than an
//! error threshold (photon mapping's photons or passes, VPL counts): renders the scene at
//! each value of one scene key, and beside each render the path tracer given the same time,
//! both against one reference. The report ([`crate::report::convergence`]) turns the
//! [`ConvergenceResult`] into a table, a CSV and a plot.
//!
//! Fairness:
//! - Times are the whole job ([`Stats::total_phase_seconds`]: photon tracing, map building,
//!   VPLs and bound compilation included), the fastest of `repeat` runs, after a discarded
//!   warm-up render of a small crop with each integrator.
//! - The path tracer's samples per pixel at "equal time" come from a pilot render: its time
//!   per sample times the spp is the swept row's time (path's cost is linear in spp).
//! - A reference rendered here is the path tracer at `reference_spp` with another seed, so
//!   its noise is independent of the equal-time path renders (the same seed would share
//!   their first samples and flatter path).
//! - Equal error: path's error falls as `1/sqrt(time)` (it is unbiased), so path reaches a
//!   swept row's RMSE `e` in `T_path · (e_path / e)²`; the ratio of that to the row's time
//!   is [`ConvergenceRow::equal_error_speedup`]. Both RMSEs are net of the reference's own
//!   noise, which a rendered reference measures from its two halves
//!   ([`ConvergenceRow::net_rmse`]); with a given reference they include it.

use std::path::{Path, PathBuf};

use glam::Vec3;

use super::{Run, SweepError, run_one};
use crate::render::film::metrics::{BlockError, ImageError, block_error, compare};
use crate::render::film::Window;
use crate::render::job::{self, JobOptions};
use crate::render::scene::{IntegratorKind, Overrides, Scene};
use crate::render::sampling::MAX_SPP;
use crate::render::stats::Stats;

/// Where the reference comes from.
#[derive(Clone, Debug)]
pub enum Reference {
    /// A given image (linear RGB, the scene's full size) and its name for the report.
    Given { rgb: Vec<Vec3>, name: String },
    /// The path tracer at this many samples per pixel, rendered by the sweep.
    Path { spp: u32 },
}

#[derive(Clone, Debug)]
pub struct ConvergenceOptions {
    /// The swept integrator.
    pub integrator: IntegratorKind,
    /// The scene key whose values are swept (`photon.photons`), and the values in order.
    pub key: String,
    pub values: Vec<String>,
    /// Whether each row gets a path render of the same time beside it.
    pub equal_time_path: bool,
    pub reference: Reference,
    pub repeat: u32,
    pub warm_up: bool,
    /// Relative error above which a pixel counts as off.
    pub threshold: f64,
    /// Reference luminance below which a pixel's (or block's) relative error is not taken.
    pub floor: f32,
    /// The side of the square blocks of [`BlockError`].
    pub block: u32,
    pub exr_dir: Option<PathBuf>,
    pub command: Option<String>,
}

/// One render.
#[derive(Clone, Debug)]
pub struct ConvergenceRow {
    pub integrator: IntegratorKind,
    /// `photon.photons=10000` for a swept row, `spp=37` for a path row.
    pub setting: String,
    pub spp: u32,
    /// The job's phases (fastest of the repeats), seconds.
    pub total_seconds: f64,
    pub image_error: ImageError,
    /// The RMSE with the reference's noise taken out (see [`ConvergenceResult::reference_noise`]);
    /// the RMSE itself when that is not known.
    pub net_rmse: f64,
    pub blocks: BlockError,
    /// Swept rows: how much longer path takes to reach the row's RMSE (see the module docs);
    /// `None` for path rows and when path's render beside it is missing or exact.
    pub equal_error_speedup: Option<f64>,
    pub exr: Option<PathBuf>,
}

#[derive(Clone, Debug)]
pub struct ConvergenceResult {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    /// The swept integrator's samples per pixel (the scene's).
    pub spp: u32,
    pub integrator: IntegratorKind,
    pub key: String,
    pub reference_name: String,
    /// The RMS of the reference's own noise, for a reference the sweep rendered.
    pub reference_noise: Option<f64>,
    /// Path's time per sample per pixel, from the pilot render (equal-time mode only).
    pub path_seconds_per_spp: Option<f64>,
    pub threads: usize,
    pub repeat: u32,
    pub threshold: f64,
    pub floor: f32,
    pub block: u32,
    pub command: Option<String>,
    /// Each swept row, followed by its equal-time path row when there is one.
    pub rows: Vec<ConvergenceRow>,
}

/// The EXR files of a sweep with these options, in its output directory: the reference (when
/// the sweep renders it), then for each value the swept render (`photon-photon.photons=1000.exr`)
/// and the path render beside it (`path-beside-photon.photons=1000.exr`).
pub fn exr_names(options: &ConvergenceOptions) -> Vec<String> {
    let mut names = Vec::new();
    if let Reference::Path { .. } = options.reference {
        names.push(REFERENCE_EXR.to_string());
    }
    for v in &options.values {
        let setting = format!("{}={v}", options.key);
        names.push(swept_exr_name(options.integrator, &setting));
        if options.equal_time_path {
            names.push(beside_exr_name(&setting));
        }
    }
    names
}

const REFERENCE_EXR: &str = "reference.exr";

fn swept_exr_name(kind: IntegratorKind, setting: &str) -> String {
    format!("{}-{setting}.exr", kind.name())
}

fn beside_exr_name(setting: &str) -> String {
    format!("path-beside-{setting}.exr")
}

/// Loads `path` with `base` overrides plus `key=value` (the scene file's parser checks the
/// key and value, with its usual messages).
fn load_with(path: &Path, base: &Overrides, extra: Option<(&str, &str)>) -> Result<Scene, SweepError> {
    let mut overrides = base.clone();
    if let Some((k, v)) = extra {
        overrides.set.push((k.to_string(), v.to_string()));
    }
    Ok(Scene::load(path, &overrides, &mut Stats::default()).map_err(crate::render::job::RenderError::from)?)
}

/// Checks the options that need no scene.
pub fn validate(options: &ConvergenceOptions) -> Result<(), SweepError> {
    if options.values.is_empty() {
        return Err(SweepError::NoValues(options.key.clone()));
    }
    // The key and values name the EXR files: nothing that leaves the output directory.
    let plain = |t: &str| !t.is_empty() && t.chars().all(|c| c.is_ascii_alphanumeric() || "._+-".contains(c)) && !t.starts_with('.');
    if let Some(bad) = std::iter::once(&options.key).chain(&options.values).find(|t| !plain(t)) {
        return Err(SweepError::NotPlain(bad.clone()));
    }
    // A value given twice named the same EXR twice, and was refused as an overwrite.
    if let Some((_, v)) = options.values.iter().enumerate().find(|(i, v)| options.values[..*i].contains(v)) {
        return Err(SweepError::DuplicateValue { key: options.key.clone(), value: v.clone() });
    }
    match options.key.as_str() {
        "render.width" | "render.height" => return Err(SweepError::ImageSize(options.key.clone())),
        "render.integrator" => return Err(SweepError::SetBySweep(options.key.clone())),
        _ => {}
    }
    if options.integrator == IntegratorKind::Path && options.equal_time_path {
        return Err(SweepError::PathBesidePath);
    }
    if let Reference::Path { spp } = options.reference
        && !(1..=MAX_SPP).contains(&spp)
    {
        return Err(SweepError::ReferenceSpp(spp));
    }
    Ok(())
}

/// Refuses to sweep a key that a command-line flag in `base` overrides in every render (the
/// rows would all be the flag's value under different labels).
pub fn refuse_key_set_by_flag(key: &str, base: &Overrides) -> Result<(), SweepError> {
    let flags = [("render.spp", base.spp.is_some(), "--spp"), ("render.seed", base.seed.is_some(), "--seed"), ("render.bsdf_sampling", base.bsdf_sampling.is_some(), "--bsdf-sampling")];
    match flags.iter().find(|(k, given, _)| *k == key && *given) {
        Some((_, _, flag)) => Err(SweepError::SetByFlag { key: key.to_string(), flag }),
        None => Ok(()),
    }
}

/// Renders the sweep. `base` are the command line's overrides (`--set`, `--spp`, `--seed`);
/// the integrator is set here. `log` gets one line per render.
pub fn run_convergence(path: &Path, base: &Overrides, options: &ConvergenceOptions, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<ConvergenceResult, SweepError> {
    validate(options)?;
    refuse_key_set_by_flag(&options.key, base)?;
    let swept_overrides = Overrides { integrator: Some(options.integrator), ..base.clone() };
    let path_overrides = Overrides { integrator: Some(IntegratorKind::Path), ..base.clone() };
    // Every swept value must load before anything renders: a bad value fails at once.
    let mut scenes = Vec::new();
    for v in &options.values {
        scenes.push(load_with(path, &swept_overrides, Some((&options.key, v)))?);
    }
    let mut path_scene = load_with(path, &path_overrides, None)?;
    let (w, h) = (path_scene.render.width, path_scene.render.height);
    if let Some(dir) = &options.exr_dir {
        std::fs::create_dir_all(dir).map_err(|source| SweepError::CreateDir { dir: dir.clone(), source })?;
    }

    let (reference, reference_name, reference_noise) = reference_image(&mut path_scene, options, log, progress)?;
    if options.warm_up {
        warm_up(&scenes[0], &path_scene)?;
    }
    let mut path_seconds_per_spp = None;
    if options.equal_time_path {
        let pilot_spp = PILOT_SPP;
        path_scene.render.spp = pilot_spp;
        let pilot = run_one(&path_scene, options.repeat, &|_, _| {})?;
        let per_spp = pilot.total_seconds / pilot_spp as f64;
        log(&format!("path pilot: {pilot_spp} spp in {:.3} s ({:.4} s per spp)", pilot.total_seconds, per_spp));
        path_seconds_per_spp = Some(per_spp);
    }

    let judge = Judge { options, reference: &reference, noise: reference_noise, width: w };
    // Path's current estimate of its time per sample, refined by every equal-time render.
    let mut per_spp_now = path_seconds_per_spp;
    let mut rows = Vec::new();
    for (scene, value) in scenes.iter().zip(&options.values) {
        let setting = format!("{}={value}", options.key);
        log(&format!("rendering {} {setting} ({w}x{h}, {} spp)...", options.integrator.name(), scene.render.spp));
        let run = run_one(scene, options.repeat, progress)?;
        log(&format!("  {}: {:.2} s", options.integrator.name(), run.total_seconds));
        let exr = swept_exr_name(options.integrator, &setting);
        let mut row = judge.row((options.integrator, setting.clone(), scene.render.spp), &exr, &run)?;
        let mut beside = None;
        if let Some(per_spp) = per_spp_now.as_mut() {
            let (spp, path_run) = equal_time_path(&mut path_scene, run.total_seconds, per_spp, options.repeat, log, progress)?;
            let path_row = judge.row((IntegratorKind::Path, format!("spp={spp}"), spp), &beside_exr_name(&setting), &path_run)?;
            row.equal_error_speedup = equal_error_speedup(&row, &path_row);
            beside = Some(path_row);
        }
        rows.push(row);
        rows.extend(beside);
    }
    Ok(ConvergenceResult {
        scene: path.display().to_string(),
        width: w,
        height: h,
        spp: scenes[0].render.spp,
        integrator: options.integrator,
        key: options.key.clone(),
        reference_name,
        reference_noise,
        path_seconds_per_spp,
        threads: rayon::current_num_threads(),
        repeat: options.repeat.max(1),
        threshold: options.threshold,
        floor: options.floor,
        block: options.block,
        command: options.command.clone(),
        rows,
    })
}

/// The reference image, its name for the report and, for one the sweep renders, the RMS of
/// its own noise. A rendered reference is the mean of two halves with two seeds other than
/// every measured render's (so its noise is independent of theirs); the halves' difference
/// gives its noise: each half's variance is `E|A - B|² / 2`, the mean's a quarter of that.
/// Renders with `scene` (the path tracer's), whose spp and seed it puts back.
fn reference_image(scene: &mut Scene, options: &ConvergenceOptions, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<(Vec<Vec3>, String, Option<f64>), SweepError> {
    let (w, h) = (scene.render.width, scene.render.height);
    let spp = match &options.reference {
        Reference::Given { rgb, name } => {
            if rgb.len() != (w as usize) * (h as usize) {
                return Err(SweepError::ReferenceSize { pixels: rgb.len(), width: w, height: h });
            }
            return Ok((rgb.clone(), name.clone(), None));
        }
        Reference::Path { spp } => *spp,
    };
    let (seed, scene_spp) = (scene.render.seed, scene.render.spp);
    let halves = if spp >= 2 { [spp / 2, spp - spp / 2] } else { [spp, 0] };
    let mut runs = Vec::new();
    for (k, &half) in halves.iter().enumerate().filter(|(_, n)| **n > 0) {
        scene.render.spp = half;
        scene.render.seed = seed.wrapping_add(REFERENCE_SEED_OFFSET.wrapping_mul(k as u64 + 1));
        log(&format!("rendering the reference: path, {half} spp, seed {} ({w}x{h})...", scene.render.seed));
        let run = run_one(scene, 1, progress)?;
        log(&format!("  reference: {:.2} s", run.total_seconds));
        runs.push((half, run));
    }
    (scene.render.seed, scene.render.spp) = (seed, scene_spp);
    let noise = match &runs[..] {
        [(na, a), (nb, b)] => {
            let mse = a.film.rgb.iter().zip(&b.film.rgb).map(|(x, y)| (*x - *y).as_dvec3().length_squared()).sum::<f64>() / (3 * a.film.rgb.len().max(1)) as f64;
            // Halves of unequal spp: the variance of the spp-weighted mean is
            // var_a na² + var_b nb² over n², with var ∝ 1/n: E|A - B|² na nb / n².
            let n = (na + nb) as f64;
            let (na, nb) = (*na as f64, *nb as f64);
            let mean: Vec<Vec3> = a.film.rgb.iter().zip(&b.film.rgb).map(|(x, y)| ((x.as_dvec3() * na + y.as_dvec3() * nb) / n).as_vec3()).collect();
            Some((mean, (mse * na * nb / (n * n)).sqrt()))
        }
        _ => None,
    };
    let seeds = if noise.is_some() { format!("two halves, seeds {} and {}", seed.wrapping_add(REFERENCE_SEED_OFFSET), seed.wrapping_add(REFERENCE_SEED_OFFSET.wrapping_mul(2))) } else { format!("seed {}", seed.wrapping_add(REFERENCE_SEED_OFFSET)) };
    let mut first = runs.into_iter().next().expect("a reference render").1;
    let noise = noise.map(|(mean, rms)| {
        first.film.rgb = mean;
        rms
    });
    write_exr(options, REFERENCE_EXR, &first)?;
    Ok((first.film.rgb, format!("the path tracer at {spp} spp ({seeds}), rendered by the sweep"), noise))
}

/// Added to the scene's seed (times 1 and 2, for the two halves) for a reference the sweep
/// renders.
pub const REFERENCE_SEED_OFFSET: u64 = 0x9e37_79b9_7f4a_7c15;

/// Samples per pixel of path's pilot render (enough that its time is not set-up alone).
const PILOT_SPP: u32 = 4;

/// The path render whose time is closest to `target` seconds: `target / per_spp` samples, and
/// once more with the spp corrected by the time that took when it is more than
/// [`EQUAL_TIME_TOLERANCE`] off (a pilot on a small spp overestimates per-sample cost, and
/// load varies). `per_spp` is updated from the last render for the next row.
fn equal_time_path(scene: &mut Scene, target: f64, per_spp: &mut f64, repeat: u32, log: &dyn Fn(&str), progress: &(dyn Fn(usize, usize) + Sync)) -> Result<(u32, Run), SweepError> {
    // At most MAX_SPP, as for every render (a very fast pilot could ask for more).
    let mut spp = ((target / *per_spp).round() as u32).clamp(1, MAX_SPP);
    let mut tries = 0;
    loop {
        scene.render.spp = spp;
        log(&format!("rendering path at equal time: {spp} spp..."));
        let run = run_one(scene, repeat, progress)?;
        log(&format!("  path: {:.2} s", run.total_seconds));
        tries += 1;
        if run.total_seconds > 0.0 {
            *per_spp = run.total_seconds / spp as f64;
        }
        let corrected = ((target / *per_spp).round() as u32).clamp(1, MAX_SPP);
        let off = (run.total_seconds - target).abs() / target.max(1e-9);
        if tries == 2 || off <= EQUAL_TIME_TOLERANCE || corrected == spp {
            return Ok((spp, run));
        }
        spp = corrected;
    }
}

/// How far (relative) an equal-time path render may be from the row's time before it is
/// rendered once more with a corrected spp.
const EQUAL_TIME_TOLERANCE: f64 = 0.1;

/// How much longer path needs than `row` for `row`'s net RMSE: `T_path (e_path / e)² / T_row`.
fn equal_error_speedup(row: &ConvergenceRow, path: &ConvergenceRow) -> Option<f64> {
    let (e, e_path) = (row.net_rmse, path.net_rmse);
    let ratio = path.total_seconds * (e_path / e).powi(2) / row.total_seconds;
    (e > 0.0 && row.total_seconds > 0.0 && ratio.is_finite()).then_some(ratio)
}

/// A discarded render of a small central crop with each integrator: compiles the bounding
/// variants and touches the code and data every measured run uses.
fn warm_up(swept: &Scene, path: &Scene) -> Result<(), SweepError> {
    let (w, h) = (swept.render.width, swept.render.height);
    let (cw, ch) = (w.min(16), h.min(16));
    let (x0, y0) = ((w - cw) / 2, (h - ch) / 2);
    let window = Window { x0, y0, x1: x0 + cw, y1: y0 + ch };
    for scene in [swept, path] {
        job::render(scene, window, &[], &JobOptions::default(), &|_, _| {}, &mut Stats::default())?;
    }
    Ok(())
}

fn write_exr(options: &ConvergenceOptions, name: &str, run: &Run) -> Result<Option<PathBuf>, SweepError> {
    match &options.exr_dir {
        Some(dir) => {
            let path = dir.join(name);
            crate::render::film::exr::write(&path, &run.film)?;
            Ok(Some(path))
        }
        None => Ok(None),
    }
}

/// What every render is compared with.
struct Judge<'a> {
    options: &'a ConvergenceOptions,
    reference: &'a [Vec3],
    /// The reference's RMS noise, when known.
    noise: Option<f64>,
    width: u32,
}

impl Judge<'_> {
    /// The row of `run`, rendered by `kind` with `setting` at `spp`; writes its EXR as `exr_name`.
    fn row(&self, (kind, setting, spp): (IntegratorKind, String, u32), exr_name: &str, run: &Run) -> Result<ConvergenceRow, SweepError> {
        let o = self.options;
        let exr = write_exr(o, exr_name, run)?;
        let rgb = &run.film.rgb;
        let image_error = compare(rgb, self.reference, o.threshold, o.floor);
        Ok(ConvergenceRow {
            integrator: kind,
            setting,
            spp,
            total_seconds: run.total_seconds,
            net_rmse: net_rmse(image_error.rmse, self.noise),
            image_error,
            blocks: block_error(rgb, self.reference, self.width as usize, o.block as usize, o.floor),
            equal_error_speedup: None,
            exr,
        })
    }
}

/// The RMSE with the reference's independent noise taken out: `sqrt(rmse² - noise²)` (0 when
/// the noise explains it all); the measured RMSE when the noise is not known.
fn net_rmse(rmse: f64, noise: Option<f64>) -> f64 {
    match noise {
        Some(n) => (rmse * rmse - n * n).max(0.0).sqrt(),
        None => rmse,
    }
}
