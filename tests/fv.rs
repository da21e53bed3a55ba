//! The finite-volume stepper: second-order convergence to the spectral solution (S1, S3, and
//! the S8 wall problem against the mirror construction), conservation in flux form,
//! positivity and no spurious oscillation at sharp fronts, η = 0.

use crate::util::*;
use stresslet::model::Status;

/// Relative RMS error of FV runs at n against a spectral reference at n_ref, at t_end.
fn fv_errors(base: &str, set: &[&str], ns: &[usize], n_ref: usize, t_end: f64) -> Vec<f64> {
    let t = format!("time.t_end={t_end}");
    let with = |extra: &[String]| {
        let mut v: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        v.push(t.clone());
        v.push("time.tol=1e-10".into());
        v.extend_from_slice(extra);
        v
    };
    let s_ref = {
        let v = with(&[format!("domain.n={n_ref}")]);
        scene(base, &v.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let mut reference = spectral_for(&s_ref);
    advance(&mut reference, t_end);
    ns.iter()
        .map(|&n| {
            let v = with(&[format!("domain.n={n}"), "space.method=\"fv\"".into()]);
            let sc = scene(base, &v.iter().map(String::as_str).collect::<Vec<_>>());
            let mut st = scene_stepper(&sc);
            let got = advance(&mut *st, t_end);
            let x = st.x().to_vec();
            // worst field, relative RMS
            (0..got.len())
                .map(|f| {
                    let want = spectral_at(&reference, f, &x);
                    let num: f64 = got[f].iter().zip(&want).map(|(a, b)| (a - b).powi(2)).sum();
                    let mean = want.iter().sum::<f64>() / want.len() as f64;
                    let den: f64 = want.iter().map(|b| (b - mean).powi(2)).sum();
                    (num / den).sqrt()
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Second order: over the whole ladder (each step halves Δx) the mean order is in
/// [1.8, 2.3], and no single step falls below 1.6 (limiters clip smooth extrema to first
/// order locally, which shows as a pre-asymptotic wobble).
fn assert_second_order(what: &str, e: &[f64]) {
    let mean = (e[0] / e[e.len() - 1]).log2() / (e.len() - 1) as f64;
    assert!(
        (1.8..2.3).contains(&mean),
        "{what}: errors {e:?}, mean order {mean:.3}"
    );
    for w in e.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 1.6, "{what}: errors {e:?}, order {order:.3}");
    }
}

#[test]
fn fv_converges_to_the_spectral_solution_at_second_order_on_s1() {
    let e = fv_errors(
        "s1_modes",
        &["blowup.enabled=false"],
        &[128, 256, 512],
        512,
        3.0,
    );
    assert_second_order("S1", &e);
    assert!(e[2] < 1e-3, "{e:?}");
}

#[test]
fn fv_converges_at_second_order_on_s3() {
    let set = [
        "initial.kind=\"modes\"",
        "initial.modes=[{field=\"phi\",n=3,amp=0.2,phase=0.0},{field=\"rho\",n=2,amp=0.1,phase=1.0}]",
    ];
    let e = fv_errors("s3", &set, &[128, 256, 512], 512, 10.0);
    assert_second_order("S3", &e);
}

#[test]
fn wall_problem_spectral_mirror_and_fv_agree_to_second_order() {
    // S8: the wetting wall seeds the pattern; both steppers have closed walls at x = 0, L
    let e = fv_errors("s8", &[], &[256, 512, 1024], 1024, 1.0);
    assert_second_order("S8 walls", &e);
    assert!(e[2] < 5e-4, "{e:?}");
    // S9: the stratified profile (species 2 at the wall, species 1 in the next layer)
    let e = fv_errors("s9", &[], &[256, 512, 1024], 1024, 1.0);
    assert_second_order("S9 walls", &e);
    assert!(e[2] < 1e-3, "{e:?}");
}

#[test]
fn fv_with_eta_zero_converges_and_matches_the_eta_to_zero_trend() {
    // (S1 at eta = 0 stays well posed until t ≈ 2.36, see the ill-posedness test)
    let e = fv_errors(
        "s1_modes",
        &["params.eta=0.0", "blowup.enabled=false"],
        &[128, 256, 512],
        512,
        2.0,
    );
    assert_second_order("S1 eta = 0", &e);
    let run = |eta: f64| {
        let sc = scene(
            "s1_modes",
            &[
                &format!("params.eta={eta}"),
                "space.method=\"fv\"",
                "domain.n=256",
                "time.t_end=2.0",
                "time.tol=1e-9",
                "blowup.enabled=false",
            ],
        );
        let mut st = scene_stepper(&sc);
        advance(&mut *st, 2.0)[2].clone()
    };
    let (p0, p3, p2) = (run(0.0), run(1e-3), run(1e-2));
    let (d3, d2) = (rel_l2(&p3, &p0), rel_l2(&p2, &p0));
    // for docs/accuracy.md (docs/scripts/regen.py reads it with --nocapture)
    eprintln!("fv eta -> 0: relative difference to eta = 0 at t = 2: eta = 1e-3 -> {d3:e}, 1e-2 -> {d2:e}");
    assert!(
        d3 < 1e-3 && d2 > 5.0 * d3,
        "continuous in eta: {d3:.2e} {d2:.2e}"
    );
}

#[test]
fn fv_conserves_mass_to_round_off_periodic_and_with_walls() {
    for boundary in ["periodic", "walls"] {
        let sc = scene(
            "s1_modes",
            &[
                "params.turnover=false",
                "space.method=\"fv\"",
                "domain.n=256",
                &format!("domain.boundary=\"{boundary}\""),
                "time.t_end=3.0",
                "blowup.enabled=false",
            ],
        );
        let mut st = scene_stepper(&sc);
        let m0 = st.integrals();
        let mut steps = 0;
        while st.t() < 3.0 {
            st.step(3.0).expect("step");
            steps += 1;
        }
        let m1 = st.integrals();
        assert!(steps > 50);
        for f in 1..3 {
            let drift = (m1[f] - m0[f]).abs() / m0[f].abs().max(1.0);
            assert!(drift < 1e-12, "{boundary}: field {f} drift {drift:.2e}");
        }
        assert!(m1[0].abs() < 1e-11, "{boundary}: ∫eps = {}", m1[0]);
    }
}

/// Species ρ1 = ρ + φ, ρ2 = ρ − φ and their count of local extrema (ignoring round-off steps).
fn species_stats(fields: &[Vec<f64>]) -> (f64, usize) {
    let mut min = f64::INFINITY;
    let mut extrema = 0;
    for sign in [1.0, -1.0] {
        let s: Vec<f64> = fields[1]
            .iter()
            .zip(&fields[2])
            .map(|(r, p)| r + sign * p)
            .collect();
        min = min.min(s.iter().copied().fold(f64::INFINITY, f64::min));
        let scale = s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let d: Vec<f64> = s
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| d.abs() > 1e-6 * scale)
            .collect();
        extrema = extrema.max(d.windows(2).filter(|w| w[0] * w[1] < 0.0).count());
    }
    (min, extrema)
}

#[test]
fn sharp_fronts_at_small_diffusion_stay_positive_and_oscillation_free_in_fv() {
    // D = 1e-3, a pure-species domain with fronts 0.1 wide (rho1 = 0 outside, rho2 = 0 inside),
    // in a stable elastic regime: the spectral representation rings, the FV one does not
    let set = [
        "params.D=0.001",
        "params.B=100.0",
        "params.zeta_avg=1.0",
        "params.zeta_rel=1.0",
        "params.k4=1.0",
        "params.chi1=1.0",
        "params.chi2=0.0",
        "params.chi3=0.0",
        "initial.kind=\"tanh_domain\"",
        "initial.width=5.0",
        "initial.front=0.1",
        "initial.amp=1.0",
        "domain.n=512",
        "time.t_end=2.0",
        "blowup.enabled=false",
    ];
    let mut fv_set = set.to_vec();
    fv_set.push("space.method=\"fv\"");
    let sc = scene("s3", &fv_set);
    let mut st = scene_stepper(&sc);
    let (mut fv_min, mut fv_extrema) = (f64::INFINITY, 0);
    for k in 1..=20 {
        let f = advance(&mut *st, 0.1 * k as f64);
        let (min, extrema) = species_stats(&f);
        assert!(min >= -1e-12, "t = {}: species min {min}", st.t());
        assert!(extrema <= 8, "t = {}: {extrema} local extrema", st.t());
        fv_min = fv_min.min(min);
        fv_extrema = fv_extrema.max(extrema);
    }
    // the spectral stepper on the same grid: Gibbs ringing, negative species
    let sc = scene("s3", &set);
    let mut sp = scene_stepper(&sc);
    let f = advance(&mut *sp, 0.2);
    let (min, extrema) = species_stats(&f);
    // for docs/accuracy.md (docs/scripts/regen.py reads it with --nocapture)
    eprintln!(
        "sharp fronts: fv to t = 2: species min {fv_min:e}, at most {fv_extrema} extrema; spectral at t = 0.2: species min {min}, {extrema} extrema"
    );
    assert!(
        min < -1e-3 && extrema > 100,
        "spectral: min {min}, {extrema} extrema"
    );
}

#[test]
fn s1_at_eta_zero_turns_locally_ill_posed_near_t_2_36_and_the_run_says_so() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (k, (method, n)) in [("spectral", 256), ("spectral", 512), ("fv", 512)]
        .into_iter()
        .enumerate()
    {
        let sc = scene(
            "s1_modes",
            &[
                "params.eta=0.0",
                &format!("space.method=\"{method}\""),
                &format!("domain.n={n}"),
                "time.t_end=3.0",
            ],
        );
        let s = stresslet::run::prepare(sc, false)
            .expect("the homogeneous state is well posed at eta = 0")
            .execute(stresslet::run::RunOptions::new(
                dir.path().join(format!("r{k}")),
            ))
            .expect("run");
        assert_eq!(s.status, Status::IllPosed, "{method} {n}: {:?}", s.reason);
        assert!(
            (2.3..2.45).contains(&s.t_final),
            "{method} {n}: t = {}",
            s.t_final
        );
        let x = s.reports["locally_ill_posed"]["x"].as_f64().expect("x");
        assert!((x - 0.6).abs() < 0.2, "at x = {x}");
    }
    // allowed: the run goes on and reports where it lost well-posedness
    let sc = scene(
        "s1_modes",
        &[
            "params.eta=0.0",
            "time.t_end=2.5",
            "blowup.enabled=false",
            "domain.n=256",
        ],
    );
    let s = stresslet::run::prepare(sc, true)
        .expect("prepare")
        .execute(stresslet::run::RunOptions::new(dir.path().join("allowed")))
        .expect("run");
    assert_eq!(s.status, Status::Completed);
    assert!(s.reports.contains_key("locally_ill_posed"));
}

#[test]
fn s3_at_eta_zero_with_the_papers_upwind_scheme_breaks_down_sooner_on_finer_grids() {
    // docs/model.md: S3 at eta = 0 is ill posed. With the paper's procedure (first-order upwind,
    // dx = 0.2, here from a smooth single mode) the run loses resolution, and it does so sooner
    // when dx is halved (grid-scale growth rates rise as 1/dx²); at eta = 1 the same runs
    // agree between the grids
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |eta: f64, n: usize, k: usize| {
        let sc = scene(
            "s3",
            &[
                &format!("params.eta={eta}"),
                "space.method=\"fv\"",
                "space.limiter=\"upwind\"",
                &format!("domain.n={n}"),
                "time.scheme=\"sbdf2\"",
                "time.dt=0.001",
                "time.t_end=10.0",
                "output.every=1.0",
                "initial.kind=\"modes\"",
                "initial.modes=[{field=\"phi\",n=3,amp=0.2,phase=0.0}]",
            ],
        );
        if eta == 0.0 {
            assert!(
                stresslet::run::prepare(sc.clone(), false).is_err(),
                "refused unless allowed"
            );
        }
        stresslet::run::prepare(sc, true)
            .expect("allowed")
            .execute(stresslet::run::RunOptions::new(
                dir.path().join(format!("r{k}")),
            ))
            .expect("run")
    };
    let (a, b) = (run(0.0, 176, 0), run(0.0, 350, 1));
    for s in [&a, &b] {
        assert_eq!(s.status, Status::Unresolved, "{:?}", s.reason);
        assert!(s
            .reason
            .as_deref()
            .unwrap_or("")
            .contains("lost resolution"));
        assert!(s.reports.contains_key("locally_ill_posed"));
    }
    assert!(
        b.t_final < 0.7 * a.t_final,
        "dx = 0.2: {}, dx = 0.1: {}",
        a.t_final,
        b.t_final
    );
    let (c, d) = (run(1.0, 176, 2), run(1.0, 350, 3));
    assert_eq!(c.status, Status::Completed);
    assert_eq!(d.status, Status::Completed);
    // for docs/accuracy.md (docs/scripts/regen.py reads it with --nocapture)
    eprintln!(
        "paper procedure, one mode: eta = 0 loses resolution at t = {} (dx = 0.2) and {} (dx = 0.1); eta = 1: phi_max {} and {}",
        a.t_final, b.t_final, c.last_state["phi_max"], d.last_state["phi_max"]
    );
    assert!(
        (c.last_state["phi_max"] - d.last_state["phi_max"]).abs() < 0.02 * d.last_state["phi_max"],
        "{} vs {}",
        c.last_state["phi_max"],
        d.last_state["phi_max"]
    );
}
