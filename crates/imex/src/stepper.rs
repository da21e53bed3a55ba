//! The generic IMEX stepper: state, schemes, step-size control.

use crate::ark::{AE, AI, B, BHAT, GAMMA, S};
use crate::mat;
use num_complex::Complex64 as C;
use rayon::prelude::*;
use stresslet_model::{
    Mat3, Model, StateError, StepError, StepReport, StepStats, Stepper, StepperState,
};

const ZERO: C = C::new(0.0, 0.0);
/// States at least this long (2D grids) have their per-coefficient loops split over rayon's
/// threads, in fixed chunks: every coefficient is computed by the same operations in the same
/// order whatever the thread count, so results do not depend on it. (1D states are far
/// smaller and stay serial.)
const PAR_MIN: usize = 1 << 15;
const CHUNK: usize = 4096;

/// Time-stepping scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// ARK4(3)6L[2]SA IMEX Runge–Kutta: adaptive with a tolerance, or fixed dt.
    Ark4,
    /// IMEX SBDF2 (variable-step form), fixed dt; SBDF1 start.
    Sbdf2,
}

impl Scheme {
    /// The scene-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Scheme::Ark4 => "ark4",
            Scheme::Sbdf2 => "sbdf2",
        }
    }
    /// Nominal order of accuracy in time.
    pub fn order(self) -> usize {
        match self {
            Scheme::Ark4 => 4,
            Scheme::Sbdf2 => 2,
        }
    }
}

/// Time-integration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeConfig {
    /// Scheme.
    pub scheme: Scheme,
    /// Fixed step, or the first step of an adaptive run.
    pub dt: f64,
    /// Tolerance (mixed absolute/relative, per field RMS): `Some` makes `Ark4` adaptive.
    pub tol: Option<f64>,
    /// Adaptive runs stop with [`StepError::StepSizeTooSmall`] below this step.
    pub dt_min: f64,
    /// Largest step an adaptive run takes.
    pub dt_max: f64,
}

/// A spatial discretisation in the form the IMEX schemes need.
///
/// The state `y` is field-major: coefficients `y[f * nk + m]`, `m = 0..nk`, of the Fourier
/// transform of the field's grid values (scaled by 1/N), so that `y[f * nk]` is the field's mean.
pub trait Discretization: Send {
    /// The model.
    fn model(&self) -> &dyn Model;
    /// Coefficients stored per field.
    fn nk(&self) -> usize;
    /// The per-mode linear operator treated implicitly (top-left `n_fields` block).
    fn lin(&self) -> &[Mat3];
    /// `out = N(y) = F(y) − L y`.
    fn explicit(&mut self, y: &[C], out: &mut [C]);
    /// Right-hand-side evaluations so far.
    fn evals(&self) -> usize;
    /// Weight of mode `m` in the RMS norm (Parseval: 1 for the mean and Nyquist, 2 otherwise;
    /// 0 for modes the discretisation keeps at zero).
    fn weight(&self, m: usize) -> f64;
    /// Output grid.
    fn x(&self) -> &[f64];
    /// Domain length (integrals are `mean × length`).
    fn length(&self) -> f64;
    /// Grid values of one field at the output points.
    fn to_grid(&mut self, c: &[C], out: &mut Vec<f64>);
    /// Projects the state onto the discretisation's symmetry (mirror-even fields with walls).
    fn project(&self, _y: &mut [C]) {}
    /// Largest step allowed from the state of the last [`Discretization::explicit`] call (an
    /// advective CFL bound); infinite when there is none.
    fn max_dt(&self) -> f64 {
        f64::INFINITY
    }
    /// Whether a new state `y_new` is acceptable after `y_old` (e.g. positivity of species
    /// densities); a refused step is retried with half the step.
    fn admissible(&mut self, _y_old: &[C], _y_new: &[C]) -> bool {
        true
    }
    /// A resolution indicator for field `f` of state `y` (the spectral tail).
    fn tail_fraction(&self, _y: &[C], _f: usize) -> Option<f64> {
        None
    }
    /// The x and y axes of a 2D grid (the output points are then row-major ny × nx).
    fn grid2d(&self) -> Option<(&[f64], &[f64])> {
        None
    }
}

/// An IMEX stepper over a discretisation `D`.
pub struct ImexStepper<D: Discretization> {
    /// The discretisation.
    pub disc: D,
    cfg: TimeConfig,
    nf: usize,
    nk: usize,
    y: Vec<C>,
    t: f64,
    h: f64,
    stats: StepStats,
    // ARK stages
    nst: Vec<Vec<C>>,
    lst: Vec<Vec<C>>,
    ystage: Vec<C>,
    ynew: Vec<C>,
    yerr: Vec<C>,
    n1_valid: bool,
    /// the discretisation's step bound at the current state (set with the first stage)
    bound: f64,
    err_prev: f64,
    inv: Vec<Mat3>,
    inv_key: (f64, f64),
    // SBDF2 history
    y_prev: Vec<C>,
    n_prev: Vec<C>,
    n_cur: Vec<C>,
    h_prev: Option<f64>,
    grid_buf: Vec<f64>,
    /// right-hand-side evaluations of earlier sessions of a resumed run
    evals_base: usize,
}

impl<D: Discretization> ImexStepper<D> {
    /// A stepper at time 0 from the state `y0` (length `n_fields × nk`).
    ///
    /// # Panics
    /// If `y0` has the wrong length (the discretisation builds it).
    pub fn new(disc: D, cfg: TimeConfig, y0: Vec<C>) -> Self {
        let nf = disc.model().n_fields();
        let nk = disc.nk();
        let size = nf * nk;
        assert_eq!(y0.len(), size, "ImexStepper: state length");
        let mut st = ImexStepper {
            h: cfg.dt,
            cfg,
            nf,
            nk,
            y: y0,
            t: 0.0,
            stats: StepStats::default(),
            nst: vec![vec![ZERO; size]; S],
            lst: vec![vec![ZERO; size]; S],
            ystage: vec![ZERO; size],
            ynew: vec![ZERO; size],
            yerr: vec![ZERO; size],
            n1_valid: false,
            bound: f64::INFINITY,
            err_prev: 1.0,
            inv: vec![[[0.0; 3]; 3]; nk],
            inv_key: (f64::NAN, f64::NAN),
            y_prev: vec![ZERO; size],
            n_prev: vec![ZERO; size],
            n_cur: vec![ZERO; size],
            h_prev: None,
            grid_buf: vec![],
            evals_base: 0,
            disc,
        };
        st.disc.project(&mut st.y);
        st
    }

    /// The time settings.
    pub fn time_config(&self) -> &TimeConfig {
        &self.cfg
    }

    /// The state (coefficients, field-major).
    pub fn state(&self) -> &[C] {
        &self.y
    }

    /// Coefficients of field `f`.
    pub fn coefficients(&self, f: usize) -> &[C] {
        &self.y[f * self.nk..(f + 1) * self.nk]
    }

    /// Sets the time (used when continuing from a snapshot).
    pub fn set_time(&mut self, t: f64) {
        self.t = t;
    }

    /// Replaces the state (projected onto the discretisation's symmetry); the scheme history
    /// is dropped (SBDF2 restarts with one SBDF1 step).
    ///
    /// # Panics
    /// If `y` has the wrong length.
    pub fn set_state(&mut self, mut y: Vec<C>) {
        assert_eq!(
            y.len(),
            self.y.len(),
            "ImexStepper::set_state: state length"
        );
        self.disc.project(&mut y);
        self.y = y;
        self.n1_valid = false;
        self.h_prev = None;
    }

    fn implicit(&self, y: &[C], out: &mut [C]) {
        let lin = self.disc.lin();
        let nk = self.nk;
        if self.nf == 3 && y.len() >= PAR_MIN {
            mat::par_modes3(out, nk, CHUNK, |m, [a, b, d]| {
                let l = &lin[m];
                let (p, q, r) = (y[m], y[nk + m], y[2 * nk + m]);
                *a = p * l[0][0] + q * l[0][1] + r * l[0][2];
                *b = p * l[1][0] + q * l[1][1] + r * l[1][2];
                *d = p * l[2][0] + q * l[2][1] + r * l[2][2];
            });
            return;
        }
        for m in 0..nk {
            mat::apply(&lin[m], self.nf, y, nk, m, out);
        }
    }

    fn ensure_inv(&mut self, a: f64, h: f64) {
        if self.inv_key == (a, h) {
            return;
        }
        let nf = self.nf;
        for (m, l) in self.disc.lin().iter().enumerate() {
            // (a I − h L) is non-singular for the dissipative L of a well-posed model; a
            // singular mode (h L with an eigenvalue exactly a) falls back to the identity.
            self.inv[m] = mat::inv(&mat::shifted(l, nf, a, h), nf).unwrap_or_else(|| {
                let mut id = [[0.0; 3]; 3];
                for (i, row) in id.iter_mut().enumerate() {
                    row[i] = 1.0 / a;
                }
                id
            });
        }
        self.inv_key = (a, h);
    }

    fn solve_in_place(&self, v: &mut [C]) {
        let (nk, nf) = (self.nk, self.nf);
        if nf == 3 && v.len() >= PAR_MIN {
            let inv = &self.inv;
            mat::par_modes3(v, nk, CHUNK, |m, vals| {
                let iv = &inv[m];
                let x = [*vals[0], *vals[1], *vals[2]];
                // the same sums, in the same order, as the serial loop below
                for (f, o) in vals.into_iter().enumerate() {
                    let mut s = ZERO;
                    for (g, xg) in x.iter().enumerate() {
                        s += *xg * iv[f][g];
                    }
                    *o = s;
                }
            });
            return;
        }
        let mut tmp = [ZERO; 3];
        for m in 0..nk {
            let inv = &self.inv[m];
            for (f, t) in tmp.iter_mut().enumerate().take(nf) {
                let mut s = ZERO;
                for g in 0..nf {
                    s += v[g * nk + m] * inv[f][g];
                }
                *t = s;
            }
            for f in 0..nf {
                v[f * nk + m] = tmp[f];
            }
        }
    }

    /// N(y) and L y of the current state (the first ARK stage), unless already current.
    fn ensure_first_stage(&mut self) {
        if self.n1_valid {
            return;
        }
        let mut n0 = std::mem::take(&mut self.nst[0]);
        self.disc.explicit(&self.y, &mut n0);
        self.nst[0] = n0;
        self.bound = self.disc.max_dt();
        let mut l0 = std::mem::take(&mut self.lst[0]);
        self.implicit(&self.y, &mut l0);
        self.lst[0] = l0;
        self.n1_valid = true;
    }

    /// One ARK4(3)6L[2]SA attempt of size h into `ynew`/`yerr`. Returns the error norm.
    fn attempt_ark(&mut self, h: f64) -> f64 {
        self.ensure_inv(1.0, h * GAMMA);
        self.ensure_first_stage();
        let size = self.y.len();
        for i in 1..S {
            let mut ys = std::mem::take(&mut self.ystage);
            ys.copy_from_slice(&self.y);
            if size >= PAR_MIN {
                let (nst, lst) = (&self.nst, &self.lst);
                ys.par_chunks_mut(CHUNK).enumerate().for_each(|(c, ch)| {
                    let off = c * CHUNK;
                    for j in 0..i {
                        let (ae, ai) = (h * AE[i][j], h * AI[i][j]);
                        let (nj, lj) = (&nst[j][off..], &lst[j][off..]);
                        for (k, y) in ch.iter_mut().enumerate() {
                            *y += nj[k] * ae + lj[k] * ai;
                        }
                    }
                });
            } else {
                for j in 0..i {
                    let (ae, ai) = (h * AE[i][j], h * AI[i][j]);
                    let (nj, lj) = (&self.nst[j], &self.lst[j]);
                    for q in 0..size {
                        ys[q] += nj[q] * ae + lj[q] * ai;
                    }
                }
            }
            self.solve_in_place(&mut ys);
            let mut li = std::mem::take(&mut self.lst[i]);
            self.implicit(&ys, &mut li);
            self.lst[i] = li;
            let mut ni = std::mem::take(&mut self.nst[i]);
            self.disc.explicit(&ys, &mut ni);
            self.nst[i] = ni;
            self.ystage = ys;
        }
        self.ynew.copy_from_slice(&self.y);
        self.yerr.fill(ZERO);
        if size >= PAR_MIN {
            let (nst, lst) = (&self.nst, &self.lst);
            self.ynew
                .par_chunks_mut(CHUNK)
                .zip(self.yerr.par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(c, (yn, ye))| {
                    let off = c * CHUNK;
                    for j in 0..S {
                        let (b, e) = (h * B[j], h * (B[j] - BHAT[j]));
                        let (nj, lj) = (&nst[j][off..], &lst[j][off..]);
                        for k in 0..yn.len() {
                            let f = nj[k] + lj[k];
                            yn[k] += f * b;
                            ye[k] += f * e;
                        }
                    }
                });
        } else {
            for j in 0..S {
                let (b, e) = (h * B[j], h * (B[j] - BHAT[j]));
                let (nj, lj) = (&self.nst[j], &self.lst[j]);
                for q in 0..size {
                    let f = nj[q] + lj[q];
                    self.ynew[q] += f * b;
                    self.yerr[q] += f * e;
                }
            }
        }
        match self.cfg.tol {
            Some(tol) => self.error_norm(tol),
            None => 0.0,
        }
    }

    fn rms(&self, c: &[C]) -> f64 {
        let s: f64 = c
            .iter()
            .enumerate()
            .map(|(m, z)| self.disc.weight(m) * z.norm_sqr())
            .sum();
        s.sqrt()
    }

    fn error_norm(&self, tol: f64) -> f64 {
        let nk = self.nk;
        let mut worst: f64 = 0.0;
        for f in 0..self.nf {
            let e = self.rms(&self.yerr[f * nk..(f + 1) * nk]);
            let y = self.rms(&self.ynew[f * nk..(f + 1) * nk]);
            let r = e / (tol * (1.0 + y));
            if !r.is_finite() {
                return f64::NAN;
            }
            worst = worst.max(r);
        }
        worst
    }

    /// N(y) of the current state for SBDF2 (and the step bound it implies).
    fn sbdf_explicit(&mut self) {
        let mut nc = std::mem::take(&mut self.n_cur);
        self.disc.explicit(&self.y, &mut nc);
        self.n_cur = nc;
        self.bound = self.disc.max_dt();
    }

    fn attempt_sbdf(&mut self, h: f64) {
        let size = self.y.len();
        match self.h_prev {
            None => {
                self.ensure_inv(1.0, h);
                for q in 0..size {
                    self.ynew[q] = self.y[q] + self.n_cur[q] * h;
                }
            }
            Some(hp) => {
                let w = h / hp;
                let a0 = (1.0 + 2.0 * w) / (1.0 + w);
                let a1 = 1.0 + w;
                let a2 = w * w / (1.0 + w);
                self.ensure_inv(a0, h);
                for q in 0..size {
                    self.ynew[q] = self.y[q] * a1 - self.y_prev[q] * a2
                        + (self.n_cur[q] * (1.0 + w) - self.n_prev[q] * w) * h;
                }
            }
        }
        let mut yn = std::mem::take(&mut self.ynew);
        self.solve_in_place(&mut yn);
        self.ynew = yn;
    }

    fn ynew_finite(&self) -> bool {
        self.ynew
            .iter()
            .all(|z| z.re.is_finite() && z.im.is_finite())
    }

    fn non_finite_error(&mut self, t: f64) -> StepError {
        let nk = self.nk;
        let names = self.disc.model().field_names();
        let mut u = std::mem::take(&mut self.grid_buf);
        for f in 0..self.nf {
            let c = self.ynew[f * nk..(f + 1) * nk].to_vec();
            if c.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
                continue;
            }
            self.disc.to_grid(&c, &mut u);
            let mut j = u.iter().position(|v| !v.is_finite()).unwrap_or(0);
            if u.iter().all(|v| !v.is_finite()) {
                // the transform spread the bad value everywhere: point at the extreme of the
                // last good state instead, where the run was going bad
                let good = self.y[f * nk..(f + 1) * nk].to_vec();
                self.disc.to_grid(&good, &mut u);
                let mean = u.iter().sum::<f64>() / u.len().max(1) as f64;
                j = u
                    .iter()
                    .enumerate()
                    .max_by(|a, b| (a.1 - mean).abs().total_cmp(&(b.1 - mean).abs()))
                    .map_or(0, |(i, _)| i);
            }
            self.grid_buf = u;
            return StepError::NonFinite {
                t,
                x: self.disc.x().get(j).copied().unwrap_or(f64::NAN),
                field: names[f],
            };
        }
        self.grid_buf = u;
        StepError::NonFinite {
            t,
            x: f64::NAN,
            field: names[0],
        }
    }

    fn accept(&mut self, t_new: f64) {
        std::mem::swap(&mut self.y, &mut self.ynew);
        self.disc.project(&mut self.y);
        self.t = t_new;
        self.n1_valid = false;
        self.stats.accepted += 1;
    }

    /// Step size for a fixed-step scheme, clipped so the step lands on `t_stop` and capped by
    /// the discretisation's bound (then it is no longer fixed: the cap is reported in `dt`).
    fn fixed_h(&self, t_stop: f64) -> (f64, bool) {
        let remaining = t_stop - self.t;
        let dt = self.cfg.dt.min(self.bound);
        if remaining <= dt * (1.0 + 1e-9) {
            (remaining, true)
        } else {
            (dt, false)
        }
    }

    fn step_adaptive(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let t0 = self.t;
        let mut rejected = 0;
        loop {
            let remaining = t_stop - t0;
            // evaluate N(y) first so that the discretisation's step bound is current
            self.ensure_first_stage();
            let mut h = self.h.min(self.cfg.dt_max).min(self.bound);
            let clipped = h >= remaining * (1.0 - 1e-12);
            if clipped {
                h = remaining;
            }
            let err = self.attempt_ark(h);
            let finite = err.is_finite() && self.ynew_finite();
            let admissible = finite && self.disc.admissible(&self.y, &self.ynew);
            if admissible && err <= 1.0 {
                let factor = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.7 / 4.0) * self.err_prev.powf(0.4 / 4.0)).clamp(0.2, 5.0)
                };
                self.err_prev = err.max(1e-4);
                let proposal = h * factor;
                self.h = if clipped && err < 0.5 {
                    self.h.max(proposal)
                } else {
                    proposal
                };
                self.accept(if clipped { t_stop } else { t0 + h });
                self.stats.rejected += rejected;
                return Ok(StepReport {
                    t: self.t,
                    dt: h,
                    rejected,
                });
            }
            rejected += 1;
            let factor = if admissible {
                (0.9 * err.powf(-0.25)).clamp(0.2, 0.9)
            } else if finite {
                0.5
            } else {
                0.25
            };
            self.h = h * factor;
            if self.h < self.cfg.dt_min || rejected > 60 {
                self.stats.rejected += rejected;
                return Err(if finite {
                    StepError::StepSizeTooSmall { t: t0, dt: self.h }
                } else {
                    self.non_finite_error(t0 + h)
                });
            }
        }
    }

    /// A fixed-step attempt with retries: a non-admissible step (positivity) is halved.
    fn step_fixed(&mut self, t_stop: f64, ark: bool) -> Result<StepReport, StepError> {
        let t0 = self.t;
        // the step bound (CFL) comes from the current state
        if ark {
            self.ensure_first_stage();
        } else {
            self.sbdf_explicit();
        }
        let (mut h, mut clipped) = self.fixed_h(t_stop);
        let mut rejected = 0;
        loop {
            if ark {
                self.attempt_ark(h);
            } else {
                self.attempt_sbdf(h);
            }
            if !self.ynew_finite() {
                return Err(self.non_finite_error(t0 + h));
            }
            if self.disc.admissible(&self.y, &self.ynew) {
                break;
            }
            rejected += 1;
            h *= 0.5;
            clipped = false;
            if h < self.cfg.dt_min || rejected > 60 {
                self.stats.rejected += rejected;
                return Err(StepError::StepSizeTooSmall { t: t0, dt: h });
            }
        }
        let t_new = if clipped { t_stop } else { t0 + h };
        if ark {
            self.accept(t_new);
        } else {
            std::mem::swap(&mut self.y_prev, &mut self.y);
            std::mem::swap(&mut self.n_prev, &mut self.n_cur);
            // y_prev now holds the old state; move ynew into y
            std::mem::swap(&mut self.y, &mut self.ynew);
            self.disc.project(&mut self.y);
            self.t = t_new;
            self.h_prev = Some(h);
            self.stats.accepted += 1;
        }
        self.stats.rejected += rejected;
        Ok(StepReport {
            t: self.t,
            dt: h,
            rejected,
        })
    }
}

impl<D: Discretization> Stepper for ImexStepper<D> {
    fn t(&self) -> f64 {
        self.t
    }

    fn dt(&self) -> f64 {
        self.h
    }

    fn x(&self) -> &[f64] {
        self.disc.x()
    }

    fn model(&self) -> &dyn Model {
        self.disc.model()
    }

    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let result = match (self.cfg.scheme, self.cfg.tol) {
            (Scheme::Ark4, Some(_)) => self.step_adaptive(t_stop),
            (Scheme::Ark4, None) => self.step_fixed(t_stop, true),
            (Scheme::Sbdf2, _) => self.step_fixed(t_stop, false),
        };
        self.stats.rhs_evals = self.evals_base + self.disc.evals();
        result
    }

    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        let (nf, nk) = (self.nf, self.nk);
        out.resize_with(nf, Vec::new);
        for (f, o) in out.iter_mut().enumerate() {
            self.disc.to_grid(&self.y[f * nk..(f + 1) * nk], o);
        }
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn integrals(&self) -> Vec<f64> {
        (0..self.nf)
            .map(|f| self.y[f * self.nk].re * self.disc.length())
            .collect()
    }

    fn tail_fraction(&self, f: usize) -> Option<f64> {
        if f < self.nf {
            self.disc.tail_fraction(&self.y, f)
        } else {
            None
        }
    }

    fn grid2d(&self) -> Option<(&[f64], &[f64])> {
        self.disc.grid2d()
    }

    fn save_state(&self) -> StepperState {
        let flat = |c: &[C]| c.iter().flat_map(|z| [z.re, z.im]).collect::<Vec<f64>>();
        let mut arrays = vec![("y".to_string(), flat(&self.y))];
        // SBDF2's previous state and explicit term (the step before this one)
        if self.h_prev.is_some() {
            arrays.push(("y_prev".into(), flat(&self.y_prev)));
            arrays.push(("n_prev".into(), flat(&self.n_prev)));
        }
        StepperState {
            kind: "imex".into(),
            scalars: vec![
                ("t".into(), self.t),
                ("h".into(), self.h),
                ("err_prev".into(), self.err_prev),
                ("h_prev".into(), self.h_prev.unwrap_or(f64::NAN)),
                ("accepted".into(), self.stats.accepted as f64),
                ("rejected".into(), self.stats.rejected as f64),
                ("rhs_evals".into(), self.stats.rhs_evals as f64),
                ("n_fields".into(), self.nf as f64),
                ("nk".into(), self.nk as f64),
            ],
            arrays,
        }
    }

    fn load_state(&mut self, s: &StepperState) -> Result<(), StateError> {
        if s.kind != "imex" {
            return Err(StateError(format!(
                "the state was written by a `{}` stepper, this one is `imex`",
                s.kind
            )));
        }
        let (nf, nk) = (s.scalar("n_fields")?, s.scalar("nk")?);
        if nf != self.nf as f64 || nk != self.nk as f64 {
            return Err(StateError(format!(
                "the state has {nf} fields × {nk} coefficients, this stepper {} × {}",
                self.nf, self.nk
            )));
        }
        let size = self.y.len();
        let unflat = |a: &[f64], out: &mut [C]| {
            for (z, p) in out.iter_mut().zip(a.chunks_exact(2)) {
                *z = C::new(p[0], p[1]);
            }
        };
        let count = |v: f64, name: &str| {
            if v >= 0.0 && v.fract() == 0.0 && v < 2f64.powi(53) {
                Ok(v as usize)
            } else {
                Err(StateError(format!("`{name}` = {v} is not a count")))
            }
        };
        let (t, h, err_prev) = (s.scalar("t")?, s.scalar("h")?, s.scalar("err_prev")?);
        if !(t.is_finite() && h.is_finite() && h > 0.0 && err_prev.is_finite()) {
            return Err(StateError(format!(
                "t = {t}, h = {h}, err_prev = {err_prev} must be finite (h > 0)"
            )));
        }
        let h_prev = s.scalar("h_prev")?;
        let y = s.array("y", 2 * size)?;
        if y.iter().any(|v| !v.is_finite()) {
            return Err(StateError("the saved state is not finite".into()));
        }
        let stats = StepStats {
            accepted: count(s.scalar("accepted")?, "accepted")?,
            rejected: count(s.scalar("rejected")?, "rejected")?,
            rhs_evals: count(s.scalar("rhs_evals")?, "rhs_evals")?,
        };
        if h_prev.is_finite() {
            unflat(s.array("y_prev", 2 * size)?, &mut self.y_prev);
            unflat(s.array("n_prev", 2 * size)?, &mut self.n_prev);
            self.h_prev = Some(h_prev);
        } else {
            self.h_prev = None;
        }
        unflat(y, &mut self.y);
        self.t = t;
        self.h = h;
        self.err_prev = err_prev;
        self.n1_valid = false;
        self.stats = stats;
        self.evals_base = stats.rhs_evals - self.disc.evals().min(stats.rhs_evals);
        Ok(())
    }
}

/// Implements [`Stepper`] for a wrapper type by delegating to its `ImexStepper` field.
#[macro_export]
macro_rules! delegate_stepper {
    ($ty:ty, $field:ident) => {
        impl stresslet_model::Stepper for $ty {
            fn t(&self) -> f64 {
                self.$field.t()
            }
            fn dt(&self) -> f64 {
                self.$field.dt()
            }
            fn x(&self) -> &[f64] {
                self.$field.x()
            }
            fn model(&self) -> &dyn stresslet_model::Model {
                self.$field.model()
            }
            fn step(
                &mut self,
                t_stop: f64,
            ) -> Result<stresslet_model::StepReport, stresslet_model::StepError> {
                self.$field.step(t_stop)
            }
            fn fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
                self.$field.fields_into(out);
            }
            fn stats(&self) -> stresslet_model::StepStats {
                self.$field.stats()
            }
            fn integrals(&self) -> Vec<f64> {
                self.$field.integrals()
            }
            fn tail_fraction(&self, f: usize) -> Option<f64> {
                self.$field.tail_fraction(f)
            }
            fn save_state(&self) -> stresslet_model::StepperState {
                self.$field.save_state()
            }
            fn grid2d(&self) -> Option<(&[f64], &[f64])> {
                self.$field.grid2d()
            }
            fn load_state(
                &mut self,
                state: &stresslet_model::StepperState,
            ) -> Result<(), stresslet_model::StateError> {
                self.$field.load_state(state)
            }
        }
    };
}
