//! The `check`, `eval` and `compare` command-line contract that other tools rely on, and the
//! `progress NN%` lines `render` prints and the `render --list-inputs` listing, for farms.

mod common;

use std::io::Write;
use std::process::{Command, Stdio};

fn shadecut(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_shadecut"))
        .args(args)
        .current_dir(common::root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the shadecut binary runs");
    if let Some(mut input) = child.stdin.take() {
        input.write_all(stdin.as_bytes()).expect("stdin accepts input");
    }
    let out = child.wait_with_output().expect("shadecut finishes");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn check_accepts_a_library_shader() {
    let (code, out, err) = shadecut(&["check", "shaders/diffuse.sl"], "");
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty());
}

#[test]
fn check_rejects_a_bad_shader_with_location() {
    let dir = std::env::temp_dir().join(format!("shadecut-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.sl");
    std::fs::write(&path, "color f()\n{\n    return color(x);\n}\n").unwrap();
    let (code, _, err) = shadecut(&["check", path.to_str().unwrap()], "");
    assert_eq!(code, 1);
    assert!(err.contains("bad.sl:3:18: error: unknown name `x`"), "{err}");
    assert!(err.contains("return color(x);"), "the source line is shown: {err}");
}

#[test]
fn check_reports_non_utf8_with_location() {
    let dir = std::env::temp_dir().join(format!("shadecut-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.sl");
    std::fs::write(&path, b"color f()\n{\n    // caf\xe9\n    return color(1);\n}\n").unwrap();
    let (code, _, err) = shadecut(&["check", path.to_str().unwrap()], "");
    assert_eq!(code, 1);
    assert!(err.contains("latin1.sl:3:11: error: invalid UTF-8 byte 0xe9"), "{err}");
}

#[test]
fn emit_prints_each_stage() {
    for (emit, marker) in [("ast", "functions"), ("ssa", "[s1]"), ("s2", "interval"), ("s3", "box")] {
        let (code, out, err) = shadecut(&["check", "shaders/phong.sl", "--emit", emit], "");
        assert_eq!(code, 0, "{err}");
        assert!(out.contains(marker), "--emit {emit} lacks {marker}:\n{out}");
    }
}

#[test]
fn eval_point_uses_defaults_and_set() {
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl", "--set", "Kd=0.2,0.5,0.7"], "{\"variant\": \"point\"}\n{}\n");
    assert_eq!(code, 0, "{err}");
    // Defaults: N = L = +z, so the value is Kd / PI, computed in binary32.
    let expected = [0.2f32, 0.5, 0.7].map(|k| k * 1.0 / std::f32::consts::PI);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2);
    for line in lines {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let got: Vec<f32> = v["value"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
        assert_eq!(got, expected, "{line}");
    }
}

#[test]
fn eval_bounds_contain_the_point_value() {
    let input = "{\"variant\": \"s2\", \"L\": [[-0.1, 0.1], [-0.1, 0.1], [0.9, 1.0]]}\n{\"variant\": \"point\", \"L\": [0.05, -0.05, 0.95]}\n";
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl"], input);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let lo: Vec<f64> = lines[0]["lo"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let hi: Vec<f64> = lines[0]["hi"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let v: Vec<f64> = lines[1]["value"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for c in 0..3 {
        assert!(lo[c] <= v[c] && v[c] <= hi[c], "{lo:?} {v:?} {hi:?}");
        assert!(lo[c] < hi[c]);
    }
}

#[test]
fn eval_reads_and_writes_non_finite_numbers_as_strings() {
    // (A non-finite `--set` is refused, as in scenes: the infinities come in through L.)
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl"], "{\"L\": [0, 0, \"inf\"]}\n{\"L\": [0, 0, \"-inf\"]}\n");
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    // dot(N, L) = inf: Kd * inf / PI is inf.
    assert_eq!(lines[0], "{\"value\": [\"inf\", \"inf\", \"inf\"]}");
    // dot(N, L) = -inf, so max(dot, 0) = 0.
    assert_eq!(lines[1], "{\"value\": [0, 0, 0]}");
    // With Kd = 0, 0 * inf is NaN.
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl", "--set", "Kd=0"], "{\"L\": [0, 0, \"inf\"]}\n");
    assert_eq!(code, 0, "{err}");
    assert_eq!(out, "{\"value\": [\"nan\", \"nan\", \"nan\"]}\n");
}

/// The decimal significand digits (no leading or trailing zeros) and the power of ten of the
/// last one: `"0.0250"` is `("25", -3)`, `"1.5e-30"` is `("15", -31)`.
fn significand(text: &str) -> (String, i32) {
    let text = text.trim_start_matches('-');
    let (mantissa, exp) = match text.split_once(['e', 'E']) {
        Some((m, e)) => (m, e.parse::<i32>().unwrap_or_else(|_| panic!("bad exponent in {text}"))),
        None => (text, 0),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    assert!(!frac.ends_with('0'), "{text}: a trailing zero is not shortest");
    let mut digits: String = format!("{int}{frac}").trim_start_matches('0').to_string();
    let mut exp = exp - frac.len() as i32;
    while digits.ends_with('0') {
        digits.pop();
        exp += 1;
    }
    (digits, exp)
}

/// `text` reads back as exactly `x`, and no number with one significant digit fewer does: the
/// two such numbers nearest `x` (the significand cut short, and one unit above that) both
/// read back as other floats.
fn assert_shortest_round_trip(text: &str, x: f32) {
    let back: f32 = text.parse().unwrap_or_else(|_| panic!("`{text}` is not a number"));
    assert_eq!(back.to_bits(), x.to_bits(), "`{text}` reads back as {back:?}, not {x:?}");
    let (digits, exp) = significand(text);
    if digits.len() <= 1 {
        return;
    }
    let shorter: u64 = digits[..digits.len() - 1].parse().unwrap();
    let sign = if x < 0.0 { "-" } else { "" };
    for candidate in [shorter, shorter + 1] {
        let t = format!("{sign}{candidate}e{}", exp + 1);
        let y: f32 = t.parse().unwrap();
        assert_ne!(y.to_bits(), x.to_bits(), "`{text}` is not shortest: `{t}` also reads back as {x:?}");
    }
}

#[test]
fn shortest_round_trip_check_can_fail() {
    // The check itself: a text with a digit too many, or one that reads back as another float.
    for (text, x) in [("0.10000000", 0.1f32), ("0.100000001", 0.1), ("3.14159274", std::f32::consts::PI), ("0.1", 0.2)] {
        assert!(std::panic::catch_unwind(|| assert_shortest_round_trip(text, x)).is_err(), "`{text}` passed for {x:?}");
    }
    for (text, x) in [("0.1", 0.1f32), ("3.1415927", std::f32::consts::PI), ("1e-30", 1e-30), ("100", 100.0), ("-2.5", -2.5)] {
        assert_shortest_round_trip(text, x);
    }
}

#[test]
fn eval_numbers_are_shortest_round_trip_text() {
    // Defaults N = L = +z: the value is Kd * 1 / PI in binary32, subnormals and large values too.
    for kd in [[0.1f32, 3.141_592_7, 1e-30], [1.0, 0.5, 100.0], [7e-39, 123_456.7, 0.3], [3.4e38, 2.0, 1e-45]] {
        let set = format!("Kd={},{},{}", kd[0], kd[1], kd[2]);
        let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl", "--set", &set], "{\"variant\": \"point\", \"N\": [0, 0, 1], \"L\": [0, 0, 1]}\n");
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        let values = v["value"].as_array().unwrap();
        assert_eq!(values.len(), 3, "{out}");
        for (x, k) in values.iter().zip(kd) {
            // With serde_json's arbitrary_precision, `to_string` is the text as printed.
            assert_shortest_round_trip(&x.to_string(), k * 1.0 / std::f32::consts::PI);
        }
    }
}

#[test]
fn eval_reports_malformed_lines_by_number_and_goes_on() {
    let input = "{\"L\": [0, 0, 1]}\n{\"L\": [0, 0]}\nnot json\n{\"Q\": 1}\n{\"variant\": \"s2\", \"P\": [[0, 1], [0, 1], [0, 1]]}\n{\"L\": [0, 0, 1]}\n";
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl"], input);
    assert_eq!(code, 1);
    for line in 2..=5 {
        assert!(err.contains(&format!("stdin:{line}: error:")), "line {line} not reported: {err}");
    }
    assert!(!err.contains("stdin:1:") && !err.contains("stdin:6:"), "{err}");
    assert_eq!(out.lines().count(), 6, "one output line per input line: {out}");
    assert!(out.lines().last().unwrap().starts_with("{\"value\""));
}

#[test]
fn eval_rejects_unknown_parameters() {
    let (code, _, err) = shadecut(&["eval", "shaders/diffuse.sl", "--set", "Ks=1"], "");
    assert_ne!(code, 0);
    assert!(err.contains("no parameter `Ks`") && err.contains("Kd"), "{err}");
}

#[test]
fn eval_answers_a_blank_line_with_a_blank_line() {
    // A blank line gave no output line: the answers after it moved up one line.
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl"], "{\"L\": [0, 0, 1]}\n\n   \t\n{\"L\": [0, 0, -1]}\n");
    assert_eq!(code, 0, "{err}");
    // Kd = 0.8 by default: 0.8 / PI.
    assert_eq!(out, "{\"value\": [0.2546479, 0.2546479, 0.2546479]}\n\n\n{\"value\": [0, 0, 0]}\n");
}

#[test]
fn eval_refuses_a_key_given_twice() {
    // Of duplicate keys the last won: this evaluated L = (1, 0, 0) without a word.
    let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl"], "{\"L\": [0, 0, 1]}\n{\"L\": [0, 0, 1], \"N\": [0, 0, 1], \"L\": [1, 0, 0]}\n{\"variant\": \"point\", \"\\u0076ariant\": \"s2\"}\n");
    assert_eq!(code, 1, "{out}");
    assert!(err.contains("stdin:2: error: duplicate key `L` (column 36): give each key once"), "{err}");
    // An escaped spelling of a key is the same key.
    assert!(err.contains("stdin:3: error: duplicate key `variant`"), "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "{out}");
    assert!(lines[0].starts_with("{\"value\"") && lines[1].starts_with("{\"error\":\"line 2: duplicate key `L`") && lines[2].starts_with("{\"error\":\"line 3: duplicate key `variant`"), "{out}");
}

#[test]
fn eval_refuses_a_parameter_that_is_not_finite() {
    // Scenes refuse non-finite parameters; `--set Kd=nan` and `--set exponent=1e39` (which is
    // infinite in binary32) were taken, and evaluated to NaN and inf.
    for (set, message) in [
        ("Kd=nan", "`--set Kd=nan`: nan is not finite; a parameter must be a finite number"),
        ("Kd=0.5,inf,0.5", "`--set Kd=0.5,inf,0.5`: inf is not finite; a parameter must be a finite number"),
        ("Kd=1e39", "`--set Kd=1e39`: 1e39 is not finite (it overflows binary32 to infinity: the largest is 3.4028235e38); a parameter must be a finite number"),
    ] {
        let (code, out, err) = shadecut(&["eval", "shaders/diffuse.sl", "--set", set], "{}\n");
        assert_eq!(code, 2, "{set}: {out}");
        assert!(out.is_empty() && err.contains(message), "{set}: {err}");
    }
    let (code, out, err) = shadecut(&["eval", "shaders/blinn_phong.sl", "--set", "exponent=1e39"], "{}\n");
    assert_eq!(code, 2, "{out}");
    assert!(err.contains("`--set exponent=1e39`: 1e39 is not finite (it overflows binary32"), "{err}");
    // The largest finite binary32 is a parameter.
    let (code, _, err) = shadecut(&["eval", "shaders/diffuse.sl", "--set", "Kd=3.4028235e38"], "{}\n");
    assert_eq!(code, 0, "{err}");
}

#[test]
fn eval_jit_and_interp_agree_on_the_library() {
    let input = concat!(
        "{}\n",
        "{\"L\": [0.6, 0.0, 0.8], \"N\": [0, 0, 1], \"I\": [0.3, 0.1, -0.9], \"S\": 0.3, \"T\": 0.7, \"P\": [0.5, -1.5, 2]}\n",
        "{\"L\": [0, -0, -1]}\n",
        "{\"variant\": \"s2\", \"L\": [[-0.1, 0.2], [-0.1, 0.1], [0.9, 1.0]]}\n",
        "{\"variant\": \"s2\", \"L\": [[-1, 1], [-1, 1], [-1, 1]], \"I\": [0.3, 0.1, -0.9]}\n",
        "{\"variant\": \"s3\", \"P\": [[0, 0.5], [0, 0.1], [1, 1.2]], \"L\": [[0.5, 0.7], [0, 0.1], [0.7, 0.8]], \"S\": [0.1, 0.4], \"T\": [0.6, 0.9]}\n",
        "{\"variant\": \"s3\", \"N\": [[-0.1, 0.1], [-0.1, 0.1], [0.9, 1]], \"I\": [[0.2, 0.3], [0, 0.1], [-1, -0.9]]}\n",
    );
    let files = common::shader_files(&common::root().join("shaders"));
    assert!(files.len() >= 12);
    for file in files {
        let path = file.to_str().unwrap();
        let (code_j, out_j, err_j) = shadecut(&["eval", path, "--engine", "jit"], input);
        let (code_i, out_i, err_i) = shadecut(&["eval", path, "--engine", "interp"], input);
        assert_eq!((code_j, code_i), (0, 0), "{path}: {err_j} {err_i}");
        assert_eq!(out_j.lines().count(), 7, "{path}: {out_j}");
        assert_eq!(out_j, out_i, "{path}: the JIT and the interpreter disagree");
        // The JIT is the default engine.
        let (_, out_d, _) = shadecut(&["eval", path], input);
        assert_eq!(out_d, out_j, "{path}");
    }
}

#[test]
fn check_stats_reports_every_variant() {
    let (code, out, err) = shadecut(&["check", "shaders/phong.sl", "--stats"], "");
    assert_eq!(code, 0, "{err}");
    for v in ["s1:", "s2:", "s3:"] {
        assert!(out.lines().any(|l| l.starts_with(v) && l.contains(" ms") && l.contains(" bytes")), "{out}");
    }
}

#[test]
fn check_skips_a_leading_byte_order_mark() {
    // Some editors write a UTF-8 byte-order mark first; it is not part of the program, and the
    // locations of errors count from after it.
    let dir = std::env::temp_dir().join(format!("shadecut-bom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.sl");
    std::fs::write(&good, b"\xEF\xBB\xBFcolor f(color Kd = color(0.5)) { return Kd; }\n").unwrap();
    let (code, _, err) = shadecut(&["check", good.to_str().unwrap()], "");
    assert_eq!(code, 0, "a shader after a byte-order mark compiles: {err}");
    let bad = dir.join("bad.sl");
    std::fs::write(&bad, b"\xEF\xBB\xBFcolor f()\n{\n    return color(x);\n}\n").unwrap();
    let (code, _, err) = shadecut(&["check", bad.to_str().unwrap()], "");
    assert_eq!(code, 1);
    assert!(err.contains("bad.sl:3:18: error: unknown name `x`"), "{err}");
    let (code, out, err) = shadecut(&["eval", good.to_str().unwrap()], "{\"variant\": \"point\"}\n");
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("0.5"), "{out}");
}

#[test]
fn eval_keeps_a_nan_input_as_nan() {
    // `"nan"` is accepted on input; it used to reach the shader as 0 in both engines.
    let dir = std::env::temp_dir().join(format!("shadecut-nan-in-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("returns_l.sl");
    std::fs::write(&path, "color f() { return L; }\n").unwrap();
    for engine in ["jit", "interp"] {
        let (code, out, err) = shadecut(&["eval", path.to_str().unwrap(), "--engine", engine], "{\"variant\": \"point\", \"L\": [\"nan\", 0, 1]}\n");
        assert_eq!(code, 0, "{engine}: {err}");
        assert_eq!(out.trim(), "{\"value\": [\"nan\", 0, 1]}", "{engine}");
    }
}

#[test]
fn eval_stops_at_a_line_over_the_limit_in_bounded_memory() {
    // `eval diffuse.sl < /dev/zero` (one endless line) grew without limit until the kernel
    // killed it at 24 GB.
    if !std::path::Path::new("/dev/zero").exists() {
        return;
    }
    let zero = std::fs::File::open("/dev/zero").unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_shadecut")).args(["eval", "shaders/diffuse.sl"]).current_dir(common::root()).stdin(zero).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("runs");
    let out = common::wait_within(child, 30, "eval < /dev/zero");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("stdin:1: error: the line is longer than the limit of 1048576 bytes"), "{err}");

    // Up to the limit a line is read: a good line padded to exactly 1 MiB, then the next one
    // over it by one byte stops the run, located at its own line number.
    let good = r#"{"P": [0, 0, 0], "N": [0, 0, 1], "L": [0, 0, 1], "I": [0, 0, -1]}"#;
    let padded = format!("{good}{}", " ".repeat((1 << 20) - good.len()));
    let over = format!("{good}{}", " ".repeat((1 << 20) + 1 - good.len()));
    let (code, stdout, err) = shadecut(&["eval", "shaders/diffuse.sl"], &format!("{good}\n{padded}\n{over}\n{good}\n"));
    assert_eq!(code, 1, "{err}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 3, "two results, then the error: {lines:?}");
    assert_eq!(lines[0], lines[1], "the padded line is the same input");
    assert!(lines[2].contains("line 3: longer than 1048576 bytes"), "{}", lines[2]);
    assert!(err.contains("stdin:3: error: the line is longer than the limit"), "{err}");
}

#[test]
fn a_flat_sum_of_max_chain_terms_compiles_and_evaluates_exactly() {
    // "nesting too deep: more than 256 levels" for a flat sum of 257 terms: a chain is not
    // nesting. Every partial sum of 0.5s is exact in f32, so the value is known exactly.
    let n = shadecut::lang::parser::MAX_CHAIN;
    let dir = common::render_temp_dir("flat-chain");
    let file = dir.join("chain.sl");
    std::fs::write(&file, format!("color chain(float k = 0.5)\n{{\n    float x = k{};\n    return color(x) * max(dot(N, L), 0);\n}}\n", " + k".repeat(n))).unwrap();
    let path = file.display().to_string();
    let (code, _, err) = shadecut(&["check", &path], "");
    assert_eq!(code, 0, "{err}");
    let input = r#"{"P": [0, 0, 0], "N": [0, 0, 1], "L": [0, 0, 1], "I": [0, 0, -1]}"#;
    for engine in ["jit", "interp"] {
        let (code, out, err) = shadecut(&["eval", &path, "--engine", engine], input);
        assert_eq!(code, 0, "{engine}: {err}");
        let expected = 0.5 * (n as f64 + 1.0);
        assert_eq!(out.trim(), format!("{{\"value\": [{expected}, {expected}, {expected}]}}"), "{engine}");
    }
}

#[test]
fn check_refuses_a_device_without_reading_it() {
    // `check /dev/zero` used to read until memory ran out, then up to the size limit; a device
    // is not a regular file and is refused unread, as a FIFO (issue 28, row 8). A directory is
    // named as one.
    if !std::path::Path::new("/dev/zero").exists() {
        return;
    }
    let child = Command::new(env!("CARGO_BIN_EXE_shadecut")).args(["check", "/dev/zero"]).stderr(Stdio::piped()).spawn().expect("runs");
    let out = common::wait_within(child, 30, "check /dev/zero");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("/dev/zero") && err.contains("not a regular file"), "{err}");
    let (code, _, err) = shadecut(&["check", "shaders"], "");
    assert_eq!(code, 1);
    assert!(err.contains("it is a directory"), "{err}");
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("shadecut-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes a `width x height` EXR of gray pixels.
fn write_gray(path: &std::path::Path, width: u32, height: u32, values: &[f32]) {
    let pixels: Vec<glam::Vec3> = values.iter().map(|&v| glam::Vec3::splat(v)).collect();
    write_rgb(path, width, height, &pixels);
}

#[test]
fn compare_prints_hand_computed_errors() {
    let dir = temp_dir("compare");
    let (image, reference) = (dir.join("image.exr"), dir.join("reference.exr"));
    write_gray(&image, 2, 2, &[1.1, 2.0, 0.5, 3.0]);
    write_gray(&reference, 2, 2, &[1.0, 2.0, 0.0005, 4.0]);
    let (i, r) = (image.to_str().unwrap(), reference.to_str().unwrap());
    let (code, out, err) = shadecut(&["compare", i, r], "");
    assert_eq!(code, 0, "{err}");
    // Per-channel differences 0.1, 0, 0.4995, 1: rmse = sqrt((0.01 + 0.24950025 + 1) / 4).
    // The third reference pixel (0.0005) is below the default floor 1e-3: relative errors 0.1,
    // 0 and 0.25, mean 0.116667, two of three above the default threshold 0.02. Means 6.6
    // against 7.0005: -5.7210%.
    let expected = "rmse 0.561137\nmean relative error 0.116667\npixels above 0.02 relative error 66.6667%\nmean difference R -5.7210% G -5.7210% B -5.7210%\npixels counted 3\n";
    assert_eq!(out, expected);
    let (code, out, err) = shadecut(&["compare", i, r, "--threshold", "0.2", "--floor", "1.5"], "");
    assert_eq!(code, 0, "{err}");
    // Only the references 2 and 4 are above 1.5: errors 0 and 0.25, one above 0.2.
    assert!(out.contains("mean relative error 0.125000\n") && out.contains("pixels above 0.2 relative error 50.0000%\n") && out.ends_with("pixels counted 2\n"), "{out}");
    let (code, out, _) = shadecut(&["compare", r, r], "");
    assert_eq!(code, 0);
    assert!(out.starts_with("rmse 0.000000\nmean relative error 0.000000\n"), "{out}");
}

#[test]
fn compare_fails_on_missing_or_mismatched_images() {
    let dir = temp_dir("compare-bad");
    let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
    write_gray(&a, 2, 2, &[1.0; 4]);
    write_gray(&b, 4, 1, &[1.0; 4]);
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let (code, out, err) = shadecut(&["compare", a, b], "");
    assert_eq!(code, 1, "{out}");
    assert!(out.is_empty() && err.contains("is 2x2 but") && err.contains("is 4x1"), "{err}");
    let missing = dir.join("missing.exr");
    let (code, out, err) = shadecut(&["compare", a, missing.to_str().unwrap()], "");
    assert_eq!(code, 1, "{out}");
    assert!(out.is_empty() && err.contains("missing.exr"), "{err}");
    let (code, _, _) = shadecut(&["compare", a], "");
    assert_eq!(code, 2, "a missing argument is a usage error");
}

/// Writes a `width x height` EXR of the given pixels.
fn write_rgb(path: &std::path::Path, width: u32, height: u32, pixels: &[glam::Vec3]) {
    use shadecut::render::film::{Film, Window, exr};
    let mut film = Film::new(width, height, Window::full(width, height), &[]);
    film.rgb = pixels.to_vec();
    exr::write(path, &film).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn compare_says_when_no_reference_pixel_is_counted_and_fails() {
    // Against an all-black reference it printed "mean relative error 0.000000", a
    // 957-character "mean difference" and "pixels counted 0", and exited 0.
    let dir = temp_dir("compare-black");
    let (image, black) = (dir.join("image.exr"), dir.join("black.exr"));
    write_gray(&image, 2, 2, &[1.0, 2.0, 3.0, 4.0]);
    write_gray(&black, 2, 2, &[0.0; 4]);
    let (i, b) = (image.to_str().unwrap(), black.to_str().unwrap());
    let (code, out, err) = shadecut(&["compare", i, b], "");
    assert_eq!(code, 1, "{out}");
    assert!(out.is_empty(), "nothing is printed as if measured: {out}");
    // rmse = sqrt(3 (1 + 4 + 9 + 16) / 12).
    assert!(err.contains(&format!("{b}: no pixel of the reference has a luminance above --floor 0.001 (of 4 pixels), so no relative error could be taken (rmse 2.738613)")), "{err}");
    // The same for a floor above every pixel of a reference that is not black.
    let (code, out, err) = shadecut(&["compare", b, i, "--floor", "10"], "");
    assert_eq!(code, 1, "{out}");
    assert!(err.contains(&format!("{i}: no pixel of the reference has a luminance above --floor 10 (of 4 pixels)")), "{err}");
    // A channel that is 0 throughout the reference has no relative mean difference: it used
    // to be divided by 1e-300.
    let (red, redder) = (dir.join("red.exr"), dir.join("redder.exr"));
    write_rgb(&red, 2, 1, &[glam::Vec3::new(1.0, 0.0, 0.0); 2]);
    write_rgb(&redder, 2, 1, &[glam::Vec3::new(2.0, 0.0, 0.0); 2]);
    let (code, out, err) = shadecut(&["compare", red.to_str().unwrap(), redder.to_str().unwrap()], "");
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\nmean difference R -50.0000% G n/a B n/a (n/a: the reference's mean is 0)\npixels counted 2\n"), "{out}");
}

#[test]
fn compare_refuses_a_threshold_or_floor_that_is_not_a_finite_number_at_least_0() {
    // `--threshold nan` counted every pixel as off, `--floor -1` took relative errors over
    // black pixels; both were accepted.
    let dir = temp_dir("compare-flags");
    let image = dir.join("image.exr");
    write_gray(&image, 2, 2, &[1.0, 2.0, 3.0, 4.0]);
    let i = image.to_str().unwrap();
    let threshold = "the relative error above which a pixel counts as off must be a finite number >= 0";
    let floor = "the reference luminance below which a pixel's relative error is not taken must be a finite number >= 0";
    for (flag, value, message) in [("--threshold", "nan", format!("--threshold NaN: {threshold}")), ("--threshold", "-1", format!("--threshold -1: {threshold}")), ("--threshold", "inf", format!("--threshold inf: {threshold}")), ("--floor", "-1", format!("--floor -1: {floor}")), ("--floor", "nan", format!("--floor NaN: {floor}"))] {
        // (`--threshold -1` is an unknown flag `-1` to the parser; `--threshold=-1` was taken.)
        let (code, out, err) = shadecut(&["compare", i, i, &format!("{flag}={value}")], "");
        assert_eq!(code, 1, "{flag} {value}: {out}");
        assert!(out.is_empty() && err.contains(&message), "{flag} {value}: {err}");
    }
    // 0 is a threshold (every error counts) and a floor (every lit pixel counts).
    let (code, out, err) = shadecut(&["compare", i, i, "--threshold", "0", "--floor", "0"], "");
    assert_eq!(code, 0, "{err}");
    assert!(out.ends_with("pixels counted 4\n"), "{out}");
}

/// The `progress NN%` lines of a render, and everything else it printed.
fn render_progress(dir: &std::path::Path, extra: &[&str]) -> (Vec<u32>, String) {
    let scene = common::root().join("scenes/cornell.toml");
    let out = dir.join(format!("r{}.exr", extra.len()));
    let mut args = vec!["render", scene.to_str().unwrap(), "-o", out.to_str().unwrap(), "--set", "render.width=64", "--set", "render.height=48", "--spp", "1", "--integrator", "path", "--threads", "1"];
    args.extend(extra);
    let (code, stdout, err) = shadecut(&args, "");
    assert_eq!(code, 0, "{err}");
    let mut percents = Vec::new();
    let mut rest = String::new();
    for line in stdout.lines() {
        match line.strip_prefix("progress ") {
            Some(p) => {
                let n = p.strip_suffix('%').and_then(|n| n.parse::<u32>().ok()).unwrap_or_else(|| panic!("malformed progress line `{line}`"));
                assert_eq!(format!("progress {n}%"), line, "no padding or sign");
                percents.push(n);
            }
            None => rest.push_str(line),
        }
    }
    (percents, rest)
}

#[test]
fn render_prints_progress_lines_up_to_100_percent() {
    let dir = temp_dir("progress");
    let (percents, rest) = render_progress(&dir, &[]);
    // 64x48 is several tiles: more than one line, rising strictly, ending at 100.
    assert!(percents.len() >= 2, "{percents:?}");
    assert!(percents.windows(2).all(|w| w[0] < w[1]), "not strictly rising: {percents:?}");
    assert_eq!(percents.last(), Some(&100), "{percents:?}");
    assert!(percents.iter().all(|&p| p <= 100));
    assert!(rest.contains("wrote "), "{rest}");
    // -q prints none.
    let (quiet, _) = render_progress(&dir, &["-q"]);
    assert!(quiet.is_empty(), "{quiet:?}");
}

/// `render --list-inputs`: the image size and the files a farm driver ships to its nodes
/// (farm/ray_render.py), the files canonical.
fn listed_inputs(args: &[&str]) -> ((u64, u64), Vec<std::path::PathBuf>) {
    let (code, out, err) = shadecut(args, "");
    assert_eq!(code, 0, "{err}");
    let listing: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let inputs = listing["inputs"].as_array().unwrap_or_else(|| panic!("{out}"));
    let files = inputs.iter().map(|l| l.as_str().unwrap()).map(|l| std::fs::canonicalize(common::root().join(l)).unwrap_or_else(|e| panic!("{l}: {e}"))).collect();
    ((listing["width"].as_u64().unwrap(), listing["height"].as_u64().unwrap()), files)
}

#[test]
fn render_list_inputs_names_every_file_the_scene_reads_once_and_renders_nothing() {
    let dir = temp_dir("list-inputs");
    let output = dir.join("never.exr");
    let (size, listed) = listed_inputs(&["render", "scenes/textured-dof.toml", "--list-inputs", "-o", output.to_str().unwrap()]);
    let expected: Vec<_> = ["scenes/textured-dof.toml", "shaders/diffuse.sl", "shaders/textured_ward.sl", "shaders/textures/albedo.png", "shaders/textures/aniso.png", "shaders/marble.sl", "shaders/wood.sl", "scenes/env/sky.exr"]
        .iter()
        .map(|p| std::fs::canonicalize(common::root().join(p)).unwrap())
        .collect();
    assert_eq!(listed[0], expected[0], "the scene comes first: {listed:?}");
    let mut sorted = listed.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), listed.len(), "each file once: {listed:?}");
    let mut want = expected.clone();
    want.sort();
    assert_eq!(sorted, want);
    assert!(!output.exists() && !output.with_extension("png").exists(), "nothing is rendered");
    assert_eq!(size, (160, 120));
    // The listing is of the scene as `--set` changes it: a mesh scene with a shader swapped.
    let (size, listed) = listed_inputs(&["render", "scenes/bunny.toml", "--list-inputs", "--set", "materials.wall.shader=\"../shaders/phong.sl\"", "--set", "render.width=40"]);
    assert_eq!(size.0, 40);
    assert!(listed.contains(&std::fs::canonicalize(common::root().join("scenes/meshes/bunny.obj")).unwrap()), "{listed:?}");
    assert!(listed.contains(&std::fs::canonicalize(common::root().join("shaders/phong.sl")).unwrap()), "{listed:?}");
}
