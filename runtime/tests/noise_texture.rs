//! Soundness of noise and texture bounds on many random boxes, texture seams and
//! orientation, and PNG/EXR loading (round trips and errors).

mod common;

use common::Rng;
use shadecut_runtime::texture::TextureErrorKind;
use shadecut_runtime::{Box3, Interval, Texture, ival, noise, point};
use std::path::PathBuf;


fn rand_interval(rng: &mut Rng, centre: f64, max_half: f64) -> Interval {
    let c = rng.range(-centre, centre);
    let h = rng.next().powi(3) * max_half;
    let (lo, hi) = ((c - h) as f32, (c + h) as f32);
    if rng.next() < 0.1 { Interval::point(lo) } else { Interval::new(lo, hi.max(lo)) }
}

fn inside(rng: &mut Rng, i: Interval) -> f32 {
    match (rng.next() * 6.0) as u32 {
        0 => i.lo,
        1 => i.hi,
        _ => (i.lo as f64 + (i.hi as f64 - i.lo as f64) * rng.next()).clamp(i.lo as f64, i.hi as f64) as f32,
    }
}

#[test]
fn noise_point_values_in_unit_range_and_lipschitz() {
    let mut rng = Rng(99);
    for _ in 0..100_000 {
        let p = [rng.range(-300.0, 300.0) as f32, rng.range(-300.0, 300.0) as f32, rng.range(-300.0, 300.0) as f32];
        let v = point::noise3(p);
        assert!((0.0..=1.0).contains(&v));
        let d = [rng.range(-1e-3, 1e-3), rng.range(-1e-3, 1e-3), rng.range(-1e-3, 1e-3)];
        let q = [p[0] as f64 + d[0], p[1] as f64 + d[1], p[2] as f64 + d[2]];
        let a = noise::noise3_f64([p[0] as f64, p[1] as f64, p[2] as f64]);
        let b = noise::noise3_f64(q);
        let l1 = d[0].abs() + d[1].abs() + d[2].abs();
        assert!((a - b).abs() <= noise::LIPSCHITZ3 * l1 + 1e-12, "Lipschitz bound violated at {p:?}");
        let x = p[0];
        let e = rng.range(-1e-3, 1e-3);
        let (a1, b1) = (noise::noise1_f64(x as f64), noise::noise1_f64(x as f64 + e));
        assert!((a1 - b1).abs() <= noise::LIPSCHITZ1 * e.abs() + 1e-12);
        assert!((0.0..=1.0).contains(&point::noise1(x)));
    }
    // gradient noise vanishes at lattice points; values vary elsewhere
    assert_eq!(point::noise3([3.0, -7.0, 12.0]), 0.5);
    let vals: Vec<f32> = (0..50).map(|i| point::noise3([i as f32 * 0.37, 0.5, 0.25])).collect();
    let (mn, mx) = vals.iter().fold((1.0f32, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(mx - mn > 0.2, "noise looks constant: {mn} {mx}");
    // deterministic and decorrelated vnoise channels
    let v = point::vnoise([0.3, 0.6, 0.9]);
    assert_eq!(v, point::vnoise([0.3, 0.6, 0.9]));
    assert!(v[0] != v[1] && v[1] != v[2]);
    assert_eq!(v[0], point::noise3([0.3, 0.6, 0.9]));
}

#[test]
fn noise_non_finite_inputs() {
    let n = point::noise3([f32::NAN, 1.5, f32::INFINITY]);
    assert_eq!(n, point::noise3([0.0, 1.5, 0.0]));
    assert!((0.0..=1.0).contains(&point::noise1(f32::NAN)));
    let r = ival::noise3([Interval::NAN_ONLY, Interval::ZERO, Interval::ZERO]);
    assert_eq!(r, Interval::UNIT);
    let r = ival::noise1(Interval::new(0.0, f32::INFINITY));
    assert_eq!(r, Interval::UNIT);
    let r = ival::noise1(Interval::point(0.25).with_nan(true));
    assert!(r.contains(point::noise1(f32::NAN)));
}

#[test]
fn noise_bounds_sound_on_random_boxes() {
    let mut rng = Rng(7);
    let mut small_widths = Vec::new();
    for trial in 0..4000 {
        let (centre, half) = match trial % 4 { 0 => (5.0, 0.01), 1 => (50.0, 0.2), 2 => (1000.0, 3.0), _ => (2.0, 1e-5) };
        let b: Box3 = [0, 1, 2].map(|_| rand_interval(&mut rng, centre, half));
        let r3 = ival::noise3(b);
        let rv = ival::vnoise(b);
        let r1 = ival::noise1(b[0]);
        for r in [r3, r1, rv[0], rv[1], rv[2]] {
            assert!(r.lo >= 0.0 && r.hi <= 1.0 && r.lo <= r.hi && !r.nan);
        }
        if trial % 4 == 3 {
            small_widths.push(r3.width());
        }
        for _ in 0..40 {
            let p = [inside(&mut rng, b[0]), inside(&mut rng, b[1]), inside(&mut rng, b[2])];
            let v = point::noise3(p);
            assert!(r3.contains(v), "noise3 {b:?} -> {r3:?} misses {v} at {p:?}");
            let vv = point::vnoise(p);
            for k in 0..3 {
                assert!(rv[k].contains(vv[k]), "vnoise[{k}] {b:?} -> {:?} misses {} at {p:?}", rv[k], vv[k]);
            }
            assert!(r1.contains(point::noise1(p[0])));
        }
    }
    // tight for small boxes: half-width <= 1e-5 per axis gives width <= 2·4.25·3e-5 + rounding
    let worst = small_widths.iter().cloned().fold(0.0f32, f32::max);
    assert!(worst < 3e-4, "small-box noise width {worst}");
}

fn test_texture(w: usize, h: usize, seed: u64) -> (Texture, Vec<[f32; 3]>) {
    let mut rng = Rng(seed);
    let texels: Vec<[f32; 3]> = (0..w * h).map(|_| [rng.next() as f32, rng.range(-2.0, 2.0) as f32, (rng.next() * 100.0) as f32]).collect();
    (Texture::from_rgb(w, h, texels.clone()).expect("texture"), texels)
}

#[test]
fn texture_bounds_sound_on_random_boxes() {
    for (w, h, seed) in [(1, 1, 1), (7, 5, 2), (64, 32, 3), (33, 100, 4), (256, 256, 5)] {
        let (tex, _) = test_texture(w, h, seed);
        let mut rng = Rng(seed * 31 + 7);
        let (wmin, wmax) = tex.whole_min_max();
        for trial in 0..3000 {
            let (c, half) = match trial % 4 { 0 => (1.0, 0.002), 1 => (3.0, 0.05), 2 => (10.0, 0.7), _ => (1e6, 1.0) };
            let s = rand_interval(&mut rng, c, half);
            let t = rand_interval(&mut rng, c, half);
            let r = tex.bound(s, t);
            for k in 0..3 {
                assert!(r[k].lo >= wmin[k] && r[k].hi <= wmax[k] && !r[k].nan);
            }
            for _ in 0..30 {
                let (ps, pt) = (inside(&mut rng, s), inside(&mut rng, t));
                let v = tex.sample(ps, pt);
                for k in 0..3 {
                    assert!(r[k].contains(v[k]), "{w}x{h}: bound({s:?},{t:?})[{k}] = {:?} misses {} at ({ps},{pt})", r[k], v[k]);
                }
            }
        }
    }
}

#[test]
fn texture_bound_is_tight_for_a_texel_centre() {
    let (tex, texels) = test_texture(64, 32, 11);
    // a tiny box at the centre of texel (5, 3): only the 2x2 footprint can matter
    let (s, t) = ((5.5f32) / 64.0, (3.5f32) / 32.0);
    let v = tex.sample(s, t);
    assert_eq!(v, texels[3 * 64 + 5]);
    let r = tex.bound(Interval::point(s), Interval::point(t));
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for (i, j) in [(5, 3), (6, 3), (5, 4), (6, 4)] {
        for k in 0..3 {
            lo[k] = lo[k].min(texels[j * 64 + i][k]);
            hi[k] = hi[k].max(texels[j * 64 + i][k]);
        }
    }
    for k in 0..3 {
        if shadecut_runtime::settings::get().texture_exact >= 4 {
            // the exact range: the texel itself, within an ulp, and never wider than the footprint
            assert!(r[k].lo >= lo[k] && r[k].hi <= hi[k], "{:?} outside the footprint [{}, {}]", r[k], lo[k], hi[k]);
            assert!(r[k].lo >= v[k].next_down() && r[k].hi <= v[k].next_up(), "{:?} around {}", r[k], v[k]);
        } else {
            assert_eq!((r[k].lo, r[k].hi), (lo[k], hi[k]));
        }
    }
}

#[test]
fn texture_seams_and_orientation() {
    // 4x3: column 0 is 0, column 3 is 1, others 0.5; row 0 (top) has red = 1 in channel 0
    let (w, h) = (4, 3);
    let mut texels = vec![[0.0f32; 3]; w * h];
    for j in 0..h {
        for i in 0..w {
            let g = match i { 0 => 0.0, 3 => 1.0, _ => 0.5 };
            texels[j * w + i] = [if j == 0 { 1.0 } else { 0.0 }, g, 0.0];
        }
    }
    let tex = Texture::from_rgb(w, h, texels).unwrap();
    // t = 0 is the top row: the centre of texel (1, 0) has red 1
    assert_eq!(tex.sample(1.5 / 4.0, 0.5 / 3.0)[0], 1.0);
    assert_eq!(tex.sample(1.5 / 4.0, 2.5 / 3.0)[0], 0.0);
    // s = 0 lies between the last and the first column: it blends 1 and 0
    assert_eq!(tex.sample(0.0, 0.5)[1], 0.5);
    // repeat
    assert_eq!(tex.sample(1.0 + 0.5 / 4.0, 0.5 / 3.0), tex.sample(0.5 / 4.0, 0.5 / 3.0));
    assert_eq!(tex.sample(-1.0 + 0.5 / 4.0, 2.5), tex.sample(0.5 / 4.0, 0.5));
    // a box across the seam covers both edge columns
    let r = tex.bound(Interval::new(-0.01, 0.01), Interval::new(0.4, 0.6));
    assert_eq!((r[1].lo, r[1].hi), (0.0, 1.0));
    // a box just left of the seam (wrapped) still sees column 3 and column 0
    let r = tex.bound(Interval::new(0.95, 0.99), Interval::new(0.4, 0.6));
    assert!(r[1].lo <= 0.5 && r[1].hi == 1.0);
    let r = tex.bound(Interval::new(0.3, 0.45), Interval::new(0.4, 0.6)); // columns 0..2 region, inside
    for _ in 0..1 {
        for i in 0..=20 {
            let s = 0.3 + 0.15 * i as f32 / 20.0;
            assert!(r[1].contains(tex.sample(s, 0.5)[1]));
        }
    }
    // non-finite coordinates: defined texel, inside the whole-texture range
    let (wmin, wmax) = tex.whole_min_max();
    for (s, t) in [(f32::NAN, 0.3), (f32::INFINITY, f32::NEG_INFINITY), (1e30, -1e30), (f32::MAX, 0.0)] {
        let v = tex.sample(s, t);
        for k in 0..3 {
            assert!(v[k] >= wmin[k] && v[k] <= wmax[k]);
        }
    }
    let r = tex.bound(Interval::ENTIRE, Interval::point(0.5));
    assert_eq!((r[1].lo, r[1].hi), (0.0, 1.0));
    let r = tex.bound(Interval::point(0.3).with_nan(true), Interval::point(0.5));
    assert!(r[1].contains(tex.sample(f32::NAN, 0.5)[1]));
}

#[test]
fn texture_sanitizes_non_finite_texels() {
    let tex = Texture::from_rgb(2, 1, vec![[f32::NAN, f32::INFINITY, f32::NEG_INFINITY], [1.0, 1.0, 1.0]]).unwrap();
    let v = tex.sample(0.3, 0.5);
    assert!(v.iter().all(|x| x.is_finite()));
    let r = tex.bound(Interval::ENTIRE, Interval::ENTIRE);
    assert!(r.iter().all(|i| !i.nan && i.lo.is_finite() && i.hi.is_finite()));
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadecut-runtime-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_png(path: &PathBuf, w: u32, h: u32, ct: png::ColorType, bd: png::BitDepth, data: &[u8], palette: Option<Vec<u8>>) {
    let f = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_color(ct);
    enc.set_depth(bd);
    if let Some(p) = palette {
        enc.set_palette(p);
    }
    let mut wr = enc.write_header().unwrap();
    wr.write_image_data(data).unwrap();
}

fn srgb(v: f64) -> f32 {
    shadecut_runtime::texture::srgb_to_linear(v) as f32
}

#[test]
fn png_round_trips() {
    let d = temp_dir("png");
    // 8-bit RGB 3x2
    let p = d.join("rgb8.png");
    let data: Vec<u8> = (0..18).map(|i| (i * 14) as u8).collect();
    write_png(&p, 3, 2, png::ColorType::Rgb, png::BitDepth::Eight, &data, None);
    let t = Texture::load(&p).unwrap();
    assert_eq!((t.width(), t.height()), (3, 2));
    assert_eq!(t.texel(1, 1), [srgb(data[12] as f64 / 255.0), srgb(data[13] as f64 / 255.0), srgb(data[14] as f64 / 255.0)]);
    assert_eq!(t.texel(0, 0)[0], 0.0);
    // 16-bit gray 2x2
    let p = d.join("gray16.png");
    let vals: [u16; 4] = [0, 65535, 32768, 1000];
    let data: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
    write_png(&p, 2, 2, png::ColorType::Grayscale, png::BitDepth::Sixteen, &data, None);
    let t = Texture::load(&p).unwrap();
    assert_eq!(t.texel(1, 0), [1.0, 1.0, 1.0]);
    assert_eq!(t.texel(0, 1)[1], srgb(32768.0 / 65535.0));
    // RGBA: alpha ignored
    let p = d.join("rgba.png");
    write_png(&p, 1, 1, png::ColorType::Rgba, png::BitDepth::Eight, &[255, 0, 255, 7], None);
    assert_eq!(Texture::load(&p).unwrap().texel(0, 0), [1.0, 0.0, 1.0]);
    // palette, 2-bit indices
    let p = d.join("pal.png");
    write_png(&p, 4, 1, png::ColorType::Indexed, png::BitDepth::Two, &[0b00_01_10_11], Some(vec![0, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0, 255]));
    let t = Texture::load(&p).unwrap();
    assert_eq!(t.texel(0, 0), [0.0, 0.0, 0.0]);
    assert_eq!(t.texel(1, 0), [1.0, 0.0, 0.0]);
    assert_eq!(t.texel(3, 0), [0.0, 0.0, 1.0]);
    // gray+alpha 8-bit
    let p = d.join("ga.png");
    write_png(&p, 1, 1, png::ColorType::GrayscaleAlpha, png::BitDepth::Eight, &[255, 0], None);
    assert_eq!(Texture::load(&p).unwrap().texel(0, 0), [1.0, 1.0, 1.0]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn exr_round_trips() {
    use exr::prelude::*;
    let d = temp_dir("exr");
    let p = d.join("rgb.exr");
    write_rgb_file(&p, 3, 2, |x, y| (x as f32 * 0.25, y as f32 - 0.5, 7.5f32)).unwrap();
    let t = Texture::load(&p).unwrap();
    assert_eq!((t.width(), t.height()), (3, 2));
    assert_eq!(t.texel(2, 1), [0.5, 0.5, 7.5]);
    assert_eq!(t.texel(1, 0), [0.25, -0.5, 7.5]);
    // one-channel image: grey
    let p = d.join("y.exr");
    let ch = AnyChannel::new("Y", FlatSamples::F32(vec![0.1, 0.2, 0.3, 0.4]));
    let layer = Layer::new((2, 2), LayerAttributes::named("main"), Encoding::FAST_LOSSLESS, AnyChannels::sort(SmallVec::from_vec(vec![ch])));
    Image::from_layer(layer).write().to_file(&p).unwrap();
    let t = Texture::load(&p).unwrap();
    assert_eq!(t.texel(1, 1), [0.4, 0.4, 0.4]);
    // only G present: R and B are 0
    let p = d.join("g.exr");
    let ch = AnyChannel::new("G", FlatSamples::F32(vec![2.0]));
    let layer = Layer::new((1, 1), LayerAttributes::named("main"), Encoding::UNCOMPRESSED, AnyChannels::sort(SmallVec::from_vec(vec![ch])));
    Image::from_layer(layer).write().to_file(&p).unwrap();
    assert_eq!(Texture::load(&p).unwrap().texel(0, 0), [0.0, 2.0, 0.0]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn texture_errors_not_panics() {
    let d = temp_dir("err");
    let missing = d.join("nope.png");
    let e = Texture::load(&missing).unwrap_err();
    assert_eq!(e.kind, TextureErrorKind::Missing);
    // A directory or a device named as a texture is refused before any read (`/dev/zero`
    // would otherwise read forever).
    assert_eq!(Texture::load(&d).unwrap_err().kind, TextureErrorKind::NotAFile);
    assert_eq!(Texture::load(std::path::Path::new("/dev/zero")).unwrap_err().kind, TextureErrorKind::NotAFile);
    assert!(e.to_string().contains("nope.png"), "{e}");
    let text = d.join("notes.png");
    std::fs::write(&text, b"hello, not an image").unwrap();
    assert_eq!(Texture::load(&text).unwrap_err().kind, TextureErrorKind::NotAnImage);
    let bad = d.join("bad.png");
    let mut bytes = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    bytes.extend_from_slice(&[0, 0, 0, 13, b'I', b'H', b'D', b'R', 1, 2, 3]);
    std::fs::write(&bad, &bytes).unwrap();
    let e = Texture::load(&bad).unwrap_err();
    assert!(matches!(e.kind, TextureErrorKind::Corrupt(_)), "{e}");
    // a real PNG truncated half-way
    let good = d.join("good.png");
    write_png(&good, 16, 16, png::ColorType::Rgb, png::BitDepth::Eight, &vec![77u8; 16 * 16 * 3], None);
    let full = std::fs::read(&good).unwrap();
    let cut = d.join("cut.png");
    std::fs::write(&cut, &full[..full.len() / 2]).unwrap();
    assert!(matches!(Texture::load(&cut).unwrap_err().kind, TextureErrorKind::Corrupt(_)));
    let badexr = d.join("bad.exr");
    std::fs::write(&badexr, [0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0, 9, 9, 9]).unwrap();
    assert!(matches!(Texture::load(&badexr).unwrap_err().kind, TextureErrorKind::Corrupt(_)));
    assert_eq!(Texture::from_rgb(0, 5, vec![]).unwrap_err().kind, TextureErrorKind::ZeroSize);
    assert!(matches!(Texture::from_rgb(2, 2, vec![[0.0; 3]; 3]).unwrap_err().kind, TextureErrorKind::BadData(_)));
    assert!(matches!(Texture::from_rgb(20000, 20000, vec![]).unwrap_err().kind, TextureErrorKind::TooBig { .. }));
    let _ = std::fs::remove_dir_all(&d);
}
