//! Output files that appear complete or not at all: written under a temporary name in the
//! destination's directory and renamed over it when finished.

use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::OutputError;

/// A file being written. Until [`commit`](Self::commit) it lives under a hidden temporary name
/// beside `path`; dropping it uncommitted (an I/O error, a panic) removes that temporary file,
/// so the destination is never a partial file.
pub struct AtomicFile {
    path: PathBuf,
    out: BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// Creates the temporary file beside `path`: fails now, before any work, when the
    /// directory does not exist or cannot be written.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] naming `path`.
    pub fn create(path: &Path) -> Result<Self, OutputError> {
        let dir = directory(path);
        let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        let file = builder(&format!(".{name}."), ".part").tempfile_in(dir).map_err(|e| OutputError::io(path, e))?;
        Ok(Self { path: path.to_owned(), out: BufWriter::with_capacity(1 << 16, file) })
    }

    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `bytes`.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] naming the destination.
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), OutputError> {
        self.out.write_all(bytes).map_err(|e| OutputError::io(&self.path, e))
    }

    /// Overwrites the bytes at `offset` (inside what was written) with `bytes`, then returns
    /// to the end.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] naming the destination.
    pub fn patch(&mut self, offset: u64, bytes: &[u8]) -> Result<(), OutputError> {
        let io = |e: io::Error| OutputError::io(&self.path, e);
        self.out.flush().map_err(io)?;
        let file: &mut File = self.out.get_mut().as_file_mut();
        file.seek(SeekFrom::Start(offset)).map_err(io)?;
        file.write_all(bytes).map_err(io)?;
        file.seek(SeekFrom::End(0)).map_err(io)?;
        Ok(())
    }

    /// Flushes the file and renames it to its destination (replacing any file there).
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] naming the destination; the temporary file is removed.
    pub fn commit(self) -> Result<PathBuf, OutputError> {
        let path = self.path;
        let file = self.out.into_inner().map_err(|e| OutputError::io(&path, e.into_error()))?;
        file.as_file().sync_data().map_err(|e| OutputError::io(&path, e))?;
        file.persist(&path).map_err(|e| OutputError::io(&path, e.error))?;
        Ok(path)
    }
}

/// A temporary file builder whose files get the permissions of a plain new file (`0o666` less
/// the umask on Unix), not the private `0o600` of temporary files: they become the outputs.
pub(crate) fn builder<'a>(prefix: &'a str, suffix: &'a str) -> tempfile::Builder<'a, 'a> {
    let mut b = tempfile::Builder::new();
    b.prefix(prefix).suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b
}

/// `path` with its directory resolved (symbolic links, `..`), for comparing outputs with
/// inputs and with each other; `None` when the directory does not exist.
pub fn resolved(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    Some(std::fs::canonicalize(directory(path)).ok()?.join(path.file_name()?))
}

/// The directory `path` is in (`.` for a bare file name).
fn directory(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Writes `path` through a drawing library that writes to a path of its own: `draw` writes a
/// temporary file beside `path` (its name ends in `suffix`, which the library reads the format
/// from), which is then renamed into place; on any error it is removed.
///
/// # Errors
///
/// [`OutputError::Io`], or [`OutputError::Plot`] with `draw`'s message.
pub(crate) fn render(
    path: &Path,
    suffix: &str,
    draw: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<PathBuf, OutputError> {
    let tmp = builder(".motes-picture.", suffix).tempfile_in(directory(path)).map_err(|e| OutputError::io(path, e))?;
    draw(tmp.path()).map_err(|message| OutputError::Plot { path: path.to_owned(), message })?;
    tmp.persist(path).map_err(|e| OutputError::io(path, e.error))?;
    Ok(path.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_appears_until_commit_and_a_dropped_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write(b"hello 0000 world").unwrap();
        f.patch(6, b"1234").unwrap();
        f.write(b"!").unwrap();
        assert!(!path.exists());
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "hello 1234 world!");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_ne!(mode & 0o044, 0, "readable by others unless the umask says not: {mode:o}");
        }

        let other = dir.path().join("b.txt");
        let mut g = AtomicFile::create(&other).unwrap();
        g.write(b"partial").unwrap();
        drop(g);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("a.txt")]);
    }

    #[test]
    fn a_missing_directory_fails_at_create() {
        let e = AtomicFile::create(Path::new("/nonexistent-motes-dir/x.csv")).err().unwrap();
        assert!(e.to_string().contains("/nonexistent-motes-dir/x.csv"), "{e}");
    }
}
