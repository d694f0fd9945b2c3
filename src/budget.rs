//! The memory budget: counts that multiply into memory (VPLs and their light tree, fur strands,
//! pixels times AOV channels, the texels of a texture, a scene's meshes and their BVH) are
//! checked against it before anything is allocated, so that a scene asking for 4,000,000,000
//! VPLs gets an error stating the estimate instead of an abort on a failed 12 GB allocation.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

/// The part of physical memory a render may plan to use.
const SHARE_OF_MEMORY: f64 = 0.75;
/// The budget where the machine's memory cannot be read.
const FALLBACK_BYTES: u64 = 8 << 30;

/// A process-wide cap below the machine's budget ([`limit_process_budget`]).
static PROCESS_LIMIT: AtomicU64 = AtomicU64::new(u64::MAX);

/// Caps every later [`MemoryBudget::of_machine`] at `bytes`: a fuzzer (or a host program that
/// runs several renders side by side) keeps each render far below the machine's memory.
pub fn limit_process_budget(bytes: u64) {
    PROCESS_LIMIT.store(bytes, Ordering::Relaxed);
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryBudget {
    pub bytes: u64,
}

/// A plan over budget: what would take the memory, and how much.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what} would need about {} of memory, more than the budget of {} ({})", Bytes(*.need), Bytes(.budget.bytes as u128), .budget.describe())]
pub struct BudgetError {
    pub what: String,
    pub need: u128,
    pub budget: MemoryBudget,
}

impl MemoryBudget {
    /// Three quarters of this machine's physical memory (`MemTotal` of /proc/meminfo), or
    /// 8 GiB where that cannot be read; at most the process's limit, if one was set.
    pub fn of_machine() -> MemoryBudget {
        let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|text| parse_mem_total(&text));
        let machine = total.map_or(FALLBACK_BYTES, |t| (t as f64 * SHARE_OF_MEMORY) as u64);
        MemoryBudget { bytes: machine.min(PROCESS_LIMIT.load(Ordering::Relaxed)) }
    }

    fn describe(&self) -> String {
        format!("{:.0}% of this machine's memory", SHARE_OF_MEMORY * 100.0)
    }

    /// Refuses `count` items of `bytes_each` bytes (arithmetic in u128: the product of two
    /// counts from a scene file cannot overflow it).
    pub fn check(&self, what: impl Into<String>, count: u128, bytes_each: u128) -> Result<(), BudgetError> {
        let need = count.saturating_mul(bytes_each);
        if need > self.bytes as u128 { Err(BudgetError { what: what.into(), need, budget: *self }) } else { Ok(()) }
    }
}

/// `MemTotal:  24567890 kB` in bytes.
fn parse_mem_total(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.trim_start_matches("MemTotal:").trim().trim_end_matches("kB").trim().parse().ok()?;
    kb.checked_mul(1024)
}

/// A byte count in binary units, three significant digits.
pub struct Bytes(pub u128);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let units = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
        let mut v = self.0 as f64;
        let mut unit = 0;
        while v >= 1024.0 && unit + 1 < units.len() {
            v /= 1024.0;
            unit += 1;
        }
        if unit == 0 { write!(f, "{} bytes", self.0) } else { write!(f, "{v:.3} {}", units[unit]) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mem_total_is_read_in_bytes() {
        let text = "MemTotal:       24567892 kB\nMemFree:         1234 kB\n";
        assert_eq!(parse_mem_total(text), Some(24567892 * 1024));
        assert_eq!(parse_mem_total("MemFree: 3 kB\n"), None);
        assert_eq!(parse_mem_total("MemTotal: lots kB\n"), None);
    }

    #[test]
    fn a_plan_over_budget_states_its_estimate() {
        let budget = MemoryBudget { bytes: 1 << 30 };
        assert!(budget.check("x", 1 << 20, 1024).is_ok(), "exactly the budget fits");
        let e = budget.check("4000000000 VPLs", 4_000_000_000, 48).unwrap_err();
        assert_eq!(e.need, 192_000_000_000);
        assert_eq!(e.to_string(), "4000000000 VPLs would need about 178.814 GiB of memory, more than the budget of 1.000 GiB (75% of this machine's memory)");
        // Counts whose product overflows u64 do not wrap around into a small number.
        assert!(budget.check("y", u64::MAX as u128, u64::MAX as u128).is_err());
    }

    #[test]
    fn this_machine_has_a_budget() {
        let b = MemoryBudget::of_machine();
        assert!(b.bytes >= 64 << 20, "{b:?}");
    }
}
