//! Output files written atomically: a render, merge, sweep or stats file is either the old one
//! or the complete new one, whatever moment a crash, Ctrl-C or SIGKILL strikes.
//!
//! The bytes go to a temporary file in the destination's own folder (a rename is atomic only
//! within one file system), which is flushed to disk and then renamed over the destination.
//! A process killed mid-write can leave its temporary file behind, named
//! `.NAME.XXXXXX.partial` beside the output; never a truncated `NAME`.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Writes `path` atomically; `fill` writes the whole content to the buffered temporary file
/// (which can also seek, as the EXR writer needs). The new file gets the permissions a plain
/// create would give (0666 less the umask), or the replaced file's own.
pub fn write_atomically<E: From<io::Error>>(path: &Path, fill: impl FnOnce(&mut BufWriter<&File>) -> Result<(), E>) -> Result<(), E> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy());
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".partial");
    match std::fs::metadata(path) {
        Ok(meta) if meta.is_dir() => return Err(io::Error::new(io::ErrorKind::IsADirectory, "it is a directory").into()),
        Ok(meta) => {
            builder.permissions(meta.permissions());
        }
        Err(_) => {
            #[cfg(unix)]
            builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        }
    }
    // tempfile's error names the temporary `.NAME.XXXXXX.partial`, which the user never named.
    let temp = builder.tempfile_in(dir).map_err(|e| {
        let why = if dir.is_dir() { io::Error::from(e.kind()).to_string() } else { "the folder does not exist".into() };
        io::Error::new(e.kind(), format!("cannot create a file in {}: {why}", dir.display()))
    })?;
    {
        let mut writer = BufWriter::new(temp.as_file());
        fill(&mut writer)?;
        writer.flush()?;
    }
    // On disk before the rename, so that a power cut cannot leave a renamed empty file.
    temp.as_file().sync_all()?;
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// [`write_atomically`] for bytes already in memory.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomically(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("shadecut-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_replaces_the_file_whole_and_leaves_no_temporary() {
        let dir = scratch("replace");
        let path = dir.join("out.txt");
        std::fs::write(&path, "old").unwrap();
        write_bytes_atomically(&path, b"new content").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new content");
        assert_eq!(entries(&dir), ["out.txt"]);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_removes_the_temporary() {
        let dir = scratch("fail");
        let path = dir.join("out.txt");
        std::fs::write(&path, "old").unwrap();
        let result: io::Result<()> = write_atomically(&path, |w| {
            w.write_all(b"half of it")?;
            Err(io::Error::other("the encoder failed"))
        });
        assert!(result.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&dir), ["out.txt"]);
    }

    #[test]
    fn a_missing_folder_is_named_not_the_temporary() {
        let dir = scratch("missing");
        let e = write_bytes_atomically(&dir.join("no-such/out.txt"), b"x").unwrap_err();
        let message = e.to_string();
        assert!(message.contains("no-such") && message.contains("does not exist") && !message.contains(".partial"), "{message}");
    }

    #[test]
    fn a_directory_is_not_replaced() {
        let dir = scratch("dir");
        let target = dir.join("sub");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("keep"), "x").unwrap();
        let e = write_bytes_atomically(&target, b"data").unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        assert_eq!(std::fs::read(target.join("keep")).unwrap(), b"x");
    }

    #[cfg(unix)]
    #[test]
    fn the_replaced_file_keeps_its_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("perm");
        let path = dir.join("out.txt");
        std::fs::write(&path, "old").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_bytes_atomically(&path, b"new").unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o640);
        // A new file is not left owner-only (tempfile's default): group and others can read it
        // unless the umask says otherwise, as with a plain create.
        let fresh = dir.join("fresh.txt");
        write_bytes_atomically(&fresh, b"x").unwrap();
        let plain = dir.join("plain.txt");
        std::fs::write(&plain, "x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&fresh), mode(&plain));
    }
}
