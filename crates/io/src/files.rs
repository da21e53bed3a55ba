//! The file system as an adversary sees it: files that are not regular files (a FIFO blocks a
//! reader forever), two processes writing one directory, and disks that fill up.

use crate::IoError;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Checks that `path` is a regular file (following symlinks) before anything opens it: a FIFO
/// would block the open forever, a directory or device is never a stresslet file.
///
/// # Errors
/// [`IoError::Format`] naming the path and what it is instead; [`IoError::Os`] if it cannot be
/// inspected (missing, no permission).
pub fn regular_file(path: &Path) -> Result<(), IoError> {
    let m = std::fs::metadata(path).map_err(|source| IoError::Os {
        path: path.display().to_string(),
        source,
    })?;
    if m.is_file() {
        return Ok(());
    }
    let what = kind_of(&m);
    Err(IoError::Format {
        path: path.display().to_string(),
        message: format!("is {what}, not a regular file"),
    })
}

/// What a non-regular file is, in words.
pub fn kind_of(m: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = m.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else {
        "not a regular file"
    }
}

/// The name of the lock file stresslet keeps in every directory it writes into.
pub const LOCK_FILE: &str = ".stresslet.lock";

/// An exclusive lock on an output directory, held until dropped. Every command that writes a
/// run or sweep directory takes it before it truncates, removes or creates anything there, so
/// a second writer is refused instead of destroying the first one's files.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    path: PathBuf,
}

impl DirLock {
    /// Locks `dir` (which must exist), writing this process's id into the lock file.
    ///
    /// # Errors
    /// [`IoError::Locked`] if another process holds it; [`IoError::Os`] if the lock file
    /// cannot be created (a read-only directory, a name too long, …).
    pub fn acquire(dir: &Path) -> Result<DirLock, IoError> {
        let path = dir.join(LOCK_FILE);
        let os = |source| IoError::Os {
            path: path.display().to_string(),
            source,
        };
        if let Ok(m) = std::fs::symlink_metadata(&path) {
            if !m.is_file() {
                return Err(IoError::Format {
                    path: path.display().to_string(),
                    message: format!("is {}, not a lock file", kind_of(&m)),
                });
            }
        }
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(os)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                return Err(IoError::Locked {
                    path: dir.display().to_string(),
                    holder: holder.trim().to_string(),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(os(e)),
        }
        file.set_len(0).map_err(os)?;
        writeln!(file, "pid {}", std::process::id()).map_err(os)?;
        Ok(DirLock { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Bytes free to this process on the file system holding `path`, if the system says.
pub fn free_space(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::zeroed();
    // SAFETY: `c` is a valid NUL-terminated path and `st` is a writable statvfs buffer.
    let rc = unsafe { libc::statvfs(c.as_ptr(), st.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs returned 0, so it filled the buffer.
    let st = unsafe { st.assume_init() };
    // the field types differ between platforms (u32 on some 32-bit targets)
    #[allow(clippy::unnecessary_cast)]
    Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

/// Refuses a write of `bytes` into the directory `dir` when fewer than `bytes + reserve` bytes
/// are free, so a full disk stops a run before libhdf5 half-writes anything.
///
/// # Errors
/// [`IoError::DiskFull`] with the numbers.
pub fn ensure_space(dir: &Path, bytes: u64, reserve: u64) -> Result<(), IoError> {
    let Some(free) = free_space(dir) else {
        return Ok(());
    };
    let need = bytes.saturating_add(reserve);
    if free < need {
        return Err(IoError::DiskFull {
            path: dir.display().to_string(),
            free,
            need,
        });
    }
    Ok(())
}

/// Bytes in words (`1.5 MiB`).
pub fn human_bytes(b: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} B")
    } else {
        format!("{v:.1} {}", units[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_one_directory_is_refused_until_the_first_is_dropped() {
        let d = tempfile::tempdir().expect("tempdir");
        let a = DirLock::acquire(d.path()).expect("first lock");
        match DirLock::acquire(d.path()) {
            Err(IoError::Locked { holder, .. }) => {
                assert_eq!(holder, format!("pid {}", std::process::id()))
            }
            other => panic!("second lock: {other:?}"),
        }
        drop(a);
        DirLock::acquire(d.path()).expect("lock after release");
    }

    #[test]
    fn fifos_and_directories_are_not_regular_files() {
        let d = tempfile::tempdir().expect("tempdir");
        let fifo = d.path().join("pipe");
        let c = std::ffi::CString::new(fifo.to_str().expect("utf8")).expect("cstr");
        // SAFETY: a valid path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let msg = regular_file(&fifo).expect_err("fifo").to_string();
        assert!(msg.contains("FIFO"), "{msg}");
        assert!(regular_file(d.path())
            .expect_err("dir")
            .to_string()
            .contains("directory"));
        let f = d.path().join("f");
        std::fs::write(&f, "x").expect("write");
        regular_file(&f).expect("regular");
    }

    #[test]
    fn space_checks_compare_free_bytes_with_the_need() {
        let d = tempfile::tempdir().expect("tempdir");
        let free = free_space(d.path()).expect("statvfs");
        assert!(free > 0);
        ensure_space(d.path(), 0, 0).expect("nothing needed");
        assert!(matches!(
            ensure_space(d.path(), free, u64::MAX),
            Err(IoError::DiskFull { .. })
        ));
        assert_eq!(human_bytes(1536), "1.5 KiB");
        assert_eq!(human_bytes(12), "12 B");
    }
}
