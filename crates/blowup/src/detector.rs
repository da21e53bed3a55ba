//! The online detector: an [`Observer`] that tracks the peak after every accepted step.

use crate::estimate::{estimate_plane, Estimate, Sample};
use crate::profile::{extreme_peak, plane_peak};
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
    steps_since_fit: usize,
    stop: Option<(String, AtStop)>,
    last: Option<AtStop>,
}

impl Detector {
    /// A detector for a domain that is periodic with length `period` (or bounded: `None`).
    pub fn new(cfg: BlowupConfig, period: Option<f64>) -> Self {
        Detector {
            cfg,
            period,
            period_y: None,
            plane: None,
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

    fn refit(&mut self) {
        let est = estimate_plane(
            &self.samples,
            self.cfg.window,
            FIT_POINTS,
            self.period,
            self.period_y,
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
            if !self.suspected {
                self.suspected = true;
                self.suspected_value = last.height();
                self.detected_at.get_or_insert(t);
            }
        } else if self.suspected
            && (last.height() < 0.5 * self.suspected_value
                || self.est.is_some_and(|e| t > e.t0 + 3.0 * e.t0_err))
        {
            // the peak relaxed, or outlived its estimated t0: not a singularity after all
            self.suspected = false;
        }
    }

    fn stop_with(&mut self, reason: String, at: AtStop) -> Control {
        self.refit();
        let reason = match self.est {
            Some(e) => format!(
                "{reason}; estimated blow-up at t0 = {:.5} ± {:.1e}, x0 = {:.4}{}, p = {:.3} ± {:.3}",
                e.t0,
                e.t0_err,
                e.x0,
                if e.y0.is_finite() {
                    format!(", y0 = {:.4}", e.y0)
                } else {
                    String::new()
                },
                e.p,
                e.p_err
            ),
            None => reason,
        };
        self.stop = Some((reason.clone(), at));
        Control::Stop {
            status: Status::Blowup,
            reason,
        }
    }
}

impl Observer for Detector {
    fn on_step(&mut self, view: &StepView) -> Control {
        if !self.cfg.enabled {
            return Control::Continue;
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
        // a plane's peak is found in the plane (x0, y0, principal widths), a line's on the line
        let (pk, y, dx) = match view.stepper.grid().plane() {
            Some((xs, ys)) => {
                let Some(pp) = plane_peak(u, xs, ys) else {
                    return Control::Continue;
                };
                let (dx, dy) = (xs[1] - xs[0], ys[1] - ys[0]);
                self.period_y = Some(dy * ys.len() as f64);
                self.plane = Some((pp.widths, pp.angle));
                (pp.peak, pp.y, dx.min(dy))
            }
            None => {
                let Some(pk) = extreme_peak(u, view.x, self.period.is_some()) else {
                    return Control::Continue;
                };
                (pk, f64::NAN, view.x.get(1).map_or(1.0, |b| b - view.x[0]))
            }
        };
        self.samples.push(Sample {
            t: view.t,
            value: pk.value,
            base: pk.mean,
            x: pk.x,
            y,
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
                );
            }
        }
        self.steps_since_fit += 1;
        let h = (pk.value - pk.mean).abs();
        let changed = !(h < REFIT_GROWTH * self.fitted_at && h * REFIT_GROWTH > self.fitted_at);
        if self.samples.len() >= 8 && (changed || self.steps_since_fit >= 200) {
            self.refit();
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
                return Control::Stop {
                    status: Status::Diverged,
                    reason: format!(
                        "lost resolution: the {name} peak is {:.2} grid cells wide and no finite-time singularity is in sight; raise domain.n",
                        at.width_cells
                    ),
                };
            }
            let tail = at.tail.filter(|_| nonlinear);
            match tail {
                Some(tail) if tail <= self.cfg.max_tail => self.resolved_once = true,
                Some(tail) if self.resolved_once => {
                    return Control::Stop {
                        status: Status::Diverged,
                        reason: format!(
                            "lost resolution: {tail:.2e} of the {name} spectrum is in the top third of the modes (blowup.max_tail = {:.1e}) and no finite-time singularity is in sight; raise domain.n",
                            self.cfg.max_tail
                        ),
                    };
                }
                _ => {}
            }
            return Control::Continue;
        }
        if at.width_cells < self.cfg.min_cells {
            return self.stop_with(
                format!(
                    "the {name} peak is {:.2} grid cells wide (blowup.min_cells = {})",
                    at.width_cells, self.cfg.min_cells
                ),
                at,
            );
        }
        if let Some(tail) = at.tail.filter(|&v| v > self.cfg.max_tail) {
            return self.stop_with(
                format!(
                    "{:.2e} of the {name} spectrum is in the top third of the modes (blowup.max_tail = {:.1e}): resolution is being lost",
                    tail, self.cfg.max_tail
                ),
                at,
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
                );
            }
        }
        Control::Continue
    }

    fn next_output(&self, t: f64) -> Option<f64> {
        let e = self.estimate()?;
        Some(t + self.cfg.cadence * (e.t0 - t).max(0.0))
    }

    fn on_failure(&mut self, err: &StepError) -> Option<(Status, String)> {
        if !self.suspected {
            return None;
        }
        let at = self.last?;
        match self.stop_with(format!("{err}, while a blow-up was being tracked"), at) {
            Control::Stop { status, reason } => Some((status, reason)),
            Control::Continue => None,
        }
    }

    fn save(&self) -> Option<Vec<u8>> {
        Some(stresslet_model::encode_state(self))
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut d: Detector = stresslet_model::decode_state(bytes)
            .map_err(|e| format!("blow-up detector state: {e}"))?;
        // the settings are the scene's, not the checkpoint's
        d.cfg = self.cfg.clone();
        d.period = self.period;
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
        if let Some((widths, angle)) = self.plane {
            // the shape of the peak on a plane: a line-like ridge has one wide axis
            obj.insert("principal_widths".into(), serde_json::json!(widths));
            obj.insert("narrow_axis_angle".into(), angle.into());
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
