//! Stability at the extremes (finite-volume issue): stiff elasticity, very fine grids, a long
//! oscillatory run. (η = 0, sharp fronts, ill-posed scenes and runs into the singularity are in
//! `fv.rs` and `blowup.rs`.)

use crate::util::*;
use stresslet::model::linear;
use stresslet::model::Status;

#[test]
fn stiff_elasticity_b_1000_decays_at_the_linear_rate_without_limiting_the_step() {
    // S1 with B = 1000: elastic rates ~ B/eta (the fast eigenvalue of mode 3 is −223); a mode
    // along the slowest eigenvector of the discretisation's own M(q) decays at its rate
    use num_complex::Complex64;
    use stresslet::model::eig;
    for method in ["spectral", "fv"] {
        let (n, l) = (256usize, 35.0);
        let sc = scene(
            "s1_modes",
            &[
                "params.B=1000.0",
                &format!("space.method=\"{method}\""),
                &format!("domain.n={n}"),
                "time.tol=1e-8",
                "blowup.enabled=false",
            ],
        );
        let model = sc.build_model().expect("model");
        let k = 2.0 * std::f64::consts::PI * 3.0 / l;
        let dx = l / n as f64;
        let q = if method == "fv" {
            2.0 * (0.5 * k * dx).sin() / dx
        } else {
            k
        };
        let ev = linear::eigenvalues_at(&*model, q);
        let lam = ev[0];
        assert!(
            ev.iter().any(|z| z.re < -200.0),
            "B = 1000 is stiff: {ev:?}"
        );
        let v = eig::eigenvector3(&model.linear_matrix(q), lam);
        let ss = model.steady_state();
        let ic: Vec<Vec<f64>> = (0..3)
            .map(|f| {
                sc.grid()
                    .x()
                    .iter()
                    .map(|&x| ss[f] + 1e-6 * (v[f] * Complex64::from_polar(1.0, k * x)).re)
                    .collect()
            })
            .collect();
        let mut st = stresslet::run::build_stepper(&sc, model.clone(), &ic).expect("stepper");
        let amp = |f: &[Vec<f64>]| {
            let p = &f[2];
            let m = p.iter().sum::<f64>() / p.len() as f64;
            (p.iter().map(|v| (v - m).powi(2)).sum::<f64>() / p.len() as f64).sqrt()
        };
        let a0 = amp(&advance(&mut *st, 1.0));
        let a1 = amp(&advance(&mut *st, 3.0));
        let rate = (a1 / a0).ln() / 2.0;
        // for docs/accuracy.md (docs/scripts/regen.py reads it with --nocapture)
        let fastest = ev.iter().map(|z| z.re).fold(f64::INFINITY, f64::min);
        eprintln!(
            "stiff elasticity, {method}: fastest eigenvalue {fastest}, decay {rate} vs {}, {} steps",
            lam.re,
            st.stats().accepted
        );
        assert!(
            (rate - lam.re).abs() < 1e-4 * lam.re.abs(),
            "{method}: decay {rate} vs {}",
            lam.re
        );
        assert!(
            st.stats().accepted < 200,
            "{method}: {} steps",
            st.stats().accepted
        );
    }
}

#[test]
fn n_16384_on_l_35_matches_the_coarse_solution() {
    // dx = 0.002: round-off in 8192 modes must not grow, and both methods converge
    let base = |n: usize, method: &str| {
        scene(
            "s1_modes",
            &[
                &format!("domain.n={n}"),
                &format!("space.method=\"{method}\""),
                "time.t_end=1.0",
                "time.tol=1e-9",
                "blowup.enabled=false",
            ],
        )
    };
    let coarse = base(512, "spectral");
    let mut reference = spectral_for(&coarse);
    advance(&mut reference, 1.0);
    for method in ["spectral", "fv"] {
        let sc = base(16384, method);
        let mut st = scene_stepper(&sc);
        let f = advance(&mut *st, 1.0);
        let x = st.x().to_vec();
        let want = spectral_at(&reference, 2, &x);
        let e = rel_l2(&f[2], &want);
        let tol = if method == "fv" { 1e-6 } else { 1e-9 };
        eprintln!("n = 16384, {method}: relative difference {e:e}");
        assert!(e < tol, "{method} n = 16384: {e:.2e}");
    }
}

/// Mode, angular frequency and amplitude range of φ over a time window of a run.
fn wave(t: &[f64], phi: &[Vec<f64>]) -> (usize, f64, f64, f64) {
    let n = phi[0].len();
    let coef = |u: &[f64], m: usize| {
        let (mut re, mut im) = (0.0, 0.0);
        for (j, v) in u.iter().enumerate() {
            let a = -2.0 * std::f64::consts::PI * (m * j) as f64 / n as f64;
            re += v * a.cos();
            im += v * a.sin();
        }
        num_complex::Complex64::new(re, im) * (2.0 / n as f64)
    };
    let m = (1..12)
        .max_by(|&a, &b| coef(&phi[0], a).norm().total_cmp(&coef(&phi[0], b).norm()))
        .unwrap_or(1);
    let c: Vec<num_complex::Complex64> = phi.iter().map(|u| coef(u, m)).collect();
    let mut phase = 0.0;
    for w in c.windows(2) {
        phase += (w[1] / w[0]).arg();
    }
    let omega = phase / (t[t.len() - 1] - t[0]);
    let (lo, hi) = c.iter().fold((f64::INFINITY, 0.0f64), |(a, b), z| {
        (a.min(z.norm()), b.max(z.norm()))
    });
    (m, omega, lo, hi)
}

#[test]
fn travelling_wave_keeps_its_speed_over_a_long_run() {
    // the bundled travelling scene (well posed, eta = 1) to t = 2000 at n = 128: over the last
    // half the wave's frequency and amplitude are constant to 1 %
    let dir = tempfile::tempdir().expect("tempdir");
    let sc = scene(
        "travelling",
        &["domain.n=128", "time.t_end=2000", "output.every=0.5"],
    );
    let s = stresslet::run::prepare(sc, false)
        .expect("prepare")
        .execute(stresslet::run::RunOptions::new(dir.path()))
        .expect("run");
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let data = stresslet::io::read_run(&dir.path().join("run.h5")).expect("run file");
    let phi = data.field("phi").expect("phi");
    let nt = data.t.len();
    let (a, b, c) = (nt / 2, 3 * nt / 4, nt);
    let (m1, w1, lo1, hi1) = wave(&data.t[a..b], &phi[a..b]);
    let (m2, w2, lo2, hi2) = wave(&data.t[b..c], &phi[b..c]);
    assert_eq!(m1, 5);
    assert_eq!(m1, m2);
    assert!((w1 - w2).abs() < 0.01 * w1.abs(), "frequency {w1} vs {w2}");
    assert!(
        hi1 / lo1 < 1.01 && hi2 / lo2 < 1.01,
        "amplitude {lo1}..{hi1}, {lo2}..{hi2}"
    );
    let speed = -w2 / (2.0 * std::f64::consts::PI * 5.0 / 35.0);
    assert!(speed < -1.0, "moves left: speed {speed}");
}
