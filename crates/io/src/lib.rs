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
//! | `/final/<name>` | nx | the last good state (attribute `t`), also after an early stop; a free cell adds its displacement `ux`, `uy` |
//! | `/run_id` | bytes | the run's identity (its checkpoint carries the same; a resume checks it) |
//! | `/y`, `/z` | ny, nz | the other axes of a 2D or 3D run, whose snapshots are nt × ny × nx or nt × nz × ny × nx (x fastest) |
//! | attributes on `/` | | `scene` (TOML after overrides), `version`, `status` (`running`, `completed`, `blowup`, `diverged`, `ill_posed`, `interrupted`, `failed`) |
//!
//! `/t`, `/z`, `/y`, `/x` are HDF5 dimension scales of the fields. A 3D run also gets
//! `run.xdmf`, an XDMF sidecar ParaView and VisIt open directly, with its time series.
//!
//! Every append is followed by an HDF5 flush, so a run that stops early (or is killed) leaves
//! a file h5py can read up to its last complete snapshot. Appends are written with no raw-data
//! chunk cache and refused before writing when the disk is nearly full ([`files`]), so a full
//! disk fails the call that would not fit instead of leaving rows of zeros behind.

mod checkpoint;
pub mod files;
mod h5;
pub mod memory;
pub mod plot;
mod scales;
mod summary;
mod xdmf;

pub use checkpoint::{read_checkpoint, write_checkpoint, Checkpoint, CHECKPOINT_FORMAT};
pub use files::{lock_holder, write_atomic, DirLock, Staged, LOCK_FILE};
pub use h5::{
    read_run, read_run_header, read_snapshot, tables_image, write_tables, LastState, RunData,
    RunFrames, RunWriter, Snapshot,
};
pub use summary::{write_json_atomic, Summary};
pub use xdmf::{write_xdmf, xdmf_document};

/// Errors of the I/O layer.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// HDF5 library error, with the file it concerns (shown without libhdf5's stack dump).
    #[error("{path}: HDF5 error: {}", hdf5_message(error))]
    Hdf5 {
        /// file
        path: String,
        /// library error
        error: hdf5::Error,
    },
    /// Another process holds the directory's lock.
    #[error("{path}: another stresslet process is writing here ({holder}); wait for it to finish or choose another directory")]
    Locked {
        /// directory
        path: String,
        /// what the lock file says (`pid N`)
        holder: String,
    },
    /// A run file another process is writing now (libhdf5's lock refused the reader).
    #[error("{path}: a run is writing this file now ({holder}); read it when that run ends, or stop it (Ctrl-C keeps its state)")]
    Writing {
        /// file
        path: String,
        /// who holds the run directory's lock (`pid N`), or how the file is held
        holder: String,
    },
    /// The file system is (nearly) full: the write was not attempted.
    #[error("{path}: disk full: {} free, {} needed", files::human_bytes(*free), files::human_bytes(*need))]
    DiskFull {
        /// directory
        path: String,
        /// bytes free
        free: u64,
        /// bytes needed (the write and a reserve for the final state)
        need: u64,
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

impl IoError {
    /// A picture's error named after the product, not the staged name it was drawn under.
    pub(crate) fn for_picture(self, path: &std::path::Path) -> IoError {
        match self {
            IoError::Plot { message, .. } => IoError::Plot {
                path: path.display().to_string(),
                message,
            },
            other => other,
        }
    }

    /// Whether the disk (or the user's quota) was full: a failure of the machine, not of the
    /// input (exit code 1, where a refusal before any work is 2).
    pub fn is_disk_full(&self) -> bool {
        const FULL: &str = "No space left on device";
        match self {
            IoError::DiskFull { .. } => true,
            IoError::Os { source, .. } => {
                source.kind() == std::io::ErrorKind::StorageFull
                    || source.kind() == std::io::ErrorKind::QuotaExceeded
                    || source.raw_os_error() == Some(libc::ENOSPC)
                    || source.to_string().contains(FULL)
            }
            IoError::Hdf5 { error, .. } => error.to_string().contains(FULL),
            IoError::Plot { message, .. } => message.contains(FULL),
            _ => false,
        }
    }
}

/// libhdf5's message without its stack dump: the description, and the operating system's
/// reason where the library reports one (`error message = '…'`), never buffer addresses.
pub fn hdf5_message(e: &hdf5::Error) -> String {
    let raw = e.to_string();
    let os = raw
        .split("error message = '")
        .nth(1)
        .and_then(|r| r.split('\'').next())
        .map(str::to_string);
    // the description before libhdf5's `time = …, filename = …, buf = 0x…` details
    let head = raw.split(": time = ").next().unwrap_or(&raw);
    let head = head.lines().next().unwrap_or(head).trim();
    // drop leading `H5Xfoo(): ` function names
    let mut text = head;
    while let Some((f, rest)) = text.split_once("(): ") {
        if f.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            text = rest;
        } else {
            break;
        }
    }
    match os {
        Some(os) if !text.contains(&os) => format!("{text}: {os}"),
        _ => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn hdf5_messages_keep_the_description_and_the_os_reason_only() {
        let raw = "H5Dwrite(): can't synchronously write data: file write failed: time = Tue Dec 15 13:47:06 2026\n, filename = '/tmp/fd/r/run.h5', file descriptor = 3, errno = 28, error message = 'No space left on device', buf = 0x564c8cc6a888, total write size = 960, bytes this sub-write = 960, offset = 2097152";
        let m = super::hdf5_message(&hdf5::Error::from(raw));
        assert_eq!(
            m,
            "can't synchronously write data: file write failed: No space left on device"
        );
        let plain = super::hdf5_message(&hdf5::Error::from("unable to open file"));
        assert_eq!(plain, "unable to open file");
    }
}
