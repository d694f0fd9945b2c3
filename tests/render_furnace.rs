//! White furnace tests: white (Kd = 1) diffuse objects under a uniform environment of
//! radiance 1 are radiance 1 everywhere, whatever the geometry (L = 1 solves the rendering
//! equation when every surface reflects all it receives), for the path tracer with all
//! bounces (Russian roulette keeps it unbiased) and for brute with environment VPLs on a
//! convex object (which never sees itself, so the direct light is the whole answer).

mod common;

use std::path::{Path, PathBuf};

use std::f64::consts::PI;

use glam::{Vec2, Vec3};
use shadecut::render::film::{FirstHit, Window};
use shadecut::render::integrator::{Integrator, brute::Brute, path::PathTracer, render};
use shadecut::render::light::vpl::VplKind;
use shadecut::render::sampling::Rng;
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::{RenderCounters, Stats};

/// Writes the environment (64 x 32 texels: the importance sampling is then close to
/// uniform) and a scene with `body` after the common header.
fn furnace_scene(dir: &Path, render: &str, body: &str) -> PathBuf {
    common::write_constant_env(&dir.join("env.exr"), 64, 32, 1.0);
    let text = format!(
        "[render]\n{render}\n\n[materials.white]\nshader = \"{}\"\nparams = {{ Kd = [1, 1, 1] }}\ntwo_sided = true\n\n[[light]]\ntype = \"environment\"\nfile = \"env.exr\"\n\n{body}\n",
        common::diffuse_shader()
    );
    let path = dir.join("furnace.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn load(path: &Path) -> Scene {
    Scene::load(path, &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn no_progress(_: usize, _: usize) {}

/// Renders `k` independent images (seeds 1000..1000+k) of `spp` samples each and checks the
/// white-furnace answer pixel by pixel: the mean of the k renders must be 1 within its own
/// standard error, estimated per pixel from the spread of the k renders (k - 1 degrees of
/// freedom). Pixels without noise (the background) must be exactly 1. Returns the image mean
/// and the z statistics for the report.
fn furnace_z(path: &Path, k: u64, spp: u32) -> (f64, usize, f64, usize, f64) {
    let mut images: Vec<Vec<f64>> = Vec::new();
    for seed in 0..k {
        let over = Overrides { seed: Some(1000 + seed), spp: Some(spp), ..Overrides::default() };
        let scene = Scene::load(path, &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        let (w, h) = (scene.render.width, scene.render.height);
        let (film, counters) = render(&scene, &PathTracer::for_scene(&scene), Window::full(w, h), &[], &no_progress, None);
        assert_eq!(counters.nan_samples, 0);
        // A grey scene: the three channels must agree (they are computed independently).
        for c in &film.rgb {
            assert!(c.x == c.y && c.y == c.z, "channels differ: {c:?}");
        }
        images.push(film.rgb.iter().map(|c| c.x as f64).collect());
    }
    let n = images[0].len();
    let mut zs = Vec::new();
    let mut total = 0.0;
    for i in 0..n {
        let m = images.iter().map(|im| im[i]).sum::<f64>() / k as f64;
        total += m;
        let var = images.iter().map(|im| (im[i] - m).powi(2)).sum::<f64>() / (k - 1) as f64;
        if var == 0.0 {
            assert_eq!(m, 1.0, "pixel {i} has no noise but is not 1");
            continue;
        }
        zs.push((m - 1.0) / (var / k as f64).sqrt());
    }
    let zmax = zs.iter().map(|z| z.abs()).fold(0.0, f64::max);
    let beyond3 = zs.iter().filter(|z| z.abs() > 3.0).count();
    let z2 = zs.iter().map(|z| z * z).sum::<f64>() / zs.len().max(1) as f64;
    (total / n as f64, zs.len(), zmax, beyond3, z2)
}

/// The assertions shared by the path-traced furnaces. With k = 32 renders the per-pixel z is
/// Student-t with 31 degrees of freedom: P(|t| > 3) = 0.5%, P(|t| > 5.5) = 5e-6, E[t^2] = 1.07.
/// An unbiased renderer passes with a wide margin; a bias of a fraction of the per-pixel
/// noise shows in the mean of z^2, a larger one in the image mean.
fn check_furnace(what: &str, (mean, noisy, zmax, beyond3, z2): (f64, usize, f64, usize, f64), min_noisy: usize) {
    eprintln!("{what}: image mean {mean:.5}; {noisy} noisy pixels: max |z| {zmax:.2}, {beyond3} beyond 3 sigma, mean z^2 {z2:.3}");
    assert!(noisy >= min_noisy, "only {noisy} pixels show the objects");
    assert!((mean - 1.0).abs() < 0.005, "{what}: image mean {mean}");
    assert!(zmax < 5.5, "{what}: a pixel is {zmax:.2} standard errors away from 1");
    assert!(beyond3 as f64 <= 0.02 * noisy as f64, "{what}: {beyond3} of {noisy} pixels beyond 3 sigma");
    assert!((0.75..1.4).contains(&z2), "{what}: mean z^2 {z2} (1.07 expected)");
}

/// A sphere and a rotated box standing on a floor: interreflections between all three, so
/// paths bounce many times (the camera also sees the background, which is exactly 1).
#[test]
fn path_tracer_white_furnace_with_interreflection() {
    let dir = common::render_temp_dir("furnace-path");
    let path = furnace_scene(&dir, "width = 32\nheight = 32\nspp = 32\nindirect = true\nmax_depth = 64", common::FURNACE_OBJECTS);
    let scene = load(&path);
    let pt = PathTracer::for_scene(&scene);
    assert_eq!(pt.max_bounces, 64);
    // Paths really bounce between the objects: far more than two rays per camera ray.
    let (_, counters) = render(&scene, &pt, Window::full(32, 32), &[], &no_progress, None);
    assert!(counters.closest_rays > 3 * counters.camera_rays / 2, "{} closest-hit rays for {} camera rays", counters.closest_rays, counters.camera_rays);
    // Measured (32 renders x 32 spp): image mean 0.99977, 714 noisy pixels (per-pixel std of
    // one 16-spp render: median 0.057, p99 0.15), max |z| 3.42, 3 beyond 3 sigma, mean z^2
    // 0.985.
    check_furnace("path furnace (GI)", furnace_z(&path, 32, 32), 600);
}

/// A lone sphere: brute with directional VPLs sampled on the environment. Each gather point
/// receives E / pi * Kd = 1 in expectation over the VPL set; indirect VPLs (which land on the
/// sphere itself) are below every other point's horizon and add exactly nothing.
#[test]
fn brute_white_furnace_on_a_convex_sphere() {
    let dir = common::render_temp_dir("furnace-brute");
    let body = r#"
[vpl]
direct = 20000
indirect = 1000

[camera]
position = [0, 0, 3]
look_at = [0, 0, 0]
fov = 45

[[shape]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "white"
"#;
    let path = furnace_scene(&dir, "width = 24\nheight = 24\nspp = 2\nseed = 5\nintegrator = \"brute\"\nindirect = false", body);
    let scene = load(&path);
    let vpls = scene.vpls();
    assert_eq!(vpls.vpls.len(), 20000);
    assert_eq!(vpls.direct_count(), 20000);
    // The VPL set carries the environment's whole power: the intensities sum to the integral
    // of the radiance over the sphere of directions, 4 pi (for a constant map the estimator
    // only varies with sin(theta) inside a texel row; measured over seeds 0-11: within 0.1%).
    let total: f64 = vpls.vpls.iter().map(|v| v.intensity.x as f64).sum();
    assert!((total / (4.0 * PI) - 1.0).abs() < 0.005, "VPL intensities sum to {total}, not 4 pi");
    let dirs: Vec<(Vec3, f64)> = vpls
        .vpls
        .iter()
        .map(|v| match v.kind {
            VplKind::Directional { direction } => (direction, v.intensity.x as f64),
            other => panic!("an environment VPL of kind {other:?}"),
        })
        .collect();
    // What brute must compute at a point of normal n on the lone sphere: every VPL above
    // the horizon is visible, so the sum is exactly sum_v I_v max(n.d_v, 0) / pi.
    let exact = |n: Vec3| -> f64 { dirs.iter().map(|&(d, i)| i * n.dot(d).max(0.0) as f64).sum::<f64>() / PI };

    // 1. Brute is exact for its VPL set: eye rays through the sphere, each compared with the
    //    sum computed here in f64 (the renderer sums in f32: relative rounding about 1e-5).
    let brute = Brute { vpls: &vpls };
    let mut rng = Rng::new(99, 0, 0);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let film_uv = Vec2::new(0.3, 0.3) + 0.4 * rng.uniform2();
        let (o, d) = scene.camera.ray(film_uv, Vec2::ZERO);
        let mut first = FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
        let l = brute.radiance(&scene, o, d, &mut rng, &mut RenderCounters::default(), &mut first);
        assert!(first.depth.is_finite(), "the ray through {film_uv:?} misses the sphere");
        let want = exact(first.normal);
        worst = worst.max((l.x as f64 - want).abs() / want);
    }
    eprintln!("brute furnace: largest relative difference from the exact VPL sum {worst:.2e}");
    assert!(worst < 1e-3, "brute differs from the sum over its VPLs by {worst:.2e} (relative)");

    // 2. The image: the sphere is 1 in expectation over the VPL set. A directional VPL drawn
    //    uniformly over the sphere of directions contributes 4 max(cos, 0): mean 1, variance
    //    16/3 * 1/2 - 1 = 5/3, so one gather point's sum over 20000 VPLs has a std of
    //    sqrt(5/3 / 20000) = 0.0091 (the texel-wise sampling of a 64 x 32 map is close to
    //    uniform; measured over 12 seeds at 5 normals: sd 0.008). The mean over the sphere's
    //    pixels has at most that std too: within 3 sigma; every pixel within 5 sigma.
    //    Measured (seed 5): 340 sphere pixels, their mean 0.9921 (this VPL set happens to be
    //    dim towards the camera: the exact sum at n = +z is 0.988), largest deviation 0.0197.
    let sigma = (5.0f64 / 3.0 / 20000.0).sqrt();
    let (film, counters) = render(&scene, &brute, Window::full(24, 24), &[], &no_progress, None);
    let sphere: Vec<f64> = film.rgb.iter().filter(|c| c.x != 1.0).map(|c| c.x as f64).collect();
    let sphere_mean = sphere.iter().sum::<f64>() / sphere.len() as f64;
    let max = film.rgb.iter().map(|c| (c.x as f64 - 1.0).abs()).fold(0.0, f64::max);
    eprintln!("brute furnace: {} sphere pixels, their mean {sphere_mean:.5}, largest deviation {max:.5} (sigma {sigma:.4})", sphere.len());
    assert!(sphere.len() > 150, "the sphere covers {} pixels", sphere.len());
    assert!((sphere_mean - 1.0).abs() < 3.0 * sigma, "sphere mean {sphere_mean}");
    assert!(max < 5.0 * sigma, "a pixel is {max} away from 1");
    assert_eq!(counters.nan_samples, 0);

    // 3. With indirect VPLs: the light paths leave VPLs on the sphere, each one below the
    //    horizon of every other point of the sphere, so the image keeps every bit.
    let over = Overrides { set: vec![("render.indirect".into(), "true".into())], ..Overrides::default() };
    let scene_gi = Scene::load(&path, &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    let vpls_gi = scene_gi.vpls();
    let indirect = vpls_gi.vpls.len() - vpls_gi.direct_count();
    assert_eq!(vpls_gi.direct_count(), 20000);
    assert!(indirect > 100, "only {indirect} indirect VPLs from 1000 light paths");
    assert_eq!(vpls_gi.vpls[..20000], vpls.vpls[..], "the direct VPLs do not depend on render.indirect");
    let (film_gi, _) = render(&scene_gi, &Brute { vpls: &vpls_gi }, Window::full(24, 24), &[], &no_progress, None);
    let differ = film.rgb.iter().zip(&film_gi.rgb).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} pixels changed with {indirect} indirect VPLs on a convex sphere");
}

/// The path tracer with direct light only on the lone sphere: also exactly 1 in expectation
/// (one bounce is everything a convex object gets).
#[test]
fn path_tracer_direct_only_furnace_on_a_convex_sphere() {
    let dir = common::render_temp_dir("furnace-path-direct");
    let body = r#"
[camera]
position = [0, 0, 3]
look_at = [0, 0, 0]
fov = 45

[[shape]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "white"
"#;
    let path = furnace_scene(&dir, "width = 24\nheight = 24\nspp = 32\nindirect = false", body);
    let scene = load(&path);
    let pt = PathTracer::for_scene(&scene);
    assert_eq!(pt.max_bounces, 1);
    let (_, counters) = render(&scene, &pt, Window::full(24, 24), &[], &no_progress, None);
    assert!(counters.closest_rays <= 2 * counters.camera_rays);
    // Measured: image mean 0.99996, 376 noisy pixels, max |z| 2.95, mean z^2 1.020.
    check_furnace("path furnace (direct only, sphere)", furnace_z(&path, 32, 32), 300);
}
