//! The compiler driver: file -> parse -> lower (inline, unroll, fold) -> dead-code elimination
//! -> verified SSA, plus the textures it names. Lifting to s2/s3 happens on demand, only for the
//! variants a caller asks for.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use shadecut_runtime::Texture;
use shadecut_runtime::texture::{TextureError, TextureErrorKind};

use crate::abi::Variant;
use crate::budget::{BudgetError, MemoryBudget};
use crate::ir::{self, verify::VerifiedProgram};
use crate::lang::{ast, diagnostic, diagnostic::Diagnostic, parser, source};
use crate::lift::cluster::ClusterSplit;
use crate::lift::{self, Lifting};
use crate::stack::with_big_stack;

/// Why a shader did not compile: the file, its text, and every diagnostic.
#[derive(Debug, Clone)]
pub struct CompileError {
    pub file: String,
    pub source: String,
    pub diagnostics: Vec<Diagnostic>,
}

impl CompileError {
    fn single(file: &str, source: &str, d: Diagnostic) -> Self {
        CompileError { file: file.to_string(), source: source.to_string(), diagnostics: vec![d] }
    }

    /// Every diagnostic with its source picture; colour for terminals.
    /// The first [`MAX_SHOWN_DIAGNOSTICS`] diagnostics with their source lines, then the count.
    /// A mistake repeated down a generated shader gives thousands; each rendering re-reads the
    /// source, so showing all of them took minutes.
    pub fn render(&self, color: bool) -> String {
        let mut out = String::new();
        for d in self.diagnostics.iter().take(MAX_SHOWN_DIAGNOSTICS) {
            out.push_str(&diagnostic::render(&self.file, &self.source, d, color));
        }
        let n = self.diagnostics.len();
        if n > MAX_SHOWN_DIAGNOSTICS {
            out.push_str(&format!("{}: {} more errors not shown\n", self.file, n - MAX_SHOWN_DIAGNOSTICS));
        }
        out.push_str(&format!("{}: {n} error{} in shader\n", self.file, if n == 1 { "" } else { "s" }));
        out
    }
}

/// How many diagnostics [`CompileError::render`] shows in full.
pub const MAX_SHOWN_DIAGNOSTICS: usize = 100;

impl std::fmt::Display for CompileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render(false))
    }
}

impl std::error::Error for CompileError {}

/// A compiled shader: its verified SSA and loaded textures. Bounding variants are lifted when
/// first asked for.
#[derive(Debug)]
pub struct Shader {
    pub file: String,
    pub program: VerifiedProgram,
    pub textures: Vec<Texture>,
    /// The files the textures were read from, in the order of `textures`.
    pub texture_files: Vec<PathBuf>,
    /// The lifting of each variant (s1's lifts nothing), made when first asked for.
    liftings: [OnceLock<Lifting>; 3],
    /// The split for bounds over clusters of points, made when first asked for.
    cluster: OnceLock<ClusterSplit>,
}

impl Shader {
    pub fn lifting(&self, variant: Variant) -> &Lifting {
        self.liftings[variant as usize].get_or_init(|| lift::lift(&self.program, variant))
    }

    /// The split for bounds over clusters of shading points (`lift::cluster`).
    pub fn cluster_split(&self) -> &ClusterSplit {
        self.cluster.get_or_init(|| lift::cluster::split(&self.program))
    }

    /// Which bounding variants have been lifted so far (for stats).
    pub fn lifted_variants(&self) -> Vec<Variant> {
        Variant::BOUNDING.into_iter().filter(|v| self.liftings[*v as usize].get().is_some()).collect()
    }

    /// A shader from a verified program (tests and tools that build SSA directly).
    pub fn from_program(file: &str, program: VerifiedProgram, textures: Vec<Texture>) -> Shader {
        Shader { file: file.to_string(), program, textures, texture_files: Vec::new(), liftings: Default::default(), cluster: OnceLock::new() }
    }

    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.program.params.iter().position(|p| p.name == name)
    }

    /// The parameter values of a default material instance.
    pub fn default_params(&self) -> Vec<[f32; 3]> {
        self.program.params.iter().map(|p| p.default).collect()
    }
}

/// Reads and compiles a shader file. Textures are found relative to the file.
pub fn compile_file(path: &Path) -> Result<Shader, CompileError> {
    let bytes = read_shader_file(path).map_err(|message| CompileError::single(&path.display().to_string(), "", Diagnostic::new(0..0, message)))?;
    compile_bytes(path, &bytes)
}

/// Compiles `bytes` as the contents of the shader file `path` (diagnostics name it; textures
/// resolve beside it), for a caller that has read the file already.
pub fn compile_bytes(path: &Path, bytes: &[u8]) -> Result<Shader, CompileError> {
    let file = path.display().to_string();
    let text = match source::decode(bytes) {
        Ok(text) => text,
        Err(d) => {
            // Show the valid prefix, so the caret lands on the bad byte's line and column.
            let valid = String::from_utf8_lossy(&source::without_byte_order_mark(bytes)[..d.span.start]).into_owned();
            return Err(CompileError::single(&file, &valid, d));
        }
    };
    compile_source(&file, text, path.parent())
}

/// The bytes of a shader file, read no further than one byte past the size limit (so a device
/// such as /dev/zero cannot exhaust memory; `source::decode` then refuses the size). Only a
/// regular file is read: opening a FIFO waits for a writer, forever. A directory is named as
/// such.
pub fn read_shader_file(path: &Path) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let cannot = |e: std::io::Error| format!("cannot read shader file: {e}");
    let kind = |meta: &std::fs::Metadata| -> Result<(), String> {
        if meta.is_dir() {
            Err("cannot read shader file: it is a directory".into())
        } else if !meta.is_file() {
            Err("cannot read shader file: not a regular file (a pipe, socket or device)".into())
        } else {
            Ok(())
        }
    };
    kind(&std::fs::metadata(path).map_err(cannot)?)?;
    // Non-blocking, and checked again once open: the path may have been replaced by a FIFO
    // since the first look.
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NONBLOCK);
    let file = options.open(path).map_err(cannot)?;
    kind(&file.metadata().map_err(cannot)?)?;
    let mut bytes = Vec::new();
    file.take(source::MAX_SOURCE_BYTES as u64 + 1).read_to_end(&mut bytes).map_err(cannot)?;
    Ok(bytes)
}

/// A texture error's text. An image over its limit, which was what `budget` had left, is
/// stated as the budget states a plan: with what was held before it, against the whole budget.
pub fn texture_error_message(e: &TextureError, budget: &MemoryBudget) -> String {
    match e.kind {
        TextureErrorKind::OverBudget { width, height, need, limit } => {
            let held = budget.bytes.saturating_sub(limit) as u128;
            BudgetError { what: format!("{}: a {width} x {height} image", e.path.display()), need: need as u128 + held, budget: *budget }.to_string()
        }
        _ => e.to_string(),
    }
}

/// Parses only (for `--emit ast`).
pub fn parse_source(file: &str, text: &str) -> Result<ast::File, CompileError> {
    let text_owned = text.to_string();
    let (ast, diagnostics) = with_big_stack(move || parser::parse(&text_owned));
    if diagnostics.is_empty() { Ok(ast) } else { Err(CompileError { file: file.to_string(), source: text.to_string(), diagnostics }) }
}

/// Compiles shader source; `base_dir` is where texture names are resolved.
pub fn compile_source(file: &str, text: &str, base_dir: Option<&Path>) -> Result<Shader, CompileError> {
    let err = |diagnostics| CompileError { file: file.to_string(), source: text.to_string(), diagnostics };
    let owned = text.to_string();
    let (program, diagnostics) = with_big_stack(move || {
        let (ast, mut diagnostics) = parser::parse(&owned);
        if !diagnostics.is_empty() {
            return (None, diagnostics);
        }
        let (program, lower_diagnostics) = ir::lower::lower(&ast);
        diagnostics.extend(lower_diagnostics);
        // Dropping a deep tree recurses too: do it here, on the big stack.
        drop(ast);
        (program, diagnostics)
    });
    if !diagnostics.is_empty() {
        return Err(err(diagnostics));
    }
    let Some(program) = program else {
        return Err(err(vec![Diagnostic::new(0..0, "internal error: lowering produced no program and no diagnostic")]));
    };
    let program = match ir::verify::verify(program) {
        Ok(p) => p,
        Err(e) => return Err(err(vec![Diagnostic::new(0..0, format!("internal compiler error: {e}"))])),
    };
    let mut textures = Vec::with_capacity(program.textures.len());
    let mut texture_files = Vec::with_capacity(program.textures.len());
    let mut texture_errors = Vec::new();
    // The shader's textures together within the memory budget, each checked before decoding.
    let budget = MemoryBudget::of_machine();
    let mut held: u64 = 0;
    for r in &program.textures {
        let path: PathBuf = base_dir.map_or_else(|| PathBuf::from(&r.name), |d| d.join(&r.name));
        match Texture::load_within(&path, budget.bytes.saturating_sub(held), 0) {
            Ok(t) => {
                held += t.memory_bytes() as u64;
                textures.push(t);
                texture_files.push(path);
            }
            Err(e) => texture_errors.push(Diagnostic::new(r.span.clone(), format!("cannot load texture: {}", texture_error_message(&e, &budget))).with_label("this texture")),
        }
    }
    if !texture_errors.is_empty() {
        return Err(err(texture_errors));
    }
    let mut shader = Shader::from_program(file, program, textures);
    shader.texture_files = texture_files;
    Ok(shader)
}
