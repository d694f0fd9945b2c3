//! What a scene loads counts against the memory budget before it is allocated: textures,
//! environment maps, meshes and the BVH over them, summed over the scene. The budget here is
//! the process limit of 64 MiB (this file is its own process), far below any real machine's.
//! Also: a thread that cannot be started for lack of memory is said to be that, not a bug.

mod common;

use std::path::{Path, PathBuf};

use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::Stats;

const BUDGET: u64 = 64 << 20;

fn load(path: &Path) -> Result<Scene, String> {
    shadecut::render::budget::limit_process_budget(BUDGET);
    Scene::load(path, &Overrides::default(), &mut Stats::default()).map_err(|e| e.to_string())
}

fn scene_with(dir: &Path, name: &str, shader: &str, extra: &str) -> PathBuf {
    let text = format!(
        "[render]\nwidth = 8\nheight = 8\n\n[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
         [materials.m]\nshader = \"{shader}\"\n\n[[light]]\ntype = \"point\"\nposition = [0, 2, 2]\nintensity = [5, 5, 5]\n{extra}"
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn tori(count: usize) -> String {
    "\n[[shape]]\ntype = \"generated\"\nobject = \"torus\"\ndetail = 150\nmaterial = \"m\"\n".repeat(count)
}

#[test]
fn generated_meshes_are_summed_against_the_budget() {
    // One torus of detail 150 (90,000 triangles, its BVH included) fits 64 MiB; four do not,
    // though each alone does (each was checked alone, and without its BVH).
    let dir = common::render_temp_dir("budget-tori");
    let one = scene_with(&dir, "one.toml", &common::diffuse_shader(), &tori(1));
    load(&one).unwrap_or_else(|e| panic!("one torus: {e}"));
    let four = scene_with(&dir, "four.toml", &common::diffuse_shader(), &tori(4));
    let err = load(&four).err().expect("four tori are over the budget");
    for part in ["four.toml:", "generated torus of detail 150", "would need about", "more than the budget of 64.000 MiB"] {
        assert!(err.contains(part), "lacks `{part}`: {err}");
    }
}

#[test]
fn a_texture_is_checked_against_the_budget_before_it_is_decoded() {
    // A 2048 x 2048 PNG of one colour is a few KB on disk and about 100 MB decoded, with its
    // min/max pyramids.
    let dir = common::render_temp_dir("budget-texture");
    let side = 2048u32;
    let file = std::fs::File::create(dir.join("big.png")).unwrap();
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), side, side);
    encoder.set_color(png::ColorType::Rgb);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(&vec![128u8; (side * side * 3) as usize]).unwrap();
    writer.finish().unwrap();
    std::fs::write(dir.join("tex.sl"), "color f() { return texture(\"big.png\", S, T) * max(dot(N, L), 0); }\n").unwrap();
    let scene = scene_with(&dir, "tex.toml", "tex.sl", "\n[[shape]]\ntype = \"sphere\"\nmaterial = \"m\"\n");
    let err = load(&scene).err().expect("the texture is over the budget");
    for part in ["big.png", "2048 x 2048", "would need about", "more than the budget of 64.000 MiB"] {
        assert!(err.contains(part), "lacks `{part}`: {err}");
    }
}

#[test]
fn an_environment_map_is_checked_against_the_budget() {
    let dir = common::render_temp_dir("budget-env");
    common::write_constant_env(&dir.join("sky.exr"), 2048, 1024, 1.0);
    let light = "\n[[shape]]\ntype = \"sphere\"\nmaterial = \"m\"\n\n[[light]]\ntype = \"environment\"\nfile = \"sky.exr\"\n";
    let scene = scene_with(&dir, "env.toml", &common::diffuse_shader(), light);
    let err = load(&scene).err().expect("the environment map is over the budget");
    for part in ["env.toml:", "sky.exr", "2048 x 1024", "would need about", "more than the budget of 64.000 MiB"] {
        assert!(err.contains(part), "lacks `{part}`: {err}");
    }
}

#[test]
fn a_thread_that_cannot_start_for_lack_of_memory_is_not_called_a_bug() {
    // Under a 200 MB address-space limit the compiler's 256 MiB stack cannot be mapped: that
    // was "internal error ... a bug in shadecut".
    let shader = common::root().join("shaders/diffuse.sl");
    let out = std::process::Command::new("sh").args(["-c", &format!("ulimit -v 200000 && exec \"$0\" check {}", shader.display()), env!("CARGO_BIN_EXE_shadecut")]).output().expect("sh runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("out of memory") && stderr.contains("cannot start"), "{stderr}");
    assert!(!stderr.contains("internal error") && !stderr.contains("bug"), "{stderr}");
}
