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
