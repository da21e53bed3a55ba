//! The online detector: an [`Observer`] that tracks the peak after every accepted step.

use crate::estimate::{estimate_box, Estimate, Sample};
use crate::profile::{extreme_peak, extreme_peak_on_nodes, plane_peak, spacing_at};
use crate::BlowupConfig;
use stresslet_model::{Control, Observer, Status, StepError, StepView};

/// Points used by each online fit (the window is thinned to this many).
const FIT_POINTS: usize = 200;
/// History kept for the fits (older samples are dropped in halves).
const MAX_SAMPLES: usize = 20_000;
/// Values beyond this (relative to the field's scale) end any run as diverged.
const SANITY: f64 = 1e12;
/// A suspected divergence must exceed the largest earlier peak height by this factor.
const ALL_TIME_FACTOR: f64 = 1.5;
/// Refit after the peak has grown by this factor since the last fit.
const REFIT_GROWTH: f64 = 1.03;

/// What the detector saw at the step where it stopped the run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
struct AtStop {
    t: f64,
    value: f64,
    width_cells: f64,
    tail: Option<f64>,
    eps_min: Option<f64>,
}

/// A fit of the approach, kept as evidence for the verdict.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fit {
    /// working grid points along x when it was made
    pub n: usize,
    /// time of the fit
    pub t: f64,
    /// peak height above the background then
    pub height: f64,
    /// fitted blow-up time
    pub t0: f64,
    /// its error
    pub t0_err: f64,
    /// fitted exponent
    pub p: f64,
    /// its error
    pub p_err: f64,
}

impl Fit {
    fn of(e: &Estimate, n: usize, t: f64, height: f64) -> Fit {
        Fit {
            n,
            t,
            height,
            t0: e.t0,
            t0_err: e.t0_err,
            p: e.p,
            p_err: e.p_err,
        }
    }

    /// Whether a later fit `b` confirms this one: t0 within three combined standard errors
    /// plus a tenth of the time that was left (t0 − t) at this fit, and p within three
    /// combined standard errors.
    pub fn confirmed_by(&self, b: &Fit) -> bool {
        let tol_t0 = 3.0 * self.t0_err.hypot(b.t0_err) + 0.1 * (self.t0 - self.t).max(0.0);
        let tol_p = 3.0 * self.p_err.hypot(b.p_err);
        (self.t0 - b.t0).abs() <= tol_t0 && (self.p - b.p).abs() <= tol_p
    }
}

/// The evidence a blow-up verdict rests on (checkpointed after the detector's own state).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Evidence {
    /// working grid points along x at the last step
    n: usize,
    /// fits at coarser grids, taken at each refinement while a blow-up was suspected
    refined: Vec<Fit>,
    /// fits of the current approach at each doubling of the peak's height
    history: Vec<Fit>,
    /// the verdict at the stop: confirmed, and what it was checked against
    verdict: Option<(bool, String)>,
}

/// Tracks the peak of one density field, estimates the singularity online, asks for a denser
/// output cadence while it approaches, and stops the run by the configured policies.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Detector {
    cfg: BlowupConfig,
    period: Option<f64>,
    /// on a plane: the box's height (learnt from the stepper's grid at the first step)
    period_y: Option<f64>,
    /// on a plane: the principal widths (narrower first) and the narrow axis's angle
    plane: Option<([f64; 2], f64)>,
    /// in a box: its depth (learnt from the stepper's grid at the first step)
    #[serde(default)]
    period_z: Option<f64>,
    /// in a box: the principal widths (narrowest first) and the narrow axis
    #[serde(default)]
    solid: Option<([f64; 3], [f64; 3])>,
    field: Option<usize>,
    eps: Option<usize>,
    samples: Vec<Sample>,
    fitted_at: f64,
    est: Option<Estimate>,
    detected_at: Option<f64>,
    suspected: bool,
    suspected_value: f64,
    resolved_once: bool,
    resolved_steps: usize,
    /// largest height among samples dropped from the history (long runs keep a bounded one)
    dropped_max: f64,
    /// steps since the last fit: no longer read (fits follow growth, not a step count), kept
    /// so that checkpoints keep their layout
    steps_since_fit: usize,
    stop: Option<(String, AtStop)>,
    last: Option<AtStop>,
    /// the most points the working grid may reach (`None`: it is fixed)
    #[serde(skip)]
    n_max: Option<usize>,
    #[serde(skip)]
    evidence: Evidence,
    /// fits made so far (what the detector costs; not checkpointed)
    #[serde(skip)]
    refits: usize,
    /// densified output: the time left to t0 (t0 − t) at the last densified snapshot, which
    /// the next one must fall below by the cadence (checkpointed after the evidence)
    #[serde(skip)]
    dense_gap: Option<f64>,
    /// whether the stop asked for at the last step was for lost resolution (a run that hands
    /// over to a moving mesh then goes on: see [`Observer::outgrown`])
    #[serde(skip)]
    lost_resolution: bool,
    /// the densified output time asked for last (checkpointed with `dense_gap`)
    #[serde(skip)]
    asked: std::cell::Cell<Option<f64>>,
}

impl Detector {
    /// A detector for a domain that is periodic with length `period` (or bounded: `None`).
    pub fn new(cfg: BlowupConfig, period: Option<f64>) -> Self {
        Detector {
            cfg,
            period,
            period_y: None,
            plane: None,
            period_z: None,
            solid: None,
            field: None,
            eps: None,
            samples: vec![],
            fitted_at: f64::NAN,
            est: None,
            detected_at: None,
            suspected: false,
            suspected_value: 0.0,
            resolved_once: false,
            resolved_steps: 0,
            dropped_max: 0.0,
            steps_since_fit: 0,
            stop: None,
            last: None,
            n_max: None,
            evidence: Evidence::default(),
            refits: 0,
            dense_gap: None,
            lost_resolution: false,
            asked: std::cell::Cell::new(None),
        }
    }

    /// For a run that refines its grid up to `n_max` points: a blow-up is claimed only when
    /// the fit survives a refinement, or at `n_max` with a fit that held while the peak doubled.
    pub fn with_n_max(mut self, n_max: Option<usize>) -> Self {
        self.n_max = n_max;
        self
    }

    /// The verdict on a blow-up stop: confirmed (across a refinement, or by a fit that held
    /// while the peak doubled), with what it was checked against.
    fn verdict(&self, now: &Fit) -> (bool, String) {
        if let Some(f) = self.evidence.refined.last() {
            let ok = f.confirmed_by(now);
            return (
                ok,
                format!(
                    "the fit at n = {} (t0 = {:.5} ± {:.1e}, p = {:.3} ± {:.3}) {} the fit at n = {} after refinement",
                    f.n,
                    f.t0,
                    f.t0_err,
                    f.p,
                    f.p_err,
                    if ok { "agrees with" } else { "disagrees with" },
                    now.n
                ),
            );
        }
        let at_max = self.n_max.is_none_or(|m| now.n >= m);
        let half = self
            .evidence
            .history
            .iter()
            .rev()
            .find(|f| f.height <= 0.5 * now.height);
        match half {
            Some(f) => {
                let ok = f.confirmed_by(now);
                let grid = if at_max {
                    format!("at the finest grid n = {}", now.n)
                } else {
                    format!(
                        "at n = {} without a refinement to check against (domain.n_max = {})",
                        now.n,
                        self.n_max.unwrap_or(now.n)
                    )
                };
                (
                    ok,
                    format!(
                        "{grid}, the fit when the peak was half as high (t = {:.5}: t0 = {:.5} ± {:.1e}, p = {:.3} ± {:.3}) {}",
                        f.t,
                        f.t0,
                        f.t0_err,
                        f.p,
                        f.p_err,
                        if ok { "agrees with the last" } else { "disagrees with the last: the approach is not stable" }
                    ),
                )
            }
            None => (
                false,
                format!(
                    "the peak has not doubled since the blow-up was first suspected, so no fit can confirm it (n = {})",
                    now.n
                ),
            ),
        }
    }

    /// The tracked samples so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The latest estimate that looked like a finite-time divergence, while one is suspected.
    /// (Once suspected, a blow-up stays suspected until the peak falls to half its value at
    /// detection: a single fit that fails near the end does not switch the stop policies off.)
    pub fn estimate(&self) -> Option<&Estimate> {
        self.est.as_ref().filter(|_| self.suspected)
    }

    /// Time at which a blow-up was first suspected.
    pub fn detected_at(&self) -> Option<f64> {
        self.detected_at
    }

    /// Fits of the approach made so far by this detector (since it was built or restored).
    pub fn refits(&self) -> usize {
        self.refits
    }

    /// Whether a fit could call the samples diverging, from what needs no fit: a divergence
    /// needs the peak to have risen without falling back by more than 10 % since the start of
    /// the last factor-`window` rise, and every window a fit may take starts there or earlier
    /// (a superset, on which the rise is harder to keep). `false` is certain; `true` asks for
    /// the fit.
    fn could_diverge(&self) -> bool {
        let v: Vec<f64> = self.samples.iter().map(Sample::height).collect();
        let lo = crate::estimate::window_start(&v, self.cfg.window);
        let Some(t_lo) = self.samples.get(lo).map(|s| s.t) else {
            return false;
        };
        let mut run_max = 0.0f64;
        self.samples.iter().filter(|s| s.t >= t_lo).all(|s| {
            run_max = run_max.max(s.height());
            s.height() >= 0.9 * run_max
        })
    }

    fn refit(&mut self) {
        // a peak that fell back within its last rise (an oscillation, noise) cannot be called
        // diverging by any fit: skip the fit, keeping everything else a fit would do
        if !self.could_diverge() {
            if let Some(last) = self.samples.last().copied() {
                self.fitted_at = last.height();
                self.steps_since_fit = 0;
                self.drop_suspicion_if_over(last.t, last.height());
            }
            return;
        }
        self.refits += 1;
        let est = estimate_box(
            &self.samples,
            self.cfg.window,
            FIT_POINTS,
            [self.period, self.period_y, self.period_z],
        );
        let Some(last) = self.samples.last().copied() else {
            return;
        };
        self.fitted_at = last.height();
        self.steps_since_fit = 0;
        let t = last.t;
        // an oscillation's rising half-cycle can look like a divergence: require the peak to
        // stand well above every height it had before the fitted window
        let before = self
            .samples
            .iter()
            .take_while(|s| est.is_some_and(|e| s.t < e.t_first))
            .map(Sample::height)
            .fold(self.dropped_max, f64::max);
        // ... and to have risen without falling back (by more than 10 %) within the window
        let mut run_max = 0.0f64;
        let monotone = est.is_some_and(|e| {
            self.samples.iter().filter(|s| s.t >= e.t_first).all(|s| {
                run_max = run_max.max(s.height());
                s.height() >= 0.9 * run_max
            })
        });
        let diverging = est.filter(|e| {
            monotone
                && last.height() >= ALL_TIME_FACTOR * before
                && e.p > 0.0
                && e.p_err < 0.5 * e.p
                && e.growth >= self.cfg.min_growth
                && e.t0 - t <= e.t_last - e.t_first
        });
        if let Some(e) = diverging {
            self.est = Some(e);
            let h = last.height();
            let ev = &mut self.evidence;
            if ev.history.last().is_none_or(|f| h >= 2.0 * f.height) {
                ev.history.push(Fit::of(&e, ev.n, t, h));
                if ev.history.len() > 64 {
                    ev.history.remove(0);
                }
            }
            if !self.suspected {
                self.suspected = true;
                self.suspected_value = last.height();
                self.detected_at.get_or_insert(t);
            }
        } else {
            self.drop_suspicion_if_over(t, last.height());
        }
    }

    /// While a blow-up is suspected: drop the suspicion when the peak has relaxed to half its
    /// height at detection, or outlived the estimated t0 (not a singularity after all).
    fn drop_suspicion_if_over(&mut self, t: f64, height: f64) {
        if self.suspected
            && (height < 0.5 * self.suspected_value
                || self.est.is_some_and(|e| t > e.t0 + 3.0 * e.t0_err))
        {
            self.suspected = false;
            self.evidence.refined.clear();
            self.evidence.history.clear();
        }
    }

    /// `hint`: how to give the run more resolution (in its own keys), said when the blow-up
    /// is not claimed.
    fn stop_with(&mut self, reason: String, at: AtStop, hint: Option<String>) -> Control {
        self.refit();
        let Some(e) = self.est else {
            self.evidence.verdict = Some((false, "no fit of the approach".into()));
            self.stop = Some((reason.clone(), at));
            return Control::Stop {
                status: Status::Unresolved,
                reason: format!("{reason}; no blow-up is claimed: no fit of the approach"),
            };
        };
        let height = self.samples.last().map_or(0.0, Sample::height);
        let now = Fit::of(&e, self.evidence.n, at.t, height);
        let (confirmed, why) = self.verdict(&now);
        let fit = format!(
            "t0 = {:.5} ± {:.1e}, x0 = {:.4}{}, p = {:.3} ± {:.3}",
            e.t0,
            e.t0_err,
            e.x0,
            [("y0", e.y0), ("z0", e.z0)]
                .iter()
                .filter(|(_, v)| v.is_finite())
                .map(|(k, v)| format!(", {k} = {v:.4}"))
                .collect::<String>(),
            e.p,
            e.p_err
        );
        let (status, reason) = if confirmed {
            (
                Status::Blowup,
                format!("{reason}; estimated blow-up at {fit} (confirmed: {why})"),
            )
        } else {
            (
                Status::Unresolved,
                format!(
                    "{reason}; a blow-up was suspected ({fit}) but is not claimed: {why}{}",
                    hint.map_or_else(String::new, |h| format!("; to follow it further, {h}"))
                ),
            )
        };
        self.evidence.verdict = Some((confirmed, why));
        self.stop = Some((reason.clone(), at));
        Control::Stop { status, reason }
    }
}

impl Observer for Detector {
    fn on_step(&mut self, view: &StepView) -> Control {
        if !self.cfg.enabled {
            return Control::Continue;
        }
        self.lost_resolution = false;
        // a moving mesh has no finer grid to check a fit against: its fits stand alone
        if view.stepper.nodes_move() {
            self.n_max = None;
        }
        // a densified snapshot was reached: the next must come closer to t0
        if let (Some(at), Some(e)) = (self.asked.get(), self.estimate()) {
            if view.t >= at {
                self.dense_gap = Some((e.t0 - view.t).max(0.0));
                self.asked.set(None);
            }
        }
        let fi = *self.field.get_or_insert_with(|| {
            let want = self.cfg.field.as_deref();
            match want {
                Some(name) => view.names.iter().position(|&n| n == name).unwrap_or(0),
                None => view.names.len().saturating_sub(1),
            }
        });
        if self.eps.is_none() && view.stepper.model().has_strain() {
            self.eps = Some(0);
        }
        let Some(u) = view.fields.get(fi) else {
            return Control::Continue;
        };
        let n_now = view.stepper.grid().domain().nx();
        if n_now != self.evidence.n {
            if self.evidence.n != 0 && self.suspected {
                // the grid was refined on the approach: keep the coarse grid's fit to check
                // the fine grid's against
                if let (Some(e), Some(s)) = (self.est, self.samples.last()) {
                    let f = Fit::of(&e, self.evidence.n, s.t, s.height());
                    self.evidence.refined.push(f);
                }
                self.evidence.history.clear();
            }
            self.evidence.n = n_now;
        }
        // a box's peak is found in the box (x0, y0, z0, principal widths), a plane's in the
        // plane, a line's on the line
        let grid = view.stepper.grid();
        let solid = match *grid.domain() {
            stresslet_model::Domain::Box { .. } => {
                let a = grid.axes();
                let Some(bp) = crate::box3::box_peak(crate::box3::BoxField {
                    u,
                    axes: [&a[0], &a[1], &a[2]],
                }) else {
                    return Control::Continue;
                };
                let h = a
                    .iter()
                    .map(|ax| ax[1] - ax[0])
                    .fold(f64::INFINITY, f64::min);
                self.period = Some((a[0][1] - a[0][0]) * a[0].len() as f64);
                self.period_y = Some((a[1][1] - a[1][0]) * a[1].len() as f64);
                self.period_z = Some((a[2][1] - a[2][0]) * a[2].len() as f64);
                self.solid = Some((bp.widths, bp.axes[0]));
                Some((bp.peak, bp.y, bp.z, h))
            }
            _ => None,
        };
        let (pk, y, z, dx) = match (solid, view.stepper.grid().plane()) {
            (Some(s), _) => s,
            (None, Some((xs, ys))) => {
                let Some(pp) = plane_peak(u, xs, ys) else {
                    return Control::Continue;
                };
                let (dx, dy) = (xs[1] - xs[0], ys[1] - ys[0]);
                self.period_y = Some(dy * ys.len() as f64);
                self.plane = Some((pp.widths, pp.angle));
                (pp.peak, pp.y, f64::NAN, dx.min(dy))
            }
            (None, None) => {
                let moving = view.stepper.nodes_move();
                let found = if moving {
                    extreme_peak_on_nodes(u, view.x, self.period)
                } else {
                    extreme_peak(u, view.x, self.period.is_some())
                };
                let Some(pk) = found else {
                    return Control::Continue;
                };
                // the spacing where the peak is: the grid's, or the moving mesh's there
                let dx = if moving {
                    spacing_at(view.x, pk.index, self.period)
                } else {
                    view.x.get(1).map_or(1.0, |b| b - view.x[0])
                };
                (pk, f64::NAN, f64::NAN, dx)
            }
        };
        self.samples.push(Sample {
            t: view.t,
            value: pk.value,
            base: pk.mean,
            x: pk.x,
            y,
            z,
            width: pk.width,
        });
        if self.samples.len() > MAX_SAMPLES {
            // keep memory and refit cost bounded over very long runs: drop the older half
            let old: Vec<Sample> = self.samples.drain(..MAX_SAMPLES / 2).collect();
            self.dropped_max = old
                .iter()
                .map(Sample::height)
                .fold(self.dropped_max, f64::max);
        }
        let at = AtStop {
            t: view.t,
            value: pk.value,
            width_cells: pk.width / dx,
            tail: view.stepper.tail_fraction(fi),
            eps_min: self
                .eps
                .map(|e| view.fields[e].iter().copied().fold(f64::INFINITY, f64::min)),
        };
        self.last = Some(at);
        let name = view.names.get(fi).copied().unwrap_or("field");
        if pk.value.abs() > SANITY * pk.mean.abs().max(1.0) {
            return Control::Stop {
                status: Status::Diverged,
                reason: format!(
                    "{name} reached {:.3e}, beyond any meaningful value: the solution is no longer resolved",
                    pk.value
                ),
            };
        }
        if let Some(bound) = self.cfg.max_value {
            if pk.value.abs() > bound {
                return self.stop_with(
                    format!(
                        "{name}_max = {:.4e} exceeded blowup.max_value = {bound}",
                        pk.value
                    ),
                    at,
                    Some(raise_hint(view)),
                );
            }
        }
        self.steps_since_fit += 1;
        // Refit only on growth: a divergence must stand 1.5 times above every earlier height,
        // so a peak that stays below 1.03 times the height of the last fit (an oscillation, a
        // plateau, a decay) cannot be one, and refitting it would only cost time. Whether a
        // suspected blow-up is over needs no fit: it is checked every step.
        let h = (pk.value - pk.mean).abs();
        // (never fitted: fitted_at is NaN, the comparison fails, and the first fit is due)
        let below =
            h.partial_cmp(&(REFIT_GROWTH * self.fitted_at)) == Some(std::cmp::Ordering::Less);
        let grown = !below;
        if self.samples.len() >= 8 && grown {
            self.refit();
        } else {
            self.drop_suspicion_if_over(view.t, h);
        }
        if !self.suspected {
            // Without a singularity in sight, losing resolution is still a reason to stop
            // (once the field has been resolved: a white-noise start is not).
            // Only a nonlinear pattern (peak 10 % above the mean, on the field's scale) counts:
            // the spectrum of a small, decaying perturbation says nothing about resolution.
            let contrast = (pk.value - pk.mean).abs();
            let nonlinear = contrast > 0.1 * pk.mean.abs().max(1.0);
            // resolved = 20 consecutive steps with the peak at least min_cells wide (a noisy
            // start has single wide bumps by chance)
            if at.tail.is_none() && nonlinear {
                if at.width_cells >= self.cfg.min_cells {
                    self.resolved_steps += 1;
                    self.resolved_once |= self.resolved_steps >= 20;
                } else {
                    self.resolved_steps = 0;
                }
            }
            if at.tail.is_none() && nonlinear && self.resolved_once && at.width_cells < 2.0 {
                // no spectrum to look at (finite volumes): a nonlinear peak narrower than two
                // cells is no longer resolved
                self.lost_resolution = true;
                return Control::Stop {
                    status: Status::Unresolved,
                    reason: format!(
                        "lost resolution: the {name} peak is {:.2} grid cells wide and no finite-time singularity is in sight; {}",
                        at.width_cells,
                        raise_hint(view)
                    ),
                };
            }
            let tail = at.tail.filter(|_| nonlinear);
            match tail {
                Some(tail) if tail <= self.cfg.max_tail => self.resolved_once = true,
                Some(tail) if self.resolved_once => {
                    self.lost_resolution = true;
                    return Control::Stop {
                        status: Status::Unresolved,
                        reason: format!(
                            "lost resolution: {tail:.2e} of the {name} spectrum is in the top third of the modes (blowup.max_tail = {:.1e}) and no finite-time singularity is in sight; {}",
                            self.cfg.max_tail,
                            raise_hint(view)
                        ),
                    };
                }
                _ => {}
            }
            return Control::Continue;
        }
        if at.width_cells < self.cfg.min_cells {
            self.lost_resolution = true;
            return self.stop_with(
                format!(
                    "the {name} peak is {:.2} grid cells wide (blowup.min_cells = {})",
                    at.width_cells, self.cfg.min_cells
                ),
                at,
                Some(raise_hint(view)),
            );
        }
        if let Some(tail) = at.tail.filter(|&v| v > self.cfg.max_tail) {
            self.lost_resolution = true;
            return self.stop_with(
                format!(
                    "{:.2e} of the {name} spectrum is in the top third of the modes (blowup.max_tail = {:.1e}): resolution is being lost",
                    tail, self.cfg.max_tail
                ),
                at,
                Some(raise_hint(view)),
            );
        }
        if let (Some(margin), Some(e)) = (self.cfg.t0_margin, self.est) {
            if e.t0 - view.t < margin {
                return self.stop_with(
                    format!(
                        "estimated t0 − t = {:.3e} is below blowup.t0_margin = {margin}",
                        e.t0 - view.t
                    ),
                    at,
                    Some(raise_hint(view)),
                );
            }
        }
        Control::Continue
    }

    /// A stop for lost resolution is forgotten when the run goes on on a moving mesh: the
    /// samples and fits so far carry on, the last fit at the finest uniform grid kept to check
    /// the moving mesh's against.
    fn outgrown(&mut self) -> bool {
        if !std::mem::take(&mut self.lost_resolution) {
            return false;
        }
        self.stop = None;
        self.evidence.verdict = None;
        self.resolved_steps = 0;
        true
    }

    /// The next snapshot comes when the time left to t0 has fallen by the cadence below what
    /// it was at the last densified snapshot (t + cadence (t0 − t) while t0 stands still). An
    /// estimate t0 that keeps moving ahead of the run does not pull the snapshots along with
    /// it: their number is bounded by the decades of t0 − t actually followed (about
    /// ln 10 / cadence a decade), not by the steps taken; past the estimate, none are asked
    /// for.
    fn next_output(&self, t: f64) -> Option<f64> {
        let e = self.estimate()?;
        let now = e.t0 - t;
        // an estimate the run has passed asks for nothing (before, every step was written
        // from there on: 13 000 snapshots, 2.6 GB, in one N = 8192 run)
        if now.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let gap = self.dense_gap.map_or(now, |g| g.min(now));
        let at = (e.t0 - (1.0 - self.cfg.cadence) * gap).max(t);
        self.asked.set(Some(at));
        Some(at)
    }

    fn on_failure(&mut self, err: &StepError) -> Option<(Status, String)> {
        if !self.suspected {
            return None;
        }
        let at = self.last?;
        match self.stop_with(
            format!("{err}, while a blow-up was being tracked"),
            at,
            None,
        ) {
            Control::Stop { status, reason } => Some((status, reason)),
            Control::Continue => None,
        }
    }

    fn save(&self) -> Option<Vec<u8>> {
        // the detector, then the verdict's evidence (a checkpoint without it, of an earlier
        // version, restores with none)
        let mut bytes = stresslet_model::encode_state(self);
        bytes.extend(stresslet_model::encode_state(&self.evidence));
        bytes.extend(stresslet_model::encode_state(&(
            self.dense_gap,
            self.asked.get(),
        )));
        Some(bytes)
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut d: Detector = stresslet_model::decode_state(bytes)
            .map_err(|e| format!("blow-up detector state: {e}"))?;
        let own = stresslet_model::encode_state(&d).len();
        if let Some(rest) = bytes.get(own..).filter(|r| !r.is_empty()) {
            d.evidence = stresslet_model::decode_state(rest)
                .map_err(|e| format!("blow-up detector evidence: {e}"))?;
            let ev = stresslet_model::encode_state(&d.evidence).len();
            // (checkpoints of earlier versions end with the evidence)
            if let Some(gap) = rest.get(ev..).filter(|r| !r.is_empty()) {
                let (dense_gap, asked): (Option<f64>, Option<f64>) =
                    stresslet_model::decode_state(gap)
                        .map_err(|e| format!("blow-up detector output cadence: {e}"))?;
                d.dense_gap = dense_gap;
                d.asked.set(asked);
            }
        }
        // the settings are the scene's, not the checkpoint's
        d.cfg = self.cfg.clone();
        d.period = self.period;
        d.n_max = self.n_max;
        *self = d;
        Ok(())
    }

    fn report(&self) -> Option<(String, serde_json::Value)> {
        let e = if self.stop.is_some() {
            self.est.as_ref()?
        } else {
            self.estimate()?
        };
        let (reason, at) = match &self.stop {
            Some((r, a)) => (Some(r.clone()), Some(*a)),
            None => (None, self.last),
        };
        let mut v = serde_json::to_value(e).ok()?;
        let obj = v.as_object_mut()?;
        obj.insert("detected_at".into(), self.detected_at.into());
        obj.insert("stopped".into(), self.stop.is_some().into());
        obj.insert("reason".into(), reason.into());
        obj.insert("at_stop".into(), serde_json::to_value(at).ok()?);
        let ev = &self.evidence;
        obj.insert(
            "verdict".into(),
            serde_json::json!({
                "confirmed": ev.verdict.as_ref().map(|v| v.0),
                "why": ev.verdict.as_ref().map(|v| v.1.clone()),
                "n_reached": ev.n,
                "n_max": self.n_max.unwrap_or(ev.n),
                "fits_at_refinements": ev.refined,
                "fits": ev.history,
            }),
        );
        if let Some((widths, angle)) = self.plane {
            // the shape of the peak on a plane: a line-like ridge has one wide axis
            obj.insert("principal_widths".into(), serde_json::json!(widths));
            obj.insert("narrow_axis_angle".into(), angle.into());
        }
        if let Some((widths, axis)) = self.solid {
            // in a box: a sheet has two wide axes, a line one, a punctum none
            obj.insert("principal_widths".into(), serde_json::json!(widths));
            obj.insert("narrow_axis".into(), serde_json::json!(axis));
        }
        obj.insert(
            "field".into(),
            self.cfg
                .field
                .clone()
                .unwrap_or_else(|| "last density".into())
                .into(),
        );
        Some(("blowup".into(), v))
    }
}

#[cfg(test)]
mod verdict_tests {
    use super::Fit;

    fn fit(t: f64, t0: f64, t0_err: f64, p: f64, p_err: f64) -> Fit {
        Fit {
            n: 512,
            t,
            height: 1.0,
            t0,
            t0_err,
            p,
            p_err,
        }
    }

    #[test]
    fn fits_agree_within_their_errors_and_a_tenth_of_the_time_left() {
        // S1's fits at n = 512 and 1024 (docs/adaptive.md): they agree
        let coarse = fit(3.9503, 4.016_67, 2.9e-3, 1.004, 0.021);
        let fine = fit(4.0114, 4.027_90, 7.9e-3, 1.195, 0.306);
        assert!(coarse.confirmed_by(&fine));
        // t0 moved by more than 3σ + (t0 − t)/10 = 0.025 + 0.0066: not confirmed
        let moved = fit(4.0114, 4.06, 1e-3, 1.0, 0.02);
        assert!(!coarse.confirmed_by(&moved));
        // the exponent changed by far more than its errors allow
        let steeper = fit(4.0114, 4.0167, 1e-3, 1.5, 0.02);
        assert!(!coarse.confirmed_by(&steeper));
        // a fit taken far from t0 may move by a tenth of the time it had left
        let early = fit(3.0, 4.0, 1e-4, 1.0, 0.01);
        assert!(early.confirmed_by(&fit(3.9, 4.09, 1e-4, 1.0, 0.01)));
        assert!(!early.confirmed_by(&fit(3.9, 4.11, 1e-4, 1.0, 0.01)));
    }
}

#[cfg(test)]
mod cost_tests {
    use super::*;
    use std::sync::Arc;
    use stresslet_model::{
        Domain, Grid, Mixture, MixtureParams, Model, StateError, StepError, StepReport, StepStats,
        Stepper, StepperState,
    };

    /// A stepper that is only looked at: a periodic line of 128 points and S1's model.
    struct Still {
        grid: Grid,
        model: Arc<dyn Model>,
    }

    impl Stepper for Still {
        fn t(&self) -> f64 {
            0.0
        }
        fn dt(&self) -> f64 {
            1e-3
        }
        fn grid(&self) -> &Grid {
            &self.grid
        }
        fn model(&self) -> &dyn Model {
            &*self.model
        }
        fn step(&mut self, _t: f64) -> Result<StepReport, StepError> {
            unreachable!("only looked at")
        }
        fn fields_into(&mut self, _out: &mut Vec<Vec<f64>>) {}
        fn stats(&self) -> StepStats {
            StepStats::default()
        }
        fn integrals(&self) -> Vec<f64> {
            vec![]
        }
        fn save_state(&self) -> StepperState {
            unreachable!("only looked at")
        }
        fn load_state(&mut self, _s: &StepperState) -> Result<(), StateError> {
            unreachable!("only looked at")
        }
    }

    /// Feeds the detector φ = 1 + h(t) cos(2πx/L) + a small second harmonic (so that the
    /// peak has a width) at `steps` times; returns (refits, whether a blow-up is suspected).
    fn feed(steps: usize, dt: f64, h: impl Fn(f64) -> f64) -> (usize, bool) {
        let (n, l) = (128, 35.0);
        let x: Vec<f64> = (0..n).map(|j| j as f64 * l / n as f64).collect();
        let st = Still {
            grid: Grid::new(Domain::line(l, n, false), vec![x.clone()]),
            model: Arc::new(Mixture::new(MixtureParams::default()).expect("S1")),
        };
        let mut d = Detector::new(BlowupConfig::default(), Some(l));
        let names = ["eps", "rho", "phi"];
        for k in 1..=steps {
            let t = k as f64 * dt;
            let a = h(t);
            let phi: Vec<f64> = x
                .iter()
                .map(|&x| {
                    let q = 2.0 * std::f64::consts::PI * x / l;
                    1.0 + a * (q.cos() + 0.2 * (2.0 * q).cos())
                })
                .collect();
            let fields = vec![vec![0.0; n], vec![1.0; n], phi];
            let view = StepView {
                t,
                dt,
                x: &x,
                fields: &fields,
                names: &names,
                stepper: &st,
            };
            if let Control::Stop { .. } = d.on_step(&view) {
                break;
            }
        }
        (d.refits(), d.estimate().is_some())
    }

    /// A peak that oscillates by ±30 % for 20 000 steps costs only the fits of its first rise
    /// to the top of the oscillation (0.30 → 0.39: nine steps of 3 %), and none in the 3 000
    /// periods after (the rule before refitted on every 3 % change, either way). A peak that
    /// grows as (t0 − t)^−1 from 0.1 to 10⁴ is fitted once per 3 % of growth (ln 10⁵ / ln 1.03
    /// ≈ 390) and is suspected.
    #[test]
    fn refits_follow_growth_not_oscillation() {
        let (osc, suspected) = feed(20_000, 0.01, |t| 0.3 * (1.0 + 0.3 * (2.0 * t).sin()));
        assert!(osc <= 10, "{osc} refits of an oscillating peak");
        assert!(!suspected);
        let t0 = 10.0;
        let (grow, suspected) = feed(20_000, (t0 - 1e-4) / 20_000.0, |t| 1.0 / (t0 - t));
        assert!(suspected, "a (t0 − t)^−1 peak must be suspected");
        assert!(
            (50..=400).contains(&grow),
            "{grow} refits of a growing peak"
        );
    }
}

/// How to give a run that lost resolution more of it, in the keys its scene has: `domain.n` on
/// a line, `domain.nx` and `domain.ny` on a plane, with `nz` in a box (or the adaptive grid
/// where the run has none yet, or a larger `domain.n_max` where it has).
pub fn raise_hint(view: &StepView) -> String {
    let dim = view.stepper.output_grid().domain().dim();
    let keys = match dim {
        1 => "domain.n",
        2 => "domain.nx and domain.ny",
        _ => "domain.nx, domain.ny and domain.nz",
    };
    let working = view.stepper.grid().domain().nx();
    if view.stepper.nodes_move() {
        "raise domain.n (the moving mesh's nodes), or lower space.mesh_tau so the nodes follow faster".to_string()
    } else if working > view.stepper.output_grid().domain().nx() {
        format!("raise domain.n_max (the adaptive grid is at {working} points per axis), or {keys}")
    } else if dim < 3 {
        format!("raise {keys}, or set domain.adaptive = true")
    } else {
        format!("raise {keys}")
    }
}
