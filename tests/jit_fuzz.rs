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
            let data = std::fs::read(f).unwrap();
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
