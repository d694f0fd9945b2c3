//! The BVH build on degenerate input: many primitives with one and the same box. obvhs's PLOC
//! builder merged one pair per pass on them (40,000 identical triangles took 42.6 s); the
//! build is now O(n log n) whatever the boxes, so a scene of 100,000 identical triangles
//! renders in a second or two. The deadline is generous (a loaded machine), far below the
//! quadratic build's minutes.

mod common;

use std::path::Path;

fn write_scene(dir: &Path, copies: usize) {
    let mut obj = String::from("v -1 -1 0\nv 1 -1 0\nv 0 1 0\n");
    for _ in 0..copies {
        obj.push_str("f 1 2 3\n");
    }
    std::fs::write(dir.join("tri.obj"), obj).unwrap();
    let scene = format!(
        "[render]\nwidth = 8\nheight = 8\n\n[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 50\n\n\
         [materials.white]\nshader = \"{}\"\n\n[[shape]]\ntype = \"obj\"\nfile = \"tri.obj\"\nmaterial = \"white\"\n\n\
         [[light]]\ntype = \"point\"\nposition = [0, 0, 2]\nintensity = [4, 4, 4]\n",
        common::diffuse_shader()
    );
    std::fs::write(dir.join(format!("tri-{copies}.toml")), scene).unwrap();
}

/// The `mean RGB r g b` of a render's last line.
fn render_mean(dir: &Path, copies: usize) -> String {
    write_scene(dir, copies);
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_shadecut"))
        .args(["render", &format!("tri-{copies}.toml"), "--threads", "1", "-o", &format!("tri-{copies}.exr")])
        .current_dir(dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    let out = common::wait_within(child, 60, &format!("a render of {copies} identical triangles"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{copies} triangles: {}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    let mean = stdout.rsplit("mean RGB ").next().expect("a mean").trim().trim_end_matches(')').to_string();
    mean
}

#[test]
fn identical_triangles_build_in_bounded_time_and_render_as_one() {
    let dir = common::render_temp_dir("bvh-identical");
    let one = render_mean(&dir, 1);
    // Every copy is hit at the same t: the image is the one triangle's (a traversal that lost
    // nodes, as a too-deep tree would, shows as a different mean).
    assert_eq!(render_mean(&dir, 100_000), one);
    assert_ne!(one, "0.0000 0.0000 0.0000");
}
