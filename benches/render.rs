//! Renderer benchmarks (`cargo bench --bench render`), all single-threaded (a one-thread
//! rayon pool), fixed seeds:
//! - rays per second, closest hit and occlusion, on the Cornell box and the bunny scene:
//!   primary rays (camera through random pixels) and secondary rays (cosine directions from
//!   the surface points the primary rays hit), and shadow segments towards light samples;
//! - the path tracer's time per sample at 256x256 on the Cornell box (full GI);
//! - `brute` with about 55,000 VPLs on a 32x32 crop, extrapolated to 256x256;
//! - lightcuts against brute on the same VPLs and crop, side by side: time and evaluation
//!   ratios, and cut sizes with interval (s2) against analytic bounds (brute once, each
//!   lightcuts mode three times interleaved, median); on the Cornell box and, when
//!   scenes/tableau.toml exists, on it.
//!
//! The summary prints first, with a compact table at its end; then the criterion groups run
//! (skipped with SHADECUT_BENCH_SUMMARY_ONLY=1, as in benches/jit.rs).

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use common::{loadavg, no_progress, one_thread, root, thread_cpu};
use criterion::{Criterion, Throughput, criterion_group};
use glam::Vec3;
use shadecut::render::film::metrics::compare;
use shadecut::render::film::{Film, Window};
use shadecut::render::job::{JobOptions, render};
use shadecut::render::material::ShadingPoint;
use shadecut::render::sampling::{Rng, cosine_hemisphere};
use shadecut::render::scene::{BoundsKind, IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;

mod common;

const SEED: u64 = 7;
/// Rays per batch (one timed round traces the whole batch).
const BATCH: usize = 1 << 18;

fn load(path: &Path, set: &[(&str, &str)], spp: u32) -> Scene {
    let set = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Scene::load(path, &Overrides { set, spp: Some(spp), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

// ---------------------------------------------------------------------------------------
// Ray sets.

struct Rays {
    o: Vec<Vec3>,
    d: Vec<Vec3>,
}

/// Camera rays through uniformly random film positions (random pixels, jittered).
fn primary_rays(scene: &Scene, n: usize) -> Rays {
    let mut rng = Rng::new(SEED, 100, 0);
    let (mut o, mut d) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let (ro, rd) = scene.camera.ray(rng.uniform2(), rng.uniform2());
        o.push(ro);
        d.push(rd);
    }
    Rays { o, d }
}

/// Surface points seen by random camera rays (front or two-sided surfaces only), as
/// (shading point) records.
fn surface_points(scene: &Scene, n: usize) -> Vec<ShadingPoint> {
    let mut rng = Rng::new(SEED, 101, 0);
    let mut out = Vec::with_capacity(n);
    let mut tries = 0usize;
    while out.len() < n && tries < 20 * n {
        tries += 1;
        let (o, d) = scene.camera.ray(rng.uniform2(), rng.uniform2());
        let Some(s) = scene.accel.trace(o, d) else { continue };
        let mat = scene.material_of_shape(s.shape);
        if let Some(sp) = ShadingPoint::new(&s, d, mat.two_sided) {
            out.push(sp);
        }
    }
    out
}

/// Cosine-distributed rays about the shading normal from surface points: incoherent.
fn secondary_rays(scene: &Scene, n: usize) -> Rays {
    let pts = surface_points(scene, n);
    let mut rng = Rng::new(SEED, 102, 0);
    let (mut o, mut d) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for sp in &pts {
        let wi = cosine_hemisphere(sp.n, rng.uniform2());
        o.push(sp.spawn(wi));
        d.push(wi);
    }
    Rays { o, d }
}

/// Shadow segments from surface points to light samples (next-event estimation's rays).
fn light_segments(scene: &Scene, n: usize) -> Vec<(Vec3, Vec3)> {
    let pts = surface_points(scene, n);
    let mut rng = Rng::new(SEED, 103, 0);
    let mut out = Vec::with_capacity(n);
    for sp in &pts {
        if let Some(ls) = scene.lights.sample(sp.p, rng.uniform(), rng.uniform2())
            && let Some(q) = ls.point
        {
            out.push((sp.spawn(ls.wi), q));
        }
    }
    out
}

/// Medians over `rounds` of M rays per second of `f` over the batch: by wall time and by
/// the thread's CPU time.
fn mrays(n: usize, rounds: usize, mut f: impl FnMut() -> usize) -> (f64, f64, usize) {
    let mut hits = 0;
    let (mut wall, mut cpu): (Vec<f64>, Vec<f64>) = (0..rounds)
        .map(|_| {
            let c0 = thread_cpu().0;
            let t = Instant::now();
            hits = f();
            let w = t.elapsed().as_secs_f64();
            let c = thread_cpu().0 - c0;
            (n as f64 / w / 1e6, n as f64 / c / 1e6)
        })
        .unzip();
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    (wall[wall.len() / 2], cpu[cpu.len() / 2], hits)
}

fn closest_all(scene: &Scene, r: &Rays) -> usize {
    r.o.iter().zip(&r.d).filter(|(o, d)| black_box(scene.accel.closest(**o, **d, f32::INFINITY)).is_some()).count()
}

fn occluded_all(scene: &Scene, r: &Rays) -> usize {
    r.o.iter().zip(&r.d).filter(|(o, d)| black_box(scene.accel.occluded(**o, **d, f32::INFINITY))).count()
}

fn visible_all(scene: &Scene, s: &[(Vec3, Vec3)]) -> usize {
    s.iter().filter(|(a, b)| black_box(scene.accel.visible(*a, *b))).count()
}

// ---------------------------------------------------------------------------------------
// Renders.

/// A centred crop of `size` x `size` pixels.
fn centre_crop(scene: &Scene, size: u32) -> Window {
    let (w, h) = (scene.render.width, scene.render.height);
    let (cw, ch) = (size.min(w), size.min(h));
    let (x0, y0) = ((w - cw) / 2, (h - ch) / 2);
    Window { x0, y0, x1: x0 + cw, y1: y0 + ch }
}

struct Run {
    film: Film,
    stats: Stats,
    /// Wall time of the whole job (VPLs, tree, bound compilation, render).
    total: f64,
    /// CPU time of the job's thread, and its time runnable but waiting for a core.
    cpu: f64,
    waiting: f64,
}

impl Run {
    fn phase(&self, name: &str) -> f64 {
        self.stats.phases.iter().filter(|(n, _)| n == name).map(|(_, t)| t.as_secs_f64()).sum()
    }
    fn count(&self, name: &str) -> u64 {
        self.stats.counts.get(name).copied().unwrap_or(0)
    }
}

fn run(pool: &rayon::ThreadPool, scene: &Scene, window: Window) -> Run {
    let mut stats = Stats::default();
    let t = Instant::now();
    let (film, cpu, waiting) = pool.install(|| {
        let (c0, w0) = thread_cpu();
        let film = render(scene, window, &[], &JobOptions::default(), &no_progress, &mut stats).unwrap_or_else(|e| panic!("{e}"));
        let (c1, w1) = thread_cpu();
        (film, c1 - c0, w1 - w0)
    });
    Run { film, stats, total: t.elapsed().as_secs_f64(), cpu, waiting }
}

/// One row of the compact table.
struct Row {
    what: String,
    value: String,
}

fn row(rows: &mut Vec<Row>, what: impl Into<String>, value: impl Into<String>) {
    rows.push(Row { what: what.into(), value: value.into() });
}

fn rays_section(rows: &mut Vec<Row>) {
    println!("\n-- rays per second (single thread; median of 9 rounds over {BATCH} rays each; by wall and by thread CPU time) --");
    println!("{:<8} {:<28} {:>10} {:>10} {:>10}", "scene", "rays", "M/s wall", "M/s CPU", "hit/occl.");
    for (label, file) in [("cornell", "scenes/cornell.toml"), ("bunny", "scenes/bunny.toml")] {
        let scene = load(&root().join(file), &[], 1);
        let prim = primary_rays(&scene, BATCH);
        let sec = secondary_rays(&scene, BATCH);
        let seg = light_segments(&scene, BATCH);
        let n_sec = sec.o.len();
        let n_seg = seg.len();
        let cases: [(&str, usize, Box<dyn Fn() -> usize>); 5] = [
            ("primary closest", BATCH, Box::new(|| closest_all(&scene, &prim))),
            ("primary occluded", BATCH, Box::new(|| occluded_all(&scene, &prim))),
            ("secondary closest", n_sec, Box::new(|| closest_all(&scene, &sec))),
            ("secondary occluded", n_sec, Box::new(|| occluded_all(&scene, &sec))),
            ("shadow segment to light", n_seg, Box::new(|| visible_all(&scene, &seg))),
        ];
        for (name, n, f) in cases {
            let (rate, cpu, hits) = mrays(n, 9, f);
            println!("{label:<8} {name:<28} {rate:>10.2} {cpu:>10.2} {:>9.1}%", 100.0 * hits as f64 / n as f64);
            row(rows, format!("{label} {name} (M rays/s wall / CPU)"), format!("{rate:.2} / {cpu:.2}"));
        }
        println!("{label:<8} ({} primitives; {n_sec} secondary rays, {n_seg} light segments)", scene.accel.primitive_count());
    }
}

fn path_section(pool: &rayon::ThreadPool, rows: &mut Vec<Row>) {
    let spp = 4;
    println!("\n-- path tracer, Cornell box 256x256, {spp} spp, full GI (single thread; median of 3) --");
    let scene = load(&root().join("scenes/cornell.toml"), &[], spp);
    let w = Window::full(scene.render.width, scene.render.height);
    let mut runs: Vec<Run> = (0..3).map(|_| run(pool, &scene, w)).collect();
    runs.sort_by(|a, b| a.phase("render path").total_cmp(&b.phase("render path")));
    let r = &runs[1];
    let t = r.phase("render path");
    let samples = w.pixels() as f64 * spp as f64;
    let ns = t * 1e9 / samples;
    let ns_cpu = r.cpu * 1e9 / samples;
    let rays = r.count("closest_hit_rays") + r.count("shadow_rays");
    println!("job CPU time {:.3} s ({ns_cpu:.0} ns per sample by CPU time; {:.3} s runnable but waiting for a core)", r.cpu, r.waiting);
    println!(
        "render {t:.3} s wall (runs {:.3} / {:.3} / {:.3} s): {ns:.0} ns per sample; 256x256x1spp {:.3} s; {:.2} closest + {:.2} shadow rays per sample, {:.2} M rays/s overall",
        runs[0].phase("render path"),
        runs[1].phase("render path"),
        runs[2].phase("render path"),
        t / spp as f64,
        r.count("closest_hit_rays") as f64 / samples,
        r.count("shadow_rays") as f64 / samples,
        rays as f64 / t / 1e6
    );
    row(rows, "path: ns per sample (cornell 256x256x4; wall / CPU)", format!("{ns:.0} / {ns_cpu:.0}"));
    row(rows, "path: 256x256x1spp (s)", format!("{:.3}", t / spp as f64));
}

fn brute55k_section(pool: &rayon::ThreadPool, rows: &mut Vec<Row>) {
    println!("\n-- brute, Cornell box, vpl.direct = 5000, vpl.indirect = 22700 (single thread, 32x32 centre crop, 1 spp) --");
    let mut scene = load(&root().join("scenes/cornell.toml"), &[("vpl.direct", "5000"), ("vpl.indirect", "22700")], 1);
    scene.render.integrator = IntegratorKind::Brute;
    let crop = centre_crop(&scene, 32);
    let r = run(pool, &scene, crop);
    let t = r.phase("render brute");
    let vpls = r.count("vpls");
    let px = crop.pixels() as f64;
    let full = (scene.render.width * scene.render.height) as f64;
    let shadow = r.count("shadow_rays");
    println!(
        "{vpls} VPLs ({} direct, {} indirect) generated in {:.3} s; render {t:.2} s for {} pixels: {:.2} ms per pixel; {shadow} shadow rays ({:.1}% of pixels x VPLs), {:.2} M shadow rays/s",
        r.count("vpls_direct"),
        r.count("vpls_indirect"),
        r.phase("vpls"),
        crop.pixels(),
        t * 1e3 / px,
        100.0 * shadow as f64 / (px * vpls as f64),
        shadow as f64 / t / 1e6
    );
    println!("job CPU time {:.2} s ({:.2} ms per pixel; {:.2} s runnable but waiting for a core)", r.cpu, r.cpu * 1e3 / px, r.waiting);
    println!("EXTRAPOLATED to 256x256x1spp: {:.0} s wall, {:.0} s CPU (per-pixel time of the crop x 65,536)", t / px * full, r.cpu / px * full);
    row(rows, format!("brute {vpls} VPLs: ms per pixel (32x32 crop)"), format!("{:.2}", t * 1e3 / px));
    row(rows, "brute 55k: 256x256 EXTRAPOLATED (s wall / CPU)", format!("{:.0} / {:.0}", t / px * full, r.cpu / px * full));
}

/// Brute, lightcuts with interval bounds and lightcuts with analytic bounds on the same
/// VPLs and crop, one after the other in this run.
fn lightcuts_section(pool: &rayon::ThreadPool, rows: &mut Vec<Row>, label: &str, path: &Path, set: &[(&str, &str)], crop_size: u32) {
    let mut scene = load(path, set, 1);
    let crop = centre_crop(&scene, crop_size);
    println!(
        "\n-- lightcuts vs brute, {label} ({}x{} of {}x{}, centre crop; 1 spp; vpl.direct {}, vpl.indirect {} light paths; error {}, max cut {}; single thread) --",
        crop.width(),
        crop.height(),
        scene.render.width,
        scene.render.height,
        scene.vpl.direct,
        scene.vpl.indirect,
        scene.lightcuts.error,
        scene.lightcuts.max_cut
    );
    scene.render.integrator = IntegratorKind::Brute;
    let b = run(pool, &scene, crop);
    // Lightcuts is cheap: three runs of each bound mode, interleaved, and the median of each.
    scene.render.integrator = IntegratorKind::Lightcuts;
    let (mut lis, mut las) = (Vec::new(), Vec::new());
    for _ in 0..3 {
        scene.lightcuts.bounds = BoundsKind::Interval;
        lis.push(run(pool, &scene, crop));
        scene.lightcuts.bounds = BoundsKind::Analytic;
        las.push(run(pool, &scene, crop));
    }
    let median = |mut v: Vec<Run>| -> (Run, Vec<f64>) {
        v.sort_by(|a, b| a.cpu.total_cmp(&b.cpu));
        let times = v.iter().map(|r| r.phase("render lightcuts")).collect();
        (v.swap_remove(1), times)
    };
    let ((li, ti_all), (la, ta_all)) = (median(lis), median(las));
    let vpls = b.count("vpls");
    let px = crop.pixels() as u64;
    let gather = li.count("gather_points").max(1);
    let pairs = gather * vpls;
    let tb = b.phase("render brute");
    println!("{vpls} VPLs; {gather} gather points; pixels x VPLs = {pairs} gather-light pairs ({} pixels)", px);
    println!("{:<22} {:>9} {:>9} {:>12} {:>12} {:>12} {:>9} {:>9} {:>9} {:>9}", "integrator", "render s", "total s", "shadow rays", "s1 evals", "s2 evals", "mean cut", "max cut", "x time", "x evals");
    println!("{:<22} {:>9.3} {:>9.3} {:>12} {:>12} {:>12} {:>9} {:>9} {:>9} {:>9}", "brute", tb, b.total, b.count("shadow_rays"), b.count("shader_evals_s1"), "-", "-", "-", "1", "1");
    for (name, r) in [("lightcuts interval", &li), ("lightcuts analytic", &la)] {
        let t = r.phase("render lightcuts");
        let evals = r.count("shadow_rays");
        println!(
            "{name:<22} {t:>9.3} {:>9.3} {evals:>12} {:>12} {:>12} {:>9.1} {:>9} {:>8.0}x {:>8.0}x",
            r.total,
            r.count("shader_evals_s1"),
            r.count("shader_evals_s2"),
            r.stats.values.get("cut_size_mean").copied().unwrap_or(0.0),
            r.count("cut_size_max"),
            tb / t,
            pairs as f64 / evals.max(1) as f64
        );
        let e = compare(&r.film.rgb, &b.film.rgb, 0.02, 1e-3);
        let all = if name.ends_with("interval") { &ti_all } else { &ta_all };
        println!("    {name}: render times (wall) of the 3 runs {:.3} / {:.3} / {:.3} s (median by CPU time above)", all[0], all[1], all[2]);
        println!(
            "    {name}: phases light tree {:.3} s, compile bounds {:.3} s; vs brute: mean rel. error {:.2}%, {:.1}% of pixels above 2%; max-cut hits {}",
            r.phase("light tree"),
            r.phase("compile bounds"),
            100.0 * e.mean_relative,
            100.0 * e.fraction_above,
            r.count("max_cut_hits")
        );
    }
    let ci = li.stats.values.get("cut_size_mean").copied().unwrap_or(0.0);
    let ca = la.stats.values.get("cut_size_mean").copied().unwrap_or(0.0);
    let (ti, ta) = (li.phase("render lightcuts"), la.phase("render lightcuts"));
    println!(
        "speed-up (render time) interval {:.0}x, analytic {:.0}x; (total job time, VPLs and tree included) interval {:.0}x, analytic {:.0}x; (job CPU time) interval {:.1}x, analytic {:.1}x",
        tb / ti,
        tb / ta,
        b.total / li.total,
        b.total / la.total,
        b.cpu / li.cpu,
        b.cpu / la.cpu
    );
    println!("job CPU time (s): brute {:.3}, interval {:.3}, analytic {:.3}; runnable but waiting: {:.3}, {:.3}, {:.3}", b.cpu, li.cpu, la.cpu, b.waiting, li.waiting, la.waiting);
    println!(
        "gather-light evaluations: pairs / lightcuts shadow rays: interval {:.0}x, analytic {:.0}x; brute counted shadow rays (after back-face culling) / lightcuts: interval {:.0}x",
        pairs as f64 / li.count("shadow_rays").max(1) as f64,
        pairs as f64 / la.count("shadow_rays").max(1) as f64,
        b.count("shadow_rays") as f64 / li.count("shadow_rays").max(1) as f64
    );
    println!(
        "all shader evaluations: pairs / lightcuts (s1 + s2): interval {:.0}x, analytic {:.0}x",
        pairs as f64 / (li.count("shader_evals_s1") + li.count("shader_evals_s2")).max(1) as f64,
        pairs as f64 / (la.count("shader_evals_s1") + la.count("shader_evals_s2")).max(1) as f64
    );
    println!(
        "cut size interval / analytic = {ci:.1} / {ca:.1} = {:.3}x; render time interval / analytic = {:.3}x, job CPU time {:.3}x (the design paper, Tableau: 2376.6 / 850.1 = 2.80x cut, 2.61x total time)",
        ci / ca.max(1e-9),
        ti / ta,
        li.cpu / la.cpu
    );
    row(rows, format!("{label}: lightcuts speed-up, render wall (interval / analytic)"), format!("{:.1}x / {:.1}x", tb / ti, tb / ta));
    row(rows, format!("{label}: lightcuts speed-up, job CPU (interval / analytic)"), format!("{:.1}x / {:.1}x", b.cpu / li.cpu, b.cpu / la.cpu));
    row(rows, format!("{label}: pairs / lightcuts shadow rays (interval)"), format!("{:.0}x", pairs as f64 / li.count("shadow_rays").max(1) as f64));
    row(rows, format!("{label}: mean cut interval / analytic"), format!("{ci:.1} / {ca:.1} = {:.3}x", ci / ca.max(1e-9)));
}

fn summary() {
    let pool = one_thread();
    let start = Instant::now();
    println!("\n== shadecut renderer summary (one run, single thread; load average at start {}) ==", loadavg());
    let mut rows = Vec::new();
    rays_section(&mut rows);
    path_section(&pool, &mut rows);
    brute55k_section(&pool, &mut rows);
    // The paper's configuration: 5,000 direct VPLs and 50,000 indirect light paths.
    let paper = [("vpl.direct", "5000"), ("vpl.indirect", "50000")];
    lightcuts_section(&pool, &mut rows, "cornell", &root().join("scenes/cornell.toml"), &paper, 32);
    let tableau = root().join("scenes/tableau.toml");
    if tableau.is_file() {
        lightcuts_section(&pool, &mut rows, "tableau", &tableau, &paper, 32);
    } else {
        println!("\nTODO: scenes/tableau.toml does not exist yet: lightcuts vs brute on Tableau not measured");
        row(&mut rows, "tableau", "TODO (no scenes/tableau.toml)");
    }
    print_table(&rows);
    println!("(summary took {:.0} s; load average at end {})\n", start.elapsed().as_secs_f64(), loadavg());
    *TABLE.lock().expect("table") = rows.into_iter().map(|r| (r.what, r.value)).collect();
}

static TABLE: std::sync::Mutex<Vec<(String, String)>> = std::sync::Mutex::new(Vec::new());

fn print_table(rows: &[Row]) {
    println!("\n== summary table ==");
    let w = rows.iter().map(|r| r.what.len()).max().unwrap_or(0);
    for r in rows {
        println!("{:<w$}  {}", r.what, r.value);
    }
}

// ---------------------------------------------------------------------------------------
// Criterion groups (regression tracking; the summary above has the figures and ratios).

fn bench_rays(c: &mut Criterion) {
    let n = 1 << 14;
    let mut g = c.benchmark_group("rays");
    g.throughput(Throughput::Elements(n as u64)).sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    for (label, file) in [("cornell", "scenes/cornell.toml"), ("bunny", "scenes/bunny.toml")] {
        let scene = load(&root().join(file), &[], 1);
        let prim = primary_rays(&scene, n);
        let sec = secondary_rays(&scene, n);
        g.bench_function(format!("{label}/primary_closest"), |b| b.iter(|| closest_all(&scene, &prim)));
        g.bench_function(format!("{label}/primary_occluded"), |b| b.iter(|| occluded_all(&scene, &prim)));
        g.bench_function(format!("{label}/secondary_closest"), |b| b.iter(|| closest_all(&scene, &sec)));
        g.bench_function(format!("{label}/secondary_occluded"), |b| b.iter(|| occluded_all(&scene, &sec)));
    }
    g.finish();
}

fn bench_render(c: &mut Criterion) {
    let pool = one_thread();
    let mut g = c.benchmark_group("render");
    g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(2));
    let scene = load(&root().join("scenes/cornell.toml"), &[], 1);
    let crop = centre_crop(&scene, 32);
    g.bench_function("cornell/path_32x32x1", |b| b.iter(|| run(&pool, &scene, crop).total));
    let mut scene = load(&root().join("scenes/cornell.toml"), &[("vpl.direct", "500"), ("vpl.indirect", "2000")], 1);
    scene.render.integrator = IntegratorKind::Lightcuts;
    let crop = centre_crop(&scene, 16);
    g.bench_function("cornell/lightcuts_16x16_5k_vpls", |b| b.iter(|| run(&pool, &scene, crop).total));
    g.finish();
}

criterion_group!(benches, bench_rays, bench_render);

fn main() {
    if !common::summary_then_criterion(summary, benches) {
        return;
    }
    // The compact table again, after criterion's output.
    let rows: Vec<Row> = TABLE.lock().expect("table").iter().map(|(w, v)| Row { what: w.clone(), value: v.clone() }).collect();
    print_table(&rows);
}
