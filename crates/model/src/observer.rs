//! Observers see every accepted step and may stop the run, ask for extra output times, or
//! reclassify a failure (the blow-up detector does all three). Shaped like ripgrep's `Sink`:
//! the run driver owns the loop, observers only look.

use crate::{Status, StepError, Stepper};

/// What an observer sees after an accepted step.
pub struct StepView<'a> {
    /// time
    pub t: f64,
    /// step just taken
    pub dt: f64,
    /// grid
    pub x: &'a [f64],
    /// fields on the grid, field-major
    pub fields: &'a [Vec<f64>],
    /// field names
    pub names: &'a [&'static str],
    /// the stepper (for discretisation-specific indicators such as the spectral tail)
    pub stepper: &'a dyn Stepper,
}

/// Continue, or stop with a status and a reason.
#[derive(Debug, Clone, PartialEq)]
pub enum Control {
    /// keep going
    Continue,
    /// stop the run
    Stop {
        /// how the run ends (e.g. [`Status::Blowup`])
        status: Status,
        /// one sentence
        reason: String,
    },
}

/// A run observer.
pub trait Observer {
    /// Called after each accepted step.
    fn on_step(&mut self, view: &StepView) -> Control;
    /// An output time the observer wants before the regular one (e.g. a denser cadence while
    /// a singularity approaches); `None` for the regular cadence.
    fn next_output(&self, _t: f64) -> Option<f64> {
        None
    }
    /// The stepper failed with `err`; an observer that understands why may return the status
    /// and reason the run should end with (e.g. `blowup` when the step size collapsed at a
    /// singularity it was tracking).
    fn on_failure(&mut self, _err: &StepError) -> Option<(Status, String)> {
        None
    }
    /// The run outgrew its finest grid and goes on on a moving mesh (`domain.outgrow =
    /// "moving"`) if the stop this observer asked for at the last step was for lost resolution:
    /// such an observer forgets that stop and returns `true`; any other returns `false`.
    fn outgrown(&mut self) -> bool {
        false
    }
    /// A named entry for `summary.json` (e.g. `("blowup", {...})`), if the observer has one.
    fn report(&self) -> Option<(String, serde_json::Value)> {
        None
    }
    /// The observer's memory as bytes, for checkpoints (`None`: it keeps none worth saving).
    /// A resumed run restores it so that it continues exactly as the uninterrupted one.
    fn save(&self) -> Option<Vec<u8>> {
        None
    }
    /// Restores what [`Observer::save`] wrote.
    ///
    /// # Errors
    /// A message if the bytes are not this observer's.
    fn restore(&mut self, _bytes: &[u8]) -> Result<(), String> {
        Ok(())
    }
}
