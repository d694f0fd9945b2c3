//! Hot-swappable compiled shaders by path.
//!
//! Each loaded path owns a [`ShaderSlot`]: an `RwLock<Arc<JitShader>>`. Callers take the
//! current version with [`ShaderSlot::current`] (a read lock held only long enough to clone the
//! `Arc`) and evaluate through it without any lock. [`ShaderRegistry::reload`] compiles the new
//! source first, *outside* any lock, and only then swaps the `Arc` under a short write lock, so
//! new callers get the new version while calls already running finish on the old one. If the
//! new source does not compile, nothing is swapped and the diagnostics are returned: the
//! previous version keeps answering. An old version's machine code is freed when the last
//! `Arc` to it drops (see [`JitShader`]'s `Drop`), i.e. when no caller can still run it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};

use crate::compile::{self, CompileError};

use super::{JitError, JitShader};

/// Why loading or reloading failed.
#[derive(Debug, thiserror::Error)]
pub enum RegistryError {
    #[error("{0}")]
    Compile(CompileError),
    #[error(transparent)]
    Jit(#[from] JitError),
    #[error("{0}: no shader is loaded from this path")]
    NotLoaded(PathBuf),
}

/// The current version of one shader; cheap to clone and share between threads.
#[derive(Clone, Debug)]
pub struct ShaderSlot {
    current: Arc<RwLock<Arc<JitShader>>>,
}

impl ShaderSlot {
    /// The version new work should use. Never blocks for longer than a pointer swap.
    pub fn current(&self) -> Arc<JitShader> {
        match self.current.read() {
            Ok(g) => g.clone(),
            // A panic while holding the lock cannot leave a torn Arc: use it.
            Err(poisoned) => poisoned.into_inner().clone(),
        }
    }

    fn swap(&self, new: Arc<JitShader>) -> Arc<JitShader> {
        let mut g = match self.current.write() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        };
        std::mem::replace(&mut *g, new)
    }
}

/// Shaders by path, compiled with the JIT.
#[derive(Default, Debug)]
pub struct ShaderRegistry {
    slots: RwLock<HashMap<PathBuf, ShaderSlot>>,
}

fn key(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

fn build(path: &Path) -> Result<Arc<JitShader>, RegistryError> {
    jit(compile::compile_file(path))
}

fn jit(compiled: Result<compile::Shader, CompileError>) -> Result<Arc<JitShader>, RegistryError> {
    Ok(Arc::new(JitShader::new(compiled.map_err(RegistryError::Compile)?)?))
}

impl ShaderRegistry {
    pub fn new() -> Self {
        Self::default()
    }

    fn slot(&self, key: &Path) -> Option<ShaderSlot> {
        let slots = match self.slots.read() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        slots.get(key).cloned()
    }

    /// The slot of `path`, compiling it if it is not loaded yet.
    pub fn load(&self, path: &Path) -> Result<ShaderSlot, RegistryError> {
        let k = key(path);
        if let Some(slot) = self.slot(&k) {
            return Ok(slot);
        }
        let shader = build(path)?;
        let mut slots = match self.slots.write() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        // Another thread may have loaded it meanwhile: keep the first.
        Ok(slots.entry(k).or_insert_with(|| ShaderSlot { current: Arc::new(RwLock::new(shader)) }).clone())
    }

    /// Makes `shader`, compiled elsewhere (by a scene load), the current version of `path`:
    /// loaded if it was not, swapped for new callers if it was.
    pub fn insert(&self, path: &Path, shader: Arc<JitShader>) -> ShaderSlot {
        let mut slots = match self.slots.write() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        let slot = slots.entry(key(path)).or_insert_with(|| ShaderSlot { current: Arc::new(RwLock::new(shader.clone())) }).clone();
        drop(slot.swap(shader));
        slot
    }

    /// The current version of a loaded shader.
    pub fn get(&self, path: &Path) -> Option<Arc<JitShader>> {
        self.slot(&key(path)).map(|s| s.current())
    }

    /// Recompiles `path` from disk and swaps it in for new callers. On failure the previous
    /// version stays and the error (with the compiler's diagnostics) is returned.
    pub fn reload(&self, path: &Path) -> Result<Arc<JitShader>, RegistryError> {
        self.swap_in(path, build)
    }

    /// [`reload`](Self::reload) from `bytes`, the file's contents as the caller read them (so
    /// what it compiles is what the caller compared).
    pub fn reload_bytes(&self, path: &Path, bytes: &[u8]) -> Result<Arc<JitShader>, RegistryError> {
        self.swap_in(path, |p| jit(compile::compile_bytes(p, bytes)))
    }

    fn swap_in(&self, path: &Path, build: impl FnOnce(&Path) -> Result<Arc<JitShader>, RegistryError>) -> Result<Arc<JitShader>, RegistryError> {
        let k = key(path);
        let slot = self.slot(&k).ok_or_else(|| RegistryError::NotLoaded(path.to_path_buf()))?;
        let new = build(path)?;
        // The old version is dropped here unless a caller still holds it; its code is freed
        // with its last Arc.
        drop(slot.swap(new.clone()));
        Ok(new)
    }

    /// Paths currently loaded.
    pub fn paths(&self) -> Vec<PathBuf> {
        let slots = match self.slots.read() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        slots.keys().cloned().collect()
    }
}
