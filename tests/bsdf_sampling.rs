//! The path tracer's BSDF-side sampling (`render.bsdf_sampling`, `--bsdf-sampling`): `bounds`
//! (the importance function of the shader's s2 bound, with MIS against light sampling) and
//! `cosine` agree in expectation on the materials of scenes/glossy.toml (as six floor strips,
//! each reflecting a small light towards the camera, with direct light and with global
//! illumination), per object, within a tolerance from the measured standard errors; an estimator with a wrong density in its MIS weight fails
//! that same check (so it can fail); renders are the same bits for a seed with one thread or
//! two; the key and the flag parse, and bad values are clear errors. Beside the path tracer
//! against itself, one check against brute force: a lone sphere of each glossy material
//! under a white sky, whose radiance is the integral of s1 over the hemisphere.
//!
//! The agreement is checked on fixed eye rays (one through each pixel's centre), each
//! estimated many times with independent generators: per object hit by the eye rays and per
//! channel, `z = (mean_bounds - mean_cosine) / sqrt(se_bounds² + se_cosine²)` with the standard
//! errors from the sample variances. Cosine samples are cheap, so it gets many more.

mod common;

use glam::{DVec3, Vec2, Vec3};
use shadecut::render::importance::{BuildSettings, ImportanceFunction};
use shadecut::render::film::{Aov, FirstHit, Film, Window};
use shadecut::render::geometry::accel::Hit;
use shadecut::render::integrator::bsdf::{MIN_VARIANCE_RATIO, VertexSampling, choose_materials, variance_ratio};
use shadecut::render::integrator::path::{PATH_IMPORTANCE, PathTracer};
use shadecut::render::integrator::Integrator;
use shadecut::render::job::{JobOptions, render as render_job};
use shadecut::render::light::NextEvent;
use shadecut::render::material::ShadingPoint;
use shadecut::render::sampling::{Rng, power_heuristic};
use shadecut::render::scene::{BsdfSampling, Overrides, Scene};
use shadecut::render::stats::{RenderCounters, Stats};
use shadecut::abi::Variant;

const W: u32 = 36;
const H: u32 = 24;
const COSINE_PATHS: u32 = 4096;
const BOUNDS_PATHS: u32 = 64;
/// |z| above this fails. With at most 13 objects (6 strips, their lights, the wall) x 3
/// channels checked, the chance that a correct estimator fails somewhere is below
/// 39 * P(|N(0,1)| > 4.5) = 3e-4 (if the means were normal; the heavy tails of cosine
/// sampling on sharp lobes are why it gets 4096 samples per ray).
const Z_MAX: f64 = 4.5;

/// The glossy materials of scenes/glossy.toml as six strips of a floor, each under a small
/// light placed so that the camera sees its mirror image in the strip (where a sharp lobe
/// makes light sampling and BSDF sampling differ most), a diffuse wall behind, and the sun.
fn strips_scene(name: &str) -> std::path::PathBuf {
    let glossy = std::fs::read_to_string(common::root().join("scenes/glossy.toml")).expect("scenes/glossy.toml");
    let shaders = common::root().join("shaders").display().to_string();
    let materials: String = glossy.split("\n[").filter(|t| t.starts_with("materials.")).map(|t| format!("\n[{}", t.replace("../shaders", &shaders))).collect();
    let mut text = format!("[render]\nwidth = {W}\nheight = {H}\nindirect = true\nmax_depth = 3\n\n[camera]\nposition = [0, 1.2, 3.5]\nlook_at = [0, 0, 0]\nfov = 60\n{materials}");
    let kinds = ["phong-sharp", "ward-sharp", "ggx-sharp", "phong-broad", "ward-broad", "ggx-broad"];
    for (k, m) in kinds.iter().enumerate() {
        let (x0, x1, c) = (k as f32 - 3.0, k as f32 - 2.0, k as f32 - 2.5);
        text += &format!("\n[[shape]]\nname = \"{m}\"\ntype = \"quad\"\ncorners = [[{x0}, 0, 2], [{x1}, 0, 2], [{x1}, 0, -2], [{x0}, 0, -2]]\nmaterial = \"{m}\"\n");
        text += &format!("\n[[shape]]\nname = \"light {m}\"\ntype = \"quad\"\ncorners = [[{}, 1.5, -1.25], [{}, 1.5, -1.25], [{}, 1.5, -0.75], [{}, 1.5, -0.75]]\nmaterial = \"floor\"\nemission = [6, 5.4, 4.5]\n", c - 0.35, c + 0.35, c + 0.35, c - 0.35);
    }
    text += "\n[[shape]]\nname = \"wall\"\ntype = \"quad\"\ncorners = [[-4, 0, -2], [4, 0, -2], [4, 3, -2], [-4, 3, -2]]\nmaterial = \"wall\"\n";
    text += "\n[[light]]\ntype = \"sun\"\ndirection = [-0.6, 0.9, 0.45]\nirradiance = [1.6, 1.45, 1.2]\n";
    let dir = common::render_temp_dir(&format!("bsdf-sampling-{name}"));
    let path = dir.join("strips.toml");
    std::fs::write(&path, text).expect("write the scene");
    path
}

fn glossy(name: &str, set: &[(&str, &str)], bsdf: BsdfSampling) -> Scene {
    let mut all: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    all.extend([("render.width".to_string(), W.to_string()), ("render.height".to_string(), H.to_string())]);
    let over = Overrides { set: all, bsdf_sampling: Some(bsdf), ..Overrides::default() };
    let scene = Scene::load(&strips_scene(name), &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    for m in &scene.materials {
        m.prepare(Variant::S2).unwrap_or_else(|e| panic!("{e}"));
        m.prepare_cluster().unwrap_or_else(|e| panic!("{e}"));
    }
    scene
}

/// The eye ray through the centre of pixel `i`, and the shape it hits first (the object it
/// is counted under; `None`: it leaves the scene).
fn centre_ray(scene: &Scene, i: u32) -> (Vec3, Vec3, Option<u32>) {
    let (x, y) = (i % W, i / W);
    let (o, d) = scene.camera.ray(Vec2::new((x as f32 + 0.5) / W as f32, (y as f32 + 0.5) / H as f32), Vec2::ZERO);
    (o, d, scene.accel.closest(o, d, f32::INFINITY).map(|h| scene.accel.surface(o, d, h).shape))
}

/// Per object: the mean over its pixels of each pixel's mean radiance, and the variance of
/// that mean (from the per-pixel sample variances), for `paths` samples along every ray.
struct Estimate {
    mean: Vec<DVec3>,
    var: Vec<DVec3>,
    pixels: Vec<u32>,
}

fn estimate(scene: &Scene, paths: u32, stream: u64, radiance: &dyn Fn(Vec3, Vec3, &mut Rng) -> Vec3) -> Estimate {
    let rays: Vec<(Vec3, Vec3, Option<u32>)> = (0..W * H).map(|i| centre_ray(scene, i)).collect();
    estimate_rays(scene, &rays, paths, stream, &|_, o, d, rng| radiance(o, d, rng))
}

/// [`estimate`] over any eye rays `(origin, direction, shape hit)`; `radiance` also gets the
/// ray's index.
fn estimate_rays(scene: &Scene, rays: &[(Vec3, Vec3, Option<u32>)], paths: u32, stream: u64, radiance: &dyn Fn(usize, Vec3, Vec3, &mut Rng) -> Vec3) -> Estimate {
    let shapes = scene.accel.shapes.len();
    let mut e = Estimate { mean: vec![DVec3::ZERO; shapes], var: vec![DVec3::ZERO; shapes], pixels: vec![0; shapes] };
    for (i, &(o, d, shape)) in rays.iter().enumerate() {
        let Some(shape) = shape else { continue };
        let (mut sum, mut sq) = (DVec3::ZERO, DVec3::ZERO);
        for k in 0..paths {
            let mut rng = Rng::new(99, stream, ((i as u64) << 32) | k as u64);
            let l = radiance(i, o, d, &mut rng).as_dvec3();
            assert!(l.is_finite(), "ray {i}: {l}");
            sum += l;
            sq += l * l;
        }
        let n = paths as f64;
        let m = sum / n;
        let s = shape as usize;
        e.mean[s] += m;
        e.var[s] += (sq / n - m * m) * (n / (n - 1.0)) / n;
        e.pixels[s] += 1;
    }
    for s in 0..shapes {
        let p = e.pixels[s].max(1) as f64;
        e.mean[s] /= p;
        e.var[s] /= p * p;
    }
    e
}

/// The largest |z| over the objects seen by at least 4 pixels and the channels, with where.
fn max_z(scene: &Scene, a: &Estimate, b: &Estimate) -> (f64, String) {
    max_z_over(scene, a, b, &|_| true)
}

/// [`max_z`] over the shapes `check` accepts.
fn max_z_over(scene: &Scene, a: &Estimate, b: &Estimate, check: &dyn Fn(usize) -> bool) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for s in 0..a.mean.len() {
        if a.pixels[s] < 4 || !check(s) {
            continue;
        }
        for c in 0..3 {
            let se = (a.var[s][c] + b.var[s][c]).sqrt();
            let d = a.mean[s][c] - b.mean[s][c];
            let z = if se > 0.0 { d / se } else if d == 0.0 { 0.0 } else { f64::INFINITY };
            if z.abs() >= worst.0 {
                let name = scene.accel.shapes[s].name.clone();
                worst = (z.abs(), format!("{name} channel {c}: {:.5} against {:.5}, se {se:.2e}, z {z:.2}", a.mean[s][c], b.mean[s][c]));
            }
        }
    }
    worst
}

fn path_radiance<'a>(scene: &'a Scene, pt: &'a PathTracer) -> impl Fn(Vec3, Vec3, &mut Rng) -> Vec3 + 'a {
    move |o, d, rng| pt.radiance(scene, o, d, rng, &mut RenderCounters::default(), &mut FirstHit { depth: f32::INFINITY, ..FirstHit::default() })
}

fn agree(name: &str, set: &[(&str, &str)]) {
    let scene = glossy(name, set, BsdfSampling::Bounds);
    let cosine = PathTracer { bounds_sampled: vec![false; scene.materials.len()], ..PathTracer::for_scene(&scene) };
    let bounds = PathTracer::for_scene(&scene);
    // The sharp materials are sampled with their bounds, the floor and wall by cosine.
    let names: Vec<&str> = scene.materials.iter().zip(&bounds.bounds_sampled).filter(|(_, b)| **b).map(|(m, _)| m.name.as_str()).collect();
    assert!(names.contains(&"ward-sharp") && names.contains(&"ggx-sharp") && !names.contains(&"floor"), "{names:?}");
    let c = estimate(&scene, COSINE_PATHS, 1, &path_radiance(&scene, &cosine));
    let b = estimate(&scene, BOUNDS_PATHS, 2, &path_radiance(&scene, &bounds));
    // Every material with the importance function, the diffuse ones too.
    let all = PathTracer { bounds_sampled: vec![true; scene.materials.len()], ..PathTracer::for_scene(&scene) };
    let a = estimate(&scene, BOUNDS_PATHS / 2, 3, &path_radiance(&scene, &all));
    for (what, e) in [("bounds", &b), ("bounds on every material", &a)] {
        let (z, at) = max_z(&scene, e, &c);
        eprintln!("{set:?} {what} against cosine: max |z| {z:.2} at {at}");
        assert!(z < Z_MAX, "{set:?}: {what} and cosine disagree: {at}");
    }
}

#[test]
fn bounds_and_cosine_sampling_agree_with_direct_light() {
    agree("direct", &[("render.indirect", "false")]);
}

#[test]
fn bounds_and_cosine_sampling_agree_with_global_illumination() {
    agree("gi", &[]);
}

/// The path tracer's renders build one importance function per pixel and material, over
/// the cluster of the pixel's hits, and use it at each of them: on four fixed eye rays per
/// pixel (one per quarter), the cluster function of each pixel's four hits gives each ray
/// the expectation that cosine sampling gives it.
#[test]
fn one_build_over_a_pixels_hits_agrees_with_cosine_sampling_at_each_hit() {
    let scene = glossy("cluster", &[], BsdfSampling::Bounds);
    let cosine = PathTracer { bounds_sampled: vec![false; scene.materials.len()], ..PathTracer::for_scene(&scene) };
    let bounds = PathTracer::for_scene(&scene);
    const QUARTERS: [(f32, f32); 4] = [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)];
    let mut rays = Vec::new();
    let mut builds = Vec::new();
    let mut shared = 0;
    for i in 0..W * H {
        let (x, y) = ((i % W) as f32, (i / W) as f32);
        let pixel: Vec<(Vec3, Vec3, Option<Hit>)> = QUARTERS
            .iter()
            .map(|(dx, dy)| {
                let (o, d) = scene.camera.ray(Vec2::new((x + dx) / W as f32, (y + dy) / H as f32), Vec2::ZERO);
                (o, d, scene.accel.closest(o, d, f32::INFINITY))
            })
            .collect();
        let fv = bounds.first_vertex(&scene, &pixel, &mut RenderCounters::default());
        // How many pixels share one function between two or more different hit points.
        if fv.evaluations() > 0 && pixel.iter().filter(|r| r.2.is_some()).count() > 1 {
            shared += 1;
        }
        for &(o, d, hit) in &pixel {
            rays.push((o, d, hit.map(|h| scene.accel.surface(o, d, h).shape)));
        }
        builds.push((pixel, fv));
    }
    assert!(shared > 50, "only {shared} pixels build over several hits");
    let first = || FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
    let c = estimate_rays(&scene, &rays, COSINE_PATHS / 4, 1, &|_, o, d, rng| cosine.radiance(&scene, o, d, rng, &mut RenderCounters::default(), &mut first()));
    let b = estimate_rays(&scene, &rays, BOUNDS_PATHS / 4, 2, &|k, o, d, rng| {
        let (pixel, fv) = &builds[k / 4];
        bounds.trace(&scene, o, d, pixel[k % 4].2, fv, rng, &mut RenderCounters::default(), &mut first())
    });
    // Only the first vertices on the sampled materials differ between the two (the lights'
    // pixels, say, are the same estimator, whose heavy-tailed glints would only add noise).
    let sampled = |s: usize| bounds.bounds_sampled[scene.accel.shapes[s].material as usize];
    let (z, at) = max_z_over(&scene, &b, &c, &sampled);
    eprintln!("cluster builds against cosine: max |z| {z:.2} at {at}");
    assert!(z < Z_MAX, "one build per pixel and cosine disagree: {at}");
}

/// Next-event estimation of every light at each vertex (the default with 2 to 8 lights) and
/// of one light drawn by power are the same expectation.
#[test]
fn sampling_every_light_agrees_with_one_light_by_power() {
    let scene = glossy("every-light", &[("render.indirect", "false")], BsdfSampling::Cosine);
    assert_eq!(scene.lights.next_event_strategy(), NextEvent::EveryLight, "{} lights", scene.lights.lights.len());
    let every = PathTracer::for_scene(&scene);
    let one = PathTracer { next_event: NextEvent::OneByPower, ..PathTracer::for_scene(&scene) };
    let a = estimate(&scene, COSINE_PATHS / 4, 5, &path_radiance(&scene, &every));
    let b = estimate(&scene, COSINE_PATHS, 6, &path_radiance(&scene, &one));
    let (z, at) = max_z(&scene, &a, &b);
    eprintln!("every light against one by power: max |z| {z:.2} at {at}");
    assert!(z < Z_MAX, "every light and one light by power disagree: {at}");
}

/// Direct light with importance-sampled BSDF samples but the *cosine* density in the light
/// sample's MIS weight (the mistake the path tracer must not make): its weights no longer
/// add up to one where the lobe is sharp, so it is biased, and the check above sees it.
fn direct_with_cosine_mis_weight(scene: &Scene, o: Vec3, d: Vec3, rng: &mut Rng) -> Vec3 {
    let Some(hit) = scene.accel.closest(o, d, f32::INFINITY) else { return Vec3::ZERO };
    let s = scene.accel.surface(o, d, hit);
    let shape = &scene.accel.shapes[s.shape as usize];
    let mat = &scene.materials[shape.material as usize];
    let Some(sp) = ShadingPoint::new(&s, d, mat.two_sided) else { return Vec3::ZERO };
    let mut l = if s.front { shape.emission.unwrap_or(Vec3::ZERO) } else { Vec3::ZERO };
    // A finer function than the path tracer's, whose density differs more from the cosine's.
    let f = ImportanceFunction::build(mat, &sp, &BuildSettings { initial_depth: 1, refinements: 64, max_depth: 20 });
    let sampling = VertexSampling::Bounds(&f);
    if let Some(ls) = scene.lights.sample(sp.p, rng.uniform(), rng.uniform2()) {
        let visible = |from: Vec3| match ls.point {
            Some(q) => scene.accel.visible(from, q),
            None => !scene.accel.occluded(from, ls.wi, f32::INFINITY),
        };
        if ls.wi.dot(sp.ng) > 0.0 && visible(sp.spawn(ls.wi)) {
            let wrong = VertexSampling::Cosine.pdf(&sp, ls.wi);
            let w = if ls.pdf > 0.0 { power_heuristic(ls.pdf, wrong) } else { 1.0 };
            l += mat.eval(&sp, ls.wi) * ls.weight * w;
        }
    }
    let (wi, pdf) = sampling.sample(&sp, rng.uniform2());
    if pdf > 0.0 && wi.dot(sp.ng) > 0.0 {
        if let Some(h) = scene.accel.closest(sp.spawn(wi), wi, f32::INFINITY) {
            let q = scene.accel.surface(sp.spawn(wi), wi, h);
            if let (Some(le), true, Some(light)) = (scene.accel.shapes[q.shape as usize].emission, q.front, scene.lights.light_of_shape(q.shape)) {
                l += mat.eval(&sp, wi) / pdf * le * power_heuristic(pdf, scene.lights.pdf_area(light, sp.p, q.p, q.ng, NextEvent::OneByPower));
            }
        }
    }
    l
}

#[test]
fn a_wrong_density_in_the_mis_weight_fails_the_agreement_check() {
    let scene = glossy("wrong", &[("render.indirect", "false")], BsdfSampling::Bounds);
    let cosine = PathTracer { bounds_sampled: vec![false; scene.materials.len()], ..PathTracer::for_scene(&scene) };
    let c = estimate(&scene, COSINE_PATHS, 1, &path_radiance(&scene, &cosine));
    let wrong = estimate(&scene, BOUNDS_PATHS, 4, &|o, d, rng| direct_with_cosine_mis_weight(&scene, o, d, rng));
    let (z, at) = max_z(&scene, &wrong, &c);
    eprintln!("cosine MIS weight with bounds sampling: max |z| {z:.2} at {at}");
    assert!(z > Z_MAX, "the check does not see the wrong MIS weight: max |z| {z:.2} at {at}");
}

#[test]
fn the_choice_of_materials_follows_their_lobes() {
    let scene = glossy("choice", &[], BsdfSampling::Bounds);
    let chosen = choose_materials(&scene.materials, &PATH_IMPORTANCE);
    let ratios: Vec<f64> = scene.materials.iter().map(|m| variance_ratio(m, &PATH_IMPORTANCE)).collect();
    for ((m, c), r) in scene.materials.iter().zip(&chosen).zip(&ratios) {
        eprintln!("{:<12} variance ratio cosine / bounds {r:>10.3e} -> {}", m.name, if *c { "bounds" } else { "cosine" });
    }
    let ratio = |name: &str| ratios[scene.materials.iter().position(|m| m.name == name).unwrap_or_else(|| panic!("no material {name}"))];
    for ((m, c), r) in scene.materials.iter().zip(&chosen).zip(&ratios) {
        assert_eq!(*c, *r > MIN_VARIANCE_RATIO, "{}: {r}", m.name);
        // Lambert's cosine weight is constant: cosine sampling is the better strategy.
        if m.name == "floor" || m.name == "wall" {
            assert!(*r < 1.0 && !c, "{}: {r}", m.name);
        }
    }
    // The sharper lobe of each model gains more from its bound than the broad one.
    for model in ["phong", "ward", "ggx"] {
        let (sharp, broad) = (ratio(&format!("{model}-sharp")), ratio(&format!("{model}-broad")));
        assert!(sharp > broad && sharp > MIN_VARIANCE_RATIO, "{model}: sharp {sharp}, broad {broad}");
    }
}

fn render_film(scene: &Scene, threads: usize) -> Film {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool");
    let mut stats = Stats::default();
    let film = pool.install(|| render_job(scene, Window::full(W, H), &[Aov::Albedo], &JobOptions::default(), &|_, _| {}, &mut stats)).unwrap_or_else(|e| panic!("{e}"));
    assert!(stats.values.s2_evals_per_pixel.unwrap_or(0.0) > 0.0, "bounds sampling made no s2 call");
    film
}

#[test]
fn bounds_sampling_gives_the_same_bits_for_a_seed_on_one_thread_or_two() {
    let over = |seed: u64| Overrides { set: vec![("render.width".into(), W.to_string()), ("render.height".into(), H.to_string())], spp: Some(2), seed: Some(seed), bsdf_sampling: Some(BsdfSampling::Bounds), ..Overrides::default() };
    let load = |seed| Scene::load(&common::root().join("scenes/glossy.toml"), &over(seed), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    let scene = load(0);
    let (one, two) = (render_film(&scene, 1), render_film(&scene, 2));
    let bits = |f: &Film| f.rgb.iter().flat_map(|c| c.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    assert!(one.rgb.iter().any(|c| c.max_element() > 0.0));
    assert_eq!(bits(&one), bits(&two), "1 thread vs 2");
    assert_ne!(bits(&one), bits(&render_film(&load(1), 1)), "another seed gives the same image");
}

#[test]
fn the_key_and_the_flag_parse() {
    let dir = common::render_temp_dir("bsdf-sampling-parse");
    let good = std::fs::read_to_string(common::root().join("tests/scenes/bad/good.toml")).expect("good.toml");
    let shader = common::root().join("shaders/diffuse.sl").display().to_string();
    let good = good.replace("../../../shaders/diffuse.sl", &shader);
    for (value, expected) in [("cosine", BsdfSampling::Cosine), ("bounds", BsdfSampling::Bounds)] {
        let path = dir.join(format!("{value}.toml"));
        std::fs::write(&path, good.replace("height = 8\n", &format!("height = 8\nbsdf_sampling = \"{value}\"\n"))).unwrap();
        let scene = Scene::load(&path, &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(scene.render.bsdf_sampling, expected);
        // The flag overrides the key.
        let other = if expected == BsdfSampling::Cosine { BsdfSampling::Bounds } else { BsdfSampling::Cosine };
        let scene = Scene::load(&path, &Overrides { bsdf_sampling: Some(other), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(scene.render.bsdf_sampling, other);
    }
    let default = dir.join("default.toml");
    std::fs::write(&default, &good).unwrap();
    let scene = Scene::load(&default, &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.render.bsdf_sampling, BsdfSampling::Cosine, "the documented default");

    // A bad value in the file: the file, line and column, the key and the value.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, good.replace("height = 8\n", "height = 8\nbsdf_sampling = \"importance\"\n")).unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "bad.toml", "-o", "out.exr", "-q"]);
    assert_eq!(code, 1, "{err}");
    for part in ["bad.toml:4:", "render.bsdf_sampling", "importance", "cosine", "bounds"] {
        assert!(err.contains(part), "the message lacks `{part}`:\n{err}");
    }
    assert!(!err.contains("panicked") && !dir.join("out.exr").exists(), "{err}");
    // A bad value of the flag: clap's usage error, naming the value and the choices.
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "default.toml", "-o", "out.exr", "-q", "--bsdf-sampling", "uniform"]);
    assert_eq!(code, 2, "{err}");
    for part in ["--bsdf-sampling", "unknown BSDF sampling `uniform`", "cosine or bounds"] {
        assert!(err.contains(part), "the message lacks `{part}`:\n{err}");
    }
    // The flag renders.
    let (code, out, err) = common::run_shadecut_in(&dir, &["render", "default.toml", "-o", "out.exr", "--bsdf-sampling", "bounds", "--threads", "1"]);
    assert_eq!(code, 0, "{out}\n{err}");
}

/// `∫ s1(sp, L) dω` over the directions above the geometric normal, per channel, by brute
/// force that reads no pdf: the sphere cut into the cells of a fine importance function at
/// `sp` (2000 refinements), and in each cell `m` directions drawn uniformly by solid angle,
/// `Σ Ω_c · mean s1`. Unbiased, and since `s1 <= U_c` in cell `c`, its variance is at most
/// `Σ (U_c Ω_c)² / (4 m)` (returned second; infinite if a cell is unbounded).
fn sky_integral(mat: &shadecut::render::material::Material, sp: &ShadingPoint, m: u32, rng: &mut Rng) -> (DVec3, f64) {
    use shadecut::render::importance::cube;
    let f = ImportanceFunction::build(mat, sp, &BuildSettings { initial_depth: 2, refinements: 2000, max_depth: 20 });
    let (mut sum, mut var) = (DVec3::ZERO, 0.0);
    for i in 0..f.leaf_count() {
        let leaf = f.leaf(i);
        let mut cell = DVec3::ZERO;
        for _ in 0..m {
            let (u, v) = leaf.cell.sample([rng.uniform() as f64, rng.uniform() as f64]);
            let dir = cube::to_world(leaf.cell.face, u, v).normalize().as_vec3();
            if dir.dot(sp.ng) > 0.0 {
                cell += mat.eval(sp, dir).as_dvec3();
            }
        }
        sum += cell / m as f64 * leaf.solid_angle;
        var += (leaf.value as f64 * leaf.solid_angle).powi(2) / (4.0 * m as f64);
    }
    (sum, var)
}

/// The path tracer with bounds sampling against a closed form: a lone sphere (convex, so
/// every ray leaving it escapes) of each glossy material under a constant white sky of
/// radiance 1, direct light only. Along an eye ray the radiance is `∫ s1 dω` over the upper
/// hemisphere at the hit, computed here by brute force ([`sky_integral`]). The tolerance is 5
/// standard deviations of bounds that need no estimate of the noise: brute force's own, and
/// for the path tracer's mean of `N` samples: with
/// the importance function bounded, the BSDF sample's term is at most `s1 / pdf <= Z`, and
/// the power-heuristic light sample's `s1 p_l / (p_l² + p_b²) <= s1 / (2 p_b) <= Z / 2`, so a
/// sample `X` (each channel) lies in `[0, 1.5 Z]` and `Var X <= 1.5 Z E[X]`, with `Z` that of
/// the very build the path tracer makes (the six faces and 4 refinements, over this hit).
/// Checked per ray and summed over each material's rays.
#[test]
fn bounds_sampling_gives_the_closed_form_under_a_white_sky() {
    let dir = common::render_temp_dir("bsdf-sampling-sky");
    common::write_constant_env(&dir.join("env.exr"), 64, 32, 1.0);
    let glossy = std::fs::read_to_string(common::root().join("scenes/glossy.toml")).expect("scenes/glossy.toml");
    let shaders = common::root().join("shaders").display().to_string();
    let materials: String = glossy.split("\n[").filter(|t| t.starts_with("materials.")).map(|t| format!("\n[{}", t.replace("../shaders", &shaders))).collect();
    const N: u32 = 8192;
    const SIZE: u32 = 16;
    let mut lines = Vec::new();
    let (mut checked, mut unbounded) = (0, 0);
    for name in ["phong-sharp", "ward-sharp", "ggx-sharp", "phong-broad", "ward-broad", "ggx-broad"] {
        let text = format!("[render]\nwidth = {SIZE}\nheight = {SIZE}\nindirect = false\n\n[camera]\nposition = [0, 0.6, 3]\nlook_at = [0, 0, 0]\nfov = 45\n{materials}\n[[shape]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"{name}\"\n\n[[light]]\ntype = \"environment\"\nfile = \"env.exr\"\n");
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).expect("write the scene");
        let scene = Scene::load(&path, &Overrides { bsdf_sampling: Some(BsdfSampling::Bounds), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        for m in &scene.materials {
            m.prepare(Variant::S2).unwrap_or_else(|e| panic!("{e}"));
            m.prepare_cluster().unwrap_or_else(|e| panic!("{e}"));
        }
        let pt = PathTracer { bounds_sampled: vec![true; scene.materials.len()], ..PathTracer::for_scene(&scene) };
        assert_eq!(pt.max_bounces, 1, "direct light only");
        let (mut diff, mut var) = (DVec3::ZERO, DVec3::ZERO);
        // The middle row from the sphere's centre to its rim: views from the normal to grazing.
        for x in SIZE / 2..SIZE {
            let (o, d) = scene.camera.ray(Vec2::new((x as f32 + 0.5) / SIZE as f32, 0.5 + 0.5 / SIZE as f32), Vec2::ZERO);
            let Some(hit) = scene.accel.closest(o, d, f32::INFINITY) else { continue };
            let s = scene.accel.surface(o, d, hit);
            let mat = &scene.materials[scene.accel.shapes[s.shape as usize].material as usize];
            let Some(sp) = ShadingPoint::new(&s, d, mat.two_sided) else { continue };
            let fv = pt.first_vertex(&scene, &[(o, d, Some(hit))], &mut RenderCounters::default());
            // Z of the very function the path tracer samples: its view-binned table's where
            // the material has one (a bound up to the frame change's rounding, far below the
            // tolerance), else its build over this hit.
            let material = scene.accel.shapes[s.shape as usize].material as usize;
            let f = match pt.tables.get(material).and_then(|t| t.at(mat, &sp)) {
                Some((binned, _)) => {
                    assert_eq!(fv.evaluations(), 0, "{name}: a build beside the table");
                    binned.function.clone()
                }
                None => {
                    let mut hulls = vec![0.0; mat.cluster_hulls_len()];
                    mat.cluster_hulls_at(&sp, &mut hulls);
                    let f = ImportanceFunction::build_cluster(mat, &hulls, &pt.importance);
                    assert_eq!(f.evaluations(), fv.evaluations(), "{name}: the test's build is not the path tracer's");
                    f
                }
            };
            if !f.is_bounded() {
                unbounded += 1;
                continue;
            }
            let z = f.z();
            let mut sum = DVec3::ZERO;
            for k in 0..N {
                let mut rng = Rng::new(1234, x as u64, k as u64);
                sum += pt.trace(&scene, o, d, Some(hit), &fv, &mut rng, &mut RenderCounters::default(), &mut FirstHit { depth: f32::INFINITY, ..FirstHit::default() }).as_dvec3();
            }
            let mean = sum / N as f64;
            let (fine, strat_var) = sky_integral(mat, &sp, 8, &mut Rng::new(4321, x as u64, 0));
            if !strat_var.is_finite() {
                unbounded += 1;
                continue;
            }
            let v = DVec3::splat(strat_var) + 1.5 * z * fine / N as f64;
            let tol = 5.0 * v.x.sqrt();
            lines.push(format!("{name} pixel {x}: path {mean:.4}, brute force {fine:.4}, Z {z:.3}, tolerance (channel 0) {:.1}%", 100.0 * tol / fine.x.max(1e-12)));
            for c in 0..3 {
                let tol = 5.0 * v[c].sqrt();
                assert!((mean[c] - fine[c]).abs() <= tol, "{name} pixel {x} channel {c}: the path tracer gives {:.5}, brute force {:.5}: more than {tol:.5} apart (Z {z:.3}, {N} samples)", mean[c], fine[c]);
            }
            diff += mean - fine;
            var += v;
            checked += 1;
        }
        for c in 0..3 {
            let tol = 5.0 * var[c].sqrt();
            assert!(diff[c].abs() <= tol, "{name} channel {c}: summed over its rays the path tracer is {:.5} off brute force, more than {tol:.5}", diff[c]);
        }
    }
    eprintln!("{}", lines.join("\n"));
    assert!(checked >= 30 && unbounded <= 12, "{checked} rays checked, {unbounded} with unbounded importance functions");
}
