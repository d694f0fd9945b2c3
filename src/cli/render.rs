//! `shadecut render`: loads a scene, runs the integrator it (or the command line) names,
//! and writes the EXR, a PNG preview beside it, and optionally the stats.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;

use super::outputs::{Output, refuse_missing_folders, refuse_overwrites};

use shadecut::render::film::{Aov, Window};
use shadecut::render::job::{self, JobOptions};
use shadecut::jit::{IntervalCode, JitOptions};
use shadecut::render::scene::{BoundsKind, BsdfSampling, IntegratorKind, Overrides, ProgressHook, Scene};
use shadecut::render::stats::Stats;

#[derive(Args)]
pub struct RenderArgs {
    /// The scene file (TOML; see docs/SCENES.md).
    pub scene: PathBuf,
    /// Output EXR (default: the scene's name with .exr, in the current directory). A PNG
    /// preview is written beside it.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Overrides the scene's integrator.
    #[arg(long, value_parser = parse_integrator)]
    pub integrator: Option<IntegratorKind>,
    /// Path tracer: BSDF-side sampling, `cosine` or `bounds` (at the camera's hits, the
    /// importance function of the shader's bound over each pixel's hits); overrides
    /// `render.bsdf_sampling`.
    #[arg(long, value_parser = parse_bsdf_sampling)]
    pub bsdf_sampling: Option<BsdfSampling>,
    /// How the bounding variants' interval arithmetic is generated: `inline` (the default:
    /// on registers, the runtime only where infinities or NaN corners appear) or `calls` (a
    /// runtime call per operation, slower; the same bits).
    #[arg(long, value_parser = parse_interval_code, default_value = "inline")]
    pub interval_code: IntervalCode,
    /// Eye rays per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Render only the window X0,Y0,X1,Y1 (pixels, X1 and Y1 exclusive); the EXR's data
    /// window is the crop inside the full display window. `shadecut merge` joins crops.
    #[arg(long, value_parser = parse_crop)]
    pub crop: Option<Window>,
    /// Extra channels: a comma-separated list of albedo, normal, position, depth, nan,
    /// cutsize (lightcuts; also writes a false-colour OUT.cutsize.png).
    #[arg(long, value_delimiter = ',', value_parser = parse_aov)]
    pub aov: Vec<Aov>,
    /// Writes phases, variants compiled, counts and times as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Sets a scene key, e.g. `--set render.spp=64` or `--set camera.aperture=0.05`.
    #[arg(long = "set", value_parser = parse_key_value)]
    pub set: Vec<(String, String)>,
    /// No progress output.
    #[arg(short, long)]
    pub quiet: bool,
    /// Lightcuts: relative error threshold (default from the scene, else 0.02).
    #[arg(long)]
    pub error: Option<f32>,
    /// Lightcuts: maximum cut size (default 1000); mdlc: pairs per gather point of a pixel.
    #[arg(long)]
    pub max_cut: Option<u32>,
    /// Lightcuts: material bounds from the shaders' s2 (`interval`) or hand-written ones
    /// for materials that declare an analytic model (`analytic`).
    #[arg(long, value_parser = parse_bounds)]
    pub bounds: Option<BoundsKind>,
    /// Lightcuts: check every cluster bound against its lights and count violations.
    #[arg(long)]
    pub check_bounds: bool,
    /// Prints, as one JSON object, the image size and the files the scene reads (with the
    /// `--set` keys applied: the scene first, shaders, textures, meshes, environment map, each
    /// once), and renders nothing: what a farm driver needs to split the frame and ship it,
    /// `{"width": 256, "height": 256, "inputs": ["scenes/cornell.toml", ...]}`.
    #[arg(long)]
    pub list_inputs: bool,
}

fn parse_bounds(s: &str) -> Result<BoundsKind, String> {
    match s {
        "interval" => Ok(BoundsKind::Interval),
        "analytic" => Ok(BoundsKind::Analytic),
        _ => Err(format!("unknown bounds `{s}` (expected interval or analytic)")),
    }
}

fn parse_interval_code(s: &str) -> Result<IntervalCode, String> {
    match s {
        "inline" => Ok(IntervalCode::Inline),
        "calls" => Ok(IntervalCode::Calls),
        _ => Err(format!("`{s}` is not an interval code: use inline or calls")),
    }
}

fn parse_bsdf_sampling(s: &str) -> Result<BsdfSampling, String> {
    BsdfSampling::parse(s).ok_or_else(|| format!("unknown BSDF sampling `{s}` (expected cosine or bounds)"))
}

/// The photon integrator's decisions and counts, one line each.
fn print_photon_summary(stats: &Stats) {
    for line in photon_summary(stats) {
        println!("{line}");
    }
}

/// The lines of [`print_photon_summary`]. A figure that was not measured is said in words:
/// no importance function built (every scattering event by cosine sampling, or none at all)
/// has no `Z` to summarize, and no map built has no build time (an empty sum of `f64` is
/// `-0.0`, which printed as `map build -0.000 s`).
fn photon_summary(stats: &Stats) -> Vec<String> {
    let c = &stats.counts;
    let mut lines: Vec<String> = stats.notes.iter().map(|(key, text)| format!("photon: {key}: {text}")).collect();
    let n = |v: Option<u64>| v.unwrap_or(0);
    lines.push(format!("photon: {} passes; global: {} shot, {} stored; caustic: {} shot, {} stored", n(c.photon_passes), n(c.photons_shot), n(c.photons_stored), n(c.caustic_photons_shot), n(c.caustic_photons_stored)));
    let maps: Vec<f64> = stats.phases.iter().filter(|(p, _)| p.starts_with("photon map")).map(|(_, t)| t.as_secs_f64()).collect();
    let v = &stats.values;
    let z = match (v.photon_z_mean, v.photon_z_p99) {
        (Some(mean), Some(p99)) if mean.is_finite() && p99.is_finite() => format!("Z mean {mean:.3} p99 {p99:.3} ({} unbounded)", n(c.photon_z_unbounded)),
        _ if n(c.photon_z_unbounded) > 0 => format!("no bounded importance function ({} unbounded)", n(c.photon_z_unbounded)),
        _ => "no importance functions built".to_string(),
    };
    let s2 = match v.photon_s2_evals_per_scatter {
        Some(e) if n(c.photon_scatters) > n(c.photon_cosine_scatters) => format!(", {e:.1} s2 calls each"),
        _ => String::new(),
    };
    let build = if maps.is_empty() { "no photon map built".to_string() } else { format!("map build {:.3} s", maps.iter().sum::<f64>().max(0.0)) };
    lines.push(format!("photon: {} scattering events ({} by cosine sampling){s2}, {z}; {build}", n(c.photon_scatters), n(c.photon_cosine_scatters)));
    lines
}

pub(super) fn parse_integrator(s: &str) -> Result<IntegratorKind, String> {
    IntegratorKind::parse(s).ok_or_else(|| format!("unknown integrator `{s}` (expected path, brute, lightcuts, mdlc or photon)"))
}

fn parse_aov(s: &str) -> Result<Aov, String> {
    Aov::parse(s.trim()).ok_or_else(|| format!("unknown AOV `{s}` (expected {})", Aov::ALL.map(|a| a.name()).join(", ")))
}

fn parse_key_value(s: &str) -> Result<(String, String), String> {
    let (k, v) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))?;
    if k.trim().is_empty() || k.split('.').any(|p| p.trim().is_empty()) {
        return Err(format!("`{s}`: the key must be a dotted path like render.spp"));
    }
    Ok((k.trim().to_string(), v.trim().to_string()))
}

fn parse_crop(s: &str) -> Result<Window, String> {
    let v: Result<Vec<u32>, _> = s.split(',').map(|x| x.trim().parse::<u32>()).collect();
    match v.as_deref() {
        Ok([x0, y0, x1, y1]) if x1 > x0 && y1 > y0 => Ok(Window { x0: *x0, y0: *y0, x1: *x1, y1: *y1 }),
        _ => Err(format!("`{s}`: expected X0,Y0,X1,Y1 with X1 > X0 and Y1 > Y0")),
    }
}

/// Progress on a terminal as a bar; otherwise one flushed `progress NN%` line per step, for
/// farm managers that read stdout.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    last: Mutex<u32>,
    quiet: bool,
}

impl Progress {
    fn new(quiet: bool) -> Progress {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(100);
            b.set_style(indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed}/{duration}").expect("valid template"));
            b
        });
        Progress { bar, last: Mutex::new(0), quiet }
    }

    fn update(&self, done: usize, total: usize) {
        let pct = (100 * done / total.max(1)) as u32;
        if let Some(b) = &self.bar {
            b.set_position(pct as u64);
            return;
        }
        if self.quiet {
            return;
        }
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if pct > *last || done == total {
            *last = pct;
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "progress {pct}%");
            let _ = out.flush();
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// A BVH build that has run this long reports its progress.
const LONG_BUILD: std::time::Duration = std::time::Duration::from_secs(1);

/// `building the BVH: NN% of N primitives` on stderr, each tenth, once the build has run
/// [`LONG_BUILD`]: a short build says nothing.
pub(super) fn bvh_progress() -> ProgressHook {
    let state = Mutex::new((Instant::now(), 0usize));
    ProgressHook(Some(std::sync::Arc::new(move |done: usize, total: usize| {
        let mut s = state.lock().unwrap_or_else(|e| e.into_inner());
        if done == 0 {
            *s = (Instant::now(), 0);
            return;
        }
        let tenth = 10 * done / total.max(1);
        if s.0.elapsed() >= LONG_BUILD && tenth > s.1 {
            s.1 = tenth;
            eprintln!("building the BVH: {}% of {total} primitives", 10 * tenth);
        }
    })))
}

/// Camera rays above which a render is warned of: about 20 minutes at ten million a second.
const LONG_RENDER_CAMERA_RAYS: f64 = 1e10;

/// Shadow rays above which a brute-force render is warned of: a few minutes at ten million a
/// second, each with a shader call.
const LONG_RENDER_SHADOW_RAYS: f64 = 1e9;

/// About how many VPLs the scene makes ([`shadecut::render::light::vpl::generate`]): one per
/// point or sun light, `vpl.direct` shared by the area lights and the environment, and at
/// least one per indirect light path that hits something (counted as one each).
fn expected_vpls(scene: &Scene) -> u64 {
    use shadecut::render::light::Light;
    let v = scene.vpl_settings();
    let lights = &scene.lights.lights;
    let deltas = lights.iter().filter(|l| matches!(l, Light::Point { .. } | Light::Sun { .. })).count() as u64;
    let sampled = lights.iter().any(|l| matches!(l, Light::Area { .. } | Light::Environment(_)));
    deltas + if sampled { v.direct as u64 } else { 0 } + if lights.is_empty() { 0 } else { v.indirect_paths as u64 }
}

/// `12 minutes` or `3.4 hours`.
fn duration_words(seconds: f64) -> String {
    if seconds < 3600.0 { format!("{:.0} minutes", (seconds / 60.0).max(1.0)) } else { format!("{:.1} hours", seconds / 3600.0) }
}

/// A one-line warning on stderr for each option the render will ignore (not suppressed by
/// -q, as no warning is).
fn warn_of_options_that_do_nothing(args: &RenderArgs, scene: &Scene) {
    let kind = scene.render.integrator;
    if args.bsdf_sampling == Some(BsdfSampling::Bounds) && kind != IntegratorKind::Path {
        let instead = if kind == IntegratorKind::Photon { " (the photon integrator's is `photon.sampling`)" } else { "" };
        eprintln!("warning: --bsdf-sampling bounds does nothing with the {} integrator: only the path tracer reads it{instead}", kind.name());
    }
    if args.aov.contains(&Aov::CutSize) && !matches!(kind, IntegratorKind::Lightcuts | IntegratorKind::Mdlc) {
        eprintln!("warning: --aov cutsize: the {} integrator makes no cuts, so the channel is 0 everywhere (lightcuts and mdlc fill it)", kind.name());
    }
}

pub fn run(args: RenderArgs) -> ExitCode {
    match render(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("{message}");
            ExitCode::FAILURE
        }
    }
}

fn overrides(args: &RenderArgs) -> Overrides {
    Overrides { set: args.set.clone(), spp: args.spp, seed: args.seed, integrator: args.integrator, bsdf_sampling: args.bsdf_sampling, jit: JitOptions { interval_code: args.interval_code }, build_progress: ProgressHook::default() }
}

fn list_inputs(args: &RenderArgs) -> Result<(), String> {
    let scene = Scene::load(&args.scene, &overrides(args), &mut Stats::default()).map_err(|e| e.to_string())?;
    let mut seen = std::collections::HashSet::new();
    let inputs: Vec<String> = scene.inputs.iter().filter(|p| seen.insert(shadecut::look::canonical(p))).map(|p| p.display().to_string()).collect();
    let listing = serde_json::json!({ "width": scene.render.width, "height": scene.render.height, "inputs": inputs });
    println!("{listing}");
    Ok(())
}

fn render(args: &RenderArgs) -> Result<(), String> {
    if args.list_inputs {
        return list_inputs(args);
    }
    super::start_threads(args.threads)?;
    let started = Instant::now();
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from(args.scene.file_stem().map_or("render".into(), |s| s.to_os_string())).with_extension("exr"));
    // Checked twice: against the scene file before it is read, then against every file it reads.
    let planned = outputs(&output, true, args.stats.as_deref())?;
    refuse_missing_folders(&planned)?;
    refuse_overwrites(&planned, std::slice::from_ref(&args.scene))?;
    let mut stats = Stats::default();
    let build_progress = if args.quiet { ProgressHook::default() } else { bvh_progress() };
    let mut scene = Scene::load(&args.scene, &Overrides { build_progress, ..overrides(args) }, &mut stats).map_err(|e| e.to_string())?;
    if let Some(e) = args.error {
        if !(e >= 0.0 && e.is_finite()) {
            return Err(format!("--error {e}: the error threshold must be a finite number >= 0"));
        }
        scene.lightcuts.error = e;
    }
    if let Some(m) = args.max_cut {
        // As `--set lightcuts.max_cut=0` is refused: a cut has at least one cluster.
        if m == 0 {
            return Err("--max-cut must be at least 1".into());
        }
        scene.lightcuts.max_cut = m;
    }
    if let Some(b) = args.bounds {
        scene.lightcuts.bounds = b;
    }
    let cut_size = matches!(scene.render.integrator, IntegratorKind::Lightcuts | IntegratorKind::Mdlc);
    refuse_overwrites(&outputs(&output, cut_size, args.stats.as_deref())?, &scene.inputs)?;
    let (w, h) = (scene.render.width, scene.render.height);
    let window = match args.crop {
        Some(c) if c.x1 > w || c.y1 > h => return Err(format!("--crop {},{},{},{} lies outside the {w}x{h} image", c.x0, c.y0, c.x1, c.y1)),
        Some(c) => c,
        None => Window::full(w, h),
    };
    // Not refused (a farm may mean it), but said: `--spp 4294967295` used to start silently.
    let rays = window.pixels() as f64 * scene.render.spp as f64;
    if rays > LONG_RENDER_CAMERA_RAYS {
        eprintln!("warning: {} samples per pixel on {} pixels is {rays:.2e} camera rays; at ten million rays a second that is {:.1} hours", scene.render.spp, window.pixels(), rays / 1e7 / 3600.0);
    }
    if scene.render.integrator == IntegratorKind::Brute {
        let shadow = rays * expected_vpls(&scene) as f64;
        if shadow > LONG_RENDER_SHADOW_RAYS {
            eprintln!("warning: brute force: {rays:.2e} camera rays, each against about {} VPLs, is {shadow:.2e} shadow rays; at ten million rays a second that is {}", expected_vpls(&scene), duration_words(shadow / 1e7));
        }
    }
    warn_of_options_that_do_nothing(args, &scene);
    let mut aovs = args.aov.clone();
    if cut_size && !aovs.contains(&Aov::CutSize) {
        aovs.push(Aov::CutSize);
    }
    aovs.dedup();

    let progress = Progress::new(args.quiet);
    let update = |d: usize, t: usize| progress.update(d, t);
    let options = JobOptions { check_bounds: args.check_bounds, ..JobOptions::default() };
    let film = job::render(&scene, window, &aovs, &options, &update, &mut stats).map_err(|e| e.to_string())?;
    progress.finish();
    let kind = scene.render.integrator;
    let nan_samples = stats.counts.nan_samples.unwrap_or(0);
    let t = Instant::now();
    shadecut::render::film::exr::write(&output, &film).map_err(|e| e.to_string())?;
    let png = output.with_extension("png");
    shadecut::render::film::png::write_rgb(&png, window.width(), window.height(), &film.rgb).map_err(|e| e.to_string())?;
    stats.phase("write output", t.elapsed());
    stats.values.total_seconds = Some(started.elapsed().as_secs_f64());
    if nan_samples > 0 {
        eprintln!("warning: {nan_samples} shader results or samples were not finite and were replaced by 0 (see the `nan` AOV)");
    }
    if let Some(n) = stats.counts.nan_photons.filter(|&n| n > 0) {
        eprintln!("warning: {n} photons had a power that was not finite and were dropped (`nan_photons` in --stats)");
    }
    if let Some(n) = stats.counts.caustics_lost_delta_lights.filter(|&n| n > 0) {
        eprintln!("warning: photon mapping without a caustic map (photon.caustic_photons = 0): the caustics that the scene's {n} point and sun lights cast through its sharp materials are missing");
    }
    if kind == IntegratorKind::Path && scene.render.bsdf_sampling == BsdfSampling::Bounds && stats.counts.bounds_sampled_materials == Some(0) {
        eprintln!("warning: bsdf sampling `bounds`: every material falls back to cosine sampling (their bounds say it is about as good), so this render is the `cosine` one");
    }
    // -q: nothing on stdout but what was asked for (--list-inputs); warnings and errors stay.
    let say = |line: String| {
        if !args.quiet {
            println!("{line}");
        }
    };
    if let Some(v) = stats.counts.bound_violations {
        say(format!("check-bounds: {v} violations in {} light-cluster checks", stats.counts.bound_checks.unwrap_or(0)));
    }
    if cut_size {
        if let Some(path) = film.aovs.iter().find(|(a, _)| *a == Aov::CutSize).map(|_| output.with_extension("cutsize.png")) {
            let (lo, hi) = shadecut::render::film::png::write_false_colour(&path, &film, Aov::CutSize).map_err(|e| e.to_string())?;
            say(format!("wrote {} (cut size {lo:.0} blue .. {hi:.0} red)", path.display()));
        }
        let mean = stats.values.cut_size_mean.unwrap_or(0.0);
        let (max, at_max) = (stats.counts.cut_size_max.unwrap_or(0), 100.0 * stats.values.max_cut_fraction.unwrap_or(0.0));
        match kind {
            IntegratorKind::Mdlc => say(format!("mdlc: mean cut {mean:.1} pairs per pixel, max {max}, {at_max:.2}% of pixels at their budget (max_cut {} per gather point)", scene.lightcuts.max_cut)),
            _ => say(format!("lightcuts: mean cut {mean:.1}, max {max}, {at_max:.2}% of gather points at max_cut {}", scene.lightcuts.max_cut)),
        }
    }
    if kind == IntegratorKind::Photon && !args.quiet {
        print_photon_summary(&stats);
    }
    if let Some(path) = &args.stats {
        let text = serde_json::to_string_pretty(&stats.to_json()).map_err(|e| e.to_string())?;
        shadecut::output::write_bytes_atomically(path, (text + "\n").as_bytes()).map_err(|e| format!("{}: cannot write the stats: {e}", path.display()))?;
    }
    if !args.quiet {
        let m = film.mean();
        println!("wrote {} and {} ({}x{}, {} spp, {}, {:.2} s; mean RGB {:.4} {:.4} {:.4})", output.display(), png.display(), window.width(), window.height(), scene.render.spp, kind.name(), started.elapsed().as_secs_f64(), m.x, m.y, m.z);
    }
    Ok(())
}

/// The files a render writes: the EXR, its PNG preview, the cut-size picture of lightcuts and
/// mdlc, and the stats. `-o` names the EXR, so it must end in `.exr`: the PNG preview goes
/// beside it with `.png` (`-o out.png` used to write the EXR there and then overwrite it with
/// the PNG).
fn outputs(output: &Path, cut_size: bool, stats: Option<&Path>) -> Result<Vec<Output>, String> {
    if !output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        return Err(format!("-o {}: the output is an OpenEXR image and its name must end in .exr (the PNG preview is written beside it, as {})", output.display(), output.with_extension("png").display()));
    }
    let mut list = vec![Output::new("-o", output), Output::new("the PNG preview", output.with_extension("png"))];
    if cut_size {
        list.push(Output::new("the cut-size picture", output.with_extension("cutsize.png")));
    }
    list.extend(stats.map(|s| Output::new("--stats", s)));
    Ok(list)
}
