//! Replays the committed fuzz corpus (fuzz/corpus/TARGET/*) through the fuzz targets' checks.

mod common;

use shadecut::testkit::fuzzing;

fn replay(target: &str, check: impl Fn(&[u8]) -> Result<(), String>) {
    let dir = common::root().join("fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).filter_map(|e| e.ok().map(|e| e.path())).collect();
    files.sort();
    assert!(!files.is_empty(), "{}: empty corpus", dir.display());
    let failures: Vec<String> = files
        .iter()
        .filter_map(|f| {
            // A fuzzer running in this checkout deletes inputs as it reduces its corpus: one
            // gone since the listing is skipped.
            let data = match std::fs::read(f) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
                r => r.unwrap_or_else(|e| panic!("{}: {e}", f.display())),
            };
            check(&data).err().map(|e| format!("{}: {e}", f.display()))
        })
        .collect();
    assert!(failures.is_empty(), "{} of {} inputs fail:\n{}", failures.len(), files.len(), failures.join("\n\n"));
}

#[test]
fn interval_soundness_corpus() {
    let shaders = common::root().join("shaders");
    replay("interval_soundness", |d| fuzzing::interval_soundness(d, &shaders));
}

#[test]
fn front_end_corpus() {
    replay("front_end", fuzzing::front_end);
}

#[test]
fn intrinsics_corpus() {
    replay("intrinsics", fuzzing::intrinsics);
}

#[test]
fn scene_file_corpus() {
    let shaders = common::root().join("shaders");
    replay("scene_file", |d| fuzzing_scene(d, &shaders).map(|_| ()));
}

fn fuzzing_scene(data: &[u8], shaders: &std::path::Path) -> Result<shadecut::testkit::scene_fuzz::Outcome, String> {
    shadecut::testkit::scene_fuzz::scene_file(data, shaders)
}

/// The hand-written seeds (named, where the fuzzer's finds are hashes) exercise the whole path:
/// each loads and renders with every integrator, or the replay above would pass on inputs that
/// all fail to load.
#[test]
fn scene_file_seeds_load_and_render_with_every_integrator() {
    let shaders = common::root().join("shaders");
    let dir = common::root().join("fuzz/corpus/scene_file");
    let mut seeds = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.len() == 40 && name.chars().all(|c| c.is_ascii_hexdigit()) {
            continue;
        }
        seeds += 1;
        let outcome = fuzzing_scene(&std::fs::read(&path).unwrap(), &shaders).unwrap();
        assert!(outcome.loaded && outcome.rendered.len() == 4, "{name}: {outcome:?}");
    }
    assert!(seeds >= 6, "found {seeds} seeds in {}", dir.display());
}
