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

fn mean(film: &Film) -> [f64; 3] {
    let n = film.rgb.len() as f64;
    let s = film.rgb.iter().fold([0.0f64; 3], |a, c| [a[0] + c.x as f64, a[1] + c.y as f64, a[2] + c.z as f64]);
    s.map(|v| v / n)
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

[camera]
position = [0, 2.2, 4]
look_at = [0, 0.3, 0]
fov = 45

[materials.white]
shader = "{}"
params = {{ Kd = [1, 1, 1] }}
two_sided = true

[[light]]
type = "environment"
file = "env.exr"

[[shape]]
type = "quad"
corners = [[-3, 0, 3], [3, 0, 3], [3, 0, -3], [-3, 0, -3]]
material = "white"

[[shape]]
type = "sphere"
center = [-0.4, 0.5, 0]
radius = 0.5
material = "white"

[[shape]]
type = "box"
translate = [0.6, 0.45, -0.2]
rotate = {{ axis = [0, 1, 0], angle = 30 }}
scale = [0.35, 0.45, 0.35]
material = "white"
"#,
        common::diffuse_shader()
    );
    let path = dir.join("furnace.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn photon_white_furnace() {
    let dir = common::render_temp_dir("photon-furnace");
    let path = furnace(&dir, "photons = 100000\nk = 64\ngather_rays = 64");
    let mut scene = load_with(&path, &[]);
    let (film, stats) = render_full(&mut scene, IntegratorKind::Photon);
    let m = mean(&film);
    let objects: Vec<f64> = film.rgb.iter().filter(|c| c.x != 1.0).map(|c| c.x as f64).collect();
    let obj_mean = objects.iter().sum::<f64>() / objects.len() as f64;
    eprintln!("photon furnace: image mean {m:?}, {} object pixels with mean {obj_mean:.4}, stats {:?}", objects.len(), stats.values);
    assert!(objects.len() > 300, "the objects cover {} pixels", objects.len());
    assert_eq!(stats.counts["nan_samples"], 0);
    assert!((obj_mean - 1.0).abs() < 0.03, "object pixels average {obj_mean}, not 1");
}
