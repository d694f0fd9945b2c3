//! Bad input to `shadecut render`: each a clear error on stderr naming the file (and the line
//! and key where there is one), a non-zero exit code, no panic and no image written. The bad
//! scenes live in tests/scenes/bad/ beside a good one they are variations of.

mod common;

use std::path::PathBuf;

fn bad_dir() -> PathBuf {
    common::root().join("tests/scenes/bad")
}

/// Runs `shadecut render ARGS` in tests/scenes/bad with the output in a temp dir; returns
/// stderr after checking the failure is clean.
fn fails(name: &str, args: &[&str], expected_code: i32) -> String {
    let out_dir = common::render_temp_dir(&format!("err-{name}"));
    let out = out_dir.join("out.exr").display().to_string();
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    all.extend(["-o", &out, "-q"]);
    let (code, stdout, stderr) = common::run_shadecut_in(&bad_dir(), &all);
    assert_eq!(code, expected_code, "{name}: exit code {code}\nstdout: {stdout}\nstderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{name}: a panic:\n{stderr}");
    assert!(!stderr.trim().is_empty(), "{name}: no message");
    assert!(!out_dir.join("out.exr").exists(), "{name}: an image was written anyway");
    eprintln!("--- {name}:\n{stderr}");
    stderr
}

fn has(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "the message lacks `{p}`:\n{err}");
    }
}

#[test]
fn the_good_scene_renders() {
    // The bad scenes are variations of this one: it must work, or they prove nothing.
    let dir = common::render_temp_dir("err-good");
    let out = dir.join("good.exr").display().to_string();
    let (code, _, err) = common::run_shadecut_in(&bad_dir(), &["render", "good.toml", "-o", &out, "-q"]);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("good.exr").is_file());
}

#[test]
fn missing_scene_file() {
    let err = fails("missing-scene", &["no-such-scene.toml"], 1);
    has(&err, &["no-such-scene.toml", "cannot read the scene"]);
}

#[test]
fn missing_mesh_file() {
    let err = fails("missing-mesh", &["missing-mesh.toml"], 1);
    // The scene file and line of the [[shape]], and the mesh file.
    has(&err, &["missing-mesh.toml:14:", "no-such-mesh.obj", "cannot read the mesh"]);
}

#[test]
fn wrong_type_names_line_and_key() {
    let err = fails("wrong-type", &["wrong-type.toml"], 1);
    has(&err, &["wrong-type.toml:2:9: error:", "render.width", "invalid type", "width = \"abc\""]);
    // The same through --set: the key, though there is no line in the file to point at.
    let err = fails("wrong-type-set", &["good.toml", "--set", "render.height=abc"], 1);
    has(&err, &["good.toml", "render.height", "invalid type"]);
}

#[test]
fn set_errors_name_the_flag_not_invented_lines() {
    // These pointed at line 1 (`[render]`) and line 18 (`[[light]]`) of good.toml: places in
    // the rewritten scene, not in the file.
    for (set, message) in [("camera.fov=nan", "the camera's `fov` must be between 0 and 180 degrees, not NaN"), ("materials.white.params.Zz=1", "material `white`: the shader has no parameter `Zz` (it has: Kd)")] {
        let err = fails(&format!("set-{set}"), &["good.toml", "--set", set], 1);
        has(&err, &[&format!("good.toml, with --set {set}: error: {message}")]);
        assert!(!err.contains("good.toml:") && !err.contains(" | "), "a line of the file is shown:\n{err}");
    }
    // Without `--set` the same mistakes in the file itself are located.
    let err = fails("unknown-param-file", &["unknown-param.toml"], 1);
    has(&err, &["unknown-param.toml:12:"]);
}

#[test]
fn unknown_key_names_line_and_key() {
    let err = fails("unknown-key", &["unknown-key.toml"], 1);
    has(&err, &["unknown-key.toml:8:1: error:", "unknown field `fvo`", "`fov`"]);
}

#[test]
fn malformed_obj() {
    let err = fails("garbage-obj", &["garbage-obj.toml"], 1);
    has(&err, &["garbage-obj.toml:14:", "garbage.obj", "no faces"]);
    let err = fails("face-out-of-range", &["face-out-of-range.toml"], 1);
    has(&err, &["face-out-of-range.toml:14:", "face-out-of-range.obj", "out of bounds"]);
}

#[test]
fn geometry_outside_the_safe_range_is_refused_before_the_bvh() {
    // A box of scale 1e19 or an OBJ with vertices at ±1e20 made the BVH builder index out of
    // bounds (a panic with a backtrace, exit 101).
    let err = fails("huge-box", &["huge-box.toml"], 1);
    has(&err, &["huge-box.toml:", "huge box: the geometry reaches coordinate 1e19", "outside the supported range of ±1e12"]);
    let err = fails("huge-obj", &["huge-obj.toml"], 1);
    has(&err, &["huge-obj.toml:", "huge.obj", "reaches coordinate 1e20", "±1e12"]);
}

#[test]
fn counts_that_multiply_into_memory_are_checked_before_allocating() {
    // `[vpl] direct = 4000000000` was accepted and aborted on an 11.8 GB allocation with a
    // backtrace. Each of these is far over any machine's budget (the VPLs alone are 4e9 times
    // 40-odd bytes; the film 2^30 pixels times 2 x (12 + 4 x 11) bytes; the fur 20M strands times 12 KB).
    for integrator in ["brute", "lightcuts"] {
        let err = fails(&format!("many-vpls-{integrator}"), &["many-vpls.toml", "--integrator", integrator], 1);
        // The estimate's unit follows its size (lightcuts' light tree takes it past a TiB).
        has(&err, &["many-vpls.toml: 4000000001 VPLs (vpl.direct 4000000000, 1 lights", "would need about", "iB of memory, more than the budget of", "% of this machine's memory"]);
    }
    let err = fails("huge-film", &["good.toml", "--set", "render.width=32768", "--set", "render.height=32768", "--aov", "albedo,normal,position,depth,nan"], 1);
    has(&err, &["good.toml: the film (1073741824 pixels with 11 AOV channels) would need about 112.000 GiB"]);
    let err = fails("many-strands", &["many-strands.toml"], 1);
    has(&err, &["many-strands.toml:", "pelt: 20000000 fur strands of 64 segments would need about", "more than the budget"]);
}

#[test]
fn an_enormous_sample_count_is_warned_of_with_its_estimate() {
    // `--spp 4294967295` started with no estimate or warning (it is now refused, as more than
    // 2^24; the most samples per pixel, on 32x32 pixels, is still warned of).
    use std::io::BufRead;
    let dir = common::render_temp_dir("err-huge-spp");
    let out = dir.join("o.exr").display().to_string();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_shadecut"))
        .args(["render", "good.toml", "--spp", "16777216", "--set", "render.width=32", "--set", "render.height=32", "--threads", "1", "-q", "-o", &out])
        .current_dir(bad_dir())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    // The warning comes before the first pixel; without it the render runs for 7.6 hours, so
    // stderr is read on a thread and waited for under a deadline, and the render is killed
    // either way.
    let stderr = child.stderr.take().unwrap();
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let read = std::io::BufReader::new(stderr).read_line(&mut line).map(|_| line);
        let _ = send.send(read);
    });
    const DEADLINE: std::time::Duration = std::time::Duration::from_secs(60);
    let line = receive.recv_timeout(DEADLINE);
    let _ = child.kill();
    child.wait().unwrap();
    let line = match line {
        Ok(read) => read.expect("stderr reads"),
        Err(_) => panic!("no line on stderr within {} s of starting a render of 16777216 samples per pixel (it was killed)", DEADLINE.as_secs()),
    };
    has(&line, &["warning: 16777216 samples per pixel on 1024 pixels is 1.72e10 camera rays", "0.5 hours"]);
}

#[test]
fn more_than_2_to_the_24_samples_per_pixel_are_refused_for_every_integrator() {
    // Eye samples are numbered `(pixel << 24) | sample`: from 2^24 on, a pixel drew its
    // neighbour's rays. Only SPPM (photon with passes) refused that.
    for integrator in ["path", "brute", "lightcuts", "mdlc", "photon"] {
        // One pixel: the old code rendered it (path in seconds) instead of refusing.
        let err = fails(&format!("spp-{integrator}"), &["good.toml", "--integrator", integrator, "--spp", "16777217", "--set", "render.width=1", "--set", "render.height=1"], 1);
        has(&err, &["good.toml: error: --spp 16777217: more than 2^24 = 16777216 eye rays per pixel; a pixel's samples are numbered in 24 bits"]);
    }
    // The scene's own `render.spp` (here set with --set) the same.
    let err = fails("spp-set", &["good.toml", "--integrator", "brute", "--set", "render.spp=4294967295"], 1);
    has(&err, &["good.toml: error: render.spp = 4294967295: more than 2^24 = 16777216 eye rays per pixel"]);
}

#[test]
fn missing_texture() {
    let err = fails("missing-texture", &["missing-texture.toml"], 1);
    // The shader's own diagnostic (file:line:col at the texture name), then the scene and
    // the material that uses the shader.
    has(&err, &["missing_texture.sl:4:20: error: cannot load texture", "textures/no-such-texture.png", "missing-texture.toml", "material `white`"]);
}

#[test]
fn unknown_shader_parameter() {
    let err = fails("unknown-param", &["unknown-param.toml"], 1);
    has(&err, &["unknown-param.toml:12:", "no parameter `Ks`", "it has: Kd"]);
}

#[test]
fn shader_with_a_syntax_error() {
    let err = fails("shader-syntax", &["shader-syntax.toml"], 1);
    has(&err, &["syntax_error.sl:4:25: error:", "return color(0.5) * * max", "shader-syntax.toml", "material `white`"]);
}

#[test]
fn unknown_material() {
    let err = fails("unknown-material", &["unknown-material.toml"], 1);
    has(&err, &["unknown-material.toml:14:", "no material named `whit`"]);
}

#[test]
fn unknown_integrator_on_the_command_line() {
    // A usage error: clap's exit code 2.
    let err = fails("unknown-integrator", &["good.toml", "--integrator", "bidir"], 2);
    has(&err, &["unknown integrator `bidir`", "path", "brute"]);
}

#[test]
fn crop_outside_the_image() {
    let err = fails("crop-outside", &["good.toml", "--crop", "0,0,9,4"], 1);
    has(&err, &["--crop 0,0,9,4", "outside the 8x8 image"]);
    let err = fails("crop-empty", &["good.toml", "--crop", "4,4,4,8"], 2);
    has(&err, &["4,4,4,8", "X1 > X0"]);
}

#[test]
fn toml_syntax_error_and_non_utf8() {
    let dir = common::render_temp_dir("err-syntax");
    let good = std::fs::read_to_string(bad_dir().join("good.toml")).unwrap();
    let broken = good.replace("[camera]", "[camera");
    std::fs::write(dir.join("broken.toml"), &broken).unwrap();
    let mut latin1 = good.into_bytes();
    latin1.extend_from_slice(b"# caf\xe9\n");
    std::fs::write(dir.join("latin1.toml"), latin1).unwrap();
    let out = dir.join("o.exr").display().to_string();
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "broken.toml", "-o", &out, "-q"]);
    assert_eq!(code, 1);
    assert!(err.contains("broken.toml:5:") && !err.contains("panicked"), "{err}");
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "latin1.toml", "-o", &out, "-q"]);
    assert_eq!(code, 1);
    assert!(err.contains("latin1.toml:") && err.contains("not valid UTF-8") && !err.contains("panicked"), "{err}");
}

#[test]
fn max_cut_zero_is_refused_like_the_scene_setting() {
    // `--set lightcuts.max_cut=0` is refused; the flag used to be taken as 1 without a word.
    let err = fails("max-cut-0", &["good.toml", "--integrator", "lightcuts", "--max-cut", "0"], 1);
    has(&err, &["--max-cut must be at least 1"]);
    let err = fails("max-cut-0-set", &["good.toml", "--integrator", "lightcuts", "--set", "lightcuts.max_cut=0"], 1);
    has(&err, &["max_cut at least 1"]);
}

#[test]
fn negative_light_power_is_refused_like_negative_emission() {
    // Path and brute gave negative pixels and lightcuts 0 for these; `emission` was refused.
    let err = fails("negative-intensity", &["negative-intensity.toml"], 1);
    has(&err, &["negative-intensity.toml:", "light `point`: `intensity` must be finite and non-negative"]);
    let err = fails("negative-irradiance", &["negative-irradiance.toml"], 1);
    has(&err, &["negative-irradiance.toml:", "light `sun`: `irradiance` must be finite and non-negative"]);
}

#[test]
fn a_camera_looking_at_its_own_position_is_named() {
    // It used to read "camera.aperture must be >= 0 and camera.focus_distance > 0".
    let err = fails("camera-look-at-position", &["camera-look-at-position.toml"], 1);
    has(&err, &["camera-look-at-position.toml:", "the camera's `look_at` equals its `position`"]);
    assert!(!err.contains("aperture"), "{err}");
}

#[test]
fn messages_name_the_real_problem() {
    // `Kd = nan` was "must be a number or three numbers": it is a number, but not finite.
    let err = fails("kd-nan", &["good.toml", "--set", "materials.white.params.Kd=nan"], 1);
    has(&err, &["good.toml, with --set materials.white.params.Kd=nan: error: material `white`: parameter `Kd` must be finite, not NaN"]);
    let err = fails("kd-1e39", &["good.toml", "--set", "materials.white.params.Kd=[0.5, 1e39, 0.5]"], 1);
    has(&err, &["material `white`: parameter `Kd` must be finite: 1e39 is beyond ±3.4028235e38, so infinite in binary32"]);
    // `scale = 1e-30` was "the scale non-zero": it is not zero, but its cube is in binary32.
    let err = fails("tiny-box", &["tiny-box.toml"], 1);
    has(&err, &["tiny-box.toml:23:1: error: `scale` is too small: the product of its axes, 1.0e-90, is below 1e-20, the smallest determinant a transform may have"]);
    let err = fails("zero-box", &["tiny-box.toml", "--set", "shape=[{type = \"box\", material = \"white\", scale = [1, 0, 1]}]"], 1);
    has(&err, &["`scale` must be non-zero on every axis"]);
    // `seed = 18446744073709551615` read from the file alone, failed with any --set ("u64 value
    // was too large"), and through --set was "invalid type: string".
    let err = fails("huge-seed", &["huge-seed.toml"], 1);
    has(&err, &["huge-seed.toml:4:8: error: key `render.seed`: 18446744073709551615 is above 2^63-1 = 9223372036854775807, the largest integer a scene file holds"]);
    let err = fails("huge-seed-set", &["good.toml", "--set", "render.seed=18446744073709551615"], 1);
    has(&err, &["--set render.seed=18446744073709551615: 18446744073709551615 is above 2^63-1 = 9223372036854775807"]);
    assert!(!err.contains("invalid type"), "{err}");
    let err = fails("tiny-seed-set", &["good.toml", "--set", "render.seed=-9223372036854775809"], 1);
    has(&err, &["--set render.seed=-9223372036854775809: -9223372036854775809 is below -2^63"]);
    // `lightcuts.error = inf` was "must be a non-negative number": inf is one, but not finite.
    let err = fails("error-inf", &["good.toml", "--set", "lightcuts.error=inf"], 1);
    has(&err, &["good.toml: error: lightcuts.error = inf: must be a finite number >= 0"]);
    assert!(!err.contains("max_cut"), "{err}");
    let err = fails("error-inf-flag", &["good.toml", "--integrator", "lightcuts", "--error", "inf"], 1);
    has(&err, &["--error inf: the error threshold must be a finite number >= 0"]);
}

#[test]
fn an_absurd_thread_count_is_capped_with_a_warning() {
    // 100,000 threads on 2 cores gave no result in 60 s (the load average went past 900). Capped
    // to the cores, this starts no more threads than the machine has.
    let dir = common::render_temp_dir("threads-cap");
    let out = dir.join("out.exr").display().to_string();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_shadecut"))
        .args(["render", "good.toml", "--threads", "100000", "-q", "-o", &out])
        .current_dir(bad_dir())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the shadecut binary runs");
    let output = common::wait_within(child, 60, "render with --threads 100000");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    has(&stderr, &["warning: --threads 100000 is more than this machine's", "cores; using"]);
    assert!(dir.join("out.exr").exists(), "the image is written");
}

#[test]
fn outputs_never_overwrite_inputs_or_each_other() {
    // `-o out.png` wrote the EXR there and then the PNG over it; `-o scene.toml` and
    // `--stats scene.toml` overwrote the scene; `merge a.exr b.exr -o a.exr` overwrote a crop.
    let dir = common::render_temp_dir("err-outputs");
    std::fs::copy(bad_dir().join("good.toml"), dir.join("good.toml")).unwrap();
    let scene = std::fs::read_to_string(dir.join("good.toml")).unwrap().replace("../../../shaders/", &format!("{}/", common::root().join("shaders").display()));
    std::fs::write(dir.join("good.toml"), &scene).unwrap();
    for (args, message) in [
        (vec!["render", "good.toml", "-o", "out.png", "-q"], "must end in .exr"),
        (vec!["render", "good.toml", "-o", "good.toml", "-q"], "must end in .exr"),
        (vec!["render", "good.toml", "-o", "o.exr", "--stats", "good.toml", "-q"], "would overwrite the input good.toml"),
        (vec!["render", "good.toml", "-o", "o.exr", "--stats", "o.png", "-q"], "would overwrite the PNG preview"),
    ] {
        let (code, _, err) = common::run_shadecut_in(&dir, &args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert_eq!(std::fs::read_to_string(dir.join("good.toml")).unwrap(), scene, "{args:?}: the scene was changed");
        assert!(!dir.join("out.png").exists() && !dir.join("o.exr").exists(), "{args:?}: something was written");
    }
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "good.toml", "-o", "a.exr", "-q"]);
    assert_eq!(code, 0, "{err}");
    let before = std::fs::read(dir.join("a.exr")).unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &["merge", "a.exr", "-o", "a.exr"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("would overwrite the input a.exr"), "{err}");
    assert_eq!(std::fs::read(dir.join("a.exr")).unwrap(), before, "the crop is intact");
}

#[test]
fn outputs_never_overwrite_the_files_a_scene_reads() {
    // Shaders, their textures, meshes and the environment map are inputs as much as the scene:
    // an EXR or a PNG preview written over one of them loses the user's file.
    let dir = common::render_temp_dir("err-output-inputs");
    let shaders = common::root().join("shaders");
    std::fs::copy(shaders.join("textured_ward.sl"), dir.join("textured_ward.sl")).unwrap();
    std::fs::create_dir_all(dir.join("textures")).unwrap();
    for t in ["albedo.png", "aniso.png"] {
        std::fs::copy(shaders.join("textures").join(t), dir.join("textures").join(t)).unwrap();
    }
    std::fs::write(dir.join("quad.obj"), "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n").unwrap();
    // The environment map is an EXR this very command could write: render one first.
    let base = std::fs::read_to_string(bad_dir().join("good.toml")).unwrap().replace("../../../shaders/", &format!("{}/", shaders.display()));
    std::fs::write(dir.join("plain.toml"), &base).unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "plain.toml", "-o", "sky.exr", "-q"]);
    assert_eq!(code, 0, "{err}");
    let scene = format!(
        "{}\n[materials.ward]\nshader = \"textured_ward.sl\"\n\n[[shape]]\ntype = \"obj\"\nfile = \"quad.obj\"\nmaterial = \"ward\"\n\n[[light]]\ntype = \"environment\"\nfile = \"sky.exr\"\n",
        base
    );
    std::fs::write(dir.join("scene.toml"), &scene).unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "scene.toml", "-o", "ok.exr", "-q"]);
    assert_eq!(code, 0, "the scene itself renders: {err}");
    let keep: Vec<(&str, Vec<u8>)> = ["textured_ward.sl", "textures/albedo.png", "quad.obj", "sky.exr", "sky.png"].iter().map(|f| (*f, std::fs::read(dir.join(f)).unwrap())).collect();
    for (args, message) in [
        (vec!["-o", "sky.exr"], "-o sky.exr: it would overwrite the input"),
        (vec!["-o", "textures/albedo.exr"], "the PNG preview textures/albedo.png: it would overwrite the input"),
        (vec!["-o", "o.exr", "--stats", "quad.obj"], "--stats quad.obj: it would overwrite the input"),
        (vec!["-o", "o.exr", "--stats", "textured_ward.sl"], "--stats textured_ward.sl: it would overwrite the input"),
        (vec!["-o", "textures/../o.exr", "--stats", "o.exr"], "it would overwrite -o"),
        (vec!["-o", "o.exr", "--integrator", "lightcuts", "--stats", "o.cutsize.png"], "it would overwrite the cut-size picture"),
        (vec!["-o", "textures.exr"], ""),
    ] {
        let mut all = vec!["render", "scene.toml", "-q"];
        all.extend(&args);
        if args[1] == "textures.exr" {
            // The PNG preview's path is a directory: refused before rendering, not after the EXR.
            std::fs::create_dir_all(dir.join("textures.png")).unwrap();
        }
        let (code, _, err) = common::run_shadecut_in(&dir, &all);
        assert_eq!(code, 1, "{args:?}: {err}");
        let message = if message.is_empty() { "textures.png: it is a directory" } else { message };
        assert!(err.contains(message), "{args:?}: {err}");
        assert!(!dir.join("o.exr").exists() && !dir.join("textures.exr").exists(), "{args:?}: something was written");
        for (f, bytes) in &keep {
            assert_eq!(&std::fs::read(dir.join(f)).unwrap(), bytes, "{args:?}: {f} was changed");
        }
    }
}

#[test]
fn a_shader_path_that_is_a_directory_is_named() {
    // `shader = "."` used to say "shader file ./. does not exist".
    let dir = common::render_temp_dir("err-shader-dir");
    let scene = std::fs::read_to_string(bad_dir().join("good.toml")).unwrap().replace("../../../shaders/diffuse.sl", ".");
    std::fs::write(dir.join("dir-shader.toml"), scene).unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &["render", "dir-shader.toml", "-o", "o.exr", "-q"]);
    assert_eq!(code, 1, "{err}");
    has(&err, &["dir-shader.toml:", "is a directory"]);
    assert!(!err.contains("does not exist"), "{err}");
}

#[test]
fn compare_refuses_crops_of_different_data_windows() {
    // Two 4x4 crops of one frame at different places used to be compared pixel for pixel.
    let dir = common::render_temp_dir("compare-windows");
    let scene = std::fs::read_to_string(bad_dir().join("good.toml")).unwrap().replace("../../../shaders/", &format!("{}/", common::root().join("shaders").display()));
    std::fs::write(dir.join("good.toml"), scene).unwrap();
    for (crop, out) in [("0,0,4,4", "a.exr"), ("4,4,8,8", "b.exr"), ("0,0,4,4", "c.exr")] {
        let (code, _, err) = common::run_shadecut_in(&dir, &["render", "good.toml", "--crop", crop, "-o", out, "-q"]);
        assert_eq!(code, 0, "{err}");
    }
    let (code, _, err) = common::run_shadecut_in(&dir, &["compare", "a.exr", "b.exr"]);
    assert_eq!(code, 1, "{err}");
    has(&err, &["covers pixels 0,0 to 4,4 of 8x8", "covers pixels 4,4 to 8,8 of 8x8", "same data window"]);
    let (code, out, err) = common::run_shadecut_in(&dir, &["compare", "a.exr", "c.exr"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("rmse 0.000000"), "the same crop twice: {out}");
}

#[test]
fn a_fifo_in_place_of_a_shader_is_refused_not_read_forever() {
    // `check`, `eval` and `render` opened the pipe and waited for a writer forever.
    let dir = common::render_temp_dir("err-fifo");
    let fifo = dir.join("pipe.sl");
    let c_path = std::ffi::CString::new(fifo.display().to_string()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o644) }, 0, "mkfifo");
    let scene = std::fs::read_to_string(bad_dir().join("good.toml")).unwrap().replace("../../../shaders/diffuse.sl", "pipe.sl");
    std::fs::write(dir.join("fifo.toml"), scene).unwrap();
    for args in [&["check", "pipe.sl"][..], &["eval", "pipe.sl"], &["render", "fifo.toml", "-o", "o.exr", "-q"]] {
        let child = std::process::Command::new(env!("CARGO_BIN_EXE_shadecut")).args(args).current_dir(&dir).stdin(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().expect("runs");
        let out = common::wait_within(child, 20, &format!("shadecut {args:?} on a FIFO"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        has(&err, &["pipe.sl", "not a regular file"]);
    }
}

#[test]
fn an_output_in_a_missing_folder_is_refused_before_rendering() {
    // The render ran, wrote the EXR and PNG, and only then failed on the stats file, naming
    // its temporary `.partial` file.
    let dir = common::render_temp_dir("err-missing-folder");
    let out = dir.join("out.exr").display().to_string();
    let stats = dir.join("no-such-folder/stats.json").display().to_string();
    let (code, _, err) = common::run_shadecut_in(&bad_dir(), &["render", "good.toml", "-o", &out, "--stats", &stats, "-q"]);
    assert_eq!(code, 1, "{err}");
    has(&err, &["--stats", &stats, "no-such-folder", "does not exist"]);
    assert!(!err.contains(".partial"), "{err}");
    assert!(!dir.join("out.exr").exists() && !dir.join("out.png").exists(), "the render ran: {err}");
    let exr = dir.join("missing/out.exr").display().to_string();
    let (code, _, err) = common::run_shadecut_in(&bad_dir(), &["render", "good.toml", "-o", &exr, "-q"]);
    assert_eq!(code, 1, "{err}");
    has(&err, &["-o", &exr, "does not exist"]);
    assert!(!err.contains(".partial"), "{err}");
}

#[test]
fn an_array_for_a_table_is_refused_not_read_as_positional_fields() {
    // `--set photon=[1]` set photon.photons = 1; `camera=[1,2,3,4]` said "expected 6 elements".
    for (set, key) in [("photon=[1]", "photon"), ("vpl=[1,0,0]", "vpl"), ("camera=[1,2,3,4]", "camera"), ("render=[8,8]", "render")] {
        let err = fails(&format!("set-array-{key}"), &["good.toml", "--set", set], 1);
        has(&err, &[key, "a table", "not an array"]);
        assert!(!err.contains("elements"), "{err}");
    }
}
