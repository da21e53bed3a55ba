//! # stresslet-spectral
//!
//! Pseudo-spectral steppers for the 1D models of `stresslet-model` on a periodic grid.
//!
//! * **Space**: real FFTs (realfft); the state is stored as Fourier coefficients
//!   `c_m = FFT(u)/N`, m = 0..N/2 with the Nyquist coefficient kept at zero. Products are
//!   evaluated on a grid padded by `dealias` (2 by default: quadratic and cubic terms exactly
//!   de-aliased) and truncated back. `(1 − η∂xx) v = ∂x σ` is inverted exactly per mode.
//! * **Time** (the schemes live in `stresslet-imex`, shared with the finite-volume stepper):
//!   the per-mode linearisation M(q) of the model (3×3, it couples the fields; with
//!   η = 0 the elastic and active terms are stiff, ∝ q²) is treated implicitly, the remainder
//!   explicitly:
//!   - [`Scheme::Ark4`] — ARK4(3)6L[2]SA (Kennedy & Carpenter, Appl. Numer. Math. 44, 2003),
//!     L-stable ESDIRK + ERK, 4th order with an embedded 3rd-order error estimate; adaptive
//!     under a tolerance, or fixed step.
//!   - [`Scheme::Sbdf2`] — IMEX SBDF2 (the paper's Dedalus scheme), fixed dt, in its
//!     variable-step form so that output times are hit exactly; the first step is SBDF1.
//!
//! Parallelism: none inside a stepper (`Par::Seq`); sweeps parallelise over runs.
#![allow(non_snake_case)]

mod grid;
mod rhs;
mod stepper;

pub use grid::Grid;
pub use rhs::Rhs;
pub use stepper::{
    Pseudospectral, Refinement, Scheme, SpectralConfig, SpectralError, SpectralStepper,
};
