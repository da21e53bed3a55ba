//! How close the steppers run to the hardware: the FFT bound, and what the observers cost.
//!
//! **FFT bound** (`fft_bound_1d`, `fft_bound_2d`, `fft_bound_3d`). A pseudo-spectral right-hand
//! side is a fixed
//! number of real transforms of the product grid plus pointwise work; its bound is that number
//! times the time of one transform. Each size measures
//! - `fft_pair`: one forward and one inverse real transform of the product grid (1D: the
//!   padded grid of 2n points, planned as the stepper plans it; 2D: the nx × ny grid through
//!   the stepper's own [`Fft2`], rows and column blocks; 3D: the nx × ny × nz grid through the
//!   3D stepper's own [`Fft3`]);
//! - `rhs`: one right-hand side F(y) at the S1 state, from the stepper itself;
//! - `step`: one fixed-size ARK4 step (six stages, five new right-hand sides) of a warm
//!   stepper (buffers touched, operator factored), reset to its start before it nears the
//!   singularity, the reset untimed.
//!
//! The number of transforms is counted by the discretisation (not assumed), and the table
//! printed at the end divides: RHS / (transforms × pair / 2), step likewise, and for 1D the
//! step cost per n log₂ n. 1D is single-threaded (a 1D stepper has no inner parallelism);
//! 2D (128², 256², 512²) and 3D (chains_3d's values from a smooth strain perturbation at 64³
//! and 128³) run on one and on two threads of a dedicated pool.
//!
//! **Observers** (`observers`). The run driver with the blow-up detector on and off
//! (`blowup.enabled`), per accepted step: S1 from its modes at n = 128 to t = 3.9 (a peak that
//! grows towards the singularity), the swap scene at n = 128 to t = 150 (a peak that
//! oscillates) and chains_2d at 128² to t = 1. The local well-posedness monitor (η = 0) is timed
//! alone, on an S1 state at n = 128 and 128², against one step of the same grid.
//!
//! **The tables** printed at the end do not come from criterion's separate runs: on a shared
//! two-core VM the speed of memory drifts between one bench and the next by tens of percent.
//! Each table times the actions it compares *in alternation* (a round times every action once,
//! over a batch of about 20 ms of work; 9 to 21 rounds) and reports medians, and the median of
//! the per-round ratios, so that a drift moves numerator and denominator together.

#[path = "common/mod.rs"]
mod common;

use criterion::{BenchmarkId, Criterion};
use num_complex::Complex64 as C;
use realfft::RealFftPlanner;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use stresslet::model::{Mixture, MixtureParams, Model, Observer, StepView, Stepper};
use stresslet::scene::Initial;
use stresslet::spectral::{Scheme, SpectralConfig, SpectralStepper};
use stresslet::spectral2d::{Fft2, Spectral2dStepper};
use stresslet::spectral3d::{Fft3, Spectral3dConfig, Spectral3dStepper};

const ZERO: C = C::new(0.0, 0.0);

/// Rows of the tables, printed at the end (a group that a filter skips adds none).
static ROWS: Mutex<Vec<(&'static str, String)>> = Mutex::new(Vec::new());

fn row(table: &'static str, line: String) {
    ROWS.lock()
        .unwrap_or_else(|e| e.into_inner())
        .push((table, line));
}

/// Times `count` actions in alternation (`act(i)` runs action `i` once): `rounds` rounds,
/// each running every action over a batch of about `batch_ms` of work. Returns
/// `times[round][action]` in nanoseconds per call.
fn interleaved(
    rounds: usize,
    batch_ms: f64,
    count: usize,
    act: &mut dyn FnMut(usize),
) -> Vec<Vec<f64>> {
    let batches: Vec<u32> = (0..count)
        .map(|i| {
            act(i); // warm
            let t = Instant::now();
            act(i);
            let one = t.elapsed().as_secs_f64() * 1e3;
            ((batch_ms / one.max(1e-6)).ceil() as u32).clamp(1, 100_000)
        })
        .collect();
    (0..rounds)
        .map(|_| {
            (0..count)
                .map(|i| {
                    let t = Instant::now();
                    for _ in 0..batches[i] {
                        act(i);
                    }
                    t.elapsed().as_secs_f64() * 1e9 / f64::from(batches[i])
                })
                .collect()
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Median over rounds of `f(times of one round)`.
fn median_of(times: &[Vec<f64>], f: impl Fn(&[f64]) -> f64) -> f64 {
    median(times.iter().map(|r| f(r)).collect())
}

const SIZES_1D: [usize; 9] = [256, 512, 1024, 2048, 4096, 8192, 16384, 32768, 65536];
const SIZES_2D: [usize; 3] = [128, 256, 512];
/// 1D fixed step (stable for every size above with ARK4's implicit linear part).
const DT_1D: f64 = 1e-4;
/// A warm stepper goes back to its start once past this time (S1's singularity is at 4.03).
const RESET_1D: f64 = 0.05;
const DT_2D: f64 = 1e-3;
const RESET_2D: f64 = 0.05;

fn s1() -> Arc<Mixture> {
    Arc::new(Mixture::new(MixtureParams::default()).expect("S1"))
}

fn stepper_1d(n: usize) -> SpectralStepper {
    stepper_1d_with(s1(), n)
}

fn stepper_1d_with(model: Arc<Mixture>, n: usize) -> SpectralStepper {
    let l = 35.0;
    let model: Arc<dyn Model> = model;
    let f = Initial::s1_deterministic_modes()
        .fields_on_grid(&*model, n, l)
        .expect("modes");
    SpectralStepper::new(
        model,
        SpectralConfig::new(n, l, Scheme::Ark4, DT_1D, None),
        &f,
    )
    .expect("stepper")
}

/// chains_2d's S1 values (μ = η_s = 1) from a smooth two-mode strain perturbation.
fn stepper_2d(n: usize, dt: f64) -> Spectral2dStepper {
    stepper_2d_with(s1(), n, dt)
}

fn stepper_2d_with(model: Arc<Mixture>, n: usize, dt: f64) -> Spectral2dStepper {
    common::s1_sheet(model, n, dt, None)
}

/// Times `iters` steps of a warm stepper, returning it to its start (untimed) past `reset`.
fn warm_steps<S: Stepper + ?Sized>(
    st: &mut S,
    start: &stresslet::model::StepperState,
    reset: f64,
    iters: u64,
) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        if st.t() > reset {
            st.load_state(start).expect("reset");
        }
        let t = Instant::now();
        st.step(f64::INFINITY).expect("step");
        total += t.elapsed();
    }
    total
}

/// Transforms per step, counted over `steps` steps.
fn per_step<S: Stepper>(st: &mut S, transforms: impl Fn(&S) -> usize, steps: usize) -> f64 {
    let before = transforms(st);
    for _ in 0..steps {
        st.step(f64::INFINITY).expect("step");
    }
    (transforms(st) - before) as f64 / steps as f64
}

/// One forward and one inverse real transform of `buf` (through `spec`), normalised by 1/m
/// as the stepper's transforms are, so that repeating it leaves `buf` as it was.
struct Pair1d {
    r2c: Arc<dyn realfft::RealToComplex<f64>>,
    c2r: Arc<dyn realfft::ComplexToReal<f64>>,
    buf: Vec<f64>,
    spec: Vec<C>,
    scratch: Vec<C>,
}

impl Pair1d {
    fn new(m: usize) -> Self {
        let mut planner = RealFftPlanner::<f64>::new();
        let (r2c, c2r) = (planner.plan_fft_forward(m), planner.plan_fft_inverse(m));
        let scratch = vec![ZERO; r2c.get_scratch_len().max(c2r.get_scratch_len())];
        Pair1d {
            r2c,
            c2r,
            buf: (0..m).map(|j| (0.37 * j as f64).sin()).collect(),
            spec: vec![ZERO; m / 2 + 1],
            scratch,
        }
    }

    fn run(&mut self) {
        let s = 1.0 / self.buf.len() as f64;
        self.r2c
            .process_with_scratch(&mut self.buf, &mut self.spec, &mut self.scratch)
            .expect("sizes");
        for z in self.spec.iter_mut() {
            *z *= s;
        }
        self.c2r
            .process_with_scratch(&mut self.spec, &mut self.buf, &mut self.scratch)
            .expect("sizes");
    }
}

fn fft_bound_1d(c: &mut Criterion) {
    let mut g = c.benchmark_group("fft_bound_1d");
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(1));
    for n in SIZES_1D {
        let mut st = stepper_1d(n);
        let m = 2 * n; // dealias 2, as the stepper pads
        let mut pair = Pair1d::new(m);
        g.bench_with_input(BenchmarkId::new("fft_pair", n), &n, |b, _| {
            b.iter(|| pair.run())
        });
        let mut out = vec![];
        let per_rhs = st.evaluate_rhs(&mut out);
        g.bench_with_input(BenchmarkId::new("rhs", n), &n, |b, _| {
            b.iter(|| st.evaluate_rhs(&mut out))
        });
        let start = st.save_state();
        let steps = per_step(&mut st, SpectralStepper::transforms, 4);
        g.bench_with_input(BenchmarkId::new("step", n), &n, |b, _| {
            b.iter_custom(|iters| warm_steps(&mut st, &start, RESET_1D, iters))
        });
        let times = interleaved(if n <= 8192 { 21 } else { 9 }, 20.0, 3, &mut |i| match i {
            0 => pair.run(),
            1 => {
                st.evaluate_rhs(&mut out);
            }
            _ => {
                warm_steps(&mut st, &start, RESET_1D, 1);
            }
        });
        let (pair_t, rhs_t, step_t) = (
            median_of(&times, |r| r[0]),
            median_of(&times, |r| r[1]),
            median_of(&times, |r| r[2]),
        );
        let rhs_ratio = median_of(&times, |r| r[1] / (per_rhs as f64 * r[0] / 2.0));
        let step_ratio = median_of(&times, |r| r[2] / (steps * r[0] / 2.0));
        let nf = n as f64;
        row(
            "bound",
            format!(
                "| 1D n = {n} (padded {m}) | {:.2} | {per_rhs} | {:.1} | {rhs_ratio:.2} | {steps:.0} | {:.1} | {step_ratio:.2} | {:.1} |",
                pair_t / 1e3,
                rhs_t / 1e3,
                step_t / 1e3,
                step_t / (nf * nf.log2())
            ),
        );
    }
    g.finish();
}

/// One 2D configuration on its own pool: its transforms, a stepper, the RHS output.
struct Setup2d {
    pool: rayon::ThreadPool,
    fft: Fft2,
    grid: Vec<f64>,
    spec: Vec<C>,
    st: Spectral2dStepper,
    start: stresslet::model::StepperState,
    out: Vec<C>,
    per_rhs: usize,
    per_step: f64,
}

impl Setup2d {
    fn new(n: usize, threads: usize) -> Self {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let mut st = stepper_2d(n, DT_2D);
        let mut out = vec![];
        let per_rhs = pool.install(|| st.evaluate_rhs(&mut out));
        let start = st.save_state();
        let per_step = pool.install(|| per_step(&mut st, Spectral2dStepper::transforms, 2));
        st.load_state(&start).expect("reset");
        let fft = Fft2::new(n, n, true);
        Setup2d {
            pool,
            grid: (0..n * n).map(|j| (0.37 * j as f64).sin()).collect(),
            spec: vec![ZERO; fft.len()],
            fft,
            st,
            start,
            out,
            per_rhs,
            per_step,
        }
    }

    fn pair(&mut self) {
        let (fft, grid, spec) = (&self.fft, &mut self.grid, &mut self.spec);
        self.pool.install(|| {
            fft.forward(grid, spec);
            fft.inverse(spec, grid);
        });
    }

    fn rhs(&mut self) {
        let (st, out) = (&mut self.st, &mut self.out);
        self.pool.install(|| st.evaluate_rhs(out));
    }

    fn step(&mut self, iters: u64) -> Duration {
        let (st, start) = (&mut self.st, &self.start);
        self.pool.install(|| warm_steps(st, start, RESET_2D, iters))
    }
}

fn fft_bound_2d(c: &mut Criterion) {
    let mut g = c.benchmark_group("fft_bound_2d");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(2));
    for n in SIZES_2D {
        let mut setups = [Setup2d::new(n, 1), Setup2d::new(n, 2)];
        for (k, s) in setups.iter_mut().enumerate() {
            let id = format!("{n}x{n}_{}t", k + 1);
            g.bench_function(BenchmarkId::new("fft_pair", &id), |b| b.iter(|| s.pair()));
            g.bench_function(BenchmarkId::new("rhs", &id), |b| b.iter(|| s.rhs()));
            g.bench_function(BenchmarkId::new("step", &id), |b| {
                b.iter_custom(|iters| s.step(iters))
            });
        }
        let (per_rhs, per_step) = (setups[0].per_rhs, setups[0].per_step);
        let times = interleaved(
            if n <= 256 { 15 } else { 9 },
            if n <= 256 { 20.0 } else { 60.0 },
            6,
            &mut |i| {
                let s = &mut setups[i / 3];
                match i % 3 {
                    0 => s.pair(),
                    1 => s.rhs(),
                    _ => {
                        s.step(1);
                    }
                }
            },
        );
        thread_rows(
            &format!("{n}²"),
            "2D",
            (n * n) as f64,
            &times,
            per_rhs,
            per_step,
        );
    }
    g.finish();
}

const SIZES_3D: [usize; 2] = [64, 128];

/// chains_3d's values (μ = η_s = 1) in a 35³ box from a smooth strain perturbation, fixed
/// steps of `DT_2D`.
fn stepper_3d(n: usize) -> Spectral3dStepper {
    let model = s1();
    let ss = model.steady_state();
    let l = 35.0;
    let k = 2.0 * std::f64::consts::PI / l;
    let h = l / n as f64;
    let fields: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n * n * n)
                .map(|q| {
                    let (x, y, z) = (
                        (q % n) as f64 * h,
                        ((q / n) % n) as f64 * h,
                        (q / (n * n)) as f64 * h,
                    );
                    ss[f]
                        + if f == 0 {
                            0.01 * ((k * (x + 2.0 * y)).cos() + (k * (2.0 * z - x)).sin())
                        } else {
                            0.0
                        }
                })
                .collect()
        })
        .collect();
    let cfg = Spectral3dConfig {
        n: [n; 3],
        l: [l; 3],
        mu: 1.0,
        eta_s: 1.0,
        dealias: true,
        time: stresslet::imex::TimeConfig {
            parallel: stresslet::imex::Parallelism::Threads,
            ..stresslet::imex::TimeConfig::new(Scheme::Ark4, DT_2D, None)
        },
    };
    stresslet::spectral3d::new_stepper(model, &cfg, &fields).expect("3D stepper")
}

/// One 3D configuration on its own pool (as [`Setup2d`]).
struct Setup3d {
    pool: rayon::ThreadPool,
    fft: Fft3,
    grid: Vec<f64>,
    spec: Vec<C>,
    tmp: Vec<C>,
    st: Spectral3dStepper,
    start: stresslet::model::StepperState,
    out: Vec<C>,
    per_rhs: usize,
    per_step: f64,
}

impl Setup3d {
    fn new(n: usize, threads: usize) -> Self {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let mut st = pool.install(|| stepper_3d(n));
        let mut out = vec![];
        let per_rhs = pool.install(|| st.evaluate_rhs(&mut out));
        let start = st.save_state();
        let per_step = pool.install(|| per_step(&mut st, Spectral3dStepper::transforms, 1));
        st.load_state(&start).expect("reset");
        let fft = Fft3::new(n, n, n, true);
        Setup3d {
            pool,
            grid: (0..n * n * n).map(|j| (0.37 * j as f64).sin()).collect(),
            spec: vec![ZERO; fft.len()],
            tmp: vec![],
            fft,
            st,
            start,
            out,
            per_rhs,
            per_step,
        }
    }

    fn pair(&mut self) {
        let (fft, grid, spec, tmp) = (&self.fft, &mut self.grid, &mut self.spec, &mut self.tmp);
        self.pool.install(|| {
            fft.forward(grid, spec);
            fft.inverse_from(spec, tmp, grid);
        });
    }

    fn rhs(&mut self) {
        let (st, out) = (&mut self.st, &mut self.out);
        self.pool.install(|| st.evaluate_rhs(out));
    }

    fn step(&mut self) {
        let (st, start) = (&mut self.st, &self.start);
        self.pool.install(|| warm_steps(st, start, RESET_2D, 1));
    }
}

/// The 3D FFT bound on one and two threads: only the alternated table (a 128³ step takes
/// seconds, too long for criterion's repeated samples on this machine).
fn fft_bound_3d() {
    for n in SIZES_3D {
        let mut setups = [Setup3d::new(n, 1), Setup3d::new(n, 2)];
        let (per_rhs, per_step) = (setups[0].per_rhs, setups[0].per_step);
        let times = interleaved(if n <= 64 { 7 } else { 3 }, 1.0, 6, &mut |i| {
            let s = &mut setups[i / 3];
            match i % 3 {
                0 => s.pair(),
                1 => s.rhs(),
                _ => s.step(),
            }
        });
        thread_rows(
            &format!("{n}³"),
            "3D",
            (n * n * n) as f64,
            &times,
            per_rhs,
            per_step,
        );
    }
}

/// The "bound" rows (one and two threads) and the "threads" row of one grid, from alternated
/// timings whose rounds hold (pair, RHS, step) on one thread, then on two; `points` is the
/// grid's size (for the step per n log₂ n).
fn thread_rows(
    grid: &str,
    dim: &str,
    points: f64,
    times: &[Vec<f64>],
    per_rhs: usize,
    per_step: f64,
) {
    for (k, off) in [(1, 0usize), (2, 3)] {
        let (pair_t, rhs_t, step_t) = (
            median_of(times, |r| r[off]),
            median_of(times, |r| r[off + 1]),
            median_of(times, |r| r[off + 2]),
        );
        let rhs_ratio = median_of(times, |r| r[off + 1] / (per_rhs as f64 * r[off] / 2.0));
        let step_ratio = median_of(times, |r| r[off + 2] / (per_step * r[off] / 2.0));
        row(
            "bound",
            format!(
                "| {dim} {grid} on {k} thread{} | {:.1} | {per_rhs} | {:.1} | {rhs_ratio:.2} | {per_step:.0} | {:.1} | {step_ratio:.2} | {:.1} |",
                if k > 1 { "s" } else { "" },
                pair_t / 1e3,
                rhs_t / 1e3,
                step_t / 1e3,
                step_t / (points * points.log2())
            ),
        );
    }
    let speed = |i: usize| median_of(times, |r| r[i] / r[i + 3]);
    let med = |i: usize| median_of(times, |r| r[i]);
    row(
        "threads",
        format!(
            "| {grid} | {:.1} → {:.1} | {:.2} | {:.0} → {:.0} | {:.2} | {:.2} → {:.2} | {:.2} |",
            med(0) / 1e3,
            med(3) / 1e3,
            speed(0),
            med(1) / 1e3,
            med(4) / 1e3,
            speed(1),
            med(2) / 1e6,
            med(5) / 1e6,
            speed(2)
        ),
    );
}

/// One driver run of a bundled scene with overrides, to `t_end`; returns the accepted steps.
fn driver_run(scene: &str, set: &[String]) -> usize {
    let sc = stresslet::scene::load(scene, set).expect("scene");
    let prepared = stresslet::run::prepare(sc, false).expect("prepare");
    let mut d = stresslet::run::Driver::new(prepared, vec![]);
    let mut sink = stresslet::run::MemorySink::default();
    d.advance(f64::INFINITY, &mut sink, None, &mut |_, _| Ok(()))
        .expect("advance");
    d.stepper().stats().accepted
}

/// The observer cases: (name, scene, overrides).
fn observer_cases() -> Vec<(&'static str, &'static str, Vec<String>)> {
    let s = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    vec![
        (
            "s1_growing_n128",
            "s1_modes",
            s(&["domain.n=128", "time.t_end=3.7"]),
        ),
        (
            "swap_oscillating_n128",
            "swap",
            s(&["domain.n=128", "time.t_end=150"]),
        ),
        (
            "chains_2d_128",
            "chains_2d",
            s(&["domain.nx=128", "domain.ny=128", "time.t_end=1"]),
        ),
    ]
}

fn observers(c: &mut Criterion) {
    let mut g = c.benchmark_group("observers");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(300));
    g.measurement_time(Duration::from_secs(3));
    for (name, scene, set) in observer_cases() {
        let with = |on: bool| {
            let mut set = set.clone();
            set.push(format!("blowup.enabled={on}"));
            set
        };
        let (on, off) = (with(true), with(false));
        let (s_on, s_off) = (driver_run(scene, &on), driver_run(scene, &off));
        g.bench_function(BenchmarkId::new(name, "detector_on"), |b| {
            b.iter(|| driver_run(scene, &on))
        });
        g.bench_function(BenchmarkId::new(name, "detector_off"), |b| {
            b.iter(|| driver_run(scene, &off))
        });
        let times = interleaved(9, 100.0, 2, &mut |i| {
            driver_run(scene, if i == 0 { &on } else { &off });
        });
        let (a, b) = (
            median_of(&times, |r| r[0]) / s_on as f64,
            median_of(&times, |r| r[1]) / s_off as f64,
        );
        let over = median_of(&times, |r| {
            (r[0] / s_on as f64) / (r[1] / s_off as f64) - 1.0
        });
        row(
            "detector",
            format!(
                "| {name} | {s_on} / {s_off} | {:.2} | {:.2} | {:+.1} % |",
                a / 1e3,
                b / 1e3,
                100.0 * over
            ),
        );
    }
    // the well-posedness monitor alone (it checks every grid point's principal symbol), on
    // steppers of S1 at η = 0 (the monitor asks the stepper for its model)
    for (name, two_d) in [("n = 128", false), ("128²", true)] {
        let model = Arc::new(
            Mixture::new(MixtureParams {
                eta: 0.0,
                ..MixtureParams::default()
            })
            .expect("S1 at eta = 0"),
        );
        let mut st: Box<dyn Stepper> = if two_d {
            Box::new(stepper_2d_with(model.clone(), 128, 1e-3))
        } else {
            Box::new(stepper_1d_with(model.clone(), 128))
        };
        let mut fields = vec![];
        st.fields_into(&mut fields);
        let x = st.x().to_vec();
        let names = model.field_names();
        let check = |st: &dyn Stepper| {
            let mut mon = stresslet::run::LocalWellPosedness::new(false);
            let view = StepView {
                t: 1.0,
                dt: 1e-3,
                x: &x,
                fields: &fields,
                names,
                stepper: st,
            };
            mon.on_step(&view)
        };
        let id = if two_d { "128x128" } else { "n128" };
        g.bench_function(BenchmarkId::new("wellposed_monitor", id), |b| {
            b.iter(|| check(&*st))
        });
        let start = st.save_state();
        g.bench_function(BenchmarkId::new("wellposed_step", id), |b| {
            b.iter_custom(|iters| warm_steps(&mut *st, &start, 0.05, iters))
        });
        let times = interleaved(15, 20.0, 2, &mut |i| {
            if i == 0 {
                check(&*st);
            } else {
                warm_steps(&mut *st, &start, 0.05, 1);
            }
        });
        row(
            "monitor",
            format!(
                "| {name} | {:.2} | {:.1} | {:.1} % |",
                median_of(&times, |r| r[0]) / 1e3,
                median_of(&times, |r| r[1]) / 1e3,
                100.0 * median_of(&times, |r| r[0] / r[1])
            ),
        );
    }
    g.finish();
}

const TABLES: [(&str, &str); 4] = [
    (
        "bound",
        "FFT bound (medians of alternated timings; bound = transforms × (forward + inverse) / 2)\n\
         | grid | FFT pair µs | transforms / RHS | RHS µs | RHS / bound | transforms / step | step µs | step / bound | step ns / (n log2 n) |\n\
         |---|---|---|---|---|---|---|---|---|",
    ),
    (
        "threads",
        "2D and 3D on two threads against one (medians of alternated timings)\n\
         | grid | FFT pair 1 → 2 threads µs | speed-up | RHS 1 → 2 µs | speed-up | step 1 → 2 ms | speed-up |\n\
         |---|---|---|---|---|---|---|",
    ),
    (
        "detector",
        "Blow-up detector (whole driver runs, per accepted step, on and off alternated)\n\
         | case | steps on / off | µs per step, detector on | off | overhead |\n\
         |---|---|---|---|---|",
    ),
    (
        "monitor",
        "Local well-posedness monitor (eta = 0): one check against one fixed ARK4 step\n\
         | grid | monitor µs | step µs | monitor / step |\n\
         |---|---|---|---|",
    ),
];

#[allow(clippy::print_stdout)]
fn tables() {
    let rows = ROWS.lock().unwrap_or_else(|e| e.into_inner());
    for (name, header) in TABLES {
        let mine: Vec<&String> = rows
            .iter()
            .filter(|(t, _)| *t == name)
            .map(|(_, l)| l)
            .collect();
        if mine.is_empty() {
            continue;
        }
        println!("\n{header}");
        for l in mine {
            println!("{l}");
        }
    }
}

/// Whether a group runs: no filter on the command line, or one that names (part of) it. The
/// groups build their steppers before criterion sees the filter, so a skipped group must not
/// even start.
fn wanted(group: &str) -> bool {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-') && a != "bound")
        .collect();
    filters.is_empty()
        || filters
            .iter()
            .any(|f| group.contains(f.as_str()) || f.starts_with(group))
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    if wanted("fft_bound_1d") {
        fft_bound_1d(&mut c);
    }
    if wanted("fft_bound_2d") {
        fft_bound_2d(&mut c);
    }
    if wanted("fft_bound_3d") {
        fft_bound_3d();
    }
    if wanted("observers") {
        observers(&mut c);
    }
    c.final_summary();
    tables();
}
