//! What the adversarial passes' tests share: the binary under test (this build's, or
//! `STRESSLET_UNDER_TEST`, to show that each test fails on a build without its fix), real
//! processes, FIFOs, tmpfs file systems, and comparisons of run files and directories.
#![allow(dead_code)] // each test file uses its own part of the kit

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The binary under test: this build's, or `STRESSLET_UNDER_TEST` (to show that each test
/// fails on a build without its fix).
pub fn cmd(args: &[&str]) -> Command {
    let bin = std::env::var("STRESSLET_UNDER_TEST")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_stresslet").to_string());
    let mut c = Command::new(bin);
    c.args(args).stdin(Stdio::null());
    c
}

pub fn run(args: &[&str]) -> Output {
    cmd(args).output().expect("run stresslet")
}

pub fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Takes up to `bytes` of the file system with `path`, in 64 KiB writes. The run under test
/// keeps writing meanwhile, so the space measured a moment ago may be gone: a full disk ends
/// the filling (the disk is then as full as it gets, which is the point).
pub fn fill(path: &Path, bytes: u64) {
    use std::io::Write;
    let mut f = std::fs::File::create(path).expect("filler");
    let chunk = vec![1u8; 64 << 10];
    let mut left = bytes;
    while left > 0 {
        let n = left.min(chunk.len() as u64) as usize;
        match f.write_all(&chunk[..n]) {
            Ok(()) => left -= n as u64,
            Err(e) if e.kind() == std::io::ErrorKind::StorageFull => break,
            Err(e) => panic!("filler: {e}"),
        }
    }
}

pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// Every file under `dir` with its bytes, the lock file aside (an "untouched" check compares
/// two of these).
pub fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if !p.ends_with(stresslet_io::LOCK_FILE) {
                // (the lock holds the pid of the last writer)
                out.insert(p.clone(), std::fs::read(&p).unwrap_or_default());
            }
        }
    }
    out
}

/// Waits for a child at most `secs`; kills it and returns `None` if it is still running.
pub fn wait_for(mut child: Child, secs: u64) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    loop {
        if let Some(st) = child.try_wait().expect("try_wait") {
            return Some(st);
        }
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The exit code of a command that must end within `secs` (a hang fails the test).
pub fn code_within(args: &[&str], secs: u64) -> Option<i32> {
    let child = cmd(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let st = wait_for(child, secs);
    assert!(
        st.is_some(),
        "{args:?} still running after {secs} s: a hang"
    );
    st.and_then(|s| s.code())
}

/// `stresslet ARGS` started in the background with its output discarded.
pub fn spawn_quiet(args: &[&str]) -> Child {
    cmd(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn")
}

/// Waits until `path` exists (a background run has written it), at most `secs` seconds.
pub fn wait_until_exists(path: &Path, secs: u64) {
    let start = Instant::now();
    while !path.exists() && start.elapsed() < Duration::from_secs(secs) {
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A small S1 run (n = 64) to `t_end` with checkpoints every `every`, which must succeed.
pub fn s1_checkpointed(out: &Path, t_end: &str, every: &str) {
    let o = run(&[
        "run",
        "s1",
        "--set",
        "domain.n=64",
        "--set",
        &format!("time.t_end={t_end}"),
        "--set",
        &format!("output.checkpoint_every={every}"),
        "--out",
        s(out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
}

/// Runs the sweep `text` (written to `dir/name.toml`) into `dir/name`, which must succeed, and
/// returns the rows of its points.csv.
pub fn sweep_rows(dir: &Path, name: &str, text: &str) -> Vec<String> {
    let f = dir.join(format!("{name}.toml"));
    std::fs::write(&f, text).expect("sweep file");
    let out = dir.join(name);
    let o = run(&["sweep", s(&f), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let text = std::fs::read_to_string(out.join("points.csv")).expect("points.csv");
    text.lines().skip(1).map(str::to_string).collect()
}

pub fn mkfifo(p: &Path) {
    let ok = Command::new("mkfifo").arg(p).status().expect("mkfifo");
    assert!(ok.success(), "mkfifo {}", p.display());
}

/// A tmpfs of `bytes` mounted at a fresh directory, unmounted when dropped; `None` when this
/// process cannot mount (not root): the disk tests then say so and skip.
pub struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    pub fn new(bytes: u64, ro: bool) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().ok()?;
        let mut opts = format!("size={bytes}");
        if ro {
            opts.push_str(",ro");
        }
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &opts, "tmpfs", s(dir.path())])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|st| st.success());
        if !ok {
            eprintln!(
                "skipped: cannot mount a tmpfs here (run the suite as root for the disk tests)"
            );
            return None;
        }
        Some(Tmpfs { dir })
    }
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

pub fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Two run files hold the same run: times, every snapshot, every diagnostic row, the final
/// state, to the bit.
pub fn assert_same_run(a: &Path, b: &Path) {
    let (ra, rb) = (
        stresslet_io::read_run(a).expect("run a"),
        stresslet_io::read_run(b).expect("run b"),
    );
    assert_eq!(bits(&ra.t), bits(&rb.t), "times");
    assert_eq!(ra.fields.len(), rb.fields.len());
    for ((na, fa), (nb, fb)) in ra.fields.iter().zip(&rb.fields) {
        assert_eq!(na, nb);
        assert_eq!(fa.len(), fb.len(), "{na} snapshots");
        for (k, (x, y)) in fa.iter().zip(fb).enumerate() {
            assert_eq!(bits(x), bits(y), "{na} snapshot {k}");
        }
    }
    for ((na, da), (_, db)) in ra.diagnostics.iter().zip(&rb.diagnostics) {
        assert_eq!(bits(da), bits(db), "diagnostic {na}");
    }
    // a moving mesh's nodes, snapshot by snapshot
    assert_eq!(ra.mesh.len(), rb.mesh.len(), "node rows");
    for (k, (x, y)) in ra.mesh.iter().zip(&rb.mesh).enumerate() {
        assert_eq!(bits(x), bits(y), "nodes of snapshot {k}");
    }
    assert_eq!(ra.status, rb.status);
}

pub fn status_attr(run_h5: &Path) -> String {
    stresslet_io::read_run(run_h5).expect("readable").status
}

// 1 -------------------------------------------------------------------------------------
