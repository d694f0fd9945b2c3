//! A shader that returns NaN for some inputs: the image stays finite (the sample counts as
//! 0), the stats count the NaN samples, stderr warns, and the `nan` AOV shows where.

mod common;

use std::path::Path;

use shadecut::render::film::exr::read;

/// NaN on the right part of the object (P.x > 0.3), Lambert elsewhere.
const NAN_SHADER: &str = "// NaN where P.x > 0.3.
color nan_right(color Kd = color(0.5))
{
    float c = max(dot(N, L), 0);
    if (P.x > 0.3)
        return color(sqrt(-1 - c));
    return Kd * c / PI;
}
";

fn scene(dir: &Path, shader: &str) -> String {
    let text = format!(
        "[render]\nwidth = 16\nheight = 16\nspp = 2\n\n[vpl]\ndirect = 50\n\n[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 50\n\n[materials.m]\nshader = \"{shader}\"\n\n[[shape]]\ntype = \"sphere\"\nmaterial = \"m\"\n\n[[light]]\ntype = \"point\"\nposition = [0, 0, 3]\nintensity = [10, 10, 10]\n\n[[light]]\ntype = \"sun\"\ndirection = [1, 1, 1]\nirradiance = [1, 1, 1]\n"
    );
    let path = dir.join("nan.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn check(integrator: &str) {
    let dir = common::render_temp_dir(&format!("nan-{integrator}"));
    std::fs::write(dir.join("nan_right.sl"), NAN_SHADER).unwrap();
    let scene = scene(&dir, "nan_right.sl");
    let (code, out, err) = common::run_shadecut_in(&dir, &["render", &scene, "--integrator", integrator, "--aov", "nan", "--stats", "s.json", "-o", "o.exr", "-q"]);
    assert_eq!(code, 0, "{integrator}: {out}\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("warning:") && err.contains("not finite") && err.contains("`nan` AOV"), "{integrator}: no warning on stderr:\n{err}");

    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    let nan_samples = stats["counts"]["nan_samples"].as_u64().unwrap();
    assert!(nan_samples > 0, "{integrator}: counts.nan_samples = 0");
    assert!(err.contains(&nan_samples.to_string()), "{integrator}: the warning does not give the count {nan_samples}:\n{err}");

    let img = read(&dir.join("o.exr")).unwrap_or_else(|e| panic!("{e}"));
    for c in ["R", "G", "B"] {
        assert!(img.channel(c).unwrap().iter().all(|v| v.is_finite()), "{integrator}: channel {c} is not finite");
    }
    let nan = img.channel("nan").expect("the nan AOV channel");
    let r = img.channel("R").unwrap();
    // Where: only on the right of the image (the sphere's P.x > 0.3 starts right of column 9
    // of 16), and the AOV accounts for every NaN sample the stats counted.
    let mut right = 0.0;
    for (i, &v) in nan.iter().enumerate() {
        assert!(v >= 0.0 && v.fract() == 0.0, "a NaN count of {v}");
        let x = i % 16;
        if x < 9 {
            assert_eq!(v, 0.0, "{integrator}: NaN samples at pixel ({x}, {}) left of P.x = 0.3", i / 16);
        }
        right += v;
    }
    assert!(right > 0.0, "{integrator}: the nan AOV is 0 everywhere");
    assert_eq!(right as u64, nan_samples, "{integrator}: the AOV and the stats disagree");
    // The lit left side is still there.
    assert!((0..256).any(|i| i % 16 < 8 && r[i] > 0.0), "{integrator}: the image is black");
}

#[test]
fn nan_shader_with_the_path_tracer() {
    check("path");
}

#[test]
fn nan_shader_with_brute() {
    check("brute");
}

#[test]
fn no_warning_without_nans() {
    let dir = common::render_temp_dir("nan-none");
    let scene = scene(&dir, &common::diffuse_shader());
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", &scene, "--aov", "nan", "--stats", "s.json", "-o", "o.exr", "-q"]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning"), "{err}");
    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    assert_eq!(stats["counts"]["nan_samples"], 0);
    let img = read(&dir.join("o.exr")).unwrap();
    assert!(img.channel("nan").unwrap().iter().all(|&v| v == 0.0));
}
