//! Observers see every accepted step and may stop the run (the blow-up detector is one).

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
}

/// Continue, or stop with a status and a reason.
#[derive(Debug, Clone, PartialEq)]
pub enum Control {
    /// keep going
    Continue,
    /// stop the run
    Stop {
        /// summary status (e.g. `blowup`)
        status: String,
        /// one sentence
        reason: String,
    },
}

/// A run observer (shaped like ripgrep's `Sink`).
pub trait Observer {
    /// Called after each accepted step.
    fn on_step(&mut self, view: &StepView) -> Control;
}
