//! The run loop, once: the CLI run, the sweep's nonlinear points and the Python `Simulation`
//! all step through a [`Driver`], which writes what it records into a [`Sink`] (the HDF5 run
//! file, or memory) and can save and restore its complete state ([`Driver::checkpoint`],
//! [`Driver::resume`]).

use crate::pace::{Pace, Stall};
use crate::{Diagnostics, LocalWellPosedness, Prepared, RunError, VERSION};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use stresslet_io::{Checkpoint, RunWriter, Summary};
use stresslet_model::{Control, Observer, Status, StepError, StepView, Stepper, StepperState};
use stresslet_scene::{Method, Outgrow, Scene, Turnover};

/// Local turnover rate × dt beyond which a split run is in a stiff state: the explicit ARK4
/// bound is about 4.3, and the splitting's error there is no longer what its step control
/// measures.
pub const STIFF_SPLIT: f64 = 10.0;

/// Where the driver puts snapshots and diagnostic rows.
pub trait Sink {
    /// One snapshot: the fields, and on a moving mesh the node positions they are at.
    ///
    /// # Errors
    /// [`RunError::Io`] on a write failure.
    fn snapshot(
        &mut self,
        t: f64,
        fields: &[Vec<f64>],
        mesh: Option<&[f64]>,
    ) -> Result<(), RunError>;
    /// Diagnostic rows, by column.
    ///
    /// # Errors
    /// [`RunError::Io`] on a write failure.
    fn diagnostics(&mut self, columns: &[Vec<f64>]) -> Result<(), RunError>;
    /// Snapshots and diagnostic rows held so far.
    fn counts(&self) -> (usize, usize);
    /// From the next snapshot on, each comes with its nodes (a run handed over to a moving
    /// mesh); the snapshots so far were at the grid's points `x`. `handoff` says where and
    /// when (one line of JSON).
    ///
    /// # Errors
    /// [`RunError::Io`] on a write failure.
    fn begin_mesh(&mut self, x: &[f64], handoff: &str) -> Result<(), RunError>;
}

impl Sink for RunWriter {
    fn snapshot(
        &mut self,
        t: f64,
        fields: &[Vec<f64>],
        mesh: Option<&[f64]>,
    ) -> Result<(), RunError> {
        Ok(self.append_snapshot_on(t, fields, mesh)?)
    }
    fn diagnostics(&mut self, columns: &[Vec<f64>]) -> Result<(), RunError> {
        Ok(self.append_diagnostics(columns)?)
    }
    fn counts(&self) -> (usize, usize) {
        (self.snapshots(), self.diagnostic_rows())
    }
    fn begin_mesh(&mut self, x: &[f64], handoff: &str) -> Result<(), RunError> {
        Ok(RunWriter::begin_mesh(self, x, handoff)?)
    }
}

/// Keeps everything in memory (the Python `Simulation`, sweep points).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MemorySink {
    /// Snapshot times.
    pub t: Vec<f64>,
    /// `snapshots[k][f][j]`.
    pub snapshots: Vec<Vec<Vec<f64>>>,
    /// Diagnostic columns.
    pub diagnostics: Vec<Vec<f64>>,
    /// Keep only field `f` of each snapshot (sweeps classify one field).
    pub only_field: Option<usize>,
    /// Each snapshot's node positions, on a moving mesh (empty on a fixed grid).
    pub mesh: Vec<Vec<f64>>,
}

impl Sink for MemorySink {
    fn snapshot(
        &mut self,
        t: f64,
        fields: &[Vec<f64>],
        mesh: Option<&[f64]>,
    ) -> Result<(), RunError> {
        self.t.push(t);
        if let Some(x) = mesh {
            self.mesh.push(x.to_vec());
        }
        self.snapshots.push(match self.only_field {
            Some(f) => vec![fields.get(f).cloned().unwrap_or_default()],
            None => fields.to_vec(),
        });
        Ok(())
    }
    fn diagnostics(&mut self, columns: &[Vec<f64>]) -> Result<(), RunError> {
        self.diagnostics.resize_with(columns.len(), Vec::new);
        for (d, c) in self.diagnostics.iter_mut().zip(columns) {
            d.extend_from_slice(c);
        }
        Ok(())
    }
    fn counts(&self) -> (usize, usize) {
        (self.t.len(), self.diagnostics.first().map_or(0, Vec::len))
    }
    fn begin_mesh(&mut self, x: &[f64], _handoff: &str) -> Result<(), RunError> {
        self.mesh = vec![x.to_vec(); self.t.len()];
        Ok(())
    }
}

/// How the run ended (none while it can go on).
#[derive(Debug, Clone, PartialEq)]
pub struct End {
    /// how it ended
    pub status: Status,
    /// One sentence (none for a plain completion).
    pub reason: Option<String>,
    /// Where a failure happened.
    pub diverged_at: Option<serde_json::Value>,
}

/// What a checkpoint keeps of the driver, in the checkpoint encoding.
#[derive(serde::Serialize, serde::Deserialize)]
struct DriverState {
    k_out: u64,
    extra_out: Option<f64>,
    t_end: f64,
    every: f64,
    snapshots: u64,
    diagnostic_rows: u64,
    warned_rate: bool,
    wall_seconds: f64,
    /// output owed after a failed write: `Some(regular)` (see [`Driver::advance`])
    pending_output: Option<bool>,
    /// the warnings so far, as JSON
    warnings: String,
    /// how the run ended: status, reason, where it failed (JSON)
    end: Option<(Status, Option<String>, Option<String>)>,
}

/// What [`Driver::advance`] stopped at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pause {
    /// Reached the requested time (or the run's end).
    Reached,
    /// The run ended (see [`Driver::end`]).
    Ended,
    /// The interrupt flag was set; the state is that of the last completed step.
    Interrupted,
}

/// The run loop: steps to exact output times, records diagnostics, runs the observers.
pub struct Driver<'a> {
    /// The scene.
    pub scene: Scene,
    stepper: Box<dyn Stepper>,
    names: Vec<&'static str>,
    diag: Diagnostics,
    observers: Vec<Box<dyn Observer + Send + 'a>>,
    fields: Vec<Vec<f64>>,
    /// the fields on the output grid, when the stepper has refined its working grid
    out_fields: Vec<Vec<f64>>,
    t_end: f64,
    every: f64,
    k_out: u64,
    extra_out: Option<f64>,
    warnings: Vec<serde_json::Value>,
    end: Option<End>,
    started: bool,
    wall_before: f64,
    clock: Instant,
    run_id: String,
    /// the last step's output is owed (a write failed): `Some(true)` when it was a regular one
    pending: Option<bool>,
    /// the pace monitor of an adaptive-step run (`None`: fixed steps)
    pace: Option<Pace>,
}

/// A fresh identity for a run: 64 random bits (the standard library's per-process random hash
/// keys over the clock and the process id), as 16 hex digits.
fn new_run_id() -> String {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    h.write_u128(now);
    h.write_u32(std::process::id());
    format!("{:016x}", h.finish())
}

impl<'a> Driver<'a> {
    /// A driver for a prepared run; the scene's observers (the local well-posedness monitor
    /// when η = 0, the blow-up detector when enabled) come after `extra` observers.
    pub fn new(prepared: Prepared, extra: Vec<Box<dyn Observer + Send + 'a>>) -> Self {
        let Prepared {
            scene,
            stepper,
            warnings,
            allowed_ill_posed,
        } = prepared;
        let names: Vec<&'static str> = stepper.model().field_names().to_vec();
        let mut observers = extra;
        if stepper.model().eta() == 0.0 {
            let allow = scene.allow_ill_posed || allowed_ill_posed;
            observers.push(Box::new(LocalWellPosedness::new(allow)));
        }
        if scene.blowup.enabled {
            // with walls the box is not periodic: widths stop at the walls
            let period = scene.domain.periods()[0];
            observers.push(Box::new(
                stresslet_blowup::Detector::new(scene.blowup.clone(), period)
                    .with_n_max(scene.refine.map(|r| r.n_max)),
            ));
        }
        let adaptive = scene.refine.is_some();
        let adaptive_steps = scene.time.tol.is_some() || matches!(scene.method, Method::Fv { .. });
        let mut fields = vec![];
        let mut stepper = stepper;
        stepper.fields_into(&mut fields);
        Driver {
            t_end: scene.t_end,
            every: scene.every,
            scene,
            stepper,
            diag: Diagnostics::new(&names, adaptive),
            names,
            observers,
            fields,
            out_fields: vec![],
            k_out: 1,
            extra_out: None,
            warnings,
            end: None,
            started: false,
            wall_before: 0.0,
            clock: Instant::now(),
            run_id: new_run_id(),
            pending: None,
            pace: adaptive_steps.then(Pace::default),
        }
    }

    /// The run's identity, stamped into its run file and checkpoint (a resume continues only
    /// the run file of its own run).
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// The stepper.
    pub fn stepper(&self) -> &dyn Stepper {
        &*self.stepper
    }

    /// A free cell's mechanics at the current state, as the summary's `cell` entry (anchors'
    /// reaction forces, their sum against the substrate's friction, the solver's work).
    pub fn cell_report(&mut self) -> Option<serde_json::Value> {
        let m = self.stepper.cell_mechanics()?;
        let sum = m
            .anchor_forces
            .iter()
            .fold([0.0, 0.0], |s, f| [s[0] + f[0], s[1] + f[1]]);
        Some(serde_json::json!({
            "anchor_forces": m.anchor_forces,
            "anchor_force_sum": sum,
            "substrate_friction": m.friction,
            "force_balance_solves": m.solves,
            "force_balance_iterations_mean": m.iterations as f64 / m.solves.max(1) as f64,
        }))
    }

    /// What a run file's `/final` holds beside the fields: a free cell's displacement `ux`,
    /// `uy` (nothing for other steppers).
    pub fn final_extras(&self) -> Vec<(&'static str, Vec<f64>)> {
        let mut extras = self
            .stepper
            .cell_displacement()
            .map_or_else(Vec::new, |[ux, uy]| vec![("ux", ux), ("uy", uy)]);
        // on a moving mesh the last state is at its own nodes
        if self.stepper.nodes_move() {
            extras.push(("x", self.stepper.output_x().to_vec()));
        }
        extras
    }

    /// The fields on the grid after the last step, field-major.
    pub fn fields(&self) -> &[Vec<f64>] {
        &self.fields
    }

    /// Field names.
    pub fn names(&self) -> &[&'static str] {
        &self.names
    }

    /// Diagnostic column names.
    pub fn diagnostic_names(&self) -> Vec<&str> {
        self.diag.names()
    }

    /// How the run ended, once it has.
    pub fn end(&self) -> Option<&End> {
        self.end.as_ref()
    }

    /// End time and output cadence.
    pub fn schedule(&self) -> (f64, f64) {
        (self.t_end, self.every)
    }

    /// Changes the end time and output cadence (`every`): the next output is the first multiple
    /// of `every` after the current time. A run that completed can so be continued.
    pub fn set_schedule(&mut self, t_end: f64, every: f64) {
        self.t_end = t_end;
        self.every = every;
        let t = self.stepper.t();
        self.k_out = ((t / every) * (1.0 + 1e-12)).floor() as u64 + 1;
        if self
            .end
            .as_ref()
            .is_some_and(|e| e.status == Status::Completed)
            && t < t_end
        {
            self.end = None;
        }
    }

    /// Writes the initial snapshot and diagnostics row (once).
    ///
    /// # Errors
    /// [`RunError::Io`] from the sink.
    pub fn start(&mut self, sink: &mut dyn Sink) -> Result<(), RunError> {
        if self.started {
            return Ok(());
        }
        self.started = true;
        self.write_snapshot(sink)?;
        let st = &*self.stepper;
        self.diag.set_working_n(st.grid().domain().nx());
        self.diag.record(
            st.t(),
            0.0,
            &self.fields,
            st.x(),
            st.model(),
            &st.integrals(),
        );
        Ok(())
    }

    /// One accepted step toward the next output time, with its outputs. Returns `false` when
    /// the run has ended (reached `t_end`, or stopped: see [`Driver::end`]).
    ///
    /// # Errors
    /// [`RunError::Io`] from the sink.
    pub fn step(&mut self, sink: &mut dyn Sink) -> Result<bool, RunError> {
        self.start(sink)?;
        self.flush_pending(sink)?;
        if self.end.is_some() {
            return Ok(false);
        }
        if self.stepper.t() >= self.t_end {
            self.end = Some(End {
                status: Status::Completed,
                reason: None,
                diverged_at: None,
            });
            return Ok(false);
        }
        let st = &mut self.stepper;
        // The regular cadence, or an earlier time an observer asks for (the blow-up detector
        // densifies output on the approach to a singularity). A requested time is held until
        // reached, so it cannot run ahead of the steps.
        let regular = (self.k_out as f64 * self.every).min(self.t_end);
        let requested = match self.extra_out {
            Some(r) if r > st.t() => r,
            _ => self
                .observers
                .iter()
                .filter_map(|o| o.next_output(st.t()))
                .fold(f64::INFINITY, f64::min),
        };
        self.extra_out = requested.is_finite().then_some(requested);
        let min_gap = 1e-9 * self.every;
        let (target, write_anyway) = if requested < regular {
            if requested > st.t() + min_gap {
                (requested, false)
            } else {
                (regular, true)
            }
        } else {
            (regular, false)
        };
        match st.step(target) {
            Ok(rep) => {
                st.fields_into(&mut self.fields);
                let fields = &self.fields;
                self.diag.set_working_n(st.grid().domain().nx());
                self.diag
                    .record(rep.t, rep.dt, fields, st.x(), st.model(), &st.integrals());
                if let Some(w) = self
                    .diag
                    .rate_warning_once(rep.t, fields, st.grid(), st.model())
                {
                    self.warnings.push(w);
                }
                if self.scene.time.turnover == Turnover::Split {
                    if let Some(w) =
                        stiff_split_warning(&self.warnings, fields, rep.t, rep.dt, &**st)
                    {
                        self.warnings.push(w);
                    }
                }
                let mut stop = None;
                let view = StepView {
                    t: rep.t,
                    dt: rep.dt,
                    x: st.x(),
                    fields,
                    names: &self.names,
                    stepper: &**st,
                };
                for o in self.observers.iter_mut() {
                    if let Control::Stop { status, reason } = o.on_step(&view) {
                        stop = Some((status, reason));
                    }
                }
                // an adaptive run that outgrew its finest grid goes on on a moving mesh, its
                // snapshot at the hand-off written on the grid it leaves
                let mut handoff = None;
                if self.scene.outgrow == Outgrow::Moving && !st.nodes_move() {
                    if let Some((Status::Unresolved | Status::Blowup, _)) = &stop {
                        let mut outgrown = false;
                        for o in self.observers.iter_mut() {
                            outgrown |= o.outgrown();
                        }
                        if outgrown {
                            handoff = stop.take().map(|(_, why)| why);
                        }
                    }
                }
                let mut evidence = None;
                if stop.is_none() {
                    let steps = st.stats().accepted as u64;
                    let max_steps = self.scene.max_steps;
                    let split = self.scene.time.turnover == Turnover::Split;
                    if let Some(stall) = self
                        .pace
                        .as_mut()
                        .and_then(|p| p.observe(rep.t, steps, self.t_end, max_steps))
                    {
                        let (reason, at) = stall_reason(
                            &stall, rep.dt, &**st, fields, self.t_end, max_steps, split,
                        );
                        stop = Some((Status::Stalled, reason));
                        evidence = Some(at);
                    }
                }
                let output = rep.t >= target || write_anyway || stop.is_some() || handoff.is_some();
                let t_now = st.t();
                // how the run ends is decided before anything is written, so a failed write
                // (a full disk) leaves a state the checkpoint holds completely
                if let Some((status, reason)) = stop {
                    self.end = Some(End {
                        status,
                        reason: Some(reason),
                        diverged_at: evidence,
                    });
                } else if t_now >= self.t_end {
                    self.end = Some(End {
                        status: Status::Completed,
                        reason: None,
                        diverged_at: None,
                    });
                }
                if output {
                    self.pending = Some(rep.t >= regular);
                    self.flush_pending(sink)?;
                } else if self.diag.pending() >= 512 {
                    self.diag.write_into(sink)?;
                }
                if let Some(why) = handoff {
                    self.hand_over(sink, &why)?;
                }
                Ok(self.end.is_none())
            }
            Err(e) => {
                let claimed = self.observers.iter_mut().find_map(|o| o.on_failure(&e));
                let (status, reason) = claimed.unwrap_or_else(|| (Status::Diverged, e.to_string()));
                let at = match e {
                    StepError::NonFinite { t, x, y, field } => match y {
                        None => serde_json::json!({"t": t, "x": x, "field": field}),
                        Some(y) => serde_json::json!({"t": t, "x": x, "y": y, "field": field}),
                    },
                    StepError::StepSizeTooSmall { t, dt } => serde_json::json!({"t": t, "dt": dt}),
                    other => serde_json::json!({"message": other.to_string()}),
                };
                st.fields_into(&mut self.fields);
                self.end = Some(End {
                    status,
                    reason: Some(reason),
                    diverged_at: Some(at),
                });
                Ok(false)
            }
        }
    }

    /// Continues the run on a moving mesh (`domain.outgrow = "moving"`): the detector stopped
    /// it for lost resolution (`why`) at its finest grid. The run file gains `/mesh/x` from
    /// here on and says where and when (its `handoff` attribute), as the summary's warnings do.
    fn hand_over(&mut self, sink: &mut dyn Sink, why: &str) -> Result<(), RunError> {
        let t = self.stepper.t();
        let working = self.stepper.grid().domain().nx();
        let grid_x = self.stepper.output_grid().x().to_vec();
        let next = crate::factory::hand_over(&self.scene, &mut *self.stepper)?;
        self.stepper = next;
        self.stepper.fields_into(&mut self.fields);
        let nodes = self.stepper.x().len();
        let note = serde_json::json!({
            "kind": "handoff",
            "t": t,
            "working_n": working,
            "nodes": nodes,
            "message": format!(
                "at t = {}, the adaptive grid of {working} points no longer resolved the solution ({why}); the run went on on a moving mesh of {nodes} nodes (domain.outgrow = \"moving\")",
                stresslet_model::short_time(t)
            ),
        });
        sink.begin_mesh(&grid_x, &note.to_string())?;
        self.warnings.push(note);
        Ok(())
    }

    /// Steps until `t_stop` (at most the run's end), the run ends, or `interrupt` is set. Steps
    /// follow the run's own schedule (they land on output times and `t_end`, not on `t_stop`),
    /// so pausing does not change the result. `after_step` sees the driver after each step and the sink's counts (progress bars,
    /// periodic checkpoints).
    ///
    /// # Errors
    /// [`RunError::Io`] from the sink or the callback.
    pub fn advance(
        &mut self,
        t_stop: f64,
        sink: &mut dyn Sink,
        interrupt: Option<&AtomicBool>,
        after_step: &mut dyn FnMut(&Driver, &dyn Sink) -> Result<(), RunError>,
    ) -> Result<Pause, RunError> {
        self.start(sink)?;
        let stop = t_stop.min(self.t_end);
        loop {
            self.flush_pending(sink)?;
            if self.end.is_none() && self.stepper.t() >= self.t_end {
                // at the end time: the run is complete (a resumed run that had reached it
                // must not report `Reached` forever)
                self.end = Some(End {
                    status: Status::Completed,
                    reason: None,
                    diverged_at: None,
                });
            }
            if self.end.is_some() {
                return Ok(Pause::Ended);
            }
            if self.stepper.t() >= stop {
                return Ok(Pause::Reached);
            }
            if interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
                return Ok(Pause::Interrupted);
            }
            self.step(sink)?;
            after_step(self, sink)?;
        }
    }

    /// Writes the output owed by the last step (its snapshot and diagnostic rows), which a
    /// failed write left unwritten; nothing when none is owed.
    ///
    /// # Errors
    /// [`RunError::Io`] from the sink (the output stays owed).
    fn flush_pending(&mut self, sink: &mut dyn Sink) -> Result<(), RunError> {
        if let Some(regular) = self.pending {
            // the rows first: once written they are forgotten, so a retry after a failed
            // snapshot writes each row and the snapshot exactly once
            self.diag.write_into(sink)?;
            self.write_snapshot(sink)?;
            if regular {
                self.k_out += 1;
            }
            self.pending = None;
        }
        Ok(())
    }

    /// The current fields on the output grid (the run file's grid): the working fields
    /// themselves unless the stepper has refined its grid.
    pub fn output_fields(&mut self) -> &[Vec<f64>] {
        if !self.subsampled() {
            return &self.fields;
        }
        self.stepper.output_fields_into(&mut self.out_fields);
        &self.out_fields
    }

    /// Whether snapshots are a sample of the working state (a refined grid's, or some of a
    /// moving mesh's nodes) rather than all of it.
    fn subsampled(&self) -> bool {
        self.stepper.refinements() > 0 || self.stepper.output_x().len() != self.stepper.x().len()
    }

    /// Writes the snapshot of the current state on the output grid.
    fn write_snapshot(&mut self, sink: &mut dyn Sink) -> Result<(), RunError> {
        let t = self.stepper.t();
        self.output_fields();
        let fields = if self.subsampled() {
            &self.out_fields
        } else {
            &self.fields
        };
        let st = &*self.stepper;
        sink.snapshot(t, fields, st.nodes_move().then(|| st.output_x()))
    }

    /// Whether the last step's output is still owed (a write failed; see [`Driver::advance`]).
    pub fn owes_output(&self) -> bool {
        self.pending.is_some()
    }

    /// Writes the pending diagnostic rows.
    ///
    /// # Errors
    /// [`RunError::Io`] from the sink.
    pub fn flush(&mut self, sink: &mut dyn Sink) -> Result<(), RunError> {
        self.diag.write_into(sink)
    }

    /// The complete state, after [`Driver::flush`] (the sink's counts are part of it).
    pub fn checkpoint(&self, counts: (usize, usize)) -> Checkpoint {
        let s: StepperState = self.stepper.save_state();
        let state = DriverState {
            k_out: self.k_out,
            extra_out: self.extra_out,
            t_end: self.t_end,
            every: self.every,
            snapshots: counts.0 as u64,
            diagnostic_rows: counts.1 as u64,
            warned_rate: self.diag.warned(),
            wall_seconds: self.wall_seconds(),
            pending_output: self.pending,
            warnings: serde_json::Value::Array(self.warnings.clone()).to_string(),
            end: self.end.as_ref().map(|e| {
                (
                    e.status,
                    e.reason.clone(),
                    e.diverged_at.as_ref().map(ToString::to_string),
                )
            }),
        };
        Checkpoint {
            scene: self.scene.toml.clone(),
            version: VERSION.into(),
            run_id: self.run_id.clone(),
            stepper_kind: s.kind,
            stepper: s.data,
            // the pace monitor's memory follows the driver's state (older checkpoints end
            // before it, and their runs start measuring the pace afresh)
            driver: [
                stresslet_model::encode_state(&state),
                self.pace
                    .as_ref()
                    .map(stresslet_model::encode_state)
                    .unwrap_or_default(),
            ]
            .concat(),
            observers: self.observers.iter().map(|o| o.save()).collect(),
        }
    }

    /// Restores a [`Driver::checkpoint`] into a driver built from the same scene (and the same
    /// extra observers). Returns the sink counts the checkpoint was taken at.
    ///
    /// # Errors
    /// [`RunError::Resume`] if the checkpoint does not fit.
    pub fn resume(&mut self, ck: &Checkpoint) -> Result<(usize, usize), RunError> {
        let bad = |m: String| RunError::Resume(m);
        let d: DriverState = stresslet_model::decode_state(&ck.driver)
            .map_err(|e| bad(format!("checkpoint driver state: {e}")))?;
        let tail = ck.driver.get(stresslet_model::encode_state(&d).len()..);
        let count = |v: u64, name: &str| {
            usize::try_from(v)
                .map_err(|_| bad(format!("driver value `{name}` = {v} is not a count")))
        };
        if ck.observers.len() != self.observers.len() {
            return Err(bad(format!(
                "checkpoint has {} observers, this run {}",
                ck.observers.len(),
                self.observers.len()
            )));
        }
        let state = StepperState {
            kind: ck.stepper_kind.clone(),
            data: ck.stepper.clone(),
        };
        self.stepper
            .load_state(&state)
            .map_err(|e| bad(e.to_string()))?;
        for (o, bytes) in self.observers.iter_mut().zip(&ck.observers) {
            if let Some(b) = bytes {
                o.restore(b).map_err(bad)?;
            }
        }
        if !(d.t_end.is_finite() && d.every.is_finite() && d.every > 0.0) {
            return Err(bad(format!("t_end = {}, every = {}", d.t_end, d.every)));
        }
        self.t_end = d.t_end;
        self.every = d.every;
        self.k_out = d.k_out;
        self.extra_out = d.extra_out.filter(|e| e.is_finite());
        self.diag.set_warned(d.warned_rate);
        self.wall_before = d.wall_seconds.max(0.0);
        self.clock = Instant::now();
        self.warnings = serde_json::from_str::<Vec<serde_json::Value>>(&d.warnings)
            .map_err(|e| bad(format!("checkpoint warnings: {e}")))?;
        self.stepper.fields_into(&mut self.fields);
        self.started = true;
        self.end = match d.end {
            None => None,
            Some((status, reason, at)) => Some(End {
                status,
                reason,
                diverged_at: match at {
                    None => None,
                    Some(a) => Some(
                        serde_json::from_str(&a)
                            .map_err(|e| bad(format!("checkpoint end: {e}")))?,
                    ),
                },
            }),
        };
        self.run_id = ck.run_id.clone();
        self.pending = d.pending_output;
        if let (Some(pace), Some(tail)) = (self.pace.as_mut(), tail.filter(|t| !t.is_empty())) {
            *pace = stresslet_model::decode_state(tail)
                .map_err(|e| bad(format!("checkpoint pace monitor: {e}")))?;
        }
        Ok((
            count(d.snapshots, "snapshots")?,
            count(d.diagnostic_rows, "diagnostic_rows")?,
        ))
    }

    /// Wall-clock seconds spent in this run, over all its sessions.
    pub fn wall_seconds(&self) -> f64 {
        self.wall_before + self.clock.elapsed().as_secs_f64()
    }

    /// The summary of the run so far; `status` overrides the end's (e.g. `interrupted`).
    pub fn summary(&self, status: Option<Status>, counts: (usize, usize)) -> Summary {
        let st = &*self.stepper;
        let fields = &self.fields;
        let stats = st.stats();
        let integrals = st.integrals();
        let (status, reason, diverged_at) = match (status, &self.end) {
            (Some(s), _) => {
                let t = stresslet_model::short_time(st.t());
                let why = match s {
                    Status::Interrupted => format!(
                        "a signal (SIGINT or SIGTERM) stopped the run at t = {t}; `stresslet run --resume DIR` continues it"
                    ),
                    _ => format!("{s} at t = {t}"),
                };
                (s, Some(why), None)
            }
            (None, Some(e)) => (e.status, e.reason.clone(), e.diverged_at.clone()),
            (None, None) => (Status::Running, None, None),
        };
        Summary {
            status,
            reason,
            t_final: st.t(),
            steps: stats.accepted,
            rejected_steps: stats.rejected,
            rhs_evals: stats.rhs_evals,
            wall_seconds: self.wall_seconds(),
            snapshots: counts.0,
            last_state: self
                .names
                .iter()
                .enumerate()
                .flat_map(|(i, n)| {
                    let f = &fields[i];
                    let hi = f.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let lo = f.iter().copied().fold(f64::INFINITY, f64::min);
                    let mass = integrals.get(i).copied().unwrap_or(f64::NAN);
                    [
                        (format!("{n}_max"), hi),
                        (format!("{n}_min"), lo),
                        (format!("mass_{n}"), mass),
                    ]
                })
                .collect(),
            diverged_at,
            warnings: self.warnings.clone(),
            reports: self.observers.iter().filter_map(|o| o.report()).collect(),
        }
    }
}

/// The sentence and the evidence (JSON) of a stalled run: its pace, and what holds the step
/// where the model can say (the largest local turnover rate against the step).
fn stall_reason(
    stall: &Stall,
    dt: f64,
    st: &dyn Stepper,
    fields: &[Vec<f64>],
    t_end: f64,
    max_steps: f64,
    split: bool,
) -> (String, serde_json::Value) {
    let f: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
    let rate = st.model().turnover_rate_max(&f);
    let mut at = serde_json::json!({
        "t": stall.t,
        "dt": dt,
        "steps": stall.steps,
        "projected_steps": stall.projected,
        "max_steps": max_steps,
    });
    let pace = match stall.span {
        None => format!(
            "the run took time.max_steps = {max_steps:e} steps and reached t = {:.6e} of t_end = {t_end:e}",
            stall.t
        ),
        Some(span) => {
            at["span"] = span.into();
            format!(
                "the run crawls: its last {} steps advanced t by {span:.3e} (dt = {dt:.3e} at t = {:.6e}), so reaching t_end = {t_end:e} would take {:.2e} steps in all, more than time.max_steps = {max_steps:e}",
                crate::PACE_BLOCK,
                stall.t,
                stall.projected
            )
        }
    };
    let cause = match rate {
        Some((k, j)) if k.is_finite() => {
            let (place, coords) = st.grid().place(j);
            at["turnover_rate_max"] = k.into();
            for (name, c) in coords {
                at[name] = c.into();
            }
            if k * dt > 0.3 && !split {
                format!(
                    "; the largest local turnover rate is {k:.3e} at {place} and rate × dt = {:.2}: the step is held by the explicitly treated turnover (a stiff state, not a singularity). Set time.turnover = \"split\" to step past it (docs/accuracy.md), or raise time.max_steps to go on at this pace",
                    k * dt
                )
            } else {
                format!(
                    "; the largest local turnover rate ({k:.3e} at {place}, rate × dt = {:.2e}) does not hold it{}: the error tolerance does. Raise time.max_steps or time.tol",
                    k * dt,
                    if split { " (time.turnover = \"split\")" } else { "" }
                )
            }
        }
        _ => ". Raise time.max_steps to go on at this pace".into(),
    };
    (format!("{pace}{cause}"), at)
}

/// Under `time.turnover = "split"`, the first step that crosses a stiff state (a local
/// turnover rate × dt above [`STIFF_SPLIT`]) gets a warning: there the step control does
/// not see the splitting's error (measured in docs/accuracy.md).
fn stiff_split_warning(
    warnings: &[serde_json::Value],
    fields: &[Vec<f64>],
    t: f64,
    dt: f64,
    st: &dyn Stepper,
) -> Option<serde_json::Value> {
    const KIND: &str = "stiff_split_turnover";
    if warnings.iter().any(|w| w["kind"] == KIND) {
        return None;
    }
    let f: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
    let (k, j) = st.model().turnover_rate_max(&f)?;
    if k * dt <= STIFF_SPLIT {
        return None;
    }
    let (place, coords) = st.grid().place(j);
    let mut w = serde_json::json!({
        "kind": KIND,
        "message": format!(
            "time.turnover = \"split\" crossed a stiff state first at t = {}: the local turnover rate is {k:.3e} at {place} and rate × dt = {:.1}; there the step control does not see the splitting's error (on a stiff test it undercounted it a hundredfold, docs/accuracy.md), so confirm the answer with a smaller time.tol",
            stresslet_model::short_time(t),
            k * dt
        ),
        "t": t,
        "rate": k,
        "rate_dt": k * dt,
    });
    for (key, c) in coords {
        w[key] = c.into();
    }
    Some(w)
}
