//! What an importance function costs and how tight it is, on every library shader
//! (shaders/*.sl, default parameters, and the sharp lobes of scenes/glossy.toml): per build
//! the s2 calls and the microseconds (one thread, the median over the shading points; the
//! time of one s1 call beside it, for scale), and the tightness `Z / ∫ s1 dω` (max channel),
//! its median and 99th percentile over 200 random shading points, for several K. The
//! integral is estimated once per point, from 4096 samples of a fine importance function
//! (depth 2, K = 1024: weights at most its own Z, close to the integral), not from the
//! function under test, whose few samples in a sharp lobe would make the estimate noisy.
//!
//! ```sh
//! cargo run --release --example importance_cost              # K = 0, 16, 64, 256
//! cargo run --release --example importance_cost -- 1:16 0:8  # DEPTH:K settings instead
//! cargo run --release --example importance_cost -- unit      # by s2 for unit inputs
//! ```
//!
//! With `unit` the function under test is built by s2 for unit inputs (the unit-input facts,
//! `JitShader::bound_s2_unit`); without, by s2. With `table` it is the material's
//! view-binned table's bin at the point (`render::importance::table`, as the photon mapper
//! and the path tracer use it where a material has one; "refused" where the probe or the
//! analysis refuses the material), and the time is a lookup's, the bins' builds apart.

use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;
use shadecut::abi::{PointInputs, Variant};
use shadecut::compile::compile_file;
use shadecut::jit::JitShader;
use shadecut::render::importance::table::ViewTable;
use shadecut::render::importance::{BuildSettings, Importance, ImportanceFunction};
use shadecut::render::material::{Material, ShadingPoint};
use shadecut::render::sampling::Rng;

const POINTS: usize = 200;
const SAMPLES: usize = 4096;
const FINE: BuildSettings = BuildSettings { initial_depth: 2, refinements: 1024, max_depth: 20 };

fn unit(r: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

/// A shading point with a random normal, seen from its side, a tangent across the normal,
/// and random position and texture coordinates in [0, 1).
fn point(r: &mut Rng) -> ShadingPoint {
    let n = unit(r);
    let mut v = unit(r);
    if v.dot(n) < 0.0 {
        v = -v;
    }
    let t = unit(r).cross(n).normalize();
    let p = Vec3::new(r.uniform(), r.uniform(), r.uniform());
    let inputs = PointInputs { p: p.to_array(), n: n.to_array(), ng: n.to_array(), i: (-v).to_array(), l: n.to_array(), dpdu: t.to_array(), s: r.uniform(), t: r.uniform() };
    ShadingPoint { inputs, p, n, ng: n }
}

fn material(file: &str, values: &[(&str, [f32; 3])]) -> Material {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders").join(file);
    let shader = compile_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut params = shader.default_params();
    for (name, v) in values {
        params[shader.param_index(name).unwrap_or_else(|| panic!("{file} has no {name}"))] = *v;
    }
    let name = if values.is_empty() { file.to_string() } else { format!("{file} {}", values.iter().map(|(n, v)| format!("{n}={}", v[0])).collect::<Vec<_>>().join(" ")) };
    let m = Material { name, shader: Arc::new(JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"))), params, two_sided: false, analytic: None };
    m.prepare(Variant::S2).unwrap_or_else(|e| panic!("{e}"));
    m
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let table = std::env::args().any(|a| a == "table");
    let unit = table || std::env::args().any(|a| a == "unit");
    let settings: Vec<BuildSettings> = {
        let given: Vec<BuildSettings> = std::env::args()
            .skip(1)
            .filter(|a| a != "unit" && a != "table")
            .map(|s| {
                let (d, k) = s.split_once(':').unwrap_or_else(|| panic!("{s}: expected DEPTH:K"));
                BuildSettings { initial_depth: d.parse().expect("DEPTH"), refinements: k.parse().expect("K"), ..BuildSettings::default() }
            })
            .collect();
        if given.is_empty() { [0, 16, 64, 256].map(|k| BuildSettings { refinements: k, ..BuildSettings::default() }).to_vec() } else { given }
    };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files: Vec<String> = std::fs::read_dir(&dir).expect("shaders/").filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".sl")).collect();
    files.sort();
    let mut materials: Vec<Material> = files.iter().map(|f| material(f, &[])).collect();
    materials.push(material("phong.sl", &[("Kd", [0.05; 3]), ("Ks", [0.9; 3]), ("exponent", [800.0; 3])]));
    materials.push(material("ward.sl", &[("Kd", [0.02; 3]), ("Ks", [0.9; 3]), ("alpha_x", [0.04; 3]), ("alpha_y", [0.1; 3])]));
    materials.push(material("ggx.sl", &[("Kd", [0.0; 3]), ("F0", [0.95, 0.8, 0.45]), ("roughness", [0.12; 3])]));
    materials.push(material("ggx.sl", &[("Kd", [0.0; 3]), ("F0", [0.95, 0.9, 0.8]), ("roughness", [0.1; 3])]));
    materials.push(material("ggx.sl", &[("Kd", [0.0; 3]), ("F0", [0.95, 0.9, 0.8]), ("roughness", [0.05; 3])]));
    println!("{POINTS} random shading points per shader, {SAMPLES} samples each, built {}; load {}", if table { "from view-binned tables" } else if unit { "by s2 for unit inputs" } else { "by s2" }, std::fs::read_to_string("/proc/loadavg").unwrap_or_default().trim());
    if unit {
        for m in &materials {
            m.prepare_s2_unit().unwrap_or_else(|e| panic!("{e}"));
        }
    }
    println!("| shader | depth | K | s2 per build | µs per build | µs per s1 | Z/∫s1 median | p99 | unbounded |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for m in &materials {
        for s in &settings {
            let view_table = if table {
                match ViewTable::for_material(m, s) {
                    Some(t) => Some(t),
                    None => {
                        println!("| {} | {} | {} | refused | | | | | |", m.name, s.initial_depth, s.refinements);
                        continue;
                    }
                }
            } else {
                None
            };
            let mut r = Rng::new(13, 0, 0);
            let (mut ratios, mut build_us, mut s1_us, mut evals, mut unbounded) = (Vec::new(), Vec::new(), Vec::new(), 0, 0);
            for _ in 0..POINTS {
                let sp = point(&mut r);
                let fine = ImportanceFunction::build(m, &sp, &FINE);
                let dirs: Vec<(Vec3, f32)> = (0..SAMPLES).map(|_| fine.sample([r.uniform(), r.uniform()])).collect();
                if let Some(vt) = &view_table {
                    vt.at(m, &sp); // the bin's build, apart from the lookup's time
                }
                let t = Instant::now();
                let (f, made) = Importance::at(m, view_table.as_ref(), &sp, s);
                build_us.push(t.elapsed().as_secs_f64() * 1e6);
                evals = made;
                unbounded += usize::from(!f.is_bounded());
                let t = Instant::now();
                let mu: f64 = dirs.iter().map(|&(d, p)| if p > 0.0 { m.eval(&sp, d).max_element() as f64 / p as f64 } else { 0.0 }).sum::<f64>() / SAMPLES as f64;
                s1_us.push(t.elapsed().as_secs_f64() * 1e6 / SAMPLES as f64);
                if mu > 0.0 && f.is_bounded() {
                    ratios.push(f.z() / mu);
                }
            }
            println!(
                "| {} | {} | {} | {evals} | {:.1} | {:.3} | {:.2} | {:.2} | {unbounded}/{POINTS} |",
                m.name,
                s.initial_depth,
                s.refinements,
                quantile(&mut build_us, 0.5),
                quantile(&mut s1_us, 0.5),
                quantile(&mut ratios.clone(), 0.5),
                quantile(&mut ratios, 0.99)
            );
        }
    }
}
