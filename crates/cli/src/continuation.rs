//! `stresslet continue`: a branch of travelling (or steady) waves in one scene parameter,
//! written as branch.csv, branch.h5, branch.json and branch.png.

use crate::{input, utf8_path, Progress};
use anyhow::Context;
use num_complex::Complex64 as C;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use stresslet_continuation::{self as cont, Branch, Settings, Start, System};

/// What `stresslet continue` was asked.
pub struct Args {
    pub scene: String,
    pub set: Vec<String>,
    pub param: String,
    pub to: f64,
    pub hopf: Option<usize>,
    pub from: Option<PathBuf>,
    pub file: Option<PathBuf>,
    pub point: i64,
    pub out: Option<PathBuf>,
    pub settings: Settings,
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
fn state_from_file(sys: &System, path: &Path, index: i64) -> anyhow::Result<(Vec<f64>, f64)> {
    let names = sys.names.clone();
    let snap = stresslet_io::read_snapshot(path, index, &names).map_err(input)?;
    let on_grid = |s: &stresslet_io::Snapshot| -> Vec<Vec<f64>> {
        s.fields
            .iter()
            .map(|(_, u)| resample(&s.x, u, sys.l, sys.n))
            .collect()
    };
    let x = sys.from_grid(&on_grid(&snap));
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

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let base = stresslet_scene::load(&a.scene, &a.set).map_err(input)?;
    let Some((l, n, walls)) = base.domain.as_line() else {
        return Err(input(format!(
            "{}: continuation solves 1D periodic scenes; this scene is on a plane (dim = 2)",
            a.scene
        )));
    };
    if walls {
        return Err(input(format!(
            "{}: domain.boundary = \"walls\": continuation solves periodic lines (travelling waves need a periodic box)",
            a.scene
        )));
    }
    if !a.param.starts_with("params.") {
        return Err(input(format!(
            "--param {}: continuation moves a model parameter (a key under params., e.g. params.zeta_avg)",
            a.param
        )));
    }
    let Some(p0) = scene_value(&base.toml, &a.param) else {
        return Err(input(format!(
            "--param {}: the scene does not set it; give its starting value with --set {}=VALUE",
            a.param, a.param
        )));
    };
    if !a.to.is_finite() || a.to == p0 {
        return Err(input(format!(
            "--to {}: must be finite and differ from the starting {} = {p0}",
            a.to, a.param
        )));
    }
    let s = &a.settings;
    for (key, v, ok) in [
        ("--ds", s.ds, s.ds > 0.0 && s.ds.is_finite()),
        (
            "--ds-max",
            s.ds_max,
            s.ds_max >= s.ds && s.ds_max.is_finite(),
        ),
    ] {
        if !ok {
            return Err(input(format!(
                "{key} {v}: must be finite, > 0 and --ds <= --ds-max"
            )));
        }
    }
    if s.max_points < 2 {
        return Err(input(format!(
            "--max-points {}: must be at least 2",
            s.max_points
        )));
    }
    // the model at p: the scene with the parameter set (its validation applies at every p)
    let (scene, set, key) = (a.scene.clone(), a.set.clone(), a.param.clone());
    let model_at = Box::new(move |p: f64| {
        let mut over = set.clone();
        over.push(format!("{key}={p:?}"));
        stresslet_scene::load(&scene, &over)
            .and_then(|s| s.build_model())
            .map_err(|e| e.to_string())
    });
    // check that the parameter moves the model at both ends before starting
    model_at(a.to).map_err(|e| input(format!("--to {}: {e}", a.to)))?;
    let mut sys = System::new(n, l, base.dealias, p0, model_at).map_err(input)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-continue", base.name)));
    utf8_path(&out, "--out")?;
    if out.exists() && !out.is_dir() {
        return Err(input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    let start = match (&a.hopf, &a.from, &a.file) {
        (Some(m), None, None) => {
            let mode = (*m > 0).then_some(*m);
            Start::Hopf(cont::hopf::find(&sys, p0, a.to, mode).map_err(input)?)
        }
        (None, Some(dir), None) => {
            let path = if dir.is_dir() {
                dir.join("run.h5")
            } else {
                dir.clone()
            };
            let (x, c) = state_from_file(&sys, &path, -1)?;
            Start::State { x, c, p: p0 }
        }
        (None, None, Some(f)) => {
            let (x, c) = state_from_file(&sys, f, a.point)?;
            Start::State { x, c, p: p0 }
        }
        _ => {
            return Err(input(
                "give exactly one start: --hopf [N], --from DIR or --file F",
            ))
        }
    };
    std::fs::create_dir_all(&out).map_err(|e| input(format!("--out {}: {e}", out.display())))?;
    let _lock = stresslet_io::DirLock::acquire(&out)
        .map_err(|e| input(format!("--out {}: {e}", out.display())))?;
    let mut bar = Progress::new(s.max_points as u64, "{pos}/{len}", "points");
    let started = std::time::Instant::now();
    let branch = cont::continue_branch(&mut sys, start, a.to, s, &mut |i, _| {
        bar.count(i, s.max_points, None)
    })
    .map_err(input)?;
    bar.finish();
    write(&out, &sys, &branch, &a.param, &base.toml).context("writing the branch")?;
    print!(
        "{}",
        report(&sys, &branch, &a.param, started.elapsed().as_secs_f64())
    );
    println!("wrote {}/branch.{{csv,h5,json,png}}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// The printed summary: the start, the bifurcations, the end.
fn report(sys: &System, b: &Branch, key: &str, secs: f64) -> String {
    let mut s = String::new();
    if let Some(h) = &b.hopf {
        s.push_str(&format!(
            "Hopf point of box mode {} at {key} = {:.10}: omega = {:.10}, c = {:+.10}\n",
            h.mode, h.p, h.omega, h.c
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

fn write(out: &Path, sys: &System, b: &Branch, key: &str, scene_toml: &str) -> anyhow::Result<()> {
    // branch.csv
    let mut csv = format!(
        "{key},c,period,amplitude,stable,bifurcation,mode,unstable,lambda_re,lambda_im,critical_mode,bifurcation_at,residual,tail\n"
    );
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.12e}"));
    for pt in &b.points {
        let lead = pt.stability.leading_eigenvalue();
        let bif = pt.bifurcation.as_ref();
        csv.push_str(&format!(
            "{:.12e},{:.12e},{},{:.12e},{},{},{},{},{},{},{},{},{:.3e},{:.3e}\n",
            pt.p,
            pt.c,
            opt(pt.period(sys.l)),
            pt.amplitude,
            pt.stability.stable(),
            bif.map_or("", |b| b.kind.as_str()),
            pt.mode,
            pt.stability.unstable,
            opt(lead.map(|l| l.re)),
            opt(lead.map(|l| l.im)),
            bif.map_or(String::new(), |b| b.mode.to_string()),
            opt(bif.map(|b| b.at)),
            pt.residual,
            pt.tail
        ));
    }
    atomic_write(&out.join("branch.csv"), csv.as_bytes())?;
    // branch.h5: a run-file layout (x, t, fields/<name>) so that `initial.kind = "file"` starts
    // a run from any point (index = the point), plus the branch's columns and spectra
    let xg: Vec<f64> = (0..sys.n)
        .map(|j| j as f64 * sys.l / sys.n as f64)
        .collect();
    let grids: Vec<Vec<Vec<f64>>> = b.points.iter().map(|pt| sys.to_grid(&pt.x)).collect();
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
    let col = |f: &dyn Fn(&cont::Point) -> f64| -> Vec<f64> { b.points.iter().map(f).collect() };
    let index = col(&|_| 0.0)
        .iter()
        .enumerate()
        .map(|(i, _)| i as f64)
        .collect::<Vec<_>>();
    let param = col(&|p| p.p);
    let c = col(&|p| p.c);
    let period = col(&|p| p.period(sys.l).unwrap_or(f64::NAN));
    let amp = col(&|p| p.amplitude);
    let stable = col(&|p| f64::from(u8::from(p.stability.stable())));
    let keep = b
        .points
        .iter()
        .map(|p| p.stability.eigenvalues.len())
        .max()
        .unwrap_or(0);
    let eig = |f: &dyn Fn(&C) -> f64| -> Vec<Vec<f64>> {
        b.points
            .iter()
            .map(|p| {
                (0..keep)
                    .map(|i| p.stability.eigenvalues.get(i).map_or(f64::NAN, f))
                    .collect()
            })
            .collect()
    };
    let (ere, eim) = (eig(&|z| z.re), eig(&|z| z.im));
    let mut matrices: Vec<(&str, &[Vec<f64>])> = fields
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    matrices.push(("eigenvalues_re", &ere));
    matrices.push(("eigenvalues_im", &eim));
    let hopf = b.hopf.as_ref();
    stresslet_io::write_tables(
        &out.join("branch.h5"),
        &[
            ("L", sys.l),
            ("hopf_p", hopf.map_or(f64::NAN, |h| h.p)),
            ("hopf_omega", hopf.map_or(f64::NAN, |h| h.omega)),
            ("hopf_mode", hopf.map_or(f64::NAN, |h| h.mode as f64)),
        ],
        &[
            ("param", key),
            ("stop", &b.stop.to_string()),
            ("scene", scene_toml),
        ],
        &[
            ("x", &xg),
            ("t", &index),
            ("param", &param),
            ("c", &c),
            ("period", &period),
            ("amplitude", &amp),
            ("stable", &stable),
        ],
        &matrices,
    )?;
    // branch.json: the stop, the Hopf point, the bifurcations
    let bifs: Vec<serde_json::Value> = b
        .points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            p.bifurcation.as_ref().map(|bf| {
                serde_json::json!({"point": i, "kind": bf.kind, "at": bf.at, "mode": bf.mode,
                    "eigenvalue": [bf.eigenvalue.re, bf.eigenvalue.im]})
            })
        })
        .collect();
    let json = serde_json::json!({
        "param": key,
        "points": b.points.len(),
        "stop": b.stop.code(),
        "stop_reason": b.stop.to_string(),
        "hopf": hopf.map(|h| serde_json::json!({"p": h.p, "mode": h.mode, "omega": h.omega, "c": h.c})),
        "bifurcations": bifs,
        "n": sys.n,
    });
    stresslet_io::write_json_atomic(&out.join("branch.json"), &json)?;
    // branch.png
    let curve = stresslet_io::plot::BranchCurve {
        name: "travelling waves".into(),
        points: b
            .points
            .iter()
            .map(|p| (p.p, p.amplitude, p.stability.stable()))
            .collect(),
        marks: b
            .points
            .iter()
            .filter_map(|p| {
                p.bifurcation
                    .as_ref()
                    .map(|bf| (bf.at, p.amplitude, bf.kind.replace('_', " ")))
            })
            .collect(),
    };
    stresslet_io::plot::bifurcation(
        &out.join("branch.png"),
        &[curve],
        (key, "amplitude (max − min of the last density)"),
        "branch (solid: stable, dashed: unstable)",
    )?;
    Ok(())
}

fn atomic_write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {}", tmp.display()))?;
    Ok(())
}
