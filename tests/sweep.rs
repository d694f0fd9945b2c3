//! `shadecut sweep`: the accuracy/time table, its CSV and its plot, on a tiny Cornell box.

mod common;

use std::path::Path;
use std::process::Command;

fn field<'a>(header: &[&str], row: &[&'a str], name: &str) -> &'a str {
    let i = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    row[i]
}

#[test]
fn sweep_writes_table_csv_and_plot() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_shadecut"))
        .current_dir(common::root())
        .args(["sweep", "scenes/cornell-direct.toml", "--integrator", "lightcuts", "--errors", "0.01,0.1", "--spp", "1"])
        .args(["--set", "render.width=24", "--set", "render.height=24", "--set", "vpl.direct=500", "-q", "-o"])
        .arg(&dir)
        .output()
        .expect("the shadecut binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "sweep failed: {}\n{stdout}", String::from_utf8_lossy(&out.stderr));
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
