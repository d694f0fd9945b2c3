//! The hand-written diffuse, Phong and Ward bounds hold against the JIT-compiled point
//! shaders (the oracle): for random clusters of receivers (spread normals, view vectors and
//! tangents, grazing ones included), random boxes of light directions from a single
//! direction to a wide one, and parameters from broad to sharp lobes. Scenes test the
//! bounds where renders put them (tests/mdlc.rs, `--check-bounds`); this covers the corners
//! that scenes rarely reach. It found two: pow(R.L, 2000) turns the shader's f32 error in
//! R.L into 1e-4 relative, and underflowed lobes are subnormals a rounding step off.

mod common;

use std::sync::Arc;

use glam::{DVec3, Vec3};
use shadecut::compile::compile_file;
use shadecut::abi::PointInputs;
use shadecut::jit::JitShader;
use shadecut::render::integrator::lightcuts::analytic::{Directions, Receivers, bound};
use shadecut::render::integrator::lightcuts::bounds::normalized_box;
use shadecut::render::material::{AnalyticModel, Material, ShadingPoint};
use shadecut::render::sampling::Rng;

fn unit(r: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

fn material(model: &str, values: &[(&str, [f32; 3])]) -> Material {
    let shader = compile_file(&common::root().join(format!("shaders/{model}.sl"))).unwrap_or_else(|e| panic!("{e}"));
    let mut params = shader.default_params();
    for (name, v) in values {
        params[shader.param_index(name).unwrap_or_else(|| panic!("{model}.sl has no {name}"))] = *v;
    }
    let analytic = AnalyticModel::new(model, &shader, &params).unwrap_or_else(|e| panic!("{e}"));
    let shader = Arc::new(JitShader::new(shader).unwrap_or_else(|e| panic!("{e}")));
    Material { name: model.into(), shader, params, two_sided: false, analytic: Some(analytic) }
}

/// A receiver whose normal is `n0` turned by up to `spread`, seen from the side its normal
/// faces (down to grazing), with a tangent roughly across the normal.
fn receiver(r: &mut Rng, n0: Vec3, spread: f32) -> ShadingPoint {
    let n = (n0 + unit(r) * spread).normalize();
    let mut v = unit(r);
    if v.dot(n) < 0.0 {
        v = -v;
    }
    let i = -v;
    let t = (unit(r) - n * 0.5 * n.dot(unit(r))).normalize();
    let p = Vec3::new(r.uniform(), r.uniform(), r.uniform());
    let inputs = PointInputs { p: p.to_array(), n: n.to_array(), ng: n.to_array(), i: i.to_array(), l: n.to_array(), dpdu: t.to_array(), s: r.uniform(), t: r.uniform() };
    ShadingPoint { inputs, p, n, ng: n }
}

#[test]
fn hand_written_bounds_hold_for_random_receiver_clusters_and_direction_boxes() {
    let mut r = Rng::new(77, 0, 0);
    let materials: Vec<Material> = vec![
        material("diffuse", &[("Kd", [0.8, 0.5, 0.2])]),
        material("phong", &[("Kd", [0.3; 3]), ("Ks", [0.6; 3]), ("exponent", [0.5; 3])]),
        material("phong", &[("Kd", [0.2; 3]), ("Ks", [0.7; 3]), ("exponent", [40.0; 3])]),
        material("phong", &[("Kd", [0.0; 3]), ("Ks", [0.95; 3]), ("exponent", [2000.0; 3])]),
        material("ward", &[("Kd", [0.2; 3]), ("Ks", [0.6; 3]), ("alpha_x", [0.4; 3]), ("alpha_y", [0.15; 3])]),
        material("ward", &[("Kd", [0.0; 3]), ("Ks", [0.9; 3]), ("alpha_x", [0.03; 3]), ("alpha_y", [0.03; 3])]),
    ];
    let (mut checks, mut violations, mut first) = (0u64, 0u64, String::new());
    for trial in 0..100000 {
        let mat = &materials[trial % materials.len()];
        let model = mat.analytic.expect("every material here has a model");
        let spread = [0.0f32, 1e-3, 0.05, 0.3, 1.0][(trial / 6) % 5];
        let n0 = unit(&mut r);
        let points: Vec<ShadingPoint> = (0..1 + trial % 5).map(|_| receiver(&mut r, n0, spread)).collect();
        let rx = points[1..].iter().fold(Receivers::at(&points[0]), |acc, sp| acc.union(&Receivers::at(sp)));
        // A box of light vectors around a direction near the normal, from a point to wide.
        let c = (n0 + unit(&mut r) * 1.2).normalize().as_dvec3();
        let half = [0.0, 1e-3, 0.03, 0.2, 0.6][(trial / 30) % 5];
        let (lo, hi) = (c - DVec3::splat(half), c + DVec3::splat(half));
        let dirs = Directions { lo, hi, unit: normalized_box(lo, hi) };
        let b = bound(&model, &rx, &dirs);
        for _ in 0..40 {
            let v = lo + (hi - lo) * DVec3::new(r.uniform() as f64, r.uniform() as f64, r.uniform() as f64);
            if v.length() == 0.0 {
                continue;
            }
            let l = v.normalize().as_vec3();
            for sp in &points {
                let f = mat.eval(sp, l);
                if !f.is_finite() {
                    continue;
                }
                checks += 1;
                if f.cmpgt(b).any() {
                    violations += 1;
                    if first.is_empty() {
                        first = format!("{model:?}: s1 {f} above the bound {b} at L {l} (spread {spread}, half {half}, {} points)", points.len());
                    }
                }
            }
        }
    }
    eprintln!("{violations} violations in {checks} checks");
    assert!(checks > 10_000_000, "{checks}");
    assert_eq!(violations, 0, "the first: {first}");
}
