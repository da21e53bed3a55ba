//! # stresslet-imex
//!
//! The time integrators shared by the spectral and finite-volume steppers. A discretisation
//! ([`Discretization`]) stores its state as Fourier coefficients of its grid values (field-major,
//! `nk` per field), provides the per-mode linear operator `L(k)` (the model's M(q) with the
//! discretisation's own symbols, as [`Block`]s over any number of fields) and the full
//! right-hand side `F(Y)`. The [`ImexStepper`] treats `L` implicitly (an exact solve per mode
//! and block) and `N(Y) = F(Y) − L Y` explicitly:
//!
//! - [`Scheme::Ark4`] — ARK4(3)6L[2]SA (Kennedy & Carpenter, Appl. Numer. Math. 44, 2003),
//!   L-stable ESDIRK + ERK, 4th order with an embedded 3rd-order estimate; adaptive under a
//!   tolerance with a PI controller, or fixed step.
//! - [`Scheme::Sbdf2`] — IMEX SBDF2 in its variable-step form (output times are hit exactly),
//!   SBDF1 first step.
//!
//! A discretisation may cap the step (an advective CFL bound) and veto a step (positivity);
//! a vetoed or non-finite step is retried smaller. The state after an error is the last good one.
#![allow(non_snake_case)]

pub mod ark;
pub mod mat;
pub mod mirror;
mod operator;
mod stepper;

pub use mirror::{initial_field, GridError, InitialError, Mirror};
pub use operator::{Block, Component, Operator, Parallelism, StageTerm, MAX_BLOCK};
pub use stepper::{
    levels, memory_bytes, refined_state, split_refined, Discretization, ImexStepper, Scheme,
    TimeConfig, Turnover, STATE_COPIES,
};
