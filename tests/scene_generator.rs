//! The scene generator (`type = "generated"` shapes, src/render/geometry/generated.rs): the
//! same parameters give the same triangles bit for bit, another seed another object, the
//! paper scene (scenes/tableau-paper.toml) about the paper's 630,843 triangles, and bad
//! parameters a located error naming the scene file, never a panic.

mod common;

use std::path::{Path, PathBuf};

use glam::Vec3;
use shadecut::render::geometry::Geometry;
use shadecut::render::geometry::generated::{GeneratedParams, Object, generate, triangle_count};
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::Stats;

/// What a scene's triangles come to: their count, their bounding box and a hash of every
/// vertex's bits (positions, normals, texture coordinates) and index.
#[derive(Debug, PartialEq)]
struct Summary {
    triangles: u64,
    lo: Vec3,
    hi: Vec3,
    bits: u64,
}

fn summary(scene: &Scene) -> Summary {
    let mut s = Summary { triangles: 0, lo: Vec3::INFINITY, hi: Vec3::NEG_INFINITY, bits: 0xcbf2_9ce4_8422_2325 };
    // FNV-1a over the 32-bit words.
    let mut words: Vec<u32> = Vec::new();
    for shape in &scene.accel.shapes {
        let Geometry::Mesh(m) = &shape.geometry else { continue };
        s.triangles += m.indices.len() as u64;
        for p in &m.positions {
            (s.lo, s.hi) = (s.lo.min(*p), s.hi.max(*p));
        }
        words.extend(m.positions.iter().chain(&m.normals).flat_map(|v| v.to_array().map(f32::to_bits)));
        words.extend(m.uvs.iter().flat_map(|t| t.to_array().map(f32::to_bits)));
        words.extend(m.indices.iter().flatten());
    }
    s.bits = words.iter().fold(s.bits, |h, &w| (h ^ w as u64).wrapping_mul(0x0100_0000_01b3));
    s
}

fn load(path: &Path) -> Result<Scene, String> {
    Scene::load(path, &Overrides::default(), &mut Stats::default()).map_err(|e| e.to_string())
}

/// A scene with one generated shape whose keys are `keys` (TOML lines), in a temp dir.
fn one_shape(dir: &Path, name: &str, keys: &str) -> PathBuf {
    let shader = common::root().join("shaders/diffuse.sl");
    let text = format!(
        "[render]\nwidth = 8\nheight = 8\n\n[camera]\nposition = [0, 1, 4]\nlook_at = [0, 0.5, 0]\nfov = 40\n\n[materials.grey]\nshader = {shader:?}\n\n[[shape]]\nname = \"thing\"\ntype = \"generated\"\nmaterial = \"grey\"\n{keys}\n"
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    path
}

#[test]
fn the_same_seed_gives_the_same_triangles_and_another_seed_another_object() {
    let dir = common::render_temp_dir("generator-seed");
    for object in ["blob", "vase", "torus"] {
        let keys = |seed: u64| format!("object = \"{object}\"\ndetail = 24\nseed = {seed}\nscale = 0.5\ntranslate = [0, 0.1, 0]");
        let a = summary(&load(&one_shape(&dir, "a", &keys(11))).unwrap());
        let b = summary(&load(&one_shape(&dir, "b", &keys(11))).unwrap());
        let c = summary(&load(&one_shape(&dir, "c", &keys(12))).unwrap());
        assert_eq!(a, b, "{object}: the same seed");
        assert_eq!(a.triangles, c.triangles, "{object}: the count depends on the detail only");
        assert!(a.lo != c.lo || a.hi != c.hi, "{object}: seeds 11 and 12 give the same bounding box {:?}..{:?}", a.lo, a.hi);
        assert_ne!(a.bits, c.bits, "{object}: seeds 11 and 12 give the same triangles");
        // Standing on the floor after the transform: the lowest point at y = 0.1.
        assert!((a.lo.y - 0.1).abs() < 1e-6, "{object}: lowest point {}", a.lo.y);
    }
    // The library function is what the scene loader calls: the same mesh for the same values.
    for name in Object::NAMES {
        let p = GeneratedParams { object: Object::parse(name).unwrap(), detail: 9, seed: 3 };
        let (m, again) = (generate(&p), generate(&p));
        assert_eq!((m.positions, m.normals, m.indices.len() as u64), (again.positions, again.normals, triangle_count(p.object, 9)), "{name}");
    }
}

#[test]
fn the_paper_scene_has_the_papers_triangle_count_reproducibly() {
    let path = common::root().join("scenes/tableau-paper.toml");
    let first = summary(&load(&path).unwrap_or_else(|e| panic!("{e}")));
    let paper = 630_843.0;
    let off = first.triangles as f64 / paper - 1.0;
    assert!(off.abs() <= 0.05, "{} triangles: {:+.1}% from the paper's 630,843", first.triangles, 100.0 * off);
    eprintln!("scenes/tableau-paper.toml: {} triangles ({:+.2}% from the paper), bounds {:?}..{:?}", first.triangles, 100.0 * off, first.lo, first.hi);
    let second = summary(&load(&path).unwrap_or_else(|e| panic!("{e}")));
    assert_eq!(first, second, "loading the paper scene twice");
}

#[test]
fn bad_parameters_are_located_errors_naming_the_file() {
    let dir = common::render_temp_dir("generator-bad");
    let cases: [(&str, &str, &[&str]); 7] = [
        ("no-object", "detail = 8", &["thing", "needs an `object`", "sphere, blob, vase, torus"]),
        ("unknown-object", "object = \"teapot\"", &["unknown generated `object` `teapot`", "sphere, blob, vase, torus"]),
        ("detail-zero", "object = \"blob\"\ndetail = 0", &["`detail` = 0", "between 3 and 2048"]),
        ("detail-huge", "object = \"vase\"\ndetail = 100000", &["`detail` = 100000", "between 3 and 2048"]),
        ("negative-seed", "object = \"torus\"\nseed = -1", &["seed"]),
        ("file-key", "object = \"sphere\"\nfile = \"x.obj\"", &["key `file` does not apply to a shape of type `generated`"]),
        ("fur-key", "object = \"sphere\"\nstrands = 4", &["key `strands` applies only to a shape of type `fur`"]),
    ];
    for (name, keys, wanted) in cases {
        let path = one_shape(&dir, name, keys);
        let err = match load(&path) {
            Ok(_) => panic!("{name}: the scene loaded"),
            Err(e) => e,
        };
        assert!(err.contains(&format!("{}:", path.display())), "{name}: the message does not name the file:\n{err}");
        for w in wanted {
            assert!(err.contains(w), "{name}: the message lacks `{w}`:\n{err}");
        }
    }
    // The generator's own keys on another type of shape.
    let path = dir.join("seed-on-box.toml");
    let text = std::fs::read_to_string(one_shape(&dir, "box", "")).unwrap().replace("type = \"generated\"", "type = \"box\"\nseed = 3");
    std::fs::write(&path, text).unwrap();
    let err = load(&path).err().expect("a box with a seed loaded");
    assert!(err.contains(&format!("{}:", path.display())) && err.contains("key `seed` applies only to a shape of type `generated`"), "{err}");
}
