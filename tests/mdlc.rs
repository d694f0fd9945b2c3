//! Multidimensional lightcuts: plain lightcuts when each pixel has one eye ray, the exact
//! pair sum in the limit of a zero threshold, sound pair bounds on every library shader (from
//! the gather nodes' hulls, the default, and by s3 over their boxes),
//! and cut sizes that grow far slower than the number of eye rays.

mod common;

use std::path::Path;

use shadecut::render::film::{Aov, Film, Window};
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{BoundsKind, GatherBounds, IntegratorKind, Overrides, Representatives, Scene};
use shadecut::render::stats::Stats;

fn no_progress(_: usize, _: usize) {}

fn small_cornell(spp: u32, size: u32) -> Scene {
    let set: Vec<(String, String)> = [("render.width", size.to_string()), ("render.height", size.to_string()), ("vpl.direct", "1000".into()), ("vpl.indirect", "3000".into())].into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    load(&common::root().join("scenes/cornell.toml"), set, spp)
}

fn load(path: &Path, set: Vec<(String, String)>, spp: u32) -> Scene {
    Scene::load(path, &Overrides { set, spp: Some(spp), ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn run(scene: &mut Scene, kind: IntegratorKind, error: f32, max_cut: u32, check_bounds: bool) -> (Film, Stats) {
    run_with(scene, kind, error, max_cut, BoundsKind::Interval, check_bounds)
}

fn run_with(scene: &mut Scene, kind: IntegratorKind, error: f32, max_cut: u32, bounds: BoundsKind, check_bounds: bool) -> (Film, Stats) {
    scene.render.integrator = kind;
    scene.lightcuts.bounds = bounds;
    scene.lightcuts.error = error;
    scene.lightcuts.max_cut = max_cut;
    let mut stats = Stats::default();
    let w = Window::full(scene.render.width, scene.render.height);
    let film = render(scene, w, &[Aov::CutSize], &JobOptions { check_bounds, ..JobOptions::default() }, &no_progress, &mut stats).unwrap_or_else(|e| panic!("{e}"));
    (film, stats)
}

fn bits(f: &Film) -> Vec<[u32; 3]> {
    f.rgb.iter().map(|c| c.to_array().map(f32::to_bits)).collect()
}

#[test]
fn with_one_eye_ray_per_pixel_mdlc_is_lightcuts() {
    let mut scene = small_cornell(1, 20);
    let (lc, ls) = run(&mut scene, IntegratorKind::Lightcuts, 0.02, 1000, false);
    let (md, ms) = run(&mut scene, IntegratorKind::Mdlc, 0.02, 1000, false);
    assert_eq!(bits(&lc), bits(&md), "same image, bit for bit");
    assert_eq!(lc.aovs[0].1, md.aovs[0].1, "same cut sizes");
    assert_eq!(ls.counts["cut_size_sum"], ms.counts["cut_size_sum"]);
    assert!(!ms.variants.iter().any(|(_, v)| v == "s3"), "no pixel had several gather points: s3 must not be compiled");
    assert!(ms.counts.get("mdlc_pixels").is_none());
}

#[test]
fn mdlc_converges_to_the_pair_sum() {
    let mut scene = small_cornell(4, 12);
    let (brute, _) = run(&mut scene, IntegratorKind::Brute, 0.0, 1, false);
    let (exact, es) = run(&mut scene, IntegratorKind::Mdlc, 0.0, u32::MAX, false);
    eprintln!("small cornell: {} VPLs, {} mdlc pixels", es.counts["vpls"], es.counts["mdlc_pixels"]);
    assert!(es.counts["mdlc_pixels"] > 100, "most pixels are cut over several gather points");
    // Gather clusters are bounded from their hulls by default (`lightcuts.gather_bounds`).
    assert!(es.variants.iter().any(|(_, v)| v == "cluster") && !es.variants.iter().any(|(_, v)| v == "s3"), "{:?}", es.variants);
    // A zero threshold refines every pair down to single (gather point, light) pairs.
    let e0 = common::compare_counted(&exact, &brute, 1e-4, 1e-3, 1.0);
    assert!(e0.mean_relative < 1e-5 && e0.fraction_above == 0.0, "{e0:?}");
    // The error falls with the threshold (measured on this 12x12 x 4 box, 7,736 VPLs, 143 of
    // 144 pixels cut over several gather points: 1.74% mean relative at 2%, 0.40% at 0.2%,
    // 0.061% at 0.02%; the last limit, 1%, is the 0.02% threshold with room for the errors
    // of a cut's pairs to add up).
    let mut last = f64::INFINITY;
    for t in [0.02f32, 0.002, 0.0002] {
        let (img, _) = run(&mut scene, IntegratorKind::Mdlc, t, u32::MAX, false);
        let e = common::compare_counted(&img, &brute, 0.02, 1e-3, 1.0);
        eprintln!("threshold {t}: {e:?}");
        assert!(e.mean_relative < last, "error did not fall at threshold {t}: {e:?}");
        last = e.mean_relative;
    }
    assert!(last < 0.01, "mean relative error {last} at threshold 0.0002");
}

/// Depth of field spreads a pixel's 16 gather points over surfaces in and out of shadow.
/// mdlc sums the same (gather point, light) pairs as 16 per-eye-ray lightcuts with one cut,
/// and its mean error stays below the 2% threshold, the contract lightcuts' own test holds
/// it to: each pair draws its gather point per light representative (with one
/// representative per gather node every unrefined pair sampled the same point and the
/// errors added up past the threshold). Measured on this 12x12 crop x 16 spp (1500 direct
/// VPLs, 4000 light paths) with the defaults (gather bounds from hulls, per-pixel draws,
/// spread 8): mdlc 1.30% mean relative error with 285 pairs per pixel, lightcuts 0.41% with
/// 1894 clusters per pixel (16 cuts). The 2% limit is the threshold (35% margin); the pairs
/// limit (4x fewer than lightcuts' clusters) has 1.7x room (measured 6.6x fewer).
#[test]
fn defocused_mdlc_error_stays_below_the_threshold() {
    let set = [("vpl.direct", "1500"), ("vpl.indirect", "4000")].map(|(k, v)| (k.to_string(), v.to_string())).to_vec();
    let mut scene = load(&common::root().join("scenes/tableau-dof.toml"), set, 16);
    // Around the green sphere's blurred silhouette and the table edge (benches/mdlc.rs).
    let (cx, cy) = ((scene.render.width as f32 * 0.42) as u32, (scene.render.height as f32 * 0.6) as u32);
    let window = Window { x0: cx - 6, y0: cy - 6, x1: cx + 6, y1: cy + 6 };
    let mut render_with = |kind: IntegratorKind, max_cut: u32| {
        scene.lightcuts.max_cut = max_cut;
        common::render_crop(&mut scene, kind, window)
    };
    let (brute, _) = render_with(IntegratorKind::Brute, 1000);
    let (md, ms) = render_with(IntegratorKind::Mdlc, 1000);
    let (lc, ls) = render_with(IntegratorKind::Lightcuts, 1000);
    let (em, el) = (common::compare_counted(&md, &brute, 0.02, 1e-3, 1.0), common::compare_counted(&lc, &brute, 0.02, 1e-3, 1.0));
    let per_pixel = |s: &Stats| s.counts["cut_size_sum"] as f64 / 144.0;
    eprintln!("tableau-dof 12x12 x 16 spp at 2%: mdlc {em:?}, {:.0} pairs/px; lightcuts {el:?}, {:.0} clusters/px", per_pixel(&ms), per_pixel(&ls));
    assert_eq!(ms.counts["mdlc_pixels"], 144, "every pixel has 16 gather points");
    assert!(em.mean_relative < 0.02, "mdlc {em:?}\nlightcuts {el:?}");
    assert!(per_pixel(&ms) * 4.0 < per_pixel(&ls), "mdlc should need far fewer pairs than 16 cuts");
    // The pair budget is max_cut per gather point, the budget the 16 cuts had (a fixed
    // max_cut pairs per pixel stopped cuts short, dark on glossy surfaces). Measured with
    // max_cut 100: the largest cut 343 pairs (above 100, so the budget is not per pixel;
    // at most 16 x 100 + 1), no pixel at the budget.
    let (_, small) = render_with(IntegratorKind::Mdlc, 100);
    let largest = small.counts["cut_size_max"];
    eprintln!("max_cut 100: largest mdlc cut {largest} pairs, {} pixels at the budget", small.counts.get("max_cut_hits").copied().unwrap_or(0));
    assert!(largest > 100 && largest <= 16 * 100 + 1, "largest cut {largest}");
}

/// Fur under a sky and a sun (directional VPLs only): a pair's refinement side compares
/// directions with directions. Scaling the sky clusters' angles by the scene diagonal (a
/// 40 m ground plane) refined every sky cluster down to single lights before any gather
/// split, and mdlc needed more pairs than the 4 per-eye-ray cuts had clusters. Measured on
/// this 24x24 crop x 4 spp: mdlc 127 pairs per pixel against lightcuts' 290 clusters (4
/// cuts), mdlc 1.17% mean relative error against brute (the limit is the 2% threshold).
#[test]
fn fur_under_the_sky_needs_fewer_pairs_than_per_eye_ray_cuts() {
    let mut scene = load(&common::root().join("scenes/furry-bunny.toml"), vec![], 4);
    // The bunny's back: fur against the sky and over the body.
    let window = Window { x0: 150, y0: 60, x1: 174, y1: 84 };
    let mut render_with = |kind: IntegratorKind| common::render_crop(&mut scene, kind, window);
    let (brute, _) = render_with(IntegratorKind::Brute);
    let (md, ms) = render_with(IntegratorKind::Mdlc);
    let (_, ls) = render_with(IntegratorKind::Lightcuts);
    let per_pixel = |s: &Stats| s.counts["cut_size_sum"] as f64 / window.pixels() as f64;
    let e = common::compare_counted(&md, &brute, 0.02, 1e-3, 1.0);
    eprintln!("furry bunny 24x24 x 4 spp: mdlc {:.1} pairs/px, {e:?}; lightcuts {:.1} clusters/px", per_pixel(&ms), per_pixel(&ls));
    assert!(per_pixel(&ms) < per_pixel(&ls), "mdlc {:.1} pairs vs lightcuts {:.1} clusters per pixel", per_pixel(&ms), per_pixel(&ls));
    assert!(e.mean_relative < 0.02, "{e:?}");
}

#[test]
fn pairs_per_pixel_grow_far_slower_than_eye_rays() {
    let pairs_at = |spread: f32, draws: Representatives| {
        let mut pairs = Vec::new();
        for spp in [1u32, 4, 16] {
            let mut scene = small_cornell(spp, 12);
            scene.lightcuts.spread = spread;
            scene.lightcuts.representatives = draws;
            let (_, s) = run(&mut scene, IntegratorKind::Mdlc, 0.02, 1000, false);
            pairs.push(s.counts["cut_size_sum"] as f64 / s.counts["pixels"] as f64);
        }
        eprintln!("spread {spread}, {draws:?} draws: pairs per pixel at 1, 4, 16 eye rays: {pairs:?}, ratio 16 / 1: {:.3}", pairs[2] / pairs[0]);
        pairs
    };
    // The per-cluster rule alone (the papers' mdlc): 16x the eye rays for under 2x the pairs
    // (16 per-eye-ray cuts would be 16x). Measured on this 12x12 box (7,736 VPLs): 157.6 ->
    // 232.0 -> 292.8 pairs per pixel at 1, 4, 16 eye rays, 1.86x: the margin to the limit is
    // 7%. At 12x12 a pixel's eye rays spread over a larger part of the scene, so its gather
    // clusters are wider and need more refinement: the same box at 32x32 measured 154.3 ->
    // 202.3 -> 231.9, 1.50x.
    let pairs = pairs_at(0.0, Representatives::Frame);
    assert!(pairs[2] < 2.0 * pairs[0], "{pairs:?}");
    // The defaults (per-pixel draws, the spread rule at 8) also bound the variance of the
    // cut's sum, which takes more pairs where the gather points spread: measured 229.0 ->
    // 438.1 -> 646.2, 2.82x; still under a quarter of the eye rays' growth.
    let pairs = pairs_at(8.0, Representatives::Pixel);
    assert!(pairs[2] < 4.0 * pairs[0], "{pairs:?}");
}

/// A sphere on a floor under an area light and a sun with indirect VPLs, seen through a
/// thin lens with 4 eye rays per pixel, so most pixels are cut over gather clusters.
fn depth_of_field_header() -> String {
    format!(
        r#"
[render]
width = 6
height = 6
spp = 4
integrator = "mdlc"
indirect = true
max_depth = 3

[vpl]
direct = 200
indirect = 300

[camera]
position = [0, 1.2, 3.5]
look_at = [0, 0.3, 0]
fov = 30
aperture = 0.05
focus_distance = 3.5

"#
    )
}

#[test]
fn shader_pair_bounds_hold_on_every_library_shader() {
    let dir = common::render_temp_dir("mdlc-check");
    let mut report = Vec::new();
    for shader in common::shader_files(&common::root().join("shaders")) {
        let scene_text = depth_of_field_header() + &common::sphere_floor_and_light(&shader);
        let path = dir.join(format!("{}.toml", shader.file_stem().unwrap().to_string_lossy()));
        std::fs::write(&path, scene_text).unwrap();
        for (gather, variant) in [(GatherBounds::Hulls, "cluster"), (GatherBounds::Boxes, "s3")] {
            let mut scene = load(&path, vec![], 4);
            scene.lightcuts.gather_bounds = gather;
            let (_, s) = run(&mut scene, IntegratorKind::Mdlc, 0.02, 1000, true);
            let (checks, violations) = (s.counts.get("bound_checks").copied().unwrap_or(0), s.counts.get("bound_violations").copied().unwrap_or(0));
            report.push(format!("{} ({variant}): {violations} violations in {checks} checks, {} mdlc pixels", shader.display(), s.counts.get("mdlc_pixels").copied().unwrap_or(0)));
            assert!(s.counts.get("mdlc_pixels").copied().unwrap_or(0) > 0, "{}", report.last().unwrap());
            assert!(s.variants.iter().any(|(_, v)| v == variant), "{}: {:?}", report.last().unwrap(), s.variants);
            // As in tests/lightcuts.rs: a real check for at least a quarter of all (gather
            // point, light) pairs; 6x6 pixels at 4 spp.
            assert!(4 * checks >= 144 * s.counts["vpls"], "{}", report.last().unwrap());
            assert_eq!(violations, 0, "{}", report.last().unwrap());
        }
    }
    eprintln!("{}", report.join("\n"));
}

/// The hand-written bounds over gather clusters (cones of normals, view and mirror
/// directions) hold pair by pair, for diffuse, Phong from broad to sharp lobes and Ward
/// from rough to polished (and over single points, as lightcuts uses them), and no s2 or s3
/// is compiled for them.
#[test]
fn hand_written_pair_bounds_hold_over_gather_clusters() {
    let dir = common::render_temp_dir("mdlc-check-analytic");
    let shaders = common::root().join("shaders");
    let cases = [
        ("diffuse", "Kd = [0.7, 0.5, 0.3]"),
        ("phong", "Kd = 0.3, Ks = 0.6, exponent = 1"),
        ("phong", "Kd = 0.2, Ks = 0.7, exponent = 40"),
        ("phong", "Kd = 0.05, Ks = 0.9, exponent = 500"),
        ("ward", "Kd = 0.2, Ks = 0.6, alpha_x = 0.3, alpha_y = 0.15"),
        ("ward", "Kd = 0.05, Ks = 0.8, alpha_x = 0.05, alpha_y = 0.05"),
    ];
    let mut report = Vec::new();
    for (i, (model, params)) in cases.iter().enumerate() {
        let material = common::sphere_floor_and_light(&shaders.join(format!("{model}.sl")));
        let material = material.replacen("[materials.m]\n", &format!("[materials.m]\nanalytic = \"{model}\"\nparams = {{ {params} }}\n"), 1);
        let path = dir.join(format!("{i}-{model}.toml"));
        std::fs::write(&path, depth_of_field_header() + &material).unwrap();
        let mut scene = load(&path, vec![], 4);
        // mdlc bounds gather clusters; lightcuts (one cut per eye ray) single points.
        for kind in [IntegratorKind::Mdlc, IntegratorKind::Lightcuts] {
            let (_, s) = run_with(&mut scene, kind, 0.02, 1000, BoundsKind::Analytic, true);
            let (checks, violations) = (s.counts.get("bound_checks").copied().unwrap_or(0), s.counts.get("bound_violations").copied().unwrap_or(0));
            report.push(format!("{} {model} {{ {params} }}: {violations} violations in {checks} checks", kind.name()));
            if kind == IntegratorKind::Mdlc {
                assert!(s.counts.get("mdlc_pixels").copied().unwrap_or(0) > 0, "{}", report.last().unwrap());
            }
            assert!(4 * checks >= 144 * s.counts["vpls"], "{}", report.last().unwrap());
            assert_eq!(violations, 0, "{}", report.last().unwrap());
            assert!(!s.variants.iter().any(|(_, v)| v == "s2" || v == "s3"), "{:?}", s.variants);
        }
    }
    eprintln!("{}", report.join("\n"));
}

/// Signed relative luminance error of each pixel of `image` against `reference` (pixels
/// with reference luminance above 1e-3).
fn signed_errors(image: &Film, reference: &Film) -> Vec<f64> {
    use shadecut::render::sampling::luminance;
    image.rgb.iter().zip(&reference.rgb).filter(|(_, r)| luminance(**r) > 1e-3).map(|(a, r)| (luminance(*a) as f64 - luminance(*r) as f64) / luminance(*r) as f64).collect()
}

/// Diffuse 4x4 crops of tableau-dof at 2%, mdlc against brute over the same VPLs (1500
/// direct, 4000 light paths, 16 eye rays per pixel). With the tree's one light
/// representative per node for the whole frame (`representatives = "frame"`), every pixel of
/// a crop draws the same lights and errs the same way, so the crop's mean shifts with the
/// draw. With per-pixel draws each pixel errs on its own and the crop means stay put, and
/// with the spread rule (4) every crop is within the threshold. A crop's shift with
/// per-pixel draws is the mean over four seeds (each its own VPLs and draws): one seed's
/// shift of crop 200,150 has a spread of 0.74% over seeds (measured over 60 seeds, both
/// with the descent draws and with the prefix-sum draws that replaced them; 13% of seeds
/// above 1.5%), so one seed cannot tell a shift from the draw's noise. Measured on these
/// crops at seed 0: frame draws, the largest channel shift 4.6% (crop 200,150: -2.5 / -3.6
/// / -4.6%, mean relative error 3.5%); the four seeds' mean with per-pixel draws, at most
/// 0.81%, crop mean^2 / pixel mean square 0.054 (independent pixels: 1/16); with spread 4 the crops' mean relative errors
/// 0.6-1.0% (pixel draws alone: 1.3-3.3%). The limits: no channel shift of the four seeds'
/// mean above 1.5%, the ratio under 1/3, and with spread 4 every crop under the 2%
/// threshold.
#[test]
fn mdlc_crops_keep_their_mean_and_their_pixels_err_apart() {
    use shadecut::render::scene::Representatives;
    let set = [("vpl.direct", "1500"), ("vpl.indirect", "4000")].map(|(k, v)| (k.to_string(), v.to_string())).to_vec();
    let mut scene = load(&common::root().join("scenes/tableau-dof.toml"), set, 16);
    let crops = [(30u32, 40u32), (200, 150), (160, 120), (60, 140)];
    let seeds = [0u64, 1, 2, 3];
    let (mut crop_sq, mut pixel_sq, mut pixels, mut crop_means) = (0.0, 0.0, 0usize, 0usize);
    let mut report = Vec::new();
    let mut shifts = Vec::new();
    for &(x0, y0) in &crops {
        let window = Window { x0, y0, x1: x0 + 4, y1: y0 + 4 };
        let mdlc = |scene: &mut Scene, brute: &Film, draws: Representatives, spread: f32| {
            scene.lightcuts.representatives = draws;
            scene.lightcuts.spread = spread;
            let (img, st) = common::render_crop(scene, IntegratorKind::Mdlc, window);
            assert_eq!(st.counts["mdlc_pixels"], 16, "every pixel has several gather points");
            (common::compare_counted(&img, brute, 0.02, 1e-3, 1.0), img, st.counts["cut_size_sum"] as f64 / 16.0)
        };
        let mut shift = [0.0f64; 3];
        for &seed in &seeds {
            scene.render.seed = seed;
            let (brute, _) = common::render_crop(&mut scene, IntegratorKind::Brute, window);
            let (ep, img, pp) = mdlc(&mut scene, &brute, Representatives::Pixel, 0.0);
            for (k, d) in ep.mean_difference.iter().enumerate() {
                shift[k] += d / seeds.len() as f64;
            }
            let s = signed_errors(&img, &brute);
            let mean = s.iter().sum::<f64>() / s.len() as f64;
            crop_sq += mean * mean;
            crop_means += 1;
            pixel_sq += s.iter().map(|x| x * x).sum::<f64>();
            pixels += s.len();
            if seed != seeds[0] {
                report.push(format!("  seed {seed}: pixel draws {ep:?}, {pp:.0} pairs/px"));
                continue;
            }
            let (ef, _, _) = mdlc(&mut scene, &brute, Representatives::Frame, 0.0);
            let (es, _, ps) = mdlc(&mut scene, &brute, Representatives::Pixel, 4.0);
            report.push(format!("crop {x0},{y0}: frame draws {ef:?}\n  spread 4 {es:?}, {ps:.0} pairs/px\n  seed {seed}: pixel draws {ep:?}, {pp:.0} pairs/px"));
            assert!(es.mean_relative < 0.02, "spread 4 leaves the crop above the threshold: {}", report.join("\n"));
        }
        shifts.push(shift.iter().fold(0.0f64, |m, d| m.max(d.abs())));
    }
    let ratio = (crop_sq / crop_means as f64) / (pixel_sq / pixels as f64);
    eprintln!("{}\nlargest channel shifts of the seeds' mean {shifts:?}; crop mean^2 / pixel mean square {ratio:.3}", report.join("\n"));
    assert!(shifts.iter().all(|&d| d < 0.015), "a crop's mean shifted: {shifts:?}\n{}", report.join("\n"));
    assert!(ratio < 1.0 / 3.0, "neighbouring pixels err together: crop mean^2 / pixel error^2 = {ratio}");
}

/// The spread rule is what brings a pixel's error under the threshold when a cut has many
/// clusters near it: the per-cluster rule alone (`lightcuts.spread = 0`) bounds each
/// cluster's error by 2% of the pixel, not their sum. On a 12x12 crop around tableau-dof's
/// diffuse crop 200,150 (1500 direct VPLs, 4000 light paths, 16 eye rays) measured: spread
/// 0, 2.94% mean relative error with 347 pairs per pixel; spread 4, 0.75% with 999 (both
/// with per-pixel draws). The limits: spread 0 above the 2% threshold, spread 4 below 1.5%
/// (2x room), and its cut larger (the rule only refines further).
#[test]
fn the_spread_rule_keeps_a_many_cluster_pixel_within_the_threshold() {
    let set = [("vpl.direct", "1500"), ("vpl.indirect", "4000")].map(|(k, v)| (k.to_string(), v.to_string())).to_vec();
    let mut scene = load(&common::root().join("scenes/tableau-dof.toml"), set, 16);
    let window = Window { x0: 196, y0: 146, x1: 208, y1: 158 };
    let (brute, _) = common::render_crop(&mut scene, IntegratorKind::Brute, window);
    scene.lightcuts.representatives = shadecut::render::scene::Representatives::Pixel;
    let mut run_spread = |spread: f32| {
        scene.lightcuts.spread = spread;
        let (img, s) = common::render_crop(&mut scene, IntegratorKind::Mdlc, window);
        (common::compare_counted(&img, &brute, 0.02, 1e-3, 1.0), s.counts["cut_size_sum"] as f64 / 144.0)
    };
    let (e0, p0) = run_spread(0.0);
    let (e4, p4) = run_spread(4.0);
    eprintln!("crop 196,146 12x12: spread 0 {e0:?}, {p0:.0} pairs/px; spread 4 {e4:?}, {p4:.0} pairs/px");
    assert!(p4 > p0, "the spread rule only refines further");
    assert!(e0.mean_relative > 0.02, "spread 0 is expected above the threshold here: {e0:?}");
    assert!(e4.mean_relative < 0.015, "spread 4: {e4:?}");
}
