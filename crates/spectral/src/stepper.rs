//! The pseudo-spectral discretisation and its stepper (time schemes from `stresslet-imex`).

use crate::grid::Grid;
use crate::rhs::Rhs;
use num_complex::Complex64 as C;
use std::sync::Arc;
pub use stresslet_imex::Scheme;
use stresslet_imex::{
    initial_field, Block, Component, Discretization, ImexStepper, Mirror, TimeConfig,
};
use stresslet_model::{Domain, Model, Stepper};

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
        }
    }
}

impl SpectralConfig {
    /// Bytes a stepper with these settings allocates for a model of `n_fields` fields (an
    /// upper estimate): the IMEX state copies, the per-mode operator, and the padded product
    /// grids of the right-hand side.
    pub fn memory_estimate(&self, n_fields: usize) -> f64 {
        let ng = if self.walls { 2 * self.n } else { self.n };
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
        self.rhs.grid.inverse(c, &mut self.full);
        out.clear();
        out.extend_from_slice(&self.full[..self.out_grid.len()]);
    }
    fn project(&self, y: &mut [C]) {
        if let Some(m) = &self.mirror {
            m.project(y, self.rhs.nk);
        }
    }
    fn tail_fraction(&self, y: &[C], f: usize) -> Option<f64> {
        let nk = self.rhs.nk;
        let c = &y[f * nk..(f + 1) * nk];
        let nact = self.rhs.grid.n / 2;
        let e: Vec<f64> = c[1..nact].iter().map(|z| z.norm_sqr()).collect();
        let total: f64 = e.iter().sum();
        if total == 0.0 {
            return Some(0.0);
        }
        let cut = (2 * e.len()) / 3;
        Some(e[cut..].iter().sum::<f64>() / total)
    }
}

/// Pseudo-spectral stepper for a 1D [`Model`]: periodic on `j L/n`, or with closed walls at
/// the cell centres `(j + ½) L/n` (mirror construction).
pub struct SpectralStepper {
    inner: ImexStepper<Pseudospectral>,
    cfg: SpectralConfig,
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
            let u = initial_field(initial, f, name, &grid.x[..cfg.n])?;
            // with walls every field (ε, densities) is mirror-even: u(2L − x) = u(x)
            Mirror::extend(u, &mut ext);
            grid.forward(&ext, &mut y[f * nk..(f + 1) * nk]);
        }
        let x_out = grid.x[..cfg.n].to_vec();
        let mirror = cfg.walls.then(|| {
            Mirror::new(
                grid.k
                    .iter()
                    .map(|&k| C::from_polar(1.0, -k * off))
                    .collect(),
            )
        });
        let domain = Domain::line(cfg.l, cfg.n, cfg.walls);
        let components = names
            .iter()
            .map(|name| Component { name, len: nk })
            .collect();
        let disc = Pseudospectral {
            rhs: Rhs::new(model, grid),
            components,
            out_grid: stresslet_model::Grid::new(domain, vec![x_out]),
            mirror,
            full: vec![],
        };
        Ok(SpectralStepper {
            inner: ImexStepper::new(disc, cfg.time, y),
            cfg,
        })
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

stresslet_imex::delegate_stepper!(SpectralStepper, inner);
