//! `stresslet`: run scenes, linear stability, and (later) sweeps from the command line.
//!
//! Exit codes: 0 success, 2 bad input (scene, arguments, files), 3 the run diverged (its last
//! good state is saved), 4 the blow-up detector stopped the run at a finite-time singularity
//! (estimates in summary.json), 130 interrupted (SIGINT/SIGTERM), 1 any other failure.

#![allow(clippy::print_stdout)] // the CLI prints its results

mod continuation;
mod oom;
mod progress;

#[global_allocator]
static ALLOCATOR: oom::Guarded = oom::Guarded;

use anyhow::Context;
use clap::{Parser, Subcommand};
use progress::Progress;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use stresslet_model::linear;

#[derive(Parser)]
#[command(
    name = "stresslet",
    version,
    about = "Active hydrodynamics of cytoskeletal stresslets"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene: writes DIR/run.h5 and DIR/summary.json (and DIR/checkpoint.h5 when
    /// interrupted or with output.checkpoint_every).
    Run {
        /// Scene file, or the name of a bundled scene (see `stresslet scenes`).
        #[arg(required_unless_present = "resume")]
        scene: Option<String>,
        /// Continue the interrupted run in DIR from its checkpoint.h5 (the scene is the stored one).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "set", "out", "force", "allow_ill_posed"])]
        resume: Option<PathBuf>,
        /// With --resume: continue to this end time instead of the scene's (extends a
        /// completed run that has a final checkpoint, see output.checkpoint_every).
        #[arg(long, requires = "resume")]
        t_end: Option<f64>,
        /// Override a scene key: --set params.B=8 --set domain.n=1024 (value parsed as TOML).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output directory [default: out/<scene name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing run in the output directory.
        #[arg(long)]
        force: bool,
        /// Run even if the problem is ill posed (the answer is then set by the grid).
        #[arg(long)]
        allow_ill_posed: bool,
        /// Also write a kymograph PNG of each field into the output directory (2D: the last
        /// snapshot of each field).
        #[arg(long)]
        plot: bool,
        /// 2D runs: write every snapshot of phi and eps as PNG frames into DIR/frames/.
        #[arg(long)]
        frames: bool,
    },
    /// Linear stability of a scene's homogeneous state: phase, fastest mode, dispersion curve.
    Linear {
        /// Scene file or bundled scene name.
        scene: String,
        /// Override a scene key.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Write the dispersion curve as a PNG.
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
        /// Evaluate the dispersion curve on a continuum grid up to this q (default: the box modes).
        #[arg(long)]
        q_max: Option<f64>,
        /// Points of the continuum grid.
        #[arg(long, default_value_t = 400)]
        nq: usize,
    },
    /// List the bundled scenes with their descriptions.
    Scenes,
    /// Measure the speed/accuracy trade of a scene: a refinement ladder per method against a
    /// converged spectral reference (writes convergence.{csv,md,json,png}).
    Convergence {
        /// Scene file or bundled scene name (its initial condition must not be noise).
        scene: String,
        /// Override a scene key.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Compare at this time.
        #[arg(long)]
        t_end: f64,
        /// Methods to include.
        #[arg(long, value_delimiter = ',', default_value = "spectral,fv")]
        methods: Vec<String>,
        /// Output directory [default: out/<scene name>-convergence].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a parameter sweep: DIR/points.csv (one row per point, appended as each finishes),
    /// DIR/sweep.h5 and DIR/phase_diagram.png.
    Sweep {
        /// The sweep file (see configs/sweeps/).
        sweep: PathBuf,
        /// Output directory [default: out/<sweep file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue a sweep in DIR, skipping the points already finished.
        #[arg(long)]
        resume: bool,
        /// Run only part I of N disjoint parts (for job arrays), e.g. --shard 3/8.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Join the parts of a sharded sweep into one result.
    SweepMerge {
        /// The part directories.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Merge even if the parts do not hold every point (otherwise refused, naming the
        /// missing shards).
        #[arg(long)]
        partial: bool,
    },
    /// Plot an existing run (DIR or DIR/run.h5): a kymograph (1D), a snapshot (a profile in
    /// 1D, a map in 2D), the diagnostics against t, or a movie (an animated GIF of the
    /// snapshots on one colour range). Writes into the run's directory unless --out.
    Plot {
        /// The run directory or its run.h5.
        run: PathBuf,
        /// What to draw [default: kymograph on a line, snapshot on a plane].
        #[arg(long, value_enum)]
        kind: Option<PlotKind>,
        /// The field [default: every field; a movie: the last density].
        #[arg(long)]
        field: Option<String>,
        /// Snapshot time (the nearest snapshot) [default: the last].
        #[arg(long)]
        t: Option<f64>,
        /// Output file (one field) or directory [default: the run's directory].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Continue a branch of travelling (or steady) waves, or with --orbit of periodic orbits,
    /// in one scene parameter: Newton on the co-moving equations (or shooting), pseudo-
    /// arclength steps, each point's stability and the bifurcations between points (writes
    /// branch.csv, branch.h5, branch.json, branch.png; docs/continuation.md).
    Continue(continuation::Args),
    /// The tension chains of a 2D run's snapshot: the ridges of a field (default phi) as a graph
    /// of chains, junctions and ends, with each chain's length, curvature and tension (the
    /// isotropic stress integrated across it) and each junction's valence and angles (writes
    /// chains.json and chains.png, the chains drawn over the field, beside the run, and
    /// cell_stress.png and cell_strain.png, the stress and the strain with the chains, the
    /// anchors, the cell's outline and, at the last state of a free cell, displacement arrows;
    /// docs/cell.md).
    Chains {
        /// The run directory or its run.h5.
        run: PathBuf,
        /// Snapshot time (the nearest snapshot) [default: the last].
        #[arg(long)]
        t: Option<f64>,
        /// The field whose ridges are the chains.
        #[arg(long, default_value = "phi")]
        field: String,
        /// A cell is in a chain's band when the field exceeds mean + LEVEL × (max − mean).
        #[arg(long, default_value_t = 0.3)]
        level: f64,
        /// Free-ended branches shorter than this many cells are pruned.
        #[arg(long, default_value_t = 4)]
        min_cells: usize,
    },
    /// Label the concentrated structures of a 3D run's snapshots as sheets, lines or punctae:
    /// the connected regions where the field exceeds mean + LEVEL × (max − mean), each by the
    /// curvature (Hessian eigenvalues) at its highest point. Writes structures.json (per
    /// snapshot: counts and volume fractions by kind, and every structure) and structures.png
    /// (counts against t).
    Structures {
        /// The run directory or its run.h5.
        run: PathBuf,
        /// The field whose concentrations are labelled.
        #[arg(long, default_value = "phi")]
        field: String,
        /// A point belongs to a structure where the field exceeds mean + LEVEL × (max − mean).
        #[arg(long, default_value_t = 0.5)]
        level: f64,
        /// A curvature counts as large when it is at least RATIO times the largest (a width at
        /// most 1/sqrt(RATIO) times the narrowest).
        #[arg(long, default_value_t = 0.25)]
        ratio: f64,
    },
    /// Re-analyse a finished run's blow-up: t0, x0, p, r with errors, the self-similar
    /// collapse and the power-law fit (writes blowup.json, blowup.h5 and blowup.png).
    Blowup {
        /// The run file (DIR/run.h5).
        run: PathBuf,
        /// Field whose peak is analysed [default: the scene's blowup.field, else the last].
        #[arg(long)]
        field: Option<String>,
        /// Fit only where the peak value lies in [LO, HI] (e.g. --range 1,8).
        #[arg(long, value_name = "LO,HI", value_delimiter = ',')]
        range: Option<Vec<f64>>,
        /// Fit the last factor-WINDOW rise of the peak [default: the scene's blowup.window].
        #[arg(long)]
        window: Option<f64>,
        /// Output directory [default: the run's directory].
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// What `stresslet plot` draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlotKind {
    /// x against t, coloured by the field (1D runs)
    Kymograph,
    /// one snapshot: a profile (1D) or a map at equal aspect (2D)
    Snapshot,
    /// the per-step diagnostics against t
    Diagnostics,
    /// an animated GIF of the snapshots, on one colour range
    Movie,
}

/// An error that is the user's input: exit code 2.
#[derive(Debug)]
struct InputError(String);
impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for InputError {}

fn input<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::Error::new(InputError(e.to_string()))
}

/// Library errors that know whether they are the user's input (exit 2) or a failure (exit 1).
trait Classified: std::error::Error + Send + Sync + 'static {
    fn is_input(&self) -> bool;
}
impl Classified for stresslet_run::RunError {
    fn is_input(&self) -> bool {
        self.is_input_error()
    }
}
impl Classified for stresslet_sweep::SweepError {
    fn is_input(&self) -> bool {
        self.is_input_error()
    }
}
fn classified<E: Classified>(e: E) -> anyhow::Error {
    if e.is_input() {
        input(e)
    } else {
        anyhow::Error::new(e)
    }
}

/// A run's error: the user's input (a bad or busy output directory: exit 2), or a failure
/// while running (a write that failed: exit 1, the run file then says `failed`).
fn run_failed(e: stresslet_run::RunError) -> anyhow::Error {
    if e.is_input_error() {
        input(e)
    } else {
        anyhow::Error::new(e).context("run failed")
    }
}

/// A flag that SIGINT/SIGTERM set: the work in hand finishes, files are closed, exit 130.
fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::Relaxed));
    flag
}

fn main() -> ExitCode {
    // a closed pipe ends the command quietly, as other Unix tools do (`stresslet linear S | head`),
    // instead of a panic in println!
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE, before any thread starts
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match dispatch(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            if err.downcast_ref::<InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.cmd {
        Cmd::Run {
            scene,
            resume,
            t_end,
            set,
            out,
            force,
            allow_ill_posed,
            plot,
            frames,
        } => match (resume, scene) {
            (Some(dir), _) => run_resume(&dir, t_end, plot, frames),
            (None, Some(scene)) => run(&scene, &set, out, force, allow_ill_posed, plot, frames),
            (None, None) => Err(input(anyhow::anyhow!("run: give a scene or --resume DIR"))),
        },
        Cmd::Linear {
            scene,
            set,
            json,
            plot,
            q_max,
            nq,
        } => linear_cmd(&scene, &set, json, plot.as_deref(), q_max, nq),
        Cmd::Sweep {
            sweep,
            out,
            resume,
            shard,
            threads,
        } => sweep_cmd(&sweep, out, resume, shard.as_deref(), threads),
        Cmd::SweepMerge {
            parts,
            out,
            partial,
        } => {
            let parts: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
            let n = stresslet_sweep::merge(&parts, &out, partial).map_err(classified)?;
            println!("{}: {n} points merged", out.display());
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Convergence {
            scene,
            set,
            t_end,
            methods,
            out,
        } => convergence_cmd(&scene, &set, t_end, &methods, out),
        Cmd::Continue(args) => continuation::run(args),
        Cmd::Blowup {
            run,
            field,
            range,
            window,
            out,
        } => blowup_cmd(&run, field, range, window, out),
        Cmd::Chains {
            run,
            t,
            field,
            level,
            min_cells,
        } => chains_cmd(&run, t, &field, level, min_cells),
        Cmd::Structures {
            run,
            field,
            level,
            ratio,
        } => structures_cmd(&run, &field, level, ratio),
        Cmd::Plot {
            run,
            kind,
            field,
            t,
            out,
        } => plot_cmd(&run, kind, field.as_deref(), t, out.as_deref()),
        Cmd::Scenes => {
            let mut out = String::new();
            let names = stresslet_scene::bundled_names();
            let w = names.iter().map(|n| n.len()).max().unwrap_or(8);
            for name in names {
                let s = stresslet_scene::load(name, &[]).map_err(input)?;
                out.push_str(&format!(
                    "{name:<w$} {:<8} {}\n",
                    s.model_name(),
                    s.description
                ));
            }
            print!("{out}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn run(
    scene: &str,
    set: &[String],
    out: Option<PathBuf>,
    force: bool,
    allow: bool,
    plot: bool,
    frames: bool,
) -> anyhow::Result<ExitCode> {
    let scene = stresslet_scene::load(scene, set).map_err(input)?;
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    utf8_path(&out, "--out")?;
    let prepared = stresslet_run::prepare(scene, allow)
        .map_err(|e| input(e.ill_posed_switch("--allow-ill-posed")))?;
    let mut opts = stresslet_run::RunOptions::new(&out);
    opts.force = force;
    prepared.check_output(&opts).map_err(input)?;
    opts.interrupt = Some(interrupt_flag());
    let t_end = prepared.scene.t_end;
    let fields: Vec<&'static str> = prepared.scene.model.field_names().to_vec();
    let mut bar = Progress::new(1000, "t = {msg}", "steps");
    let mut progress = |t: f64, t_end: f64| bar.time(t, t_end);
    opts.progress = Some(&mut progress);
    let summary = prepared.execute(opts).map_err(run_failed)?;
    bar.finish();
    report_run(&out, &summary, t_end, &fields, plot, frames)
}

/// A PNG to be written at `p`: its directory exists and `p` is not a directory (checked before
/// any computing, so a bad path is an input error, exit 2).
fn png_path(p: &Path, what: &str) -> anyhow::Result<()> {
    let parent = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(input(format!(
            "{what} {}: {} is not a directory",
            p.display(),
            parent.display()
        )));
    }
    if p.is_dir() {
        return Err(input(format!("{what} {}: is a directory", p.display())));
    }
    Ok(())
}

/// HDF5 and summary.json name their files as UTF-8: other paths are refused up front.
fn utf8_path(p: &Path, what: &str) -> anyhow::Result<()> {
    if p.to_str().is_none() {
        return Err(input(format!(
            "{what} {}: the path is not valid UTF-8 (HDF5 file names must be)",
            p.display()
        )));
    }
    Ok(())
}

fn run_resume(
    dir: &Path,
    t_end: Option<f64>,
    plot: bool,
    frames: bool,
) -> anyhow::Result<ExitCode> {
    utf8_path(dir, "--resume")?;
    let mut opts = stresslet_run::RunOptions::new(dir);
    opts.interrupt = Some(interrupt_flag());
    let mut bar = Progress::new(1000, "t = {msg}", "steps");
    let mut progress = |t: f64, t_end: f64| bar.time(t, t_end);
    opts.progress = Some(&mut progress);
    let summary = stresslet_run::resume_to(opts, t_end).map_err(run_failed)?;
    bar.finish();
    let scene = stresslet_run::stored_scene(dir).map_err(input)?;
    let fields: Vec<&'static str> = scene.model.field_names().to_vec();
    report_run(
        dir,
        &summary,
        t_end.unwrap_or(scene.t_end),
        &fields,
        plot,
        frames,
    )
}

fn report_run(
    out: &Path,
    summary: &stresslet_io::Summary,
    t_end: f64,
    prepared_fields: &[&'static str],
    plot: bool,
    frames: bool,
) -> anyhow::Result<ExitCode> {
    if plot || frames {
        kymographs(out, frames).context("plotting failed")?;
    }
    // the last density's maximum (phi for mixtures, rho for single species) and eps_min
    let last = prepared_fields.last().copied().unwrap_or("phi");
    let mut extrema = format!(
        "{last}_max = {:.6}",
        summary
            .last_state
            .get(&format!("{last}_max"))
            .copied()
            .unwrap_or(f64::NAN)
    );
    if let Some(e) = summary.last_state.get("eps_min") {
        extrema.push_str(&format!(", eps_min = {e:.6}"));
    }
    println!(
        "{}: status {} at t = {:.6} of {t_end} ({} steps, {:.3} s); {extrema}; wrote {}",
        out.display(),
        summary.status,
        summary.t_final,
        summary.steps,
        summary.wall_seconds,
        out.join("run.h5").display()
    );
    for w in &summary.warnings {
        eprintln!(
            "warning: {}",
            w.get("message")
                .and_then(|m| m.as_str())
                .unwrap_or_default()
        );
    }
    if let Some(r) = &summary.reason {
        eprintln!("{}: {r}", summary.status);
    }
    Ok(ExitCode::from(summary.status.exit_code()))
}

fn sweep_cmd(
    path: &Path,
    out: Option<PathBuf>,
    resume: bool,
    shard: Option<&str>,
    threads: usize,
) -> anyhow::Result<ExitCode> {
    let spec = stresslet_sweep::SweepSpec::load(path).map_err(input)?;
    let shard = match shard {
        None => None,
        Some(s) => {
            let parsed = s
                .split_once('/')
                .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)))
                .filter(|&(i, n)| i >= 1 && i <= n);
            Some(
                parsed
                    .ok_or_else(|| input(format!("--shard {s}: expected I/N with 1 <= I <= N")))?,
            )
        }
    };
    let out = out.unwrap_or_else(|| {
        PathBuf::from("out").join(
            path.file_stem()
                .map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned()),
        )
    });
    utf8_path(&out, "--out")?;
    // more threads than this is a typo, not a machine (and would exhaust the process)
    const MAX_THREADS: usize = 4096;
    if threads > MAX_THREADS {
        return Err(input(format!(
            "--threads {threads}: at most {MAX_THREADS} (0: one per core)"
        )));
    }
    let flag = interrupt_flag();
    let bar = std::sync::Mutex::new(Progress::new(
        spec.len() as u64,
        "{pos}/{len} {msg}",
        "points",
    ));
    let progress = |done: usize, total: usize, failed: usize| {
        if let Ok(mut b) = bar.lock() {
            b.count(done, total, Some(failed));
        }
    };
    let opts = stresslet_sweep::SweepOptions {
        threads,
        resume,
        shard,
        progress: Some(&progress),
        interrupt: Some(flag.clone()),
    };
    let n = stresslet_sweep::run_sweep(&spec, &out, &opts).map_err(classified)?;
    if let Ok(b) = bar.lock() {
        b.finish();
    }
    println!(
        "{}: {n} points computed ({} in the sweep); wrote points.csv, sweep.h5, phase_diagram.png",
        out.display(),
        spec.len()
    );
    if flag.load(Ordering::Relaxed) {
        eprintln!("interrupted: resume with --resume");
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

fn convergence_cmd(
    scene: &str,
    set: &[String],
    t_end: f64,
    methods: &[String],
    out: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    let scene = stresslet_scene::load(scene, set).map_err(input)?;
    for m in methods {
        if !["spectral", "fv", "moving"].contains(&m.as_str()) {
            return Err(input(format!(
                "--methods {m}: unknown (known: spectral, fv, moving)"
            )));
        }
    }
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(input(format!("--t-end {t_end}: must be finite and > 0")));
    }
    let methods: Vec<&str> = methods.iter().map(String::as_str).collect();
    let out =
        out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-convergence", scene.name)));
    // the output directory is made before the (long) computation, so a bad path fails at once
    utf8_path(&out, "--out")?;
    if out.exists() && !out.is_dir() {
        return Err(input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(&out).map_err(|e| input(format!("--out {}: {e}", out.display())))?;
    let _lock = stresslet_io::DirLock::acquire(&out)
        .map_err(|e| input(format!("--out {}: {e}", out.display())))?;
    let mut bar = Progress::new(1, "{pos}/{len}", "runs");
    let mut progress = |i: usize, n: usize| bar.count(i, n, None);
    let c =
        stresslet_run::convergence(&scene, t_end, &methods, &mut progress).map_err(classified)?;
    bar.finish();
    c.write(&out).context("writing the convergence table")?;
    print!("{}", c.markdown());
    println!("wrote {}/convergence.{{csv,md,json,png}}", out.display());
    Ok(ExitCode::SUCCESS)
}

fn blowup_cmd(
    run: &Path,
    field: Option<String>,
    range: Option<Vec<f64>>,
    window: Option<f64>,
    out: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    // a run's directory or its run.h5, as the other commands take it
    let (run_h5, _) = run_file(run)?;
    let run = run_h5.as_path();
    let range = match range.as_deref() {
        None => None,
        Some(&[lo, hi]) if lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi => {
            Some((lo, hi))
        }
        Some(v) => return Err(input(format!("--range {v:?}: need 0 < LO < HI"))),
    };
    if let Some(w) = window.filter(|w| !(w.is_finite() && *w > 1.0)) {
        return Err(input(format!("--window {w}: must be > 1")));
    }
    // the products go beside the run (or into --out): not while a run writes there
    let dir = out.clone().unwrap_or_else(|| {
        run.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    });
    let _lock = if dir.is_dir() {
        Some(
            stresslet_io::DirLock::acquire(&dir)
                .map_err(|e| input(format!("{}: {e}", dir.display())))?,
        )
    } else {
        None
    };
    let opts = stresslet_run::BlowupOptions {
        field,
        range,
        window,
        out_dir: out,
    };
    let a = stresslet_run::analyse_blowup(run, &opts).map_err(classified)?;
    let e = &a.estimate;
    println!(
        "{}: {} peak diverges at t0 = {:.5} ± {:.1e} (linear check {:.5}), x0 = {:.4} ± {:.1e}; p = {:.3} ± {:.3}, r = {:.3} ± {:.3} ({} points, t in [{:.4}, {:.4}], growth ×{:.1})",
        a.run, a.field, e.t0, e.t0_err, e.t0_linear, e.x0, e.x0_err, e.p, e.p_err, e.r, e.r_err,
        e.points, e.t_first, e.t_last, e.growth
    );
    println!("wrote {}", a.files.join(", "));
    Ok(ExitCode::SUCCESS)
}

/// `stresslet plot`: re-plots an existing run.
/// A run's file (DIR/run.h5 or the file itself), its directory and its data.
fn open_run(run: &Path) -> anyhow::Result<(PathBuf, PathBuf, stresslet_io::RunData)> {
    let (file, dir) = run_file(run)?;
    let data = stresslet_io::read_run(&file).map_err(input)?;
    Ok((file, dir, data))
}

/// A run's file (DIR/run.h5 or the file named) and its directory.
fn run_file(run: &Path) -> anyhow::Result<(PathBuf, PathBuf)> {
    let file = if run.is_dir() {
        run.join("run.h5")
    } else {
        run.to_path_buf()
    };
    if !file.is_file() {
        return Err(input(format!("{}: no run.h5 there", run.display())));
    }
    let dir = file
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok((file, dir))
}

/// The snapshot nearest `t` (the last without), refusing a non-finite `--t`.
fn snapshot_index(times: &[f64], t: Option<f64>) -> anyhow::Result<usize> {
    match t {
        None => Ok(times.len().saturating_sub(1)),
        Some(tt) if tt.is_finite() => Ok((0..times.len())
            .min_by(|&a, &b| (times[a] - tt).abs().total_cmp(&(times[b] - tt).abs()))
            .unwrap_or(0)),
        Some(tt) => Err(input(format!("--t {tt}: must be finite"))),
    }
}

/// `stresslet structures`: sheets, lines and punctae of every snapshot of a 3D run, into
/// structures.json and structures.png beside the run.
fn structures_cmd(run: &Path, field: &str, level: f64, ratio: f64) -> anyhow::Result<ExitCode> {
    use stresslet_blowup::box3::{structures, BoxField, Structure};
    for (key, v) in [("--level", level), ("--ratio", ratio)] {
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            return Err(input(format!("{key} {v}: must be in (0, 1)")));
        }
    }
    // one snapshot at a time: a 3D run's series need not fit in memory
    let (file, dir) = run_file(run)?;
    let data = stresslet_io::RunFrames::open(&file).map_err(input)?;
    if data.z.is_empty() {
        return Err(input(format!(
            "{}: the run is not 3D; structures are labelled in a box (2D runs: `stresslet chains`)",
            file.display()
        )));
    }
    let names: Vec<&str> = data.names.iter().map(String::as_str).collect();
    if !names.contains(&field) {
        return Err(input(format!(
            "--field {field}: the run has fields {}{}",
            names.join(", "),
            stresslet_scene::did_you_mean(field, &names)
        )));
    }
    if data.t.is_empty() {
        return Err(input(format!(
            "{}: the run has no snapshots",
            file.display()
        )));
    }
    let kinds = [Structure::Sheet, Structure::Line, Structure::Punctum];
    let mut rows = vec![];
    let mut counts: Vec<Vec<f64>> = vec![vec![]; 3];
    let mut table = format!(
        "{:>10} {:>7} {:>7} {:>8} {:>12} {:>12} {:>12}\n",
        "t", "sheets", "lines", "punctae", "vol sheets", "vol lines", "vol punctae"
    );
    let mut bar = Progress::new(data.t.len() as u64, "structures {pos}/{len}", "structures");
    for (k, t) in data.t.iter().enumerate() {
        let u = data.frame(field, k).map_err(input)?;
        bar.inc(data.t.len());
        let found = structures(
            BoxField {
                u: &u,
                axes: [&data.x, &data.y, &data.z],
            },
            level,
            ratio,
        );
        let of = |k: Structure| found.iter().filter(move |s| s.kind == k);
        let n: Vec<usize> = kinds.iter().map(|&k| of(k).count()).collect();
        let vol: Vec<f64> = kinds
            .iter()
            .map(|&k| of(k).map(|s| s.volume_fraction).sum::<f64>() + 0.0)
            .collect();
        for (c, v) in counts.iter_mut().zip(&n) {
            c.push(*v as f64);
        }
        table.push_str(&format!(
            "{:>10} {:>7} {:>7} {:>8} {:>12.3e} {:>12.3e} {:>12.3e}\n",
            stresslet_io::plot::tick(*t),
            n[0],
            n[1],
            n[2],
            vol[0],
            vol[1],
            vol[2]
        ));
        rows.push(serde_json::json!({
            "t": t,
            "counts": {"sheet": n[0], "line": n[1], "punctum": n[2]},
            "volume_fractions": {"sheet": vol[0], "line": vol[1], "punctum": vol[2]},
            "structures": found,
        }));
    }
    let report = serde_json::json!({
        "run": file.display().to_string(),
        "field": field,
        "level": level,
        "ratio": ratio,
        "method": "connected regions (6-neighbour, periodic) of field > mean + level (max - mean); each labelled by the number of Hessian eigenvalues at its highest point that are negative and at least ratio times the most negative: 1 sheet, 2 line, 3 punctum",
        "snapshots": rows,
    });
    bar.finish();
    stresslet_io::write_json_atomic(&dir.join("structures.json"), &report)?;
    let columns: Vec<(&str, &[f64])> = ["sheets", "lines", "punctae"]
        .into_iter()
        .zip(counts.iter().map(Vec::as_slice))
        .collect();
    let png = dir.join("structures.png");
    stresslet_io::plot::diagnostics(
        &png,
        &data.t,
        &columns,
        &format!("structures of {field} (level {level}, ratio {ratio})"),
    )?;
    print!("{table}");
    println!(
        "wrote {}, {}",
        dir.join("structures.json").display(),
        png.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `stresslet chains`: the chain graph of one snapshot, into chains.json beside the run.
fn chains_cmd(
    run: &Path,
    t: Option<f64>,
    field: &str,
    level: f64,
    min_cells: usize,
) -> anyhow::Result<ExitCode> {
    if !(level.is_finite() && level > 0.0 && level < 1.0) {
        return Err(input(format!("--level {level}: must be in (0, 1)")));
    }
    let (file, dir, data) = open_run(run)?;
    if !data.is_plane() {
        return Err(input(format!(
            "{}: the run lies {}; chains are found on a plane",
            file.display(),
            if data.z.is_empty() {
                "on a line"
            } else {
                "in a box (label its structures with `stresslet structures`)"
            }
        )));
    }
    if data.t.is_empty() {
        return Err(input(format!(
            "{}: the run has no snapshots",
            file.display()
        )));
    }
    let k = snapshot_index(&data.t, t)?;
    let names: Vec<&str> = data.fields.iter().map(|(n, _)| n.as_str()).collect();
    let values = data.field(field).ok_or_else(|| {
        input(format!(
            "--field {field}: the run has fields {}{}",
            names.join(", "),
            stresslet_scene::did_you_mean(field, &names)
        ))
    })?[k]
        .clone();
    let scene = stresslet_scene::parse(&data.scene, &file.display().to_string(), "run", &[])
        .map_err(input)?;
    let (nx, ny) = (data.x.len(), data.y.len());
    let grid = scene.grid();
    let td = scene.two_d.as_ref();
    let psi = td.and_then(|td| td.indicator(&grid));
    let inside = psi.clone().or_else(|| td.and_then(|td| td.mask(&grid)));
    // the isotropic stress the run's force balance sees (a free cell's weighted one)
    let stress = match (data.field("eps"), data.field("rho"), data.field("phi")) {
        (Some(e), Some(r), Some(p)) if e[k].len() == nx * ny => {
            let model = scene.build_model().map_err(input)?;
            let sigma = if let (Some(psi), Some(stresslet_scene::CellBoundary::Free(f))) =
                (&psi, td.map(|td| &td.boundary))
            {
                stresslet_spectral2d::cell_isotropic_stress(
                    model.as_ref(),
                    psi,
                    f.residual,
                    &e[k],
                    [&r[k], &p[k]],
                )
            } else {
                let mut sigma = vec![0.0; nx * ny];
                model.stress(&[&e[k], &r[k], &p[k]], &mut sigma);
                sigma
            };
            Some(sigma)
        }
        _ => None,
    };
    let (hx, hy) = (
        data.x.get(1).map_or(1.0, |x1| x1 - data.x[0]),
        data.y.get(1).map_or(1.0, |y1| y1 - data.y[0]),
    );
    let settings = stresslet_chains::Settings { level, min_cells };
    let graph = stresslet_chains::analyse(
        &stresslet_chains::Field {
            nx,
            ny,
            hx,
            hy,
            values: &values,
            inside: inside.as_deref(),
            stress: stress.as_deref(),
        },
        &settings,
    );
    let junctions = graph.junctions().count();
    let ends = graph.nodes.iter().filter(|n| n.valence == 1).count();
    let report = serde_json::json!({
        "t": data.t[k],
        "field": field,
        "settings": settings,
        "stress": if stress.is_some() { "the isotropic stress of the force balance" } else { "none" },
        "graph": graph,
    });
    let out = dir.join("chains.json");
    stresslet_io::write_json_atomic(&out, &report).map_err(input)?;
    // the picture: the field with the chains, their nodes, the anchors and the cell's outline
    let mut overlay = stresslet_io::plot::Overlay {
        lines: graph
            .chains
            .iter()
            .map(|c| c.points.iter().map(|p| (p[0], p[1])).collect())
            .collect(),
        junctions: graph.junctions().map(|n| (n.x, n.y)).collect(),
        ends: graph
            .nodes
            .iter()
            .filter(|n| n.valence == 1)
            .map(|n| (n.x, n.y))
            .collect(),
        anchors: td.map_or_else(Vec::new, |td| {
            td.anchors.iter().map(|a| (a.x, a.y, a.radius)).collect()
        }),
        outline: vec![],
        arrows: vec![],
    };
    if let Some(m) = &inside {
        // where the indicator crosses 1/2 between neighbouring nodes
        for j in 0..ny {
            for i in 0..nx {
                let q = j * nx + i;
                for (r, dx, dy) in [
                    (j * nx + (i + 1) % nx, hx, 0.0),
                    (((j + 1) % ny) * nx + i, 0.0, hy),
                ] {
                    let (a, b) = (m[q] - 0.5, m[r] - 0.5);
                    if a * b < 0.0 {
                        let f = a / (a - b);
                        overlay
                            .outline
                            .push((data.x[i] + f * dx, data.y[j] + f * dy));
                    }
                }
            }
        }
    }
    let png = dir.join("chains.png");
    stresslet_io::plot::snapshot_2d_with(
        &png,
        (&data.x, &data.y),
        &values,
        (
            field,
            &format!("{field}(x, y) at t = {} and its chains", data.t[k]),
        ),
        &overlay,
    )
    .map_err(input)?;
    // the cell's mechanics on the same picture: the stress and the strain, with the chains,
    // the anchors, the outline and (at the run's last state, where a free cell writes its
    // displacement) displacement arrows on a 16 × 16 lattice, the longest 1.5 lattice spacings
    let mut written = vec![png];
    let u = data.last.as_ref().and_then(|last| {
        let close = (last.t - data.t[k]).abs() <= 1e-9 * last.t.abs().max(1.0);
        match (close, last.field("ux"), last.field("uy")) {
            (true, Some(ux), Some(uy)) if ux.len() == nx * ny && uy.len() == nx * ny => {
                Some((ux, uy))
            }
            _ => None,
        }
    });
    if let Some((ux, uy)) = u {
        overlay.arrows =
            displacement_arrows((&data.x, &data.y), (hx, hy), (ux, uy), inside.as_deref());
    }
    let arrows = if overlay.arrows.is_empty() {
        ""
    } else {
        ", arrows: the displacement"
    };
    let eps = data.field("eps").map(|e| e[k].as_slice());
    for (name, map, what) in [
        ("stress", stress.as_deref(), "the isotropic stress"),
        ("strain", eps, "the strain eps"),
    ] {
        if let Some(map) = map {
            let png = dir.join(format!("cell_{name}.png"));
            stresslet_io::plot::snapshot_2d_with(
                &png,
                (&data.x, &data.y),
                map,
                (
                    if name == "stress" { "sigma" } else { "eps" },
                    &format!("{what} at t = {}, its chains{arrows}", data.t[k]),
                ),
                &overlay,
            )
            .map_err(input)?;
            written.push(png);
        }
    }
    let lengths: Vec<String> = graph
        .chains
        .iter()
        .map(|c| format!("{:.3}", c.length))
        .collect();
    let list: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    println!(
        "t = {}: {} chains (lengths {}), {junctions} junctions, {ends} free ends; wrote {}, {}",
        data.t[k],
        graph.chains.len(),
        lengths.join(", "),
        out.display(),
        list.join(", ")
    );
    Ok(ExitCode::SUCCESS)
}

/// Arrows of a displacement field (ux, uy on the grid of axes x, y with spacings hx, hy) on a
/// 16 × 16 lattice, inside the cell where `inside` is given, scaled so that the longest is 1.5
/// lattice spacings.
fn displacement_arrows(
    (x, y): (&[f64], &[f64]),
    (hx, hy): (f64, f64),
    (ux, uy): (&[f64], &[f64]),
    inside: Option<&[f64]>,
) -> Vec<((f64, f64), (f64, f64))> {
    let (nx, ny) = (x.len(), y.len());
    let (si, sj) = ((nx / 16).max(1), (ny / 16).max(1));
    let lattice: Vec<usize> = (0..ny)
        .step_by(sj)
        .flat_map(|j| (0..nx).step_by(si).map(move |i| j * nx + i))
        .filter(|&q| inside.is_none_or(|m| m[q] > 0.5))
        .collect();
    let big = lattice
        .iter()
        .map(|&q| ux[q].hypot(uy[q]))
        .fold(0.0, f64::max);
    if !(big > 0.0 && big.is_finite()) {
        return vec![];
    }
    let scale = 1.5 * (si as f64 * hx).min(sj as f64 * hy) / big;
    lattice
        .iter()
        .map(|&q| {
            let (i, j) = (q % nx, q / nx);
            ((x[i], y[j]), (scale * ux[q], scale * uy[q]))
        })
        .collect()
}

fn plot_cmd(
    run: &Path,
    kind: Option<PlotKind>,
    field: Option<&str>,
    t: Option<f64>,
    out: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let written = plot_run(run, kind, field, t, out)?;
    let list: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    println!("wrote {}", list.join(", "));
    Ok(ExitCode::SUCCESS)
}

/// Draws what `stresslet plot` asks for; returns the files written.
fn plot_run(
    run: &Path,
    kind: Option<PlotKind>,
    field: Option<&str>,
    t: Option<f64>,
    out: Option<&Path>,
) -> anyhow::Result<Vec<PathBuf>> {
    use stresslet_io::plot;
    let (file, dir) = run_file(run)?;
    let frames = stresslet_io::RunFrames::open(&file).map_err(input)?;
    // a box run: slices and projections of its snapshots, read one at a time (its series need
    // not fit in memory); a line's or a plane's series is read whole
    let solid = !frames.z.is_empty();
    let data = frames.read(!solid).map_err(input)?;
    // a moving mesh's snapshots: a profile is drawn on its own nodes, a kymograph or a movie
    // from the snapshots resampled onto a fine uniform grid of the line
    let raw = data;
    let uniform = raw.on_uniform_grid(raw.x.len().max(1024));
    let data = uniform.as_ref().unwrap_or(&raw);
    let plane = data.is_plane();
    let kind = kind.unwrap_or(if plane || solid {
        PlotKind::Snapshot
    } else {
        PlotKind::Kymograph
    });
    if kind == PlotKind::Kymograph && (plane || solid) {
        return Err(input(format!(
            "--kind kymograph: the run lies {}; use --kind snapshot or movie",
            if solid { "in a box" } else { "on a plane" }
        )));
    }
    let names: Vec<&str> = data.fields.iter().map(|(n, _)| n.as_str()).collect();
    let chosen: Vec<&str> = match field {
        Some(f) if names.contains(&f) => vec![f],
        Some(f) => {
            return Err(input(format!(
                "--field {f}: the run has fields {}{}",
                names.join(", "),
                stresslet_scene::did_you_mean(f, &names)
            )))
        }
        // the last density: phi of a mixture, rho of a single species
        None if kind == PlotKind::Movie => ["phi", "rho"]
            .into_iter()
            .find(|n| names.contains(n))
            .or(names.last().copied())
            .into_iter()
            .collect(),
        None => names.clone(),
    };
    if data.t.is_empty() && kind != PlotKind::Diagnostics {
        return Err(input(format!(
            "{}: the run has no snapshots",
            file.display()
        )));
    }
    let k = snapshot_index(&data.t, t)?;
    let ext = if kind == PlotKind::Movie {
        "gif"
    } else {
        "png"
    };
    let target = |stem: String| -> anyhow::Result<PathBuf> {
        Ok(match out {
            Some(o) if o.is_dir() => o.join(format!("{stem}.{ext}")),
            Some(o) if chosen.len() == 1 || kind == PlotKind::Diagnostics => {
                png_path(o, "--out")?;
                o.to_path_buf()
            }
            Some(o) => {
                return Err(input(format!(
                    "--out {}: several fields are drawn, so --out must be a directory (or pass --field)",
                    o.display()
                )))
            }
            None => dir.join(format!("{stem}.{ext}")),
        })
    };
    let mut written = vec![];
    match kind {
        PlotKind::Diagnostics => {
            let wanted: Vec<String> = chosen
                .iter()
                .map(|f| format!("{f}_max"))
                .chain(["eps_min".to_string(), "dt".to_string()])
                .collect();
            let cols: Vec<(&str, &[f64])> = wanted
                .iter()
                .filter_map(|w| {
                    data.diagnostics
                        .iter()
                        .find(|(n, _)| n == w)
                        .map(|(n, v)| (n.as_str(), v.as_slice()))
                })
                .collect();
            let tcol = data
                .diagnostics
                .iter()
                .find(|(n, _)| n == "t")
                .map(|(_, v)| v.as_slice())
                .ok_or_else(|| input(format!("{}: no diagnostics/t", file.display())))?;
            let p = target("diagnostics".into())?;
            plot::diagnostics(&p, tcol, &cols, &format!("{}: diagnostics", dir.display()))?;
            written.push(p);
        }
        _ => {
            for name in &chosen {
                let snaps = data.field(name).unwrap_or(&[]);
                let tk = plot::tick(data.t[k]);
                let sym = plot::axis_label(name);
                // without --t the last snapshot, named by its field (run --plot's <field>.png)
                let stem = if t.is_some() {
                    format!("{name}_t{tk}")
                } else {
                    (*name).to_string()
                };
                let p = match kind {
                    PlotKind::Kymograph => {
                        let p = target(format!("kymograph_{name}"))?;
                        plot::kymograph(
                            &p,
                            &data.x,
                            &data.t,
                            snaps,
                            &sym,
                            &format!("{sym}(x, t)"),
                        )?;
                        p
                    }
                    PlotKind::Snapshot if solid => {
                        // mid-plane slices and the maximum-intensity projection, each its
                        // own PNG
                        let n = [data.x.len(), data.y.len(), data.z.len()];
                        let u = frames.frame(name, k).map_err(input)?;
                        let [xy, xz, yz, mip] = plot::box_views(&u, n);
                        let (x, y, z) = (&data.x[..], &data.y[..], &data.z[..]);
                        let mid = |a: &[f64]| plot::tick(a[a.len() / 2]);
                        let views = [
                            ("xy", ((x, "x"), (y, "y")), xy, format!("z = {}", mid(z))),
                            ("xz", ((x, "x"), (z, "z")), xz, format!("y = {}", mid(y))),
                            ("yz", ((y, "y"), (z, "z")), yz, format!("x = {}", mid(x))),
                            ("mip", ((x, "x"), (y, "y")), mip, "max over z".to_string()),
                        ];
                        let mut last = None;
                        for (tag, axes, values, what) in views {
                            // --out FILE.png names the views FILE_xy.png, FILE_xz.png, …
                            let p = target(format!("{stem}_{tag}"))?;
                            let p = match out {
                                Some(o) if !o.is_dir() => {
                                    let base = o.file_stem().map_or_else(
                                        || "plot".to_string(),
                                        |s| s.to_string_lossy().into_owned(),
                                    );
                                    p.with_file_name(format!("{base}_{tag}.png"))
                                }
                                _ => p,
                            };
                            plot::slice_2d(
                                &p,
                                axes,
                                &values,
                                (&sym, &format!("{sym} at t = {tk}, {what}")),
                                None,
                            )?;
                            if tag != "mip" {
                                written.push(p);
                            } else {
                                last = Some(p);
                            }
                        }
                        last.unwrap_or_default()
                    }
                    PlotKind::Snapshot if plane => {
                        let p = target(stem)?;
                        plot::snapshot_2d(
                            &p,
                            &data.x,
                            &data.y,
                            &snaps[k],
                            &sym,
                            &format!("{sym}(x, y) at t = {tk}"),
                            None,
                        )?;
                        p
                    }
                    PlotKind::Snapshot => {
                        let p = target(stem)?;
                        let (x, u) = match (raw.mesh.get(k), raw.field(name)) {
                            (Some(nodes), Some(values)) => (nodes, &values[k]),
                            _ => (&data.x, &snaps[k]),
                        };
                        plot::profile(&p, x, u, &sym, &format!("{sym}(x) at t = {tk}"), None)?;
                        p
                    }
                    _ => {
                        let p = target(format!("movie_{name}"))?;
                        let y: &[f64] = if plane || solid { &data.y } else { &[] };
                        // a box run's movie is of its maximum-intensity projections
                        let n = [data.x.len(), data.y.len(), data.z.len()];
                        let mips: Vec<Vec<f64>>;
                        let shown = if solid {
                            mips = (0..data.t.len())
                                .map(|j| {
                                    let [_, _, _, mip] =
                                        plot::box_views(&frames.frame(name, j)?, n);
                                    Ok(mip)
                                })
                                .collect::<Result<_, stresslet_io::IoError>>()
                                .map_err(input)?;
                            &mips[..]
                        } else {
                            snaps
                        };
                        plot::movie(
                            &p,
                            &data.x,
                            y,
                            &data.t,
                            shown,
                            &plot::axis_label(name),
                            300,
                            80,
                        )?;
                        p
                    }
                };
                written.push(p);
            }
        }
    }
    Ok(written)
}

/// `run --plot`: what `stresslet plot DIR` draws (a kymograph per field on a line, the last
/// snapshot of each field on a plane), and with `frames` every snapshot of φ and ε into
/// DIR/frames/, each field's frames on one colour scale.
fn kymographs(dir: &Path, frames: bool) -> anyhow::Result<()> {
    plot_run(dir, None, None, None, None)?;
    if !frames {
        return Ok(());
    }
    // frames are drawn of a plane only: a box run's file is not read whole to find that out
    let file = dir.join("run.h5");
    let axes = stresslet_io::RunFrames::open(&file)?;
    if axes.y.is_empty() || !axes.z.is_empty() {
        return Ok(());
    }
    let data = axes.read(true)?;
    if !data.is_plane() {
        return Ok(());
    }
    let fdir = dir.join("frames");
    std::fs::create_dir_all(&fdir)?;
    let mut bar = Progress::new(data.t.len() as u64, "frames {pos}/{len}", "frames");
    // one colour scale per field for the whole series, so a movie of them is honest
    let framed: Vec<(String, &Vec<Vec<f64>>, stresslet_io::plot::ColourScale)> = data
        .fields
        .iter()
        .filter(|(n, _)| n == "phi" || n == "eps")
        .map(|(n, snaps)| {
            let scale = stresslet_io::plot::ColourScale::of(snaps.iter().map(Vec::as_slice));
            (n.clone(), snaps, scale)
        })
        .collect();
    for (k, t) in data.t.iter().enumerate() {
        for (name, snaps, scale) in &framed {
            let sym = stresslet_io::plot::axis_label(name);
            stresslet_io::plot::snapshot_2d(
                &fdir.join(format!("{name}_{k:04}.png")),
                &data.x,
                &data.y,
                &snaps[k],
                &sym,
                &format!("{sym}(x, y) at t = {}", stresslet_io::plot::tick(*t)),
                Some(*scale),
            )?;
        }
        bar.inc(data.t.len());
    }
    bar.finish();
    Ok(())
}

fn linear_cmd(
    scene: &str,
    set: &[String],
    json: bool,
    plot: Option<&Path>,
    q_max: Option<f64>,
    nq: usize,
) -> anyhow::Result<ExitCode> {
    let scene = stresslet_scene::load(scene, set).map_err(input)?;
    if let Some(p) = plot {
        png_path(p, "--plot")?;
    }
    // in 2D the longitudinal reduction (B + mu, eta + eta_s) over the |k| of the lattice
    let model = scene.build_linear_model().map_err(input)?;
    // sizes refused before anything is allocated
    stresslet_run::check_linear(&scene, if q_max.is_some() { nq } else { 0 }).map_err(input)?;
    let modes = scene.linear_modes();
    let report = linear::analyse(&*model, &modes);
    let (q, lam) = match q_max {
        Some(qm) => {
            if !(qm.is_finite() && qm > 0.0) || nq < 2 {
                return Err(input(format!(
                    "--q-max {qm} / --nq {nq}: need q_max > 0 and nq >= 2"
                )));
            }
            let q: Vec<f64> = (1..=nq).map(|i| qm * i as f64 / nq as f64).collect();
            let lam = linear::dispersion(&*model, &q);
            (q, lam)
        }
        None => (report.q.clone(), report.lambda.clone()),
    };
    let eps = &report.exceptional_points;
    let wp = &report.well_posedness;
    let summary_numbers = model.linear_summary();
    let tau = 2.0 * std::f64::consts::PI;
    // the box mode of the fastest q: n in 1D, [n_x, n_y(, n_z)] in 2D and 3D (the lattice
    // point nearest q)
    let n_fastest = match scene.mode_lattice() {
        None => {
            serde_json::json!((report.q_fastest * scene.domain.x_length() / tau).round() as usize)
        }
        Some(lattice) => {
            let d = |q: f64| (q - report.q_fastest).abs();
            let best = lattice
                .iter()
                .min_by(|a, b| d(a.1).total_cmp(&d(b.1)))
                .map_or(vec![], |m| m.0.clone());
            serde_json::json!(best)
        }
    };
    if let Some(path) = plot {
        // without --q-max the picture shows the band: the continuum curve up to 4 times the
        // largest of the fastest q, the last unstable box mode and q*_c, the box modes on it
        let (pq, plam) = if q_max.is_some() {
            (q.clone(), lam.clone())
        } else {
            let unstable = report
                .q
                .iter()
                .zip(&report.lambda)
                .filter(|(_, l)| l.re > 0.0)
                .map(|(q, _)| *q)
                .fold(0.0, f64::max);
            let q_hi = (4.0
                * report
                    .q_fastest
                    .max(unstable)
                    .max(model.oscillation_band().unwrap_or(0.0)))
            .min(report.q.iter().copied().fold(0.0, f64::max))
            .max(report.q.first().copied().unwrap_or(1.0));
            let grid: Vec<f64> = (1..=nq.max(2))
                .map(|i| q_hi * i as f64 / nq.max(2) as f64)
                .collect();
            let l = linear::dispersion(&*model, &grid);
            (grid, l)
        };
        let re: Vec<f64> = plam.iter().map(|z| z.re).collect();
        let im: Vec<f64> = plam.iter().map(|z| z.im).collect();
        let q_top = pq.last().copied().unwrap_or(0.0);
        let box_modes: Vec<(f64, f64)> = report
            .q
            .iter()
            .zip(&report.lambda)
            .filter(|(q, _)| **q <= q_top)
            .map(|(q, l)| (*q, l.re))
            .collect();
        stresslet_io::plot::dispersion(
            path,
            &pq,
            &re,
            &im,
            &box_modes,
            &format!(
                "{}: {} (Bt0 = {:.3})",
                scene.name,
                report.phase.as_str(),
                report.bt0.unwrap_or(f64::NAN)
            ),
        )
        .context("plotting failed")?;
    }
    if json {
        // the model crate's report, with the scene's names, the box mode of the fastest q and
        // (with --q-max) the continuum curve in place of the box modes
        let mut v = serde_json::to_value(&report)?;
        if let Some(obj) = v.as_object_mut() {
            obj.insert("scene".into(), serde_json::json!(scene.name));
            obj.insert("model".into(), serde_json::json!(scene.model_name()));
            obj.insert("n_fastest".into(), n_fastest);
            obj.insert("q".into(), serde_json::json!(q));
            obj.insert(
                "re".into(),
                serde_json::json!(lam.iter().map(|z| z.re).collect::<Vec<_>>()),
            );
            obj.insert(
                "im".into(),
                serde_json::json!(lam.iter().map(|z| z.im).collect::<Vec<_>>()),
            );
        }
        println!("{}", serde_json::to_string(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    let mut s = String::new();
    s.push_str(&format!(
        "scene {} (model {})\n",
        scene.name,
        scene.model_name()
    ));
    if let (Some(td), Some((db, deta)), stresslet_scene::ModelSpec::Mixture(p)) =
        (&scene.two_d, scene.longitudinal_shear(), &scene.model)
    {
        let (dim, f) = if scene.domain.dim() == 3 {
            (3, "4 ")
        } else {
            (2, "")
        };
        let over = if dim == 3 { "/3" } else { "" };
        s.push_str(&format!(
            "{dim}D (M5): longitudinal modes grow as the 1D model with B + {f}mu{over} = {} and eta + {f}eta_s{over} = {} at q = |k|; transverse modes decay at -mu k^2/(1 + eta_s k^2) (mu = {}, eta_s = {})\n",
            p.B + db,
            p.eta + deta,
            td.mu,
            td.eta_s
        ));
        if td.cell.is_some() {
            // the theory is the homogeneous periodic sheet's: a cell's boundary forces the
            // state it perturbs (a free rim contracts even where every mode decays, docs/cell.md)
            s.push_str(
                "note: the cell and its anchors are not part of this theory: it is the homogeneous periodic sheet's\n",
            );
        }
    }
    s.push_str(&format!(
        "phase: {}{}\n",
        report.phase.as_str(),
        if report.marginal { " (marginal)" } else { "" }
    ));
    if let Some(b) = report.bt0 {
        s.push_str(&format!("Bt0 = {b:.6}\n"));
    }
    s.push_str(&format!(
        "fastest mode: n = {n_fastest}, q = {:.6}, lambda = {:.6e} {:+.6e}i\n",
        report.q_fastest, report.lambda_fastest.re, report.lambda_fastest.im
    ));
    for (_, x, meaning) in &summary_numbers {
        s.push_str(&format!("{meaning}: {x:.6}\n"));
    }
    s.push_str(&format!("well-posedness: {}\n", wp.reason));
    if !wp.well_posed {
        s.push_str("WARNING: this scene is ILL POSED; `stresslet run` refuses it unless allowed explicitly\n");
    }
    s.push_str(&format!(
        "exceptional points (q): {}\n",
        if eps.is_empty() {
            "none".to_string()
        } else {
            eps.iter()
                .map(|q| format!("{q:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    ));
    s.push_str("dispersion: q  Re(lambda_max)  Im(lambda_max)\n");
    for (q, l) in q.iter().zip(&lam) {
        s.push_str(&format!("{q:.6} {:.6e} {:.6e}\n", l.re, l.im));
    }
    print!("{s}");
    Ok(ExitCode::SUCCESS)
}
