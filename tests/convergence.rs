//! Measured temporal orders of both schemes and spectral convergence in N (core issue).

use crate::util::*;
use stresslet::spectral::{Scheme, SpectralStepper};

fn solve(n: usize, scheme: Scheme, dt: f64, t_end: f64) -> Vec<f64> {
    let l = 35.0;
    let model = mixture(s1());
    let ic = modes_ic(&*model, n, l, &s1_modes());
    let mut st = SpectralStepper::new(model, config(n, l, scheme, dt, None), &ic).expect("stepper");
    let f = run_to(&mut st, t_end);
    f[2].clone()
}

fn orders(scheme: Scheme, dts: &[f64], dt_ref: f64) -> Vec<f64> {
    let (n, t_end) = (64, 2.0);
    let reference = solve(n, Scheme::Ark4, dt_ref, t_end);
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| rel_l2(&solve(n, scheme, dt, t_end), &reference))
        .collect();
    eprintln!("{scheme:?}: dt {dts:?} -> errors {errs:?}");
    errs.windows(2)
        .zip(dts.windows(2))
        .map(|(e, d)| (e[0] / e[1]).ln() / (d[0] / d[1]).ln())
        .collect()
}

#[test]
fn ark4_is_fourth_order_in_time() {
    let p = orders(Scheme::Ark4, &[0.1, 0.05, 0.025], 0.0025);
    eprintln!("ARK4 observed orders {p:?}");
    for o in p {
        assert!((3.5..=4.7).contains(&o), "observed order {o}");
    }
}

#[test]
fn sbdf2_is_second_order_in_time() {
    let p = orders(Scheme::Sbdf2, &[0.02, 0.01, 0.005], 0.002);
    eprintln!("SBDF2 observed orders {p:?}");
    for o in p {
        assert!((1.85..=2.2).contains(&o), "observed order {o}");
    }
}

#[test]
fn spectral_convergence_in_n() {
    // the same time integration on grids N = 16..128 against N = 256
    let (dt, t_end) = (0.01, 2.0);
    let fine = solve(256, Scheme::Ark4, dt, t_end);
    let mut errs = vec![];
    for n in [16, 32, 64, 128] {
        let coarse = solve(n, Scheme::Ark4, dt, t_end);
        errs.push(rel_l2(&coarse, &subsample(&fine, n)));
    }
    eprintln!("spectral errors N = 16, 32, 64, 128: {errs:?}");
    // exponential convergence: each refinement gains at least a factor 10 until round-off
    for w in errs.windows(2) {
        assert!(w[1] < w[0] / 10.0 || w[1] < 1e-12, "errors {errs:?}");
    }
    assert!(errs[3] < 1e-11, "errors {errs:?}");
}
