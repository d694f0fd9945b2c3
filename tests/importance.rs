//! The importance function (src/render/importance) on the library shaders: its cell values
//! bound s1, its pdf integrates to 1, sampling follows the pdf (chi-square), every weight
//! s1/pdf is at most Z, Z bounds ∫ s1 and the weights estimate it, a build
//! costs exactly 6·4^d + 4K s2 calls, and a shader whose bound stays infinite still gives a
//! finite, normalized pdf. Seeded, so each run checks the same directions. `--nocapture`
//! prints the tightness Z / ∫ s1 per shader.

mod common;

use std::f64::consts::PI;
use std::sync::Arc;

use glam::Vec3;
use shadecut::abi::{PointInputs, Variant};
use shadecut::compile::{compile_file, compile_source};
use shadecut::jit::JitShader;
use shadecut::render::importance::{BuildSettings, ImportanceFunction, cell_value, cube};
use shadecut::render::integrator::path::PATH_IMPORTANCE;
use shadecut::render::material::{Material, ShadingPoint};
use shadecut::render::sampling::Rng;

fn material(model: &str, values: &[(&str, [f32; 3])]) -> Material {
    let shader = compile_file(&common::root().join(format!("shaders/{model}.sl"))).unwrap_or_else(|e| panic!("{e}"));
    let mut params = shader.default_params();
    for (name, v) in values {
        params[shader.param_index(name).unwrap_or_else(|| panic!("{model}.sl has no {name}"))] = *v;
    }
    let label = format!("{model} {values:?}");
    let m = Material { name: label, shader: Arc::new(JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"))), params, two_sided: false, analytic: None };
    m.prepare(Variant::S2).unwrap_or_else(|e| panic!("{e}"));
    m
}

/// The library shaders, broad and sharp lobes (Phong 2000, Blinn 1000, Ward 0.02, GGX 0.02).
fn materials() -> Vec<Material> {
    vec![
        material("diffuse", &[("Kd", [0.8, 0.5, 0.2])]),
        material("phong", &[("Kd", [0.3; 3]), ("Ks", [0.6; 3]), ("exponent", [32.0; 3])]),
        material("phong", &[("Kd", [0.0; 3]), ("Ks", [0.95; 3]), ("exponent", [2000.0; 3])]),
        material("ward", &[("Kd", [0.2; 3]), ("Ks", [0.6; 3]), ("alpha_x", [0.4; 3]), ("alpha_y", [0.15; 3])]),
        material("ward", &[("Kd", [0.0; 3]), ("Ks", [0.9; 3]), ("alpha_x", [0.02; 3]), ("alpha_y", [0.05; 3])]),
        material("ggx", &[("roughness", [0.5; 3]), ("F0", [0.04; 3]), ("Kd", [0.8; 3])]),
        material("ggx", &[("roughness", [0.02; 3]), ("F0", [0.9, 0.6, 0.3]), ("Kd", [0.0; 3])]),
        material("blinn_phong", &[]),
        material("blinn_phong", &[("Kd", [0.05; 3]), ("Ks", [0.9; 3]), ("exponent", [1000.0; 3])]),
    ]
}

fn unit(r: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * 2.0 - 1.0;
        if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

/// A shading point with a random normal, seen from its side (grazing when `k % 4 == 3`), with
/// a tangent across the normal.
fn point(r: &mut Rng, k: usize) -> ShadingPoint {
    let n = unit(r);
    let mut v = unit(r);
    if v.dot(n) < 0.0 {
        v = -v;
    }
    if k % 4 == 3 {
        v = (v - n * v.dot(n) + n * 0.02).normalize();
    }
    let t = (unit(r).cross(n)).normalize();
    let p = Vec3::new(r.uniform(), r.uniform(), r.uniform());
    let inputs = PointInputs { p: p.to_array(), n: n.to_array(), ng: n.to_array(), i: (-v).to_array(), l: n.to_array(), dpdu: t.to_array(), s: r.uniform(), t: r.uniform() };
    ShadingPoint { inputs, p, n, ng: n }
}

fn settings(k: u32) -> BuildSettings {
    BuildSettings { refinements: k, ..BuildSettings::default() }
}

fn max_channel(c: Vec3) -> f32 {
    c.max_element()
}

/// Some builds: every material at a few points.
fn builds(points: usize, k: u32, seed: u64) -> Vec<(Material, ShadingPoint, ImportanceFunction)> {
    builds_with(points, &settings(k), seed)
}

fn builds_with(points: usize, settings: &BuildSettings, seed: u64) -> Vec<(Material, ShadingPoint, ImportanceFunction)> {
    let mut r = Rng::new(seed, 0, 0);
    let mut out = Vec::new();
    for m in materials() {
        for j in 0..points {
            let sp = point(&mut r, j);
            let f = ImportanceFunction::build(&m, &sp, settings);
            out.push((m.clone(), sp, f));
        }
    }
    out
}

/// Directions of cell `c`: its corners, edge midpoints and `random` random points, each
/// normalized in f32 and in f64.
fn directions_in(c: &cube::Cell, random: usize, r: &mut Rng) -> Vec<Vec3> {
    let mut uv: Vec<(f32, f32)> = vec![(c.u0, c.v0), (c.u1, c.v0), (c.u0, c.v1), (c.u1, c.v1), (0.5 * (c.u0 + c.u1), c.v0), (c.u1, 0.5 * (c.v0 + c.v1))];
    uv.extend((0..random).map(|_| (c.u0 + r.uniform() * (c.u1 - c.u0), c.v0 + r.uniform() * (c.v1 - c.v0))));
    uv.into_iter()
        .flat_map(|(u, v)| {
            let w = cube::to_world(c.face, u as f64, v as f64);
            [w.as_vec3().normalize(), w.normalize().as_vec3()]
        })
        .collect()
}

#[test]
fn a_cell_value_bounds_s1_for_directions_in_the_cell() {
    let mut r = Rng::new(1, 1, 0);
    let (mut checks, mut violations, mut first) = (0u64, 0u64, String::new());
    // Whole faces (depth 0, no refinement: cells holding a face's centre) to deep leaves.
    let all = [(0, 0), (0, 8), (1, 48), (2, 16)].into_iter().flat_map(|(d, k)| builds_with(3, &BuildSettings { initial_depth: d, refinements: k, max_depth: 20 }, 11 + d as u64));
    for (m, sp, f) in all {
        // s1 <= +inf holds trivially: an unbounded leaf (GGX's s2 is infinite on some cells)
        // checks nothing, but the bounded leaves of the same build still do.
        for i in 0..f.leaf_count() {
            let leaf = f.leaf(i);
            let c = leaf.cell;
            for dir in directions_in(&c, 40, &mut r) {
                let s1 = m.eval(&sp, dir);
                checks += 1;
                if !(s1.cmple(Vec3::splat(leaf.value)).all()) {
                    violations += 1;
                    if first.is_empty() {
                        first = format!("{}: leaf {i} {c:?} value {} < s1 {s1:?} at {dir:?}", m.name, leaf.value);
                    }
                }
            }
        }
    }
    assert!(checks > 100_000, "{checks}");
    assert_eq!(violations, 0, "{violations} of {checks} directions above their cell's value; first: {first}");
}

/// The integral over the sphere of `f.pdf`, by adaptive quadrature that knows nothing of
/// `f`'s leaves: each cube face is split into quadrants (at least 3 times, at most 20, the
/// builds' `max_depth`, below which no leaf is split) until the pdf queried at 29 points of
/// a cell (a 5×5 lattice, which meets every quarter-width dyadic square of the cell, and the
/// four corners moved a hair inside) is one value; the cell then adds that value times its
/// closed-form solid angle. Returns (integral, solid angle covered, cells integrated).
fn integrate_pdf(f: &ImportanceFunction) -> (f64, f64, usize) {
    fn cell(f: &ImportanceFunction, c: cube::Cell, depth: u32, out: &mut (f64, f64, usize)) {
        let at = |a: f64, b: f64| {
            let (u, v) = (c.u0 as f64 + a * (c.u1 - c.u0) as f64, c.v0 as f64 + b * (c.v1 - c.v0) as f64);
            f.pdf(cube::to_world(c.face, u, v).normalize().as_vec3())
        };
        let (lo, hi) = (1e-3, 1.0 - 1e-3);
        let lattice = (0..25).map(|k| ((k % 5) as f64 * 0.2 + 0.1, (k / 5) as f64 * 0.2 + 0.1));
        let mut points = lattice.chain([(lo, lo), (hi, lo), (lo, hi), (hi, hi)]);
        let first = at(0.5, 0.5);
        let uniform = points.all(|(a, b)| at(a, b) == first);
        if (uniform && depth >= 3) || depth == 20 {
            out.0 += first as f64 * c.solid_angle();
            out.1 += c.solid_angle();
            out.2 += 1;
        } else {
            for child in c.split() {
                cell(f, child, depth + 1, out);
            }
        }
    }
    let mut out = (0.0, 0.0, 0);
    for face in 0..6u8 {
        cell(f, cube::Cell::face(face), 0, &mut out);
    }
    out
}

#[test]
fn the_pdf_integrates_to_one() {
    // The pdf the sampler reports, integrated over the sphere by quadrature (independent of
    // the leaf tables and of Z): 1 up to the f32 rounding of each pdf value (2^-24 relative).
    for (m, _, f) in builds(3, 64, 12) {
        let (mass, omega, cells) = integrate_pdf(&f);
        eprintln!("{}: ∫ pdf dω - 1 = {:.2e} over {cells} cells ({} leaves)", m.name, mass - 1.0, f.leaf_count());
        assert!((omega - 4.0 * PI).abs() < 1e-9, "{}: the quadrature covers {omega} sr", m.name);
        assert!((mass - 1.0).abs() < 1e-6, "{}: ∫ pdf dω = {mass} ({cells} cells)", m.name);
        assert!(cells >= f.leaf_count(), "{}: {cells} quadrature cells for {} leaves", m.name, f.leaf_count());
    }
    // Monte Carlo with uniform directions, on the broad lobes (sharp ones make the estimate
    // itself heavy-tailed): E[4π pdf] = 1 within 5 standard errors.
    let mut r = Rng::new(2, 2, 0);
    for (m, _, f) in builds(2, 64, 13).into_iter().filter(|(m, _, _)| !m.name.contains("2000") && !m.name.contains("1000") && !m.name.contains("0.02")) {
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| 4.0 * PI * f.pdf(unit(&mut r)) as f64).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let se = (var / n as f64).sqrt();
        assert!((mean - 1.0).abs() < 5.0 * se + 1e-9, "{}: mean 4π·pdf = {mean} ± {se}", m.name);
    }
}

/// Deep leaves the deep-leaf chi-square must have checked on their own bins: half of the
/// 2406 it checks (520 of Phong 2000, 1081 of Ward 0.02/0.05, 805 of Blinn 1000; GGX 0.02
/// stays unbounded and is left out).
const DEEP_LEAVES_CHECKED: usize = 1200;

/// The chi-square quantile at significance `alpha` = 1e-4 (Wilson-Hilferty, z = 3.719).
fn chi2_critical(df: f64) -> f64 {
    let z = 3.719;
    df * (1.0 - 2.0 / (9.0 * df) + z * (2.0 / (9.0 * df)).sqrt()).powi(3)
}

/// Chi-square of `n` samples over bins = (leaf, one of 4×4 equal (u, v) sub-rectangles),
/// with the expected count from the pdf as `pdf` reports it (queried at the
/// sub-rectangle's centre) times the sub-rectangle's exact solid angle: so the test fails
/// if the sampler and the reported pdf disagree, not only if the sampler leaves its cdf. Bins expected below 5 are pooled. Returns (statistic, df).
fn chi_square(f: &ImportanceFunction, n: usize, r: &mut Rng) -> (f64, f64) {
    let (stat, df, _) = chi_square_grid(f, n, 4, r);
    (stat, df)
}

/// A leaf of less than this solid angle is deep: 1/2000 of a face, depth 6 or more.
const DEEP_LEAF: f64 = 2.0 * PI / 3.0 / 2000.0;

/// [`chi_square`] with `grid`×`grid` sub-rectangles per leaf; also returns how many deep
/// leaves ([`DEEP_LEAF`]) had every one of their bins to themselves (none pooled), i.e. had
/// their in-cell sampling checked.
fn chi_square_grid(f: &ImportanceFunction, n: usize, grid: usize, r: &mut Rng) -> (f64, f64, usize) {
    #[allow(non_snake_case)]
    let S = grid;
    let bins = f.leaf_count() * S * S;
    let mut expected = vec![0.0f64; bins];
    for i in 0..f.leaf_count() {
        let c = f.leaf(i).cell;
        let (du, dv) = ((c.u1 - c.u0) / S as f32, (c.v1 - c.v0) / S as f32);
        for a in 0..S {
            for b in 0..S {
                let sub = cube::Cell { face: c.face, u0: c.u0 + a as f32 * du, u1: c.u0 + (a + 1) as f32 * du, v0: c.v0 + b as f32 * dv, v1: c.v0 + (b + 1) as f32 * dv };
                let centre = cube::to_world(c.face, 0.5 * (sub.u0 + sub.u1) as f64, 0.5 * (sub.v0 + sub.v1) as f64).normalize().as_vec3();
                expected[(i * S + a) * S + b] = n as f64 * f.pdf(centre) as f64 * sub.solid_angle();
            }
        }
    }
    let mut observed = vec![0u64; bins];
    for _ in 0..n {
        let (dir, _) = f.sample([r.uniform(), r.uniform()]);
        let i = f.locate(dir).unwrap();
        let c = f.leaf(i).cell;
        let (_, u, v) = cube::to_face(dir).unwrap();
        let a = (((u - c.u0) / (c.u1 - c.u0) * S as f32) as usize).min(S - 1);
        let b = (((v - c.v0) / (c.v1 - c.v0) * S as f32) as usize).min(S - 1);
        observed[(i * S + a) * S + b] += 1;
    }
    let (mut stat, mut df, mut pool_e, mut pool_o) = (0.0, 0.0, 0.0, 0.0);
    for (e, &o) in expected.iter().zip(&observed) {
        if *e < 5.0 {
            pool_e += e;
            pool_o += o as f64;
        } else {
            stat += (o as f64 - e).powi(2) / e;
            df += 1.0;
        }
    }
    if pool_e > 0.0 {
        stat += (pool_o - pool_e).powi(2) / pool_e.max(1e-300);
        df += 1.0;
    }
    let deep_checked = (0..f.leaf_count()).filter(|&i| f.leaf(i).solid_angle < DEEP_LEAF && expected[i * S * S..(i + 1) * S * S].iter().all(|e| *e >= 5.0)).count();
    (stat, df - 1.0, deep_checked)
}

#[test]
fn sampling_follows_the_pdf_chi_square() {
    let mut r = Rng::new(3, 3, 0);
    let mut report = Vec::new();
    for (m, _, f) in builds(1, 40, 14) {
        let (stat, df) = chi_square(&f, 300_000, &mut r);
        let crit = chi2_critical(df);
        report.push(format!("{}: chi2 {stat:.1} df {df} critical {crit:.1}", m.name));
        assert!(stat < crit, "{}: chi-square {stat:.1} over {df} degrees of freedom exceeds the 1e-4 critical value {crit:.1}", m.name);
    }
    // Deep leaves (sharp lobes refined 400 times): the in-cell sampling of small cells.
    let (mut builds_checked, mut deep_leaves) = (0, 0);
    for (m, _, f) in builds(1, 400, 16).into_iter().filter(|(m, _, f)| f.is_bounded() && (m.name.contains("2000") || m.name.contains("0.02") || m.name.contains("1000"))) {
        let (stat, df, deep) = chi_square_grid(&f, 400_000, 2, &mut r);
        let crit = chi2_critical(df);
        report.push(format!("{} (K 400, 2x2): chi2 {stat:.1} df {df} critical {crit:.1}, {deep} deep leaves with bins of their own", m.name));
        assert!(stat < crit, "{} (K 400): chi-square {stat:.1} over {df} degrees of freedom exceeds the 1e-4 critical value {crit:.1}", m.name);
        builds_checked += 1;
        deep_leaves += deep;
    }
    println!("{}", report.join("\n"));
    // The loop checks nothing if the filter lets no build through, or if every deep leaf's
    // bins were pooled: it must have seen the sharp lobes, and many deep leaves on their own.
    assert!(builds_checked >= 3, "only {builds_checked} sharp builds were bounded and checked");
    assert!(deep_leaves >= DEEP_LEAVES_CHECKED, "only {deep_leaves} deep leaves had bins of their own");
}

#[test]
fn every_weight_is_at_most_z_and_sample_agrees_with_pdf() {
    let mut r = Rng::new(4, 4, 0);
    let (mut n, mut moved, mut worst, mut bounded, mut total) = (0u64, 0u64, 0.0f64, 0, 0);
    for (m, sp, f) in builds(4, 64, 15) {
        let z = f.z();
        total += 1;
        bounded += usize::from(f.is_bounded());
        assert_eq!(f.is_bounded(), z.is_finite(), "{}", m.name);
        assert!(z > 0.0, "{}: Z = {z}", m.name);
        for _ in 0..4000 {
            let s = f.sample_leaf([r.uniform(), r.uniform()]);
            assert!((s.dir.length() - 1.0).abs() < 1e-6, "{:?}", s.dir);
            // That the pdf is the density the samples follow is the chi-square's check, whose
            // expected counts come from `pdf` (a comparison with U / Z recomputed from the
            // leaf tables here would repeat the build's own arithmetic).
            assert!(s.pdf > 0.0 && s.pdf.is_finite(), "{}: pdf {}", m.name, s.pdf);
            moved += u64::from(f.locate(s.dir) != Some(s.leaf));
            // (d) the weight: §5.2 gives Z (r_max/r_min)^3 for uniform-area sampling in a cell;
            // sampling by solid angle gives Z itself (f32 pdf rounding: 1e-5).
            let w = max_channel(m.eval(&sp, s.dir)) as f64 / s.pdf as f64;
            // Unbounded builds (an s2 that stays infinite) promise no weight bound, only a
            // finite one.
            assert!(w.is_finite(), "{}: weight {w} at {:?}", m.name, s.dir);
            if f.is_bounded() {
                worst = worst.max(w / z);
                assert!(w <= z * (1.0 + 1e-5), "{}: weight {w} > Z {z} at {:?}", m.name, s.dir);
                n += 1;
            }
        }
    }
    println!("{bounded} of {total} builds bounded; {n} samples of them: largest weight / Z = {worst:.6}; {moved} samples left their drawn leaf by rounding");
    assert!(bounded * 4 >= total * 3, "only {bounded} of {total} builds have a finite bound");
    assert!(moved * 10_000 <= 4000 * total as u64, "{moved} samples located outside the leaf they were drawn in");
}

#[test]
fn a_build_costs_six_times_four_to_the_depth_plus_four_k_bounds() {
    let m = material("phong", &[("exponent", [200.0; 3])]);
    let sp = point(&mut Rng::new(5, 5, 0), 0);
    for d in 0..3 {
        for k in [0, 1, 10, 100] {
            let f = ImportanceFunction::build(&m, &sp, &BuildSettings { initial_depth: d, refinements: k, max_depth: 20 });
            let base = 6 * 4u32.pow(d);
            assert_eq!(f.evaluations(), base + 4 * k, "d {d} K {k}");
            assert_eq!(f.leaf_count() as u32, base + 3 * k, "d {d} K {k}");
        }
    }
    // Refinement shrinks Z (greedy splits of the largest U·Ω), never grows it.
    let zs: Vec<f64> = [0, 16, 64, 256].iter().map(|&k| ImportanceFunction::build(&m, &sp, &settings(k)).z()).collect();
    assert!(zs.windows(2).all(|w| w[1] <= w[0]), "{zs:?}");
}

#[test]
fn an_infinite_bound_is_refined_and_falls_back_to_a_finite_normalized_pdf() {
    // 1 / (N.L - 0.5) has an unbounded s2 on every cell crossing the circle N.L = 0.5.
    let text = "color pole() { return color(abs(1 / (dot(N, L) - 0.5))); }\n";
    let shader = compile_source("pole.sl", text, None).unwrap_or_else(|e| panic!("{e}"));
    let params = shader.default_params();
    let m = Material { name: "pole".into(), shader: Arc::new(JitShader::new(shader).unwrap()), params, two_sided: false, analytic: None };
    m.prepare(Variant::S2).unwrap();
    let sp = point(&mut Rng::new(6, 6, 0), 0);
    let f = ImportanceFunction::build(&m, &sp, &settings(200));
    assert!(!f.is_bounded() && f.z().is_infinite(), "z {}", f.z());
    // The infinite cells were split first: every unbounded leaf is small.
    for i in 0..f.leaf_count() {
        let leaf = f.leaf(i);
        if !leaf.value.is_finite() {
            assert!(leaf.solid_angle < 0.05, "an unbounded leaf of {} sr was left unsplit", leaf.solid_angle);
        }
        assert!(leaf.pdf.is_finite() && leaf.pdf > 0.0, "leaf {i}: pdf {}", leaf.pdf);
    }
    let mass: f64 = (0..f.leaf_count()).map(|i| f.leaf(i).pdf * f.leaf(i).solid_angle).sum();
    assert!((mass - 1.0).abs() < 1e-9, "{mass}");
    let mut r = Rng::new(6, 7, 0);
    for _ in 0..2000 {
        let (d, p) = f.sample([r.uniform(), r.uniform()]);
        assert!(p.is_finite() && p > 0.0 && d.is_finite());
    }
}

/// The importance-sampled estimate of `∫ max-channel s1 dω` (the mean of `s1 / pdf`), and
/// an estimate independent of the pdf, the cdf and Z: stratified by the leaves' cells,
/// `Σ Ω_c · mean of s1 at m points drawn in the cell by solid angle`. Both are unbiased, and
/// their variances are bounded from the counts and the bound alone: a weight lies in
/// `[0, Z]`, so the first's variance is at most `I (Z - I) / n`, and a cell's term lies in
/// `[0, U_c Ω_c]`, so the second's is at most `Σ (U_c Ω_c)² / (4 m)`. Returns (importance
/// estimate, its variance bound, stratified estimate, its variance bound).
fn two_estimates(m: &Material, sp: &ShadingPoint, f: &ImportanceFunction, n: usize, per_cell: usize, r: &mut Rng) -> (f64, f64, f64, f64) {
    let is = (0..n).map(|_| {
        let (d, p) = f.sample([r.uniform(), r.uniform()]);
        if p > 0.0 { max_channel(m.eval(sp, d)) as f64 / p as f64 } else { 0.0 }
    }).sum::<f64>() / n as f64;
    let (mut strat, mut strat_var) = (0.0, 0.0);
    for i in 0..f.leaf_count() {
        let leaf = f.leaf(i);
        let mean = (0..per_cell).map(|_| {
            let (u, v) = leaf.cell.sample([r.uniform() as f64, r.uniform() as f64]);
            max_channel(m.eval(sp, cube::to_world(leaf.cell.face, u, v).normalize().as_vec3())) as f64
        }).sum::<f64>() / per_cell as f64;
        strat += leaf.solid_angle * mean;
        strat_var += (leaf.value as f64 * leaf.solid_angle).powi(2) / (4.0 * per_cell as f64);
    }
    // I (Z - I) at the unknown I: its largest value between the two estimates.
    let z = f.z();
    let (lo, hi) = (is.min(strat), is.max(strat));
    let spread = if lo <= z / 2.0 && z / 2.0 <= hi { z * z / 4.0 } else { [lo, hi].map(|i| i * (z - i).max(0.0)).into_iter().fold(0.0, f64::max) };
    (is, spread / n as f64, strat, strat_var)
}

/// Z bounds `∫ s1`, and the importance-sampled estimate of `∫ s1` (the mean weight, which is
/// at most Z by construction) agrees with the stratified one, which never reads the pdf:
/// each within 5 standard deviations whose bounds come from Z, the cells' values and the
/// sample counts (see [`two_estimates`]), not from the estimates' own scatter. Prints the
/// tightness Z / ∫ s1 with --nocapture.
#[test]
fn z_bounds_the_integral_and_the_weights_estimate_it() {
    let mut r = Rng::new(7, 7, 0);
    let mut lines = Vec::new();
    let (mut compared, mut failures) = (0, Vec::new());
    for m in materials() {
        for k in [0u32, 64, 256, 1024] {
            let (mut ratios, mut evals, mut unbounded) = (Vec::new(), 0, 0);
            for j in 0..16 {
                let sp = point(&mut r, j);
                let f = ImportanceFunction::build(&m, &sp, &settings(k));
                evals = f.evaluations();
                if !f.is_bounded() {
                    unbounded += 1;
                    continue;
                }
                let (is, is_var, strat, strat_var) = two_estimates(&m, &sp, &f, 2048, 8, &mut r);
                let z = f.z();
                if strat > 0.0 {
                    ratios.push(z / strat);
                }
                compared += 1;
                if z < strat - 5.0 * strat_var.sqrt() {
                    failures.push(format!("{} K {k} point {j}: Z {z} below ∫ s1 = {strat} (sd at most {:.3e})", m.name, strat_var.sqrt()));
                }
                let sd = (is_var + strat_var).sqrt();
                if (is - strat).abs() > 5.0 * sd {
                    failures.push(format!("{} K {k} point {j}: the mean weight {is} against the stratified ∫ s1 = {strat}: {:.1} sd (sd at most {sd:.3e}, Z {z})", m.name, (is - strat).abs() / sd));
                }
            }
            ratios.sort_by(f64::total_cmp);
            let q = |p: f64| if ratios.is_empty() { f64::NAN } else { ratios[((ratios.len() - 1) as f64 * p).round() as usize] };
            lines.push(format!("{:<70} K {k:>4} ({evals:>4} s2): Z/∫s1 median {:>9.3e} max {:>9.3e}, {unbounded}/16 unbounded", m.name, q(0.5), q(1.0)));
        }
    }
    println!("{}", lines.join("\n"));
    assert!(failures.is_empty(), "{} of {compared} comparisons failed:\n{}", failures.len(), failures.join("\n"));
    assert!(compared >= 9 * 4 * 12, "only {compared} bounded builds compared");
}

#[test]
fn cube_cells_faces_and_values() {
    // A face is a sixth of the sphere (4 atan(1/sqrt 3) = 2π/3); quadrants add up.
    let f = cube::Cell::face(3);
    assert!((f.solid_angle() - 2.0 * PI / 3.0).abs() < 1e-14, "{}", f.solid_angle());
    let s: f64 = f.split().iter().map(|c| c.solid_angle()).sum();
    assert!((s - f.solid_angle()).abs() < 1e-14);
    // A small cell against the area element at its centre.
    let c = cube::Cell { face: 0, u0: 0.5, u1: 0.5 + 1.0 / 1024.0, v0: -0.25, v1: -0.25 + 1.0 / 1024.0 };
    let (u, v): (f64, f64) = (0.5 + 0.5 / 1024.0, -0.25 + 0.5 / 1024.0);
    let approx = (1.0 / 1024.0f64).powi(2) / (1.0 + u * u + v * v).powf(1.5);
    assert!((c.solid_angle() / approx - 1.0).abs() < 1e-5, "{} vs {approx}", c.solid_angle());
    // Faces round-trip, and a direction's face is its major axis with its sign.
    for face in 0..6u8 {
        let d = cube::to_world(face, 0.25, -0.5).normalize().as_vec3();
        let (g, u, v) = cube::to_face(d).unwrap();
        assert_eq!(g, face);
        assert!((u - 0.25).abs() < 1e-6 && (v + 0.5).abs() < 1e-6);
    }
    assert_eq!(cube::to_face(Vec3::ZERO), None);
    assert_eq!(cube::to_face(Vec3::new(f32::NAN, 0.0, 1.0)), None);
    // The value: the largest channel, at least 0; NaN or +inf anywhere is +inf.
    assert_eq!(cell_value(Vec3::new(0.2, 0.7, 0.1)), 0.7);
    assert_eq!(cell_value(Vec3::new(-3.0, -1.0, -2.0)), 0.0);
    assert_eq!(cell_value(Vec3::new(0.2, f32::NAN, 0.1)), f32::INFINITY);
    assert_eq!(cell_value(Vec3::new(f32::NAN, 0.5, 0.1)), f32::INFINITY);
    assert_eq!(cell_value(Vec3::new(0.2, 0.1, f32::INFINITY)), f32::INFINITY);
    assert_eq!(cell_value(Vec3::new(f32::NEG_INFINITY, 0.1, 0.0)), 0.1);
}

#[test]
fn samples_stay_in_their_cell_at_every_depth_and_the_pdf_of_nothing_is_zero() {
    let mut r = Rng::new(8, 8, 0);
    for depth in [0u32, 3, 8, 14, 20] {
        let n = 1u32 << depth;
        let w = 2.0 / n as f32;
        for _ in 0..200 {
            let (i, j) = ((r.uniform() * n as f32) as u32 % n, (r.uniform() * n as f32) as u32 % n);
            let c = cube::Cell { face: (r.uniform() * 6.0) as u8 % 6, u0: -1.0 + i as f32 * w, u1: -1.0 + (i + 1) as f32 * w, v0: -1.0 + j as f32 * w, v1: -1.0 + (j + 1) as f32 * w };
            let (u, v) = c.sample([r.uniform() as f64, r.uniform() as f64]);
            assert!((c.u0 as f64..=c.u1 as f64).contains(&u) && (c.v0 as f64..=c.v1 as f64).contains(&v), "{c:?}: ({u}, {v})");
            let d = cube::to_world(c.face, u, v).normalize().as_vec3();
            let b = c.direction_box();
            assert!((0..3).all(|k| b[k].lo <= d[k] && d[k] <= b[k].hi), "{c:?}: {d:?} outside {b:?}");
        }
    }
    let m = material("diffuse", &[]);
    let f = ImportanceFunction::build(&m, &point(&mut r, 0), &settings(8));
    assert_eq!(f.pdf(Vec3::ZERO), 0.0);
    assert_eq!(f.pdf(Vec3::new(f32::INFINITY, 0.0, 0.0)), 0.0);
    assert_eq!(f.pdf(Vec3::new(0.0, 3.0, 4.0)), f.pdf(Vec3::new(0.0, 0.6, 0.8)), "pdf takes any length");
}

/// `count` shading points near `base`: normals and views turned by up to `spread` radians,
/// positions and texture coordinates moved a little (a pixel's hits on one surface).
fn cluster_near(base: &ShadingPoint, r: &mut Rng, count: usize, spread: f32) -> Vec<ShadingPoint> {
    let jitter = |v: Vec3, r: &mut Rng| (v + unit(r) * spread).normalize();
    (0..count)
        .map(|_| {
            let n = jitter(base.n, r);
            let mut i = jitter(Vec3::from_array(base.inputs.i), r);
            if i.dot(n) > 0.0 {
                i = (i - 2.0 * i.dot(n) * n).normalize();
            }
            let t = Vec3::from_array(base.inputs.dpdu);
            let t = (t - n * t.dot(n)).normalize();
            let p = base.p + unit(r) * 0.01;
            let inputs = PointInputs { p: p.to_array(), n: n.to_array(), ng: n.to_array(), i: i.to_array(), l: n.to_array(), dpdu: t.to_array(), s: base.inputs.s + 0.01 * r.uniform(), t: base.inputs.t + 0.01 * r.uniform() };
            ShadingPoint { inputs, p, n, ng: n }
        })
        .collect()
}

/// The hulls of a cluster of shading points, as the path tracer merges them per pixel.
fn hulls_of(m: &Material, points: &[ShadingPoint]) -> Vec<f32> {
    let mut hulls = vec![0.0; m.cluster_hulls_len()];
    let mut one = hulls.clone();
    m.cluster_hulls_at(&points[0], &mut hulls);
    for sp in &points[1..] {
        m.cluster_hulls_at(sp, &mut one);
        m.merge_cluster_hulls(&mut hulls, &one);
    }
    hulls
}

/// Over every leaf of `f` (directions of [`directions_in`] with 24 random points each), the
/// largest `s1 / U` at any of `points` (at most 1 when `f` bounds s1 at each of them).
fn worst_ratio(m: &Material, f: &ImportanceFunction, points: &[ShadingPoint], r: &mut Rng) -> f32 {
    let mut worst = 0.0f32;
    for i in 0..f.leaf_count() {
        let leaf = f.leaf(i);
        for wi in directions_in(&leaf.cell, 24, r) {
            for sp in points {
                let s1 = max_channel(m.eval(sp, wi));
                if s1 > 0.0 {
                    worst = worst.max(if leaf.value > 0.0 { s1 / leaf.value } else { f32::INFINITY });
                }
            }
        }
    }
    worst
}

/// The path tracer's per-pixel build (`ImportanceFunction::build_cluster` over the hulls of
/// a pixel's hits, at its settings [`PATH_IMPORTANCE`] and at 64 refinements): each leaf's
/// value bounds s1 at *every* point of the cluster, probed in every leaf, on every library
/// shader, at clusters a few degrees wide. The same check on the function of the cluster's
/// first point alone finds points it does not bound on the sharp lobes (the check has the
/// power to fail).
#[test]
fn a_cluster_function_bounds_s1_at_every_point_of_its_cluster() {
    let mut r = Rng::new(41, 1, 0);
    let mut one_point_exceeded = 0;
    for m in materials() {
        m.prepare_cluster().unwrap_or_else(|e| panic!("{e}"));
        for build in [PATH_IMPORTANCE, settings(64)] {
            for k in 0..6 {
                let base = point(&mut r, k);
                let points = cluster_near(&base, &mut r, 8, 0.03);
                let f = ImportanceFunction::build_cluster(&m, &hulls_of(&m, &points), &build);
                let worst = worst_ratio(&m, &f, &points, &mut r);
                assert!(worst <= 1.0, "{} cluster {k} (K {}): s1 / U = {worst} at a point of the cluster", m.name, build.refinements);
                let lone = ImportanceFunction::build_cluster(&m, &hulls_of(&m, &points[..1]), &build);
                if worst_ratio(&m, &lone, &points, &mut r) > 1.0 {
                    one_point_exceeded += 1;
                }
            }
        }
    }
    assert!(one_point_exceeded >= 10, "the one-point functions bound the whole cluster almost everywhere ({one_point_exceeded} clusters exceeded)");
}
