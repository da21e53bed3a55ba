//! Running a sweep: points on a rayon pool, each finished point appended to `points.csv` at
//! once (one `write` of a whole line, then a flush and fsync), resume, shards, merge, outputs.

use crate::classify::{classify, Classified};
use crate::spec::{Kind, SweepSpec};
use crate::SweepError;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use stresslet_model::linear;
use stresslet_model::Class;

/// How a sweep runs.
#[derive(Default)]
pub struct SweepOptions<'a> {
    /// worker threads (0: rayon's default, one per core)
    pub threads: usize,
    /// skip points already in `points.csv`
    pub resume: bool,
    /// run only part `i` (1-based) of `n` disjoint parts (points with `id % n == i − 1`)
    pub shard: Option<(usize, usize)>,
    /// called with (points done, points to do, failures)
    pub progress: Option<&'a (dyn Fn(usize, usize, usize) + Sync)>,
    /// set to stop after the points in flight
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// One finished point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// point index in the full sweep
    pub id: usize,
    /// axis values
    pub values: Vec<f64>,
    /// repeat index
    pub repeat: usize,
    /// class
    pub class: Class,
    /// the numbers behind it, by column name
    pub numbers: Vec<(String, f64)>,
    /// run status (`completed`, `blowup`, …; `linear` for linear points; `error: …`)
    pub status: String,
    /// wall-clock seconds
    pub wall_seconds: f64,
}

const LINEAR_COLUMNS: &[&str] = &[
    "bt0",
    "lambda_re",
    "lambda_im",
    "q_fastest",
    "q_exceptional",
];
const NONLINEAR_COLUMNS: &[&str] = &[
    "amplitude",
    "growth",
    "mode",
    "omega",
    "speed",
    "period",
    "t_final",
    "n_reached",
    "sideband_ratio",
    "modulation_frequency",
];

fn columns(kind: Kind) -> &'static [&'static str] {
    match kind {
        Kind::Linear => LINEAR_COLUMNS,
        Kind::Nonlinear => NONLINEAR_COLUMNS,
    }
}

/// The CSV header of a sweep's `points.csv`.
pub fn header(spec: &SweepSpec) -> String {
    let mut h = vec!["id".to_string()];
    h.extend(spec.axes.iter().map(|a| a.key.clone()));
    h.push("repeat".into());
    h.push("class".into());
    h.extend(columns(spec.kind).iter().map(|s| s.to_string()));
    h.push("status".into());
    h.push("wall_seconds".into());
    h.join(",")
}

/// The fields of a point's `points.csv` row, unquoted (id, axis values, repeat, class, the
/// numbers, status, wall seconds), in the order of [`header`].
pub fn csv_fields(r: &PointResult) -> Vec<String> {
    let mut f: Vec<String> = vec![r.id.to_string()];
    f.extend(r.values.iter().map(|v| format!("{v}")));
    f.push(r.repeat.to_string());
    f.push(r.class.to_string());
    f.extend(r.numbers.iter().map(|(_, v)| format!("{v}")));
    // one line per point, for line-oriented tools
    f.push(r.status.replace('\n', " "));
    f.push(format!("{}", r.wall_seconds));
    f
}

/// The row of a point as typed JSON values by column name (Python's sweep rows): integers for
/// `id` and `repeat`, strings for `class` and `status`, numbers for the rest.
pub fn row_values(spec: &SweepSpec, r: &PointResult) -> serde_json::Map<String, serde_json::Value> {
    use serde_json::json;
    let mut m = serde_json::Map::new();
    m.insert("id".into(), json!(r.id));
    for (a, v) in spec.axes.iter().zip(&r.values) {
        m.insert(a.key.clone(), json!(v));
    }
    m.insert("repeat".into(), json!(r.repeat));
    m.insert("class".into(), json!(r.class));
    for (k, v) in &r.numbers {
        // JSON has no NaN: a missing number is null
        m.insert(
            k.clone(),
            if v.is_finite() {
                json!(v)
            } else {
                serde_json::Value::Null
            },
        );
    }
    m.insert("status".into(), json!(r.status));
    m.insert("wall_seconds".into(), json!(r.wall_seconds));
    m
}

/// `rows` as CSV lines (the csv crate's quoting: a field with a comma, quote or newline is
/// quoted, its quotes doubled).
fn csv_text<'a>(rows: impl IntoIterator<Item = &'a [String]>) -> Result<String, SweepError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(vec![]);
    for r in rows {
        w.write_record(r)
            .map_err(|e| SweepError::Run(format!("points.csv: {e}")))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| SweepError::Run(format!("points.csv: {e}")))?;
    String::from_utf8(bytes).map_err(|e| SweepError::Run(format!("points.csv: {e}")))
}

/// The header line and the complete records of a `points.csv` text. Points are appended as
/// whole lines, so a last line without its newline was torn by a crash and is dropped, as is
/// a record with another number of fields than the header.
fn csv_records(text: &str) -> (String, Vec<Vec<String>>) {
    let text = match text.rfind('\n') {
        Some(end) if text.lines().count() > 1 => &text[..=end],
        _ => text,
    };
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut records = r
        .records()
        .map_while(Result::ok)
        .map(|rec| rec.iter().map(str::to_string).collect::<Vec<String>>());
    let Some(header) = records.next() else {
        return (String::new(), vec![]);
    };
    let n = header.len();
    (header.join(","), records.filter(|f| f.len() == n).collect())
}

/// The overrides of point `id`: the sweep's `set`, its axis values, and for repeat r > 0 the
/// seed `initial.seed + r` (the seed the scene has at that point, plus r).
fn overrides(spec: &SweepSpec, id: usize) -> Result<Vec<String>, SweepError> {
    let (vals, rep) = spec.point(id);
    let mut set = spec.set.clone();
    for (a, v) in spec.axes.iter().zip(&vals) {
        // whole numbers as TOML integers, so integer keys (domain.n) can be swept too
        if v.fract() == 0.0 && v.abs() < 1e15 {
            set.push(format!("{}={}", a.key, *v as i64));
        } else {
            set.push(format!("{}={v:?}", a.key));
        }
    }
    if rep > 0 {
        let seed = match stresslet_scene::load(&spec.scene, &set)?.initial {
            stresslet_scene::Initial::Noise { seed, .. }
            | stresslet_scene::Initial::GridNoise { seed, .. } => seed,
            _ => 0,
        };
        let s = seed
            .checked_add(rep as u64)
            .filter(|s| *s <= i64::MAX as u64)
            .ok_or_else(|| SweepError::Invalid {
                key: "repeats".into(),
                message: format!("initial.seed = {seed} + repeat {rep} exceeds the largest seed"),
            })?;
        set.push(format!("initial.seed={s}"));
    }
    Ok(set)
}

/// Computes one point (never panics outward: a panic is recorded as `failed`).
pub fn run_point(spec: &SweepSpec, id: usize) -> PointResult {
    run_point_until(spec, id, None).expect("a point without an interrupt flag always finishes")
}

/// [`run_point`], stopping (with `None`: nothing to record) when `interrupt` is set.
pub fn run_point_until(
    spec: &SweepSpec,
    id: usize,
    interrupt: Option<&AtomicBool>,
) -> Option<PointResult> {
    let (values, repeat) = spec.point(id);
    let start = Instant::now();
    let outcome = std::panic::catch_unwind(|| compute(spec, id, interrupt));
    let (class, numbers, status) = match outcome {
        Ok(Ok(x)) => x,
        Ok(Err(SweepError::Interrupted)) => return None,
        Ok(Err(e)) => (
            Class::Failed,
            columns(spec.kind)
                .iter()
                .map(|c| (c.to_string(), f64::NAN))
                .collect(),
            format!("error: {e}"),
        ),
        Err(_) => (
            Class::Failed,
            columns(spec.kind)
                .iter()
                .map(|c| (c.to_string(), f64::NAN))
                .collect(),
            "error: the point panicked".to_string(),
        ),
    };
    Some(PointResult {
        id,
        values,
        repeat,
        class,
        numbers,
        status,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

type Computed = (Class, Vec<(String, f64)>, String);

/// The mean over the slower axes of a row-major field whose rows have `nx` points: its profile
/// along x.
fn x_profile(u: &[f64], nx: usize) -> Vec<f64> {
    let rows = (u.len() / nx.max(1)).max(1);
    let mut p = vec![0.0; nx];
    for row in u.chunks(nx) {
        for (a, v) in p.iter_mut().zip(row) {
            *a += v;
        }
    }
    p.iter_mut().for_each(|a| *a /= rows as f64);
    p
}

fn compute(
    spec: &SweepSpec,
    id: usize,
    interrupt: Option<&AtomicBool>,
) -> Result<Computed, SweepError> {
    let mut scene = stresslet_scene::load(&spec.scene, &overrides(spec, id)?)?;
    // the sweep runs its points on the pool's threads, each point on one
    scene.time.parallel = stresslet_scene::Parallelism::Serial;
    let model = scene.build_model()?;
    match spec.kind {
        Kind::Linear => {
            // a point too large for the machine is a failed row, not an abort of the sweep
            stresslet_run::check_linear(&scene, 0).map_err(|e| SweepError::Run(e.to_string()))?;
            // in 2D the longitudinal reduction (B + mu, eta + eta_s) over the lattice's |k|
            let model = scene.build_linear_model()?;
            let modes = scene.linear_modes();
            let r = linear::analyse(&*model, &modes);
            let ep = &r.exceptional_points;
            let nums = vec![
                ("bt0".to_string(), r.bt0.unwrap_or(f64::NAN)),
                ("lambda_re".into(), r.lambda_fastest.re),
                ("lambda_im".into(), r.lambda_fastest.im),
                ("q_fastest".into(), r.q_fastest),
                (
                    "q_exceptional".into(),
                    ep.first().copied().unwrap_or(f64::NAN),
                ),
            ];
            Ok((Class::from(r.phase), nums, "linear".into()))
        }
        Kind::Nonlinear => {
            // in 2D and 3D the contractile threshold is the longitudinal reduction's
            // (B + mu or B + 4mu/3), as the linear sweep reports it
            let bt0 = if scene.domain.dim() >= 2 {
                scene.build_linear_model()?.bt0()
            } else {
                model.bt0()
            };
            let l = scene.domain.x_length();
            let nx = scene.domain.nx();
            let (t_end, every) = (scene.t_end, scene.every);
            let wp = linear::well_posedness(&*model);
            if !wp.well_posed && !scene.allow_ill_posed {
                return Err(SweepError::Invalid {
                    key: "params".into(),
                    message: wp.reason,
                });
            }
            let prepared = stresslet_run::prepare(scene.clone(), scene.allow_ill_posed)
                .map_err(|e| SweepError::Run(e.to_string()))?;
            let field = prepared.stepper.model().n_fields() - 1;
            // the run driver of `stresslet run`, output in memory: snapshots at the regular
            // cadence are what the classifier reads
            let mut driver = stresslet_run::Driver::new(prepared, vec![]);
            let mut sink = stresslet_run::MemorySink {
                only_field: Some(field),
                ..Default::default()
            };
            let pause = driver
                .advance(t_end, &mut sink, interrupt, &mut |_, _| Ok(()))
                .map_err(|e| SweepError::Run(e.to_string()))?;
            if pause == stresslet_run::Pause::Interrupted {
                return Err(SweepError::Interrupted);
            }
            let status = driver
                .end()
                .map_or(stresslet_run::Status::Completed, |e| e.status);
            let regular = |t: f64| {
                let k = (t / every).round();
                (t - k * every).abs() <= 1e-9 * every || t >= t_end
            };
            let (mut times, mut snaps) = (vec![], vec![]);
            let last = sink.t.len().saturating_sub(1);
            for (i, (t, s)) in sink.t.iter().zip(sink.snapshots).enumerate() {
                // the regular snapshots, and the last one (where a stopped run ended)
                if regular(*t) || i == last {
                    times.push(*t);
                    snaps.extend(s);
                }
            }
            let t_final = driver.stepper().t();
            // a plane's or a box's snapshots: the amplitude is the whole field's, the modes,
            // waves and swaps are read from its profile along x (the mean over y and z)
            let c: Classified = if snaps.first().is_some_and(|s| s.len() > nx) {
                let amp: Vec<f64> = snaps.iter().map(|u| crate::classify::rms_dev(u)).collect();
                let profiles: Vec<Vec<f64>> = snaps.iter().map(|u| x_profile(u, nx)).collect();
                crate::classify::classify_with_amplitudes(&times, &profiles, &amp, l, status, bt0)
            } else {
                classify(&times, &snaps, l, status, bt0)
            };
            let nums = vec![
                ("amplitude".to_string(), c.amplitude),
                ("growth".into(), c.growth),
                ("mode".into(), c.mode as f64),
                ("omega".into(), c.omega),
                ("speed".into(), c.speed),
                ("period".into(), c.period),
                ("t_final".into(), t_final),
                // the working grid at the end (an adaptive point refines up to domain.n_max)
                (
                    "n_reached".into(),
                    driver.stepper().grid().domain().nx() as f64,
                ),
                ("sideband_ratio".into(), c.sideband_ratio),
                ("modulation_frequency".into(), c.modulation_frequency),
            ];
            Ok((c.class, nums, status.to_string()))
        }
    }
}

/// Reads the ids already in a `points.csv` (complete lines only).
fn finished_ids(path: &Path, header: &str) -> Result<Vec<usize>, SweepError> {
    let Ok(text) = read_text(path) else {
        return Ok(vec![]);
    };
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h == header => {}
        Some(_) => {
            return Err(SweepError::Invalid {
                key: "--resume".into(),
                message: format!(
                    "{} was written by a different sweep (its header differs)",
                    path.display()
                ),
            })
        }
        None => return Ok(vec![]),
    }
    let _ = lines;
    Ok(csv_records(&text)
        .1
        .iter()
        .filter_map(|f| f[0].parse().ok())
        .collect())
}

/// A text file of a sweep directory, refused unless it is a regular file (a FIFO there would
/// block the sweep forever).
fn read_text(path: impl AsRef<Path>) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    stresslet_scene::open_regular(path.as_ref())?.read_to_string(&mut text)?;
    Ok(text)
}

fn io(path: &Path, e: std::io::Error) -> SweepError {
    SweepError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes a small file of the sweep's directory all or nothing (a full disk leaves the old
/// one, never a cut one).
fn put(path: &Path, text: &str) -> Result<(), SweepError> {
    // (the I/O error names the file)
    stresslet_io::write_atomic(path, text.as_bytes()).map_err(|e| SweepError::Run(e.to_string()))
}

/// The file in a sweep's directory holding its [`SweepSpec::identity`].
pub const IDENTITY: &str = "sweep.identity";

/// The file naming the shard a directory holds (`I/N`; absent for a whole sweep).
pub const SHARD: &str = "sweep.shard";

/// The identity stored in a sweep directory: `sweep.identity`, or for a directory written
/// before identities were stored, the identity of its `sweep.toml`.
fn stored_identity(dir: &Path) -> Result<Option<String>, SweepError> {
    if let Ok(text) = read_text(dir.join(IDENTITY)) {
        return Ok(Some(text.trim().to_string()));
    }
    match read_text(dir.join("sweep.toml")) {
        Ok(text) => Ok(Some(SweepSpec::parse(&text)?.identity()?)),
        Err(_) => Ok(None),
    }
}

/// Refuses a directory that holds another sweep (a different identity), or any sweep when
/// not resuming.
fn check_dir(dir: &Path, identity: &str, resume: bool) -> Result<(), SweepError> {
    if dir.exists() && !dir.is_dir() {
        return Err(SweepError::Invalid {
            key: "--out".into(),
            message: format!("{}: exists and is not a directory", dir.display()),
        });
    }
    for name in ["points.csv", IDENTITY, "sweep.toml", "sweep.h5"] {
        if let Ok(m) = std::fs::metadata(dir.join(name)) {
            if !m.is_file() {
                return Err(SweepError::Invalid {
                    key: "--out".into(),
                    message: format!(
                        "{}: is {}, not a regular file",
                        dir.join(name).display(),
                        stresslet_io::files::kind_of(&m)
                    ),
                });
            }
        }
    }
    let holds = dir.join("points.csv").exists() || dir.join(IDENTITY).exists();
    if holds && !resume {
        return Err(SweepError::Invalid {
            key: "--out".into(),
            message: format!(
                "{} already holds a sweep: pass --resume to continue it, or choose another --out",
                dir.display()
            ),
        });
    }
    if holds {
        match stored_identity(dir) {
            Ok(Some(id)) if id == identity => {}
            Ok(Some(id)) => {
                return Err(SweepError::Invalid {
                    key: "--resume".into(),
                    message: format!(
                        "{} holds sweep {id}, this sweep file is {identity} (its scene, set, axes or repeats differ): resuming would mix the rows of two sweeps",
                        dir.display()
                    ),
                })
            }
            Ok(None) | Err(_) => {
                return Err(SweepError::Invalid {
                    key: "--resume".into(),
                    message: format!(
                        "{} holds points but no readable sweep.identity or sweep.toml: not resumable",
                        dir.display()
                    ),
                })
            }
        }
    }
    Ok(())
}

/// An output directory that cannot be created is the user's to fix (exit code 2).
/// A directory that cannot be made: a bad output path (the input's, exit 2), or a full disk
/// (a failure, exit 1).
fn bad_out(dir: &Path, e: std::io::Error) -> SweepError {
    if e.kind() == std::io::ErrorKind::StorageFull {
        return io(dir, e);
    }
    SweepError::Invalid {
        key: "--out".into(),
        message: format!("{}: {e}", dir.display()),
    }
}

/// The exclusive lock of a sweep directory (a second sweep or merge into it is refused; a
/// disk too full for the lock file is a failure, not the input's).
fn lock(dir: &Path) -> Result<stresslet_io::DirLock, SweepError> {
    stresslet_io::DirLock::acquire(dir).map_err(|e| {
        if e.is_disk_full() {
            SweepError::Run(e.to_string())
        } else {
            SweepError::Invalid {
                key: "--out".into(),
                message: e.to_string(),
            }
        }
    })
}

/// Refuses a sweep whose bookkeeping (the points to do, the rows read back at the end) would
/// not fit in the machine's free memory.
fn check_sweep_memory(spec: &SweepSpec, shard: Option<(usize, usize)>) -> Result<(), SweepError> {
    let here = spec.len() / shard.map_or(1, |s| s.1.max(1));
    // a row of points.csv read back: its fields as strings, about 40 bytes each
    let per = 40.0 * (spec.axes.len() + 12) as f64 + 64.0;
    let need = here as f64 * per;
    let free = stresslet_run::available_memory().unwrap_or(f64::INFINITY);
    if need > 0.5 * free {
        return Err(SweepError::Invalid {
            key: "axis".into(),
            message: format!(
                "{here} points need about {:.1} GiB of bookkeeping, more than half the {:.1} GiB free (split the sweep with --shard or into several files)",
                need / 2f64.powi(30),
                free / 2f64.powi(30)
            ),
        });
    }
    Ok(())
}

/// Runs a sweep into `dir` (`points.csv`, then `sweep.h5` and `phase_diagram.png`).
/// Returns the number of points computed by this call.
///
/// # Errors
/// [`SweepError`] on bad input or file-system failures (a failing point is a row, not an error).
pub fn run_sweep(spec: &SweepSpec, dir: &Path, opts: &SweepOptions) -> Result<usize, SweepError> {
    if let Some((i, n)) = opts.shard {
        if n == 0 || i == 0 || i > n {
            return Err(SweepError::Invalid {
                key: "--shard".into(),
                message: format!("{i}/{n}: need 1 <= I <= N"),
            });
        }
    }
    // validate the scene and every override once, before anything is written
    for id in [0, spec.len().saturating_sub(1)] {
        stresslet_scene::load(&spec.scene, &overrides(spec, id)?)?;
    }
    if spec.repeats > 1 {
        let base = stresslet_scene::load(&spec.scene, &spec.set)?;
        if !matches!(
            base.initial,
            stresslet_scene::Initial::Noise { .. } | stresslet_scene::Initial::GridNoise { .. }
        ) {
            return Err(SweepError::Invalid {
                key: "repeats".into(),
                message: format!(
                    "{}: the scene's initial condition is not noise, so every repeat would be the same run",
                    spec.repeats
                ),
            });
        }
    }
    check_sweep_memory(spec, opts.shard)?;
    let identity = spec.identity()?;
    let csv = dir.join("points.csv");
    // checked before the directory is created or locked, and again once it is locked
    check_dir(dir, &identity, opts.resume)?;
    std::fs::create_dir_all(dir).map_err(|e| bad_out(dir, e))?;
    let _lock = lock(dir)?;
    check_dir(dir, &identity, opts.resume)?;
    let header = header(spec);
    let done: Vec<usize> = if opts.resume {
        // a line cut by a crash (no final newline) is dropped before appending
        if let Ok(text) = read_text(&csv) {
            if !text.is_empty() && !text.ends_with('\n') {
                let keep = text.rfind('\n').map_or(0, |i| i + 1);
                put(&csv, &text[..keep])?;
            }
        }
        finished_ids(&csv, &header)?
    } else {
        vec![]
    };
    put(&dir.join("sweep.toml"), &spec.text)?;
    put(&dir.join(IDENTITY), &format!("{identity}\n"))?;
    match opts.shard {
        Some((i, n)) => put(&dir.join(SHARD), &format!("{i}/{n}\n"))?,
        None => match std::fs::remove_file(dir.join(SHARD)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(dir, e)),
            _ => {}
        },
    }
    if !csv.exists() || done.is_empty() {
        // (a resumed file keeps its lines; a fresh or empty one gets the header)
        let keep = read_text(&csv).unwrap_or_default();
        if keep.lines().count() <= 1 {
            put(&csv, &format!("{header}\n"))?;
        }
    }
    let done: std::collections::HashSet<usize> = done.into_iter().collect();
    let todo: Vec<usize> = (0..spec.len())
        .filter(|id| opts.shard.is_none_or(|(i, n)| id % n == i - 1))
        .filter(|id| !done.contains(id))
        .collect();
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv)
        .map_err(|e| io(&csv, e))?;
    let sink = Mutex::new((file, 0usize, 0usize));
    let total = todo.len();
    let interrupted = || {
        opts.interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    };
    // one write of whole lines, then flush and fsync: a crash keeps every recorded point
    let record = |results: Vec<PointResult>| -> Result<(), SweepError> {
        let fields: Vec<Vec<String>> = results.iter().map(csv_fields).collect();
        let text = csv_text(fields.iter().map(Vec::as_slice))?;
        let mut g = sink
            .lock()
            .map_err(|_| SweepError::Run("a worker panicked".into()))?;
        g.0.write_all(text.as_bytes()).map_err(|e| io(&csv, e))?;
        g.0.flush().map_err(|e| io(&csv, e))?;
        g.0.sync_data().map_err(|e| io(&csv, e))?;
        g.1 += results.len();
        g.2 += results.iter().filter(|r| r.class == Class::Failed).count();
        if let Some(p) = opts.progress {
            p(g.1, total, g.2);
        }
        Ok(())
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| SweepError::Run(e.to_string()))?;
    pool.install(|| -> Result<(), SweepError> {
        match spec.kind {
            // runs: each point is recorded the moment it finishes
            Kind::Nonlinear => todo.par_iter().try_for_each(|id| {
                if interrupted() {
                    return Ok(());
                }
                // a point in flight stops at its next step when interrupted, unrecorded
                match run_point_until(spec, *id, opts.interrupt.as_deref()) {
                    Some(r) => record(vec![r]),
                    None => Ok(()),
                }
            }),
            // linear points take ~0.1 ms: they are computed and recorded in blocks of 1024
            // (the block in flight is what a crash can lose), so fsync does not dominate
            Kind::Linear => {
                for block in todo.chunks(1024) {
                    if interrupted() {
                        break;
                    }
                    let rs: Vec<PointResult> =
                        block.par_iter().map(|id| run_point(spec, *id)).collect();
                    record(rs)?;
                }
                Ok(())
            }
        }
    })?;
    let computed = sink.lock().map(|g| g.1).unwrap_or(0);
    finish(spec, dir)?;
    Ok(computed)
}

/// All rows of a `points.csv`, by id (the last line wins for a duplicated id).
pub fn read_points(path: &Path) -> Result<(String, BTreeMap<usize, Vec<String>>), SweepError> {
    let text = read_text(path).map_err(|e| io(path, e))?;
    let (header, records) = csv_records(&text);
    let mut rows = BTreeMap::new();
    for f in records {
        if let Ok(id) = f[0].parse::<usize>() {
            rows.insert(id, f);
        }
    }
    Ok((header, rows))
}

/// Writes `points.csv` sorted by id, `sweep.h5`, `phase_diagram.png` (and `majority.csv` with
/// repeats) from the rows found, all or none: each is staged under a temporary name, and they
/// are renamed into place together once all are complete. On a failure (a full disk) the
/// directory keeps its unsorted `points.csv`, which `--resume` finishes from, and no product of
/// the failed finish.
///
/// # Errors
/// [`SweepError`] on file-system or plotting failures.
pub fn finish(spec: &SweepSpec, dir: &Path) -> Result<(), SweepError> {
    let csv = dir.join("points.csv");
    let (header, rows) = read_points(&csv)?;
    let w = |e: stresslet_io::IoError| SweepError::Run(e.to_string());
    let mut staged = stresslet_io::Staged::new();
    // sorted by id
    let text = format!("{header}\n{}", csv_text(rows.values().map(Vec::as_slice))?);
    staged.bytes(&csv, text.as_bytes()).map_err(w)?;
    let names: Vec<&str> = header.split(',').collect();
    let class_col = names.iter().position(|&n| n == "class").unwrap_or(0);
    let mut classes: Vec<String> = vec![];
    let mut vectors: Vec<(String, Vec<f64>)> = names
        .iter()
        .enumerate()
        .filter(|(i, n)| *i != class_col && **n != "status")
        .map(|(_, n)| (n.to_string(), vec![]))
        .collect();
    let mut class_index = vec![];
    for f in rows.values() {
        let c = f[class_col].clone();
        let k = classes.iter().position(|x| *x == c).unwrap_or_else(|| {
            classes.push(c.clone());
            classes.len() - 1
        });
        class_index.push(k as f64);
        let mut j = 0;
        for (i, n) in names.iter().enumerate() {
            if i == class_col || *n == "status" {
                continue;
            }
            vectors[j].1.push(f[i].parse().unwrap_or(f64::NAN));
            j += 1;
        }
    }
    let mut vec_refs: Vec<(&str, &[f64])> = vectors
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    vec_refs.push(("class_index", &class_index));
    let class_list = classes.join(",");
    let image = stresslet_io::tables_image(
        &dir.join("sweep.h5"),
        &[],
        &[
            ("classes", &class_list),
            ("sweep", &spec.text),
            ("identity", &spec.identity().unwrap_or_default()),
        ],
        &vec_refs,
        &[],
    )
    .map_err(w)?;
    staged.bytes(&dir.join("sweep.h5"), &image).map_err(w)?;
    // the picture: first two axes
    if let Some(a0) = spec.axes.first() {
        let (xkey, xs) = (a0.key.as_str(), &a0.values);
        let (ykey, ys): (&str, Vec<f64>) = match spec.axes.get(1) {
            Some(a1) => (a1.key.as_str(), a1.values.clone()),
            None => ("", vec![0.0]),
        };
        let col = |key: &str| names.iter().position(|&n| n == key);
        let axis_cols: Vec<Option<usize>> = spec.axes.iter().map(|a| col(&a.key)).collect();
        let points = majority(&rows, &axis_cols, class_col);
        if spec.repeats > 1 {
            let text = majority_text(spec, &points)?;
            staged
                .bytes(&dir.join("majority.csv"), text.as_bytes())
                .map_err(w)?;
        }
        let cells: Vec<stresslet_io::plot::PhaseCell> = points.into_iter().map(|p| p.1).collect();
        let title = format!(
            "{}{}: {} sweep of {}{}",
            spec.scene,
            // the model law the sweep sets, which the scene's name does not say
            spec.set
                .iter()
                .find_map(|kv| kv.strip_prefix("params.unbinding="))
                .map_or_else(String::new, |v| format!(
                    ", {} unbinding",
                    v.trim_matches('"')
                )),
            match spec.kind {
                Kind::Linear => "linear",
                Kind::Nonlinear => "nonlinear",
            },
            rows.len(),
            if spec.repeats > 1 {
                format!(" runs ({} seeds a point)", spec.repeats)
            } else {
                String::new()
            }
        );
        staged
            .with(&dir.join("phase_diagram.png"), |p| {
                stresslet_io::plot::phase_diagram(
                    p,
                    xs,
                    &ys,
                    &cells,
                    (
                        &stresslet_io::plot::axis_label(xkey),
                        &stresslet_io::plot::axis_label(ykey),
                    ),
                    &title,
                )
            })
            .map_err(w)?;
    }
    staged.commit().map_err(w)
}

/// Each point's class, the majority over its repeats, with the fraction of repeats that agree
/// (a tie goes to the class first in [`Class::ALL`]); points are their values on every axis,
/// drawn at those of the first two.
fn majority(
    rows: &BTreeMap<usize, Vec<String>>,
    axis_cols: &[Option<usize>],
    class_col: usize,
) -> Vec<(Vec<f64>, stresslet_io::plot::PhaseCell, usize)> {
    let mut by_point: BTreeMap<Vec<u64>, (Vec<f64>, Vec<Class>)> = BTreeMap::new();
    for f in rows.values() {
        let values: Vec<f64> = axis_cols
            .iter()
            .map(|c| c.and_then(|c| f[c].parse().ok()).unwrap_or(0.0))
            .collect();
        // a class this build does not know (a newer file) is counted as failed
        let class = f[class_col].parse().unwrap_or(Class::Failed);
        by_point
            .entry(values.iter().map(|v| v.to_bits()).collect())
            .or_insert((values, vec![]))
            .1
            .push(class);
    }
    let rank = |c: Class| Class::ALL.iter().position(|k| *k == c).unwrap_or(0);
    by_point
        .into_values()
        .map(|(values, classes)| {
            let count = |c: Class| classes.iter().filter(|k| **k == c).count();
            let class = Class::ALL
                .into_iter()
                .max_by(|a, b| count(*a).cmp(&count(*b)).then(rank(*b).cmp(&rank(*a))))
                .unwrap_or(Class::Failed);
            let cell = stresslet_io::plot::PhaseCell {
                x: values.first().copied().unwrap_or(0.0),
                y: values.get(1).copied().unwrap_or(0.0),
                class,
                agreement: count(class) as f64 / classes.len().max(1) as f64,
            };
            (values, cell, classes.len())
        })
        .collect()
}

/// `majority.csv`: per point, its axis values, the majority class over the repeats found, the
/// fraction of them in it, and how many were found (fewer than `repeats` in an unfinished
/// sweep).
fn majority_text(
    spec: &SweepSpec,
    cells: &[(Vec<f64>, stresslet_io::plot::PhaseCell, usize)],
) -> Result<String, SweepError> {
    let mut header: Vec<String> = spec.axes.iter().map(|a| a.key.clone()).collect();
    header.extend(["class".into(), "agreement".into(), "runs".into()]);
    let mut rows = vec![header];
    for (values, c, runs) in cells {
        let mut r: Vec<String> = values.iter().map(f64::to_string).collect();
        r.extend([
            c.class.to_string(),
            format!("{:.4}", c.agreement),
            runs.to_string(),
        ]);
        rows.push(r);
    }
    csv_text(rows.iter().map(Vec::as_slice))
}

/// The shard a sweep directory holds (`None`: the whole sweep), from its [`SHARD`] file.
fn stored_shard(dir: &Path) -> Result<Option<(usize, usize)>, SweepError> {
    let Ok(text) = read_text(dir.join(SHARD)) else {
        return Ok(None);
    };
    text.trim()
        .split_once('/')
        .and_then(|(i, n)| Some((i.parse().ok()?, n.parse().ok()?)))
        .filter(|&(i, n): &(usize, usize)| i >= 1 && i <= n)
        .map(Some)
        .ok_or_else(|| SweepError::Invalid {
            key: dir.join(SHARD).display().to_string(),
            message: format!("`{}` is not a shard I/N", text.trim()),
        })
}

/// Joins the `points.csv` of sharded runs into `out` (the union by point id). A point found
/// in two parts, or a shard given twice, is refused; so is a set of parts that does not hold
/// every point of the sweep (the message names the missing shards, or the first missing
/// points), unless `partial`.
///
/// # Errors
/// [`SweepError`] if the parts come from different sweeps, overlap, are incomplete (without
/// `partial`), or files cannot be read/written.
pub fn merge(parts: &[&Path], out: &Path, partial: bool) -> Result<usize, SweepError> {
    let first = parts.first().ok_or_else(|| SweepError::Invalid {
        key: "DIR".into(),
        message: "give at least one sweep directory".into(),
    })?;
    let text = read_text(first.join("sweep.toml")).map_err(|e| io(first, e))?;
    let spec = SweepSpec::parse(&text)?;
    let identity = stored_identity(first)?.unwrap_or_default();
    let mut all: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    let mut owner: BTreeMap<usize, String> = BTreeMap::new();
    let mut shards: Vec<(String, Option<(usize, usize)>)> = vec![];
    let mut header = String::new();
    for p in parts {
        let id = stored_identity(p)?;
        if id.as_deref() != Some(identity.as_str()) {
            return Err(SweepError::Invalid {
                key: p.display().to_string(),
                message: format!(
                    "this part is sweep {}, the first part is sweep {identity}: they come from different sweeps",
                    id.as_deref().unwrap_or("(none)")
                ),
            });
        }
        let (h, rows) = read_points(&p.join("points.csv"))?;
        if !header.is_empty() && h != header {
            return Err(SweepError::Invalid {
                key: p.display().to_string(),
                message: "its points.csv header differs from the first part's".into(),
            });
        }
        header = h;
        let shard = stored_shard(p)?;
        if let Some((other, _)) = shards
            .iter()
            .find(|(_, sh)| shard.is_some() && *sh == shard)
        {
            let (i, n) = shard.unwrap_or((1, 1));
            return Err(SweepError::Invalid {
                key: p.display().to_string(),
                message: format!("shard {i}/{n} is given twice (also {}): a part once", other),
            });
        }
        shards.push((p.display().to_string(), shard));
        for (id, row) in rows {
            if let Some(from) = owner.insert(id, p.display().to_string()) {
                return Err(SweepError::Invalid {
                    key: p.display().to_string(),
                    message: format!("point {id} is also in {from}: the parts overlap"),
                });
            }
            all.insert(id, row);
        }
    }
    let missing: Vec<usize> = (0..spec.len()).filter(|id| !all.contains_key(id)).collect();
    if !missing.is_empty() && !partial {
        // name the missing shards when the parts are shards of one N
        let ns: std::collections::BTreeSet<usize> = shards
            .iter()
            .filter_map(|(_, s)| s.map(|(_, n)| n))
            .collect();
        let which = match (ns.len(), ns.first()) {
            (1, Some(&n)) => {
                let absent: Vec<String> = (1..=n)
                    .filter(|i| !shards.iter().any(|(_, s)| *s == Some((*i, n))))
                    .map(|i| format!("{i}/{n}"))
                    .collect();
                if absent.is_empty() {
                    "every shard is here, but some are unfinished (`sweep --resume --shard I/N` completes one)".to_string()
                } else {
                    format!("missing shards {}", absent.join(", "))
                }
            }
            _ => {
                let first: Vec<String> = missing.iter().take(10).map(ToString::to_string).collect();
                format!(
                    "missing points {}{}",
                    first.join(", "),
                    if missing.len() > 10 { ", …" } else { "" }
                )
            }
        };
        return Err(SweepError::Invalid {
            key: "parts".into(),
            message: format!(
                "they hold {} of the sweep's {} points: {which}; pass --partial to merge them anyway",
                all.len(),
                spec.len()
            ),
        });
    }
    // the output may be one of the parts, or new, but never another sweep
    if let Some(id) = stored_identity(out)?.filter(|id| *id != identity) {
        return Err(SweepError::Invalid {
            key: "--out".into(),
            message: format!(
                "{} holds another sweep ({id}; the parts are {identity}): choose another --out",
                out.display()
            ),
        });
    }
    if out.join("points.csv").exists() && !out.join("sweep.toml").exists() {
        return Err(SweepError::Invalid {
            key: "--out".into(),
            message: format!(
                "{} holds a points.csv of unknown origin: choose another --out",
                out.display()
            ),
        });
    }
    std::fs::create_dir_all(out).map_err(|e| bad_out(out, e))?;
    let _lock = lock(out)?;
    put(&out.join("sweep.toml"), &text)?;
    put(&out.join(IDENTITY), &format!("{identity}\n"))?;
    match std::fs::remove_file(out.join(SHARD)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(out, e)),
        _ => {}
    }
    let csv = format!("{header}\n{}", csv_text(all.values().map(Vec::as_slice))?);
    put(&out.join("points.csv"), &csv)?;
    finish(&spec, out)?;
    Ok(all.len())
}

#[cfg(test)]
mod majority_tests {
    use super::*;

    #[test]
    fn the_majority_class_and_its_agreement_per_point() {
        // columns: id, B, repeat, class; point B = 1 has three repeats, B = 2 a tie
        let row = |id: usize, b: &str, r: &str, c: &str| {
            (id, vec![id.to_string(), b.into(), r.into(), c.into()])
        };
        let rows: BTreeMap<usize, Vec<String>> = [
            row(0, "1", "0", "swap"),
            row(1, "2", "0", "travelling"),
            row(2, "1", "1", "travelling"),
            row(3, "2", "1", "swap"),
            row(4, "1", "2", "swap"),
        ]
        .into_iter()
        .collect();
        let m = majority(&rows, &[Some(1)], 3);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].0, vec![1.0]);
        assert_eq!((m[0].2, m[1].2), (3, 2));
        assert_eq!(m[0].1.class, Class::Swap);
        assert!((m[0].1.agreement - 2.0 / 3.0).abs() < 1e-15);
        // a tie goes to the class listed first (travelling before swap)
        assert_eq!(m[1].1.class, Class::Travelling);
        assert_eq!(m[1].1.agreement, 0.5);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A status with commas and quotes (an error message) survives points.csv, and a line torn
    /// by a crash is dropped, not misread.
    #[test]
    fn csv_rows_round_trip_and_torn_lines_are_dropped() {
        let rows = vec![
            vec!["0".to_string(), "1.5".into(), "error: \"x\", then y".into()],
            vec!["1".to_string(), "2".into(), "completed".into()],
        ];
        let text = csv_text(rows.iter().map(Vec::as_slice)).expect("csv");
        let full = format!("id,v,status\n{text}");
        let (header, back) = csv_records(&full);
        assert_eq!(header, "id,v,status");
        assert_eq!(back, rows);
        let torn = &full[..full.len() - 5];
        assert_eq!(csv_records(torn).1, rows[..1].to_vec());
    }

    fn spec(text: &str) -> SweepSpec {
        SweepSpec::parse(text).expect("sweep")
    }

    #[test]
    fn repeat_r_runs_from_the_points_own_seed_plus_r() {
        let s = spec(
            "scene = \"s1\"\nrepeats = 3\nset = { \"initial.seed\" = 7 }\n[[axis]]\nkey = \"params.B\"\nvalues = [8.0]\n",
        );
        let seeds: Vec<Option<String>> = (0..3)
            .map(|id| {
                overrides(&s, id)
                    .expect("overrides")
                    .into_iter()
                    .rfind(|o| o.starts_with("initial.seed="))
            })
            .collect();
        assert_eq!(
            seeds,
            vec![
                Some("initial.seed=7".into()),
                Some("initial.seed=8".into()),
                Some("initial.seed=9".into())
            ]
        );
        // a swept seed is the base of its repeats
        let s = spec(
            "scene = \"s1\"\nrepeats = 2\n[[axis]]\nkey = \"initial.seed\"\nvalues = [5, 40]\n",
        );
        let last = overrides(&s, 3).expect("overrides");
        assert_eq!(last.last().map(String::as_str), Some("initial.seed=41"));
    }

    #[test]
    fn the_identity_follows_the_resolved_points() {
        let a = "scene = \"s1\"\nkind = \"linear\"\nset = { \"params.eta\" = 1.0 }\n[[axis]]\nkey = \"params.B\"\nvalues = [2.0, 4.0]\n";
        let id = spec(a).identity().expect("id");
        assert_eq!(id, spec(a).identity().expect("id"), "stable");
        // comments and layout do not change the points
        let reformatted = format!("# a comment\n{a}");
        assert_eq!(id, spec(&reformatted).identity().expect("id"));
        for changed in [
            a.replace("1.0 }", "50.0 }"),
            a.replace("4.0]", "4.000000001]"),
            a.replace("linear", "nonlinear"),
            a.replace("params.B", "params.C"),
            format!("repeats = 2\n{a}"),
        ] {
            assert_ne!(id, spec(&changed).identity().expect("id"), "{changed}");
        }
    }

    #[test]
    fn point_counts_are_checked_products() {
        let four = (0..4)
            .map(|i| {
                format!(
                    "[[axis]]\nkey = \"params.k{}\"\nlinspace = [0.0, 1.0, 65536]\n",
                    i + 1
                )
            })
            .collect::<String>();
        let e = SweepSpec::parse(&format!("scene = \"s1\"\n{four}")).expect_err("2^64 points");
        assert!(e.to_string().contains("more than 1e8 points"), "{e}");
        let ok = spec("scene = \"s1\"\nrepeats = 4\n[[axis]]\nkey = \"params.B\"\nlinspace = [1.0, 2.0, 1000]\n");
        assert_eq!(ok.len(), 4000);
        assert_eq!(ok.point(3999), (vec![2.0], 3));
    }
}
