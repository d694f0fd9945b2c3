//! The photon integrator (`--integrator photon`): a white furnace, agreement with the path
//! tracer on a small Cornell box and on one of a non-reciprocal shader (the adjoint BSDF),
//! the reciprocity probe, SPPM's convergence, determinism across threads and crops, the
//! `[photon]` keys' errors, the caustic map built only where a material is sharp, the
//! missing caustics of delta lights reported when there is none, and the caustic's energy
//! (area, point and sun lights) and the environment's photons against the path tracer.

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
    footprint_mask(scene, &|shape| shape.is_none_or(|s| scene.accel.shapes[s].emission.is_none()))
}

/// The pixels all of whose footprint's eye rays (an 8×8 grid) find a shape (its index, or
/// `None` for a miss) that `keep` accepts.
fn footprint_mask(scene: &Scene, keep: &dyn Fn(Option<usize>) -> bool) -> Vec<bool> {
    let (w, h) = (scene.render.width, scene.render.height);
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            (0..64).all(|k| {
                let film = glam::Vec2::new((x + ((k % 8) as f32 + 0.5) / 8.0) / w as f32, (y + ((k / 8) as f32 + 0.5) / 8.0) / h as f32);
                let (o, d) = scene.camera.ray(film, glam::Vec2::ZERO);
                keep(scene.accel.closest(o, d, f32::INFINITY).map(|hit| scene.accel.surface(o, d, hit).shape as usize))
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
    // Point builds at every event (the view-binned tables, which diffuse.sl allows, are
    // tests/importance_table.rs's).
    let mut scene = load_with(&cornell(), &[size[0], size[1], ("photon.photons", "120000"), ("render.spp", "16"), ("photon.sampling", "\"bounds\""), ("render.view_tables", "false")]);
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

/// The `[render]` and `[photon]` sections of the small photon scenes: `size`² pixels, `spp`,
/// indirect light to depth 8.
fn photon_head(size: u32, spp: u32, photon: &str) -> String {
    format!("[render]\nwidth = {size}\nheight = {size}\nspp = {spp}\nindirect = true\nmax_depth = 8\nintegrator = \"photon\"\n\n[photon]\n{photon}\n")
}

/// A diffuse floor, and a GGX sphere and mirror of roughness `roughness`, under a small quad
/// light.
fn sharp_scene(dir: &Path, roughness: f32, photon: &str) -> PathBuf {
    let ggx = common::root().join("shaders/ggx.sl");
    let text = format!(
        r#"{}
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
        photon_head(16, 2, photon),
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

/// The root mean square over `block`×`block` pixel blocks (those wholly in `mask`) of the
/// relative error of each block's mean luminance against the reference's.
fn block_error(image: &Film, reference: &Film, mask: &[bool], width: u32, block: u32) -> f64 {
    let lum = |c: glam::Vec3| (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z) as f64;
    let height = image.rgb.len() as u32 / width;
    let (mut sum, mut blocks) = (0.0, 0);
    for by in 0..height / block {
        for bx in 0..width / block {
            let pixels: Vec<usize> = (0..block * block).map(|k| ((by * block + k / block) * width + bx * block + k % block) as usize).collect();
            if !pixels.iter().all(|&i| mask[i]) {
                continue;
            }
            let (a, b): (f64, f64) = pixels.iter().fold((0.0, 0.0), |(a, b), &i| (a + lum(image.rgb[i]), b + lum(reference.rgb[i])));
            sum += (a / b - 1.0).powi(2);
            blocks += 1;
        }
    }
    assert!(blocks >= 8, "only {blocks} blocks compared");
    (sum / blocks as f64).sqrt()
}

/// Progressive photon mapping (SPPM) on the Cornell box agrees with the path tracer within
/// 3% off the light (2026-12-25, 16 passes: -0.5%, -0.4%, -0.4%), and converges: its error
/// over 2×2 blocks against the path reference (1024 spp) at 16 passes is below 0.6 of
/// the error at 2 passes (the test prints both).
#[test]
fn progressive_photon_mapping_agrees_with_path_and_converges() {
    let size = [("render.width", "16"), ("render.height", "16")];
    let mut path_scene = load_with(&cornell(), &size);
    path_scene.render.spp = 1024;
    let (reference, _) = render_full(&mut path_scene, IntegratorKind::Path);
    let mask = off_light(&path_scene);
    let r = mean_off_light(&reference, &mask);
    let progressive = |passes: &str| {
        let mut scene = load_with(&cornell(), &[size[0], size[1], ("photon.photons", "5000"), ("photon.k", "16"), ("photon.passes", passes), ("render.spp", "4")]);
        render_full(&mut scene, IntegratorKind::Photon)
    };
    let (image, stats) = progressive("16");
    assert_eq!(stats.counts["photon_passes"], 16);
    assert_eq!(stats.counts["photons_shot"], 5000 * 16);
    assert!(!stats.ran("photons global") && stats.ran("photons progressive"));
    let p = mean_off_light(&image, &mask);
    eprintln!("cornell progressive: photon {p:?}, path {r:?}");
    for c in 0..3 {
        assert!((p[c] / r[c] - 1.0).abs() < 0.03, "channel {c}: progressive mean {} vs path {}", p[c], r[c]);
    }
    let (early, _) = progressive("2");
    let (e2, e16) = (block_error(&early, &reference, &mask, 16, 2), block_error(&image, &reference, &mask, 16, 2));
    eprintln!("cornell progressive: block error {e2:.4} at 2 passes, {e16:.4} at 16");
    assert!(e16 < 0.6 * e2, "16 passes: error {e16} is not clearly below the error at 2 passes, {e2}");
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

/// A deliberately non-reciprocal shader: Lambert times `3 (N·V)²`, a viewer-dependent
/// brightness. Light leaving it along `wo` is `Kd / π · 3 cos²(wo)` per unit irradiance,
/// whatever the light's direction; the reversed convention (`I = d`) would scale each
/// photon by `3 cos²` of its *arrival* instead, so the floor under the light (photons
/// arriving near the normal) sends out about twice the light it should.
const VIEW_WEIGHTED: &str = "color view_weighted(color Kd = color(0.5))\n{\n    float v = max(dot(N, -I), 0);\n    return Kd * max(dot(N, L), 0) / PI * (3 * v * v);\n}\n";

/// The Cornell box's geometry and light with every surface [`VIEW_WEIGHTED`].
fn non_reciprocal_box(dir: &Path) -> PathBuf {
    let shader = dir.join("view_weighted.sl");
    std::fs::write(&shader, VIEW_WEIGHTED).unwrap();
    let text = std::fs::read_to_string(cornell()).unwrap();
    let text = text.replace("../shaders/diffuse.sl", &shader.display().to_string()).replace("analytic = \"diffuse\"\n", "");
    // Photon albedo 1.5 Kd: at most 0.75 with Kd <= 0.5 (the box's own Kd would not converge).
    let text = text.replace("Kd = [0.885809, 0.698859, 0.666422]", "Kd = [0.5, 0.45, 0.4]").replace("Kd = [0.105421, 0.37798, 0.076425]", "Kd = [0.1, 0.4, 0.1]").replace("Kd = [0.570068, 0.0430135, 0.0443706]", "Kd = [0.5, 0.05, 0.05]");
    let path = dir.join("view-weighted-box.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Photons scatter by the adjoint BSDF: on a box of a non-reciprocal shader the photon
/// mapper agrees with the path tracer off the light within a fixed 2% per channel, and the
/// stats name every material non-reciprocal (the test prints the means).
#[test]
fn photon_agrees_with_path_on_a_non_reciprocal_box() {
    let dir = common::render_temp_dir("photon-non-reciprocal");
    let path = non_reciprocal_box(&dir);
    let size = [("render.width", "24"), ("render.height", "24")];
    let mut path_scene = load_with(&path, &size);
    path_scene.render.spp = 1024;
    let (reference, _) = render_full(&mut path_scene, IntegratorKind::Path);
    let mask = off_light(&path_scene);
    let r = mean_off_light(&reference, &mask);
    let mut scene = load_with(&path, &[size[0], size[1], ("photon.photons", "100000"), ("render.spp", "16")]);
    let (image, stats) = render_full(&mut scene, IntegratorKind::Photon);
    let p = mean_off_light(&image, &mask);
    eprintln!("non-reciprocal box: photon {p:?}, path {r:?}");
    assert_eq!(stats.counts["non_reciprocal_materials"], 3);
    for c in 0..3 {
        assert!((p[c] / r[c] - 1.0).abs() < 0.02, "channel {c}: photon mean {} vs path {}", p[c], r[c]);
    }
}

/// The reciprocity probe on the library shaders: the models tests/brdf_reference.rs proves
/// reciprocal are found reciprocal, and hair, über with its rim and glossy_normalmap with
/// its bumps are not.
#[test]
fn the_reciprocity_probe_tells_the_library_shaders_apart() {
    use shadecut::render::integrator::photon::adjoint::is_reciprocal;
    let material = |name: &str, values: &[(&str, f32)]| {
        let shader = shadecut::compile::compile_file(&common::root().join(format!("shaders/{name}.sl"))).unwrap_or_else(|e| panic!("{e}"));
        let mut params = shader.default_params();
        for (p, v) in values {
            params[shader.param_index(p).unwrap_or_else(|| panic!("{name}.sl has no {p}"))] = [*v; 3];
        }
        let jit = std::sync::Arc::new(shadecut::jit::JitShader::new(shader).unwrap_or_else(|e| panic!("{e}")));
        shadecut::render::material::Material { name: format!("{name} {values:?}"), shader: jit, params, two_sided: false, analytic: None }
    };
    let reciprocal = [
        material("diffuse", &[]),
        material("checker", &[]),
        material("wood", &[]),
        material("marble", &[("coat", 0.3)]),
        material("phong", &[("exponent", 300.0)]),
        material("phong", &[("exponent", 10000.0)]),
        material("blinn_phong", &[("exponent", 300.0)]),
        material("ward", &[]),
        material("textured_ward", &[]),
        material("ggx", &[("roughness", 0.2)]),
        material("ggx", &[("roughness", 0.02)]),
        material("uber", &[("use_clearcoat", 1.0), ("use_sheen", 1.0)]),
        material("glossy_normalmap", &[("bump_strength", 0.0)]),
    ];
    for m in &reciprocal {
        assert!(is_reciprocal(m), "{} found non-reciprocal", m.name);
    }
    for m in [material("hair", &[]), material("uber", &[("use_rim", 1.0), ("rim_width", 1.0)]), material("glossy_normalmap", &[])] {
        assert!(!is_reciprocal(&m), "{} found reciprocal", m.name);
    }
}

/// The light of the caustic test, by kind: each sends its light onto the mirror, none of it
/// straight onto the screen.
#[derive(Clone, Copy, Debug)]
enum CausticLight {
    Area,
    Point,
    Sun,
    /// A lat-long map ([`write_sky_cap`]) bright only within 22.5° of the zenith, on the
    /// side behind the screen: a soft sun overhead, importance-sampled as an environment.
    /// The floor is grey under it.
    Environment,
}

/// Writes a 64 x 32 lat-long environment EXR of radiance `value` within 22.5° of the zenith
/// (the top four rows) on the +z side (`d.z > 0`: the outer half of the columns, u < 1/4
/// or u > 3/4), and 0 elsewhere.
fn write_sky_cap(path: &Path, value: f32) {
    use shadecut::render::film::exr;
    let (w, h) = (64u32, 32u32);
    let mut film = Film::new(w, h, Window::full(w, h), &[]);
    film.rgb = (0..w * h).map(|i| glam::Vec3::splat(if i / w < 4 && !(w / 4..3 * w / 4).contains(&(i % w)) { value } else { 0.0 })).collect();
    exr::write(path, &film).unwrap_or_else(|e| panic!("{e}"));
}

/// A screen (diffuse, facing -z) that no light reaches directly, lit by a GGX mirror of
/// `roughness` tilted 45° under the light, which throws the light horizontally onto it: the
/// screen's light is the caustic (light → sharp → screen) and little else, as the floor is
/// black. A black baffle keeps a point or area light above the mirror off the screen; the
/// sun shines straight down, grazing the screen. The environment's cap lies behind the
/// screen (none of it reaches the screen's front), and there the floor is grey: the screen
/// has the caustic and the floor's light (light → floor → screen), about half each.
fn caustic_screen(dir: &Path, light: CausticLight, roughness: f32, photon: &str) -> PathBuf {
    let ggx = common::root().join("shaders/ggx.sl");
    let light_text = match light {
        CausticLight::Area => "[[shape]]\ntype = \"quad\"\ncorners = [[-0.15, 3, -0.15], [0.15, 3, -0.15], [0.15, 3, 0.15], [-0.15, 3, 0.15]]\nmaterial = \"black\"\nemission = [60, 60, 60]\n",
        CausticLight::Point => "[[light]]\ntype = \"point\"\nposition = [0, 3, 0]\nintensity = [4, 4, 4]\n",
        CausticLight::Sun => "[[light]]\ntype = \"sun\"\ndirection = [0, 1, 0]\nirradiance = [2, 2, 2]\n",
        CausticLight::Environment => {
            write_sky_cap(&dir.join("sky-cap.exr"), 4.0);
            "[[light]]\ntype = \"environment\"\nfile = \"sky-cap.exr\"\n"
        }
    };
    let text = format!(
        r#"{head}
# Between the mirror and the screen, looking at the screen.
[camera]
position = [0, 0.5, 0.5]
look_at = [0, 0.5, 2]
fov = 60

[materials.white]
shader = "{diffuse}"
params = {{ Kd = [0.8, 0.8, 0.8] }}

[materials.black]
shader = "{diffuse}"
params = {{ Kd = [0, 0, 0] }}
two_sided = true

[materials.grey]
shader = "{diffuse}"
params = {{ Kd = [0.5, 0.5, 0.5] }}

[materials.mirror]
shader = "{ggx}"
params = {{ Kd = [0, 0, 0], F0 = [0.9, 0.9, 0.9], roughness = {roughness} }}
two_sided = true

[[shape]]
name = "screen"
type = "quad"
corners = [[2, 0, 2], [-2, 0, 2], [-2, 2, 2], [2, 2, 2]]
material = "white"

[[shape]]
name = "floor"
type = "quad"
corners = [[-3, 0, 3], [3, 0, 3], [3, 0, -3], [-3, 0, -3]]
material = "{floor}"

[[shape]]
name = "baffle"
type = "quad"
corners = [[-2, 1.2, 1], [2, 1.2, 1], [2, 4, 1], [-2, 4, 1]]
material = "black"

[[shape]]
name = "mirror"
type = "quad"
corners = [[-0.4, 0.12, 0.28], [0.4, 0.12, 0.28], [0.4, 0.68, -0.28], [-0.4, 0.68, -0.28]]
material = "mirror"

{light_text}"#,
        head = photon_head(24, 4, photon),
        floor = if matches!(light, CausticLight::Environment) { "grey" } else { "black" },
        diffuse = common::diffuse_shader(),
        ggx = ggx.display()
    );
    let path = dir.join(format!("caustic-{light:?}-{roughness}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The pixels whose footprint sees nothing but the shape named `name`.
fn only_shape(scene: &Scene, name: &str) -> Vec<bool> {
    let index = scene.accel.shapes.iter().position(|s| s.name == name).unwrap_or_else(|| panic!("no shape {name}"));
    footprint_mask(scene, &|shape| shape == Some(index))
}

/// Without a caustic map (`caustic_photons = 0`) the caustics of point and sun lights are
/// missing, as no ray reaches a delta light: the stats count those lights and say so (the
/// command line warns from the count), and the screen lit only through the mirror is dark.
/// An area light's caustic is counted by gather rays, and nothing is reported.
#[test]
fn missing_delta_light_caustics_are_reported() {
    let dir = common::render_temp_dir("photon-caustic-missing");
    let note = |s: &Stats| s.notes.iter().find(|(k, _)| k == "caustic map").map(|(_, t)| t.clone()).unwrap_or_default();
    for light in [CausticLight::Point, CausticLight::Sun] {
        let mut scene = load_with(&caustic_screen(&dir, light, 0.1, "photons = 20000\ncaustic_photons = 0\ngather_rays = 16"), &[]);
        let mask = only_shape(&scene, "screen");
        let (image, stats) = render_full(&mut scene, IntegratorKind::Photon);
        assert_eq!(stats.counts["caustic_map"], 0);
        assert_eq!(stats.counts["caustics_lost_delta_lights"], 1, "{light:?}");
        assert!(note(&stats).contains("point and sun lights are missing"), "{light:?}: {:?}", stats.notes);
        let screen = mean_off_light(&image, &mask);
        assert!(screen[0] < 1e-3, "{light:?}: the screen is lit ({screen:?}) without a caustic map");
    }
    let mut scene = load_with(&caustic_screen(&dir, CausticLight::Area, 0.1, "photons = 20000\ncaustic_photons = 0\ngather_rays = 16"), &[]);
    let (_, stats) = render_full(&mut scene, IntegratorKind::Photon);
    assert_eq!(stats.counts["caustics_lost_delta_lights"], 0);
    assert!(!note(&stats).contains("missing"), "{:?}", stats.notes);
}

/// The mirror's roughness in the energy tests below: GGX 0.25 (α = 0.0625) is still sharp
/// (importance peak 39/sr, above [`shadecut::render::integrator::photon::SHARP_PEAK`]), so
/// the caustic map is built, yet blunt enough for the path tracer to find the caustic at a
/// test's cost. At 0.1 (α = 0.01) eight path renders of 1M paths (16², 4096 spp) spread by
/// 7-13% in the screen's mean (area, point, sun): a reference good to 1% would need about
/// 100M paths, a minute per light.
const ENERGY_ROUGHNESS: f32 = 0.25;

/// The largest relative difference between the photon mapper's and the path tracer's mean
/// over the screen in the energy tests. Measured on 2026-12-25 with photon and path seeds
/// 1-8 at the tests' settings (by an exploration not kept): the standard deviation of one
/// photon render's mean is 2.5% (area), 1.6% (point), 2.7% (sun) and 1.8% (environment),
/// that of one path render's 0.9%, 1.0%, 0.8% and 0.6%. The photon noise is the maps' (the
/// caustic renders with 4 and 16 eye samples a pixel agree to 1%). The difference of one
/// render each thus has a standard deviation of at most 2.8% (sun), and 10% is 3.5 of it.
/// The photon mapper's bias is small beside that: the eight renders' means were +1.3%,
/// +0.7%, +0.9% and +0.7% off the path tracer's (standard errors 0.9%, 0.7%, 1.0% and
/// 0.7%). It is density estimation's, and shrinks as the map grows: the environment's
/// floor light alone (the mirror made black) was +4.2% at 20000 global photons, +1.9% at
/// 80000 and +0.7% at 320000, so the test shoots 80000. Doubling the caustic map's power
/// moves a caustic test's mean by about 90%, and doubling either of the environment's photon
/// kinds the environment test's by 42-47%.
const ENERGY_TOLERANCE: f64 = 0.10;

/// The screen's mean (first channel: the scene is grey) with the photon mapper and with the
/// path tracer (16², `spp`), each at the scene's seed, with the photon render's
/// stats; asserts no NaN sample and that both means agree within [`ENERGY_TOLERANCE`].
fn screen_means(path: &Path, spp: u32, what: &str) -> (f64, f64, Stats) {
    let size = [("render.width", "16"), ("render.height", "16")];
    let mut path_scene = load_with(path, &[size[0], size[1], ("render.spp", &spp.to_string())]);
    let mask = only_shape(&path_scene, "screen");
    assert!(mask.iter().filter(|m| **m).count() >= 128, "{what}: the screen covers too few pixels");
    let t = std::time::Instant::now();
    let (reference, path_stats) = render_full(&mut path_scene, IntegratorKind::Path);
    let path_time = t.elapsed();
    let mut scene = load_with(path, &size);
    let t = std::time::Instant::now();
    let (image, stats) = render_full(&mut scene, IntegratorKind::Photon);
    let photon_time = t.elapsed();
    assert_eq!(path_stats.counts["nan_samples"], 0, "{what}");
    assert_eq!(stats.counts["nan_samples"], 0, "{what}");
    assert_eq!(stats.counts["nan_photons"], 0, "{what}");
    let (p, r) = (mean_off_light(&image, &mask)[0], mean_off_light(&reference, &mask)[0]);
    eprintln!("{what}: screen mean photon {p:.5} ({:.1} s), path {r:.5} ({:.1} s): {:+.2}%; photons stored {} of {}, caustic photons {} of {}", photon_time.as_secs_f64(), path_time.as_secs_f64(), 100.0 * (p / r - 1.0), stats.counts["photons_stored"], stats.counts["photons_shot"], stats.counts["caustic_photons_stored"], stats.counts["caustic_photons_shot"]);
    assert!(r > 0.01, "{what}: the path tracer's screen is dark ({r})");
    assert!((p / r - 1.0).abs() < ENERGY_TOLERANCE, "{what}: the photon mapper's screen mean {p} is not the path tracer's {r} within {ENERGY_TOLERANCE}");
    (p, r, stats)
}

/// The caustic's energy: on the screen lit only through the mirror ([`caustic_screen`], GGX
/// [`ENERGY_ROUGHNESS`]), the photon mapper with a caustic map (25000 caustic photons) and
/// the path tracer (2M paths) agree in the mean over the screen within
/// [`ENERGY_TOLERANCE`], with an area, a point and a sun light (the test prints the means
/// and times). The screen in view is the caustic region: it holds the caustic whole but for
/// its glossy tails beyond the floor line and the edges of the view. The path tracer
/// reaches the delta lights' caustics by next-event estimation at the glossy mirror.
#[test]
fn caustic_energy_agrees_with_path() {
    let dir = common::render_temp_dir("photon-caustic-energy");
    pool(2).install(|| {
        for light in [CausticLight::Area, CausticLight::Point, CausticLight::Sun] {
            let path = caustic_screen(&dir, light, ENERGY_ROUGHNESS, "photons = 20000\ncaustic_photons = 25000\ngather_rays = 16");
            let (_, _, stats) = screen_means(&path, 8192, &format!("caustic, {light:?} light"));
            assert_eq!(stats.counts["caustic_map"], 1, "{light:?}");
            assert_eq!(stats.counts["caustic_photons_shot"], 25000, "{light:?}");
            assert!(stats.counts["caustic_photons_stored"] > 2500, "{light:?}: {} caustic photons stored", stats.counts["caustic_photons_stored"]);
        }
    });
}

/// The environment's photons: on the caustic screen under a lat-long sky bright only in a
/// cap overhead, behind the screen ([`CausticLight::Environment`]: the screen's light is
/// the caustic and the grey floor's, about half each, and none straight from the sky), the
/// environment is the only light, photons were emitted from it into both maps (the global
/// map's 80000, drawn by the map's luminance through a disk of the scene's radius, light
/// the floor; the caustic map's 10000, aimed at the mirror through a disk of its bounding
/// sphere, the screen), and the photon mapper's mean over the screen is the path tracer's
/// (1M paths) within [`ENERGY_TOLERANCE`] (the test prints them). The furnace has a
/// constant environment; this one's importance sampling has a density of 0 on most of
/// the sphere.
#[test]
fn environment_photons_agree_with_path() {
    use shadecut::render::light::Light;
    let dir = common::render_temp_dir("photon-environment");
    let path = caustic_screen(&dir, CausticLight::Environment, ENERGY_ROUGHNESS, "photons = 80000\ncaustic_photons = 10000\ngather_rays = 16");
    let scene = load_with(&path, &[]);
    assert!(matches!(scene.lights.lights.as_slice(), [Light::Environment(_)]), "the environment is not the only light: {:?}", scene.lights.lights.len());
    let (_, _, stats) = pool(2).install(|| screen_means(&path, 4096, "environment"));
    assert_eq!(stats.counts["photons_shot"], 80000);
    assert_eq!(stats.counts["caustic_photons_shot"], 10000);
    assert_eq!(stats.counts["caustic_map"], 1);
    // 2026-12-25: 41176 global and 1864 caustic photons stored.
    assert!(stats.counts["photons_stored"] > 8000, "{} global photons stored", stats.counts["photons_stored"]);
    assert!(stats.counts["caustic_photons_stored"] > 1000, "{} caustic photons stored", stats.counts["caustic_photons_stored"]);
}
