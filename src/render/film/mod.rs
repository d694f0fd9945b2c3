//! The film: the pixel window being rendered (the whole image or a crop of it), the beauty
//! pass and the AOVs, and how they are written ([`exr`], [`png`]) and put back together
//! ([`merge`]).

pub mod exr;
pub mod merge;
pub mod metrics;
pub mod png;

use std::path::{Path, PathBuf};

use glam::Vec3;

/// Why an image could not be written, read or merged. The text is what the command line
/// prints.
#[derive(Debug, thiserror::Error)]
pub enum FilmError {
    /// The file system or the encoder failed: `PATH: cannot write the EXR: why`.
    #[error("{}: {doing}: {why}", .path.display())]
    Io { path: PathBuf, doing: &'static str, why: String },
    /// A file read fine but does not fit: `PATH: message`.
    #[error("{}: {message}", .path.display())]
    Invalid { path: PathBuf, message: String },
    /// Crops that do not make one image: `merge: message`.
    #[error("merge: {0}")]
    Merge(String),
    #[error("the {0} AOV was not rendered")]
    MissingAov(&'static str),
}

impl FilmError {
    pub(crate) fn io(path: &Path, doing: &'static str, why: impl std::fmt::Display) -> FilmError {
        FilmError::Io { path: path.to_path_buf(), doing, why: why.to_string() }
    }

    pub(crate) fn invalid(path: &Path, message: impl Into<String>) -> FilmError {
        FilmError::Invalid { path: path.to_path_buf(), message: message.into() }
    }
}

/// An extra output channel group.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aov {
    /// pi times s1 along the shading normal at the first hit (Kd for a diffuse material).
    Albedo,
    /// Shading normal at the first hit (world space, facing the viewer).
    Normal,
    /// First-hit position.
    Position,
    /// Distance along the eye ray to the first hit (infinite on a miss).
    Depth,
    /// Number of samples in the pixel whose shader result was not finite.
    Nan,
    /// Lightcuts: mean cut size (lights or clusters evaluated) of the pixel's gather points.
    CutSize,
}

impl Aov {
    pub const ALL: [Aov; 6] = [Aov::Albedo, Aov::Normal, Aov::Position, Aov::Depth, Aov::Nan, Aov::CutSize];

    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Position => "position",
            Aov::Depth => "depth",
            Aov::Nan => "nan",
            Aov::CutSize => "cutsize",
        }
    }

    pub fn parse(s: &str) -> Option<Aov> {
        Aov::ALL.into_iter().find(|a| a.name() == s)
    }

    /// EXR channel names (`layer.C` convention; depth is the conventional `Z`).
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Albedo => &["albedo.R", "albedo.G", "albedo.B"],
            Aov::Normal => &["normal.X", "normal.Y", "normal.Z"],
            Aov::Position => &["position.X", "position.Y", "position.Z"],
            Aov::Depth => &["Z"],
            Aov::Nan => &["nan"],
            Aov::CutSize => &["cutsize"],
        }
    }
}

/// A pixel window `[x0, x1) x [y0, y1)` of an image `width x height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    pub fn full(width: u32, height: u32) -> Window {
        Window { x0: 0, y0: 0, x1: width, y1: height }
    }

    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    pub fn pixels(&self) -> usize {
        self.width() as usize * self.height() as usize
    }
}

/// What one eye sample saw at its first hit, for the AOVs.
#[derive(Clone, Copy, Debug, Default)]
pub struct FirstHit {
    pub albedo: Vec3,
    pub normal: Vec3,
    pub position: Vec3,
    pub depth: f32,
    /// Lightcuts cut size at this gather point.
    pub cut_size: f32,
    /// Set by the render loop: whether to evaluate the albedo (a shader call).
    pub want_albedo: bool,
}

/// Rendered data of a window: the beauty pass and the requested AOVs, row-major in the
/// window.
#[derive(Clone, Debug)]
pub struct Film {
    /// The full image size (the EXR display window).
    pub width: u32,
    pub height: u32,
    /// The rendered part (the EXR data window).
    pub window: Window,
    pub rgb: Vec<Vec3>,
    /// Channel groups with one `Vec<f32>` per channel.
    pub aovs: Vec<(Aov, Vec<Vec<f32>>)>,
}

impl Film {
    pub fn new(width: u32, height: u32, window: Window, aovs: &[Aov]) -> Film {
        let n = window.pixels();
        let aovs = aovs.iter().map(|&a| (a, vec![vec![0.0f32; n]; a.channels().len()])).collect();
        Film { width, height, window, rgb: vec![Vec3::ZERO; n], aovs }
    }

    /// Stores the values of the window pixel at index `i`.
    pub fn set(&mut self, i: usize, rgb: Vec3, first: &FirstHit, nan: u32) {
        self.rgb[i] = rgb;
        for (aov, chans) in &mut self.aovs {
            let vals: [f32; 3] = match aov {
                Aov::Albedo => first.albedo.to_array(),
                Aov::Normal => first.normal.to_array(),
                Aov::Position => first.position.to_array(),
                Aov::Depth => [first.depth, 0.0, 0.0],
                Aov::Nan => [nan as f32, 0.0, 0.0],
                Aov::CutSize => [first.cut_size, 0.0, 0.0],
            };
            for (c, ch) in chans.iter_mut().enumerate() {
                ch[i] = vals[c];
            }
        }
    }

    /// Mean of the beauty pass per channel.
    pub fn mean(&self) -> Vec3 {
        let sum: glam::DVec3 = self.rgb.iter().map(|c| c.as_dvec3()).sum();
        (sum / self.rgb.len().max(1) as f64).as_vec3()
    }
}
