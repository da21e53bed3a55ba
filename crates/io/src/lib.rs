//! # stresslet-io
//!
//! The edges of the engine: the HDF5 run file (`run.h5`), `summary.json`, and PNG plots.
//!
//! ## `run.h5` layout (the output contract)
//! | path | shape | meaning |
//! |---|---|---|
//! | `/x` | nx | grid coordinates |
//! | `/t` | nt | snapshot times (exact multiples of `output.every`) |
//! | `/fields/<name>` | nt × nx | snapshots (`eps`, `rho`, `phi` for the mixture) |
//! | `/diagnostics/<name>` | nd | per accepted step: `t`, `dt`, `phi_max`, `phi_min`, `eps_min`, `mass_rho`, `mass_phi`, … |
//! | `/final/<name>` | nx | the last good state (attribute `t`), also after an early stop |
//! | attributes on `/` | | `scene` (TOML after overrides), `version`, `status` |
//!
//! Every append is followed by an HDF5 flush, so a run that stops early (or is killed) leaves
//! a file h5py can read up to its last complete snapshot.

mod checkpoint;
mod h5;
pub mod plot;
mod summary;

pub use checkpoint::{read_checkpoint, write_checkpoint, Checkpoint, CHECKPOINT_FORMAT};
pub use h5::{read_run, read_snapshot, write_tables, RunData, RunWriter, Snapshot};
pub use summary::{write_json_atomic, Summary};

/// Errors of the I/O layer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// HDF5 library error, with the file it concerns.
    #[error("{path}: HDF5 error: {source}")]
    Hdf5 {
        /// file
        path: String,
        /// library error
        source: hdf5::Error,
    },
    /// A file that is readable but not a stresslet run file (or lacks what is asked for).
    #[error("{path}: {message}")]
    Format {
        /// file
        path: String,
        /// what is wrong
        message: String,
    },
    /// Operating-system error.
    #[error("{path}: {source}")]
    Os {
        /// file
        path: String,
        /// error
        source: std::io::Error,
    },
    /// Plotting failed.
    #[error("{path}: plot failed: {message}")]
    Plot {
        /// file
        path: String,
        /// message
        message: String,
    },
}
