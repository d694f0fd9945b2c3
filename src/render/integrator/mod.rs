//! Integrators and the loop that drives them: the window is cut into tiles that rayon
//! renders in parallel; every eye sample draws from its own generator, seeded by (seed,
//! pixel, sample index), so the image is the same bits for any thread count or crop.

pub mod brute;
pub mod lightcuts;
pub mod path;

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::film::{Aov, Film, FirstHit, Window};
use super::sampling::{Rng, stream};
use super::scene::Scene;
use super::stats::RenderCounters;

/// Radiance along one eye ray.
pub trait Integrator: Sync {
    /// `first` is filled in with the first hit (for the AOVs) when the ray hits something.
    fn radiance(&self, scene: &Scene, origin: Vec3, dir: Vec3, rng: &mut Rng, counters: &mut RenderCounters, first: &mut FirstHit) -> Vec3;
}

pub const TILE: u32 = 16;

/// Replaces a non-finite value by zero, counting it.
#[inline]
pub fn finite_or_count(v: Vec3, counters: &mut RenderCounters) -> Vec3 {
    if v.is_finite() {
        v
    } else {
        counters.nan_samples += 1;
        Vec3::ZERO
    }
}

/// Renders `window` of the scene's image. `progress(done, total)` is called from worker
/// threads as tiles finish.
pub fn render(scene: &Scene, integrator: &dyn Integrator, window: Window, aovs: &[Aov], progress: &(dyn Fn(usize, usize) + Sync)) -> (Film, RenderCounters) {
    let (w, h) = (scene.render.width, scene.render.height);
    let spp = scene.render.spp;
    let mut tiles = Vec::new();
    for ty in (window.y0..window.y1).step_by(TILE as usize) {
        for tx in (window.x0..window.x1).step_by(TILE as usize) {
            tiles.push(Window { x0: tx, y0: ty, x1: (tx + TILE).min(window.x1), y1: (ty + TILE).min(window.y1) });
        }
    }
    let done = AtomicUsize::new(0);
    let total = tiles.len();
    let results: Vec<(Window, Vec<(Vec3, FirstHit, u32)>, RenderCounters)> = tiles
        .par_iter()
        .map(|tile| {
            let mut counters = RenderCounters::default();
            let mut pixels = Vec::with_capacity(tile.pixels());
            for y in tile.y0..tile.y1 {
                for x in tile.x0..tile.x1 {
                    pixels.push(render_pixel(scene, integrator, x, y, w, h, spp, &mut counters));
                }
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            (*tile, pixels, counters)
        })
        .collect();
    let mut film = Film::new(w, h, window, aovs);
    let mut counters = RenderCounters::default();
    for (tile, pixels, c) in results {
        counters.add(&c);
        let mut k = 0;
        for y in tile.y0..tile.y1 {
            for x in tile.x0..tile.x1 {
                let (rgb, first, nan) = pixels[k];
                k += 1;
                let i = (y - window.y0) as usize * window.width() as usize + (x - window.x0) as usize;
                film.set(i, rgb, &first, nan);
            }
        }
    }
    (film, counters)
}

#[allow(clippy::too_many_arguments)]
fn render_pixel(scene: &Scene, integrator: &dyn Integrator, x: u32, y: u32, w: u32, h: u32, spp: u32, counters: &mut RenderCounters) -> (Vec3, FirstHit, u32) {
    let pixel = y as u64 * w as u64 + x as u64;
    let mut sum = glam::DVec3::ZERO;
    let mut first_sum = FirstHit::default();
    let mut first_hits = 0u32;
    let nan_before = counters.nan_samples;
    let lens = scene.camera.has_lens();
    for s in 0..spp {
        let mut rng = Rng::new(scene.render.seed, stream::CAMERA, (pixel << 24) | s as u64);
        let jitter = rng.uniform2();
        let film = Vec2::new((x as f32 + jitter.x) / w as f32, (y as f32 + jitter.y) / h as f32);
        let lens_sample = if lens { rng.uniform2() } else { Vec2::ZERO };
        let (o, d) = scene.camera.ray(film, lens_sample);
        counters.camera_rays += 1;
        let mut first = FirstHit { depth: f32::INFINITY, ..FirstHit::default() };
        let l = integrator.radiance(scene, o, d, &mut rng, counters, &mut first);
        sum += finite_or_count(l, counters).as_dvec3();
        if first.depth.is_finite() {
            first_hits += 1;
            first_sum.albedo += first.albedo;
            first_sum.normal += first.normal;
            first_sum.position += first.position;
            first_sum.depth += first.depth;
        }
        first_sum.cut_size += first.cut_size;
    }
    let first = if first_hits > 0 {
        let k = first_hits as f32;
        FirstHit { albedo: first_sum.albedo / k, normal: first_sum.normal.normalize_or_zero(), position: first_sum.position / k, depth: first_sum.depth / k, cut_size: first_sum.cut_size / spp as f32 }
    } else {
        FirstHit { depth: f32::INFINITY, ..FirstHit::default() }
    };
    ((sum / spp as f64).as_vec3(), first, (counters.nan_samples - nan_before) as u32)
}

/// Fills in the AOV record at the first hit.
pub fn record_first(first: &mut FirstHit, scene: &Scene, hit: &super::geometry::SurfaceHit, sp: Option<&super::material::ShadingPoint>) {
    first.depth = hit.t;
    first.position = hit.p;
    match sp {
        Some(sp) => {
            first.normal = sp.n;
            first.albedo = scene.material_of_shape(hit.shape).albedo(sp);
        }
        None => first.normal = hit.n,
    }
}
