//! Progressive photon mapping (stochastic progressive photon mapping, Hachisuka & Jensen
//! 2009), used when `photon.passes > 1`, so the error can be driven towards zero.
//!
//! Each pass shoots `photon.photons` fresh photons (their stream index carries the pass)
//! into a map of every non-sharp hit but the first ([`MapKind::Indirect`]: direct light is
//! sampled), then every pixel traces `render.spp` new eye rays to their visible points and
//! updates its own statistics: radius `R`, photon count `N` and flux `τ`. With `M` photons
//! within `R` this pass (mean over the pixel's visible points) and their `Φ = Σ f_r ΔΦ`:
//! `N' = N + α M`, `R' = R sqrt(N' / (N + M))`, `τ' = (τ + Φ) (R' / R)²`, `α = 2/3`. The first
//! radius is the distance of the `photon.k`-th nearest photon at the pixel's first visible
//! point. The pixel is the mean of the emission its eye paths saw and the direct light at
//! their visible points, plus `τ / (passes π R²)` (each pass's powers already divide by
//! its photon count). Radii shrink and the photons per pixel grow, so bias and noise both
//! go to zero. There is no final gathering and no separate caustic map in this mode: the
//! progressive map holds the caustic photons too.
//!
//! Determinism: a pixel's statistics depend on its own eye rays and the passes' maps only;
//! pixels run in parallel in fixed chunks, so any thread count or crop gives the same bits.

use std::time::Instant;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::eye::{EyeSettings, direct, visible_point};
use super::map::PhotonMap;
use super::trace::{MapKind, Roles, TraceCounts, TraceSettings};
use super::{PhotonSettings, build_map, record_tracing};
use crate::render::film::{Aov, Film, FirstHit, Window};
use crate::render::integrator::{accumulate_first, average_first, eye_ray, finite_or_count};
use crate::render::scene::Scene;
use crate::render::stats::{RenderCounters, Stats, add};

/// The fraction of new photons kept each pass.
pub const ALPHA: f32 = 2.0 / 3.0;

/// One pixel's progressive statistics.
#[derive(Clone, Debug, Default)]
pub struct PixelState {
    /// 0 until the first visible point sets it.
    pub radius: f32,
    pub n: f32,
    pub tau: Vec3,
    /// Emission seen and direct light, summed over every eye ray.
    pub direct: DVec3,
    pub first_sum: FirstHit,
    pub first_hits: u32,
    pub nan: u32,
}

impl PixelState {
    /// The SPPM update with this pass's mean photon count `m` and flux `phi`.
    pub fn update(&mut self, m: f32, phi: Vec3) {
        if !(m > 0.0) || !(self.radius > 0.0) {
            return;
        }
        let n_new = self.n + ALPHA * m;
        let r_new = self.radius * (n_new / (self.n + m)).sqrt();
        let shrink = (r_new / self.radius) * (r_new / self.radius);
        self.tau = (self.tau + phi) * shrink;
        self.n = n_new;
        self.radius = r_new;
    }

    /// The pixel's radiance after `passes` passes of `spp` eye rays.
    pub fn value(&self, passes: u32, spp: u32) -> Vec3 {
        let direct = (self.direct / (passes as f64 * spp as f64)).as_vec3();
        let indirect = if self.radius > 0.0 { self.tau / (passes as f32 * std::f32::consts::PI * self.radius * self.radius) } else { Vec3::ZERO };
        direct + indirect
    }
}

/// Pixels per parallel work item.
const CHUNK: usize = 64;

/// One pass over the window's pixels with this pass's map.
fn pass(scene: &Scene, settings: &PhotonSettings, eye: &EyeSettings, map: &PhotonMap, pass: u32, window: Window, want_albedo: bool, states: &mut [PixelState]) -> RenderCounters {
    let spp = scene.render.spp;
    let counters: Vec<RenderCounters> = states
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(chunk, states)| {
            let mut c = RenderCounters::default();
            for (j, st) in states.iter_mut().enumerate() {
                let i = chunk * CHUNK + j;
                let (x, y) = (window.x0 + (i % window.width() as usize) as u32, window.y0 + (i / window.width() as usize) as u32);
                let (mut m, mut phi) = (0.0f32, Vec3::ZERO);
                let nan_before = c.nan_samples;
                for s in 0..spp {
                    let (o, d, mut rng) = eye_ray(scene, x, y, pass * spp + s);
                    c.camera_rays += 1;
                    let mut first = FirstHit { depth: f32::INFINITY, want_albedo: want_albedo && pass == 0, ..FirstHit::default() };
                    let (mut l, vp) = visible_point(scene, eye, o, d, &mut rng, &mut c, &mut first);
                    if let Some(vp) = vp {
                        l += vp.beta * direct(scene, vp.mat, &vp.sp, &mut rng, &mut c);
                        if st.radius == 0.0 && settings.max_depth > 1 {
                            st.radius = map.kth_distance(vp.sp.p, settings.k, settings.max_radius);
                        }
                        if st.radius > 0.0 {
                            let g = map.within(vp.mat, &vp.sp, st.radius, &mut c);
                            let flux = vp.beta * g.sum;
                            // A flux that is not finite is dropped from the pass, and
                            // counted as a not finite sample of the pixel.
                            if flux.is_finite() {
                                m += g.count as f32;
                                phi += flux;
                            } else {
                                c.nan_samples += 1;
                            }
                        }
                    }
                    st.direct += finite_or_count(l, &mut c).as_dvec3();
                    if pass == 0 {
                        accumulate_first(&mut st.first_sum, &mut st.first_hits, &first);
                    }
                }
                st.update(m / spp as f32, phi / spp as f32);
                st.nan += (c.nan_samples - nan_before) as u32;
            }
            c
        })
        .collect();
    let mut total = RenderCounters::default();
    for c in &counters {
        total.add(c);
    }
    total
}

/// Renders `window` progressively (module docs), recording each pass's phases.
pub fn render(scene: &Scene, settings: &PhotonSettings, roles: Roles, window: Window, aovs: &[Aov], progress: &(dyn Fn(usize, usize) + Sync), stats: &mut Stats) -> (Film, RenderCounters) {
    let eye = EyeSettings { sharp: roles.sharp, cosine: roles.cosine, build: settings.build, build_sharp: settings.build_sharp, max_depth: settings.max_depth, k: settings.k, max_radius: settings.max_radius, tables: roles.tables };
    let mut states = vec![PixelState::default(); window.pixels()];
    let mut counters = RenderCounters::default();
    let mut all = TraceCounts::default();
    let want_albedo = aovs.contains(&Aov::Albedo);
    // One progress over every pass: a photon path counts as much as an eye ray.
    let photons = if settings.max_depth > 1 { settings.photons as u64 } else { 0 };
    let per_pass = photons + window.pixels() as u64 * scene.render.spp as u64;
    let total = (per_pass * settings.passes as u64) as usize;
    for p in 0..settings.passes {
        let before = p as u64 * per_pass;
        let map = if settings.max_depth > 1 {
            let trace = TraceSettings { kind: MapKind::Indirect, photons: settings.photons, max_depth: settings.max_depth, build: settings.build, build_sharp: settings.build_sharp, pass: p, target: None };
            build_map(scene, roles, &trace, "progressive", &mut all, stats, &|d| progress((before + d) as usize, total))
        } else {
            PhotonMap::build(Vec::new())
        };
        let t = Instant::now();
        counters.add(&pass(scene, settings, &eye, &map, p, window, want_albedo, &mut states));
        stats.phase("render photon", t.elapsed());
        progress((before + per_pass) as usize, total);
    }
    add(&mut stats.counts.photon_passes, settings.passes as u64);
    add(&mut stats.counts.caustic_map, 0);
    stats.note("caustic map", "not built: progressive mode (each pass's map holds the caustic photons)".to_string());
    record_tracing(&mut all, stats);
    let spp = scene.render.spp;
    let mut film = Film::new(scene.render.width, scene.render.height, window, aovs);
    for (i, st) in states.iter().enumerate() {
        let first = average_first(&st.first_sum, st.first_hits, spp);
        film.set(i, st.value(settings.passes, spp), &first, st.nan);
    }
    (film, counters)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The update is Hachisuka and Jensen's: N' = N + αM, R'² = R² N' / (N + M), and τ
    /// rescaled with the disc, so τ / (π R²) (the flux density) is what it was plus the new
    /// photons' share; no photons change nothing.
    #[test]
    fn radius_and_flux_follow_the_sppm_rule() {
        let mut st = PixelState { radius: 0.2, n: 30.0, tau: Vec3::splat(3.0), ..PixelState::default() };
        st.update(0.0, Vec3::ONE);
        assert_eq!((st.radius, st.n, st.tau), (0.2, 30.0, Vec3::splat(3.0)));
        let density_before = (st.tau.x + 1.5) / (0.2f32 * 0.2);
        st.update(12.0, Vec3::splat(1.5));
        let n = 30.0 + ALPHA * 12.0;
        assert!((st.n - n).abs() < 1e-5);
        assert!((st.radius * st.radius - 0.04 * n / 42.0).abs() < 1e-6, "radius {}", st.radius);
        assert!((st.tau.x / (st.radius * st.radius) - density_before).abs() < 1e-3 * density_before);
        assert!(st.radius < 0.2);
    }
}
