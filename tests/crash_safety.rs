//! A render killed with SIGKILL while it writes its EXR leaves the previous output whole: the
//! file is the old one or the complete new one, never a truncated mix (issue 16 row 6, where a
//! Ctrl-C during the write left a truncated file over a good one).

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A render whose EXR takes a noticeable time to write: a 1024x1024 image with four AOVs
/// (about 40 MB), rendered at one sample.
fn render_args<'a>(seed: &'a str) -> Vec<&'a str> {
    let mut args = vec!["render", "scene.toml", "-o", "out.exr", "-q", "--seed", seed, "--threads", "1"];
    args.extend(["--set", "render.width=1024", "--set", "render.height=1024", "--aov", "albedo,normal,position,depth"]);
    args
}

/// Whether the temporary file of the EXR's atomic write is in `dir`: the write is under way.
fn writing(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.starts_with(".out.exr.") && name.ends_with(".partial")
        })
    })
}

#[test]
fn a_render_killed_while_writing_leaves_the_old_output_or_the_new_one() {
    let dir = common::render_temp_dir("crash-safety");
    let scene = std::fs::read_to_string(common::root().join("tests/scenes/bad/good.toml")).unwrap().replace("../../../shaders/", &format!("{}/", common::root().join("shaders").display()));
    std::fs::write(dir.join("scene.toml"), scene).unwrap();

    // The new output, rendered to completion once for comparison, then the old one in place.
    let (code, _, err) = common::run_shadecut_in(&dir, &render_args("2"));
    assert_eq!(code, 0, "{err}");
    let new = std::fs::read(dir.join("out.exr")).unwrap();
    let (code, _, err) = common::run_shadecut_in(&dir, &render_args("1"));
    assert_eq!(code, 0, "{err}");
    let old = std::fs::read(dir.join("out.exr")).unwrap();
    assert_ne!(old, new, "the two seeds must give different files, or the test cannot tell them apart");

    // Kill at spread-out moments of the write: `step` ms after its temporary file appears.
    let mut killed_mid_write = 0;
    for step in [0u64, 5, 20, 50, 100, 200, 400, 800] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_shadecut")).args(render_args("2")).current_dir(&dir).stdout(Stdio::null()).stderr(Stdio::null()).spawn().expect("the binary runs");
        let deadline = Instant::now() + Duration::from_secs(120);
        let mut seen = false;
        while Instant::now() < deadline && child.try_wait().unwrap().is_none() {
            if writing(&dir) {
                seen = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(Instant::now() < deadline, "the render did not reach its write within 120 s");
        std::thread::sleep(Duration::from_millis(step));
        let still_writing = seen && writing(&dir);
        let _ = child.kill();
        child.wait().unwrap();
        killed_mid_write += usize::from(still_writing);

        let now = std::fs::read(dir.join("out.exr")).unwrap();
        assert!(now == old || now == new, "after a kill {step} ms into the write, out.exr is neither the old file nor the new one ({} bytes; old {}, new {})", now.len(), old.len(), new.len());
        assert!(shadecut::render::film::exr::read(&dir.join("out.exr")).is_ok(), "out.exr does not read back");
        // Put the old file back for the next round, and clear the killed write's temporary.
        std::fs::write(dir.join("out.exr"), &old).unwrap();
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            if e.file_name().to_string_lossy().ends_with(".partial") {
                std::fs::remove_file(e.path()).unwrap();
            }
        }
    }
    // Most kills must land inside the write, or the test checked nothing.
    assert!(killed_mid_write >= 4, "only {killed_mid_write} of 8 kills landed while the EXR was being written");
}
