//! Multidimensional lightcuts against brute force on the six 4x4 crops of issue 12
//! (`cargo bench --bench mdlc_crops`): scenes/tableau-dof.toml at 256 eye rays per pixel,
//! `vpl.indirect = 50000` (15,278 VPLs), the 2% threshold, one thread. Per crop: brute force
//! over every (gather point, VPL) pair, and mdlc with the shader's gather bounds from hulls
//! (`lightcuts.gather_bounds = "hulls"`, the default), with s3 over boxes (`"boxes"`) and
//! with the hand-written bounds (`lightcuts.bounds = "analytic"`), these three with the
//! issue's frame representatives and no spread rule; then hulls with the defaults
//! (`representatives = "pixel"`, `spread = 8`). Render seconds, pairs per pixel, speed-up
//! over brute force and mean relative error against it. One run each (the renders are
//! deterministic; brute force takes 2-11 s a crop). `SHADECUT_MDLC_CROPS=k` runs the first k
//! crops only.

use std::time::Instant;

use common::{loadavg, no_progress, one_thread, root};
use shadecut::render::film::metrics::compare;
use shadecut::render::film::{Film, Window};
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{BoundsKind, GatherBounds, IntegratorKind, Overrides, Representatives, Scene};
use shadecut::render::stats::Stats;

mod common;

/// The crops (x0, y0) of the issue, 4x4 each, and what is there.
const CROPS: [(u32, u32, &str); 6] = [(100, 60, "glossy, defocused"), (118, 88, "glossy, defocused"), (30, 40, "diffuse"), (200, 150, "diffuse"), (160, 120, "diffuse"), (60, 140, "diffuse")];

fn scene() -> Scene {
    let set = vec![("vpl.indirect".to_string(), "50000".to_string())];
    Scene::load(&root().join("scenes/tableau-dof.toml"), &Overrides { set, spp: Some(256), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Renders the window; returns the image, the render phase's seconds and pairs per pixel.
fn run(pool: &rayon::ThreadPool, scene: &Scene, w: Window) -> (Film, f64, f64) {
    let mut stats = Stats::default();
    let t = Instant::now();
    let film = pool.install(|| render(scene, w, &[], &JobOptions::default(), &no_progress, &mut stats).unwrap_or_else(|e| panic!("{e}")));
    let name = format!("render {}", scene.render.integrator.name());
    let secs: f64 = stats.phases.iter().filter(|(n, _)| *n == name).map(|(_, t)| t.as_secs_f64()).sum();
    let secs = if secs > 0.0 { secs } else { t.elapsed().as_secs_f64() };
    (film, secs, stats.counts.get("cut_size_sum").copied().unwrap_or(0) as f64 / w.pixels() as f64)
}

fn main() {
    let pool = one_thread();
    let n = std::env::var("SHADECUT_MDLC_CROPS").ok().and_then(|v| v.parse().ok()).unwrap_or(CROPS.len()).min(CROPS.len());
    println!("mdlc_crops: tableau-dof 4x4 crops, 256 eye rays, vpl.indirect 50000, one thread, load {}", loadavg());
    println!("| crop | what | brute | frame draws, spread 0: mdlc hulls: s, x, pairs, err | boxes | hand-written | pairs hulls / hand-written | defaults: mdlc hulls |");
    println!("|---|---|---|---|---|---|---|---|");
    for &(x0, y0, what) in &CROPS[..n] {
        let w = Window { x0, y0, x1: x0 + 4, y1: y0 + 4 };
        let mut s = scene();
        s.render.integrator = IntegratorKind::Brute;
        let (brute, tb, _) = run(&pool, &s, w);
        let mut cells = Vec::new();
        let mut pairs = Vec::new();
        let defaults = (s.lightcuts.representatives, s.lightcuts.spread);
        for (gather, bounds, draws) in [(GatherBounds::Hulls, BoundsKind::Interval, None), (GatherBounds::Boxes, BoundsKind::Interval, None), (GatherBounds::Hulls, BoundsKind::Analytic, None), (GatherBounds::Hulls, BoundsKind::Interval, Some(defaults))] {
            s.render.integrator = IntegratorKind::Mdlc;
            s.lightcuts.gather_bounds = gather;
            s.lightcuts.bounds = bounds;
            (s.lightcuts.representatives, s.lightcuts.spread) = draws.unwrap_or((Representatives::Frame, 0.0));
            let (img, t, p) = run(&pool, &s, w);
            let e = compare(&img.rgb, &brute.rgb, 0.02, 1e-3);
            cells.push(format!("{t:.3} s, {:.0}x, {p:.0}, {:.2}%", tb / t, 100.0 * e.mean_relative));
            pairs.push(p);
        }
        println!("| {x0},{y0},{},{} | {what} | {tb:.2} s | {} | {:.2}x | {} |", x0 + 4, y0 + 4, cells[..3].join(" | "), pairs[0] / pairs[2], cells[3]);
    }
}
