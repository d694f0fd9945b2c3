//! What a render did: the phases that ran with their times, the shader variants compiled,
//! and counters. `shadecut render --stats FILE.json` writes it, so a test can assert that a
//! scene ran nothing it did not ask for.
//!
//! The counts and values are typed fields, each named as its JSON key and present in the
//! file only when the render set it; `Counts::get("vpls")` (and indexing) look one up by
//! that key, for tests and tools that think in the file's names.

use std::time::Duration;

use serde::Serialize;

/// Declares a record of optional statistics: the struct (fields in JSON-key order, absent
/// ones left out of the file) and the lookup by key.
macro_rules! stat_record {
    ($(#[$meta:meta])* $name:ident: $ty:ty { $($(#[$fmeta:meta])* $field:ident,)* }) => {
        $(#[$meta])*
        #[derive(Clone, Debug, Default, PartialEq, Serialize)]
        pub struct $name {
            $($(#[$fmeta])* #[serde(skip_serializing_if = "Option::is_none")] pub $field: Option<$ty>,)*
        }

        impl $name {
            /// The value under its JSON key, if the render set it.
            pub fn get(&self, key: &str) -> Option<&$ty> {
                match key {
                    $(stringify!($field) => self.$field.as_ref(),)*
                    _ => None,
                }
            }
        }

        impl std::ops::Index<&str> for $name {
            type Output = $ty;
            fn index(&self, key: &str) -> &$ty {
                self.get(key).unwrap_or_else(|| panic!("the stats have no {} `{key}`", stringify!($name)))
            }
        }
    };
}

stat_record! {
    /// Counts (summed when a count is recorded twice).
    Counts: u64 {
        bound_checks,
        bound_violations,
        bounds_sampled_materials,
        camera_rays,
        caustic_map,
        caustics_lost_delta_lights,
        caustic_photons_shot,
        caustic_photons_stored,
        closest_hit_rays,
        cut_size_max,
        cut_size_sum,
        gather_points,
        geometry_bytes,
        lens_samples,
        light_tree_nodes,
        max_cut_hits,
        mdlc_pixels,
        nan_photons,
        nan_samples,
        non_reciprocal_materials,
        photon_cosine_materials,
        photon_cosine_scatters,
        photon_passes,
        photon_scatters,
        photon_z_unbounded,
        photons_shot,
        photons_stored,
        pixels,
        primitives,
        shader_evals_s1,
        shader_evals_s2,
        shadow_rays,
        sharp_materials,
        spp,
        triangles,
        view_table_bins,
        vpls,
        vpls_direct,
        vpls_indirect,
    }
}

stat_record! {
    /// Derived values (the last one recorded wins).
    Values: f64 {
        cut_size_mean,
        max_cut_fraction,
        photon_s2_evals_per_scatter,
        photon_z_mean,
        photon_z_p99,
        s1_evals_per_pixel,
        s2_evals_per_pixel,
        shadow_rays_per_pixel,
        total_seconds,
    }
}

/// Adds `n` to a count.
pub fn add(count: &mut Option<u64>, n: u64) {
    *count = Some(count.unwrap_or(0) + n);
}

#[derive(Clone, Debug, Default)]
pub struct Stats {
    /// Phases in the order they ran, with wall time.
    pub phases: Vec<(String, Duration)>,
    /// (shader file, variant) pairs compiled, in order.
    pub variants: Vec<(String, String)>,
    pub counts: Counts,
    pub values: Values,
    /// Decisions a render made, in words (key, text), e.g. which materials the photon
    /// integrator found sharp; in the JSON only when there are some.
    pub notes: Vec<(String, String)>,
}

impl Stats {
    pub fn phase(&mut self, name: &str, time: Duration) {
        self.phases.push((name.to_string(), time));
    }

    pub fn variant_compiled(&mut self, shader: &str, variant: &str) {
        self.variants.push((shader.to_string(), variant.to_string()));
    }

    pub fn note(&mut self, key: &str, text: String) {
        self.notes.push((key.to_string(), text));
    }

    pub fn ran(&self, phase: &str) -> bool {
        self.phases.iter().any(|(p, _)| p == phase)
    }

    /// The wall time of the phases named `phase`, in seconds.
    pub fn phase_seconds(&self, phase: &str) -> f64 {
        self.phases.iter().filter(|(n, _)| n == phase).map(|(_, t)| t.as_secs_f64()).sum()
    }

    /// The wall time of every phase, in seconds.
    pub fn total_phase_seconds(&self) -> f64 {
        self.phases.iter().map(|(_, t)| t.as_secs_f64()).sum()
    }

    /// Whether some shader's `variant` ("s2", "s3") was compiled.
    pub fn compiled(&self, variant: &str) -> bool {
        self.variants.iter().any(|(_, v)| v == variant)
    }

    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::{Value, json};
        let phases: Vec<Value> = self.phases.iter().map(|(n, t)| json!({"name": n, "seconds": t.as_secs_f64()})).collect();
        let variants: Vec<Value> = self.variants.iter().map(|(s, v)| json!({"shader": s, "variant": v})).collect();
        let counts = serde_json::to_value(&self.counts).expect("counts serialize");
        let values = serde_json::to_value(&self.values).expect("values serialize");
        let mut out = json!({"phases": phases, "variants_compiled": variants, "counts": counts, "values": values});
        if !self.notes.is_empty() {
            out["notes"] = self.notes.iter().map(|(k, t)| json!({"key": k, "text": t})).collect();
        }
        out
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
        let c = &mut stats.counts;
        add(&mut c.camera_rays, self.camera_rays);
        add(&mut c.closest_hit_rays, self.closest_rays);
        add(&mut c.shadow_rays, self.shadow_rays);
        add(&mut c.shader_evals_s1, self.shader_evals);
        add(&mut c.nan_samples, self.nan_samples);
        if self.gather_points > 0 {
            add(&mut c.shader_evals_s2, self.bound_evals);
            add(&mut c.gather_points, self.gather_points);
            add(&mut c.cut_size_sum, self.cut_size_sum);
            add(&mut c.cut_size_max, self.cut_size_max);
            add(&mut c.max_cut_hits, self.max_cut_hits);
            stats.values.cut_size_mean = Some(self.cut_size_sum as f64 / self.gather_points as f64);
            stats.values.max_cut_fraction = Some(self.max_cut_hits as f64 / self.gather_points as f64);
        }
        if self.mdlc_pixels > 0 {
            add(&mut stats.counts.mdlc_pixels, self.mdlc_pixels);
        }
        if self.bound_checks > 0 {
            add(&mut stats.counts.bound_checks, self.bound_checks);
            add(&mut stats.counts.bound_violations, self.bound_violations);
        }
    }
}
