//! Checkpoint and restart: a run interrupted (once or several times) and resumed from its
//! `checkpoint.h5` equals the uninterrupted run bit-for-bit — snapshots, diagnostics, final
//! state and the work counters — for each stepper and time scheme.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use stresslet::io::{read_run, RunData, Summary};
use stresslet::model::Status;
use stresslet::run::{prepare, resume, RunOptions};

/// Runs `scene` with `set` into `dir`, interrupting it when t first passes each of `stops`
/// and resuming from the checkpoint each time. Returns the run file and the final summary.
fn run_with_stops(dir: &Path, set: &[&str], stops: &[f64]) -> (RunData, Summary) {
    run_scene_with_stops("s1_modes", dir, set, stops)
}

/// [`run_with_stops`] of any bundled scene.
fn run_scene_with_stops(name: &str, dir: &Path, set: &[&str], stops: &[f64]) -> (RunData, Summary) {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let scene = stresslet::scene::load(name, &set).expect("scene");
    let prepared = prepare(scene, false).expect("prepare");
    let mut remaining = stops.to_vec();
    let mut first = true;
    let mut prepared = Some(prepared);
    loop {
        let flag = Arc::new(AtomicBool::new(false));
        let next = remaining.first().copied();
        let f = flag.clone();
        let mut progress = move |t: f64, _: f64| {
            if next.is_some_and(|s| t >= s) {
                f.store(true, Ordering::Relaxed);
            }
        };
        let mut opts = RunOptions::new(dir);
        opts.interrupt = Some(flag);
        opts.progress = Some(&mut progress);
        let s = if first {
            first = false;
            prepared.take().expect("once").execute(opts).expect("run")
        } else {
            resume(opts).expect("resume")
        };
        if s.status == Status::Interrupted {
            assert!(next.is_some(), "interrupted without a stop");
            remaining.remove(0);
            continue;
        }
        assert!(
            remaining.is_empty(),
            "run ended ({}) before its stops",
            s.status
        );
        let data = read_run(&dir.join("run.h5")).expect("read run.h5");
        return (data, s);
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_identical(a: &(RunData, Summary), b: &(RunData, Summary)) {
    let ((ra, sa), (rb, sb)) = (a, b);
    assert_eq!(ra.t.len(), rb.t.len(), "snapshot count");
    assert_eq!(bits(&ra.t), bits(&rb.t), "snapshot times");
    for ((na, fa), (nb, fb)) in ra.fields.iter().zip(&rb.fields) {
        assert_eq!(na, nb);
        for (k, (sa, sb)) in fa.iter().zip(fb).enumerate() {
            assert_eq!(bits(sa), bits(sb), "field {na}, snapshot {k}");
        }
    }
    for ((na, da), (_, db)) in ra.diagnostics.iter().zip(&rb.diagnostics) {
        assert_eq!(bits(da), bits(db), "diagnostic {na}");
    }
    assert_eq!(ra.status, rb.status);
    assert_eq!(
        (
            sa.status.as_str(),
            sa.steps,
            sa.rejected_steps,
            sa.rhs_evals,
            sa.snapshots
        ),
        (
            sb.status.as_str(),
            sb.steps,
            sb.rejected_steps,
            sb.rhs_evals,
            sb.snapshots
        )
    );
    assert_eq!(sa.t_final.to_bits(), sb.t_final.to_bits());
    assert_eq!(
        serde_json::to_string(&sa.reports).expect("json"),
        serde_json::to_string(&sb.reports).expect("json"),
        "observer reports (blow-up estimate)"
    );
}

fn check(set: &[&str], stops: &[f64]) {
    let dir = tempfile::tempdir().expect("tempdir");
    let straight = run_with_stops(&dir.path().join("straight"), set, &[]);
    let resumed = run_with_stops(&dir.path().join("resumed"), set, stops);
    assert!(straight.0.t.len() > 10);
    assert_identical(&straight, &resumed);
}

#[test]
fn spectral_ark4_adaptive_restart_is_bit_identical_through_the_blowup() {
    // S1 to its singularity: the blow-up detector's memory must be restored too, or the
    // densified output and the stop differ
    check(&["domain.n=256"], &[1.3, 3.0, 3.8]);
}

#[test]
fn a_split_turnover_run_with_walls_resumes_bit_identically() {
    // the split keeps its step start and whole-step result inside a step only: a resume from
    // a checkpoint between steps must give the same run
    check(
        &[
            "domain.n=128",
            "domain.boundary=\"walls\"",
            "time.turnover=\"split\"",
            "params.unbinding=\"exponential\"",
            "time.t_end=3.0",
        ],
        &[0.7, 2.1],
    );
}

#[test]
fn spectral_sbdf2_restart_restores_the_previous_step() {
    // SBDF2 needs y_{n-1} and N(y_{n-1}): a restart without them would restart with SBDF1
    check(
        &[
            "domain.n=128",
            "time.scheme=\"sbdf2\"",
            "time.dt=2e-3",
            "time.t_end=2.0",
        ],
        &[0.5011, 1.3],
    );
}

#[test]
fn finite_volume_restart_is_bit_identical() {
    check(
        &["domain.n=256", "space.method=\"fv\"", "time.t_end=3.0"],
        &[0.7, 2.2],
    );
}

#[test]
fn walls_and_periodic_checkpoints_do_not_change_the_result() {
    // checkpoint_every writes checkpoints the uninterrupted run does not resume from: they
    // must not perturb the stepping
    let dir = tempfile::tempdir().expect("tempdir");
    let base = [
        "domain.n=128",
        "domain.boundary=\"walls\"",
        "time.t_end=2.0",
    ];
    let plain = run_with_stops(&dir.path().join("plain"), &base, &[]);
    let mut with_ck = base.to_vec();
    with_ck.push("output.checkpoint_every=0.3");
    let ck = run_with_stops(&dir.path().join("ck"), &with_ck, &[1.1]);
    assert!(dir.path().join("ck/checkpoint.h5").exists());
    assert_identical(&plain, &ck);
}

#[test]
fn an_adaptive_run_resumed_after_its_refinements_is_bit_identical() {
    // S1 from its modes refines 128 → 256 (t ≈ 3.55) → 512 (t ≈ 3.85) → 1024 (t ≈ 3.95) and
    // then blows up: interrupts after the first and the second refinement restore the
    // refined grid, its state, the detector's fits at the coarser grids, and the verdict
    check(
        &["domain.n=128", "domain.adaptive=true", "domain.n_max=1024"],
        &[3.7, 3.9],
    );
}

#[test]
fn a_stalled_run_resumed_inside_its_pace_blocks_stalls_at_the_same_step() {
    // steps held at dt_max: the pace monitor stalls the run after its second block of steps;
    // interrupts inside the first and the second block must restore the monitor's memory
    let set = [
        "domain.n=128",
        "time.t_end=10.0",
        "time.dt_max=1e-4",
        "time.max_steps=25000",
    ];
    let dir = tempfile::tempdir().expect("tempdir");
    let straight = run_with_stops(&dir.path().join("straight"), &set, &[]);
    let resumed = run_with_stops(&dir.path().join("resumed"), &set, &[0.5, 1.5]);
    assert_eq!(straight.1.status, Status::Stalled);
    assert_eq!(
        straight.1.steps,
        2 * stresslet::run::PACE_BLOCK as usize + 1
    );
    assert_identical(&straight, &resumed);
}

#[test]
fn a_3d_run_resumed_twice_is_bit_identical_and_its_sidecar_names_every_snapshot() {
    let set = [
        "domain.nx=16",
        "domain.ny=16",
        "domain.nz=16",
        "initial.n_modes=3",
        "time.t_end=0.8",
        "output.every=0.05",
        "blowup.max_tail=1e-2",
    ];
    let dir = tempfile::tempdir().expect("tempdir");
    let straight = run_scene_with_stops("chains_3d", &dir.path().join("straight"), &set, &[]);
    let resumed =
        run_scene_with_stops("chains_3d", &dir.path().join("resumed"), &set, &[0.2, 0.55]);
    assert!(straight.0.t.len() > 10 && !straight.0.z.is_empty());
    assert_identical(&straight, &resumed);
    let sidecar =
        |d: &str| std::fs::read_to_string(dir.path().join(d).join("run.xdmf")).expect("run.xdmf");
    assert_eq!(sidecar("straight"), sidecar("resumed"));
    assert_eq!(
        sidecar("resumed").matches("GridType=\"Uniform\"").count(),
        resumed.0.t.len()
    );
}
