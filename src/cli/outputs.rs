//! What a command may write: never onto one of its inputs (the scene, its shaders, textures,
//! meshes and environment map, merge crops, a sweep's reference) and never two outputs onto one
//! file, checked before the work that would be lost. The writes themselves are atomic
//! ([`shadecut::output`]).

use std::path::{Path, PathBuf};

/// One file a command will write, with what it is for the message.
pub struct Output {
    pub what: &'static str,
    pub path: PathBuf,
}

impl Output {
    pub fn new(what: &'static str, path: impl Into<PathBuf>) -> Output {
        Output { what, path: path.into() }
    }
}

/// Refuses an output that is a directory, that names one of `inputs`, or that names the same
/// file as an earlier output.
pub fn refuse_overwrites(outputs: &[Output], inputs: &[PathBuf]) -> Result<(), String> {
    for (k, out) in outputs.iter().enumerate() {
        if out.path.is_dir() {
            return Err(format!("{} {}: it is a directory", out.what, out.path.display()));
        }
        if let Some(input) = inputs.iter().find(|i| same_file(i, &out.path)) {
            return Err(format!("{} {}: it would overwrite the input {}", out.what, out.path.display(), input.display()));
        }
        if let Some(earlier) = outputs[..k].iter().find(|o| same_file(&o.path, &out.path)) {
            return Err(format!("{} {}: it would overwrite {} {}", out.what, out.path.display(), earlier.what, earlier.path.display()));
        }
    }
    Ok(())
}

/// Refuses an output whose folder does not exist (or is not a folder), before the work: the
/// write would fail only at the end, after the render.
pub fn refuse_missing_folders(outputs: &[Output]) -> Result<(), String> {
    for out in outputs {
        let folder = match out.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            let why = if folder.exists() { "is not a folder" } else { "does not exist" };
            return Err(format!("{} {}: the folder {} {why}", out.what, out.path.display(), folder.display()));
        }
    }
    Ok(())
}

/// Whether two paths name one file (links resolved where the files exist; a missing file's
/// folder resolved, so `a/../x` and `x` match).
pub fn same_file(a: &Path, b: &Path) -> bool {
    shadecut::look::canonical(a) == shadecut::look::canonical(b)
}
