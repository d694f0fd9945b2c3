//! `shadecut sweep --vary KEY=V1,V2,...`: the convergence sweep, one render per value of a
//! scene key beside the path tracer at equal time, on a tiny direct-light Cornell box.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

const SMALL: [&str; 6] = ["--set", "render.width=16", "--set", "render.height=16", "--threads", "2"];

fn shadecut(args: &[&str], extra: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shadecut")).current_dir(common::root()).args(args).args(extra).output().expect("the shadecut binary runs")
}

/// The CSV as (header, rows).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let header = lines.next().expect("a header");
    (header, lines.collect())
}

fn column<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    &row[i]
}

#[test]
fn each_value_is_rendered_beside_path_at_equal_time_against_a_rendered_reference() {
    let dir = fresh_dir("convergence");
    let out = shadecut(&[&["sweep", "scenes/cornell-direct.toml", "--integrator", "brute", "--vary", "vpl.direct=2,2000", "--spp", "8", "--reference-spp", "64", "-q"][..], &SMALL].concat(), &["-o".as_ref(), dir.as_os_str()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (header, rows) = read_csv(&dir.join("sweep.csv"));
    let order: Vec<(&str, String)> = rows.iter().map(|r| (column(&header, r, "integrator"), column(&header, r, "setting").split('=').next().unwrap_or("").to_string())).collect();
    assert_eq!(order, [("brute", "vpl.direct".into()), ("path", "spp".into()), ("brute", "vpl.direct".into()), ("path", "spp".into())]);
    let number = |r: &[String], name: &str| -> f64 { column(&header, r, name).parse().unwrap_or_else(|_| panic!("{name} in {r:?}")) };
    for r in &rows {
        let (rmse, net) = (number(r, "rmse"), number(r, "net_rmse"));
        assert!(rmse > 0.0 && net >= 0.0 && net < rmse, "the reference's noise is taken out of the RMSE: {r:?}");
        assert!(number(r, "total_seconds") > 0.0 && number(r, "spp") >= 1.0, "{r:?}");
    }
    // More VPLs: less error (the VPL approximation converges to the path reference; the
    // RMSE is mostly the light's edge at 8 spp, which VPLs do not change).
    assert!(number(&rows[2], "mean_relative_error") < number(&rows[0], "mean_relative_error"), "{rows:?}");
    for (k, r) in rows.iter().enumerate() {
        let speedup = column(&header, r, "equal_error_speedup");
        assert_eq!(speedup.is_empty(), k % 2 == 1, "only swept rows have an equal-error speed-up: {r:?}");
    }
    for exr in ["reference.exr", "brute-vpl.direct=2.exr", "path-beside-vpl.direct=2.exr", "brute-vpl.direct=2000.exr", "path-beside-vpl.direct=2000.exr", "sweep.md", "sweep.png"] {
        assert!(dir.join(exr).is_file(), "{exr} was not written");
    }
    let md = std::fs::read_to_string(dir.join("sweep.md")).expect("sweep.md");
    assert!(md.contains("two halves") && md.contains("net RMSE"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// With the reference a render of the same settings and seed, the swept row's error is 0
/// exactly (renders are deterministic), and there is no speed-up to report.
#[test]
fn a_given_reference_equal_to_the_render_has_no_error() {
    let dir = fresh_dir("convergence-given");
    std::fs::create_dir_all(&dir).expect("mkdir");
    let reference = dir.join("ref.exr");
    let out = shadecut(&[&["render", "scenes/cornell-direct.toml", "--integrator", "brute", "--spp", "2", "--set", "vpl.direct=50", "-q"][..], &SMALL].concat(), &["-o".as_ref(), reference.as_os_str()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let sweep_dir = dir.join("sweep");
    let out = shadecut(
        &[&["sweep", "scenes/cornell-direct.toml", "--integrator", "brute", "--vary", "vpl.direct=50", "--spp", "2", "--no-equal-time", "--no-warm-up", "-q"][..], &SMALL].concat(),
        &["--reference".as_ref(), reference.as_os_str(), "-o".as_ref(), sweep_dir.as_os_str()],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (header, rows) = read_csv(&sweep_dir.join("sweep.csv"));
    assert_eq!(rows.len(), 1, "no path rows with --no-equal-time: {rows:?}");
    for name in ["rmse", "net_rmse", "block_max_relative_error"] {
        assert_eq!(column(&header, &rows[0], name), "0", "{name}: {:?}", rows[0]);
    }
    assert_eq!(column(&header, &rows[0], "equal_error_speedup"), "");
    assert!(!sweep_dir.join("reference.exr").exists(), "a given reference is not rendered");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_convergence_sweeps_are_refused_before_rendering() {
    let dir = fresh_dir("convergence-bad");
    let cases: [(&[&str], &str); 7] = [
        (&["--integrator", "brute,lightcuts", "--vary", "vpl.direct=10"], "one --integrator"),
        (&["--integrator", "brute", "--vary", "vpl.direct=10", "--errors", "0.01"], "--errors belongs to the threshold sweep"),
        (&["--integrator", "path", "--vary", "render.spp=1,2"], "no other path render"),
        (&["--integrator", "brute", "--vary", "vpl.direct=../../x"], "only letters, digits"),
        (&["--integrator", "brute", "--vary", "vpl.direct=10,,20"], "no empty value"),
        (&["--integrator", "brute", "--vary", "vpl.direct=10", "--reference-spp", "0"], "at least 1 sample"),
        (&["--integrator", "brute", "--vary", "vpl.direct=ten"], "vpl.direct"),
    ];
    for (args, expected) in cases {
        let out = shadecut(&[&["sweep", "scenes/cornell-direct.toml", "-q"][..], args, &SMALL].concat(), &["-o".as_ref(), dir.as_os_str()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.contains(expected), "{args:?}: expected `{expected}` in:\n{stderr}");
        assert!(!dir.join("sweep.csv").exists(), "{args:?} wrote a report");
    }
    // The threshold sweep's own flags stay its own.
    let out = shadecut(&[&["sweep", "scenes/cornell-direct.toml", "--no-equal-time", "-q"][..], &SMALL].concat(), &["-o".as_ref(), dir.as_os_str()]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--no-equal-time belongs to the convergence sweep"));
}

#[test]
fn duplicate_values_a_zero_block_and_too_many_samples_are_refused() {
    // `--vary vpl.direct=10,20,10` was refused as one EXR overwriting another, `--block 0`
    // became 1 without a word, and the path reference took more than 2^24 samples per pixel.
    let dir = fresh_dir("convergence-flags");
    let cases: [(&[&str], &str); 5] = [
        (&["--vary", "vpl.direct=10,20,10"], "`vpl.direct=10`: duplicate value (each value of the swept key is rendered once)"),
        (&["--vary", "vpl.direct=10", "--block", "0"], "--block 0: the side of the pixel blocks whose mean error is reported must be at least 1"),
        (&["--vary", "vpl.direct=10", "--reference-spp", "16777217"], "--reference-spp 16777217: the path reference needs at least 1 sample per pixel and at most 2^24 = 16777216"),
        (&["--vary", "vpl.direct=10", "--spp", "16777217"], "--spp 16777217: more than 2^24 = 16777216 eye rays per pixel"),
        (&["--vary", "vpl.direct=10", "--floor=nan"], "--floor NaN: the reference luminance below which a pixel's relative error is not taken must be a finite number >= 0"),
    ];
    for (args, expected) in cases {
        let out = shadecut(&[&["sweep", "scenes/cornell-direct.toml", "-q", "--integrator", "brute", "--no-equal-time"][..], args, &SMALL].concat(), &["-o".as_ref(), dir.as_os_str()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(expected) && !stderr.contains("overwrite"), "{args:?}: expected `{expected}` in:\n{stderr}");
        assert!(!dir.join("sweep.csv").exists(), "{args:?} wrote a report");
    }
}

#[test]
fn keys_that_change_the_image_size_or_that_the_sweep_sets_are_refused() {
    // `--vary render.width=8,16` panicked comparing images of two sizes; `render.integrator`
    // under `--integrator photon` rendered photon at every value, labelled otherwise.
    let dir = fresh_dir("convergence-keys");
    let cases: [(&[&str], &str); 4] = [
        (&["--integrator", "brute", "--vary", "render.width=8,16"], "`render.width` changes the image size"),
        (&["--integrator", "brute", "--vary", "render.height=8,16"], "`render.height` changes the image size"),
        (&["--integrator", "photon", "--vary", "render.integrator=path,brute"], "`render.integrator` is set by the sweep"),
        (&["--integrator", "brute", "--spp", "2", "--vary", "render.spp=1,4"], "`render.spp` is set by --spp"),
    ];
    for (args, expected) in cases {
        let out = shadecut(&[&["sweep", "scenes/cornell-direct.toml", "-q", "--reference-spp", "2", "--no-equal-time"][..], args, &SMALL].concat(), &["-o".as_ref(), dir.as_os_str()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: expected `{expected}` in:\n{stderr}");
        assert!(!dir.join("sweep.csv").exists(), "{args:?} wrote a report");
    }
}
