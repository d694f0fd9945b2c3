//! What the benches share: the repository root, a one-thread pool, the machine's load, the
//! calling thread's CPU time, and `main`'s order (the summary, then criterion unless
//! `SHADECUT_BENCH_SUMMARY_ONLY=1`). Each bench uses part of it.
#![allow(dead_code)]

use std::path::PathBuf;

use criterion::Criterion;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn one_thread() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool")
}

/// The 1, 5 and 15 minute load averages, as `/proc/loadavg` gives them.
pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg").map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" ")).unwrap_or_else(|_| "?".into())
}

pub fn no_progress(_: usize, _: usize) {}

/// CPU time of the calling thread in seconds (`/proc/thread-self/schedstat`, ns), and the
/// time it spent runnable but waiting for a core: wall time is inflated by the other
/// processes on this machine, CPU time much less so. NaN where it cannot be read.
pub fn thread_cpu() -> (f64, f64) {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    let mut f = s.split_whitespace().map(|x| x.parse::<f64>().map_or(f64::NAN, |v| v * 1e-9));
    (f.next().unwrap_or(f64::NAN), f.next().unwrap_or(f64::NAN))
}

/// A bench's `main`: the summary, then the criterion groups and criterion's final summary
/// unless `SHADECUT_BENCH_SUMMARY_ONLY=1`. Returns whether criterion ran.
pub fn summary_then_criterion(summary: impl FnOnce(), benches: impl FnOnce()) -> bool {
    summary();
    if std::env::var("SHADECUT_BENCH_SUMMARY_ONLY").is_ok_and(|v| v == "1") {
        return false;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
    true
}
