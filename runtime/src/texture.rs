//! Textures: linear-RGB f32 texels with min/max mip pyramids for interval lookups.
//!
//! # Point lookup
//! `sample(s, t)` is bilinear and repeats in both directions. `s = 0` is the left edge and
//! `t = 0` the **top** row (OSL convention); texel `(i, j)` (column i, row j from the top) is
//! centred at `((i + 0.5)/w, (j + 0.5)/h)`. With `x = s·w - 0.5`, `y = t·h - 0.5` (f64), the
//! four texels are columns `floor(x)`, `floor(x) + 1` and rows `floor(y)`, `floor(y) + 1`
//! (mod w, h), blended with weights from the fractional parts, in f64, then clamped to the
//! min/max of those four texels (which only removes f64 rounding noise) and rounded once. A
//! NaN or infinite coordinate is treated as 0.
//!
//! # Interval lookup
//! `bound(S, T)`: `x(s)` is monotone in `s`, so over `S` the columns used lie in
//! `floor(x(S.lo)) ..= floor(x(S.hi)) + 1` (the same f64 expressions as the point lookup),
//! and likewise for rows. That integer range is wrapped into at most two pieces per axis
//! (all columns if it spans the width), and each rectangle is answered from the min/max
//! pyramid at the finest level where it covers at most 16 nodes (a superset of the texels,
//! so sound). The point value is inside the min/max of its four texels, hence inside the
//! bound. Non-finite or possibly-NaN coordinates give the whole-texture min/max.
//!
//! Texels are sanitized when a texture is built: NaN becomes 0 and ±inf becomes ±`f32::MAX`,
//! so lookups never produce NaN.

use crate::interval::{Interval, down_f64, up_f64};
use std::fmt;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// Largest accepted texture: 16384 × 16384 texels.
pub const MAX_TEXELS: u64 = 16384 * 16384;

/// What went wrong when loading a texture.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureErrorKind {
    /// The file does not exist.
    Missing,
    /// The file exists but could not be read.
    Unreadable(String),
    /// Neither PNG nor OpenEXR.
    NotAnImage,
    /// A PNG or EXR file that fails to decode.
    Corrupt(String),
    /// Width or height is 0.
    ZeroSize,
    /// More than 16384² texels.
    TooBig { width: u64, height: u64 },
    /// Texel data inconsistent with the size (for [`Texture::from_rgb`]).
    BadData(String),
    /// A directory, device or pipe rather than a regular file.
    NotAFile,
    /// A file larger than [`MAX_TEXTURE_FILE_BYTES`].
    FileTooBig,
    /// Decoding and keeping the image would need `need` bytes, more than the `limit` given to
    /// [`Texture::load_within`]; found from the header, before anything is decoded.
    OverBudget { width: u64, height: u64, need: u64, limit: u64 },
}

/// A texture loading error, naming the file.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureError {
    pub path: PathBuf,
    pub kind: TextureErrorKind,
}

impl fmt::Display for TextureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.path.display();
        match &self.kind {
            TextureErrorKind::Missing => write!(f, "{p}: no such file"),
            TextureErrorKind::Unreadable(e) => write!(f, "{p}: cannot read the file: {e}"),
            TextureErrorKind::NotAnImage => write!(f, "{p}: not an image (expected a PNG or OpenEXR file)"),
            TextureErrorKind::Corrupt(e) => write!(f, "{p}: corrupt image: {e}"),
            TextureErrorKind::ZeroSize => write!(f, "{p}: the image has zero width or height"),
            TextureErrorKind::TooBig { width, height } => {
                write!(f, "{p}: the image is too big ({width} x {height}; at most 16384 x 16384 texels)")
            }
            TextureErrorKind::BadData(e) => write!(f, "{p}: {e}"),
            TextureErrorKind::NotAFile => write!(f, "{p}: not a regular file"),
            TextureErrorKind::FileTooBig => write!(f, "{p}: the file is larger than {} bytes", MAX_TEXTURE_FILE_BYTES),
            TextureErrorKind::OverBudget { width, height, need, limit } => {
                write!(f, "{p}: a {width} x {height} image would need about {need} bytes of memory, more than the limit of {limit} bytes")
            }
        }
    }
}

impl std::error::Error for TextureError {}

struct Level {
    w: usize,
    h: usize,
    min: Vec<[f32; 3]>,
    max: Vec<[f32; 3]>,
}

/// A texture: `width × height` linear RGB texels (row 0 at the top) and min/max pyramids.
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<[f32; 3]>,
    /// Level 1 upwards (level 0 is the texels themselves); the last level is 1 × 1.
    levels: Vec<Level>,
}

impl fmt::Debug for Texture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Texture({} x {})", self.width, self.height)
    }
}

#[inline]
fn sanitize(v: f32) -> f32 {
    if v.is_nan() {
        0.0
    } else if v.is_infinite() {
        if v > 0.0 { f32::MAX } else { -f32::MAX }
    } else {
        v
    }
}

#[inline]
fn cmin(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])]
}

#[inline]
fn cmax(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])]
}

/// Integer `k mod n` for an integer-valued f64 `k` (any magnitude), `n >= 1`.
#[inline]
fn wrap(k: f64, n: usize) -> usize {
    if k >= 0.0 && k < n as f64 {
        return k as usize;
    }
    let r = k.rem_euclid(n as f64);
    if r >= 0.0 && r < n as f64 { r as usize } else { 0 }
}

/// `x.floor()` without a libm call (baseline x86-64 has no rounding instruction); for the
/// bounds only (the sign of a zero may differ, which no bound depends on).
#[inline]
fn floor_fast(x: f64) -> f64 {
    if x.abs() < 4503599627370496.0 {
        let t = x as i64 as f64;
        if t > x { t - 1.0 } else { t }
    } else {
        x.floor()
    }
}

/// `x.ceil()`, as [`floor_fast`].
#[inline]
fn ceil_fast(x: f64) -> f64 {
    -floor_fast(-x)
}

/// The f64 continuous texel coordinate used by the lookup (non-finite treated as 0).
#[inline]
fn coord(s: f32, n: usize) -> f64 {
    let s = if s.is_finite() { s as f64 } else { 0.0 };
    s * n as f64 - 0.5
}

impl Texture {
    /// Build from texels (row-major, row 0 at the top). Errors if the size is zero, too
    /// big, or does not match the data length.
    pub fn from_rgb(width: usize, height: usize, texels: Vec<[f32; 3]>) -> Result<Texture, TextureError> {
        Self::build(Path::new("<memory>"), width, height, texels)
    }

    fn build(path: &Path, width: usize, height: usize, mut texels: Vec<[f32; 3]>) -> Result<Texture, TextureError> {
        let err = |kind| Err(TextureError { path: path.to_path_buf(), kind });
        if width == 0 || height == 0 {
            return err(TextureErrorKind::ZeroSize);
        }
        if (width as u64).saturating_mul(height as u64) > MAX_TEXELS {
            return err(TextureErrorKind::TooBig { width: width as u64, height: height as u64 });
        }
        if texels.len() != width * height {
            return err(TextureErrorKind::BadData(format!(
                "{} texels given for a {width} x {height} texture",
                texels.len()
            )));
        }
        for t in &mut texels {
            *t = [sanitize(t[0]), sanitize(t[1]), sanitize(t[2])];
        }
        let mut levels: Vec<Level> = Vec::new();
        let (mut pw, mut ph) = (width, height);
        while pw > 1 || ph > 1 {
            let (w, h) = (pw.div_ceil(2), ph.div_ceil(2));
            let mut min = Vec::with_capacity(w * h);
            let mut max = Vec::with_capacity(w * h);
            for j in 0..h {
                for i in 0..w {
                    let mut lo = [f32::INFINITY; 3];
                    let mut hi = [f32::NEG_INFINITY; 3];
                    for (ci, cj) in [(2 * i, 2 * j), (2 * i + 1, 2 * j), (2 * i, 2 * j + 1), (2 * i + 1, 2 * j + 1)] {
                        if ci < pw && cj < ph {
                            let idx = cj * pw + ci;
                            let (a, b) = match levels.last() {
                                None => (texels[idx], texels[idx]),
                                Some(l) => (l.min[idx], l.max[idx]),
                            };
                            lo = cmin(lo, a);
                            hi = cmax(hi, b);
                        }
                    }
                    min.push(lo);
                    max.push(hi);
                }
            }
            levels.push(Level { w, h, min, max });
            pw = w;
            ph = h;
        }
        Ok(Texture { width, height, texels, levels })
    }

    /// Bytes held: the texels and the min/max pyramids.
    pub fn memory_bytes(&self) -> usize {
        let texel = std::mem::size_of::<[f32; 3]>();
        self.texels.len() * texel + self.levels.iter().map(|l| (l.min.len() + l.max.len()) * texel).sum::<usize>()
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Texel at column `i`, row `j` (row 0 at the top), wrapped.
    pub fn texel(&self, i: usize, j: usize) -> [f32; 3] {
        self.texels[(j % self.height) * self.width + (i % self.width)]
    }

    /// Componentwise minimum and maximum over all texels.
    pub fn whole_min_max(&self) -> ([f32; 3], [f32; 3]) {
        match self.levels.last() {
            Some(l) => (l.min[0], l.max[0]),
            None => (self.texels[0], self.texels[0]),
        }
    }

    /// Bilinear, repeating lookup (see the module docs).
    pub fn sample(&self, s: f32, t: f32) -> [f32; 3] {
        let (w, h) = (self.width, self.height);
        let x = coord(s, w);
        let y = coord(t, h);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i0, i1) = (wrap(x0, w), wrap(x0 + 1.0, w));
        let (j0, j1) = (wrap(y0, h), wrap(y0 + 1.0, h));
        let a = self.texels[j0 * w + i0];
        let b = self.texels[j0 * w + i1];
        let c = self.texels[j1 * w + i0];
        let d = self.texels[j1 * w + i1];
        let mut out = [0.0f32; 3];
        for k in 0..3 {
            let (a, b, c, d) = (a[k] as f64, b[k] as f64, c[k] as f64, d[k] as f64);
            let top = (1.0 - fx) * a + fx * b;
            let bot = (1.0 - fx) * c + fx * d;
            let v = (1.0 - fy) * top + fy * bot;
            let lo = a.min(b).min(c).min(d);
            let hi = a.max(b).max(c).max(d);
            // NaN cannot occur (finite texels, finite weights); max/min would drop it anyway.
            out[k] = v.max(lo).min(hi) as f32;
        }
        out
    }

    /// Texel index pieces (inclusive ranges) touched over a coordinate interval on an axis
    /// of `n` texels; `None` means every texel.
    fn pieces(c: Interval, n: usize) -> Option<[(usize, usize); 2]> {
        if c.nan || !c.is_finite() {
            return None;
        }
        let a = coord(c.lo, n).floor();
        let b = coord(c.hi, n).floor() + 1.0;
        let count = b - a + 1.0;
        if !(count < n as f64) {
            return None;
        }
        let count = count as usize;
        let start = wrap(a, n);
        if start + count <= n {
            Some([(start, start + count - 1), (start, start + count - 1)])
        } else {
            Some([(start, n - 1), (0, start + count - 1 - n)])
        }
    }

    /// Min/max over texel columns `x0..=x1`, rows `y0..=y1` (a superset is allowed).
    fn rect(&self, x0: usize, x1: usize, y0: usize, y1: usize) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let nodes = crate::settings::texture_nodes();
        // level 0: the texels, if few enough
        if (x1 - x0 + 1) * (y1 - y0 + 1) <= nodes {
            for j in y0..=y1 {
                for i in x0..=x1 {
                    let t = self.texels[j * self.width + i];
                    lo = cmin(lo, t);
                    hi = cmax(hi, t);
                }
            }
            return (lo, hi);
        }
        for (li, level) in self.levels.iter().enumerate() {
            let sh = li + 1;
            let (a0, a1, b0, b1) = (x0 >> sh, x1 >> sh, y0 >> sh, y1 >> sh);
            let last = li + 1 == self.levels.len();
            if (a1 - a0 + 1) * (b1 - b0 + 1) <= nodes || last {
                for j in b0..=b1.min(level.h - 1) {
                    for i in a0..=a1.min(level.w - 1) {
                        lo = cmin(lo, level.min[j * level.w + i]);
                        hi = cmax(hi, level.max[j * level.w + i]);
                    }
                }
                return (lo, hi);
            }
        }
        self.whole_min_max()
    }

    /// Bound of `sample(s, t)` over the box `s × t` (see the module docs). Never NaN.
    pub fn bound(&self, s: Interval, t: Interval) -> [Interval; 3] {
        let (lo, hi) = match (Self::pieces(s, self.width), Self::pieces(t, self.height)) {
            (Some(px), Some(py)) => {
                let mut lo = [f32::INFINITY; 3];
                let mut hi = [f32::NEG_INFINITY; 3];
                let xs: &[(usize, usize)] = if px[0] == px[1] { &px[..1] } else { &px[..] };
                let ys: &[(usize, usize)] = if py[0] == py[1] { &py[..1] } else { &py[..] };
                for &(x0, x1) in xs {
                    for &(y0, y1) in ys {
                        let (l, h) = self.rect(x0, x1, y0, y1);
                        lo = cmin(lo, l);
                        hi = cmax(hi, h);
                    }
                }
                (lo, hi)
            }
            (px, py) => {
                // one axis covers everything: whole rows or columns
                let full_x = [(0, self.width - 1), (0, self.width - 1)];
                let full_y = [(0, self.height - 1), (0, self.height - 1)];
                let px = px.unwrap_or(full_x);
                let py = py.unwrap_or(full_y);
                let mut lo = [f32::INFINITY; 3];
                let mut hi = [f32::NEG_INFINITY; 3];
                for &(x0, x1) in &px {
                    for &(y0, y1) in &py {
                        let (l, h) = self.rect(x0, x1, y0, y1);
                        lo = cmin(lo, l);
                        hi = cmax(hi, h);
                    }
                }
                (lo, hi)
            }
        };
        let exact = match crate::settings::texture_exact() {
            0 => None,
            texels => self.exact_range(s, t, texels),
        };
        let mk = |k: usize| {
            if !(lo[k] <= hi[k]) {
                return Interval::ENTIRE;
            }
            let mut r = Interval { lo: lo[k], hi: hi[k], nan: false };
            if let Some((elo, ehi)) = exact {
                // The point's f64 blend errs by less than 8 f64 ulps of its texels' magnitude.
                let e = (lo[k] as f64).abs().max((hi[k] as f64).abs()) * (1.0 / (1u64 << 46) as f64);
                r = crate::ival::assume(r, down_f64(elo[k] - e), up_f64(ehi[k] + e));
            }
            r
        };
        [mk(0), mk(1), mk(2)]
    }

    /// The bilinear blend at continuous texel coordinates `(x, y)` in f64, unclamped (the
    /// point lookup's formula).
    fn blend(&self, x: f64, y: f64) -> [f64; 3] {
        let (w, h) = (self.width, self.height);
        let (x0, y0) = (floor_fast(x), floor_fast(y));
        let (fx, fy) = (x - x0, y - y0);
        let (i0, i1) = (wrap(x0, w), wrap(x0 + 1.0, w));
        let (j0, j1) = (wrap(y0, h), wrap(y0 + 1.0, h));
        let t = |i: usize, j: usize, k: usize| self.texels[j * w + i][k] as f64;
        [0, 1, 2].map(|k| {
            let top = (1.0 - fx) * t(i0, j0, k) + fx * t(i1, j0, k);
            let bot = (1.0 - fx) * t(i0, j1, k) + fx * t(i1, j1, k);
            (1.0 - fy) * top + fy * bot
        })
    }

    /// [`Texture::exact_range`]'s texels inside and edge crossings, in one pass over the
    /// footprint's texels; None for a footprint of more than `texels`.
    fn lines(&self, x0: f64, x1: f64, y0: f64, y1: f64, texels: usize) -> Option<([f64; 3], [f64; 3])> {
        let (a, b, c, d) = (floor_fast(x0), floor_fast(x1) + 1.0, floor_fast(y0), floor_fast(y1) + 1.0);
        if !((b - a + 1.0) * (d - c + 1.0) <= texels as f64) {
            return None;
        }
        let (cols, rows) = ((ceil_fast(x0), floor_fast(x1)), (ceil_fast(y0), floor_fast(y1)));
        // accumulators: inner, then the lines beside the edges x0 (a, a + 1), x1 (b - 1, b),
        // y0 (c, c + 1), y1 (d - 1, d)
        const E: ([f64; 3], [f64; 3]) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut acc = [E; 9];
        let add = |acc: &mut ([f64; 3], [f64; 3]), t: [f32; 3]| {
            for k in 0..3 {
                acc.0[k] = acc.0[k].min(t[k] as f64);
                acc.1[k] = acc.1[k].max(t[k] as f64);
            }
        };
        let (nx, ny) = ((b - a) as usize, (d - c) as usize);
        for jn in 0..=ny {
            let y = c + jn as f64;
            let row = wrap(y, self.height) * self.width;
            let in_rows = rows.0 <= y && y <= rows.1;
            for ii in 0..=nx {
                let x = a + ii as f64;
                let in_cols = cols.0 <= x && x <= cols.1;
                if !in_rows && !in_cols {
                    continue;
                }
                let t = self.texels[row + wrap(x, self.width)];
                if in_rows && in_cols {
                    add(&mut acc[0], t);
                }
                if in_rows {
                    for (slot, line) in [(1, a), (2, a + 1.0), (3, b - 1.0), (4, b)] {
                        if x == line {
                            add(&mut acc[slot], t);
                        }
                    }
                }
                if in_cols {
                    for (slot, line) in [(5, c), (6, c + 1.0), (7, d - 1.0), (8, d)] {
                        if y == line {
                            add(&mut acc[slot], t);
                        }
                    }
                }
            }
        }
        let (mut lo, mut hi) = acc[0];
        let fr = |v: f64| v - floor_fast(v);
        for (f, p, q) in [(fr(x0), 1, 2), (fr(x1), 3, 4), (fr(y0), 5, 6), (fr(y1), 7, 8)] {
            let ((al, ah), (bl, bh)) = (acc[p], acc[q]);
            if al[0] <= ah[0] && bl[0] <= bh[0] {
                for k in 0..3 {
                    lo[k] = lo[k].min((1.0 - f) * al[k] + f * bl[k]);
                    hi[k] = hi[k].max((1.0 - f) * ah[k] + f * bh[k]);
                }
            }
        }
        Some((lo, hi))
    }

    /// The exact range (up to f64 rounding) of the bilinear function over the coordinate box
    /// of `s × t`, or None for a box that is not finite or spans a whole axis.
    ///
    /// The blend is bilinear inside each cell between texel centres, so over the box its
    /// extremes lie at corners of the box's pieces in those cells: the box's corners, its
    /// edges' crossings with the grid lines, and the texel centres inside it. A crossing of the
    /// edge `x = x0` with row `j` is `(1 - fx) T[c][j] + fx T[c + 1][j]`, `c = floor(x0)`, which
    /// lies between `(1 - fx) min_j T[c][j] + fx min_j T[c + 1][j]` and the same with maxima,
    /// the extremes taken over the rows the edge crosses (and likewise for the other edges).
    /// Footprints of more than `texels` texels (the `texture_exact` setting) are left to the
    /// footprint bound: there the border texels the exact range drops are few among many, and
    /// reading every texel costs more than it saves.
    /// The point lookup's coordinates `s·w - 0.5` are monotone in `s`, so every lookup in
    /// the box is at coordinates inside it.
    fn exact_range(&self, s: Interval, t: Interval, texels: usize) -> Option<([f64; 3], [f64; 3])> {
        if Self::pieces(s, self.width).is_none() || Self::pieces(t, self.height).is_none() {
            return None;
        }
        let (x0, x1) = (coord(s.lo, self.width), coord(s.hi, self.width));
        let (y0, y1) = (coord(t.lo, self.height), coord(t.hi, self.height));
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut take = |l: [f64; 3], h: [f64; 3]| {
            for k in 0..3 {
                lo[k] = lo[k].min(l[k]);
                hi[k] = hi[k].max(h[k]);
            }
        };
        let (l, h) = self.lines(x0, x1, y0, y1, texels)?;
        take(l, h);
        for (x, y) in [(x0, y0), (x0, y1), (x1, y0), (x1, y1)] {
            let v = self.blend(x, y);
            take(v, v);
        }
        Some((lo, hi))
    }

    /// Load a PNG (8/16-bit gray, gray+alpha, RGB, RGBA or palette; sRGB-decoded to linear,
    /// alpha ignored) or OpenEXR file (R, G, B of the first layer, a missing channel is 0;
    /// an image without R/G/B uses its Y channel, or else its first channel, as grey).
    pub fn load(path: &Path) -> Result<Texture, TextureError> {
        Self::load_within(path, u64::MAX, 0)
    }

    /// [`Texture::load`], refusing (from the image's header, before decoding) an image whose
    /// decoding and texture, plus `extra_per_texel` bytes per texel that the caller will
    /// make from it, would need more than `limit` bytes.
    pub fn load_within(path: &Path, limit: u64, extra_per_texel: u64) -> Result<Texture, TextureError> {
        let limit = Limit { bytes: limit, extra_per_texel };
        let err = |kind| TextureError { path: path.to_path_buf(), kind };
        let bytes = read_bounded(path).map_err(err)?;
        let decoded = if bytes.starts_with(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]) {
            guarded(|| decode_png(&bytes, limit))
        } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
            guarded(|| decode_exr(&bytes, limit))
        } else {
            return Err(err(TextureErrorKind::NotAnImage));
        };
        let (w, h, texels) = decoded.map_err(err)?;
        Self::build(path, w, h, texels)
    }
}

/// Largest texture file read: a device or a pipe named as a texture must not read forever.
pub const MAX_TEXTURE_FILE_BYTES: u64 = 1 << 30;

/// Reads a regular file of at most [`MAX_TEXTURE_FILE_BYTES`]; the read itself is capped too,
/// since a size from metadata can lie (files under /proc report 0).
fn read_bounded(path: &Path) -> Result<Vec<u8>, TextureErrorKind> {
    use std::io::Read;
    let io = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::NotFound { TextureErrorKind::Missing } else { TextureErrorKind::Unreadable(e.to_string()) }
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(TextureErrorKind::NotAFile);
    }
    if meta.len() > MAX_TEXTURE_FILE_BYTES {
        return Err(TextureErrorKind::FileTooBig);
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_TEXTURE_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > MAX_TEXTURE_FILE_BYTES {
        return Err(TextureErrorKind::FileTooBig);
    }
    Ok(bytes)
}

/// Run a decoder, turning a panic inside a third-party decoder into an error.
fn guarded<F>(f: F) -> Result<(usize, usize, Vec<[f32; 3]>), TextureErrorKind>
where
    F: FnOnce() -> Result<(usize, usize, Vec<[f32; 3]>), TextureErrorKind>,
{
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => Err(TextureErrorKind::Corrupt("the decoder failed".into())),
    }
}

/// Bytes per texel of a texture once built: the texel and its share of the min/max pyramids
/// (a third of the texels, twice, rounded up).
const TEXTURE_BYTES_PER_TEXEL: u64 = 12 + 9;

/// Refuses an image whose texture plus `decode_bytes` of decoder buffers exceed `limit`.
fn check_memory(w: u64, h: u64, decode_bytes: u64, limit: Limit) -> Result<(), TextureErrorKind> {
    let need = w.saturating_mul(h).saturating_mul(TEXTURE_BYTES_PER_TEXEL + limit.extra_per_texel).saturating_add(decode_bytes);
    if need > limit.bytes { Err(TextureErrorKind::OverBudget { width: w, height: h, need, limit: limit.bytes }) } else { Ok(()) }
}

/// The memory an image may take ([`Texture::load_within`]).
#[derive(Clone, Copy)]
struct Limit {
    bytes: u64,
    extra_per_texel: u64,
}

fn check_size(w: u64, h: u64) -> Result<(), TextureErrorKind> {
    if w == 0 || h == 0 {
        Err(TextureErrorKind::ZeroSize)
    } else if w.saturating_mul(h) > MAX_TEXELS {
        Err(TextureErrorKind::TooBig { width: w, height: h })
    } else {
        Ok(())
    }
}

/// The sRGB transfer function, decoded to linear.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

fn decode_png(bytes: &[u8], limit: Limit) -> Result<(usize, usize, Vec<[f32; 3]>), TextureErrorKind> {
    let corrupt = |e: png::DecodingError| TextureErrorKind::Corrupt(e.to_string());
    let mut dec = png::Decoder::new(Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND);
    dec.set_limits(png::Limits { bytes: usize::MAX });
    let mut reader = dec.read_info().map_err(corrupt)?;
    let (w, h) = (reader.info().width as u64, reader.info().height as u64);
    check_size(w, h)?;
    check_memory(w, h, reader.output_buffer_size() as u64, limit)?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(corrupt)?;
    let (w, h) = (frame.width as usize, frame.height as usize);
    check_size(w as u64, h as u64)?;
    let channels = match frame.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err(TextureErrorKind::Corrupt("palette not expanded".into())),
    };
    let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
    let bps = if sixteen { 2 } else { 1 };
    let line = frame.line_size;
    if line < w * channels * bps || buf.len() < line * h {
        return Err(TextureErrorKind::Corrupt("short image data".into()));
    }
    let lut8: Vec<f32> = (0..256).map(|v| srgb_to_linear(v as f64 / 255.0) as f32).collect();
    let sample = |row: &[u8], idx: usize| -> f32 {
        if sixteen {
            let v = u16::from_be_bytes([row[2 * idx], row[2 * idx + 1]]);
            srgb_to_linear(v as f64 / 65535.0) as f32
        } else {
            lut8[row[idx] as usize]
        }
    };
    let mut texels = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &buf[y * line..(y + 1) * line];
        for x in 0..w {
            let base = x * channels;
            let t = if channels <= 2 {
                let g = sample(row, base);
                [g, g, g]
            } else {
                [sample(row, base), sample(row, base + 1), sample(row, base + 2)]
            };
            texels.push(t);
        }
    }
    Ok((w, h, texels))
}

fn decode_exr(bytes: &[u8], limit: Limit) -> Result<(usize, usize, Vec<[f32; 3]>), TextureErrorKind> {
    use exr::prelude::*;
    let corrupt = |e: exr::error::Error| TextureErrorKind::Corrupt(e.to_string());
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(corrupt)?;
    let first = meta.headers.first().ok_or_else(|| TextureErrorKind::Corrupt("no layers".into()))?;
    let (w, h) = (first.layer_size.0 as u64, first.layer_size.1 as u64);
    check_size(w, h)?;
    // Every channel decoded (f16 samples are read as f32 by `values_as_f32`), then R, G, B
    // copied out one at a time.
    let samples = 4 * first.channels.list.len() as u64 + 3 * 4;
    check_memory(w, h, w.saturating_mul(h).saturating_mul(samples), limit)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(corrupt)?;
    let layer = image.layer_data;
    let (w, h) = (layer.size.0, layer.size.1);
    check_size(w as u64, h as u64)?;
    let n = w * h;
    let list = &layer.channel_data.list;
    let find = |name: &str| {
        list.iter().position(|c| {
            let s = c.name.to_string();
            s == name || s.ends_with(&format!(".{name}"))
        })
    };
    let get = |idx: Option<usize>| -> std::result::Result<Option<Vec<f32>>, TextureErrorKind> {
        match idx {
            None => Ok(None),
            Some(i) => {
                let v: Vec<f32> = list[i].sample_data.values_as_f32().collect();
                if v.len() != n {
                    Err(TextureErrorKind::Corrupt(format!("channel {} has {} samples, expected {n}", list[i].name, v.len())))
                } else {
                    Ok(Some(v))
                }
            }
        }
    };
    let (r, g, b) = (find("R"), find("G"), find("B"));
    let texels: Vec<[f32; 3]> = if r.is_some() || g.is_some() || b.is_some() {
        let (r, g, b) = (get(r)?, get(g)?, get(b)?);
        let at = |c: &Option<Vec<f32>>, i: usize| c.as_ref().map_or(0.0, |v| v[i]);
        (0..n).map(|i| [at(&r, i), at(&g, i), at(&b, i)]).collect()
    } else {
        let y = find("Y").or(if list.is_empty() { None } else { Some(0) });
        let y = get(y)?.ok_or_else(|| TextureErrorKind::Corrupt("no channels".into()))?;
        y.into_iter().map(|v| [v, v, v]).collect()
    };
    Ok((w, h, texels))
}
