//! What `shadecut render` says, on small scenes: `-q` leaves nothing on stdout and no
//! warning on stderr when there is nothing to warn of, for every integrator; the photon
//! summary says in words what it did not measure (no `NaN`, no `-0.000`); photons and
//! progressive fluxes that are not finite are counted and warned of; options that do
//! nothing are warned of; a brute-force render of very many shadow rays is warned of; and
//! photon tracing reports progress like the render.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use shadecut::render::film::Window;
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::Stats;

/// A 16x16 scene (one tile) of `shader`: a sphere and a floor under an emissive quad and a
/// sun, with few VPLs and photons.
fn scene(dir: &Path, shader: &Path, integrator: &str) -> PathBuf {
    let text = format!(
        "[render]\nwidth = 16\nheight = 16\nspp = 1\nintegrator = \"{integrator}\"\nindirect = true\nmax_depth = 4\n\n[vpl]\ndirect = 32\nindirect = 16\n\n[photon]\nphotons = 2000\ngather_rays = 4\nk = 16\n\n[camera]\nposition = [0, 1, 4]\nlook_at = [0, 0.5, 0]\nfov = 45\n{}",
        common::sphere_floor_and_light(shader)
    );
    let path = dir.join(format!("{integrator}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn diffuse() -> PathBuf {
    PathBuf::from(common::diffuse_shader())
}

fn run(dir: &Path, args: &[&str]) -> (String, String) {
    let (code, out, err) = common::run_shadecut_in(dir, args);
    assert_eq!(code, 0, "{args:?}:\n{out}\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    (out, err)
}

/// `-q` prints nothing: no progress, no `photon:`, `lightcuts:`, `mdlc:` or `check-bounds:`
/// summary, no `wrote ... .cutsize.png` (these used to print under -q).
#[test]
fn quiet_prints_nothing_on_a_render_with_nothing_to_warn_of() {
    let dir = common::render_temp_dir("output-quiet");
    for integrator in ["path", "brute", "lightcuts", "mdlc", "photon"] {
        let scene = scene(&dir, &diffuse(), integrator);
        let mut args = vec!["render", scene.to_str().unwrap(), "-o", "o.exr", "-q"];
        if matches!(integrator, "lightcuts" | "mdlc") {
            args.push("--check-bounds");
        }
        let (out, err) = run(&dir, &args);
        assert_eq!(out, "", "{integrator}: -q printed on stdout");
        assert_eq!(err, "", "{integrator}: -q printed on stderr");
        // Without -q the same render says what it did.
        let (out, _) = run(&dir, &args[..args.len() - if matches!(integrator, "lightcuts" | "mdlc") { 2 } else { 1 }]);
        assert!(out.contains("wrote o.exr"), "{integrator}: {out}");
    }
}

/// The photon summary on a diffuse scene, where every scattering event is by cosine sampling
/// (no importance function, so no `Z`), and with direct light only (no map at all): it used to
/// print `Z mean NaN p99 NaN` and `map build -0.000 s`.
#[test]
fn photon_summary_says_what_was_not_measured() {
    let dir = common::render_temp_dir("output-photon-summary");
    let scene = scene(&dir, &diffuse(), "photon");
    let scene = scene.to_str().unwrap();
    let (out, _) = run(&dir, &["render", scene, "-o", "o.exr"]);
    assert!(out.contains("photon: ") && out.contains("no importance functions built"), "{out}");
    assert!(out.contains("map build "), "a map was built: {out}");
    let (direct, _) = run(&dir, &["render", scene, "-o", "o.exr", "--set", "render.indirect=false"]);
    assert!(direct.contains("no photon map built") && direct.contains("no importance functions built"), "{direct}");
    for text in [&out, &direct] {
        assert!(!text.contains("NaN") && !text.contains("-0.000"), "{text}");
    }
    // With the importance function (photon.sampling = "bounds") Z is measured.
    let (bounds, _) = run(&dir, &["render", scene, "-o", "o.exr", "--set", "photon.sampling=bounds"]);
    assert!(bounds.contains("Z mean ") && bounds.contains(" p99 ") && !bounds.contains("NaN"), "{bounds}");
}

/// A finite but huge BRDF: photon powers overflow to infinity after a few bounces, and
/// radiance estimates from the photons that are still finite overflow too.
const HUGE_SHADER: &str = "color huge(color Kd = color(1e30))\n{\n    return Kd * max(dot(N, L), 0);\n}\n";

/// Photons whose power stops being finite are dropped and counted (`nan_photons`), and
/// progressive fluxes that are not finite are counted with the pixel's not-finite samples
/// (`nan_samples`, and the `nan` AOV); stderr says so. Both used to be dropped silently.
#[test]
fn photons_and_fluxes_that_are_not_finite_are_counted_and_warned_of() {
    let dir = common::render_temp_dir("output-nan-photons");
    std::fs::write(dir.join("huge.sl"), HUGE_SHADER).unwrap();
    let scene = scene(&dir, Path::new("huge.sl"), "photon");
    let scene = scene.to_str().unwrap();
    for passes in ["1", "2"] {
        let (_, err) = run(&dir, &["render", scene, "-o", "o.exr", "-q", "--stats", "s.json", "--aov", "nan", "--set", &format!("photon.passes={passes}"), "--set", "photon.sampling=bounds"]);
        let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
        let dropped = stats["counts"]["nan_photons"].as_u64().unwrap_or_else(|| panic!("passes {passes}: no counts.nan_photons: {stats}"));
        assert!(dropped > 0, "passes {passes}: no photon dropped");
        assert!(err.contains(&format!("warning: {dropped} photons had a power that was not finite")), "passes {passes}:\n{err}");
        if passes == "2" {
            let nan = stats["counts"]["nan_samples"].as_u64().unwrap();
            let img = shadecut::render::film::exr::read(&dir.join("o.exr")).unwrap_or_else(|e| panic!("{e}"));
            let in_aov: f32 = img.channel("nan").expect("the nan AOV").iter().sum();
            assert!(in_aov > 0.0, "no not-finite flux counted in the nan AOV");
            assert!(in_aov as u64 <= nan, "the AOV counts {in_aov}, the stats {nan}");
            assert!(img.channel("R").unwrap().iter().all(|v| v.is_finite()));
        }
    }
}

/// Options the render would ignore say so on stderr, -q or not (as every warning).
#[test]
fn options_that_do_nothing_are_warned_of() {
    let dir = common::render_temp_dir("output-no-op-options");
    let lightcuts = scene(&dir, &diffuse(), "lightcuts");
    let photon = scene(&dir, &diffuse(), "photon");
    let path = scene(&dir, &diffuse(), "path");
    let (_, err) = run(&dir, &["render", lightcuts.to_str().unwrap(), "-o", "o.exr", "-q", "--bsdf-sampling", "bounds"]);
    assert!(err.contains("warning: --bsdf-sampling bounds does nothing with the lightcuts integrator"), "{err}");
    let (_, err) = run(&dir, &["render", photon.to_str().unwrap(), "-o", "o.exr", "-q", "--bsdf-sampling", "bounds"]);
    assert!(err.contains("warning: --bsdf-sampling bounds does nothing with the photon integrator") && err.contains("photon.sampling"), "{err}");
    let (_, err) = run(&dir, &["render", path.to_str().unwrap(), "-o", "o.exr", "-q", "--aov", "cutsize"]);
    assert!(err.contains("warning: --aov cutsize: the path integrator makes no cuts"), "{err}");
    // Every material of this scene is diffuse: `bounds` keeps cosine sampling on all of them.
    let (_, err) = run(&dir, &["render", path.to_str().unwrap(), "-o", "o.exr", "-q", "--bsdf-sampling", "bounds"]);
    assert!(err.contains("warning: bsdf sampling `bounds`: every material falls back to cosine sampling"), "{err}");
    // A sharp lobe (scenes/glossy.toml's phong-sharp) does get the importance function:
    // nothing to warn of.
    let phong = scene(&dir, &common::root().join("shaders/phong.sl"), "path");
    let sharp = ["--set", "materials.m.params.Kd=[0.05, 0.02, 0.02]", "--set", "materials.m.params.Ks=0.9", "--set", "materials.m.params.exponent=800"];
    let (_, err) = run(&dir, &[&["render", phong.to_str().unwrap(), "-o", "o.exr", "-q", "--bsdf-sampling", "bounds"][..], &sharp].concat());
    assert_eq!(err, "", "phong with bounds sampling");
}

/// A brute-force render is warned of by its shadow rays (camera rays times VPLs), as a render
/// is by its camera rays: one pixel against four billion indirect light paths' VPLs. The
/// memory budget then refuses the VPLs, so nothing is traced.
#[test]
fn brute_force_is_warned_of_by_its_shadow_rays() {
    let dir = common::render_temp_dir("output-shadow-rays");
    let scene = scene(&dir, &diffuse(), "brute");
    let scene = scene.to_str().unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", scene, "-o", "o.exr", "-q", "--crop", "0,0,1,1", "--set", "vpl.indirect=4000000000", "--set", "render.max_depth=64"]);
    assert!(err.contains("warning: brute force:") && err.contains("shadow rays; at ten million rays a second that is"), "{err}");
    assert_ne!(code, 0, "the VPLs fit a memory budget? {err}");
    // The small scene says nothing.
    let (_, err) = run(&dir, &["render", scene, "-o", "o.exr", "-q"]);
    assert_eq!(err, "");
}

/// Photon tracing reports progress through the render's callback (one progress over the
/// whole job: the photons, then the tiles), so a long tracing phase is not silent. The
/// 16x16 image is one tile: the tiles alone would report once.
#[test]
fn photon_tracing_reports_progress() {
    let dir = common::render_temp_dir("output-photon-progress");
    let path = scene(&dir, &diffuse(), "photon");
    for passes in ["1", "2"] {
        let over = Overrides { set: vec![("photon.photons".into(), "20000".into()), ("photon.passes".into(), passes.into())], ..Overrides::default() };
        let scene = Scene::load(&path, &over, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        let calls = Mutex::new(Vec::new());
        let progress = |done: usize, total: usize| calls.lock().unwrap().push((done, total));
        render(&scene, Window::full(16, 16), &[], &JobOptions::default(), &progress, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        let calls = calls.into_inner().unwrap();
        let total = calls[0].1;
        assert!(calls.iter().all(|&(d, t)| t == total && d <= t), "passes {passes}: {calls:?}");
        // 20000 photons in chunks of 1024 per pass: many reports before the end.
        let before_end = calls.iter().filter(|&&(d, _)| d < total).count();
        assert!(before_end >= 10, "passes {passes}: {} reports before the end: {calls:?}", before_end);
        assert_eq!(calls.iter().map(|c| c.0).max(), Some(total), "passes {passes}: never reached the total");
        assert_eq!(calls.last().map(|c| c.0), Some(total), "passes {passes}: the last report is not the end");
    }
}
