//! The path tracer's BSDF sampling, `cosine` against `bounds`, on a scene (default
//! scenes/glossy.toml): MSE against a high-sample reference, render time on one thread, and
//! MSE × time, for the whole image and for a crop around each object (the pixels whose
//! centre ray hits it first, as a bounding box), all in one run, side by side. `bounds` is
//! run with the path tracer's build settings and with each `--settings` given, and with the
//! importance function on every material as well as on the ones the probe picks.
//!
//! ```sh
//! cargo run --release -- render scenes/glossy.toml --spp 8192 --seed 1000 -o /tmp/glossy-ref.exr
//! cargo run --release --example bsdf_sampling -- /tmp/glossy-ref.exr --cosine-spp 64 --bounds-spp 8
//! ```
//!
//! `--set KEY=VALUE` changes the scene as `shadecut render --set` does (the reference must
//! be rendered with the same), `--settings D:K,...` adds build settings to compare (the
//! builds are per pixel and material, at the camera's hits).
//!
//! Every configuration is rendered with seeds 0, 1, ... (`--seeds N`, default 2): MSE is the
//! first render's against the reference (whose own error is in it too), "variance" the
//! per-pixel sample variance over the renders (the variance of one render, free of the
//! reference: the estimators are unbiased), "median pixel variance" its median over the
//! pixels (robust to the rare bright caustic paths that dominate the mean on
//! scenes/glossy.toml), time the mean over the renders; each gain is cosine's product with
//! the time over the row's. The configurations are rendered in turn, seed by seed, so that
//! a drift in the machine's speed falls on all of them alike. `--probe-only`
//! leaves out the rows with the importance function on every material; `--per-sample D:K`
//! adds rows that build one importance function per eye sample (not per pixel), and
//! `--shares` prints where the image's variance is (per object, and in its 1% noisiest
//! pixels); `--crops NAME,...` renders only those crops (`image` or objects' names).
//! `--one-light`
//! adds rows whose next-event estimation picks one light by power (the default samples
//! every light of a scene with 2 to 8).
//!
//! Time is the rendering thread's CPU time (`/proc/thread-self/schedstat`), which another
//! process's load inflates much less than wall time. MSE is over pixels and channels.

#[path = "../benches/common/mod.rs"]
mod common;

use std::path::PathBuf;

use glam::{Vec2, Vec3};
use shadecut::abi::Variant;
use shadecut::render::film::exr::read;
use shadecut::render::film::metrics::compare;
use shadecut::render::film::Window;
use shadecut::render::importance::BuildSettings;
use shadecut::render::integrator::bsdf::choose_materials;
use shadecut::render::integrator::path::{PATH_IMPORTANCE, PathTracer};
use shadecut::render::film::FirstHit;
use shadecut::render::integrator::{Integrator, PixelIntegrator, render};
use shadecut::render::sampling::Rng;
use shadecut::render::stats::RenderCounters;
use shadecut::render::light::NextEvent;
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::Stats;

struct Args {
    reference: PathBuf,
    scene: PathBuf,
    cosine_spp: u32,
    bounds_spp: u32,
    settings: Vec<BuildSettings>,
    /// `--set KEY=VALUE`, as for `shadecut render`.
    set: Vec<(String, String)>,
    /// Also rows whose next-event estimation picks one light by power.
    one_light: bool,
    /// Renders per configuration, with seeds 0, 1, ... (at least 2).
    seeds: u64,
    /// No rows with the importance function on every material.
    probe_only: bool,
    /// Rows that build per eye sample instead of per pixel (`--per-sample D:K,...`).
    per_sample: Vec<BuildSettings>,
    /// Print where the image's variance is, per configuration.
    shares: bool,
    /// Only these crops (`--crops image,phong-sharp,...`; all when empty).
    crops: Vec<String>,
}

fn args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args { reference: PathBuf::new(), scene: common::root().join("scenes/glossy.toml"), cosine_spp: 64, bounds_spp: 8, settings: Vec::new(), set: Vec::new(), one_light: false, seeds: 2, probe_only: false, per_sample: Vec::new(), shares: false, crops: Vec::new() };
    let mut reference = None;
    while let Some(x) = it.next() {
        let mut value = || it.next().ok_or(format!("{x} needs a value"));
        match x.as_str() {
            "--scene" => a.scene = PathBuf::from(value()?),
            "--cosine-spp" => a.cosine_spp = value()?.parse().map_err(|e| format!("--cosine-spp: {e}"))?,
            "--bounds-spp" => a.bounds_spp = value()?.parse().map_err(|e| format!("--bounds-spp: {e}"))?,
            "--one-light" => a.one_light = true,
            "--probe-only" => a.probe_only = true,
            "--shares" => a.shares = true,
            "--crops" => a.crops = value()?.split(',').map(str::to_string).collect(),
            "--per-sample" => a.per_sample.extend(build_settings(&value()?)?),
            "--seeds" => a.seeds = value()?.parse::<u64>().map_err(|e| format!("--seeds: {e}"))?.max(2),
            "--set" => {
                let v = value()?;
                let (k, val) = v.split_once('=').ok_or(format!("--set {v}: expected KEY=VALUE"))?;
                a.set.push((k.to_string(), val.to_string()));
            }
            // DEPTH:K[,DEPTH:K...]
            "--settings" => a.settings.extend(build_settings(&value()?)?),
            _ if reference.is_none() => reference = Some(PathBuf::from(&x)),
            _ => return Err(format!("unexpected argument {x}")),
        }
    }
    a.reference = reference.ok_or("usage: bsdf_sampling REFERENCE.exr [--scene S] [--cosine-spp N] [--bounds-spp N] [--settings D:K,...] [--set KEY=VALUE] [--one-light] [--seeds N] [--probe-only] [--per-sample D:K,...] [--shares] [--crops NAME,...]")?;
    Ok(a)
}

/// `DEPTH:K[,DEPTH:K...]` as build settings.
fn build_settings(list: &str) -> Result<Vec<BuildSettings>, String> {
    list.split(',')
        .map(|s| {
            let (d, k) = s.split_once(':').ok_or(format!("{s}: expected DEPTH:K"))?;
            let (d, k) = (d.parse().map_err(|e| format!("{s}: {e}"))?, k.parse().map_err(|e| format!("{s}: {e}"))?);
            Ok(BuildSettings { initial_depth: d, refinements: k, ..PATH_IMPORTANCE })
        })
        .collect()
}

/// The crop of each object: the bounding box of the pixels whose centre ray hits it first.
fn object_crops(scene: &Scene) -> Vec<(String, Window)> {
    let (w, h) = (scene.render.width, scene.render.height);
    let mut boxes: Vec<Option<Window>> = vec![None; scene.accel.shapes.len()];
    for y in 0..h {
        for x in 0..w {
            let (o, d) = scene.camera.ray(Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32), Vec2::ZERO);
            let Some(hit) = scene.accel.closest(o, d, f32::INFINITY) else { continue };
            let s = scene.accel.surface(o, d, hit).shape as usize;
            let b = boxes[s].get_or_insert(Window { x0: x, y0: y, x1: x + 1, y1: y + 1 });
            *b = Window { x0: b.x0.min(x), y0: b.y0.min(y), x1: b.x1.max(x + 1), y1: b.y1.max(y + 1) };
        }
    }
    // Floor and wall cover the whole image: only the objects.
    scene.accel.shapes.iter().zip(boxes).filter_map(|(s, b)| b.filter(|b| b.pixels() < (w * h / 4) as usize).map(|b| (s.name.clone(), b))).collect()
}

/// The variance of one render, from renders with independent seeds: the per-pixel,
/// per-channel sample variance, averaged; and the median over the pixels of the per-pixel
/// variance (mean over the channels), which single rare bright paths do not move.
fn variance_of_one(films: &[&[Vec3]]) -> (f64, f64, Vec<f64>) {
    let n = films.len() as f64;
    let mut per_pixel = Vec::with_capacity(films[0].len());
    for i in 0..films[0].len() {
        let mut v_sum = 0.0;
        for c in 0..3 {
            let v: Vec<f64> = films.iter().map(|f| f[i][c] as f64).collect();
            let mean = v.iter().sum::<f64>() / n;
            v_sum += v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        }
        per_pixel.push(v_sum / 3.0);
    }
    let mean = per_pixel.iter().sum::<f64>() / per_pixel.len() as f64;
    let mut sorted = per_pixel.clone();
    sorted.sort_by(f64::total_cmp);
    (mean, sorted[sorted.len() / 2], per_pixel)
}

/// Where a full image's variance is (`per_pixel`, the variance of each pixel): the share of
/// the pixels whose centre ray hits each object first, and of the 1% of pixels with the
/// largest variance.
fn variance_shares(scene: &Scene, per_pixel: &[f64]) -> String {
    let (w, h) = (scene.render.width, scene.render.height);
    let total: f64 = per_pixel.iter().sum();
    let mut by_shape = vec![0.0; scene.accel.shapes.len() + 1];
    for (i, v) in per_pixel.iter().enumerate() {
        let (x, y) = ((i as u32 % w) as f32, (i as u32 / w) as f32);
        let (o, d) = scene.camera.ray(Vec2::new((x + 0.5) / w as f32, (y + 0.5) / h as f32), Vec2::ZERO);
        let shape = scene.accel.closest(o, d, f32::INFINITY).map_or(scene.accel.shapes.len(), |hit| scene.accel.surface(o, d, hit).shape as usize);
        by_shape[shape] += v;
    }
    let mut sorted = per_pixel.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let top: f64 = sorted[..sorted.len().div_ceil(100)].iter().sum();
    let objects: Vec<String> = by_shape.iter().enumerate().filter(|(_, v)| **v > 0.001 * total).map(|(s, v)| format!("{} {:.1}%", scene.accel.shapes.get(s).map_or("(background)", |x| x.name.as_str()), 100.0 * v / total)).collect();
    format!("{}; the top 1% of pixels {:.1}%", objects.join(", "), 100.0 * top / total)
}

/// The path tracer with one importance function per eye sample (its lone camera hit, as
/// `Integrator::radiance` builds), not per pixel: what a build per sample would gain.
struct PerSample(PathTracer);

impl Integrator for PerSample {
    fn radiance(&self, scene: &Scene, o: Vec3, d: Vec3, rng: &mut Rng, c: &mut RenderCounters, first: &mut FirstHit) -> Vec3 {
        self.0.radiance(scene, o, d, rng, c, first)
    }
}

fn crop_of(reference: &[Vec3], width: u32, c: Window) -> Vec<Vec3> {
    (c.y0..c.y1).flat_map(|y| (c.x0..c.x1).map(move |x| reference[(y * width + x) as usize])).collect()
}

fn main() {
    let a = match args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let reference = read(&a.reference).unwrap_or_else(|e| panic!("{e}"));
    let ref_rgb = reference.rgb().expect("the reference has R, G, B");
    let load_seed = |spp: u32, seed: u64| {
        let scene = Scene::load(&a.scene, &Overrides { set: a.set.clone(), spp: Some(spp), seed: Some(seed), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        for m in &scene.materials {
            m.prepare(Variant::S2).unwrap_or_else(|e| panic!("{e}"));
            m.prepare_cluster().unwrap_or_else(|e| panic!("{e}"));
        }
        scene
    };
    // Each configuration is rendered with seeds 0..seeds: the sample variance of the renders
    // per pixel is the variance of one render, with no reference in it.
    let cosine_seeds: Vec<Scene> = (0..a.seeds).map(|seed| load_seed(a.cosine_spp, seed)).collect();
    let bounds_seeds: Vec<Scene> = (0..a.seeds).map(|seed| load_seed(a.bounds_spp, seed)).collect();
    let (cosine_scene, bounds_scene) = (&cosine_seeds[0], &bounds_seeds[0]);
    let (w, h) = (cosine_scene.render.width, cosine_scene.render.height);
    assert_eq!((reference.width, reference.height, reference.window), (w, h, Window::full(w, h)), "the reference is not a full render of the scene");
    let mut crops = vec![("image".to_string(), Window::full(w, h))];
    crops.extend(object_crops(cosine_scene));
    crops.retain(|(name, _)| a.crops.is_empty() || a.crops.contains(name));

    let n = cosine_scene.materials.len();
    let mut configs: Vec<(String, &Scene, Box<dyn PixelIntegrator>)> = vec![("cosine".into(), cosine_scene, Box::new(PathTracer { bounds_sampled: vec![false; n], ..PathTracer::for_scene(cosine_scene) }))];
    if a.one_light {
        configs.push(("cosine, one light by power".into(), cosine_scene, Box::new(PathTracer { bounds_sampled: vec![false; n], next_event: NextEvent::OneByPower, ..PathTracer::for_scene(cosine_scene) })));
    }
    let mut settings = vec![PATH_IMPORTANCE];
    settings.extend(a.settings.iter().copied());
    for s in settings {
        let label = format!("d{} K{}", s.initial_depth, s.refinements);
        let chosen = choose_materials(&bounds_scene.materials, &s);
        configs.push((format!("bounds {label}, probe"), bounds_scene, Box::new(PathTracer::with_bounds_sampled(bounds_scene, chosen.clone(), s))));
        if a.one_light {
            configs.push((format!("bounds {label}, probe, one light by power"), bounds_scene, Box::new(PathTracer { next_event: NextEvent::OneByPower, ..PathTracer::with_bounds_sampled(bounds_scene, chosen.clone(), s) })));
        }
        if !a.probe_only {
            configs.push((format!("bounds {label}, all"), bounds_scene, Box::new(PathTracer::with_bounds_sampled(bounds_scene, vec![true; n], s))));
        }
    }
    for &s in &a.per_sample {
        let chosen = choose_materials(&bounds_scene.materials, &s);
        let label = format!("bounds d{} K{}, probe, one build per sample", s.initial_depth, s.refinements);
        configs.push((label, bounds_scene, Box::new(PerSample(PathTracer::with_bounds_sampled(bounds_scene, chosen, s)))));
    }
    let probe: Vec<&str> = bounds_scene.materials.iter().zip(&choose_materials(&bounds_scene.materials, &PATH_IMPORTANCE)).filter(|(_, b)| **b).map(|(m, _)| m.name.as_str()).collect();
    println!("scene {} {:?}, reference {}, load {}", a.scene.display(), a.set, a.reference.display(), common::loadavg());
    println!("cosine {} spp, bounds {} spp; the probe samples {probe:?} with bounds (path settings)", a.cosine_spp, a.bounds_spp);
    println!("| crop | sampling | spp | MSE | CPU s | MSE x s | gain over cosine | variance ({} seeds) | var x s | gain | median pixel variance | its gain | s2 per pixel |", a.seeds);
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let pool = common::one_thread();
    let mut shares = Vec::new();
    for (name, window) in &crops {
        let reference_crop = crop_of(&ref_rgb, w, *window);
        let (mut cosine_cost, mut cosine_var_cost, mut cosine_median_cost) = (f64::NAN, f64::NAN, f64::NAN);
        // Seed by seed, every configuration in turn: the machine's drift in speed over the
        // run then falls on all of them alike.
        let mut all_runs: Vec<Vec<_>> = configs.iter().map(|_| Vec::new()).collect();
        for seed in 0..a.seeds as usize {
            for ((_, scene, pt), runs) in configs.iter().zip(&mut all_runs) {
                let family = if std::ptr::eq(*scene, cosine_scene) { &cosine_seeds } else { &bounds_seeds };
                runs.push(pool.install(|| {
                    let t0 = common::thread_cpu().0;
                    let (film, counters) = render(&family[seed], pt.as_ref(), *window, &[], &common::no_progress, None);
                    (film, counters, common::thread_cpu().0 - t0)
                }));
            }
        }
        for ((label, scene, _), runs) in configs.iter().zip(&all_runs) {
            let (film, counters, _) = &runs[0];
            let mse = compare(&film.rgb, &reference_crop, 0.02, 1e-3).rmse.powi(2);
            let films: Vec<&[Vec3]> = runs.iter().map(|r| r.0.rgb.as_slice()).collect();
            let (var, median, per_pixel) = variance_of_one(&films);
            if name == "image" && a.shares {
                shares.push(format!("{label}: {}", variance_shares(scene, &per_pixel)));
            }
            let seconds = runs.iter().map(|r| r.2).sum::<f64>() / runs.len() as f64;
            let (cost, var_cost, median_cost) = (mse * seconds, var * seconds, median * seconds);
            if label == "cosine" {
                (cosine_cost, cosine_var_cost, cosine_median_cost) = (cost, var_cost, median_cost);
            }
            println!("| {name} | {label} | {} | {mse:.3e} | {seconds:.2} | {cost:.3e} | {:.2} | {var:.3e} | {var_cost:.3e} | {:.2} | {median:.3e} | {:.2} | {:.0} |", scene.render.spp, cosine_cost / cost, cosine_var_cost / var_cost, cosine_median_cost / median_cost, counters.bound_evals as f64 / window.pixels() as f64);
        }
    }
    for line in &shares {
        println!("variance of the image: {line}");
    }
}
