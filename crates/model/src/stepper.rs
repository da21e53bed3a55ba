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

/// A free cell's mechanics ([`Stepper::cell_mechanics`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CellMechanics {
    /// each anchor's reaction force P_i = −∫ χ_i (κ_i u + Γ_i v) dA (x, y)
    pub anchor_forces: Vec<[f64; 2]>,
    /// the substrate's friction ∫ ψ_δ v dA, which the anchors' forces sum to
    pub friction: [f64; 2],
    /// force-balance solves so far, and their conjugate-gradient iterations
    pub solves: usize,
    /// iterations of all solves
    pub iterations: usize,
}

/// Why a step could not be taken. The stepper's state is the last good (finite) one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// A field turned non-finite.
    #[error("field `{field}` turned non-finite at t = {t:.6e}, x = {x:.6e}{}", y.map_or(String::new(), |y| format!(", y = {y:.6e}")))]
    NonFinite {
        /// time of the failed attempt
        t: f64,
        /// first grid position with a non-finite value
        x: f64,
        /// its y on a plane
        y: Option<f64>,
        /// the field
        field: &'static str,
    },
    /// The adaptive step size fell below its floor: the solution is no longer resolved in time
    /// (typically a finite-time singularity).
    #[error("step size fell to {dt:.3e} at t = {t:.6e} (the solution is not resolved in time)")]
    StepSizeTooSmall {
        /// current time
        t: f64,
        /// the step size that was refused
        dt: f64,
    },
    /// A solve inside the right-hand side missed its tolerance (a free cell's force balance),
    /// so the step could not be evaluated.
    #[error("the free cell's force balance did not converge at t = {t:.6e}: conjugate gradients reached a relative residual of {residual:.3e} in {iterations} iterations (cell.tol, cell.max_iter; a smaller cell.residual or stiffer anchors make the solve harder)")]
    SolverFailed {
        /// current time
        t: f64,
        /// the relative residual the last failed solve reached
        residual: f64,
        /// its iterations
        iterations: usize,
    },
}

/// A time stepper owning its state.
pub trait Stepper: Send {
    /// Current time.
    fn t(&self) -> f64;
    /// Size of the next step the stepper would attempt.
    fn dt(&self) -> f64;
    /// Where the values are: the domain and its axes.
    fn grid(&self) -> &crate::Grid;
    /// x of every grid point, in the fields' order (row-major in 2D).
    fn x(&self) -> &[f64] {
        self.grid().x()
    }
    /// Whether the points move with the solution (a moving mesh): the values of
    /// [`Stepper::fields_into`] are then at [`Stepper::x`], which changes from step to step,
    /// and every snapshot is written with its own node positions.
    fn nodes_move(&self) -> bool {
        false
    }
    /// The model being solved.
    fn model(&self) -> &dyn crate::Model;
    /// Takes one accepted step, never past `t_stop`.
    ///
    /// # Errors
    /// [`StepError`] when no acceptable step exists; the state is then unchanged.
    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError>;
    /// The fields on the grid, field-major (`out[f][j]`); `out` is resized as needed.
    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>);
    /// The grid snapshots are written on: the run's starting grid, which the working grid of
    /// a stepper that refines itself (see [`Stepper::refinements`]) is finer than.
    fn output_grid(&self) -> &crate::Grid {
        self.grid()
    }
    /// Where the values of [`Stepper::output_fields_into`] are: the output grid's points, or
    /// on a moving mesh the nodes written.
    fn output_x(&self) -> &[f64] {
        self.output_grid().x()
    }
    /// The fields on [`Stepper::output_grid`] (the working solution sampled there).
    fn output_fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        self.fields_into(out);
    }
    /// How many times the working grid has doubled since the start (adaptive resolution).
    fn refinements(&self) -> u32 {
        0
    }
    /// Work counters.
    fn stats(&self) -> StepStats;
    /// Integral of each field over the domain.
    fn integrals(&self) -> Vec<f64>;
    /// A resolution indicator for field `f`, where the discretisation has one: for spectral
    /// steppers the fraction of the field's spectral energy in the top third of the modes.
    fn tail_fraction(&self, _f: usize) -> Option<f64> {
        None
    }
    /// A free cell's mechanics at the current state (its anchors' reaction forces, the
    /// substrate's friction, its force-balance solver's work); `None` where the stepper has
    /// no free cell.
    fn cell_mechanics(&mut self) -> Option<CellMechanics> {
        None
    }
    /// A free cell's displacement (u_x, u_y) on the grid, row-major as the fields (what its
    /// run file's `/final` holds beside them); `None` where the stepper has no free cell.
    fn cell_displacement(&self) -> Option<[Vec<f64>; 2]> {
        None
    }
    /// Everything needed to continue this run bit-for-bit (see [`StepperState`]).
    fn save_state(&self) -> StepperState;
    /// Restores a state saved by [`Stepper::save_state`] of a stepper built from the same scene.
    ///
    /// # Errors
    /// [`StateError`] if the state does not fit this stepper.
    fn load_state(&mut self, state: &StepperState) -> Result<(), StateError>;
}

/// The one encoding of everything a checkpoint keeps (stepper, driver, observers): bincode
/// (fixed-width little-endian integers) of a serde struct.
pub fn encode_state<T: serde::Serialize>(value: &T) -> Vec<u8> {
    use bincode::Options;
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .allow_trailing_bytes()
        .serialize(value)
        .unwrap_or_default()
}

/// Decodes [`encode_state`] bytes; nothing larger than the bytes themselves is allocated for a
/// corrupt length.
///
/// # Errors
/// The decoder's message when the bytes are not a `T`.
pub fn decode_state<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    use bincode::Options;
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .allow_trailing_bytes()
        .with_limit(bytes.len() as u64 + 64)
        .deserialize(bytes)
        .map_err(|e| e.to_string())
}

/// The complete state of a stepper, enough to continue bit-for-bit: which stepper wrote it,
/// and its serde state in the checkpoint encoding ([`encode_state`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepperState {
    /// What wrote it (e.g. `imex`), checked on restore.
    pub kind: String,
    /// The stepper's state, [`encode_state`]d.
    pub data: Vec<u8>,
}

/// Why a saved state cannot be restored into a stepper.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("checkpoint: {0}")]
pub struct StateError(pub String);

impl StepperState {
    /// The state of a `kind` stepper.
    pub fn encode<T: serde::Serialize>(kind: &str, value: &T) -> StepperState {
        StepperState {
            kind: kind.to_string(),
            data: encode_state(value),
        }
    }

    /// The state, if a `kind` stepper wrote it.
    ///
    /// # Errors
    /// [`StateError`] if another stepper wrote it or the bytes are not its state.
    pub fn decode<T: serde::de::DeserializeOwned>(&self, kind: &str) -> Result<T, StateError> {
        if self.kind != kind {
            return Err(StateError(format!(
                "the state was written by a `{}` stepper, this one is `{kind}`",
                self.kind
            )));
        }
        decode_state(&self.data).map_err(|e| StateError(format!("the `{kind}` stepper state: {e}")))
    }
}
