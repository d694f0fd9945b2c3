//! Golden values of every library shader: s1 at fixed points and s2/s3 bounds over fixed boxes,
//! committed in `tests/eval/NAME.expected` (`BLESS=1` rewrites). Any change to the language's
//! point semantics or to a bound shows up here as a diff to review. The values were blessed
//! from the implementation, so they only catch changes: tests/brdf_reference.rs checks s1
//! against independent formulas, and tests/soundness.rs checks the bounds.

mod common;

use shadecut::compile::compile_file;
use shadecut::interp::{eval_bounds, eval_point};
use shadecut::abi::Variant;
use shadecut::testkit::soundness::{Rng, random_boxes, random_point};

fn text(v: [f32; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

#[test]
fn library_values_and_bounds_match_the_committed_ones() {
    let files = common::shader_files(&common::root().join("shaders"));
    let results = files
        .iter()
        .map(|path| {
            let shader = compile_file(path).map_err(|e| e.to_string())?;
            let params = shader.default_params();
            let mut rng = Rng::new(1234);
            let mut out = String::new();
            for _ in 0..6 {
                let x = random_point(&mut rng);
                out.push_str(&format!("s1 at L={:?} N={:?}: {}\n", x.l, x.n, text(eval_point(&shader.program, &x, &params, &shader.textures))));
            }
            for variant in [Variant::S2, Variant::S3] {
                for _ in 0..4 {
                    let b = random_boxes(&mut rng, variant);
                    let (lo, hi) = eval_bounds(&shader.program, shader.lifting(variant), &b, &params, &shader.textures).ok_or("no bound")?;
                    out.push_str(&format!("{} over L={:?}: lo {} hi {}\n", variant.name(), b.l.map(|i| (i.lo, i.hi)), text(lo), text(hi)));
                }
            }
            let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            common::golden(&common::root().join("tests/eval").join(format!("{name}.expected")), &out)
        })
        .collect();
    common::check_all(results);
}
