//! The CLI's run loop around a [`Driver`]: the output directory, the run file, periodic
//! checkpoints, the interrupt, a failed write, the final state and `summary.json`; and the
//! resume of a run from its checkpoint.

use crate::memory::check_memory;
use crate::outdir;
pub use crate::outdir::MAX_SNAPSHOTS;
use crate::{build_stepper, Driver, Pause, Prepared, RunError, RunOptions, Sink, VERSION};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use stresslet_io::files::Reserve;
use stresslet_io::{DirLock, RunWriter, Summary};
use stresslet_model::{Status, Stepper};
use stresslet_scene::Scene;

/// Creates the run file for a driver's stepper (2D runs get `/y` and ny × nx planes).
///
/// # Errors
/// [`RunError::Io`] if it cannot be created.
pub fn create_run_file(path: &Path, driver: &Driver) -> Result<RunWriter, RunError> {
    let st = driver.stepper();
    let diag = driver.diagnostic_names();
    let create = if st.nodes_move() {
        RunWriter::create_moving
    } else {
        RunWriter::create
    };
    let mut w = create(
        path,
        st.output_grid(),
        driver.names(),
        &diag,
        &driver.scene.toml,
        VERSION,
    )?;
    w.set_run_id(driver.run_id())?;
    Ok(w)
}

impl Prepared {
    /// Checks the output directory can be used (a directory or none yet, no run there unless
    /// `force`, room on the disk for the run's snapshots); creates nothing.
    ///
    /// # Errors
    /// [`RunError::Output`] if a run already lives there (and `force` is off), the path is not
    /// a directory, or the disk cannot hold the output.
    pub fn check_output(&self, opts: &RunOptions) -> Result<(), RunError> {
        let n_fields = self.stepper.model().n_fields();
        let (bytes, what) = outdir::output_estimate(&self.scene, n_fields, 0.0);
        // the run also keeps a reserve free for its last state (see `drive`)
        let reserve = reserve_bytes(&*self.stepper);
        let what = format!(
            "{what}, and {} kept free for the final state and a checkpoint",
            stresslet_io::files::human_bytes(reserve)
        );
        outdir::check(&opts.out_dir, opts.force, bytes + reserve as f64, &what)
    }

    /// Runs to `time.t_end`, writing `run.h5`, `summary.json` and (when interrupted or with
    /// `output.checkpoint_every`) `checkpoint.h5` in `opts.out_dir`. The directory is locked for
    /// the whole run: a second run into it is refused before anything there is touched.
    ///
    /// # Errors
    /// [`RunError::Output`] (bad or busy directory) before anything is written;
    /// [`RunError::Io`] on a failed write while running, after which the run file says
    /// `failed` and a checkpoint is kept where the disk allows. A diverging run is not an
    /// error: it returns a summary with `status = "diverged"`.
    pub fn execute(self, opts: RunOptions) -> Result<Summary, RunError> {
        self.check_output(&opts)?;
        let dir = opts.out_dir.clone();
        let _lock = outdir::open(&dir, opts.force)?;
        let RunOptions {
            progress,
            interrupt,
            observers,
            ..
        } = opts;
        let mut driver = Driver::new(self, observers);
        let mut writer = create_run_file(&dir.join("run.h5"), &driver)?;
        drive(&mut driver, &mut writer, &dir, progress, interrupt)
    }
}

/// The checkpoint file's name in a run directory.
pub const CHECKPOINT: &str = "checkpoint.h5";

/// The scene stored in a run directory's checkpoint.
///
/// # Errors
/// [`RunError::Resume`] if there is no readable checkpoint.
pub fn stored_scene(dir: &Path) -> Result<Scene, RunError> {
    load_checkpoint(dir).map(|(_, scene)| scene)
}

/// The checkpoint in a run directory and the scene stored in it.
fn load_checkpoint(dir: &Path) -> Result<(stresslet_io::Checkpoint, Scene), RunError> {
    let ck_path = dir.join(CHECKPOINT);
    let bad = |m: String| RunError::Resume(m);
    if !ck_path.exists() {
        return Err(bad(format!(
            "{}: no checkpoint to resume from (runs write one when interrupted, or every output.checkpoint_every)",
            ck_path.display()
        )));
    }
    let ck = stresslet_io::read_checkpoint(&ck_path).map_err(|e| bad(e.to_string()))?;
    let scene = stresslet_scene::parse(&ck.scene, &ck_path.display().to_string(), "resumed", &[])
        .map_err(|e| bad(format!("{}: stored scene: {e}", ck_path.display())))?;
    Ok((ck, scene))
}

/// Continues the interrupted (or checkpointed) run in `opts.out_dir` from its `checkpoint.h5`:
/// the scene is the one stored in the checkpoint, and the result equals the uninterrupted
/// run bit-for-bit (same machine, same thread count).
///
/// # Errors
/// [`RunError::Resume`] (an input error) if the directory holds no usable checkpoint or the
/// run file does not match it; [`RunError::Io`] on write failures.
pub fn resume(opts: RunOptions) -> Result<Summary, RunError> {
    resume_to(opts, None)
}

/// [`resume`], continuing to a new end time `t_end` when given (a completed run with a final
/// checkpoint is so extended; the output cadence stays the scene's).
///
/// # Errors
/// As [`resume`]; [`RunError::Resume`] if `t_end` is not after the checkpoint's time.
pub fn resume_to(opts: RunOptions, t_end: Option<f64>) -> Result<Summary, RunError> {
    let dir = opts.out_dir.clone();
    let ck_path = dir.join(CHECKPOINT);
    let run_path = dir.join("run.h5");
    let bad = |m: String| RunError::Resume(m);
    if !dir.is_dir() {
        return Err(bad(format!("{}: not a run directory", dir.display())));
    }
    // one writer at a time: a run still going in this directory is not resumed under it
    let _lock = DirLock::acquire(&dir).map_err(|e| bad(e.to_string()))?;
    let (ck, scene) = load_checkpoint(&dir)?;
    outdir::check_targets(&dir).map_err(|e| bad(e.to_string()))?;
    if ck.version != VERSION {
        return Err(bad(format!(
            "{}: written by stresslet {}, this is {VERSION}",
            ck_path.display(),
            ck.version
        )));
    }
    let model = scene.build_model()?;
    check_memory(&scene, model.n_fields())?;
    // any state of the right shape: the checkpoint replaces it
    let points = scene.domain.points();
    let fields = vec![model.steady_state(); points];
    let fields: Vec<Vec<f64>> = (0..model.n_fields())
        .map(|f| fields.iter().map(|s| s[f]).collect())
        .collect();
    // a run that had handed over to a moving mesh resumes on one
    let handed = ck.stepper_kind == "moving" && scene.outgrow == stresslet_scene::Outgrow::Moving;
    let stepper = if handed {
        build_stepper(&scene.handed_over(), model, &fields)?
    } else {
        build_stepper(&scene, model, &fields)?
    };
    let prepared = Prepared {
        scene,
        stepper,
        warnings: vec![],
        allowed_ill_posed: true,
    };
    let RunOptions {
        progress,
        interrupt,
        observers,
        ..
    } = opts;
    let mut driver = Driver::new(prepared, observers);
    let (nt, nd) = driver.resume(&ck)?;
    let t = driver.stepper().t();
    if let Some(te) = t_end {
        if !(te.is_finite() && te > t) {
            return Err(bad(format!(
                "--t-end {te}: must be finite and after the checkpoint's t = {t}"
            )));
        }
        let every = driver.schedule().1;
        if (te - t) / every > MAX_SNAPSHOTS {
            return Err(bad(format!(
                "--t-end {te}: {} more snapshots at output.every = {every}, more than {MAX_SNAPSHOTS:e}",
                ((te - t) / every).floor()
            )));
        }
        driver.set_schedule(te, every);
    }
    // a run that has ended keeps its result: resuming must not step past the stop (a run
    // whose last output a failed write left owed is resumed to write it, and no further)
    if let Some(end) = driver.end().filter(|_| !driver.owes_output()) {
        let why = end.reason.as_deref().unwrap_or("");
        return Err(bad(if end.status == Status::Completed {
            format!(
                "{}: the run completed at t = {t}; pass --t-end T (> {t}) to extend it",
                dir.display()
            )
        } else {
            format!(
                "{}: the run ended with status {} at t = {t}{}{why}; its result is final (start a new run to go further)",
                dir.display(),
                end.status,
                if why.is_empty() { "" } else { ": " }
            )
        }));
    }
    if !run_path.exists() {
        return Err(bad(format!(
            "{}: missing (the checkpoint needs its run file)",
            run_path.display()
        )));
    }
    let mut writer = RunWriter::reopen(
        &run_path,
        driver.names(),
        &driver.diagnostic_names(),
        nt,
        nd,
        driver.run_id(),
    )
    .map_err(|e| bad(e.to_string()))?;
    drive(&mut driver, &mut writer, &dir, progress, interrupt)
}

/// Writes the driver's checkpoint into `dir` (flushing its diagnostics first).
///
/// # Errors
/// [`RunError::Io`] on write failure.
pub fn write_checkpoint(
    driver: &mut Driver,
    sink: &mut dyn Sink,
    dir: &Path,
) -> Result<(), RunError> {
    driver.flush(sink)?;
    let ck = driver.checkpoint(sink.counts());
    Ok(stresslet_io::write_checkpoint(&dir.join(CHECKPOINT), &ck)?)
}

/// Bytes kept free while a run writes: its final state, a checkpoint and the summary.
fn reserve_bytes(stepper: &dyn Stepper) -> u64 {
    let state = stepper.save_state().data.len();
    let values = stepper.x().len() * stepper.model().n_fields();
    (1 << 20) + (2 * state + 16 * values) as u64
}

/// The CLI run loop around a driver: progress, periodic checkpoints, the interrupt, the final
/// state and `summary.json`. A write that fails (a full disk) stops the run at once: the run
/// file is marked `failed`, a checkpoint and the summary are written into the space kept free
/// for them, and the error is returned.
fn drive(
    driver: &mut Driver,
    writer: &mut RunWriter,
    dir: &Path,
    progress: Option<&mut dyn FnMut(f64, f64)>,
    interrupt: Option<Arc<AtomicBool>>,
) -> Result<Summary, RunError> {
    let bytes = reserve_bytes(driver.stepper());
    // the reserve as real blocks on the disk (another process may fill the disk to 0 B
    // between two appends); where it cannot be had, appends keep it free instead
    let mut reserve = Reserve::hold(dir, bytes);
    writer.set_reserve(if reserve.is_some() { 0 } else { bytes });
    match drive_loop(driver, writer, dir, progress, interrupt, &mut reserve) {
        Ok(s) => Ok(s),
        Err(e) => {
            // the reserve is for exactly this: the last good state and how the run stopped
            drop(reserve);
            writer.set_reserve(0);
            let message = e.to_string();
            let _ = write_checkpoint(driver, writer, dir);
            let mut summary = driver.summary(Some(Status::Failed), writer.counts());
            summary.reason = Some(format!("{message} (at t = {})", driver.stepper().t()));
            let t = driver.stepper().t();
            let extras = driver.final_extras();
            let extra: Vec<(&str, &[f64])> =
                extras.iter().map(|(n, v)| (*n, v.as_slice())).collect();
            let _ = writer.finish(t, driver.output_fields(), &extra, Status::Failed);
            let _ = stresslet_io::write_json_atomic(&dir.join("summary.json"), &summary);
            Err(e)
        }
    }
}

fn drive_loop(
    driver: &mut Driver,
    writer: &mut RunWriter,
    dir: &Path,
    mut progress: Option<&mut dyn FnMut(f64, f64)>,
    interrupt: Option<Arc<AtomicBool>>,
    reserve: &mut Option<Reserve>,
) -> Result<Summary, RunError> {
    let every_ck = driver.scene.checkpoint_every;
    let mut next_ck = every_ck.map(|c| next_multiple(driver.stepper().t(), c));
    let t_end = driver.schedule().0;
    let mut after = |d: &Driver, _: &dyn Sink| -> Result<(), RunError> {
        if let Some(p) = progress.as_deref_mut() {
            p(d.stepper().t(), t_end);
        }
        Ok(())
    };
    let pause = loop {
        // periodic checkpoints come after the first step past each multiple of
        // checkpoint_every (the stepping does not depend on them)
        let stop = next_ck.unwrap_or(f64::INFINITY);
        let pause = driver.advance(stop, writer, interrupt.as_deref(), &mut after)?;
        match (pause, every_ck) {
            (Pause::Reached, Some(c)) if driver.end().is_none() => {
                write_checkpoint(driver, writer, dir)?;
                next_ck = Some(next_multiple(driver.stepper().t(), c));
            }
            (p, _) => break p,
        }
    };
    // the run has stopped: its last writes get the space it held
    if let Some(r) = reserve.as_mut() {
        r.release();
    }
    let status = match pause {
        Pause::Interrupted => {
            write_checkpoint(driver, writer, dir)?;
            Some(Status::Interrupted)
        }
        _ => {
            if every_ck.is_some() {
                // the final state too, so a finished run can be extended (--resume --t-end)
                write_checkpoint(driver, writer, dir)?;
            }
            None
        }
    };
    driver.flush(writer)?;
    let cell = driver.cell_report();
    let mut summary = driver.summary(status, writer.counts());
    if let Some(c) = cell {
        summary.reports.insert("cell".into(), c);
    }
    let extras = driver.final_extras();
    let extra: Vec<(&str, &[f64])> = extras.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    let t = driver.stepper().t();
    writer.finish(t, driver.output_fields(), &extra, summary.status)?;
    // a box run opens in ParaView and VisIt through its XDMF sidecar
    let names = driver.stepper().model().field_names();
    let domain = *driver.stepper().output_grid().domain();
    stresslet_io::write_xdmf(
        &dir.join("run.xdmf"),
        "run.h5",
        &domain,
        names,
        &writer.times()?,
    )?;
    stresslet_io::write_json_atomic(&dir.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The first multiple of `c` after `t`.
fn next_multiple(t: f64, c: f64) -> f64 {
    ((t / c) * (1.0 + 1e-12)).floor().max(0.0) * c + c
}
