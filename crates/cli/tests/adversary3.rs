//! What an adversary broke in round three (continuation, 3D, the free cell, split and adaptive
//! runs, sweeps): each test is one item of that list, reproduced with real processes, real
//! signals, FIFOs, `ulimit -v` and real (tmpfs) file systems, and failing on the build before
//! its fix (run with `STRESSLET_UNDER_TEST=/path/to/old/stresslet`). docs/reliability.md lists
//! them with the cases tried. The Python items (2, 4, 5, 13, 14, 15) are in
//! python/tests/test_stresslet.py.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A `continue` of the README's kind on a small grid (n = 64, 3 points: 0.1 s).
const BRANCH: [&str; 13] = [
    "continue",
    "travelling",
    "--set",
    "params.zeta_avg=3.4",
    "--set",
    "domain.n=64",
    "--param",
    "params.zeta_avg",
    "--to",
    "3.6",
    "--hopf",
    "5",
    "--max-points",
];

/// The binary under test started with `args`, its output discarded (a run to act on while it
/// goes).
fn branch(out: &Path, extra: &[&str]) -> Output {
    let mut a: Vec<&str> = BRANCH.to_vec();
    a.push("3");
    a.extend_from_slice(&["--out", s(out)]);
    a.extend_from_slice(extra);
    run(&a)
}

/// Leaves exactly `bytes` free on the tmpfs at `root` (tmpfs counts whole pages).
fn leave_free(root: &Path, bytes: u64) {
    let free = stresslet_io::files::free_space(root).expect("statvfs");
    if free > bytes {
        fill(&root.join("filler"), free - bytes);
    }
}

/// Files of a directory whose names say they were left half-done.
fn strays(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.contains(".tmp") || n.contains(".staged"))
                .collect()
        })
        .unwrap_or_default()
}

/// Every message is a message: no Rust debug text of plotters or image, no libhdf5 stack.
fn plain(text: &str) {
    for bad in [
        "ImageError",
        "Drawing backend",
        "IoError(",
        "Custom {",
        "H5F",
        "#000",
    ] {
        assert!(!text.contains(bad), "debug text `{bad}` in: {text}");
    }
}

// 1, 7, 18 (continue on a full disk, its branch files all or none) ----------------------

#[test]
fn item01_07_18_continue_on_a_full_disk_exits_1_and_keeps_the_old_branch_whole() {
    let Some(fs) = Tmpfs::new(4 << 20, false) else {
        return;
    };
    let out = fs.path().join("br");
    // the branch the full-disk runs must not damage
    let o = branch(&out, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let old = contents(&out);
    let names = stresslet_continuation::front::BRANCH_FILES;
    // 7: a second branch into the same directory is refused, and nothing changes
    let o = branch(&out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("--force"), "{}", err(&o));
    assert_eq!(contents(&out), old, "refused: untouched");
    for kib in (0..=64).step_by(4) {
        leave_free(fs.path(), kib << 10);
        let o = branch(&out, &["--force"]);
        let e = err(&o);
        let code = o.status.code();
        plain(&e);
        match code {
            Some(1) => {
                assert!(
                    e.contains("No space left") || e.contains("disk full"),
                    "{kib} KiB: {e}"
                );
                assert!(e.contains("not written"), "{kib} KiB: {e}");
                assert_eq!(contents(&out), old, "{kib} KiB: the old branch, whole");
            }
            Some(0) => {
                // it fitted: the new branch, whole (all four read back)
                for n in names {
                    assert!(out.join(n).exists(), "{kib} KiB: {n}");
                }
                stresslet_io::read_snapshot(&out.join("branch.h5"), -1, &["phi"])
                    .expect("the new branch.h5 reads");
            }
            other => panic!("{kib} KiB: exit {other:?} (139 is the segfault in H5Fflush): {e}"),
        }
        assert!(strays(&out).is_empty(), "{kib} KiB: {:?}", strays(&out));
        let _ = std::fs::remove_file(fs.path().join("filler"));
    }
    // with room again, --force replaces it
    let o = branch(&out, &["--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
}

// 1, 18 (a sweep on a full disk) ---------------------------------------------------------

const SMALL_SWEEP: &str = "scene = \"s1\"\nkind = \"linear\"\nset = { \"params.B\" = 8.0, \"params.zeta_avg\" = 1.0 }\n[[axis]]\nkey = \"params.zeta_rel\"\nlinspace = [-4.0, 4.0, 9]\n[[axis]]\nkey = \"params.k4\"\nlinspace = [-4.0, 4.0, 9]\n";

#[test]
fn item01_18_a_sweep_on_a_full_disk_exits_1_leaves_no_partial_products_and_resumes() {
    let Some(fs) = Tmpfs::new(4 << 20, false) else {
        return;
    };
    let d = tempfile::tempdir().expect("tempdir");
    let file = d.path().join("small.toml");
    std::fs::write(&file, SMALL_SWEEP).expect("sweep file");
    let reference = d.path().join("ref");
    let o = run(&["sweep", s(&file), "--out", s(&reference)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let want = std::fs::read_to_string(reference.join("points.csv")).expect("points");
    let strip = |t: &str| -> Vec<String> {
        // the wall-time column aside
        t.lines()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.pop();
                f.join(",")
            })
            .collect()
    };
    for kib in (0..=64).step_by(4) {
        let out = fs.path().join(format!("sw{kib}"));
        leave_free(fs.path(), kib << 10);
        let o = run(&["sweep", s(&file), "--out", s(&out)]);
        let e = err(&o);
        plain(&e);
        assert!(strays(&out).is_empty(), "{kib} KiB: {:?}", strays(&out));
        match o.status.code() {
            Some(1) => {
                assert!(
                    e.contains("No space left") || e.contains("disk full"),
                    "{kib}: {e}"
                );
                // no product of a finish that failed half-way
                let products = ["sweep.h5", "phase_diagram.png"].map(|p| out.join(p).exists());
                assert!(
                    products == [false, false] || products == [true, true],
                    "{kib}: {products:?}"
                );
            }
            Some(0) => {}
            other => panic!("{kib} KiB: exit {other:?}: {e}"),
        }
        let _ = std::fs::remove_file(fs.path().join("filler"));
        if o.status.code() == Some(1) && out.join("sweep.identity").exists() {
            // space freed: the sweep resumes to the uninterrupted result
            let o = run(&["sweep", s(&file), "--out", s(&out), "--resume"]);
            assert_eq!(o.status.code(), Some(0), "{kib} KiB resumed: {}", err(&o));
            let got = std::fs::read_to_string(out.join("points.csv")).expect("points");
            assert_eq!(strip(&got), strip(&want), "{kib} KiB resumed");
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}

// 3 (continue's memory) -------------------------------------------------------------------

#[test]
fn item03_a_branch_too_big_for_memory_is_refused_before_allocating_and_a_slow_one_says_so() {
    let d = tempfile::tempdir().expect("tempdir");
    for n in ["16384", "65536"] {
        let set = format!("domain.n={n}");
        let mut a: Vec<&str> = BRANCH.to_vec();
        a[5] = &set;
        let out = d.path().join(format!("big{n}"));
        a.extend_from_slice(&["2", "--out", s(&out)]);
        let code = code_within(&a, 60);
        let o = run(&a);
        assert_eq!(code, Some(2), "n = {n}: {}", err(&o));
        let e = err(&o);
        assert!(e.contains("domain.n") && e.contains("GiB"), "{e}");
        assert!(!out.exists(), "nothing written");
    }
    // n = 4096 fits in memory here, and takes long: it says so before its first point
    let mut a: Vec<&str> = BRANCH.to_vec();
    a[5] = "domain.n=4096";
    let out = d.path().join("slow");
    a.extend_from_slice(&["2", "--out", s(&out)]);
    let mut child = cmd(&a)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut stderr = child.stderr.take().expect("stderr");
    let start = Instant::now();
    let mut seen = String::new();
    let reader = std::thread::spawn(move || {
        use std::io::Read;
        let mut buf = [0u8; 4096];
        let mut all = String::new();
        while let Ok(n) = stderr.read(&mut buf) {
            if n == 0 {
                break;
            }
            all.push_str(&String::from_utf8_lossy(&buf[..n]));
            if all.contains("a point") {
                break;
            }
        }
        all
    });
    while !reader.is_finished() && start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    if let Ok(text) = reader.join() {
        seen = text;
    }
    // (a machine with less than ~12 GiB free refuses it instead, naming the size)
    let refused = seen.contains("domain.n = 4096") && seen.contains("GiB");
    assert!(
        refused || (seen.contains("dense Jacobian") && seen.contains("a point")),
        "no word on the cost: {seen}"
    );
}

// 4 (the limits a job really has) ---------------------------------------------------------

/// Runs the binary under `ulimit -v KB` (the address-space limit a Slurm job or a shell sets).
fn under_ulimit(kb: u64, args: &[&str]) -> Output {
    let bin = std::env::var("STRESSLET_UNDER_TEST")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_stresslet").to_string());
    Command::new("bash")
        .arg("-c")
        .arg(format!("ulimit -v {kb} && exec \"$0\" \"$@\""))
        .arg(bin)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("bash")
}

#[test]
fn item04_run_and_continue_read_the_address_space_limit() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("box");
    let o = under_ulimit(
        2_000_000,
        &[
            "run",
            "chains_3d",
            "--set",
            "domain.nx=128",
            "--set",
            "domain.ny=128",
            "--set",
            "domain.nz=128",
            "--out",
            s(&out),
        ],
    );
    let e = err(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "128³ under ulimit -v 2000000: {e}"
    );
    assert!(e.contains("domain.nx") && e.contains("ulimit -v"), "{e}");
    // continuation: n = 1024 needs about 0.6 GiB of Jacobians, more than 0.5 GB allows
    let mut a: Vec<&str> = BRANCH.to_vec();
    a[5] = "domain.n=1024";
    let out = d.path().join("br");
    a.extend_from_slice(&["2", "--out", s(&out)]);
    let o = under_ulimit(500_000, &a);
    let e = err(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("domain.n") && e.contains("ulimit -v"), "{e}");
    // an allocation the estimates did not foresee fails cleanly (exit 1 and a message, not
    // an abort): a limit below what the process itself needs to start its stepper
    let o = under_ulimit(
        30_000,
        &[
            "run",
            "s1",
            "--set",
            "domain.n=64",
            "--out",
            s(&d.path().join("tiny")),
        ],
    );
    assert_ne!(o.status.code(), Some(134), "aborted: {}", err(&o));
    assert!(o.status.code().is_some(), "killed by a signal: {}", err(&o));
}

// 6, 11 (the free cell's bounds) ----------------------------------------------------------

#[test]
fn item06_11_what_cannot_work_is_refused_and_what_is_odd_is_warned() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("cell");
    for (set, key) in [
        ("cell.residual=1e-300", "cell.residual"),
        ("cell.width=1e-9", "cell.width"),
        ("cell.radius=0.01", "cell"),
        ("anchors=[{x=-5.0,y=20.0,radius=1.5}]", "anchors[0].x"),
        ("anchors=[{x=20.0,y=45.0,radius=1.5}]", "anchors[0].y"),
    ] {
        let scene = if set.starts_with("anchors") {
            "cell_web"
        } else {
            "cell_free_disk"
        };
        let code = code_within(&["run", scene, "--set", set, "--out", s(&out)], 60);
        let o = run(&["run", scene, "--set", set, "--out", s(&out)]);
        assert_eq!(code, Some(2), "{set}: {}", err(&o));
        assert!(err(&o).contains(key), "{set}: {}", err(&o));
        assert!(
            !err(&o).contains("e-300") || err(&o).contains("1e-300"),
            "{}",
            err(&o)
        );
        assert!(!out.exists(), "{set}: nothing written");
    }
    // odd, not impossible: warned, and the run goes on
    let o = run(&[
        "run",
        "cell_web",
        "--set",
        "anchors=[{x=2.0,y=20.0,radius=1.5},{x=20.0,y=20.0,radius=1e6}]",
        "--set",
        "time.t_end=0.002",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let e = err(&o);
    assert!(
        e.contains("anchors[0]") && e.contains("outside the cell"),
        "{e}"
    );
    assert!(e.contains("anchors[1].radius"), "{e}");
}

// 8 (a corrupt axis is corruption) --------------------------------------------------------

#[test]
fn item08_a_corrupt_axis_is_reported_not_read_as_absent() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("box");
    let o = run(&[
        "run",
        "chains_3d",
        "--set",
        "domain.nx=16",
        "--set",
        "domain.ny=16",
        "--set",
        "domain.nz=16",
        "--set",
        "time.t_end=0.1",
        "--set",
        "blowup.enabled=false",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let h5 = out.join("run.h5");
    // the /z axis's values overwritten with bytes that are no numbers (NaN)
    let offset = {
        let f = hdf5::File::open(&h5).expect("open");
        let z = f.dataset("z").expect("z");
        z.offset().expect("contiguous /z")
    };
    {
        use std::io::{Seek, SeekFrom, Write};
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(&h5)
            .expect("open for writing");
        f.seek(SeekFrom::Start(offset)).expect("seek");
        f.write_all(&[0xff; 16 * 8]).expect("write");
    }
    for args in [
        vec!["plot", s(&out)],
        vec!["blowup", s(&out)],
        vec!["chains", s(&out)],
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", err(&o));
        assert!(
            err(&o).contains("/z") && err(&o).contains("corrupt"),
            "{args:?}: {}",
            err(&o)
        );
    }
}

// 9 (a start that is not near a wave) -----------------------------------------------------

#[test]
fn item09_continue_from_a_run_that_decayed_is_refused_naming_the_collapse() {
    let d = tempfile::tempdir().expect("tempdir");
    let r = d.path().join("s3");
    let o = run(&[
        "run",
        "s3",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=20",
        "--out",
        s(&r),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let out = d.path().join("br");
    let o = run(&[
        "continue",
        "s3",
        "--set",
        "domain.n=64",
        "--param",
        "params.zeta_avg",
        "--to",
        "2.5",
        "--from",
        s(&r),
        "--max-points",
        "3",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("homogeneous state"), "{}", err(&o));
    assert!(!out.exists());
}

// 10 (every file of a resumed run the same) -----------------------------------------------

#[test]
fn item10_a_resumed_adaptive_run_has_the_same_summary_to_the_bit() {
    let d = tempfile::tempdir().expect("tempdir");
    let base = [
        "--set",
        "domain.n=128",
        "--set",
        "domain.adaptive=true",
        "--set",
        "domain.n_max=1024",
        "--set",
        "output.every=0.05",
        "--set",
        "output.checkpoint_every=0.5",
    ];
    let whole = d.path().join("whole");
    let part = d.path().join("part");
    let mut a = vec!["run", "s1"];
    a.extend(base);
    a.extend(["--set", "time.t_end=5", "--out", s(&whole)]);
    let o = run(&a);
    assert_eq!(o.status.code(), Some(4), "{}", err(&o));
    // the same run stopped at t = 4 (after its rate warning at t ≈ 3.65, before its
    // singularity), then extended to 5 from its checkpoint
    let mut a = vec!["run", "s1"];
    a.extend(base);
    a.extend(["--set", "time.t_end=4", "--out", s(&part)]);
    let o = run(&a);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let o = run(&["run", "--resume", s(&part), "--t-end", "5"]);
    assert_eq!(o.status.code(), Some(4), "{}", err(&o));
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p.join("summary.json")).expect("summary"))
            .expect("json")
    };
    let (a, b) = (json(&whole), json(&part));
    assert!(!a["warnings"].as_array().expect("warnings").is_empty());
    // every number written as the same digits (the first warning's t is 3.6500000000000004)
    assert_eq!(
        serde_json::to_string(&a["warnings"]).expect("text"),
        serde_json::to_string(&b["warnings"]).expect("text")
    );
    assert_eq!(a["blowup"], b["blowup"]);
    assert_same_run(&whole.join("run.h5"), &part.join("run.h5"));
}

// 12 (a disk another process fills) -------------------------------------------------------

#[test]
fn item12_a_run_whose_disk_is_filled_to_zero_says_failed_in_its_files() {
    let Some(fs) = Tmpfs::new(160 << 20, false) else {
        return;
    };
    let out = fs.path().join("box");
    let child = spawn_quiet(&[
        "run",
        "chains_3d",
        "--set",
        "domain.nx=32",
        "--set",
        "domain.ny=32",
        "--set",
        "domain.nz=32",
        "--set",
        "output.every=0.05",
        "--set",
        "blowup.enabled=false",
        "--out",
        s(&out),
    ]);
    // once it has written a few snapshots, another process takes every byte that is left
    let start = Instant::now();
    while std::fs::metadata(out.join("run.h5")).map_or(0, |m| m.len()) < (4 << 20) {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the run never wrote"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    fill(&fs.path().join("filler"), u64::MAX);
    let st = wait_for(child, 300).expect("the run ended");
    assert_eq!(st.code(), Some(1));
    assert_eq!(status_attr(&out.join("run.h5")), "failed");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("a summary.json"),
    )
    .expect("json");
    assert_eq!(summary["status"], "failed");
    assert!(out.join("checkpoint.h5").exists(), "the last state kept");
    assert!(!out.join(stresslet_io::files::RESERVE_FILE).exists());
}

// 13 (a run being written) ----------------------------------------------------------------

#[test]
fn item13_reading_a_run_that_is_being_written_names_its_writer() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("live");
    let child = spawn_quiet(&[
        "run",
        "s1",
        "--set",
        "domain.n=2048",
        "--set",
        "time.t_end=1000",
        "--set",
        "blowup.enabled=false",
        "--set",
        "params.unbinding=\"exponential\"",
        "--out",
        s(&out),
    ]);
    let pid = child.id();
    let start = Instant::now();
    while !out.join("run.h5").exists() {
        assert!(start.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    for args in [
        vec!["plot", s(&out)],
        vec!["blowup", s(&out)],
        vec![
            "continue",
            "s1",
            "--param",
            "params.zeta_avg",
            "--to",
            "3.2",
            "--from",
            s(&out),
            "--out",
            s(&d.path().join("br")),
        ],
    ] {
        let o = run(&args);
        let e = err(&o);
        // (plot and blowup write beside the run: its directory's lock refuses them first)
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(!e.contains("errno = 11"), "{args:?}: {e}");
        assert!(e.contains(&format!("pid {pid}")), "{args:?}: {e}");
    }
    let _ = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    let _ = wait_for(child, 60);
}

// 15, 16 (numbers and flags) --------------------------------------------------------------

#[test]
fn item15_16_numbers_print_short_and_negative_values_are_values() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("br");
    for (flag, value, shows) in [("--to", "1e300", "1e300"), ("--ds-max", "1e-300", "1e-300")] {
        let mut a: Vec<&str> = BRANCH.to_vec();
        a.push("3");
        a.extend_from_slice(&["--out", s(&out), flag, value]);
        if flag == "--to" {
            a[9] = value;
            a.truncate(a.len() - 2);
        }
        let o = run(&a);
        let e = err(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(e.contains(shows), "{e}");
        assert!(e.len() < 400, "{} characters: {e}", e.len());
    }
    // --to -5: a value, not a flag (clap's tip `-- -5` failed too)
    let mut a: Vec<&str> = BRANCH.to_vec();
    a[9] = "-5";
    a.push("2");
    a.extend_from_slice(&["--out", s(&out)]);
    let o = run(&a);
    let e = err(&o);
    assert!(!e.contains("unexpected argument"), "{e}");
    assert!(!e.contains("tip:"), "{e}");
}

// 17 (a plane's run and a plane's messages) -----------------------------------------------

#[test]
fn item17_a_planes_run_is_named_as_such_and_its_hints_use_its_keys() {
    let d = tempfile::tempdir().expect("tempdir");
    let plane = d.path().join("plane");
    let o = run(&[
        "run",
        "chains_2d",
        "--set",
        "domain.nx=32",
        "--set",
        "domain.ny=32",
        "--out",
        s(&plane),
    ]);
    // at 32² the chains outgrow the grid: the hint names the plane's keys
    assert_eq!(o.status.code(), Some(5), "{}", err(&o));
    let summary = std::fs::read_to_string(plane.join("summary.json")).expect("summary");
    assert!(summary.contains("domain.nx and domain.ny"), "{summary}");
    assert!(!summary.contains("raise domain.n;"), "{summary}");
    let o = run(&[
        "continue",
        "travelling",
        "--param",
        "params.zeta_avg",
        "--to",
        "3.6",
        "--from",
        s(&plane),
        "--out",
        s(&d.path().join("br")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("a plane's snapshots"), "{}", err(&o));
}

// 18 (a product on a full disk, exit codes, the lock's holder) ----------------------------

#[test]
fn item18_blowup_on_a_full_disk_exits_1_and_leaves_no_truncated_picture() {
    let Some(fs) = Tmpfs::new(8 << 20, false) else {
        return;
    };
    let out = fs.path().join("bu");
    let o = run(&["run", "s1_modes", "--set", "domain.n=256", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(4), "{}", err(&o));
    let before = contents(&out);
    for kib in [0u64, 8, 24, 40] {
        leave_free(fs.path(), kib << 10);
        let o = run(&["blowup", s(&out)]);
        let e = err(&o);
        plain(&e);
        if o.status.code() != Some(0) {
            assert_eq!(o.status.code(), Some(1), "{kib} KiB: {e}");
            // the run's own files untouched, no cut blowup.png or .h5
            for (p, bytes) in &before {
                assert_eq!(
                    std::fs::read(p).ok().as_ref(),
                    Some(bytes),
                    "{}",
                    p.display()
                );
            }
            for f in ["blowup.png", "blowup.h5", "blowup.json"] {
                if let Ok(m) = std::fs::metadata(out.join(f)) {
                    assert!(m.len() > 0, "{f} empty");
                }
            }
        }
        assert!(strays(&out).is_empty(), "{kib} KiB: {:?}", strays(&out));
        let _ = std::fs::remove_file(fs.path().join("filler"));
    }
}

#[test]
fn item18_every_refused_merge_names_the_holders_pid() {
    let d = tempfile::tempdir().expect("tempdir");
    let file = d.path().join("small.toml");
    std::fs::write(&file, SMALL_SWEEP).expect("sweep file");
    let part = d.path().join("part");
    let o = run(&["sweep", s(&file), "--out", s(&part)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let target = d.path().join("merged");
    for round in 0..5 {
        let children: Vec<_> = (0..6)
            .map(|_| {
                cmd(&["sweep-merge", s(&part), "--out", s(&target)])
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .expect("spawn")
            })
            .collect();
        for c in children {
            let o = c.wait_with_output().expect("wait");
            let e = String::from_utf8_lossy(&o.stderr).into_owned();
            if o.status.code() == Some(2) && e.contains("another stresslet process") {
                assert!(
                    e.split("pid ")
                        .nth(1)
                        .is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit())),
                    "round {round}: no pid in: {e}"
                );
            }
        }
    }
}
