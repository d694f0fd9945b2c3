//! The all-calls code an inline bounding variant falls back to where its inline arithmetic
//! bailed (see `codegen::inline`), compiled on the first bail: no library shader bails on
//! the benchmark inputs, so most shaders never pay its compile time. (Not the interpreter:
//! the oracle stays outside what it checks.)

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use shadecut_runtime::abi::TextureTable;

use super::{Compiled, IntervalCode, JitOptions, compile_variant};
use crate::ir::verify::VerifiedProgram;
use super::codegen::{Cluster, ClusterRole};
use crate::lift::Lifting;
use crate::lift::cluster::ClusterSplit;

/// The symbol the inline code calls on a bail.
pub const SYMBOL: &str = "shadecut_calls_fallback";

/// What [`calls_fallback`] needs: the program and its lifting (owned by the `Shader` that
/// outlives the compiled code), the all-calls code once compiled, and the bail count.
pub struct CallsFallback {
    program: *const VerifiedProgram,
    lifting: *const Lifting,
    /// The cluster split and role when the variant is the split's bound function.
    cluster: Option<(*const ClusterSplit, ClusterRole)>,
    /// Whether the variant applies the unit-input facts (`compile_variant`'s `unit`).
    unit: bool,
    compiled: OnceLock<Option<Compiled>>,
    pub bails: AtomicU64,
}

// The pointers are only read, to data that outlives every call; the rest is thread-safe.
unsafe impl Send for CallsFallback {}
unsafe impl Sync for CallsFallback {}

impl CallsFallback {
    pub fn new(program: &VerifiedProgram, lifting: &Lifting, cluster: Option<Cluster>, unit: bool) -> CallsFallback {
        let cluster = cluster.map(|c| (c.split as *const ClusterSplit, c.role));
        CallsFallback { program, lifting, cluster, unit, compiled: OnceLock::new(), bails: AtomicU64::new(0) }
    }
}

/// # Safety
/// Called only by an inline bounding variant: `ctx` is its live context and the other four
/// are that variant's own arguments.
pub unsafe extern "C" fn calls_fallback(ctx: *const CallsFallback, inputs: *const f32, params: *const f32, textures: *const TextureTable, out: *mut f32) {
    // SAFETY: as the contract says.
    let ctx = unsafe { &*ctx };
    ctx.bails.fetch_add(1, Ordering::Relaxed);
    let compiled = ctx.compiled.get_or_init(|| {
        // SAFETY: the program and lifting outlive the code that calls this.
        let (program, lifting) = unsafe { (&*ctx.program, &*ctx.lifting) };
        // SAFETY: so does the split.
        let cluster = ctx.cluster.map(|(split, role)| Cluster { split: unsafe { &*split }, role });
        let unit = ctx.unit;
        std::panic::catch_unwind(|| compile_variant(program, lifting, cluster, JitOptions { interval_code: IntervalCode::Calls }, unit).ok()).ok().flatten()
    });
    match compiled {
        // SAFETY: the same variant's layout and arguments, which the caller passed on.
        Some(c) => unsafe { (c.func)(inputs, params, textures, out) },
        None => {
            for k in 0..6 {
                // SAFETY: `out` holds the variant's six results.
                unsafe { out.add(k).write(f32::NAN) };
            }
        }
    }
}
