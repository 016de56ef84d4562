//! Writing files so that none is ever lost or left half written: every file
//! the project writes (CSV, JSON weights, figures) goes through
//! [`write_atomic`], which writes a temporary file next to the final one,
//! flushes and syncs it, and only then renames it over the final name. A
//! full disk, a failing device or a kill mid-write leaves the final name
//! as it was (absent, or the previous complete file), and the error names
//! the file.

use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writing a file failed: which file, and why.
#[derive(Debug)]
pub struct FileError {
    /// The file (or folder) that could not be written.
    pub path: PathBuf,
    /// The operating system's reason.
    pub source: io::Error,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot write {}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for FileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// Writes the file `path` with `write`, atomically: the bytes go to a
/// temporary file in the same folder, which is flushed, synced to the disk
/// and renamed over `path` (and on Unix the folder is synced, so that the
/// rename survives a crash). If anything fails, `path` is untouched, the
/// temporary file is removed, and the error names `path`.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), FileError> {
    let error = |source| FileError {
        path: path.to_owned(),
        source,
    };
    let (tmp, file) = create_temporary(path).map_err(error)?;
    let written = fill(file, write).and_then(|()| fs::rename(&tmp, path));
    if let Err(e) = written {
        // Best effort: the write already failed, and that error is the one to report.
        let _ = fs::remove_file(&tmp);
        return Err(error(e));
    }
    sync_folder(path).map_err(error)
}

/// Checks that files can be created in the folder `dir` (by creating and
/// removing a temporary file there), so that a run can refuse to start
/// rather than fail after its work.
pub fn check_writable(dir: &Path) -> Result<(), FileError> {
    let probe = dir.join("write-check");
    let (tmp, file) = create_temporary(&probe).map_err(|source| FileError {
        path: dir.to_owned(),
        source,
    })?;
    drop(file);
    fs::remove_file(&tmp).map_err(|source| FileError { path: tmp, source })
}

/// Distinguishes the temporary files of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Creates a new, hidden temporary file next to `path`:
/// `.<name>.<pid>-<k>.tmp`, never an existing file.
fn create_temporary(path: &Path) -> io::Result<(PathBuf, File)> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"))?;
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = path.with_file_name(format!(
        ".{}.{}-{k}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
    Ok((tmp, file))
}

/// Writes through a buffer into `file`, flushes the buffer and syncs the
/// file to the disk; every error of the three is returned.
fn fill(file: File, write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    let mut out = BufWriter::new(file);
    write(&mut out)?;
    let file = out.into_inner().map_err(io::IntoInnerError::into_error)?;
    file.sync_all()
}

/// Syncs the folder holding `path`, which makes a rename into it durable.
#[cfg(unix)]
fn sync_folder(path: &Path) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    File::open(dir)?.sync_all()
}

/// Folders cannot be opened and synced on this platform; the rename is
/// as durable as the file system makes it.
#[cfg(not(unix))]
fn sync_folder(_path: &Path) -> io::Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// A fresh, empty folder for one test.
    fn folder(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("modia-files-{}-{test}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_the_whole_file_and_leaves_no_temporary() {
        let dir = folder("whole");
        let path = dir.join("a.csv");
        write_atomic(&path, |w| {
            (0..10_000).try_for_each(|k| writeln!(w, "{k},{}", 2 * k))
        })
        .unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 10_000);
        assert_eq!(text.lines().last(), Some("9999,19998"));
        assert_eq!(names(&dir), ["a.csv"]);
        // Overwriting replaces the whole file.
        write_atomic(&path, |w| w.write_all(b"new\n")).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new\n");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failing_writer_leaves_the_old_file_and_no_temporary() {
        let dir = folder("failing");
        let path = dir.join("theta.json");
        fs::write(&path, "old").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(&[b'x'; 100_000])?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(err.path, path);
        assert_eq!(
            err.to_string(),
            format!("cannot write {}: disk full", path.display())
        );
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(names(&dir), ["theta.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_folder_is_an_error_naming_the_file() {
        let dir = folder("missing");
        let path = dir.join("no-such-folder").join("p1.csv");
        let err = write_atomic(&path, |w| w.write_all(b"t\n")).unwrap_err();
        assert_eq!(err.path, path);
        assert_eq!(err.source.kind(), io::ErrorKind::NotFound);
        assert!(err.to_string().contains("no-such-folder/p1.csv"), "{err}");
        assert!(names(&dir).is_empty());
        let err = check_writable(&dir.join("no-such-folder")).unwrap_err();
        assert_eq!(err.path, dir.join("no-such-folder"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_under_the_final_name_is_an_error_and_stays() {
        let dir = folder("folder");
        let path = dir.join("track.svg");
        fs::create_dir(&path).unwrap();
        let err = write_atomic(&path, |w| w.write_all(b"<svg/>")).unwrap_err();
        assert_eq!(err.path, path);
        assert!(path.is_dir());
        assert_eq!(names(&dir), ["track.svg"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn check_writable_leaves_the_folder_as_it_was() {
        let dir = folder("check");
        check_writable(&dir).unwrap();
        assert!(names(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    /// The failure the project had: a `BufWriter` dropped without `flush`
    /// loses the device's error. `fill` (the body of [`write_atomic`])
    /// reports it.
    #[cfg(target_os = "linux")]
    #[test]
    fn the_error_of_the_last_buffered_bytes_is_reported() {
        let full = || OpenOptions::new().write(true).open("/dev/full").unwrap();
        // What the binary did: the write "succeeds", the error is dropped.
        let mut lossy = BufWriter::new(full());
        assert!(lossy.write_all(b"1,2,3\n").is_ok());
        drop(lossy);
        // What `write_atomic` does with the file it writes.
        let err = fill(full(), |w| w.write_all(b"1,2,3\n")).unwrap_err();
        assert_eq!(err.raw_os_error(), Some(28), "{err}"); // ENOSPC
    }
}
