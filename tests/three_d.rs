//! The 3D stepper (M5 in a periodic box) against the 1D theory and the 1D and 2D solvers: the
//! longitudinal reduction (B → B + 4μ/3, η → η + 4η_s/3), the transverse relaxation
//! μk²/(1 + η_s k²), a z-independent run equal to the 2D solver with B + μ/3 and η + η_s/3, a
//! (y, z)-independent run equal to the 1D solver, axis permutations, conservation,
//! bit-identical restarts and thread-count independence.

use crate::util::{advance, fixed};
use num_complex::Complex64;
use std::f64::consts::PI;
use std::sync::Arc;
use stresslet::imex::{Scheme, TimeConfig};
use stresslet::model::{eig, linear, Mixture, MixtureParams, Model, Stepper};
use stresslet::spectral::{SpectralConfig, SpectralStepper};
use stresslet::spectral2d::{Spectral2dConfig, Spectral2dStepper};
use stresslet::spectral3d::{self as s3, Spectral3dConfig, Spectral3dStepper};

fn s1(turnover: bool) -> MixtureParams {
    MixtureParams {
        turnover,
        ..MixtureParams::default()
    }
}

fn cfg(n: [usize; 3], l: [f64; 3], mu: f64, eta_s: f64, time: TimeConfig) -> Spectral3dConfig {
    Spectral3dConfig {
        n,
        l,
        mu,
        eta_s,
        dealias: true,
        time,
    }
}

/// Fields on the row-major (z slowest) grid from a function of (field, x, y, z).
fn grid(n: [usize; 3], l: [f64; 3], f: impl Fn(usize, f64, f64, f64) -> f64) -> Vec<Vec<f64>> {
    let [nx, ny, nz] = n;
    (0..3)
        .map(|k| {
            (0..nx * ny * nz)
                .map(|i| {
                    f(
                        k,
                        (i % nx) as f64 * l[0] / nx as f64,
                        ((i / nx) % ny) as f64 * l[1] / ny as f64,
                        (i / (nx * ny)) as f64 * l[2] / nz as f64,
                    )
                })
                .collect()
        })
        .collect()
}

fn random_ic(model: &Mixture, n: usize, l: f64) -> Vec<Vec<f64>> {
    let ss = model.steady_state();
    let k = 2.0 * PI / l;
    grid([n; 3], [l; 3], |f, x, y, z| {
        ss[f]
            + 0.02
                * ((k * (x + 2.0 * y - z) + f as f64).cos()
                    + 0.5 * (k * (3.0 * x - y + 2.0 * z)).sin()
                    + 0.3 * (2.0 * k * y).cos() * (k * z).sin()
                    + 0.2 * (k * x).sin() * (k * (y + z) - 0.4).cos())
    })
}

fn stepper(model: &Arc<Mixture>, c: &Spectral3dConfig, ic: &[Vec<f64>]) -> Spectral3dStepper {
    s3::new_stepper(model.clone(), c, ic).expect("3D stepper")
}

fn fields(st: &mut dyn Stepper) -> Vec<Vec<f64>> {
    let mut f = vec![];
    st.fields_into(&mut f);
    f
}

fn bits_equal(a: &[Vec<f64>], b: &[Vec<f64>]) -> bool {
    a.iter()
        .zip(b)
        .all(|(p, q)| p.iter().zip(q).all(|(x, y)| x.to_bits() == y.to_bits()))
}

#[test]
fn a_3d_mode_grows_at_the_1d_rate_with_b_plus_4mu_over_3_and_eta_plus_4eta_s_over_3() {
    let (n, l) = ([16, 16, 16], [35.0, 30.0, 25.0]);
    let (mu, eta_s) = (1.5, 0.7);
    let p = s1(true);
    let model = Arc::new(Mixture::new(p.clone()).expect("params"));
    let reduced = Mixture::new(MixtureParams {
        B: p.B + 4.0 * mu / 3.0,
        eta: p.eta + 4.0 * eta_s / 3.0,
        ..p.clone()
    })
    .expect("params");
    // and not at the 2D reduction's rate: the two differ by more than the tolerance
    let planar = Mixture::new(MixtureParams {
        B: p.B + mu,
        eta: p.eta + eta_s,
        ..p.clone()
    })
    .expect("params");
    for (mx, my, mz) in [(2usize, 1i64, 0i64), (1, -2, 1), (0, 0, 3), (1, 1, -2)] {
        let k = [
            2.0 * PI * mx as f64 / l[0],
            2.0 * PI * my as f64 / l[1],
            2.0 * PI * mz as f64 / l[2],
        ];
        let q = k.iter().map(|v| v * v).sum::<f64>().sqrt();
        let lam = linear::lambda_max(&reduced, q);
        let lam2 = linear::lambda_max(&planar, q);
        assert!((lam - lam2).norm() > 1e-2 * lam.norm(), "q = {q}");
        let v = eig::eigenvector3(&reduced.linear_matrix(q), lam);
        let ss = model.steady_state();
        let ic = grid(n, l, |f, x, y, z| {
            let ph = Complex64::from_polar(1.0, k[0] * x + k[1] * y + k[2] * z);
            ss[f] + 1e-7 * (v[f] * ph).re
        });
        let mut st = stepper(&model, &cfg(n, l, mu, eta_s, fixed(2e-3)), &ic);
        let idx = s3::mode_index(&st, mx, my, mz);
        let c0 = st.coefficients(2)[idx];
        advance(&mut st, 1.0);
        let c1 = st.coefficients(2)[idx];
        let rate = (c1 / c0).ln();
        let rel = (rate.re - lam.re).abs() / lam.re.abs();
        assert!(
            rel < 1e-4,
            "mode ({mx},{my},{mz}) q = {q}: measured {rate} vs λ = {lam} (rel {rel:.1e})"
        );
        assert!((rate.im - lam.im).abs() < 1e-4 * lam.norm().max(1e-3));
    }
}

#[test]
fn a_transverse_displacement_decays_at_mu_k2_over_1_plus_eta_s_k2() {
    let (n, l) = ([16, 16, 16], [20.0, 20.0, 15.0]);
    let (mu, eta_s) = (2.0, 0.5);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ss = model.steady_state();
    let ic = grid(n, l, |f, _, _, _| ss[f]);
    let mut st = stepper(&model, &cfg(n, l, mu, eta_s, fixed(5e-3)), &ic);
    // ω = a sin(k·x) with a ⊥ k: a divergence-free curl
    let k = [
        2.0 * PI * 2.0 / l[0],
        2.0 * PI * 1.0 / l[1],
        -2.0 * PI / l[2],
    ];
    let a = [k[1], -k[0], 0.0];
    let g = grid(n, l, |f, x, y, z| {
        1e-3 * a[f] * (k[0] * x + k[1] * y + k[2] * z).sin()
    });
    s3::set_curl(&mut st, [&g[0], &g[1], &g[2]]);
    let idx = s3::mode_index(&st, 2, 1, -1);
    let c0 = st.component(1)[idx];
    assert!(c0.norm() > 1e-5, "the curl was set: {c0}");
    advance(&mut st, 0.5);
    let c1 = st.component(1)[idx];
    let k2: f64 = k.iter().map(|v| v * v).sum();
    let want = -mu * k2 / (1.0 + eta_s * k2);
    let got = (c1 / c0).ln().re / 0.5;
    assert!((got - want).abs() < 1e-8 * want.abs(), "{got} vs {want}");
    // a transverse flow does not compress: ε and the densities stay homogeneous
    let f = fields(&mut st);
    assert!(f[0].iter().all(|e| e.abs() < 1e-14), "ε appeared");
    assert!(f[2].iter().all(|p| (p - ss[2]).abs() < 1e-14));
    // the curl on the grid is the decayed one
    let w = s3::curl(&mut st);
    let decay = (want * 0.5).exp();
    for (a, (w, g)) in w.iter().zip(&g).enumerate() {
        for (p, q) in w.iter().zip(g) {
            assert!((p - decay * q).abs() < 1e-12, "ω_{a}: {p} vs {}", decay * q);
        }
    }
}

#[test]
fn a_z_independent_3d_run_equals_the_2d_solver_with_b_plus_mu_over_3() {
    // a z-independent box is a sheet whose longitudinal modulus is B + 4μ/3: the 2D solver,
    // which adds μ, gets it from B + μ/3 (and η + η_s/3)
    let (nx, ny, nz, lx, ly) = (32, 16, 8, 35.0, 20.0);
    let (mu, eta_s) = (1.0, 0.5);
    let p = s1(true);
    let model3 = Arc::new(Mixture::new(p.clone()).expect("params"));
    let model2 = Arc::new(
        Mixture::new(MixtureParams {
            B: p.B + mu / 3.0,
            eta: p.eta + eta_s / 3.0,
            ..p
        })
        .expect("params"),
    );
    let ss = model3.steady_state();
    let (kx, ky) = (2.0 * PI / lx, 2.0 * PI / ly);
    let prof = |f: usize, x: f64, y: f64| {
        ss[f]
            + if f == 2 {
                0.05 * (kx * 3.0 * x + ky * y).cos()
                    + 0.03 * (kx * 2.0 * x - 2.0 * ky * y - 1.27).cos()
            } else {
                0.0
            }
    };
    let ic3 = grid([nx, ny, nz], [lx, ly, 10.0], |f, x, y, _| prof(f, x, y));
    let ic2: Vec<Vec<f64>> = ic3.iter().map(|f| f[..nx * ny].to_vec()).collect();
    let time = TimeConfig {
        tol: Some(1e-7),
        dt_max: 0.1,
        ..fixed(1e-3)
    };
    let mut c3 = cfg([nx, ny, nz], [lx, ly, 10.0], mu, eta_s, time);
    c3.dealias = false;
    let mut st3 = stepper(&model3, &c3, &ic3);
    let c2 = Spectral2dConfig {
        nx,
        ny,
        lx,
        ly,
        mu,
        eta_s,
        dealias: false,
        time,
        mask: None,
        kappa: None,
        refine: None,
        coefficients: None,
        free: None,
    };
    let mut st2 = Spectral2dStepper::new(model2, c2, &ic2).expect("2d");
    // long enough for the cascade to fill every mode up to the Nyquist rows
    let a = advance(&mut st2, 5.0);
    let b = advance(&mut st3, 5.0);
    assert_eq!(st2.stats().accepted, st3.stats().accepted, "the same steps");
    let scale = a[2].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.1, "the profile has grown: {scale}");
    for f in 0..3 {
        for (q, v) in b[f].iter().enumerate() {
            let d = (a[f][q % (nx * ny)] - v).abs();
            assert!(d < 1e-11 * scale.max(1.0), "field {f} point {q}: {d:e}");
        }
    }
}

#[test]
fn a_y_z_independent_3d_run_equals_the_1d_solver_with_b_plus_4mu_over_3() {
    let (nx, l) = (64, 35.0);
    let (mu, eta_s) = (1.0, 0.5);
    let p = s1(true);
    let model3 = Arc::new(Mixture::new(p.clone()).expect("params"));
    let model1: Arc<dyn Model> = Arc::new(
        Mixture::new(MixtureParams {
            B: p.B + 4.0 * mu / 3.0,
            eta: p.eta + 4.0 * eta_s / 3.0,
            ..p
        })
        .expect("params"),
    );
    let ss = model3.steady_state();
    let prof = |f: usize, x: f64| {
        ss[f]
            + if f == 2 {
                0.05 * (2.0 * PI * 3.0 * x / l).cos() + 0.03 * (2.0 * PI * 5.0 * x / l - 1.27).cos()
            } else {
                0.0
            }
    };
    let ic3 = grid([nx, 8, 8], [l, 10.0, 12.0], |f, x, _, _| prof(f, x));
    let ic1: Vec<Vec<f64>> = ic3.iter().map(|f| f[..nx].to_vec()).collect();
    let time = TimeConfig {
        tol: Some(1e-7),
        dt_max: 0.1,
        ..fixed(1e-3)
    };
    let mut c3 = cfg([nx, 8, 8], [l, 10.0, 12.0], mu, eta_s, time);
    c3.dealias = false;
    let mut st3 = stepper(&model3, &c3, &ic3);
    let mut c1 = SpectralConfig::new(nx, l, Scheme::Ark4, 1e-3, Some(1e-7));
    c1.dealias = 1.0;
    c1.time.dt_max = 0.1;
    let mut st1 = SpectralStepper::new(model1, c1, &ic1).expect("1d");
    let a = advance(&mut st1, 5.0);
    let b = advance(&mut st3, 5.0);
    assert_eq!(st1.stats().accepted, st3.stats().accepted, "the same steps");
    let scale = a[2].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.1, "the profile has grown: {scale}");
    for f in 0..3 {
        for (q, v) in b[f].iter().enumerate() {
            let d = (a[f][q % nx] - v).abs();
            assert!(d < 1e-11 * scale.max(1.0), "field {f} point {q}: {d:e}");
        }
    }
}

#[test]
fn permuting_the_axes_permutes_the_solution() {
    let (n, l) = (16, 20.0);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ic = random_ic(&model, n, l);
    // the cyclic relabelling (x, y, z) → (y, z, x): the point (i, j, k) goes to (j, k, i)
    let at = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    let moved: Vec<Vec<f64>> = ic
        .iter()
        .map(|f| {
            let mut g = vec![0.0; f.len()];
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        g[at(j, k, i)] = f[at(i, j, k)];
                    }
                }
            }
            g
        })
        .collect();
    let c = cfg([n; 3], [l; 3], 1.0, 0.5, fixed(5e-3));
    let mut a = stepper(&model, &c, &ic);
    let mut b = stepper(&model, &c, &moved);
    let (fa, fb) = (advance(&mut a, 1.0), advance(&mut b, 1.0));
    let spread = fa[2]
        .iter()
        .fold(0.0f64, |m, v| m.max((v - fa[2][0]).abs()));
    assert!(spread > 1e-2, "the state is not homogeneous: {spread}");
    for f in 0..3 {
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let (p, q) = (fa[f][at(i, j, k)], fb[f][at(j, k, i)]);
                    assert!(
                        (p - q).abs() < 1e-12,
                        "field {f} at ({i},{j},{k}): {p} vs {q}"
                    );
                }
            }
        }
    }
}

#[test]
fn masses_are_conserved_without_turnover_and_the_mean_strain_is_zero() {
    let (n, l) = (16, 20.0);
    let model = Arc::new(Mixture::new(s1(false)).expect("params"));
    let ic = random_ic(&model, n, l);
    let mut st = stepper(&model, &cfg([n; 3], [l; 3], 1.0, 0.5, fixed(5e-3)), &ic);
    let m0 = st.integrals();
    let f = advance(&mut st, 2.0);
    let m1 = st.integrals();
    assert!(m1[0].abs() < 1e-12, "∫ε = {}", m1[0]);
    for k in 1..3 {
        assert!(
            (m1[k] - m0[k]).abs() < 1e-12 * m0[k].abs().max(1.0),
            "field {k}: {} -> {}",
            m0[k],
            m1[k]
        );
    }
    // the integrals are the grid sums times the cell volume, over the box's volume l³
    let dv = (l / n as f64).powi(3);
    let grid_mass: f64 = f[1].iter().sum::<f64>() * dv;
    assert!(
        (grid_mass - m1[1]).abs() < 1e-10 * m1[1].abs(),
        "{grid_mass} vs {}",
        m1[1]
    );
    assert!((m0[1] - ic[1].iter().sum::<f64>() * dv).abs() < 1e-10 * m0[1].abs());
}

#[test]
fn a_3d_restart_is_bit_identical() {
    let (n, l) = (16, 20.0);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ic = random_ic(&model, n, l);
    for scheme in [Scheme::Ark4, Scheme::Sbdf2] {
        let time = match scheme {
            Scheme::Ark4 => TimeConfig {
                tol: Some(1e-6),
                ..fixed(1e-2)
            },
            _ => TimeConfig {
                scheme,
                ..fixed(5e-3)
            },
        };
        let c = cfg([n; 3], [l; 3], 1.0, 0.5, time);
        let mut a = stepper(&model, &c, &ic);
        let w = grid([n; 3], [l; 3], |f, x, y, z| {
            1e-3 * [
                (y / l * 2.0 * PI).sin(),
                (z / l * 2.0 * PI).cos(),
                (x / l * 4.0 * PI).sin(),
            ][f]
        });
        s3::set_curl(&mut a, [&w[0], &w[1], &w[2]]);
        advance(&mut a, 0.5);
        let saved = a.save_state();
        let mut b = stepper(&model, &c, &ic);
        b.load_state(&saved).expect("load");
        let (fa, fb) = (advance(&mut a, 1.0), advance(&mut b, 1.0));
        assert!(bits_equal(&fa, &fb), "{scheme:?}: fields");
        assert_eq!(a.stats().accepted, b.stats().accepted);
        let (ua, ub) = (s3::displacement(&mut a), s3::displacement(&mut b));
        assert!(bits_equal(&ua, &ub), "{scheme:?}: displacement");
        assert!(
            ua[2].iter().any(|v| v.abs() > 1e-6),
            "the transverse part is there"
        );
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let (n, l) = (32, 35.0);
    let model = Arc::new(Mixture::new(s1(true)).expect("params"));
    let ic = random_ic(&model, n, l);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let time = TimeConfig {
                tol: Some(1e-6),
                dt_max: 0.1,
                ..fixed(1e-2)
            };
            let mut st = stepper(&model, &cfg([n; 3], [l; 3], 1.0, 0.5, time), &ic);
            let f = advance(&mut st, 0.3);
            (st.stats().accepted, f)
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.0, b.0);
    assert!(bits_equal(&a.1, &b.1));
}

#[test]
fn the_linear_theory_of_a_3d_scene_is_its_runs_mode_growth() {
    // what `stresslet linear` reports for chains_3d (B + 4μ/3, η + 4η_s/3), against a run
    // of that scene built by the run factory: mode (1, 0, 1) grows at λ(|k|)
    let sets: Vec<String> = [
        "domain.nx=16",
        "domain.ny=16",
        "domain.nz=16",
        "domain.Lz=30.0",
        "params.mu=1.5",
        "params.eta_s=0.7",
        "time.tol=1e-10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let scene = stresslet::scene::load("chains_3d", &sets).expect("scene");
    let lin = scene.build_linear_model().expect("linear model");
    let raw = scene.build_model().expect("model");
    let grid = scene.grid();
    let l = scene.domain.lengths();
    let k = [2.0 * PI / l[0], 0.0, 2.0 * PI / l[2]];
    let q = k.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        scene.linear_modes().iter().any(|m| (m - q).abs() < 1e-12),
        "q on the lattice"
    );
    let lam = linear::lambda_max(&*lin, q);
    assert!(lam.re > 0.0, "the mode grows: {lam}");
    let v = eig::eigenvector3(&lin.linear_matrix(q), lam);
    let ss = raw.steady_state();
    let phase = |i: usize| {
        let p = grid.point(i);
        k[0] * p[0] + k[1] * p[1] + k[2] * p[2]
    };
    let n = grid.len();
    let f0: Vec<Vec<f64>> = (0..3)
        .map(|f| {
            (0..n)
                .map(|i| ss[f] + 1e-7 * (v[f] * Complex64::from_polar(1.0, phase(i))).re)
                .collect()
        })
        .collect();
    let mut st = stresslet::run::build_stepper(&scene, raw, &f0).expect("stepper");
    let coefficient = |st: &mut Box<dyn Stepper>| {
        let f = fields(&mut **st);
        (0..n)
            .map(|i| (f[2][i] - ss[2]) * Complex64::from_polar(1.0, -phase(i)))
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
    // B̃0 of the 3D scene is the box's: B̃0 + 4μ/3
    let with_mu = stresslet::scene::load("chains_3d", &["params.mu=4.5".into()]).expect("scene");
    let flat = stresslet::scene::load("chains_3d", &["params.mu=1.5".into()]).expect("scene");
    let bt = |s: &stresslet::scene::Scene| s.build_linear_model().expect("m").bt0().expect("bt0");
    assert!((bt(&with_mu) - bt(&flat) - 4.0).abs() < 1e-12);
}

#[test]
fn a_3d_scene_refuses_what_a_box_does_not_have() {
    let err = |set: &[&str]| {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        stresslet::scene::load("chains_3d", &set)
            .expect_err("must be refused")
            .to_string()
    };
    assert!(err(&["domain.nz=7"]).contains("domain.nz"));
    assert!(err(&["domain.Lz=-1"]).contains("domain.Lz"));
    assert!(err(&["domain.n=64"]).contains("domain.n"));
    assert!(err(&["domain.adaptive=true"]).contains("domain.adaptive"));
    assert!(err(&["space.method=\"fv\""]).contains("space.method"));
    let modes = err(&[
        "initial.kind=\"modes\"",
        "initial.modes=[{field = \"phi\", n = [1, 2], amp = 0.1}]",
    ]);
    assert!(modes.contains("[n_x, n_y, n_z]"), "{modes}");
    assert!(err(&["dim=4"]).contains("must be 1, 2 or 3"));
}

#[test]
fn a_collapsing_3d_peak_is_located_in_x_y_and_z_and_its_run_file_is_a_3d_series() {
    // six long-wave modes of φ, all peaking at p0: the peak sharpens there, and the
    // detector's fit places it in all three coordinates
    let l = 35.0;
    let p0 = [20.3, 11.7, 25.1];
    let modes: Vec<String> = [
        [1, 0, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 1, 0],
        [0, 1, 1],
        [1, 0, 1],
    ]
    .iter()
    .map(|n: &[i64; 3]| {
        let phase: f64 = -(0..3)
            .map(|a| 2.0 * PI * n[a] as f64 * p0[a] / l)
            .sum::<f64>();
        format!(
            "{{ field = \"phi\", n = [{}, {}, {}], amp = 0.04, phase = {phase:?} }}",
            n[0], n[1], n[2]
        )
    })
    .collect();
    let sets: Vec<String> = [
        "domain.nx=32".to_string(),
        "domain.ny=32".into(),
        "domain.nz=32".into(),
        "initial.kind=\"modes\"".into(),
        format!("initial.modes=[{}]", modes.join(", ")),
        "blowup.max_tail=1e-4".into(),
    ]
    .to_vec();
    let scene = stresslet::scene::load("chains_3d", &sets).expect("scene");
    let dir = tempfile::tempdir().expect("tempdir");
    let s = stresslet::run::prepare(scene, false)
        .expect("prepare")
        .execute(stresslet::run::RunOptions::new(dir.path()))
        .expect("run");
    let b = &s.reports["blowup"];
    let get = |k: &str| b[k].as_f64().unwrap_or_else(|| panic!("blowup.{k}: {b}"));
    for (k, want) in ["x0", "y0", "z0"].into_iter().zip(p0) {
        // within a tenth of a grid cell (35/32)
        assert!((get(k) - want).abs() < 0.11, "{k} = {} vs {want}", get(k));
        assert!(get(&format!("{k}_err")).is_finite());
    }
    assert!(get("t0") > s.t_final, "t0 after the stop");
    let widths = b["principal_widths"].as_array().expect("widths");
    assert_eq!(widths.len(), 3);
    // the run file: (nt, nz, ny, nx) with its axes, and the XDMF sidecar naming every snapshot
    let data = stresslet::io::read_run(&dir.path().join("run.h5")).expect("run file");
    assert_eq!((data.x.len(), data.y.len(), data.z.len()), (32, 32, 32));
    let phi = data.field("phi").expect("phi");
    assert!(phi.iter().all(|snap| snap.len() == 32 * 32 * 32));
    let xdmf = std::fs::read_to_string(dir.path().join("run.xdmf")).expect("sidecar");
    assert_eq!(
        xdmf.matches("GridType=\"Uniform\"").count(),
        data.t.len(),
        "one grid per snapshot"
    );
    assert!(xdmf.contains(&format!("Dimensions=\"{} 32 32 32\"", data.t.len())));
    // the snapshot the sidecar's last slab names holds the final peak
    let last = phi.last().expect("a snapshot");
    let top = last.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(top > 1.0, "the peak grew: {top}");
    // what reads a box run a snapshot at a time (plots, structures) reads the same numbers
    let file = dir.path().join("run.h5");
    let head = stresslet::io::read_run_header(&file).expect("header");
    assert_eq!(
        (&head.x, &head.y, &head.z, &head.t),
        (&data.x, &data.y, &data.z, &data.t)
    );
    assert_eq!(head.diagnostics, data.diagnostics);
    assert!(head.fields.iter().all(|(_, snaps)| snaps.is_empty()));
    let frames = stresslet::io::RunFrames::open(&file).expect("frames");
    for (k, snap) in phi.iter().enumerate() {
        assert_eq!(
            &frames.frame("phi", k).expect("frame"),
            snap,
            "snapshot {k}"
        );
    }
}

#[test]
fn a_box_too_big_for_the_machine_is_refused_before_anything_is_allocated() {
    // 1024³: about 1.4 TB by the stepper's own estimate
    let sets: Vec<String> = ["domain.nx=1024", "domain.ny=1024", "domain.nz=1024"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let scene = stresslet::scene::load("chains_3d", &sets).expect("scene");
    let est = stresslet::run::memory_estimate(&scene, 3);
    assert!(est > 1e12, "{est:e} bytes");
    // the estimate grows with the grid as a 3D grid does
    let small = stresslet::scene::load(
        "chains_3d",
        &[
            "domain.nx=32".into(),
            "domain.ny=32".into(),
            "domain.nz=32".into(),
        ],
    )
    .expect("scene");
    let ratio = est / stresslet::run::memory_estimate(&small, 3);
    assert!(ratio > 0.9 * 32768.0 && ratio < 1.1 * 32768.0, "{ratio}");
    let err = match stresslet::run::prepare(scene, false) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a 1024³ box must be refused"),
    };
    assert!(err.contains("domain.nx") && err.contains("GiB"), "{err}");
}
