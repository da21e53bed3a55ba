//! What an adversary broke (reliability, round two): each test is one item of that list,
//! reproduced with real processes, real signals, FIFOs and a real (tmpfs) filesystem, and
//! failing before its fix. docs/reliability.md lists them with the faults tried.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

#[test]
fn item01_force_into_a_running_directory_is_refused_and_the_running_run_survives() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("D");
    let first = spawn_quiet(&[
        "run",
        "travelling",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=300",
        "--out",
        s(&out),
    ]);
    wait_until_exists(&out.join("run.h5"), 20);
    let o = run(&[
        "run",
        "s3",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=10",
        "--force",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("another stresslet process"), "{}", err(&o));
    // a resume under the running run is refused the same way
    let o = run(&["run", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    let st = wait_for(first, 120).expect("first run finishes");
    assert_eq!(st.code(), Some(0));
    let data = stresslet_io::read_run(&out.join("run.h5")).expect("the first run's file");
    assert_eq!(data.status, "completed");
    assert_eq!(data.t.last().copied(), Some(300.0));
    assert!(data.scene.contains("travelling"), "the first run's scene");
}

// 2 -------------------------------------------------------------------------------------

#[test]
fn item02_a_full_disk_stops_the_run_at_once_marks_it_failed_and_it_resumes_exactly() {
    let args = |out: &Path| -> Vec<String> {
        [
            "run",
            "travelling",
            "--set",
            "domain.n=64",
            "--set",
            "time.t_end=600",
            "--out",
            s(out),
        ]
        .iter()
        .map(|x| x.to_string())
        .collect()
    };
    let start = |out: &Path| {
        let a = args(out);
        cmd(&a.iter().map(String::as_str).collect::<Vec<_>>())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn")
    };
    let d = tempfile::tempdir().expect("tempdir");
    let reference = d.path().join("ref");
    let st = wait_for(start(&reference), 120).expect("reference run");
    assert_eq!(st.code(), Some(0));
    let Some(fs) = Tmpfs::new(32 << 20, false) else {
        return;
    };
    // the disk fills while the run writes (another process takes the space): once the run
    // has written some snapshots, all but 512 KiB are taken
    let out = fs.path().join("run");
    let child = start(&out);
    let t = Instant::now();
    while std::fs::metadata(out.join("run.h5")).map_or(0, |m| m.len()) < 64 << 10 {
        assert!(t.elapsed() < Duration::from_secs(60), "the run never wrote");
        std::thread::sleep(Duration::from_millis(2));
    }
    let filler = fs.path().join("filler");
    let free = stresslet_io::files::free_space(fs.path()).expect("statvfs");
    fill(&filler, free.saturating_sub(512 << 10));
    let o = child.wait_with_output().expect("wait");
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(err(&o).contains("disk full"), "{}", err(&o));
    assert!(!err(&o).contains("0x"), "no buffer addresses: {}", err(&o));
    let data = stresslet_io::read_run(&out.join("run.h5")).expect("readable");
    assert_eq!(data.status, "failed");
    assert!(
        data.t.len() > 2 && data.t.len() < 600,
        "{} snapshots",
        data.t.len()
    );
    for (name, snaps) in &data.fields {
        assert_eq!(snaps.len(), data.t.len(), "{name}: one row per time");
    }
    // rho stays near 1: a row of zeros is a lost write
    for (k, row) in data.field("rho").expect("rho").iter().enumerate() {
        assert!(
            row.iter().all(|v| *v > 0.5),
            "rho snapshot {k} was not written"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["status"], "failed");
    assert!(summary["reason"]
        .as_str()
        .is_some_and(|r| r.contains("disk full")));
    // space freed: the run continues from its checkpoint to the uninterrupted result
    std::fs::remove_file(&filler).expect("free the disk");
    let o = run(&["run", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_same_run(&out.join("run.h5"), &reference.join("run.h5"));
}

#[test]
fn item02_17_a_run_that_cannot_fit_on_the_disk_is_refused_before_it_starts() {
    let Some(fs) = Tmpfs::new(2 << 20, false) else {
        return;
    };
    let out = fs.path().join("r");
    let o = run(&[
        "run",
        "s1_modes",
        "--set",
        "domain.n=256",
        "--set",
        "output.every=0.01",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("free on its disk"), "{}", err(&o));
    assert!(!out.exists(), "nothing written");
}

// 3, 4 ----------------------------------------------------------------------------------

fn linear_sweep(dir: &Path, name: &str, eta: f64) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "scene = \"s1\"\nkind = \"linear\"\nset = {{ \"params.eta\" = {eta} }}\n[[axis]]\nkey = \"params.B\"\nvalues = [2.0, 4.0, 8.0]\n"
        ),
    )
    .expect("sweep file");
    p
}

#[test]
fn item03_a_resume_with_a_changed_sweep_file_is_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    let sweep = linear_sweep(d.path(), "a.toml", 1.0);
    let out = d.path().join("out");
    let o = run(&["sweep", s(&sweep), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert!(out.join("sweep.identity").exists());
    let before = contents(&out);
    // same axes and header, another eta
    let changed = linear_sweep(d.path(), "a.toml", 50.0);
    let o = run(&["sweep", s(&changed), "--out", s(&out), "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        err(&o).contains("mix the rows of two sweeps"),
        "{}",
        err(&o)
    );
    assert_eq!(before, contents(&out), "the sweep directory is untouched");
    // the same file resumes
    let same = linear_sweep(d.path(), "a.toml", 1.0);
    let o = run(&["sweep", s(&same), "--out", s(&out), "--resume"]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
}

#[test]
fn item04_sweep_merge_refuses_to_overwrite_an_unrelated_sweep() {
    let d = tempfile::tempdir().expect("tempdir");
    let a = linear_sweep(d.path(), "a.toml", 1.0);
    let b = linear_sweep(d.path(), "b.toml", 50.0);
    let (pa, pb) = (d.path().join("pa"), d.path().join("pb"));
    for (f, o) in [(&a, &pa), (&b, &pb)] {
        let r = run(&["sweep", s(f), "--out", s(o)]);
        assert_eq!(r.status.code(), Some(0), "{}", err(&r));
    }
    let before = contents(&pb);
    let o = run(&["sweep-merge", s(&pa), "--out", s(&pb)]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("holds another sweep"), "{}", err(&o));
    assert_eq!(before, contents(&pb), "the other sweep is untouched");
    // parts of two sweeps do not merge either
    let o = run(&[
        "sweep-merge",
        s(&pa),
        s(&pb),
        "--out",
        s(&d.path().join("m")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    // into a fresh directory, or onto its own part, a merge works
    let o = run(&["sweep-merge", s(&pa), "--out", s(&d.path().join("m2"))]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let o = run(&["sweep-merge", s(&pa), "--out", s(&pa)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
}

// 5 -------------------------------------------------------------------------------------

#[test]
fn item05_repeats_use_seeds_seed_plus_r_and_differ() {
    let d = tempfile::tempdir().expect("tempdir");
    let sweep = |repeats: usize, seed: u64| {
        format!(
            "scene = \"s1\"\nkind = \"nonlinear\"\nrepeats = {repeats}\nset = {{ \"domain.n\" = 64, \"time.t_end\" = 0.3, \"initial.seed\" = {seed}, \"blowup.enabled\" = false }}\n[[axis]]\nkey = \"params.B\"\nvalues = [10.0]\n"
        )
    };
    let rows = sweep_rows(d.path(), "rep", &sweep(2, 7));
    assert_eq!(rows.len(), 2);
    // the amplitude column differs: the repeat ran from seed 8, not the seed 1 of `r`
    let amp = |r: &str| r.split(',').nth(4).map(str::to_string);
    assert_ne!(amp(&rows[0]), amp(&rows[1]), "{rows:?}");
    // a single run from seed 8 equals repeat 1
    let one = sweep_rows(d.path(), "one", &sweep(1, 8));
    let one_row = &one[0];
    assert_eq!(
        amp(one_row),
        amp(&rows[1]),
        "repeat 1 is the run of seed 7 + 1"
    );
}

// 6, 7, 16, 20, 23 (sweep files) ---------------------------------------------------------

#[test]
fn item06_07_16_20_23_bad_sweep_files_are_refused_with_the_key_and_nothing_written() {
    let d = tempfile::tempdir().expect("tempdir");
    let deep = vec!["a"; 10_000].join(".");
    let cases: Vec<(String, &str)> = vec![
        (
            "scene = \"s1\"\nkind = \"linear\"\n[[axis]]\nkey = \"params.B\"\nvalues = [8.0]\n[[axis]]\nkey = \"params.B\"\nvalues = [20.0]\n".into(),
            "axis[1].key",
        ),
        (
            format!(
                "scene = \"s1\"\nkind = \"linear\"\n{}",
                ["params.B", "params.eta", "params.zeta_avg", "params.zeta_rel"]
                    .iter()
                    .map(|k| format!("[[axis]]\nkey = \"{k}\"\nlinspace = [1.0, 2.0, 65536]\n"))
                    .collect::<String>()
            ),
            "more than 1e8 points",
        ),
        (
            "scene = \"s1\"\nkind = \"linear\"\n[[axis]]\nkey = \"params.B\"\nlinspace = [1.0, 2.0, 10000000]\n[[axis]]\nkey = \"params.eta\"\nlinspace = [1.0, 2.0, 10000000]\n".into(),
            "more than 1e8 points",
        ),
        (
            format!("scene = \"s1\"\nkind = \"linear\"\n[[axis]]\nkey = \"{deep}\"\nvalues = [1.0]\n"),
            "levels",
        ),
        (
            "scene = \"s1\"\nkind = \"linear\"\nrepeats = 1e300\n[[axis]]\nkey = \"params.B\"\nvalues = [1.0]\n".into(),
            "repeats",
        ),
        ("scene = \"s1\"\nkind = \"linear\"\naxis = []\n".into(), "axis"),
        (
            "scene = \"s1_modes\"\nkind = \"nonlinear\"\nrepeats = 3\n[[axis]]\nkey = \"params.B\"\nvalues = [1.0]\n".into(),
            "not noise",
        ),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let f = d.path().join(format!("bad{i}.toml"));
        std::fs::write(&f, text).expect("write");
        let out = d.path().join(format!("out{i}"));
        let code = code_within(&["sweep", s(&f), "--out", s(&out)], 60);
        let o = run(&["sweep", s(&f), "--out", s(&out)]);
        assert_eq!(code, Some(2), "case {i}: {}", err(&o));
        assert!(err(&o).contains(key), "case {i}: {} lacks {key}", err(&o));
        assert!(!err(&o).contains("initial.seed"), "case {i}: {}", err(&o));
        assert!(!out.exists(), "case {i}: output written");
        assert!(!d.path().join(format!("out{i}/sweep.h5.tmp")).exists());
    }
}

// 8, 13 ---------------------------------------------------------------------------------

#[test]
fn item08_resuming_a_finished_blowup_run_is_refused_and_changes_nothing() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("bu");
    let o = run(&[
        "run",
        "s1_modes",
        "--set",
        "domain.n=256",
        "--set",
        "output.checkpoint_every=1.0",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", err(&o));
    let before = contents(&out);
    for _ in 0..2 {
        let code = code_within(&["run", "--resume", s(&out)], 60);
        assert_eq!(code, Some(2));
    }
    let o = run(&["run", "--resume", s(&out), "--t-end", "10"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("status blowup"), "{}", err(&o));
    assert_eq!(before, contents(&out), "t0 and everything else unchanged");
}

#[test]
fn item13_resuming_a_completed_checkpointed_run_ends_at_once() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("c");
    s1_checkpointed(&out, "1", "0.3");
    let code = code_within(&["run", "--resume", s(&out)], 20);
    assert_eq!(code, Some(2));
    let o = run(&["run", "--resume", s(&out)]);
    assert!(err(&o).contains("--t-end"), "{}", err(&o));
    // extending it still works
    let code = code_within(&["run", "--resume", s(&out), "--t-end", "1.5"], 60);
    assert_eq!(code, Some(0));
    let data = stresslet_io::read_run(&out.join("run.h5")).expect("run");
    assert_eq!(data.t.last().copied(), Some(1.5));
}

// 9 -------------------------------------------------------------------------------------

#[test]
fn item09_a_killed_force_run_leaves_nothing_of_the_old_run_beside_it() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("r");
    let o = run(&[
        "run",
        "s1",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=0.5",
        "--set",
        "output.checkpoint_every=0.2",
        "--plot",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    for f in ["summary.json", "kymograph_phi.png", "checkpoint.h5"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let child = cmd(&[
        "run",
        "travelling",
        "--set",
        "time.t_end=100000",
        "--force",
        "--out",
        s(&out),
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .expect("spawn");
    std::thread::sleep(Duration::from_millis(700));
    let mut child = child;
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    for f in [
        "summary.json",
        "kymograph_phi.png",
        "kymograph_rho.png",
        "checkpoint.h5",
    ] {
        assert!(!out.join(f).exists(), "the old run's {f} is still there");
    }
    let data = stresslet_io::read_run(&out.join("run.h5")).expect("the new run's file");
    assert_eq!(data.status, "running");
    assert!(data.scene.contains("travelling"));
    // without --force, files of the user's in a directory that holds no run stay
    let mine = d.path().join("mine");
    std::fs::create_dir(&mine).expect("mkdir");
    std::fs::write(mine.join("phi.png"), "my figure").expect("write");
    s1_checkpointed(&mine, "0.1", "0.05");
    assert_eq!(
        std::fs::read_to_string(mine.join("phi.png")).expect("kept"),
        "my figure"
    );
}

// 10 ------------------------------------------------------------------------------------

#[test]
fn item10_resume_refuses_another_runs_file_even_on_the_same_grid() {
    let d = tempfile::tempdir().expect("tempdir");
    let mk = |name: &str, t_end: &str| {
        let out = d.path().join(name);
        let o = run(&[
            "run",
            "s1",
            "--set",
            "domain.n=64",
            "--set",
            &format!("time.t_end={t_end}"),
            "--set",
            "output.checkpoint_every=0.2",
            "--out",
            s(&out),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", err(&o));
        out
    };
    let a = mk("a", "0.5");
    let b = mk("b", "0.5");
    std::fs::copy(b.join("run.h5"), a.join("run.h5")).expect("copy");
    let before = contents(&a);
    let o = run(&["run", "--resume", s(&a), "--t-end", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("belongs to run"), "{}", err(&o));
    assert_eq!(before, contents(&a));
}

// 11, 12, 19, 23 (scene input) ----------------------------------------------------------

#[test]
fn item11_12_19_23_bad_scenes_are_refused_naming_the_key() {
    let d = tempfile::tempdir().expect("tempdir");
    let deep = format!("{}=1", vec!["a"; 10_000].join("."));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--set", "name=../../x"], "name"),
        (vec!["--set", "name=/tmp/abs"], "name"),
        (vec!["--set", "name=../.."], "name"),
        (
            vec!["--set", "time.dt_min=1", "--set", "time.dt_max=0.1"],
            "time.dt_min",
        ),
        (vec!["--set", "output.every=1e-12"], "output.every"),
        (
            vec!["--set", "time.scheme=sbdf2", "--set", "time.dt=1e-300"],
            "time.dt",
        ),
        (vec!["--set", "params.B="], "empty value"),
        // an adaptive run of at least 10^12 steps (t_end / dt_max)
        (
            vec!["--set", "time.t_end=1e12", "--set", "output.every=1e6"],
            "time.dt_max",
        ),
        (vec!["--set", "domain.L=1e-300"], "domain.L"),
        (vec!["--set", "initial.fields=[\"phi\",\"phi\"]"], "twice"),
        (vec!["--set", &deep], "levels"),
        // a negative species density: rho - phi < 0 where the noise is large
        (vec!["--set", "initial.amp=3.0"], "negative"),
    ];
    for (i, (sets, key)) in cases.iter().enumerate() {
        let mut args = vec!["run", "s1"];
        args.extend(sets.iter().copied());
        let out = d.path().join(format!("o{i}"));
        args.extend(["--out", s(&out)]);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", err(&o));
        assert!(err(&o).contains(key), "case {i}: {} lacks {key}", err(&o));
        assert!(
            err(&o).len() < 400,
            "case {i}: a short message: {}",
            err(&o)
        );
        assert!(!out.exists(), "case {i}: output written");
    }
    // the name is checked before it is used as a path: nothing appears outside out/
    let cwd = tempfile::tempdir().expect("cwd");
    let o = cmd(&[
        "run",
        "s1",
        "--set",
        "name=../escaped",
        "--set",
        "time.t_end=0.01",
    ])
    .current_dir(cwd.path())
    .output()
    .expect("run");
    assert_eq!(o.status.code(), Some(2));
    assert!(!cwd.path().join("escaped").exists() && !cwd.path().join("out").exists());
    // 2D modes beyond the grid are refused, not aliased
    let o = run(&[
        "run",
        "chains_2d",
        "--set",
        "domain.nx=32",
        "--set",
        "initial.kind=modes",
        "--set",
        "initial.modes=[{field=\"phi\",n=[100,0],amp=0.01}]",
        "--out",
        s(&d.path().join("m2")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("initial.modes[0].n"), "{}", err(&o));
}

#[test]
fn item12_a_periodic_snapshot_is_not_loaded_half_a_cell_off() {
    let d = tempfile::tempdir().expect("tempdir");
    let src = d.path().join("src");
    let o = run(&[
        "run",
        "s1",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=0.1",
        "--out",
        s(&src),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let path = format!("initial.path=\"{}\"", s(&src.join("run.h5")));
    for extra in [
        ["--set", "space.method=fv"],
        ["--set", "domain.boundary=walls"],
    ] {
        let out = d.path().join("dst");
        let mut args = vec![
            "run",
            "s1",
            "--set",
            "domain.n=64",
            "--set",
            "initial.kind=file",
            "--set",
            &path,
            "--out",
            s(&out),
        ];
        args.extend(extra);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", err(&o));
        assert!(err(&o).contains("half a cell"), "{}", err(&o));
        assert!(!out.exists());
    }
    // the same grid loads
    let o = run(&[
        "run",
        "s1",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=0.1",
        "--set",
        "initial.kind=file",
        "--set",
        &path,
        "--out",
        s(&d.path().join("ok")),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
}

// 14 ------------------------------------------------------------------------------------

#[test]
fn item14_fifos_are_refused_without_blocking() {
    let d = tempfile::tempdir().expect("tempdir");
    let fifo = d.path().join("pipe.toml");
    mkfifo(&fifo);
    let code = code_within(&["run", s(&fifo), "--out", s(&d.path().join("a"))], 20);
    assert_eq!(code, Some(2));
    let o = cmd(&["run", s(&fifo), "--out", s(&d.path().join("a"))])
        .output()
        .expect("run");
    assert!(err(&o).contains("FIFO"), "{}", err(&o));
    let code = code_within(&["sweep", s(&fifo), "--out", s(&d.path().join("b"))], 20);
    assert_eq!(code, Some(2));
    let h5fifo = d.path().join("pipe.h5");
    mkfifo(&h5fifo);
    let path = format!("initial.path=\"{}\"", s(&h5fifo));
    let code = code_within(
        &[
            "run",
            "s1",
            "--set",
            "initial.kind=file",
            "--set",
            &path,
            "--out",
            s(&d.path().join("c")),
        ],
        20,
    );
    assert_eq!(code, Some(2));
    // a FIFO as a sweep's points.csv under --resume
    let sw = d.path().join("sw.toml");
    std::fs::write(
        &sw,
        "scene = \"s1\"\nkind = \"linear\"\n[[axis]]\nkey = \"params.B\"\nvalues = [2.0]\n",
    )
    .expect("sweep file");
    let so = d.path().join("so");
    assert_eq!(
        run(&["sweep", s(&sw), "--out", s(&so)]).status.code(),
        Some(0)
    );
    std::fs::remove_file(so.join("points.csv")).expect("rm");
    mkfifo(&so.join("points.csv"));
    let code = code_within(&["sweep", s(&sw), "--out", s(&so), "--resume"], 20);
    assert_eq!(code, Some(2));
    // a FIFO as checkpoint.h5 under --resume
    let out = d.path().join("r");
    s1_checkpointed(&out, "0.2", "0.1");
    std::fs::remove_file(out.join("checkpoint.h5")).expect("rm");
    mkfifo(&out.join("checkpoint.h5"));
    let code = code_within(&["run", "--resume", s(&out), "--t-end", "1"], 20);
    assert_eq!(code, Some(2));
}

// 15 ------------------------------------------------------------------------------------

#[test]
fn item15_sizes_beyond_memory_are_refused_not_aborted() {
    let d = tempfile::tempdir().expect("tempdir");
    for args in [
        vec!["linear", "s1", "--set", "domain.n=2000000000"],
        vec!["linear", "s1", "--q-max", "1", "--nq", "2000000000"],
        vec![
            "run",
            "chains_2d",
            "--set",
            "domain.nx=4294967296",
            "--set",
            "domain.ny=4294967296",
        ],
    ] {
        let code = code_within(&args, 60);
        assert_eq!(code, Some(2), "{args:?}");
    }
    // one point too big is a failed row, not the end of the sweep
    let rows = sweep_rows(
        d.path(),
        "big",
        "scene = \"s1\"\nkind = \"linear\"\n[[axis]]\nkey = \"domain.n\"\nvalues = [64, 2000000000, 128]\n",
    );
    let text = rows.join("\n");
    assert_eq!(rows.len(), 3, "{text}");
    assert!(rows[1].contains("failed"), "{text}");
    assert!(
        !rows[0].contains("failed") && !rows[2].contains("failed"),
        "{text}"
    );
}

// 18 ------------------------------------------------------------------------------------

#[test]
fn item18_the_phase_diagram_of_a_long_axis_costs_linear_time() {
    let d = tempfile::tempdir().expect("tempdir");
    let time = |n: usize| {
        let xs: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let cells: Vec<stresslet_io::plot::PhaseCell> = xs
            .iter()
            .map(|&x| stresslet_io::plot::PhaseCell {
                x,
                y: 0.0,
                class: stresslet_model::Class::Stable,
                agreement: 1.0,
            })
            .collect();
        let t = Instant::now();
        stresslet_io::plot::phase_diagram(
            &d.path().join(format!("p{n}.png")),
            &xs,
            &[0.0],
            &cells,
            ("B", ""),
            "t",
        )
        .expect("plot");
        t.elapsed().as_secs_f64()
    };
    let _ = time(1000);
    let (small, big) = (time(4_000), time(40_000));
    // ten times the cells: about ten times the time (a linear search per cell made it 100x)
    assert!(big < 30.0 * small.max(1e-3), "{small} s -> {big} s");
}

// 21, 22, 23 (output paths and messages) -------------------------------------------------

#[test]
fn item21_22_23_bad_output_paths_exit_2_under_one_rule() {
    let d = tempfile::tempdir().expect("tempdir");
    let file = d.path().join("afile");
    std::fs::write(&file, "x").expect("file");
    let dangling = d.path().join("dangling");
    std::os::unix::fs::symlink(d.path().join("nowhere"), &dangling).expect("symlink");
    let long = d.path().join("x".repeat(300));
    for out in [file.join("sub"), dangling.clone(), long, file.clone()] {
        let o = run(&["run", "s1", "--set", "time.t_end=0.01", "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{}: {}", out.display(), err(&o));
    }
    if let Some(ro) = Tmpfs::new(1 << 20, true) {
        let o = run(&[
            "run",
            "s1",
            "--set",
            "time.t_end=0.01",
            "--out",
            s(&ro.path().join("x")),
        ]);
        assert_eq!(o.status.code(), Some(2), "read-only: {}", err(&o));
        let o = run(&[
            "run",
            "s1",
            "--set",
            "time.t_end=0.01",
            "--out",
            s(ro.path()),
        ]);
        assert_eq!(o.status.code(), Some(2), "read-only: {}", err(&o));
    }
    // linear's PNG, and a sweep asking for a million threads
    let o = run(&["linear", "s1", "--plot", s(&file.join("x.png"))]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    let fig1a = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/sweeps/fig1a.toml"
    );
    let o = run(&[
        "sweep",
        fig1a,
        "--threads",
        "1000000",
        "--out",
        s(&d.path().join("th")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("--threads"), "{}", err(&o));
    assert!(!d.path().join("th").exists());
    // convergence fails on its path before computing
    let t = Instant::now();
    let o = run(&["convergence", "s1_modes", "--t-end", "3", "--out", s(&file)]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "computed before failing"
    );
    // a directory where summary.json goes: refused, nothing half-written
    let out = d.path().join("r");
    s1_checkpointed(&out, "0.2", "0.1");
    std::fs::remove_file(out.join("summary.json")).expect("rm");
    std::fs::create_dir(out.join("summary.json")).expect("dir");
    let o = run(&["run", "--resume", s(&out), "--t-end", "0.3"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("summary.json"), "{}", err(&o));
    assert!(!out.join("summary.json.tmp").exists());
    assert_eq!(
        status_attr(&out.join("run.h5")),
        "completed",
        "refused before touching it"
    );
    // a garbage HDF5 file's error carries no libhdf5 stack or buffer address
    let junk = d.path().join("junk.h5");
    std::fs::write(&junk, vec![7u8; 4096]).expect("junk");
    let o = run(&[
        "run",
        "s1",
        "--set",
        "initial.kind=file",
        "--set",
        &format!("initial.path=\"{}\"", s(&junk)),
        "--out",
        s(&d.path().join("j")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    // (the temporary directory's random name may itself contain "0x": look past the path)
    let message = err(&o).replace(s(&junk), "JUNK");
    assert!(
        !message.contains("0x") && message.lines().count() <= 2,
        "{}",
        err(&o)
    );
}
