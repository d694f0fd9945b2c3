//! Why a scene did not load. Each error's text is the message `shadecut render` prints,
//! naming the file and, where the input has one, the line and column (tests/render_errors.rs
//! holds the messages to that).

use crate::jit::JitError;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// At a place in the scene file: `FILE:LINE:COL: error: MESSAGE`, then the source line
    /// with a caret under the place (`snippet`; empty when there is no line to show).
    #[error("{file}:{line}:{col}: error: {message}{snippet}")]
    At { file: String, line: usize, col: usize, message: String, snippet: String },
    /// About the scene as a whole: `FILE: error: MESSAGE`.
    #[error("{file}: error: {message}")]
    Whole { file: String, message: String },
    /// The file cannot be read at all.
    #[error("{file}: cannot read the scene: {source}")]
    Read { file: String, source: std::io::Error },
    /// The file is not one a scene is read from: `FILE: MESSAGE`.
    #[error("{file}: {message}")]
    NotAScene { file: String, message: String },
    /// A material's shader does not compile: the compiler's own diagnostics, then the
    /// material that uses it.
    #[error("{diagnostics}\n{file}: material `{material}`: the shader does not compile")]
    Shader { file: String, material: String, diagnostics: String },
    /// s1 of a material's shader does not JIT-compile.
    #[error("{file}: material `{material}`: JIT error in {}: {}", .error.variant, .error.message)]
    Jit { file: String, material: String, error: JitError },
    /// A `--set KEY=VALUE` that cannot be applied.
    #[error("--set {key}={value}: {message}")]
    Set { key: String, value: String, message: String },
    /// The scene with the `--set` values applied does not serialize back to TOML.
    #[error("--set: {0}")]
    SetToml(String),
    /// The scene with the `--set` values applied does not read or build. There is no line to
    /// point at: the scene was rewritten, and a line of the file would be an invented place.
    #[error("{file}, with {}: error: {message}", .set.iter().map(|(k, v)| format!("--set {k}={v}")).collect::<Vec<_>>().join(" "))]
    AfterSet { file: String, set: Vec<(String, String)>, message: String },
}

impl SceneError {
    pub fn whole(file: &str, message: impl Into<String>) -> SceneError {
        SceneError::Whole { file: file.to_string(), message: message.into() }
    }
}
