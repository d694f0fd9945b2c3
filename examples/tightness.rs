//! Tightness of the automatic bounds: for every library shader and variant, the median over
//! random boxes of (bound width / range of the values sampled inside the box), per box size.
//! A ratio of 1 would be a perfect bound; sampling underestimates the true range, so the real
//! looseness is a little smaller than printed.
//!
//! Run: `cargo run --release --example tightness`

use shadecut::compile::compile_file;
use shadecut::abi::Variant;
use shadecut::testkit::soundness::{Rng, check_box, median, random_boxes, tightness_ratios};

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<_> = std::fs::read_dir(&dir).expect("shaders/ exists").filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "sl")).collect();
    files.sort();
    println!("| shader | s2 median | s2 small boxes | s3 median | s3 small boxes |");
    println!("|---|---|---|---|---|");
    for path in files {
        let shader = match compile_file(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let params = shader.default_params();
        let mut cells = Vec::new();
        for variant in [Variant::S2, Variant::S3] {
            let mut rng = Rng::new(11);
            let (mut all, mut small) = (Vec::new(), Vec::new());
            for _ in 0..300 {
                let boxes = random_boxes(&mut rng, variant);
                let size = boxes.l[0].hi - boxes.l[0].lo;
                match check_box(&shader, variant, &boxes, &params, 64, &mut rng) {
                    Ok(report) => {
                        let ratios = tightness_ratios(&report);
                        if size < 0.02 {
                            small.extend(&ratios);
                        }
                        all.extend(ratios);
                    }
                    Err(v) => panic!("UNSOUND {}: {v:?}", shader.file),
                }
            }
            let fmt = |m: Option<f64>| m.map_or("-".to_string(), |m| format!("{m:.2}"));
            cells.push(fmt(median(&mut all)));
            cells.push(fmt(median(&mut small)));
        }
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        println!("| {name} | {} |", cells.join(" | "));
    }
}
