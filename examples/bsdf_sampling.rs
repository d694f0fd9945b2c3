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
//! Every configuration is rendered twice, with seeds 0 and 1: MSE is the first render's
//! against the reference (whose own error is in it too), "variance" half the mean squared
//! difference of the two (the variance of one render, free of the reference: the
//! estimators are unbiased), time the mean of the two.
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
use shadecut::render::integrator::render;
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
}

fn args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args { reference: PathBuf::new(), scene: common::root().join("scenes/glossy.toml"), cosine_spp: 64, bounds_spp: 8, settings: Vec::new(), set: Vec::new(), one_light: false };
    let mut reference = None;
    while let Some(x) = it.next() {
        let mut value = || it.next().ok_or(format!("{x} needs a value"));
        match x.as_str() {
            "--scene" => a.scene = PathBuf::from(value()?),
            "--cosine-spp" => a.cosine_spp = value()?.parse().map_err(|e| format!("--cosine-spp: {e}"))?,
            "--bounds-spp" => a.bounds_spp = value()?.parse().map_err(|e| format!("--bounds-spp: {e}"))?,
            "--one-light" => a.one_light = true,
            "--set" => {
                let v = value()?;
                let (k, val) = v.split_once('=').ok_or(format!("--set {v}: expected KEY=VALUE"))?;
                a.set.push((k.to_string(), val.to_string()));
            }
            // DEPTH:K[,DEPTH:K...]
            "--settings" => {
                for s in value()?.split(',') {
                    let (d, k) = s.split_once(':').ok_or(format!("--settings {s}: expected DEPTH:K"))?;
                    let (d, k) = (d.parse().map_err(|e| format!("{s}: {e}"))?, k.parse().map_err(|e| format!("{s}: {e}"))?);
                    a.settings.push(BuildSettings { initial_depth: d, refinements: k, ..PATH_IMPORTANCE });
                }
            }
            _ if reference.is_none() => reference = Some(PathBuf::from(&x)),
            _ => return Err(format!("unexpected argument {x}")),
        }
    }
    a.reference = reference.ok_or("usage: bsdf_sampling REFERENCE.exr [--scene S] [--cosine-spp N] [--bounds-spp N] [--settings D:K,...] [--set KEY=VALUE] [--one-light]")?;
    Ok(a)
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
    let load = |spp| load_seed(spp, 0);
    let (cosine_scene, bounds_scene) = (load(a.cosine_spp), load(a.bounds_spp));
    // The same with another seed: half the mean squared difference of two independent
    // renders is the variance of one, with no reference in it.
    let (cosine_other, bounds_other) = (load_seed(a.cosine_spp, 1), load_seed(a.bounds_spp, 1));
    let (w, h) = (cosine_scene.render.width, cosine_scene.render.height);
    assert_eq!((reference.width, reference.height, reference.window), (w, h, Window::full(w, h)), "the reference is not a full render of the scene");
    let mut crops = vec![("image".to_string(), Window::full(w, h))];
    crops.extend(object_crops(&cosine_scene));

    let n = cosine_scene.materials.len();
    let mut configs: Vec<(String, &Scene, PathTracer)> = vec![("cosine".into(), &cosine_scene, PathTracer { bounds_sampled: vec![false; n], ..PathTracer::for_scene(&cosine_scene) })];
    if a.one_light {
        configs.push(("cosine, one light by power".into(), &cosine_scene, PathTracer { bounds_sampled: vec![false; n], next_event: NextEvent::OneByPower, ..PathTracer::for_scene(&cosine_scene) }));
    }
    let mut settings = vec![PATH_IMPORTANCE];
    settings.extend(a.settings.iter().copied());
    for s in settings {
        let label = format!("d{} K{}", s.initial_depth, s.refinements);
        let chosen = choose_materials(&bounds_scene.materials, &s);
        configs.push((format!("bounds {label}, probe"), &bounds_scene, PathTracer { importance: s, bounds_sampled: chosen.clone(), ..PathTracer::for_scene(&bounds_scene) }));
        if a.one_light {
            configs.push((format!("bounds {label}, probe, one light by power"), &bounds_scene, PathTracer { importance: s, bounds_sampled: chosen, next_event: NextEvent::OneByPower, ..PathTracer::for_scene(&bounds_scene) }));
        }
        configs.push((format!("bounds {label}, all"), &bounds_scene, PathTracer { importance: s, bounds_sampled: vec![true; n], ..PathTracer::for_scene(&bounds_scene) }));
    }
    let probe: Vec<&str> = bounds_scene.materials.iter().zip(&choose_materials(&bounds_scene.materials, &PATH_IMPORTANCE)).filter(|(_, b)| **b).map(|(m, _)| m.name.as_str()).collect();
    println!("scene {} {:?}, reference {}, load {}", a.scene.display(), a.set, a.reference.display(), common::loadavg());
    println!("cosine {} spp, bounds {} spp; the probe samples {probe:?} with bounds (path settings)", a.cosine_spp, a.bounds_spp);
    println!("| crop | sampling | spp | MSE | CPU s | MSE x s | gain over cosine | variance (2 seeds) | var x s | gain | s2 per pixel |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let pool = common::one_thread();
    for (name, window) in &crops {
        let reference_crop = crop_of(&ref_rgb, w, *window);
        let (mut cosine_cost, mut cosine_var_cost) = (f64::NAN, f64::NAN);
        for (label, scene, pt) in &configs {
            let run = |scene: &Scene| {
                pool.install(|| {
                    let t0 = common::thread_cpu().0;
                    let (film, counters) = render(scene, pt, *window, &[], &common::no_progress);
                    (film, counters, common::thread_cpu().0 - t0)
                })
            };
            let (film, counters, seconds) = run(scene);
            let other = if std::ptr::eq(*scene, &cosine_scene) { &cosine_other } else { &bounds_other };
            let (film2, _, seconds2) = run(other);
            let mse = compare(&film.rgb, &reference_crop, 0.02, 1e-3).rmse.powi(2);
            let var = 0.5 * compare(&film.rgb, &film2.rgb, 0.02, 1e-3).rmse.powi(2);
            let seconds = 0.5 * (seconds + seconds2);
            let (cost, var_cost) = (mse * seconds, var * seconds);
            if label == "cosine" {
                (cosine_cost, cosine_var_cost) = (cost, var_cost);
            }
            println!("| {name} | {label} | {} | {mse:.3e} | {seconds:.2} | {cost:.3e} | {:.2} | {var:.3e} | {var_cost:.3e} | {:.2} | {:.0} |", scene.render.spp, cosine_cost / cost, cosine_var_cost / var_cost, counters.bound_evals as f64 / window.pixels() as f64);
        }
    }
}
