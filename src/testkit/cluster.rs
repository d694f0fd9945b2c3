//! Checks of the cluster split (`lift::cluster`): the JIT's two functions against the
//! interpreter's, bit for bit, and the bound against s1 at the cluster's points, on
//! clusters as a renderer makes them ([`random_cluster`]).

use shadecut_runtime::{Box3, Interval, point};

use crate::abi::PointInputs;
use crate::interp;
use crate::jit::JitShader;

use super::diff::same;
use super::soundness::{BoxReport, Rng, random_point};

/// A cluster of shading points as a renderer makes them, with the light directions a pair
/// covers: the inputs the contract calls normalized are unit vectors (`AssumeAbsUnit`), so
/// are the directions. Around a random point, each direction input turned by up to `spread`
/// (0.001 to 1, log-uniform) per point; P, S and T moved by as much; and unit light
/// directions around a random one, or around the first point's mirror direction or normal,
/// or all over the sphere. Returns the points, the box of the light directions (as the
/// renderer's normalized box of them) and the directions.
pub fn random_cluster(rng: &mut Rng, n: usize) -> (Vec<PointInputs>, Box3, Vec<[f32; 3]>) {
    let base = random_point(rng);
    let spread = 10f32.powf(rng.range(-3.0, 0.0));
    let turn = |rng: &mut Rng, v: [f32; 3], s: f32| {
        let d = rng.direction();
        let u = rng.unit() * s;
        point::normalize([v[0] + u * d[0], v[1] + u * d[1], v[2] + u * d[2]])
    };
    let points: Vec<PointInputs> = (0..n)
        .map(|k| {
            if k == 0 {
                return base;
            }
            let n = turn(rng, base.n, spread);
            let mut i = turn(rng, base.i, spread);
            if i[0] * n[0] + i[1] * n[1] + i[2] * n[2] > 0.0 && rng.unit() < 0.8 {
                i = i.map(|c| -c);
            }
            let p = [0, 1, 2].map(|c| base.p[c] + rng.range(-spread, spread));
            PointInputs { p, n, ng: turn(rng, n, spread * 0.1), i, l: base.l, dpdu: turn(rng, base.dpdu, spread), s: base.s + rng.range(0.0, spread), t: base.t + rng.range(0.0, spread) }
        })
        .collect();
    let (x, nn) = (base.i, base.n);
    let mirror = {
        let d = nn[0] * x[0] + nn[1] * x[1] + nn[2] * x[2];
        point::normalize([x[0] - 2.0 * d * nn[0], x[1] - 2.0 * d * nn[1], x[2] - 2.0 * d * nn[2]])
    };
    let (centre, l_spread) = match rng.next_u64() % 4 {
        0 => (mirror, 10f32.powf(rng.range(-3.0, 0.0))),
        1 => (nn, 10f32.powf(rng.range(-3.0, 0.0))),
        2 => (rng.direction(), 10f32.powf(rng.range(-3.0, 0.3))),
        _ => (rng.direction(), 100.0),
    };
    let dirs: Vec<[f32; 3]> = (0..12).map(|k| if k == 0 { centre } else { turn(rng, centre, l_spread) }).collect();
    let mut l = dirs[0].map(Interval::point);
    for d in &dirs[1..] {
        for c in 0..3 {
            l[c] = l[c].hull(Interval::point(d[c]));
        }
    }
    (points, l, dirs)
}

/// The hulls of the frontier over `points` by the JIT's values function, after checking it
/// against the interpreter's at every point.
pub fn cluster_hulls(jit: &JitShader, points: &[PointInputs], params: &[[f32; 3]]) -> Result<Vec<f32>, String> {
    let s = jit.shader();
    let split = s.cluster_split();
    let mut hulls = vec![0.0; split.hulls_len];
    let mut one = vec![0.0; split.hulls_len];
    let mut got = vec![0.0; split.values_len];
    for (k, x) in points.iter().enumerate() {
        jit.cluster_values(x, params, &mut got).map_err(|e| e.to_string())?;
        let want = interp::eval_cluster_values(&s.program, split, x, params, &s.textures);
        if let Some(i) = (0..want.len()).find(|&i| !same(want[i], got[i])) {
            return Err(format!("{}: cluster values at {x:?}: component {i}: interpreter {}, JIT {}", s.file, want[i], got[i]));
        }
        split.hull_of_values(&got, if k == 0 { &mut hulls } else { &mut one });
        if k > 0 {
            split.merge_hulls(&mut hulls, &one);
        }
    }
    Ok(hulls)
}

/// The cluster bound over `points` and the light box `l`: the JIT's equals the interpreter's
/// (values and bound, bit for bit), and s1 at every point with `L` each of `dirs` (unit
/// directions inside `l`, as the bound's contract asks) lies in it (NaN values excepted, a
/// NaN bound never). `Err` describes the first failure.
pub fn check_cluster(jit: &JitShader, points: &[PointInputs], l: &Box3, dirs: &[[f32; 3]], params: &[[f32; 3]]) -> Result<BoxReport, String> {
    let s = jit.shader();
    let split = s.cluster_split();
    let hulls = cluster_hulls(jit, points, params)?;
    let (lo, hi) = jit.bound_cluster(&hulls, l, params).map_err(|e| e.to_string())?;
    let want = interp::eval_cluster_bounds(&s.program, split, &hulls, l, params, &s.textures).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    if !(0..3).all(|c| same(want.0[c], lo[c]) && same(want.1[c], hi[c])) {
        return Err(format!("{}: cluster bound on hulls {hulls:?}, L {l:?}: interpreter {want:?}, JIT {:?}", s.file, (lo, hi)));
    }
    s1_inside(jit, (lo, hi), points, l, dirs, params, &|| format!("the cluster bound (hulls {hulls:?}, L {l:?})"))
}

/// The report of the bound `(lo, hi)` over s1 at every point of `points` with `L` each of
/// `dirs` (unit directions inside `l`); `Err` at the first value outside it (NaN values
/// excepted), naming the bound as `what()` says.
fn s1_inside(jit: &JitShader, (lo, hi): ([f32; 3], [f32; 3]), points: &[PointInputs], l: &Box3, dirs: &[[f32; 3]], params: &[[f32; 3]], what: &dyn Fn() -> String) -> Result<BoxReport, String> {
    let s = jit.shader();
    let mut report = BoxReport::new(lo, hi);
    for x in points {
        for d in dirs {
            assert!((0..3).all(|c| l[c].contains(d[c])), "a light direction outside the box");
            let mut y = *x;
            y.l = *d;
            let value = interp::eval_point(&s.program, &y, params, &s.textures);
            if !report.record(value) {
                return Err(format!("{}: s1 {value:?} at {y:?} outside {} {:?}", s.file, what(), (lo, hi)));
            }
        }
    }
    Ok(report)
}

/// s2 for unit inputs at the point `x` over the light box `l`: the JIT's equals the
/// interpreter's bit for bit, it lies inside s2's (the unit-input facts only narrow), and s1
/// at `x` with `L` each of `dirs` (unit directions inside `l`) lies in it (NaN values
/// excepted). `Err` describes the first failure.
pub fn check_s2_unit(jit: &JitShader, x: &PointInputs, l: &Box3, dirs: &[[f32; 3]], params: &[[f32; 3]]) -> Result<BoxReport, String> {
    let s = jit.shader();
    let (lo, hi) = jit.bound_s2_unit(x, l, params).map_err(|e| e.to_string())?;
    let mut boxes = crate::abi::BoxInputs::from_point(x);
    boxes.l = *l;
    let lifting = s.lifting(crate::abi::Variant::S2);
    let want = interp::eval_bounds_unit(&s.program, lifting, &boxes, params, &s.textures).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    if !(0..3).all(|c| same(want.0[c], lo[c]) && same(want.1[c], hi[c])) {
        return Err(format!("{}: s2 for unit inputs at {x:?}, L {l:?}: interpreter {want:?}, JIT {:?}", s.file, (lo, hi)));
    }
    let (lo2, hi2) = jit.bound_s2(x, l, params).map_err(|e| e.to_string())?;
    if (0..3).any(|c| lo[c] < lo2[c] || hi[c] > hi2[c]) {
        return Err(format!("{}: s2 for unit inputs {:?} not inside s2's {:?} at {x:?}, L {l:?}", s.file, (lo, hi), (lo2, hi2)));
    }
    s1_inside(jit, (lo, hi), std::slice::from_ref(x), l, dirs, params, &|| format!("s2 for unit inputs (L {l:?})"))
}
