//! S1 with the core issue's deterministic modes initial condition, L = 35, to t = 3: relative
//! L2 error of φ against a converged reference (N = 1024, ARK4 at tol 1e-12) and wall time,
//! for each scheme setting. Single-threaded. Run with
//! `cargo run --release --example s1_speed_accuracy`.

#![allow(clippy::print_stdout)]

use std::sync::Arc;
use std::time::Instant;
use stresslet::model::{Mixture, MixtureParams, Model, Stepper};
use stresslet::scene::Initial;
use stresslet::spectral::{Scheme, SpectralConfig, SpectralStepper};

fn solve(n: usize, scheme: Scheme, dt: f64, tol: Option<f64>) -> (Vec<f64>, f64, usize) {
    let l = 35.0;
    let model: Arc<dyn Model> = Arc::new(Mixture::new(MixtureParams::default()).expect("S1"));
    let init = Initial::s1_deterministic_modes()
        .fields_on_grid(&*model, n, l)
        .expect("modes");
    let cfg = SpectralConfig::new(n, l, scheme, dt, tol);
    let start = Instant::now();
    let mut st = SpectralStepper::new(model, cfg, &init).expect("stepper");
    while st.t() < 3.0 {
        st.step(3.0).expect("step");
    }
    let mut out = vec![];
    st.fields_into(&mut out);
    (
        out[2].clone(),
        start.elapsed().as_secs_f64(),
        st.stats().accepted,
    )
}

fn main() {
    let (reference, _, _) = solve(1024, Scheme::Ark4, 1e-3, Some(1e-12));
    let reference: Vec<f64> = reference.iter().step_by(2).copied().collect();
    let err = |phi: &[f64]| {
        let num: f64 = phi
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        let den: f64 = reference.iter().map(|b| b * b).sum();
        (num / den).sqrt()
    };
    println!("| scheme | setting | N | steps | wall (ms) | rel. L2 error of phi |");
    println!("|---|---|---|---|---|---|");
    for tol in [1e-3, 1e-4, 1e-5, 1e-6, 1e-8] {
        let (phi, w, s) = (0..3)
            .map(|_| solve(512, Scheme::Ark4, 1e-3, Some(tol)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("runs");
        println!(
            "| ark4 | tol = {tol:.0e} | 512 | {s} | {:.2} | {:.2e} |",
            w * 1e3,
            err(&phi)
        );
    }
    for dt in [0.1, 0.05, 0.02] {
        let (phi, w, s) = solve(512, Scheme::Ark4, dt, None);
        println!(
            "| ark4 | dt = {dt} | 512 | {s} | {:.2} | {:.2e} |",
            w * 1e3,
            err(&phi)
        );
    }
    for dt in [1e-2, 1e-3, 1e-4] {
        let (phi, w, s) = solve(512, Scheme::Sbdf2, dt, None);
        println!(
            "| sbdf2 | dt = {dt:.0e} | 512 | {s} | {:.2} | {:.2e} |",
            w * 1e3,
            err(&phi)
        );
    }
}
