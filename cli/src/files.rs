//! Files the engine writes: atomic writes (temporary file in the same folder, fsync, rename),
//! so that a crash or `kill -9` never leaves a half-written state file.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder is written,
/// flushed to disk and renamed over `path`; the folder is synced afterwards.
///
/// # Examples
/// ```
/// let dir = tempfile::tempdir()?;
/// let p = dir.path().join("state.json");
/// copaint::files::write_atomic(&p, b"{}")?;
/// assert_eq!(std::fs::read(&p)?, b"{}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .map_err(|e| Error::io("creating a temporary file in", dir, e))?;
    tmp.write_all(bytes)
        .map_err(|e| Error::io("writing", path, e))?;
    tmp.as_file()
        .sync_all()
        .map_err(|e| Error::io("syncing", path, e))?;
    tmp.persist(path)
        .map_err(|e| Error::io("renaming a temporary file over", path, e.error))?;
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Refuses an output path that is one of the inputs (it would destroy the input).
///
/// # Examples
/// ```
/// use std::path::Path;
/// let dir = tempfile::tempdir()?;
/// let a = dir.path().join("a.csv");
/// std::fs::write(&a, "t\n0\n")?;
/// assert!(copaint::files::check_output(&a, &[a.as_path()]).is_err());
/// assert!(copaint::files::check_output(&dir.path().join("b.csv"), &[a.as_path()]).is_ok());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn check_output(out: &Path, inputs: &[&Path]) -> Result<()> {
    let canon = |p: &Path| std::fs::canonicalize(p).ok();
    let Some(o) = canon(out) else {
        return Ok(());
    };
    for i in inputs {
        if canon(i).is_some_and(|c| c == o) {
            return Err(Error::invalid(
                "-o",
                out.display(),
                format!("is the input {}: choose another output file", i.display()),
            ));
        }
    }
    Ok(())
}

/// An exclusive lock on a state file or a session folder, held until dropped: a lock file
/// beside it (`.NAME.lock`, or `DIR/.lock` for a folder) locked with the operating system's
/// advisory lock and holding the owner's process id. A second writer gets
/// [`Error::Locked`] naming that process, and changes nothing.
///
/// # Examples
/// ```
/// let dir = tempfile::tempdir()?;
/// let state = dir.path().join("s.json");
/// let held = copaint::files::Lock::acquire(&state)?;
/// let again = copaint::files::Lock::acquire(&state);
/// assert!(matches!(again, Err(copaint::Error::Locked { pid, .. }) if pid == std::process::id()));
/// drop(held);
/// assert!(copaint::files::Lock::acquire(&state).is_ok());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Lock {
    _file: std::fs::File,
}

impl Lock {
    /// Locks `target` (a file, which need not exist yet, or an existing folder).
    pub fn acquire(target: &Path) -> Result<Lock> {
        use std::io::{Read, Seek};
        let lock_path = if target.is_dir() {
            target.join(".lock")
        } else {
            let name = target
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            target.with_file_name(format!(".{name}.lock"))
        };
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(|e| Error::io("opening the lock", &lock_path, e))?;
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(Error::Locked {
                    path: target.to_path_buf(),
                    pid: text.trim().parse().unwrap_or(0),
                });
            }
            Err(fs4::TryLockError::Error(e)) => return Err(Error::io("locking", &lock_path, e)),
        }
        let pid = std::process::id().to_string();
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(pid.as_bytes()))
            .and_then(|()| file.flush())
            .map_err(|e| Error::io("writing", &lock_path, e))?;
        Ok(Lock { _file: file })
    }
}

/// Checks that `path` can be the target of [`write_atomic`]: its folder exists, and it is
/// a regular file or does not exist yet.
pub fn check_target(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(Error::invalid(
            "output",
            path.display(),
            format!("its folder {} does not exist", dir.display()),
        ));
    }
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => Err(Error::invalid(
            "output",
            path.display(),
            "is not a regular file (a device, FIFO, folder or symbolic link): it is never replaced",
        )),
        _ => Ok(()),
    }
}

/// Creates `dir` and its parents.
pub fn create_dir_all(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io("creating", dir, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_content_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("state.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let n = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(n, 1, "temporary files left behind");
    }
}
