//! Differential checks: the JIT against the reference interpreter, bit for bit (any NaN equals
//! any NaN; `-0` and `+0` differ). Shared by the tests and the fuzz targets.

use crate::abi::{BoxInputs, PointInputs, Variant};
use crate::interp;
use crate::jit::JitShader;

/// Bitwise equality, except that all NaNs are equal.
pub fn same(a: f32, b: f32) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn same3(a: [f32; 3], b: [f32; 3]) -> bool {
    (0..3).all(|k| same(a[k], b[k]))
}

/// s1 on the JIT equals s1 on the interpreter at `x`.
pub fn check_point(jit: &JitShader, x: &PointInputs, params: &[[f32; 3]]) -> Result<(), String> {
    let s = jit.shader();
    let want = interp::eval_point(&s.program, x, params, &s.textures);
    let got = jit.eval(x, params);
    if same3(want, got) { Ok(()) } else { Err(format!("{}: s1 at {x:?}: interpreter {want:?}, JIT {got:?}", s.file)) }
}

/// A bounding variant on the JIT equals the interpreter on `boxes`.
pub fn check_bounds(jit: &JitShader, variant: Variant, boxes: &BoxInputs, params: &[[f32; 3]]) -> Result<(), String> {
    let s = jit.shader();
    let want = interp::eval_bounds(&s.program, s.lifting(variant), boxes, params, &s.textures).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    let got = jit.bounds(variant, boxes, params).map_err(|e| e.to_string())?;
    if same3(want.0, got.0) && same3(want.1, got.1) {
        Ok(())
    } else {
        Err(format!("{}: {} on {boxes:?}: interpreter {want:?}, JIT {got:?}", s.file, variant.name()))
    }
}

/// A JIT compiled `IntervalCode::InlineNoFallback` equals the interpreter on `boxes` wherever
/// its inline code did not bail (it returns NaN bounds where it did). Returns whether it kept
/// the evaluation.
pub fn check_inline(jit: &JitShader, variant: Variant, boxes: &BoxInputs, params: &[[f32; 3]]) -> Result<bool, String> {
    let s = jit.shader();
    let got = jit.bounds(variant, boxes, params).map_err(|e| e.to_string())?;
    if got.0.iter().chain(&got.1).all(|v| v.is_nan()) {
        return Ok(false);
    }
    let want = interp::eval_bounds(&s.program, s.lifting(variant), boxes, params, &s.textures).unwrap_or(([f32::NAN; 3], [f32::NAN; 3]));
    if same3(want.0, got.0) && same3(want.1, got.1) {
        Ok(true)
    } else {
        Err(format!("{}: {} inline code on {boxes:?}: interpreter {want:?}, JIT {got:?}", s.file, variant.name()))
    }
}
