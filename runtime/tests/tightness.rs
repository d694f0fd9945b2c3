//! Tight vs naive normalize: the tight form must be contained in the naive one, and is
//! much narrower on typical boxes.

mod common;

use common::Rng;
use shadecut_runtime::{Box3, Interval, ival, point};


fn subset(a: Interval, b: Interval) -> bool {
    b.lo <= a.lo && a.hi <= b.hi && (!a.nan || b.nan)
}

#[test]
fn normalize_tight_vs_naive() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut ratios = Vec::new();
    for _ in 0..20000 {
        let mut b: Box3 = [Interval::ZERO; 3];
        for c in &mut b {
            let m = (rng.next() * 4.0 - 2.0) as f32;
            let h = (rng.next().powi(2) * 0.5) as f32;
            *c = Interval::new(m - h, m + h);
        }
        let t = ival::normalize(b);
        let n = ival::normalize_naive(b);
        for k in 0..3 {
            assert!(subset(t[k], n[k]), "tight {:?} not inside naive {:?} for {b:?}", t[k], n[k]);
            let (wt, wn) = (t[k].hi as f64 - t[k].lo as f64, n[k].hi as f64 - n[k].lo as f64);
            if wn.is_finite() && wn > 0.0 {
                ratios.push(wt / wn);
            }
        }
        // and it is sound at the corners and centre
        for i in 0..9 {
            let p = [0, 1, 2].map(|k| {
                let c = b[k];
                match (i / 3 + k) % 3 { 0 => c.lo, 1 => c.hi, _ => ((c.lo as f64 + c.hi as f64) / 2.0) as f32 }
            });
            let v = point::normalize(p);
            for k in 0..3 {
                assert!(t[k].contains(v[k]));
            }
        }
    }
    ratios.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = ratios[ratios.len() / 2];
    println!("normalize tight/naive width ratio: median {median:.3} over {} components (p10 {:.3}, p90 {:.3})",
        ratios.len(), ratios[ratios.len() / 10], ratios[ratios.len() * 9 / 10]);
    assert!(median < 0.9, "median ratio {median}");
}

#[test]
fn normalize_diagonal_box_strictly_tighter() {
    let c = Interval::new(0.9, 1.1);
    let b = [c, c, c];
    let t = ival::normalize(b);
    let n = ival::normalize_naive(b);
    for k in 0..3 {
        assert!(subset(t[k], n[k]));
        assert!(t[k].width() < n[k].width(), "{:?} vs {:?}", t[k], n[k]);
    }
    // exact extremes: hi = 1.1/sqrt(1.1² + 2·0.9²), lo = 0.9/sqrt(0.9² + 2·1.1²)
    let hi = 1.1f64 / (1.1f64 * 1.1 + 2.0 * 0.81).sqrt();
    let lo = 0.9f64 / (0.81f64 + 2.0 * 1.21).sqrt();
    assert!((t[0].hi as f64 - hi).abs() < 1e-6 && (t[0].lo as f64 - lo).abs() < 1e-6, "{:?}", t[0]);
    println!("diagonal box: tight {:?} naive {:?}", t[0], n[0]);
}
