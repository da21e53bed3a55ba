//! Criterion benches of the spectral stepper on S1 (deterministic modes initial condition,
//! L = 35): one ARK4 step and one SBDF2 step at fixed dt, and one unit of simulated time with
//! ARK4 at tol 1e-5 (the setting that meets the 1e-4 accuracy target at N = 512), for
//! N = 256 … 16384. Single-threaded.
//!
//! `model_terms`: the model kernels and one step with optional terms on and off (a zero χ‴,
//! zero strain slopes k3 = k4 = 0, turnover off): terms whose coefficients are zero cost
//! nothing in the right-hand side.

use criterion::{criterion_main, BatchSize, BenchmarkId, Criterion};
use std::sync::Arc;
use stresslet::model::{Mixture, MixtureParams, Model, Stepper};
use stresslet::scene::Initial;
use stresslet::spectral::{Scheme, SpectralConfig, SpectralStepper};

fn stepper(n: usize, scheme: Scheme, dt: f64, tol: Option<f64>) -> SpectralStepper {
    let l = 35.0;
    let model: Arc<dyn Model> = Arc::new(Mixture::new(MixtureParams::default()).expect("S1"));
    let f = Initial::s1_deterministic_modes()
        .fields_on_grid(&*model, n, l)
        .expect("modes");
    let cfg = SpectralConfig::new(n, l, scheme, dt, tol);
    SpectralStepper::new(model, cfg, &f).expect("stepper")
}

const SIZES: [usize; 7] = [256, 512, 1024, 2048, 4096, 8192, 16384];

fn one_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("one_step");
    for n in SIZES {
        for (name, scheme) in [("ark4", Scheme::Ark4), ("sbdf2", Scheme::Sbdf2)] {
            // a fresh stepper per iteration (setup untimed), so the run never reaches the singularity
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, &n| {
                b.iter_batched(
                    || stepper(n, scheme, 1e-4, None),
                    |mut st| st.step(f64::INFINITY).expect("step").t,
                    BatchSize::PerIteration,
                )
            });
        }
    }
    g.finish();
}

fn unit_time(c: &mut Criterion) {
    let mut g = c.benchmark_group("unit_time_ark4_tol1e-5");
    g.sample_size(10);
    for n in SIZES {
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, &n| {
            b.iter(|| {
                let mut st = stepper(n, Scheme::Ark4, 1e-3, Some(1e-5));
                while st.t() < 1.0 {
                    st.step(1.0).expect("step");
                }
            })
        });
    }
    g.finish();
}

fn variants() -> Vec<(&'static str, MixtureParams)> {
    let s1 = MixtureParams::default();
    vec![
        ("s1_all_terms", s1.clone()),
        (
            "chi3_zero",
            MixtureParams {
                chi3: 0.0,
                ..s1.clone()
            },
        ),
        (
            "k3_k4_zero",
            MixtureParams {
                k3: 0.0,
                k4: 0.0,
                ..s1.clone()
            },
        ),
        (
            "turnover_off",
            MixtureParams {
                turnover: false,
                ..s1.clone()
            },
        ),
        (
            "all_optional_off",
            MixtureParams {
                chi3: 0.0,
                k3: 0.0,
                k4: 0.0,
                turnover: false,
                ..s1
            },
        ),
    ]
}

fn model_terms(c: &mut Criterion) {
    let n = 4096;
    let l = 35.0;
    let mut g = c.benchmark_group("model_terms");
    for (name, p) in variants() {
        let model: Arc<dyn Model> = Arc::new(Mixture::new(p).expect("valid"));
        let f = Initial::s1_deterministic_modes()
            .fields_on_grid(&*model, n, l)
            .expect("modes");
        let x: Vec<f64> = (0..n).map(|j| j as f64 * l / n as f64).collect();
        let (mut sig, mut a, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        g.bench_function(BenchmarkId::new("kernels_n4096", name), |bench| {
            bench.iter(|| {
                let fr: Vec<&[f64]> = f.iter().map(Vec::as_slice).collect();
                model.stress(&fr, &mut sig);
                if model.has_sources() {
                    model.sources(&x, &fr, &mut [&mut a, &mut b]);
                }
                sig[0] + a[0]
            })
        });
        let model2 = Arc::clone(&model);
        g.bench_function(BenchmarkId::new("ark4_step_n1024", name), |bench| {
            bench.iter_batched(
                || {
                    let f = Initial::s1_deterministic_modes()
                        .fields_on_grid(&*model2, 1024, l)
                        .expect("modes");
                    SpectralStepper::new(
                        Arc::clone(&model2),
                        SpectralConfig::new(1024, l, Scheme::Ark4, 1e-4, None),
                        &f,
                    )
                    .expect("stepper")
                },
                |mut st| st.step(f64::INFINITY).expect("step").t,
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(
        benches,
        super::one_step,
        super::unit_time,
        super::model_terms
    );
}
use group::benches;
criterion_main!(benches);
