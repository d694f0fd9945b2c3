//! The shader ABI, at the bottom of the pipeline: what every stage agrees a shader reads and
//! which variant of it runs. The predefined inputs ([`Input`]), their values at one shading
//! point ([`PointInputs`], read in place by compiled s1) or as boxes ([`BoxInputs`]), and the
//! three variants of the design ([`Variant`]). Nothing here knows about syntax, SSA or code.

use shadecut_runtime::{Box3, Interval};

/// The shader's predefined, read-only inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Input {
    P,
    N,
    Ng,
    I,
    L,
    DPdu,
    S,
    T,
}

impl Input {
    pub const ALL: [Input; 8] = [Input::P, Input::N, Input::Ng, Input::I, Input::L, Input::DPdu, Input::S, Input::T];

    pub fn name(self) -> &'static str {
        match self {
            Input::P => "P",
            Input::N => "N",
            Input::Ng => "Ng",
            Input::I => "I",
            Input::L => "L",
            Input::DPdu => "dPdu",
            Input::S => "S",
            Input::T => "T",
        }
    }

    pub fn from_name(name: &str) -> Option<Input> {
        Input::ALL.into_iter().find(|i| i.name() == name)
    }

    /// Whether the input is a vector (else a float).
    pub fn is_vector(self) -> bool {
        !matches!(self, Input::S | Input::T)
    }
}

/// The variants of the design: the point shader and the two bounding shaders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    /// s1(x, L): every input a point.
    S1,
    /// s2(x, Lbox): only the light direction is a box.
    S2,
    /// s3(Xbox, Lbox): every predefined input is a box.
    S3,
}

impl Variant {
    pub const ALL: [Variant; 3] = [Variant::S1, Variant::S2, Variant::S3];
    pub const BOUNDING: [Variant; 2] = [Variant::S2, Variant::S3];

    pub fn name(self) -> &'static str {
        match self {
            Variant::S1 => "s1",
            Variant::S2 => "s2",
            Variant::S3 => "s3",
        }
    }

    /// Whether `input` is a box in this variant.
    pub fn lifts(self, input: Input) -> bool {
        match self {
            Variant::S1 => false,
            Variant::S2 => input == Input::L,
            Variant::S3 => true,
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The predefined inputs at one shading point (compiled s1 reads it in place, at offsets
/// taken with `offset_of!`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointInputs {
    pub p: [f32; 3],
    pub n: [f32; 3],
    pub ng: [f32; 3],
    pub i: [f32; 3],
    pub l: [f32; 3],
    pub dpdu: [f32; 3],
    pub s: f32,
    pub t: f32,
}

impl Default for PointInputs {
    /// The defaults of `shadecut eval`: P at the origin, N = Ng = +z, I = -z, L = +z, dPdu = +x.
    fn default() -> Self {
        PointInputs { p: [0.0; 3], n: [0.0, 0.0, 1.0], ng: [0.0, 0.0, 1.0], i: [0.0, 0.0, -1.0], l: [0.0, 0.0, 1.0], dpdu: [1.0, 0.0, 0.0], s: 0.0, t: 0.0 }
    }
}

/// The predefined inputs as boxes (a point input is a degenerate box).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxInputs {
    pub p: Box3,
    pub n: Box3,
    pub ng: Box3,
    pub i: Box3,
    pub l: Box3,
    pub dpdu: Box3,
    pub s: Interval,
    pub t: Interval,
}

impl BoxInputs {
    pub fn from_point(x: &PointInputs) -> Self {
        let b = |v: [f32; 3]| v.map(Interval::point);
        BoxInputs { p: b(x.p), n: b(x.n), ng: b(x.ng), i: b(x.i), l: b(x.l), dpdu: b(x.dpdu), s: Interval::point(x.s), t: Interval::point(x.t) }
    }

    /// The lower corner of every box: a point inside the boxes.
    pub fn lower_corner(&self) -> PointInputs {
        let lo = |b: Box3| b.map(|i| i.lo);
        PointInputs { p: lo(self.p), n: lo(self.n), ng: lo(self.ng), i: lo(self.i), l: lo(self.l), dpdu: lo(self.dpdu), s: self.s.lo, t: self.t.lo }
    }
}
