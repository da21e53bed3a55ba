//! # stresslet-fv
//!
//! A conservative finite-volume stepper for the 1D models of `stresslet-model`, the
//! alternative to the pseudo-spectral stepper for sharp fronts (the paper's own code was an
//! upwind finite-difference scheme, SI Sec. 6.1).
//!
//! **Space.** Cell averages of ε and the densities on `n` cells of width Δx. The mesh velocity
//! lives on the faces and solves `(1 − η δ²) v = δσ` (second-order differences, inverted
//! exactly by FFT since the operator has constant coefficients); ε changes by the face
//! difference of v, so ∫ε is conserved. Densities move by the flux `F = v s⁺ − D δs` of each
//! *species* s (ρ1 = ρ + φ and ρ2 = ρ − φ for the mixture), with the upwind state `s⁺`
//! reconstructed by MUSCL and a TVD limiter ([`Limiter`]): flux form, so with turnover off ∫ρ
//! and ∫φ are conserved to round-off; second order where smooth, no new extrema at fronts.
//! Walls (`v = 0` and no flux at x = 0, L) are the mirror construction: the cells are extended
//! evenly to a periodic box of length 2L and the wall faces are set to `v = 0` exactly.
//!
//! **Time.** The schemes of `stresslet-imex` (ARK4 adaptive, SBDF2): the linearisation of
//! the discrete operator about the homogeneous state (the model's M(q) at the finite-volume
//! wave number `q_h = 2 sin(kΔx/2)/Δx`, which contains diffusion and, for η = 0, the stiff
//! elastic terms) is implicit, so neither diffusion nor stiff elasticity limits the step.
//!
//! **Positivity.** A forward-Euler step of the MUSCL flux with a TVD limiter keeps every
//! species non-negative when `ν = max|v| Δt/Δx ≤ 1/2` (and binding is non-negative). The
//! stepper caps every step at `ν ≤ cfl` (default 1/2) and, because the implicit and higher-order
//! stages are not convex combinations of Euler steps, also refuses (and halves) any step that
//! would turn a species negative while the model says the exact solution stays non-negative.

mod space;

pub use space::{FiniteVolume, FvConfig, FvError, FvStepper, Limiter};
