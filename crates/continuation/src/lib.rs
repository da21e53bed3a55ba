//! # stresslet-continuation
//!
//! The paper's waves as solutions rather than as the end of a run: travelling waves
//! `u(x − ct)` (and steady patterns, c = 0) of the 1D periodic models, solved by Newton's
//! method on the engine's own pseudo-spectral discretisation in the co-moving frame, continued
//! in any scene parameter by pseudo-arclength, with the stability of every point (the leading
//! eigenvalues of the co-moving linearisation, the neutral translation and conservation modes
//! set apart) and the bifurcations between points named: folds, branch points, Hopf points,
//! and their sideband (Eckhaus-type) versions whose critical mode is not a multiple of the
//! wave's.
//!
//! * [`System`]: the discretised problem, the packing of the Fourier coefficients into reals.
//! * [`hopf::find`]: the Hopf points of the homogeneous state from the linear theory.
//! * [`continue_branch`]: a branch from a Hopf point or from a state.
//! * [`stability::stability`]: the spectrum at one point.
//!
//! Linear algebra is dense (faer): see [`dense`] for why.

pub mod branch;
pub mod dense;
pub mod front;
pub mod hopf;
pub mod orbit;
pub mod stability;
pub mod system;

pub use branch::{continue_branch, solve, Branch, Point, Settings, Start, Stop};
pub use hopf::HopfPoint;
pub use stability::{Bifurcation, Stability};
pub use system::System;
