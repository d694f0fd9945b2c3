//! The C ABI between JIT-compiled shaders and this runtime: every function compiled code may
//! call, with systematic names by operand types, and [`SYMBOLS`], the one table that lists
//! them (OSL's `builtindecl.h` discipline). The JIT uses the table both to register each
//! address with `JITBuilder::symbol` and to declare each import's signature, so a wrapper
//! cannot exist in one place and be missing or mistyped in the other.
//!
//! ## Naming
//! `rt_<op>_<operands>` where each operand is `f` (an f32 point), `v` (three f32: a point
//! vector), `i` (an interval, passed as three scalars `lo: f32, hi: f32, nan: u8`) or `b` (a
//! box: three intervals, nine scalars). A texture lookup also takes the texture table pointer
//! and a texture index first.
//!
//! ## Returns
//! A single f32 or a [`Tri`] (as `u8`: 0 false, 1 true, 2 both) is returned by value. An
//! interval, vector or box result is written through a final out pointer (`*mut Interval`,
//! `*mut [f32; 3]`, `*mut [Interval; 3]`, all `#[repr(C)]`: an interval is `lo` at offset 0,
//! `hi` at 4, `nan` (one byte, 0/1) at 8, 12 bytes in all). Multi-field structs are never
//! returned by value across the ABI.
//!
//! Every wrapper only forwards to [`crate::point`], [`crate::ival`] or a [`Texture`], none of
//! which panics; a bad texture index writes NaN (point) or [`Interval::ANY`] (bounds).

use crate::interval::{Box3, Interval};
use crate::texture::Texture;
use crate::tri::Tri;
use crate::{ival, point};

/// The textures of one shader as compiled code sees them: a pointer to the first of `len`
/// textures (the shader owns them; the table only borrows for the duration of a call).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct TextureTable {
    pub ptr: *const Texture,
    pub len: usize,
}

impl TextureTable {
    pub fn new(textures: &[Texture]) -> TextureTable {
        TextureTable { ptr: textures.as_ptr(), len: textures.len() }
    }

    /// # Safety
    /// `table` is null or points to a table whose textures are alive.
    unsafe fn get<'a>(table: *const TextureTable, index: u32) -> Option<&'a Texture> {
        if table.is_null() {
            return None;
        }
        let t = unsafe { &*table };
        if (index as usize) < t.len { Some(unsafe { &*t.ptr.add(index as usize) }) } else { None }
    }
}

/// A scalar type in a wrapper's signature (the JIT maps these to Cranelift types).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AbiTy {
    F32,
    /// A `u8` (NaN flags, tri-state results); zero-extended by the caller.
    U8,
    U32,
    Ptr,
}

/// One runtime function compiled code may call.
#[derive(Clone, Copy, Debug)]
pub struct Symbol {
    pub name: &'static str,
    pub addr: *const u8,
    pub params: &'static [AbiTy],
    pub ret: Option<AbiTy>,
}

// The table holds only addresses of functions, which are immutable.
unsafe impl Sync for Symbol {}
unsafe impl Send for Symbol {}

#[inline]
fn iv(lo: f32, hi: f32, nan: u8) -> Interval {
    Interval { lo, hi, nan: nan != 0 }
}

#[inline]
#[allow(clippy::too_many_arguments)]
fn bx(xl: f32, xh: f32, xn: u8, yl: f32, yh: f32, yn: u8, zl: f32, zh: f32, zn: u8) -> Box3 {
    [iv(xl, xh, xn), iv(yl, yh, yn), iv(zl, zh, zn)]
}

macro_rules! point_f {
    ($($name:ident => $f:path),* $(,)?) => {$(
        pub extern "C" fn $name(x: f32) -> f32 { $f(x) }
    )*};
}
macro_rules! point_ff {
    ($($name:ident => $f:path),* $(,)?) => {$(
        pub extern "C" fn $name(a: f32, b: f32) -> f32 { $f(a, b) }
    )*};
}
macro_rules! ival_i {
    ($($name:ident => $f:path),* $(,)?) => {$(
        /// # Safety
        /// `out` is valid for one write.
        pub unsafe extern "C" fn $name(lo: f32, hi: f32, nan: u8, out: *mut Interval) {
            unsafe { out.write($f(iv(lo, hi, nan))) }
        }
    )*};
}
macro_rules! ival_ii {
    ($($name:ident => $f:path),* $(,)?) => {$(
        /// # Safety
        /// `out` is valid for one write.
        pub unsafe extern "C" fn $name(al: f32, ah: f32, an: u8, bl: f32, bh: f32, bn: u8, out: *mut Interval) {
            unsafe { out.write($f(iv(al, ah, an), iv(bl, bh, bn))) }
        }
    )*};
}
macro_rules! cmp_ii {
    ($($name:ident => $f:path),* $(,)?) => {$(
        pub extern "C" fn $name(al: f32, ah: f32, an: u8, bl: f32, bh: f32, bn: u8) -> u8 {
            let t: Tri = $f(iv(al, ah, an), iv(bl, bh, bn));
            t as u8
        }
    )*};
}

point_f! {
    rt_exp_f => point::exp, rt_log_f => point::log, rt_sin_f => point::sin, rt_cos_f => point::cos,
    rt_tan_f => point::tan, rt_asin_f => point::asin, rt_acos_f => point::acos, rt_atan_f => point::atan,
    rt_noise_f => point::noise1,
}
point_ff! { rt_pow_ff => point::pow, rt_atan2_ff => point::atan2, rt_min_ff => point::min, rt_max_ff => point::max }

pub extern "C" fn rt_smoothstep_fff(e0: f32, e1: f32, x: f32) -> f32 {
    point::smoothstep(e0, e1, x)
}
pub extern "C" fn rt_length_v(x: f32, y: f32, z: f32) -> f32 {
    point::length([x, y, z])
}
pub extern "C" fn rt_noise_v(x: f32, y: f32, z: f32) -> f32 {
    point::noise3([x, y, z])
}
/// # Safety
/// `out` is valid for one write.
pub unsafe extern "C" fn rt_normalize_v(x: f32, y: f32, z: f32, out: *mut [f32; 3]) {
    unsafe { out.write(point::normalize([x, y, z])) }
}
/// # Safety
/// `out` is valid for one write.
pub unsafe extern "C" fn rt_vnoise_v(x: f32, y: f32, z: f32, out: *mut [f32; 3]) {
    unsafe { out.write(point::vnoise([x, y, z])) }
}
/// # Safety
/// `table` is null or a live [`TextureTable`]; `out` is valid for one write.
pub unsafe extern "C" fn rt_texture_ff(table: *const TextureTable, index: u32, s: f32, t: f32, out: *mut [f32; 3]) {
    let v = match unsafe { TextureTable::get(table, index) } {
        Some(tex) => tex.sample(s, t),
        None => [f32::NAN; 3],
    };
    unsafe { out.write(v) }
}

ival_i! {
    rt_neg_i => ival::neg, rt_abs_i => ival::abs, rt_floor_i => ival::floor, rt_ceil_i => ival::ceil,
    rt_sign_i => ival::sign, rt_sqrt_i => ival::sqrt, rt_exp_i => ival::exp, rt_log_i => ival::log,
    rt_sin_i => ival::sin, rt_cos_i => ival::cos, rt_tan_i => ival::tan, rt_asin_i => ival::asin,
    rt_acos_i => ival::acos, rt_atan_i => ival::atan, rt_sq_i => ival::sq, rt_noise_i => ival::noise1,
}
ival_ii! {
    rt_add_ii => ival::add, rt_sub_ii => ival::sub, rt_mul_ii => ival::mul, rt_div_ii => ival::div,
    rt_min_ii => ival::min, rt_max_ii => ival::max, rt_mod_ii => ival::modulo, rt_pow_ii => ival::pow,
    rt_atan2_ii => ival::atan2, rt_step_ii => ival::step, rt_hull_ii => Interval::hull,
    rt_assume_ii => assume_range, rt_assume_abs_ii => ival::assume_abs,
}

/// [`ival::assume_dot`] on eight intervals in memory (`d`, `a`'s box, `b`'s box, `nb`), each
/// `lo, hi, nan` with the flag 0.0 or 1.0: more operands than the registers pass.
/// # Safety
/// `args` is valid for 24 reads, `out` for one write.
pub unsafe extern "C" fn rt_assume_dot(args: *const f32, out: *mut Interval) {
    let at = |k: usize| unsafe { Interval { lo: *args.add(3 * k), hi: *args.add(3 * k + 1), nan: *args.add(3 * k + 2) != 0.0 } };
    let r = ival::assume_dot(at(0), [at(1), at(2), at(3)], [at(4), at(5), at(6)], at(7));
    unsafe { out.write(r) }
}

/// [`ival::assume`] with its range passed as an interval (so it shares `rt_*_ii`'s signature).
fn assume_range(x: Interval, range: Interval) -> Interval {
    ival::assume(x, range.lo, range.hi)
}
cmp_ii! {
    rt_lt_ii => ival::lt, rt_le_ii => ival::le, rt_gt_ii => ival::gt,
    rt_ge_ii => ival::ge, rt_eq_ii => ival::eq, rt_ne_ii => ival::ne,
}

/// # Safety
/// `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_smoothstep_iii(al: f32, ah: f32, an: u8, bl: f32, bh: f32, bn: u8, xl: f32, xh: f32, xn: u8, out: *mut Interval) {
    unsafe { out.write(ival::smoothstep(iv(al, ah, an), iv(bl, bh, bn), iv(xl, xh, xn))) }
}
/// # Safety
/// `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_assume_mix_iiii(ml: f32, mh: f32, mn: u8, al: f32, ah: f32, an: u8, bl: f32, bh: f32, bn: u8, tl: f32, th: f32, tn: u8, out: *mut Interval) {
    unsafe { out.write(ival::assume_mix(iv(ml, mh, mn), iv(al, ah, an), iv(bl, bh, bn), iv(tl, th, tn))) }
}
/// # Safety
/// `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_length_b(xl: f32, xh: f32, xn: u8, yl: f32, yh: f32, yn: u8, zl: f32, zh: f32, zn: u8, out: *mut Interval) {
    unsafe { out.write(ival::length(bx(xl, xh, xn, yl, yh, yn, zl, zh, zn))) }
}
/// # Safety
/// `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_noise_b(xl: f32, xh: f32, xn: u8, yl: f32, yh: f32, yn: u8, zl: f32, zh: f32, zn: u8, out: *mut Interval) {
    unsafe { out.write(ival::noise3(bx(xl, xh, xn, yl, yh, yn, zl, zh, zn))) }
}
/// # Safety
/// `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_normalize_b(xl: f32, xh: f32, xn: u8, yl: f32, yh: f32, yn: u8, zl: f32, zh: f32, zn: u8, out: *mut Box3) {
    unsafe { out.write(ival::normalize(bx(xl, xh, xn, yl, yh, yn, zl, zh, zn))) }
}
/// # Safety
/// `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_vnoise_b(xl: f32, xh: f32, xn: u8, yl: f32, yh: f32, yn: u8, zl: f32, zh: f32, zn: u8, out: *mut Box3) {
    unsafe { out.write(ival::vnoise(bx(xl, xh, xn, yl, yh, yn, zl, zh, zn))) }
}
/// # Safety
/// `table` is null or a live [`TextureTable`]; `out` is valid for one write.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn rt_texture_ii(table: *const TextureTable, index: u32, sl: f32, sh: f32, sn: u8, tl: f32, th: f32, tn: u8, out: *mut Box3) {
    let v = match unsafe { TextureTable::get(table, index) } {
        Some(tex) => tex.bound(iv(sl, sh, sn), iv(tl, th, tn)),
        None => [Interval::ANY; 3],
    };
    unsafe { out.write(v) }
}

use AbiTy::{F32, Ptr, U8, U32};

const S_F: &[AbiTy] = &[F32];
const S_FF: &[AbiTy] = &[F32, F32];
const S_FFF: &[AbiTy] = &[F32, F32, F32];
const S_VO: &[AbiTy] = &[F32, F32, F32, Ptr];
const S_TEX_F: &[AbiTy] = &[Ptr, U32, F32, F32, Ptr];
const S_IO: &[AbiTy] = &[F32, F32, U8, Ptr];
const S_II: &[AbiTy] = &[F32, F32, U8, F32, F32, U8];
const S_IIO: &[AbiTy] = &[F32, F32, U8, F32, F32, U8, Ptr];
const S_IIIO: &[AbiTy] = &[F32, F32, U8, F32, F32, U8, F32, F32, U8, Ptr];
const S_IIIIO: &[AbiTy] = &[F32, F32, U8, F32, F32, U8, F32, F32, U8, F32, F32, U8, Ptr];
const S_TEX_I: &[AbiTy] = &[Ptr, U32, F32, F32, U8, F32, F32, U8, Ptr];
const S_PO: &[AbiTy] = &[Ptr, Ptr];

macro_rules! table {
    ($($name:ident : $params:ident -> $ret:expr),* $(,)?) => {
        /// Every runtime function compiled code may call: name, address, signature.
        pub static SYMBOLS: &[Symbol] = &[
            $(Symbol { name: stringify!($name), addr: $name as *const u8, params: $params, ret: $ret },)*
        ];
    };
}

table! {
    rt_exp_f: S_F -> Some(F32), rt_log_f: S_F -> Some(F32), rt_sin_f: S_F -> Some(F32), rt_cos_f: S_F -> Some(F32),
    rt_tan_f: S_F -> Some(F32), rt_asin_f: S_F -> Some(F32), rt_acos_f: S_F -> Some(F32), rt_atan_f: S_F -> Some(F32),
    rt_noise_f: S_F -> Some(F32),
    rt_pow_ff: S_FF -> Some(F32), rt_atan2_ff: S_FF -> Some(F32), rt_min_ff: S_FF -> Some(F32), rt_max_ff: S_FF -> Some(F32),
    rt_smoothstep_fff: S_FFF -> Some(F32), rt_length_v: S_FFF -> Some(F32), rt_noise_v: S_FFF -> Some(F32),
    rt_normalize_v: S_VO -> None, rt_vnoise_v: S_VO -> None, rt_texture_ff: S_TEX_F -> None,
    rt_neg_i: S_IO -> None, rt_abs_i: S_IO -> None, rt_floor_i: S_IO -> None, rt_ceil_i: S_IO -> None,
    rt_sign_i: S_IO -> None, rt_sqrt_i: S_IO -> None, rt_exp_i: S_IO -> None, rt_log_i: S_IO -> None,
    rt_sin_i: S_IO -> None, rt_cos_i: S_IO -> None, rt_tan_i: S_IO -> None, rt_asin_i: S_IO -> None,
    rt_acos_i: S_IO -> None, rt_atan_i: S_IO -> None, rt_sq_i: S_IO -> None, rt_noise_i: S_IO -> None,
    rt_add_ii: S_IIO -> None, rt_sub_ii: S_IIO -> None, rt_mul_ii: S_IIO -> None, rt_div_ii: S_IIO -> None,
    rt_min_ii: S_IIO -> None, rt_max_ii: S_IIO -> None, rt_mod_ii: S_IIO -> None, rt_pow_ii: S_IIO -> None,
    rt_atan2_ii: S_IIO -> None, rt_step_ii: S_IIO -> None, rt_hull_ii: S_IIO -> None, rt_assume_ii: S_IIO -> None, rt_assume_abs_ii: S_IIO -> None,
    rt_lt_ii: S_II -> Some(U8), rt_le_ii: S_II -> Some(U8), rt_gt_ii: S_II -> Some(U8),
    rt_ge_ii: S_II -> Some(U8), rt_eq_ii: S_II -> Some(U8), rt_ne_ii: S_II -> Some(U8),
    rt_smoothstep_iii: S_IIIO -> None, rt_assume_mix_iiii: S_IIIIO -> None,
    rt_length_b: S_IIIO -> None, rt_noise_b: S_IIIO -> None, rt_normalize_b: S_IIIO -> None, rt_vnoise_b: S_IIIO -> None,
    rt_texture_ii: S_TEX_I -> None, rt_assume_dot: S_PO -> None,
}

/// The table entry named `name`.
pub fn symbol(name: &str) -> Option<&'static Symbol> {
    SYMBOLS.iter().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_signatures_end_with_out_pointers_where_nothing_is_returned() {
        for (i, s) in SYMBOLS.iter().enumerate() {
            assert!(SYMBOLS[..i].iter().all(|t| t.name != s.name), "{} twice", s.name);
            assert!(s.ret.is_some() || s.params.last() == Some(&AbiTy::Ptr), "{}", s.name);
        }
    }

    #[test]
    fn interval_layout_is_what_the_jit_reads() {
        assert_eq!(std::mem::size_of::<Interval>(), 12);
        assert_eq!(std::mem::offset_of!(Interval, lo), 0);
        assert_eq!(std::mem::offset_of!(Interval, hi), 4);
        assert_eq!(std::mem::offset_of!(Interval, nan), 8);
        assert_eq!(std::mem::size_of::<Box3>(), 36);
    }
}
