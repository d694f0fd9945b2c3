//! Snapshots of the lowered SSA (`--emit ssa`) and its s2/s3 lifting for small shaders that
//! each exercise one lowering rule: folding, unrolling, inlining, phis, early returns.
//! Expected text is committed beside each case; `BLESS=1` rewrites it.

mod common;

use shadecut::compile::compile_file;
use shadecut::ir::{print, verify};
use shadecut::abi::Variant;

#[test]
fn ssa_snapshots() {
    let dir = common::root().join("tests/ssa");
    let files = common::shader_files(&dir);
    assert!(files.len() >= 8, "expected the snapshot cases in {}", dir.display());
    let results = files
        .iter()
        .map(|path| {
            let shader = compile_file(path).map_err(|e| format!("{} does not compile:\n{e}", path.display()))?;
            verify::check(&shader.program).map_err(|e| format!("{}: {e}", path.display()))?;
            let text = format!(
                "{}\n{}\n{}",
                print::print(&shader.program),
                shadecut::lift::print_lifted(&shader.program, shader.lifting(Variant::S2)),
                shadecut::lift::print_lifted(&shader.program, shader.lifting(Variant::S3))
            );
            common::golden(&path.with_extension("expected"), &text)
        })
        .collect();
    common::check_all(results);
}
