//! `shadecut sweep`: the accuracy/time table, its CSV and its plot, on a tiny Cornell box.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn field<'a>(header: &[&str], row: &[&'a str], name: &str) -> &'a str {
    let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    row[i]
}

/// `shadecut sweep` of a 24x24 direct-light Cornell box into a fresh directory named after
/// `name`; asserts success and returns the directory and the table it printed.
fn sweep_small_cornell(name: &str, integrators: &str, errors: &str, spp: &str) -> (PathBuf, String) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_shadecut"))
        .current_dir(common::root())
        .args(["sweep", "scenes/cornell-direct.toml", "--integrator", integrators, "--errors", errors, "--spp", spp])
        .args(["--set", "render.width=24", "--set", "render.height=24", "--set", "vpl.direct=500", "-q", "-o"])
        .arg(&dir)
        .output()
        .expect("the shadecut binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "sweep failed: {}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    (dir, stdout)
}

#[test]
fn sweep_writes_table_csv_and_plot() {
    let (dir, stdout) = sweep_small_cornell("sweep", "lightcuts", "0.01,0.1", "1");
    assert!(stdout.contains("| integrator | error threshold |"), "the table goes to stdout:\n{stdout}");
    assert_eq!(stdout.lines().filter(|l| l.starts_with("| lightcuts |")).count(), 2, "{stdout}");

    let csv = std::fs::read_to_string(dir.join("sweep.csv")).expect("sweep.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "brute and one row per threshold:\n{csv}");
    for row in &rows {
        assert_eq!(row.len(), header.len(), "{row:?}");
        for name in ["rmse", "mean_relative_error", "fraction_above_threshold", "render_seconds"] {
            let v: f64 = field(&header, row, name).parse().unwrap_or_else(|_| panic!("{name} in {row:?}"));
            assert!(v.is_finite() && v >= 0.0, "{name} = {v} in {row:?}");
        }
    }
    let brute = rows.iter().find(|r| field(&header, r, "integrator") == "brute").expect("a brute row");
    for name in ["rmse", "mean_relative_error", "fraction_above_threshold"] {
        assert_eq!(field(&header, brute, name).parse::<f64>().unwrap(), 0.0, "brute against itself: {name}");
    }
    assert_eq!(field(&header, brute, "error_threshold"), "");
    let mut cuts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| field(&header, r, "integrator") == "lightcuts")
        .map(|r| (field(&header, r, "error_threshold").parse().unwrap(), field(&header, r, "cut_size_mean").parse().unwrap()))
        .collect();
    cuts.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    assert_eq!(cuts.iter().map(|c| c.0).collect::<Vec<_>>(), vec![0.01, 0.1]);
    for w in cuts.windows(2) {
        assert!(w[1].1 <= w[0].1, "error {} has a larger mean cut ({}) than error {} ({})", w[1].0, w[1].1, w[0].0, w[0].1);
        assert!(w[0].1 >= 1.0);
    }

    let md = std::fs::read_to_string(dir.join("sweep.md")).expect("sweep.md");
    assert!(md.contains("| brute | — |"), "{md}");
    for exr in ["brute.exr", "lightcuts-0.01.exr", "lightcuts-0.1.exr"] {
        assert!(dir.join(exr).is_file(), "{exr} was not written");
    }

    let file = std::fs::File::open(dir.join("sweep.png")).expect("sweep.png");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("a PNG header");
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("the PNG decodes");
    assert!((400..=4000).contains(&info.width) && (300..=4000).contains(&info.height), "{}x{}", info.width, info.height);
    let pixels = &buf[..info.buffer_size()];
    let dark = pixels.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count();
    assert!(dark > 500, "the plot has axes and text ({dark} dark pixels)");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_rejects_an_integrator_without_a_threshold() {
    let out = Command::new(env!("CARGO_BIN_EXE_shadecut")).current_dir(common::root()).args(["sweep", "scenes/cornell-direct.toml", "--integrator", "path"]).output().expect("runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected lightcuts"));
}

#[test]
fn sweep_refuses_duplicate_thresholds_and_meaningless_metric_flags_before_rendering() {
    // `--errors 0.01,0.01` was refused as one EXR overwriting the other; `--threshold nan`,
    // `--threshold -1` and `--floor -1` were taken; `--spp` above 2^24 drew repeated rays.
    let dir = std::env::temp_dir().join(format!("shadecut-sweep-bad-{}", std::process::id()));
    let cases: [(&[&str], &str); 6] = [
        (&["--errors", "0.01,0.02,0.01"], "error threshold 0.01: duplicate value (each threshold is rendered once)"),
        (&["--errors", "0.01,inf"], "error threshold inf: must be a finite number >= 0"),
        (&["--threshold=nan"], "--threshold NaN: the relative error above which a pixel counts as off must be a finite number >= 0"),
        (&["--threshold=-1"], "--threshold -1: the relative error above which a pixel counts as off must be a finite number >= 0"),
        (&["--floor=-1"], "--floor -1: the reference luminance below which a pixel's relative error is not taken must be a finite number >= 0"),
        (&["--spp", "16777217"], "--spp 16777217: more than 2^24 = 16777216 eye rays per pixel"),
    ];
    for (args, expected) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_shadecut")).current_dir(common::root()).args(["sweep", "scenes/cornell-direct.toml", "-q", "--set", "render.width=8", "--set", "render.height=8", "-o"]).arg(&dir).args(args).output().expect("runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(expected) && !stderr.contains("overwrite"), "{args:?}: expected `{expected}` in:\n{stderr}");
        assert!(!dir.join("sweep.csv").exists() && !dir.join("brute.exr").exists(), "{args:?} rendered");
    }
}

/// The CSV's header and rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let header = lines.next().expect("a header");
    (header, lines.collect())
}

#[test]
fn sweep_compares_lightcuts_and_mdlc() {
    let (dir, stdout) = sweep_small_cornell("sweep-mdlc", "lightcuts,mdlc", "0.001,0.2", "4");
    let table: Vec<(&str, &str)> = stdout.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| integrator")).map(|l| {
        let mut cells = l.split('|').skip(1).map(str::trim);
        (cells.next().unwrap_or(""), cells.next().unwrap_or(""))
    }).collect();
    assert_eq!(table, [("brute", "—"), ("lightcuts", "0.001"), ("lightcuts", "0.2"), ("mdlc", "0.001"), ("mdlc", "0.2")], "brute, then each integrator at each threshold:\n{stdout}");

    let (header, rows) = read_csv(&dir.join("sweep.csv"));
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<&str>> = rows.iter().map(|r| r.iter().map(String::as_str).collect()).collect();
    let order: Vec<(&str, &str)> = rows.iter().map(|r| (field(&header, r, "integrator"), field(&header, r, "error_threshold"))).collect();
    assert_eq!(order, [("brute", ""), ("lightcuts", "0.001"), ("lightcuts", "0.2"), ("mdlc", "0.001"), ("mdlc", "0.2")]);
    let number = |r: &[&str], name: &str| -> f64 { field(&header, r, name).parse().unwrap_or_else(|_| panic!("{name} in {r:?}")) };
    for kind in ["lightcuts", "mdlc"] {
        let [fine, coarse] = [1, 2].map(|i| if kind == "lightcuts" { &rows[i] } else { &rows[i + 2] });
        for r in [fine, coarse] {
            assert!(number(r, "cut_size_mean") >= 1.0, "{kind} has cut sizes: {r:?}");
            assert!(number(r, "render_seconds") > 0.0, "{r:?}");
        }
        for name in ["rmse", "mean_relative_error"] {
            let (f, c) = (number(fine, name), number(coarse, name));
            assert!(f < c, "{kind}: {name} at threshold 0.001 ({f}) is not below the one at 0.2 ({c})");
            assert!(c > 0.0 && c < 1.0, "{kind}: {name} at 0.2 is {c}");
        }
    }

    let md = std::fs::read_to_string(dir.join("sweep.md")).expect("sweep.md");
    assert!(md.starts_with("# Lightcuts and multidimensional lightcuts (mdlc) accuracy/time sweep"), "{md}");
    assert!(md.contains("`render mdlc`") && md.contains("pairs per pixel"), "{md}");
    for exr in ["brute.exr", "lightcuts-0.001.exr", "lightcuts-0.2.exr", "mdlc-0.001.exr", "mdlc-0.2.exr"] {
        assert!(dir.join(exr).is_file(), "{exr} was not written");
    }

    let file = std::fs::File::open(dir.join("sweep.png")).expect("sweep.png");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("a PNG header");
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("the PNG decodes");
    let pixels = &buf[..info.buffer_size()];
    let count = |rgb: [u8; 3]| pixels.chunks(3).filter(|p| **p == rgb).count();
    // Each integrator's RMSE line and markers in its own colour (lightcuts blue, mdlc green).
    assert!(count([31, 119, 180]) > 100 && count([44, 160, 44]) > 100, "lightcuts {} and mdlc {} RMSE pixels", count([31, 119, 180]), count([44, 160, 44]));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_rejects_a_list_with_an_integrator_without_a_threshold() {
    let out = Command::new(env!("CARGO_BIN_EXE_shadecut")).current_dir(common::root()).args(["sweep", "scenes/cornell-direct.toml", "--integrator", "lightcuts,path"]).output().expect("runs");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("`path` has no error threshold") && stderr.contains("expected lightcuts or mdlc"), "{stderr}");
}

#[test]
fn run_sweep_refuses_integrators_it_cannot_sweep() {
    use shadecut::render::scene::{IntegratorKind, Overrides, Scene};
    use shadecut::render::stats::Stats;
    use shadecut::render::sweep::{SweepOptions, run_sweep};
    let set = vec![("render.width".to_string(), "4".to_string()), ("render.height".to_string(), "4".to_string())];
    let mut scene = Scene::load(&common::root().join("scenes/cornell-direct.toml"), &Overrides { set, ..Overrides::default() }, &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    let before = scene.render.integrator;
    for (integrators, expected) in [(vec![], "no integrator to sweep"), (vec![IntegratorKind::Mdlc, IntegratorKind::Brute], "`brute` has no error threshold"), (vec![IntegratorKind::Mdlc, IntegratorKind::Mdlc], "listed twice")] {
        let options = SweepOptions { integrators: integrators.clone(), warm_up: false, ..SweepOptions::default() };
        match run_sweep(&mut scene, &options, &|_| {}, &|_, _| {}) {
            Ok(_) => panic!("{integrators:?} was swept"),
            Err(e) => assert!(e.to_string().contains(expected), "{integrators:?}: {e}"),
        }
        assert_eq!(scene.render.integrator, before);
    }
}
