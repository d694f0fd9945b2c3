//! What inline interval arithmetic buys in renders (`cargo bench --bench interval_code`):
//! the same crops rendered with the bounding variants compiled `IntervalCode::Calls` (a
//! runtime call per interval operation) and `IntervalCode::Inline` (the default), single
//! thread, fixed seed, the two interleaved three times (median); the images must be the same
//! bits (the codes compute the same bounds), so the cuts are the same too.
//! - lightcuts (s2 bounds) on a 32x32 crop of the Cornell box, 16 eye rays per pixel;
//! - lightcuts on a 32x32 crop of scenes/tableau.toml (Phong, Ward, marble, über, 4 spp);
//! - multidimensional lightcuts (s3 over gather clusters) on a 16x16 crop of
//!   scenes/tableau-dof.toml at 16 eye rays per pixel.
//!
//! Also the compile time of s2 and s3 of every library shader under each code.

use std::time::Instant;

use common::{loadavg, no_progress, one_thread, root};
use shadecut::abi::Variant;
use shadecut::jit::{self, IntervalCode, JitOptions};
use shadecut::render::film::{Film, Window};
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;

mod common;

const CODES: [IntervalCode; 2] = [IntervalCode::Calls, IntervalCode::Inline];

struct Case {
    scene: &'static str,
    integrator: IntegratorKind,
    spp: u32,
    crop: u32,
    /// Crop centre as fractions of the frame.
    at: (f32, f32),
}

fn load(case: &Case, code: IntervalCode) -> Scene {
    let overrides = Overrides { spp: Some(case.spp), integrator: Some(case.integrator), jit: JitOptions { interval_code: code }, ..Overrides::default() };
    Scene::load(&root().join(case.scene), &overrides, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn window(scene: &Scene, case: &Case) -> Window {
    let (w, h) = (scene.render.width, scene.render.height);
    let (cx, cy) = ((w as f32 * case.at.0) as u32, (h as f32 * case.at.1) as u32);
    let (x0, y0) = (cx.saturating_sub(case.crop / 2).min(w - case.crop), cy.saturating_sub(case.crop / 2).min(h - case.crop));
    Window { x0, y0, x1: x0 + case.crop, y1: y0 + case.crop }
}

/// Renders and returns the image, the render phase's seconds and the cut size per pixel.
fn run(pool: &rayon::ThreadPool, scene: &Scene, w: Window) -> (Film, f64, f64) {
    let mut stats = Stats::default();
    let film = pool.install(|| render(scene, w, &[], &JobOptions::default(), &no_progress, &mut stats).unwrap_or_else(|e| panic!("{e}")));
    let name = format!("render {}", scene.render.integrator.name());
    let secs = stats.phases.iter().filter(|(n, _)| *n == name).map(|(_, t)| t.as_secs_f64()).sum();
    let cut = stats.counts.get("cut_size_sum").copied().unwrap_or(0) as f64 / w.pixels() as f64;
    (film, secs, cut)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn renders() {
    let pool = one_thread();
    let cases = [
        Case { scene: "scenes/cornell.toml", integrator: IntegratorKind::Lightcuts, spp: 16, crop: 32, at: (0.5, 0.6) },
        Case { scene: "scenes/tableau.toml", integrator: IntegratorKind::Lightcuts, spp: 4, crop: 32, at: (0.45, 0.55) },
        Case { scene: "scenes/tableau-dof.toml", integrator: IntegratorKind::Mdlc, spp: 16, crop: 16, at: (0.42, 0.6) },
    ];
    println!("\n== interval code in renders (single thread; render phase, median of 3 interleaved; load average at start {}) ==", loadavg());
    println!("{:<26} {:<10} {:>10} {:>10} {:>10} {:>9} {:>10}", "scene", "integrator", "cut/px", "calls s", "inline s", "speed-up", "same bits");
    for case in &cases {
        let scenes = CODES.map(|c| load(case, c));
        let w = window(&scenes[0], case);
        // Warm-up: s2/s3 compile on first use, inside the render phase.
        let small = Window { x0: w.x0, y0: w.y0, x1: w.x0 + 2, y1: w.y0 + 2 };
        for s in &scenes {
            run(&pool, s, small);
        }
        let mut times = [Vec::new(), Vec::new()];
        let mut films: Vec<Film> = Vec::new();
        let mut cut = 0.0;
        for _ in 0..3 {
            for (k, s) in scenes.iter().enumerate() {
                let (film, secs, c) = run(&pool, s, w);
                times[k].push(secs);
                cut = c;
                if films.len() < 2 {
                    films.push(film);
                }
            }
        }
        let bits = |f: &Film| f.rgb.iter().flat_map(|c| c.to_array()).map(f32::to_bits).collect::<Vec<_>>();
        let same = bits(&films[0]) == bits(&films[1]);
        let (calls, inline) = (median(times[0].clone()), median(times[1].clone()));
        println!("{:<26} {:<10} {:>10.1} {:>10.3} {:>10.3} {:>8.2}x {:>10}", case.scene, case.integrator.name(), cut, calls, inline, calls / inline, same);
    }
}

fn compile_times() {
    println!("\n== compile time of s2 + s3 per library shader (ms, best of 5) ==");
    println!("{:<18} {:>10} {:>10} {:>8}", "shader", "calls", "inline", "ratio");
    let dir = root().join("shaders");
    let mut files: Vec<_> = std::fs::read_dir(&dir).expect("shaders/").filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "sl")).collect();
    files.sort();
    for path in files {
        let Ok(shader) = shadecut::compile::compile_file(&path) else { continue };
        let ms = |code: IntervalCode| {
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    for v in [Variant::S2, Variant::S3] {
                        jit::compile_only(&shader, v, JitOptions { interval_code: code }).expect("compiles");
                    }
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        };
        let (c, i) = (ms(IntervalCode::Calls), ms(IntervalCode::Inline));
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        println!("{name:<18} {c:>10.2} {i:>10.2} {:>7.1}x", i / c);
    }
}

fn main() {
    renders();
    compile_times();
}
