//! Checks of the cluster split (`lift::cluster`): the JIT's two functions against the
//! interpreter's, bit for bit, and the bound against s1 at the cluster's points.

use shadecut_runtime::Box3;

use crate::abi::PointInputs;
use crate::interp;
use crate::jit::JitShader;

use super::diff::same;
use super::soundness::Rng;

/// What one cluster taught us: the bound and the range of the values sampled under it.
#[derive(Clone, Debug)]
pub struct ClusterReport {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
    pub sampled_min: [f32; 3],
    pub sampled_max: [f32; 3],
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
/// (values and bound, bit for bit), and s1 at every point with `l` at the box's corners and
/// at `samples` random directions inside lies in it (NaN values excepted, a NaN bound never).
/// `Err` describes the first failure.
pub fn check_cluster(jit: &JitShader, points: &[PointInputs], l: &Box3, params: &[[f32; 3]], samples: usize, rng: &mut Rng) -> Result<ClusterReport, String> {
    let s = jit.shader();
    let split = s.cluster_split();
    let hulls = cluster_hulls(jit, points, params)?;
    let (lo, hi) = jit.bound_cluster(&hulls, l, params).map_err(|e| e.to_string())?;
    let want = interp::eval_cluster_bounds(&s.program, split, &hulls, l, params, &s.textures).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    if !(0..3).all(|c| same(want.0[c], lo[c]) && same(want.1[c], hi[c])) {
        return Err(format!("{}: cluster bound on hulls {hulls:?}, L {l:?}: interpreter {want:?}, JIT {:?}", s.file, (lo, hi)));
    }
    let mut report = ClusterReport { lo, hi, sampled_min: [f32::INFINITY; 3], sampled_max: [f32::NEG_INFINITY; 3] };
    for x in points {
        for k in 0..8 + samples {
            let pick = |c: usize, rng: &mut Rng| {
                let i = l[c];
                let u = if k < 8 { ((k >> c) & 1) as f32 } else { rng.unit() };
                (i.lo + (i.hi - i.lo) * u).clamp(i.lo, i.hi)
            };
            let mut y = *x;
            y.l = [pick(0, rng), pick(1, rng), pick(2, rng)];
            let value = interp::eval_point(&s.program, &y, params, &s.textures);
            for c in 0..3 {
                if lo[c].is_nan() || hi[c].is_nan() || (!value[c].is_nan() && (value[c] < lo[c] || value[c] > hi[c])) {
                    return Err(format!("{}: s1 {value:?} at {y:?} outside the cluster bound {:?} (hulls {hulls:?}, L {l:?})", s.file, (lo, hi)));
                }
                if !value[c].is_nan() {
                    report.sampled_min[c] = report.sampled_min[c].min(value[c]);
                    report.sampled_max[c] = report.sampled_max[c].max(value[c]);
                }
            }
        }
    }
    Ok(report)
}
