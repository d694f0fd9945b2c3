//! `shadecut render`: loads a scene, runs the integrator it (or the command line) names,
//! and writes the EXR, a PNG preview beside it, and optionally the stats.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;

use shadecut::render::film::{Aov, Window};
use shadecut::render::integrator::{self, Integrator, brute::Brute, path::PathTracer};
use shadecut::render::light::vpl;
use shadecut::render::scene::{IntegratorKind, Overrides, Scene};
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
    /// Extra channels: a comma-separated list of albedo, normal, position, depth, nan.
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
}

fn parse_integrator(s: &str) -> Result<IntegratorKind, String> {
    IntegratorKind::parse(s).ok_or_else(|| format!("unknown integrator `{s}` (expected path or brute)"))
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

pub fn run(args: RenderArgs) -> ExitCode {
    match render(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("{message}");
            ExitCode::FAILURE
        }
    }
}

fn render(args: &RenderArgs) -> Result<(), String> {
    if let Some(t) = args.threads {
        if t == 0 {
            return Err("--threads must be at least 1".into());
        }
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().map_err(|e| format!("cannot start {t} threads: {e}"))?;
    }
    let started = Instant::now();
    let mut stats = Stats::default();
    let overrides = Overrides { set: args.set.clone(), spp: args.spp, seed: args.seed, integrator: args.integrator };
    let scene = Scene::load(&args.scene, &overrides, &mut stats)?;
    let (w, h) = (scene.render.width, scene.render.height);
    let window = match args.crop {
        Some(c) if c.x1 > w || c.y1 > h => return Err(format!("--crop {},{},{},{} lies outside the {w}x{h} image", c.x0, c.y0, c.x1, c.y1)),
        Some(c) => c,
        None => Window::full(w, h),
    };
    let output = args.output.clone().unwrap_or_else(|| PathBuf::from(args.scene.file_stem().map_or("render".into(), |s| s.to_os_string())).with_extension("exr"));
    let mut aovs = args.aov.clone();
    aovs.dedup();

    let progress = Progress::new(args.quiet);
    let update = |d: usize, t: usize| progress.update(d, t);
    let kind = scene.render.integrator;
    let vpls;
    let integrator: Box<dyn Integrator> = match kind {
        IntegratorKind::Path => Box::new(PathTracer::for_scene(&scene)),
        IntegratorKind::Brute => {
            let t = Instant::now();
            vpls = vpl::generate(&scene);
            stats.phase("vpls", t.elapsed());
            stats.count("vpls", vpls.vpls.len() as u64);
            stats.count("vpls_direct", vpls.direct_count() as u64);
            stats.count("vpls_indirect", (vpls.vpls.len() - vpls.direct_count()) as u64);
            Box::new(Brute { vpls: &vpls })
        }
    };
    let t = Instant::now();
    let (film, counters) = integrator::render(&scene, integrator.as_ref(), window, &aovs, &update);
    progress.finish();
    stats.phase(&format!("render {}", kind.name()), t.elapsed());
    counters.record(&mut stats);
    stats.count("pixels", window.pixels() as u64);
    stats.count("spp", scene.render.spp as u64);
    if scene.camera.has_lens() {
        stats.count("lens_samples", counters.camera_rays);
    }
    let t = Instant::now();
    shadecut::render::film::exr::write(&output, &film)?;
    let png = output.with_extension("png");
    shadecut::render::film::png::write_rgb(&png, window.width(), window.height(), &film.rgb)?;
    stats.phase("write output", t.elapsed());
    stats.value("total_seconds", started.elapsed().as_secs_f64());
    if counters.nan_samples > 0 {
        eprintln!("warning: {} shader results or samples were not finite and were replaced by 0 (see the `nan` AOV)", counters.nan_samples);
    }
    if let Some(path) = &args.stats {
        let text = serde_json::to_string_pretty(&stats.to_json()).map_err(|e| e.to_string())?;
        std::fs::write(path, text + "\n").map_err(|e| format!("{}: cannot write the stats: {e}", path.display()))?;
    }
    if !args.quiet {
        let m = film.mean();
        println!("wrote {} and {} ({}x{}, {} spp, {}, {:.2} s; mean RGB {:.4} {:.4} {:.4})", output.display(), png.display(), window.width(), window.height(), scene.render.spp, kind.name(), started.elapsed().as_secs_f64(), m.x, m.y, m.z);
    }
    Ok(())
}
