//! What a render did: the phases that ran with their times, the shader variants compiled,
//! and counters. `shadecut render --stats FILE.json` writes it, so a test can assert that a
//! scene ran nothing it did not ask for.

use std::collections::BTreeMap;
use std::time::Duration;

#[derive(Clone, Debug, Default)]
pub struct Stats {
    /// Phases in the order they ran, with wall time.
    pub phases: Vec<(String, Duration)>,
    /// (shader file, variant) pairs compiled, in order.
    pub variants: Vec<(String, String)>,
    pub counts: BTreeMap<String, u64>,
    pub values: BTreeMap<String, f64>,
}

impl Stats {
    pub fn phase(&mut self, name: &str, time: Duration) {
        self.phases.push((name.to_string(), time));
    }

    pub fn variant_compiled(&mut self, shader: &str, variant: &str) {
        self.variants.push((shader.to_string(), variant.to_string()));
    }

    pub fn count(&mut self, name: &str, n: u64) {
        *self.counts.entry(name.to_string()).or_insert(0) += n;
    }

    pub fn value(&mut self, name: &str, v: f64) {
        self.values.insert(name.to_string(), v);
    }

    pub fn ran(&self, phase: &str) -> bool {
        self.phases.iter().any(|(p, _)| p == phase)
    }

    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::{Map, Value, json};
        let phases: Vec<Value> = self.phases.iter().map(|(n, t)| json!({"name": n, "seconds": t.as_secs_f64()})).collect();
        let variants: Vec<Value> = self.variants.iter().map(|(s, v)| json!({"shader": s, "variant": v})).collect();
        let counts: Map<String, Value> = self.counts.iter().map(|(k, v)| (k.clone(), json!(v))).collect();
        let values: Map<String, Value> = self.values.iter().map(|(k, v)| (k.clone(), json!(v))).collect();
        json!({"phases": phases, "variants_compiled": variants, "counts": counts, "values": values})
    }
}

/// Per-thread counters an integrator accumulates while rendering, merged at the end.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderCounters {
    pub camera_rays: u64,
    pub closest_rays: u64,
    pub shadow_rays: u64,
    pub shader_evals: u64,
    /// Non-finite shader results (and radiance samples) replaced by zero.
    pub nan_samples: u64,
    /// Bounding-shader (s2) evaluations.
    pub bound_evals: u64,
    /// Lightcuts: gather points cut, the sum and maximum of their cut sizes, how many
    /// stopped at the maximum cut size, and bound violations found by `--check-bounds`.
    pub gather_points: u64,
    pub cut_size_sum: u64,
    pub cut_size_max: u64,
    pub max_cut_hits: u64,
    pub bound_checks: u64,
    pub bound_violations: u64,
    /// Multidimensional lightcuts: pixels cut over several gather points (s3).
    pub mdlc_pixels: u64,
}

impl RenderCounters {
    pub fn add(&mut self, o: &RenderCounters) {
        self.camera_rays += o.camera_rays;
        self.closest_rays += o.closest_rays;
        self.shadow_rays += o.shadow_rays;
        self.shader_evals += o.shader_evals;
        self.nan_samples += o.nan_samples;
        self.bound_evals += o.bound_evals;
        self.gather_points += o.gather_points;
        self.cut_size_sum += o.cut_size_sum;
        self.cut_size_max = self.cut_size_max.max(o.cut_size_max);
        self.max_cut_hits += o.max_cut_hits;
        self.bound_checks += o.bound_checks;
        self.bound_violations += o.bound_violations;
        self.mdlc_pixels += o.mdlc_pixels;
    }

    pub fn record(&self, stats: &mut Stats) {
        stats.count("camera_rays", self.camera_rays);
        stats.count("closest_hit_rays", self.closest_rays);
        stats.count("shadow_rays", self.shadow_rays);
        stats.count("shader_evals_s1", self.shader_evals);
        stats.count("nan_samples", self.nan_samples);
        if self.gather_points > 0 {
            stats.count("shader_evals_s2", self.bound_evals);
            stats.count("gather_points", self.gather_points);
            stats.count("cut_size_sum", self.cut_size_sum);
            stats.count("cut_size_max", self.cut_size_max);
            stats.count("max_cut_hits", self.max_cut_hits);
            stats.value("cut_size_mean", self.cut_size_sum as f64 / self.gather_points as f64);
            stats.value("max_cut_fraction", self.max_cut_hits as f64 / self.gather_points as f64);
        }
        if self.mdlc_pixels > 0 {
            stats.count("mdlc_pixels", self.mdlc_pixels);
        }
        if self.bound_checks > 0 {
            stats.count("bound_checks", self.bound_checks);
            stats.count("bound_violations", self.bound_violations);
        }
    }
}
