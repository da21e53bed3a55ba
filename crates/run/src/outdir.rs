//! The output directory of a run: one writer at a time (an exclusive lock held for the whole
//! run, taken before anything there is truncated or removed), no stale products of an earlier
//! run beside a new one, and a run that would not fit on the disk refused before it starts.

use crate::RunError;
use std::path::{Path, PathBuf};
use stresslet_io::files::{free_space, human_bytes};
use stresslet_io::DirLock;
use stresslet_scene::Scene;

pub use stresslet_scene::MAX_SNAPSHOTS;

/// Files a run writes into its directory (besides the PNGs, see [`remove_products`]).
const PRODUCTS: &[&str] = &[
    "run.h5",
    // a 3D run's XDMF sidecar
    "run.xdmf",
    "run.xdmf.tmp",
    "summary.json",
    "summary.json.tmp",
    crate::CHECKPOINT,
    "checkpoint.h5.tmp",
    "blowup.json",
    "blowup.json.tmp",
    "blowup.h5",
    "blowup.h5.tmp",
    "blowup.png",
    // `stresslet chains RUN`
    "chains.json",
    "chains.json.tmp",
    "chains.png",
    // `stresslet structures RUN`
    "structures.json",
    "structures.json.tmp",
    "structures.png",
    "cell_stress.png",
    "cell_strain.png",
];

/// Every field name a model of this engine has: the PNGs a run writes are named by them.
const FIELD_NAMES: &[&str] = &["eps", "rho", "phi"];

/// The nearest existing ancestor of `dir` (where its free space is measured).
fn existing_ancestor(dir: &Path) -> PathBuf {
    let mut p = dir.to_path_buf();
    loop {
        if p.exists() {
            return p;
        }
        if !p.pop() || p.as_os_str().is_empty() {
            return PathBuf::from(".");
        }
    }
}

/// Checks, creating nothing, that `dir` can take a run: it is a directory (or can become one),
/// it holds no run unless `force`, its `summary.json` is not a directory, and the disk has room
/// for `bytes` of output.
///
/// # Errors
/// [`RunError::Output`] (exit code 2) naming the path and the problem.
pub(crate) fn check(dir: &Path, force: bool, bytes: f64, what: &str) -> Result<(), RunError> {
    if let Ok(m) = std::fs::symlink_metadata(dir) {
        if m.file_type().is_symlink() && !dir.exists() {
            return Err(RunError::output(dir, "is a dangling symbolic link"));
        }
    }
    if dir.exists() && !dir.is_dir() {
        return Err(RunError::output(dir, "exists and is not a directory"));
    }
    if dir.join("run.h5").exists() && !force {
        return Err(RunError::output(
            dir,
            "already holds a run (run.h5); choose another --out, pass --force, or continue it with --resume",
        ));
    }
    check_targets(dir)?;
    let at = existing_ancestor(dir);
    if let Some(free) = free_space(&at) {
        if bytes > free as f64 {
            return Err(RunError::output(
                dir,
                format!(
                    "the run would write about {} ({what}), more than the {} free on its disk; raise output.every or free some space",
                    human_bytes(bytes.min(u64::MAX as f64) as u64),
                    human_bytes(free)
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a directory where a file the run writes (`summary.json`, `run.h5`, the checkpoint)
/// is something else (a directory, a FIFO): the write would fail at the end of the run.
///
/// # Errors
/// [`RunError::Output`] naming the path.
pub(crate) fn check_targets(dir: &Path) -> Result<(), RunError> {
    for name in ["summary.json", "run.h5", "run.xdmf", crate::CHECKPOINT] {
        let p = dir.join(name);
        if let Ok(m) = std::fs::metadata(&p) {
            if !m.is_file() {
                return Err(RunError::output(
                    &p,
                    format!(
                        "is {}: stresslet writes a file by this name",
                        stresslet_io::files::kind_of(&m)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Creates `dir`, takes its lock, and (with `force`) removes the products of the run that was
/// there, so nothing of it is mistaken for the new run's. The lock is held until dropped.
///
/// # Errors
/// [`RunError::Output`] (exit code 2) if the directory cannot be created or locked (another
/// process writes there), or an old product cannot be removed.
pub(crate) fn open(dir: &Path, force: bool) -> Result<DirLock, RunError> {
    std::fs::create_dir_all(dir).map_err(|e| RunError::output(dir, e))?;
    let lock = DirLock::acquire(dir).map_err(|e| match e {
        stresslet_io::IoError::Locked { .. } => RunError::Output {
            path: dir.display().to_string(),
            message: e
                .to_string()
                .split_once(": ")
                .map_or_else(|| e.to_string(), |(_, m)| m.to_string()),
        },
        other => RunError::output(dir, other),
    })?;
    if dir.join("run.h5").exists() && !force {
        return Err(RunError::output(
            dir,
            "already holds a run (run.h5); choose another --out, pass --force, or continue it with --resume",
        ));
    }
    if force {
        remove_products(dir)?;
    } else {
        // a directory without a run may still hold an old checkpoint: it is not this run's
        // (other files there are the user's, and stay)
        for name in [crate::CHECKPOINT, "checkpoint.h5.tmp"] {
            let p = dir.join(name);
            match std::fs::remove_file(&p) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(RunError::output(&p, format!("cannot remove it: {e}")))
                }
                _ => {}
            }
        }
    }
    Ok(lock)
}

/// Removes what a run writes into `dir`: the files of [`PRODUCTS`], the kymograph and
/// snapshot PNGs, and the frames of `--frames`.
fn remove_products(dir: &Path) -> Result<(), RunError> {
    let remove = |p: PathBuf| -> Result<(), RunError> {
        match std::fs::remove_file(&p) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(RunError::output(
                &p,
                format!("cannot remove the old run's file: {e}"),
            )),
        }
    };
    for name in PRODUCTS {
        remove(dir.join(name))?;
    }
    for f in FIELD_NAMES {
        remove(dir.join(format!("kymograph_{f}.png")))?;
        remove(dir.join(format!("{f}.png")))?;
    }
    let frames = dir.join("frames");
    if let Ok(entries) = std::fs::read_dir(&frames) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let ours = name
                .strip_suffix(".png")
                .and_then(|s| s.split_once('_'))
                .is_some_and(|(f, k)| {
                    FIELD_NAMES.contains(&f)
                        && !k.is_empty()
                        && k.bytes().all(|b| b.is_ascii_digit())
                });
            if ours {
                remove(e.path())?;
            }
        }
        let _ = std::fs::remove_dir(&frames);
    }
    Ok(())
}

/// Bytes of output a scene's run will write at least (its regular snapshots, and the
/// diagnostic rows of a fixed-step run), and the same in words.
pub(crate) fn output_estimate(scene: &Scene, n_fields: usize, t0: f64) -> (f64, String) {
    let points = scene.domain.points() as f64;
    let snaps = ((scene.t_end - t0) / scene.every).max(0.0).floor() + 2.0;
    let per = n_fields as f64 * points * 8.0;
    let steps = if scene.time.tol.is_none() {
        (scene.t_end - t0).max(0.0) / scene.time.dt
    } else {
        0.0
    };
    let bytes = snaps * per + steps * 8.0 * 12.0;
    (
        bytes,
        format!(
            "{snaps} snapshots of {}",
            human_bytes(per.min(u64::MAX as f64) as u64)
        ),
    )
}
