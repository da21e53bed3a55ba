//! `stresslet blowup RUN`: re-analysis of a finished run on a line with the blow-up detector's
//! estimator, the self-similar collapse, and its picture.

use crate::RunError;
use std::path::{Path, PathBuf};
use stresslet_blowup::profile::{extreme_peak, extreme_peak_on_nodes, Peak};
use stresslet_blowup::{collapse_on_nodes, estimate, Estimate, Sample};
use stresslet_io::{plot, read_run, write_json_atomic, write_tables, IoError};

/// Options of the re-analysis.
#[derive(Debug, Clone, Default)]
pub struct BlowupOptions {
    /// The field whose peak is analysed (default: the scene's `blowup.field`, else the last).
    pub field: Option<String>,
    /// Fit only samples whose peak height above the mean lies in `[lo, hi]` (default: the last
    /// factor-`window` rise, as the online detector does).
    pub range: Option<(f64, f64)>,
    /// Window factor (default: the scene's `blowup.window`).
    pub window: Option<f64>,
    /// Where to write `blowup.json`, `blowup.h5`, `blowup.png` (default: next to the run).
    pub out_dir: Option<PathBuf>,
}

/// What the re-analysis wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BlowupAnalysis {
    /// the run file
    pub run: String,
    /// the field analysed
    pub field: String,
    /// the estimate
    pub estimate: Estimate,
    /// the fit range of peak values, if one was given
    pub range: Option<(f64, f64)>,
    /// snapshots in the collapse
    pub collapse_snapshots: usize,
    /// files written
    pub files: Vec<String>,
}

fn err(path: &Path, message: impl Into<String>) -> RunError {
    RunError::InputFile(IoError::Format {
        path: path.display().to_string(),
        message: message.into(),
    })
}

/// Re-analyses a run file.
///
/// # Errors
/// [`RunError`] when the file cannot be read, lacks the field, or shows no finite-time
/// divergence.
pub fn analyse_blowup(run: &Path, opts: &BlowupOptions) -> Result<BlowupAnalysis, RunError> {
    let data = read_run(run).map_err(RunError::InputFile)?;
    if !data.y.is_empty() || !data.z.is_empty() {
        // the re-analysis reads profiles along a line; a plane's or a box's peak (x0, y0, z0,
        // principal widths) is fitted by the online detector as the run goes
        return Err(err(
            run,
            format!(
                "the run lies {}: `stresslet blowup` re-analyses runs on a line; the run's own \
                 detector wrote its fit (t0, p, x0, y0{}, principal widths) into summary.json \
                 under \"blowup\"",
                if data.z.is_empty() {
                    "on a plane"
                } else {
                    "in a box"
                },
                if data.z.is_empty() { "" } else { ", z0" }
            ),
        ));
    }
    let scene = stresslet_scene::parse(&data.scene, &run.display().to_string(), "run", &[]).ok();
    let cfg = scene.as_ref().map(|s| s.blowup.clone()).unwrap_or_default();
    let period = scene.as_ref().and_then(|s| s.domain.periods()[0]);
    let field = opts
        .field
        .clone()
        .or(cfg.field.clone())
        .or_else(|| {
            let model = scene.as_ref()?.build_model().ok()?;
            model.field_names().last().map(|s| s.to_string())
        })
        .or_else(|| data.fields.last().map(|f| f.0.clone()))
        .ok_or_else(|| err(run, "the run file has no fields"))?;
    let snaps = data.field(&field).ok_or_else(|| {
        let have: Vec<&str> = data.fields.iter().map(|f| f.0.as_str()).collect();
        err(
            run,
            format!("no field `{field}` (the file has {})", have.join(", ")),
        )
    })?;
    let periodic = period.is_some();
    // each snapshot's points: the grid's, or a moving mesh's nodes of that snapshot
    let x_of = |k: usize| -> &[f64] { data.mesh.get(k).map_or(&data.x, Vec::as_slice) };
    let peak_of = |u: &[f64], k: usize| -> Option<Peak> {
        if data.moving {
            extreme_peak_on_nodes(u, x_of(k), period)
        } else {
            extreme_peak(u, &data.x, periodic)
        }
    };
    // every accepted step from the diagnostics (value, position), widths from the snapshots
    let mut samples: Vec<Sample> = vec![];
    // the side of the extreme (a peak of u, or a downward spike) as the last snapshot shows it
    let downward = snaps
        .last()
        .and_then(|u| peak_of(u, snaps.len() - 1))
        .is_some_and(|p| p.value < p.mean);
    let column = if downward { "min" } else { "max" };
    if let (Some(t), Some(v)) = (
        data.diagnostic("t"),
        data.diagnostic(&format!("{field}_{column}")),
    ) {
        let xs = if downward {
            None
        } else {
            data.diagnostic(&format!("x_{field}_max"))
        };
        let mass = data.diagnostic(&format!("mass_{field}"));
        let l = period.unwrap_or_else(|| data.x.len() as f64 * (data.x[1] - data.x[0]));
        for i in 0..t.len().min(v.len()) {
            samples.push(Sample {
                t: t[i],
                value: v[i],
                base: mass.map_or(0.0, |m| m[i] / l),
                x: xs.map_or(f64::NAN, |xs| xs[i]),
                y: f64::NAN,
                z: f64::NAN,
                width: f64::NAN,
            });
        }
    }
    for (k, &tk) in data.t.iter().enumerate() {
        if let Some(pk) = peak_of(&snaps[k], k) {
            samples.push(Sample {
                t: tk,
                value: pk.value,
                base: pk.mean,
                x: pk.x,
                y: f64::NAN,
                z: f64::NAN,
                width: pk.width,
            });
        }
    }
    samples.sort_by(|a, b| a.t.total_cmp(&b.t));
    // the last sample carries the best position: take it from the last snapshot
    if let Some(last) = samples.iter().rposition(|s| s.width.is_finite()) {
        let keep = samples[last];
        samples.retain(|s| s.t <= keep.t);
    }
    let (fit_samples, factor) = match opts.range {
        Some((lo, hi)) => (
            samples
                .iter()
                .copied()
                .filter(|s| s.height() >= lo && s.height() <= hi)
                .collect::<Vec<_>>(),
            f64::INFINITY,
        ),
        None => (samples.clone(), opts.window.unwrap_or(cfg.window)),
    };
    let fit_samples: Vec<Sample> = fit_samples
        .into_iter()
        .filter(|s| s.x.is_finite() || s.width.is_finite())
        .collect();
    let e = estimate(&fit_samples, factor, 400, period).ok_or_else(|| {
        err(
            run,
            format!("the peak of `{field}` shows no finite-time divergence in the fitted window"),
        )
    })?;
    let dir = opts.out_dir.clone().unwrap_or_else(|| {
        run.parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    });
    // a directory that cannot be made is a bad output path (the user's: exit 2); a write
    // that fails in it (a full disk) is a failure (exit 1)
    std::fs::create_dir_all(&dir).map_err(|e| RunError::output(&dir, e))?;
    // the collapse uses the snapshots inside the fitted window
    let in_fit: Vec<usize> = (0..data.t.len())
        .filter(|&k| data.t[k] <= e.t_last * (1.0 + 1e-12))
        .collect();
    let c = collapse_on_nodes(
        &e,
        &in_fit.iter().map(|&k| data.t[k]).collect::<Vec<_>>(),
        &in_fit.iter().map(|&k| x_of(k)).collect::<Vec<_>>(),
        &in_fit.iter().map(|&k| snaps[k].clone()).collect::<Vec<_>>(),
        e.t_first,
        period,
        data.moving,
    );
    let tau: Vec<f64> = samples.iter().map(|s| e.t0 - s.t).collect();
    let vals: Vec<f64> = samples.iter().map(Sample::height).collect();
    let ts: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let fitted: Vec<f64> = samples
        .iter()
        .map(|s| {
            if s.t < e.t0 {
                e.a * (e.t0 - s.t).powf(-e.p)
            } else {
                f64::NAN
            }
        })
        .collect();
    let h5 = dir.join("blowup.h5");
    write_tables(
        &h5,
        &[
            ("t0", e.t0),
            ("t0_err", e.t0_err),
            ("x0", e.x0),
            ("x0_err", e.x0_err),
            ("p", e.p),
            ("p_err", e.p_err),
            ("r", e.r),
            ("r_err", e.r_err),
            ("A", e.a),
            ("t_first", e.t_first),
            ("t_last", e.t_last),
        ],
        &[("field", &field), ("run", &run.display().to_string())],
        &[
            ("fit/t", &ts),
            ("fit/value", &vals),
            ("fit/model", &fitted),
            ("collapse/t", &c.t),
        ],
        &[("collapse/xi", &c.xi), ("collapse/scaled", &c.scaled)],
    )?;
    // the collapse is drawn over a few widths of the last profile
    let w_last = samples
        .iter()
        .rev()
        .find(|s| s.width.is_finite())
        .map_or(1.0, |s| s.width);
    let tau_last = (e.t0 - e.t_last).max(f64::MIN_POSITIVE);
    let r = if e.r.is_finite() { e.r } else { 0.0 };
    let xi_max = 4.0 * w_last / tau_last.powf(r);
    let pick: Vec<usize> = {
        let n = c.t.len();
        let m = 12.min(n);
        (0..m)
            .map(|i| if m > 1 { i * (n - 1) / (m - 1) } else { 0 })
            .collect()
    };
    let curves: Vec<plot::Curve> = pick
        .iter()
        .map(|&k| plot::Curve {
            x: &c.xi[k],
            y: &c.scaled[k],
            t: c.t[k],
        })
        .collect();
    let png = dir.join("blowup.png");
    let symbol = plot::axis_label(&field);
    let in_window: Vec<usize> = (0..samples.len())
        .filter(|&i| samples[i].t >= e.t_first)
        .collect();
    plot::blowup(
        &png,
        &curves,
        xi_max,
        &in_window.iter().map(|&i| tau[i]).collect::<Vec<_>>(),
        &in_window.iter().map(|&i| vals[i]).collect::<Vec<_>>(),
        (e.a, e.p, e.t0 - e.t_last, e.t0 - e.t_first),
        (
            &format!("ξ = (x − x0)/(t0 − t)^{r:.3}"),
            &format!("({symbol} − mean) · (t0 − t)^{:.3}", e.p),
            &format!("peak of {symbol} − mean"),
        ),
        &format!(
            "{symbol}: t0 = {:.4} ± {:.1e}, x0 = {:.3}, p = {:.3} ± {:.3}, r = {:.3} ± {:.3}",
            e.t0, e.t0_err, e.x0, e.p, e.p_err, e.r, e.r_err
        ),
    )?;
    let json = dir.join("blowup.json");
    let out = BlowupAnalysis {
        run: run.display().to_string(),
        field,
        estimate: e,
        range: opts.range,
        collapse_snapshots: c.t.len(),
        files: vec![
            json.display().to_string(),
            h5.display().to_string(),
            png.display().to_string(),
        ],
    };
    write_json_atomic(&json, &out)?;
    Ok(out)
}
