//! The tightening bounds against independent oracles: `ival::assume_mix` (the fact behind
//! `mix`), checked against the binary32 point computation at many points of the operands
//! (corners, neighbours, zeros, subnormals, huge values) and against the exact rational value.

mod common;
use common::*;
use num_rational::BigRational;
use proptest::prelude::*;
use shadecut_runtime::{Interval, ival};

/// `mix` exactly as s1 computes it: four binary32 operations.
fn mix_point(a: f32, b: f32, t: f32) -> f32 {
    let u = 1.0f32 - t;
    let p = a * u;
    let q = b * t;
    p + q
}

/// The generic interval evaluation of those four operations (what `m` is before the fact).
fn mix_loose(a: Interval, b: Interval, t: Interval) -> Interval {
    ival::add(ival::mul(a, ival::sub(Interval::ONE, t)), ival::mul(b, t))
}

fn check_mix(a: Interval, b: Interval, t: Interval, us: &[f64]) -> Result<Interval, TestCaseError> {
    let r = ival::assume_mix(mix_loose(a, b, t), a, b, t);
    well_formed(r)?;
    let one = BigRational::from_integer(1.into());
    for x in pts(a, us) {
        for y in pts(b, us) {
            for w in pts(t, us) {
                let v = mix_point(x, y, w);
                prop_assert!(covers(r, v), "assume_mix({a:?}, {b:?}, {t:?}) = {r:?} misses mix({x:e}, {y:e}, {w:e}) = {v:e}");
                if x.is_finite() && y.is_finite() && w.is_finite() {
                    let e = rat(x) * (&one - rat(w)) + rat(y) * rat(w);
                    prop_assert!(rat_in(r, &e), "{r:?} misses the exact mix({x:e}, {y:e}, {w:e})");
                }
            }
        }
    }
    Ok(r)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn assume_mix_sound(a in mixed_interval(), b in mixed_interval(), t in mixed_interval(), us in fracs()) {
        check_mix(a, b, t, &us)?;
    }

    #[test]
    fn assume_mix_sound_on_weights_in_unit_range(a in small_interval(), b in small_interval(), t0 in 0.0f32..1.0, w in 0.0f32..1.0, us in fracs()) {
        let t = Interval::new(t0, (t0 + w).min(1.0));
        let r = check_mix(a, b, t, &us)?;
        // Tight: within a few ulps of the hull of the vertex values.
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for x in [a.lo, a.hi] { for y in [b.lo, b.hi] { for z in [t.lo, t.hi] {
            let v = x as f64 * (1.0 - z as f64) + y as f64 * z as f64;
            lo = lo.min(v);
            hi = hi.max(v);
        }}}
        let slack = 1e-5 * (1.0 + lo.abs().max(hi.abs()));
        prop_assert!(r.lo as f64 >= lo - slack && r.hi as f64 <= hi + slack, "{r:?} is loose against [{lo}, {hi}]");
    }
}

#[test]
fn assume_mix_hard_cases() {
    let us = [0.0, 0.25, 0.5, 0.75, 0.999, 0.1];
    let sub = f32::from_bits(1);
    let big = f32::MAX;
    let cases = [
        // near overflow: a (1 - t) overflows while the real mix does not
        (Interval::point(3e38), Interval::point(3e38), Interval::point(-1.0)),
        (Interval::new(1e38, 3e38), Interval::new(-3e38, 3e38), Interval::new(-1.0, 2.0)),
        (Interval::point(big), Interval::point(-big), Interval::new(0.0, 1.0)),
        (Interval::new(1.6e38, 1.8e38), Interval::point(1.7e38), Interval::new(0.0, 1.0)),
        // subnormals
        (Interval::new(-sub, sub), Interval::new(0.0, 3.0 * sub), Interval::new(0.0, 1.0)),
        (Interval::point(sub), Interval::point(-sub), Interval::new(0.25, 0.75)),
        (Interval::new(1e-38, 2e-38), Interval::new(1e-39, 1e-38), Interval::new(-3.0, 3.0)),
        // huge weights, weights just off 1
        (Interval::point(0.05), Interval::point(0.5), Interval::new(-1e30, 1e30)),
        (Interval::point(0.05), Interval::point(0.5), Interval::new(1.0f32.next_down(), 1.0f32.next_up())),
        (Interval::point(-0.0), Interval::point(0.0), Interval::new(-0.0, 0.0)),
        // infinite or NaN-flagged operands narrow nothing (but stay sound)
        (Interval::new(0.0, f32::INFINITY), Interval::point(1.0), Interval::new(0.0, 1.0)),
        (Interval { lo: 0.0, hi: 1.0, nan: true }, Interval::point(1.0), Interval::new(0.0, 1.0)),
        (Interval::point(1.0), Interval::point(2.0), Interval { lo: 0.0, hi: 1.0, nan: true }),
        (Interval::point(1.0), Interval::point(2.0), Interval::new(f32::NEG_INFINITY, 0.0)),
    ];
    for (a, b, t) in cases {
        if let Err(e) = check_mix(a, b, t, &us) {
            panic!("{e}");
        }
    }
    // The fact on a NaN-flagged or infinite operand returns `m` unchanged.
    let m = Interval::new(-7.0, 9.0);
    assert_eq!(ival::assume_mix(m, Interval { lo: 0.0, hi: 1.0, nan: true }, Interval::ONE, Interval::UNIT), m);
    assert_eq!(ival::assume_mix(m, Interval::ONE, Interval::ONE, Interval::new(0.0, f32::INFINITY)), m);
    // What it is for: mix(0.05, 0.5, [0, 1]) is [0.05, 0.5], not down to 0.
    let (a, b, t) = (Interval::point(0.05), Interval::point(0.5), Interval::UNIT);
    let loose = mix_loose(a, b, t);
    let r = ival::assume_mix(loose, a, b, t);
    assert!(loose.lo <= 0.0 && loose.hi >= 0.55, "{loose:?}");
    assert!(r.lo >= 0.0499999 && r.hi <= 0.5000001, "{r:?}");
}

// ---------------------------------------------------------------------------------------
// Noise: the piecewise bounds under every `noise_pieces` setting.

use common::Rng;
use shadecut_runtime::{Box3, noise, point, settings};

/// Boxes of every kind the piecewise bound must survive: tiny to many cells, on lattice
/// lines, degenerate, huge coordinates, subnormal extents.
fn noise_boxes(rng: &mut Rng) -> Vec<Box3> {
    let mut out = Vec::new();
    for _ in 0..300 {
        let h = 10f64.powf(rng.range(-5.0, 0.7));
        let c = [rng.range(-40.0, 40.0), rng.range(-40.0, 40.0), rng.range(-40.0, 40.0)];
        out.push(c.map(|x| Interval::new((x - h * rng.next()) as f32, (x + h * rng.next()) as f32)));
    }
    for _ in 0..60 {
        // on lattice lines: integer ends, whole cells, a face of zero width
        let c = [rng.range(-9.0, 9.0).floor(), rng.range(-9.0, 9.0).floor(), rng.range(-9.0, 9.0).floor()];
        let n = (rng.next() * 3.0).floor() as f32;
        out.push(c.map(|x| Interval::new(x as f32, x as f32 + n)));
        out.push([Interval::point(c[0] as f32), Interval::new(c[1] as f32 - 0.5, c[1] as f32 + 0.5), Interval::new(c[2] as f32, c[2] as f32 + 1.0)]);
    }
    for _ in 0..40 {
        // far from the origin, where a cell corner plus a fraction rounds in f64
        let c = [rng.range(3e4, 1e5), rng.range(-1e5, -3e4), rng.range(1e3, 1e4)];
        let h = 10f64.powf(rng.range(-2.0, 0.5));
        out.push(c.map(|x| Interval::new((x - h) as f32, (x + h) as f32)));
    }
    let sub = f32::from_bits(3);
    out.push([Interval::new(-sub, sub), Interval::new(0.0, sub), Interval::new(-0.0, 0.0)]);
    out.push([Interval::new(16777216.0, 16777220.0), Interval::new(-3.5, -2.5), Interval::new(1e7, 1e7 + 1.0)]);
    out.push([Interval::new(255.5, 256.5), Interval::new(-256.5, -255.5), Interval::new(511.9, 512.1)]);
    out.push([Interval::new(-1e30, 1e30), Interval::UNIT, Interval::UNIT]);
    out
}

fn noise_inside(rng: &mut Rng, b: &Box3, k: usize) -> [f32; 3] {
    let pick = |rng: &mut Rng, i: Interval, k: usize| -> f32 {
        match (k, (rng.next() * 4.0) as u32) {
            (0, _) => i.lo,
            (1, _) => i.hi,
            (_, 0) => if rng.next() < 0.5 { i.lo } else { i.hi },
            _ => (i.lo as f64 + (i.hi as f64 - i.lo as f64) * rng.next()).clamp(i.lo as f64, i.hi as f64) as f32,
        }
    };
    [pick(rng, b[0], k), pick(rng, b[1], k), pick(rng, b[2], k)]
}

fn check_noise_box(rng: &mut Rng, b: &Box3, samples: usize) {
    let r = ival::noise3(b.to_owned());
    let v = ival::vnoise(b.to_owned());
    assert!(r.lo <= r.hi && !r.nan && r.lo >= 0.0 && r.hi <= 1.0, "{r:?}");
    for k in 0..samples {
        let p = noise_inside(rng, b, k);
        let x = point::noise3(p);
        let x64 = noise::noise3_f64(p.map(|c| c as f64));
        assert!(r.lo <= x && x <= r.hi, "noise3({b:?}) = {r:?} misses noise3({p:?}) = {x}");
        assert!(r.lo as f64 <= x64 && x64 <= r.hi as f64, "noise3({b:?}) = {r:?} misses the f64 value {x64} at {p:?}");
        let vx = point::vnoise(p);
        for c in 0..3 {
            assert!(v[c].lo <= vx[c] && vx[c] <= v[c].hi, "vnoise({b:?})[{c}] = {:?} misses {} at {p:?}", v[c], vx[c]);
        }
    }
}

/// Median of bound width over sampled range for noise3 on boxes up to a few cells.
fn noise_tightness(rng: &mut Rng) -> f64 {
    let mut ratios = Vec::new();
    for _ in 0..200 {
        let h = 10f64.powf(rng.range(-3.0, 0.5));
        let c = [rng.range(-20.0, 20.0), rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)];
        let b = c.map(|x| Interval::new((x - h) as f32, (x + h) as f32));
        let r = ival::noise3(b);
        let (mut lo, mut hi) = (1.0f32, 0.0f32);
        for k in 0..1000 {
            let x = point::noise3(noise_inside(rng, &b, k));
            lo = lo.min(x);
            hi = hi.max(x);
        }
        if hi - lo > 1e-6 {
            ratios.push((r.hi - r.lo) as f64 / (hi - lo) as f64);
        }
    }
    ratios.sort_by(f64::total_cmp);
    ratios[ratios.len() / 2]
}

/// Every setting is sound, and more pieces are tighter (one test: the setting is global).
#[test]
fn noise_pieces_sound_and_tight_under_every_setting() {
    let saved = settings::get();
    let mut tightness = Vec::new();
    for pieces in [0, 1, 2, 8, 64, 1000] {
        settings::set(settings::Tightening { noise_pieces: pieces, ..saved });
        let mut rng = Rng(0x5eed_0000 + pieces as u64);
        for b in noise_boxes(&mut rng) {
            check_noise_box(&mut rng, &b, 300);
        }
        // possibly-NaN or infinite boxes: the whole range, never NaN
        let nan = Interval { lo: 0.0, hi: 1.0, nan: true };
        assert_eq!(ival::noise3([nan, Interval::UNIT, Interval::UNIT]), Interval::UNIT);
        assert_eq!(ival::noise3([Interval::new(0.0, f32::INFINITY), Interval::UNIT, Interval::UNIT]), Interval::UNIT);
        tightness.push(noise_tightness(&mut Rng(7)));
    }
    settings::set(saved);
    // off (the Lipschitz bound) is about 4x; 64 pieces within 1.5x of the sampled range
    assert!(tightness[0] > 2.5, "{tightness:?}");
    assert!(tightness[4] < 1.5, "{tightness:?}");
    assert!(tightness[5] <= tightness[3] + 1e-9 && tightness[3] < tightness[0], "{tightness:?}");
}

// ---------------------------------------------------------------------------------------
// Textures: the exact bilinear range and the mip level under every setting.

use shadecut_runtime::Texture;

/// An independent bilinear oracle in f64 (integer texel arithmetic), for finite s, t of
/// moderate size.
fn bilinear_oracle(tex: &Texture, s: f32, t: f32) -> [f64; 3] {
    let (w, h) = (tex.width() as i64, tex.height() as i64);
    let x = s as f64 * w as f64 - 0.5;
    let y = t as f64 * h as f64 - 0.5;
    let (xf, yf) = (x.floor(), y.floor());
    let (ix, iy) = (xf as i64, yf as i64);
    let (fx, fy) = (x - xf, y - yf);
    let at = |i: i64, j: i64| tex.texel(i.rem_euclid(w) as usize, j.rem_euclid(h) as usize);
    let (a, b, c, d) = (at(ix, iy), at(ix + 1, iy), at(ix, iy + 1), at(ix + 1, iy + 1));
    [0, 1, 2].map(|k| {
        let (a, b, c, d) = (a[k] as f64, b[k] as f64, c[k] as f64, d[k] as f64);
        (1.0 - fy) * ((1.0 - fx) * a + fx * b) + fy * ((1.0 - fx) * c + fx * d)
    })
}

fn test_textures(rng: &mut Rng) -> Vec<Texture> {
    let mut out = Vec::new();
    for &(w, h, kind) in &[(1usize, 1usize, 0u32), (5, 7, 0), (64, 64, 1), (3, 40, 2), (33, 17, 3)] {
        let texels = (0..w * h)
            .map(|i| {
                let r = [rng.next(), rng.next(), rng.next()];
                match kind {
                    // sharp features: a grid of lines of 1 on 0.05
                    1 => { let (x, y) = (i % w, i / w); let v = if x % 16 == 0 || y % 16 == 0 { 1.0 } else { 0.05 + 0.1 * r[0] as f32 }; [v, 1.0 - v, r[1] as f32] }
                    // huge and negative values
                    2 => [(r[0] * 2e30 - 1e30) as f32, -(r[1] as f32), (r[2] * 1e6) as f32],
                    // subnormals and zeros
                    3 => [f32::from_bits((r[0] * 100.0) as u32), if r[1] < 0.5 { 0.0 } else { -0.0 }, r[2] as f32 * 1e-38],
                    _ => [r[0] as f32, r[1] as f32, r[2] as f32],
                }
            })
            .collect();
        out.push(Texture::from_rgb(w, h, texels).expect("valid texture"));
    }
    out
}

fn tex_intervals(rng: &mut Rng, n: usize) -> Interval {
    let c = rng.range(-2.0, 3.0);
    match (rng.next() * 8.0) as u32 {
        // a texel centre or a texel boundary, exactly
        0 => { let k = (rng.next() * 3.0 * n as f64).floor() - n as f64; Interval::point(((k + 0.5) / n as f64) as f32) }
        1 => { let k = (rng.next() * 3.0 * n as f64).floor() - n as f64; Interval::new((k / n as f64) as f32, ((k + 1.0 + (rng.next() * 3.0).floor()) / n as f64) as f32) }
        // across the seam at 0 or 1
        2 => { let e = (rng.range(-0.3, 0.3) + if rng.next() < 0.5 { 0.0 } else { 1.0 }) as f32; Interval::new(e - rng.next() as f32 * 0.1, e + rng.next() as f32 * 0.1) }
        3 => Interval::point(c as f32),
        // far from the unit square
        4 => { let b = [1e3, 1e6, 16777216.0, 1e20][(rng.next() * 4.0) as usize]; Interval::new(b as f32, (b * (1.0 + 1e-7 * rng.next())) as f32) }
        _ => { let hw = 10f64.powf(rng.range(-5.0, 0.3)); Interval::new((c - hw * rng.next()) as f32, (c + hw * rng.next()) as f32) }
    }
}

fn check_texture_box(rng: &mut Rng, tex: &Texture, s: Interval, t: Interval, samples: usize) -> [Interval; 3] {
    let r = tex.bound(s, t);
    for k in 0..samples {
        let pick = |rng: &mut Rng, i: Interval| match k {
            0 => i.lo,
            1 => i.hi,
            2..6 => if rng.next() < 0.5 { i.lo } else { i.hi },
            _ => (i.lo as f64 + (i.hi as f64 - i.lo as f64) * rng.next()).clamp(i.lo as f64, i.hi as f64) as f32,
        };
        let (ps, pt) = (pick(rng, s), pick(rng, t));
        let v = tex.sample(ps, pt);
        let o = bilinear_oracle(tex, ps, pt);
        for c in 0..3 {
            assert!(r[c].lo <= v[c] && v[c] <= r[c].hi, "bound({s:?}, {t:?})[{c}] = {:?} misses sample({ps:e}, {pt:e}) = {:e} on {tex:?}", r[c], v[c]);
            if ps.abs() < 1e6 && pt.abs() < 1e6 {
                // the oracle's own f64 error is below 1e-12 of the texel magnitude
                let m = (r[c].lo as f64).abs().max((r[c].hi as f64).abs());
                assert!(r[c].lo as f64 <= o[c] + 1e-12 * m && o[c] - 1e-12 * m <= r[c].hi as f64, "bound({s:?}, {t:?})[{c}] = {:?} misses the f64 blend {:e} at ({ps:e}, {pt:e})", r[c], o[c]);
            }
        }
    }
    r
}

/// Every setting is sound; the exact range is at most as wide as the footprint's texels and
/// a point box is bounded within a few ulps of its value.
#[test]
fn texture_bounds_sound_and_tight_under_every_setting() {
    let saved = settings::get();
    let mut rng = Rng(0x7e57_0001);
    let textures = test_textures(&mut rng);
    for (exact, nodes) in [(0, 16), (4096, 16), (4096, 1), (0, 1), (16, 4), (4096, 256), (4, 256)] {
        settings::set(settings::Tightening { texture_exact: exact, texture_nodes: nodes, ..saved });
        for tex in &textures {
            for _ in 0..400 {
                let (s, t) = (tex_intervals(&mut rng, tex.width()), tex_intervals(&mut rng, tex.height()));
                check_texture_box(&mut rng, tex, s, t, 80);
            }
            let nan = Interval { lo: 0.0, hi: 0.5, nan: true };
            let (lo, hi) = tex.whole_min_max();
            // possibly-NaN or infinite coordinates: the whole texture's range, never NaN
            for (s, t) in [(nan, Interval::UNIT), (Interval::UNIT, Interval::new(0.0, f32::INFINITY)), (Interval::new(f32::NEG_INFINITY, 0.0), nan)] {
                let r = tex.bound(s, t);
                for c in 0..3 {
                    assert!(r[c].lo <= lo[c] && r[c].hi >= hi[c] && !r[c].nan && r[c].lo <= r[c].hi, "{r:?}");
                }
            }
            check_texture_box(&mut rng, tex, Interval::new(-1e30, 1e30), Interval::point(0.3), 200);
        }
    }
    // Tightness: exact against the footprint hull on the same boxes.
    let tex = &textures[2];
    let mut wider = 0;
    let mut rng = Rng(5);
    for _ in 0..500 {
        let (s, t) = (tex_intervals(&mut rng, 64), tex_intervals(&mut rng, 64));
        settings::set(settings::Tightening { texture_exact: 0, texture_nodes: 16, ..saved });
        let off = tex.bound(s, t);
        settings::set(settings::Tightening { texture_exact: 4096, texture_nodes: 16, ..saved });
        let on = tex.bound(s, t);
        for c in 0..3 {
            assert!(on[c].lo >= off[c].lo && on[c].hi <= off[c].hi, "exact {on:?} wider than {off:?}");
            wider += (on[c].hi - on[c].lo < off[c].hi - off[c].lo) as u32;
        }
        if s.lo == s.hi && t.lo == t.hi && s.lo.abs() < 10.0 && t.lo.abs() < 10.0 {
            let v = tex.sample(s.lo, t.lo);
            for c in 0..3 {
                let ulps = |a: f32, b: f32| (a.to_bits() as i64 - b.to_bits() as i64).abs();
                // a few ulps, or the slack for the blend's f64 error (2^-46 of the texels' size)
                let m = (off[c].lo as f64).abs().max((off[c].hi as f64).abs()) * 2e-14;
                let near = |b: f32| ulps(b, v[c]) <= 2 || (b as f64 - v[c] as f64).abs() <= m;
                assert!(near(on[c].lo) && near(on[c].hi), "point box ({s:?}, {t:?}): {:?} around {}", on[c], v[c]);
            }
        }
    }
    settings::set(saved);
    assert!(wider > 300, "the exact range is narrower on only {wider} of 1500 channels");
}

/// `dot` exactly as s1 computes it: three binary32 products, summed left to right.
fn dot_point(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]
}

/// A unit vector as `normalize` makes it: the f64 normalization rounded per component.
fn unit(v: [f64; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [(v[0] / n) as f32, (v[1] / n) as f32, (v[2] / n) as f32]
}

/// `length_bound` as the program computes it in binary32: `length(v) * (1 + 2^-19) + 2^-140`.
fn length_bound(v: [f32; 3]) -> f32 {
    let l = ((v[0] as f64).powi(2) + (v[1] as f64).powi(2) + (v[2] as f64).powi(2)).sqrt() as f32;
    l * (1.0 + f32::powi(2.0, -19)) + f32::powi(2.0, -140)
}

fn hull(vs: &[[f32; 3]]) -> [Interval; 3] {
    std::array::from_fn(|k| {
        let lo = vs.iter().map(|v| v[k]).fold(f32::INFINITY, f32::min);
        let hi = vs.iter().map(|v| v[k]).fold(f32::NEG_INFINITY, f32::max);
        Interval::new(lo, hi)
    })
}

/// The interval dot product of two boxes (what `d` is before the fact).
fn dot_loose(a: [Interval; 3], b: [Interval; 3]) -> Interval {
    let p: [Interval; 3] = std::array::from_fn(|k| ival::mul(a[k], b[k]));
    ival::add(ival::add(p[0], p[1]), p[2])
}

/// Vectors around the direction `(theta, phi)`, at most `spread` away per spherical
/// coordinate, from the fractions `us` (pairs), the centre first.
fn around(theta: f64, phi: f64, spread: f64, us: &[f64]) -> Vec<[f64; 3]> {
    let dir = |t: f64, p: f64| [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()];
    let mut vs = vec![dir(theta, phi)];
    for pair in us.chunks(2) {
        let (u, w) = (pair[0], *pair.get(1).unwrap_or(&0.5));
        vs.push(dir(theta + spread * (2.0 * u - 1.0), phi + spread * (2.0 * w - 1.0)));
    }
    vs
}

/// Checks `assume_dot` on the hulls of unit vectors `a` and of vectors `b` (unit, or of any
/// length with `nb` the largest `length_bound`), against every pair's binary32 dot product
/// and its exact value. Returns the result and the loose interval it narrowed.
fn check_dot(a: &[[f32; 3]], b: &[[f32; 3]], b_unit: bool) -> Result<(Interval, Interval), TestCaseError> {
    let (ba, bb) = (hull(a), hull(b));
    let nb = if b_unit { Interval::point(1.0 + f32::powi(2.0, -21)) } else { Interval::point(b.iter().map(|&v| length_bound(v)).fold(0.0, f32::max)) };
    let loose = dot_loose(ba, bb);
    let r = ival::assume_dot(loose, ba, bb, nb);
    well_formed(r)?;
    prop_assert!(r.lo >= loose.lo && r.hi <= loose.hi, "{r:?} is wider than {loose:?}");
    for x in a {
        for y in b {
            let v = dot_point(*x, *y);
            prop_assert!(covers(r, v), "assume_dot = {r:?} misses dot({x:?}, {y:?}) = {v:e}");
            let e = rat(x[0]) * rat(y[0]) + rat(x[1]) * rat(y[1]) + rat(x[2]) * rat(y[2]);
            prop_assert!(rat_in(r, &e), "{r:?} misses the exact dot({x:?}, {y:?})");
        }
    }
    Ok((r, loose))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, ..ProptestConfig::default() })]

    /// Clusters of unit vectors (mirror directions, normals) against boxes of light
    /// directions, unit or of any length, from nearly parallel to opposite, tiny to wide.
    #[test]
    fn assume_dot_sound(ta in 0.0f64..3.2, pa in 0.0f64..6.3, tb in 0.0f64..3.2, pb in 0.0f64..6.3,
                        sa in prop::sample::select(vec![0.0, 1e-6, 1e-3, 0.05, 0.3, 1.0]),
                        sb in prop::sample::select(vec![0.0, 1e-6, 1e-3, 0.05, 0.3, 1.0]),
                        scale in prop::sample::select(vec![1.0, 1e-30, 1e-3, 0.7, 3.0, 1e20]),
                        b_unit in any::<bool>(), stretch in prop::sample::select(vec![0.0, 0.5, 0.98]),
                        us in fracs(), ws in fracs()) {
        // `a` as long as the contract allows too (|a| <= 1 + 2^-21), where the margin is least.
        let long = 1.0 + stretch * f64::powi(2.0, -21);
        let lengthen = |u: [f32; 3]| {
            let l = [u[0] as f64 * long, u[1] as f64 * long, u[2] as f64 * long].map(|x| x as f32);
            let n2: f64 = l.iter().map(|&x| (x as f64) * (x as f64)).sum();
            if n2.sqrt() <= 1.0 + f64::powi(2.0, -21) { l } else { u }
        };
        let a: Vec<[f32; 3]> = around(ta, pa, sa, &us).into_iter().map(|v| lengthen(unit(v))).collect();
        let b: Vec<[f32; 3]> = around(tb, pb, sb, &ws).into_iter().map(|v| {
            let u = unit(v);
            if b_unit { lengthen(u) } else { [u[0] * scale as f32, u[1] * scale as f32, u[2] * scale as f32] }
        }).collect();
        check_dot(&a, &b, b_unit)?;
    }

    /// The same with `b` the very vectors of `a` (a vector with itself: the dot product at its
    /// largest, where the rounding of the binary32 sum decides).
    #[test]
    fn assume_dot_sound_on_equal_vectors(t in 0.0f64..3.2, p in 0.0f64..6.3, s in prop::sample::select(vec![0.0, 1e-7, 1e-4, 0.01]), us in fracs()) {
        let a: Vec<[f32; 3]> = around(t, p, s, &us).into_iter().map(unit).collect();
        check_dot(&a, &a, true)?;
        let neg: Vec<[f32; 3]> = a.iter().map(|v| [-v[0], -v[1], -v[2]]).collect();
        check_dot(&a, &neg, true)?;
    }
}

/// What the fact is for: a cluster of mirror directions 0.1 rad wide and a light cluster
/// 0.05 rad wide, 0.3 rad apart. The interval dot product passes 1 (a box corner), where the
/// pairs' largest is about 0.987; the distance between the boxes gives a bound at least 5
/// times closer to it than the loose bound clamped to 1 (1.2e-3 against 1.4e-2 here). With a
/// Phong exponent of 60, 1 against 0.987 is 2.2x the lobe, 0.988 against 0.987 1.07x.
#[test]
fn assume_dot_is_tight_where_interval_arithmetic_passes_one() {
    let fr: Vec<f64> = (0..40).map(|k| (k as f64 * 0.618_034).fract()).collect();
    let a: Vec<[f32; 3]> = around(0.6, 0.4, 0.1, &fr).into_iter().map(unit).collect();
    let b: Vec<[f32; 3]> = around(0.9, 0.4, 0.05, &fr[3..]).into_iter().map(unit).collect();
    let (r, loose) = check_dot(&a, &b, true).unwrap();
    let best = a.iter().flat_map(|x| b.iter().map(move |y| dot_point(*x, *y))).fold(f32::NEG_INFINITY, f32::max);
    assert!(loose.hi > 1.0, "the loose bound {loose:?} was expected past 1");
    assert!(r.hi >= best && r.hi - best <= (loose.hi.min(1.0) - best) / 5.0, "{r:?} against the pairs' largest {best}");
}

/// No narrowing from what cannot be trusted: infinite or NaN box ends, a NaN or huge `nb`.
#[test]
fn assume_dot_narrows_nothing_from_unbounded_operands() {
    let d = Interval::new(-3.0, 3.0);
    let u = [Interval::new(0.9, 1.0), Interval::new(0.0, 0.1), Interval::new(0.0, 0.1)];
    let one = Interval::point(1.0);
    let mut inf = u;
    inf[1].hi = f32::INFINITY;
    let mut nan = u;
    nan[2].lo = f32::NAN;
    for (a, b, nb) in [(inf, u, one), (u, nan, one), (u, u, Interval { lo: 1.0, hi: 1.0, nan: true }), (u, u, Interval::point(1e38))] {
        assert_eq!(ival::assume_dot(d, a, b, nb), d);
    }
    assert!(ival::assume_dot(d, u, u, one).hi < 1.01);
}
