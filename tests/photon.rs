//! The photon integrator (`--integrator photon`): a white furnace, agreement with the path
//! tracer on a small Cornell box, determinism across threads and crops, the `[photon]`
//! keys' errors, and the caustic map built only where a material is sharp.

mod common;

use std::path::{Path, PathBuf};

use shadecut::render::film::{Film, Window};
use shadecut::render::scene::{IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;

fn load_with(path: &Path, set: &[(&str, &str)]) -> Scene {
    let over = Overrides { set: set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect(), ..Overrides::default() };
    Scene::load(path, &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn render_full(scene: &mut Scene, kind: IntegratorKind) -> (Film, Stats) {
    let (w, h) = (scene.render.width, scene.render.height);
    common::render_crop(scene, kind, Window::full(w, h))
}

/// White (Kd = 1) diffuse objects under a uniform environment of radiance 1: the radiance
/// is 1 everywhere. A sphere and a rotated box on a floor, so the gather rays find the
/// photon map on every object (the background pixels are exactly 1: the camera sees the
/// environment).
fn furnace(dir: &Path, photon: &str) -> PathBuf {
    common::write_constant_env(&dir.join("env.exr"), 64, 32, 1.0);
    let text = format!(
        r#"[render]
width = 24
height = 24
spp = 4
indirect = true
max_depth = 32
integrator = "photon"

[photon]
{photon}

[materials.white]
shader = "{}"
params = {{ Kd = [1, 1, 1] }}
two_sided = true

[[light]]
type = "environment"
file = "env.exr"
{}"#,
        common::diffuse_shader(),
        common::FURNACE_OBJECTS
    );
    let path = dir.join("furnace.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The furnace with one-pass photon mapping. The estimate is biased (density estimation
/// blurs over edges and the sphere's curvature; the normal filter drops photons of
/// neighbouring faces at the box's edges) and noisy (each render's photon map is one draw,
/// plus light sampling and gather rays), so eight independent renders (seeds 11-18) of
/// 200000 photons are averaged, and the mean of the object pixels must be 1 within a fixed
/// 2%; the renders' standard error must stay below 0.6%, so that the 2% is more than three
/// of them (the test prints the means; 2026-12-25: `bounds` 1.0046 with a standard error of
/// 0.0044, `auto` 1.0040 with 0.0042; the renders themselves spread by about 1.2%, mostly
/// from seed to seed, i.e. from one photon map to the next).
/// With `photon.sampling = "bounds"` every scattering event and gather point samples the
/// importance function (the reciprocity convention under test); with `"auto"` the diffuse
/// white material is found not to need it and photons and gather rays leave it by cosine
/// sampling. Both must conserve energy.
#[test]
fn photon_white_furnace() {
    for (sampling, cosine) in [("bounds", false), ("auto", true)] {
        white_furnace(sampling, cosine);
    }
}

fn white_furnace(sampling: &str, cosine: bool) {
    let dir = common::render_temp_dir(&format!("photon-furnace-{sampling}"));
    let path = furnace(&dir, &format!("photons = 200000\nk = 64\ngather_rays = 64\nsampling = \"{sampling}\""));
    let mut means = Vec::new();
    for seed in 11..19u64 {
        let over = Overrides { seed: Some(seed), spp: Some(16), ..Overrides::default() };
        let mut scene = Scene::load(&path, &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        let (film, stats) = render_full(&mut scene, IntegratorKind::Photon);
        assert_eq!(stats.counts["nan_samples"], 0);
        assert!(stats.counts["photons_stored"] > 20_000, "{} photons stored", stats.counts["photons_stored"]);
        let (scatters, by_cosine) = (stats.counts["photon_scatters"], stats.counts["photon_cosine_scatters"]);
        assert_eq!(by_cosine, if cosine { scatters } else { 0 }, "{sampling}: {by_cosine} of {scatters} scattering events by cosine sampling");
        for c in &film.rgb {
            assert!(c.x == c.y && c.y == c.z, "channels differ: {c:?}");
        }
        let objects: Vec<f64> = film.rgb.iter().filter(|c| c.x != 1.0).map(|c| c.x as f64).collect();
        assert!(objects.len() > 300, "the objects cover {} pixels", objects.len());
        means.push(objects.iter().sum::<f64>() / objects.len() as f64);
    }
    let k = means.len() as f64;
    let m = means.iter().sum::<f64>() / k;
    let se = (means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0) / k).sqrt();
    eprintln!("photon furnace, sampling {sampling}: object means {means:?}, mean {m:.4}, standard error {se:.4}");
    assert!(se < 0.006, "the eight renders disagree: standard error {se}");
    assert!((m - 1.0).abs() < 0.02, "the furnace's objects average {m}, not 1 within 2% (standard error {se})");
}

fn cornell() -> PathBuf {
    common::root().join("scenes/cornell.toml")
}

/// The pixels none of whose footprint sees an emitter: an 8×8 grid of eye rays through each
/// (the box filter's support) all hit a shape without emission. A mask from the geometry
/// alone, so it does not select pixels by either image's noise (whether an eye ray hits
/// the light's edge is the same noise for both, and would dominate a small image).
fn off_light(scene: &Scene) -> Vec<bool> {
    let (w, h) = (scene.render.width, scene.render.height);
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            (0..64).all(|k| {
                let film = glam::Vec2::new((x + ((k % 8) as f32 + 0.5) / 8.0) / w as f32, (y + ((k / 8) as f32 + 0.5) / 8.0) / h as f32);
                let (o, d) = scene.camera.ray(film, glam::Vec2::ZERO);
                scene.accel.closest(o, d, f32::INFINITY).is_none_or(|hit| scene.accel.shapes[scene.accel.surface(o, d, hit).shape as usize].emission.is_none())
            })
        })
        .collect()
}

/// The mean of the pixels of `mask`.
fn mean_off_light(image: &Film, mask: &[bool]) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    let mut n = 0.0;
    for (c, _) in image.rgb.iter().zip(mask).filter(|(_, m)| **m) {
        s = [s[0] + c.x as f64, s[1] + c.y as f64, s[2] + c.z as f64];
        n += 1.0;
    }
    s.map(|v| v / n)
}

/// Photon mapping against the path tracer on the Cornell box (32 x 32, 120000 photons), over
/// the pixels that do not see the light ([`off_light`]): per channel within a fixed 1% of the
/// path mean. Measured on 2026-12-25 (the test prints the means): against its 1024-spp
/// reference, `auto` -0.2%, -0.1%, -0.3% and `bounds` -0.4%, -0.3%, -0.2% (R, G, B) at
/// 240000 photons; with 60000 and 240000 photons and photon seeds 1 and 2 every channel was
/// within 0.3%; a 4096-spp reference of another seed was within 0.12% of the 1024-spp one.
/// (An earlier version chose the pixels by the reference's luminance, which selected by its
/// noise at the light's edge and put the photon means 2-3% below the path's.)
#[test]
fn photon_agrees_with_path_on_the_cornell_box() {
    let size = [("render.width", "32"), ("render.height", "32")];
    let mut path_scene = load_with(&cornell(), &size);
    path_scene.render.spp = 1024;
    let (reference, _) = render_full(&mut path_scene, IntegratorKind::Path);
    let mask = off_light(&path_scene);
    assert!(mask.iter().filter(|m| !**m).count() >= 4, "the light covers no pixel: the mask checks nothing");
    let r = mean_off_light(&reference, &mask);
    // The box's materials are diffuse: `auto` leaves them by cosine sampling (no s2 call in
    // tracing or gathering), `bounds` by their importance functions; both agree with path.
    let mut scene = load_with(&cornell(), &[size[0], size[1], ("photon.photons", "120000"), ("render.spp", "16")]);
    let (image, stats) = render_full(&mut scene, IntegratorKind::Photon);
    let p = mean_off_light(&image, &mask);
    eprintln!("cornell, sampling auto: photon {p:?}, path {r:?}");
    for c in 0..3 {
        assert!((p[c] / r[c] - 1.0).abs() < 0.01, "auto, channel {c}: photon mean {} vs path {}", p[c], r[c]);
    }
    assert_eq!(stats.counts["photon_cosine_materials"], scene.materials.len() as u64);
    assert_eq!(stats.counts["photon_cosine_scatters"], stats.counts["photon_scatters"]);
    assert_eq!(stats.values.photon_s2_evals_per_scatter, Some(0.0));
    let mut scene = load_with(&cornell(), &[size[0], size[1], ("photon.photons", "120000"), ("render.spp", "16"), ("photon.sampling", "\"bounds\"")]);
    let (image, stats) = render_full(&mut scene, IntegratorKind::Photon);
    let p = mean_off_light(&image, &mask);
    eprintln!("cornell, sampling bounds: photon {p:?}, path {r:?}");
    for c in 0..3 {
        assert!((p[c] / r[c] - 1.0).abs() < 0.01, "bounds, channel {c}: photon mean {} vs path {}", p[c], r[c]);
    }
    assert_eq!(stats.counts["photon_cosine_scatters"], 0);
    // The one-pass phases ran, and no caustic map: the box has no sharp material.
    for phase in ["compile bounds", "photon sharpness", "photons global", "photon map global", "render photon"] {
        assert!(stats.ran(phase), "phase `{phase}` did not run: {:?}", stats.phases);
    }
    assert!(!stats.ran("photons caustic"));
    assert_eq!(stats.counts["caustic_map"], 0);
    assert_eq!(stats.counts["sharp_materials"], 0);
    assert_eq!(stats.counts["photons_shot"], 120000);
    // Each importance function: 24 cells and 16 splits of 4 (no leaf at the depth limit).
    assert_eq!(stats.values.photon_s2_evals_per_scatter, Some(24.0 + 4.0 * 16.0));
    // Z against the closed form: for a diffuse material ∫ max-channel s1 dω is its largest Kd
    // channel, and Z bounds that integral at every event, so every Z is at least the darkest
    // material's (green, 0.378) and the p99 at least the white's (0.886: white takes most
    // of the events). The bound of 88 s2 calls is not loose by more than 2x (measured
    // 2026-12-25: mean 0.985, p99 1.35).
    let albedo: Vec<f64> = scene.materials.iter().map(|m| m.params[m.shader.shader().param_index("Kd").expect("diffuse.sl has Kd")].iter().fold(0.0f32, |a, &b| a.max(b)) as f64).collect();
    let (darkest, brightest) = (albedo.iter().copied().fold(f64::INFINITY, f64::min), albedo.iter().copied().fold(0.0, f64::max));
    let (zm, z99) = (stats.values.photon_z_mean.unwrap(), stats.values.photon_z_p99.unwrap());
    eprintln!("Z mean {zm}, p99 {z99}; albedos {albedo:?}");
    assert!(zm >= darkest && zm <= z99, "Z mean {zm} (p99 {z99}) below the darkest material's ∫ s1 = {darkest}");
    assert!(z99 >= brightest && z99 <= 2.0 * brightest, "Z p99 {z99} outside [{brightest}, 2 x {brightest}] (the white material's ∫ s1 and twice it)");
}

/// A diffuse floor, and a GGX sphere and mirror of roughness `roughness`, under a small quad
/// light.
fn sharp_scene(dir: &Path, roughness: f32, photon: &str) -> PathBuf {
    let ggx = common::root().join("shaders/ggx.sl");
    let text = format!(
        r#"[render]
width = 16
height = 16
spp = 2
indirect = true
max_depth = 8
integrator = "photon"

[photon]
{photon}

[camera]
position = [0, 1.5, 3]
look_at = [0, 0.4, 0]
fov = 45

[materials.floor]
shader = "{}"
params = {{ Kd = [0.7, 0.7, 0.7] }}

[materials.metal]
shader = "{}"
params = {{ Kd = [0, 0, 0], F0 = [0.9, 0.9, 0.9], roughness = {roughness} }}
two_sided = true

[[shape]]
type = "quad"
corners = [[-2, 0, 2], [2, 0, 2], [2, 0, -2], [-2, 0, -2]]
material = "floor"

[[shape]]
type = "sphere"
center = [0, 0.5, 0]
radius = 0.5
material = "metal"

# A mirror beside the light, throwing its reflection onto the floor (a caustic).
[[shape]]
type = "quad"
corners = [[1, 0.5, -0.6], [1, 0.5, 0.6], [1, 2.2, 0.6], [1, 2.2, -0.6]]
material = "metal"

[[shape]]
type = "quad"
corners = [[-0.2, 2, -0.2], [0.2, 2, -0.2], [0.2, 2, 0.2], [-0.2, 2, 0.2]]
material = "floor"
emission = [20, 20, 20]
"#,
        common::diffuse_shader(),
        ggx.display()
    );
    let path = dir.join(format!("sharp-{roughness}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The caustic map is built only when a material is sharp (and caustic photons are asked
/// for): a near-mirror GGX sphere is sharp, a rough one is not, and the Cornell box has no
/// sharp material (checked above).
#[test]
fn caustic_map_only_where_the_scene_calls_for_it() {
    let dir = common::render_temp_dir("photon-caustic");
    let photons = "photons = 2000\ncaustic_photons = 4000\ngather_rays = 4";
    let mut sharp = load_with(&sharp_scene(&dir, 0.1, photons), &[]);
    let (_, stats) = render_full(&mut sharp, IntegratorKind::Photon);
    assert_eq!(stats.counts["sharp_materials"], 1);
    assert_eq!(stats.counts["caustic_map"], 1);
    assert!(stats.ran("photons caustic") && stats.ran("photon map caustic"));
    assert_eq!(stats.counts["caustic_photons_shot"], 4000);
    // Few are stored (most aimed photons reach the floor first, or leave the scene): the
    // test prints how many; 79 of 4000 on 2026-12-25.
    eprintln!("{} of 4000 caustic photons stored", stats.counts["caustic_photons_stored"]);
    assert!(stats.counts["caustic_photons_stored"] > 20, "{} caustic photons stored", stats.counts["caustic_photons_stored"]);
    let note = |s: &Stats, key: &str| s.notes.iter().find(|(k, _)| k == key).map(|(_, t)| t.clone()).unwrap_or_default();
    assert!(note(&stats, "sharp materials").starts_with("metal"), "{:?}", stats.notes);

    let mut rough = load_with(&sharp_scene(&dir, 0.7, photons), &[]);
    let (_, stats) = render_full(&mut rough, IntegratorKind::Photon);
    assert_eq!(stats.counts["sharp_materials"], 0);
    assert_eq!(stats.counts["caustic_map"], 0);
    assert!(!stats.ran("photons caustic"));
    assert!(note(&stats, "caustic map").contains("no sharp material"), "{:?}", stats.notes);

    let mut off = load_with(&sharp_scene(&dir, 0.1, photons), &[("photon.caustic_photons", "0")]);
    let (_, stats) = render_full(&mut off, IntegratorKind::Photon);
    assert_eq!(stats.counts["caustic_map"], 0);
    assert!(!stats.ran("photons caustic"));
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

/// The same seed gives the same bits with one thread or two, and a crop is the same bits as
/// that window of the full image: one pass (global and caustic maps, gathering) and
/// progressive passes.
#[test]
fn photon_is_deterministic_across_threads_and_crops() {
    let dir = common::render_temp_dir("photon-determinism");
    for passes in ["1", "3"] {
        let path = sharp_scene(&dir, 0.1, &format!("photons = 2000\ncaustic_photons = 2000\ngather_rays = 4\npasses = {passes}"));
        let mut scene = load_with(&path, &[]);
        let (one, _) = pool(1).install(|| render_full(&mut scene, IntegratorKind::Photon));
        let (two, _) = pool(2).install(|| render_full(&mut scene, IntegratorKind::Photon));
        assert!(one.rgb.iter().any(|c| c.max_element() > 0.0));
        assert!(one.rgb == two.rgb, "passes = {passes}: 1 and 2 threads differ");
        let window = Window { x0: 3, y0: 5, x1: 11, y1: 14 };
        let (crop, _) = pool(2).install(|| common::render_crop(&mut scene, IntegratorKind::Photon, window));
        for y in window.y0..window.y1 {
            for x in window.x0..window.x1 {
                let c = crop.rgb[((y - window.y0) * window.width() + (x - window.x0)) as usize];
                assert!(c == one.rgb[(y * 16 + x) as usize], "passes = {passes}: pixel ({x}, {y}) differs in the crop");
            }
        }
    }
}

/// Progressive photon mapping (SPPM) on the Cornell box agrees with the path tracer within
/// 3% off the light (the test prints the means; 2026-12-25, 16 passes: -0.5%, -0.4%, -0.4%).
#[test]
fn progressive_photon_mapping_agrees_with_path() {
    let size = [("render.width", "16"), ("render.height", "16")];
    let mut path_scene = load_with(&cornell(), &size);
    path_scene.render.spp = 1024;
    let (reference, _) = render_full(&mut path_scene, IntegratorKind::Path);
    let mask = off_light(&path_scene);
    let r = mean_off_light(&reference, &mask);
    let mut scene = load_with(&cornell(), &[size[0], size[1], ("photon.photons", "5000"), ("photon.k", "16"), ("photon.passes", "16"), ("render.spp", "4")]);
    let (image, stats) = render_full(&mut scene, IntegratorKind::Photon);
    assert_eq!(stats.counts["photon_passes"], 16);
    assert_eq!(stats.counts["photons_shot"], 5000 * 16);
    assert!(!stats.ran("photons global") && stats.ran("photons progressive"));
    let p = mean_off_light(&image, &mask);
    eprintln!("cornell progressive: photon {p:?}, path {r:?}");
    for c in 0..3 {
        assert!((p[c] / r[c] - 1.0).abs() < 0.03, "channel {c}: progressive mean {} vs path {}", p[c], r[c]);
    }
}

/// A `[photon]` key out of range, of the wrong type or unknown is an error naming the file,
/// the place and the key.
#[test]
fn photon_keys_are_validated() {
    let dir = common::render_temp_dir("photon-keys");
    let cases: [(&str, &[&str]); 7] = [
        ("k = 0", &["bad.toml:3:", "photon.k = 0", "between 1 and 4096"]),
        ("passes = 0", &["bad.toml:3:", "photon.passes = 0"]),
        ("photons = 0", &["bad.toml:3:", "photon.photons = 0"]),
        ("gather_rays = 100000", &["photon.gather_rays = 100000", "between 1 and 65536"]),
        ("photons = -5", &["bad.toml:4:", "photon.photons"]),
        ("caustics = true", &["bad.toml:4:", "unknown field `caustics`"]),
        ("sampling = \"cosine\"", &["bad.toml:4:", "unknown variant `cosine`"]),
    ];
    for (line, wanted) in cases {
        let text = format!("[render]\nwidth = 4\n[photon]\n{line}\n[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n[[shape]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n");
        let path = dir.join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let err = Scene::load(&path, &Overrides::default(), &mut Stats::default()).map(|_| ()).unwrap_err().to_string();
        for w in wanted {
            assert!(err.contains(w), "`{line}`: the error does not say `{w}`:\n{err}");
        }
    }
    // Through --set, and the eye-ray limit of progressive passes.
    let good = cornell();
    for (key, value, wanted) in [("photon.k", "0", "photon.k = 0"), ("photon.passes", "65536", "more than 2^24 eye rays")] {
        let over = Overrides { set: vec![(key.into(), value.into())], spp: Some(1024), ..Overrides::default() };
        let err = Scene::load(&good, &over, &mut Stats::default()).map(|_| ()).unwrap_err().to_string();
        assert!(err.contains(wanted), "--set {key}={value}: {err}");
    }
}
