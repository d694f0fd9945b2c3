//! The Cranelift JIT: compiles a shader's SSA ([`crate::ir`]) to machine code for the point
//! variant s1 and, on first use, the bounding variants s2 and s3, each in its own
//! `JITModule`. The compiled code computes exactly what [`crate::interp`] computes, bit for
//! bit (the differential tests in `tests/jit*.rs` hold it to that).
//!
//! ## Function ABI
//! Every variant is `unsafe extern "C" fn(inputs: *const f32, params: *const f32,
//! textures: *const TextureTable, out: *mut f32)`:
//! - `inputs`, s1: a `*const PointInputs`, read in place (the field offsets are taken with
//!   `offset_of!` when compiling, so no copy is needed per call).
//! - `inputs`, s2: the point inputs `P N Ng I L dPdu S T` as 20 consecutive f32
//!   ([`POINT_INPUTS`]; L's three are not read), then L's box as three `lo, hi, nan` triples
//!   (nan is 0.0 or 1.0): 29 f32.
//! - `inputs`, s3: every component of the 20 as a `lo, hi, nan` triple: 60 f32.
//! - `params`: three f32 per parameter in declaration order (a float uses the first).
//! - `textures`: the shader's [`TextureTable`]; compiled code passes it with an index to
//!   `rt_texture_*`.
//! - `out`: s1 writes 4 f32, the colour and a 0, in one 16-byte store (reading it back then
//!   forwards from the store instead of stalling); s2/s3 write 6: `lo[3]` then `hi[3]`.
//!
//! ## Lifetime
//! A [`JitShader`] owns its machine code and frees it (`JITModule::free_memory`) on drop;
//! callers only borrow it, so no call can be running then. Share it with `Arc`.

pub mod bench;
mod fallback;
mod codegen;
pub mod registry;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use cranelift_codegen::ir::AbiParam;
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{Linkage, Module};
use shadecut_runtime::Box3;
use shadecut_runtime::abi::{self, TextureTable};

use crate::abi::{BoxInputs, PointInputs, Variant};
use crate::compile::Shader;
use crate::ir::Stmt;
use crate::ir::verify::VerifiedProgram;
use crate::lift::Lifting;

pub use codegen::POINT_INPUTS;
use codegen::{Cluster, ClusterRole};

/// The signature of every compiled variant (see the module docs for the layout).
pub type ShaderFn = unsafe extern "C" fn(inputs: *const f32, params: *const f32, textures: *const TextureTable, out: *mut f32);

/// Why the JIT could not compile a variant (an internal error: the SSA was verified).
#[derive(Debug, Clone, thiserror::Error)]
#[error("JIT compilation of {variant} failed: {message}")]
pub struct JitError {
    pub variant: Variant,
    pub message: String,
}

/// What compiling one variant cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VariantStats {
    /// Building Cranelift IR, compiling and finalizing (wall time).
    pub compile_time: Duration,
    /// Bytes of machine code.
    pub code_size: usize,
    /// Cranelift IR instructions before optimization.
    pub clif_insts: usize,
}

/// One compiled variant: the module that owns the code and the entry point.
struct Compiled {
    module: Option<JITModule>,
    func: ShaderFn,
    stats: VariantStats,
    /// The all-calls fallback the code points to (inline variants only).
    fallback: Option<Box<fallback::CallsFallback>>,
}

// The module is touched only at creation and in `Drop`; the code is immutable after
// `finalize_definitions`, and a function pointer may be called from any thread.
unsafe impl Send for Compiled {}
unsafe impl Sync for Compiled {}

impl Drop for Compiled {
    fn drop(&mut self) {
        if let Some(m) = self.module.take() {
            // SAFETY: `Compiled` is owned by a `JitShader`, whose methods are the only callers of
            // `func` and borrow it; when it drops no call can be running.
            unsafe { m.free_memory() };
        }
    }
}

/// The most ifs (unrolled loops included) for which s1 is compiled with the optimizer: the
/// über-shader has 11, and its code does not grow; 15 in a chain grew 8x (see
/// `compile_inner`).
const MAX_IFS_OPTIMIZED: usize = 12;

/// The number of ifs in `body`, nested ones included.
fn count_ifs(body: &[Stmt]) -> usize {
    body.iter().map(|s| if let Stmt::If(i) = s { 1 + count_ifs(&i.then_body) + count_ifs(&i.else_body) } else { 0 }).sum()
}

fn max_depth(body: &[Stmt]) -> usize {
    body.iter().map(|s| if let Stmt::If(i) = s { 1 + max_depth(&i.then_body).max(max_depth(&i.else_body)) } else { 0 }).max().unwrap_or(0)
}

/// How a bounding variant's interval arithmetic is generated (s1 has none). Every choice
/// gives the runtime's bits (`interp` is the oracle the tests hold each to).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntervalCode {
    /// `+ - * /`, `sq`, `sqrt`, `abs`, `floor`, `ceil` inline on registers, exact while every
    /// bound is finite (or, where infinities are common, exact for them too); an evaluation
    /// that leaves that domain is computed again by the variant compiled with `Calls`, on the
    /// first such evaluation (see `codegen::inline`, `fallback`).
    #[default]
    Inline,
    /// Every interval operation but `-`, `min`, `max` and the comparisons calls the runtime.
    Calls,
    /// `Inline` whose bailed evaluations return NaN bounds instead of the all-calls result:
    /// for tests, to see which evaluations the inline code computed.
    InlineNoFallback,
}

/// How to generate code. The default is what the benchmarks found best.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JitOptions {
    pub interval_code: IntervalCode,
}

/// Compiles `lifting`'s variant of `program`, or with `cluster` one of its split's functions.
/// With `unit`, the variant applies the unit-input facts (`AssumeAbsUnit`, `AssumeDotUnit`):
/// s2 for a shading point whose directions, and the light directions it is called for, are
/// unit vectors (the split's bound function always applies them).
fn compile_variant(program: &VerifiedProgram, lifting: &Lifting, cluster: Option<Cluster>, options: JitOptions, unit: bool) -> Result<Compiled, JitError> {
    if !lifting.is_for(program) {
        return Err(JitError { variant: lifting.variant, message: "the lifting belongs to another program".into() });
    }
    // The generator recurses once per nested if: give deeply nested shaders a big stack.
    if max_depth(&program.body) > 64 {
        crate::stack::with_big_stack(|| compile_inner(program, lifting, cluster, options, unit))
    } else {
        compile_inner(program, lifting, cluster, options, unit)
    }
}

fn compile_inner(program: &VerifiedProgram, lifting: &Lifting, cluster: Option<Cluster>, options: JitOptions, unit: bool) -> Result<Compiled, JitError> {
    let variant = lifting.variant;
    let err = |message: String| JitError { variant, message };
    let start = Instant::now();
    let mut flags = settings::builder();
    // s2 and s3 without Cranelift's egraph optimizer: on their long straight-line interval
    // code its value numbering and hoisting lengthen live ranges into spills, so they ran
    // 0.7-1.0x the time without it and compile about a quarter faster
    // (`examples/eval_loop.rs`, side by side); s1's short code gains from it.
    // s1 with many ifs is not optimized either: the egraph's code grows with the square of a
    // chain of ifs. A fuzzer's shader with 64 unrolled `c ? 0.5 * x : x` in a chain compiled
    // to 938 KB in 773 ms, against 17 KB in 9.6 ms unoptimized; 15 of them to 61 KB in 22 ms,
    // against 4.5 KB in 1.9 ms; 15 of `x = 2 * x + (c ? x : P)` to 8x the unoptimized code.
    let opt_level = if variant == Variant::S1 && count_ifs(&program.body) <= MAX_IFS_OPTIMIZED { "speed" } else { "none" };
    flags.set("opt_level", opt_level).map_err(|e| err(e.to_string()))?;
    flags.set("enable_verifier", if cfg!(debug_assertions) { "true" } else { "false" }).map_err(|e| err(e.to_string()))?;
    let isa_builder = cranelift_native::builder().map_err(|e| err(e.to_string()))?;
    let isa = isa_builder.finish(settings::Flags::new(flags)).map_err(|e| err(e.to_string()))?;
    let mut jb = JITBuilder::with_isa(isa, cranelift_module::default_libcall_names());
    for s in abi::SYMBOLS {
        jb.symbol(s.name, s.addr);
    }
    jb.symbol(fallback::SYMBOL, fallback::calls_fallback as *const u8);
    let mut module = JITModule::new(jb);
    let result = (|| {
        let imports = codegen::Imports::declare(&mut module)?;
        let ptr = module.target_config().pointer_type();
        let mut sig = module.make_signature();
        for _ in 0..4 {
            sig.params.push(AbiParam::new(ptr));
        }
        let context = (variant != Variant::S1 && options.interval_code == IntervalCode::Inline).then(|| Box::new(fallback::CallsFallback::new(program, lifting, cluster, unit)));
        let fallback = match (variant, options.interval_code, &context) {
            (Variant::S1, ..) | (_, IntervalCode::Calls, _) => None,
            (_, _, Some(context)) => {
                let mut fsig = module.make_signature();
                for _ in 0..5 {
                    fsig.params.push(AbiParam::new(ptr));
                }
                let func = module.declare_function(fallback::SYMBOL, Linkage::Import, &fsig).map_err(|e| e.to_string())?;
                let context = &**context as *const fallback::CallsFallback as i64;
                Some(codegen::Fallback::Call { func, context })
            }
            (_, _, None) => Some(codegen::Fallback::Nan),
        };
        let name = match cluster.map(|c| c.role) {
            Some(ClusterRole::Values) => "cluster_values",
            Some(ClusterRole::Bound) => "cluster_bound",
            None => variant.name(),
        };
        let id = module.declare_function(name, Linkage::Local, &sig).map_err(|e| e.to_string())?;
        let mut ctx = module.make_context();
        ctx.func.signature = sig;
        let mut fbc = FunctionBuilderContext::new();
        let builder = FunctionBuilder::new(&mut ctx.func, &mut fbc);
        codegen::Gen::emit(builder, &mut module, &imports, program, lifting, fallback, cluster, unit)?;
        let clif_insts = ctx.func.dfg.num_insts();
        module.define_function(id, &mut ctx).map_err(|e| format!("{e:?}"))?;
        let code_size = ctx.compiled_code().map_or(0, |c| c.code_buffer().len());
        module.clear_context(&mut ctx);
        module.finalize_definitions().map_err(|e| e.to_string())?;
        let raw = module.get_finalized_function(id);
        // SAFETY: the function was declared with exactly this signature.
        let func: ShaderFn = unsafe { std::mem::transmute::<*const u8, ShaderFn>(raw) };
        Ok((func, code_size, clif_insts, context))
    })();
    match result {
        Ok((func, code_size, clif_insts, fallback)) => {
            Ok(Compiled { module: Some(module), func, stats: VariantStats { compile_time: start.elapsed(), code_size, clif_insts }, fallback })
        }
        Err(message) => {
            // SAFETY: nothing from this module was handed out.
            unsafe { module.free_memory() };
            Err(err(message))
        }
    }
}

/// Compiles one variant of `shader` and frees it again: what it costs (for benchmarks).
pub fn compile_only(shader: &Shader, variant: Variant, options: JitOptions) -> Result<VariantStats, JitError> {
    let compiled = compile_variant(&shader.program, shader.lifting(variant), None, options, false)?;
    Ok(compiled.stats)
}

/// A shader compiled to machine code: s1 at creation, s2 and s3 on first use.
/// `Send + Sync`; every evaluation is one call through a function pointer, no allocation
/// (unless fewer parameter values than parameters are passed: see [`JitShader::eval`]).
pub struct JitShader {
    shader: Arc<Shader>,
    options: JitOptions,
    s1: Compiled,
    s2: OnceLock<Result<Compiled, JitError>>,
    s3: OnceLock<Result<Compiled, JitError>>,
    /// s2 with the unit-input facts, for shading points with unit directions (on first use).
    s2_unit: OnceLock<Result<Compiled, JitError>>,
    /// s3 with the unit-input facts, for boxes whose unit members are all that is asked
    /// about (the view-binned importance tables; on first use).
    s3_unit: OnceLock<Result<Compiled, JitError>>,
    /// The cluster split's values and bound functions (`lift::cluster`), on first use.
    cluster: OnceLock<Result<[Compiled; 2], JitError>>,
    /// How many times s2 and s3 were compiled (each should be at most once).
    compiles: [AtomicUsize; 2],
}

impl std::fmt::Debug for JitShader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JitShader").field("file", &self.shader.file).field("s1", &self.s1.stats).finish_non_exhaustive()
    }
}

fn point_array(x: &PointInputs) -> [f32; POINT_INPUTS] {
    let mut a = [0.0f32; POINT_INPUTS];
    a[0..3].copy_from_slice(&x.p);
    a[3..6].copy_from_slice(&x.n);
    a[6..9].copy_from_slice(&x.ng);
    a[9..12].copy_from_slice(&x.i);
    a[12..15].copy_from_slice(&x.l);
    a[15..18].copy_from_slice(&x.dpdu);
    a[18] = x.s;
    a[19] = x.t;
    a
}

fn put_iv(dst: &mut [f32], i: shadecut_runtime::Interval) {
    dst[0] = i.lo;
    dst[1] = i.hi;
    dst[2] = if i.nan { 1.0 } else { 0.0 };
}

impl JitShader {
    /// Compiles s1 now; s2 and s3 wait until first asked for.
    pub fn new(shader: Shader) -> Result<JitShader, JitError> {
        Self::from_arc(Arc::new(shader))
    }

    pub fn from_arc(shader: Arc<Shader>) -> Result<JitShader, JitError> {
        Self::with_options(shader, JitOptions::default())
    }

    pub fn with_options(shader: Arc<Shader>, options: JitOptions) -> Result<JitShader, JitError> {
        let s1 = compile_variant(&shader.program, shader.lifting(Variant::S1), None, options, false)?;
        Ok(JitShader { shader, options, s1, s2: OnceLock::new(), s3: OnceLock::new(), s2_unit: OnceLock::new(), s3_unit: OnceLock::new(), cluster: OnceLock::new(), compiles: [AtomicUsize::new(0), AtomicUsize::new(0)] })
    }

    pub fn shader(&self) -> &Shader {
        &self.shader
    }

    /// The cell of a bounding variant (s1 is compiled at creation).
    fn cell(&self, variant: Variant) -> Option<&OnceLock<Result<Compiled, JitError>>> {
        match variant {
            Variant::S1 => None,
            Variant::S2 => Some(&self.s2),
            Variant::S3 => Some(&self.s3),
        }
    }

    fn variant(&self, variant: Variant) -> Result<&Compiled, JitError> {
        match self.cell(variant) {
            None => Ok(&self.s1),
            Some(cell) => cell
                .get_or_init(|| {
                    self.compiles[(variant == Variant::S3) as usize].fetch_add(1, Ordering::Relaxed);
                    compile_variant(&self.shader.program, self.shader.lifting(variant), None, self.options, false)
                })
                .as_ref()
                .map_err(Clone::clone),
        }
    }

    /// How many times `variant` has been compiled for this shader: s1 once at creation, s2 and
    /// s3 at most once each, however many threads ask for them first at the same time.
    pub fn compile_count(&self, variant: Variant) -> usize {
        match variant {
            Variant::S1 => 1,
            Variant::S2 | Variant::S3 => self.compiles[(variant == Variant::S3) as usize].load(Ordering::Relaxed),
        }
    }

    /// Compiles a bounding variant now (otherwise the first call does); s1 is always ready.
    pub fn prepare(&self, variant: Variant) -> Result<(), JitError> {
        self.variant(variant).map(|_| ())
    }

    /// Compile statistics of a variant, if it has been compiled (s1 always has).
    pub fn stats(&self, variant: Variant) -> Option<VariantStats> {
        match self.cell(variant) {
            None => Some(self.s1.stats),
            Some(cell) => cell.get().and_then(|r| r.as_ref().ok()).map(|c| c.stats),
        }
    }

    /// How many evaluations of `variant` so far left the inline code for the all-calls code
    /// (see [`IntervalCode::Inline`]; 0 for other codes and for variants not yet compiled).
    pub fn fallbacks(&self, variant: Variant) -> u64 {
        self.ready(variant).and_then(|c| c.fallback.as_ref()).map_or(0, |f| f.bails.load(Ordering::Relaxed))
    }

    /// Calls `f` with a pointer to parameter values covering every parameter.
    #[inline]
    fn with_params<T>(&self, params: &[[f32; 3]], f: impl FnOnce(*const f32) -> T) -> T {
        let n = self.shader.program.params.len();
        if params.len() >= n {
            f(params.as_ptr().cast())
        } else {
            // Like the interpreter: missing values take the defaults (this path allocates).
            let mut full = self.shader.default_params();
            full[..params.len()].copy_from_slice(params);
            f(full.as_ptr().cast())
        }
    }

    #[inline]
    fn call(&self, func: ShaderFn, inputs: &[f32], params: &[[f32; 3]], out: &mut [f32]) {
        let table = TextureTable::new(&self.shader.textures);
        self.with_params(params, |p| {
            // SAFETY: `inputs`, `params` and `out` have the sizes the variant reads and writes
            // (checked by the callers' array types), the table borrows live textures, and the
            // code lives as long as `self`.
            unsafe { func(inputs.as_ptr(), p, &table, out.as_mut_ptr()) }
        })
    }

    /// The point shader s1. `params` holds three values per parameter (see
    /// [`Shader::default_params`]); missing trailing parameters take their defaults.
    #[inline]
    pub fn eval(&self, x: &PointInputs, params: &[[f32; 3]]) -> [f32; 3] {
        let mut out = [0.0f32; 4];
        let table = TextureTable::new(&self.shader.textures);
        let func = self.s1.func;
        self.with_params(params, |p| {
            // SAFETY: s1 reads a `PointInputs` in place and writes 4 f32; the table borrows live
            // textures; the code lives as long as `self`.
            unsafe { func((x as *const PointInputs).cast(), p, &table, out.as_mut_ptr()) }
        });
        [out[0], out[1], out[2]]
    }

    /// A bounding variant if it has been compiled; never compiles (see [`JitShader::prepare`]).
    #[inline]
    fn ready(&self, variant: Variant) -> Option<&Compiled> {
        self.cell(variant)?.get()?.as_ref().ok()
    }

    /// s2: the bound over the light-direction box `l` at the shading point `x` (its `l` is
    /// ignored). Returns `(lo, hi)` per colour channel. Compiles s2 on first use.
    #[inline]
    pub fn bound_s2(&self, x: &PointInputs, l: &Box3, params: &[[f32; 3]]) -> Result<([f32; 3], [f32; 3]), JitError> {
        let c = self.variant(Variant::S2)?;
        Ok(self.run_s2(c, x, l, params))
    }

    /// [`JitShader::bound_s2`] if s2 has been compiled, else `None` (for callers that compile
    /// every variant before their hot loop and must not compile inside it).
    #[inline]
    pub fn bound_s2_prepared(&self, x: &PointInputs, l: &Box3, params: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
        self.ready(Variant::S2).map(|c| self.run_s2(c, x, l, params))
    }

    #[inline]
    fn run_s2(&self, c: &Compiled, x: &PointInputs, l: &Box3, params: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
        let mut inputs = [0.0f32; POINT_INPUTS + 9];
        inputs[..POINT_INPUTS].copy_from_slice(&point_array(x));
        for k in 0..3 {
            put_iv(&mut inputs[POINT_INPUTS + 3 * k..], l[k]);
        }
        let mut out = [0.0f32; 6];
        self.call(c.func, &inputs, params, &mut out);
        split(out)
    }

    /// s2 for a shading point `x` whose direction inputs (N, Ng, I, dPdu) are unit vectors, as
    /// are the light directions in `l` it is asked about: the same code with the unit-input
    /// facts (a dot product of unit vectors within 1, and within what the distance between
    /// their boxes allows), which s2, sound for every member of `l` unit or not, cannot apply.
    /// The caller checks the point (`ShadingPoint::has_unit_directions`). Compiles it on first
    /// use.
    pub fn bound_s2_unit(&self, x: &PointInputs, l: &Box3, params: &[[f32; 3]]) -> Result<([f32; 3], [f32; 3]), JitError> {
        let c = self.s2_unit_compiled()?;
        Ok(self.run_s2(c, x, l, params))
    }

    /// [`JitShader::bound_s2_unit`] if it has been compiled, else `None`.
    #[inline]
    pub fn bound_s2_unit_prepared(&self, x: &PointInputs, l: &Box3, params: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
        let c = self.s2_unit.get()?.as_ref().ok()?;
        Some(self.run_s2(c, x, l, params))
    }

    /// Compiles s2 for unit inputs now (otherwise its first call does).
    pub fn prepare_s2_unit(&self) -> Result<(), JitError> {
        self.s2_unit_compiled().map(|_| ())
    }

    /// The compile time of s2 for unit inputs and how many of its evaluations left the inline
    /// code so far; `None` before it is compiled.
    pub fn s2_unit_stats(&self) -> Option<(Duration, u64)> {
        let c = self.s2_unit.get()?.as_ref().ok()?;
        Some((c.stats.compile_time, c.fallback.as_ref().map_or(0, |f| f.bails.load(Ordering::Relaxed))))
    }

    fn s2_unit_compiled(&self) -> Result<&Compiled, JitError> {
        self.s2_unit.get_or_init(|| compile_variant(&self.shader.program, self.shader.lifting(Variant::S2), None, self.options, true)).as_ref().map_err(Clone::clone)
    }

    /// s3 for unit inputs: s3's code with the unit-input facts, a bound over the members of
    /// the boxes whose direction inputs (N, Ng, I, dPdu) and light direction are unit vectors,
    /// which s3, sound for every member unit or not, cannot apply. For boxes of directions
    /// where only the unit ones occur (a bin of views about a fixed normal). Compiles it on
    /// first use.
    pub fn bound_s3_unit(&self, b: &BoxInputs, params: &[[f32; 3]]) -> Result<([f32; 3], [f32; 3]), JitError> {
        let c = self.s3_unit_compiled()?;
        Ok(self.run_s3(c, b, params))
    }

    /// [`JitShader::bound_s3_unit`] if it has been compiled, else `None`.
    #[inline]
    pub fn bound_s3_unit_prepared(&self, b: &BoxInputs, params: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
        let c = self.s3_unit.get()?.as_ref().ok()?;
        Some(self.run_s3(c, b, params))
    }

    /// Compiles s3 for unit inputs now (otherwise its first call does).
    pub fn prepare_s3_unit(&self) -> Result<(), JitError> {
        self.s3_unit_compiled().map(|_| ())
    }

    fn s3_unit_compiled(&self) -> Result<&Compiled, JitError> {
        self.s3_unit.get_or_init(|| compile_variant(&self.shader.program, self.shader.lifting(Variant::S3), None, self.options, true)).as_ref().map_err(Clone::clone)
    }

    /// s3: the bound over boxes of every input. Compiles s3 on first use.
    #[inline]
    pub fn bound_s3(&self, b: &BoxInputs, params: &[[f32; 3]]) -> Result<([f32; 3], [f32; 3]), JitError> {
        let c = self.variant(Variant::S3)?;
        Ok(self.run_s3(c, b, params))
    }

    /// [`JitShader::bound_s3`] if s3 has been compiled, else `None`.
    #[inline]
    pub fn bound_s3_prepared(&self, b: &BoxInputs, params: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
        self.ready(Variant::S3).map(|c| self.run_s3(c, b, params))
    }

    #[inline]
    fn run_s3(&self, c: &Compiled, b: &BoxInputs, params: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
        let mut inputs = [0.0f32; 3 * POINT_INPUTS];
        let vecs = [b.p, b.n, b.ng, b.i, b.l, b.dpdu];
        for (v, bx) in vecs.iter().enumerate() {
            for k in 0..3 {
                put_iv(&mut inputs[3 * (3 * v + k)..], bx[k]);
            }
        }
        put_iv(&mut inputs[3 * 18..], b.s);
        put_iv(&mut inputs[3 * 19..], b.t);
        let mut out = [0.0f32; 6];
        self.call(c.func, &inputs, params, &mut out);
        split(out)
    }

    fn cluster(&self) -> Result<&[Compiled; 2], JitError> {
        self.cluster
            .get_or_init(|| {
                let (program, split) = (&self.shader.program, self.shader.cluster_split());
                let values = compile_variant(program, self.shader.lifting(Variant::S1), Some(Cluster { split, role: ClusterRole::Values }), self.options, false)?;
                let bound = compile_variant(program, &split.lifting, Some(Cluster { split, role: ClusterRole::Bound }), self.options, true)?;
                Ok([values, bound])
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Compiles the cluster split's functions now (otherwise the first call does).
    pub fn prepare_cluster(&self) -> Result<(), JitError> {
        self.cluster().map(|_| ())
    }

    /// The cluster split's values function at one point (`out` in the split's values layout,
    /// `values_len` long; `x.l` is not read). Compiles the split on first use.
    pub fn cluster_values(&self, x: &PointInputs, params: &[[f32; 3]], out: &mut [f32]) -> Result<(), JitError> {
        let c = self.cluster()?;
        self.run_cluster_values(&c[0], x, params, out);
        Ok(())
    }

    /// [`JitShader::cluster_values`] if the split has been compiled, else `None`.
    #[inline]
    pub fn cluster_values_prepared(&self, x: &PointInputs, params: &[[f32; 3]], out: &mut [f32]) -> Option<()> {
        let c = self.cluster.get()?.as_ref().ok()?;
        self.run_cluster_values(&c[0], x, params, out);
        Some(())
    }

    fn run_cluster_values(&self, c: &Compiled, x: &PointInputs, params: &[[f32; 3]], out: &mut [f32]) {
        assert!(out.len() >= self.shader.cluster_split().values_len, "cluster_values: out is shorter than the values layout");
        let table = TextureTable::new(&self.shader.textures);
        let func = c.func;
        self.with_params(params, |p| {
            // SAFETY: the values function reads a `PointInputs` in place and writes
            // `values_len` f32 (checked above); the table borrows live textures.
            unsafe { func((x as *const PointInputs).cast(), p, &table, out.as_mut_ptr()) }
        });
    }

    /// The cluster split's bound over the points whose frontier hulls are `hulls` (the
    /// split's hulls layout) and the light directions in `l`: `(lo, hi)` per channel.
    /// Compiles the split on first use.
    pub fn bound_cluster(&self, hulls: &[f32], l: &Box3, params: &[[f32; 3]]) -> Result<([f32; 3], [f32; 3]), JitError> {
        let c = self.cluster()?;
        Ok(self.run_cluster(&c[1], hulls, l, params))
    }

    /// [`JitShader::bound_cluster`] if the split has been compiled, else `None`.
    #[inline]
    pub fn bound_cluster_prepared(&self, hulls: &[f32], l: &Box3, params: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
        let c = self.cluster.get()?.as_ref().ok()?;
        Some(self.run_cluster(&c[1], hulls, l, params))
    }

    fn run_cluster(&self, c: &Compiled, hulls: &[f32], l: &Box3, params: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
        thread_local! {
            static INPUTS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let n = self.shader.cluster_split().hulls_len;
        assert!(hulls.len() >= n, "bound_cluster: hulls are shorter than the hulls layout");
        INPUTS.with_borrow_mut(|inputs| {
            // The point inputs before L's box are never read: the buffer is only sized, its L
            // box and hulls written (clearing and refilling it was a fifth of a diffuse bound).
            inputs.resize(codegen::HULLS_BASE + n, 0.0);
            for k in 0..3 {
                put_iv(&mut inputs[POINT_INPUTS + 3 * k..], l[k]);
            }
            inputs[codegen::HULLS_BASE..].copy_from_slice(&hulls[..n]);
            let mut out = [0.0f32; 6];
            self.call(c.func, inputs, params, &mut out);
            split(out)
        })
    }

    /// Any variant on boxes, with the interpreter's convention: inputs a variant does not lift
    /// are taken at the boxes' lower corner (s1 gives its value as both bounds).
    pub fn bounds(&self, variant: Variant, b: &BoxInputs, params: &[[f32; 3]]) -> Result<([f32; 3], [f32; 3]), JitError> {
        match variant {
            Variant::S1 => {
                let v = self.eval(&b.lower_corner(), params);
                Ok((v, v))
            }
            Variant::S2 => self.bound_s2(&b.lower_corner(), &b.l, params),
            Variant::S3 => self.bound_s3(b, params),
        }
    }
}

fn split(out: [f32; 6]) -> ([f32; 3], [f32; 3]) {
    ([out[0], out[1], out[2]], [out[3], out[4], out[5]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handle_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<JitShader>();
    }
}
