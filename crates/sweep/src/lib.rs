//! # stresslet-sweep
//!
//! State-point grids of a scene, run in parallel on a rayon pool: linear phase diagrams from
//! the stability module, and nonlinear ones from runs classified automatically
//! ([`classify()`]). Every finished point is appended to `DIR/points.csv` at once, so a sweep
//! killed at any moment loses only the points in flight and `--resume` skips the rest;
//! `--shard I/N` runs a disjoint part, and [`merge`] joins parts into the unsharded result.
//!
//! A sweep file:
//! ```toml
//! scene = "s3"                       # a bundled scene name or a path
//! kind = "nonlinear"                 # or "linear"
//! set = { "time.t_end" = 300.0 }     # dotted overrides of the scene, as with --set
//! repeats = 1                        # seeds initial.seed + r for r > 0
//! [[axis]]
//! key = "params.zeta_avg"
//! values = [1.0, 2.2, 2.4]           # or linspace = [start, stop, num], logspace = [e0, e1, num]
//! [[axis]]
//! key = "params.B"
//! linspace = [2.0, 10.0, 9]
//! ```

pub mod classify;
mod exec;
mod spec;

pub use classify::{classify, Classified};
pub use exec::{
    csv_fields, finish, header, merge, read_points, row_values, run_point, run_sweep, PointResult,
    SweepOptions,
};
pub use spec::{Axis, Kind, SweepSpec, MAX_POINTS};

/// Errors of a sweep (bad input is exit code 2 at the CLI).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A key of the sweep file is wrong.
    #[error("{key}: {message}")]
    Invalid {
        /// key
        key: String,
        /// what is wrong
        message: String,
    },
    /// Not TOML.
    #[error("sweep file is not valid TOML: {message}")]
    Parse {
        /// parser message
        message: String,
    },
    /// The file could not be read.
    #[error("{path}: {message}")]
    Read {
        /// path
        path: String,
        /// message
        message: String,
    },
    /// The base scene (with the overrides) is invalid.
    #[error(transparent)]
    Scene(#[from] stresslet_scene::SceneError),
    /// Writing results failed.
    #[error("{path}: {message}")]
    Io {
        /// path
        path: String,
        /// message
        message: String,
    },
    /// A run could not be set up.
    #[error("{0}")]
    Run(String),
    /// The point was interrupted (SIGINT/SIGTERM): it is not recorded, and a resumed sweep
    /// computes it again.
    #[error("interrupted")]
    Interrupted,
}

impl SweepError {
    /// Whether the error is the user's input (exit code 2).
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            SweepError::Invalid { .. }
                | SweepError::Parse { .. }
                | SweepError::Read { .. }
                | SweepError::Scene(_)
        )
    }
}
