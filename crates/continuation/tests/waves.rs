//! The continuation's waves are the stepper's solutions: the Hopf branch starts at the linear
//! threshold with the linear frequency, a computed wave translates rigidly at its computed
//! speed under the IMEX stepper, and perturbations along the leading eigenvector grow (or
//! decay) at the computed eigenvalue.
#![allow(clippy::unwrap_used)]

use num_complex::Complex64 as C;
use std::sync::Arc;
use stresslet_continuation::{continue_branch, hopf, Branch, Settings, Start, System};
use stresslet_model::{linear, Model, Stepper};
use stresslet_spectral::{Scheme, SpectralConfig, SpectralStepper};

const N: usize = 64;

/// `scene`'s model at ζ_avg = p.
fn scene_model(scene: &str, p: f64) -> Result<Arc<dyn Model>, String> {
    stresslet_scene::load(scene, &[format!("params.zeta_avg={p:?}")])
        .and_then(|s| s.build_model())
        .map_err(|e| e.to_string())
}

fn model_at(p: f64) -> Result<Arc<dyn Model>, String> {
    scene_model("travelling", p)
}

fn system() -> System {
    let (l, _, _) = stresslet_scene::load("travelling", &[])
        .unwrap()
        .domain
        .as_line()
        .unwrap();
    System::new(N, l, 2.0, 3.4, Box::new(model_at)).unwrap()
}

/// The mode-5 travelling-wave branch of the `travelling` scene (B = 4, η = 1) from its Hopf
/// point at ζ_avg ≈ 3.4885.
fn branch(sys: &mut System, ds: f64, points: usize) -> Branch {
    let h = hopf::find(sys, 3.4, 4.0, Some(5)).unwrap();
    // the stepper below runs on the same 64 points, so the waves need only be solutions of
    // this discretisation, not resolved ones: a looser tail lets the branch reach ζ_avg ≈ 3.5
    let s = Settings {
        ds,
        max_points: points,
        tail_max: 1e-3,
        ..Settings::default()
    };
    continue_branch(sys, Start::Hopf(h), 4.0, &s, &mut |_, _| {}).unwrap()
}

#[test]
fn the_hopf_branch_starts_at_the_linear_threshold_with_the_linear_frequency() {
    let mut sys = system();
    let b = branch(&mut sys, 1e-5, 2);
    let h = b.hopf.clone().unwrap();
    let k = sys.k[5];
    let model = model_at(h.p).unwrap();
    let lam = linear::lambda_max(model.as_ref(), k);
    assert!(lam.re.abs() < 1e-12, "Re λ at the Hopf point: {:e}", lam.re);
    let first = &b.points[0];
    let omega = first.c.abs() * k;
    eprintln!(
        "hopf: p* = {:.12}, first wave at p = {:.12} (amplitude {:.2e}); |c| k = {:.12}, Im λ = {:.12}",
        h.p, first.p, first.amplitude, omega, lam.im.abs()
    );
    assert!(
        (first.p - h.p).abs() < 1e-6,
        "p {} against {}",
        first.p,
        h.p
    );
    assert!(
        (omega - lam.im.abs()).abs() < 1e-6,
        "frequency {omega} against Im λ {}",
        lam.im
    );
    assert_eq!(first.mode, 5);
    // the neutral directions are the conserved mean strain and the translation
    let names: Vec<&str> = first
        .stability
        .neutral
        .iter()
        .map(|n| n.1.as_str())
        .collect();
    assert_eq!(names, ["conserved mean of eps", "translation"]);
    assert!(first.stability.neutral[1].0.norm() < 1e-6);
}

/// An adaptive ARK4 stepper (tolerance `tol`) on the same grid at ζ_avg = `p`, from the packed
/// state `x`.
fn stepper(sys: &System, p: f64, x: &[f64], tol: f64) -> SpectralStepper {
    let cfg = SpectralConfig::new(sys.n, sys.l, Scheme::Ark4, 1e-3, Some(tol));
    SpectralStepper::new(model_at(p).unwrap(), cfg, &sys.to_grid(x)).unwrap()
}

/// The packed state of a running stepper.
fn state(sys: &System, st: &mut SpectralStepper) -> Vec<f64> {
    let mut u = vec![];
    st.fields_into(&mut u);
    sys.from_grid(&u)
}

/// `x` translated by `s` (U(x − s)).
fn shifted(sys: &System, x: &[f64], s: f64) -> Vec<f64> {
    stresslet_continuation::orbit::unshift(sys, x, -s)
}

fn run_to(st: &mut SpectralStepper, t: f64) {
    while st.t() < t {
        st.step(t).unwrap();
    }
}

#[test]
fn a_computed_wave_translates_rigidly_at_its_speed() {
    let mut sys = system();
    let b = branch(&mut sys, 1e-3, 12);
    let pt = b.points.iter().find(|p| p.amplitude > 0.1).unwrap();
    let mut st = stepper(&sys, pt.p, &pt.x, 1e-10);
    let period = pt.period(sys.l).unwrap();
    let t_end = 5.0 * period;
    run_to(&mut st, t_end);
    let got = state(&sys, &mut st);
    let want = shifted(&sys, &pt.x, pt.c * t_end);
    let err = got
        .iter()
        .zip(&want)
        .fold(0.0_f64, |a, (g, w)| a.max((g - w).abs()));
    let size = want.iter().fold(0.0_f64, |a, w| a.max(w.abs()));
    eprintln!(
        "rigid translation: ζ_avg = {:.6}, c = {:.8}, amplitude {:.3}, 5 periods (t = {t_end:.2}): max error {err:.2e} of {size:.2}",
        pt.p, pt.c, pt.amplitude
    );
    assert!(
        err < 1e-7 * size.max(1.0),
        "the wave moved away from U(x − ct): {err:e}"
    );
    // and a wrong speed would not do: 0.1 % off is far outside that error
    let off = shifted(&sys, &pt.x, 1.001 * pt.c * t_end);
    let err_off = got
        .iter()
        .zip(&off)
        .fold(0.0_f64, |a, (g, w)| a.max((g - w).abs()));
    assert!(err_off > 100.0 * err);
}

/// The complex amplitude `a` of `dev ≈ Re(a w) + b ∂xU` by least squares over the packed reals.
fn project(dev: &[f64], w: &[C], d: &[f64]) -> C {
    let (wr, wi): (Vec<f64>, Vec<f64>) = w.iter().map(|z| (z.re, -z.im)).unzip();
    // Re(a w) = a_r Re w − a_i Im w
    let basis = [wr, wi, d.to_vec()];
    let g: Vec<Vec<f64>> = basis
        .iter()
        .map(|u| {
            basis
                .iter()
                .map(|v| u.iter().zip(v).map(|(a, b)| a * b).sum())
                .collect()
        })
        .collect();
    let r: Vec<f64> = basis
        .iter()
        .map(|u| u.iter().zip(dev).map(|(a, b)| a * b).sum())
        .collect();
    let s = stresslet_continuation::dense::solve(&g, &r).unwrap();
    C::new(s[0], s[1])
}

fn lam_im(pt: &stresslet_continuation::Point) -> f64 {
    pt.stability.leading_eigenvalue().map_or(0.0, |l| l.im)
}

/// Perturbs the wave along its leading eigenvector and measures the growth rate of that
/// component in the co-moving frame over `t`.
fn measured_rate(sys: &System, pt: &stresslet_continuation::Point, t: f64) -> (C, f64) {
    let w = &pt.stability.leading;
    let delta = 1e-6 / w.iter().map(|z| z.re.abs()).fold(0.0, f64::max);
    let x0: Vec<f64> = pt.x.iter().zip(w).map(|(a, z)| a + delta * z.re).collect();
    let mut st = stepper(sys, pt.p, &x0, 1e-11);
    let d = sys.derivative(&pt.x);
    // sampled finely enough (a tenth of a turn) to unwrap the phase
    let steps = ((t * lam_im(pt).abs() / 0.6).ceil() as usize).max(2);
    let mut amps = vec![];
    for i in 0..=steps {
        let ti = t * i as f64 / steps as f64;
        run_to(&mut st, ti);
        let back = shifted(sys, &state(sys, &mut st), -pt.c * ti);
        let dev: Vec<f64> = back.iter().zip(&pt.x).map(|(a, b)| a - b).collect();
        amps.push(project(&dev, w, &d));
    }
    let last = amps[steps];
    let rate = (last.norm() / amps[0].norm()).ln() / t;
    let turn: f64 = amps.windows(2).map(|a| (a[1] / a[0]).arg()).sum();
    (C::new(rate, turn / t), last.norm() / amps[0].norm())
}

#[test]
fn perturbations_grow_at_the_computed_eigenvalue() {
    let mut sys = system();
    let b = branch(&mut sys, 1e-3, 12);
    // an unstable wave past the stable window (its leading eigenvalue a sideband of mode 6)
    let pt = b
        .points
        .iter()
        .rev()
        .find(|p| !p.stability.stable())
        .unwrap();
    let lam = pt.stability.leading_eigenvalue().unwrap();
    let t = (3.0 / lam.re).min(300.0);
    let (got, ratio) = measured_rate(&sys, pt, t);
    eprintln!(
        "unstable wave: ζ_avg = {:.6}, computed λ = {:.6e}{:+.6e}i (mode {}), run: {:.6e}{:+.6e}i over t = {t:.1} (×{ratio:.2})",
        pt.p, lam.re, lam.im, pt.stability.modes[0], got.re, got.im
    );
    assert!(
        (got.re - lam.re).abs() < 0.02 * lam.re.abs(),
        "rate {} against {}",
        got.re,
        lam.re
    );
    assert!((got.im.abs() - lam.im.abs()).abs() < 0.02 * lam.im.abs().max(1e-3));
}

#[test]
fn a_stable_wave_decays_at_the_computed_eigenvalue() {
    let mut sys = system();
    let b = branch(&mut sys, 1e-3, 14);
    let Some(pt) = b.points.iter().find(|p| p.stability.stable()) else {
        panic!(
            "no stable wave on the branch: {:?}",
            b.points
                .iter()
                .map(|p| (p.p, p.stability.unstable))
                .collect::<Vec<_>>()
        )
    };
    let lam = pt.stability.leading_eigenvalue().unwrap();
    assert!(lam.re < 0.0);
    let t = (1.5 / lam.re.abs()).min(600.0);
    let (got, ratio) = measured_rate(&sys, pt, t);
    eprintln!(
        "stable wave: ζ_avg = {:.6}, computed λ = {:.6e}{:+.6e}i, run: {:.6e}{:+.6e}i over t = {t:.1} (×{ratio:.3})",
        pt.p, lam.re, lam.im, got.re, got.im
    );
    assert!(ratio < 1.0);
    assert!(
        (got.re - lam.re).abs() < 0.03 * lam.re.abs(),
        "rate {} against {}",
        got.re,
        lam.re
    );
}

/// S1's mixture (B = 10) at ζ_avg ≈ 0.3: the homogeneous state loses stability to box mode 1
/// through a real eigenvalue, a stationary bifurcation.
fn s1_model(p: f64) -> Result<Arc<dyn Model>, String> {
    scene_model("s1", p)
}

#[test]
fn a_steady_pattern_is_the_same_solver_with_zero_speed() {
    let (l, _, _) = stresslet_scene::load("s1", &[])
        .unwrap()
        .domain
        .as_line()
        .unwrap();
    let mut sys = System::new(N, l, 2.0, 0.2, Box::new(s1_model)).unwrap();
    let h = hopf::find_onset(&sys, 0.2, 0.4, Some(1), hopf::Onset::Stationary).unwrap();
    let lam = linear::lambda_max(s1_model(h.p).unwrap().as_ref(), sys.k[1]);
    assert!(
        lam.re.abs() < 1e-12 && lam.im == 0.0,
        "λ at the stationary point: {lam}"
    );
    assert_eq!((h.omega, h.c), (0.0, 0.0));
    // a Hopf search over the same range finds nothing: the onset is stationary
    assert!(hopf::find(&sys, 0.2, 0.4, Some(1)).is_err());
    let s = Settings {
        ds: 1e-3,
        max_points: 3,
        ..Settings::default()
    };
    let b = continue_branch(&mut sys, Start::Hopf(h.clone()), 0.4, &s, &mut |_, _| {}).unwrap();
    let pts = &b.points;
    // c is an unknown of the solve, and stays zero: the pattern is mirror-symmetric
    assert!(
        pts.iter().all(|pt| pt.c.abs() < 1e-10),
        "{:?}",
        pts.iter().map(|p| p.c).collect::<Vec<_>>()
    );
    // a pitchfork: p − p* grows as the amplitude squared
    let bend: Vec<f64> = pts
        .iter()
        .map(|pt| (pt.p - h.p) / pt.amplitude.powi(2))
        .collect();
    eprintln!(
        "steady branch: p* = {:.12}; points at p − p* = {:?}, amplitudes {:?}, (p − p*)/a² = {bend:?}, c = {:?}; stable {:?}, leading eigenvalues {:?}",
        h.p,
        pts.iter().map(|pt| pt.p - h.p).collect::<Vec<_>>(),
        pts.iter().map(|pt| pt.amplitude).collect::<Vec<_>>(),
        pts.iter().map(|pt| pt.c).collect::<Vec<_>>(),
        pts.iter().map(|pt| pt.stability.stable()).collect::<Vec<_>>(),
        pts.iter().map(|pt| pt.stability.eigenvalues[0]).collect::<Vec<_>>(),
    );
    assert!(((bend[1] - bend[0]) / bend[0]).abs() < 0.01, "{bend:?}");
    // exchange of stability: the branch is stable where it bifurcates to the unstable side of
    // the homogeneous state (supercritical), unstable otherwise
    let supercritical = pts[0].p > h.p;
    assert_eq!(pts[0].stability.stable(), supercritical);
    // a steady solution of the stepper: the adaptive ARK4 run from it stays put
    let pt = &pts[1];
    let cfg = SpectralConfig::new(sys.n, sys.l, Scheme::Ark4, 1e-3, Some(1e-10));
    let mut st = SpectralStepper::new(s1_model(pt.p).unwrap(), cfg, &sys.to_grid(&pt.x)).unwrap();
    run_to(&mut st, 50.0);
    let moved = state(&sys, &mut st)
        .iter()
        .zip(&pt.x)
        .fold(0.0f64, |a, (u, v)| a.max((u - v).abs()));
    eprintln!(
        "steady pattern after t = 50: moved {moved:.1e} (amplitude {:.3e})",
        pt.amplitude
    );
    assert!(moved < 1e-8, "{moved:e}");
}
