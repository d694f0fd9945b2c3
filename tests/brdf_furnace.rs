//! Furnace tests of the library's non-diffuse shaders, one shader at a time: the directional
//! albedo `rho(V) = integral of s1 over the light directions L` (s1 is already
//! cosine-weighted) estimated by seeded Monte Carlo for several view directions and
//! parameter settings. Where the model conserves energy the estimate must not exceed its
//! bound by more than the Monte Carlo error; where a closed form exists it must match it;
//! where the model is known not to conserve energy the test shows by how much.
//!
//! The estimator: N samples from a mixture of the uniform hemisphere (the whole sphere for
//! hair, which has no cut-off) and a cosine-power lobe around the mirror direction of the
//! view ray, weighted by the mixture's density (one-sample MIS, balance heuristic: unbiased
//! wherever the uniform part has density, which is everywhere s1 can be non-zero). The
//! weights are bounded (the uniform half alone gives density >= 1 / (4 pi)), so the central
//! limit theorem applies and `(estimate - rho) / standard error` is standard normal for
//! these N: an assertion `estimate <= bound + 5 SE` fails a correct shader with probability
//! 3e-7 per check (under 1e-4 over all the checks here), and the two-sided closed-form
//! checks are at 5 SE too.

mod common;

use std::f64::consts::PI;

use shadecut::abi::PointInputs;
use shadecut::compile::compile_file;
use shadecut::jit::JitShader;
use shadecut::testkit::soundness::Rng;

const SAMPLES: usize = 200_000;

fn compile(name: &str) -> JitShader {
    let shader = compile_file(&common::root().join("shaders").join(format!("{name}.sl"))).unwrap_or_else(|e| panic!("{e}"));
    JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"))
}

/// Default parameters with `set` overriding some by name.
fn params(jit: &JitShader, set: &[(&str, f32)]) -> Vec<[f32; 3]> {
    let s = jit.shader();
    let mut v = s.default_params();
    for (name, value) in set {
        let i = s.param_index(name).unwrap_or_else(|| panic!("{}: no parameter {name}", s.file));
        v[i] = [*value; 3];
    }
    v
}

/// A unit vector around `axis` with density `(m + 1) / (2 pi) max(cos, 0)^m`.
fn sample_lobe(rng: &mut Rng, axis: [f64; 3], m: f64) -> [f64; 3] {
    let cos = (rng.unit() as f64).powf(1.0 / (m + 1.0));
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = 2.0 * PI * rng.unit() as f64;
    let (t, b) = frame(axis);
    [0, 1, 2].map(|k| axis[k] * cos + (t[k] * phi.cos() + b[k] * phi.sin()) * sin)
}

/// Two unit vectors completing `a` to an orthonormal frame.
fn frame(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let h = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let t = normalize(cross(h, a));
    (t, cross(a, t))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    a.map(|c| c / l)
}

/// The estimate of `rho` (channel 0, all parameters here are grey) and its standard error.
#[derive(Clone, Copy, Debug)]
struct Albedo {
    mean: f64,
    se: f64,
}

/// `rho` for the view at `theta_v` degrees from N = +z (in the xz plane), the fibre /
/// tangent `dPdu` along x, the lobe exponent `m` for the importance lobe around the mirror
/// direction, over the hemisphere (or the sphere: `sphere`).
fn albedo(jit: &JitShader, params: &[[f32; 3]], theta_v: f64, m: f64, sphere: bool, seed: u64) -> Albedo {
    let t = theta_v.to_radians();
    let v = [t.sin(), 0.0, t.cos()];
    let n = [0.0, 0.0, 1.0];
    let r = [-v[0], -v[1], v[2]];
    let mut rng = Rng::new(seed);
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    let uniform_pdf = if sphere { 1.0 / (4.0 * PI) } else { 1.0 / (2.0 * PI) };
    for _ in 0..SAMPLES {
        let l = if rng.next_u64() & 1 == 0 {
            let z = if sphere { rng.range(-1.0, 1.0) as f64 } else { rng.unit() as f64 };
            let s = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * rng.unit() as f64;
            [s * phi.cos(), s * phi.sin(), z]
        } else {
            sample_lobe(&mut rng, r, m)
        };
        let pdf = 0.5 * if sphere || dot(l, n) > 0.0 { uniform_pdf } else { 0.0 } + 0.5 * (m + 1.0) / (2.0 * PI) * dot(r, l).max(0.0).powf(m);
        let x = PointInputs { p: [0.3, 0.2, 0.1], n: [0.0, 0.0, 1.0], ng: [0.0, 0.0, 1.0], i: v.map(|c| -c as f32), l: l.map(|c| c as f32), dpdu: [1.0, 0.0, 0.0], s: 0.3, t: 0.6 };
        let w = if pdf > 0.0 { jit.eval(&x, params)[0] as f64 / pdf } else { 0.0 };
        assert!(w.is_finite(), "{}: s1 = {} at {x:?}", jit.shader().file, jit.eval(&x, params)[0]);
        sum += w;
        sum2 += w * w;
    }
    let mean = sum / SAMPLES as f64;
    let var = (sum2 / SAMPLES as f64 - mean * mean).max(0.0) * SAMPLES as f64 / (SAMPLES - 1) as f64;
    Albedo { mean, se: (var / SAMPLES as f64).sqrt() }
}

const VIEWS: [f64; 5] = [0.0, 30.0, 60.0, 80.0, 89.0];

/// Runs `albedo` with a fresh seed per call (a shared seed would correlate the checks).
struct Furnace {
    seed: u64,
    report: Vec<String>,
}

impl Furnace {
    fn new(seed: u64) -> Furnace {
        Furnace { seed, report: Vec::new() }
    }

    fn rho(&mut self, jit: &JitShader, set: &[(&str, f32)], theta_v: f64, m: f64, sphere: bool) -> Albedo {
        self.seed += 1;
        let a = albedo(jit, &params(jit, set), theta_v, m, sphere, self.seed);
        self.report.push(format!("{} {set:?} at {theta_v} deg: {:.4} +- {:.4}", jit.shader().file.rsplit('/').next().unwrap_or(""), a.mean, a.se));
        a
    }

    /// `rho <= bound` up to the Monte Carlo error (one-sided, 5 standard errors).
    fn at_most(&mut self, jit: &JitShader, set: &[(&str, f32)], theta_v: f64, m: f64, sphere: bool, bound: f64) {
        let a = self.rho(jit, set, theta_v, m, sphere);
        assert!(a.mean <= bound + 5.0 * a.se, "{}: albedo above {bound}", self.report.last().unwrap());
    }

    /// `rho = want` within 5 standard errors.
    fn equals(&mut self, jit: &JitShader, set: &[(&str, f32)], theta_v: f64, m: f64, sphere: bool, want: f64) {
        let a = self.rho(jit, set, theta_v, m, sphere);
        assert!((a.mean - want).abs() <= 5.0 * a.se, "{}: albedo should be {want:.5}", self.report.last().unwrap());
    }

    /// `rho > bound` beyond the Monte Carlo error: the model is shown NOT to conserve energy.
    fn above(&mut self, jit: &JitShader, set: &[(&str, f32)], theta_v: f64, m: f64, sphere: bool, bound: f64) {
        let a = self.rho(jit, set, theta_v, m, sphere);
        assert!(a.mean > bound + 5.0 * a.se, "{}: expected above {bound}", self.report.last().unwrap());
    }

    fn print(&self, what: &str) {
        eprintln!("{what}:\n  {}", self.report.join("\n  "));
    }
}

/// The control: Lambert's albedo is Kd at every view, so the estimator is unbiased and its
/// error estimate honest (a test of the test).
#[test]
fn the_estimator_gives_lambert_its_albedo() {
    let jit = compile("diffuse");
    let mut f = Furnace::new(100);
    for theta in VIEWS {
        f.equals(&jit, &[("Kd", 0.7)], theta, 1.0, false, 0.7);
    }
    f.print("diffuse");
}

/// Modified Phong (phong.sl): the lobe `(n + 2) / (2 pi) cos^n(R, L)` times `cos(N, L)`
/// integrates to exactly 1 at normal incidence (R = N: `(n + 2) / (2 pi) * 2 pi / (n + 2)`)
/// and to less elsewhere (the cosine factor is below the lobe's own, and the horizon cuts
/// it), so `rho <= Kd + Ks`: energy conserving for `Kd + Ks <= 1`.
#[test]
fn modified_phong_conserves_energy_and_is_exact_at_normal_incidence() {
    let jit = compile("phong");
    let mut f = Furnace::new(200);
    for n in [1.0f32, 10.0, 100.0, 2000.0] {
        let set = [("Kd", 0.0), ("Ks", 1.0), ("exponent", n)];
        f.equals(&jit, &set, 0.0, n as f64, false, 1.0);
        for theta in &VIEWS[1..] {
            f.at_most(&jit, &set, *theta, n as f64, false, 1.0);
        }
    }
    for theta in VIEWS {
        f.at_most(&jit, &[], theta, 32.0, false, 0.9);
    }
    f.print("phong");
}

/// The Blinn lobe `(n + 8) / (8 pi) max(N.H, 0)^n cos(N, L)` at normal incidence (H at half
/// the angle of L): `(n + 8) / 4 * integral_0^{pi/2} cos^n(t / 2) cos t sin t dt`, by
/// Simpson's rule in f64.
fn blinn_lobe_at_normal_incidence(n: f64) -> f64 {
    let steps = 20_000;
    let h = std::f64::consts::FRAC_PI_2 / steps as f64;
    let g = |t: f64| (t / 2.0).cos().powf(n) * t.cos() * t.sin();
    let inner: f64 = (1..steps).map(|i| g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
    (n + 8.0) / 4.0 * h / 3.0 * (g(0.0) + inner + g(std::f64::consts::FRAC_PI_2))
}

/// Normalised Blinn-Phong (blinn_phong.sl, and the coat of marble.sl and the lobe of
/// glossy_normalmap.sl): `(n + 8) / (8 pi)` approximates the lobe's exact normalisation
/// from above, so the lobe alone reflects MORE than it receives at normal incidence: 2.4%
/// at n = 1, 7.5% at n = 10, 2.7% at n = 64, 0.1% at n = 2000 (the closed form below). Not
/// strictly energy conserving; `Kd + 1.075 Ks <= 1` is. The measured albedo matches the
/// quadrature at normal incidence and falls with the view angle, so the normal-incidence
/// value bounds every view.
#[test]
fn blinn_phong_lobes_match_their_normalisation_and_overshoot_by_its_error() {
    let (blinn, marble, glossy) = (compile("blinn_phong"), compile("marble"), compile("glossy_normalmap"));
    let mut f = Furnace::new(300);
    for n in [1.0f32, 10.0, 64.0, 2000.0] {
        let q = blinn_lobe_at_normal_incidence(n as f64);
        f.report.push(format!("quadrature: the n = {n} lobe reflects {q:.5} at normal incidence"));
        let set = [("Kd", 0.0), ("Ks", 1.0), ("exponent", n)];
        let m = (n as f64 / 4.0).max(1.0);
        f.equals(&blinn, &set, 0.0, m, false, q);
        for theta in &VIEWS[1..] {
            f.at_most(&blinn, &set, *theta, m, false, q);
        }
        if n == 10.0 {
            assert!(q > 1.07, "the n = 10 lobe reflects {q}");
            f.above(&blinn, &set, 0.0, m, false, 1.0);
        }
    }
    // The other two shaders' Blinn lobes: marble's coat alone, glossy_normalmap flat with F = 1.
    let q64 = blinn_lobe_at_normal_incidence(64.0);
    f.equals(&marble, &[("base_color", 0.0), ("vein_color", 0.0), ("coat", 1.0), ("coat_exponent", 64.0)], 0.0, 16.0, false, q64);
    f.equals(&glossy, &[("Kd", 0.0), ("Ks", 1.0), ("bump_strength", 0.0)], 0.0, 30.0, false, blinn_lobe_at_normal_incidence(120.0));
    // The defaults conserve energy: 0.6 + 0.3 q(64) = 0.908; marble (1 - 0.04) 0.85 + 0.04 q(200).
    for theta in VIEWS {
        f.at_most(&blinn, &[], theta, 16.0, false, 0.6 + 0.3 * q64);
        f.at_most(&marble, &[], theta, 50.0, false, 1.0);
        f.at_most(&glossy, &[("bump_strength", 0.0)], theta, 30.0, false, 1.0);
    }
    f.print("Blinn-Phong lobes");
}

/// Ward 1992 with its original normalisation (ward.sl, textured_ward.sl): within 1 up to
/// 89 degrees for every roughness here, but the 1 / sqrt(cos_o) factor grows without bound
/// at grazing views, as ward.sl says: at 89.9 degrees (cos_o = 0.0017) a rough lobe
/// reflects about 1.5 times what it receives.
#[test]
fn ward_conserves_energy_except_at_grazing_views() {
    let (ward, textured) = (compile("ward"), compile("textured_ward"));
    let mut f = Furnace::new(400);
    for (ax, ay) in [(0.05f32, 0.05f32), (0.2, 0.2), (0.5, 0.5), (0.1, 0.4)] {
        let set = [("Kd", 0.0), ("Ks", 1.0), ("alpha_x", ax), ("alpha_y", ay)];
        let m = 0.5 / (ax.min(ay) as f64).powi(2);
        for theta in VIEWS {
            f.at_most(&ward, &set, theta, m, false, 1.0);
        }
    }
    for theta in VIEWS {
        f.at_most(&ward, &[], theta, 3.0, false, 1.0);
        f.at_most(&textured, &[], theta, 10.0, false, 1.0);
    }
    f.above(&ward, &[("Kd", 0.0), ("Ks", 1.0), ("alpha_x", 0.5), ("alpha_y", 0.5)], 89.9, 2.0, false, 1.2);
    f.print("Ward");
}

/// GGX with height-correlated Smith (ggx.sl). The specular lobe alone (F0 = 1, Kd = 0)
/// single-scatters, so it never reflects more than it receives (G2 <= G1(v) and the visible
/// normals integrate to 1); at alpha = 1, D = 1 / pi and the albedo has the closed form
/// `1 - c ln((1 + c) / c)`, `c = cos_o`. The Fresnel-weighted base `Kd (1 - F(v.h)) / pi`
/// does NOT conserve energy with it: it gives up `F(v.h)` per light direction, not the
/// energy the lobe reflects, and at grazing views the sum exceeds 1 (Kd = 1: 1.22 at 80
/// degrees, 1.36 at 89, with the default roughness and F0).
#[test]
fn ggx_lobe_loses_energy_and_its_fresnel_weighted_base_gains_at_grazing_views() {
    let jit = compile("ggx");
    let mut f = Furnace::new(500);
    for (r, m) in [(0.001f32, 1e5), (0.2, 300.0), (0.5, 8.0)] {
        for theta in VIEWS {
            f.at_most(&jit, &[("Kd", 0.0), ("F0", 1.0), ("roughness", r)], theta, m, false, 1.0);
        }
    }
    // A smooth lobe loses little: above 0.98 at normal incidence (alpha = 0.04).
    let a = f.rho(&jit, &[("Kd", 0.0), ("F0", 1.0), ("roughness", 0.2)], 0.0, 300.0, false);
    assert!(a.mean > 0.98 - 5.0 * a.se, "{a:?}");
    for theta in VIEWS {
        let c = theta.to_radians().cos();
        f.equals(&jit, &[("Kd", 0.0), ("F0", 1.0), ("roughness", 1.0)], theta, 1.0, false, 1.0 - c * ((1.0 + c) / c).ln());
    }
    for theta in [0.0, 30.0] {
        f.at_most(&jit, &[], theta, 50.0, false, 1.0);
    }
    f.above(&jit, &[("Kd", 1.0)], 80.0, 50.0, false, 1.1);
    f.above(&jit, &[("Kd", 1.0)], 89.0, 50.0, false, 1.2);
    f.print("GGX");
}

/// uber.sl stacks GGX layers the same way as ggx.sl, so it inherits the grazing-view gain,
/// and the clear coat adds to it (its claim of staying energy conserving holds only away
/// from grazing views); sheen and rim are added without taking energy from anything.
#[test]
fn uber_conserves_energy_away_from_grazing_views_only() {
    let jit = compile("uber");
    let mut f = Furnace::new(600);
    for set in [vec![], vec![("Kd", 1.0)], vec![("use_clearcoat", 1.0)], vec![("use_sheen", 1.0), ("sheen", 1.0)]] {
        for theta in [0.0, 30.0] {
            f.at_most(&jit, &set, theta, 30.0, false, 1.0);
        }
    }
    f.above(&jit, &[("use_clearcoat", 1.0)], 80.0, 100.0, false, 1.1);
    f.above(&jit, &[("Kd", 1.0), ("use_sheen", 1.0), ("sheen", 1.0)], 89.0, 10.0, false, 1.1);
    f.above(&jit, &[("use_rim", 1.0), ("rim_color", 1.0)], 89.0, 10.0, false, 1.5);
    f.print("uber");
}

/// Kajiya-Kay (hair.sl) has no cut-off, so the albedo is over the whole sphere. The diffuse
/// term alone integrates to `Kd / pi * integral sin(t, L) = Kd / pi * pi^2 = pi Kd` at every
/// view: above 1 for Kd > 1 / pi (the default 0.35 gives 1.10). The specular term's
/// `(p + 2) / (2 pi)` is not a normalisation of the cone lobe: the defaults reflect 5.6 times
/// what they receive at normal incidence to the fibre. KK is empirical; it is not energy
/// conserving and the test shows it.
#[test]
fn kajiya_kay_is_not_energy_conserving() {
    let jit = compile("hair");
    let mut f = Furnace::new(700);
    for theta in VIEWS {
        f.equals(&jit, &[("Ks", 0.0), ("Kd", 0.3)], theta, 1.0, true, PI * 0.3);
    }
    f.above(&jit, &[("Ks", 0.0)], 45.0, 1.0, true, 1.05);
    f.above(&jit, &[], 0.0, 48.0, true, 3.0);
    f.print("Kajiya-Kay");
}
