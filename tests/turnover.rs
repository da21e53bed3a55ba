//! `time.turnover = "split"`: the exact local turnover flow Strang-split around ARK4 and
//! extrapolated. Measured: its order in time on a smooth state, its convergence on a stiff
//! one (where its step control undercounts the error, which the engine warns about), and the
//! invariants it must keep.

use crate::util::*;
use stresslet::imex::Turnover;
use stresslet::model::{Mixture, MixtureParams, Model, Stepper};
use stresslet::spectral::{Scheme, SpectralStepper};

/// S1's deterministic modes (linear law, rates stay O(1)), fixed steps `dt` to t = 2.
fn s1_fixed(turnover: Turnover, dt: f64) -> Vec<f64> {
    let (n, l) = (64, 35.0);
    let model = mixture(s1());
    let ic = modes_ic(&*model, n, l, &s1_modes());
    let mut cfg = config(n, l, Scheme::Ark4, dt, None);
    cfg.time.turnover = turnover;
    let mut st = SpectralStepper::new(model, cfg, &ic).expect("stepper");
    run_to(&mut st, 2.0)[2].clone()
}

#[test]
fn split_turnover_is_fourth_order_in_time() {
    let reference = s1_fixed(Turnover::Explicit, 0.0025);
    let dts = [0.2, 0.1, 0.05];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| rel_l2(&s1_fixed(Turnover::Split, dt), &reference))
        .collect();
    let orders: Vec<f64> = errs.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("split: dt {dts:?} -> errors {errs:?}, orders {orders:?}");
    for o in orders {
        assert!((3.5..=4.8).contains(&o), "observed order {o}");
    }
}

/// A stiff state: unbinding at k1 = 2e4 with a strain slope k3 = 4e3 (contractility scaled
/// up so that the stress stays O(1)). Split runs take steps with rate × dt near 200.
fn stiff_model() -> std::sync::Arc<dyn Model> {
    std::sync::Arc::new(
        Mixture::new(MixtureParams {
            B: 10.0,
            k1: 2e4,
            k3: 4e3,
            k4: 0.0,
            zeta_avg: 6e4,
            zeta_rel: 0.0,
            ..MixtureParams::default()
        })
        .expect("parameters"),
    )
}

fn stiff_run(turnover: Turnover, tol: f64, t_end: f64) -> (Vec<Vec<f64>>, usize) {
    let (n, l) = (64, 35.0);
    let model = stiff_model();
    let ss = model.steady_state();
    let ic: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n)
                .map(|j| {
                    let x = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
                    ss[f] + [0.2 * x.cos(), 1e-5 * (2.0 * x).cos(), 0.0][f]
                })
                .collect()
        })
        .collect();
    let mut cfg = config(n, l, Scheme::Ark4, 1e-3, Some(tol));
    cfg.time.turnover = turnover;
    let mut st = SpectralStepper::new(model, cfg, &ic).expect("stepper");
    let f = run_to(&mut st, t_end);
    (f, st.stats().accepted)
}

#[test]
fn split_turnover_converges_on_a_stiff_state_as_the_tolerance_falls() {
    let t_end = 2.0;
    let (reference, _) = stiff_run(Turnover::Explicit, 1e-10, t_end);
    let err = |tol: f64| {
        let (u, steps) = stiff_run(Turnover::Split, tol, t_end);
        // the strain: the densities sit near their (tiny) local equilibrium
        (rel_l2(&u[0], &reference[0]), steps)
    };
    let (coarse, fine) = (err(1e-7), err(1e-10));
    // the explicit treatment at the coarse tolerance, for docs/accuracy.md's table
    let (u, steps) = stiff_run(Turnover::Explicit, 1e-7, t_end);
    let explicit = (rel_l2(&u[0], &reference[0]), steps);
    eprintln!(
        "stiff state, split: tol 1e-7 -> {coarse:?}, tol 1e-10 -> {fine:?}; explicit: tol 1e-7 -> {explicit:?} (error, steps)"
    );
    assert!(fine.0 < 1e-5, "split at tol 1e-10: {:e}", fine.0);
    assert!(
        fine.0 * 10.0 < coarse.0,
        "no convergence: {coarse:?} -> {fine:?}"
    );
    // what the engine warns about: at tol 1e-7 the error is far above the tolerance
    assert!(
        coarse.0 > 1e-6,
        "the stiff undercount is gone: {:e}",
        coarse.0
    );
}

#[test]
fn split_turnover_keeps_the_homogeneous_state_and_conserves_the_strain() {
    let (n, l) = (32, 20.0);
    let model = stiff_model();
    let ss = model.steady_state();
    let ic: Vec<Vec<f64>> = ss.iter().map(|&v| vec![v; n]).collect();
    let mut cfg = config(n, l, Scheme::Ark4, 0.5, Some(1e-8));
    cfg.time.turnover = Turnover::Split;
    let mut st = SpectralStepper::new(model, cfg, &ic).expect("stepper");
    let f = run_to(&mut st, 20.0);
    for (field, &v) in f.iter().zip(&ss) {
        for &u in field {
            assert!((u - v).abs() < 1e-13, "{u} against the steady state {v}");
        }
    }
    // ∫ε = 0 always; the splitting must not move the strain's mean
    let model = stiff_model();
    let mut cfg = config(64, 35.0, Scheme::Ark4, 1e-3, Some(1e-6));
    cfg.time.turnover = Turnover::Split;
    let ic = modes_ic(&*model, 64, 35.0, &[(2, 0.3, 0.0), (3, 0.2, 1.0)]);
    let mut st = SpectralStepper::new(model, cfg, &ic).expect("stepper");
    let f = run_to(&mut st, 3.0);
    let mean = f[0].iter().sum::<f64>() / f[0].len() as f64;
    assert!(mean.abs() < 1e-14, "mean strain {mean:e}");
}

#[test]
fn a_split_run_warns_once_when_it_crosses_a_stiff_state_and_not_otherwise() {
    use stresslet::run::{prepare, RunOptions};
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |set: &[&str], sub: &str| {
        let mut all = vec!["time.turnover=\"split\"", "domain.n=64", "time.t_end=0.05"];
        all.extend_from_slice(set);
        let sc = scene("s1", &all);
        prepare(sc, false)
            .expect("prepare")
            .execute(RunOptions::new(dir.path().join(sub)))
            .expect("run")
    };
    let stiff = |w: &serde_json::Value| w["kind"] == "stiff_split_turnover";
    let quiet = run(&[], "s1");
    assert!(!quiet.warnings.iter().any(stiff), "{:?}", quiet.warnings);
    let loud = run(
        &[
            "params.k1=2e4",
            "params.k3=4e3",
            "params.k4=0",
            "params.zeta_avg=6e4",
            "params.zeta_rel=0",
            "initial.amp=1e-6",
        ],
        "stiff",
    );
    let w: Vec<_> = loud.warnings.iter().filter(|w| stiff(w)).collect();
    assert_eq!(w.len(), 1, "{:?}", loud.warnings);
    assert!(w[0]["rate_dt"].as_f64().expect("rate_dt") > 10.0);
    assert!(w[0]["message"]
        .as_str()
        .expect("message")
        .contains("smaller time.tol"));
}
