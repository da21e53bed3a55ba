//! `checkpoint.h5`: the complete state of a run (stepper, driver, observers), written next to
//! `run.h5` by write-then-rename so that a crash at any moment leaves the previous complete
//! checkpoint in place.
//!
//! | path | meaning |
//! |---|---|
//! | attributes on `/` | `format = "stresslet-checkpoint"`, `version`, `scene` (TOML), `notes` (JSON) |
//! | `/stepper` | attribute `kind`; one attribute per scalar, one dataset per array |
//! | `/driver` | one attribute per scalar (output counter, snapshots and rows written, …) |
//! | `/observers/<i>` | the bytes observer `i` saved (absent: it saved nothing) |

use crate::h5::{h5err, read_str_attr, write_str_attr};
use crate::IoError;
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
        // string attributes (`kind`) are not scalars
        if let Ok(v) = a.read_scalar::<f64>() {
            out.push((name, v));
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
    {
        let e = h5err(&tmp);
        let file = hdf5::File::create(&tmp).map_err(&e)?;
        write_str_attr(&file, "format", CHECKPOINT_FORMAT).map_err(&e)?;
        write_str_attr(&file, "version", &ck.version).map_err(&e)?;
        write_str_attr(&file, "scene", &ck.scene).map_err(&e)?;
        write_str_attr(&file, "notes", &ck.notes).map_err(&e)?;
        let st = file.create_group("stepper").map_err(&e)?;
        write_str_attr(&st, "kind", &ck.stepper_kind).map_err(&e)?;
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
    std::fs::File::open(&tmp)
        .and_then(|f| f.sync_all())
        .map_err(os(&tmp))?;
    std::fs::rename(&tmp, path).map_err(os(path))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // make the rename itself durable
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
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
    let file = hdf5::File::open(path).map_err(&e)?;
    if read_str_attr(&file, "format").as_deref() != Some(CHECKPOINT_FORMAT) {
        return Err(fmt(format!(
            "not a stresslet checkpoint (no `format = \"{CHECKPOINT_FORMAT}\"` attribute)"
        )));
    }
    let attr = |name: &str| {
        read_str_attr(&file, name).ok_or_else(|| fmt(format!("no `{name}` attribute")))
    };
    let group = |name: &str| {
        file.group(name)
            .map_err(|_| fmt(format!("no /{name} group")))
    };
    let st = group("stepper")?;
    let stepper_kind =
        read_str_attr(&st, "kind").ok_or_else(|| fmt("no /stepper `kind` attribute".into()))?;
    let mut stepper_arrays = vec![];
    for name in st.member_names().map_err(&e)? {
        let ds = st
            .dataset(&name)
            .map_err(|_| fmt(format!("/stepper/{name} is not a dataset")))?;
        stepper_arrays.push((name, ds.read_raw::<f64>().map_err(&e)?));
    }
    let ob = group("observers")?;
    let count = ob
        .attr("count")
        .and_then(|a| a.read_scalar::<u64>())
        .map_err(|_| fmt("no /observers `count` attribute".into()))?;
    if count > 1024 {
        return Err(fmt(format!(
            "{count} observers: not a checkpoint this engine wrote"
        )));
    }
    let mut observers = vec![];
    for i in 0..count {
        observers.push(match ob.dataset(&i.to_string()) {
            Ok(ds) => Some(ds.read_raw::<u8>().map_err(&e)?),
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
    })
}
