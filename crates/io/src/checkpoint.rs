//! `checkpoint.h5`: the complete state of a run (stepper, driver, observers), written next to
//! `run.h5` by write-then-rename so that a crash at any moment leaves the previous complete
//! checkpoint in place.
//!
//! | path | meaning |
//! |---|---|
//! | `/format`, `/version`, `/scene`, `/notes` | UTF-8 bytes (u8 datasets): `stresslet-checkpoint`, the engine version, the scene TOML, JSON notes |
//! | `/run_id`, `/end` | UTF-8 bytes: the run's identity (as stamped into its `run.h5`), and how it ended (JSON; empty while it can go on) |
//! | `/stepper` | dataset `kind` (bytes); one f64 attribute per scalar, one f64 dataset per array |
//! | `/driver` | one attribute per scalar (output counter, snapshots and rows written, …) |
//! | `/observers/<i>` | the bytes observer `i` saved (absent: it saved nothing) |
//!
//! Strings are byte datasets, not HDF5 string attributes: variable-length strings live in the
//! file's global heap, and libhdf5 can loop forever parsing a corrupted one (found by the
//! `snapshot` fuzz target). The reader checks every datatype before it reads.

use crate::h5::{check_numeric, file_len, h5err};
use crate::IoError;
use hdf5::types::{FloatSize, IntSize, TypeDescriptor};
use ndarray::ArrayView1;
use std::path::{Path, PathBuf};

/// The `format` attribute of a checkpoint file.
pub const CHECKPOINT_FORMAT: &str = "stresslet-checkpoint";

/// Everything a run needs to continue.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Checkpoint {
    /// The scene TOML the run was started with.
    pub scene: String,
    /// Engine version that wrote it.
    pub version: String,
    /// Free-form JSON the driver keeps (warnings so far).
    pub notes: String,
    /// Stepper kind.
    pub stepper_kind: String,
    /// Stepper scalars.
    pub stepper_scalars: Vec<(String, f64)>,
    /// Stepper arrays.
    pub stepper_arrays: Vec<(String, Vec<f64>)>,
    /// Driver scalars.
    pub driver: Vec<(String, f64)>,
    /// Observer memories, by observer index.
    pub observers: Vec<Option<Vec<u8>>>,
    /// The identity of the run (also stamped into its `run.h5` as `/run_id`); empty in
    /// checkpoints older than the stamp.
    pub run_id: String,
    /// How the run ended, as JSON (`{"status": …, "reason": …}`), or empty while it can go on:
    /// a resume continues only a run that has not ended (or extends a completed one).
    pub end: String,
}

impl Checkpoint {
    /// Driver scalar `name`.
    ///
    /// # Errors
    /// [`IoError::Format`] naming the file if missing.
    pub fn driver_value(&self, path: &Path, name: &str) -> Result<f64, IoError> {
        self.driver
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
            .ok_or_else(|| IoError::Format {
                path: path.display().to_string(),
                message: format!("checkpoint has no driver value `{name}`"),
            })
    }
}

fn os(path: &Path) -> impl Fn(std::io::Error) -> IoError + '_ {
    move |source| IoError::Os {
        path: path.display().to_string(),
        source,
    }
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

fn is_f64(dtype: hdf5::Result<hdf5::Datatype>) -> bool {
    dtype
        .and_then(|d| d.to_descriptor())
        .is_ok_and(|d| d == TypeDescriptor::Float(FloatSize::U8))
}

fn write_scalars(g: &hdf5::Group, values: &[(String, f64)]) -> hdf5::Result<()> {
    for (name, v) in values {
        g.new_attr::<f64>()
            .shape(())
            .create(name.as_str())?
            .write_scalar(v)?;
    }
    Ok(())
}

fn read_scalars(g: &hdf5::Group) -> hdf5::Result<Vec<(String, f64)>> {
    let mut out = vec![];
    for name in g.attr_names()? {
        let a = g.attr(&name)?;
        if is_f64(a.dtype()) && a.ndim() == 0 {
            out.push((name, a.read_scalar::<f64>()?));
        }
    }
    Ok(out)
}

/// Writes `ck` to `path` atomically: into `path.tmp`, synced, then renamed over `path`.
///
/// # Errors
/// [`IoError`] on any failure; `path` is then untouched.
pub fn write_checkpoint(path: &Path, ck: &Checkpoint) -> Result<(), IoError> {
    let mut tmp = PathBuf::from(path);
    tmp.set_extension("h5.tmp");
    if let Err(err) = write_checkpoint_to(&tmp, ck) {
        // nothing half-written stays behind; the previous checkpoint is untouched
        let _ = std::fs::remove_file(&tmp);
        return Err(err);
    }
    std::fs::rename(&tmp, path).map_err(os(path))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // make the rename itself durable
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

fn write_checkpoint_to(tmp: &Path, ck: &Checkpoint) -> Result<(), IoError> {
    {
        let e = h5err(tmp);
        let file = hdf5::File::create(tmp).map_err(&e)?;
        write_bytes(&file, "format", CHECKPOINT_FORMAT).map_err(&e)?;
        write_bytes(&file, "version", &ck.version).map_err(&e)?;
        write_bytes(&file, "scene", &ck.scene).map_err(&e)?;
        write_bytes(&file, "notes", &ck.notes).map_err(&e)?;
        write_bytes(&file, "run_id", &ck.run_id).map_err(&e)?;
        write_bytes(&file, "end", &ck.end).map_err(&e)?;
        let st = file.create_group("stepper").map_err(&e)?;
        write_bytes(&st, "kind", &ck.stepper_kind).map_err(&e)?;
        write_scalars(&st, &ck.stepper_scalars).map_err(&e)?;
        for (name, a) in &ck.stepper_arrays {
            st.new_dataset::<f64>()
                .shape(a.len())
                .create(name.as_str())
                .map_err(&e)?
                .write(&ArrayView1::from(a.as_slice()))
                .map_err(&e)?;
        }
        let dr = file.create_group("driver").map_err(&e)?;
        write_scalars(&dr, &ck.driver).map_err(&e)?;
        let ob = file.create_group("observers").map_err(&e)?;
        ob.new_attr::<u64>()
            .shape(())
            .create("count")
            .map_err(&e)?
            .write_scalar(&(ck.observers.len() as u64))
            .map_err(&e)?;
        for (i, bytes) in ck.observers.iter().enumerate() {
            if let Some(b) = bytes {
                let ds = ob
                    .new_dataset::<u8>()
                    .shape(b.len())
                    .create(i.to_string().as_str())
                    .map_err(&e)?;
                if !b.is_empty() {
                    ds.write(&ArrayView1::from(b.as_slice())).map_err(&e)?;
                }
            }
        }
        file.flush().map_err(&e)?;
    }
    std::fs::File::open(tmp)
        .and_then(|f| f.sync_all())
        .map_err(os(tmp))
}

/// Reads a checkpoint written by [`write_checkpoint`].
///
/// # Errors
/// [`IoError::Hdf5`] if the file cannot be opened (truncated, not HDF5), [`IoError::Format`]
/// if it is HDF5 but not a stresslet checkpoint.
pub fn read_checkpoint(path: &Path) -> Result<Checkpoint, IoError> {
    let e = h5err(path);
    let fmt = |message: String| IoError::Format {
        path: path.display().to_string(),
        message,
    };
    crate::files::regular_file(path)?;
    let file = hdf5::File::open(path).map_err(&e)?;
    let len = file_len(path);
    if read_text(&file, "format", len).as_deref() != Some(CHECKPOINT_FORMAT) {
        return Err(fmt(format!(
            "not a stresslet checkpoint (no /format dataset reading `{CHECKPOINT_FORMAT}`)"
        )));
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
    let mut stepper_arrays = vec![];
    for name in st.member_names().map_err(&e)? {
        if name == "kind" {
            continue;
        }
        let ds = st
            .dataset(&name)
            .map_err(|_| fmt(format!("/stepper/{name} is not a dataset")))?;
        if !is_f64(ds.dtype()) || ds.ndim() != 1 || check_numeric(&ds, len).is_err() {
            return Err(fmt(format!("/stepper/{name} is not a 1D f64 array")));
        }
        stepper_arrays.push((name, ds.read_raw::<f64>().map_err(&e)?));
    }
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
        notes: attr("notes")?,
        stepper_kind,
        stepper_scalars: read_scalars(&st).map_err(&e)?,
        stepper_arrays,
        driver: read_scalars(&group("driver")?).map_err(&e)?,
        observers,
        run_id: read_text(&file, "run_id", len).unwrap_or_default(),
        end: read_text(&file, "end", len).unwrap_or_default(),
    })
}
