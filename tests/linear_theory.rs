//! Linear stability: the paper's closed form, docs/model.md's well-posedness numbers, the phase table.

use crate::util::*;
use num_complex::Complex64;
use stresslet::model::{linear, Mixture, MixtureParams, Model, Phase};

/// SI eq. (eigenvalues): λ1 = −k1 − Dq², λ2,3 = −(λa ± √λb)/(2(1+q²)).
fn closed_form(m: &Mixture, q: f64) -> [Complex64; 3] {
    let p = m.params();
    let bt0 = m.bt0().unwrap_or(f64::NAN);
    let (k1, d, q2) = (p.k1, p.D, q * q);
    let la = k1 + (bt0 - 2.0 * p.zeta_avg / k1 + d + k1) * q2 + d * q2 * q2;
    let lb = la * la
        - 4.0
            * q2
            * (1.0 + q2)
            * (bt0 * d * q2
                + k1 * (bt0
                    - 2.0 * (p.zeta_avg / k1) * (p.C / p.A + p.k3 / k1)
                    - 2.0 * (p.zeta_rel / k1) * (p.k4 / k1)));
    let s = Complex64::new(lb, 0.0).sqrt();
    let den = 2.0 * (1.0 + q2);
    [
        Complex64::new(-k1 - d * q2, 0.0),
        (-la - s) / den,
        (-la + s) / den,
    ]
}

#[test]
fn closed_form_equals_numeric_eigenvalues() {
    let sets = [
        fig_s5(8.0, 4.0, 1.0, -2.0, 3.0),
        fig_s5(8.0, 1.0, 1.0, 2.0, 3.0),
        fig_s5(8.0, 2.75, 1.0, -2.0, 3.0),
        fig_s5(8.0, 3.0, 1.0, -2.0, 3.0),
        fig_s5(8.0, 1.0, 1.0, -2.0, 3.0),
        fig_s5(17.0, 1.0, 1.0, 1.0, 1.0),
    ];
    let mut checked = 0;
    for p in sets {
        let m = Mixture::new(p).expect("valid");
        for i in 1..200 {
            let q = 0.02 * i as f64;
            let num = linear::eigenvalues_at(&m, q);
            for c in closed_form(&m, q) {
                let best = num
                    .iter()
                    .map(|z| (z - c).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    best < 1e-9 * (1.0 + c.norm()),
                    "q = {q}: closed form {c} not in {num:?}"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 6 * 199 * 3);
}

#[test]
fn a_inf_eigenvalues_match_model_md() {
    // S1 at eta = 0: −1.97 ± 2.25i, −1 (well posed)
    let s1 = Mixture::new(MixtureParams { eta: 0.0, ..s1() }).expect("valid");
    let w = linear::well_posedness(&s1);
    assert!(w.well_posed, "{}", w.reason);
    let ev = &w.a_inf_eigenvalues;
    assert!((ev[0].re + 1.0).abs() < 1e-6, "{ev:?}");
    assert!(
        (ev[1].re + 1.97).abs() < 0.01 && (ev[1].im.abs() - 2.25).abs() < 0.01,
        "{ev:?}"
    );
    // S3 at eta = 0: 0.424 ± 1.665i (ill posed)
    let s3m = Mixture::new(s3(0.0)).expect("valid");
    let w = linear::well_posedness(&s3m);
    assert!(!w.well_posed);
    let ev = &w.a_inf_eigenvalues;
    assert!(
        (ev[0].re - 0.424).abs() < 0.001 && (ev[0].im.abs() - 1.665).abs() < 0.001,
        "{ev:?}"
    );
    // eta > 0 is always well posed
    assert!(linear::well_posedness(&Mixture::new(s3(1.0)).expect("valid")).well_posed);
}

fn s3(eta: f64) -> MixtureParams {
    MixtureParams {
        B: 4.0,
        k3: 1.0,
        zeta_avg: 2.4,
        zeta_rel: -2.0,
        k4: 3.0,
        eta,
        ..MixtureParams::default()
    }
}

#[test]
fn phase_table_on_fig_s5_sets() {
    let q = linear::box_modes(100.0, 400);
    let cases = [
        (fig_s5(8.0, 4.0, 1.0, -2.0, 3.0), Phase::Contractile),
        (fig_s5(8.0, 1.0, 1.0, 2.0, 3.0), Phase::Segregation),
        (fig_s5(8.0, 3.0, 1.0, -2.0, 3.0), Phase::GrowingOscillation),
        (fig_s5(8.0, 1.0, 1.0, -2.0, 3.0), Phase::Damped),
        (fig_s5(17.0, 1.0, 1.0, 1.0, 1.0), Phase::Stable),
    ];
    for (p, want) in cases {
        let m = Mixture::new(p.clone()).expect("valid");
        let r = linear::analyse(&m, &q);
        assert_eq!(
            r.phase, want,
            "{p:?}: bt0 = {:?}, fastest {} at q = {}",
            r.bt0, r.lambda_fastest, r.q_fastest
        );
    }
    // S3-S5 are damped at eta = 1 (docs/model.md)
    for za in [2.4, 2.2, 2.35] {
        let m = Mixture::new(MixtureParams {
            zeta_avg: za,
            ..s3(1.0)
        })
        .expect("valid");
        assert_eq!(
            linear::analyse(&m, &linear::box_modes(35.0, 256)).phase,
            Phase::Damped,
            "zeta_avg = {za}"
        );
    }
}

#[test]
fn segregation_band_edge_matches_closed_form() {
    // Segregation iff 0 < Bt0 < band (symmetric case, zeta_rel k4 > 0): scan B across the edge.
    let base = fig_s5(8.0, 1.0, 1.0, 2.0, 3.0);
    let band = Mixture::new(base.clone())
        .expect("valid")
        .segregation_band_upper();
    let q = linear::box_modes(2000.0, 4000);
    for db in [-0.5, 0.5] {
        // Bt0 = B - 1 - 2 chi1 zeta_avg rho0 = B - 3 here
        let b = band + 3.0 + db;
        let m = Mixture::new(MixtureParams {
            B: b,
            ..base.clone()
        })
        .expect("valid");
        let bt0 = m.bt0().expect("bt0");
        let r = linear::analyse(&m, &q);
        let want = if bt0 < band {
            Phase::Segregation
        } else {
            Phase::Stable
        };
        assert_eq!(r.phase, want, "B = {b}, Bt0 = {bt0}, band = {band}");
    }
}
