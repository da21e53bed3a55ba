//! A swap (standing oscillation) as a periodic orbit: Newton–Krylov shooting from a run's late
//! state converges to an orbit whose period is the run's, with the neutral multipliers of the
//! time shift and the translation. A modulated wave as a relative periodic orbit: the same from
//! a run that ends on one, period and shift the run's recurrence.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;
use stresslet_continuation::orbit::{self, OrbitSettings};
use stresslet_continuation::System;
use stresslet_model::{Model, Stepper};
use stresslet_spectral::{Scheme, SpectralConfig, SpectralStepper};

const SCENE: &str = "swap_exponential";
const N: usize = 128;

fn model_at(p: f64) -> Result<Arc<dyn Model>, String> {
    stresslet_scene::load(
        SCENE,
        &[
            format!("params.zeta_avg={p:?}"),
            "domain.adaptive=false".into(),
        ],
    )
    .and_then(|s| s.build_model())
    .map_err(|e| e.to_string())
}

#[test]
fn a_swap_is_a_periodic_orbit_with_the_period_of_its_run() {
    let scene = stresslet_scene::load(
        SCENE,
        &["domain.adaptive=false".into(), format!("domain.n={N}")],
    )
    .unwrap();
    let (l, _, _) = scene.domain.as_line().unwrap();
    let model = scene.build_model().unwrap();
    let names = model.field_names().to_vec();
    let ic = stresslet_scene::initial_fields(
        &scene.initial,
        &names,
        &model.steady_state(),
        &scene.grid(),
    )
    .unwrap();
    let cfg = SpectralConfig::new(N, l, Scheme::Ark4, 1e-3, Some(1e-9));
    let mut st = SpectralStepper::new(model, cfg, &ic).unwrap();
    let mut sys = System::new(N, l, 2.0, 3.55, Box::new(model_at)).unwrap();
    // the run: to t = 300, then the times its last density's mode-6 coefficient crosses zero upwards
    let (f, m) = (sys.nf - 1, 6);
    let t_settle = 300.0;
    while st.t() < t_settle {
        st.step(t_settle).unwrap();
    }
    let mut crossings = vec![];
    let mut prev = (st.t(), st.coefficients(f)[m].re);
    while crossings.len() < 12 {
        st.step(f64::INFINITY).unwrap();
        let now = (st.t(), st.coefficients(f)[m].re);
        if prev.1 < 0.0 && now.1 >= 0.0 {
            crossings.push(prev.0 + (now.0 - prev.0) * prev.1 / (prev.1 - now.1));
        }
        prev = now;
    }
    let gaps: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let run_period = gaps.iter().sum::<f64>() / gaps.len() as f64;
    let spread = gaps
        .iter()
        .fold(0.0_f64, |a, g| a.max((g - run_period).abs()));
    let mut u = vec![];
    st.fields_into(&mut u);
    let x = sys.from_grid(&u);
    let s = OrbitSettings::default();
    let t0 = std::time::Instant::now();
    let orbit = orbit::solve_orbit(&mut sys, &x, run_period, 0.0, 3.55, &s).unwrap();
    let fl = orbit::floquet(&mut sys, &orbit, &s, 6).unwrap();
    eprintln!(
        "swap orbit: run period {run_period:.8} (spread {spread:.1e} over {} periods), shooting T = {:.8}, shift {:.1e}, residual {:.1e}, {} Newton iterations, {} integrations, {:.1} s; amplitude {:.4}; multipliers {:?}, neutral {:?}",
        gaps.len(), orbit.period, orbit.shift, orbit.residual, orbit.iters, orbit.integrations, t0.elapsed().as_secs_f64(), orbit.amplitude,
        fl.multipliers.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>(), fl.neutral
    );
    assert!(
        (orbit.period - run_period).abs() < 1e-6 * run_period,
        "T {} against the run's {run_period}",
        orbit.period
    );
    // the run converges to it: it is stable, with the time shift and the translation neutral
    assert_eq!(fl.unstable, 0, "{:?}", fl.multipliers);
    assert!(fl.multipliers[0].norm() < 1.0);
    assert_eq!(fl.neutral.len(), 2, "{:?}", fl.neutral);
    assert!(fl.neutral.iter().all(|(mu, _)| (mu - 1.0).norm() < 1e-5));
    // Newton from a poorer guess: 3 % off in period, the state a quarter period later
    let mut st2 = st;
    let t_q = st2.t() + 0.25 * run_period;
    while st2.t() < t_q {
        st2.step(t_q).unwrap();
    }
    st2.fields_into(&mut u);
    let x2 = sys.from_grid(&u);
    let again = orbit::solve_orbit(&mut sys, &x2, 1.03 * run_period, 0.0, 3.55, &s).unwrap();
    eprintln!(
        "from a 3 % wrong period: T = {:.8} after {} Newton iterations",
        again.period, again.iters
    );
    assert!(again.iters >= 2);
    assert!((again.period - orbit.period).abs() < 1e-7 * run_period);
}

#[test]
fn the_standing_branch_starts_at_the_hopf_point_with_the_linear_period() {
    let model = |p: f64| -> Result<Arc<dyn Model>, String> {
        stresslet_scene::load("travelling", &[format!("params.zeta_avg={p:?}")])
            .and_then(|s| s.build_model())
            .map_err(|e| e.to_string())
    };
    let (l, _, _) = stresslet_scene::load("travelling", &[])
        .unwrap()
        .domain
        .as_line()
        .unwrap();
    let mut sys = System::new(64, l, 2.0, 3.4, Box::new(model)).unwrap();
    let h = stresslet_continuation::hopf::find(&sys, 3.4, 4.0, Some(5)).unwrap();
    let s = OrbitSettings::default();
    // amplitude 2e-4: the linear guess is off by O(a²) ≈ 4e-8, so Newton must correct it
    let (o, secant) = orbit::orbit_from_hopf(&mut sys, &h, 2e-4, &s).unwrap();
    assert!(o.iters >= 1, "the guess was already an orbit");
    let linear = 2.0 * std::f64::consts::PI / h.omega;
    eprintln!(
        "standing branch: p* = {:.12}, first orbit at p = {:.12} (amplitude {:.2e}, {} Newton iterations), period {:.10} against 2π/Im λ = {:.10}, shift {:.1e}",
        h.p, o.p, o.amplitude, o.iters, o.period, linear, o.shift
    );
    assert!((o.p - h.p).abs() < 1e-6);
    assert!(
        (o.period - linear).abs() < 1e-6 * linear,
        "{} against {linear}",
        o.period
    );
    // a standing oscillation: no drift, and mode 5 with its mirror image (a cosine, not a wave)
    assert!(o.shift.abs() < 1e-8);
    assert_eq!(sys.carrier(&o.x, sys.nf - 1), 5);
    // the secant points along the branch (the amplitude grows)
    assert!(secant.iter().map(|v| v * v).sum::<f64>().sqrt() > 0.0);
}

/// The linear-law `travelling` scene at ζ_avg = 3.5 ends on a modulated mode-5 wave: a
/// relative periodic orbit `U(x, t + T) = U(x − s, t)`. Its run's modulation period (the
/// sidebands' turn in the carrier's frame) is five times the orbit's own: with sidebands 4 and
/// 6, the state repeats after a fifth of it, shifted by the drift ± L/5.
#[test]
fn a_modulated_wave_is_a_relative_periodic_orbit_with_the_recurrence_of_its_run() {
    const P: f64 = 3.5;
    let model = |p: f64| -> Result<Arc<dyn Model>, String> {
        stresslet_scene::load("travelling", &[format!("params.zeta_avg={p:?}")])
            .and_then(|s| s.build_model())
            .map_err(|e| e.to_string())
    };
    let scene = stresslet_scene::load("travelling", &[format!("domain.n={N}")]).unwrap();
    let (l, _, _) = scene.domain.as_line().unwrap();
    let m = scene.build_model().unwrap();
    let names = m.field_names().to_vec();
    let ic =
        stresslet_scene::initial_fields(&scene.initial, &names, &m.steady_state(), &scene.grid())
            .unwrap();
    let mut sys = System::new(N, l, 2.0, P, Box::new(model)).unwrap();
    let f = sys.nf - 1;
    // the run: the scene's tolerance to t = 12000 (the slowest transient, a counter-propagating
    // wave, decays at 8e-4, by e⁻⁹ over the last 11000: the time phase of a nearly rigid wave
    // is fixed only by its small modulation, so the run's recurrence time is as good as its
    // distance from the orbit), its last density kept every 1.0 over the last 2000 for the
    // sweep classifier
    let cfg = SpectralConfig::new(N, l, Scheme::Ark4, 1e-3, Some(1e-6));
    let mut st = SpectralStepper::new(m.clone(), cfg, &ic).unwrap();
    let (t_settle, keep) = (12000.0, 2000.0);
    let (mut times, mut snaps, mut u) = (vec![], vec![], vec![]);
    let mut next = t_settle - keep;
    while st.t() < t_settle {
        st.step(next.min(t_settle)).unwrap();
        if st.t() >= next {
            st.fields_into(&mut u);
            times.push(st.t());
            snaps.push(u[f].clone());
            next += 1.0;
        }
    }
    let c = stresslet_sweep::classify(&times, &snaps, l, stresslet_model::Status::Completed, None);
    assert_eq!(c.class, stresslet_model::Class::Modulated, "{c:?}");
    assert_eq!(c.mode, 5);
    st.fields_into(&mut u);
    let x0 = sys.from_grid(&u);
    let s = OrbitSettings::default();
    let t0 = std::time::Instant::now();
    let modulation = std::f64::consts::TAU / c.modulation_frequency;
    let (period, shift, q) =
        orbit::shortest_period(&sys, &x0, modulation, P, s.dt, c.mode).unwrap();
    assert_eq!(
        q, 5,
        "the orbit's period is a fifth of the modulation period {modulation}"
    );
    let orbit = orbit::solve_orbit(&mut sys, &x0, period, shift, P, &s).unwrap();
    let fl = orbit::floquet(&mut sys, &orbit, &s, 6).unwrap();
    let solve_s = t0.elapsed().as_secs_f64();
    // the run's recurrence: from its state at t = 12000, with the adaptive stepper at 1e-10,
    // the distance min_s ‖S₋ₛU(τ) − U(0)‖ sampled every 0.05 around the orbit's period, its
    // minimum by a parabola through d² (smooth there)
    let cfg = SpectralConfig::new(N, l, Scheme::Ark4, 1e-3, Some(1e-10));
    let mut rec = SpectralStepper::new(m, cfg, &u).unwrap();
    let h = 0.05;
    let mut samples = vec![];
    let mut target = (0.9 * orbit.period / h).floor() * h;
    while rec.t() < target {
        rec.step(target).unwrap();
    }
    while target < 1.1 * orbit.period {
        while rec.t() < target {
            rec.step(target).unwrap();
        }
        rec.fields_into(&mut u);
        let (sh, d) = orbit::best_shift(&sys, &x0, &sys.from_grid(&u));
        samples.push((target, sh, d));
        target += h;
    }
    let j = (1..samples.len() - 1)
        .min_by(|&a, &b| samples[a].2.total_cmp(&samples[b].2))
        .unwrap();
    let (d0, d1, d2) = (
        samples[j - 1].2.powi(2),
        samples[j].2.powi(2),
        samples[j + 1].2.powi(2),
    );
    let tau = samples[j].0 + 0.5 * h * (d0 - d2) / (d0 - 2.0 * d1 + d2);
    let wrap = |a: f64| a - l * (a / l).round();
    // the distance of the run from the orbit at t = 12000 (at its best time and space phase)
    let on = (0..)
        .map(|i| i as f64 * 0.02 * orbit.period)
        .take(50)
        .map(|dt| {
            let (y, _) = orbit::flow_map(&sys, P, &orbit.x, dt, s.dt, false).unwrap();
            orbit::best_shift(&sys, &x0, &y).1
        })
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "modulated wave: modulation period {modulation:.6} = {q} × orbit period; orbit T = {:.8}, shift {:.6}, drift {:.6} (run's speed {:.6}), residual {:.1e}, {} Newton iterations, {:.1} s; run's recurrence τ = {tau:.8} at shift {:.6} (distance {:.2e}); run within {on:.1e} of the orbit's path; multipliers {:?}, neutral {:?}",
        orbit.period, orbit.shift, orbit.drift, c.speed, orbit.residual, orbit.iters, solve_s,
        samples[j].1, samples[j].2,
        fl.multipliers.iter().map(|z| (z.re, z.im, z.norm())).collect::<Vec<_>>(), fl.neutral
    );
    assert!(
        (tau - orbit.period).abs() < 1e-4 * orbit.period,
        "T {} against the run's recurrence {tau}",
        orbit.period
    );
    assert!(wrap(samples[j].1 - orbit.shift).abs() < 1e-3 * l);
    // the drift is the carrier's speed in the run
    assert!(
        (orbit.drift - c.speed).abs() < 1e-3 * c.speed.abs(),
        "{} against {}",
        orbit.drift,
        c.speed
    );
    // the run converges to it: no multiplier outside the unit circle, the two neutral ones
    assert_eq!(fl.unstable, 0, "{:?}", fl.multipliers);
    assert_eq!(fl.neutral.len(), 2, "{:?}", fl.neutral);
    assert!(fl.neutral.iter().all(|(mu, _)| (mu - 1.0).norm() < 1e-5));
}
