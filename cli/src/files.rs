//! Files the engine writes: atomic writes (temporary file in the same folder, fsync, rename),
//! so that a crash or `kill -9` never leaves a half-written state file.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// How long a temporary file of ours must be untouched before a later write to the same
/// target takes it for the leftover of an interrupted write and removes it (sooner when the
/// process named in it is gone).
pub const STALE_TEMP_S: u64 = 60;

fn temp_prefix(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    format!(".{name}.copaint-tmp-")
}

/// Whether the writer named in a temporary's name (`PREFIX<pid>-…`) is known to be gone.
fn writer_gone(name: &str, prefix: &str) -> bool {
    let pid = name
        .strip_prefix(prefix)
        .and_then(|r| r.split('-').next())
        .and_then(|p| p.parse::<u32>().ok());
    let proc_fs = Path::new("/proc/self").exists();
    match pid {
        Some(pid) if proc_fs => {
            pid != std::process::id() && !Path::new("/proc").join(pid.to_string()).exists()
        }
        _ => false,
    }
}

/// Removes the temporary files of interrupted writes to `path` (ours by their name, untouched
/// for [`STALE_TEMP_S`] or left by a process that is gone); returns how many.
fn clean_stale_temps(dir: &Path, path: &Path) -> usize {
    let prefix = temp_prefix(path);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let stale = std::time::Duration::from_secs(STALE_TEMP_S);
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = name.starts_with(&prefix);
        let old = writer_gone(&name, &prefix)
            || e.metadata()
                .ok()
                .filter(std::fs::Metadata::is_file)
                .and_then(|m| m.modified().ok())
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age >= stale);
        if ours && old && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder is written,
/// flushed to disk and renamed over `path`; the folder is synced afterwards. Only a regular
/// file is ever replaced (a device, FIFO, folder or symbolic link is refused, see
/// [`check_target`]); an existing file keeps its permissions, a new one gets the usual
/// `0666` less the umask; leftovers of interrupted writes to `path` are removed.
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
    check_target(path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    clean_stale_temps(dir, path);
    let existing = std::fs::metadata(path).ok().map(|m| m.permissions());
    let prefix = format!("{}{}-", temp_prefix(path), std::process::id());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // The mode given at creation is reduced by the umask, as for any new file.
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder
        .tempfile_in(dir)
        .map_err(|e| Error::io("creating a temporary file in", dir, e))?;
    if let Some(perm) = existing {
        tmp.as_file()
            .set_permissions(perm)
            .map_err(|e| Error::io("keeping the permissions of", path, e))?;
    }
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

    /// A symbolic link, a FIFO or a device is never replaced.
    #[cfg(unix)]
    #[test]
    fn only_regular_files_are_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.json");
        std::fs::write(&target, b"keep").unwrap();
        let link = dir.path().join("link.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_atomic(&link, b"new").unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&target).unwrap(), b"keep");
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            assert!(write_atomic(&fifo, b"x").is_err());
            assert!(!std::fs::symlink_metadata(&fifo).unwrap().is_file());
        }
        let e = write_atomic(Path::new("/dev/null"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
        assert_eq!(n_entries(dir.path()), 3, "nothing left behind");
    }

    fn n_entries(dir: &Path) -> usize {
        std::fs::read_dir(dir).unwrap().count()
    }

    /// An existing file keeps its mode; a new one is not private to its owner (0666 less
    /// the umask: the test process's umask is at most 077).
    #[cfg(unix)]
    #[test]
    fn modes_are_kept_and_new_files_follow_the_umask() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("shared.csv");
        std::fs::write(&p, b"a").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&p, b"b").unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
        let fresh = dir.path().join("fresh.csv");
        // The umask as the shell reports it.
        let umask = std::process::Command::new("sh")
            .args(["-c", "umask"])
            .output()
            .ok()
            .and_then(|o| u32::from_str_radix(String::from_utf8_lossy(&o.stdout).trim(), 8).ok())
            .unwrap_or(0o022);
        write_atomic(&fresh, b"c").unwrap();
        let mode = std::fs::metadata(&fresh).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o666 & !umask, "umask {umask:o}");
    }

    /// The leftovers of writes killed before their rename are removed by the next write to
    /// the same target; a fresh one (a write under way) is left alone.
    #[test]
    fn stale_temporaries_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.json");
        let old = dir.path().join(".s.json.copaint-tmp-killed");
        let fresh = dir.path().join(".s.json.copaint-tmp-busy");
        // Named by a process that no longer runs (pid beyond Linux's pid_max): stale at once.
        let orphan = dir.path().join(".s.json.copaint-tmp-4194305-x");
        std::fs::write(&orphan, b"partial").unwrap();
        let other = dir.path().join(".t.json.copaint-tmp-x");
        for f in [&old, &fresh, &other] {
            std::fs::write(f, b"partial").unwrap();
        }
        let long_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
        for f in [&old, &other] {
            std::fs::File::options()
                .write(true)
                .open(f)
                .unwrap()
                .set_modified(long_ago)
                .unwrap();
        }
        write_atomic(&p, b"{}").unwrap();
        assert!(!old.exists(), "stale temporary left");
        if Path::new("/proc/self").exists() {
            assert!(!orphan.exists(), "a dead writer's temporary left");
        }
        assert!(fresh.exists() && other.exists());
    }
}
