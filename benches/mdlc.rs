//! Multidimensional lightcuts: how the cost grows with eye rays per pixel
//! (`cargo bench --bench mdlc`; `SHADECUT_BENCH_SUMMARY_ONLY=1` prints the summary only).
//!
//! On a 16x16 crop of scenes/tableau-dof.toml (depth of field, so a pixel's gather points
//! spread over the surfaces the lens blurs together), single thread, fixed seed:
//! - `mdlc` and per-eye-ray `lightcuts` at spp = 1, 4, 16, 64, 256 on the same VPLs: pairs
//!   (mdlc) or clusters summed over the pixel's eye rays (lightcuts) per pixel, render time by
//!   wall clock and by the thread's CPU time, and the ratio lightcuts / mdlc;
//! - `brute` (every gather point x every VPL) against `mdlc` at spp 16: time and evaluation
//!   ratios (brute's shadow rays against mdlc's shadow rays + s1 + s3/s2 bound evaluations),
//!   and the error of mdlc against brute;
//! - mdlc at spp 16 with interval (s3) against hand-written bounds over gather clusters:
//!   pairs per pixel, time and error.
//!
//! The summary prints first; then one small criterion group (mdlc at 16 spp on an 8x8 crop)
//! for regression tracking.

use std::time::{Duration, Instant};

use common::{loadavg, no_progress, one_thread, root, thread_cpu};
use criterion::{Criterion, criterion_group};
use shadecut::render::film::metrics::compare;
use shadecut::render::film::{Film, Window};
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{BoundsKind, IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;

mod common;

const SCENE: &str = "scenes/tableau-dof.toml";
const CROP: u32 = 16;
const SPPS: [u32; 5] = [1, 4, 16, 64, 256];

fn load() -> Scene {
    Scene::load(&root().join(SCENE), &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The crop: `CROP` x `CROP` pixels centred on the (blurred) front of the green sphere and
/// the table edge below it, where the lens mixes surfaces at different depths.
fn crop(scene: &Scene) -> Window {
    let (w, h) = (scene.render.width, scene.render.height);
    // The green sphere's silhouette, at about (0.42 w, 0.6 h) of the frame.
    let (cx, cy) = ((w as f32 * 0.42) as u32, (h as f32 * 0.6) as u32);
    let (x0, y0) = (cx.saturating_sub(CROP / 2).min(w - CROP), cy.saturating_sub(CROP / 2).min(h - CROP));
    Window { x0, y0, x1: x0 + CROP, y1: y0 + CROP }
}

struct Run {
    film: Film,
    stats: Stats,
    /// Wall time of the render phase (VPLs and light tree excluded), and the job's CPU time.
    render: f64,
    cpu: f64,
}

impl Run {
    fn count(&self, name: &str) -> u64 {
        self.stats.counts.get(name).copied().unwrap_or(0)
    }
}

fn run(pool: &rayon::ThreadPool, scene: &Scene, window: Window) -> Run {
    let mut stats = Stats::default();
    let (film, cpu) = pool.install(|| {
        let c0 = thread_cpu().0;
        let film = render(scene, window, &[], &JobOptions::default(), &no_progress, &mut stats).unwrap_or_else(|e| panic!("{e}"));
        (film, thread_cpu().0 - c0)
    });
    let name = format!("render {}", scene.render.integrator.name());
    let render = stats.phases.iter().filter(|(n, _)| *n == name).map(|(_, t)| t.as_secs_f64()).sum();
    Run { film, stats, render, cpu }
}

fn summary() {
    let pool = one_thread();
    let start = Instant::now();
    let mut scene = load();
    let w = crop(&scene);
    println!(
        "\n== mdlc: cost against eye rays ({SCENE}, {}x{} crop x {}..{} y {}..{} of {}x{}; aperture {}; error {}, max cut {}; single thread; load average at start {}) ==",
        w.width(),
        w.height(),
        w.x0,
        w.x1,
        w.y0,
        w.y1,
        scene.render.width,
        scene.render.height,
        scene.camera.aperture,
        scene.lightcuts.error,
        scene.lightcuts.max_cut,
        loadavg()
    );
    // Warm-up: compiles s1, s2 and s3 (s3 compiles on first use, inside the render phase).
    scene.render.integrator = IntegratorKind::Mdlc;
    scene.render.spp = 4;
    let warm = run(&pool, &scene, Window { x0: w.x0, y0: w.y0, x1: w.x0 + 4, y1: w.y0 + 4 });
    let px = w.pixels() as f64;
    println!("{} VPLs; {} pixels", warm.count("vpls"), w.pixels());
    println!(
        "{:>5} {:>12} {:>10} {:>10} {:>14} {:>10} {:>10} {:>9} {:>9} {:>10}",
        "spp", "mdlc pairs/px", "mdlc s", "mdlc CPU", "lc clusters/px", "lc s", "lc CPU", "lc/mdlc", "lc/mdlc", "mdlc px"
    );
    println!("{:>5} {:>12} {:>10} {:>10} {:>14} {:>10} {:>10} {:>9} {:>9} {:>10}", "", "", "(wall)", "", "(x spp)", "(wall)", "", "(CPU)", "(pairs)", "(>1 gp)");
    let mut base: Option<(f64, f64, f64, f64)> = None;
    let mut mdlc16 = None;
    let mut lc16 = None;
    for spp in SPPS {
        scene.render.spp = spp;
        scene.render.integrator = IntegratorKind::Mdlc;
        let m = run(&pool, &scene, w);
        scene.render.integrator = IntegratorKind::Lightcuts;
        let l = run(&pool, &scene, w);
        let mp = m.count("cut_size_sum") as f64 / px;
        let lp = l.count("cut_size_sum") as f64 / px;
        println!(
            "{spp:>5} {mp:>12.1} {:>10.3} {:>10.3} {lp:>14.1} {:>10.3} {:>10.3} {:>8.2}x {:>8.2}x {:>10}",
            m.render,
            m.cpu,
            l.render,
            l.cpu,
            l.cpu / m.cpu,
            lp / mp,
            m.count("mdlc_pixels")
        );
        let b = *base.get_or_insert((mp, m.cpu, lp, l.cpu));
        if spp == SPPS[SPPS.len() - 1] {
            println!(
                "mdlc from spp 1 to {spp} ({spp}x the eye rays): pairs {:.2}x, CPU time {:.2}x; lightcuts: clusters {:.1}x, CPU time {:.1}x (the MDLC paper: 256x sampling at 6.7x the cost)",
                mp / b.0,
                m.cpu / b.1,
                lp / b.2,
                l.cpu / b.3
            );
        }
        if spp == 16 {
            mdlc16 = Some(m);
            lc16 = Some(l);
        }
    }
    // Brute against mdlc at 16 spp.
    let m = mdlc16.expect("spp 16 is in SPPS");
    scene.render.spp = 16;
    scene.render.integrator = IntegratorKind::Brute;
    let b = run(&pool, &scene, w);
    let vpls = b.count("vpls");
    let gather = b.count("camera_rays");
    let (ms, m1, mb) = (m.count("shadow_rays"), m.count("shader_evals_s1"), m.count("shader_evals_s2"));
    let bs = b.count("shadow_rays");
    let e = compare(&m.film.rgb, &b.film.rgb, 0.02, 1e-3);
    println!("\n-- brute vs mdlc, 16 spp, same crop and VPLs --");
    println!("{:<8} {:>10} {:>10} {:>14} {:>14} {:>14}", "", "render s", "CPU s", "shadow rays", "s1 evals", "s3/s2 evals");
    println!("{:<8} {:>10.3} {:>10.3} {bs:>14} {:>14} {:>14}", "brute", b.render, b.cpu, b.count("shader_evals_s1"), "-");
    println!("{:<8} {:>10.3} {:>10.3} {ms:>14} {m1:>14} {mb:>14}", "mdlc", m.render, m.cpu);
    println!(
        "speed-up mdlc over brute: CPU time {:.1}x, render wall {:.1}x; evaluations: brute shadow rays / mdlc shadow rays {:.0}x, / mdlc (shadow rays + s1 + s3/s2) {:.0}x; eye rays x VPLs = {} pairs, / mdlc pairs {:.0}x",
        b.cpu / m.cpu,
        b.render / m.render,
        bs as f64 / ms.max(1) as f64,
        bs as f64 / (ms + m1 + mb).max(1) as f64,
        gather * vpls,
        (gather * vpls) as f64 / m.count("cut_size_sum").max(1) as f64
    );
    let el = compare(&lc16.expect("spp 16 is in SPPS").film.rgb, &b.film.rgb, 0.02, 1e-3);
    println!(
        "error vs brute (mean relative, pixels above 2%): mdlc {:.2}%, {:.1}%; lightcuts (per eye ray) {:.2}%, {:.1}%",
        100.0 * e.mean_relative,
        100.0 * e.fraction_above,
        100.0 * el.mean_relative,
        100.0 * el.fraction_above
    );
    // Interval (s3) against hand-written bounds, both over gather clusters.
    println!("\n-- bounds over gather clusters, mdlc 16 spp, same crop: interval (s2/s3) vs analytic (cones; every material here declares a model) --");
    println!("{:<10} {:>12} {:>10} {:>14} {:>14} {:>16}", "bounds", "pairs/px", "CPU s", "s3/s2 evals", "mean rel err", "px > 2% rel err");
    let mut cut = Vec::new();
    for (name, bounds) in [("interval", BoundsKind::Interval), ("analytic", BoundsKind::Analytic)] {
        scene.render.integrator = IntegratorKind::Mdlc;
        scene.lightcuts.bounds = bounds;
        let r = run(&pool, &scene, w);
        let e = compare(&r.film.rgb, &b.film.rgb, 0.02, 1e-3);
        let pairs = r.count("cut_size_sum") as f64 / px;
        println!("{name:<10} {pairs:>12.1} {:>10.3} {:>14} {:>13.2}% {:>15.1}%", r.cpu, r.count("shader_evals_s2"), 100.0 * e.mean_relative, 100.0 * e.fraction_above);
        cut.push((pairs, r.cpu));
    }
    scene.lightcuts.bounds = BoundsKind::Interval;
    println!("cut size interval / analytic {:.2}x, CPU time {:.2}x (the bounding-shaders paper, lightcuts: 2.8x cut, 2.6x time)", cut[0].0 / cut[1].0, cut[0].1 / cut[1].1);
    println!("(summary took {:.0} s; load average at end {})\n", start.elapsed().as_secs_f64(), loadavg());
}

fn bench_mdlc(c: &mut Criterion) {
    let pool = one_thread();
    let mut g = c.benchmark_group("mdlc");
    g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(2));
    let mut scene = load();
    scene.render.integrator = IntegratorKind::Mdlc;
    scene.render.spp = 16;
    let w = crop(&scene);
    let w = Window { x0: w.x0, y0: w.y0, x1: w.x0 + 8, y1: w.y0 + 8 };
    g.bench_function("tableau-dof/mdlc_8x8x16", |b| b.iter(|| run(&pool, &scene, w).render));
    g.finish();
}

criterion_group!(benches, bench_mdlc);

fn main() {
    common::summary_then_criterion(summary, benches);
}
