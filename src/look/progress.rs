//! The progressive image: passes of 1, 2, 4, ... samples per pixel, each folded into a running
//! mean weighted by its samples, until the scene's `render.spp` is reached. A pass is also
//! kept short (about [`PASS_TIME`], from the time per sample of the passes before), so that a
//! change waits at most that long for the pass under way to end.

use std::time::Duration;

use glam::{DVec3, Vec3};

/// The longest a pass should take once the time per sample is known.
pub const PASS_TIME: Duration = Duration::from_millis(100);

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
}

impl Progression {
    pub fn new(width: u32, height: u32, target: u32) -> Progression {
        Progression { width, height, target, spp: 0, passes: 0, sum: vec![DVec3::ZERO; width as usize * height as usize], per_spp: None }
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

    /// The mean of the passes so far (black before the first).
    pub fn image(&self) -> Vec<Vec3> {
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

    #[test]
    fn a_slow_pass_keeps_the_next_one_short() {
        let mut p = Progression::new(1, 1, 1000);
        p.fold(&[Vec3::ZERO], 1, PASS_TIME);
        assert_eq!(p.next_pass(), Some(1));
        p.fold(&[Vec3::ZERO], 1, PASS_TIME / 8);
        assert_eq!(p.next_pass(), Some(4), "doubling (4) is below the 8 that would fit");
    }
}
