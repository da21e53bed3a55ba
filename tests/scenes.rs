//! The scenes do what docs/model.md says: S1 segregates from noise; S3–S5 decay at η = 1 at the
//! rate of the linear theory's slowest box mode.

use crate::util::*;
use stresslet::model::linear;
use stresslet::scene::{initial_fields, load};
use stresslet::spectral::SpectralStepper;

fn stepper_for(scene: &str, set: &[&str]) -> (SpectralStepper, stresslet::scene::Scene) {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let sc = load(scene, &set).expect("scene");
    let model = sc.build_model().expect("model");
    let grid = stresslet::model::Grid::nodes(sc.domain);
    let ic = initial_fields(
        &sc.initial,
        model.field_names(),
        &model.steady_state(),
        &grid,
    )
    .expect("ic");
    let cfg = config(
        sc.domain.nx(),
        sc.domain.x_length(),
        stresslet::spectral::Scheme::Ark4,
        1e-3,
        sc.time.tol,
    );
    (SpectralStepper::new(model, cfg, &ic).expect("stepper"), sc)
}

fn corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

fn rms_dev(a: &[f64]) -> f64 {
    let n = a.len() as f64;
    let m = a.iter().sum::<f64>() / n;
    (a.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt()
}

#[test]
fn s1_from_noise_segregates_into_contracted_phi_domains() {
    let (mut st, sc) = stepper_for("s1", &["domain.n=256"]);
    let f1 = run_to(&mut st, 1.0);
    // t = 5 is before the singularity of this noise draw on 256 points (it comes near t ~ 5.5)
    let f_end = run_to(&mut st, 5.0);
    let (phi1, phi) = (&f1[2], &f_end[2]);
    // the pattern grew (about tenfold here) ...
    assert!(
        rms_dev(phi) > 5.0 * rms_dev(phi1),
        "rms phi {} -> {}",
        rms_dev(phi1),
        rms_dev(phi)
    );
    // ... into phi-rich domains that are contracted (strain anticorrelated with phi) ...
    let c = corr(phi, &f_end[0]);
    assert!(c < -0.95, "corr(phi, eps) = {c}");
    // ... at a wavelength in the linearly unstable band
    let model = sc.build_model().expect("model");
    let n = phi.len();
    let mut best = (0, 0.0);
    for m in 1..n / 2 {
        let q = 2.0 * std::f64::consts::PI * m as f64 / sc.domain.x_length();
        let (s, cc) = phi.iter().enumerate().fold((0.0, 0.0), |(s, cc), (j, v)| {
            let a = q * sc.domain.x_length() * j as f64 / n as f64;
            (s + v * a.sin(), cc + v * a.cos())
        });
        let p = s * s + cc * cc;
        if p > best.1 {
            best = (m, p);
        }
    }
    let q = 2.0 * std::f64::consts::PI * best.0 as f64 / sc.domain.x_length();
    let lam = linear::lambda_max(&*model, q);
    assert!(
        lam.re > 0.0 && lam.im == 0.0,
        "dominant mode n = {} has lambda {lam}",
        best.0
    );
}

#[test]
fn s3_s4_s5_decay_at_the_linear_rate_at_eta_1() {
    for scene in ["s3", "s4", "s5"] {
        let (mut st, sc) = stepper_for(scene, &["domain.n=128", "time.tol=1e-8"]);
        let model = sc.build_model().expect("model");
        let r = linear::analyse(
            &*model,
            &linear::box_modes(sc.domain.x_length(), sc.domain.nx() / 2),
        );
        assert_eq!(r.phase, stresslet::model::Phase::Damped, "{scene}");
        let slowest = r.lambda_fastest.re;
        assert!(slowest < 0.0);
        // least-squares slope of ln rms(phi) over t in [20, 40]
        let (mut ts, mut ls) = (vec![], vec![]);
        for i in 0..=40 {
            let t = 20.0 + 0.5 * i as f64;
            let f = run_to(&mut st, t);
            ts.push(t);
            ls.push(rms_dev(&f[2]).ln());
        }
        let n = ts.len() as f64;
        let (mt, ml) = (ts.iter().sum::<f64>() / n, ls.iter().sum::<f64>() / n);
        let slope = ts
            .iter()
            .zip(&ls)
            .map(|(t, l)| (t - mt) * (l - ml))
            .sum::<f64>()
            / ts.iter().map(|t| (t - mt).powi(2)).sum::<f64>();
        let rel = (slope - slowest).abs() / slowest.abs();
        eprintln!(
            "{scene}: decay rate {slope:.5} vs slowest Re lambda {slowest:.5} (rel {rel:.2e})"
        );
        assert!(rel < 0.02, "{scene}: decay {slope} vs {slowest}");
    }
}

#[test]
fn eta_zero_is_stiff_but_runs_and_matches_the_eta_to_zero_trend() {
    // S1 at eta = 0 is well posed (docs/model.md); the elastic term is then stiff (∝ q²) and sits in
    // the implicit part, so the adaptive ARK4 run completes with steps far above 1/(D k_max²).
    let solve = |eta: f64| {
        let (n, l) = (128, 35.0);
        let model = mixture(stresslet::model::MixtureParams { eta, ..s1() });
        let ic = modes_ic(&*model, n, l, &s1_modes());
        let mut st = SpectralStepper::new(
            model,
            config(n, l, stresslet::spectral::Scheme::Ark4, 1e-3, Some(1e-8)),
            &ic,
        )
        .expect("stepper");
        let f = run_to(&mut st, 1.0);
        (f[2].clone(), stresslet::model::Stepper::stats(&st).accepted)
    };
    let (phi0, steps0) = solve(0.0);
    let kmax = std::f64::consts::PI * 128.0 / 35.0;
    // an explicit scheme would need at least D k_max² t / 2 steps for the diffusion alone
    assert!(
        (steps0 as f64) < 0.5 * kmax * kmax,
        "eta = 0 took {steps0} steps"
    );
    let d = |eta: f64| rel_l2(&solve(eta).0, &phi0);
    let (d3, d2) = (d(1e-3), d(1e-2));
    eprintln!("|phi(eta) - phi(0)|: eta = 1e-3 -> {d3:.2e}, 1e-2 -> {d2:.2e}");
    // the eta -> 0+ limit is continuous and first order in eta
    assert!(d3 < d2 && (d2 / d3 - 10.0).abs() < 3.0, "{d3} {d2}");
}
