//! With turnover off, ∫ρ and ∫φ are exact invariants and ∫ε = 0 (periodic u).

use crate::util::*;
use stresslet::model::{MixtureParams, Stepper};
use stresslet::spectral::{Scheme, SpectralStepper};

#[test]
fn masses_conserved_to_round_off_over_1e4_steps() {
    let (n, l) = (64, 35.0);
    for scheme in [Scheme::Ark4, Scheme::Sbdf2] {
        let model = mixture(MixtureParams {
            turnover: false,
            ..s1()
        });
        let ic = modes_ic(&*model, n, l, &s1_modes());
        let dx = l / n as f64;
        let sum = |f: &[f64]| f.iter().sum::<f64>() * dx;
        let m0: Vec<f64> = ic.iter().map(|f| sum(f)).collect();
        let mut st =
            SpectralStepper::new(model, config(n, l, scheme, 1e-4, None), &ic).expect("stepper");
        for _ in 0..10_000 {
            st.step(f64::INFINITY).expect("step");
        }
        let mut out = vec![];
        st.fields_into(&mut out);
        let m1: Vec<f64> = out.iter().map(|f| sum(f)).collect();
        assert!(m1[0].abs() < 1e-12, "{scheme:?}: ∫ε = {}", m1[0]);
        for f in 1..3 {
            let rel = (m1[f] - m0[f]).abs() / m0[f].abs().max(1.0);
            assert!(
                rel < 1e-13,
                "{scheme:?}: field {f} mass {} -> {} (rel {rel:.1e})",
                m0[f],
                m1[f]
            );
        }
        // the spectral integrals agree with the grid sums
        let ints = st.integrals();
        assert!((ints[1] - m1[1]).abs() < 1e-11);
    }
}
