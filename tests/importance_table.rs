//! The view-binned importance tables (src/render/importance/table.rs) and what they rest on:
//! the rotation-invariance analysis (src/ir/invariance.rs), s3 for unit inputs (JIT against
//! interpreter, and the bound over the boxes' unit members), and the tables' own densities
//! and weights at random points of the world, against point builds; the memory budget.

mod common;

use std::sync::Arc;

use glam::{Mat3, Vec3};
use shadecut::abi::{BoxInputs, PointInputs, Variant};
use shadecut::compile::{compile_file, compile_source};
use shadecut::interp;
use shadecut::ir::invariance::is_rotation_invariant;
use shadecut::jit::JitShader;
use shadecut::render::importance::table::{BINS, Frame, ViewTable, views};
use shadecut::render::importance::{BuildSettings, Importance, ImportanceFunction};
use shadecut::render::material::{Material, ShadingPoint};
use shadecut::testkit::soundness::Rng;
use shadecut::testkit::testgen;
use shadecut_runtime::Interval;

fn library(name: &str) -> shadecut::compile::Shader {
    compile_file(&common::root().join(format!("shaders/{name}.sl"))).unwrap_or_else(|e| panic!("{e}"))
}

fn source(text: &str) -> shadecut::compile::Shader {
    compile_source("probe.sl", text, None).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_analysis_accepts_shaders_of_n_i_l_and_refuses_the_rest() {
    for name in ["diffuse", "phong", "blinn_phong", "ggx", "uber"] {
        assert!(is_rotation_invariant(&library(name).program), "{name}.sl refused");
    }
    // Tangents (ward, hair), positions (checker, marble, wood), texture coordinates and
    // bumped normals (textured_ward, glossy_normalmap).
    for name in ["ward", "hair", "checker", "marble", "wood", "textured_ward", "glossy_normalmap"] {
        assert!(!is_rotation_invariant(&library(name).program), "{name}.sl accepted");
    }
    let accepted = [
        "color s() { vector H = normalize(L - I); return color(pow(max(dot(N, H), 0), 20)) * max(dot(N, L), 0); }",
        "color s(float k = 2) { vector R = reflect(I, N); float d = length(R * k + L); return color(d, d * d, 1); }",
        "color s() { vector V = -I; if (dot(N, V) > 0.5) { V = -V; } return color(dot(V, L)); }",
    ];
    for text in accepted {
        assert!(is_rotation_invariant(&source(text).program), "refused: {text}");
    }
    let refused = [
        "color s() { return color(N.y * dot(N, L)); }",
        "color s() { return color(max(dot(N, vector(0, 1, 0)), 0) * dot(N, L)); }",
        "color s(color Kd = color(0.5)) { vector M = N * Kd; return color(dot(M, L)); }",
        "color s() { return color(dot(abs(N), L)); }",
        "color s() { return N * dot(N, L); }",
        "color s() { return color(dot(N, L) * dot(P, P)); }",
        "color s() { vector V = -I; if (N.x > 0) { V = L; } return color(dot(V, L)); }",
    ];
    for text in refused {
        assert!(!is_rotation_invariant(&source(text).program), "accepted: {text}");
    }
}

/// A rotation from three angles.
fn rotation(rng: &mut Rng) -> Mat3 {
    Mat3::from_euler(glam::EulerRot::ZYX, rng.range(0.0, 6.3), rng.range(-1.5, 1.5), rng.range(0.0, 6.3))
}

fn unit(rng: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        if v.length_squared() > 1e-3 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

fn inputs(n: Vec3, i: Vec3, l: Vec3) -> PointInputs {
    PointInputs { p: [0.3, 0.2, 0.1], n: n.to_array(), ng: n.to_array(), i: i.to_array(), l: l.to_array(), dpdu: n.any_orthonormal_vector().to_array(), s: 0.25, t: 0.75 }
}

/// Whether s1 agrees with itself under rotations at most points (a branch can flip on the
/// rounding of a rotated input, so a few may differ), and the number of points compared.
fn agrees_under_rotation(jit: &JitShader, params: &[[f32; 3]], rng: &mut Rng) -> Result<(), String> {
    let mut differ = 0;
    for _ in 0..200 {
        let (n, i, l) = (unit(rng), unit(rng), unit(rng));
        let r = rotation(rng);
        let a = Vec3::from_array(jit.eval(&inputs(n, i, l), params));
        let b = Vec3::from_array(jit.eval(&inputs(r * n, r * i, r * l), params));
        let close = (a - b).abs().cmple(Vec3::splat(1e-4) + 1e-3 * a.abs().max(b.abs())).all() || (a.is_nan() && b.is_nan());
        if !close {
            differ += 1;
        }
    }
    if differ > 4 { Err(format!("s1 changed under rotation at {differ} of 200 points")) } else { Ok(()) }
}

/// What the analysis accepts is invariant in fact (generated programs and the library),
/// and the check can tell: shaders it refuses for reading a component do change.
#[test]
fn what_the_analysis_accepts_is_invariant() {
    let mut rng = Rng::new(5);
    let mut accepted = 0;
    let mut failures = Vec::new();
    let dir = common::root().join("shaders");
    for seed in 0..3000u64 {
        let text = testgen::shader_from_seed(seed);
        let shader = compile_source(&format!("gen{seed}.sl"), &text, Some(&dir)).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        if !is_rotation_invariant(&shader.program) {
            continue;
        }
        accepted += 1;
        let jit = JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"));
        let params = jit.shader().default_params();
        if let Err(e) = agrees_under_rotation(&jit, &params, &mut rng) {
            failures.push(format!("seed {seed}: {e}\n{text}"));
        }
    }
    // Every library shader the analysis accepts (uber too: its rim, sheen and clearcoat
    // read only N, I and L), at default and random parameters.
    for path in common::shader_files(&common::root().join("shaders")) {
        let shader = compile_file(&path).unwrap_or_else(|e| panic!("{e}"));
        if !is_rotation_invariant(&shader.program) {
            continue;
        }
        let jit = JitShader::new(shader).unwrap();
        for k in 0..4 {
            let params = common::random_params(jit.shader(), &mut rng, k);
            if let Err(e) = agrees_under_rotation(&jit, &params, &mut rng) {
                failures.push(format!("{}: {e}", path.display()));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(accepted >= 10, "only {accepted} of 3000 generated programs accepted: the check sees too few");
    let component = JitShader::new(source("color s() { return color(N.y * max(dot(N, L), 0)); }")).unwrap();
    assert!(agrees_under_rotation(&component, &[], &mut rng).is_err(), "a shader reading N.y agreed under rotation");
}

/// s3 for unit inputs: the JIT equals the interpreter bit for bit, lies within s3, and holds
/// s1 at unit members of the boxes (views of a bin, light directions of a small box).
#[test]
fn s3_for_unit_inputs_agrees_and_bounds_unit_members() {
    let mut rng = Rng::new(9);
    let mut failures = Vec::new();
    for name in ["diffuse", "phong", "blinn_phong", "ggx"] {
        let jit = JitShader::new(library(name)).unwrap();
        let shader = jit.shader();
        for k in 0..60 {
            let params = if k % 2 == 0 { shader.default_params() } else { common::random_params(shader, &mut rng, 1) };
            let theta = rng.range(0.0, 1.55) as f64;
            let width = [1e-3, 0.01, 0.1][k % 3];
            let n = [Interval::point(0.0), Interval::point(0.0), Interval::point(1.0)];
            let centre = unit(&mut rng);
            let l = [0, 1, 2].map(|c| Interval::new((centre[c] - 0.05).max(-1.0), (centre[c] + 0.05).min(1.0)));
            let mut b = BoxInputs::from_point(&inputs(Vec3::Z, -Vec3::Z, Vec3::Z));
            b.n = n;
            b.ng = n;
            b.i = views(theta, theta + width);
            b.l = l;
            let jit_b = jit.bound_s3_unit(&b, &params).unwrap();
            let interp_b = interp::eval_bounds_unit(&shader.program, shader.lifting(Variant::S3), &b, &params, &shader.textures);
            if interp_b != Some(jit_b) && !(interp_b.is_none() && jit_b.1.iter().any(|h| h.is_nan() || h.is_infinite())) {
                failures.push(format!("{name}: JIT {jit_b:?} against the interpreter {interp_b:?}"));
            }
            let s3 = jit.bound_s3(&b, &params).unwrap();
            for c in 0..3 {
                if jit_b.1[c] > s3.1[c] {
                    failures.push(format!("{name}: s3 for unit inputs {} above s3 {}", jit_b.1[c], s3.1[c]));
                }
            }
            for _ in 0..50 {
                let t = theta + width * rng.unit() as f64;
                let v = Vec3::new(t.sin() as f32, 0.0, t.cos() as f32).normalize();
                let dir = loop {
                    let d = (centre + 0.05 * Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0))).normalize();
                    if (0..3).all(|c| l[c].lo <= d[c] && d[c] <= l[c].hi) {
                        break d;
                    }
                };
                if !(0..3).all(|c| b.i[c].lo <= -v[c] && -v[c] <= b.i[c].hi) {
                    continue;
                }
                let s1 = jit.eval(&inputs(Vec3::Z, -v, dir), &params);
                for c in 0..3 {
                    if s1[c].is_finite() && !(s1[c] <= jit_b.1[c]) {
                        failures.push(format!("{name}: s1 {} above the bound {} at view {v} light {dir}", s1[c], jit_b.1[c]));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} failure(s):\n{}", failures.len(), failures[..failures.len().min(10)].join("\n"));
}

fn material(name: &str, values: &[(&str, [f32; 3])]) -> Material {
    let shader = library(name);
    let mut params = shader.default_params();
    for (key, v) in values {
        params[shader.param_index(key).unwrap()] = *v;
    }
    let m = Material { name: format!("{name} {values:?}"), shader: Arc::new(JitShader::new(shader).unwrap()), params, two_sided: false, analytic: None };
    m.prepare(Variant::S2).unwrap();
    m.prepare_s2_unit().unwrap();
    m
}

fn world_point(rng: &mut Rng) -> ShadingPoint {
    let n = unit(rng);
    let mut v = unit(rng);
    if v.dot(n) < 0.0 {
        v = -v;
    }
    let inputs = inputs(n, -v, n);
    ShadingPoint { inputs, p: Vec3::from_array(inputs.p), n, ng: n }
}

const SHARP: BuildSettings = BuildSettings { initial_depth: 1, refinements: 256, max_depth: 20 };

/// At random points of the world: every weight `s1 / pdf` of a table's sample is at most its
/// bin's `Z` up to the frame change's rounding, the mean weight estimates the
/// same integral as a point build's (within 5 standard errors), and the bins are about as
/// tight as point builds. Phong 800 is refused by the probe (its mirror direction loses
/// its correlation with L over a box of views), ward by the analysis.
#[test]
fn tables_sample_within_their_bound_and_agree_with_point_builds() {
    // With each case, the relative slope of s1 in a cosine near its peak: the rounding of the
    // frame change moves a cosine by a few ulps (8 allowed), and s1 by that times the slope
    // (GGX: `4 / α²`, α = roughness²; Blinn-Phong: its exponent, 64 by default; diffuse: 1).
    let cases = [
        (material("ggx", &[("Kd", [0.0; 3]), ("F0", [0.95, 0.9, 0.8]), ("roughness", [0.1; 3])]), 4.0 / 1e-4),
        (material("ggx", &[]), 4.0 / 0.0081),
        (material("blinn_phong", &[]), 64.0),
        (material("diffuse", &[("Kd", [0.8, 0.5, 0.2])]), 1.0),
    ];
    let mut rng = Rng::new(21);
    for (m, slope) in &cases {
        let rounding = 1e-6 + 8.0 * f32::EPSILON as f64 / 2.0 * slope;
        let table = ViewTable::for_material(m, &SHARP).unwrap_or_else(|| panic!("{}: no table", m.name));
        let (mut worst, mut looser) = (0.0f64, Vec::new());
        for _ in 0..40 {
            let sp = world_point(&mut rng);
            let frame = Frame::at(&sp).expect("unit directions");
            assert!(frame.bin() < BINS);
            let (imp, _) = Importance::at(m, Some(&table), &sp, &SHARP);
            assert!(matches!(imp, Importance::Binned(_)));
            let point = ImportanceFunction::build(m, &sp, &SHARP);
            looser.push(imp.z() / point.z());
            let n = 4000;
            let (mut sum, mut sum2, mut point_sum, mut point_sum2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for _ in 0..n {
                let s = imp.sample_leaf([rng.unit(), rng.unit()]);
                assert_eq!(s.pdf, imp.pdf(s.dir), "{}: the sample's pdf is not the density's", m.name);
                let w = if s.pdf > 0.0 { m.eval(&sp, s.dir).max_element() as f64 / s.pdf as f64 } else { 0.0 };
                worst = worst.max(w / imp.z());
                sum += w;
                sum2 += w * w;
                let (d, p) = point.sample([rng.unit(), rng.unit()]);
                let wp = if p > 0.0 { m.eval(&sp, d).max_element() as f64 / p as f64 } else { 0.0 };
                point_sum += wp;
                point_sum2 += wp * wp;
            }
            let (mean, point_mean) = (sum / n as f64, point_sum / n as f64);
            let se = ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64 + (point_sum2 / n as f64 - point_mean * point_mean).max(0.0) / n as f64).sqrt();
            assert!((mean - point_mean).abs() <= 5.0 * se + 1e-6 * point_mean, "{}: the table's mean weight {mean} against the point build's {point_mean} (se {se})", m.name);
        }
        assert!(worst <= 1.0 + rounding, "{}: a weight {worst} times its bin's Z (the rounding allows {rounding})", m.name);
        looser.sort_by(f64::total_cmp);
        let median = looser[looser.len() / 2];
        eprintln!("{}: bin Z / point Z median {median:.3}, max {:.3}; largest weight / Z {worst:.6}; {} bins built", m.name, looser[looser.len() - 1], table.built());
        assert!(median <= 1.5, "{}: bins {median}x looser than point builds", m.name);
    }
    assert!(ViewTable::for_material(&material("phong", &[("Kd", [0.05; 3]), ("Ks", [0.9; 3]), ("exponent", [800.0; 3])]), &SHARP).is_none(), "Phong 800 got a table");
    assert!(ViewTable::for_material(&material("ward", &[]), &SHARP).is_none(), "ward got a table");
}

/// Tables that could outgrow the memory budget once every bin is built are not made, and
/// the stats say so; within the budget they are.
#[test]
fn tables_over_the_memory_budget_are_not_made() {
    use shadecut::budget::MemoryBudget;
    use shadecut::render::integrator::photon::{PhotonSettings, view_tables};
    use shadecut::render::scene::{Overrides, Scene};
    use shadecut::render::stats::Stats;
    let scene = Scene::load(&common::root().join("scenes/caustic.toml"), &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"));
    for m in &scene.materials {
        m.prepare(Variant::S2).unwrap();
    }
    let settings = PhotonSettings::of_scene(&scene);
    let n = scene.materials.len();
    let (sharp, cosine) = (vec![true; n], vec![false; n]);
    let mut stats = Stats::default();
    let roomy = view_tables(&scene, &settings, &sharp, &cosine, &MemoryBudget { bytes: 1 << 40 }, &mut stats);
    let need = roomy.max_bytes();
    assert!(roomy.get(0).is_some() && need > 1 << 20, "the caustic scene's tables: {need} bytes");
    let tight = view_tables(&scene, &settings, &sharp, &cosine, &MemoryBudget { bytes: need - 1 }, &mut stats);
    assert!((0..n).all(|m| tight.get(m).is_none()), "tables made over the budget");
    assert!(stats.notes.iter().any(|(k, t)| k == "view-binned importance budget" && t.starts_with("off:")), "{:?}", stats.notes);
}
