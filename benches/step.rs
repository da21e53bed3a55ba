//! Criterion benches of the spectral stepper on S1 (deterministic modes initial condition,
//! L = 35): one ARK4 step and one SBDF2 step at fixed dt, and one unit of simulated time with
//! ARK4 at tol 1e-5 (the setting that meets the 1e-4 accuracy target at N = 512), for
//! N = 256 … 16384. Single-threaded.
//!
//! `adaptive_run`: S1 from its modes to t = 4.0 (its singularity is at t0 ≈ 4.03): an adaptive
//! run from n = 128 refining to 1024 against the fixed n = 1024 run it equals there.
//!
//! `model_terms`: the model kernels and one step with optional terms on and off (a zero χ‴,
//! zero strain slopes k3 = k4 = 0, turnover off): terms whose coefficients are zero cost
//! nothing in the right-hand side.
//!
//! `split_step`: one step with the turnover explicit and split off (`time.turnover = "split"`).
//!
//! `moving_step`: one step of the moving-mesh stepper (`space.method = "moving"`) of S1 from
//! its modes at N = 500, 1000, 2000 nodes: a mesh step, a banded Jacobian by grouped finite
//! differences, one factorisation and the Newton iterations of six stages.

#[path = "common/mod.rs"]
mod common;

use criterion::{criterion_main, BatchSize, BenchmarkId, Criterion};
use std::sync::Arc;
use stresslet::imex::Turnover;
use stresslet::model::{Mixture, MixtureParams, Model, Stepper};
use stresslet::scene::Initial;
use stresslet::spectral::{Scheme, SpectralConfig, SpectralStepper};

fn stepper(n: usize, scheme: Scheme, dt: f64, tol: Option<f64>) -> SpectralStepper {
    stepper_with(n, scheme, dt, tol, Turnover::Explicit)
}

fn stepper_with(
    n: usize,
    scheme: Scheme,
    dt: f64,
    tol: Option<f64>,
    turnover: Turnover,
) -> SpectralStepper {
    let l = 35.0;
    let model: Arc<dyn Model> = Arc::new(Mixture::new(MixtureParams::default()).expect("S1"));
    let f = Initial::s1_deterministic_modes()
        .fields_on_grid(&*model, n, l)
        .expect("modes");
    let mut cfg = SpectralConfig::new(n, l, scheme, dt, tol);
    cfg.time.turnover = turnover;
    SpectralStepper::new(model, cfg, &f).expect("stepper")
}

/// S1 from its modes to t = 4.0 through the run driver, adaptive from 128 or fixed at 1024.
fn adaptive_run(c: &mut Criterion) {
    let mut g = c.benchmark_group("adaptive_run");
    g.sample_size(10);
    for (name, set) in [
        (
            "adaptive_128_to_1024",
            vec!["domain.n=128", "domain.adaptive=true", "domain.n_max=1024"],
        ),
        ("fixed_1024", vec!["domain.n=1024"]),
    ] {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        g.bench_function(name, |b| {
            b.iter(|| {
                let sc = stresslet::scene::load("s1_modes", &set).expect("scene");
                let prepared = stresslet::run::prepare(sc, false).expect("prepare");
                let mut d = stresslet::run::Driver::new(prepared, vec![]);
                let mut sink = stresslet::run::MemorySink::default();
                d.advance(4.0, &mut sink, None, &mut |_, _| Ok(()))
                    .expect("advance");
                d.stepper().t()
            })
        });
    }
    g.finish();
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

/// One fixed ARK4 step at n = 1024 with the turnover explicit and split off
/// (`time.turnover = "split"`: three ARK4 steps and four turnover flows): the work ratio a
/// split run pays per step for steps the turnover rates no longer bound.
fn split_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("turnover_step_n1024");
    for (name, turnover) in [("explicit", Turnover::Explicit), ("split", Turnover::Split)] {
        g.bench_function(name, |b| {
            b.iter_batched(
                || stepper_with(1024, Scheme::Ark4, 1e-4, None, turnover),
                |mut st| st.step(f64::INFINITY).expect("step").t,
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// One step of the moving mesh at tolerance 1e-8 from S1's modes at t = 0 (the nodes already
/// equidistributed: the stepper is built in the untimed setup).
fn moving_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("moving_step");
    g.sample_size(10);
    let model: Arc<dyn Model> = Arc::new(Mixture::new(MixtureParams::default()).expect("S1"));
    for n in [500usize, 1000, 2000] {
        let l = 35.0;
        let f = Initial::s1_deterministic_modes()
            .fields_on_grid(&*model, n, l)
            .expect("modes");
        let sc = stresslet::scene::load("s1_modes", &[format!("domain.n={n}")]).expect("scene");
        let cfg = stresslet::moving::MovingConfig {
            n,
            l,
            tol: 1e-8,
            dt: 1e-2,
            dt_min: 1e-12,
            dt_max: 0.05,
            mesh: stresslet::moving::MeshSettings::default(),
        };
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter_batched(
                || {
                    stresslet::moving::from_uniform(model.clone(), cfg, &f, sc.grid())
                        .expect("moving stepper")
                },
                |mut st| st.step(f64::INFINITY).expect("step").t,
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// One adaptive ARK4 step of the 2D stepper (chains_2d's S1 values, μ = η_s = 1) at 128², 256²
/// and 512², on one and on two threads (rayon over FFT rows and columns).
fn step_2d(c: &mut Criterion) {
    let mut g = c.benchmark_group("step_2d");
    g.sample_size(10);
    let model = Arc::new(Mixture::new(MixtureParams::default()).expect("S1"));
    for n in [128usize, 256, 512] {
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            g.bench_with_input(
                BenchmarkId::new(format!("{threads}_threads"), n * n),
                &n,
                |b, _| {
                    b.iter_batched(
                        || common::s1_sheet(model.clone(), n, 0.01, Some(1e-5)),
                        |mut st| pool.install(|| st.step(f64::INFINITY).expect("step")),
                        BatchSize::LargeInput,
                    )
                },
            );
        }
    }
    g.finish();
}

#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(
        benches,
        super::adaptive_run,
        super::one_step,
        super::moving_step,
        super::unit_time,
        super::model_terms,
        super::split_step,
        super::step_2d
    );
}
use group::benches;
criterion_main!(benches);
