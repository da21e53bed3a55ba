//! The spectral stepper: state, schemes, step-size control.

use crate::ark::{AE, AI, B, BHAT, GAMMA, S};
use crate::grid::Grid;
use crate::mat;
use crate::rhs::Rhs;
use num_complex::Complex64 as C;
use std::sync::Arc;
use stresslet_model::{Mat3, Model, StepError, StepReport, StepStats, Stepper};

const ZERO: C = C::new(0.0, 0.0);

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

/// Numerical settings of a spectral run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralConfig {
    /// Grid points (even, ≥ 8).
    pub n: usize,
    /// Domain length.
    pub l: f64,
    /// Padding factor for products (1 = none, 1.5, 2 = cubic terms exact).
    pub dealias: f64,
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
    /// Closed walls at x = 0 and x = L (v = 0, no flux): solved as the mirror-even extension
    /// on a periodic box of length 2L with 2n points at the cell centres `(j + ½) L/n`
    /// (MODEL.md, M4). Otherwise periodic on `j L/n`.
    pub walls: bool,
}

impl SpectralConfig {
    /// Settings with the defaults a scene would get: de-aliasing factor 2, `dt_min = 1e-12`,
    /// `dt_max = 1`.
    pub fn new(n: usize, l: f64, scheme: Scheme, dt: f64, tol: Option<f64>) -> Self {
        SpectralConfig {
            n,
            l,
            dealias: 2.0,
            scheme,
            dt,
            tol,
            dt_min: 1e-12,
            dt_max: 1.0,
            walls: false,
        }
    }
}

/// Errors building a stepper.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SpectralError {
    /// The initial fields do not match the grid.
    #[error("initial field `{field}` has {got} values, the grid has {want}")]
    InitialLength {
        /// field name
        field: &'static str,
        /// values given
        got: usize,
        /// grid points
        want: usize,
    },
    /// A value of the initial state is not finite.
    #[error("initial field `{field}` is not finite at x = {x}")]
    InitialNonFinite {
        /// field name
        field: &'static str,
        /// position
        x: f64,
    },
}

/// Pseudo-spectral stepper for a 1D [`Model`] on a periodic grid.
pub struct SpectralStepper {
    rhs: Rhs,
    cfg: SpectralConfig,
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
    err_prev: f64,
    inv: Vec<Mat3>,
    inv_key: (f64, f64),
    // SBDF2 history
    y_prev: Vec<C>,
    n_prev: Vec<C>,
    n_cur: Vec<C>,
    h_prev: Option<f64>,
    phys: Vec<f64>,
    /// output grid (the physical half with walls)
    x_out: Vec<f64>,
    /// e^{−i k_m x_0}: with walls, a mirror-even field has real `c_m e^{−i k_m x_0}`
    mirror_phase: Option<Vec<C>>,
}

impl SpectralStepper {
    /// Builds the stepper from grid values of the initial fields (`initial[f][j]`).
    ///
    /// # Errors
    /// [`SpectralError`] if the fields do not match the grid or are not finite.
    pub fn new(
        model: Arc<dyn Model>,
        cfg: SpectralConfig,
        initial: &[Vec<f64>],
    ) -> Result<Self, SpectralError> {
        let (ng, lg, off) = if cfg.walls {
            (2 * cfg.n, 2.0 * cfg.l, 0.5 * cfg.l / cfg.n as f64)
        } else {
            (cfg.n, cfg.l, 0.0)
        };
        let grid = Grid::with_offset(ng, lg, cfg.dealias, off);
        let names = model.field_names();
        let nf = model.n_fields();
        let nk = grid.nk();
        let mut y = vec![ZERO; nf * nk];
        let mut ext = vec![0.0; ng];
        for (f, name) in names.iter().enumerate() {
            let u = initial.get(f).map(Vec::as_slice).unwrap_or(&[]);
            if u.len() != cfg.n {
                return Err(SpectralError::InitialLength {
                    field: name,
                    got: u.len(),
                    want: cfg.n,
                });
            }
            if let Some(j) = u.iter().position(|v| !v.is_finite()) {
                return Err(SpectralError::InitialNonFinite {
                    field: name,
                    x: grid.x[j],
                });
            }
            // with walls every field (ε, densities) is mirror-even: u(2L − x) = u(x)
            for j in 0..ng {
                ext[j] = if j < cfg.n { u[j] } else { u[ng - 1 - j] };
            }
            grid.forward(&ext, &mut y[f * nk..(f + 1) * nk]);
        }
        let x_out = grid.x[..cfg.n].to_vec();
        let mirror_phase = cfg.walls.then(|| {
            grid.k
                .iter()
                .map(|&k| C::from_polar(1.0, -k * off))
                .collect()
        });
        let size = nf * nk;
        let rhs = Rhs::new(model, grid);
        Ok(SpectralStepper {
            h: cfg.dt,
            cfg,
            y,
            t: 0.0,
            stats: StepStats::default(),
            nst: vec![vec![ZERO; size]; S],
            lst: vec![vec![ZERO; size]; S],
            ystage: vec![ZERO; size],
            ynew: vec![ZERO; size],
            yerr: vec![ZERO; size],
            n1_valid: false,
            err_prev: 1.0,
            inv: vec![[[0.0; 3]; 3]; nk],
            inv_key: (f64::NAN, f64::NAN),
            y_prev: vec![ZERO; size],
            n_prev: vec![ZERO; size],
            n_cur: vec![ZERO; size],
            h_prev: None,
            phys: vec![0.0; rhs.grid.n],
            x_out,
            mirror_phase,
            rhs,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SpectralConfig {
        &self.cfg
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.rhs.grid
    }

    /// Fourier coefficients of field `f` (`c_m = FFT(u)/N`, m = 0..=N/2).
    pub fn coefficients(&self, f: usize) -> &[C] {
        let nk = self.rhs.nk;
        &self.y[f * nk..(f + 1) * nk]
    }

    /// Sets the time (used when continuing from a snapshot).
    pub fn set_time(&mut self, t: f64) {
        self.t = t;
    }

    /// Fraction of the spectral energy of field `f` in the top third of the modes (a
    /// resolution indicator: small when the field is resolved).
    pub fn tail_energy_fraction(&self, f: usize) -> f64 {
        let c = self.coefficients(f);
        let nact = self.rhs.grid.n / 2;
        let e: Vec<f64> = c[1..nact].iter().map(|z| z.norm_sqr()).collect();
        let total: f64 = e.iter().sum();
        if total == 0.0 {
            return 0.0;
        }
        let cut = (2 * e.len()) / 3;
        e[cut..].iter().sum::<f64>() / total
    }

    fn ensure_inv(&mut self, a: f64, h: f64) {
        if self.inv_key == (a, h) {
            return;
        }
        let nf = self.rhs.nf;
        for (m, l) in self.rhs.lin.iter().enumerate() {
            // (a I − h L) is non-singular for the dissipative M(q) of a well-posed model; a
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
        let (nk, nf) = (self.rhs.nk, self.rhs.nf);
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

    /// One ARK4(3)6L[2]SA attempt of size h into `ynew`/`yerr`. Returns the error norm.
    fn attempt_ark(&mut self, h: f64) -> f64 {
        self.ensure_inv(1.0, h * GAMMA);
        if !self.n1_valid {
            self.rhs.explicit(&self.y, &mut self.nst[0]);
            self.rhs.implicit(&self.y, &mut self.lst[0]);
            self.n1_valid = true;
        }
        let size = self.y.len();
        for i in 1..S {
            let mut ys = std::mem::take(&mut self.ystage);
            ys.copy_from_slice(&self.y);
            for j in 0..i {
                let (ae, ai) = (h * AE[i][j], h * AI[i][j]);
                let (nj, lj) = (&self.nst[j], &self.lst[j]);
                for q in 0..size {
                    ys[q] += nj[q] * ae + lj[q] * ai;
                }
            }
            self.solve_in_place(&mut ys);
            self.rhs.implicit(&ys, &mut self.lst[i]);
            self.rhs.explicit(&ys, &mut self.nst[i]);
            self.ystage = ys;
        }
        self.ynew.copy_from_slice(&self.y);
        self.yerr.fill(ZERO);
        for j in 0..S {
            let (b, e) = (h * B[j], h * (B[j] - BHAT[j]));
            let (nj, lj) = (&self.nst[j], &self.lst[j]);
            for q in 0..size {
                let f = nj[q] + lj[q];
                self.ynew[q] += f * b;
                self.yerr[q] += f * e;
            }
        }
        match self.cfg.tol {
            Some(tol) => self.error_norm(tol),
            None => 0.0,
        }
    }

    fn rms(&self, c: &[C]) -> f64 {
        let nact = self.rhs.grid.n / 2;
        let s: f64 = c[1..nact].iter().map(|z| z.norm_sqr()).sum();
        (c[0].norm_sqr() + 2.0 * s).sqrt()
    }

    fn error_norm(&self, tol: f64) -> f64 {
        let nk = self.rhs.nk;
        let mut worst: f64 = 0.0;
        for f in 0..self.rhs.nf {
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

    fn attempt_sbdf(&mut self, h: f64) {
        self.rhs.explicit(&self.y, &mut self.n_cur);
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
        let nk = self.rhs.nk;
        let names = self.rhs.model.field_names();
        for f in 0..self.rhs.nf {
            let c = self.ynew[f * nk..(f + 1) * nk].to_vec();
            if c.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
                continue;
            }
            let mut u = std::mem::take(&mut self.phys);
            self.rhs.grid.inverse(&c, &mut u);
            let mut j = u.iter().position(|v| !v.is_finite()).unwrap_or(0);
            if u.iter().all(|v| !v.is_finite()) {
                // the transform spread the bad value everywhere: point at the extreme of the
                // last good state instead, where the run was going bad
                self.rhs.grid.inverse(&self.y[f * nk..(f + 1) * nk], &mut u);
                let mean = u.iter().sum::<f64>() / u.len() as f64;
                j = u
                    .iter()
                    .enumerate()
                    .max_by(|a, b| (a.1 - mean).abs().total_cmp(&(b.1 - mean).abs()))
                    .map_or(0, |(i, _)| i);
            }
            let n = self.x_out.len();
            let j = if j >= n {
                (u.len() - 1 - j).min(n - 1)
            } else {
                j
            };
            self.phys = u;
            return StepError::NonFinite {
                t,
                x: self.x_out[j],
                field: names[f],
            };
        }
        StepError::NonFinite {
            t,
            x: f64::NAN,
            field: names[0],
        }
    }

    /// With walls, projects the state onto mirror-even fields (removes the round-off that
    /// would otherwise seed asymmetric modes).
    fn symmetrize(&mut self) {
        let Some(ph) = &self.mirror_phase else {
            return;
        };
        let nk = self.rhs.nk;
        for f in 0..self.rhs.nf {
            for (c, p) in self.y[f * nk..(f + 1) * nk].iter_mut().zip(ph) {
                let a = (*c * p).re;
                *c = C::new(a, 0.0) * p.conj();
            }
        }
    }

    fn accept(&mut self, t_new: f64) {
        std::mem::swap(&mut self.y, &mut self.ynew);
        self.symmetrize();
        self.t = t_new;
        self.n1_valid = false;
        self.stats.accepted += 1;
    }

    /// Step size for a fixed-step scheme, clipped so the step lands on `t_stop`.
    fn fixed_h(&self, t_stop: f64) -> (f64, bool) {
        let remaining = t_stop - self.t;
        if remaining <= self.cfg.dt * (1.0 + 1e-9) {
            (remaining, true)
        } else {
            (self.cfg.dt, false)
        }
    }
}

impl Stepper for SpectralStepper {
    fn t(&self) -> f64 {
        self.t
    }

    fn dt(&self) -> f64 {
        self.h
    }

    fn x(&self) -> &[f64] {
        &self.x_out
    }

    fn model(&self) -> &dyn Model {
        &*self.rhs.model
    }

    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let t0 = self.t;
        let result = match (self.cfg.scheme, self.cfg.tol) {
            (Scheme::Ark4, Some(_)) => self.step_adaptive(t_stop),
            (Scheme::Ark4, None) => {
                let (h, clipped) = self.fixed_h(t_stop);
                self.attempt_ark(h);
                if !self.ynew_finite() {
                    return Err(self.non_finite_error(t0 + h));
                }
                self.accept(if clipped { t_stop } else { t0 + h });
                Ok(StepReport {
                    t: self.t,
                    dt: h,
                    rejected: 0,
                })
            }
            (Scheme::Sbdf2, _) => {
                let (h, clipped) = self.fixed_h(t_stop);
                self.attempt_sbdf(h);
                if !self.ynew_finite() {
                    return Err(self.non_finite_error(t0 + h));
                }
                std::mem::swap(&mut self.y_prev, &mut self.y);
                std::mem::swap(&mut self.n_prev, &mut self.n_cur);
                // y_prev now holds the old state; move ynew into y
                std::mem::swap(&mut self.y, &mut self.ynew);
                self.symmetrize();
                self.t = if clipped { t_stop } else { t0 + h };
                self.h_prev = Some(h);
                self.stats.accepted += 1;
                Ok(StepReport {
                    t: self.t,
                    dt: h,
                    rejected: 0,
                })
            }
        };
        self.stats.rhs_evals = self.rhs.evals;
        result
    }

    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        let (nf, nk, n) = (self.rhs.nf, self.rhs.nk, self.rhs.grid.n);
        out.resize_with(nf, Vec::new);
        let mut full = std::mem::take(&mut self.phys);
        full.resize(n, 0.0);
        for (f, o) in out.iter_mut().enumerate() {
            self.rhs
                .grid
                .inverse(&self.y[f * nk..(f + 1) * nk], &mut full);
            o.clear();
            o.extend_from_slice(&full[..self.x_out.len()]);
        }
        self.phys = full;
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn integrals(&self) -> Vec<f64> {
        let nk = self.rhs.nk;
        (0..self.rhs.nf)
            .map(|f| self.y[f * nk].re * self.cfg.l)
            .collect()
    }

    fn tail_fraction(&self, f: usize) -> Option<f64> {
        (f < self.rhs.nf).then(|| self.tail_energy_fraction(f))
    }
}

impl SpectralStepper {
    fn step_adaptive(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let t0 = self.t;
        let mut rejected = 0;
        loop {
            let remaining = t_stop - t0;
            let mut h = self.h.min(self.cfg.dt_max);
            let clipped = h >= remaining * (1.0 - 1e-12);
            if clipped {
                h = remaining;
            }
            let err = self.attempt_ark(h);
            let finite = err.is_finite() && self.ynew_finite();
            if finite && err <= 1.0 {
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
            let factor = if finite {
                (0.9 * err.powf(-0.25)).clamp(0.2, 0.9)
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
}
