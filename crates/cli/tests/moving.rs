//! The moving mesh through the command line: a scene that asks for it (`space.method =
//! "moving"`), its run file (every snapshot's nodes in `/mesh/x`), its agreement with the
//! spectral stepper where both resolve the solution, its resume after `kill -9`, its pictures,
//! and the scenes it refuses.

mod common;

use common::*;
use std::path::Path;
use stresslet_moving::Trig;

/// `stresslet run SCENE --set K=V … EXTRA --out OUT`, as owned strings.
fn run_args(scene: &str, sets: &[String], extra: &[&str], out: &Path) -> Vec<String> {
    let mut a = vec!["run".to_string(), scene.to_string()];
    for kv in sets {
        a.extend(["--set".to_string(), kv.clone()]);
    }
    a.extend(extra.iter().map(|e| (*e).to_string()));
    a.extend(["--out".to_string(), s(out).to_string()]);
    a
}

/// S1 from its modes on `n` moving nodes to `t_end` (tolerance `tol`), snapshots every 0.5.
fn moving_s1(out: &Path, n: usize, t_end: &str, tol: &str, extra: &[&str]) -> Vec<String> {
    let sets = [
        "space.method=moving".to_string(),
        format!("domain.n={n}"),
        format!("time.t_end={t_end}"),
        format!("time.tol={tol}"),
        "output.every=0.5".to_string(),
    ];
    run_args("s1_modes", &sets, extra, out)
}

fn run_ok(args: &[String]) {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run(&a);
    assert_eq!(o.status.code(), Some(0), "{a:?}: {}", err(&o));
}

/// Largest difference between a moving-mesh run's snapshots and the spectral run's
/// interpolants at its nodes, relative to each field's variation; and checks the layout of
/// `/mesh/x` on the way.
fn worst_against_spectral(moving: &Path, spectral: &Path, l: f64) -> f64 {
    let a = stresslet_io::read_run(&moving.join("run.h5")).expect("moving run");
    let b = stresslet_io::read_run(&spectral.join("run.h5")).expect("spectral run");
    assert!(a.moving && !b.moving);
    assert_eq!(a.t, b.t, "the same snapshot times");
    assert_eq!(a.mesh.len(), a.t.len(), "one row of nodes a snapshot");
    let mut worst: f64 = 0.0;
    for (k, nodes) in a.mesh.iter().enumerate() {
        assert_eq!(nodes.len(), a.x.len());
        // increasing, the first in [0, L), one period in all
        assert!(nodes.windows(2).all(|w| w[1] > w[0]), "snapshot {k}");
        assert!((0.0..l).contains(&nodes[0]) && nodes[nodes.len() - 1] < nodes[0] + l);
        for ((name, got), (_, want)) in a.fields.iter().zip(&b.fields) {
            let trig = Trig::new(&want[k], l);
            let mean = want[k].iter().sum::<f64>() / want[k].len() as f64;
            let scale = want[k]
                .iter()
                .fold(0.0_f64, |m, v| m.max((v - mean).abs()))
                .max(1e-3);
            let diff = nodes
                .iter()
                .zip(&got[k])
                .fold(0.0_f64, |m, (&x, &u)| m.max((u - trig.at(x)).abs()));
            if k > 0 {
                worst = worst.max(diff / scale);
            }
            assert!(diff.is_finite(), "{name} at snapshot {k}");
        }
    }
    // the last state is stored with its nodes
    let last = a.last.expect("final state");
    let fx = last
        .fields
        .iter()
        .find(|(n, _)| n == "x")
        .expect("/final/x");
    assert_eq!(&fx.1, a.mesh.last().expect("rows"));
    worst
}

#[test]
fn a_moving_mesh_run_converges_to_the_spectral_run_and_writes_its_nodes() {
    let d = tempfile::tempdir().expect("tempdir");
    let spectral = d.path().join("spectral");
    let o = run(&[
        "run",
        "s1_modes",
        "--set",
        "domain.n=256",
        "--set",
        "time.t_end=3",
        "--set",
        "time.tol=1e-11",
        "--set",
        "output.every=0.5",
        "--out",
        s(&spectral),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let mut errors = vec![];
    for n in [100, 200] {
        let out = d.path().join(format!("moving{n}"));
        run_ok(&moving_s1(&out, n, "3", "1e-10", &[]));
        errors.push(worst_against_spectral(&out, &spectral, 35.0));
    }
    // measured: 5.5e-4 at 100 nodes, 7.1e-5 at 200 (order 3.0; the spectral run is exact to
    // ~1e-10); the strain's error dominates (ρ and φ: 4.9e-4 and 3.3e-5)
    assert!(errors[1] < 1.5e-4, "{errors:?}");
    let order = (errors[0] / errors[1]).log2();
    assert!(order > 2.5, "order {order:.2} from {errors:?}");
}

#[test]
fn a_moving_mesh_run_killed_with_sigkill_resumes_to_the_same_bits() {
    let d = tempfile::tempdir().expect("tempdir");
    let whole = d.path().join("whole");
    let part = d.path().join("part");
    let extra = ["--set", "output.checkpoint_every=0.25"];
    run_ok(&moving_s1(&whole, 160, "3.5", "1e-10", &extra));
    // the same run killed once it has checkpointed, then resumed
    let args = moving_s1(&part, 160, "3.5", "1e-10", &extra);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut child = spawn_quiet(&a);
    wait_until_exists(&part.join("checkpoint.h5"), 120);
    child.kill().expect("SIGKILL");
    child.wait().expect("wait");
    // killed mid-run: the file says it was being written, and holds fewer snapshots
    assert_eq!(status_attr(&part.join("run.h5")), "running");
    let o = run(&["run", "--resume", s(&part)]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_same_run(&whole.join("run.h5"), &part.join("run.h5"));
}

#[test]
fn a_moving_mesh_run_draws_its_kymograph_and_its_profile_on_its_nodes() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("m");
    run_ok(&moving_s1(&out, 64, "2", "1e-6", &[]));
    for kind in ["kymograph", "snapshot"] {
        let png = d.path().join(format!("{kind}.png"));
        let o = run(&[
            "plot",
            s(&out),
            "--kind",
            kind,
            "--field",
            "phi",
            "--out",
            s(&png),
        ]);
        assert_eq!(o.status.code(), Some(0), "{kind}: {}", err(&o));
        let bytes = std::fs::read(&png).expect("png");
        assert!(
            bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000,
            "{kind}"
        );
    }
}

#[test]
fn scenes_a_moving_mesh_cannot_run_are_refused_naming_the_key() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("never");
    let cases: [(&[&str], &str); 10] = [
        (&["space.method=moving", "domain.n=8"], "domain.n"),
        (
            &["space.method=moving", "domain.boundary=\"walls\""],
            "domain.boundary",
        ),
        (
            &["space.method=moving", "space.mesh_tau=0"],
            "space.mesh_tau",
        ),
        (
            &["space.method=moving", "space.mesh_tau=1e9"],
            "space.mesh_tau",
        ),
        (
            &["space.method=moving", "space.mesh_weight=-1"],
            "space.mesh_weight",
        ),
        (
            &["space.method=moving", "space.mesh_smoothing=100"],
            "space.mesh_smoothing",
        ),
        (
            &[
                "space.method=moving",
                "time.scheme=\"sbdf2\"",
                "time.dt=1e-3",
            ],
            "time.scheme",
        ),
        (
            &["space.method=moving", "domain.adaptive=true"],
            "domain.adaptive",
        ),
        (
            &["space.method=moving", "time.turnover=\"split\""],
            "time.turnover",
        ),
        (&["space.method=\"movng\""], "space.method"),
    ];
    for (sets, key) in cases {
        assert_refused("s1_modes", sets, &[key], &out);
    }
    // a fixed step without a tolerance: a moving mesh steps by its error
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenes/s1_modes.toml");
    let text = std::fs::read_to_string(scene).expect("s1_modes.toml");
    assert!(text.contains("tol = 1e-6"));
    let fixed = d.path().join("fixed.toml");
    std::fs::write(&fixed, text.replace("tol = 1e-6", "dt = 1e-3")).expect("write");
    assert_refused(
        s(&fixed),
        &["space.method=moving"],
        &["time.dt", "time.tol"],
        &out,
    );
    // a plane on a moving mesh
    assert_refused(
        "chains_2d",
        &["space.method=moving"],
        &["space.method"],
        &out,
    );
}

/// `stresslet run SCENE --set …` exits 2 naming every one of `keys`, and writes nothing.
fn assert_refused(scene: &str, sets: &[&str], keys: &[&str], out: &Path) {
    let mut a = vec!["run", scene];
    for kv in sets {
        a.extend(["--set", kv]);
    }
    a.extend(["--out", s(out)]);
    let o = run(&a);
    assert_eq!(o.status.code(), Some(2), "{scene} {sets:?}: {}", err(&o));
    for key in keys {
        assert!(err(&o).contains(key), "{scene} {sets:?}: {}", err(&o));
    }
    assert!(!out.exists(), "{scene} {sets:?} wrote something");
}

/// S1 from its modes, adaptive from 128 to 512 points, to `t_end`, with `extra` settings.
fn adaptive_s1(out: &Path, t_end: &str, extra: &[&str]) -> Vec<String> {
    let sets = [
        "domain.n=128".to_string(),
        "domain.adaptive=true".to_string(),
        "domain.n_max=512".to_string(),
        format!("time.t_end={t_end}"),
    ];
    run_args("s1_modes", &sets, extra, out)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
        .expect("json")
}

#[test]
fn an_adaptive_run_that_outgrows_its_finest_grid_goes_on_on_a_moving_mesh() {
    let d = tempfile::tempdir().expect("tempdir");
    // without the hand-off: the finest grid (512) loses the collapse before t = 4
    let stop = d.path().join("stop");
    let a = adaptive_s1(&stop, "4.03", &[]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = run(&a);
    assert!(matches!(o.status.code(), Some(4 | 5)), "{}", err(&o));
    let stopped = summary(&stop);
    let t_stop = stopped["t_final"].as_f64().expect("t");
    assert!(t_stop < 4.0, "{t_stop}");
    // with it: the same run to the same step, then 512 moving nodes to t = 4.03
    let moved = d.path().join("moved");
    run_ok(&adaptive_s1(
        &moved,
        "4.03",
        &["--set", "domain.outgrow=moving"],
    ));
    let sm = summary(&moved);
    assert_eq!(sm["status"], "completed");
    let w = sm["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .find(|w| w["kind"] == "handoff")
        .expect("a handoff entry")
        .clone();
    assert_eq!(w["t"].as_f64(), Some(t_stop), "{w}");
    assert_eq!(
        (w["working_n"].as_u64(), w["nodes"].as_u64()),
        (Some(512), Some(512))
    );
    // φ_max at t = 4.03 against the spectral stepper at N = 4096 (80.316560, docs/blowup.md)
    let phi = sm["phi_max"].as_f64().expect("phi_max");
    assert!((phi / 80.316560 - 1.0).abs() < 1e-3, "{phi}");
    // the file: the handoff attribute, a row of nodes a snapshot, the grid's points before
    let data = stresslet_io::read_run(&moved.join("run.h5")).expect("read");
    assert!(data.moving && data.mesh.len() == data.t.len());
    let before = data.t.iter().filter(|&&t| t <= t_stop).count();
    assert!(before > 10 && before < data.t.len());
    for (k, row) in data.mesh.iter().enumerate() {
        assert_eq!(row.len(), 128);
        if k < before {
            assert_eq!(bits(row), bits(&data.x), "snapshot {k} before the hand-off");
        }
    }
    assert_ne!(bits(data.mesh.last().expect("rows")), bits(&data.x));
    let f = hdf5::File::open(moved.join("run.h5")).expect("h5");
    let attr: hdf5::types::VarLenUnicode = f
        .attr("handoff")
        .expect("handoff attribute")
        .read_scalar()
        .expect("string");
    assert!(attr.as_str().contains("\"nodes\":512"), "{}", attr.as_str());
    // stopped after the hand-off and resumed: the same run to the bit
    let part = d.path().join("part");
    run_ok(&adaptive_s1(
        &part,
        "4.0",
        &[
            "--set",
            "domain.outgrow=moving",
            "--set",
            "output.checkpoint_every=1",
        ],
    ));
    let o = run(&["run", "--resume", s(&part), "--t-end", "4.03"]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_same_run(&moved.join("run.h5"), &part.join("run.h5"));
}

#[test]
fn a_hand_off_a_scene_cannot_make_is_refused_naming_domain_outgrow() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("never");
    let cases: [(&str, &[&str]); 5] = [
        ("s1_modes", &["domain.outgrow=moving"]),
        (
            "s1_modes",
            &["domain.adaptive=true", "domain.outgrow=\"grow\""],
        ),
        (
            "s1_modes",
            &[
                "domain.adaptive=true",
                "domain.boundary=\"walls\"",
                "domain.outgrow=moving",
            ],
        ),
        ("s8", &["domain.adaptive=true", "domain.outgrow=moving"]),
        (
            "chains_2d",
            &["domain.adaptive=true", "domain.outgrow=moving"],
        ),
    ];
    for (scene, sets) in cases {
        assert_refused(scene, sets, &["domain.outgrow"], &out);
    }
}
