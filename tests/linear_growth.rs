//! A single Fourier mode of amplitude 1e-6 along the leading eigenvector of M(q) grows at
//! Re λ_max(q) and rotates at Im λ_max(q), to 1e-4 relative (core issue).

use crate::util::*;
use num_complex::Complex64;
use stresslet::model::{eig, linear, Stepper};
use stresslet::spectral::{Scheme, SpectralStepper};

fn measured_rate(
    p: stresslet::model::MixtureParams,
    n_mode: usize,
    scheme: Scheme,
    dt: f64,
) -> (Complex64, Complex64) {
    let (n, l) = (64, 20.0);
    let model = mixture(p);
    let q = 2.0 * std::f64::consts::PI * n_mode as f64 / l;
    let lam = linear::lambda_max(&*model, q);
    let v = eig::eigenvector3(&model.linear_matrix(q), lam);
    let amp = 1e-6;
    let ss = model.steady_state();
    let ic = eigenmode_ic(&ss[..3], &v, q, l, n, amp);
    let mut st = SpectralStepper::new(model, config(n, l, scheme, dt, None), &ic).expect("stepper");
    // track the phase of the dominant component over small intervals to unwrap it
    let f = (0..3)
        .max_by(|&a, &b| v[a].norm().total_cmp(&v[b].norm()))
        .unwrap_or(2);
    let c0 = st.coefficients(f)[n_mode];
    let (t_end, chunks) = (2.0, 40);
    let mut phase = 0.0;
    let mut prev = c0;
    for i in 1..=chunks {
        let t = t_end * i as f64 / chunks as f64;
        while st.t() < t {
            st.step(t).expect("step");
        }
        let c = st.coefficients(f)[n_mode];
        phase += (c / prev).arg();
        prev = c;
    }
    let growth = (prev.norm() / c0.norm()).ln() / t_end;
    (Complex64::new(growth, phase / t_end), lam)
}

fn check(p: stresslet::model::MixtureParams, n_mode: usize, what: &str) {
    for (scheme, dt) in [(Scheme::Ark4, 2e-3), (Scheme::Sbdf2, 1e-4)] {
        let (got, want) = measured_rate(p.clone(), n_mode, scheme, dt);
        let rel_re = (got.re - want.re).abs() / want.re.abs();
        assert!(
            rel_re < 1e-4,
            "{what} {scheme:?}: growth {} vs Re λ_max {} (rel {rel_re:.2e})",
            got.re,
            want.re
        );
        if want.im != 0.0 {
            let rel_im = (got.im.abs() - want.im.abs()).abs() / want.im.abs();
            assert!(
                rel_im < 1e-4,
                "{what} {scheme:?}: frequency {} vs Im λ_max {} (rel {rel_im:.2e})",
                got.im,
                want.im
            );
        }
    }
}

#[test]
fn segregating_mode_grows_at_lambda_max() {
    let p = fig_s5(8.0, 1.0, 1.0, 2.0, 3.0);
    let model = mixture(p.clone());
    let lam = linear::lambda_max(&*model, 2.0 * std::f64::consts::PI * 2.0 / 20.0);
    assert!(lam.re > 0.0 && lam.im == 0.0, "set is segregating: {lam}");
    check(p, 2, "segregation");
}

#[test]
fn damped_oscillating_mode_decays_and_rotates_at_lambda_max() {
    let p = fig_s5(8.0, 1.0, 1.0, -2.0, 3.0);
    let model = mixture(p.clone());
    let lam = linear::lambda_max(&*model, 2.0 * std::f64::consts::PI * 3.0 / 20.0);
    assert!(
        lam.re < 0.0 && lam.im != 0.0,
        "set is damped-oscillating: {lam}"
    );
    check(p, 3, "damped");
}

#[test]
fn stable_mode_decays_at_lambda_max() {
    let p = fig_s5(17.0, 1.0, 1.0, 1.0, 1.0);
    let model = mixture(p.clone());
    let lam = linear::lambda_max(&*model, 2.0 * std::f64::consts::PI * 2.0 / 20.0);
    assert!(lam.re < 0.0, "set decays: {lam}");
    check(p, 2, "stable");
}
