//! Integrators and the loop that drives them: the window is cut into tiles that rayon
//! renders in parallel; every eye sample draws from its own generator, seeded by (seed,
//! pixel, sample index), so the image is the same bits for any thread count or crop.

pub mod bsdf;
pub mod brute;
pub mod lightcuts;
pub mod mdlc;
pub mod path;
pub mod photon;
pub mod vpl_eval;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::film::{Aov, Film, FirstHit, Window};
use super::sampling::{Rng, SAMPLE_BITS, stream};
use super::scene::Scene;
use super::stats::RenderCounters;

/// Radiance along one eye ray; or, for integrators that work on all of a pixel's eye rays
/// together (multidimensional lightcuts), a whole pixel.
pub trait Integrator: Sync {
    /// `first` is filled in with the first hit (for the AOVs) when the ray hits something.
    fn radiance(&self, scene: &Scene, origin: Vec3, dir: Vec3, rng: &mut Rng, counters: &mut RenderCounters, first: &mut FirstHit) -> Vec3;

    /// The pixel's value, its AOV record and the number of non-finite samples. By default
    /// the mean of `radiance` over the pixel's eye samples (box filter).
    /// `albedo`: whether the albedo AOV is wanted (it costs a shader call per eye ray).
    fn pixel(&self, scene: &Scene, x: u32, y: u32, albedo: bool, counters: &mut RenderCounters) -> (Vec3, FirstHit, u32)
    where
        Self: Sized,
    {
        render_pixel(scene, self, x, y, albedo, counters)
    }
}

/// An integrator as the render loop calls it.
pub trait PixelIntegrator: Sync {
    fn render_pixel(&self, scene: &Scene, x: u32, y: u32, albedo: bool, counters: &mut RenderCounters) -> (Vec3, FirstHit, u32);
}

impl<T: Integrator> PixelIntegrator for T {
    fn render_pixel(&self, scene: &Scene, x: u32, y: u32, albedo: bool, counters: &mut RenderCounters) -> (Vec3, FirstHit, u32) {
        self.pixel(scene, x, y, albedo, counters)
    }
}

/// The eye ray of sample `s` of pixel (x, y) and the generator that continues after it: the
/// same for every integrator, so their images can be compared sample for sample.
pub fn eye_ray(scene: &Scene, x: u32, y: u32, s: u32) -> (Vec3, Vec3, Rng) {
    let (w, h) = (scene.render.width, scene.render.height);
    let pixel = y as u64 * w as u64 + x as u64;
    let mut rng = Rng::new(scene.render.seed, stream::CAMERA, (pixel << SAMPLE_BITS) | s as u64);
    let jitter = rng.uniform2();
    let film = Vec2::new((x as f32 + jitter.x) / w as f32, (y as f32 + jitter.y) / h as f32);
    let lens_sample = if scene.camera.has_lens() { rng.uniform2() } else { Vec2::ZERO };
    let (o, d) = scene.camera.ray(film, lens_sample);
    (o, d, rng)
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
/// Once `interrupt` is set, the tiles not yet started are left black (the caller drops the
/// film).
pub fn render(scene: &Scene, integrator: &dyn PixelIntegrator, window: Window, aovs: &[Aov], progress: &(dyn Fn(usize, usize) + Sync), interrupt: Option<&AtomicBool>) -> (Film, RenderCounters) {
    let (w, h) = (scene.render.width, scene.render.height);
    let mut tiles = Vec::new();
    for ty in (window.y0..window.y1).step_by(TILE as usize) {
        for tx in (window.x0..window.x1).step_by(TILE as usize) {
            tiles.push(Window { x0: tx, y0: ty, x1: (tx + TILE).min(window.x1), y1: (ty + TILE).min(window.y1) });
        }
    }
    let albedo = aovs.contains(&Aov::Albedo);
    let done = AtomicUsize::new(0);
    let total = tiles.len();
    let results: Vec<(Window, Vec<(Vec3, FirstHit, u32)>, RenderCounters)> = tiles
        .par_iter()
        .map(|tile| {
            let mut counters = RenderCounters::default();
            let mut pixels = Vec::with_capacity(tile.pixels());
            if interrupt.is_some_and(|i| i.load(Ordering::Relaxed)) {
                return (*tile, pixels, counters);
            }
            for y in tile.y0..tile.y1 {
                for x in tile.x0..tile.x1 {
                    pixels.push(integrator.render_pixel(scene, x, y, albedo, &mut counters));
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
        if pixels.is_empty() {
            continue; // interrupted before it started
        }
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

/// The box-filtered mean of `radiance` over the pixel's eye samples.
pub fn render_pixel<I: Integrator + ?Sized>(scene: &Scene, integrator: &I, x: u32, y: u32, albedo: bool, counters: &mut RenderCounters) -> (Vec3, FirstHit, u32) {
    render_pixel_with(scene, x, y, albedo, counters, |_, o, d, rng, c, first| integrator.radiance(scene, o, d, rng, c, first))
}

/// The box-filtered mean over the pixel's eye samples of `radiance(sample, origin, dir,
/// rng, counters, first)`: for integrators whose work depends on the sample's number.
pub fn render_pixel_with(scene: &Scene, x: u32, y: u32, albedo: bool, counters: &mut RenderCounters, mut radiance: impl FnMut(u32, Vec3, Vec3, &mut Rng, &mut RenderCounters, &mut FirstHit) -> Vec3) -> (Vec3, FirstHit, u32) {
    let spp = scene.render.spp;
    let mut sum = glam::DVec3::ZERO;
    let mut first_sum = FirstHit::default();
    let mut first_hits = 0u32;
    let nan_before = counters.nan_samples;
    for s in 0..spp {
        let (o, d, mut rng) = eye_ray(scene, x, y, s);
        counters.camera_rays += 1;
        let mut first = FirstHit { depth: f32::INFINITY, want_albedo: albedo, ..FirstHit::default() };
        let l = radiance(s, o, d, &mut rng, counters, &mut first);
        sum += finite_or_count(l, counters).as_dvec3();
        accumulate_first(&mut first_sum, &mut first_hits, &first);
    }
    let first = average_first(&first_sum, first_hits, spp);
    ((sum / spp as f64).as_vec3(), first, (counters.nan_samples - nan_before) as u32)
}

/// Adds one eye sample's first hit to a pixel's AOV sums.
pub fn accumulate_first(sum: &mut FirstHit, hits: &mut u32, first: &FirstHit) {
    if first.depth.is_finite() {
        *hits += 1;
        sum.albedo += first.albedo;
        sum.normal += first.normal;
        sum.position += first.position;
        sum.depth += first.depth;
    }
    sum.cut_size += first.cut_size;
}

/// The pixel's AOV record from its sums (cut size: the mean over all samples).
pub fn average_first(first_sum: &FirstHit, first_hits: u32, spp: u32) -> FirstHit {
    if first_hits > 0 {
        let k = first_hits as f32;
        FirstHit { albedo: first_sum.albedo / k, normal: first_sum.normal.normalize_or_zero(), position: first_sum.position / k, depth: first_sum.depth / k, cut_size: first_sum.cut_size / spp as f32, want_albedo: false }
    } else {
        FirstHit { depth: f32::INFINITY, cut_size: first_sum.cut_size / spp as f32, ..FirstHit::default() }
    }
}

/// Fills in the AOV record at the first hit.
pub fn record_first(first: &mut FirstHit, scene: &Scene, hit: &super::geometry::SurfaceHit, sp: Option<&super::material::ShadingPoint>) {
    first.depth = hit.t;
    first.position = hit.p;
    match sp {
        Some(sp) => {
            first.normal = sp.n;
            if first.want_albedo {
                first.albedo = scene.material_of_shape(hit.shape).albedo(sp);
            }
        }
        None => first.normal = hit.n,
    }
}
