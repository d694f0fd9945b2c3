//! Hand-written material bounds (the baseline the automatic s2 bounds are compared with):
//! the lightcuts papers' diffuse, Phong and Ward bounds, built on the cosine-over-a-box
//! primitive. Each bounds s1 (the BRDF times the receiver cosine) over a box of directions.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use shadecut_runtime::Box3;

use super::bounds::{Cone, INFLATE};
use crate::render::material::{AnalyticModel, ShadingPoint};

/// The directions a bound covers: the box of (unnormalized) vectors towards the lights and
/// its tight normalized box.
pub struct Directions {
    pub lo: DVec3,
    pub hi: DVec3,
    pub unit: Box3,
}

fn unit_lo_hi(b: &Box3) -> (DVec3, DVec3) {
    (DVec3::new(b[0].lo as f64, b[1].lo as f64, b[2].lo as f64), DVec3::new(b[0].hi as f64, b[1].hi as f64, b[2].hi as f64))
}

/// The receivers a bound covers: one shading point, or a cluster of gather points held as
/// cones of their shading normals, view vectors and mirror directions. Cones of the actual
/// points suffice: a bound has to hold for the points, not for every box member.
#[derive(Clone, Copy, Debug)]
pub struct Receivers {
    pub normal: Cone,
    pub view: Cone,
    /// reflect(I, N) of every point (the whole sphere when one is degenerate).
    pub mirror: Cone,
    /// The box of view vectors I.
    pub view_lo: DVec3,
    pub view_hi: DVec3,
    /// The smallest of Ward's cos_o = max(-N.I, 1e-4).
    pub cos_o_min: f64,
}

impl Receivers {
    pub fn at(sp: &ShadingPoint) -> Receivers {
        let n = Vec3::from_array(sp.inputs.n);
        let i = Vec3::from_array(sp.inputs.i);
        let (nd, id) = (n.as_dvec3(), i.as_dvec3());
        let r = (id - 2.0 * nd.dot(id) * nd).normalize_or_zero();
        let mirror = if r == DVec3::ZERO { Cone::SPHERE } else { Cone::of(r.as_vec3()) };
        Receivers { normal: Cone::of(n), view: Cone::of(i), mirror, view_lo: id, view_hi: id, cos_o_min: (-nd.dot(id)).max(1e-4) }
    }

    pub fn union(&self, o: &Receivers) -> Receivers {
        Receivers {
            normal: self.normal.union(&o.normal),
            view: self.view.union(&o.view),
            mirror: self.mirror.union(&o.mirror),
            view_lo: self.view_lo.min(o.view_lo),
            view_hi: self.view_hi.max(o.view_hi),
            cos_o_min: self.cos_o_min.min(o.cos_o_min),
        }
    }
}

/// Absolute slack on cosines of unit vectors: the shaders compute their dot products in f32
/// (a few 1e-7 off), and a bound must hold for those values, not the exact ones.
const DOT_SLACK: f64 = 2e-6;

/// Two f32 subnormal steps: the absolute error of an underflowed pow or exp in a shader.
const SUBNORMAL_SLACK: f64 = 2.0 * 1.401298464324817e-45;

/// Upper bound of s1 per channel over the receivers and the directions, for the model's
/// shader.
pub fn bound(model: &AnalyticModel, rx: &Receivers, dirs: &Directions) -> Vec3 {
    let cos_i = rx.normal.cos_ub_over_box(dirs.lo, dirs.hi);
    if cos_i <= -DOT_SLACK {
        return Vec3::ZERO;
    }
    let cos_i = (cos_i + DOT_SLACK).clamp(0.0, 1.0);
    // Rounded up to f32: near the subnormals a rounded-to-nearest bound can fall below.
    let inflate = |x: f64| {
        let y = x * (1.0 + 4.0 * INFLATE);
        let f = y as f32;
        if (f as f64) < y { f.next_up() } else { f }
    };
    match *model {
        AnalyticModel::Diffuse { kd } => (kd.as_dvec3() / PI * cos_i).to_array().map(inflate).into(),
        AnalyticModel::Phong { kd, ks, exponent } => {
            // The lobe max(R.L, 0)^e with R = reflect(I, N), times the receiver cosine.
            // The slack matters here: pow(R.L, 2000) turns the shader's f32 error in R.L
            // (~1e-7) into 1e-4 relative, more than the final inflation covers.
            let cos_r = (rx.mirror.cos_ub_over_box(dirs.lo, dirs.hi) + DOT_SLACK).clamp(0.0, 1.0);
            // pow of a bound at most 1 with exponent <= 0 would be >= 1: treat as 1.
            // pow(R.L, e) may underflow in the shader: its f32 result is then a subnormal a
            // rounding step off, which (e + 2) / (2 pi) multiplies.
            let lobe = if exponent > 0.0 { cos_r.powf(exponent as f64) + SUBNORMAL_SLACK } else { 1.0 };
            let e = exponent as f64;
            let m = kd.as_dvec3() / PI * cos_i + ks.as_dvec3() * ((e + 2.0).max(0.0) / (2.0 * PI) * lobe * cos_i);
            m.to_array().map(inflate).into()
        }
        AnalyticModel::Ward { kd, ks, alpha_x, alpha_y } => {
            // Shader: Kd/pi cos_i + Ks exp(-(hx^2/ax^2 + hy^2/ay^2)/hn^2) sqrt(cos_i/cos_o)
            // / (4 pi ax ay), h = L - I unnormalized, hn = max(h.N, 1e-4), cos_o =
            // max(-N.I, 1e-4). With a = max(ax, ay) the exponent is at least
            // |h|^2 (1 - c^2) / (a^2 max(|h| c, 1e-4)^2), c = cos(h, N), which is at least
            // min(tan^2, |h|^2 (1 - c^2) / 1e-8) / a^2 for c at its upper bound; it falls
            // with c and grows with |h|^2, so bounds of each over the cluster suffice.
            let (ulo, uhi) = unit_lo_hi(&dirs.unit);
            let c = (rx.normal.cos_ub_over_box(ulo - rx.view_hi, uhi - rx.view_lo) + DOT_SLACK).clamp(0.0, 1.0);
            let l_dot_i = (rx.view.cos_ub_over_box(dirs.lo, dirs.hi) + DOT_SLACK).min(1.0);
            let h2_min = (2.0 - 2.0 * l_dot_i).max(0.0);
            let a = (alpha_x.max(alpha_y) as f64).max(1e-12);
            let one_minus_c2 = (1.0 - c * c).max(0.0);
            let tan2 = if c > 0.0 { one_minus_c2 / (c * c) } else { f64::INFINITY };
            // Shrunk for the shader's f32 rounding of hx, hy and hn (a few 1e-7 relative),
            // which exp turns into a relative error of the exponent's size.
            let expo = tan2.min(h2_min * one_minus_c2 / 1e-8) / (a * a) * (1.0 - 3e-5);
            // The shader clamps cos_o at 1e-4 itself; its f32 dot may be DOT_SLACK lower.
            let cos_o = (rx.cos_o_min - DOT_SLACK).max(1e-4);
            let spec = ((-expo).exp() + SUBNORMAL_SLACK) * (cos_i / cos_o).sqrt() / (4.0 * PI * (alpha_x as f64) * (alpha_y as f64));
            let m = kd.as_dvec3() / PI * cos_i + ks.as_dvec3() * spec;
            m.to_array().map(inflate).into()
        }
    }
}
