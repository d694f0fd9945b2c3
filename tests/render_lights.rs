//! Light conventions against closed forms: a diffuse floor (Kd different per channel) lit by
//! a point light, the sun, both, or a rectangular area light, direct light only. The radiance
//! the camera sees at a floor point q is Kd / pi times the irradiance there:
//!
//! - point light of intensity I at distance d, angle t from the normal: E = I cos t / d^2;
//! - sun of irradiance E0 (on a surface facing it) at angle t: E = E0 cos t;
//! - rectangle of radiance Le parallel to the floor: E = pi Le F, with F the point-to-
//!   rectangle form factor (the corner formula, combined by inclusion-exclusion).
//!
//! The path tracer is checked to its standard error (exactly, for a single delta light),
//! brute to the sampling error of its VPL set (and exactly against the sum over that set).

mod common;

use std::f64::consts::PI;
use std::path::Path;

use glam::{DVec3, Vec3};
use shadecut::render::film::FirstHit;
use shadecut::render::integrator::{Integrator, brute::Brute, path::PathTracer};
use shadecut::render::sampling::Rng;
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::{RenderCounters, Stats};

const KD: [f64; 3] = [0.5, 0.25, 0.8];
const CAMERA: [f32; 3] = [3.0, 0.6, 3.0];
/// Floor points looked at (all seen past the area light, which hangs at y = 1).
const POINTS: [[f32; 2]; 6] = [[0.0, 0.0], [0.2, -0.1], [0.6, 0.4], [-0.5, 0.3], [1.0, 1.0], [-0.3, -0.6]];

const POINT_POS: [f64; 3] = [0.3, 1.5, -0.2];
const POINT_I: [f64; 3] = [2.0, 3.0, 4.0];
const SUN_DIR: [f64; 3] = [1.0, 2.0, 0.5];
const SUN_E: [f64; 3] = [1.0, 0.5, 2.0];
const AREA_LE: [f64; 3] = [1.0, 2.0, 3.0];
/// The area light: x and z in [-0.25, 0.25] at height 1, facing down.
const AREA: (f64, f64, f64, f64, f64) = (-0.25, 0.25, -0.25, 0.25, 1.0);

fn load(dir: &Path, lights: &str) -> Scene {
    let text = format!(
        "[render]\nwidth = 8\nheight = 8\nindirect = false\n\n[vpl]\ndirect = 5000\n\n[camera]\nposition = {CAMERA:?}\nlook_at = [0, 0, 0]\nfov = 40\n\n[materials.floor]\nshader = \"{}\"\nparams = {{ Kd = {KD:?} }}\n\n[[shape]]\ntype = \"quad\"\ncorners = [[-4, 0, 4], [4, 0, 4], [4, 0, -4], [-4, 0, -4]]\nmaterial = \"floor\"\n\n{lights}\n",
        common::diffuse_shader()
    );
    let path = dir.join("lights.toml");
    std::fs::write(&path, text).unwrap();
    Scene::load(&path, &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn point_light() -> String {
    format!("[[light]]\ntype = \"point\"\nposition = {POINT_POS:?}\nintensity = {POINT_I:?}\n")
}

fn sun() -> String {
    format!("[[light]]\ntype = \"sun\"\ndirection = {SUN_DIR:?}\nirradiance = {SUN_E:?}\n")
}

fn area_light() -> String {
    let (x0, x1, z0, z1, h) = AREA;
    // Counter-clockwise seen from below (front normal -y), as the Cornell box's light.
    format!("[[shape]]\ntype = \"quad\"\ncorners = [[{x0}, {h}, {z0}], [{x1}, {h}, {z0}], [{x1}, {h}, {z1}], [{x0}, {h}, {z1}]]\nmaterial = \"floor\"\nemission = {AREA_LE:?}\n")
}

fn irradiance_point(q: DVec3) -> DVec3 {
    let d = DVec3::from_array(POINT_POS) - q;
    DVec3::from_array(POINT_I) * (d.y / d.length()) / d.length_squared()
}

fn irradiance_sun() -> DVec3 {
    DVec3::from_array(SUN_E) * DVec3::from_array(SUN_DIR).normalize().y
}

/// Form factor from a floor point, facing up, to the rectangle [0, x] x [0, z] at height h
/// (signed: negative extents flip the sign), by the corner formula.
fn corner(x: f64, z: f64, h: f64) -> f64 {
    let (a, b) = (x.abs() / h, z.abs() / h);
    let f = (a / (1.0 + a * a).sqrt() * (b / (1.0 + a * a).sqrt()).atan() + b / (1.0 + b * b).sqrt() * (a / (1.0 + b * b).sqrt()).atan()) / (2.0 * PI);
    x.signum() * z.signum() * f
}

fn irradiance_area(q: DVec3) -> DVec3 {
    let (x0, x1, z0, z1, h) = AREA;
    let (x0, x1, z0, z1) = (x0 - q.x, x1 - q.x, z0 - q.z, z1 - q.z);
    let f = corner(x1, z1, h) - corner(x0, z1, h) - corner(x1, z0, h) + corner(x0, z0, h);
    DVec3::from_array(AREA_LE) * PI * f
}

/// The eye ray towards floor point q, checked to land there.
fn ray_to(q: DVec3) -> (Vec3, Vec3) {
    let o = Vec3::from_array(CAMERA);
    (o, (q.as_vec3() - o).normalize())
}

fn eval(integrator: &dyn Integrator, scene: &Scene, q: DVec3, rng: &mut Rng) -> DVec3 {
    let (o, d) = ray_to(q);
    let mut first = FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
    let l = integrator.radiance(scene, o, d, rng, &mut RenderCounters::default(), &mut first);
    assert!((first.position.as_dvec3() - q).length() < 1e-4, "the ray to {q} hit {:?}", first.position);
    l.as_dvec3()
}

/// The path tracer along the ray to each point: mean of `m` samples within 4.5 standard
/// errors of `exact` (plus float rounding, for the noiseless delta lights).
fn check_path(name: &str, scene: &Scene, exact: &dyn Fn(DVec3) -> DVec3, m: u32) {
    let pt = PathTracer::for_scene(scene);
    let mut worst_z = 0.0f64;
    let mut worst_rel = 0.0f64;
    for (k, p) in POINTS.iter().enumerate() {
        let q = DVec3::new(p[0] as f64, 0.0, p[1] as f64);
        let want = DVec3::from_array(KD) / PI * exact(q);
        let samples: Vec<DVec3> = (0..m).map(|s| eval(&pt, scene, q, &mut Rng::new(7, 50 + k as u64, s as u64))).collect();
        let mean = samples.iter().sum::<DVec3>() / m as f64;
        let var = samples.iter().map(|l| (*l - mean) * (*l - mean)).sum::<DVec3>() / ((m - 1) as f64 * m as f64);
        for c in 0..3 {
            let (se, diff) = (var[c].sqrt(), (mean[c] - want[c]).abs());
            assert!(diff <= 4.5 * se + 1e-4 * want[c], "{name}: path at {q}, channel {c}: {} vs exact {} (standard error {se})", mean[c], want[c]);
            if se > 0.0 {
                worst_z = worst_z.max(diff / se);
            }
            worst_rel = worst_rel.max(diff / want[c]);
        }
    }
    eprintln!("{name}: path tracer ({m} samples per point): largest |z| {worst_z:.2}, largest relative difference {worst_rel:.2e}");
}

/// Brute at each point: exactly the sum over its VPLs (all visible from the open floor) and
/// that sum within 4.5 standard errors of `exact`, the error of a sum of n independent VPL
/// terms being sqrt(n) times their standard deviation.
fn check_brute(name: &str, scene: &Scene, exact: &dyn Fn(DVec3) -> DVec3) {
    let vpls = scene.vpls();
    let brute = Brute { vpls: &vpls };
    let mut worst_z = 0.0f64;
    let mut worst_rel = 0.0f64;
    for p in POINTS {
        let q = DVec3::new(p[0] as f64, 0.0, p[1] as f64);
        let want = DVec3::from_array(KD) / PI * exact(q);
        let got = eval(&brute, scene, q, &mut Rng::new(0, 0, 0));
        let terms: Vec<DVec3> = vpls
            .vpls
            .iter()
            .map(|v| match v.geometry(q.as_vec3(), vpls.min_distance) {
                Some((wi, _, g)) if wi.y > 0.0 => DVec3::from_array(KD) / PI * wi.y as f64 * g as f64 * v.intensity.as_dvec3(),
                _ => DVec3::ZERO,
            })
            .collect();
        let n = terms.len() as f64;
        let sum = terms.iter().sum::<DVec3>();
        let mean = sum / n;
        let sd = if n > 1.0 { (terms.iter().map(|t| (*t - mean) * (*t - mean)).sum::<DVec3>() / (n - 1.0)).map(f64::sqrt) } else { DVec3::ZERO };
        for c in 0..3 {
            assert!((got[c] - sum[c]).abs() <= 1e-4 * sum[c], "{name}: brute at {q}, channel {c}: {} but its VPLs sum to {}", got[c], sum[c]);
            let se = sd[c] * n.sqrt();
            let diff = (sum[c] - want[c]).abs();
            assert!(diff <= 4.5 * se + 1e-4 * want[c], "{name}: brute at {q}, channel {c}: {} vs exact {} (VPL standard error {se})", sum[c], want[c]);
            if se > 0.0 {
                worst_z = worst_z.max(diff / se);
            }
            worst_rel = worst_rel.max(diff / want[c]);
        }
    }
    eprintln!("{name}: brute ({} VPLs): largest |z| {worst_z:.2}, largest relative difference {worst_rel:.2e}", vpls.vpls.len());
}

#[test]
fn point_light_inverse_square_and_cosine() {
    let dir = common::render_temp_dir("lights-point");
    let scene = load(&dir, &point_light());
    check_path("point light", &scene, &irradiance_point, 4);
    check_brute("point light", &scene, &irradiance_point);
}

#[test]
fn sun_irradiance_and_cosine() {
    let dir = common::render_temp_dir("lights-sun");
    let scene = load(&dir, &sun());
    check_path("sun", &scene, &|_| irradiance_sun(), 4);
    check_brute("sun", &scene, &|_| irradiance_sun());
}

#[test]
fn point_light_and_sun_together() {
    // The path tracer picks one of the two lights per next-event estimate, by power.
    let dir = common::render_temp_dir("lights-both");
    let scene = load(&dir, &format!("{}\n{}", point_light(), sun()));
    let both = |q: DVec3| irradiance_point(q) + irradiance_sun();
    check_path("point light + sun", &scene, &both, 2000);
    check_brute("point light + sun", &scene, &both);
}

#[test]
fn rectangular_area_light_form_factor() {
    let dir = common::render_temp_dir("lights-area");
    let scene = load(&dir, &area_light());
    // Sanity of the closed form: directly below the centre, F = 4 corner(0.25, 0.25, 1),
    // a little below A / (pi h^2) = 0.25 / pi.
    let f0 = irradiance_area(DVec3::ZERO).x / PI;
    assert!((f0 - 4.0 * corner(0.25, 0.25, 1.0)).abs() < 1e-12 && f0 > 0.9 * 0.25 / PI && f0 < 0.25 / PI);
    check_path("area light", &scene, &irradiance_area, 4000);
    check_brute("area light", &scene, &irradiance_area);

    // One-sided: seen from below the light is exactly Le (nothing lights its reflecting
    // side); from above, its back is black, for both integrators.
    let vpls = scene.vpls();
    let brute = Brute { vpls: &vpls };
    let pt = PathTracer::for_scene(&scene);
    for (o, d, want) in [(Vec3::new(0.1, 0.3, 0.05), Vec3::Y, Vec3::from_array(AREA_LE.map(|x| x as f32))), (Vec3::new(0.05, 3.0, -0.1), -Vec3::Y, Vec3::ZERO)] {
        for (name, integrator) in [("path", &pt as &dyn Integrator), ("brute", &brute)] {
            for s in 0..16 {
                let mut first = FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
                let l = integrator.radiance(&scene, o, d, &mut Rng::new(3, 9, s), &mut RenderCounters::default(), &mut first);
                assert!((first.position.y - 1.0).abs() < 1e-4, "{name}: the ray from {o} did not hit the light: {first:?} {l}");
                assert_eq!(l, want, "{name}: the light seen along {d}");
            }
        }
    }
}

/// A lat-long map that varies over both angles (texel (i, j) = [1 + i mod 3, 1 + j,
/// 0.5 + (i j) mod 4]), importance-sampled by the path tracer and turned into VPLs by brute.
/// The floor sees the upper half (rows 0-3 of 8): E = sum over those texels of
/// L_ij (2 pi / W) (sin^2 t1 - sin^2 t0) / 2, the cosine-weighted solid angle of each texel.
#[test]
fn environment_map_irradiance() {
    use shadecut::render::film::{Film, Window, exr};
    let dir = common::render_temp_dir("lights-env");
    let (w, h) = (16usize, 8usize);
    let texel = |i: usize, j: usize| DVec3::new(1.0 + (i % 3) as f64, 1.0 + j as f64, 0.5 + ((i * j) % 4) as f64);
    let mut film = Film::new(w as u32, h as u32, Window::full(w as u32, h as u32), &[]);
    film.rgb = (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).map(|(i, j)| texel(i, j).as_vec3()).collect();
    exr::write(&dir.join("env.exr"), &film).unwrap();
    let scene = load(&dir, "[[light]]\ntype = \"environment\"\nfile = \"env.exr\"\n");
    let mut e = DVec3::ZERO;
    for j in 0..h / 2 {
        let (t0, t1) = (PI * j as f64 / h as f64, PI * (j + 1) as f64 / h as f64);
        let band = (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0 * (2.0 * PI / w as f64);
        for i in 0..w {
            e += texel(i, j) * band;
        }
    }
    check_path("environment", &scene, &|_| e, 4000);
    check_brute("environment", &scene, &|_| e);
}

/// Rays along an axis in the negative direction (components -0.0, as `-Vec3::Y` has) must
/// hit like any other: a sun straight overhead sends its light paths along (-0, -1, -0).
/// (obvhs took such a ray's octant as positive but its inverse direction as negative, and
/// the traversal missed everything; src/render/geometry/accel.rs now passes +0.0.)
#[test]
fn rays_along_negative_axes_hit() {
    let dir = common::render_temp_dir("lights-axis");
    let scene = load(&dir, "[[light]]\ntype = \"sun\"\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n");
    for d in [-Vec3::Y, Vec3::new(-0.0, -1.0, 0.0), Vec3::new(0.0, -1.0, -0.0)] {
        for o in [Vec3::new(0.05, 3.0, -0.1), Vec3::new(0.0, 1.0, 0.0), Vec3::new(-2.0, 0.5, 1.5)] {
            let hit = scene.accel.closest(o, d, f32::INFINITY).unwrap_or_else(|| panic!("the ray from {o} along {d:?} misses the floor"));
            assert!((hit.t - o.y).abs() < 1e-5, "the ray from {o} along {d:?} hits at {}", hit.t);
            assert!(scene.accel.occluded(o, d, f32::INFINITY));
        }
    }
    // Diagonal rays with one -0.0 component.
    for d in [Vec3::new(-1.0, -1.0, -0.0), Vec3::new(-0.0, -1.0, -1.0)] {
        let hit = scene.accel.closest(Vec3::new(0.5, 1.0, 0.5), d.normalize(), f32::INFINITY).unwrap_or_else(|| panic!("the ray along {d:?} misses the floor"));
        assert!((hit.t - 2.0f32.sqrt()).abs() < 1e-5, "{}", hit.t);
    }
    // The noon sun's light paths land on the floor and leave indirect VPLs.
    let over = Overrides { set: vec![("render.indirect".into(), "true".into()), ("vpl.indirect".into(), "200".into())], ..Overrides::default() };
    let scene = Scene::load(&dir.join("lights.toml"), &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    let vpls = scene.vpls();
    let indirect = vpls.vpls.len() - vpls.direct_count();
    assert!(indirect > 20, "{indirect} indirect VPLs from 200 light paths of a sun overhead");
}
