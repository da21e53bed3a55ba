//! The blow-up detector on real runs: S1 (deterministic modes and noise) is stopped cleanly at
//! its singularity with t0, x0 and the exponents reported; damped and stable scenes run to long
//! times without a false alarm.

use stresslet::io::{read_run, Summary};
use stresslet::model::Status;
use stresslet::run::{analyse_blowup, prepare, BlowupOptions, RunOptions};
use stresslet::scene::load;

fn run(scene: &str, set: &[&str], dir: &std::path::Path) -> Summary {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let sc = load(scene, &set).expect("scene");
    prepare(sc, false)
        .expect("prepare")
        .execute(RunOptions::new(dir))
        .expect("run")
}

fn blowup_field(s: &Summary, key: &str) -> f64 {
    s.reports["blowup"][key]
        .as_f64()
        .unwrap_or_else(|| panic!("blowup.{key} missing: {:?}", s.reports))
}

/// Checks the common contract of a run stopped by the detector and returns (t0, x0, p).
fn assert_clean_blowup(s: &Summary, dir: &std::path::Path) -> (f64, f64, f64) {
    assert_eq!(s.status, Status::Blowup, "{:?}", s.reason);
    let (t0, t0_err) = (blowup_field(s, "t0"), blowup_field(s, "t0_err"));
    assert!(
        t0 > s.t_final && t0_err > 0.0 && t0_err < 0.05,
        "t0 = {t0} ± {t0_err}"
    );
    for k in ["x0", "p", "p_err", "r", "r_err", "detected_at"] {
        assert!(blowup_field(s, k).is_finite(), "blowup.{k}");
    }
    let data = read_run(&dir.join("run.h5")).expect("readable run file");
    assert_eq!(data.status, "blowup");
    // stopped before anything turned non-finite: every snapshot is finite
    for (name, snaps) in &data.fields {
        assert!(
            snaps.iter().flatten().all(|v| v.is_finite()),
            "{name} has non-finite values"
        );
    }
    // the approach is recorded: >= 20 snapshots in the last decade of t0 − t
    let tau_stop = t0 - s.t_final;
    let n_last_decade = data
        .t
        .iter()
        .filter(|&&t| t0 - t <= 10.0 * tau_stop && t0 - t >= tau_stop * (1.0 - 1e-9))
        .count();
    assert!(
        n_last_decade >= 20,
        "{n_last_decade} snapshots in the last decade"
    );
    (t0, blowup_field(s, "x0"), blowup_field(s, "p"))
}

#[test]
fn s1_modes_blowup_is_detected_and_its_exponent_converges_with_n() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut fixed_range = vec![];
    for n in [512usize, 1024] {
        let out = dir.path().join(format!("n{n}"));
        let s = run("s1_modes", &[&format!("domain.n={n}")], &out);
        let (t0, x0, p) = assert_clean_blowup(&s, &out);
        // docs/model.md: phi_max passes 2.4 near t = 3.9 and diverges just after 4.0
        let data = read_run(&out.join("run.h5")).expect("run");
        let (t, phi) = (
            data.diagnostic("t").expect("t"),
            data.diagnostic("phi_max").expect("phi_max"),
        );
        let i = t.iter().position(|&v| v >= 3.9).expect("reaches 3.9");
        assert!((2.2..2.6).contains(&phi[i]), "phi_max(3.9) = {}", phi[i]);
        assert!((4.0..4.06).contains(&t0), "t0 = {t0}");
        assert!((x0 - 0.38).abs() < 0.1, "x0 = {x0}");
        assert!(p > 0.5 && p < 2.0, "p = {p}");
        // the same fit over a fixed range of the peak (1 <= phi_max <= 8) at each resolution
        let a = analyse_blowup(
            &out.join("run.h5"),
            &BlowupOptions {
                range: Some((1.0, 8.0)),
                ..BlowupOptions::default()
            },
        )
        .expect("analysis");
        assert!(out.join("blowup.png").exists() && out.join("blowup.h5").exists());
        fixed_range.push(a.estimate);
    }
    let (a, b) = (fixed_range[0], fixed_range[1]);
    // converged in N: t0 to 1e-3 and p, r within their errors; p is 1, not 1/3
    assert!((a.t0 - b.t0).abs() < 2e-3, "{} vs {}", a.t0, b.t0);
    assert!(
        (a.p - b.p).abs() < a.p_err.max(b.p_err),
        "{} vs {}",
        a.p,
        b.p
    );
    assert!(
        (a.r - b.r).abs() < a.r_err.max(b.r_err),
        "{} vs {}",
        a.r,
        b.r
    );
    assert!((b.p - 1.0).abs() < 0.1, "p = {} ± {}", b.p, b.p_err);
    assert!(
        (b.p - 1.0 / 3.0).abs() > 5.0 * b.p_err,
        "p = 1/3 is excluded"
    );
}

#[test]
fn s1_from_noise_is_stopped_at_its_singularity() {
    let dir = tempfile::tempdir().expect("tempdir");
    let s = run("s1", &["time.t_end=8"], dir.path());
    let (t0, x0, p) = assert_clean_blowup(&s, dir.path());
    assert!((6.0..6.3).contains(&t0), "t0 = {t0}");
    assert!((0.0..35.0).contains(&x0));
    assert!((p - 1.0).abs() < 0.2, "p = {p}");
}

#[test]
fn damped_and_stable_scenes_raise_no_false_alarm() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fig_s5 = |b: f64, za: f64, zr: f64, k4: f64| {
        vec![
            format!("params.B={b}"),
            format!("params.zeta_avg={za}"),
            format!("params.zeta_rel={zr}"),
            format!("params.k4={k4}"),
            "params.chi1=1.0".to_string(),
            "params.chi2=0.0".to_string(),
            "params.chi3=0.0".to_string(),
        ]
    };
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("s3", vec![]),
        ("s4", vec![]),
        ("s3", fig_s5(8.0, 1.0, -2.0, 3.0)), // SI Fig. S5 damped set
        ("s3", fig_s5(17.0, 1.0, 1.0, 1.0)), // SI Fig. S5 monotonic stable set
    ];
    for (k, (scene, mut set)) in cases.into_iter().enumerate() {
        set.push("time.t_end=300".into());
        set.push("output.every=5".into());
        set.push("domain.n=128".into());
        let set: Vec<&str> = set.iter().map(String::as_str).collect();
        let out = dir.path().join(format!("c{k}"));
        let s = run(scene, &set, &out);
        assert_eq!(
            s.status,
            Status::Completed,
            "{scene} {set:?}: {:?}",
            s.reason
        );
        assert!(
            !s.reports.contains_key("blowup"),
            "{scene}: {:?}",
            s.reports
        );
        assert!((s.t_final - 300.0).abs() < 1e-9);
    }
}

#[test]
fn the_finite_volume_stepper_is_stopped_at_the_same_singularity() {
    // no spectral tail here: the width policy stops it
    let dir = tempfile::tempdir().expect("tempdir");
    let s = run("s1_modes", &["space.method=\"fv\""], dir.path());
    let (t0, x0, p) = assert_clean_blowup(&s, dir.path());
    assert!((4.0..4.06).contains(&t0), "t0 = {t0}");
    assert!((x0 - 0.38).abs() < 0.1, "x0 = {x0}");
    assert!((p - 1.0).abs() < 0.3, "p = {p}");
    assert!(s
        .reason
        .as_deref()
        .unwrap_or("")
        .contains("grid cells wide"));
}
