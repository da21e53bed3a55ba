//! # stresslet-run
//!
//! The run driver shared by the CLI and the Python wheel: validates a scene completely before
//! anything is written ([`prepare`]), then drives the stepper to exact output times, records
//! per-step diagnostics, runs the observers, and writes `run.h5` and `summary.json`
//! ([`Prepared::execute`]). A run that goes non-finite or loses time resolution stops itself
//! with `status = "diverged"` and keeps its last good state.

mod blowup;
mod convergence;
mod diagnostics;
mod wellposed;

pub use blowup::{analyse_blowup, BlowupAnalysis, BlowupOptions};
pub use convergence::{convergence, Convergence, LadderRun};

pub use diagnostics::Diagnostics;
pub use stresslet_model::{Control, Observer, StepView};
pub use wellposed::LocalWellPosedness;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use stresslet_fv::{FvConfig, FvStepper, Limiter};
use stresslet_imex::TimeConfig;
use stresslet_io::{RunWriter, Summary};
use stresslet_model::{linear, Model, StepError, Stepper};
use stresslet_scene::{initial_fields, FvLimiter, Initial, Method, Scene, SceneError, SchemeName};
use stresslet_spectral::{Scheme, SpectralConfig, SpectralStepper};

/// Version written into run files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Errors that stop a run before or while it executes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The problem is ill posed and the user did not allow it.
    #[error("{0}\nrefusing to run: set `allow_ill_posed = true` in the scene (or pass --allow-ill-posed) to study the grid-dependent answer")]
    IllPosed(String),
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
    /// I/O failure while running.
    #[error(transparent)]
    Io(#[from] stresslet_io::IoError),
}

impl RunError {
    /// Whether the error is the user's input (exit code 2) rather than a failure while running.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, RunError::Io(_))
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

/// Builds the stepper for a scene from given initial fields.
///
/// # Errors
/// [`RunError::Initial`] if the fields do not fit the grid.
pub fn build_stepper(
    scene: &Scene,
    model: Arc<dyn Model>,
    fields: &[Vec<f64>],
) -> Result<Box<dyn Stepper>, RunError> {
    let scheme = match scene.scheme {
        SchemeName::Ark4 => Scheme::Ark4,
        SchemeName::Sbdf2 => Scheme::Sbdf2,
    };
    let initial_error = |e: &dyn std::fmt::Display| RunError::Initial {
        key: "initial".into(),
        message: e.to_string(),
    };
    match scene.method {
        Method::Spectral => {
            let cfg = SpectralConfig {
                n: scene.n,
                l: scene.l,
                dealias: scene.dealias,
                scheme,
                dt: scene.dt,
                tol: scene.tol,
                dt_min: scene.dt_min,
                dt_max: scene.dt_max,
                walls: scene.walls,
            };
            let st = SpectralStepper::new(model, cfg, fields).map_err(|e| initial_error(&e))?;
            Ok(Box::new(st))
        }
        Method::Fv { limiter, cfl } => {
            let cfg = FvConfig {
                n: scene.n,
                l: scene.l,
                walls: scene.walls,
                limiter: match limiter {
                    FvLimiter::Minmod => Limiter::Minmod,
                    FvLimiter::VanLeer => Limiter::VanLeer,
                    FvLimiter::Mc => Limiter::Mc,
                    FvLimiter::Upwind => Limiter::Upwind,
                },
                cfl,
                time: TimeConfig {
                    scheme,
                    dt: scene.dt,
                    tol: scene.tol,
                    dt_min: scene.dt_min,
                    dt_max: scene.dt_max,
                },
            };
            let st = FvStepper::new(model, cfg, fields).map_err(|e| initial_error(&e))?;
            Ok(Box::new(st))
        }
    }
}

/// Bytes a stepper for this scene will allocate (state, the six ARK stages, SBDF history and the
/// padded product grids), an upper estimate.
pub fn memory_estimate(scene: &Scene, n_fields: usize) -> f64 {
    let ng = if scene.walls { 2 * scene.n } else { scene.n } as f64;
    let nf = n_fields as f64;
    let coefficients = nf * (ng / 2.0 + 1.0) * 16.0 * 20.0;
    let grids = (nf + 8.0) * ng * scene.dealias.max(1.0) * 8.0 * 2.0;
    coefficients + grids
}

/// Memory the machine can give (`MemAvailable` of /proc/meminfo), if known.
fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn check_memory(scene: &Scene, n_fields: usize) -> Result<(), RunError> {
    let need = memory_estimate(scene, n_fields);
    let limit = available_memory().unwrap_or(f64::INFINITY).min(1e15);
    if need > 0.8 * limit {
        return Err(RunError::Scene(SceneError::Invalid {
            key: "domain.n".into(),
            message: format!(
                "{}: a stepper this size needs about {:.1} GiB, more than the {:.1} GiB this machine has free",
                scene.n,
                need / 2f64.powi(30),
                limit / 2f64.powi(30)
            ),
        }));
    }
    Ok(())
}

/// Validates everything a run needs (scene, well-posedness, initial condition) and builds the
/// stepper. Writes nothing.
///
/// # Errors
/// [`RunError`] describing the first problem.
pub fn prepare(scene: Scene, allow_ill_posed: bool) -> Result<Prepared, RunError> {
    let model = scene.build_model()?;
    check_memory(&scene, model.n_fields())?;
    let mut warnings: Vec<serde_json::Value> = scene
        .notes
        .iter()
        .map(|n| serde_json::json!({"kind": "scene", "message": n}))
        .collect();
    let wp = linear::well_posedness(&*model);
    if !wp.well_posed {
        if !(allow_ill_posed || scene.allow_ill_posed) {
            return Err(RunError::IllPosed(wp.reason));
        }
        warnings.push(serde_json::json!({"kind": "ill_posed", "message": wp.reason}));
    }
    let names = model.field_names();
    let x = scene.grid();
    let fields = match &scene.initial {
        Initial::File { path, index } => {
            let snap =
                stresslet_io::read_snapshot(Path::new(path), *index, names).map_err(|e| {
                    RunError::Initial {
                        key: "initial.path".into(),
                        message: e.to_string(),
                    }
                })?;
            if snap.x.len() != scene.n {
                return Err(RunError::Initial {
                    key: "initial.path".into(),
                    message: format!(
                        "{path}: snapshot has {} grid points, domain.n = {}",
                        snap.x.len(),
                        scene.n
                    ),
                });
            }
            let l_file = snap
                .x
                .get(1)
                .map_or(0.0, |x1| (x1 - snap.x[0]) * scene.n as f64);
            if (l_file - scene.l).abs() > 1e-9 * scene.l {
                return Err(RunError::Initial {
                    key: "initial.path".into(),
                    message: format!(
                        "{path}: snapshot domain length {l_file} differs from domain.L = {}",
                        scene.l
                    ),
                });
            }
            for (name, v) in &snap.fields {
                if let Some(j) = v.iter().position(|z| !z.is_finite()) {
                    return Err(RunError::Initial {
                        key: "initial.path".into(),
                        message: format!("{path}: field {name} is not finite at x = {}", snap.x[j]),
                    });
                }
            }
            snap.fields.into_iter().map(|(_, v)| v).collect()
        }
        other => {
            initial_fields(other, names, &model.steady_state(), &x, scene.l).unwrap_or_default()
        }
    };
    let stepper = build_stepper(&scene, model, &fields)?;
    Ok(Prepared {
        scene,
        stepper,
        warnings,
        allowed_ill_posed: allow_ill_posed,
    })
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
    pub observers: Vec<Box<dyn Observer + 'a>>,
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

impl Prepared {
    /// Checks the output directory can be used; creates nothing.
    ///
    /// # Errors
    /// [`RunError::Output`] if a run already lives there (and `force` is off) or the path is not a directory.
    pub fn check_output(&self, opts: &RunOptions) -> Result<(), RunError> {
        let dir = &opts.out_dir;
        let err = |message: String| RunError::Output {
            path: dir.display().to_string(),
            message,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(err("exists and is not a directory".into()));
        }
        if dir.join("run.h5").exists() && !opts.force {
            return Err(err(
                "already holds a run (run.h5); choose another --out or pass --force".into(),
            ));
        }
        Ok(())
    }

    /// Runs to `time.t_end`, writing `run.h5` and `summary.json` in `opts.out_dir`.
    ///
    /// # Errors
    /// [`RunError::Output`]/[`RunError::Io`] on file-system failures. A diverging run is not an
    /// error: it returns a summary with `status = "diverged"`.
    pub fn execute(mut self, mut opts: RunOptions) -> Result<Summary, RunError> {
        self.check_output(&opts)?;
        let dir = opts.out_dir.clone();
        std::fs::create_dir_all(&dir).map_err(|e| RunError::Output {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
        let st = &mut self.stepper;
        let names: Vec<&'static str> = st.model().field_names().to_vec();
        let mut diag = Diagnostics::new(&names);
        let mut writer = RunWriter::create(
            &dir.join("run.h5"),
            st.x(),
            &names,
            &diag.names(),
            &self.scene.toml,
            VERSION,
        )?;
        let mut fields: Vec<Vec<f64>> = vec![];
        st.fields_into(&mut fields);
        writer.append_snapshot(0.0, &fields)?;
        diag.record(0.0, 0.0, &fields, st.x(), st.model(), &st.integrals());
        let mut warnings = std::mem::take(&mut self.warnings);
        if st.model().eta() == 0.0 {
            let allow = self.scene.allow_ill_posed || self.allowed_ill_posed;
            opts.observers
                .push(Box::new(LocalWellPosedness::new(allow)));
        }
        if self.scene.blowup.enabled {
            // with walls the box is not periodic: widths stop at the walls
            let period = (!self.scene.walls).then_some(self.scene.l);
            opts.observers
                .push(Box::new(stresslet_blowup::Detector::new(
                    self.scene.blowup.clone(),
                    period,
                )));
        }
        let (t_end, every) = (self.scene.t_end, self.scene.every);
        let mut k_out: u64 = 1;
        let next_out = |k: u64| (k as f64 * every).min(t_end);
        let start = Instant::now();
        let mut status = "completed".to_string();
        let mut reason = None;
        let mut diverged_at = None;
        let mut extra_out: Option<f64> = None;
        while st.t() < t_end {
            if opts
                .interrupt
                .as_ref()
                .is_some_and(|f| f.load(Ordering::Relaxed))
            {
                status = "interrupted".into();
                reason = Some(format!("interrupted at t = {}", st.t()));
                break;
            }
            // The regular cadence, or an earlier time an observer asks for (the blow-up
            // detector densifies output on the approach to a singularity).
            // A requested time is held until reached, so it cannot run ahead of the steps.
            let regular = next_out(k_out);
            let requested = match extra_out {
                Some(r) if r > st.t() => r,
                _ => opts
                    .observers
                    .iter()
                    .filter_map(|o| o.next_output(st.t()))
                    .fold(f64::INFINITY, f64::min),
            };
            extra_out = requested.is_finite().then_some(requested);
            let min_gap = 1e-9 * every;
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
                    st.fields_into(&mut fields);
                    diag.record(rep.t, rep.dt, &fields, st.x(), st.model(), &st.integrals());
                    if let Some(w) = diag.rate_warning_once(rep.t, &fields, st.x(), st.model()) {
                        warnings.push(w);
                    }
                    let mut stop = None;
                    let view = StepView {
                        t: rep.t,
                        dt: rep.dt,
                        x: st.x(),
                        fields: &fields,
                        names: &names,
                        stepper: &**st,
                    };
                    for o in opts.observers.iter_mut() {
                        if let Control::Stop { status, reason } = o.on_step(&view) {
                            stop = Some((status, reason));
                        }
                    }
                    if rep.t >= target || write_anyway || stop.is_some() {
                        writer.append_snapshot(rep.t, &fields)?;
                        writer.append_diagnostics(&diag.drain())?;
                        if rep.t >= regular {
                            k_out += 1;
                        }
                    } else if diag.pending() >= 512 {
                        writer.append_diagnostics(&diag.drain())?;
                    }
                    if let Some(p) = opts.progress.as_deref_mut() {
                        p(rep.t, t_end);
                    }
                    if let Some((s, r)) = stop {
                        status = s;
                        reason = Some(r);
                        break;
                    }
                }
                Err(e) => {
                    let claimed = opts.observers.iter_mut().find_map(|o| o.on_failure(&e));
                    let (s, r) = claimed.unwrap_or_else(|| ("diverged".into(), e.to_string()));
                    status = s;
                    reason = Some(r);
                    diverged_at = Some(match e {
                        StepError::NonFinite { t, x, field } => {
                            serde_json::json!({"t": t, "x": x, "field": field})
                        }
                        StepError::StepSizeTooSmall { t, dt } => {
                            serde_json::json!({"t": t, "dt": dt})
                        }
                        other => serde_json::json!({"message": other.to_string()}),
                    });
                    st.fields_into(&mut fields);
                    break;
                }
            }
        }
        writer.append_diagnostics(&diag.drain())?;
        writer.finish(st.t(), &fields, &status)?;
        let wall = start.elapsed().as_secs_f64();
        let stats = st.stats();
        let last = diag.last_state(&fields, st.model(), &st.integrals());
        let summary = Summary {
            status,
            reason,
            t_final: st.t(),
            steps: stats.accepted,
            rejected_steps: stats.rejected,
            rhs_evals: stats.rhs_evals,
            wall_seconds: wall,
            phi_max: last.0,
            eps_min: last.1,
            mass_rho: last.2,
            mass_phi: last.3,
            snapshots: writer.snapshots(),
            last_state: names
                .iter()
                .enumerate()
                .flat_map(|(i, n)| {
                    let f = &fields[i];
                    let hi = f.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let lo = f.iter().copied().fold(f64::INFINITY, f64::min);
                    let mass = st.integrals().get(i).copied().unwrap_or(f64::NAN);
                    [
                        (format!("{n}_max"), hi),
                        (format!("{n}_min"), lo),
                        (format!("mass_{n}"), mass),
                    ]
                })
                .collect(),
            diverged_at,
            warnings,
            reports: opts.observers.iter().filter_map(|o| o.report()).collect(),
        };
        stresslet_io::write_json_atomic(&dir.join("summary.json"), &summary)?;
        Ok(summary)
    }
}
