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

/// The size of the temporary file of the EXR's atomic write in `dir`, if there is one: the
/// write is under way.
fn partial_len(dir: &Path) -> Option<u64> {
    std::fs::read_dir(dir).ok()?.flatten().find_map(|e| {
        let name = e.file_name().to_string_lossy().into_owned();
        (name.starts_with(".out.exr.") && name.ends_with(".partial")).then(|| e.metadata().map_or(0, |m| m.len()))
    })
}

/// Waits until process `pid` (our child) is in the stopped state.
fn wait_stopped(pid: libc::pid_t) {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        // The state is the field after the parenthesized command name.
        let state = stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().next()).unwrap_or("");
        // Stopped, or already gone (a zombie, reaped): nothing more will happen either way.
        if matches!(state, "T" | "t" | "Z" | "X") || stat.is_empty() {
            return;
        }
        assert!(Instant::now() < deadline, "process {pid} not stopped 10 s after SIGSTOP (state {state})");
        std::thread::sleep(Duration::from_millis(1));
    }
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

    // Kill at spread-out moments of the write: the render is stopped (SIGSTOP) once its
    // temporary file holds `eighths`/8 of the new file's bytes, so that the moment does not
    // depend on how fast the disk is, and whether the write was still under way is read
    // while it cannot move on; then it is killed.
    let mut killed_mid_write = 0;
    for eighths in 0..8u64 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_shadecut")).args(render_args("2")).current_dir(&dir).stdout(Stdio::null()).stderr(Stdio::null()).spawn().expect("the binary runs");
        let pid = child.id() as libc::pid_t;
        let target = new.len() as u64 * eighths / 8;
        let deadline = Instant::now() + Duration::from_secs(120);
        let mut stopped = false;
        while Instant::now() < deadline && child.try_wait().unwrap().is_none() {
            let len = partial_len(&dir);
            if len.is_some_and(|len| len >= target) {
                // SAFETY: kill(2) on the pid of our own child, which has not been reaped.
                assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0, "SIGSTOP");
                stopped = true;
                break;
            }
            if len.is_some() {
                std::thread::sleep(Duration::from_micros(200)); // the write is under way: watch it closely
            } else {
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        assert!(Instant::now() < deadline, "the render did not reach its write within 120 s");
        // Stopped, the render cannot rename its temporary file: if it is still there, the
        // kill lands inside the write. kill(2) only queues the signal: wait until the child
        // is seen stopped.
        if stopped {
            wait_stopped(pid);
        }
        let held = if stopped { partial_len(&dir) } else { None };
        let still_writing = held.is_some();
        eprintln!("{eighths}/8: stopped {stopped}, temporary file {held:?} of {} bytes", new.len());
        if still_writing {
            assert_eq!(std::fs::read(dir.join("out.exr")).unwrap(), old, "stopped {eighths}/8 into the write, out.exr is no longer the old file");
        }
        let _ = child.kill();
        child.wait().unwrap();
        killed_mid_write += usize::from(still_writing);
        let step = format!("{eighths}/8");
        let now = std::fs::read(dir.join("out.exr")).unwrap();
        assert!(now == old || now == new, "after a kill {step} into the write, out.exr is neither the old file nor the new one ({} bytes; old {}, new {})", now.len(), old.len(), new.len());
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
    assert!(killed_mid_write >= 6, "only {killed_mid_write} of 8 kills landed while the EXR was being written");
}
