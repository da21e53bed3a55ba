//! End-to-end tests of the `stresslet` binary: bad input, the output contract, divergence,
//! well-posedness.

use std::path::Path;
use std::process::{Command, Output};

fn stresslet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(args)
        .output()
        .expect("run stresslet")
}

/// `stresslet run SCENE --set S… --out OUT`.
fn run_scene(scene: &str, sets: &[&str], out: &Path) -> Output {
    let mut args = vec!["run", scene];
    for s in sets {
        args.extend(["--set", s]);
    }
    let out = out.to_str().expect("utf8");
    args.extend(["--out", out]);
    stresslet(&args)
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary is JSON")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_input_names_the_key_exits_2_and_writes_nothing() {
    let cases: &[(&str, &str)] = &[
        ("domain.foo=1", "domain.foo"),
        ("params.mu=1", "params.mu"),
        ("params.B=nan", "params.B"),
        ("params.zeta_avg=inf", "params.zeta_avg"),
        ("params.D=-1", "params.D"),
        ("domain.n=4", "domain.n"),
        ("domain.L=0", "domain.L"),
        ("domain.L=-3", "domain.L"),
        ("time.dt=-0.1", "time.dt"),
        ("time.t_end=0", "time.t_end"),
        ("time.scheme=rk9", "time.scheme"),
        ("domain.n=\"big\"", "domain.n"),
        ("initial.kind=magic", "initial.kind"),
        ("output.every=0", "output.every"),
        ("time.max_steps=0", "time.max_steps"),
        ("time.max_steps=1e11", "time.max_steps"),
    ];
    let dir = tempfile::tempdir().expect("tempdir");
    for (i, (set, key)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("run{i}"));
        let o = stresslet(&[
            "run",
            "s1",
            "--set",
            set,
            "--out",
            out.to_str().expect("utf8"),
        ]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(key),
            "{set}: message does not name {key}: {}",
            stderr(&o)
        );
        assert!(!out.exists(), "{set}: output directory left behind");
    }
    // an unknown scene file, and a malformed override
    let o = stresslet(&["run", "no_such_scene.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no_such_scene.toml"));
    let o = stresslet(&["run", "s1", "--set", "params.B"]);
    assert_eq!(o.status.code(), Some(2));
    // typos get the nearest valid name
    for (args, near) in [
        (
            vec!["run", "s1", "--set", "params.b=8"],
            "did you mean \"B\"",
        ),
        (
            vec!["run", "s1", "--set", "initial.kind=nosie"],
            "did you mean \"noise\"",
        ),
        (vec!["run", "s1_mode"], "did you mean \"s1_modes\""),
    ] {
        let o = stresslet(&args);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(near), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn run_writes_the_output_contract() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("s1");
    let o = stresslet(&[
        "run",
        "s1",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=0.5",
        "--set",
        "output.every=0.1",
        "--set",
        "initial.kind=modes",
        "--set",
        "initial.modes=[{field=\"phi\",n=3,amp=1e-3,phase=0.0}]",
        "--out",
        out.to_str().expect("utf8"),
        "--plot",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let f = hdf5::File::open(out.join("run.h5")).expect("open run.h5");
    let x: Vec<f64> = f.dataset("x").expect("x").read_raw().expect("read");
    assert_eq!(x.len(), 64);
    let t: Vec<f64> = f.dataset("t").expect("t").read_raw().expect("read");
    assert_eq!(t.len(), 6);
    for (k, tk) in t.iter().enumerate() {
        assert_eq!(*tk, (k as f64 * 0.1).min(0.5), "snapshot {k} at {tk}");
    }
    for name in ["eps", "rho", "phi"] {
        assert_eq!(
            f.dataset(&format!("fields/{name}")).expect("field").shape(),
            vec![6, 64]
        );
    }
    for name in [
        "t", "dt", "phi_max", "phi_min", "eps_min", "mass_rho", "mass_phi",
    ] {
        let d: Vec<f64> = f
            .dataset(&format!("diagnostics/{name}"))
            .expect(name)
            .read_raw()
            .expect("read");
        assert!(!d.is_empty(), "{name}");
    }
    let scene: hdf5::types::VarLenUnicode =
        f.attr("scene").expect("scene").read_scalar().expect("read");
    assert!(
        scene.as_str().contains("n = 64"),
        "scene attribute holds the overrides: {}",
        scene.as_str()
    );
    let s = summary(&out);
    for key in [
        "status",
        "t_final",
        "steps",
        "wall_seconds",
        "phi_max",
        "eps_min",
        "mass_rho",
        "mass_phi",
        "warnings",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(s["status"], "completed");
    assert_eq!(s["t_final"], 0.5);
    assert!(out.join("kymograph_phi.png").exists());
    // a second run into the same directory is refused without --force
    let o = run_scene("s1", &["domain.n=64", "time.t_end=0.1"], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // the snapshot is a valid initial condition
    let o = stresslet(&[
        "run",
        "s1",
        "--set",
        "domain.n=64",
        "--set",
        "time.t_end=0.1",
        "--set",
        "initial.kind=file",
        "--set",
        &format!("initial.path=\"{}\"", out.join("run.h5").display()),
        "--out",
        dir.path().join("cont").to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// The status, exit code and reason of a crawling run, and the numbers of its evidence.
fn stalled(dir: &Path, name: &str, sets: &[&str]) -> (serde_json::Value, String) {
    let out = dir.join(name);
    let o = run_scene("s1", sets, &out);
    assert_eq!(o.status.code(), Some(6), "{name}: {}", stderr(&o));
    let s = summary(&out);
    assert_eq!(s["status"], "stalled", "{name}");
    let f = hdf5::File::open(out.join("run.h5")).expect("run.h5");
    let status: hdf5::types::VarLenUnicode = f
        .attr("status")
        .expect("status")
        .read_scalar()
        .expect("read");
    assert_eq!(status.as_str(), "stalled");
    // final: a resume does not continue it
    let o = stresslet(&["run", "--resume", out.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let reason = s["reason"].as_str().expect("reason").to_string();
    (s["diverged_at"].clone(), reason)
}

#[test]
fn a_crawling_run_stops_as_stalled_saying_what_holds_its_step() {
    let dir = tempfile::tempdir().expect("tempdir");
    // steps held at dt_max = 1e-4 (the tolerance wants more): two blocks of 10^4 steps
    // project 10^5 steps to t = 10, past max_steps = 25 000
    let (at, reason) = stalled(
        dir.path(),
        "tolerance",
        &[
            "domain.n=64",
            "time.t_end=10",
            "time.dt_max=1e-4",
            "time.max_steps=25000",
            "output.checkpoint_every=1",
        ],
    );
    assert_eq!(at["steps"], 2 * 10_000 + 1, "{at}");
    let projected = at["projected_steps"].as_f64().expect("projected");
    // (steps that land on output times are shorter)
    assert!((projected / 1e5 - 1.0).abs() < 1e-2, "{at}");
    assert!(
        reason.contains("time.max_steps") && reason.contains("does not hold it"),
        "{reason}"
    );
    // exponential unbinding with a strain of -2 where k3 - k4 = -9: one species unbinds at
    // e^18 ≈ 7e7 there, the explicit step follows it, and the pace monitor names the rate
    let (at, reason) = stalled(
        dir.path(),
        "turnover",
        &[
            "domain.n=64",
            "time.t_end=1",
            "params.unbinding=\"exponential\"",
            "params.k4=10",
            "initial.kind=\"modes\"",
            "initial.modes=[{field = \"eps\", n = 1, amp = 2.0}]",
            "time.max_steps=1e6",
            "blowup.enabled=false",
        ],
    );
    let (rate, dt) = (
        at["turnover_rate_max"].as_f64().expect("rate"),
        at["dt"].as_f64().expect("dt"),
    );
    assert!(rate > 1e7 && rate * dt > 0.3, "{at}");
    assert!(reason.contains("explicitly treated turnover"), "{reason}");
}

#[test]
fn non_finite_state_stops_as_diverged_keeping_the_last_good_state() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("div");
    // S1 run into its singularity with a fixed-step scheme and the blow-up detector off: the
    // state overflows to non-finite
    let o = run_scene(
        "s1",
        &[
            "blowup.enabled=false",
            "domain.n=128",
            "time.scheme=sbdf2",
            "time.dt=0.01",
            "time.t_end=8",
        ],
        &out,
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let s = summary(&out);
    assert_eq!(s["status"], "diverged");
    let at = &s["diverged_at"];
    let (t_bad, x_bad) = (at["t"].as_f64().expect("t"), at["x"].as_f64().expect("x"));
    assert!(
        t_bad > s["t_final"].as_f64().expect("t_final") && (0.0..35.0).contains(&x_bad),
        "{at}"
    );
    let f = hdf5::File::open(out.join("run.h5")).expect("file readable after an early stop");
    let status: hdf5::types::VarLenUnicode = f
        .attr("status")
        .expect("status")
        .read_scalar()
        .expect("read");
    assert_eq!(status.as_str(), "diverged");
    for name in ["eps", "rho", "phi"] {
        let v: Vec<f64> = f
            .dataset(&format!("final/{name}"))
            .expect("final")
            .read_raw()
            .expect("read");
        assert!(v.iter().all(|z| z.is_finite()), "final/{name} not finite");
    }
    let t_final: f64 = f
        .group("final")
        .expect("final")
        .attr("t")
        .expect("t")
        .read_scalar()
        .expect("read");
    assert_eq!(t_final, s["t_final"].as_f64().expect("t_final"));
    // the negative linear unbinding rate was reported before the divergence
    assert!(s["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .any(|w| w["kind"] == "negative_unbinding_rate"));
}

#[test]
fn ill_posed_scene_is_named_and_refused_unless_allowed() {
    let o = stresslet(&["linear", "s3", "--set", "params.eta=0", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["well_posed"], false);
    assert!(v["well_posedness"]
        .as_str()
        .expect("text")
        .contains("ill posed"));
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("ill");
    let o = run_scene("s3", &["params.eta=0"], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("ill posed") && !out.exists());
    let o = stresslet(&[
        "run",
        "s3",
        "--set",
        "params.eta=0",
        "--set",
        "domain.n=32",
        "--set",
        "time.t_end=0.05",
        "--allow-ill-posed",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(
        Path::new(&out.join("summary.json")).exists(),
        "{}",
        stderr(&o)
    );
    let s = summary(&out);
    assert!(s["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .any(|w| w["kind"] == "ill_posed"));
}

#[test]
fn linear_json_reports_phase_and_dispersion() {
    let dir = tempfile::tempdir().expect("tempdir");
    let png = dir.path().join("disp.png");
    let o = stresslet(&[
        "linear",
        "s1",
        "--json",
        "--plot",
        png.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["phase"], "segregation");
    assert!((v["bt0"].as_f64().expect("bt0") - 8.94).abs() < 1e-12);
    assert_eq!(v["q"].as_array().expect("q").len(), 256);
    assert_eq!(v["lambda_fastest"].as_array().expect("lambda").len(), 2);
    assert!(png.exists());
    for (scene, phase) in [("s3", "damped"), ("s4", "damped"), ("s5", "damped")] {
        let o = stresslet(&["linear", scene, "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        assert_eq!(v["phase"], phase, "{scene}");
    }
    let o = stresslet(&["scenes"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("s5"));
    // a 2D scene reports the sheet's theory: B̃0 + μ, over the |k| of its lattice
    let bt0 = |mu: &str| {
        let o = stresslet(&[
            "linear",
            "chains_2d",
            "--set",
            &format!("params.mu={mu}"),
            "--set",
            "domain.nx=16",
            "--set",
            "domain.ny=8",
            "--json",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        // (m_x, m_y) with 0 <= m_x < 8, |m_y| < 4, one of each ±k pair: 27 wave vectors,
        // fewer distinct |k|
        let nq = v["q"].as_array().expect("q").len();
        assert!((4..=27).contains(&nq), "{nq} wavenumbers");
        v["bt0"].as_f64().expect("bt0")
    };
    assert!((bt0("50") - bt0("0") - 50.0).abs() < 1e-12);
}

#[test]
fn blowup_run_exits_4_and_the_reanalysis_writes_its_products() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("bu");
    let o = run_scene("s1_modes", &["domain.n=256"], &out);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let s = summary(&out);
    assert_eq!(s["status"], "blowup");
    assert!(s["blowup"]["t0"].as_f64().expect("t0") > s["t_final"].as_f64().expect("t"));
    let run_h5 = out.join("run.h5");
    let o = stresslet(&["blowup", run_h5.to_str().expect("utf8"), "--range", "1,6"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("t0 = 4.0"), "{text}");
    for f in ["blowup.json", "blowup.h5", "blowup.png"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let h5 = hdf5::File::open(out.join("blowup.h5")).expect("blowup.h5");
    let xi = h5.dataset("collapse/xi").expect("collapse/xi");
    assert_eq!(xi.shape()[1], 256);
    // bad arguments are input errors
    let o = stresslet(&["blowup", run_h5.to_str().expect("utf8"), "--range", "5,1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--range"), "{}", stderr(&o));
    let o = stresslet(&["blowup", "/nonexistent/run.h5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no run.h5 there"), "{}", stderr(&o));
    // the run's directory names its file, as for the other commands
    let o = stresslet(&["blowup", out.to_str().expect("utf8"), "--range", "1,6"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("t0 = 4.0"));
    // a plane's run is refused, not read as one long line (its fit is the run's own)
    let plane = dir.path().join("plane");
    let o = run_scene(
        "chains_2d",
        &["domain.nx=32", "domain.ny=32", "time.t_end=0.2"],
        &plane,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = stresslet(&["blowup", plane.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the run lies on a plane"),
        "{}",
        stderr(&o)
    );
    assert!(!plane.join("blowup.json").exists(), "nothing written");
}

#[test]
fn convergence_writes_the_table_and_refuses_noise() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("conv");
    let o = stresslet(&[
        "convergence",
        "s1_modes",
        "--set",
        "domain.n=64",
        "--t-end",
        "1.0",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in [
        "convergence.csv",
        "convergence.md",
        "convergence.json",
        "convergence.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("convergence.csv")).expect("csv");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(
        rows.iter().any(|r| r.starts_with("fv,"))
            && rows.iter().any(|r| r.starts_with("spectral,"))
    );
    // the finest FV run is more accurate than the coarsest (second order)
    let fv: Vec<f64> = rows
        .iter()
        .filter(|r| r.starts_with("fv,"))
        .map(|r| {
            r.split(',')
                .nth(5)
                .expect("error column")
                .parse()
                .expect("number")
        })
        .collect();
    assert!(fv[fv.len() - 1] < fv[0] / 30.0, "{fv:?}");
    let o = stresslet(&[
        "convergence",
        "s1",
        "--t-end",
        "1.0",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("initial.kind"), "{}", stderr(&o));
}

/// points.csv rows without the wall-time column, sorted by id.
fn sweep_rows(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("points.csv")).expect("points.csv");
    let mut rows: Vec<String> = text
        .lines()
        .skip(1)
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
        .collect();
    rows.sort_by_key(|r| r.split(',').next().and_then(|i| i.parse::<usize>().ok()));
    rows
}

/// A 12-point sweep run straight, then stopped by `stop` once a few points are written (at
/// whatever moment that is) and resumed: the resumed rows equal the straight ones. Returns
/// the temp dir, the sweep file and the resumed directory for further checks.
fn sweep_stopped_and_resumed(
    stop: impl FnOnce(&mut std::process::Child),
    exit_code: Option<i32>,
) -> (tempfile::TempDir, std::path::PathBuf, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = dir.path().join("small.toml");
    std::fs::write(
        &spec,
        "scene = \"s3\"\nset = { \"domain.n\" = 64, \"time.t_end\" = 300.0 }\n[[axis]]\nkey = \"params.zeta_avg\"\nvalues = [1.0, 1.5, 2.0, 2.5, 3.0, 3.2]\n[[axis]]\nkey = \"params.B\"\nvalues = [4.0, 6.0]\n",
    )
    .expect("write sweep");
    let full = dir.path().join("full");
    let o = stresslet(&[
        "sweep",
        spec.to_str().expect("utf8"),
        "--out",
        full.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let want = sweep_rows(&full);
    assert_eq!(want.len(), 12);
    let part = dir.path().join("part");
    let mut child = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args([
            "sweep",
            spec.to_str().expect("utf8"),
            "--threads",
            "1",
            "--out",
            part.to_str().expect("utf8"),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    let csv = part.join("points.csv");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 4
        && start.elapsed().as_secs() < 60
    {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    stop(&mut child);
    let code = child.wait().expect("wait").code();
    if exit_code.is_some() {
        assert_eq!(code, exit_code);
    }
    let done = sweep_rows(&part).len();
    assert!((3..12).contains(&done), "{done} points before the stop");
    let o = stresslet(&[
        "sweep",
        spec.to_str().expect("utf8"),
        "--resume",
        "--out",
        part.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(sweep_rows(&part), want);
    (dir, spec, part)
}

#[test]
fn a_sweep_killed_with_sigkill_resumes_to_the_uninterrupted_result() {
    let (_dir, spec, part) = sweep_stopped_and_resumed(|c| c.kill().expect("SIGKILL"), None);
    // a sweep directory is not silently overwritten
    let o = stresslet(&[
        "sweep",
        spec.to_str().expect("utf8"),
        "--out",
        part.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
}

#[test]
fn a_sweep_interrupted_by_sigint_resumes_to_the_uninterrupted_result() {
    sweep_stopped_and_resumed(|c| sigint(c), Some(130));
}

#[test]
fn hostile_inputs_are_clear_errors_with_exit_2_and_nothing_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("never");
    let out_s = out.to_str().expect("utf8");
    // a grid larger than the machine: checked before anything is allocated
    let o = stresslet(&["run", "s1", "--set", "domain.n=2000000000", "--out", out_s]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("domain.n") && stderr(&o).contains("GiB"),
        "{}",
        stderr(&o)
    );
    // a truncated / garbage HDF5 file and a foreign one as the initial condition
    let garbage = dir.path().join("garbage.h5");
    std::fs::write(&garbage, b"\x89HDF\r\n\x1a\nnot really").expect("write");
    let foreign = dir.path().join("foreign.h5");
    {
        let f = hdf5::File::create(&foreign).expect("h5");
        f.new_dataset::<f64>()
            .shape(3)
            .create("something")
            .expect("ds");
    }
    for (file, needle) in [
        (&garbage, "initial.path"),
        (&foreign, "not a stresslet run file"),
    ] {
        let o = stresslet(&[
            "run",
            "s1",
            "--set",
            "initial.kind=\"file\"",
            "--set",
            &format!("initial.path=\"{}\"", file.display()),
            "--out",
            out_s,
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
    }
    // a scene path that is not UTF-8
    use std::os::unix::ffi::OsStrExt;
    let o = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .arg("run")
        .arg(std::ffi::OsStr::from_bytes(b"sc\xffene.toml"))
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists(), "nothing may be written");
}

fn long_run(out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args([
            "run",
            "travelling",
            "--set",
            "time.t_end=100000",
            "--set",
            "output.every=0.1",
            "--out",
            out.to_str().expect("utf8"),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn")
}

#[test]
fn sigint_ends_a_run_as_interrupted_and_sigkill_leaves_a_readable_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    // SIGINT: the current step finishes, the files are closed, exit 130
    let out = dir.path().join("int");
    let mut child = long_run(&out);
    std::thread::sleep(std::time::Duration::from_millis(800));
    sigint(&child);
    let status = child.wait().expect("wait");
    assert_eq!(status.code(), Some(130));
    let s = summary(&out);
    assert_eq!(s["status"], "interrupted");
    let data = stresslet_io::read_run(&out.join("run.h5")).expect("readable");
    assert_eq!(data.status, "interrupted");
    assert!(data.t.len() > 1);
    // SIGTERM (a batch scheduler's stop) does the same, with a checkpoint to resume from
    let out = dir.path().join("term");
    let mut child = long_run(&out);
    std::thread::sleep(std::time::Duration::from_millis(800));
    signal(&child, "TERM");
    assert_eq!(child.wait().expect("wait").code(), Some(130));
    assert_eq!(summary(&out)["status"], "interrupted");
    assert!(out.join("checkpoint.h5").exists());
    // SIGKILL at an arbitrary moment: every snapshot flushed before it is readable
    let out = dir.path().join("kill");
    let mut child = long_run(&out);
    std::thread::sleep(std::time::Duration::from_millis(700));
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let data = stresslet_io::read_run(&out.join("run.h5")).expect("readable after kill -9");
    assert!(data.t.len() > 1, "{} snapshots", data.t.len());
    for (name, snaps) in &data.fields {
        assert!(snaps.len() >= data.t.len().saturating_sub(1), "{name}");
        assert!(snaps.iter().flatten().all(|v| v.is_finite()), "{name}");
    }
    assert_eq!(data.status, "running");
}

fn signal(child: &std::process::Child, name: &str) {
    let ok = Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status()
        .expect("kill");
    assert!(ok.success(), "kill -{name}");
}

fn sigint(child: &std::process::Child) {
    signal(child, "INT");
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_run_interrupted_by_sigint_resumes_to_the_uninterrupted_result() {
    let dir = tempfile::tempdir().expect("tempdir");
    let args = |out: &Path| {
        vec![
            "run".to_string(),
            "travelling".into(),
            "--set".into(),
            "time.t_end=2400".into(),
            "--set".into(),
            "output.every=2".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    let straight = dir.path().join("straight");
    let o = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(args(&straight))
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let part = dir.path().join("part");
    let mut child = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(args(&part))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    // the run takes about 1.8 s on an idle 2-core machine: signal it once it has started
    // (its run file exists), not after a fixed delay it may outlast on a fast machine
    let started = std::time::Instant::now();
    while !part.join("run.h5").exists() && started.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    sigint(&child);
    assert_eq!(child.wait().expect("wait").code(), Some(130));
    let s = summary(&part);
    assert_eq!(s["status"], "interrupted");
    let t_int = s["t_final"].as_f64().expect("t_final");
    assert!(t_int > 0.0 && t_int < 2400.0, "interrupted at {t_int}");
    assert!(part.join("checkpoint.h5").exists());
    // a second run into the directory is refused; --resume continues it
    let o = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(args(&part))
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    let o = stresslet(&["run", "--resume", part.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (a, b) = (
        stresslet_io::read_run(&straight.join("run.h5")).expect("read"),
        stresslet_io::read_run(&part.join("run.h5")).expect("read"),
    );
    assert_eq!(bits(&a.t), bits(&b.t));
    for ((n, fa), (_, fb)) in a.fields.iter().zip(&b.fields) {
        for (sa, sb) in fa.iter().zip(fb) {
            assert_eq!(bits(sa), bits(sb), "{n}");
        }
    }
    for ((n, da), (_, db)) in a.diagnostics.iter().zip(&b.diagnostics) {
        assert_eq!(bits(da), bits(db), "{n}");
    }
    assert_eq!(b.status, "completed");
    let (sa, sb) = (summary(&straight), summary(&part));
    for key in [
        "steps",
        "rejected_steps",
        "rhs_evals",
        "snapshots",
        "t_final",
        "phi_max",
    ] {
        assert_eq!(sa[key], sb[key], "{key}");
    }
}

#[test]
fn hostile_resumes_and_scene_files_are_clear_errors_with_exit_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = |name: &str| dir.path().join(name);
    // a directory that does not exist, and one without a checkpoint
    let o = stresslet(&["run", "--resume", p("nowhere").to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a run directory"), "{}", stderr(&o));
    assert!(!p("nowhere").exists());
    std::fs::create_dir(p("empty")).expect("mkdir");
    let o = stresslet(&["run", "--resume", p("empty").to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no checkpoint"), "{}", stderr(&o));
    // an interrupted run whose checkpoint is truncated, foreign, or whose run.h5 is gone
    let good = p("good");
    let o = run_scene(
        "s1",
        &[
            "domain.n=64",
            "time.t_end=0.5",
            "output.checkpoint_every=0.2",
        ],
        &good,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let ck = std::fs::read(good.join("checkpoint.h5")).expect("checkpoint written");
    type Spoil = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Spoil, &str)> = vec![
        (
            "truncated",
            Box::new(move |d: &Path| {
                std::fs::write(d.join("checkpoint.h5"), &ck[..ck.len() / 2]).expect("w")
            }),
            "checkpoint.h5",
        ),
        (
            "foreign",
            Box::new(|d: &Path| {
                let f = hdf5::File::create(d.join("checkpoint.h5")).expect("h5");
                f.new_dataset::<f64>().shape(3).create("x").expect("ds");
            }),
            "not a stresslet checkpoint",
        ),
        (
            "no-run-file",
            Box::new(|d: &Path| std::fs::remove_file(d.join("run.h5")).expect("rm")),
            "run.h5",
        ),
        (
            "run-file-of-another-run",
            Box::new(|d: &Path| {
                hdf5::File::create(d.join("run.h5")).expect("h5");
            }),
            "not a stresslet run file",
        ),
    ];
    for (name, spoil, needle) in cases {
        let d = p(name);
        std::fs::create_dir(&d).expect("mkdir");
        for f in ["run.h5", "checkpoint.h5", "summary.json"] {
            std::fs::copy(good.join(f), d.join(f)).expect("copy");
        }
        spoil(&d);
        let before: Vec<_> = ["run.h5", "checkpoint.h5", "summary.json"]
            .iter()
            .map(|f| std::fs::read(d.join(f)).ok())
            .collect();
        // (the run completed: --t-end asks to extend it, so the files are what is refused)
        let o = stresslet(&["run", "--resume", d.to_str().expect("utf8"), "--t-end", "1"]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("cannot resume"),
            "{name}: {}",
            stderr(&o)
        );
        assert!(stderr(&o).contains(needle), "{name}: {}", stderr(&o));
        let after: Vec<_> = ["run.h5", "checkpoint.h5", "summary.json"]
            .iter()
            .map(|f| std::fs::read(d.join(f)).ok())
            .collect();
        assert!(before == after, "{name}: files were changed");
    }
    // scene files (S1 with one line spoiled): broken TOML, wrong types, non-finite numbers,
    // negative sizes, a bad checkpoint cadence
    let s1 = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/scenes/s1.toml"
    ))
    .expect("s1.toml");
    for (from, to, needle) in [
        ("[domain]", "[domain", "not valid TOML"),
        ("n = 512", "n = \"many\"", "domain.n"),
        ("L = 35.0", "L = [1, 2]", "domain.L"),
        ("B = 10.0", "B = nan", "params.B"),
        ("B = 10.0", "B = -inf", "params.B"),
        ("B = 10.0", "B = true", "params.B"),
        ("n = 512", "n = -64", "domain.n"),
        (
            "every = 0.05",
            "every = 0.05\ncheckpoint_every = -1.0",
            "output.checkpoint_every",
        ),
        (
            "every = 0.05",
            "every = 0.05\ncheckpoint_every = \"often\"",
            "output.checkpoint_every",
        ),
    ] {
        assert!(s1.contains(from), "{from}");
        let f = p("scene.toml");
        std::fs::write(&f, s1.replacen(from, to, 1)).expect("write");
        let out = p("never");
        let o = stresslet(&[
            "run",
            f.to_str().expect("utf8"),
            "--out",
            out.to_str().expect("utf8"),
        ]);
        assert_eq!(o.status.code(), Some(2), "{to}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{to}: {}", stderr(&o));
        assert!(!out.exists(), "{to}: wrote output");
    }
    // an output directory that is not UTF-8
    use std::os::unix::ffi::OsStrExt;
    let bad = dir.path().join(std::ffi::OsStr::from_bytes(b"out\xff"));
    let o = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(["run", "s1", "--out"])
        .arg(&bad)
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("UTF-8"), "{}", stderr(&o));
    assert!(!bad.exists());
}

#[test]
fn a_2d_run_writes_x_y_and_ny_by_nx_planes_with_pictures_and_a_checkpoint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("c2d");
    let o = stresslet(&[
        "run",
        "cell_anchors_2d",
        "--set",
        "domain.nx=32",
        "--set",
        "domain.ny=24",
        "--set",
        "time.t_end=0.4",
        "--set",
        "output.every=0.1",
        "--set",
        "output.checkpoint_every=0.2",
        "--out",
        out.to_str().expect("utf8"),
        "--plot",
        "--frames",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let f = hdf5::File::open(out.join("run.h5")).expect("h5");
    assert_eq!(f.dataset("x").expect("x").shape(), vec![32]);
    assert_eq!(f.dataset("y").expect("y").shape(), vec![24]);
    assert_eq!(
        f.dataset("fields/phi").expect("phi").shape(),
        vec![5, 24, 32]
    );
    drop(f); // closed: the resume below locks the file
    assert!(out.join("phi.png").exists() && out.join("eps.png").exists());
    assert!(out.join("frames/phi_0004.png").exists() && out.join("frames/eps_0000.png").exists());
    // 2D masses: the mask turns binding off outside the cell, so ∫ρ falls below ρ0 Lx Ly
    let s = summary(&out);
    assert!(s["mass_rho"].as_f64().expect("mass") < 1600.0);
    // the final checkpoint lets the run be extended: to t = 0.6 it equals a straight run
    assert!(out.join("checkpoint.h5").exists());
    let o = stresslet(&[
        "run",
        "--resume",
        out.to_str().expect("utf8"),
        "--t-end",
        "0.6",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let straight = dir.path().join("straight");
    let o = run_scene(
        "cell_anchors_2d",
        &[
            "domain.nx=32",
            "domain.ny=24",
            "time.t_end=0.6",
            "output.every=0.1",
        ],
        &straight,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (a, b) = (
        stresslet_io::read_run(&out.join("run.h5")).expect("read"),
        stresslet_io::read_run(&straight.join("run.h5")).expect("read"),
    );
    assert_eq!(a.t.len(), 7);
    assert_eq!(bits(&a.t), bits(&b.t));
    for ((n, fa), (_, fb)) in a.fields.iter().zip(&b.fields) {
        for (sa, sb) in fa.iter().zip(fb) {
            assert_eq!(bits(sa), bits(sb), "{n}");
        }
    }
    // a new end time before the checkpoint is refused
    let o = stresslet(&[
        "run",
        "--resume",
        out.to_str().expect("utf8"),
        "--t-end",
        "0.1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--t-end"), "{}", stderr(&o));
}

#[test]
fn a_2d_blowup_reports_x0_and_y0_of_a_peak_near_the_box_edge() {
    // punctum_2d: six long-wave modes all peaking at (x0, y0) = (0.92, 0.04) × 35, so the
    // punctum that collapses straddles the periodic edge y = 0
    let (x0, y0) = (0.92 * 35.0, 0.04 * 35.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("b2d");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "punctum_2d",
            "--force",
            "--out",
            out.to_str().expect("utf8"),
        ];
        args.extend_from_slice(extra);
        stresslet(&args)
    };
    // on a fixed 64² grid the punctum outgrows the grid before its fit can be confirmed: no
    // blow-up claim
    let o = run(&["--set", "domain.adaptive=false"]);
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    assert!(stderr(&o).contains("is not claimed"), "{}", stderr(&o));
    // the scene refines to 256² and the blow-up is confirmed (the fixed 256² run's t0: 4.3968)
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let s = summary(&out);
    let b = &s["blowup"];
    let num = |k: &str| b[k].as_f64().unwrap_or(f64::NAN);
    assert!((num("x0") - x0).abs() < 0.3, "x0 {}", b);
    assert!((num("y0") - y0).abs() < 0.3, "y0 {}", b);
    assert!(num("y0_err") < 0.5, "{b}");
    assert!(stderr(&o).contains("y0 = 1.4"), "{}", stderr(&o));
    // a punctum: two finite principal widths of one size
    let w: Vec<f64> = b["principal_widths"]
        .as_array()
        .expect("widths")
        .iter()
        .filter_map(serde_json::Value::as_f64)
        .collect();
    assert_eq!(w.len(), 2);
    let (lo, hi) = (w[0].min(w[1]), w[0].max(w[1]));
    assert!(hi < 1.5 * lo && lo > 0.5, "{w:?}");
}

#[test]
fn off_a_terminal_long_work_prints_plain_progress_lines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("p");
    let o = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(["run", "s1_modes", "--set", "domain.n=512", "--out"])
        .arg(&out)
        .env("STRESSLET_PROGRESS_SECONDS", "0.01")
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let lines: Vec<String> = stderr(&o)
        .lines()
        .filter(|l| l.starts_with("progress: t = "))
        .map(str::to_string)
        .collect();
    assert!(lines.len() >= 2, "{}", stderr(&o));
    for l in &lines {
        assert!(
            l.contains(" of 6e0 (") && l.contains(", dt = ") && l.contains("steps/s, ETA "),
            "{l}"
        );
    }
    // the interval can be turned off
    let o = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args([
            "run",
            "s1_modes",
            "--set",
            "domain.n=512",
            "--force",
            "--out",
        ])
        .arg(&out)
        .env("STRESSLET_PROGRESS_SECONDS", "0")
        .output()
        .expect("run");
    assert!(!stderr(&o).contains("progress:"), "{}", stderr(&o));
}

#[test]
fn plot_redraws_an_existing_run_in_every_kind() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("s1");
    let o = run_scene("s1", &["domain.n=128", "time.t_end=1"], &out);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let d = out.to_str().expect("utf8");
    for (args, file) in [
        (vec!["plot", d], "kymograph_phi.png"),
        (
            vec!["plot", d, "--kind", "snapshot", "--t", "0.5"],
            "phi_t0.5.png",
        ),
        (vec!["plot", d, "--kind", "diagnostics"], "diagnostics.png"),
        (vec!["plot", d, "--kind", "movie"], "movie_phi.gif"),
    ] {
        let o = stresslet(&args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        let size = std::fs::metadata(out.join(file)).map_or(0, |m| m.len());
        assert!(size > 10_000, "{args:?}: {file} has {size} bytes");
    }
    // one field into a named file; a misspelt field is named with its nearest
    let png = dir.path().join("eps.png");
    let o = stresslet(&[
        "plot",
        d,
        "--field",
        "eps",
        "--out",
        png.to_str().expect("utf8"),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(png.exists());
    let o = stresslet(&["plot", d, "--field", "ph"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("did you mean \"phi\""),
        "{}",
        stderr(&o)
    );
    // a plane has no kymograph
    let plane = dir.path().join("plane");
    let o = run_scene(
        "chains_2d",
        &["domain.nx=32", "domain.ny=32", "time.t_end=0.2"],
        &plane,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let p = plane.to_str().expect("utf8");
    let o = stresslet(&["plot", p, "--kind", "kymograph"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("plane"), "{}", stderr(&o));
    let o = stresslet(&["plot", p]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(plane.join("phi.png").exists());
}

#[test]
fn every_subcommand_has_its_own_line_of_help() {
    let o = stresslet(&["--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let commands: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .collect();
    assert!(commands.len() >= 8, "{text}");
    for line in commands {
        let mut words = line.split_whitespace();
        let name = words.next().expect("a command name");
        assert!(
            words.next().is_some(),
            "`{name}` has no description:\n{text}"
        );
        // each line describes its own command (the blow-up analysis once sat under plot)
        if name == "plot" {
            assert!(!line.contains("blow-up"), "{line}");
        }
    }
}

/// The number after `label` in `text`.
fn number_after(text: &str, label: &str) -> f64 {
    let rest = &text[text
        .find(label)
        .unwrap_or_else(|| panic!("no {label:?} in {text}"))
        + label.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|e| panic!("{label:?} in {text}: {e}"))
}

#[test]
fn continue_orbit_from_a_modulated_run_finds_the_relative_periodic_orbit() {
    // the travelling scene ends on a modulated mode-5 wave; at n = 128 the run is near enough
    // to it by t = 2500
    let dir = tempfile::tempdir().expect("tempdir");
    let run = dir.path().join("run");
    let o = run_scene(
        "travelling",
        &["domain.n=128", "time.t_end=2500", "output.every=0.5"],
        &run,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("mtw");
    let o = stresslet(&[
        "continue",
        "travelling",
        "--set",
        "domain.n=128",
        "--param",
        "params.zeta_avg",
        "--to",
        "3.501",
        "--orbit",
        "--from",
        run.to_str().expect("utf8"),
        "--ds",
        "5e-4",
        "--max-points",
        "2",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    // the orbit repeats after a fifth of the run's modulation period (sidebands 4 and 6 of a
    // mode-5 carrier), and Newton lands within a few per cent of that
    assert!(
        text.contains("1/5 of the run's modulation period"),
        "{text}"
    );
    let period = number_after(&text, "period ");
    let guess = number_after(&text, "(guess ");
    assert!((period - guess).abs() < 0.03 * guess, "{text}");
    // c is the carrier's drift; the shift per period agrees with it modulo L/5 (a shift by a
    // fifth of the box leaves the carrier unchanged)
    let (shift, drift) = (
        number_after(&text, "shift "),
        number_after(&text, "drift speed "),
    );
    let fifth = 35.0 / 5.0;
    let gap = drift * period - shift;
    assert!((gap - fifth * (gap / fifth).round()).abs() < 1e-3, "{text}");
    assert!(text.contains("stable (0 multipliers outside"), "{text}");
    let csv = std::fs::read_to_string(out.join("branch.csv")).expect("csv");
    let first: Vec<&str> = csv.lines().nth(1).expect("a row").split(',').collect();
    let c: f64 = first[1].parse().expect("c");
    assert!((c - drift).abs() < 1e-6 * drift.abs(), "{csv}");
}

#[test]
fn continue_writes_a_branch_a_run_can_start_from_and_refuses_bad_input() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("branch");
    let o = stresslet(&[
        "continue",
        "travelling",
        "--set",
        "domain.n=64",
        "--set",
        "params.zeta_avg=3.4",
        "--param",
        "params.zeta_avg",
        "--to",
        "3.5",
        "--hopf",
        "5",
        "--ds",
        "1e-3",
        "--max-points",
        "6",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("Hopf point of box mode 5 at params.zeta_avg = 3.48854776"),
        "{text}"
    );
    for f in ["branch.csv", "branch.h5", "branch.json", "branch.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("branch.csv")).expect("csv");
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .expect("header")
        .starts_with("params.zeta_avg,c,period,amplitude,stable,bifurcation"));
    assert_eq!(lines.count(), 6);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("branch.json")).expect("json"))
            .expect("JSON");
    assert_eq!(json["stop"], "max_points");
    assert_eq!(json["hopf"]["mode"], 5);
    // a run starts from point 5 of the branch (branch.h5 has the run-file layout)
    let h5 = out.join("branch.h5");
    let run = dir.path().join("run");
    let o = run_scene(
        "travelling",
        &[
            "domain.n=64",
            "time.t_end=1",
            "initial.kind=\"file\"",
            &format!("initial.path={:?}", h5.to_str().expect("utf8")),
            "initial.index=5",
        ],
        &run,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // bad input: the key, the value and the constraint; nothing written
    let cases: &[(&[&str], &str)] = &[
        (
            &["--param", "domain.L", "--to", "40", "--hopf"],
            "--param domain.L",
        ),
        (
            &["--param", "params.zeta_avg", "--to", "3.9", "--hopf", "5"],
            "already grows in mode(s) 5",
        ),
        (
            &["--param", "params.zeta_avg", "--to", "4.0", "--hopf", "99"],
            "--hopf 99",
        ),
        (
            &[
                "--param",
                "params.zeta_avg",
                "--to",
                "4.0",
                "--hopf",
                "--ds=-1",
            ],
            "--ds -1",
        ),
    ];
    for (args, want) in cases {
        let bad = dir.path().join("bad");
        let mut all = vec!["continue", "travelling", "--set", "domain.n=64"];
        all.extend_from_slice(args);
        all.extend(["--out", bad.to_str().expect("utf8")]);
        let o = stresslet(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!bad.exists(), "{args:?} wrote {}", bad.display());
    }
    // a swap's orbit branch from a run (two orbits: the run's and one step on)
    let swap = dir.path().join("swap");
    let o = run_scene(
        "swap_exponential",
        &[
            "domain.adaptive=false",
            "domain.n=128",
            "time.t_end=120",
            "output.every=0.25",
        ],
        &swap,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let orbits = dir.path().join("orbits");
    let o = stresslet(&[
        "continue",
        "swap_exponential",
        "--set",
        "domain.adaptive=false",
        "--set",
        "domain.n=128",
        "--param",
        "params.zeta_avg",
        "--to",
        "3.6",
        "--orbit",
        "--from",
        swap.to_str().expect("utf8"),
        "--max-points",
        "2",
        "--out",
        orbits.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("orbit: params.zeta_avg = 3.550000, period 4.2"),
        "{text}"
    );
    let csv = std::fs::read_to_string(orbits.join("branch.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 3, "{csv}");
    // a run of another box, or one with no pattern, is refused as a start, naming why
    for (sets, want) in [
        (
            &["domain.n=64", "domain.L=30", "time.t_end=1"][..],
            "not the scene's box",
        ),
        (
            &["domain.n=64", "time.t_end=1", "initial.kind=\"steady\""][..],
            "is homogeneous",
        ),
    ] {
        let r = dir.path().join("start");
        let o = run_scene("travelling", sets, &r);
        assert!(o.status.success(), "{}", stderr(&o));
        let bad = dir.path().join("bad_start");
        let o = stresslet(&[
            "continue",
            "travelling",
            "--set",
            "domain.n=64",
            "--param",
            "params.zeta_avg",
            "--to",
            "3.6",
            "--from",
            r.to_str().expect("utf8"),
            "--out",
            bad.to_str().expect("utf8"),
        ]);
        assert_eq!(o.status.code(), Some(2), "{sets:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{sets:?}: {}", stderr(&o));
        assert!(!bad.exists());
        std::fs::remove_dir_all(&r).expect("rm");
    }
    // walls and planes are refused, naming why
    for (scene, want) in [("s8", "walls"), ("chains_2d", "plane")] {
        let o = stresslet(&[
            "continue",
            scene,
            "--param",
            "params.zeta_avg",
            "--to",
            "3",
            "--hopf",
        ]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(want), "{scene}: {}", stderr(&o));
    }
}

#[test]
fn chains_finds_the_free_disks_rim_ring_and_refuses_a_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("disk");
    let o = run_scene(
        "cell_free_disk",
        &[
            "domain.nx=64",
            "domain.ny=64",
            "time.t_end=1.0",
            "output.every=0.5",
        ],
        &out,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = stresslet(&["chains", out.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.join("chains.png").exists());
    let text = std::fs::read_to_string(out.join("chains.json")).expect("chains.json");
    let r: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let chains = r["graph"]["chains"].as_array().expect("chains");
    // φ gathers in a ring inside the free rim (radius 15): one closed chain
    assert_eq!(chains.len(), 1, "{text}");
    let c = &chains[0];
    assert!(c["ends"].as_array().expect("ends").is_empty());
    let length = c["length"].as_f64().expect("length");
    let radius = length / (2.0 * std::f64::consts::PI);
    assert!(radius > 9.0 && radius < 15.0, "{length}");
    let curvature = c["curvature"].as_f64().expect("curvature");
    assert!(
        (curvature * radius - 1.0).abs() < 0.1,
        "{curvature} vs 1/{radius}"
    );
    assert!(c["tension"].as_f64().expect("tension").abs() > 0.0);
    // the free cell's last state carries its displacement: the rim contracts (u points inward
    // around the whole rim, 10 < r < 14 about the centre (20, 20)), which the stress and strain
    // pictures draw as arrows
    let f = hdf5::File::open(out.join("run.h5")).expect("run.h5");
    let read = |name: &str| -> Vec<f64> {
        f.dataset(&format!("final/{name}"))
            .expect("final displacement")
            .read_raw()
            .expect("read")
    };
    let (ux, uy) = (read("ux"), read("uy"));
    let (n, h) = (64usize, 40.0 / 64.0);
    let (mut inward, mut rim) = (0usize, 0usize);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * h - 20.0, j as f64 * h - 20.0);
            let r = x.hypot(y);
            if (10.0..14.0).contains(&r) {
                rim += 1;
                if ux[j * n + i] * x + uy[j * n + i] * y < 0.0 {
                    inward += 1;
                }
            }
        }
    }
    assert!(
        rim > 100 && inward == rim,
        "{inward} of {rim} rim points move inward"
    );
    for png in ["cell_stress.png", "cell_strain.png"] {
        assert!(out.join(png).exists(), "{png}");
    }
    // a line has no chains
    let line = dir.path().join("s1");
    let o = run_scene("s1", &["time.t_end=0.1", "domain.n=32"], &line);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = stresslet(&["chains", line.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("on a line"), "{}", stderr(&o));
    let o = stresslet(&["chains", out.to_str().expect("utf8"), "--level", "1.5"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--level"), "{}", stderr(&o));
    // a new run over it (--force) removes the old run's chain products with the rest
    let o = stresslet(&[
        "run",
        "cell_free_disk",
        "--set",
        "domain.nx=32",
        "--set",
        "domain.ny=32",
        "--set",
        "time.t_end=0.01",
        "--out",
        out.to_str().expect("utf8"),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in [
        "chains.json",
        "chains.png",
        "cell_stress.png",
        "cell_strain.png",
    ] {
        assert!(!out.join(f).exists(), "{f} left behind");
    }
}

#[test]
fn a_closed_pipe_ends_a_command_quietly_not_with_a_panic() {
    // `stresslet linear SCENE | head -1`: the reader goes away while the dispersion curve is
    // still being printed
    let mut child = Command::new(env!("CARGO_BIN_EXE_stresslet"))
        .args(["linear", "s1", "--q-max", "5", "--nq", "200000"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("wait");
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        // SIGPIPE (13 on Linux and the BSDs), as `yes | head -1` ends
        assert_eq!(o.status.signal(), Some(13), "{:?}", o.status);
    }
}

#[test]
fn a_3d_run_plots_slices_and_projections_and_labels_its_structures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("box");
    let o = run_scene(
        "chains_3d",
        &[
            "domain.nx=16",
            "domain.ny=16",
            "domain.nz=16",
            "initial.n_modes=3",
            "time.t_end=0.4",
            "output.every=0.2",
            // 16³ is coarse for S1's products: the output contract, not the physics
            "blowup.max_tail=1e-2",
        ],
        &out,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("run.xdmf").is_file(), "the sidecar");
    // a box has no kymograph; its snapshot is three mid-plane slices and a projection
    let o = stresslet(&["plot", out.to_str().expect("utf8"), "--kind", "kymograph"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("in a box"), "{}", stderr(&o));
    let o = stresslet(&["plot", out.to_str().expect("utf8"), "--field", "phi"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for v in ["xy", "xz", "yz", "mip"] {
        let p = out.join(format!("phi_{v}.png"));
        let bytes = std::fs::read(&p).expect("png");
        assert_eq!(&bytes[1..4], b"PNG", "{}", p.display());
    }
    // its snapshots are read one at a time: an earlier one by --t, and the movie of every
    // projection
    let o = stresslet(&[
        "plot",
        out.to_str().expect("utf8"),
        "--field",
        "eps",
        "--t",
        "0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let named = std::fs::read_dir(&out)
        .expect("dir")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("eps_t0.2") && n.ends_with("_mip.png"))
        .count();
    assert_eq!(named, 1, "eps at t = 0.2, projected");
    let o = stresslet(&["plot", out.to_str().expect("utf8"), "--kind", "movie"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let gif = std::fs::read(out.join("movie_phi.gif")).expect("gif");
    assert_eq!(&gif[..3], b"GIF");
    let o = stresslet(&["structures", out.to_str().expect("utf8")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("structures.json")).expect("structures.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let snaps = v["snapshots"].as_array().expect("snapshots");
    assert_eq!(snaps.len(), 3, "t = 0, 0.2, 0.4");
    for s in snaps {
        let found = s["structures"].as_array().expect("structures");
        let counted: u64 = ["sheet", "line", "punctum"]
            .iter()
            .map(|k| s["counts"][k].as_u64().expect("count"))
            .sum();
        assert_eq!(counted as usize, found.len());
        assert!(counted > 0, "noise has maxima above half its peak");
        for f in found {
            let c: Vec<f64> = f["curvatures"]
                .as_array()
                .expect("curvatures")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect();
            assert!(c[0] < 0.0 && c[0] <= c[1] && c[1] <= c[2], "{c:?}");
        }
    }
    assert!(out.join("structures.png").is_file());
    // a 1D run has no structures to label
    let line = dir.path().join("line");
    let o = run_scene("s1", &["time.t_end=0.1"], &line);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = stresslet(&["structures", line.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not 3D"), "{}", stderr(&o));
}
