//! A render runs only what its scene calls for, as `--stats FILE.json` records it (phases,
//! shader variants compiled, counts; layout in src/render/stats.rs): no VPLs for the path
//! tracer, only s1 variants (never the bounding s2/s3), no lens samples for a pinhole, no
//! indirect VPLs or extra bounces when the scene asks for direct light only.

mod common;

use serde_json::Value;

/// Renders a Cornell scene at 16x16 with `args` and returns the stats JSON.
fn stats(name: &str, scene: &str, args: &[&str]) -> Value {
    let dir = common::render_temp_dir(&format!("stats-{name}"));
    let scene = common::root().join(scene).display().to_string();
    let mut all = vec!["render", &scene, "-o", "out.exr", "--stats", "stats.json", "-q", "--set", "render.width=16", "--set", "render.height=16"];
    all.extend_from_slice(args);
    let (code, out, err) = common::run_shadecut_in(&dir, &all);
    assert_eq!(code, 0, "{name}: {out}\n{err}");
    serde_json::from_str(&std::fs::read_to_string(dir.join("stats.json")).unwrap()).unwrap_or_else(|e| panic!("{name}: the stats are not JSON: {e}"))
}

fn phases(s: &Value) -> Vec<String> {
    s["phases"].as_array().expect("phases is a list").iter().map(|p| p["name"].as_str().expect("a phase has a name").to_string()).collect()
}

fn count(s: &Value, key: &str) -> Option<u64> {
    s["counts"].get(key).map(|v| v.as_u64().unwrap_or_else(|| panic!("counts.{key} is not a count: {v}")))
}

/// Every variant compiled is s1, and each shader file is compiled once however many
/// materials use it (the Cornell box: three materials, one diffuse.sl).
fn only_s1_once(s: &Value) {
    let variants = s["variants_compiled"].as_array().expect("variants_compiled is a list");
    assert!(!variants.is_empty(), "nothing compiled");
    let mut seen = Vec::new();
    for v in variants {
        assert_eq!(v["variant"], "s1", "a variant beyond s1 was compiled: {v}");
        let shader = v["shader"].as_str().unwrap().to_string();
        assert!(!seen.contains(&shader), "{shader} compiled twice");
        seen.push(shader);
    }
    assert_eq!(seen.len(), 1, "{seen:?}");
    assert!(seen[0].ends_with("diffuse.sl"), "{seen:?}");
}

#[test]
fn direct_cornell_with_the_path_tracer_runs_nothing_else() {
    let s = stats("path-direct", "scenes/cornell-direct.toml", &["--integrator", "path", "--spp", "3"]);
    let ph = phases(&s);
    // Exactly the phases a path-traced render needs, in order.
    assert_eq!(ph, ["parse scene", "compile shaders", "load geometry", "build bvh", "render path", "write output"], "phases: {ph:?}");
    only_s1_once(&s);
    let camera = count(&s, "camera_rays").unwrap();
    assert_eq!(camera, 16 * 16 * 3);
    assert_eq!(count(&s, "pixels"), Some(256));
    assert_eq!(count(&s, "spp"), Some(3));
    assert_eq!(count(&s, "lens_samples"), None, "a pinhole camera drew lens samples");
    for k in ["vpls", "vpls_direct", "vpls_indirect"] {
        assert_eq!(count(&s, k), None, "counts.{k} without VPLs");
    }
    // Direct light only: the camera ray and at most one bounce (the BSDF sample that may
    // find the light), never more.
    let closest = count(&s, "closest_hit_rays").unwrap();
    assert!(closest <= 2 * camera, "{closest} closest-hit rays for {camera} camera rays");
    assert!(closest > camera, "no BSDF sample was traced");
    assert!(count(&s, "shadow_rays").unwrap() <= camera, "more than one shadow ray per camera ray");
    assert_eq!(count(&s, "nan_samples"), Some(0));
}

#[test]
fn lens_samples_only_with_an_aperture() {
    let s = stats("path-lens", "scenes/cornell-direct.toml", &["--spp", "2", "--set", "camera.aperture=0.1"]);
    let camera = count(&s, "camera_rays").unwrap();
    assert_eq!(count(&s, "lens_samples"), Some(camera), "every camera ray samples the lens");
    only_s1_once(&s);
}

#[test]
fn full_gi_path_tracer_bounces_more() {
    // The contrast to the direct-only bound above (so that check can fail).
    let s = stats("path-gi", "scenes/cornell.toml", &["--integrator", "path", "--spp", "2"]);
    let (camera, closest) = (count(&s, "camera_rays").unwrap(), count(&s, "closest_hit_rays").unwrap());
    assert!(closest > 2 * camera, "full GI: only {closest} closest-hit rays for {camera} camera rays");
    assert!(!phases(&s).iter().any(|p| p == "vpls"));
    only_s1_once(&s);
}

#[test]
fn brute_generates_only_the_vpls_asked_for() {
    let s = stats("brute-direct", "scenes/cornell-direct.toml", &["--integrator", "brute", "--set", "vpl.direct=300"]);
    let ph = phases(&s);
    assert_eq!(ph, ["parse scene", "compile shaders", "load geometry", "build bvh", "vpls", "render brute", "write output"], "phases: {ph:?}");
    only_s1_once(&s);
    assert_eq!(count(&s, "vpls_direct"), Some(300));
    assert_eq!(count(&s, "vpls_indirect"), Some(0), "indirect VPLs for a direct-only scene");
    assert_eq!(count(&s, "vpls"), Some(300));
    assert_eq!(count(&s, "lens_samples"), None);
    // Brute traces the eye ray only (no bounce), then shadow rays to VPLs.
    let camera = count(&s, "camera_rays").unwrap();
    assert_eq!(count(&s, "closest_hit_rays"), Some(camera));
    assert!(count(&s, "shadow_rays").unwrap() <= camera * 300);

    let s = stats("brute-gi", "scenes/cornell.toml", &["--integrator", "brute", "--set", "vpl.direct=300", "--set", "vpl.indirect=500"]);
    assert!(phases(&s).iter().any(|p| p == "vpls"));
    let indirect = count(&s, "vpls_indirect").unwrap();
    assert!(indirect > 0, "no indirect VPLs with render.indirect = true");
    assert_eq!(count(&s, "vpls"), Some(300 + indirect));
    only_s1_once(&s);
}
