//! Every library shader against an independent f64 formula of its model, written from the
//! model's published form (see each `fn` below), never from the compiler: s1 on the JIT and
//! on the interpreter must lie within a binary32 running error bound of the formula
//! (`common/refmath.rs`) at many seeded inputs and parameter settings. Then reciprocity: the
//! BRDF `f_r = s1 / cos(N, L)` must not change when L and the view direction V = -I swap
//! (`L' = -I`, `I' = -L`), for every model that is reciprocal; the ones that are not are
//! shown to be measurably not.
//!
//! Noise and textures: the references take the VALUE of `noise`, `vnoise` and `texture` from
//! the runtime's point functions at the same f32 argument (an argument the shader forms with
//! one f32 operation on exact values, e.g. `P * freq`, is formed here by the same IEEE
//! operation), and compute everything around them (turbulence, rings, bumped normals, the
//! texture-driven Ward parameters) independently. The noise and texture values themselves
//! are checked by runtime/tests/noise_texture.rs, not here.
//!
//! Tolerance: `2 e`, where `e` bounds the error of a binary32 evaluation of the formula in the
//! order written here (every rule a worst case, see refmath.rs); the factor 2 covers the
//! shader computing the same formula in another order or with a power written as products
//! (ggx's visibility is `0.5 / (...)` there and `G2 / (4 cos_i cos_o)` from the Smith
//! Lambdas here). Inputs where a branch (`N.L <= 0`, `floor`, `faceforward`, uber's rim) is
//! within `e` of its edge are skipped and counted.

mod common;
#[path = "common/refmath.rs"]
mod refmath;

use std::f64::consts::PI;

use refmath::{E, V3, ZERO, add3, cross, dot, k, mix, neg3, normalize, scale3, schlick, schlick_weight, smoothstep, sub3, v3, x};
use shadecut::abi::PointInputs;
use shadecut::compile::{Shader, compile_file};
use shadecut::jit::JitShader;
use shadecut::testkit::soundness::{Rng, median, random_point};
use shadecut_runtime::{Texture, point};

/// One shading point, exact.
struct In {
    x: PointInputs,
    n: V3,
    l: V3,
    i: V3,
    dpdu: V3,
    p: V3,
}

impl In {
    fn new(x: PointInputs) -> In {
        In { x, n: v3(x.n), l: v3(x.l), i: v3(x.i), dpdu: v3(x.dpdu), p: v3(x.p) }
    }
}

/// A material instance: parameter values by name.
struct Pm<'a> {
    shader: &'a Shader,
    values: Vec<[f32; 3]>,
}

impl Pm<'_> {
    fn raw(&self, name: &str) -> [f32; 3] {
        self.values[self.shader.param_index(name).unwrap_or_else(|| panic!("{}: no parameter {name}", self.shader.file))]
    }
    fn f(&self, name: &str) -> E {
        x(self.raw(name)[0])
    }
    fn c(&self, name: &str) -> V3 {
        v3(self.raw(name))
    }
    fn set(&mut self, name: &str, v: [f32; 3]) {
        let i = self.shader.param_index(name).unwrap_or_else(|| panic!("{}: no parameter {name}", self.shader.file));
        self.values[i] = v;
    }
}

/// A model's value per channel, or `None` when binary32 rounding could take another branch.
type Model = fn(&In, &Pm, &Textures) -> Option<V3>;

struct Textures {
    albedo: Texture,
    aniso: Texture,
}

fn ch3(f: impl Fn(usize) -> E) -> V3 {
    [f(0), f(1), f(2)]
}

/// `cos_i = N.L`, returning black below the surface and giving up when the sign is unsure.
macro_rules! lit {
    ($n:expr, $l:expr) => {{
        let c = dot($n, $l);
        if !c.sign_certain() {
            return None;
        }
        if c.v <= 0.0 {
            return Some([ZERO; 3]);
        }
        c
    }};
}

fn pi() -> E {
    k(PI)
}

/// Lambert (1760): `f_r = Kd / PI`.
fn diffuse(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = dot(a.n, a.l).max(ZERO);
    Some(p.c("Kd").map(|kd| (kd * cos_i).div(pi())))
}

/// Modified Phong (Lewis 1994): `Kd / PI + Ks (n + 2) / (2 PI) cos^n(R, L)`, R the mirror
/// direction of the view ray about N.
fn phong(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let r = sub3(a.i, scale3(a.n, x(2.0) * dot(a.n, a.i)));
    let n = p.f("exponent");
    let lobe = (n + x(2.0)).div(k(2.0 * PI)) * dot(r, a.l).max(ZERO).powf(n);
    let (kd, ks) = (p.c("Kd"), p.c("Ks"));
    Some(ch3(|c| (kd[c].div(pi()) + ks[c] * lobe) * cos_i))
}

/// `(n + 8) / (8 PI) max(N.H, 0)^n` (the normalised Blinn lobe, Akenine-Moller et al.).
fn blinn_lobe(n_vec: V3, h: V3, n: E) -> E {
    (n + x(8.0)).div(k(8.0 * PI)) * dot(n_vec, h).max(ZERO).powf(n)
}

/// Normalised Blinn-Phong (Blinn 1977): `Kd / PI + Ks (n + 8) / (8 PI) (N.H)^n`.
fn blinn_phong(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let lobe = blinn_lobe(a.n, normalize(sub3(a.l, a.i)), p.f("exponent"));
    let (kd, ks) = (p.c("Kd"), p.c("Ks"));
    Some(ch3(|c| (kd[c].div(pi()) + ks[c] * lobe) * cos_i))
}

/// Ward (1992), as published: `Ks / (4 PI ax ay sqrt(cos_i cos_o)) exp(-tan^2(d) (cos^2(phi) /
/// ax^2 + sin^2(phi) / ay^2))`, the exponent written with the half vector's components
/// (`tan^2 d cos^2 phi = (h.X)^2 / (h.N)^2`...), times cos_i. The shader's clamps (cos_o and
/// h.N at least 1e-4) are part of its definition.
fn ward_spec(a: &In, cos_i: E, ax: E, ay: E) -> E {
    let cos_o = (-dot(a.n, a.i)).max(k(1e-4));
    let tx = normalize(sub3(a.dpdu, scale3(a.n, dot(a.dpdu, a.n))));
    let ty = cross(a.n, tx);
    let h = sub3(a.l, a.i);
    let (hx, hy, hn) = (dot(h, tx).div(ax), dot(h, ty).div(ay), dot(h, a.n).max(k(1e-4)));
    let ex = -(hx * hx + hy * hy).div(hn * hn);
    ex.exp().div(k(4.0 * PI) * ax * ay * (cos_i * cos_o).sqrt()) * cos_i
}

fn ward(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let spec = ward_spec(a, cos_i, p.f("alpha_x"), p.f("alpha_y"));
    let (kd, ks) = (p.c("Kd"), p.c("Ks"));
    Some(ch3(|c| kd[c].div(pi()) * cos_i + ks[c] * spec))
}

/// GGX D (Walter et al. 2007) times the height-correlated Smith visibility `G2 / (4 cos_i
/// cos_o)` with `G2 = 1 / (1 + Lambda(l) + Lambda(v))`, `Lambda = (sqrt(1 + a^2 tan^2) - 1) / 2`
/// (Heitz 2014), for a perceptual roughness (alpha = max(r^2, 1e-3), as the shaders clamp).
fn ggx_d_vis(nh: E, cos_i: E, cos_o: E, rough: E) -> E {
    let a = (rough * rough).max(k(1e-3));
    let a2 = a * a;
    let t = nh * nh * (a2 - x(1.0)) + x(1.0);
    let d = a2.div(pi() * t * t);
    let lambda = |c: E| (((x(1.0) + a2 * (x(1.0) - c * c).div(c * c)).sqrt()) - x(1.0)) * x(0.5);
    let g2 = x(1.0).div(x(1.0) + lambda(cos_i) + lambda(cos_o));
    d * g2.div(x(4.0) * cos_i * cos_o)
}

/// Cook-Torrance with GGX, height-correlated Smith and Schlick, over `Kd (1 - F) / PI`.
fn ggx(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let v = neg3(a.i);
    let cos_o = dot(a.n, v).max(k(1e-4));
    let h = normalize(add3(a.l, v));
    let spec = ggx_d_vis(dot(a.n, h).max(ZERO), cos_i, cos_o, p.f("roughness"));
    let vh = dot(v, h).max(ZERO);
    let (f0, kd) = (p.c("F0"), p.c("Kd"));
    Some(ch3(|c| {
        let f = schlick(f0[c], vh);
        kd[c] * (x(1.0) - f).div(pi()) * cos_i + f * spec * cos_i
    }))
}

/// Kajiya-Kay (1989) in angles: `theta_l`, `theta_v` the angles of L and V with the fibre t;
/// the specular cone is at `PI - theta_l`, so `cos(phi) = cos(PI - theta_l - theta_v)`.
fn hair(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let v = neg3(a.i);
    let (tl, tv) = (dot(a.dpdu, a.l).acos(), dot(a.dpdu, v).acos());
    let c = (pi() - tl - tv).cos().max(ZERO);
    let n = p.f("exponent");
    let lobe = (n + x(2.0)).div(k(2.0 * PI)) * c.powf(n);
    let (kd, ks) = (p.c("Kd"), p.c("Ks"));
    Some(ch3(|ch| kd[ch].div(pi()) * tl.sin() + ks[ch] * lobe))
}

fn f32_scale(v: [f32; 3], s: f32) -> [f32; 3] {
    v.map(|c| c * s)
}

/// Perlin (1985) marble: 4 octaves of `|2 noise - 1|` turbulence in a sine, two colours, and
/// a Blinn coat weighted `(1 - coat)` / `coat`.
fn marble(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let freq = p.raw("freq")[0];
    let mut q = f32_scale(a.x.p, freq);
    let mut turb = ZERO;
    for octave in 0..4 {
        let amp = x(0.5f32.powi(octave));
        let nz = x(point::noise3(q));
        turb = turb + amp * (x(2.0) * nz - x(1.0)).abs();
        q = [q[0] * 2.0 + 1.7, q[1] * 2.0 + 9.2, q[2] * 2.0 + 5.3];
    }
    let v = x(0.5) + x(0.5) * (pi() * x(freq) * a.p[0] + p.f("turbulence") * turb).sin();
    let s = smoothstep(k(0.15), k(0.75), v);
    let (base, vein, coat) = (p.c("base_color"), p.c("vein_color"), p.f("coat"));
    let lobe = if coat.v > 0.0 { coat * blinn_lobe(a.n, normalize(sub3(a.l, a.i)), p.f("coat_exponent")) } else { ZERO };
    Some(ch3(|c| ((x(1.0) - coat) * mix(vein[c], base[c], s)).div(pi()) * cos_i + lobe * cos_i))
}

/// Peachey (1985) wood: rings of the distance from a y axis, wobbled by noise, a smoothstep
/// ring profile and a per-ring shade `0.85 + 0.3 noise(0.37 ring)`, on Lambert.
fn wood(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let d = sub3(a.p, p.c("center"));
    let wobble = x(point::noise3(f32_scale(a.x.p, p.raw("noise_freq")[0])));
    let r = (d[0] * d[0] + d[2] * d[2]).sqrt() + p.f("noise_amp") * (x(2.0) * wobble - x(1.0));
    let rings = r * p.f("ring_freq");
    if !rings.floor_certain() {
        return None;
    }
    let ring = rings - rings.floor();
    let shade = k(0.85) + k(0.3) * x(point::noise1(0.37f32 * rings.v.floor() as f32));
    let (light, dark) = (p.c("light_wood"), p.c("dark_wood"));
    let s = smoothstep(k(0.55), k(0.9), ring);
    Some(ch3(|c| (mix(light[c], dark[c], s) * shade).div(pi()) * cos_i))
}

fn checker(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let f = p.f("freq");
    let (u, w) = (x(a.x.s) * f, x(a.x.t) * f);
    if !u.floor_certain() || !w.floor_certain() {
        return None;
    }
    let odd = (u.v.floor() + w.v.floor()).rem_euclid(2.0) == 1.0;
    let kd = if odd { p.c("Kd2") } else { p.c("Kd1") };
    Some(kd.map(|c| c.div(pi()) * cos_i))
}

/// Blinn-Phong with Schlick's Fresnel on the bumped normal `faceforward(normalize(N + k
/// (vnoise(P f) - 0.5)), I)`, cut off by the true N.
fn glossy_normalmap(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let _ = lit!(a.n, a.l);
    let vn = v3(point::vnoise(f32_scale(a.x.p, p.raw("bump_freq")[0])));
    let strength = p.f("bump_strength");
    let nb = normalize(add3(a.n, vn.map(|c| strength * (c - x(0.5)))));
    let facing = dot(a.i, nb);
    if !facing.sign_certain() {
        return None;
    }
    let nb = if facing.v < 0.0 { nb } else { neg3(nb) };
    let cos = dot(nb, a.l).max(ZERO);
    let v = neg3(a.i);
    let h = normalize(add3(a.l, v));
    let lobe = blinn_lobe(nb, h, p.f("exponent"));
    let (kd, ks) = (p.c("Kd"), p.c("Ks"));
    Some(ch3(|c| {
        let f = schlick(ks[c], dot(v, h));
        (kd[c] * (x(1.0) - f).div(pi()) + f * lobe) * cos
    }))
}

/// Ward with `ax`, `ay` and the specular mask from textures/aniso.png and the albedo from
/// textures/albedo.png (values from the runtime's lookup), `Kd = A (1 - Ks m)`.
fn textured_ward(a: &In, p: &Pm, t: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let tiling = p.raw("tiling")[0];
    let (ss, tt) = (a.x.s * tiling, a.x.t * tiling);
    let (albedo, an) = (v3(t.albedo.sample(ss, tt)), v3(t.aniso.sample(ss, tt)));
    let (amin, amax) = (p.f("alpha_min"), p.f("alpha_max"));
    let spec = ward_spec(a, cos_i, mix(amin, amax, an[0]), mix(amin, amax, an[1]));
    let ks = p.c("Ks");
    Some(ch3(|c| {
        let ksm = ks[c] * an[2];
        (albedo[c] * (x(1.0) - ksm)).div(pi()) * cos_i + ksm * spec
    }))
}

/// The uber shader's layers (see uber.sl): Lambert, sheen `fw`, GGX specular and clear coat
/// each Fresnel-blended over the layers below, and the rim term of n.v.
fn uber(a: &In, p: &Pm, _: &Textures) -> Option<V3> {
    let cos_i = lit!(a.n, a.l);
    let on = |name: &str| p.raw(name)[0] > 0.5;
    let mut result = p.c("Kd").map(|c| c.div(pi()));
    if !on("use_specular") && !on("use_clearcoat") && !on("use_sheen") && !on("use_rim") {
        return Some(result.map(|c| c * cos_i));
    }
    let v = neg3(a.i);
    let cos_o = dot(a.n, v).max(k(1e-4));
    let h = normalize(add3(a.l, v));
    let nh = dot(a.n, h).max(ZERO);
    let fw = schlick_weight(dot(v, h));
    if on("use_sheen") {
        let sc = p.c("sheen_color");
        result = ch3(|c| result[c] + p.f("sheen") * sc[c] * fw);
    }
    if on("use_specular") {
        let (ks, spec) = (p.c("Ks"), ggx_d_vis(nh, cos_i, cos_o, p.f("roughness")));
        result = ch3(|c| {
            let f = ks[c] + (x(1.0) - ks[c]) * fw;
            result[c] * (x(1.0) - f) + f * spec
        });
    }
    if on("use_clearcoat") {
        let fc = p.f("clearcoat") * (k(0.04) + k(0.96) * fw);
        let coat = ggx_d_vis(nh, cos_i, cos_o, p.f("clearcoat_roughness"));
        result = result.map(|r| r * (x(1.0) - fc) + fc * coat);
    }
    let width = p.f("rim_width");
    if on("use_rim") {
        if !(cos_o - width).sign_certain() {
            return None;
        }
        if cos_o.v < width.v {
            let t = (width - cos_o).div(width);
            if !t.sign_certain() {
                return None;
            }
            if t.v > 0.0 {
                let rc = p.c("rim_color");
                result = ch3(|c| result[c] + rc[c].div(pi()) * t.powf(p.f("rim_power")));
            }
        }
    }
    Some(result.map(|c| c * cos_i))
}

// ---------------------------------------------------------------------------------------
// Inputs, parameters and the cases

/// Log-uniform in [lo, hi].
fn log_range(rng: &mut Rng, lo: f32, hi: f32) -> f32 {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.unit()).exp().clamp(lo, hi)
}

fn colour(rng: &mut Rng, hi: f32) -> [f32; 3] {
    [rng.range(0.0, hi), rng.range(0.0, hi), rng.range(0.0, hi)]
}

/// A lobe exponent: the extremes 1 and 2000 now and then, else log-uniform in between.
fn exponent(rng: &mut Rng) -> f32 {
    match rng.next_u64() % 6 {
        0 => 1.0,
        1 => 2000.0,
        _ => log_range(rng, 1.0, 2000.0),
    }
}

/// A perceptual roughness: the shaders' clamp 1e-3 now and then, else log-uniform to 1.
fn roughness(rng: &mut Rng) -> f32 {
    if rng.next_u64().is_multiple_of(5) { 1e-3 } else { log_range(rng, 1e-3, 1.0) }
}

fn switch(rng: &mut Rng) -> [f32; 3] {
    [if rng.next_u64() & 1 == 1 { 1.0 } else { 0.0 }; 3]
}

/// Random parameters for `name`'s shader (the defaults are the first draw).
fn draw_params(name: &str, rng: &mut Rng, p: &mut Pm) {
    let s = |v: f32| [v; 3];
    match name {
        "diffuse" => p.set("Kd", colour(rng, 1.0)),
        "phong" | "blinn_phong" | "hair" => {
            p.set("Kd", colour(rng, 1.0));
            p.set("Ks", colour(rng, 1.0));
            p.set("exponent", s(exponent(rng)));
        }
        "ward" => {
            p.set("Kd", colour(rng, 1.0));
            p.set("Ks", colour(rng, 1.0));
            p.set("alpha_x", s(log_range(rng, 0.01, 1.0)));
            p.set("alpha_y", s(log_range(rng, 0.01, 1.0)));
        }
        "ggx" => {
            p.set("roughness", s(roughness(rng)));
            p.set("F0", colour(rng, 1.0));
            p.set("Kd", colour(rng, 1.0));
        }
        "marble" => {
            p.set("base_color", colour(rng, 1.0));
            p.set("vein_color", colour(rng, 1.0));
            p.set("freq", s(rng.range(0.5, 8.0)));
            p.set("turbulence", s(rng.range(0.0, 8.0)));
            p.set("coat", s(if rng.next_u64().is_multiple_of(3) { 0.0 } else { rng.range(0.0, 0.5) }));
            p.set("coat_exponent", s(exponent(rng)));
        }
        "wood" => {
            p.set("light_wood", colour(rng, 1.0));
            p.set("dark_wood", colour(rng, 1.0));
            p.set("center", [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)]);
            p.set("ring_freq", s(rng.range(1.0, 16.0)));
            p.set("noise_freq", s(rng.range(0.5, 4.0)));
            p.set("noise_amp", s(rng.range(0.0, 0.2)));
        }
        "checker" => {
            p.set("Kd1", colour(rng, 1.0));
            p.set("Kd2", colour(rng, 1.0));
            p.set("freq", s(rng.range(1.0, 16.0)));
        }
        "glossy_normalmap" => {
            p.set("Kd", colour(rng, 1.0));
            p.set("Ks", colour(rng, 1.0));
            p.set("exponent", s(exponent(rng)));
            p.set("bump_freq", s(rng.range(1.0, 24.0)));
            p.set("bump_strength", s(if rng.next_u64().is_multiple_of(3) { 0.0 } else { rng.range(0.0, 1.0) }));
        }
        "textured_ward" => {
            p.set("Ks", colour(rng, 1.0));
            p.set("alpha_min", s(log_range(rng, 0.01, 0.3)));
            p.set("alpha_max", s(rng.range(0.3, 1.0)));
            p.set("tiling", s(rng.range(0.5, 4.0)));
        }
        "uber" => {
            for sw in ["use_specular", "use_clearcoat", "use_sheen", "use_rim"] {
                p.set(sw, switch(rng));
            }
            p.set("Kd", colour(rng, 1.0));
            p.set("Ks", colour(rng, 1.0));
            p.set("roughness", s(roughness(rng)));
            p.set("clearcoat", s(rng.unit()));
            p.set("clearcoat_roughness", s(roughness(rng)));
            p.set("sheen", s(rng.unit()));
            p.set("sheen_color", colour(rng, 1.0));
            p.set("rim_color", colour(rng, 1.0));
            p.set("rim_width", s(rng.range(0.05, 1.0)));
            p.set("rim_power", s(rng.range(0.5, 8.0)));
        }
        other => panic!("no reference for {other}"),
    }
}

const MODELS: [(&str, Model); 12] = [
    ("diffuse", diffuse),
    ("phong", phong),
    ("blinn_phong", blinn_phong),
    ("ward", ward),
    ("ggx", ggx),
    ("hair", hair),
    ("marble", marble),
    ("wood", wood),
    ("checker", checker),
    ("glossy_normalmap", glossy_normalmap),
    ("textured_ward", textured_ward),
    ("uber", uber),
];

fn textures() -> Textures {
    let dir = common::root().join("shaders/textures");
    let load = |f: &str| Texture::load(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    Textures { albedo: load("albedo.png"), aniso: load("aniso.png") }
}

fn compile(name: &str) -> JitShader {
    let shader = compile_file(&common::root().join("shaders").join(format!("{name}.sl"))).unwrap_or_else(|e| panic!("{e}"));
    JitShader::new(shader).unwrap_or_else(|e| panic!("{e}"))
}

/// A shading point with the light above the surface four times in five, S and T over a few
/// texture repeats.
fn shading_point(rng: &mut Rng) -> PointInputs {
    let mut x = random_point(rng);
    if dot(v3(x.n), v3(x.l)).v < 0.0 && rng.unit() < 0.8 {
        x.l = x.l.map(|c| -c);
    }
    x.s = rng.range(-2.0, 2.0);
    x.t = rng.range(-2.0, 2.0);
    x
}

const POINTS: usize = 4000;
const PARAM_SETS: usize = 8;

#[test]
fn every_library_shader_matches_its_reference_formula() {
    let tex = textures();
    let files = common::shader_files(&common::root().join("shaders"));
    assert_eq!(files.len(), MODELS.len(), "a library shader without a reference formula");
    let (mut failures, mut mismatches) = (Vec::new(), 0usize);
    let mut report = Vec::new();
    for (name, model) in MODELS {
        let jit = compile(name);
        let shader = jit.shader();
        let mut rng = Rng::new(0x5eed);
        let (mut checked, mut skipped, mut worst, mut rel_tol) = (0usize, 0usize, 0f64, Vec::new());
        for set in 0..PARAM_SETS {
            let mut p = Pm { shader, values: shader.default_params() };
            if set > 0 {
                draw_params(name, &mut rng, &mut p);
            }
            for _ in 0..POINTS / PARAM_SETS {
                let input = In::new(shading_point(&mut rng));
                let Some(r) = model(&input, &p, &tex) else {
                    skipped += 1;
                    continue;
                };
                let got = [jit.eval(&input.x, &p.values), shadecut::interp::eval_point(&shader.program, &input.x, &p.values, &shader.textures)];
                for (engine, v) in ["JIT", "interpreter"].iter().zip(got) {
                    for c in 0..3 {
                        let tol = 2.0 * r[c].e;
                        let err = (v[c] as f64 - r[c].v).abs();
                        if err.is_nan() || err > tol {
                            mismatches += 1;
                            if mismatches <= 3 {
                                failures.push(format!("{name}: {engine} s1 channel {c} = {} but the formula gives {} +- {tol:e}, at {:?} with {:?}", v[c], r[c].v, input.x, p.values));
                            }
                        }
                        if tol > 0.0 && tol.is_finite() {
                            worst = worst.max(err / tol);
                        }
                    }
                }
                checked += 1;
                rel_tol.extend(r.iter().filter(|c| c.v.abs() > 1e-30).map(|c| 2.0 * c.e / c.v.abs()));
            }
        }
        let typical = median(&mut rel_tol).unwrap_or(f64::NAN);
        report.push(format!("{name}: {checked} points ({skipped} skipped at a branch edge), median relative tolerance {typical:.1e}, largest error / tolerance {worst:.3}"));
        assert!(skipped * 50 < POINTS, "{}", report.last().unwrap());
        // The tolerance is a few thousand ulps at most for the typical point: tight enough
        // that a wrong constant, sign or factor shows.
        assert!(typical < 1e-4, "tolerances too loose to test anything: {}", report.last().unwrap());
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{mismatches} mismatch(es), the first ones:\n{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------
// Reciprocity

/// The point with light and view swapped: the new light direction is towards the old viewer
/// (`L' = -I`), the new view ray travels away from the old light (`I' = -L`).
fn swapped(x: &PointInputs) -> PointInputs {
    PointInputs { l: x.i.map(|c| -c), i: x.l.map(|c| -c), ..*x }
}

/// Compares `f_r = s1 / cos(N, L)` before and after the swap on points where both L and V are
/// clearly above the surface (N.V > 1e-3, so the shaders' 1e-4 clamp of N.V never acts).
/// The tolerance is the two references' error bounds divided by the cosines; the models are
/// symmetric in exact arithmetic. `divide` = false
/// compares s1 itself (hair: Kajiya-Kay's terms have no cosine of a surface normal).
/// Returns the share of points beyond the tolerance.
fn reciprocity(name: &str, set: impl Fn(&mut Pm), divide: bool, tex: &Textures) -> (f64, usize) {
    let (_, model) = MODELS.iter().find(|(n, _)| *n == name).copied().unwrap_or_else(|| panic!("no model {name}"));
    let jit = compile(name);
    let shader = jit.shader();
    let mut p = Pm { shader, values: shader.default_params() };
    set(&mut p);
    let mut rng = Rng::new(77);
    let (mut beyond, mut checked) = (0usize, 0usize);
    while checked < 2000 {
        let a = In::new(shading_point(&mut rng));
        let b = In::new(swapped(&a.x));
        let (cl, cv) = (dot(a.n, a.l).v, dot(a.n, b.l).v);
        if divide && (cl < 1e-3 || cv < 1e-3) {
            continue;
        }
        let (Some(ra), Some(rb)) = (model(&a, &p, tex), model(&b, &p, tex)) else { continue };
        let (sa, sb) = (jit.eval(&a.x, &p.values), jit.eval(&b.x, &p.values));
        let (da, db) = if divide { (cl, cv) } else { (1.0, 1.0) };
        checked += 1;
        let mut out = false;
        for c in 0..3 {
            let tol = 2.0 * ra[c].e / da + 2.0 * rb[c].e / db + 1e-12 * (ra[c].v / da).abs();
            if (sa[c] as f64 / da - sb[c] as f64 / db).abs() > tol {
                out = true;
            }
        }
        beyond += usize::from(out);
    }
    (beyond as f64 / checked as f64, checked)
}

#[test]
fn reciprocal_models_are_reciprocal_and_the_others_measurably_not() {
    let tex = textures();
    let s = |v: f32| [v; 3];
    let sharp = |p: &mut Pm| p.set("exponent", s(300.0));
    // Reciprocal: Lambert-based patterns (the pattern depends on P, S, T only), modified
    // Phong (R.L = I.L - 2 (N.I)(N.L) is symmetric), Blinn-Phong and the microfacet models
    // (the half vector, D, Smith G2 and Schlick's F(v.h = l.h) are symmetric), Ward (the
    // 1 / sqrt(cos_i cos_o) normalisation is symmetric), uber without its rim, the bumped
    // Blinn-Phong with the bumps off.
    type Setting<'a> = Box<dyn Fn(&mut Pm) + 'a>;
    let reciprocal: Vec<(&str, Setting)> = vec![
        ("diffuse", Box::new(|_: &mut Pm| {})),
        ("checker", Box::new(|_: &mut Pm| {})),
        ("wood", Box::new(|_: &mut Pm| {})),
        ("marble", Box::new(|p: &mut Pm| p.set("coat", [0.3; 3]))),
        ("phong", Box::new(sharp)),
        ("blinn_phong", Box::new(sharp)),
        ("ward", Box::new(|_: &mut Pm| {})),
        ("textured_ward", Box::new(|_: &mut Pm| {})),
        ("ggx", Box::new(|p: &mut Pm| p.set("roughness", [0.2; 3]))),
        ("uber", Box::new(|p: &mut Pm| {
            p.set("use_clearcoat", [1.0; 3]);
            p.set("use_sheen", [1.0; 3]);
        })),
        ("glossy_normalmap", Box::new(|p: &mut Pm| p.set("bump_strength", [0.0; 3]))),
    ];
    let mut report = Vec::new();
    for (name, set) in &reciprocal {
        let (share, n) = reciprocity(name, set, true, &tex);
        report.push(format!("{name}: {:.2}% of {n} swaps beyond the tolerance", 100.0 * share));
        assert_eq!(share, 0.0, "{name} is not reciprocal: {}", report.last().unwrap());
    }
    // Kajiya-Kay's specular term is symmetric in l and v; its diffuse term sin(t, l) is not.
    let (share, _) = reciprocity("hair", |p: &mut Pm| p.set("Kd", [0.0; 3]), false, &tex);
    assert_eq!(share, 0.0, "Kajiya-Kay's specular term must be symmetric");
    let (share, _) = reciprocity("hair", |_: &mut Pm| {}, false, &tex);
    report.push(format!("hair (Kajiya-Kay, not reciprocal): {:.0}% of swaps differ", 100.0 * share));
    assert!(share > 0.5, "{}", report.last().unwrap());
    // uber's rim is a function of n.v alone (an artistic term): not reciprocal.
    let (share, _) = reciprocity("uber", |p: &mut Pm| {
        p.set("use_rim", [1.0; 3]);
        p.set("rim_width", [1.0; 3]);
    }, true, &tex);
    report.push(format!("uber with rim (not reciprocal): {:.0}% of swaps differ", 100.0 * share));
    assert!(share > 0.5, "{}", report.last().unwrap());
    // Bumped shading normals: s1 carries cos(Nb, L) where the BRDF's definition divides by
    // cos(N, L), so f_r = (...) cos(Nb, L) / cos(N, L) is not symmetric (Veach 1997, 5.3).
    let (share, _) = reciprocity("glossy_normalmap", |_: &mut Pm| {}, true, &tex);
    report.push(format!("glossy_normalmap with bumps (not reciprocal): {:.0}% of swaps differ", 100.0 * share));
    assert!(share > 0.5, "{}", report.last().unwrap());
    eprintln!("{}", report.join("\n"));
}
