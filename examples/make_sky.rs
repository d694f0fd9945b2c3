//! Generates `scenes/env/sky.exr`: a smooth procedural daylight sky as a lat-long
//! environment map, for `[[light]] type = "environment"` (scenes/sky.toml).
//!
//! ```text
//! cargo run --release --example make_sky                 # writes scenes/env/sky.exr
//! cargo run --release --example make_sky -- OUT.exr
//! ```
//!
//! Deterministic (no randomness, no clock): the same file on every run.
//!
//! Layout: 512x256, channels R, G, B as f16 (linear radiance), ZIP compression
//! (`Encoding::SMALL_LOSSLESS`). Lat-long as the renderer reads it (src/render/light/env.rs):
//! texel (i, j) holds the direction of its centre, u = (i + 0.5) / 512, v = (j + 0.5) / 256,
//! phi = 2 pi (u - 0.5), theta = pi v, d = (sin theta sin phi, cos theta, -sin theta cos phi);
//! row 0 is the zenith (+y), the middle column looks down -z, u = 0.75 looks down +x.
//!
//! The model (analytic, not a physical sky; radiance in the renderer's units):
//! - above the horizon (h = d.y >= 0): a gradient from the zenith colour to the horizon
//!   colour, `mix(ZENITH, HORIZON, (1 - h)^3)`, times a soft circumsolar brightening
//!   `1 + 0.6 exp(-3 gamma)` (gamma the angle to `SUN`, in radians); no sun disk: the sun is
//!   a separate `type = "sun"` light in the scene, whose `direction` should be `SUN` below;
//! - below the horizon: a dim brown ground, reached from the horizon colour over the first
//!   3 degrees below it (smoothstep), so the map has no hard edge.

use std::f32::consts::PI;

use exr::prelude::*;

const WIDTH: usize = 512;
const HEIGHT: usize = 256;

/// Direction towards the sun (normalised below); scenes/sky.toml uses the same.
const SUN: [f32; 3] = [-0.5, 0.7, 0.5];
const ZENITH: [f32; 3] = [0.10, 0.20, 0.45];
const HORIZON: [f32; 3] = [0.55, 0.62, 0.72];
const GROUND: [f32; 3] = [0.09, 0.07, 0.05];

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn sky(d: [f32; 3]) -> [f32; 3] {
    let len = (SUN[0] * SUN[0] + SUN[1] * SUN[1] + SUN[2] * SUN[2]).sqrt();
    let sun = [SUN[0] / len, SUN[1] / len, SUN[2] / len];
    let h = d[1];
    if h >= 0.0 {
        let base = mix(ZENITH, HORIZON, (1.0 - h).powi(3));
        let cos_gamma = (d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2]).clamp(-1.0, 1.0);
        let glow = 1.0 + 0.6 * (-3.0 * cos_gamma.acos()).exp();
        base.map(|c| c * glow)
    } else {
        let below = (3.0f32).to_radians().sin();
        mix(HORIZON, GROUND, smoothstep(0.0, below, -h))
    }
}

fn main() -> std::result::Result<(), String> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "scenes/env/sky.exr".to_string());
    let mut rgb = [Vec::with_capacity(WIDTH * HEIGHT), Vec::with_capacity(WIDTH * HEIGHT), Vec::with_capacity(WIDTH * HEIGHT)];
    for j in 0..HEIGHT {
        for i in 0..WIDTH {
            let (u, v) = ((i as f32 + 0.5) / WIDTH as f32, (j as f32 + 0.5) / HEIGHT as f32);
            let (phi, theta) = ((u - 0.5) * 2.0 * PI, v * PI);
            let (st, ct) = theta.sin_cos();
            let c = sky([st * phi.sin(), ct, -st * phi.cos()]);
            for k in 0..3 {
                rgb[k].push(f16::from_f32(c[k]));
            }
        }
    }
    let [r, g, b] = rgb;
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new("R", FlatSamples::F16(r)), AnyChannel::new("G", FlatSamples::F16(g)), AnyChannel::new("B", FlatSamples::F16(b))]));
    let layer = Layer::new((WIDTH, HEIGHT), LayerAttributes::default(), Encoding::SMALL_LOSSLESS, channels);
    let path = std::path::Path::new(&out);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    Image::from_layer(layer).write().to_file(path).map_err(|e| format!("{out}: {e}"))?;
    let size = std::fs::metadata(path).map_err(|e| e.to_string())?.len();
    println!("wrote {out} ({WIDTH}x{HEIGHT}, RGB f16, {size} bytes)");
    Ok(())
}
