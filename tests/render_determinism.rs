//! The image is a function of the scene and the seed alone: the same bits with 1 thread and
//! with 2, and crops rendered separately (as on a farm) merge into exactly the full render,
//! for every integrator (brute with indirect VPLs on the full-GI Cornell box, so the parallel
//! generation of the light paths is covered too; lightcuts and mdlc with their cut-size
//! AOV). Runs the binary, as a farm would; and, in-process, the same bits from rayon pools
//! of one and two threads and from a two-thread pool whose second worker starts late, so the
//! tiles are taken in another order by other threads (never more threads than cores).

mod common;

use std::path::Path;

use shadecut::render::film::exr::{ExrImage, read};
use shadecut::render::film::{Aov, Film, Window};
use shadecut::render::job::{JobOptions, render as render_job};
use shadecut::render::scene::{IntegratorKind, Overrides, Scene};
use shadecut::render::stats::Stats;

/// Small, fast versions of the Cornell scenes.
fn small(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = ["--set", "render.width=32", "--set", "render.height=32", "-q"].iter().map(|s| s.to_string()).collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn render(dir: &Path, scene: &str, out: &str, args: &[String]) -> ExrImage {
    let scene = common::root().join(scene).display().to_string();
    let mut all: Vec<&str> = vec!["render", &scene, "-o", out];
    all.extend(args.iter().map(|s| s.as_str()));
    let (code, stdout, stderr) = common::run_shadecut_in(dir, &all);
    assert_eq!(code, 0, "shadecut {all:?} failed:\n{stdout}\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    read(&dir.join(out)).unwrap_or_else(|e| panic!("{e}"))
}

/// Every channel, bit for bit.
fn assert_same_bits(a: &ExrImage, b: &ExrImage, what: &str) {
    assert_eq!((a.width, a.height, a.window), (b.width, b.height, b.window), "{what}: windows");
    let names = |x: &ExrImage| x.channels.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}: channels");
    for ((name, x), (_, y)) in a.channels.iter().zip(&b.channels) {
        assert_eq!(x.len(), y.len(), "{what}: channel {name} size");
        let differ = x.iter().zip(y).filter(|(p, q)| p.to_bits() != q.to_bits()).count();
        assert_eq!(differ, 0, "{what}: {differ} values of channel {name} differ");
    }
}

/// Crops that do not line up with the 16-pixel tiles, covering the 32x32 image once.
const CROPS: [(u32, u32, u32, u32); 4] = [(0, 0, 13, 19), (13, 0, 32, 19), (0, 19, 13, 32), (13, 19, 32, 32)];

fn threads_and_crops(name: &str, scene: &str, args: &[String]) {
    let dir = common::render_temp_dir(name);
    let with = |extra: &[&str]| -> Vec<String> { args.iter().cloned().chain(extra.iter().map(|s| s.to_string())).collect() };
    let one = render(&dir, scene, "t1.exr", &with(&["--threads", "1"]));
    let two = render(&dir, scene, "t2.exr", &with(&["--threads", "2"]));
    assert_eq!((one.width, one.height, one.window), (32, 32, Window::full(32, 32)));
    let rgb = one.channel("R").unwrap();
    assert!(rgb.iter().any(|&r| r > 0.0) && rgb.iter().all(|r| r.is_finite()), "{name}: an empty or non-finite image");
    assert_same_bits(&one, &two, &format!("{name}: --threads 1 vs 2"));
    assert_eq!(std::fs::read(dir.join("t1.exr")).unwrap(), std::fs::read(dir.join("t2.exr")).unwrap(), "{name}: the EXR files differ");

    // Another seed gives another image (the comparison above can fail).
    let other = render(&dir, scene, "seed.exr", &with(&["--seed", "1"]));
    assert_ne!(other.channel("R"), one.channel("R"), "{name}: --seed changes nothing");

    // Crops: each EXR has the full image as display window and the crop as data window.
    let mut files = Vec::new();
    for (k, &(x0, y0, x1, y1)) in CROPS.iter().enumerate() {
        let out = format!("crop{k}.exr");
        let crop = format!("{x0},{y0},{x1},{y1}");
        let threads = if k % 2 == 0 { "1" } else { "2" };
        let img = render(&dir, scene, &out, &with(&["--crop", &crop, "--threads", threads]));
        assert_eq!((img.width, img.height), (32, 32), "{name}: crop {crop}: display window");
        assert_eq!(img.window, Window { x0, y0, x1, y1 }, "{name}: crop {crop}: data window");
        assert_eq!(img.channel("R").unwrap().len(), ((x1 - x0) * (y1 - y0)) as usize);
        // The crop is the full render's pixels, bit for bit.
        let full_r = one.channel("R").unwrap();
        for (i, v) in img.channel("R").unwrap().iter().enumerate() {
            let (x, y) = (x0 + i as u32 % (x1 - x0), y0 + i as u32 / (x1 - x0));
            assert_eq!(v.to_bits(), full_r[(y * 32 + x) as usize].to_bits(), "{name}: crop {crop}: pixel ({x}, {y})");
        }
        let png = dir.join(&out).with_extension("png");
        assert!(png.is_file(), "{name}: no PNG preview beside {out}");
        files.push(out);
    }
    let mut merge: Vec<&str> = vec!["merge"];
    merge.extend(files.iter().map(|s| s.as_str()));
    merge.extend(["-o", "merged.exr"]);
    let (code, out, err) = common::run_shadecut_in(&dir, &merge);
    assert_eq!(code, 0, "merge failed:\n{out}\n{err}");
    let merged = read(&dir.join("merged.exr")).unwrap_or_else(|e| panic!("{e}"));
    assert_same_bits(&merged, &one, &format!("{name}: merged crops vs the full render"));
    assert!(dir.join("merged.png").is_file());

    // Merging refuses overlapping or incomplete sets of crops.
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "crop0.exr", "crop1.exr", "crop2.exr", "-o", "bad.exr"]);
    assert_ne!(code, 0);
    assert!(err.contains("in none of the crops") && !err.contains("panicked"), "{err}");
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "crop0.exr", "crop1.exr", "crop2.exr", "crop3.exr", "crop0.exr", "-o", "bad.exr"]);
    assert_ne!(code, 0);
    assert!(err.contains("also in another crop") && !err.contains("panicked"), "{err}");
}

#[test]
fn path_tracer_is_deterministic_across_threads_and_crops() {
    // Full GI (paths of many bounces, Russian roulette) and AOVs, so merge carries them too.
    threads_and_crops("det-path", "scenes/cornell.toml", &small(&["--integrator", "path", "--spp", "4", "--aov", "albedo,normal,depth,nan"]));
}

#[test]
fn brute_with_indirect_vpls_is_deterministic_across_threads_and_crops() {
    let args = small(&["--integrator", "brute", "--spp", "1", "--set", "vpl.direct=400", "--set", "vpl.indirect=2000", "--aov", "position"]);
    threads_and_crops("det-brute", "scenes/cornell.toml", &args);
    // The light paths did run: indirect VPLs exist.
    let dir = common::render_temp_dir("det-brute-stats");
    let with_stats: Vec<String> = args.iter().cloned().chain(["--stats".to_string(), "s.json".to_string()]).collect();
    render(&dir, "scenes/cornell.toml", "s.exr", &with_stats);
    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    let indirect = stats["counts"]["vpls_indirect"].as_u64().unwrap();
    assert!(indirect > 500, "{indirect} indirect VPLs from 2000 light paths");
}

#[test]
fn lightcuts_and_mdlc_are_deterministic_across_threads_and_crops() {
    let vpls = ["--set", "vpl.direct=500", "--set", "vpl.indirect=1500", "--aov", "cutsize"];
    let lightcuts: Vec<&str> = ["--integrator", "lightcuts", "--spp", "1"].into_iter().chain(vpls).collect();
    threads_and_crops("det-lightcuts", "scenes/cornell.toml", &small(&lightcuts));
    // Depth of field and 4 eye rays: gather trees, per-light gather representatives, s3.
    let mdlc: Vec<&str> = ["--integrator", "mdlc", "--spp", "4"].into_iter().chain(vpls).collect();
    threads_and_crops("det-mdlc", "scenes/tableau-dof.toml", &small(&mdlc));
}

#[test]
fn per_pixel_representatives_and_the_spread_rule_are_deterministic_across_threads_and_crops() {
    // Lightcuts draws per eye ray (2 eye rays), mdlc per pixel and per gather split.
    let vpls = ["--set", "vpl.direct=500", "--set", "vpl.indirect=1500", "--set", "lightcuts.representatives=pixel", "--set", "lightcuts.spread=4", "--aov", "cutsize"];
    let lightcuts: Vec<&str> = ["--integrator", "lightcuts", "--spp", "2"].into_iter().chain(vpls).collect();
    threads_and_crops("det-lightcuts-pixel", "scenes/cornell.toml", &small(&lightcuts));
    let mdlc: Vec<&str> = ["--integrator", "mdlc", "--spp", "4"].into_iter().chain(vpls).collect();
    threads_and_crops("det-mdlc-pixel", "scenes/tableau-dof.toml", &small(&mdlc));
}

#[test]
fn depth_of_field_is_deterministic_across_threads() {
    let dir = common::render_temp_dir("det-lens");
    let args = small(&["--spp", "2", "--set", "camera.aperture=0.1", "--set", "render.indirect=false"]);
    let with = |t: &str| -> Vec<String> { args.iter().cloned().chain(["--threads".to_string(), t.to_string()]).collect() };
    let one = render(&dir, "scenes/cornell-direct.toml", "a.exr", &with("1"));
    let two = render(&dir, "scenes/cornell-direct.toml", "b.exr", &with("2"));
    assert_same_bits(&one, &two, "thin lens: --threads 1 vs 2");
}

#[test]
fn merge_refuses_crops_of_different_images() {
    let dir = common::render_temp_dir("det-merge-bad");
    let base = small(&["--spp", "1"]);
    let with = |extra: &[&str]| -> Vec<String> { base.iter().cloned().chain(extra.iter().map(|s| s.to_string())).collect() };
    render(&dir, "scenes/cornell-direct.toml", "left.exr", &with(&["--crop", "0,0,16,32"]));
    render(&dir, "scenes/cornell-direct.toml", "right.exr", &with(&["--crop", "16,0,32,32"]));
    render(&dir, "scenes/cornell-direct.toml", "right-aov.exr", &with(&["--crop", "16,0,32,32", "--aov", "depth"]));
    render(&dir, "scenes/cornell-direct.toml", "small.exr", &with(&["--set", "render.width=24", "--crop", "16,0,24,32"]));
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "left.exr", "right.exr", "-o", "ok.exr"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "left.exr", "right-aov.exr", "-o", "bad.exr"]);
    assert_ne!(code, 0);
    assert!(err.contains("right-aov.exr") && err.contains("channels differ") && !err.contains("panicked"), "{err}");
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "left.exr", "small.exr", "-o", "bad.exr"]);
    assert_ne!(code, 0);
    assert!(err.contains("small.exr") && err.contains("24x32") && !err.contains("panicked"), "{err}");
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "left.exr", "missing.exr", "-o", "bad.exr"]);
    assert_ne!(code, 0);
    assert!(err.contains("missing.exr") && !err.contains("panicked"), "{err}");
    assert!(!dir.join("bad.exr").exists(), "a failed merge wrote its output");
}

/// Renders `scene` with `kind` on `pool`; with `late_start`, one of the pool's workers is
/// first kept busy for a moment, so the other takes the first tiles and the VPL work.
fn render_on(pool: &rayon::ThreadPool, late_start: bool, scene: &mut Scene, kind: IntegratorKind) -> (Film, Stats) {
    scene.render.integrator = kind;
    if late_start {
        pool.spawn(|| std::thread::sleep(std::time::Duration::from_millis(50)));
    }
    let mut stats = Stats::default();
    let window = Window::full(scene.render.width, scene.render.height);
    let film = pool.install(|| render_job(scene, window, &[Aov::CutSize], &JobOptions::default(), &|_, _| {}, &mut stats)).unwrap_or_else(|e| panic!("{e}"));
    (film, stats)
}

fn film_bits(f: &Film) -> Vec<u32> {
    let aovs = f.aovs.iter().flat_map(|(_, chans)| chans.iter().flatten().copied());
    f.rgb.iter().flat_map(|c| c.to_array()).chain(aovs).map(f32::to_bits).collect()
}

#[test]
fn rayon_pools_of_one_and_two_threads_and_a_late_worker_give_the_same_bits() {
    let pool = |n: usize| rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("a rayon pool");
    let (one, two) = (pool(1), pool(2));
    let cases = [("scenes/cornell.toml", IntegratorKind::Lightcuts, 1), ("scenes/cornell.toml", IntegratorKind::Path, 2), ("scenes/tableau-dof.toml", IntegratorKind::Mdlc, 4)];
    for (file, kind, spp) in cases {
        let set = [("render.width", "40"), ("render.height", "24"), ("vpl.direct", "300"), ("vpl.indirect", "900")].map(|(k, v)| (k.to_string(), v.to_string())).to_vec();
        let overrides = Overrides { set, spp: Some(spp), ..Overrides::default() };
        let mut scene = Scene::load(&common::root().join(file), &overrides, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
        let what = format!("{file} {}", kind.name());
        let (reference, ref_stats) = render_on(&one, false, &mut scene, kind);
        assert!(reference.rgb.iter().any(|c| c.x > 0.0), "{what}: an empty image");
        for (name, pool, late) in [("2 threads", &two, false), ("2 threads, one late", &two, true), ("1 thread again", &one, false)] {
            let (film, stats) = render_on(pool, late, &mut scene, kind);
            let differ = film_bits(&film).iter().zip(film_bits(&reference)).filter(|(a, b)| **a != *b).count();
            assert_eq!(differ, 0, "{what}: {name}: {differ} values differ from 1 thread");
            assert_eq!(stats.counts, ref_stats.counts, "{what}: {name}: the counts differ");
        }
    }
}
