//! Watching a scene's files. Editors save by writing a new file and renaming it over the old
//! one, which a watch on the file itself loses (it follows the old inode); so the folders are
//! watched, and their events filtered by path. Events are debounced (a save is several
//! events) and sent as one [`Change`] per batch.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use notify_debouncer_mini::notify::{RecommendedWatcher, RecursiveMode};
use notify_debouncer_mini::{DebounceEventResult, DebouncedEventBatch, Debouncer, new_debouncer};

use super::canonical;

/// How long a file must be quiet before its change is reported.
pub const DEBOUNCE: Duration = Duration::from_millis(10);

/// A batch of changed paths (canonical), or `None`: events were missed, reload everything.
#[derive(Clone, Debug, PartialEq)]
pub struct Change(pub Option<Vec<PathBuf>>);

pub struct Watcher {
    debouncer: Debouncer<RecommendedWatcher>,
    folders: BTreeSet<PathBuf>,
}

impl Watcher {
    /// Starts watching nothing yet; `send` receives each batch (`Err` for a watcher error).
    pub fn new(send: impl Fn(Result<Change, String>) + Send + 'static) -> Result<Watcher, String> {
        let handler = move |result: DebounceEventResult| {
            send(match result {
                Ok(DebouncedEventBatch::Events(events)) => Ok(Change(Some(events.into_iter().map(|e| canonical(&e.path)).filter(|p| !is_temporary(p)).collect()))),
                Ok(_) => Ok(Change(None)),
                Err(e) => Err(format!("file watcher: {e}")),
            })
        };
        let debouncer = new_debouncer(DEBOUNCE, handler).map_err(|e| format!("cannot watch files: {e}"))?;
        Ok(Watcher { debouncer, folders: BTreeSet::new() })
    }

    /// Watches the folders of `files` that are not watched yet.
    pub fn watch(&mut self, files: &[PathBuf]) -> Result<(), String> {
        for f in files {
            let Some(folder) = canonical(f).parent().map(Path::to_path_buf) else { continue };
            if self.folders.contains(&folder) {
                continue;
            }
            self.debouncer.watcher().watch(&folder, RecursiveMode::NonRecursive).map_err(|e| format!("{}: cannot watch the folder: {e}", folder.display()))?;
            self.folders.insert(folder);
        }
        Ok(())
    }
}

/// Files no input is: our own atomic writes' temporaries (`.NAME.XXXXXX.partial`), editors'
/// swap and backup files.
fn is_temporary(path: &Path) -> bool {
    let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    name.ends_with(".partial") || name.ends_with('~') || name.ends_with(".swp") || name.ends_with(".swx") || name.starts_with(".#")
}

/// Keeps the paths of `change` that are not in `ignored` (the session's own outputs).
pub fn without(change: Change, ignored: &[PathBuf]) -> Change {
    let ignored: BTreeSet<PathBuf> = ignored.iter().map(|p| canonical(p)).collect();
    Change(change.0.map(|paths| paths.into_iter().filter(|p| !ignored.contains(p)).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_are_not_inputs() {
        assert!(is_temporary(Path::new("/x/.out.png.a1b2c3.partial")));
        assert!(is_temporary(Path::new("/x/.shader.sl.swp")));
        assert!(!is_temporary(Path::new("/x/shader.sl")));
    }
}
