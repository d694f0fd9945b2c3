//! Run-time settings of the bounds that trade evaluation time for tightness, read by the
//! interval functions themselves (so the interpreter and compiled code, which call the same
//! functions, always agree). Process-wide; change them only while no bound is being
//! evaluated (a benchmark between runs, a test on its own), since a bound computed half
//! under one setting and half under another is still sound but not reproducible.
//!
//! Every setting is sound: it only decides how much work a bound does.

use std::sync::atomic::{AtomicU32, Ordering};

/// The tightening options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tightening {
    /// Noise over a box: bound it piece by piece (the box cut at the lattice cells it covers,
    /// then halved) with up to this many pieces, each by interval arithmetic on the cell's
    /// gradient formula and by the Lipschitz bound; 0: the Lipschitz bound of the whole box.
    pub noise_pieces: u32,
    /// Textures over an (s, t) box whose footprint has at most this many texels: the bilinear
    /// function's exact extremes (box corners, edge crossings and the texels inside) rather
    /// than the min/max of every texel any lookup in the box blends (0: never).
    pub texture_exact: u32,
    /// Min/max mip-map queries read the finest level at which a rectangle covers at most this
    /// many nodes (16: a level about twice as coarse as the footprint per axis).
    pub texture_nodes: u32,
}

impl Tightening {
    /// Every option off: the bounds of the first release.
    pub const OFF: Tightening = Tightening { noise_pieces: 0, texture_exact: 0, texture_nodes: 16 };
    /// The default (see docs/PERFORMANCE.md, "What tightness costs").
    pub const DEFAULT: Tightening = Tightening { noise_pieces: 1, texture_exact: 16, texture_nodes: 256 };
}

static NOISE_PIECES: AtomicU32 = AtomicU32::new(Tightening::DEFAULT.noise_pieces);
static TEXTURE_EXACT: AtomicU32 = AtomicU32::new(Tightening::DEFAULT.texture_exact);
static TEXTURE_NODES: AtomicU32 = AtomicU32::new(Tightening::DEFAULT.texture_nodes);

/// The current settings.
pub fn get() -> Tightening {
    Tightening {
        noise_pieces: NOISE_PIECES.load(Ordering::Relaxed),
        texture_exact: TEXTURE_EXACT.load(Ordering::Relaxed),
        texture_nodes: TEXTURE_NODES.load(Ordering::Relaxed),
    }
}

/// Replaces the settings (`texture_nodes` is raised to at least 1 and capped at 4096,
/// `noise_pieces` and `texture_exact` capped at 4096).
pub fn set(t: Tightening) {
    NOISE_PIECES.store(t.noise_pieces.min(4096), Ordering::Relaxed);
    TEXTURE_EXACT.store(t.texture_exact.min(4096), Ordering::Relaxed);
    TEXTURE_NODES.store(t.texture_nodes.clamp(1, 4096), Ordering::Relaxed);
}

pub(crate) fn noise_pieces() -> u32 {
    NOISE_PIECES.load(Ordering::Relaxed)
}

pub(crate) fn texture_exact() -> usize {
    TEXTURE_EXACT.load(Ordering::Relaxed) as usize
}

pub(crate) fn texture_nodes() -> usize {
    TEXTURE_NODES.load(Ordering::Relaxed) as usize
}
