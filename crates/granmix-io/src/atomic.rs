//! Atomic file replacement, the one way granmix writes a whole file: the content goes to a
//! temporary file in the target's folder, which is flushed to disk (fsync), renamed over the
//! target, and the folder is flushed so that the rename itself survives a power cut. A reader,
//! a killed run or a full disk therefore sees either the old file or the whole new one, never a
//! truncated file; on any failure the temporary is removed and the target left as it was.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("granmix-atomic-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("report.md");
//! granmix_io::atomic::write(&path, "# Report\n").unwrap();
//! granmix_io::atomic::write_with(&path, |w| {
//!     use std::io::Write;
//!     writeln!(w, "# Report, again")
//! })
//! .unwrap();
//! assert_eq!(std::fs::read_to_string(&path).unwrap(), "# Report, again\n");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A file that could not be written; the target keeps its old content (or stays absent).
#[derive(Debug)]
pub struct AtomicWriteError {
    /// The file that was to be written.
    pub path: PathBuf,
    /// What failed.
    pub source: std::io::Error,
}

impl std::fmt::Display for AtomicWriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: cannot write ({})", self.path.display(), self.source)
    }
}

impl std::error::Error for AtomicWriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// Replaces `path` with `contents` atomically.
pub fn write(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), AtomicWriteError> {
    write_with(path, |w| w.write_all(contents.as_ref()))
}

/// Replaces `path` atomically with what `fill` writes into the (buffered) temporary file. An
/// error from `fill` leaves `path` untouched and removes the temporary.
pub fn write_with<F>(path: &Path, fill: F) -> Result<(), AtomicWriteError>
where
    F: FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
{
    let fail = |source: std::io::Error| AtomicWriteError { path: path.to_path_buf(), source };
    let tmp = temporary_path(path).map_err(fail)?;
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    sync_folder(path).map_err(fail)
}

/// A temporary file name beside `path`, distinct for every write of this process, so that two
/// threads replacing the same file do not share a temporary.
fn temporary_path(path: &Path) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| std::io::Error::other("the path names no file"))?;
    let mut tmp = std::ffi::OsString::from(".");
    tmp.push(name);
    tmp.push(format!(".{}.{}.tmp", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    Ok(path.with_file_name(tmp))
}

/// Flushes the folder of `path`, which makes a rename in it durable.
fn sync_folder(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        // Folders cannot be opened for an fsync here; the rename is as durable as it gets.
        let _ = path;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("granmix-io-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = folder("replace");
        let path = dir.join("a.bin");
        write(&path, [0u8, 159, 146, 150]).unwrap();
        write(&path, [7u8, 8]).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), [7, 8]);
        assert_eq!(entries(&dir), ["a.bin"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failing_writer_leaves_the_target_untouched_and_no_temporary() {
        let dir = folder("fail");
        let path = dir.join("report.md");
        write(&path, "old\n").unwrap();
        let e = write_with(&path, |w| {
            w.write_all(b"half of the new")?;
            Err(std::io::Error::other("the figures ran out"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("report.md") && e.to_string().contains("the figures ran out"), "{e}");
        assert_eq!(e.path, path);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        assert_eq!(entries(&dir), ["report.md"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_folder_is_named_in_the_error() {
        let dir = folder("missing");
        let e = write(&dir.join("no-such-folder").join("b.txt"), "x").unwrap_err();
        assert!(e.to_string().contains("no-such-folder/b.txt") && e.to_string().contains("cannot write"), "{e}");
        assert!(entries(&dir).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
