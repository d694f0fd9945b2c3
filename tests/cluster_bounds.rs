//! The cluster split (`lift::cluster`): bounds over a cluster of shading points read the
//! hulls of the surface values at the points instead of recomputing them from input boxes.
//! For every library shader and for generated programs, on clusters of points with unit
//! direction inputs and unit light directions (what the contract promises, and what the
//! bound's `AssumeAbsUnit` facts need): the JIT's values and bound functions equal the
//! interpreter's bit for bit, and s1 at every point of the cluster, at every light direction,
//! lies inside the bound. The bound lies inside s3's over the cluster's boxes, and is far
//! narrower on glossy shaders.

mod common;

use shadecut::abi::{BoxInputs, PointInputs};
use shadecut::compile::compile_source;
use shadecut::jit::JitShader;
use shadecut::testkit::cluster::{check_cluster, check_s2_unit, random_cluster};
use shadecut::testkit::soundness::Rng;
use shadecut_runtime::Box3;
use shadecut::testkit::testgen;

/// The boxes of the points' inputs (what s3 over the cluster is given), L the light box.
fn boxes_of(points: &[PointInputs], l: Box3) -> BoxInputs {
    let h = |a: Box3, b: Box3| [a[0].hull(b[0]), a[1].hull(b[1]), a[2].hull(b[2])];
    let mut boxes = BoxInputs::from_point(&points[0]);
    for x in &points[1..] {
        let p = BoxInputs::from_point(x);
        boxes = BoxInputs { p: h(boxes.p, p.p), n: h(boxes.n, p.n), ng: h(boxes.ng, p.ng), i: h(boxes.i, p.i), l, dpdu: h(boxes.dpdu, p.dpdu), s: boxes.s.hull(p.s), t: boxes.t.hull(p.t) };
    }
    boxes.l = l;
    boxes
}

#[test]
fn cluster_bounds_agree_and_contain_point_values_for_every_library_shader() {
    let mut failures = Vec::new();
    let mut narrower = Vec::new();
    for shader in common::library() {
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
        let mut rng = Rng::new(41);
        let mut ratios = Vec::new();
        for k in 0..400 {
            let hard = k % 3 == 2;
            let params = if hard { common::extreme_params(jit.shader(), &mut rng) } else { common::random_params(jit.shader(), &mut rng, k) };
            let n = 1 + (rng.next_u64() % 8) as usize;
            let (points, l, dirs) = random_cluster(&mut rng, n);
            let boxes = boxes_of(&points, l);
            match check_cluster(&jit, &points, &l, &dirs, &params) {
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
    // The hulls keep what correlates the inputs at the points (a mirror direction, a
    // perturbed normal), and the unit-input facts keep dot products of directions within 1.
    // The test prints the medians of width over s3's (`-- --nocapture`); on 2026-12-25:
    // phong 0.17, marble 0.36, glossy_normalmap 0.64, blinn_phong 0.67, the others 0.72-0.84;
    // with the distance fact and the rewritten über and hair: phong 0.16, marble 0.29,
    // blinn_phong 0.56, glossy_normalmap 0.59, ggx 0.65, uber 0.68, the others 0.71-0.80, hair 0.97.
    eprintln!("median cluster bound width over s3's: {}", narrower.iter().map(|(f, r)| format!("{} {r:.2}", f.rsplit('/').next().unwrap_or(f).trim_end_matches(".sl"))).collect::<Vec<_>>().join(", "));
    // hair.sl meets each input once (its lobe is the cosine of a difference of angles), so s3
    // over the boxes has little for the hulls to take back: its median was 0.97 when it was
    // rewritten so (the product form's, before: 0.8, from s3's far wider lobe). Every
    // sample of it still lies inside s3's (above).
    for (file, ratio) in narrower.iter().filter(|(f, _)| !f.ends_with("/hair.sl")) {
        assert!(*ratio < 0.9, "{file}: median cluster bound width {ratio:.3}x s3's ({narrower:?})");
    }
    let (_, phong) = narrower.iter().find(|(f, _)| f.ends_with("/phong.sl")).unwrap_or_else(|| panic!("phong.sl missing from {narrower:?}"));
    assert!(*phong < 0.3, "phong: median cluster bound width {phong:.3}x s3's");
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
            let (points, l, dirs) = random_cluster(&mut rng, 1 + k % 5);
            if let Err(e) = check_cluster(&jit, &points, &l, &dirs, &params) {
                failures.push(format!("seed {seed}:\n{source}\n{e}"));
                break;
            }
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
}

/// s2 for unit inputs (`JitShader::bound_s2_unit`: lightcuts' shading points, mdlc's gather
/// leaves, the importance functions), at single points with unit directions and unit light
/// directions around the mirror direction, the normal or anywhere: the JIT equals the
/// interpreter bit for bit, the bound lies inside s2's, and s1 at every light direction lies
/// in it, for every library shader (default, random and extreme parameters) and for
/// generated programs. On glossy shaders it is far narrower than s2: the box corners of the
/// light directions reach past the unit sphere, where `pow` explodes.
#[test]
fn s2_for_unit_inputs_agrees_and_contains_point_values() {
    let mut failures = Vec::new();
    let mut narrower = Vec::new();
    for path in common::shader_files(&common::root().join("shaders")) {
        let jit = JitShader::new(shadecut::compile::compile_file(&path).unwrap_or_else(|e| panic!("{e}"))).unwrap_or_else(|e| panic!("{e}"));
        let mut rng = Rng::new(31);
        let mut ratios = Vec::new();
        for k in 0..400 {
            let params = match k % 3 {
                0 => jit.shader().default_params(),
                1 => common::random_params(jit.shader(), &mut rng, k),
                _ => common::extreme_params(jit.shader(), &mut rng),
            };
            let (points, l, dirs) = random_cluster(&mut rng, 1);
            match check_s2_unit(&jit, &points[0], &l, &dirs, &params) {
                Ok(r) if k % 3 == 0 => {
                    let (lo2, hi2) = jit.bound_s2(&points[0], &l, &params).unwrap_or_else(|e| panic!("{e}"));
                    for c in 0..3 {
                        let (w, w2) = (r.hi[c] as f64 - r.lo[c] as f64, hi2[c] as f64 - lo2[c] as f64);
                        if w.is_finite() && w2.is_finite() && w2 > 0.0 {
                            ratios.push(w / w2);
                        }
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    failures.push(e);
                    break;
                }
            }
        }
        ratios.sort_by(f64::total_cmp);
        narrower.push((path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(), ratios.get(ratios.len() / 2).copied().unwrap_or(1.0)));
    }
    let dir = common::root().join("shaders");
    for seed in 0..120u64 {
        let source = testgen::shader_from_seed(seed);
        let shader = compile_source(&format!("gen{seed}.sl"), &source, Some(&dir)).unwrap_or_else(|e| panic!("seed {seed}:\n{source}\n{e}"));
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let params = jit.shader().default_params();
        let mut rng = Rng::new(seed + 1000);
        for _ in 0..12 {
            let (points, l, dirs) = random_cluster(&mut rng, 1);
            if let Err(e) = check_s2_unit(&jit, &points[0], &l, &dirs, &params) {
                failures.push(format!("seed {seed}:\n{source}\n{e}"));
                break;
            }
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures.join("\n\n"));
    eprintln!("median width of s2 for unit inputs over s2's: {}", narrower.iter().map(|(f, r)| format!("{f} {r:.2}")).collect::<Vec<_>>().join(", "));
    let (_, phong) = narrower.iter().find(|(f, _)| f == "phong").unwrap_or_else(|| panic!("phong.sl missing from {narrower:?}"));
    assert!(*phong < 0.5, "phong: median width of s2 for unit inputs {phong:.3}x s2's ({narrower:?})");
}
