//! The pseudo-spectral discretisation and its stepper (time schemes from `stresslet-imex`).

use crate::grid::Grid;
use crate::rhs::Rhs;
use num_complex::Complex64 as C;
use std::sync::Arc;
pub use stresslet_imex::Scheme;
use stresslet_imex::{
    initial_field, levels, refined_state, split_refined, Block, Component, Discretization,
    ImexStepper, Mirror, TimeConfig, Turnover,
};
use stresslet_model::{
    Domain, Model, StateError, StepError, StepReport, StepStats, Stepper, StepperState,
};

const ZERO: C = C::new(0.0, 0.0);

/// Numerical settings of a spectral run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralConfig {
    /// Grid points (even, ≥ 8).
    pub n: usize,
    /// Domain length.
    pub l: f64,
    /// Padding factor for products (1 = none, 1.5, 2 = cubic terms exact).
    pub dealias: f64,
    /// Time settings.
    pub time: TimeConfig,
    /// Closed walls at x = 0 and x = L (v = 0, no flux): solved as the mirror-even extension
    /// on a periodic box of length 2L with 2n points at the cell centres `(j + ½) L/n`
    /// (docs/model.md, M4). Otherwise periodic on `j L/n`.
    pub walls: bool,
    /// Adaptive resolution: the working grid doubles whenever a field's spectral tail
    /// exceeds the threshold (see [`Refinement`]); `None` keeps `n` fixed.
    pub refine: Option<Refinement>,
}

/// When and how far a spectral run refines its own grid: after an accepted step in which the
/// spectral tail of any field (the fraction of its energy in the top third of the modes) exceeds
/// `tail`, the state is prolonged exactly (zero-padding in Fourier space) onto twice the points,
/// up to `n_max`. Snapshots stay on the run's starting grid (the refined series sampled there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refinement {
    /// Most points the working grid may reach (the starting `n` times a power of two).
    pub n_max: usize,
    /// Tail fraction that triggers a doubling.
    pub tail: f64,
}

impl SpectralConfig {
    /// Settings with the defaults a scene would get: de-aliasing factor 2, `dt_min = 1e-12`,
    /// `dt_max = 1`.
    pub fn new(n: usize, l: f64, scheme: Scheme, dt: f64, tol: Option<f64>) -> Self {
        SpectralConfig {
            n,
            l,
            dealias: 2.0,
            time: TimeConfig::new(scheme, dt, tol),
            walls: false,
            refine: None,
        }
    }
}

impl SpectralConfig {
    /// Bytes a stepper with these settings allocates for a model of `n_fields` fields (an
    /// upper estimate): the IMEX state copies, the per-mode operator, and the padded product
    /// grids of the right-hand side.
    pub fn memory_estimate(&self, n_fields: usize) -> f64 {
        // an adaptive run ends at its largest grid
        let n = self.refine.map_or(self.n, |r| r.n_max.max(self.n));
        let ng = if self.walls { 2 * n } else { n };
        let nk = ng / 2 + 1;
        let nf = n_fields as f64;
        let state = stresslet_imex::memory_bytes(n_fields * nk);
        let operator = 3.0 * nf * nf * nk as f64 * 8.0;
        // fields, stress, velocity, work, sources on the padded grid; its spectra
        let fine = ng as f64 * self.dealias.max(1.0);
        let grids = (2.0 * nf + 3.0) * fine * 8.0 + 3.0 * (fine / 2.0 + 1.0) * 16.0;
        state + operator + grids + 2.0 * ng as f64 * 8.0
    }
}

/// Errors building a stepper: the initial fields do not fit the grid.
pub type SpectralError = stresslet_imex::InitialError;

/// The pseudo-spectral discretisation (periodic, or mirror-even on a doubled box for walls).
pub struct Pseudospectral {
    rhs: Rhs,
    components: Vec<Component>,
    out_grid: stresslet_model::Grid,
    /// e^{−i k_m x_0}: with walls, a mirror-even field has real `c_m e^{−i k_m x_0}`
    mirror: Option<Mirror>,
    full: Vec<f64>,
    /// the output transform's buffers (its input's copy, its scratch)
    inverse_buf: (Vec<C>, Vec<C>),
}

impl Discretization for Pseudospectral {
    fn model(&self) -> &dyn Model {
        &*self.rhs.model
    }
    fn components(&self) -> &[Component] {
        &self.components
    }
    fn blocks(&self) -> Vec<Block> {
        vec![Block::from_rows((0..self.rhs.nf).collect(), &self.rhs.lin)]
    }
    fn rhs(&mut self, y: &[C], out: &mut [C]) {
        self.rhs.rhs(y, out);
    }
    fn evals(&self) -> usize {
        self.rhs.evals
    }
    fn weight(&self, _c: usize, m: usize) -> f64 {
        let nact = self.rhs.grid.n / 2;
        match m {
            0 => 1.0,
            m if m < nact => 2.0,
            _ => 0.0,
        }
    }
    fn grid(&self) -> &stresslet_model::Grid {
        &self.out_grid
    }
    fn to_grid(&mut self, c: &[C], out: &mut Vec<f64>) {
        self.full.resize(self.rhs.grid.n, 0.0);
        let (copy, scratch) = &mut self.inverse_buf;
        self.rhs.grid.inverse_with(c, &mut self.full, copy, scratch);
        out.clear();
        out.extend_from_slice(&self.full[..self.out_grid.len()]);
    }
    fn project(&self, y: &mut [C]) {
        if let Some(m) = &self.mirror {
            m.project(y, self.rhs.nk);
        }
    }
    fn tail_fraction(&self, y: &[C], f: usize) -> Option<f64> {
        let (tail, total, _) = self.tail_parts(y, f);
        Some(if total == 0.0 { 0.0 } else { tail / total })
    }
    fn turnover_flow(&mut self, y: &mut [C], h: f64) -> bool {
        self.rhs.turnover_flow(y, h)
    }
    fn transforms(&self) -> usize {
        self.rhs.transforms()
    }
}

impl Pseudospectral {
    /// Field `f`'s spectral energy in the top third of the active modes, in all active modes
    /// but the mean, and its mean.
    fn tail_parts(&self, y: &[C], f: usize) -> (f64, f64, f64) {
        let nk = self.rhs.nk;
        let c = &y[f * nk..(f + 1) * nk];
        let nact = self.rhs.grid.n / 2;
        let cut = 1 + (2 * (nact - 1)) / 3;
        let (mut tail, mut total) = (0.0, 0.0);
        for (m, z) in c.iter().enumerate().take(nact).skip(1) {
            let e = z.norm_sqr();
            total += e;
            if m >= cut {
                tail += e;
            }
        }
        (tail, total, c[0].re)
    }
}

/// The Fourier grid of `n` points of a line (the doubled box with walls), and its offset.
fn fourier_grid(cfg: &SpectralConfig, n: usize) -> Grid {
    if cfg.walls {
        Grid::with_offset(2 * n, 2.0 * cfg.l, cfg.dealias, 0.5 * cfg.l / n as f64)
    } else {
        Grid::with_offset(n, cfg.l, cfg.dealias, 0.0)
    }
}

/// The discretisation on `n` points.
fn discretization(model: Arc<dyn Model>, cfg: &SpectralConfig, n: usize) -> Pseudospectral {
    let grid = fourier_grid(cfg, n);
    let off = grid.x[0];
    let nk = grid.nk();
    let x_out = grid.x[..n].to_vec();
    let mirror = cfg.walls.then(|| {
        Mirror::new(
            grid.k
                .iter()
                .map(|&k| C::from_polar(1.0, -k * off))
                .collect(),
        )
    });
    let domain = Domain::line(cfg.l, n, cfg.walls);
    let components = model
        .field_names()
        .iter()
        .map(|name| Component { name, len: nk })
        .collect();
    let split = cfg.time.turnover == Turnover::Split;
    Pseudospectral {
        rhs: Rhs::new(model, grid, split),
        components,
        out_grid: stresslet_model::Grid::new(domain, vec![x_out]),
        mirror,
        full: vec![],
        inverse_buf: (vec![], vec![]),
    }
}

/// Pseudo-spectral stepper for a 1D [`Model`]: periodic on `j L/n`, or with closed walls at
/// the cell centres `(j + ½) L/n` (mirror construction).
pub struct SpectralStepper {
    inner: ImexStepper<Pseudospectral>,
    cfg: SpectralConfig,
    /// the starting grid, which snapshots stay on
    out_grid: stresslet_model::Grid,
    /// doublings of the working grid so far
    level: u32,
    /// scratch of the output sampling
    sample: Vec<C>,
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
        let disc = discretization(model, &cfg, cfg.n);
        let grid = &disc.rhs.grid;
        let names = disc.rhs.model.field_names();
        let nk = grid.nk();
        let mut y = vec![ZERO; names.len() * nk];
        let mut ext = vec![0.0; grid.n];
        for (f, name) in names.iter().enumerate() {
            let u = initial_field(initial, f, name, &grid.x[..cfg.n])?;
            // with walls every field (ε, densities) is mirror-even: u(2L − x) = u(x)
            Mirror::extend(u, &mut ext);
            grid.forward(&ext, &mut y[f * nk..(f + 1) * nk]);
        }
        let out_grid = disc.out_grid.clone();
        Ok(SpectralStepper {
            inner: ImexStepper::new(disc, cfg.time, y),
            cfg,
            out_grid,
            level: 0,
            sample: vec![],
        })
    }

    /// One evaluation of the right-hand side at the current state into `out`, and the padded
    /// transforms it took (for the FFT-bound bench).
    pub fn evaluate_rhs(&mut self, out: &mut Vec<C>) -> usize {
        self.inner.evaluate_rhs(out)
    }

    /// Padded-grid transforms the working discretisation has done so far.
    pub fn transforms(&self) -> usize {
        self.inner.transforms()
    }

    /// Points of the working grid (the starting `n` times 2^refinements).
    pub fn working_n(&self) -> usize {
        self.cfg.n << self.level
    }

    /// Whether any field's spectral tail exceeds `tail`. Fields whose variation is below 1e-8
    /// of their scale (an unperturbed density carries round-off only) do not count.
    fn needs_refinement(&self, tail: f64) -> bool {
        let y = self.inner.state();
        (0..self.inner.disc.rhs.nf).any(|f| {
            let (t, total, mean) = self.inner.disc.tail_parts(y, f);
            let floor = (1e-8 * mean.abs().max(1.0)).powi(2);
            t > tail * total.max(floor)
        })
    }

    /// Moves the run onto the grid of `cfg.n << level` points, prolonging the state exactly
    /// (zero-padding in Fourier space; with walls the coefficients are re-phased to the new
    /// cell centres).
    fn set_level(&mut self, level: u32) {
        let n_new = self.cfg.n << level;
        let model = Arc::clone(&self.inner.disc.rhs.model);
        let disc = discretization(model, &self.cfg, n_new);
        let (old, new) = (&self.inner.disc.rhs.grid, &disc.rhs.grid);
        let (nk_old, nk_new) = (old.nk(), new.nk());
        let shift = new.x[0] - old.x[0];
        let active = (old.n / 2).min(new.n / 2);
        let y = self.inner.state();
        let nf = self.inner.disc.rhs.nf;
        let mut fine = vec![ZERO; nf * nk_new];
        for f in 0..nf {
            for m in 0..active {
                fine[f * nk_new + m] = y[f * nk_old + m] * C::from_polar(1.0, old.k[m] * shift);
            }
        }
        self.inner.rebuild(disc, fine);
        self.level = level;
    }

    /// The configuration.
    pub fn config(&self) -> &SpectralConfig {
        &self.cfg
    }

    /// The Fourier grid (the doubled box when there are walls).
    pub fn fourier_grid(&self) -> &Grid {
        &self.inner.disc.rhs.grid
    }

    /// Fourier coefficients of field `f` (`c_m = FFT(u)/N`, m = 0..=N/2).
    pub fn coefficients(&self, f: usize) -> &[C] {
        self.inner.coefficients(f)
    }

    /// Sets the time (used when continuing from a snapshot).
    pub fn set_time(&mut self, t: f64) {
        self.inner.set_time(t);
    }

    /// Values of field `f` at arbitrary points: the Fourier series evaluated exactly (with
    /// walls, the mirror-even series on the doubled box).
    pub fn values_at(&self, f: usize, xs: &[f64]) -> Vec<f64> {
        let g = self.fourier_grid();
        let c = self.coefficients(f);
        let x0 = g.x[0];
        xs.iter()
            .map(|&x| {
                let mut s = c[0].re;
                for m in 1..g.n / 2 {
                    s += 2.0 * (c[m] * C::from_polar(1.0, g.k[m] * (x - x0))).re;
                }
                s
            })
            .collect()
    }

    /// Fraction of the spectral energy of field `f` in the top third of the modes (a
    /// resolution indicator: small when the field is resolved).
    pub fn tail_energy_fraction(&self, f: usize) -> f64 {
        self.inner.tail_fraction(f).unwrap_or(0.0)
    }
}

impl Stepper for SpectralStepper {
    fn t(&self) -> f64 {
        self.inner.t()
    }
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    fn grid(&self) -> &stresslet_model::Grid {
        self.inner.grid()
    }
    fn model(&self) -> &dyn Model {
        self.inner.model()
    }
    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let rep = self.inner.step(t_stop)?;
        if let Some(r) = self.cfg.refine {
            if self.working_n() * 2 <= r.n_max && self.needs_refinement(r.tail) {
                self.set_level(self.level + 1);
            }
        }
        Ok(rep)
    }
    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        self.inner.fields_into(out);
    }
    fn output_grid(&self) -> &stresslet_model::Grid {
        &self.out_grid
    }
    fn output_fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        if self.level == 0 {
            return self.inner.fields_into(out);
        }
        // the working series sampled at the starting grid's points: every 2^level-th point
        // of the working grid shifted to the starting grid's origin (exact, no interpolation
        // error)
        let nf = self.inner.disc.rhs.nf;
        let (x0_out, step) = (self.out_grid.axis(0)[0], 1usize << self.level);
        out.resize_with(nf, Vec::new);
        let mut full = std::mem::take(&mut self.inner.disc.full);
        let g = &self.inner.disc.rhs.grid;
        full.resize(g.n, 0.0);
        let shift = x0_out - g.x[0];
        for (f, o) in out.iter_mut().enumerate() {
            let c = self.inner.coefficients(f);
            self.sample.clear();
            self.sample.extend(
                c.iter()
                    .zip(&g.k)
                    .map(|(z, &k)| z * C::from_polar(1.0, k * shift)),
            );
            g.inverse(&self.sample, &mut full);
            o.clear();
            o.extend((0..self.cfg.n).map(|j| full[j * step]));
        }
        self.inner.disc.full = full;
    }
    fn refinements(&self) -> u32 {
        self.level
    }
    fn stats(&self) -> StepStats {
        self.inner.stats()
    }
    fn integrals(&self) -> Vec<f64> {
        self.inner.integrals()
    }
    fn tail_fraction(&self, f: usize) -> Option<f64> {
        self.inner.tail_fraction(f)
    }
    fn save_state(&self) -> StepperState {
        refined_state(self.level, self.inner.save_state())
    }
    fn load_state(&mut self, state: &StepperState) -> Result<(), StateError> {
        let n_max = self.cfg.refine.map_or(self.cfg.n, |r| r.n_max);
        let (level, imex) = split_refined(state, levels(self.cfg.n, n_max))?;
        if level != self.level {
            self.set_level(level);
        }
        self.inner.load_state(&imex)
    }
}
