//! The interface every time stepper (spectral, finite-volume, 1D or 2D) implements, so the run
//! driver, the observers (HDF5 writer, diagnostics, blow-up detector) and the CLI never depend
//! on a particular discretisation.

/// What one accepted step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Time after the step.
    pub t: f64,
    /// Size of the step taken.
    pub dt: f64,
    /// Attempts rejected before this one was accepted.
    pub rejected: usize,
}

/// Work counters, in the spirit of ode-solvers' `Stats`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected attempts (error too large or non-finite stage).
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// Why a step could not be taken. The stepper's state is the last good (finite) one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// A field turned non-finite.
    #[error("field `{field}` turned non-finite at t = {t}, x = {x}")]
    NonFinite {
        /// time of the failed attempt
        t: f64,
        /// first grid position with a non-finite value
        x: f64,
        /// the field
        field: &'static str,
    },
    /// The adaptive step size fell below its floor: the solution is no longer resolved in time
    /// (typically a finite-time singularity).
    #[error("step size fell to {dt:.3e} at t = {t} (the solution is not resolved in time)")]
    StepSizeTooSmall {
        /// current time
        t: f64,
        /// the step size that was refused
        dt: f64,
    },
}

/// A time stepper owning its state.
pub trait Stepper: Send {
    /// Current time.
    fn t(&self) -> f64;
    /// Size of the next step the stepper would attempt.
    fn dt(&self) -> f64;
    /// Grid coordinates.
    fn x(&self) -> &[f64];
    /// The model being solved.
    fn model(&self) -> &dyn crate::Model;
    /// Takes one accepted step, never past `t_stop`.
    ///
    /// # Errors
    /// [`StepError`] when no acceptable step exists; the state is then unchanged.
    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError>;
    /// The fields on the grid, field-major (`out[f][j]`); `out` is resized as needed.
    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>);
    /// Work counters.
    fn stats(&self) -> StepStats;
    /// Integral of each field over the domain.
    fn integrals(&self) -> Vec<f64>;
    /// A resolution indicator for field `f`, where the discretisation has one: for spectral
    /// steppers the fraction of the field's spectral energy in the top third of the modes.
    fn tail_fraction(&self, _f: usize) -> Option<f64> {
        None
    }
}
