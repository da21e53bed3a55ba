//! `summary.json`.

use crate::IoError;
use serde::Serialize;
use std::path::Path;

/// The run summary written next to `run.h5`. Its keys follow the model: the last state's
/// extremes and integrals are named by the model's fields (`phi_max`, `eps_min`, `mass_rho`
/// for the mixture; `rho_max`, `mass_rho` for one species in a fluid).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// How the run stands (`completed`, `blowup`, `diverged`, `ill_posed`, `interrupted`,
    /// `failed` when a write failed, e.g. a full disk; `reason` says which).
    pub status: stresslet_model::Status,
    /// Why the run stopped early, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// Time of the last good state.
    pub t_final: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts.
    pub rejected_steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// Wall-clock seconds of the time loop.
    pub wall_seconds: f64,
    /// Snapshots written.
    pub snapshots: usize,
    /// `<field>_max`, `<field>_min` and `mass_<field>` of the last good state, for every field
    /// of the model, at the top level of the JSON.
    #[serde(flatten)]
    pub last_state: std::collections::BTreeMap<String, f64>,
    /// Where and when the state first went bad, for `diverged` runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diverged_at: Option<serde_json::Value>,
    /// Things the user should know (negative rates seen, ill-posed runs allowed, …).
    pub warnings: Vec<serde_json::Value>,
    /// Observers' reports, one key each (e.g. `blowup`: the detector's estimates).
    #[serde(flatten)]
    pub reports: serde_json::Map<String, serde_json::Value>,
}

/// Writes pretty JSON to `path` through a temporary file and a rename, so a reader never sees a
/// half-written file.
///
/// # Errors
/// [`IoError::Os`] on any file-system error.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let os = |source| IoError::Os {
        path: path.display().to_string(),
        source,
    };
    let text = serde_json::to_string_pretty(value).map_err(|e| os(std::io::Error::other(e)))?;
    crate::files::write_atomic(path, (text + "\n").as_bytes())
}
