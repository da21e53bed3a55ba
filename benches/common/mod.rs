//! What the benches share: S1 on a periodic sheet (chains_2d's values, μ = η_s = 1, L = 35)
//! from a smooth two-mode strain perturbation, with the ARK4 settings a bench asks for.

use std::sync::Arc;
use stresslet::imex::{Parallelism, Scheme, TimeConfig, Turnover};
use stresslet::model::{Mixture, Model};
use stresslet::spectral2d::{Spectral2dConfig, Spectral2dStepper};

/// The 2D stepper of `model` on an n × n grid: ARK4 with step `dt`, adaptive under `tol` (or
/// fixed without), on rayon's threads.
pub fn s1_sheet(model: Arc<Mixture>, n: usize, dt: f64, tol: Option<f64>) -> Spectral2dStepper {
    let l = 35.0;
    let ss = model.steady_state();
    let ic: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n * n)
                .map(|i| {
                    let (x, y) = ((i % n) as f64 * l / n as f64, (i / n) as f64 * l / n as f64);
                    ss[f]
                        + if f == 2 {
                            0.05 * (0.5 * x).cos() * (0.7 * y).sin()
                        } else {
                            0.0
                        }
                })
                .collect()
        })
        .collect();
    let cfg = Spectral2dConfig {
        nx: n,
        ny: n,
        lx: l,
        ly: l,
        mu: 1.0,
        eta_s: 1.0,
        dealias: true,
        time: TimeConfig {
            scheme: Scheme::Ark4,
            dt,
            tol,
            dt_min: 1e-12,
            dt_max: 0.1,
            parallel: Parallelism::Threads,
            turnover: Turnover::Explicit,
        },
        mask: None,
        kappa: None,
        refine: None,
        coefficients: None,
        free: None,
    };
    Spectral2dStepper::new(model, cfg, &ic).expect("stepper")
}
