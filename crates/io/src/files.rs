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
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(os)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(IoError::Locked {
                    path: dir.display().to_string(),
                    holder: lock_holder(dir).unwrap_or_else(|| "pid unknown".into()),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(os(e)),
        }
        // the pid is written over the old one, then the file cut to it: never empty, so a
        // process refused a moment after the lock was taken reads a pid (truncating first
        // left a window where it read an empty holder)
        use std::os::unix::fs::FileExt;
        let line = format!("pid {}\n", std::process::id());
        file.write_all_at(line.as_bytes(), 0).map_err(os)?;
        file.set_len(line.len() as u64).map_err(os)?;
        Ok(DirLock { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Who holds `dir`'s lock, as its lock file says (`pid 1234`), if a process holds it now.
pub fn lock_holder(dir: &Path) -> Option<String> {
    let path = dir.join(LOCK_FILE);
    let file = File::open(&path).ok()?;
    if file.try_lock_shared().is_ok() {
        // nobody holds it: the pid in the file is a past writer's
        return None;
    }
    // the holder writes its pid right after it takes the lock: wait a moment for it
    for _ in 0..50 {
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        let first = text.lines().next().unwrap_or("").trim().to_string();
        if !first.is_empty() {
            return Some(first);
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    None
}

/// The name of the space a run holds on its disk for its last words (see [`Reserve`]).
pub const RESERVE_FILE: &str = ".stresslet.reserve";

/// Disk space held by a run for what it must write when it stops: the last good state, a
/// checkpoint, the run file's status and `summary.json`. A check of the free space before each
/// append is not enough: another process can fill the disk to 0 B between two appends, and the
/// run was then left saying `running` with no summary. The space is a real file
/// (`DIR/.stresslet.reserve`, its blocks allocated), removed when the run stops, which gives its
/// blocks back for those last writes.
#[derive(Debug)]
pub struct Reserve {
    path: Option<PathBuf>,
}

impl Reserve {
    /// Holds `bytes` in `dir`. `None` when the space cannot be had (the disk is already too
    /// full: the run's own free-space checks then refuse its appends instead).
    pub fn hold(dir: &Path, bytes: u64) -> Option<Reserve> {
        use std::os::unix::io::AsRawFd;
        let path = dir.join(RESERVE_FILE);
        let file = File::create(&path).ok()?;
        let len = libc::off_t::try_from(bytes).ok()?;
        // SAFETY: a valid open descriptor and a non-negative range.
        let rc = unsafe { libc::posix_fallocate(file.as_raw_fd(), 0, len) };
        let held = rc == 0 || {
            // file systems without fallocate: write the bytes
            let zeros = vec![0u8; 1 << 16];
            let mut f = &file;
            let mut left = bytes;
            let mut ok = true;
            while left > 0 && ok {
                let n = left.min(zeros.len() as u64) as usize;
                ok = f.write_all(&zeros[..n]).is_ok();
                left -= n as u64;
            }
            ok && file.sync_all().is_ok()
        };
        if !held {
            drop(file);
            let _ = std::fs::remove_file(&path);
            return None;
        }
        Some(Reserve { path: Some(path) })
    }

    /// Gives the space back (before the last writes).
    pub fn release(&mut self) {
        if let Some(p) = self.path.take() {
            let _ = std::fs::remove_file(p);
        }
    }

    /// Whether the space is still held.
    pub fn held(&self) -> bool {
        self.path.is_some()
    }
}

impl Drop for Reserve {
    fn drop(&mut self) {
        self.release();
    }
}

/// The temporary name a product is written under before it is renamed into place:
/// `name.ext` → `name.ext.tmp` (beside it, so the rename stays on one file system).
pub fn tmp_name(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(std::ffi::OsStr::to_os_string)
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` all or nothing: into [`tmp_name`], synced, renamed over `path`, and
/// the directory synced. On any failure (a full disk among them) the temporary file is
/// removed and `path` keeps what it held before.
///
/// # Errors
/// [`IoError::Os`] naming `path` and the operating system's reason.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = tmp_name(path);
    let written = (|| -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })()
    .and_then(|()| std::fs::rename(&tmp, path));
    if let Err(source) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(IoError::Os {
            path: path.display().to_string(),
            source,
        });
    }
    sync_dir(path);
    Ok(())
}

/// Several products written all or none: each is staged under its temporary name (synced),
/// and only when every one is complete are they renamed into place. A failure removes every
/// staged file and leaves the products as they were (the old set, or none).
#[derive(Debug, Default)]
pub struct Staged {
    files: Vec<(PathBuf, PathBuf)>,
}

impl Staged {
    /// Nothing staged yet.
    pub fn new() -> Self {
        Staged::default()
    }

    /// Stages `bytes` for `path` (written to [`tmp_name`] and synced).
    ///
    /// # Errors
    /// [`IoError::Os`] naming `path`; what was staged before is removed.
    pub fn bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<(), IoError> {
        let tmp = tmp_name(path);
        let written = (|| -> std::io::Result<()> {
            let mut f = File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()
        })();
        self.files.push((tmp, path.to_path_buf()));
        written.map_err(|source| {
            self.abandon();
            IoError::Os {
                path: path.display().to_string(),
                source,
            }
        })
    }

    /// Stages a file that `write` writes to the name it is given (a picture drawn by
    /// [`crate::plot`], which picks its format from the extension: `branch.png` is drawn as
    /// `branch.staged.png`).
    ///
    /// # Errors
    /// `write`'s error; what was staged before is removed.
    pub fn with(
        &mut self,
        path: &Path,
        write: impl FnOnce(&Path) -> Result<(), IoError>,
    ) -> Result<(), IoError> {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = path
            .extension()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!("{stem}.staged.{ext}"));
        self.files.push((tmp.clone(), path.to_path_buf()));
        write(&tmp).map_err(|e| {
            self.abandon();
            // the product's own name in the message, not its staged one
            e.for_picture(path)
        })
    }

    /// Renames every staged file into place.
    ///
    /// # Errors
    /// [`IoError::Os`] if a rename fails (the staged files left are removed).
    pub fn commit(mut self) -> Result<(), IoError> {
        for (tmp, path) in std::mem::take(&mut self.files) {
            if let Err(source) = std::fs::rename(&tmp, &path) {
                self.abandon();
                let _ = std::fs::remove_file(&tmp);
                return Err(IoError::Os {
                    path: path.display().to_string(),
                    source,
                });
            }
            sync_dir(&path);
        }
        Ok(())
    }

    fn abandon(&mut self) {
        for (tmp, _) in self.files.drain(..) {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        self.abandon();
    }
}

/// Makes a rename into `path`'s directory durable (best effort).
pub(crate) fn sync_dir(path: &Path) {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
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
    fn staged_products_appear_together_or_not_at_all() {
        let d = tempfile::tempdir().expect("tempdir");
        let (a, b) = (d.path().join("a.csv"), d.path().join("b.h5"));
        std::fs::write(&a, "old a").expect("write");
        std::fs::write(&b, "old b").expect("write");
        // a second product that fails: the first is not renamed, nothing staged is left
        let mut st = Staged::new();
        st.bytes(&a, b"new a").expect("stage a");
        let failed = st.with(&b, |_| {
            Err(IoError::Plot {
                path: "b".into(),
                message: "cannot write the image: No space left on device".into(),
            })
        });
        let e = failed.expect_err("b fails");
        assert!(e.to_string().contains("b.h5"), "the product's name: {e}");
        assert!(e.is_disk_full());
        drop(st);
        assert_eq!(std::fs::read_to_string(&a).expect("a"), "old a");
        assert_eq!(std::fs::read_to_string(&b).expect("b"), "old b");
        let names: Vec<String> = std::fs::read_dir(d.path())
            .expect("dir")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        // both complete: both renamed
        let mut st = Staged::new();
        st.bytes(&a, b"new a").expect("stage a");
        st.with(&b, |p| {
            std::fs::write(p, "new b").map_err(|source| IoError::Os {
                path: p.display().to_string(),
                source,
            })
        })
        .expect("stage b");
        st.commit().expect("commit");
        assert_eq!(std::fs::read_to_string(&a).expect("a"), "new a");
        assert_eq!(std::fs::read_to_string(&b).expect("b"), "new b");
    }

    #[test]
    fn a_lock_holder_is_never_read_empty_while_locks_come_and_go() {
        let d = tempfile::tempdir().expect("tempdir");
        let dir = d.path().to_path_buf();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (dir2, stop2) = (dir.clone(), stop.clone());
        let taker = std::thread::spawn(move || {
            while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                if let Ok(l) = DirLock::acquire(&dir2) {
                    drop(l);
                }
            }
        });
        let mut refused = 0;
        for _ in 0..3000 {
            if let Err(IoError::Locked { holder, .. }) = DirLock::acquire(&dir) {
                refused += 1;
                assert!(holder.starts_with("pid "), "holder {holder:?}");
            }
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        taker.join().expect("taker");
        assert!(refused > 0, "the race was never met");
    }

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
