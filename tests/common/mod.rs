//! Shared by the test harnesses: golden files with `BLESS=1`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use shadecut::compile::{Shader, compile_file};
use shadecut::ir::Ty;
use shadecut::testkit::soundness::Rng;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `*.sl` in `dir`, sorted.
pub fn shader_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "sl"))
        .collect();
    files.sort();
    files
}

/// Compares `actual` with the committed `expected` file, or rewrites it when `BLESS=1`.
/// Returns a description of the mismatch, so a harness can report every file at once.
pub fn golden(expected: &Path, actual: &str) -> Result<(), String> {
    if std::env::var("BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(expected, actual).map_err(|e| format!("cannot write {}: {e}", expected.display()))?;
        return Ok(());
    }
    let want = std::fs::read_to_string(expected).map_err(|e| format!("{}: missing expected file ({e}); run with BLESS=1", expected.display()))?;
    if want == actual { Ok(()) } else { Err(format!("{} differs:\n--- expected\n{want}\n--- actual\n{actual}", expected.display())) }
}

pub fn check_all(results: Vec<Result<(), String>>) {
    let failures: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    assert!(failures.is_empty(), "{} golden mismatch(es):\n{}", failures.len(), failures.join("\n"));
}

/// Every shader of the library, compiled.
pub fn library() -> Vec<Shader> {
    let files = shader_files(&root().join("shaders"));
    assert!(files.len() >= 12, "the shader library is missing files");
    files.iter().map(|p| compile_file(p).unwrap_or_else(|e| panic!("{e}"))).collect()
}

/// Default parameters for even `k`, random ones (each component scaled by [0, 2)) for odd `k`:
/// a material instance can bind any values.
pub fn random_params(shader: &Shader, rng: &mut Rng, k: usize) -> Vec<[f32; 3]> {
    let mut params = shader.default_params();
    if k % 2 == 1 {
        for (p, info) in params.iter_mut().zip(&shader.program.params) {
            *p = match info.ty {
                Ty::Float => [p[0] * rng.range(0.0, 2.0); 3],
                _ => p.map(|c| c * rng.range(0.0, 2.0)),
            };
        }
    }
    params
}

/// Parameter values that stress the bounds: per value (per component of a colour) the
/// default, a random scaling of it, or one of `EXTREME_PARAMS` (zeros, subnormal, tiny, huge,
/// negative, a Phong exponent of 2000 and a roughness of 1e-3); the `use_*` switches of uber
/// are then on or off at random, as the scene may bind them.
pub fn extreme_params(shader: &Shader, rng: &mut Rng) -> Vec<[f32; 3]> {
    const EXTREME_PARAMS: [f32; 16] = [0.0, -0.0, 1e-40, 1e-6, 1e-3, 0.01, 0.5, 0.999, 1.0, 1.5, 2000.0, 1e6, 1e30, -1e-3, -0.5, -2.0];
    let mut params = shader.default_params();
    for (p, info) in params.iter_mut().zip(&shader.program.params) {
        let mut one = |d: f32| match rng.next_u64() % 4 {
            0 => d,
            1 => d * rng.range(0.0, 2.0),
            _ => EXTREME_PARAMS[(rng.next_u64() % EXTREME_PARAMS.len() as u64) as usize],
        };
        *p = match info.ty {
            Ty::Float => [one(p[0]); 3],
            _ => [one(p[0]), one(p[1]), one(p[2])],
        };
    }
    params
}

/// A fresh, empty directory under the system temp dir for one renderer test.
pub fn render_temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shadecut-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir
}

/// Runs the shadecut binary in `dir`: exit code (-1 when killed), stdout, stderr.
pub fn run_shadecut_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shadecut")).args(args).current_dir(dir).output().expect("the shadecut binary runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Writes a `width x height` lat-long environment EXR of constant radiance `value`.
pub fn write_constant_env(path: &Path, width: u32, height: u32, value: f32) {
    use shadecut::render::film::{Film, Window, exr};
    let mut film = Film::new(width, height, Window::full(width, height), &[]);
    film.rgb = vec![glam::Vec3::splat(value); (width * height) as usize];
    exr::write(path, &film).unwrap_or_else(|e| panic!("{e}"));
}

/// The camera and objects of the interreflecting white furnaces (tests/render_furnace.rs and
/// tests/photon.rs): a floor, a sphere and a rotated box standing on it, all of material
/// `white`.
pub const FURNACE_OBJECTS: &str = r#"
[camera]
position = [0, 2.2, 4]
look_at = [0, 0.3, 0]
fov = 45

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
rotate = { axis = [0, 1, 0], angle = 30 }
scale = [0.35, 0.45, 0.35]
material = "white"
"#;

/// The library's diffuse shader, as an absolute path for scenes written to a temp dir.
pub fn diffuse_shader() -> String {
    root().join("shaders/diffuse.sl").display().to_string()
}

/// The scene body the per-shader renderer tests share: a sphere and a floor of material `m`
/// (the given shader, default parameters) under an emissive quad of the same material, and
/// a sun. The caller puts its [render], [vpl] and [camera] sections before it.
pub fn sphere_floor_and_light(shader: &Path) -> String {
    format!(
        r#"
[materials.m]
shader = "{}"

[[shape]]
type = "sphere"
center = [0, 0.5, 0]
radius = 0.5
material = "m"

[[shape]]
type = "quad"
corners = [[-2, 0, 2], [2, 0, 2], [2, 0, -2], [-2, 0, -2]]
material = "m"

[[shape]]
type = "quad"
corners = [[-0.4, 2, -0.4], [0.4, 2, -0.4], [0.4, 2, 0.4], [-0.4, 2, 0.4]]
material = "m"
emission = [8, 8, 8]

[[light]]
type = "sun"
direction = [0.3, 0.8, 0.5]
irradiance = [1, 1, 1]
"#,
        shader.display()
    )
}

/// Renders `window` of `scene` with `kind` (default job options, no AOVs), in-process.
pub fn render_crop(scene: &mut shadecut::render::scene::Scene, kind: shadecut::render::scene::IntegratorKind, window: shadecut::render::film::Window) -> (shadecut::render::film::Film, shadecut::render::stats::Stats) {
    scene.render.integrator = kind;
    let mut stats = shadecut::render::stats::Stats::default();
    let film = shadecut::render::job::render(scene, window, &[], &shadecut::render::job::JobOptions::default(), &|_, _| {}, &mut stats).unwrap_or_else(|e| panic!("{e}"));
    (film, stats)
}

/// The error of `image` against `reference`, after checking that the comparison counted what
/// it should: every pixel whose reference luminance is above `floor` (no more, no fewer), and
/// at least `min_share` of the image's pixels.
pub fn compare_counted(image: &shadecut::render::film::Film, reference: &shadecut::render::film::Film, threshold: f64, floor: f32, min_share: f64) -> shadecut::render::film::metrics::ImageError {
    let e = shadecut::render::film::metrics::compare(&image.rgb, &reference.rgb, threshold, floor);
    let above_floor = reference.rgb.iter().filter(|c| shadecut::render::sampling::luminance(**c) > floor).count();
    assert_eq!(e.pixels_counted, above_floor, "compared {} pixels, but the reference has {above_floor} above the floor {floor}", e.pixels_counted);
    let share = above_floor as f64 / reference.rgb.len().max(1) as f64;
    assert!(above_floor > 0 && share >= min_share, "only {above_floor} of {} pixels are above the floor {floor}", reference.rgb.len());
    e
}

/// Waits for `child` at most `seconds`, then kills it and fails naming `what`; its output.
pub fn wait_within(mut child: std::process::Child, seconds: u64, what: &str) -> std::process::Output {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    while child.try_wait().expect("waitable").is_none() {
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what} did not finish within {seconds} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().expect("finished")
}
