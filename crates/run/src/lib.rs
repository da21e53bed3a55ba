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
mod driver;
mod outdir;
mod wellposed;

pub use blowup::{analyse_blowup, BlowupAnalysis, BlowupOptions};
pub use convergence::{convergence, Convergence, LadderRun};

pub use diagnostics::Diagnostics;
pub use driver::{Driver, End, MemorySink, Pause, Sink};
pub use outdir::MAX_SNAPSHOTS;
pub use stresslet_model::{Control, Observer, Status, StepView};
pub use wellposed::LocalWellPosedness;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use stresslet_fv::{FvConfig, FvStepper, Limiter};
use stresslet_imex::TimeConfig;
use stresslet_io::{DirLock, RunWriter, Summary};
use stresslet_model::{linear, Model, Stepper};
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
    /// A run cannot be resumed (no or foreign checkpoint, mismatched run file).
    #[error("cannot resume: {0}")]
    Resume(String),
    /// I/O failure while running.
    #[error(transparent)]
    Io(#[from] stresslet_io::IoError),
}

impl RunError {
    /// Whether the error is the user's input (exit code 2) rather than a failure while running.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, RunError::Io(_))
    }

    fn output(dir: &Path, message: impl std::fmt::Display) -> Self {
        RunError::Output {
            path: dir.display().to_string(),
            message: message.to_string(),
        }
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
    if let Some(td) = &scene.two_d {
        let stresslet_scene::ModelSpec::Mixture(p) = &scene.model else {
            return Err(RunError::Initial {
                key: "model".into(),
                message: "dim = 2 solves the mixture".into(),
            });
        };
        let mixture = stresslet_model::Mixture::new(p.clone()).map_err(|e| initial_error(&e))?;
        let cfg = stresslet_spectral2d::Spectral2dConfig {
            nx: td.nx,
            ny: td.ny,
            lx: td.lx,
            ly: td.ly,
            mu: td.mu,
            eta_s: td.eta_s,
            dealias: scene.dealias > 1.0,
            time: TimeConfig {
                scheme,
                dt: scene.dt,
                tol: scene.tol,
                dt_min: scene.dt_min,
                dt_max: scene.dt_max,
            },
            mask: td.mask(),
            kappa: td.kappa(),
        };
        let st = stresslet_spectral2d::Spectral2dStepper::new(Arc::new(mixture), cfg, fields)
            .map_err(|e| initial_error(&e))?;
        return Ok(Box::new(st));
    }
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
    if let Some(td) = &scene.two_d {
        // 3 fields × 2 halves of ny(nx/2+1) complex coefficients × (state, 6 ARK stages ×2,
        // SBDF history, stage scratch), plus 8 grid and 7 spectrum scratch arrays
        let n = td.nx as f64 * td.ny as f64;
        return 3.0 * n * 16.0 * 20.0 + 8.0 * n * 8.0 + 7.0 * n * 8.0 + 2.0 * n * 8.0;
    }
    let ng = if scene.walls { 2 * scene.n } else { scene.n } as f64;
    let nf = n_fields as f64;
    let coefficients = nf * (ng / 2.0 + 1.0) * 16.0 * 20.0;
    let grids = (nf + 8.0) * ng * scene.dealias.max(1.0) * 8.0 * 2.0;
    coefficients + grids
}

/// Memory the machine can give (`MemAvailable` of /proc/meminfo), if known.
pub fn available_memory() -> Option<f64> {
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

/// Checks that the linear analysis of a scene (its `domain.n / 2` box modes and `nq` points of a
/// continuum curve) fits in the machine's free memory, before anything is allocated.
///
/// # Errors
/// [`RunError::Scene`] naming `domain.n` (or `--nq`) with the sizes.
pub fn check_linear(scene: &Scene, nq: usize) -> Result<(), RunError> {
    let limit = available_memory().unwrap_or(f64::INFINITY).min(1e15);
    // per point: q, the eigenvalues and their copies in the report (≈ 16 numbers)
    let per = 16.0 * 8.0;
    let modes = scene
        .two_d
        .as_ref()
        .map_or(scene.n as f64 / 2.0, |td| td.nx as f64 * td.ny as f64 / 2.0);
    for (key, count) in [("domain.n", modes), ("--nq", nq as f64)] {
        if count * per > 0.5 * limit {
            return Err(RunError::Scene(SceneError::Invalid {
                key: key.into(),
                message: format!(
                    "{count:e} points of the dispersion curve need about {:.1} GiB, more than half the {:.1} GiB this machine has free",
                    count * per / 2f64.powi(30),
                    limit / 2f64.powi(30)
                ),
            }));
        }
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
    if let Some(td) = &scene.two_d {
        let fields = initial_2d(&scene, td, &*model)?;
        let xs: Vec<f64> = (0..td.nx * td.ny).map(|i| td.point(i).0).collect();
        check_densities(&fields, &*model, &xs)?;
        let stepper = build_stepper(&scene, model, &fields)?;
        return Ok(Prepared {
            scene,
            stepper,
            warnings,
            allowed_ill_posed: allow_ill_posed,
        });
    }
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
            let grid = scene.grid();
            let dx = scene.l / scene.n as f64;
            if (snap.x[0] - grid[0]).abs() > 1e-9 * dx {
                let on = |x0: f64| {
                    if x0.abs() <= 1e-9 * dx {
                        "nodes j L/n (a periodic spectral run)"
                    } else {
                        "cell centres (j + 1/2) L/n (a run with walls or finite volumes)"
                    }
                };
                return Err(RunError::Initial {
                    key: "initial.path".into(),
                    message: format!(
                        "{path}: the snapshot lies on {}, this run's grid on {}: loading it would shift the state by half a cell",
                        on(snap.x[0]),
                        on(grid[0])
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
                        message: format!(
                            "{path}: field {name} is not finite at x = {:.6e}",
                            snap.x[j]
                        ),
                    });
                }
            }
            snap.fields.into_iter().map(|(_, v)| v).collect()
        }
        other => {
            initial_fields(other, names, &model.steady_state(), &x, scene.l).unwrap_or_default()
        }
    };
    check_densities(&fields, &*model, &x)?;
    let stepper = build_stepper(&scene, model, &fields)?;
    Ok(Prepared {
        scene,
        stepper,
        warnings,
        allowed_ill_posed: allow_ill_posed,
    })
}

/// The species densities (ρ for one species; ρ1 = ρ + φ and ρ2 = ρ − φ for the mixture) start
/// non-negative: a negative concentration is no physical state (the finite-volume method
/// refused it; the spectral one took it without a word).
fn check_densities(fields: &[Vec<f64>], model: &dyn Model, x: &[f64]) -> Result<(), RunError> {
    let d0 = usize::from(model.has_strain());
    for (k, row) in model.species().iter().enumerate() {
        let n = fields.first().map_or(0, Vec::len);
        for j in 0..n {
            let v: f64 = row
                .iter()
                .enumerate()
                .map(|(d, w)| w * fields.get(d0 + d).map_or(0.0, |f| f[j]))
                .sum();
            if v < 0.0 {
                return Err(RunError::Initial {
                    key: "initial".into(),
                    message: format!(
                        "species {} of the initial state is negative ({v:e}) at grid point {j} (x = {:e}): densities must be >= 0 (lower the perturbation amplitude)",
                        k + 1,
                        x.get(j).copied().unwrap_or(f64::NAN)
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The initial fields of a 2D scene on its row-major ny × nx grid.
fn initial_2d(
    scene: &Scene,
    td: &stresslet_scene::TwoD,
    model: &dyn Model,
) -> Result<Vec<Vec<f64>>, RunError> {
    let names = model.field_names();
    let steady = model.steady_state();
    let n = td.nx * td.ny;
    if let Some(modes) = &td.modes {
        let mut f: Vec<Vec<f64>> = steady.iter().map(|s| vec![*s; n]).collect();
        for m in modes {
            let Some(k) = names.iter().position(|nm| *nm == m.field) else {
                return Err(RunError::Initial {
                    key: "initial.modes".into(),
                    message: format!("no field `{}` (fields: {})", m.field, names.join(", ")),
                });
            };
            for (i, v) in f[k].iter_mut().enumerate() {
                let (x, y) = td.point(i);
                let arg = 2.0
                    * std::f64::consts::PI
                    * (m.n.0 as f64 * x / td.lx + m.n.1 as f64 * y / td.ly);
                *v += m.amp * (arg + m.phase).cos();
            }
        }
        return Ok(f);
    }
    if matches!(scene.initial, Initial::File { .. }) {
        return Err(RunError::Initial {
            key: "initial.kind".into(),
            message: "\"file\" is not supported in 2D (use steady, noise or modes)".into(),
        });
    }
    let x: Vec<f64> = (0..n).map(|i| td.point(i).0).collect();
    initial_fields(&scene.initial, names, &steady, &x, td.lx).ok_or_else(|| RunError::Initial {
        key: "initial".into(),
        message: "this initial kind does not apply to a 2D scene".into(),
    })
}

/// Creates the run file for a driver's stepper (2D runs get `/y` and ny × nx planes).
///
/// # Errors
/// [`RunError::Io`] if it cannot be created.
pub fn create_run_file(path: &Path, driver: &Driver) -> Result<RunWriter, RunError> {
    let st = driver.stepper();
    let diag = driver.diagnostic_names();
    let mut w = match st.grid2d() {
        Some((xs, ys)) => RunWriter::create_2d(
            path,
            xs,
            ys,
            driver.names(),
            &diag,
            &driver.scene.toml,
            VERSION,
        )?,
        None => RunWriter::create(
            path,
            st.x(),
            driver.names(),
            &diag,
            &driver.scene.toml,
            VERSION,
        )?,
    };
    w.set_run_id(driver.run_id())?;
    Ok(w)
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
    pub observers: Vec<Box<dyn Observer + Send + 'a>>,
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
    let points = scene
        .two_d
        .as_ref()
        .map_or_else(|| scene.grid().len(), |td| td.nx * td.ny);
    let fields = vec![model.steady_state(); points];
    let fields: Vec<Vec<f64>> = (0..model.n_fields())
        .map(|f| fields.iter().map(|s| s[f]).collect())
        .collect();
    let stepper = build_stepper(&scene, model, &fields)?;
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
    let state: usize = stepper
        .save_state()
        .arrays
        .iter()
        .map(|(_, a)| a.len())
        .sum();
    let values = stepper.x().len() * stepper.model().n_fields();
    (1 << 20) + 8 * (2 * state + 2 * values) as u64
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
    writer.set_reserve(reserve_bytes(driver.stepper()));
    match drive_loop(driver, writer, dir, progress, interrupt) {
        Ok(s) => Ok(s),
        Err(e) => {
            // the reserve is for exactly this: the last good state and how the run stopped
            writer.set_reserve(0);
            let message = e.to_string();
            let _ = write_checkpoint(driver, writer, dir);
            let mut summary = driver.summary(Some(Status::Failed), writer.counts());
            summary.reason = Some(format!("{message} (at t = {})", driver.stepper().t()));
            let _ = writer.finish(driver.stepper().t(), driver.fields(), Status::Failed);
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
    let summary = driver.summary(status, writer.counts());
    writer.finish(driver.stepper().t(), driver.fields(), summary.status)?;
    stresslet_io::write_json_atomic(&dir.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The first multiple of `c` after `t`.
fn next_multiple(t: f64, c: f64) -> f64 {
    ((t / c) * (1.0 + 1e-12)).floor().max(0.0) * c + c
}
