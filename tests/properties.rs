//! Property tests (proptest) of the discretised model over random parameters and initial
//! states: with turnover off the masses are invariant; the equations are symmetric under
//! x → −x (ε, ρ, φ are scalars: u → −u and ∂x → −∂x leave ε = ∂x u unchanged) and under
//! translations. Both steppers, fixed steps (so the step sequence cannot differ).

use proptest::prelude::*;
use std::sync::Arc;
use stresslet::fv::{FvConfig, FvStepper};
use stresslet::model::{Mixture, MixtureParams, Model, Stepper};
use stresslet::spectral::{Scheme, SpectralConfig, SpectralStepper};

const N: usize = 64;
const L: f64 = 20.0;

fn params() -> impl Strategy<Value = MixtureParams> {
    (
        4.0..12.0f64,
        0.5..4.0f64,
        0.0..3.0f64,
        0.0..2.0f64,
        0.0..2.0f64,
        0.5..2.0f64,
        any::<bool>(),
    )
        .prop_map(|(b, za, zr, k3, k4, eta, turnover)| MixtureParams {
            B: b,
            zeta_avg: za,
            zeta_rel: zr,
            k3,
            k4,
            eta,
            turnover,
            ..MixtureParams::default()
        })
}

/// Up to four modes on each field (ε with zero mean), amplitudes ≤ 0.03.
fn perturbation() -> impl Strategy<Value = Vec<(usize, usize, f64, f64)>> {
    proptest::collection::vec((0..3usize, 1..5usize, -0.03..0.03f64, 0.0..6.3f64), 1..8)
}

fn initial(model: &dyn Model, x: &[f64], modes: &[(usize, usize, f64, f64)]) -> Vec<Vec<f64>> {
    let s = model.steady_state();
    (0..3)
        .map(|f| {
            x.iter()
                .map(|&xj| {
                    s[f] + modes
                        .iter()
                        .filter(|m| m.0 == f)
                        .map(|&(_, n, a, ph)| {
                            a * (2.0 * std::f64::consts::PI * n as f64 * xj / L + ph).cos()
                        })
                        .sum::<f64>()
                })
                .collect()
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
enum Method {
    Spectral,
    Fv,
}

/// Cell positions: spectral nodes j L/N, finite-volume centres (j + ½) L/N.
fn grid(m: Method) -> Vec<f64> {
    let off = match m {
        Method::Spectral => 0.0,
        Method::Fv => 0.5,
    };
    (0..N).map(|j| (j as f64 + off) * L / N as f64).collect()
}

/// The index of −x_j on the same grid.
fn mirror(m: Method, j: usize) -> usize {
    match m {
        Method::Spectral => (N - j) % N,
        Method::Fv => N - 1 - j,
    }
}

/// Steps from `ic` to t = 0.3 with fixed dt; `None` if the run fails (then the property is
/// not tested on that case).
fn evolve(m: Method, p: &MixtureParams, ic: &[Vec<f64>]) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
    let model: Arc<dyn Model> = Arc::new(Mixture::new(p.clone()).ok()?);
    let mut st: Box<dyn Stepper> = match m {
        Method::Spectral => Box::new(
            SpectralStepper::new(
                model,
                SpectralConfig::new(N, L, Scheme::Ark4, 2e-3, None),
                ic,
            )
            .ok()?,
        ),
        Method::Fv => {
            Box::new(FvStepper::new(model, FvConfig::new(N, L, Scheme::Ark4, 2e-3, None), ic).ok()?)
        }
    };
    while st.t() < 0.3 {
        st.step(0.3).ok()?;
    }
    let mut out = vec![];
    st.fields_into(&mut out);
    Some((out, st.integrals()))
}

fn scale(f: &[Vec<f64>]) -> f64 {
    f.iter().flatten().fold(1.0f64, |a, v| a.max(v.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn masses_are_invariant_without_turnover(p in params(), modes in perturbation(), fv in any::<bool>()) {
        let m = if fv { Method::Fv } else { Method::Spectral };
        let p = MixtureParams { turnover: false, ..p };
        let model = Mixture::new(p.clone()).expect("params");
        let ic = initial(&model, &grid(m), &modes);
        let dx = L / N as f64;
        let m0: Vec<f64> = ic.iter().map(|f| f.iter().sum::<f64>() * dx).collect();
        let Some((out, ints)) = evolve(m, &p, &ic) else { return Ok(()) };
        for f in 0..3 {
            let m1 = out[f].iter().sum::<f64>() * dx;
            prop_assert!((m1 - m0[f]).abs() < 1e-11 * m0[f].abs().max(1.0), "{m:?} field {f}: {} -> {m1}", m0[f]);
            prop_assert!((ints[f] - m1).abs() < 1e-10, "{m:?} field {f}: integral {} vs sum {m1}", ints[f]);
        }
    }

    #[test]
    fn mirror_image_evolves_into_the_mirror_image(p in params(), modes in perturbation(), fv in any::<bool>()) {
        let m = if fv { Method::Fv } else { Method::Spectral };
        let model = Mixture::new(p.clone()).expect("params");
        let ic = initial(&model, &grid(m), &modes);
        let flipped: Vec<Vec<f64>> = ic.iter().map(|f| (0..N).map(|j| f[mirror(m, j)]).collect()).collect();
        let (Some((a, _)), Some((b, _))) = (evolve(m, &p, &ic), evolve(m, &p, &flipped)) else { return Ok(()) };
        let tol = 1e-10 * scale(&a);
        for f in 0..3 {
            for j in 0..N {
                prop_assert!((a[f][mirror(m, j)] - b[f][j]).abs() < tol, "{m:?} field {f} at {j}: {} vs {}", a[f][mirror(m, j)], b[f][j]);
            }
        }
    }

    #[test]
    fn translated_state_evolves_into_the_translated_state(p in params(), modes in perturbation(), shift in 1..N, fv in any::<bool>()) {
        let m = if fv { Method::Fv } else { Method::Spectral };
        let model = Mixture::new(p.clone()).expect("params");
        let ic = initial(&model, &grid(m), &modes);
        let moved: Vec<Vec<f64>> = ic.iter().map(|f| (0..N).map(|j| f[(j + shift) % N]).collect()).collect();
        let (Some((a, _)), Some((b, _))) = (evolve(m, &p, &ic), evolve(m, &p, &moved)) else { return Ok(()) };
        let tol = 1e-10 * scale(&a);
        for f in 0..3 {
            for j in 0..N {
                prop_assert!((a[f][(j + shift) % N] - b[f][j]).abs() < tol, "{m:?} field {f} at {j}");
            }
        }
    }
}
