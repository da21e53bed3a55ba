//! The finite-volume discretisation.

use num_complex::Complex64 as C;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;
use stresslet_imex::{
    initial_field, mat, Block, Component, Discretization, ImexStepper, Mirror, Scheme, TimeConfig,
};
use stresslet_model::{views, views_mut, Domain, Grid, Mat3, Model};

const ZERO: C = C::new(0.0, 0.0);

/// Slope limiter of the MUSCL reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limiter {
    /// minmod: the most dissipative TVD limiter.
    Minmod,
    /// van Leer's harmonic limiter (default).
    VanLeer,
    /// monotonised central.
    Mc,
    /// first-order upwind (no reconstruction), for comparison.
    Upwind,
}

impl Limiter {
    /// The scene-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Limiter::Minmod => "minmod",
            Limiter::VanLeer => "vanleer",
            Limiter::Mc => "mc",
            Limiter::Upwind => "upwind",
        }
    }

    #[inline]
    fn slope(self, a: f64, b: f64) -> f64 {
        if a * b <= 0.0 {
            return 0.0;
        }
        match self {
            Limiter::Minmod => a.signum() * a.abs().min(b.abs()),
            Limiter::VanLeer => 2.0 * a * b / (a + b),
            Limiter::Mc => a.signum() * (2.0 * a.abs()).min(2.0 * b.abs()).min(0.5 * (a + b).abs()),
            Limiter::Upwind => 0.0,
        }
    }
}

/// Settings of a finite-volume run.
#[derive(Debug, Clone, PartialEq)]
pub struct FvConfig {
    /// Cells (even, ≥ 8).
    pub n: usize,
    /// Domain length.
    pub l: f64,
    /// Closed walls at both ends (otherwise periodic).
    pub walls: bool,
    /// Limiter.
    pub limiter: Limiter,
    /// Largest advective Courant number `max|v| Δt/Δx` (≤ 1/2 keeps species positive).
    pub cfl: f64,
    /// Time settings.
    pub time: TimeConfig,
}

impl FvConfig {
    /// Defaults: periodic, van Leer, CFL 1/2, `dt_min = 1e-12`, `dt_max = 1`.
    pub fn new(n: usize, l: f64, scheme: Scheme, dt: f64, tol: Option<f64>) -> Self {
        FvConfig {
            n,
            l,
            walls: false,
            limiter: Limiter::VanLeer,
            cfl: 0.5,
            time: TimeConfig::new(scheme, dt, tol),
        }
    }
}

impl FvConfig {
    /// Bytes a stepper with these settings allocates for a model of `n_fields` fields, `n_species`
    /// of them densities (an upper estimate): the IMEX state copies, the per-mode operator and
    /// face velocities, and the cell arrays of the right-hand side.
    pub fn memory_estimate(&self, n_fields: usize, n_species: usize) -> f64 {
        let ng = if self.walls { 2 * self.n } else { self.n };
        let nk = ng / 2 + 1;
        let state = stresslet_imex::memory_bytes(n_fields * nk);
        let per_mode = nk as f64 * (2.0 * 9.0 * 8.0 + 3.0 * 16.0);
        let cells = (2 * n_fields + 3 * n_species + 5) as f64 * ng as f64 * 8.0;
        state + per_mode + cells
    }
}

/// Errors building a stepper.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FvError {
    /// The initial fields do not fit the grid.
    #[error(transparent)]
    Initial(#[from] stresslet_imex::InitialError),
    /// A species of the initial state is negative.
    #[error("initial species {species} is negative ({value:e}) at x = {x:.6e}")]
    InitialNegative {
        /// species index (1-based)
        species: usize,
        /// value
        value: f64,
        /// position
        x: f64,
    },
}

/// The finite-volume discretisation (see the crate documentation).
pub struct FiniteVolume {
    model: Arc<dyn Model>,
    limiter: Limiter,
    cfl: f64,
    /// e^{−i k_m Δx/2} per mode with walls (the mirror projection), `None` when periodic
    mirror: Option<Mirror>,
    /// cells of the computational (periodic, possibly doubled) box
    ng: usize,
    nk: usize,
    dx: f64,
    x_cells: Vec<f64>,
    out_grid: Grid,
    components: Vec<Component>,
    lin: Vec<Mat3>,
    /// δ⁺/(1 + η q_h²) per mode: face velocity from the stress
    vel: Vec<C>,
    /// species map (rows over densities) and its inverse
    species: Vec<Vec<f64>>,
    species_inv: Vec<Vec<f64>>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    cells: Vec<Vec<f64>>,
    sig: Vec<f64>,
    v: Vec<f64>,
    spec: Vec<C>,
    rhs: Vec<Vec<f64>>,
    sp: Vec<Vec<f64>>,
    dsp: Vec<Vec<f64>>,
    src: Vec<Vec<f64>>,
    buf: Vec<f64>,
    vmax: f64,
    evals: usize,
}

impl FiniteVolume {
    fn new(model: Arc<dyn Model>, cfg: &FvConfig) -> Self {
        let (ng, lg) = if cfg.walls {
            (2 * cfg.n, 2.0 * cfg.l)
        } else {
            (cfg.n, cfg.l)
        };
        let dx = cfg.l / cfg.n as f64;
        let nk = ng / 2 + 1;
        let mut planner = RealFftPlanner::<f64>::new();
        let eta = model.eta();
        let k: Vec<f64> = (0..nk)
            .map(|m| 2.0 * std::f64::consts::PI * m as f64 / lg)
            .collect();
        let qh: Vec<f64> = k.iter().map(|&k| 2.0 * (0.5 * k * dx).sin() / dx).collect();
        let lin = qh.iter().map(|&q| model.linear_matrix(q)).collect();
        let vel = k
            .iter()
            .zip(&qh)
            .map(|(&k, &q)| (C::from_polar(1.0, k * dx) - 1.0) / dx / (1.0 + eta * q * q))
            .collect();
        let species = model.species();
        let nd = species.len();
        let mut m3 = [[0.0; 3]; 3];
        for (i, row) in species.iter().enumerate() {
            m3[i][..nd].copy_from_slice(row);
        }
        let inv3 = mat::inv(&m3, nd).unwrap_or_else(|| {
            let mut id = [[0.0; 3]; 3];
            for (i, r) in id.iter_mut().enumerate() {
                r[i] = 1.0;
            }
            id
        });
        let species_inv = (0..nd).map(|i| inv3[i][..nd].to_vec()).collect();
        let x_cells: Vec<f64> = (0..ng).map(|j| (j as f64 + 0.5) * dx).collect();
        let nf = model.n_fields();
        FiniteVolume {
            limiter: cfg.limiter,
            cfl: cfg.cfl,
            mirror: cfg.walls.then(|| {
                Mirror::new(
                    k.iter()
                        .map(|&k| C::from_polar(1.0, -0.5 * k * dx))
                        .collect(),
                )
            }),
            ng,
            nk,
            dx,
            out_grid: Grid::new(
                Domain::line(cfg.l, cfg.n, cfg.walls),
                vec![x_cells[..cfg.n].to_vec()],
            ),
            components: model
                .field_names()
                .iter()
                .map(|name| Component { name, len: nk })
                .collect(),
            x_cells,
            lin,
            vel,
            species,
            species_inv,
            r2c: planner.plan_fft_forward(ng),
            c2r: planner.plan_fft_inverse(ng),
            cells: vec![vec![0.0; ng]; nf],
            sig: vec![0.0; ng],
            v: vec![0.0; ng],
            spec: vec![ZERO; nk],
            rhs: vec![vec![0.0; ng]; nf],
            sp: vec![vec![0.0; ng]; nd],
            dsp: vec![vec![0.0; ng]; nd],
            src: vec![vec![0.0; ng]; nd],
            buf: vec![0.0; ng],
            vmax: 0.0,
            evals: 0,
            model,
        }
    }

    /// Coefficients (scaled by 1/N, Nyquist kept) of grid values.
    fn forward(&mut self, u: &[f64], out: &mut [C]) {
        self.buf.copy_from_slice(u);
        self.r2c
            .process(&mut self.buf, out)
            .expect("forward: sizes are set by FiniteVolume");
        let s = 1.0 / self.ng as f64;
        for c in out.iter_mut() {
            *c *= s;
        }
    }

    fn inverse(&self, c: &[C], spec: &mut [C], out: &mut [f64]) {
        spec.copy_from_slice(c);
        self.inverse_in_place(spec, out);
    }

    /// Grid values from the coefficients in `spec` (overwritten).
    fn inverse_in_place(&self, spec: &mut [C], out: &mut [f64]) {
        spec[0].im = 0.0;
        spec[self.nk - 1].im = 0.0;
        self.c2r
            .process(spec, out)
            .expect("inverse: sizes are set by FiniteVolume");
    }

    fn load_cells(&mut self, y: &[C]) {
        let nk = self.nk;
        let mut spec = std::mem::take(&mut self.spec);
        for f in 0..self.cells.len() {
            let mut cell = std::mem::take(&mut self.cells[f]);
            self.inverse(&y[f * nk..(f + 1) * nk], &mut spec, &mut cell);
            self.cells[f] = cell;
        }
        self.spec = spec;
    }

    /// Species values of the current cells into `self.sp`.
    fn species_of_cells(&mut self) {
        let d0 = usize::from(self.model.has_strain());
        for (k, row) in self.species.iter().enumerate() {
            let s = &mut self.sp[k];
            s.fill(0.0);
            for (d, &w) in row.iter().enumerate() {
                if w != 0.0 {
                    for (sj, cj) in s.iter_mut().zip(&self.cells[d0 + d]) {
                        *sj += w * cj;
                    }
                }
            }
        }
    }

    /// The advective CFL bound of the state last evaluated.
    pub fn cfl_dt(&self) -> f64 {
        if self.vmax > 0.0 {
            self.cfl * self.dx / self.vmax
        } else {
            f64::INFINITY
        }
    }
}

impl Discretization for FiniteVolume {
    fn model(&self) -> &dyn Model {
        &*self.model
    }
    fn components(&self) -> &[Component] {
        &self.components
    }
    fn blocks(&self) -> Vec<Block> {
        vec![Block::from_rows(
            (0..self.model.n_fields()).collect(),
            &self.lin,
        )]
    }
    fn evals(&self) -> usize {
        self.evals
    }
    fn weight(&self, _c: usize, m: usize) -> f64 {
        if m == 0 || m == self.nk - 1 {
            1.0
        } else {
            2.0
        }
    }
    fn grid(&self) -> &stresslet_model::Grid {
        &self.out_grid
    }
    fn to_grid(&mut self, c: &[C], out: &mut Vec<f64>) {
        let mut spec = std::mem::take(&mut self.spec);
        let mut buf = std::mem::take(&mut self.buf);
        self.inverse(c, &mut spec, &mut buf);
        out.clear();
        out.extend_from_slice(&buf[..self.out_grid.len()]);
        self.spec = spec;
        self.buf = buf;
    }
    fn project(&self, y: &mut [C]) {
        // mirror-even about x = 0 for cell centres (j + ½)Δx: c_m e^{−i k_m Δx/2} is real
        if let Some(m) = &self.mirror {
            m.project(y, self.nk);
        }
    }
    fn max_dt(&self) -> f64 {
        self.cfl_dt()
    }

    fn rhs(&mut self, y: &[C], out: &mut [C]) {
        self.evals += 1;
        let (ng, nk, dx) = (self.ng, self.nk, self.dx);
        self.load_cells(y);
        let strain = self.model.has_strain();
        let d0 = usize::from(strain);
        let nf = self.cells.len();
        {
            let fields = views(&self.cells);
            self.model.stress(&fields[..nf], &mut self.sig);
        }
        // face velocities v_{j+1/2} (index j) from (1 − η δ²) v = δ⁺σ
        let mut spec = std::mem::take(&mut self.spec);
        let sig = std::mem::take(&mut self.sig);
        self.forward(&sig, &mut spec);
        self.sig = sig;
        for (c, w) in spec.iter_mut().zip(&self.vel) {
            *c *= w;
        }
        let mut v = std::mem::take(&mut self.v);
        self.inverse_in_place(&mut spec, &mut v);
        if self.mirror.is_some() {
            let n = ng / 2;
            v[n - 1] = 0.0;
            v[ng - 1] = 0.0;
        }
        self.vmax = v.iter().fold(0.0, |a: f64, b| a.max(b.abs()));
        let left = |j: usize| if j == 0 { ng - 1 } else { j - 1 };
        if strain {
            let r = &mut self.rhs[0];
            for j in 0..ng {
                r[j] = (v[j] - v[left(j)]) / dx;
            }
        }
        // advective fluxes of each species, MUSCL upwind
        self.species_of_cells();
        let lim = self.limiter;
        for (s, ds) in self.sp.iter().zip(self.dsp.iter_mut()) {
            let slope = |j: usize| {
                let (a, b) = (s[j] - s[left(j)], s[(j + 1) % ng] - s[j]);
                lim.slope(a, b)
            };
            // flux through face j+1/2 into ds: −(F_{j+1/2} − F_{j−1/2})/dx
            let mut f_prev = 0.0;
            let mut f_first = 0.0;
            let mut sl_j = slope(0);
            for j in 0..ng {
                let jp = (j + 1) % ng;
                let sl_p = slope(jp);
                let (sl, sr) = (s[j] + 0.5 * sl_j, s[jp] - 0.5 * sl_p);
                let vj = v[j];
                let f = if vj >= 0.0 { vj * sl } else { vj * sr };
                if j == 0 {
                    f_first = f;
                } else {
                    ds[j] = -(f - f_prev) / dx;
                }
                f_prev = f;
                sl_j = sl_p;
            }
            ds[0] = -(f_first - f_prev) / dx;
        }
        // back to density fields, plus diffusion and sources
        let dcoef = self.model.diffusion();
        let sources = self.model.has_sources();
        if sources {
            let fields = views(&self.cells);
            let nd = self.src.len();
            let mut outs = views_mut(&mut self.src);
            self.model
                .sources(&self.x_cells, &fields[..nf], &mut outs[..nd]);
        }
        let dx2 = dx * dx;
        for d in 0..(nf - d0) {
            let c = &self.cells[d0 + d];
            let r = &mut self.rhs[d0 + d];
            for j in 0..ng {
                let a: f64 = (0..self.dsp.len())
                    .map(|k| self.species_inv[d][k] * self.dsp[k][j])
                    .sum();
                let lap = (c[(j + 1) % ng] - 2.0 * c[j] + c[left(j)]) / dx2;
                r[j] = a + dcoef * lap + if sources { self.src[d][j] } else { 0.0 };
            }
        }
        self.v = v;
        // to coefficients, minus the implicit part
        for f in 0..nf {
            let r = std::mem::take(&mut self.rhs[f]);
            self.forward(&r, &mut out[f * nk..(f + 1) * nk]);
            self.rhs[f] = r;
        }
        self.spec = spec;
    }

    fn admissible(&mut self, y_old: &[C], y_new: &[C]) -> bool {
        // species of the old state: positivity is only owed where the exact solution keeps it
        self.load_cells(y_old);
        {
            let fields = views(&self.cells);
            if !self
                .model
                .keeps_species_positive(&fields[..self.cells.len()])
            {
                return true;
            }
        }
        self.species_of_cells();
        let old_ok: Vec<bool> = self.sp.iter().map(|s| non_negative(s)).collect();
        self.load_cells(y_new);
        self.species_of_cells();
        self.sp
            .iter()
            .zip(&old_ok)
            .all(|(s, &ok)| !ok || non_negative(s))
    }
}

/// Non-negative up to round-off of the transform (1e-12 of the largest value).
fn non_negative(s: &[f64]) -> bool {
    let scale = s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    s.iter().all(|&v| v >= -1e-12 * scale)
}

/// Finite-volume stepper (see the crate documentation).
pub struct FvStepper {
    inner: ImexStepper<FiniteVolume>,
    cfg: FvConfig,
}

impl FvStepper {
    /// Builds the stepper from cell averages of the initial fields (`initial[f][j]`, cells
    /// centred at `(j + ½) L/n`).
    ///
    /// # Errors
    /// [`FvError`] if the fields do not match the grid, are not finite, or a species is negative.
    pub fn new(
        model: Arc<dyn Model>,
        cfg: FvConfig,
        initial: &[Vec<f64>],
    ) -> Result<Self, FvError> {
        let mut disc = FiniteVolume::new(model, &cfg);
        let names = disc.model.field_names();
        let (nf, nk, ng) = (names.len(), disc.nk, disc.ng);
        let mut y = vec![ZERO; nf * nk];
        let mut ext = vec![0.0; ng];
        for (f, name) in names.iter().enumerate() {
            let u = initial_field(initial, f, name, disc.out_grid.x())?;
            Mirror::extend(u, &mut ext);
            disc.forward(&ext, &mut y[f * nk..(f + 1) * nk]);
        }
        disc.load_cells(&y);
        disc.species_of_cells();
        for (k, s) in disc.sp.iter().enumerate() {
            let scale = s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if let Some(j) = s.iter().position(|&v| v < -1e-12 * scale) {
                return Err(FvError::InitialNegative {
                    species: k + 1,
                    value: s[j],
                    x: disc.x_cells[j],
                });
            }
        }
        Ok(FvStepper {
            inner: ImexStepper::new(disc, cfg.time, y),
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FvConfig {
        &self.cfg
    }

    /// Sets the time (used when continuing from a snapshot).
    pub fn set_time(&mut self, t: f64) {
        self.inner.set_time(t);
    }

    /// The advective CFL bound at the current state's last evaluation.
    pub fn cfl_dt(&self) -> f64 {
        self.inner.disc.cfl_dt()
    }
}

stresslet_imex::delegate_stepper!(FvStepper, inner);
