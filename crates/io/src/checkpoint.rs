//! `checkpoint.h5`: the complete state of a run (stepper, driver, observers), written next to
//! `run.h5` by write-then-rename so that a crash at any moment leaves the previous complete
//! checkpoint in place.
//!
//! | path | meaning |
//! |---|---|
//! | `/format`, `/layout`, `/version`, `/scene`, `/run_id` | UTF-8 bytes (u8 datasets): `stresslet-checkpoint`, the layout number ([`CHECKPOINT_LAYOUT`]), the engine version, the scene TOML, the run's identity (as stamped into its `run.h5`) |
//! | `/stepper/kind`, `/stepper/state` | which stepper wrote it; its state |
//! | `/driver` | the driver's state (output counter, snapshots and rows written, how the run ended, its warnings, …) |
//! | `/observers/<i>` | the state observer `i` saved (absent: it saved nothing) |
//!
//! Every state is one encoding: bincode of a serde struct (`stresslet_model::encode_state`).
//! Layout 1 (named f64 scalars and arrays, counts as floats) is refused with a message: its
//! stepper layout is not this engine's.
//!
//! Strings are byte datasets, not HDF5 string attributes: variable-length strings live in the
//! file's global heap, and libhdf5 can loop forever parsing a corrupted one (found by the
//! `snapshot` fuzz target). The reader checks every datatype before it reads.

use crate::h5::{check_numeric, file_len, h5err};
use crate::IoError;
use hdf5::types::{IntSize, TypeDescriptor};
use ndarray::ArrayView1;
use std::path::Path;

/// The `format` attribute of a checkpoint file.
pub const CHECKPOINT_FORMAT: &str = "stresslet-checkpoint";

/// The layout this engine writes and reads: 2, every state one serde encoding.
pub const CHECKPOINT_LAYOUT: &str = "2";

/// Everything a run needs to continue.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Checkpoint {
    /// The scene TOML the run was started with.
    pub scene: String,
    /// Engine version that wrote it.
    pub version: String,
    /// The identity of the run (also stamped into its `run.h5` as `/run_id`).
    pub run_id: String,
    /// Stepper kind.
    pub stepper_kind: String,
    /// The stepper's state.
    pub stepper: Vec<u8>,
    /// The driver's state.
    pub driver: Vec<u8>,
    /// Observer states, by observer index.
    pub observers: Vec<Option<Vec<u8>>>,
}

pub(crate) fn write_bytes(g: &hdf5::Group, name: &str, text: &str) -> hdf5::Result<()> {
    let ds = g.new_dataset::<u8>().shape(text.len()).create(name)?;
    if !text.is_empty() {
        ds.write(&ArrayView1::from(text.as_bytes()))?;
    }
    Ok(())
}

/// Reads a u8 dataset; `None` if it is missing, of another type, or larger than the file.
fn read_bytes(g: &hdf5::Group, name: &str, len: u64) -> Option<Vec<u8>> {
    let ds = g.dataset(name).ok()?;
    check_numeric(&ds, len).ok()?;
    match ds.dtype().ok()?.to_descriptor().ok()? {
        TypeDescriptor::Unsigned(IntSize::U1) if ds.ndim() == 1 => ds.read_raw::<u8>().ok(),
        _ => None,
    }
}

pub(crate) fn read_text(g: &hdf5::Group, name: &str, len: u64) -> Option<String> {
    String::from_utf8(read_bytes(g, name, len)?).ok()
}

fn write_raw(g: &hdf5::Group, name: &str, bytes: &[u8]) -> hdf5::Result<()> {
    let ds = g.new_dataset::<u8>().shape(bytes.len()).create(name)?;
    if !bytes.is_empty() {
        ds.write(&ArrayView1::from(bytes))?;
    }
    Ok(())
}

/// Writes `ck` to `path` atomically: the file is built in memory, written to `path.tmp`,
/// synced, then renamed over `path` ([`crate::files::write_atomic`]; libhdf5 never writes to
/// the disk, so a full one fails the call cleanly).
///
/// # Errors
/// [`IoError`] on any failure; `path` is then untouched.
pub fn write_checkpoint(path: &Path, ck: &Checkpoint) -> Result<(), IoError> {
    let image = crate::h5::h5_image(path, |file| {
        let e = h5err(path);
        write_bytes(file, "format", CHECKPOINT_FORMAT).map_err(&e)?;
        write_bytes(file, "layout", CHECKPOINT_LAYOUT).map_err(&e)?;
        write_bytes(file, "version", &ck.version).map_err(&e)?;
        write_bytes(file, "scene", &ck.scene).map_err(&e)?;
        write_bytes(file, "run_id", &ck.run_id).map_err(&e)?;
        let st = file.create_group("stepper").map_err(&e)?;
        write_bytes(&st, "kind", &ck.stepper_kind).map_err(&e)?;
        write_raw(&st, "state", &ck.stepper).map_err(&e)?;
        write_raw(file, "driver", &ck.driver).map_err(&e)?;
        let ob = file.create_group("observers").map_err(&e)?;
        ob.new_attr::<u64>()
            .shape(())
            .create("count")
            .map_err(&e)?
            .write_scalar(&(ck.observers.len() as u64))
            .map_err(&e)?;
        for (i, bytes) in ck.observers.iter().enumerate() {
            if let Some(b) = bytes {
                write_raw(&ob, i.to_string().as_str(), b).map_err(&e)?;
            }
        }
        Ok(())
    })?;
    crate::files::write_atomic(path, &image)
}

/// Reads a checkpoint written by [`write_checkpoint`].
///
/// # Errors
/// [`IoError::Hdf5`] if the file cannot be opened (truncated, not HDF5), [`IoError::Format`]
/// if it is HDF5 but not a stresslet checkpoint.
pub fn read_checkpoint(path: &Path) -> Result<Checkpoint, IoError> {
    let (file, fmt) = crate::h5::open_checked(path)?;
    let len = file_len(path);
    if read_text(&file, "format", len).as_deref() != Some(CHECKPOINT_FORMAT) {
        return Err(fmt(format!(
            "not a stresslet checkpoint (no /format dataset reading `{CHECKPOINT_FORMAT}`)"
        )));
    }
    match read_text(&file, "layout", len) {
        Some(l) if l == CHECKPOINT_LAYOUT => {}
        found => {
            return Err(fmt(format!(
                "checkpoint layout {}, this engine reads layout {CHECKPOINT_LAYOUT} (written by an older stresslet: rerun from the scene, or resume with the version that wrote it)",
                found.as_deref().unwrap_or("1")
            )))
        }
    }
    let attr =
        |name: &str| read_text(&file, name, len).ok_or_else(|| fmt(format!("no /{name} text")));
    let group = |name: &str| {
        file.group(name)
            .map_err(|_| fmt(format!("no /{name} group")))
    };
    let st = group("stepper")?;
    let stepper_kind =
        read_text(&st, "kind", len).ok_or_else(|| fmt("no /stepper/kind text".into()))?;
    let stepper =
        read_bytes(&st, "state", len).ok_or_else(|| fmt("no /stepper/state bytes".into()))?;
    let driver = read_bytes(&file, "driver", len).ok_or_else(|| fmt("no /driver bytes".into()))?;
    let ob = group("observers")?;
    let count = ob
        .attr("count")
        .ok()
        .filter(|a| {
            a.ndim() == 0
                && a.dtype()
                    .and_then(|d| d.to_descriptor())
                    .is_ok_and(|d| d == TypeDescriptor::Unsigned(IntSize::U8))
        })
        .and_then(|a| a.read_scalar::<u64>().ok())
        .ok_or_else(|| fmt("no /observers `count` attribute".into()))?;
    if count > 1024 {
        return Err(fmt(format!(
            "{count} observers: not a checkpoint this engine wrote"
        )));
    }
    let mut observers = vec![];
    for i in 0..count {
        let name = i.to_string();
        observers.push(match ob.dataset(&name) {
            Ok(_) => Some(
                read_bytes(&ob, &name, len)
                    .ok_or_else(|| fmt(format!("/observers/{name} is not bytes")))?,
            ),
            Err(_) => None,
        });
    }
    Ok(Checkpoint {
        scene: attr("scene")?,
        version: attr("version")?,
        run_id: attr("run_id")?,
        stepper_kind,
        stepper,
        driver,
        observers,
    })
}
