//! Shared helpers for the integration tests.
#![allow(dead_code)]

use num_complex::Complex64;
use std::sync::Arc;
use stresslet::model::{Mixture, MixtureParams, Model, Stepper};
use stresslet::scene::{Initial, ModeSpec};
use stresslet::spectral::{Scheme, SpectralConfig, SpectralStepper};

/// SI Fig. S5 parameter sets (C = A = D = k1 = 1, k2 = 0, χ0 = χ′ = 1, η = 1).
pub fn fig_s5(b: f64, zeta_avg: f64, k3: f64, zeta_rel: f64, k4: f64) -> MixtureParams {
    MixtureParams {
        B: b,
        zeta_avg,
        k3,
        zeta_rel,
        k4,
        chi0: 1.0,
        chi1: 1.0,
        chi2: 0.0,
        chi3: 0.0,
        eta: 1.0,
        ..MixtureParams::default()
    }
}

/// S1 of docs/model.md.
pub fn s1() -> MixtureParams {
    MixtureParams::default()
}

pub fn mixture(p: MixtureParams) -> Arc<dyn Model> {
    Arc::new(Mixture::new(p).expect("valid parameters"))
}

pub fn config(n: usize, l: f64, scheme: Scheme, dt: f64, tol: Option<f64>) -> SpectralConfig {
    SpectralConfig::new(n, l, scheme, dt, tol)
}

/// Homogeneous steady state plus `Σ amp cos(2π n x / L + phase)` on φ.
pub fn modes_ic(model: &dyn Model, n: usize, l: f64, modes: &[(usize, f64, f64)]) -> Vec<Vec<f64>> {
    let specs = modes
        .iter()
        .map(|&(n, amp, phase)| ModeSpec {
            field: "phi".into(),
            n,
            amp,
            phase,
        })
        .collect();
    Initial::Modes(specs)
        .fields_on_grid(model, n, l)
        .expect("modes")
}

/// The S1 deterministic initial condition of the core issue.
/// The steady state `ss` plus `amp` times the eigenvector `v` as a wave e^{iqx} on `n` points
/// of a box of length `l` (each field's real part).
pub fn eigenmode_ic(
    ss: &[f64],
    v: &[Complex64],
    q: f64,
    l: f64,
    n: usize,
    amp: f64,
) -> Vec<Vec<f64>> {
    (0..ss.len())
        .map(|f| {
            (0..n)
                .map(|j| {
                    let x = l * j as f64 / n as f64;
                    ss[f] + amp * (v[f] * Complex64::from_polar(1.0, q * x)).re
                })
                .collect()
        })
        .collect()
}

pub fn s1_modes() -> Vec<(usize, f64, f64)> {
    match Initial::s1_deterministic_modes() {
        Initial::Modes(m) => m.iter().map(|s| (s.n, s.amp, s.phase)).collect(),
        _ => unreachable!("s1_deterministic_modes is a list of modes"),
    }
}

/// Runs to `t_end` and returns the fields.
pub fn run_to(st: &mut SpectralStepper, t_end: f64) -> Vec<Vec<f64>> {
    advance(st, t_end)
}

/// Relative L2 difference of two grid functions.
pub fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den).sqrt()
}

/// Samples a periodic grid function given by its values on `n_from` points at `n_to` points
/// (spectral interpolation: n_to must divide n_from or vice versa; here n_from is a multiple).
pub fn subsample(u: &[f64], n_to: usize) -> Vec<f64> {
    let stride = u.len() / n_to;
    assert_eq!(stride * n_to, u.len());
    u.iter().step_by(stride).copied().collect()
}

/// A scene (bundled name or path) with overrides.
pub fn scene(name: &str, set: &[&str]) -> stresslet::scene::Scene {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    stresslet::scene::load(name, &set).expect("scene")
}

/// The initial fields of a scene on its own grid.
pub fn scene_initial(sc: &stresslet::scene::Scene) -> Vec<Vec<f64>> {
    let model = sc.build_model().expect("model");
    stresslet::scene::initial_fields(
        &sc.initial,
        model.field_names(),
        &model.steady_state(),
        &sc.grid(),
    )
    .expect("initial fields")
}

/// The scene's own stepper (spectral or finite volume, as it says).
pub fn scene_stepper(sc: &stresslet::scene::Scene) -> Box<dyn Stepper> {
    let model = sc.build_model().expect("model");
    stresslet::run::build_stepper(sc, model, &scene_initial(sc)).expect("stepper")
}

/// A spectral stepper for the scene (whatever its method), for reference solutions.
pub fn spectral_for(sc: &stresslet::scene::Scene) -> SpectralStepper {
    let mut sc = sc.clone();
    sc.method = stresslet::scene::Method::Spectral;
    let model = sc.build_model().expect("model");
    let mut cfg = SpectralConfig::new(
        sc.domain.nx(),
        sc.domain.x_length(),
        sc.time.scheme,
        sc.time.dt,
        sc.time.tol,
    );
    cfg.walls = sc.domain.walls();
    SpectralStepper::new(model, cfg, &scene_initial(&sc)).expect("spectral stepper")
}

/// Values of field `f` of a spectral state at arbitrary points (exact Fourier interpolation).
pub fn spectral_at(st: &SpectralStepper, f: usize, xs: &[f64]) -> Vec<f64> {
    st.values_at(f, xs)
}

/// ARK4 at the fixed step `dt` (no error control), threads on: the 2D tests' time scheme.
pub fn fixed(dt: f64) -> stresslet::imex::TimeConfig {
    stresslet::imex::TimeConfig {
        scheme: stresslet::imex::Scheme::Ark4,
        dt,
        tol: None,
        dt_min: 1e-12,
        dt_max: 1.0,
        parallel: stresslet::imex::Parallelism::Threads,
        turnover: stresslet::imex::Turnover::Explicit,
    }
}

/// Steps any stepper to `t_end` (its last step lands on it) and returns its fields.
pub fn advance(st: &mut dyn Stepper, t_end: f64) -> Vec<Vec<f64>> {
    while st.t() < t_end {
        st.step(t_end).expect("step");
    }
    let mut out = vec![];
    st.fields_into(&mut out);
    out
}
