//! `stresslet convergence`: the measured speed/accuracy trade of a scene. Runs a refinement
//! ladder for each method (resolution × tolerance for the spectral stepper, resolution for the
//! finite-volume one), measures each run's error against a converged spectral reference whose
//! own error is checked by a second reference (Richardson check), and writes the table and a
//! picture of error against wall time.

use crate::{build_stepper, RunError};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;
use stresslet_io::{plot, IoError};
use stresslet_model::Stepper;
use stresslet_scene::{FvLimiter, Initial, MeshKnobs, Method, Scene};
use stresslet_spectral::{Scheme, SpectralConfig, SpectralStepper};

/// One run of the ladder.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LadderRun {
    /// `spectral` or `fv`
    pub method: String,
    /// grid points / cells
    pub n: usize,
    /// `ark4 tol=…`, `sbdf2 dt=…`
    pub time: String,
    /// accepted steps
    pub steps: usize,
    /// wall-clock seconds of the time loop
    pub wall_seconds: f64,
    /// relative L2 error (worst field, against the reference at t_end); NaN if the run failed
    pub error: f64,
    /// `ok` or why the run failed
    pub status: String,
}

/// The ladder, its reference and the recommendations.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Convergence {
    /// scene name
    pub scene: String,
    /// comparison time
    pub t_end: f64,
    /// reference resolution
    pub n_ref: usize,
    /// difference between the reference and the check reference (N/2, 10× looser tolerance):
    /// errors below this are not resolved by the table
    pub reference_uncertainty: f64,
    /// the runs
    pub runs: Vec<LadderRun>,
    /// cheapest run with error below 1e-2, 1e-4 and 1e-7 (index into `runs`)
    pub recommended: Vec<(String, f64, Option<usize>)>,
}

fn io_err(path: &Path, e: std::io::Error) -> RunError {
    RunError::Io(IoError::Os {
        path: path.display().to_string(),
        source: e,
    })
}

fn reference(scene: &Scene, n: usize, tol: f64, t_end: f64) -> Result<SpectralStepper, RunError> {
    let mut sc = scene.clone();
    sc.domain = sc.domain.with_counts(&[n]);
    let model = sc.build_model()?;
    let ic = initial(&sc, &*model)?;
    let mut cfg = SpectralConfig::new(n, sc.domain.x_length(), Scheme::Ark4, 1e-4, Some(tol));
    cfg.walls = sc.domain.walls();
    cfg.dealias = 2.0;
    cfg.time.dt_max = 1.0;
    let mut st = SpectralStepper::new(model, cfg, &ic).map_err(|e| RunError::Initial {
        key: "initial".into(),
        message: e.to_string(),
    })?;
    while st.t() < t_end {
        st.step(t_end).map_err(|e| RunError::Initial {
            key: "time.t_end".into(),
            message: format!("the reference run (n = {n}, tol = {tol:e}) failed: {e}"),
        })?;
    }
    Ok(st)
}

fn initial(sc: &Scene, model: &dyn stresslet_model::Model) -> Result<Vec<Vec<f64>>, RunError> {
    stresslet_scene::initial_fields(
        &sc.initial,
        model.field_names(),
        &model.steady_state(),
        &sc.grid(),
    )
    .ok_or_else(|| RunError::Initial {
        key: "initial.kind".into(),
        message:
            "a convergence study needs an initial condition defined on every grid (steady, noise, modes, tanh_domain)"
                .into(),
    })
}

/// Each point's share of a line of length `l` through the points `x` (increasing): half the
/// spacings on either side, the ends joined around the period (a uniform grid: 1/n each).
fn spacing_weights(x: &[f64], l: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![1.0; n];
    }
    let gap = |j: usize| {
        if j + 1 < n {
            x[j + 1] - x[j]
        } else {
            x[0] + l - x[n - 1]
        }
    };
    let total: f64 = (0..n).map(gap).sum();
    (0..n)
        .map(|j| 0.5 * (gap(j) + gap((j + n - 1) % n)) / total)
        .collect()
}

/// Worst-field relative RMS difference (relative to each field's variation about its mean,
/// or its mean when it does not vary).
///
/// The sums weigh each point by its share of the line (half its two neighbouring spacings), so
/// the nodes a moving mesh gathers into a collapse count for the length they cover; on a
/// uniform grid every weight is the same and the measure is the plain RMS.
fn rel_error(got: &[Vec<f64>], reference: &SpectralStepper, x: &[f64], l: f64) -> f64 {
    let w = spacing_weights(x, l);
    (0..got.len())
        .map(|f| {
            let want = reference.values_at(f, x);
            let n = want.len() as f64;
            let mean = want.iter().zip(&w).map(|(b, w)| b * w).sum::<f64>();
            let num: f64 = got[f]
                .iter()
                .zip(&want)
                .zip(&w)
                .map(|((a, b), w)| (a - b).powi(2) * w)
                .sum::<f64>()
                * n;
            let var: f64 = want
                .iter()
                .zip(&w)
                .map(|(b, w)| (b - mean).powi(2) * w)
                .sum::<f64>()
                * n;
            let scale = if var > 1e-20 * n {
                var
            } else {
                n * mean * mean
            };
            (num / scale.max(f64::MIN_POSITIVE)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// Runs the ladder for `scene` to `t_end` (`methods`: "spectral", "fv", "moving").
///
/// # Errors
/// [`RunError`] if the scene's initial condition is grid-dependent (noise, file) or the
/// reference fails.
pub fn convergence(
    scene: &Scene,
    t_end: f64,
    methods: &[&str],
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Convergence, RunError> {
    if scene.domain.dim() != 1 {
        return Err(RunError::Initial {
            key: "dim".into(),
            message: format!(
                "a convergence study refines a line; this scene's domain is a {}",
                scene.domain.describe()
            ),
        });
    }
    if matches!(
        scene.initial,
        Initial::GridNoise { .. } | Initial::File { .. }
    ) {
        return Err(RunError::Initial {
            key: "initial.kind".into(),
            message: "grid_noise (and a file) is drawn per grid point, so runs at different n start from different states: use the band-limited --set initial.kind=\"noise\" or an analytic initial condition".into(),
        });
    }
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(RunError::Initial {
            key: "--t-end".into(),
            message: format!("{t_end}: must be > 0"),
        });
    }
    let n0 = scene.domain.nx();
    let n_ref = 2 * n0;
    let mut reference_run = reference(scene, n_ref, 1e-11, t_end)?;
    let check = reference(scene, n0, 1e-10, t_end)?;
    let mut ref_fields = vec![];
    reference_run.fields_into(&mut ref_fields);
    let uncertainty = rel_error(
        &ref_fields,
        &check,
        reference_run.x(),
        scene.domain.x_length(),
    );
    let mut ladder: Vec<(String, usize, Scheme, Option<f64>, f64)> = vec![];
    if methods.contains(&"spectral") {
        for n in [n0 / 16, n0 / 8, n0 / 4, n0 / 2, n0] {
            for tol in [1e-3, 1e-5, 1e-7, 1e-9] {
                ladder.push(("spectral".into(), n, Scheme::Ark4, Some(tol), 1e-3));
            }
        }
        for dt in [1e-2, 1e-3] {
            ladder.push(("spectral".into(), n0, Scheme::Sbdf2, None, dt));
        }
    }
    if methods.contains(&"fv") {
        for n in [n0 / 4, n0 / 2, n0, 2 * n0, 4 * n0] {
            ladder.push(("fv".into(), n, Scheme::Ark4, Some(1e-6), 1e-3));
        }
    }
    // the moving mesh solves a periodic line
    if methods.contains(&"moving") && !scene.domain.walls() {
        for n in [n0 / 4, n0 / 2, n0] {
            for tol in [1e-6, 1e-8] {
                ladder.push(("moving".into(), n, Scheme::Ark4, Some(tol), 1e-3));
            }
        }
    }
    let total = ladder.len();
    let mut runs = vec![];
    for (i, (method, n, scheme, tol, dt)) in ladder.into_iter().enumerate() {
        progress(i, total);
        let mut sc = scene.clone();
        sc.domain = sc.domain.with_counts(&[n.max(8)]);
        sc.time.scheme = scheme;
        sc.time.tol = tol;
        sc.time.dt = dt;
        sc.t_end = t_end;
        // no output cadence here: let the tolerance (or the CFL bound) choose the step
        sc.time.dt_max = 1.0;
        sc.method = match (method.as_str(), scene.method) {
            ("fv", Method::Fv { .. }) | ("moving", Method::Moving(_)) => scene.method,
            ("fv", _) => Method::Fv {
                limiter: FvLimiter::VanLeer,
                cfl: 0.5,
            },
            ("moving", _) => Method::Moving(MeshKnobs::default()),
            _ => Method::Spectral,
        };
        let time = match (scheme, tol) {
            (Scheme::Ark4, Some(t)) => format!("ark4 tol={t:e}"),
            (Scheme::Ark4, None) => format!("ark4 dt={dt:e}"),
            (Scheme::Sbdf2, _) => format!("sbdf2 dt={dt:e}"),
        };
        let model = sc.build_model()?;
        let ic = initial(&sc, &*model)?;
        let mut st = build_stepper(&sc, Arc::clone(&model), &ic)?;
        let start = Instant::now();
        let mut status = "ok".to_string();
        while st.t() < t_end {
            if let Err(e) = st.step(t_end) {
                status = e.to_string();
                break;
            }
        }
        let wall = start.elapsed().as_secs_f64();
        let mut f = vec![];
        st.fields_into(&mut f);
        let error = if status == "ok" {
            rel_error(&f, &reference_run, st.x(), sc.domain.x_length())
        } else {
            f64::NAN
        };
        runs.push(LadderRun {
            method,
            n: sc.domain.nx(),
            time,
            steps: st.stats().accepted,
            wall_seconds: wall,
            error,
            status,
        });
    }
    progress(total, total);
    let recommended = [("fast", 1e-2), ("default", 1e-4), ("reference", 1e-7)]
        .iter()
        .map(|&(name, target)| {
            let best = runs
                .iter()
                .enumerate()
                .filter(|(_, r)| r.error.is_finite() && r.error <= target)
                .min_by(|a, b| a.1.wall_seconds.total_cmp(&b.1.wall_seconds))
                .map(|(i, _)| i);
            (name.to_string(), target, best)
        })
        .collect();
    Ok(Convergence {
        scene: scene.name.clone(),
        t_end,
        n_ref,
        reference_uncertainty: uncertainty,
        runs,
        recommended,
    })
}

impl Convergence {
    /// The table as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "Scene `{}` to t = {}; reference: spectral n = {}, ARK4 tol 1e-11 (its difference from n = {}, tol 1e-10 is {:.1e}: smaller errors are not resolved).\n\n| method | n | time scheme | steps | wall time (s) | relative L2 error |\n|---|---|---|---|---|---|\n",
            self.scene,
            self.t_end,
            self.n_ref,
            self.n_ref / 2,
            self.reference_uncertainty
        );
        for r in &self.runs {
            let err = if r.error.is_finite() {
                format!("{:.2e}", r.error)
            } else {
                format!("failed: {}", r.status)
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.4} | {} |\n",
                r.method, r.n, r.time, r.steps, r.wall_seconds, err
            ));
        }
        s.push_str("\n| accuracy | target | cheapest setting | wall time (s) | error |\n|---|---|---|---|---|\n");
        for (name, target, best) in &self.recommended {
            match best {
                Some(i) => {
                    let r = &self.runs[*i];
                    s.push_str(&format!(
                        "| {name} | {target:.0e} | {} n = {}, {} | {:.4} | {:.2e} |\n",
                        r.method, r.n, r.time, r.wall_seconds, r.error
                    ));
                }
                None => s.push_str(&format!(
                    "| {name} | {target:.0e} | none in the ladder | | |\n"
                )),
            }
        }
        s
    }

    /// The table as CSV.
    pub fn csv(&self) -> String {
        let mut s = String::from("method,n,time,steps,wall_seconds,error,status\n");
        for r in &self.runs {
            s.push_str(&format!(
                "{},{},{},{},{},{},\"{}\"\n",
                r.method,
                r.n,
                r.time,
                r.steps,
                r.wall_seconds,
                r.error,
                r.status.replace('"', "'")
            ));
        }
        s
    }

    /// Writes `convergence.csv`, `convergence.md`, `convergence.json` and `convergence.png`.
    ///
    /// # Errors
    /// [`RunError::Io`] on file-system or plotting failures.
    pub fn write(&self, dir: &Path) -> Result<(), RunError> {
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        let w = |name: &str, text: &str| -> Result<(), RunError> {
            let p = dir.join(name);
            Ok(stresslet_io::write_atomic(&p, text.as_bytes())?)
        };
        w("convergence.csv", &self.csv())?;
        w("convergence.md", &self.markdown())?;
        stresslet_io::write_json_atomic(&dir.join("convergence.json"), self)?;
        let mut series: Vec<(String, Vec<(f64, f64)>)> = vec![];
        for r in self
            .runs
            .iter()
            .filter(|r| r.error.is_finite() && r.error > 0.0)
        {
            let label = format!("{} {}", r.method, r.time.split(' ').next().unwrap_or(""));
            let point = (r.wall_seconds.max(1e-6), r.error);
            match series.iter_mut().find(|s| s.0 == label) {
                Some(s) => s.1.push(point),
                None => series.push((label, vec![point])),
            }
        }
        plot::scatter_loglog(
            &dir.join("convergence.png"),
            &series,
            ("wall time (s)", "relative L2 error"),
            &format!("{}: error against cost at t = {}", self.scene, self.t_end),
        )?;
        Ok(())
    }
}
