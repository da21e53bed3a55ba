//! The 2D stepper (M5) against the 1D theory and solver: the longitudinal reduction
//! (Bt0 → Bt0 + μ, η → η + η_s), the transverse relaxation μk²/(1 + η_s k²), a y-independent
//! run equal to the 1D solver, x ↔ y symmetry, conservation, and bit-identical restarts.

use crate::util::{advance, fixed};
use num_complex::Complex64;
use std::f64::consts::PI;
use std::sync::Arc;
use stresslet::imex::{Scheme, TimeConfig};
use stresslet::model::{eig, linear, Mixture, MixtureParams, Model, Stepper};
use stresslet::spectral::{SpectralConfig, SpectralStepper};
use stresslet::spectral2d::{Spectral2dConfig, Spectral2dStepper};

fn s1(turnover: bool) -> MixtureParams {
    MixtureParams {
        turnover,
        ..MixtureParams::default()
    }
}

/// Adaptive ARK4 from a first step `dt` under `tol`, steps at most 0.1.
fn adaptive(dt: f64, tol: f64) -> TimeConfig {
    TimeConfig {
        tol: Some(tol),
        dt_max: 0.1,
        ..fixed(dt)
    }
}

fn cfg(
    nx: usize,
    ny: usize,
    lx: f64,
    ly: f64,
    mu: f64,
    eta_s: f64,
    time: TimeConfig,
) -> Spectral2dConfig {
    Spectral2dConfig {
        nx,
        ny,
        lx,
        ly,
        mu,
        eta_s,
        dealias: true,
        time,
        mask: None,
        kappa: None,
        refine: None,
        coefficients: None,
        free: None,
    }
}

/// Fields on the row-major grid from a function of (x, y) per field.
fn grid(
    nx: usize,
    ny: usize,
    lx: f64,
    ly: f64,
    f: impl Fn(usize, f64, f64) -> f64,
) -> Vec<Vec<f64>> {
    (0..3)
        .map(|k| {
            (0..nx * ny)
                .map(|i| {
                    f(
                        k,
                        (i % nx) as f64 * lx / nx as f64,
                        (i / nx) as f64 * ly / ny as f64,
                    )
                })
                .collect()
        })
        .collect()
}

/// Both steppers run to `t`, and their fields.
fn both_at(a: &mut dyn Stepper, b: &mut dyn Stepper, t: f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    advance(a, t);
    advance(b, t);
    let (mut fa, mut fb) = (vec![], vec![]);
    a.fields_into(&mut fa);
    b.fields_into(&mut fb);
    (fa, fb)
}

#[test]
fn a_2d_mode_grows_at_the_1d_rate_with_bt0_plus_mu_and_eta_plus_eta_s() {
    let (nx, ny, lx, ly) = (32, 32, 35.0, 30.0);
    let (mu, eta_s) = (1.5, 0.7);
    let p = s1(true);
    let model = Arc::new(Mixture::new(p.clone()).expect("params"));
    let reduced = Mixture::new(MixtureParams {
        B: p.B + mu,
        eta: p.eta + eta_s,
        ..p.clone()
    })
    .expect("params");
    for (mx, my) in [(2usize, 1i64), (1, -2), (3, 0)] {
        let (kx, ky) = (2.0 * PI * mx as f64 / lx, 2.0 * PI * my as f64 / ly);
        let q = (kx * kx + ky * ky).sqrt();
        let lam = linear::lambda_max(&reduced, q);
        let v = eig::eigenvector3(&reduced.linear_matrix(q), lam);
        let amp = 1e-7;
        let ss = model.steady_state();
        let ic = grid(nx, ny, lx, ly, |f, x, y| {
            let ph = Complex64::from_polar(1.0, kx * x + ky * y);
            ss[f] + amp * (v[f] * ph).re
        });
        let mut st = Spectral2dStepper::new(
            model.clone(),
            cfg(nx, ny, lx, ly, mu, eta_s, fixed(2e-3)),
            &ic,
        )
        .expect("stepper");
        let idx = st.mode_index(mx, my);
        let c0 = st.spectrum(2)[idx];
        advance(&mut st, 1.0);
        let c1 = st.spectrum(2)[idx];
        let rate = (c1 / c0).ln();
        let rel = (rate.re - lam.re).abs() / lam.re.abs();
        assert!(
            rel < 1e-4,
            "mode ({mx},{my}) q = {q}: measured {rate} vs λ = {lam} (rel {rel:.1e})"
        );
        assert!((rate.im - lam.im).abs() < 1e-4 * lam.norm().max(1e-3));
    }
}

#[test]
fn a_transverse_displacement_decays_at_mu_k2_over_1_plus_eta_s_k2() {
    let (nx, ny, lx, ly) = (32, 32, 20.0, 20.0);
    let (mu, eta_s) = (2.0, 0.5);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ss = model.steady_state();
    let ic = grid(nx, ny, lx, ly, |f, _, _| ss[f]);
    let mut st = Spectral2dStepper::new(model, cfg(nx, ny, lx, ly, mu, eta_s, fixed(5e-3)), &ic)
        .expect("stepper");
    let (kx, ky) = (2.0 * PI * 2.0 / lx, 2.0 * PI * 3.0 / ly);
    let theta: Vec<f64> = (0..nx * ny)
        .map(|i| {
            1e-3 * (kx * (i % nx) as f64 * lx / nx as f64 + ky * (i / nx) as f64 * ly / ny as f64)
                .sin()
        })
        .collect();
    st.set_curl(&theta);
    let idx = st.mode_index(2, 3);
    let c0 = st.curl_spectrum()[idx];
    advance(&mut st, 0.5);
    let c1 = st.curl_spectrum()[idx];
    let k2 = kx * kx + ky * ky;
    let want = -mu * k2 / (1.0 + eta_s * k2);
    let got = (c1 / c0).ln().re / 0.5;
    assert!((got - want).abs() < 1e-8 * want.abs(), "{got} vs {want}");
    // a transverse flow does not compress: ε and the densities stay homogeneous
    let mut f = vec![];
    st.fields_into(&mut f);
    assert!(f[0].iter().all(|e| e.abs() < 1e-14), "ε appeared");
    assert!(f[2].iter().all(|p| (p - ss[2]).abs() < 1e-14));
}

#[test]
fn a_y_independent_2d_run_equals_the_1d_solver_to_round_off() {
    // μ and η_s enter a y-independent run only as B + μ and η + η_s
    let (nx, ny, l) = (64, 8, 35.0);
    let (mu, eta_s) = (1.0, 0.5);
    let p = s1(true);
    let model2 = Arc::new(Mixture::new(p.clone()).expect("params"));
    let model1: Arc<dyn Model> = Arc::new(
        Mixture::new(MixtureParams {
            B: p.B + mu,
            eta: p.eta + eta_s,
            ..p
        })
        .expect("params"),
    );
    let ss = model2.steady_state();
    let prof = |f: usize, x: f64| {
        ss[f]
            + if f == 2 {
                0.05 * (2.0 * PI * 3.0 * x / l).cos() + 0.03 * (2.0 * PI * 5.0 * x / l - 1.27).cos()
            } else {
                0.0
            }
    };
    let ic2 = grid(nx, ny, l, 10.0, |f, x, _| prof(f, x));
    let ic1: Vec<Vec<f64>> = (0..3)
        .map(|f| (0..nx).map(|j| prof(f, j as f64 * l / nx as f64)).collect())
        .collect();
    let time = adaptive(1e-3, 1e-7);
    let mut c2 = cfg(nx, ny, l, 10.0, mu, eta_s, time);
    c2.dealias = false;
    let mut st2 = Spectral2dStepper::new(model2, c2, &ic2).expect("2d");
    let mut c1 = SpectralConfig::new(nx, l, Scheme::Ark4, 1e-3, Some(1e-7));
    c1.dealias = 1.0;
    c1.time.dt_max = 0.1;
    let mut st1 = SpectralStepper::new(model1, c1, &ic1).expect("1d");
    advance(&mut st2, 3.0);
    advance(&mut st1, 3.0);
    assert_eq!(
        st1.stats().accepted,
        st2.stats().accepted,
        "the same adaptive steps"
    );
    let (mut a, mut b) = (vec![], vec![]);
    st1.fields_into(&mut a);
    st2.fields_into(&mut b);
    let scale = a[2].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.1, "the profile has grown: {scale}");
    for f in 0..3 {
        for r in 0..ny {
            for j in 0..nx {
                let d = (a[f][j] - b[f][r * nx + j]).abs();
                assert!(
                    d < 1e-11 * scale.max(1.0),
                    "field {f} row {r} x {j}: {} vs {}",
                    a[f][j],
                    b[f][r * nx + j]
                );
            }
        }
    }
}

fn random_ic(model: &Mixture, n: usize, l: f64) -> Vec<Vec<f64>> {
    let ss = model.steady_state();
    grid(n, n, l, l, |f, x, y| {
        let k = 2.0 * PI / l;
        ss[f]
            + 0.02
                * ((k * (x + 2.0 * y) + f as f64).cos()
                    + 0.5 * (k * (3.0 * x - y)).sin()
                    + 0.3 * (2.0 * k * y).cos() * (k * x).sin())
    })
}

#[test]
fn swapping_x_and_y_transposes_the_solution() {
    let (n, l) = (32, 20.0);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ic = random_ic(&model, n, l);
    let swapped: Vec<Vec<f64>> = ic
        .iter()
        .map(|f| (0..n * n).map(|i| f[(i % n) * n + i / n]).collect())
        .collect();
    let time = fixed(5e-3);
    let mut a =
        Spectral2dStepper::new(model.clone(), cfg(n, n, l, l, 1.0, 0.5, time), &ic).expect("a");
    let mut b =
        Spectral2dStepper::new(model, cfg(n, n, l, l, 1.0, 0.5, time), &swapped).expect("b");
    let (fa, fb) = both_at(&mut a, &mut b, 1.0);
    for f in 0..3 {
        for i in 0..n * n {
            let (r, c) = (i / n, i % n);
            assert!(
                (fa[f][i] - fb[f][c * n + r]).abs() < 1e-12,
                "field {f} at ({r},{c})"
            );
        }
    }
}

#[test]
fn masses_are_conserved_without_turnover_and_the_mean_strain_is_zero() {
    let (n, l) = (32, 20.0);
    let model = Arc::new(Mixture::new(s1(false)).expect("params"));
    let ic = random_ic(&model, n, l);
    let mut st =
        Spectral2dStepper::new(model, cfg(n, n, l, l, 1.0, 0.5, fixed(5e-3)), &ic).expect("st");
    let m0 = st.integrals();
    advance(&mut st, 2.0);
    let m1 = st.integrals();
    assert!(m1[0].abs() < 1e-13, "∫ε = {}", m1[0]);
    for f in 1..3 {
        assert!(
            (m1[f] - m0[f]).abs() < 1e-12 * m0[f].abs().max(1.0),
            "field {f}: {} -> {}",
            m0[f],
            m1[f]
        );
    }
    let mut fields = vec![];
    st.fields_into(&mut fields);
    let dx2 = (l / n as f64).powi(2);
    let grid_mass: f64 = fields[1].iter().sum::<f64>() * dx2;
    assert!((grid_mass - m1[1]).abs() < 1e-10);
}

#[test]
fn a_2d_restart_with_anchors_and_a_mask_is_bit_identical() {
    let (n, l) = (32, 20.0);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ic = random_ic(&model, n, l);
    let mut c = cfg(
        n,
        n,
        l,
        l,
        1.0,
        0.5,
        TimeConfig {
            scheme: Scheme::Sbdf2,
            ..fixed(5e-3)
        },
    );
    let (x0, y0) = (l / 2.0, l / 2.0);
    c.mask = Some(
        (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f64 * l / n as f64, (i / n) as f64 * l / n as f64);
                0.5 * (1.0 - (((x - x0).powi(2) + (y - y0).powi(2)).sqrt() - 7.0).tanh())
            })
            .collect(),
    );
    c.kappa = Some(
        (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f64 * l / n as f64, (i / n) as f64 * l / n as f64);
                5.0 * (-((x - 4.0).powi(2) + (y - 10.0).powi(2)) / 2.0).exp()
            })
            .collect(),
    );
    let mut a = Spectral2dStepper::new(model.clone(), c.clone(), &ic).expect("a");
    advance(&mut a, 0.5);
    let saved = a.save_state();
    let mut b = Spectral2dStepper::new(model, c, &ic).expect("b");
    b.load_state(&saved).expect("load");
    let (fa, fb) = both_at(&mut a, &mut b, 1.0);
    for f in 0..3 {
        assert!(
            fa[f]
                .iter()
                .zip(&fb[f])
                .all(|(p, q)| p.to_bits() == q.to_bits()),
            "field {f}"
        );
    }
    // the anchors excite the transverse part and the mean displacement
    let (ux, _) = a.displacement();
    assert!(
        a.curl_spectrum().iter().any(|z| z.norm() > 1e-8),
        "no transverse displacement"
    );
    assert!(ux.iter().all(|v| v.is_finite()));
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // 128²: large enough for the IMEX stage loops to run in parallel too
    let (n, l) = (128, 35.0);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ic = random_ic(&model, n, l);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let time = adaptive(1e-2, 1e-6);
            let mut st =
                Spectral2dStepper::new(model.clone(), cfg(n, n, l, l, 1.0, 0.5, time), &ic)
                    .expect("st");
            advance(&mut st, 0.5);
            let mut f = vec![];
            st.fields_into(&mut f);
            (st.stats().accepted, f)
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.0, b.0);
    for f in 0..3 {
        assert!(
            a.1[f]
                .iter()
                .zip(&b.1[f])
                .all(|(p, q)| p.to_bits() == q.to_bits()),
            "field {f}"
        );
    }
}

#[test]
fn the_linear_theory_of_a_2d_scene_is_its_runs_mode_growth() {
    // what `stresslet linear` and Python's `stresslet.linear` report for a 2D scene, against
    // a run of that scene: mode (2, 1) seeded along its eigenvector grows at λ(|k|)
    let sets = [
        "domain.nx=32",
        "domain.ny=32",
        "domain.Lx=35.0",
        "domain.Ly=30.0",
        "params.mu=1.5",
        "params.eta_s=0.7",
        "time.tol=1e-10",
    ];
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    // chains_2d: the open periodic sheet (no cell, no anchors), as the linear theory assumes
    let scene = stresslet::scene::load("chains_2d", &sets).expect("scene");
    let lin = scene.build_linear_model().expect("linear model");
    let raw = scene.build_model().expect("model");
    let td = scene.two_d.clone().expect("2D");
    assert!(td.cell.is_none() && td.anchors.is_empty());
    let (mx, my) = (2.0, 1.0);
    let grid = scene.grid();
    let l = scene.domain.lengths();
    let (kx, ky) = (2.0 * PI * mx / l[0], 2.0 * PI * my / l[1]);
    let q = kx.hypot(ky);
    assert!(
        scene.linear_modes().iter().any(|m| (m - q).abs() < 1e-12),
        "q on the lattice"
    );
    let lam = linear::lambda_max(&*lin, q);
    assert!(lam.re > 0.0, "the mode grows: {lam}");
    let v = eig::eigenvector3(&lin.linear_matrix(q), lam);
    let ss = raw.steady_state();
    let n = grid.len();
    let point = |i: usize| {
        let p = grid.point(i);
        (p[0], p[1])
    };
    let fields: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n)
                .map(|i| {
                    let (x, y) = point(i);
                    ss[f] + 1e-7 * (v[f] * Complex64::from_polar(1.0, kx * x + ky * y)).re
                })
                .collect()
        })
        .collect();
    let mut st = stresslet::run::build_stepper(&scene, raw, &fields).expect("stepper");
    let coefficient = |st: &mut Box<dyn Stepper>| {
        let mut f = vec![];
        st.fields_into(&mut f);
        (0..n)
            .map(|i| {
                let (x, y) = point(i);
                (f[2][i] - ss[2]) * Complex64::from_polar(1.0, -(kx * x + ky * y))
            })
            .sum::<Complex64>()
    };
    let c0 = coefficient(&mut st);
    while st.t() < 1.0 {
        st.step(1.0).expect("step");
    }
    let c1 = coefficient(&mut st);
    let rate = (c1 / c0).ln() / st.t();
    assert!(
        (rate.re - lam.re).abs() < 1e-4 * lam.re.abs(),
        "measured {rate} vs the scene's linear theory {lam}"
    );
    // B̃0 of the 2D scene is the sheet's: B̃0 + μ
    let flat = stresslet::scene::load("chains_2d", &[]).expect("scene");
    let with_mu = stresslet::scene::load("chains_2d", &["params.mu=50".into()]).expect("scene");
    let bt = |s: &stresslet::scene::Scene| s.build_linear_model().expect("m").bt0().expect("bt0");
    let mu0 = flat.two_d.as_ref().map_or(0.0, |t| t.mu);
    assert!((bt(&with_mu) - bt(&flat) - (50.0 - mu0)).abs() < 1e-12);
}
