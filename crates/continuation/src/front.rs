//! The scene-level front of the continuation, shared by the CLI (`stresslet continue`) and
//! the Python wheel: a request (the parameter, its end, the start) checked against a scene,
//! the branch computed, and written as branch.csv, branch.h5 (a run-file layout: any point
//! starts a run with `initial.kind = "file"`), branch.json and branch.png.

use crate::{self as cont, Branch, HopfPoint, Settings, Start, Stop, System};
use num_complex::Complex64 as C;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use stresslet_model::show;
use stresslet_scene::{Scene, SceneError};

/// A scene with overrides (the CLI loads a file or a bundled name, Python parses its text).
pub type SceneLoader = dyn Fn(&[String]) -> Result<Scene, SceneError> + Send + Sync;

/// What went wrong: the user's input (a bad key, value or start), or writing the files.
#[derive(Debug, thiserror::Error)]
pub enum FrontError {
    /// Bad input: names the key, the value and the constraint.
    #[error("{0}")]
    Input(String),
    /// The files could not be written.
    #[error("writing the branch: {0}")]
    Write(String),
}

fn bad(m: impl std::fmt::Display) -> FrontError {
    FrontError::Input(m.to_string())
}

/// Where a branch starts.
#[derive(Debug, Clone, PartialEq)]
pub enum Begin {
    /// The Hopf point of the homogeneous state of this box mode (`None`: the first met).
    Hopf(Option<usize>),
    /// The stationary bifurcation of the homogeneous state of this box mode (`None`: the
    /// first met), where steady patterns are born.
    Steady(Option<usize>),
    /// Snapshot (or branch point) `index` of a run file or a branch.h5 (negative from the end).
    File(PathBuf, i64),
}

/// A continuation request.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// The dotted scene key moved (under `params.`).
    pub param: String,
    /// Where it is moved to.
    pub to: f64,
    /// The start.
    pub begin: Begin,
    /// Periodic orbits (swaps) by shooting instead of travelling waves.
    pub orbit: bool,
    /// The orbit's period guess (default: read off the run).
    pub period: Option<f64>,
    /// The flow map's step (orbits).
    pub dt: f64,
    /// Step control.
    pub settings: Settings,
}

/// A computed branch, ready to be written or returned.
pub struct Outcome {
    /// The discretised problem (its grid, packing and names).
    pub sys: System,
    /// The points.
    pub rows: Vec<Row>,
    /// The parameter's key.
    pub key: String,
    /// Why the branch ended.
    pub stop: Stop,
    /// The Hopf point it started from.
    pub hopf: Option<HopfPoint>,
    /// The scene as TOML.
    pub scene_toml: String,
    /// `"travelling waves"` or `"periodic orbits"`.
    pub what: &'static str,
    /// What the spectra hold: `"eigenvalue"` or `"multiplier"`.
    pub spectrum: &'static str,
    /// The printed summary.
    pub report: String,
}

/// The value of dotted `key` in the scene's TOML.
fn scene_value(toml_text: &str, key: &str) -> Option<f64> {
    let table: toml::Table = toml_text.parse().ok()?;
    let mut v = toml::Value::Table(table);
    for part in key.split('.') {
        v = v.get(part)?.clone();
    }
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Fourier-resamples grid values `u` at uniform points `x` (any offset) onto `n` points `j L/n`.
fn resample(x: &[f64], u: &[f64], l: f64, n: usize) -> Vec<f64> {
    let m_in = x.len();
    let nact = (n / 2).min(m_in.div_ceil(2));
    let coef: Vec<C> = (0..nact)
        .map(|m| {
            let k = 2.0 * std::f64::consts::PI * m as f64 / l;
            x.iter()
                .zip(u)
                .map(|(&xj, &uj)| uj * C::from_polar(1.0, -k * xj))
                .sum::<C>()
                / m_in as f64
        })
        .collect();
    (0..n)
        .map(|j| {
            let xj = j as f64 * l / n as f64;
            coef.iter()
                .enumerate()
                .map(|(m, c)| {
                    let k = 2.0 * std::f64::consts::PI * m as f64 / l;
                    let w = if m == 0 { 1.0 } else { 2.0 };
                    w * (c * C::from_polar(1.0, k * xj)).re
                })
                .sum()
        })
        .collect()
}

/// The starting state and a speed guess from snapshots `index − 1` and `index` of a run file
/// (or the single snapshot of a branch file, whose speed it stores).
fn state_from_file(sys: &System, path: &Path, index: i64) -> Result<(Vec<f64>, f64), FrontError> {
    let names = sys.names.clone();
    let snap = stresslet_io::read_snapshot(path, index, &names).map_err(bad)?;
    // the file's grid must be the scene's box: uniform points a spacing L/m apart
    let m_in = snap.x.len();
    let spacing = if m_in > 1 {
        snap.x[1] - snap.x[0]
    } else {
        f64::NAN
    };
    let fits = (spacing - sys.l / m_in as f64).abs() <= 1e-9 * sys.l; // false for NaN too
    if !fits {
        return Err(bad(format!(
            "{}: its grid ({m_in} points {spacing} apart) is not the scene's box of length {} (the run is of another scene or domain)",
            path.display(),
            sys.l
        )));
    }
    let on_grid = |s: &stresslet_io::Snapshot| -> Vec<Vec<f64>> {
        s.fields
            .iter()
            .map(|(_, u)| resample(&s.x, u, sys.l, sys.n))
            .collect()
    };
    let x = sys.from_grid(&on_grid(&snap));
    if (0..sys.nf).all(|f| (1..sys.nact).all(|m| sys.coef(&x, f, m).norm() < 1e-12)) {
        return Err(bad(format!(
            "{}: snapshot {index} is homogeneous: no pattern to continue (start from a Hopf point with --hopf, or a stationary bifurcation with --steady)",
            path.display()
        )));
    }
    // a branch file holds each point's speed; a run's speed is read off two snapshots
    if let Some(c) = branch_speed(path, index) {
        return Ok((x, c));
    }
    // the snapshot before (none before the first)
    let before = if index == 0 { i64::MIN } else { index - 1 };
    let c = match stresslet_io::read_snapshot(path, before, &names) {
        Ok(prev) if prev.t < snap.t => {
            let xp = sys.from_grid(&on_grid(&prev));
            let f = sys.nf - 1;
            let m = sys.carrier(&x, f);
            if m == 0 {
                0.0
            } else {
                let dth = (sys.coef(&x, f, m) / sys.coef(&xp, f, m)).arg();
                -dth / (sys.k[m] * (snap.t - prev.t))
            }
        }
        _ => 0.0,
    };
    Ok((x, c))
}

/// The orbit a run settled on, as the sweep classifier reads its last density.
enum RunOrbit {
    /// A swap: its period.
    Swap(f64),
    /// A modulated wave: its modulation period `2π/Ω` in the carrier's frame, and the
    /// carrier's box mode.
    Modulated(f64, usize),
}

/// The periodic orbit a run's last density settled on, as the sweep classifier reads it: a
/// swap gives its period (shift 0); a modulated wave its modulation period `2π/Ω` in the
/// carrier's frame (a relative periodic orbit, whose shift is found from the state).
fn orbit_from_run(sys: &System, path: &Path) -> Result<RunOrbit, FrontError> {
    let run = stresslet_io::read_run(path).map_err(bad)?;
    let name = sys.names[sys.nf - 1];
    let Some((_, snaps)) = run.fields.iter().find(|(n, _)| n == name) else {
        return Err(bad(format!("{}: no field {name}", path.display())));
    };
    let c = stresslet_sweep::classify(
        &run.t,
        snaps,
        sys.l,
        stresslet_model::Status::Completed,
        None,
    );
    match c.class {
        stresslet_model::Class::Swap if c.period.is_finite() => Ok(RunOrbit::Swap(c.period)),
        stresslet_model::Class::Modulated
            if c.modulation_frequency.is_finite() && c.modulation_frequency != 0.0 =>
        {
            Ok(RunOrbit::Modulated(
                std::f64::consts::TAU / c.modulation_frequency.abs(),
                c.mode.max(1),
            ))
        }
        stresslet_model::Class::Travelling => Err(bad(format!(
            "{}: the run settled on a rigid travelling wave (speed {:.6}): continue it without --orbit",
            path.display(),
            c.speed
        ))),
        other => Err(bad(format!(
            "{}: the run's last density is classed {} (not a swap or a modulated wave): no periodic orbit to start from (give --period T to try one)",
            path.display(),
            other.as_str()
        ))),
    }
}

/// The speed stored for point `index` of a branch file, if `path` is one.
fn branch_speed(path: &Path, index: i64) -> Option<f64> {
    let file = hdf5::File::open(path).ok()?;
    let c: Vec<f64> = file.dataset("c").ok()?.read_raw().ok()?;
    let i = if index < 0 {
        c.len() as i64 + index
    } else {
        index
    };
    c.get(usize::try_from(i).ok()?).copied()
}

/// The printed summary of an orbit branch.
fn orbit_report(
    sys: &System,
    branch: &cont::orbit::OrbitBranch,
    key: &str,
    guess: &str,
    dt: f64,
    secs: f64,
) -> String {
    let first = &branch.points[0];
    let mut text = format!(
        "orbit: {key} = {:.6}, period {:.8} ({guess}), shift {:.6} (drift speed {:.6}), amplitude {:.4e}, {} ({} multipliers outside the unit circle; leading |mu| = {:.6})\n",
        first.orbit.p,
        first.orbit.period,
        first.orbit.shift,
        first.orbit.drift,
        first.orbit.amplitude,
        if first.floquet.unstable == 0 { "stable" } else { "unstable" },
        first.floquet.unstable,
        first.floquet.multipliers.first().map_or(f64::NAN, |m| m.norm())
    );
    for (i, pt) in branch.points.iter().enumerate() {
        if let Some((kind, at)) = &pt.bifurcation {
            text.push_str(&format!(
                "point {i}: {kind} at {key} ≈ {at:.6}; now {}\n",
                if pt.floquet.unstable == 0 {
                    "stable"
                } else {
                    "unstable"
                }
            ));
        }
    }
    let last = &branch.points[branch.points.len() - 1].orbit;
    text.push_str(&format!(
        "end: {key} = {:.6}, period {:.6}, amplitude {:.4e}: {}\n{} orbits, {:.1} s (n = {}, dt = {})\n",
        last.p, last.period, last.amplitude, branch.stop, branch.points.len(), secs, sys.n, dt
    ));
    text
}

/// The printed summary: the start, the bifurcations, the end.
fn report(sys: &System, b: &Branch, key: &str, secs: f64) -> String {
    let mut s = String::new();
    if let Some(h) = &b.hopf {
        s.push_str(&format!(
            "{} of box mode {} at {key} = {:.10}: omega = {:.10}, c = {:+.10}\n",
            if h.omega == 0.0 {
                "stationary bifurcation"
            } else {
                "Hopf point"
            },
            h.mode,
            h.p,
            h.omega,
            h.c
        ));
    }
    let first = &b.points[0];
    s.push_str(&format!(
        "start: {key} = {:.6}, c = {:+.6}, amplitude {:.4e}, mode {}, {}\n",
        first.p,
        first.c,
        first.amplitude,
        first.mode,
        if first.stability.stable() {
            "stable"
        } else {
            "unstable"
        }
    ));
    for (i, pt) in b.points.iter().enumerate() {
        if let Some(bif) = &pt.bifurcation {
            s.push_str(&format!(
                "point {i}: {} at {key} ≈ {:.6} (critical mode {}, eigenvalue {:.4e}{:+.4e}i); now {}\n",
                bif.kind,
                bif.at,
                bif.mode,
                bif.eigenvalue.re,
                bif.eigenvalue.im,
                if pt.stability.stable() { "stable" } else { "unstable" }
            ));
        }
    }
    let last = &b.points[b.points.len() - 1];
    s.push_str(&format!(
        "end: {key} = {:.6}, c = {:+.6}, amplitude {:.4e}: {}\n{} points, {} evaluations of the right-hand side, {:.1} s (n = {})\n",
        last.p,
        last.c,
        last.amplitude,
        b.stop,
        b.points.len(),
        sys.evals,
        secs,
        sys.n
    ));
    s
}

/// One point of a branch as the files hold it (a wave or an orbit).
pub struct Row {
    /// The parameter.
    pub p: f64,
    /// The speed (orbits: the drift per period over the period).
    pub c: f64,
    /// The temporal period (waves: at a fixed point; `None` for a steady pattern).
    pub period: Option<f64>,
    /// max − min of the last density (orbits: over the orbit).
    pub amplitude: f64,
    /// Whether nothing grows.
    pub stable: bool,
    /// `(kind, where, critical mode)` of a bifurcation since the previous point.
    pub bifurcation: Option<(String, f64, Option<usize>)>,
    /// The carrier mode of the last density.
    pub mode: usize,
    /// Eigenvalues (multipliers) that grow.
    pub unstable: usize,
    /// The leading eigenvalue (waves) or multiplier (orbits).
    pub lead: Option<C>,
    /// The leading eigenvalues or multipliers.
    pub spectrum: Vec<C>,
    /// The Newton residual.
    pub residual: f64,
    /// The spectral tail.
    pub tail: f64,
    /// The state, packed.
    pub x: Vec<f64>,
}

fn wave_rows(sys: &System, b: &Branch) -> Vec<Row> {
    b.points
        .iter()
        .map(|pt| Row {
            p: pt.p,
            c: pt.c,
            period: pt.period(sys.l),
            amplitude: pt.amplitude,
            stable: pt.stability.stable(),
            bifurcation: pt
                .bifurcation
                .as_ref()
                .map(|bf| (bf.kind.clone(), bf.at, Some(bf.mode))),
            mode: pt.mode,
            unstable: pt.stability.unstable,
            lead: pt.stability.leading_eigenvalue(),
            spectrum: pt.stability.eigenvalues.clone(),
            residual: pt.residual,
            tail: pt.tail,
            x: pt.x.clone(),
        })
        .collect()
}

fn orbit_rows(sys: &System, b: &cont::orbit::OrbitBranch) -> Vec<Row> {
    b.points
        .iter()
        .map(|pt| {
            let o = &pt.orbit;
            Row {
                p: o.p,
                c: o.drift,
                period: Some(o.period),
                amplitude: o.amplitude,
                stable: pt.floquet.unstable == 0,
                bifurcation: pt
                    .bifurcation
                    .as_ref()
                    .map(|(k, at)| (k.clone(), *at, None)),
                mode: sys.carrier(&o.x, sys.nf - 1),
                unstable: pt.floquet.unstable,
                lead: pt.floquet.multipliers.first().copied(),
                spectrum: pt.floquet.multipliers.clone(),
                residual: o.residual,
                tail: sys.tail(&o.x),
                x: o.x.clone(),
            }
        })
        .collect()
}

/// The files a branch directory holds.
pub const BRANCH_FILES: [&str; 4] = ["branch.csv", "branch.h5", "branch.json", "branch.png"];

/// Writes branch.csv, branch.h5, branch.json and branch.png into `out` (an existing
/// directory) all or none: each is staged under a temporary name, and only when all four are
/// complete are they renamed into place. A failure (a full disk) leaves the directory as it was:
/// the earlier branch's four files, or none.
///
/// # Errors
/// [`FrontError::Write`] naming the file.
pub fn write(out: &Path, o: &Outcome) -> Result<(), FrontError> {
    let (sys, rows, key) = (&o.sys, &o.rows, o.key.as_str());
    let meta = o;
    let mut csv = format!(
        "{key},c,period,amplitude,stable,bifurcation,mode,unstable,lambda_re,lambda_im,critical_mode,bifurcation_at,residual,tail\n"
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.12e}"));
    for r in rows {
        let bif = r.bifurcation.as_ref();
        csv.push_str(&format!(
            "{:.12e},{:.12e},{},{:.12e},{},{},{},{},{},{},{},{},{:.3e},{:.3e}\n",
            r.p,
            r.c,
            opt(r.period),
            r.amplitude,
            r.stable,
            bif.map_or("", |b| b.0.as_str()),
            r.mode,
            r.unstable,
            opt(r.lead.map(|l| l.re)),
            opt(r.lead.map(|l| l.im)),
            bif.and_then(|b| b.2)
                .map_or(String::new(), |m| m.to_string()),
            opt(bif.map(|b| b.1)),
            r.residual,
            r.tail
        ));
    }
    let w = |e: stresslet_io::IoError| FrontError::Write(e.to_string());
    let mut staged = stresslet_io::Staged::new();
    staged
        .bytes(&out.join("branch.csv"), csv.as_bytes())
        .map_err(w)?;
    // branch.h5: a run-file layout (x, t, fields/<name>) so that `initial.kind = "file"` starts
    // a run from any point (index = the point), plus the branch's columns and spectra
    let xg: Vec<f64> = (0..sys.n)
        .map(|j| j as f64 * sys.l / sys.n as f64)
        .collect();
    let grids: Vec<Vec<Vec<f64>>> = rows.iter().map(|r| sys.to_grid(&r.x)).collect();
    let fields: Vec<(String, Vec<Vec<f64>>)> = sys
        .names
        .iter()
        .enumerate()
        .map(|(f, name)| {
            (
                format!("fields/{name}"),
                grids.iter().map(|g| g[f].clone()).collect(),
            )
        })
        .collect();
    let col = |f: &dyn Fn(&Row) -> f64| -> Vec<f64> { rows.iter().map(f).collect() };
    let index: Vec<f64> = (0..rows.len()).map(|i| i as f64).collect();
    let keep = rows.iter().map(|r| r.spectrum.len()).max().unwrap_or(0);
    let spec = |f: &dyn Fn(&C) -> f64| -> Vec<Vec<f64>> {
        rows.iter()
            .map(|r| {
                (0..keep)
                    .map(|i| r.spectrum.get(i).map_or(f64::NAN, f))
                    .collect()
            })
            .collect()
    };
    let (ere, eim) = (spec(&|z| z.re), spec(&|z| z.im));
    let (name_re, name_im) = (
        format!("{}s_re", meta.spectrum),
        format!("{}s_im", meta.spectrum),
    );
    let mut matrices: Vec<(&str, &[Vec<f64>])> = fields
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    matrices.push((&name_re, &ere));
    matrices.push((&name_im, &eim));
    let hopf = meta.hopf.as_ref();
    let image = stresslet_io::tables_image(
        &out.join("branch.h5"),
        &[
            ("L", sys.l),
            ("hopf_p", hopf.map_or(f64::NAN, |h| h.p)),
            ("hopf_omega", hopf.map_or(f64::NAN, |h| h.omega)),
            ("hopf_mode", hopf.map_or(f64::NAN, |h| h.mode as f64)),
        ],
        &[
            ("param", key),
            ("stop", &meta.stop.to_string()),
            ("scene", &meta.scene_toml),
            ("kind", meta.what),
        ],
        &[
            ("x", &xg),
            ("t", &index),
            ("param", &col(&|r| r.p)),
            ("c", &col(&|r| r.c)),
            ("period", &col(&|r| r.period.unwrap_or(f64::NAN))),
            ("amplitude", &col(&|r| r.amplitude)),
            ("stable", &col(&|r| f64::from(u8::from(r.stable)))),
        ],
        &matrices,
    )
    .map_err(w)?;
    staged.bytes(&out.join("branch.h5"), &image).map_err(w)?;
    let bifs: Vec<serde_json::Value> = rows
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.bifurcation.as_ref().map(|(kind, at, mode)| serde_json::json!({"point": i, "kind": kind, "at": at, "mode": mode}))
        })
        .collect();
    let json = serde_json::json!({
        "param": key,
        "kind": meta.what,
        "points": rows.len(),
        "stop": meta.stop.code(),
        "stop_reason": meta.stop.to_string(),
        "hopf": hopf.map(|h| serde_json::json!({"p": h.p, "mode": h.mode, "omega": h.omega, "c": h.c})),
        "bifurcations": bifs,
        "n": sys.n,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| FrontError::Write(e.to_string()))?;
    staged
        .bytes(&out.join("branch.json"), (text + "\n").as_bytes())
        .map_err(w)?;
    let curve = stresslet_io::plot::BranchCurve {
        name: meta.what.into(),
        points: rows.iter().map(|r| (r.p, r.amplitude, r.stable)).collect(),
        // each bifurcation on the curve: its amplitude interpolated between its two points
        marks: rows
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let b = r.bifurcation.as_ref()?;
                let amp = match i.checked_sub(1).map(|j| &rows[j]) {
                    Some(q) if q.p != r.p => {
                        q.amplitude + (b.1 - q.p) / (r.p - q.p) * (r.amplitude - q.amplitude)
                    }
                    _ => r.amplitude,
                };
                Some((b.1, amp, b.0.replace('_', " ")))
            })
            .collect(),
    };
    staged
        .with(&out.join("branch.png"), |p| {
            stresslet_io::plot::bifurcation(
                p,
                &[curve],
                (key, "amplitude (max − min of the last density)"),
                "branch (solid: stable, dashed: unstable)",
            )
        })
        .map_err(w)?;
    staged.commit().map_err(w)
}

/// The branch files `dir` already holds.
pub fn existing_branch(dir: &Path) -> Vec<&'static str> {
    BRANCH_FILES
        .into_iter()
        .filter(|f| dir.join(f).exists())
        .collect()
}

/// What a point of a travelling-wave branch costs on `n` grid points of `nf` fields: each
/// Newton step and each stability test builds and factors (or decomposes) a dense Jacobian of
/// the packed unknowns and the speed. Measured peak memory is about 7–8 of its copies (the
/// Jacobian, its transpose while built, the reduced stability matrix, faer's factors and the
/// complex eigenvectors): 8 are counted. The time is ~1e-9 s × unknowns³ a point on this
/// project's machine (n = 512: 3.4 s a point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseCost {
    /// The Jacobian's order.
    pub unknowns: usize,
    /// Bytes at the peak.
    pub bytes: f64,
    /// Seconds a point, roughly.
    pub seconds: f64,
}

/// [`DenseCost`] of a wave branch on `n` points of `nf` fields.
pub fn dense_cost(n: usize, nf: usize) -> DenseCost {
    let unknowns = nf * n.saturating_sub(1) + 1;
    let m = unknowns as f64;
    DenseCost {
        unknowns,
        bytes: 8.0 * 8.0 * m * m,
        seconds: 1e-9 * m * m * m,
    }
}

/// A duration in words (`3 min`, `1.2 h`).
pub fn duration(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// The CLI's flags in a message, as the Python keywords of `stresslet.continuation` name them
/// (`--ds-max 0.2` → `ds_max = 0.2`): one set of messages for both interfaces.
pub fn python_names(message: &str) -> String {
    const FLAGS: [(&str, &str); 15] = [
        ("--max-points", "max_points ="),
        ("--ds-max", "ds_max ="),
        ("--ds", "ds ="),
        ("--to", "to ="),
        ("--param", "param ="),
        ("--dt", "dt ="),
        ("--period", "period ="),
        ("--hopf", "hopf ="),
        ("--steady", "steady = True"),
        ("--orbit", "orbit = True"),
        ("--from", "from_run ="),
        ("--file", "file ="),
        ("--force", "force = True"),
        ("--point", "point ="),
        ("--set", "Scene overrides:"),
    ];
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    'scan: while let Some(i) = rest.find("--") {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        for (flag, kw) in FLAGS {
            let boundary = tail[flag.len().min(tail.len())..]
                .chars()
                .next()
                .is_none_or(|c| !(c.is_ascii_alphanumeric() || c == '-'));
            if tail.starts_with(flag) && boundary {
                out.push_str(kw);
                rest = &tail[flag.len()..];
                if kw.ends_with('=') && rest.starts_with(' ') {
                    rest = &rest[1..];
                    out.push(' ');
                }
                continue 'scan;
            }
        }
        out.push_str("--");
        rest = &tail[2..];
    }
    out.push_str(rest);
    out
}

/// Checks `req` against the scene `load(&[])`, computes the branch, and returns it with its
/// printed summary. `progress(points, most)` after each point.
///
/// # Errors
/// [`FrontError::Input`] naming the key, the value and the constraint; a start that does not
/// converge is the input's too (the state is not near a wave or an orbit).
pub fn compute(
    load: Arc<SceneLoader>,
    label: &str,
    req: &Request,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Outcome, FrontError> {
    let base = load(&[]).map_err(bad)?;
    let Some((l, n, walls)) = base.domain.as_line() else {
        return Err(bad(format!(
            "{label}: continuation solves 1D periodic scenes; this scene is on a plane (dim = 2)"
        )));
    };
    if walls {
        return Err(bad(format!(
            "{label}: domain.boundary = \"walls\": continuation solves periodic lines (travelling waves need a periodic box)"
        )));
    }
    let key = req.param.clone();
    if !key.starts_with("params.") {
        return Err(bad(format!("--param {key}: continuation moves a model parameter (a key under params., e.g. params.zeta_avg)")));
    }
    let Some(p0) = scene_value(&base.toml, &key) else {
        return Err(bad(format!("--param {key}: the scene does not set it; give its starting value with --set {key}=VALUE")));
    };
    if !req.to.is_finite() || req.to == p0 {
        return Err(bad(format!(
            "--to {}: must be finite and differ from the starting {key} = {}",
            show(req.to),
            show(p0)
        )));
    }
    let s = &req.settings;
    for (name, v, ok) in [
        ("--ds", s.ds, s.ds > 0.0 && s.ds.is_finite()),
        (
            "--ds-max",
            s.ds_max,
            s.ds_max >= s.ds && s.ds_max.is_finite(),
        ),
        ("--dt", req.dt, req.dt > 0.0 && req.dt.is_finite()),
    ] {
        if !ok {
            return Err(bad(format!(
                "{name} {}: must be finite and > 0 (and --ds <= --ds-max)",
                show(v)
            )));
        }
    }
    if s.max_points < 2 {
        return Err(bad(format!(
            "--max-points {}: must be at least 2",
            s.max_points
        )));
    }
    // the model at p: the scene with the parameter set (its validation applies at every p)
    let (loader, k) = (Arc::clone(&load), key.clone());
    let model_at = Box::new(move |p: f64| {
        loader(&[format!("{k}={p:?}")])
            .and_then(|s| s.build_model())
            .map_err(|e| e.to_string())
    });
    model_at(req.to).map_err(|e| bad(format!("--to {}: {e}", show(req.to))))?;
    if !req.orbit {
        let nf = base.build_model().map_err(bad)?.n_fields();
        let cost = dense_cost(n, nf);
        let limits = stresslet_io::memory::MemoryLimits::now();
        let room = limits.available().unwrap_or(f64::INFINITY);
        if cost.bytes > 0.8 * room {
            return Err(bad(format!(
                "domain.n = {n}: a wave branch on this grid holds dense Jacobians of {} unknowns, about {:.1} GiB, more than {:.1} GiB ({} {:.1} GiB free); each point would also take roughly {}. Continuation resolves waves with a few hundred points: use a smaller domain.n",
                cost.unknowns,
                cost.bytes / 2f64.powi(30),
                0.8 * room / 2f64.powi(30),
                limits.binding(),
                room / 2f64.powi(30),
                duration(cost.seconds)
            )));
        }
    }
    let mut sys = System::new(n, l, base.dealias, p0, model_at).map_err(bad)?;
    let started = std::time::Instant::now();
    let most = s.max_points;
    if req.orbit {
        let os = cont::orbit::OrbitSettings {
            dt: req.dt,
            ..Default::default()
        };
        let (orbit, secant, guess, hopf) = match &req.begin {
            Begin::File(path, index) => {
                let (x, _) = state_from_file(&sys, path, *index)?;
                let (period, shift, guess) = match req.period {
                    Some(t) if t > 0.0 && t.is_finite() => (t, 0.0, format!("guess {t:.6}")),
                    Some(t) => {
                        return Err(bad(format!(
                            "--period {}: must be finite and > 0",
                            show(t)
                        )))
                    }
                    None => match orbit_from_run(&sys, path)? {
                        RunOrbit::Swap(t) => (t, 0.0, format!("guess {t:.6}")),
                        // the run's modulation period may be a multiple of the orbit's own,
                        // and the shift is read off the state
                        RunOrbit::Modulated(m, mode) => {
                            let (t, shift, q) =
                                cont::orbit::shortest_period(&sys, &x, m, p0, req.dt, mode)
                                    .map_err(bad)?;
                            let what = format!(
                                "guess {t:.6}, 1/{q} of the run's modulation period {m:.6}"
                            );
                            (t, shift, what)
                        }
                    },
                };
                let orbit =
                    cont::orbit::solve_orbit(&mut sys, &x, period, shift, p0, &os).map_err(bad)?;
                (orbit, None, guess, None)
            }
            Begin::Hopf(mode) => {
                let h = cont::hopf::find(&sys, p0, req.to, mode.filter(|m| *m > 0)).map_err(bad)?;
                let (orbit, secant) =
                    cont::orbit::orbit_from_hopf(&mut sys, &h, s.ds, &os).map_err(bad)?;
                let guess = format!(
                    "guess 2π/ω = {:.6} at the Hopf point",
                    std::f64::consts::TAU / h.omega
                );
                (orbit, Some(secant), guess, Some(h))
            }
            Begin::Steady(_) => {
                return Err(bad(
                    "--steady with --orbit: a stationary bifurcation starts steady patterns, not periodic orbits (drop --orbit)",
                ))
            }
        };
        let branch =
            cont::orbit::orbit_branch(&mut sys, orbit, secant, req.to, s, &os, &mut |i, _| {
                progress(i, most)
            })
            .map_err(bad)?;
        let report = orbit_report(
            &sys,
            &branch,
            &key,
            &guess,
            req.dt,
            started.elapsed().as_secs_f64(),
        );
        let rows = orbit_rows(&sys, &branch);
        return Ok(Outcome {
            sys,
            rows,
            key,
            stop: branch.stop,
            hopf,
            scene_toml: base.toml,
            what: "periodic orbits",
            spectrum: "multiplier",
            report,
        });
    }
    let start = match &req.begin {
        Begin::Hopf(mode) => {
            Start::Hopf(cont::hopf::find(&sys, p0, req.to, mode.filter(|m| *m > 0)).map_err(bad)?)
        }
        Begin::Steady(mode) => Start::Hopf(
            cont::hopf::find_onset(
                &sys,
                p0,
                req.to,
                mode.filter(|m| *m > 0),
                cont::hopf::Onset::Stationary,
            )
            .map_err(bad)?,
        ),
        Begin::File(path, index) => {
            let (x, c) = state_from_file(&sys, path, *index)?;
            Start::State { x, c, p: p0 }
        }
    };
    let branch = cont::continue_branch(&mut sys, start, req.to, s, &mut |i, _| progress(i, most))
        .map_err(bad)?;
    let report = report(&sys, &branch, &key, started.elapsed().as_secs_f64());
    let rows = wave_rows(&sys, &branch);
    Ok(Outcome {
        sys,
        rows,
        key,
        stop: branch.stop,
        hopf: branch.hopf,
        scene_toml: base.toml,
        what: "travelling waves",
        spectrum: "eigenvalue",
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_messages_name_keywords_not_flags() {
        assert_eq!(
            python_names("--ds-max 1e-300: must be finite and > 0 (and --ds <= --ds-max)"),
            "ds_max = 1e-300: must be finite and > 0 (and ds = <= ds_max =)"
        );
        assert_eq!(python_names("--to 5: bad"), "to = 5: bad");
        assert_eq!(
            python_names("computed the most points asked for (3, --max-points)"),
            "computed the most points asked for (3, max_points =)"
        );
        // a flag the table does not know, and a dash that is no flag, stay as they are
        assert_eq!(python_names("--unknown x -- y"), "--unknown x -- y");
        assert_eq!(
            python_names("use --hopf, --steady"),
            "use hopf =, steady = True"
        );
    }

    #[test]
    fn a_dense_branch_costs_eight_jacobians_and_n_cubed() {
        let c = dense_cost(512, 3);
        assert_eq!(c.unknowns, 3 * 511 + 1);
        assert_eq!(c.bytes, 64.0 * 1534.0 * 1534.0);
        assert!((c.seconds - 3.6).abs() < 0.1, "{}", c.seconds);
        assert_eq!(duration(30.0), "30 s");
        assert_eq!(duration(1800.0), "30 min");
        assert_eq!(duration(7200.0), "2.0 h");
    }
}
