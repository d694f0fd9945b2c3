//! The progressive image: passes of 1, 2, 4, ... samples per pixel, each folded into a running
//! mean weighted by its samples, until the scene's `render.spp` is reached. A pass is also
//! kept short (about [`PASS_TIME`], from the time per sample of the passes before), so that a
//! change waits at most that long for the pass under way to end (the look loop also
//! interrupts it).
//!
//! After a change, the progression starts with a draft: one sample for every block of
//! `scale x scale` pixels, `scale` chosen from the last progression's time per sample so that
//! the draft takes about [`DRAFT_TIME`]. The draft is shown until the first full pass is
//! folded in, and never folded in itself: the finished image is the same with or without it.

use std::time::Duration;

use glam::{DVec3, Vec3};

/// The longest a pass should take once the time per sample is known.
pub const PASS_TIME: Duration = Duration::from_millis(100);

/// About how long the draft after a change should take.
pub const DRAFT_TIME: Duration = Duration::from_millis(8);

/// The coarsest draft: one sample for `MAX_DRAFT_SCALE²` pixels.
pub const MAX_DRAFT_SCALE: u32 = 8;

/// The running image of one progression.
#[derive(Clone, Debug)]
pub struct Progression {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel to reach (the scene's `render.spp`).
    pub target: u32,
    /// Samples per pixel folded in so far.
    pub spp: u32,
    /// Passes folded in so far.
    pub passes: u32,
    sum: Vec<DVec3>,
    /// Seconds per sample per pixel, from the last pass.
    per_spp: Option<f64>,
    /// The draft's block size in pixels (1: no draft), and the draft once rendered (at full
    /// size).
    draft_scale: u32,
    draft: Option<Vec<Vec3>>,
}

impl Progression {
    pub fn new(width: u32, height: u32, target: u32) -> Progression {
        Progression { width, height, target, spp: 0, passes: 0, sum: vec![DVec3::ZERO; width as usize * height as usize], per_spp: None, draft_scale: 1, draft: None }
    }

    /// A new progression after a change, starting with a draft if this one's time per sample
    /// says a full pass would take more than [`DRAFT_TIME`] (a change does not make a scene
    /// much slower or faster, and a wrong guess costs one draft).
    pub fn restarted(&self, width: u32, height: u32, target: u32) -> Progression {
        let mut next = Progression::new(width, height, target);
        if let Some(s) = self.per_spp {
            // Time per pixel scales with the pixels: one in scale² takes 1/scale² of the pass.
            let per_pixel = s / (self.width as f64 * self.height as f64).max(1.0);
            let full = per_pixel * width as f64 * height as f64;
            let scale = (full / DRAFT_TIME.as_secs_f64()).sqrt().ceil();
            next.draft_scale = if scale.is_finite() { scale.clamp(1.0, MAX_DRAFT_SCALE as f64) as u32 } else { 1 };
            next.per_spp = Some(full);
        }
        next
    }

    /// The draft's block size if the draft is still to be rendered: never once the
    /// progression is stopped (a failed render sets the target to the samples so far, and is
    /// not retried as a draft either).
    pub fn draft_due(&self) -> Option<u32> {
        (self.draft_scale > 1 && self.passes == 0 && self.draft.is_none() && self.spp < self.target).then_some(self.draft_scale)
    }

    /// Shows `rgb` (the draft's pixels, `ceil(width / scale) x ceil(height / scale)`) as
    /// blocks of the full image until the first pass is folded in.
    pub fn show_draft(&mut self, rgb: &[Vec3], scale: u32) {
        let dw = self.width.div_ceil(scale) as usize;
        let full = (0..self.height as usize).flat_map(|y| (0..self.width as usize).map(move |x| (x, y)));
        self.draft = Some(full.map(|(x, y)| rgb.get(y / scale as usize * dw + x / scale as usize).copied().unwrap_or(Vec3::ZERO)).collect());
    }

    /// Passes shown so far, the draft included (the page's pass number).
    pub fn shown_passes(&self) -> u32 {
        self.passes + u32::from(self.draft.is_some())
    }

    /// The samples per pixel of the next pass, or `None` when the target is reached: twice the
    /// last pass, no more than is left, and no more than fits in [`PASS_TIME`].
    pub fn next_pass(&self) -> Option<u32> {
        let left = self.target.saturating_sub(self.spp);
        if left == 0 {
            return None;
        }
        let doubling = 1u32.checked_shl(self.passes.min(31)).unwrap_or(u32::MAX);
        let by_time = match self.per_spp {
            Some(s) if s > 0.0 => (PASS_TIME.as_secs_f64() / s).floor().clamp(1.0, u32::MAX as f64) as u32,
            _ => u32::MAX,
        };
        Some(doubling.min(left).min(by_time).max(1))
    }

    /// Folds in a pass of `spp` samples per pixel that took `took`.
    pub fn fold(&mut self, rgb: &[Vec3], spp: u32, took: Duration) {
        for (s, c) in self.sum.iter_mut().zip(rgb) {
            *s += c.as_dvec3() * spp as f64;
        }
        self.spp += spp;
        self.passes += 1;
        self.per_spp = Some(took.as_secs_f64() / spp.max(1) as f64);
    }

    /// The mean of the passes so far (the draft, or black, before the first).
    pub fn image(&self) -> Vec<Vec3> {
        if let (0, Some(draft)) = (self.spp, &self.draft) {
            return draft.clone();
        }
        let n = self.spp.max(1) as f64;
        self.sum.iter().map(|s| (*s / n).as_vec3()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_double_up_to_the_target_and_fold_into_a_weighted_mean() {
        let mut p = Progression::new(1, 1, 10);
        let mut sizes = Vec::new();
        while let Some(n) = p.next_pass() {
            sizes.push(n);
            p.fold(&[Vec3::splat(n as f32)], n, Duration::from_micros(1));
        }
        assert_eq!(sizes, [1, 2, 4, 3]);
        assert_eq!(p.spp, 10);
        // (1*1 + 2*2 + 4*4 + 3*3) / 10
        assert!((p.image()[0].x - 3.0).abs() < 1e-6, "{:?}", p.image());
    }

    /// A change after a slow pass starts with a draft scaled to take about DRAFT_TIME; the
    /// draft is shown until the first pass and never folded in; a fast scene has none.
    #[test]
    fn a_draft_after_a_slow_pass_is_shown_until_the_first_pass_and_not_folded_in() {
        let mut p = Progression::new(4, 4, 8);
        assert_eq!(p.draft_due(), None, "the first progression has no time to go by");
        p.fold(&[Vec3::ONE; 16], 1, DRAFT_TIME * 9);
        let mut q = p.restarted(4, 4, 8);
        assert_eq!(q.draft_due(), Some(3), "a full pass of 9 drafts' time: one sample in 3x3");
        let mut stopped = q.clone();
        stopped.target = stopped.spp;
        assert_eq!(stopped.draft_due(), None, "a stopped progression (a failed render) renders no draft");
        q.show_draft(&[Vec3::splat(1.0), Vec3::splat(2.0), Vec3::splat(3.0), Vec3::splat(4.0)], 3);
        assert_eq!(q.draft_due(), None);
        assert_eq!((q.shown_passes(), q.spp), (1, 0));
        let img = q.image();
        assert_eq!((img[0].x, img[2].x, img[3].x, img[12].x, img[15].x), (1.0, 1.0, 2.0, 3.0, 4.0), "blocks of 3x3 from the top left");
        assert_eq!(q.next_pass(), Some(1), "the first full pass is as it would be without a draft");
        q.fold(&[Vec3::splat(5.0); 16], 1, DRAFT_TIME);
        assert_eq!(q.image(), vec![Vec3::splat(5.0); 16], "the draft is not in the mean");
        assert_eq!(q.shown_passes(), 2);
        let fast = q.restarted(4, 4, 8);
        assert_eq!(fast.draft_due(), None, "a pass of one draft's time needs no draft");
        p.fold(&[Vec3::ONE; 16], 1, DRAFT_TIME * 10_000);
        assert_eq!(p.restarted(4, 4, 8).draft_due(), Some(MAX_DRAFT_SCALE));
    }

    #[test]
    fn a_slow_pass_keeps_the_next_one_short() {
        let mut p = Progression::new(1, 1, 1000);
        p.fold(&[Vec3::ZERO], 1, PASS_TIME);
        assert_eq!(p.next_pass(), Some(1));
        p.fold(&[Vec3::ZERO], 1, PASS_TIME / 8);
        assert_eq!(p.next_pass(), Some(4), "doubling (4) is below the 8 that would fit");
    }
}
