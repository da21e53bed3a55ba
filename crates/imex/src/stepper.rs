//! The generic IMEX stepper: state, schemes, step-size control.

use crate::ark::{AE, AI, B, BHAT, GAMMA, S};
use crate::operator::{Block, Component, Operator, Parallelism, StageTerm, CHUNK};
use num_complex::Complex64 as C;
use rayon::prelude::*;
use stresslet_model::{
    Grid, Model, StateError, StepError, StepReport, StepStats, Stepper, StepperState,
};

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

/// How a stepper integrates the local turnover (the densities' binding and unbinding).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turnover {
    /// In the scheme's explicit part, its linearisation in the implicit operator (order 4 with
    /// ARK4, and the step follows the fastest local rate: about 4.3/rate at most).
    Explicit,
    /// Strang splitting, extrapolated: half a step of the exact local turnover flow, an ARK4
    /// step of the rest (transport, stress, diffusion), half a step of turnover; done with h
    /// and twice with h/2 and extrapolated to fourth order, the difference controlling the
    /// step. About three times the work of an explicit step, but the step no longer follows
    /// the local turnover rates (which reach 10⁶ in compressed puncta under exponential
    /// unbinding).
    Split,
}

impl Turnover {
    /// The scene-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Turnover::Explicit => "explicit",
            Turnover::Split => "split",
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
    /// Whether the per-coefficient loops run on rayon's threads (in fixed chunks, so the
    /// result does not depend on the thread count) or on one.
    pub parallel: Parallelism,
    /// How the local turnover is integrated (ARK4 only splits).
    pub turnover: Turnover,
}

impl TimeConfig {
    /// `scheme` from a first (or fixed) step `dt`, adaptive under `tol` when given, steps in
    /// [1e-12, 1], on one thread.
    pub fn new(scheme: Scheme, dt: f64, tol: Option<f64>) -> TimeConfig {
        TimeConfig {
            scheme,
            dt,
            tol,
            dt_min: 1e-12,
            dt_max: 1.0,
            parallel: Parallelism::Serial,
            turnover: Turnover::Explicit,
        }
    }
}

/// A spatial discretisation in the form the IMEX schemes need.
///
/// The state `y` is a list of [`Component`]s stored one after another: each field's Fourier
/// coefficients (of its grid values, scaled by 1/N, so that a field's first coefficient is its
/// mean), and any scalars the discretisation carries. The implicit part is a list of per-mode
/// [`Block`]s; the stepper forms the explicit remainder N = F − L y itself from the full
/// right-hand side F.
pub trait Discretization: Send {
    /// The model.
    fn model(&self) -> &dyn Model;
    /// The state's components.
    fn components(&self) -> &[Component];
    /// The implicit operator (read once, when the stepper is built).
    fn blocks(&self) -> Vec<Block>;
    /// The component that holds model field `f`.
    fn field_component(&self, f: usize) -> usize {
        f
    }
    /// Groups of components whose joint RMS the error controller bounds (one per model field
    /// unless a discretisation says otherwise).
    fn norm_groups(&self) -> Vec<Vec<usize>> {
        (0..self.model().n_fields()).map(|f| vec![f]).collect()
    }
    /// `out = F(y)`, the whole right-hand side.
    fn rhs(&mut self, y: &[C], out: &mut [C]);
    /// Right-hand-side evaluations so far.
    fn evals(&self) -> usize;
    /// Weight of coefficient `m` of component `c` in the RMS norm (Parseval: 1 for the mean
    /// and Nyquist, 2 otherwise; 0 for modes the discretisation keeps at zero).
    fn weight(&self, c: usize, m: usize) -> f64;
    /// The grid of the output values.
    fn grid(&self) -> &Grid;
    /// Grid values of a field from the coefficients of its component.
    fn to_grid(&mut self, c: &[C], out: &mut Vec<f64>);
    /// Projects the state onto the discretisation's symmetry (mirror-even fields with walls).
    fn project(&self, _y: &mut [C]) {}
    /// Largest step allowed from the state of the last [`Discretization::rhs`] call (an
    /// advective CFL bound); infinite when there is none.
    fn max_dt(&self) -> f64 {
        f64::INFINITY
    }
    /// Whether a new state `y_new` is acceptable after `y_old` (e.g. positivity of species
    /// densities); a refused step is retried with half the step.
    fn admissible(&mut self, _y_old: &[C], _y_new: &[C]) -> bool {
        true
    }
    /// A resolution indicator for model field `f` of state `y` (the spectral tail).
    fn tail_fraction(&self, _y: &[C], _f: usize) -> Option<f64> {
        None
    }
    /// Advances `y` by `h` under the model's local turnover alone ([`Model::turnover_flow`]
    /// on the discretisation's grid), for [`Turnover::Split`]. A discretisation built for the
    /// split leaves the turnover out of [`Discretization::rhs`] and of its blocks. Returns
    /// false when it cannot (the default).
    fn turnover_flow(&mut self, _y: &mut [C], _h: f64) -> bool {
        false
    }
    /// Real transforms (forward or inverse, of the grid the products are formed on) done so
    /// far: what a right-hand side costs in the unit that bounds it (benches divide by it).
    fn transforms(&self) -> usize {
        0
    }
}

/// What an [`ImexStepper`] saves: time, step, controller memory, counters, the state
/// (interleaved re, im) and SBDF2's history (previous step, state and explicit term).
#[derive(serde::Serialize, serde::Deserialize)]
struct ImexState {
    t: f64,
    h: f64,
    err_prev: f64,
    accepted: u64,
    rejected: u64,
    rhs_evals: u64,
    y: Vec<f64>,
    sbdf: Option<(f64, Vec<f64>, Vec<f64>)>,
}

/// Copies of the state an [`ImexStepper`] holds: the state, the explicit and implicit terms
/// of each ARK stage, a stage, the new state, its error, SBDF2's previous state and
/// explicit terms, and a split step's start and whole-step result.
pub const STATE_COPIES: usize = 1 + 2 * S + 3 + 3 + 2;

/// Bytes an [`ImexStepper`] allocates for a state of `len` coefficients (its operator's
/// matrices and inverses come on top, per block).
pub fn memory_bytes(len: usize) -> f64 {
    (STATE_COPIES * len) as f64 * std::mem::size_of::<C>() as f64
}

/// An IMEX stepper over a discretisation `D`.
pub struct ImexStepper<D: Discretization> {
    /// The discretisation.
    pub disc: D,
    cfg: TimeConfig,
    /// model fields
    nf: usize,
    op: Operator,
    norm_groups: Vec<Vec<usize>>,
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
    // SBDF2 history
    y_prev: Vec<C>,
    n_prev: Vec<C>,
    n_cur: Vec<C>,
    h_prev: Option<f64>,
    grid_buf: Vec<f64>,
    /// right-hand-side evaluations of earlier sessions of a resumed run
    evals_base: usize,
    /// a split attempt's start, and its result with one whole step
    y_split: Vec<C>,
    y_big: Vec<C>,
}

/// Chunk `off..off + yn.len()` of an ARK step's result: `yn = y + Σ_j (h b_j) f_j` and, when
/// asked, `ye = 0 + Σ_j (h (b_j − b̂_j)) f_j`, with `f_j = n_j + l_j` and the terms added in
/// stage order: the same bits as starting from a copy of `y` (and from zero) and adding stage
/// by stage, in one pass less.
fn combine_chunk(
    off: usize,
    h: f64,
    y: &[C],
    nst: &[Vec<C>],
    lst: &[Vec<C>],
    yn: &mut [C],
    mut ye: Option<&mut [C]>,
) {
    let len = yn.len();
    let y = &y[off..off + len];
    for j in 0..S {
        let (b, e) = (h * B[j], h * (B[j] - BHAT[j]));
        let (nj, lj) = (&nst[j][off..off + len], &lst[j][off..off + len]);
        match (j, ye.as_deref_mut()) {
            (0, Some(ye)) => {
                for k in 0..len {
                    let f = nj[k] + lj[k];
                    yn[k] = y[k] + f * b;
                    ye[k] = ZERO + f * e;
                }
            }
            (0, None) => {
                for k in 0..len {
                    yn[k] = y[k] + (nj[k] + lj[k]) * b;
                }
            }
            (_, Some(ye)) => {
                for k in 0..len {
                    let f = nj[k] + lj[k];
                    yn[k] += f * b;
                    ye[k] += f * e;
                }
            }
            (_, None) => {
                for k in 0..len {
                    yn[k] += (nj[k] + lj[k]) * b;
                }
            }
        }
    }
}

impl<D: Discretization> ImexStepper<D> {
    /// A stepper at time 0 from the state `y0` (the discretisation's components, one after
    /// another).
    ///
    /// # Panics
    /// If `y0` has the wrong length (the discretisation builds it).
    pub fn new(disc: D, cfg: TimeConfig, y0: Vec<C>) -> Self {
        let nf = disc.model().n_fields();
        let op = Operator::new(disc.components(), disc.blocks(), cfg.parallel);
        let size = op.size;
        assert_eq!(y0.len(), size, "ImexStepper: state length");
        let norm_groups = disc.norm_groups();
        let mut st = ImexStepper {
            h: cfg.dt,
            cfg,
            nf,
            op,
            norm_groups,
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
            y_prev: vec![ZERO; size],
            n_prev: vec![ZERO; size],
            n_cur: vec![ZERO; size],
            h_prev: None,
            grid_buf: vec![],
            evals_base: 0,
            y_split: vec![],
            y_big: vec![],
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

    /// One evaluation of the right-hand side F(y) at the current state into `out` (resized to
    /// the state's length), and the transforms it took; the state and the scheme's memory are
    /// untouched. For benches and checks that time or inspect one evaluation.
    pub fn evaluate_rhs(&mut self, out: &mut Vec<C>) -> usize {
        let before = self.disc.transforms();
        out.resize(self.y.len(), ZERO);
        self.disc.rhs(&self.y, out);
        self.disc.transforms() - before
    }

    /// Transforms the discretisation has done so far ([`Discretization::transforms`]).
    pub fn transforms(&self) -> usize {
        self.disc.transforms()
    }

    /// Coefficients of component `c`.
    pub fn component(&self, c: usize) -> &[C] {
        self.slab(&self.y, c)
    }

    /// Coefficients of model field `f`.
    pub fn coefficients(&self, f: usize) -> &[C] {
        self.component(self.disc.field_component(f))
    }

    fn slab<'a>(&self, v: &'a [C], c: usize) -> &'a [C] {
        let start = self.op.offsets[c];
        let end = self.op.offsets.get(c + 1).copied().unwrap_or(self.op.size);
        &v[start..end]
    }

    fn threaded(&self) -> bool {
        self.cfg.parallel == Parallelism::Threads
    }

    /// Sets the time (used when continuing from a snapshot).
    pub fn set_time(&mut self, t: f64) {
        self.t = t;
    }

    /// Moves the stepper onto another discretisation of the same problem (a refined grid)
    /// with the state `y` on it. Time, step size, controller memory and work counters carry
    /// over; SBDF2's history is dropped (it restarts with one SBDF1 step).
    ///
    /// # Panics
    /// If `y` does not fit `disc`.
    pub fn rebuild(&mut self, disc: D, y: Vec<C>) {
        let evals = self.evals_base + self.disc.evals();
        let mut fresh = ImexStepper::new(disc, self.cfg, y);
        fresh.t = self.t;
        fresh.h = self.h;
        fresh.err_prev = self.err_prev;
        fresh.stats = self.stats;
        fresh.evals_base = evals;
        *self = fresh;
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
        self.op.apply(y, out);
    }

    fn ensure_inv(&mut self, a: f64, h: f64) {
        self.op.prepare(a, h);
    }

    fn solve_in_place(&self, v: &mut [C]) {
        self.op.solve(v);
    }

    /// `out = N(y) = F(y) − L y`: the one place the explicit remainder is formed.
    fn explicit(disc: &mut D, op: &Operator, y: &[C], out: &mut [C]) {
        disc.rhs(y, out);
        op.subtract(y, out);
    }

    /// [`Self::explicit`] when `ly = L y` is already known (an ARK stage has just formed it):
    /// the same values without a second pass of the operator.
    fn explicit_with(disc: &mut D, y: &[C], ly: &[C], out: &mut [C]) {
        disc.rhs(y, out);
        for (o, l) in out.iter_mut().zip(ly) {
            *o -= *l;
        }
    }

    /// N(y) and L y of the current state (the first ARK stage), unless already current.
    fn ensure_first_stage(&mut self) {
        if self.n1_valid {
            return;
        }
        let mut n0 = std::mem::take(&mut self.nst[0]);
        Self::explicit(&mut self.disc, &self.op, &self.y, &mut n0);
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
        for i in 1..S {
            let mut ys = std::mem::take(&mut self.ystage);
            let mut li = std::mem::take(&mut self.lst[i]);
            {
                let terms: [StageTerm<'_>; S] = std::array::from_fn(|j| StageTerm {
                    n: &self.nst[j],
                    l: &self.lst[if j < i { j } else { 0 }],
                    ae: h * AE[i][j],
                    ai: h * AI[i][j],
                });
                // ys = (I − hγL)⁻¹ (y + Σ_j h (AE n_j + AI l_j)), li = L ys, in one pass
                self.op.stage(&self.y, &terms[..i], &mut ys, &mut li);
            }
            let mut ni = std::mem::take(&mut self.nst[i]);
            Self::explicit_with(&mut self.disc, &ys, &li, &mut ni);
            self.lst[i] = li;
            self.nst[i] = ni;
            self.ystage = ys;
        }
        // ynew = y + Σ_j h b_j (n_j + l_j), and the embedded error Σ_j h (b_j − b̂_j)(n_j + l_j)
        // only when a tolerance reads it
        let (with_err, threaded) = (self.cfg.tol.is_some(), self.threaded());
        let (nst, lst, y) = (&self.nst, &self.lst, &self.y);
        let run = |(c, (yn, ye)): (usize, (&mut [C], &mut [C]))| {
            combine_chunk(c * CHUNK, h, y, nst, lst, yn, with_err.then_some(ye));
        };
        if threaded {
            self.ynew
                .par_chunks_mut(CHUNK)
                .zip(self.yerr.par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(run);
        } else {
            self.ynew
                .chunks_mut(CHUNK)
                .zip(self.yerr.chunks_mut(CHUNK))
                .enumerate()
                .for_each(run);
        }
        match self.cfg.tol {
            Some(tol) => self.error_norm(tol),
            None => 0.0,
        }
    }

    /// Weighted sum of squares of component `c` of `v`.
    fn sum_sq(&self, v: &[C], c: usize) -> f64 {
        self.slab(v, c)
            .iter()
            .enumerate()
            .map(|(m, z)| self.disc.weight(c, m) * z.norm_sqr())
            .sum()
    }

    /// RMS of a group of components (their sums of squares added in order).
    fn rms(&self, v: &[C], group: &[usize]) -> f64 {
        let mut s = 0.0;
        for &c in group {
            s += self.sum_sq(v, c);
        }
        s.sqrt()
    }

    fn error_norm(&self, tol: f64) -> f64 {
        let mut worst: f64 = 0.0;
        for g in &self.norm_groups {
            let e = self.rms(&self.yerr, g);
            let y = self.rms(&self.ynew, g);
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
        Self::explicit(&mut self.disc, &self.op, &self.y, &mut nc);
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
        let names = self.disc.model().field_names();
        let mut u = std::mem::take(&mut self.grid_buf);
        let at = |st: &Self, j: usize| {
            let p = st.disc.grid().point(j);
            (p.first().copied().unwrap_or(f64::NAN), p.get(1).copied())
        };
        for f in 0..self.nf {
            let c = self.disc.field_component(f);
            let coefficients = self.slab(&self.ynew, c).to_vec();
            if coefficients
                .iter()
                .all(|z| z.re.is_finite() && z.im.is_finite())
            {
                continue;
            }
            self.disc.to_grid(&coefficients, &mut u);
            let mut j = u.iter().position(|v| !v.is_finite()).unwrap_or(0);
            if u.iter().all(|v| !v.is_finite()) {
                // the transform spread the bad value everywhere: point at the extreme of the
                // last good state instead, where the run was going bad
                let good = self.slab(&self.y, c).to_vec();
                self.disc.to_grid(&good, &mut u);
                let mean = u.iter().sum::<f64>() / u.len().max(1) as f64;
                j = u
                    .iter()
                    .enumerate()
                    .max_by(|a, b| (a.1 - mean).abs().total_cmp(&(b.1 - mean).abs()))
                    .map_or(0, |(i, _)| i);
            }
            self.grid_buf = u;
            let (x, y) = if j < self.disc.grid().len() {
                at(self, j)
            } else {
                (f64::NAN, None)
            };
            return StepError::NonFinite {
                t,
                x,
                y,
                field: names[f],
            };
        }
        self.grid_buf = u;
        StepError::NonFinite {
            t,
            x: f64::NAN,
            y: None,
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

    fn split(&self) -> bool {
        self.cfg.turnover == Turnover::Split
    }

    /// Under [`Turnover::Split`]: `v` advanced by `h` under the turnover alone.
    fn turnover_flow(disc: &mut D, v: &mut [C], h: f64) {
        assert!(
            disc.turnover_flow(v, h),
            "time.turnover = \"split\" on a discretisation without a turnover flow (the scene refuses it)"
        );
    }

    /// One split attempt of size `h` into `ynew`/`yerr` ([`Turnover::Split`]): Strang
    /// splitting `T(h/2) A(h) T(h/2)` of the exact turnover flow `T` around an ARK4 step `A`
    /// of the rest, once with `h` and twice with `h/2`, extrapolated (Strang is symmetric, so
    /// its error has even powers of h only: `(4 S_{h/2}² − S_h)/3` is fourth order). The error
    /// is the difference of the two, over 3 (the error of the half steps, third order per
    /// step), or an ARK step's own when larger. The state stays where the step started.
    fn attempt_split(&mut self, h: f64) -> f64 {
        self.y_split.clone_from(&self.y);
        // S_h
        Self::turnover_flow(&mut self.disc, &mut self.y, 0.5 * h);
        self.n1_valid = false;
        let mut err = self.attempt_ark(h);
        let mut finite = self.ynew_finite();
        if finite {
            Self::turnover_flow(&mut self.disc, &mut self.ynew, 0.5 * h);
            self.y_big.clone_from(&self.ynew);
            // S_{h/2} S_{h/2}: the middle turnover quarters join into one half step
            self.y.copy_from_slice(&self.y_split);
            Self::turnover_flow(&mut self.disc, &mut self.y, 0.25 * h);
            self.n1_valid = false;
            err = err.max(self.attempt_ark(0.5 * h));
            finite = self.ynew_finite();
            if finite {
                std::mem::swap(&mut self.y, &mut self.ynew);
                Self::turnover_flow(&mut self.disc, &mut self.y, 0.5 * h);
                self.n1_valid = false;
                err = err.max(self.attempt_ark(0.5 * h));
                finite = self.ynew_finite();
            }
        }
        self.y.copy_from_slice(&self.y_split);
        self.n1_valid = false;
        if !finite {
            return f64::NAN;
        }
        Self::turnover_flow(&mut self.disc, &mut self.ynew, 0.25 * h);
        for ((yn, ye), yb) in self.ynew.iter_mut().zip(&mut self.yerr).zip(&self.y_big) {
            let d = (*yn - yb) / 3.0;
            *ye = d;
            *yn += d;
        }
        match self.cfg.tol {
            Some(tol) => err.max(self.error_norm(tol)),
            None => 0.0,
        }
    }

    /// An attempt of size `h` with ARK4, split or not.
    fn attempt(&mut self, h: f64) -> f64 {
        if self.split() {
            self.attempt_split(h)
        } else {
            self.attempt_ark(h)
        }
    }

    fn step_adaptive(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let t0 = self.t;
        let mut rejected = 0;
        let mut first = true;
        loop {
            let remaining = t_stop - t0;
            // evaluate N(y) first so that the discretisation's step bound is current (a split
            // attempt evaluates it at other states; its retries keep the bound of the start)
            if first || !self.split() {
                self.ensure_first_stage();
            }
            first = false;
            let mut h = self.h.min(self.cfg.dt_max).min(self.bound);
            let clipped = h >= remaining * (1.0 - 1e-12);
            if clipped {
                h = remaining;
            }
            let err = self.attempt(h);
            let finite = err.is_finite() && self.ynew_finite();
            let admissible = finite && self.disc.admissible(&self.y, &self.ynew);
            // the error estimate scales as h^k: k = 4 for ARK4's embedded pair, 3 for split
            let k = if self.split() { 3.0 } else { 4.0 };
            if admissible && err <= 1.0 {
                let factor = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.7 / k) * self.err_prev.powf(0.4 / k)).clamp(0.2, 5.0)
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
                (0.9 * err.powf(-1.0 / k)).clamp(0.2, 0.9)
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
                self.attempt(h);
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

    fn grid(&self) -> &Grid {
        self.disc.grid()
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
        out.resize_with(self.nf, Vec::new);
        for (f, o) in out.iter_mut().enumerate() {
            let c = self.disc.field_component(f);
            let start = self.op.offsets[c];
            let end = self.op.offsets.get(c + 1).copied().unwrap_or(self.op.size);
            self.disc.to_grid(&self.y[start..end], o);
        }
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn integrals(&self) -> Vec<f64> {
        let measure = self.disc.grid().domain().measure();
        (0..self.nf)
            .map(|f| self.coefficients(f)[0].re * measure)
            .collect()
    }

    fn tail_fraction(&self, f: usize) -> Option<f64> {
        if f < self.nf {
            self.disc.tail_fraction(&self.y, f)
        } else {
            None
        }
    }

    fn save_state(&self) -> StepperState {
        let flat = |c: &[C]| c.iter().flat_map(|z| [z.re, z.im]).collect::<Vec<f64>>();
        StepperState::encode(
            "imex",
            &ImexState {
                t: self.t,
                h: self.h,
                err_prev: self.err_prev,
                accepted: self.stats.accepted as u64,
                rejected: self.stats.rejected as u64,
                rhs_evals: self.stats.rhs_evals as u64,
                y: flat(&self.y),
                // SBDF2's previous state and explicit term (the step before this one)
                sbdf: self
                    .h_prev
                    .map(|hp| (hp, flat(&self.y_prev), flat(&self.n_prev))),
            },
        )
    }

    fn load_state(&mut self, s: &StepperState) -> Result<(), StateError> {
        let st: ImexState = s.decode("imex")?;
        let size = self.y.len();
        if st.y.len() != 2 * size {
            return Err(StateError(format!(
                "the state has {} coefficients, this stepper {size} (another grid or model?)",
                st.y.len() / 2
            )));
        }
        if !(st.t.is_finite() && st.h.is_finite() && st.h > 0.0 && st.err_prev.is_finite()) {
            return Err(StateError(format!(
                "t = {}, h = {}, err_prev = {} must be finite (h > 0)",
                st.t, st.h, st.err_prev
            )));
        }
        if st.y.iter().any(|v| !v.is_finite()) {
            return Err(StateError("the saved state is not finite".into()));
        }
        let count =
            |v: u64| usize::try_from(v).map_err(|_| StateError(format!("{v}: not a count")));
        let stats = StepStats {
            accepted: count(st.accepted)?,
            rejected: count(st.rejected)?,
            rhs_evals: count(st.rhs_evals)?,
        };
        let unflat = |a: &[f64], out: &mut [C]| {
            for (z, p) in out.iter_mut().zip(a.chunks_exact(2)) {
                *z = C::new(p[0], p[1]);
            }
        };
        match &st.sbdf {
            Some((hp, yp, np)) => {
                if yp.len() != 2 * size || np.len() != 2 * size || !hp.is_finite() {
                    return Err(StateError(
                        "the SBDF2 history does not fit this stepper".into(),
                    ));
                }
                unflat(yp, &mut self.y_prev);
                unflat(np, &mut self.n_prev);
                self.h_prev = Some(*hp);
            }
            None => self.h_prev = None,
        }
        unflat(&st.y, &mut self.y);
        self.t = st.t;
        self.h = st.h;
        self.err_prev = st.err_prev;
        self.n1_valid = false;
        self.stats = stats;
        self.evals_base = stats.rhs_evals - self.disc.evals().min(stats.rhs_evals);
        Ok(())
    }
}

/// The kind of a refined stepper's state (an unrefined one saves the plain `imex` state, so
/// its checkpoints are those of a fixed-grid run).
const REFINED: &str = "imex-refined";

/// What a refined stepper's checkpoint holds: its level and the IMEX state on that grid.
#[derive(serde::Serialize, serde::Deserialize)]
struct RefinedState {
    level: u32,
    imex: Vec<u8>,
}

/// The state of a stepper whose grid has doubled `level` times, from its IMEX state.
pub fn refined_state(level: u32, imex: StepperState) -> StepperState {
    if level == 0 {
        return imex;
    }
    StepperState::encode(
        REFINED,
        &RefinedState {
            level,
            imex: imex.data,
        },
    )
}

/// The level and IMEX state of a [`refined_state`]; a plain IMEX state is level 0.
///
/// # Errors
/// [`StateError`] if the state is not one, or its level is beyond `max_level`.
pub fn split_refined(
    state: &StepperState,
    max_level: u32,
) -> Result<(u32, StepperState), StateError> {
    if state.kind != REFINED {
        return Ok((0, state.clone()));
    }
    let r: RefinedState = state.decode(REFINED)?;
    if r.level > max_level {
        return Err(StateError(format!(
            "the state was refined {} times, beyond this run's limit ({max_level}: domain.n_max)",
            r.level
        )));
    }
    Ok((
        r.level,
        StepperState {
            kind: "imex".into(),
            data: r.imex,
        },
    ))
}

/// Doublings from `n` to `n_max` points (0 when `n_max <= n`).
pub fn levels(n: usize, n_max: usize) -> u32 {
    let mut k = 0;
    while (n << (k + 1)) <= n_max && k < 30 {
        k += 1;
    }
    k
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
            fn grid(&self) -> &stresslet_model::Grid {
                self.$field.grid()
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
            fn load_state(
                &mut self,
                state: &stresslet_model::StepperState,
            ) -> Result<(), stresslet_model::StateError> {
                self.$field.load_state(state)
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step's result and its error, formed in one pass by [`combine_chunk`], are the same
    /// bits as a copy of `y` (and zeros) with the stages added one after another.
    #[test]
    fn the_one_pass_step_result_is_the_same_bits_as_adding_stage_by_stage() {
        let mut s = 3u64;
        let mut r = || crate::operator::tests::lcg(&mut s);
        let len = 1000;
        let mut v = || -> Vec<C> { (0..len).map(|_| C::new(r(), r())).collect() };
        let y = v();
        let mut nst: Vec<Vec<C>> = (0..S).map(|_| v()).collect();
        let mut lst: Vec<Vec<C>> = (0..S).map(|_| v()).collect();
        let h = 0.013;
        // at one coefficient every error term is a negative zero: added to a zeroed error it
        // stays +0, and an error started from its first term instead would be −0
        for j in 0..S {
            let z = if h * (B[j] - BHAT[j]) < 0.0 {
                0.0
            } else {
                -0.0
            };
            nst[j][7] = C::new(z, z);
            lst[j][7] = C::new(z, z);
        }
        let (mut yn, mut ye) = (y.clone(), vec![ZERO; len]);
        for j in 0..S {
            let (b, e) = (h * B[j], h * (B[j] - BHAT[j]));
            for q in 0..len {
                let f = nst[j][q] + lst[j][q];
                yn[q] += f * b;
                ye[q] += f * e;
            }
        }
        let (mut got, mut err) = (vec![ZERO; len], vec![ZERO; len]);
        for (c, (g, e)) in got.chunks_mut(300).zip(err.chunks_mut(300)).enumerate() {
            combine_chunk(c * 300, h, &y, &nst, &lst, g, Some(e));
        }
        let same = |a: &[C], b: &[C]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| x.re.to_bits() == y.re.to_bits() && x.im.to_bits() == y.im.to_bits())
        };
        assert!(same(&got, &yn), "the step's result");
        assert!(same(&err, &ye), "its error");
        let mut alone = vec![ZERO; len];
        combine_chunk(0, h, &y, &nst, &lst, &mut alone, None);
        assert!(same(&alone, &yn), "the result without the error");
    }
}
