//! The cluster split (`lift::cluster`): bounds over a cluster of shading points read the
//! hulls of the surface values at the points instead of recomputing them from input boxes.
//! For every library shader and for generated programs: the JIT's values and bound functions
//! equal the interpreter's bit for bit, and s1 at every point of the cluster, with L over the
//! light box, lies inside the bound; on ordinary clusters the bound lies inside s3's over
//! the cluster's boxes, and is narrower on shaders that rebuild directions from several inputs.

mod common;

use shadecut::abi::{BoxInputs, PointInputs, Variant};
use shadecut::compile::compile_source;
use shadecut::jit::JitShader;
use shadecut::testkit::cluster::check_cluster;
use shadecut::testkit::soundness::{Rng, hard_boxes, random_boxes, sample_inside};
use shadecut::testkit::testgen;

/// `n` points inside `b` (corners first), and the hull of their inputs as boxes.
fn cluster_in(rng: &mut Rng, b: &BoxInputs, n: usize) -> (Vec<PointInputs>, BoxInputs) {
    let points: Vec<PointInputs> = (0..n).map(|k| sample_inside(rng, b, k)).collect();
    let mut boxes = BoxInputs::from_point(&points[0]);
    for x in &points[1..] {
        let p = BoxInputs::from_point(x);
        let h = |a: [shadecut_runtime::Interval; 3], b: [shadecut_runtime::Interval; 3]| [a[0].hull(b[0]), a[1].hull(b[1]), a[2].hull(b[2])];
        boxes = BoxInputs { p: h(boxes.p, p.p), n: h(boxes.n, p.n), ng: h(boxes.ng, p.ng), i: h(boxes.i, p.i), l: b.l, dpdu: h(boxes.dpdu, p.dpdu), s: boxes.s.hull(p.s), t: boxes.t.hull(p.t) };
    }
    boxes.l = b.l;
    (points, boxes)
}

#[test]
fn cluster_bounds_agree_and_contain_point_values_for_every_library_shader() {
    let mut failures = Vec::new();
    let mut narrower = Vec::new();
    for shader in common::library() {
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
        let mut rng = Rng::new(41);
        let mut ratios = Vec::new();
        for k in 0..300 {
            let hard = k % 3 == 2;
            let b = if hard { hard_boxes(&mut rng, Variant::S3) } else { random_boxes(&mut rng, Variant::S3) };
            let params = if hard { common::extreme_params(jit.shader(), &mut rng) } else { common::random_params(jit.shader(), &mut rng, k) };
            let n = 2 + (rng.next_u64() % 7) as usize;
            let (points, boxes) = cluster_in(&mut rng, &b, n);
            match check_cluster(&jit, &points, &b.l, &params, 16, &mut rng) {
                Ok(r) if !hard => {
                    // The hull of a surface value at the points lies in the box s3 computes
                    // for it, and interval operations are inclusion-isotone: the cluster bound
                    // lies in s3's over the cluster's boxes.
                    let (lo3, hi3) = jit.bound_s3(&boxes, &params).unwrap_or_else(|e| panic!("{e}"));
                    if (0..3).any(|c| r.lo[c] < lo3[c] || r.hi[c] > hi3[c]) {
                        failures.push(format!("{}: cluster bound {:?} not inside s3's {:?} on {boxes:?}", jit.shader().file, (r.lo, r.hi), (lo3, hi3)));
                        break;
                    }
                    for c in 0..3 {
                        let (w, w3) = (r.hi[c] as f64 - r.lo[c] as f64, hi3[c] as f64 - lo3[c] as f64);
                        if w.is_finite() && w3.is_finite() && w3 > 0.0 {
                            ratios.push(w / w3);
                        }
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    failures.push(format!("{e} (params {params:?})"));
                    break;
                }
            }
        }
        ratios.sort_by(f64::total_cmp);
        narrower.push((jit.shader().file.clone(), ratios.get(ratios.len() / 2).copied().unwrap_or(1.0)));
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
    // Shaders that rebuild a value from several inputs (a mirror direction, a perturbed
    // normal, a textured roughness) gain most: the hull keeps what correlates the inputs at
    // the points (measured medians: phong 0.74, glossy_normalmap 0.65, textured_ward 0.21).
    for g in ["/phong.sl", "/glossy_normalmap.sl", "/textured_ward.sl"] {
        let (file, ratio) = narrower.iter().find(|(f, _)| f.ends_with(g)).unwrap_or_else(|| panic!("{g} missing from {narrower:?}"));
        assert!(*ratio < 0.9, "{file}: median cluster bound width only {ratio:.3}x s3's ({narrower:?})");
    }
}

#[test]
fn cluster_bounds_agree_and_hold_on_generated_programs() {
    let dir = common::root().join("shaders");
    let mut failures = Vec::new();
    for seed in 0..120u64 {
        let source = testgen::shader_from_seed(seed);
        let shader = compile_source(&format!("gen{seed}.sl"), &source, Some(&dir)).unwrap_or_else(|e| panic!("seed {seed}:\n{source}\n{e}"));
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let params = jit.shader().default_params();
        let mut rng = Rng::new(seed);
        for k in 0..12 {
            let b = if k % 2 == 0 { random_boxes(&mut rng, Variant::S3) } else { hard_boxes(&mut rng, Variant::S3) };
            let (points, _) = cluster_in(&mut rng, &b, 1 + k % 5);
            if let Err(e) = check_cluster(&jit, &points, &b.l, &params, 8, &mut rng) {
                failures.push(format!("seed {seed}:\n{source}\n{e}"));
                break;
            }
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
}
