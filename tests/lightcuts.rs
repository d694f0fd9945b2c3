//! Lightcuts against the brute-force VPL sum it approximates, the soundness of its cluster
//! bounds on every library shader (`--check-bounds`), and automatic (s2) against
//! hand-written bounds.

mod common;

use std::path::Path;

use shadecut::render::film::metrics::ImageError;
use shadecut::render::film::{Film, Window};
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{BoundsKind, IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;

fn no_progress(_: usize, _: usize) {}

/// A small full-GI Cornell box: 24x24, 1 spp, 2000 direct VPLs and 6000 light paths (15,493
/// VPLs in all; 526 pixels see the box and are compared).
fn small_cornell(set_extra: &[(&str, &str)]) -> Scene {
    let mut set: Vec<(String, String)> = [("render.width", "24"), ("render.height", "24"), ("vpl.direct", "2000"), ("vpl.indirect", "6000")].iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    set.extend(set_extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    load(&common::root().join("scenes/cornell.toml"), set)
}

fn load(path: &Path, set: Vec<(String, String)>) -> Scene {
    Scene::load(path, &Overrides { set, spp: Some(1), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn run(scene: &mut Scene, kind: IntegratorKind, error: f32, max_cut: u32, bounds: BoundsKind, check_bounds: bool) -> (Film, Stats) {
    scene.render.integrator = kind;
    scene.lightcuts.error = error;
    scene.lightcuts.max_cut = max_cut;
    scene.lightcuts.bounds = bounds;
    let mut stats = Stats::default();
    let w = Window::full(scene.render.width, scene.render.height);
    let film = render(scene, w, &[], &JobOptions { check_bounds, ..JobOptions::default() }, &no_progress, &mut stats).unwrap_or_else(|e| panic!("{e}"));
    (film, stats)
}

/// Most of the Cornell box is lit: at least half its pixels must be compared.
fn error_against(a: &Film, reference: &Film, threshold: f64) -> ImageError {
    common::compare_counted(a, reference, threshold, 1e-3, 0.5)
}

#[test]
fn a_cut_holds_one_cluster_per_light_tree_whatever_max_cut_says() {
    // The area light's VPLs and a point light are two light trees (oriented, omni): every cut
    // starts from both roots, so `max_cut = 1` gives cuts of 2, which docs/SCENES.md did not say.
    let point = "[{type = \"point\", position = [0, 0.5, 0], intensity = [1, 1, 1]}]";
    let mut scene = small_cornell(&[("light", point), ("render.width", "8"), ("render.height", "8"), ("render.indirect", "false")]);
    let (_, stats) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 1, BoundsKind::Interval, false);
    let gather_points = stats.counts["gather_points"];
    assert!(gather_points > 0, "no gather point");
    assert_eq!(stats.counts["cut_size_sum"], 2 * gather_points, "two clusters per cut at max_cut 1");
    let (_, stats) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 2, BoundsKind::Interval, false);
    assert_eq!(stats.counts["cut_size_sum"], 2 * gather_points, "max_cut 2 stops at the two roots too");
    let scenes = std::fs::read_to_string(common::root().join("docs/SCENES.md")).unwrap().split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(scenes.contains("so it holds at least one cluster per light tree (up to 3) whatever `max_cut` says"), "docs/SCENES.md does not give the per-tree minimum");
}

#[test]
fn lightcuts_converges_to_brute_force() {
    let mut scene = small_cornell(&[]);
    let (reference, _) = run(&mut scene, IntegratorKind::Brute, 0.0, 1, BoundsKind::Interval, false);
    // A 0.1% threshold with no practical cap on the cut size.
    let (fine, stats) = run(&mut scene, IntegratorKind::Lightcuts, 0.001, 1_000_000, BoundsKind::Interval, false);
    let e = error_against(&fine, &reference, 0.01);
    eprintln!("error 0.1%: {e:?}, mean cut {:?}, {} VPLs", stats.values.get("cut_size_mean"), stats.counts["vpls"]);
    // Measured on this box: mean relative error 0.13%, no pixel above 1%, channel mean
    // differences below 0.0003, mean cut 1887 of 15,493 lights. A 0.1% threshold bounds each
    // cluster's error by 0.1% of the pixel's estimate; the errors of a cut's clusters partly
    // cancel, so the pixel's mean stays near the threshold: the limits (0.5% mean, under 1%
    // of pixels above 1%, mean differences under 0.003) hold that with about 4x room and fail
    // a cut that stops refining well above the threshold.
    assert!(e.mean_relative < 0.005, "{e:?}");
    assert!(e.fraction_above < 0.01, "{e:?}");
    assert!(e.mean_difference.iter().all(|d| d.abs() < 0.003), "{e:?}");
    // And a tighter threshold gets closer still (measured: 0.015% mean relative at 0.01%).
    let (finer, _) = run(&mut scene, IntegratorKind::Lightcuts, 0.0001, 1_000_000, BoundsKind::Interval, false);
    let e2 = error_against(&finer, &reference, 0.01);
    eprintln!("error 0.01%: {e2:?}");
    assert!(e2.mean_relative < e.mean_relative, "{e2:?} vs {e:?}");
}

#[test]
fn at_two_percent_the_error_stays_near_the_threshold() {
    let mut scene = small_cornell(&[]);
    let (reference, _) = run(&mut scene, IntegratorKind::Brute, 0.0, 1, BoundsKind::Interval, false);
    let (lc, stats) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 1000, BoundsKind::Interval, false);
    let within = |t: f64| 1.0 - error_against(&lc, &reference, t).fraction_above;
    let e = error_against(&lc, &reference, 0.02);
    eprintln!("error 2%: {e:?}; within 2x: {:.4}, 3x: {:.4}, 5x: {:.4}; mean cut {:?}", within(0.04), within(0.06), within(0.10), stats.values.get("cut_size_mean"));
    // The threshold bounds each cluster's error (2% of the total), not the pixel's: the
    // errors of a cut's clusters add up. Measured on this 24x24 box (15,493 VPLs, 526
    // pixels): mean 1.39%, 96.6% of pixels within 4%, 99.8% within 6%, all within 10%; mean
    // cut 178. The limits: the mean below the threshold itself, 95% within 3x and 99.5%
    // within 5x of it, and a cut under a tenth of the lights (measured: an 87th).
    assert!(e.mean_relative < 0.02, "{e:?}");
    assert!(within(0.06) >= 0.95, "only {} of pixels within 3x the threshold", within(0.06));
    assert!(within(0.10) >= 0.995, "only {} of pixels within 5x the threshold", within(0.10));
    // The cut is far smaller than the light count.
    let vpls = stats.counts["vpls"] as f64;
    let mean_cut = stats.values["cut_size_mean"];
    assert!(mean_cut < vpls / 10.0, "mean cut {mean_cut} of {vpls} lights");
}

/// One scene per library shader: a sphere and a floor of that material under an area light,
/// with indirect VPLs, rendered with `--check-bounds`.
fn shader_scene(dir: &Path, shader: &Path) -> std::path::PathBuf {
    let scene = format!(
        r#"
[render]
width = 12
height = 12
integrator = "lightcuts"
indirect = true
max_depth = 3

[vpl]
direct = 300
indirect = 600

[camera]
position = [0, 1.2, 3.5]
look_at = [0, 0.2, 0]
fov = 40

"#
    ) + &common::sphere_floor_and_light(shader);
    let name = shader.file_stem().unwrap().to_string_lossy();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, scene).unwrap();
    path
}

#[test]
fn check_bounds_finds_no_violation_on_any_library_shader() {
    let dir = common::render_temp_dir("lightcuts-check");
    let shaders = common::shader_files(&common::root().join("shaders"));
    assert!(shaders.len() >= 12);
    let mut report = Vec::new();
    for shader in &shaders {
        let path = shader_scene(&dir, shader);
        let mut scene = load(&path, vec![]);
        let (_, stats) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 1000, BoundsKind::Interval, true);
        let checks = stats.counts.get("bound_checks").copied().unwrap_or(0);
        let violations = stats.counts.get("bound_violations").copied().unwrap_or(0);
        report.push(format!("{}: {violations} violations in {checks} checks", shader.display()));
        // Each gather point's root cluster is bounded and checked against every light below
        // it, and about half the lights face a point: a real check for at least a quarter of
        // all (pixel, light) pairs (skipped pairs are not counted).
        let pairs = 12 * 12 * stats.counts["vpls"];
        assert!(4 * checks >= pairs, "{}: only {checks} light-cluster checks for {pairs} (pixel, light) pairs", shader.display());
        assert_eq!(violations, 0, "{}", report.last().unwrap());
        assert!(stats.variants.iter().any(|(_, v)| v == "s2"), "lightcuts compiles s2");
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn interval_cut_sizes_are_close_to_hand_written_ones_on_diffuse() {
    let mut scene = small_cornell(&[]);
    let (_, interval) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 1000, BoundsKind::Interval, false);
    let (_, analytic) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 1000, BoundsKind::Analytic, false);
    let (ci, ca) = (interval.values["cut_size_mean"], analytic.values["cut_size_mean"]);
    eprintln!("diffuse Cornell: interval cut {ci:.1}, analytic cut {ca:.1}, ratio {:.3}", ci / ca);
    // The design measured 2.8x on its scene; on a diffuse box the compiler's tight
    // normalize and unit-dot range make s2 as tight as the hand-written cosine bound
    // (measured on this box: 178.0 against 178.0, ratio 1.000; the limit allows 10%).
    assert!(ci / ca < 1.1, "interval {ci} vs analytic {ca}");
    // With analytic bounds for every material, no s2 is compiled at all.
    assert!(!analytic.variants.iter().any(|(_, v)| v == "s2"), "{:?}", analytic.variants);
    assert!(interval.variants.iter().any(|(_, v)| v == "s2"));
}

#[test]
fn lightcuts_is_deterministic_and_its_bounds_never_fail_on_the_cornell_box() {
    let mut a = small_cornell(&[]);
    let (fa, sa) = run(&mut a, IntegratorKind::Lightcuts, 0.02, 1000, BoundsKind::Interval, true);
    let mut b = small_cornell(&[]);
    let (fb, _) = run(&mut b, IntegratorKind::Lightcuts, 0.02, 1000, BoundsKind::Interval, false);
    assert!(fa.rgb.iter().zip(&fb.rgb).all(|(x, y)| x.to_array().map(f32::to_bits) == y.to_array().map(f32::to_bits)));
    eprintln!("cornell: {} bound checks, {} violations", sa.counts["bound_checks"], sa.counts["bound_violations"]);
    assert_eq!(sa.counts["bound_violations"], 0);
    // A real check for at least a quarter of all (pixel, light) pairs (see above).
    assert!(4 * sa.counts["bound_checks"] >= 24 * 24 * sa.counts["vpls"], "{} checks", sa.counts["bound_checks"]);
}

/// The light tree is good enough that the canonical scene's cuts finish within the budget:
/// the Cornell box with its own 115,000 VPLs (most of them indirect, on the walls and boxes),
/// a 32x32 crop of the boxes and walls at 2%, and no gather point stops at max_cut (1000).
/// Measured on this crop: 115,275 VPLs, mean cut 183.1, no gather point at max_cut. Median
/// splits (before the midpoint split of the light tree) cut through the dense VPL groups
/// near corners and left 40% of this same crop at the maximum cut (mean cut 814).
#[test]
fn cornell_cuts_finish_within_the_budget() {
    let mut scene = load(&common::root().join("scenes/cornell.toml"), vec![]);
    let (_, stats) = common::render_crop(&mut scene, IntegratorKind::Lightcuts, Window { x0: 112, y0: 112, x1: 144, y1: 144 });
    let (mean, hits) = (stats.values["cut_size_mean"], stats.counts.get("max_cut_hits").copied().unwrap_or(0));
    eprintln!("cornell crop: {} VPLs, mean cut {mean:.1}, {hits} gather points at max cut", stats.counts["vpls"]);
    assert!(stats.counts["vpls"] > 100_000);
    assert_eq!(hits, 0, "mean cut {mean:.1}");
}
