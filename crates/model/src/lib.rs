//! # stresslet-model
//!
//! The physics layer of stresslet: parameters, homogeneous steady states, the local kinetics
//! (stress and source terms evaluated on a grid) and the linear operator M(q) of each model,
//! exactly as `docs/model.md` states them. Steppers (spectral, finite-volume) are generic over
//! the [`Model`] trait and never look at a model's parameters.
//!
//! | model | name | fields | docs/model.md |
//! |---|---|---|---|
//! | [`Mixture`] | `"mixture"` | ε, ρ, φ | M1, binary mixture on an elastomer |
//! | [`Single`] | `"single"` | ε, ρ | M2, one species on an elastomer |
//! | [`Fluid`] | `"fluid"` | ρ | M3, one species in a fluid |
//! | [`Wetting`] | `"wetting"` | ε, ρ, φ | M4, M1 with a wetting wall at x = 0 (closed box) |
//!
//! Conventions: periodic x ∈ [0, L); the mesh velocity solves `(1 − η∂xx) v = ∂x σ`; strain
//! obeys `ε_t = ∂x v`; every density obeys `c_t = −∂x(c v) + D c_xx + s(ε, ρ, φ, x)`.
#![allow(non_snake_case)]

pub mod class;
pub mod domain;
pub mod eig;
pub mod linear;
pub mod mixture;
pub mod model;
pub mod observer;
pub mod single;
pub mod status;
pub mod stepper;
pub mod wetting;

pub use class::Class;
pub use domain::{Boundary, Domain, Grid};
pub use linear::{LinearReport, Phase, WellPosedness};
pub use mixture::{Mixture, MixtureParams, Unbinding};
pub use model::{relax, views, views_mut, Mat3, Model, RateViolation, MAX_FIELDS};
pub use observer::{Control, Observer, StepView};
pub use single::{ActiveStress, Fluid, FluidParams, Single, SingleParams};
pub use status::{short_time, Status};
pub use stepper::{
    decode_state, encode_state, CellMechanics, StateError, StepError, StepReport, StepStats,
    Stepper, StepperState,
};
pub use wetting::{Wetting, WettingParams};

/// Errors raised while building a model from parameters.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter violates a constraint.
    #[error("params.{key} = {value}: {constraint}")]
    Invalid {
        /// parameter name, as in docs/model.md
        key: &'static str,
        /// offending value
        value: f64,
        /// what the value must satisfy
        constraint: &'static str,
    },
}

/// A number as a message prints it: the shortest form that reads back to the same value, in
/// plain notation from 1e-4 to 1e6 and in exponent form outside (`1e300`, not 301 digits;
/// `1e-300`, not 300 zeros).
pub fn show(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod show_tests {
    #[test]
    fn numbers_in_messages_are_short_and_read_back_exactly() {
        assert_eq!(super::show(1e300), "1e300");
        assert_eq!(super::show(1e-300), "1e-300");
        assert_eq!(super::show(-5.0), "-5");
        assert_eq!(super::show(3.6), "3.6");
        assert_eq!(super::show(0.0), "0");
        assert_eq!(super::show(f64::NAN), "NaN");
        for v in [1e300, 1e-300, 3.2800000000000002, 123456.789, 1.5e-5] {
            assert_eq!(super::show(v).parse::<f64>().expect("reads"), v);
        }
    }
}
