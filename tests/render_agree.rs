//! brute and the path tracer agree on the direct-light Cornell box (scenes/cornell-direct.toml):
//! brute with its 5000 VPLs on the area light is exact for its VPL set, the path tracer is
//! unbiased, and with direct light only the VPL clamp never applies (no lit point lies within
//! min_distance of the light), so the two differ only by noise.
//!
//! Per pixel, the comparison is made on the very same eye rays: both integrators draw the
//! camera sample first from the per-sample generator of (seed, pixel, sample), so brute's
//! pixel is the average of its radiance along rays this test can rebuild. The path tracer is
//! run many times along each of those rays, which gives its mean and its standard error per
//! pixel, free of the pixel-coverage noise (which is large where a pixel straddles the 18.4
//! radiance light or a silhouette).

mod common;

use glam::{DVec3, Vec2, Vec3};
use shadecut::render::film::{FirstHit, Window};
use shadecut::render::integrator::{Integrator, brute::Brute, path::PathTracer, render};
use shadecut::render::sampling::{Rng, stream};
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::{RenderCounters, Stats};

const SIZE: u32 = 32;
const SPP: u32 = 4;
/// Path-tracer samples along each eye ray.
const PATHS_PER_RAY: u32 = 64;

fn no_progress(_: usize, _: usize) {}

fn cornell_direct(file: &str, spp: u32, seed: u64) -> Scene {
    // render.indirect = false is already so in cornell-direct.toml; it makes the sphere
    // variant direct-only too.
    let set = vec![("render.width".into(), SIZE.to_string()), ("render.height".into(), SIZE.to_string()), ("render.indirect".into(), "false".into())];
    let over = Overrides { set, spp: Some(spp), seed: Some(seed), ..Overrides::default() };
    Scene::load(&common::root().join(file), &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Eye ray `s` of pixel (x, y), as the render loop draws it (no lens in this scene).
fn eye_ray(scene: &Scene, x: u32, y: u32, s: u32) -> (Vec3, Vec3, Rng) {
    let (w, h) = (scene.render.width, scene.render.height);
    let pixel = y as u64 * w as u64 + x as u64;
    let mut rng = Rng::new(scene.render.seed, stream::CAMERA, (pixel << 24) | s as u64);
    let j = rng.uniform2();
    let (o, d) = scene.camera.ray(Vec2::new((x as f32 + j.x) / w as f32, (y as f32 + j.y) / h as f32), Vec2::ZERO);
    (o, d, rng)
}

#[test]
fn brute_and_path_agree_on_the_direct_cornell_box() {
    agree("scenes/cornell-direct.toml");
}

/// The same with the analytic sphere (shadow rays and gather points on it).
#[test]
fn brute_and_path_agree_on_the_direct_cornell_sphere() {
    agree("scenes/cornell-sphere.toml");
}

fn agree(file: &str) {
    let scene = cornell_direct(file, SPP, 0);
    assert!(!scene.render.indirect && !scene.camera.has_lens());
    let vpls = scene.vpls();
    assert_eq!(vpls.vpls.len(), 5000);
    let brute = Brute { vpls: &vpls };
    let (film_b, cb) = render(&scene, &brute, Window::full(SIZE, SIZE), &[], &no_progress, None);
    assert_eq!(cb.nan_samples, 0);

    // The rays rebuilt here are those brute rendered: check on a few pixels, bit for bit.
    for &(x, y) in &[(0, 0), (16, 2), (15, 16), (31, 31), (9, 25), (22, 11)] {
        let mut sum = DVec3::ZERO;
        for s in 0..SPP {
            let (o, d, mut rng) = eye_ray(&scene, x, y, s);
            let mut first = FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
            sum += brute.radiance(&scene, o, d, &mut rng, &mut RenderCounters::default(), &mut first).as_dvec3();
        }
        let i = (y * SIZE + x) as usize;
        assert_eq!((sum / SPP as f64).as_vec3(), film_b.rgb[i], "pixel ({x}, {y}): the rebuilt eye rays are not the rendered ones");
    }

    // The path tracer along the same rays: per pixel its mean and the variance of that mean.
    let pt = PathTracer::for_scene(&scene);
    assert_eq!(pt.max_bounces, 1);
    let n = (SIZE * SIZE) as usize;
    let mut mean = vec![DVec3::ZERO; n];
    let mut var = vec![DVec3::ZERO; n];
    for y in 0..SIZE {
        for x in 0..SIZE {
            let i = (y * SIZE + x) as usize;
            for s in 0..SPP {
                let (o, d, _) = eye_ray(&scene, x, y, s);
                let mut samples = Vec::with_capacity(PATHS_PER_RAY as usize);
                for k in 0..PATHS_PER_RAY {
                    let mut rng = Rng::new(12345, 77, ((i as u64) << 32) | ((s as u64) << 16) | k as u64);
                    let mut first = FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
                    let l = pt.radiance(&scene, o, d, &mut rng, &mut RenderCounters::default(), &mut first);
                    assert!(l.is_finite());
                    samples.push(l.as_dvec3());
                }
                let m = samples.iter().sum::<DVec3>() / PATHS_PER_RAY as f64;
                let v = samples.iter().map(|l| (*l - m) * (*l - m)).sum::<DVec3>() / (PATHS_PER_RAY - 1) as f64;
                mean[i] += m / SPP as f64;
                // Var of the pixel = sum over its rays of Var(ray mean) / SPP^2.
                var[i] += v / (PATHS_PER_RAY as f64 * (SPP * SPP) as f64);
            }
        }
    }

    // Image means per channel.
    let mb = film_b.mean().as_dvec3();
    let mp = mean.iter().sum::<DVec3>() / n as f64;
    let rel = (mb - mp) / mp;
    // And against an ordinary path-traced render (its own eye rays, 256 spp).
    let scene_p = cornell_direct(file, 256, 1);
    let (film_p, _) = render(&scene_p, &PathTracer::for_scene(&scene_p), Window::full(SIZE, SIZE), &[], &no_progress, None);
    // Its eye rays differ from brute's: where a pixel straddles the light (radiance 18.4
    // against at most about 0.5 elsewhere), which of brute's 4 rays hit the light dominates
    // the image mean (+2% measured over all pixels). Leave out the pixels that see the light
    // in either image and their neighbours.
    let bright = |i: usize| film_b.rgb[i].x > 1.0 || film_p.rgb[i].x > 1.0;
    let near_light: Vec<bool> = (0..n)
        .map(|i| {
            let (x, y) = ((i as u32 % SIZE) as i32, (i as u32 / SIZE) as i32);
            (-1..=1).any(|dy| (-1..=1).any(|dx| {
                let (u, v) = (x + dx, y + dy);
                (0..SIZE as i32).contains(&u) && (0..SIZE as i32).contains(&v) && bright((v as u32 * SIZE + u as u32) as usize)
            }))
        })
        .collect();
    let kept = near_light.iter().filter(|m| !**m).count();
    let masked_mean = |rgb: &[Vec3]| (0..n).filter(|&i| !near_light[i]).map(|i| rgb[i].as_dvec3()).sum::<DVec3>() / kept as f64;
    let (mb_m, mr) = (masked_mean(&film_b.rgb), masked_mean(&film_p.rgb));
    let rel_r = (mb_m - mr) / mr;
    assert!(kept > n * 9 / 10, "{} pixels near the light", n - kept);

    // Per pixel and channel: z = (brute - path) / standard error of the path mean.
    let mut zs = Vec::new();
    let mut exact = 0usize;
    let (mut dark, mut dark_max) = (0usize, 0.0f64);
    for i in 0..n {
        let b = film_b.rgb[i].as_dvec3();
        for c in 0..3 {
            let d = b[c] - mean[i][c];
            if var[i][c] == 0.0 && mean[i][c] > 0.0 {
                // Every path sample identical and non-zero: rays that see only the light's
                // emitting side (which nothing lights). Brute must give the same value.
                assert!(d.abs() <= 1e-4 * b[c].abs().max(1.0), "pixel {i} channel {c}: brute {} but every path sample {}", b[c], mean[i][c]);
                exact += 1;
                continue;
            }
            if var[i][c] == 0.0 {
                // Every path sample 0: rays that leave the box, or (by chance) deep penumbra
                // where a few of brute's VPLs are still visible. Brute must be dark there.
                dark_max = dark_max.max(b[c] / mb[c]);
                dark += 1;
                continue;
            }
            zs.push(d / var[i][c].sqrt());
        }
    }
    let count = zs.len();
    let zmax = zs.iter().map(|z| z.abs()).fold(0.0, f64::max);
    let beyond = |k: f64| zs.iter().filter(|z| z.abs() > k).count();
    let z2 = zs.iter().map(|z| z * z).sum::<f64>() / count as f64;
    let zmean = zs.iter().sum::<f64>() / count as f64;
    let rel_se = {
        let mut r: Vec<f64> = (0..n).flat_map(|i| (0..3).map(move |c| (i, c))).filter(|&(i, c)| var[i][c] > 0.0 && mean[i][c] > 0.0).map(|(i, c)| var[i][c].sqrt() / mean[i][c]).collect();
        r.sort_by(f64::total_cmp);
        r[r.len() / 2]
    };
    eprintln!("{file} (direct light) {SIZE}x{SIZE}, brute {SPP} spp x 5000 VPLs vs path {PATHS_PER_RAY} paths along each of the same eye rays:");
    eprintln!("  image mean brute {:.5} {:.5} {:.5}, path {:.5} {:.5} {:.5}: brute - path = {:+.3}% {:+.3}% {:+.3}%", mb.x, mb.y, mb.z, mp.x, mp.y, mp.z, 100.0 * rel.x, 100.0 * rel.y, 100.0 * rel.z);
    eprintln!("  vs a 256-spp path render (its own eye rays), {kept} pixels away from the light: brute {:.5} {:.5} {:.5}, path {:.5} {:.5} {:.5}, brute - path = {:+.3}% {:+.3}% {:+.3}%", mb_m.x, mb_m.y, mb_m.z, mr.x, mr.y, mr.z, 100.0 * rel_r.x, 100.0 * rel_r.y, 100.0 * rel_r.z);
    eprintln!("  per pixel and channel: {count} noisy values (median relative standard error {:.2}%), {exact} exactly the light's radiance, {dark} zero for every path (brute there at most {:.3}% of the image mean); z = (brute - path) / se: mean {zmean:+.3}, mean z^2 {z2:.3}, max |z| {zmax:.2}, |z| > 2: {} ({:.2}%), |z| > 3: {} ({:.2}%)", 100.0 * rel_se, 100.0 * dark_max, beyond(2.0), 100.0 * beyond(2.0) as f64 / count as f64, beyond(3.0), 100.0 * beyond(3.0) as f64 / count as f64);

    // Measured (32x32, seed 0): along the same rays brute - path = -0.068% -0.050% -0.051%
    // of the image mean; against the 256-spp render, 992 pixels away from the light:
    // +0.24% +0.35% +0.66% (that render's own noise). Per pixel and channel: 2244 noisy values
    // (median relative standard error 1.6%), 21 exactly the light's radiance, 807 black for
    // every path (the ceiling, the outside; brute there at most 0.33% of the image mean);
    // mean z -0.10, mean z^2 1.009, max |z| 3.65, 4.3% beyond 2 sigma, 0.27% beyond 3 sigma.
    // The 256-spp render's eye rays are its own, so that comparison carries the pixel-
    // coverage noise of brute's 4 rays per pixel (silhouettes, shadow edges): with the eye
    // rays of seeds 0, 2, 3 it was +0.24..+0.66%, -0.73..-0.96%, -0.64..-0.95%, hence only
    // the 2% bound there; the comparison along the same rays is the precise one. The sphere
    // scene (direct light only): same rays -0.001% +0.008% +0.008%, own rays +0.22..+0.55%,
    // per pixel mean z -0.03, mean z^2 1.005, max |z| 3.00, 4.5% beyond 2 sigma, none beyond 3.
    // The VPL set's own error: with 1024 paths per ray (standard errors 4x smaller) and three
    // VPL sets on the same rays, mean z^2 rose to 1.35-2.08 and mean z swung -0.12..+0.12
    // with the VPL set (no sign of a bias; image means within 0.03%), so at 64 paths per ray
    // it adds about 0.02-0.07 to mean z^2. Other seeds at 64 paths: mean z^2 1.02-1.05.
    for c in 0..3 {
        assert!(rel[c].abs() < 0.02, "channel {c}: brute mean {} vs path {} along the same rays", mb[c], mp[c]);
        assert!(rel_r[c].abs() < 0.02, "channel {c}: brute mean {} vs path render {} away from the light", mb_m[c], mr[c]);
    }
    assert!(dark_max < 0.01, "brute is {dark_max} of the image mean where every path sample is 0");
    assert!(exact > 0, "no pixel sees only the light");
    assert!(count > 2000, "only {count} noisy pixel values");
    // With 256 paths per pixel z is close to standard normal (P(|z| > 3) = 0.27%); the VPL
    // set's own error (about 0.1-0.7% of a pixel, smooth over the image) is small beside the
    // path tracer's standard error. A systematic difference of a third of a standard error
    // would raise mean z^2 above 1.1 and shift the mean z.
    assert!((beyond(3.0) as f64) < 0.01 * count as f64, "{} of {count} values beyond 3 sigma", beyond(3.0));
    assert!(zmax < 6.0, "a pixel value is {zmax:.2} standard errors off");
    assert!((0.8..1.25).contains(&z2), "mean z^2 {z2} (1 expected)");
    assert!(zmean.abs() < 0.15, "mean z {zmean} (0 expected)");
}
