//! `shadecut sweep SCENE [--integrator lightcuts,mdlc] --errors 0.005,0.01,...`: what accuracy
//! costs in time. Renders the scene with each swept integrator (lightcuts and/or mdlc) at each
//! error threshold and with brute, compares each image with a reference (brute's unless
//! `--reference` is given), and writes sweep.csv, sweep.md, sweep.png and every render's EXR
//! into the output directory. Prints the table.
//!
//! `shadecut sweep SCENE --integrator photon --vary photon.photons=1000,10000,...`: the
//! convergence sweep, for an integrator whose accuracy is a count: one render per value of
//! the key, each beside the path tracer at equal time, against `--reference` or a path render
//! at `--reference-spp`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::outputs::{Output, refuse_overwrites};

use shadecut::render::scene::{BoundsKind, IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;
use shadecut::render::sweep::convergence::{self, ConvergenceOptions, Reference};
use shadecut::render::sweep::{self, SweepOptions};
use shadecut::report;

#[derive(Args)]
pub struct SweepArgs {
    /// The scene file (TOML; see docs/SCENES.md).
    pub scene: PathBuf,
    /// Comma-separated integrators whose error thresholds are swept: `lightcuts` and/or
    /// `mdlc` (the others have none), each at every threshold; `brute` always runs first.
    /// With `--vary`: the one integrator swept over the key's values; `photon` alone sweeps
    /// `photon.passes=1,2,4,8` unless `--vary` says otherwise.
    #[arg(long, value_delimiter = ',', default_value = "lightcuts", value_parser = parse_integrator)]
    pub integrator: Vec<IntegratorKind>,
    /// Comma-separated error thresholds (`lightcuts.error`), for every swept integrator
    /// (default 0.005,0.01,0.02,0.05,0.1).
    #[arg(long, value_delimiter = ',')]
    pub errors: Option<Vec<f32>>,
    /// The convergence sweep: `KEY=V1,V2,...`, a scene key and its values, e.g.
    /// `photon.photons=10000,100000`; each value's render is put beside the path tracer at
    /// equal time.
    #[arg(long, value_parser = parse_vary)]
    pub vary: Option<(String, Vec<String>)>,
    /// The convergence sweep without the path renders beside each row.
    #[arg(long)]
    pub no_equal_time: bool,
    /// The convergence sweep: samples per pixel of the path reference it renders when no
    /// `--reference` is given (with another seed than the measured renders).
    #[arg(long, default_value_t = 1024)]
    pub reference_spp: u32,
    /// The convergence sweep: the side of the pixel blocks whose mean error is reported.
    #[arg(long, default_value_t = 8)]
    pub block: u32,
    /// The reference image (EXR of the scene's full size); default: the brute render (the
    /// convergence sweep: a path render at `--reference-spp`).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Output directory (default: sweep-<scene name>).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Eye rays per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Sets a scene key, e.g. `--set render.width=128`.
    #[arg(long = "set", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
    /// Lightcuts and mdlc: material bounds from s2 (`interval`) or hand-written ones (`analytic`).
    #[arg(long, value_parser = parse_bounds)]
    pub bounds: Option<BoundsKind>,
    /// Lightcuts and mdlc: maximum cut size.
    #[arg(long)]
    pub max_cut: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Renders each setting N times and reports the fastest.
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Skips the warm-up renders (then the first swept row's total includes compiling s2, and
    /// the first mdlc row's compiling s3).
    #[arg(long)]
    pub no_warm_up: bool,
    /// Relative error above which a pixel counts as off.
    #[arg(long, default_value_t = 0.02)]
    pub threshold: f64,
    /// Reference luminance below which a pixel's relative error is not taken.
    #[arg(long, default_value_t = 1e-3)]
    pub floor: f32,
    /// No per-render progress lines on stderr.
    #[arg(short, long)]
    pub quiet: bool,
}

fn parse_integrator(s: &str) -> Result<IntegratorKind, String> {
    IntegratorKind::parse(s.trim()).ok_or_else(|| format!("unknown integrator `{s}` (expected lightcuts or mdlc, comma-separated; or one integrator with --vary)"))
}

fn parse_vary(s: &str) -> Result<(String, Vec<String>), String> {
    let (key, values) = parse_key_value(s)?;
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.iter().any(String::is_empty) {
        return Err(format!("`{s}`: expected KEY=V1,V2,... with no empty value"));
    }
    Ok((key, values))
}

/// The threshold sweep's integrators: lightcuts and/or mdlc.
fn check_threshold_integrators(kinds: &[IntegratorKind]) -> Result<(), String> {
    match kinds.iter().find(|k| !matches!(k, IntegratorKind::Lightcuts | IntegratorKind::Mdlc)) {
        Some(k) => Err(format!("`{}` has no error threshold to sweep (expected lightcuts or mdlc, comma-separated; or sweep a count with --vary KEY=V1,V2,...)", k.name())),
        None => Ok(()),
    }
}

fn parse_bounds(s: &str) -> Result<BoundsKind, String> {
    match s {
        "interval" => Ok(BoundsKind::Interval),
        "analytic" => Ok(BoundsKind::Analytic),
        _ => Err(format!("unknown bounds `{s}` (expected interval or analytic)")),
    }
}

fn parse_key_value(s: &str) -> Result<(String, String), String> {
    let (k, v) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))?;
    if k.trim().is_empty() || k.split('.').any(|p| p.trim().is_empty()) {
        return Err(format!("`{s}`: the key must be a dotted path like render.spp"));
    }
    Ok((k.trim().to_string(), v.trim().to_string()))
}

pub fn run(args: SweepArgs) -> ExitCode {
    match run_sweep(&args) {
        Ok(table) => {
            print!("{table}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("{message}");
            ExitCode::FAILURE
        }
    }
}

fn run_sweep(args: &SweepArgs) -> Result<String, String> {
    super::start_threads(args.threads)?;
    if args.repeat == 0 {
        return Err("--repeat must be at least 1".into());
    }
    super::check_metric_flags(args.threshold, args.floor)?;
    let dir = args.output.clone().unwrap_or_else(|| PathBuf::from(format!("sweep-{}", args.scene.file_stem().map_or("scene".into(), |s| s.to_string_lossy()))));
    let command = std::iter::once("shadecut".to_string()).chain(std::env::args().skip(1)).collect::<Vec<_>>().join(" ");
    let quiet = args.quiet;
    let log = |line: &str| {
        if !quiet {
            eprintln!("{line}");
        }
    };
    match (&args.vary, &args.integrator[..]) {
        (Some((key, values)), _) => convergence_sweep(args, key, values, &dir, command, &log),
        // Photon mapping has no threshold: by default its progressive passes are swept.
        (None, [IntegratorKind::Photon]) => {
            let values: Vec<String> = DEFAULT_PHOTON_PASSES.iter().map(|p| p.to_string()).collect();
            convergence_sweep(args, "photon.passes", &values, &dir, command, &log)
        }
        (None, _) => threshold_sweep(args, &dir, command, &log),
    }
}

/// `sweep --integrator photon` without `--vary`: these `photon.passes`.
const DEFAULT_PHOTON_PASSES: [u32; 4] = [1, 2, 4, 8];

/// The reference image given with `--reference`, checked against the scene's size.
fn read_reference(args: &SweepArgs, scene: &Scene) -> Result<Option<Vec<glam::Vec3>>, String> {
    let Some(path) = &args.reference else { return Ok(None) };
    let image = shadecut::render::film::exr::read(path).map_err(|e| e.to_string())?;
    let (w, h) = (image.window.width(), image.window.height());
    if (w, h) != (scene.render.width, scene.render.height) {
        return Err(format!("{} is {w}x{h} but the scene renders {}x{}", path.display(), scene.render.width, scene.render.height));
    }
    Ok(Some(image.rgb().ok_or_else(|| format!("{}: no R, G, B channels", path.display()))?))
}

/// The report's three files in `dir`.
fn report_outputs(dir: &std::path::Path) -> Vec<Output> {
    ["sweep.csv", "sweep.md", "sweep.png"].iter().map(|n| Output::new("the sweep output", dir.join(n))).collect()
}

fn threshold_sweep(args: &SweepArgs, dir: &std::path::Path, command: String, log: &dyn Fn(&str)) -> Result<String, String> {
    check_threshold_integrators(&args.integrator)?;
    if args.no_equal_time {
        return Err("--no-equal-time belongs to the convergence sweep (--vary KEY=V1,V2,...)".into());
    }
    let errors = args.errors.clone().unwrap_or_else(|| vec![0.005, 0.01, 0.02, 0.05, 0.1]);
    sweep::check_thresholds(&errors).map_err(|e| e.to_string())?;
    let mut stats = Stats::default();
    let overrides = Overrides { set: args.set.clone(), spp: args.spp, seed: args.seed, integrator: args.integrator.first().copied(), ..Overrides::default() };
    let mut scene = Scene::load(&args.scene, &overrides, &mut stats).map_err(|e| e.to_string())?;
    if let Some(m) = args.max_cut {
        // As in `render`, and as `--set lightcuts.max_cut=0` is refused.
        if m == 0 {
            return Err("--max-cut must be at least 1".into());
        }
        scene.lightcuts.max_cut = m;
    }
    if let Some(b) = args.bounds {
        scene.lightcuts.bounds = b;
    }
    let reference = read_reference(args, &scene)?;
    let mut outputs = report_outputs(dir);
    outputs.push(Output::new("the sweep's EXR", dir.join(sweep::exr_name(IntegratorKind::Brute, None))));
    for &kind in &args.integrator {
        outputs.extend(errors.iter().map(|&e| Output::new("the sweep's EXR", dir.join(sweep::exr_name(kind, Some(e))))));
    }
    let mut inputs = scene.inputs.clone();
    inputs.extend(args.reference.clone());
    refuse_overwrites(&outputs, &inputs)?;
    let options = SweepOptions {
        integrators: args.integrator.clone(),
        errors,
        reference,
        reference_name: args.reference.as_ref().map(|p| p.display().to_string()),
        repeat: args.repeat,
        warm_up: !args.no_warm_up,
        threshold: args.threshold,
        floor: args.floor,
        exr_dir: Some(dir.to_path_buf()),
        command: Some(command),
    };
    let result = sweep::run_sweep(&mut scene, &options, log, &|_, _| {}).map_err(|e| e.to_string())?;
    report::sweep::write_outputs(&result, dir).map_err(|e| e.to_string())?;
    log(&format!("wrote {}/sweep.csv, sweep.md, sweep.png and {} EXRs", dir.display(), result.rows.len()));
    Ok(report::sweep::markdown_table(&result))
}

fn convergence_sweep(args: &SweepArgs, key: &str, values: &[String], dir: &std::path::Path, command: String, log: &dyn Fn(&str)) -> Result<String, String> {
    let [integrator] = args.integrator[..] else {
        return Err("--vary sweeps one integrator: give one --integrator".into());
    };
    let threshold_only = [(args.errors.is_some(), "--errors"), (args.bounds.is_some(), "--bounds"), (args.max_cut.is_some(), "--max-cut")];
    if let Some((_, flag)) = threshold_only.iter().find(|(given, _)| *given) {
        return Err(format!("{flag} belongs to the threshold sweep; with --vary, set scene keys with --set"));
    }
    // `--block 0` used to become 1 without a word.
    if args.block == 0 {
        return Err("--block 0: the side of the pixel blocks whose mean error is reported must be at least 1".into());
    }
    let overrides = Overrides { set: args.set.clone(), spp: args.spp, seed: args.seed, integrator: Some(integrator), ..Overrides::default() };
    let scene = Scene::load(&args.scene, &overrides, &mut Stats::default()).map_err(|e| e.to_string())?;
    let reference = match (read_reference(args, &scene)?, &args.reference) {
        (Some(rgb), Some(path)) => Reference::Given { rgb, name: path.display().to_string() },
        _ => Reference::Path { spp: args.reference_spp },
    };
    let options = ConvergenceOptions {
        integrator,
        key: key.to_string(),
        values: values.to_vec(),
        equal_time_path: !args.no_equal_time,
        reference,
        repeat: args.repeat,
        warm_up: !args.no_warm_up,
        threshold: args.threshold,
        floor: args.floor,
        block: args.block,
        exr_dir: Some(dir.to_path_buf()),
        command: Some(command),
    };
    convergence::validate(&options).map_err(|e| e.to_string())?;
    let mut outputs = report_outputs(dir);
    outputs.extend(convergence::exr_names(&options).iter().map(|n| Output::new("the sweep's EXR", dir.join(n))));
    let mut inputs = scene.inputs.clone();
    inputs.extend(args.reference.clone());
    refuse_overwrites(&outputs, &inputs)?;
    drop(scene);
    let result = convergence::run_convergence(&args.scene, &overrides, &options, log, &|_, _| {}).map_err(|e| e.to_string())?;
    report::convergence::write_outputs(&result, dir).map_err(|e| e.to_string())?;
    log(&format!("wrote {}/sweep.csv, sweep.md, sweep.png and {} EXRs", dir.display(), result.rows.len()));
    Ok(report::convergence::markdown_table(&result))
}
