//! # stresslet-run
//!
//! The run driver shared by the CLI and the Python wheel: validates a scene completely before
//! anything is written ([`prepare`]), then drives the stepper to exact output times, records
//! per-step diagnostics, runs the observers, and writes `run.h5` and `summary.json`
//! ([`Prepared::execute`]). A run that goes non-finite or loses time resolution stops itself
//! with `status = "diverged"` and keeps its last good state.
//!
//! | module | its job |
//! |---|---|
//! | `prepare` | validate a scene and build its initial state and stepper ([`prepare`]) |
//! | `factory` | the stepper a scene names ([`build_stepper`]) |
//! | `memory` | sizes refused before allocation ([`memory_estimate`], [`check_linear`]) |
//! | `driver` | the one run loop ([`Driver`]) and where it writes ([`Sink`], [`MemorySink`]) |
//! | `execute` | the CLI's loop around it: run file, checkpoints, a failed write, summary, resume |
//! | `outdir` | the output directory: its lock, the old run's products, the disk's room |
//! | `pace` | an adaptive run that crawls stops as `stalled`, with what holds its step |
//! | `diagnostics`, `wellposed`, `blowup`, `convergence` | per-step rows, the η = 0 monitor, the re-analysis of a blow-up, the refinement ladder |

mod blowup;
mod convergence;
mod diagnostics;
mod driver;
mod execute;
mod factory;
mod memory;
mod outdir;
mod pace;
mod prepare;
mod wellposed;

pub use blowup::{analyse_blowup, BlowupAnalysis, BlowupOptions};
pub use convergence::{convergence, Convergence, LadderRun};

pub use diagnostics::Diagnostics;
pub use driver::{Driver, End, MemorySink, Pause, Sink};
pub use execute::{
    create_run_file, resume, resume_to, stored_scene, write_checkpoint, CHECKPOINT, MAX_SNAPSHOTS,
};
pub use factory::build_stepper;
pub use memory::{available_memory, check_linear, memory_estimate};
pub use pace::PACE_BLOCK;
pub use prepare::prepare;
pub use stresslet_model::{Control, Observer, Status, StepView};
pub use wellposed::LocalWellPosedness;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use stresslet_model::Stepper;
use stresslet_scene::{Scene, SceneError};

/// Version written into run files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Errors that stop a run before or while it executes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The problem is ill posed and the user did not allow it. The message names the scene
    /// key; an interface adds its own switch with [`RunError::ill_posed_switch`].
    #[error("{0}\nrefusing to run: set `allow_ill_posed = true` in the scene{1} to study the grid-dependent answer")]
    IllPosed(String, String),
    /// The initial condition could not be built.
    #[error("{key}: {message}")]
    Initial {
        /// key
        key: String,
        /// message
        message: String,
    },
    /// The output location is not usable.
    #[error("{path}: {message}")]
    Output {
        /// path
        path: String,
        /// message
        message: String,
    },
    /// A run cannot be resumed (no or foreign checkpoint, mismatched run file).
    #[error("cannot resume: {0}")]
    Resume(String),
    /// I/O failure while running (writing a product: exit 1).
    #[error(transparent)]
    Io(#[from] stresslet_io::IoError),
    /// A file given as input cannot be used: not a run file, no such field, nothing to fit
    /// (the user's input: exit 2).
    #[error(transparent)]
    InputFile(stresslet_io::IoError),
}

impl RunError {
    /// An ill-posed refusal that also names how the caller's interface allows the run
    /// (`"--allow-ill-posed"`, `"allow_ill_posed=True"`); other errors as they are.
    pub fn ill_posed_switch(self, switch: &str) -> RunError {
        match self {
            RunError::IllPosed(reason, _) => {
                RunError::IllPosed(reason, format!(" (or pass {switch})"))
            }
            other => other,
        }
    }

    /// Whether the error is the user's input (exit code 2) rather than a failure while running.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, RunError::Io(_))
    }

    pub(crate) fn output(dir: &Path, message: impl std::fmt::Display) -> Self {
        RunError::Output {
            path: dir.display().to_string(),
            message: message.to_string(),
        }
    }
}

/// A validated run: model, stepper and initial state, nothing written yet.
pub struct Prepared {
    /// The scene.
    pub scene: Scene,
    /// The stepper, at t = 0 with the initial state.
    pub stepper: Box<dyn Stepper>,
    /// Warnings found while preparing (e.g. an ill-posed run that was allowed).
    pub warnings: Vec<serde_json::Value>,
    /// The user allowed an ill-posed run (`--allow-ill-posed`).
    pub allowed_ill_posed: bool,
}

/// Where a run writes and how it reports progress.
pub struct RunOptions<'a> {
    /// Output directory (created).
    pub out_dir: PathBuf,
    /// Overwrite an existing `run.h5` in `out_dir`.
    pub force: bool,
    /// Called after each accepted step with (t, t_end).
    pub progress: Option<&'a mut dyn FnMut(f64, f64)>,
    /// Set to stop the run cleanly (status `interrupted`).
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Extra observers (diagnostics, detectors).
    pub observers: Vec<Box<dyn Observer + Send + 'a>>,
}

impl<'a> RunOptions<'a> {
    /// Defaults: no progress, no interrupt flag, no observers, no overwrite.
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        RunOptions {
            out_dir: out_dir.into(),
            force: false,
            progress: None,
            interrupt: None,
            observers: vec![],
        }
    }
}
