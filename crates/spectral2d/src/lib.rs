//! # stresslet-spectral2d
//!
//! The binary mixture in 2D (docs/model.md, M5) on a periodic Lx × Ly box, pseudo-spectral, with the
//! same IMEX schemes and tolerance control as the 1D steppers ([`stresslet_imex`]).
//!
//! **State.** The full vector displacement u is carried as its divergence ε = ∇·u (the
//! strain the model's stress depends on), its curl θ = ∂x u_y − ∂y u_x, and its mean ū:
//! u = ∇ψ + ∇⊥χ with ∇²ψ = ε, ∇²χ = θ, so û = −i k ε̂/k² − i k⊥ θ̂/k² (k⊥ = (−k_y, k_x)).
//!
//! **Force balance**, exactly per mode (constant-coefficient viscous operator):
//! with the force density ĝ = i k σ̂_el − μ k² û + f̂ (f = −κ(x) u the anchor tethers),
//! v̂ = P_L ĝ / (1 + (η + η_s) k²) + P_T ĝ / (1 + η_s k²), so
//! ε̇ = i k·v̂, θ̇ = i k⊥·v̂, ū̇ = v̂(0) = mean f.
//! Densities: ρ_t = −∇·(ρ v) + D∇²ρ + m(x)·binding − unbinding (the cell mask m multiplies
//! binding only), likewise φ.
//!
//! **Implicit part**: per mode, the longitudinal block (ε, ρ, φ) is the 1D mixture's M(|k|)
//! with B → B + μ and η → η + η_s (docs/model.md's longitudinal reduction), and θ relaxes at
//! −μk²/(1 + η_s k²). Everything else (nonlinear terms, mask, tethers) is explicit.
//!
//! **Layout**: six components, `nm = ny × (nx/2+1)` coefficients each for ε̂, θ̂, ρ̂, φ̂, and
//! one each for the mean displacement ū_x, ū_y. The implicit operator has two blocks: the
//! longitudinal (ε, ρ, φ) and the transverse (θ). The error controller bounds three norms, of
//! (ε, θ), (ρ, ū_x) and (φ, ū_y): the grouping of the first 2D stepper, kept so that its results
//! stay the same to the bit.
//! Dealiasing: the 2/3 rule (modes with |k_x| > nx/3 or |k_y| > ny/3 are kept at zero).

mod fft2;
mod free;

pub use fft2::Fft2;
pub use free::{
    cell_isotropic_stress, cell_weight, equilibrium as free_cell_equilibrium,
    memory_estimate as free_cell_memory_estimate, weighted_isotropic, AnchorSpot, FreeCellConfig,
    SPECIES_RESIDUAL,
};
use free::{FreeCell, Modes};

use num_complex::Complex64 as C;
use rayon::prelude::*;
use std::sync::Arc;
use stresslet_imex::{
    levels, refined_state, split_refined, Block, Component, Discretization, ImexStepper,
    Parallelism, TimeConfig,
};
use stresslet_model::{
    CellMechanics, Domain, Grid, Mat3, Mixture, MixtureParams, Model, StateError, StepError,
    StepReport, StepStats, Stepper, StepperState,
};

const ZERO: C = C::new(0.0, 0.0);
const I: C = C::new(0.0, 1.0);
/// Grid rows per parallel task of the pointwise kernels (whole rows, so the split is the same
/// for any thread count and the results do not depend on it).
const CHUNK_ROWS: usize = 8;

/// Grid-sized scratch arrays of the right-hand side.
const GRID_SCRATCH: usize = 7;
/// Spectrum-sized scratch arrays of the right-hand side.
const SPECTRUM_SCRATCH: usize = 10;

/// Bytes a 2D stepper on an `nx × ny` grid allocates (an upper estimate): the IMEX state
/// copies of its `4 ny (nx/2+1) + 2` coefficients, the operator's blocks and inverses, the
/// right-hand side's scratch, wave vectors, the grid, a mask and anchors.
pub fn memory_estimate(nx: usize, ny: usize) -> f64 {
    let n = nx as f64 * ny as f64;
    let nm = ny as f64 * (nx / 2 + 1) as f64;
    let state = stresslet_imex::memory_bytes(4 * (ny * (nx / 2 + 1)) + 2);
    let operator = 2.0 * (9.0 + 1.0) * nm * 8.0 + nm * 9.0 * 8.0;
    let scratch = GRID_SCRATCH as f64 * n * 8.0 + (SPECTRUM_SCRATCH + 1) as f64 * nm * 16.0;
    let per_mode = nm * (3.0 * 8.0 + 1.0 + 8.0 + 8.0);
    let grid = 4.0 * n * 8.0;
    state + operator + scratch + per_mode + grid
}

/// The wave vectors of a grid's spectrum and which of them a truncation keeps.
pub(crate) struct Lattice {
    /// per spectrum entry: (k_x, k_y, k²)
    pub k: Vec<(f64, f64, f64)>,
    /// per spectrum entry: kept (the 2/3 rule with `dealias`, else all but the Nyquist modes)
    pub keep: Vec<bool>,
    /// Parseval weight per kept coefficient (0 where not kept)
    pub weights: Vec<f64>,
    /// spectrum columns that hold a kept mode (the leading ones)
    pub kept_cols: usize,
}

impl Lattice {
    pub(crate) fn new(fft: &Fft2, (lx, ly): (f64, f64), dealias: bool) -> Self {
        let (nx, ny, mx, nm) = (fft.nx, fft.ny, fft.mx, fft.len());
        let (dkx, dky) = (
            2.0 * std::f64::consts::PI / lx,
            2.0 * std::f64::consts::PI / ly,
        );
        let mut k = Vec::with_capacity(nm);
        let mut keep = Vec::with_capacity(nm);
        let mut weights = Vec::with_capacity(nm);
        for r in 0..ny {
            let iy = if r <= ny / 2 {
                r as f64
            } else {
                r as f64 - ny as f64
            };
            for c in 0..mx {
                let (kx, ky) = (c as f64 * dkx, iy * dky);
                k.push((kx, ky, kx * kx + ky * ky));
                let kept = if dealias {
                    3 * c < nx && 3 * (iy.abs() as usize) < ny
                } else {
                    c < nx / 2 && r != ny / 2
                };
                keep.push(kept);
                let w = if c == 0 || c == nx / 2 { 1.0 } else { 2.0 };
                weights.push(if kept { w } else { 0.0 });
            }
        }
        let kept_cols = (0..mx)
            .filter(|&c| (0..ny).any(|r| keep[r * mx + c]))
            .max()
            .map_or(0, |c| c + 1);
        Lattice {
            k,
            keep,
            weights,
            kept_cols,
        }
    }
}

/// Components of the state.
const EPS: usize = 0;
const THETA: usize = 1;
const RHO: usize = 2;
const PHI: usize = 3;
const UX: usize = 4;
const UY: usize = 5;

/// `f(chunk index, chunk of a, chunk of b)` over `a` and `b` in chunks of `chunk`, on rayon's
/// threads or on one (the chunks, and so the results, are the same either way).
fn chunked2<F>(parallel: bool, a: &mut [f64], b: &mut [f64], chunk: usize, f: F)
where
    F: Fn(usize, &mut [f64], &mut [f64]) + Sync + Send,
{
    if parallel {
        a.par_chunks_mut(chunk)
            .zip(b.par_chunks_mut(chunk))
            .enumerate()
            .for_each(|(i, (x, y))| f(i, x, y));
    } else {
        a.chunks_mut(chunk)
            .zip(b.chunks_mut(chunk))
            .enumerate()
            .for_each(|(i, (x, y))| f(i, x, y));
    }
}

/// Errors building a 2D stepper: an unusable size or parameter, or initial fields that do not fit.
pub type Spectral2dError = stresslet_imex::GridError;

/// Settings of the 2D stepper.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectral2dConfig {
    /// points along x (even)
    pub nx: usize,
    /// points along y (even)
    pub ny: usize,
    /// box length along x
    pub lx: f64,
    /// box length along y
    pub ly: f64,
    /// shear modulus μ
    pub mu: f64,
    /// shear viscosity η_s
    pub eta_s: f64,
    /// the 2/3 rule (`true`), or only the Nyquist modes dropped (`false`: the unpadded 1D
    /// stepper's treatment, for comparisons)
    pub dealias: bool,
    /// time settings
    pub time: TimeConfig,
    /// cell mask m(x) ∈ [0, 1] on the grid (row-major, ny × nx): binding happens where m > 0
    pub mask: Option<Vec<f64>>,
    /// tether stiffness κ(x) ≥ 0 on the grid (anchors)
    pub kappa: Option<Vec<f64>>,
    /// adaptive resolution: both axes double whenever a field's spectral tail exceeds the
    /// threshold, up to `nx_max` points along x (`None`: the grid is fixed)
    pub refine: Option<Refine2d>,
    /// the mask and the tethers on any grid, for a refined grid (required with `refine` when
    /// `mask` or `kappa` is given)
    pub coefficients: Option<OnGrid>,
    /// a free cell (the diffuse-domain problem of [`FreeCellConfig`]) instead of the periodic
    /// sheet; `mask` and `kappa` must then be `None` (its anchors carry their own tethers)
    pub free: Option<FreeCellConfig>,
}

/// When a 2D run refines: after an accepted step in which a field's spectral tail (its energy
/// beyond 2/3 of the kept modes along either axis) exceeds `tail`, nx and ny double, the state
/// is prolonged exactly (zero-padding in Fourier space), up to `nx_max` along x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refine2d {
    /// most points along x (nx times a power of two; ny refines with it)
    pub nx_max: usize,
    /// tail fraction that triggers a doubling
    pub tail: f64,
}

/// The cell mask and the anchors' tether stiffness evaluated on a grid: what a refined 2D
/// stepper rebuilds them from.
#[derive(Clone)]
#[allow(clippy::type_complexity)]
pub struct OnGrid(pub Arc<dyn Fn(&Grid) -> (Option<Vec<f64>>, Option<Vec<f64>>) + Send + Sync>);

impl std::fmt::Debug for OnGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("OnGrid(..)")
    }
}

impl PartialEq for OnGrid {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// The 2D discretisation (see the crate documentation).
pub struct Pseudospectral2d {
    model: Arc<Mixture>,
    fft: Fft2,
    nm: usize,
    /// per spectrum entry: (k_x, k_y, k²)
    k: Vec<(f64, f64, f64)>,
    /// per spectrum entry: kept by the 2/3 rule
    keep: Vec<bool>,
    /// spectrum columns that hold a kept mode (the leading ones)
    kept_cols: usize,
    /// Parseval weight per coefficient of a field
    weights: Vec<f64>,
    /// longitudinal block M(|k|) of the reduced mixture, per mode
    lin: Vec<Mat3>,
    /// transverse rate −μk²/(1 + η_s k²), per mode
    transverse: Vec<f64>,
    components: Vec<Component>,
    mu: f64,
    eta: f64,
    eta_s: f64,
    diff: f64,
    mask: Option<Vec<f64>>,
    kappa: Option<Vec<f64>>,
    /// the free cell's coefficients and solver (`None`: the periodic sheet)
    free: Option<FreeCell>,
    grid: Grid,
    parallel: bool,
    evals: usize,
    // scratch (grid: ny*nx, spectra: nm)
    g: Vec<Vec<f64>>,
    s: Vec<Vec<C>>,
    tmp: Vec<C>,
}

impl Pseudospectral2d {
    fn n(&self) -> usize {
        self.fft.nx * self.fft.ny
    }

    /// Grid values of a spectrum (copied, so `spec` is left intact).
    fn grid_of(&self, spec: &[C], out: &mut [f64], tmp: &mut Vec<C>) {
        tmp.resize(self.nm, ZERO);
        self.fft.inverse_from(spec, tmp, out);
    }

    /// Coefficients of component `c` of `y`.
    fn part<'a>(&self, y: &'a [C], c: usize) -> &'a [C] {
        let nm = self.nm;
        match c {
            UX => &y[4 * nm..4 * nm + 1],
            UY => &y[4 * nm + 1..4 * nm + 2],
            c => &y[c * nm..(c + 1) * nm],
        }
    }

    /// û (x and y components) from ε̂, θ̂ and ū.
    fn displacement(&self, y: &[C], ux: &mut [C], uy: &mut [C]) {
        let (eps, theta) = (self.part(y, EPS), self.part(y, THETA));
        for m in 0..self.nm {
            let (kx, ky, k2) = self.k[m];
            if m == 0 {
                ux[0] = C::new(self.part(y, UX)[0].re, 0.0);
                uy[0] = C::new(self.part(y, UY)[0].re, 0.0);
            } else {
                ux[m] = (-I * kx * eps[m] + I * ky * theta[m]) / k2;
                uy[m] = (-I * ky * eps[m] - I * kx * theta[m]) / k2;
            }
        }
    }

    /// The displacement field on the grid (x and y components).
    pub fn displacement_grid(&self, y: &[C]) -> (Vec<f64>, Vec<f64>) {
        let mut ux = vec![ZERO; self.nm];
        let mut uy = vec![ZERO; self.nm];
        self.displacement(y, &mut ux, &mut uy);
        let (mut gx, mut gy) = (vec![0.0; self.n()], vec![0.0; self.n()]);
        self.fft.inverse(&mut ux, &mut gx);
        self.fft.inverse(&mut uy, &mut gy);
        (gx, gy)
    }
}

impl Discretization for Pseudospectral2d {
    fn model(&self) -> &dyn Model {
        &*self.model
    }

    fn components(&self) -> &[Component] {
        &self.components
    }

    fn blocks(&self) -> Vec<Block> {
        let transverse: Vec<[[f64; 1]; 1]> = self.transverse.iter().map(|&t| [[t]]).collect();
        vec![
            Block::from_rows(vec![EPS, RHO, PHI], &self.lin),
            Block::from_rows(vec![THETA], &transverse),
        ]
    }

    fn field_component(&self, f: usize) -> usize {
        [EPS, RHO, PHI][f]
    }

    fn norm_groups(&self) -> Vec<Vec<usize>> {
        vec![vec![EPS, THETA], vec![RHO, UX], vec![PHI, UY]]
    }

    fn rhs(&mut self, y: &[C], out: &mut [C]) {
        self.evals += 1;
        if self.free.is_some() {
            self.rhs_free(y, out);
            return;
        }
        let (nm, mx) = (self.nm, self.fft.mx);
        let par = self.parallel;
        // the state is truncated (`project`): its spectra vanish beyond the kept columns, and
        // the products' spectra are read only there, so those transforms are pruned
        let cols = self.kept_cols;
        // scratch, reused: grids g[0..3] fields, 3–4 v (or u for the tethers), 5–6 sources
        // (σ and the fluxes are formed inside their transforms); spectra s[0] σ̂, 1–2 û,
        // 3–4 f̂, 5–6 v̂, 7–9 flux and source
        let mut g = std::mem::take(&mut self.g);
        let mut s = std::mem::take(&mut self.s);
        let mut tmp = std::mem::take(&mut self.tmp);
        tmp.resize(nm, ZERO);
        // grid values of ε, ρ, φ (ε has zero mean)
        for (f, c) in [EPS, RHO, PHI].into_iter().enumerate() {
            self.fft
                .inverse_from_pruned(self.part(y, c), &mut tmp, &mut g[f], cols);
        }
        // the stress, formed row by row inside its transform
        {
            let nx = self.fft.nx;
            let (model, g0, g1, g2) = (&*self.model, &g[0], &g[1], &g[2]);
            self.fft.forward_fused(
                |r, row| {
                    let q = r * nx..(r + 1) * nx;
                    let fl: [&[f64]; 3] = [&g0[q.clone()], &g1[q.clone()], &g2[q]];
                    model.stress(&fl, row);
                },
                &mut s[0],
                mx,
            );
        }
        // tether forces f = −κ u, in Fourier into s[3], s[4] (from the displacement û in
        // s[1], s[2]); without tethers û is formed mode by mode below
        let tethers = self.kappa.is_some();
        if let Some(kappa) = &self.kappa {
            {
                let (a, b) = s.split_at_mut(2);
                self.displacement(y, &mut a[1], &mut b[0]);
            }
            self.tethers(kappa, &mut s, &mut g, &mut tmp, self.fft.mx);
        }
        // velocity spectrum (s[5], s[6]) and ε̇, θ̇ per mode; ū̇ (mode 0) after
        let (eta_l, eta_s, mu) = (self.eta + self.eta_s, self.eta_s, self.mu);
        let (ux0, uy0) = (self.part(y, UX)[0].re, self.part(y, UY)[0].re);
        let (mean_vx, mean_vy);
        {
            let (eps, theta) = (self.part(y, EPS), self.part(y, THETA));
            let (k, keep) = (&self.k, &self.keep);
            let (read, write) = s.split_at_mut(5);
            let (sig, u_x, u_y, f_x, f_y) = (&read[0], &read[1], &read[2], &read[3], &read[4]);
            let velocity = |m: usize| -> (C, C) {
                // the truncation holds for the velocity too: a mode the state drops carries no
                // flow (as in 1D and 3D), so the fluxes' products alias nothing back
                if m > 0 && !keep[m] {
                    return (ZERO, ZERO);
                }
                let (kx, ky, k2) = k[m];
                // û as `displacement` forms it
                let (ux, uy) = if tethers {
                    (u_x[m], u_y[m])
                } else if m == 0 {
                    (C::new(ux0, 0.0), C::new(uy0, 0.0))
                } else {
                    (
                        (-I * kx * eps[m] + I * ky * theta[m]) / k2,
                        (-I * ky * eps[m] - I * kx * theta[m]) / k2,
                    )
                };
                let mut gx = I * kx * sig[m] - ux * (mu * k2);
                let mut gy = I * ky * sig[m] - uy * (mu * k2);
                if tethers {
                    gx += f_x[m];
                    gy += f_y[m];
                }
                if m == 0 {
                    (gx, gy)
                } else {
                    let l = (gx * kx + gy * ky) / k2;
                    let (lx, ly) = (l * kx, l * ky);
                    let (dl, dt) = (1.0 / (1.0 + eta_l * k2), 1.0 / (1.0 + eta_s * k2));
                    (lx * dl + (gx - lx) * dt, ly * dl + (gy - ly) * dt)
                }
            };
            let (v_x, v_y) = {
                let (a, b) = write.split_at_mut(1);
                (&mut a[0], &mut b[0])
            };
            let (o_eps, rest) = out.split_at_mut(nm);
            let o_theta = &mut rest[..nm];
            let chunk = mx * CHUNK_ROWS;
            let run = |i: usize, vx: &mut [C], vy: &mut [C], oe: &mut [C], ot: &mut [C]| {
                for q in 0..vx.len() {
                    let m = i * chunk + q;
                    let (a, b) = velocity(m);
                    vx[q] = a;
                    vy[q] = b;
                    if m > 0 && keep[m] {
                        let (kx, ky, _) = k[m];
                        oe[q] = I * (a * kx + b * ky);
                        ot[q] = I * (b * kx - a * ky);
                    } else {
                        oe[q] = ZERO;
                        ot[q] = ZERO;
                    }
                }
            };
            if par {
                v_x.par_chunks_mut(chunk)
                    .zip(v_y.par_chunks_mut(chunk))
                    .zip(o_eps.par_chunks_mut(chunk))
                    .zip(o_theta.par_chunks_mut(chunk))
                    .enumerate()
                    .for_each(|(i, (((a, b), c), d))| run(i, a, b, c, d));
            } else {
                v_x.chunks_mut(chunk)
                    .zip(v_y.chunks_mut(chunk))
                    .zip(o_eps.chunks_mut(chunk))
                    .zip(o_theta.chunks_mut(chunk))
                    .enumerate()
                    .for_each(|(i, (((a, b), c), d))| run(i, a, b, c, d));
            }
            (mean_vx, mean_vy) = (v_x[0], v_y[0]);
        }
        out[4 * nm] = C::new(mean_vx.re, 0.0);
        out[4 * nm + 1] = C::new(mean_vy.re, 0.0);
        // velocity on the grid, fluxes, sources
        self.grid_of(&s[5], &mut g[3], &mut tmp);
        self.grid_of(&s[6], &mut g[4], &mut tmp);
        let sources = self.model.has_sources() || self.mask.is_some();
        if sources {
            let (mut a, mut b) = (std::mem::take(&mut g[5]), std::mem::take(&mut g[6]));
            let chunk = self.fft.nx * CHUNK_ROWS;
            let (model, xf, mask) = (&*self.model, self.grid.x(), self.mask.as_deref());
            let (g0, g1, g2) = (&g[0], &g[1], &g[2]);
            chunked2(par, &mut a, &mut b, chunk, |i, oa, ob| {
                let r = i * chunk..i * chunk + oa.len();
                let fl: [&[f64]; 3] = [&g0[r.clone()], &g1[r.clone()], &g2[r.clone()]];
                let mut outs: [&mut [f64]; 2] = [oa, ob];
                model.sources(&xf[r.clone()], &fl, &mut outs);
                if let Some(mask) = mask {
                    // binding only inside the cell: the model's law, weighted by the mask
                    model.mask_binding(&fl, &mask[r], &mut outs);
                }
            });
            g[5] = a;
            g[6] = b;
        }
        self.species(y, out, &g, &mut s, sources);
        self.g = g;
        self.s = s;
        self.tmp = tmp;
    }

    fn evals(&self) -> usize {
        self.evals
    }

    fn transforms(&self) -> usize {
        self.fft.transforms()
    }

    fn weight(&self, c: usize, m: usize) -> f64 {
        match c {
            UX | UY => 1.0,
            _ => self.weights[m],
        }
    }

    fn grid(&self) -> &Grid {
        &self.grid
    }

    fn to_grid(&mut self, c: &[C], out: &mut Vec<f64>) {
        out.resize(self.n(), 0.0);
        let mut tmp = std::mem::take(&mut self.tmp);
        self.grid_of(&c[..self.nm], out, &mut tmp);
        self.tmp = tmp;
    }

    fn project(&self, y: &mut [C]) {
        let nm = self.nm;
        for c in [EPS, RHO, PHI] {
            for m in 0..nm {
                if !self.keep[m] {
                    y[c * nm + m] = ZERO;
                }
            }
        }
        y[0] = ZERO; // ε has zero mean
        for m in 0..nm {
            if !self.keep[m] || m == 0 {
                y[nm + m] = ZERO; // θ likewise
            }
        }
        for q in [4 * nm, 4 * nm + 1] {
            y[q] = C::new(y[q].re, 0.0);
        }
    }

    fn tail_fraction(&self, y: &[C], f: usize) -> Option<f64> {
        let (tail, all) = self.tail_parts(y, f);
        Some(if all > 0.0 { tail / all } else { 0.0 })
    }
}

impl Pseudospectral2d {
    /// The species' right-hand sides (into `out`'s ρ and φ components) from the grids of the
    /// transported densities (`g[1]`, `g[2]`), the transport velocity (`g[3]`, `g[4]`) and,
    /// with `sources`, their sources (`g[5]`, `g[6]`): −∇·(ρ v) − Dk² ρ̂ + ŝ per kept mode.
    fn species(&self, y: &[C], out: &mut [C], g: &[Vec<f64>], s: &mut [Vec<C>], sources: bool) {
        let (nm, mx, par, cols) = (self.nm, self.fft.mx, self.parallel, self.kept_cols);
        for d in 0..2 {
            let f = d + 1;
            let (mut sx, mut sy, mut src) = (
                std::mem::take(&mut s[7]),
                std::mem::take(&mut s[8]),
                std::mem::take(&mut s[9]),
            );
            // the fluxes ρ v, φ v, formed row by row inside their transforms
            {
                let (gf, vx, vy, nx) = (&g[f], &g[3], &g[4], self.fft.nx);
                for (v, spec) in [(vx, &mut sx), (vy, &mut sy)] {
                    let flux = |r: usize, row: &mut [f64]| {
                        let o = r * nx;
                        for (k, z) in row.iter_mut().enumerate() {
                            *z = gf[o + k] * v[o + k];
                        }
                    };
                    self.fft.forward_fused(flux, spec, cols);
                }
            }
            if sources {
                self.fft.forward_pruned(&g[5 + d], &mut src, cols);
            }
            let base = [RHO, PHI][d] * nm;
            let (k, keep, diff) = (&self.k, &self.keep, self.diff);
            let (yd, od) = (&y[base..base + nm], &mut out[base..base + nm]);
            let (sx_r, sy_r, src_r) = (&sx, &sy, &src);
            let chunk = mx * CHUNK_ROWS;
            let run = |i: usize, o: &mut [C]| {
                for (q, o) in o.iter_mut().enumerate() {
                    let m = i * chunk + q;
                    *o = if keep[m] {
                        let (kx, ky, k2) = k[m];
                        let v = -I * (sx_r[m] * kx + sy_r[m] * ky) - yd[m] * (diff * k2);
                        if sources {
                            v + src_r[m]
                        } else {
                            v + ZERO
                        }
                    } else {
                        ZERO
                    };
                }
            };
            if par {
                od.par_chunks_mut(chunk)
                    .enumerate()
                    .for_each(|(i, o)| run(i, o));
            } else {
                od.chunks_mut(chunk)
                    .enumerate()
                    .for_each(|(i, o)| run(i, o));
            }
            s[7] = sx;
            s[8] = sy;
            s[9] = src;
        }
    }

    /// The tethers' force −κ u into `s[3]`, `s[4]` (the first `cols` columns of their spectra)
    /// from the displacement û in `s[1]`, `s[2]`, through the grids `g[3]`, `g[4]`.
    fn tethers(
        &self,
        kappa: &[f64],
        s: &mut [Vec<C>],
        g: &mut [Vec<f64>],
        tmp: &mut [C],
        cols: usize,
    ) {
        let kept = self.kept_cols;
        for c in 0..2 {
            self.fft
                .inverse_from_pruned(&s[1 + c], tmp, &mut g[3 + c], kept);
            for (v, k) in g[3 + c].iter_mut().zip(kappa) {
                *v *= -k;
            }
            self.fft.forward_pruned(&g[3 + c], &mut s[3 + c], cols);
        }
    }

    /// The right-hand side of a free cell (see [`FreeCellConfig`] and the `free` module): the
    /// stress weighted by ψ_δ, the force balance solved by conjugate gradients, the species as
    /// mass densities c = ψ_δ ρ with the drift that closes the boundary.
    fn rhs_free(&mut self, y: &[C], out: &mut [C]) {
        let Some(mut free) = self.free.take() else {
            return;
        };
        let (nm, n, cols, nx) = (self.nm, self.n(), self.kept_cols, self.fft.nx);
        let mut g = std::mem::take(&mut self.g);
        let mut s = std::mem::take(&mut self.s);
        let mut tmp = std::mem::take(&mut self.tmp);
        tmp.resize(nm, ZERO);
        for (f, c) in [EPS, RHO, PHI].into_iter().enumerate() {
            self.fft
                .inverse_from_pruned(self.part(y, c), &mut tmp, &mut g[f], cols);
        }
        // concentrations ρ = c/ψ_s; the model's stress of them, whose active part (what the
        // densities add to the passive σ_el(ε, 0, 0)) acts inside the cell only: the weighted
        // isotropic stress is ψ_δ σ_el(ε, 0, 0) + ψ (σ_el(ε, ρ, φ) − σ_el(ε, 0, 0))
        for j in 0..n {
            free.conc[0][j] = g[1][j] / free.species_weight[j];
            free.conc[1][j] = g[2][j] / free.species_weight[j];
        }
        {
            let fl: [&[f64]; 3] = [&g[0], &free.conc[0], &free.conc[1]];
            self.model.stress(&fl, &mut free.sigma);
            let fl: [&[f64]; 3] = [&g[0], &free.zeros, &free.zeros];
            self.model.stress(&fl, &mut free.passive);
        }
        // û (s[1], s[2]) and the shear strains ∂x u_x − ∂y u_y, ∂y u_x + ∂x u_y on the grid
        {
            let (a, b) = s.split_at_mut(2);
            self.displacement(y, &mut a[1], &mut b[0]);
        }
        for m in 0..nm {
            let (kx, ky, _) = self.k[m];
            let (ux, uy) = (s[1][m], s[2][m]);
            s[3][m] = I * kx * ux - I * ky * uy;
            s[4][m] = I * ky * ux + I * kx * uy;
        }
        for c in 0..2 {
            self.fft
                .inverse_from_pruned(&s[3 + c], &mut tmp, &mut free.strain[c], cols);
        }
        // the elastic and active stress, weighted: S_xx, S_yy, S_xy into s[7], s[8], s[9]
        {
            let (w, sig, e, mu) = (&free.weight, &free.sigma, &free.strain, self.mu);
            let (psi, passive) = (&free.psi, &free.passive);
            // without forming a grid
            let iso = |j: usize| weighted_isotropic(w[j], psi[j], sig[j], passive[j]);
            let row = |r: usize| r * nx..(r + 1) * nx;
            let (a, b) = s.split_at_mut(8);
            let (sxx, rest) = (&mut a[7], b);
            let (syy, sxy) = rest.split_at_mut(1);
            self.fft.forward_fused(
                |r, o| {
                    for (k, j) in row(r).enumerate() {
                        o[k] = iso(j) + w[j] * mu * e[0][j];
                    }
                },
                sxx,
                cols,
            );
            self.fft.forward_fused(
                |r, o| {
                    for (k, j) in row(r).enumerate() {
                        o[k] = iso(j) - w[j] * mu * e[0][j];
                    }
                },
                &mut syy[0],
                cols,
            );
            self.fft.forward_fused(
                |r, o| {
                    for (k, j) in row(r).enumerate() {
                        o[k] = w[j] * mu * e[1][j];
                    }
                },
                &mut sxy[0],
                cols,
            );
        }
        // the anchors' tethers −κ u into s[3], s[4]
        let tethers = free.kappa.is_some();
        if let Some(kappa) = &free.kappa {
            self.tethers(kappa, &mut s, &mut g, &mut tmp, cols);
        }
        // the force density ĝ = i k·Ŝ + f̂ (s[5], s[6]), then A v = g
        for m in 0..nm {
            let (kx, ky, _) = self.k[m];
            let (fx, fy) = if tethers {
                (s[3][m], s[4][m])
            } else {
                (ZERO, ZERO)
            };
            if self.keep[m] {
                s[5][m] = I * (kx * s[7][m] + ky * s[9][m]) + fx;
                s[6][m] = I * (kx * s[9][m] + ky * s[8][m]) + fy;
            } else {
                s[5][m] = ZERO;
                s[6][m] = ZERO;
            }
        }
        let force = [std::mem::take(&mut s[5]), std::mem::take(&mut s[6])];
        {
            let modes = Modes {
                fft: &self.fft,
                k: &self.k,
                keep: &self.keep,
                weights: &self.weights,
                cols,
                eta: self.eta,
                eta_s: self.eta_s,
                friction: 1.0,
            };
            free.solve(&modes, &force);
        }
        let [f5, f6] = force;
        s[5] = f5;
        s[6] = f6;
        // ε̇ = i k·v̂, θ̇ = i k⊥·v̂, the mean displacement moves with the mean velocity
        {
            let (v_x, v_y) = (&free.x[0], &free.x[1]);
            let (o_eps, rest) = out.split_at_mut(nm);
            for m in 0..nm {
                let (kx, ky, _) = self.k[m];
                let (a, b) = (v_x[m], v_y[m]);
                if m > 0 && self.keep[m] {
                    o_eps[m] = I * (a * kx + b * ky);
                    rest[m] = I * (b * kx - a * ky);
                } else {
                    o_eps[m] = ZERO;
                    rest[m] = ZERO;
                }
            }
            out[4 * nm] = C::new(v_x[0].re, 0.0);
            out[4 * nm + 1] = C::new(v_y[0].re, 0.0);
        }
        // the transport velocity v + D ∇ ln ψ_δ on the grid (g[3], g[4])
        self.fft
            .inverse_from_pruned(&free.x[0], &mut tmp, &mut g[3], cols);
        self.fft
            .inverse_from_pruned(&free.x[1], &mut tmp, &mut g[4], cols);
        for j in 0..n {
            g[3][j] += free.drift[0][j];
            g[4][j] += free.drift[1][j];
        }
        // the sources, inside the cell only: ψ S(ε, ρ, φ)
        let sources = self.model.has_sources();
        if sources {
            let (mut a, mut b) = (std::mem::take(&mut g[5]), std::mem::take(&mut g[6]));
            {
                let fl: [&[f64]; 3] = [&g[0], &free.conc[0], &free.conc[1]];
                let mut outs: [&mut [f64]; 2] = [&mut a, &mut b];
                self.model.sources(self.grid.x(), &fl, &mut outs);
            }
            for j in 0..n {
                a[j] *= free.psi[j];
                b[j] *= free.psi[j];
            }
            g[5] = a;
            g[6] = b;
        }
        if free.failed {
            // the force balance did not converge: a non-finite right-hand side makes the
            // stepper refuse the step
            out.iter_mut().for_each(|z| *z = C::new(f64::NAN, f64::NAN));
        } else {
            self.species(y, out, &g, &mut s, sources);
        }
        self.g = g;
        self.s = s;
        self.tmp = tmp;
        self.free = Some(free);
    }

    /// Field `f`'s spectral energy beyond 2/3 of the kept modes along either axis, and in all
    /// kept modes but the mean.
    fn tail_parts(&self, y: &[C], f: usize) -> (f64, f64) {
        let coefficients = self.part(y, self.field_component(f));
        let (nx, ny, mx) = (self.fft.nx, self.fft.ny, self.fft.mx);
        let (mut tail, mut all) = (0.0, 0.0);
        for m in 1..self.nm {
            if !self.keep[m] {
                continue;
            }
            let (r, c) = (m / mx, m % mx);
            let iy = if r <= ny / 2 { r } else { ny - r };
            let e = self.weights[m] * coefficients[m].norm_sqr();
            all += e;
            let reach = (c as f64 / (nx as f64 / 3.0)).max(iy as f64 / (ny as f64 / 3.0));
            if reach > 2.0 / 3.0 {
                tail += e;
            }
        }
        (tail, all)
    }
}

/// The 2D stepper for M5.
pub struct Spectral2dStepper {
    inner: ImexStepper<Pseudospectral2d>,
    cfg: Spectral2dConfig,
    /// the starting grid, which snapshots stay on
    out_grid: Grid,
    /// doublings of the working grid so far
    level: u32,
}

impl Spectral2dStepper {
    /// The discretisation on an `nx × ny` grid with this mask and these tethers.
    ///
    /// # Errors
    /// [`Spectral2dError`] on unusable sizes or coefficients.
    fn build(
        model: Arc<Mixture>,
        cfg: &Spectral2dConfig,
        (nx, ny): (usize, usize),
        mask: Option<Vec<f64>>,
        kappa: Option<Vec<f64>>,
    ) -> Result<Pseudospectral2d, Spectral2dError> {
        let bad =
            |key: &'static str, value: String, message: &'static str| Spectral2dError::Invalid {
                key,
                value,
                message,
            };
        for (key, n) in [("domain.nx", nx), ("domain.ny", ny)] {
            if n < 8 || n % 2 != 0 {
                return Err(bad(key, n.to_string(), "must be even and at least 8"));
            }
        }
        for (key, v) in [("domain.Lx", cfg.lx), ("domain.Ly", cfg.ly)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(key, v.to_string(), "must be finite and > 0"));
            }
        }
        for (key, v) in [("params.mu", cfg.mu), ("params.eta_s", cfg.eta_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, v.to_string(), "must be finite and >= 0"));
            }
        }
        let n = nx * ny;
        for (key, field) in [("mask", &mask), ("anchors", &kappa)] {
            if let Some(v) = field {
                if v.len() != n || v.iter().any(|z| !z.is_finite() || *z < 0.0) {
                    return Err(bad(
                        key,
                        format!("{} values", v.len()),
                        "must hold nx × ny finite values >= 0",
                    ));
                }
            }
        }
        if let Some(fc) = &cfg.free {
            Self::check_free(fc, n, &mask, &kappa, cfg)?;
        }
        let fft = Fft2::new(nx, ny, cfg.time.parallel == Parallelism::Threads);
        let nm = fft.len();
        let Lattice {
            k,
            keep,
            weights,
            kept_cols,
        } = Lattice::new(&fft, (cfg.lx, cfg.ly), cfg.dealias);
        let p = model.params().clone();
        let longitudinal = Mixture::new(MixtureParams {
            B: p.B + cfg.mu,
            eta: p.eta + cfg.eta_s,
            ..p.clone()
        })
        .map_err(|e| {
            bad(
                "params",
                e.to_string(),
                "the longitudinal model (B + mu, eta + eta_s) is invalid",
            )
        })?;
        let lin: Vec<Mat3> = k
            .iter()
            .map(|&(_, _, k2)| longitudinal.linear_matrix(k2.sqrt()))
            .collect();
        let transverse = k
            .iter()
            .enumerate()
            .map(|(m, &(_, _, k2))| {
                if m > 0 {
                    -cfg.mu * k2 / (1.0 + cfg.eta_s * k2)
                } else {
                    0.0
                }
            })
            .collect();
        let xs: Vec<f64> = (0..nx).map(|j| j as f64 * cfg.lx / nx as f64).collect();
        let ys: Vec<f64> = (0..ny).map(|j| j as f64 * cfg.ly / ny as f64).collect();
        let domain = Domain::Plane {
            lx: cfg.lx,
            ly: cfg.ly,
            nx,
            ny,
        };
        let free = cfg
            .free
            .as_ref()
            .map(|fc| FreeCell::new(fc, &fft, cfg.lx, cfg.ly, model.diffusion()));
        let components = ["eps", "theta", "rho", "phi", "u_x", "u_y"]
            .into_iter()
            .enumerate()
            .map(|(c, name)| Component {
                name,
                len: if c < 4 { nm } else { 1 },
            })
            .collect();
        Ok(Pseudospectral2d {
            fft,
            nm,
            k,
            kept_cols,
            keep,
            weights,
            lin,
            transverse,
            components,
            mu: cfg.mu,
            eta: p.eta,
            eta_s: cfg.eta_s,
            diff: model.diffusion(),
            mask,
            kappa,
            free,
            grid: Grid::new(domain, vec![xs, ys]),
            parallel: cfg.time.parallel == Parallelism::Threads,
            evals: 0,
            g: vec![vec![0.0; n]; GRID_SCRATCH],
            s: vec![vec![ZERO; nm]; SPECTRUM_SCRATCH],
            tmp: Vec::with_capacity(nm),
            model,
        })
    }

    /// Refuses a free cell's settings that cannot be used (naming the key).
    fn check_free(
        fc: &FreeCellConfig,
        n: usize,
        mask: &Option<Vec<f64>>,
        kappa: &Option<Vec<f64>>,
        cfg: &Spectral2dConfig,
    ) -> Result<(), Spectral2dError> {
        let bad = |key: &'static str, value: String, message: &'static str| {
            Err(Spectral2dError::Invalid {
                key,
                value,
                message,
            })
        };
        if mask.is_some() || kappa.is_some() {
            return bad(
                "cell.boundary",
                "\"free\"".into(),
                "a free cell carries its own indicator and anchors (no mask, no sheet tethers)",
            );
        }
        if cfg.refine.is_some() {
            return bad(
                "domain.adaptive",
                "true".into(),
                "not available with cell.boundary = \"free\" (use a fixed grid)",
            );
        }
        if fc.psi.len() != n || fc.psi.iter().any(|p| !(0.0..=1.0).contains(p)) {
            return bad(
                "cell",
                format!("{} values", fc.psi.len()),
                "the indicator must hold nx × ny values in [0, 1]",
            );
        }
        if !(fc.residual > 0.0 && fc.residual <= 1.0) {
            return bad(
                "cell.residual",
                fc.residual.to_string(),
                "must be in (0, 1]",
            );
        }
        if !(fc.tol > 0.0 && fc.tol < 1.0) {
            return bad("cell.tol", fc.tol.to_string(), "must be in (0, 1)");
        }
        if fc.max_iter == 0 {
            return bad("cell.max_iter", "0".into(), "must be at least 1");
        }
        for a in &fc.anchors {
            let ok = a.profile.len() == n
                && a.profile.iter().all(|p| (0.0..=1.0).contains(p))
                && a.kappa.is_finite()
                && a.kappa >= 0.0
                && a.friction.is_finite()
                && a.friction >= 0.0;
            if !ok {
                return bad(
                    "anchors",
                    format!("kappa {}, friction {}", a.kappa, a.friction),
                    "an anchor needs nx × ny profile values in [0, 1] and finite kappa, friction >= 0",
                );
            }
        }
        Ok(())
    }

    /// Builds the stepper from grid values `initial[f][j]` (row-major ny × nx) of ε, ρ, φ.
    /// The initial displacement is the curl-free one with this ε and zero mean.
    ///
    /// # Errors
    /// [`Spectral2dError`] on unusable sizes or initial fields.
    pub fn new(
        model: Arc<Mixture>,
        cfg: Spectral2dConfig,
        initial: &[Vec<f64>],
    ) -> Result<Self, Spectral2dError> {
        if cfg.refine.is_some()
            && (cfg.mask.is_some() || cfg.kappa.is_some())
            && cfg.coefficients.is_none()
        {
            return Err(Spectral2dError::Invalid {
                key: "domain.adaptive",
                value: "true".into(),
                message: "a refined grid needs the mask and tethers on any grid (coefficients)",
            });
        }
        let names = model.field_names();
        let disc = Self::build(
            model,
            &cfg,
            (cfg.nx, cfg.ny),
            cfg.mask.clone(),
            cfg.kappa.clone(),
        )?;
        let (n, nm) = (cfg.nx * cfg.ny, disc.nm);
        let mut y0 = vec![ZERO; 4 * nm + 2];
        for f in 0..3 {
            let u = initial.get(f).map(Vec::as_slice).unwrap_or(&[]);
            if u.len() != n {
                return Err(Spectral2dError::Initial {
                    field: names[f],
                    message: format!("{} values, the grid has nx × ny = {n}", u.len()),
                });
            }
            if u.iter().any(|v| !v.is_finite()) {
                return Err(Spectral2dError::Initial {
                    field: names[f],
                    message: "not finite".into(),
                });
            }
            let c = [EPS, RHO, PHI][f];
            match (&disc.free, c) {
                // a free cell carries the species as mass densities: the cell holds them
                // (c = ψ ρ; outside, the residual medium starts empty)
                (Some(free), RHO | PHI) => {
                    let mass: Vec<f64> = u.iter().zip(&free.psi).map(|(r, w)| r * w).collect();
                    disc.fft.forward(&mass, &mut y0[c * nm..(c + 1) * nm]);
                }
                _ => disc.fft.forward(u, &mut y0[c * nm..(c + 1) * nm]),
            }
        }
        let out_grid = disc.grid.clone();
        Ok(Spectral2dStepper {
            inner: ImexStepper::new(disc, cfg.time, y0),
            cfg,
            out_grid,
            level: 0,
        })
    }

    /// Whether any field's spectral tail exceeds `tail` (fields whose variation is below 1e-8
    /// of their scale do not count).
    fn needs_refinement(&self, tail: f64) -> bool {
        let d = &self.inner.disc;
        let y = self.inner.state();
        (0..3).any(|f| {
            let (t, total) = d.tail_parts(y, f);
            let mean = d.part(y, d.field_component(f))[0].re;
            t > tail * total.max((1e-8 * mean.abs().max(1.0)).powi(2))
        })
    }

    /// Moves the run onto the grid of `(nx, ny) << level` points, prolonging the state exactly
    /// (zero-padding in Fourier space).
    ///
    /// # Errors
    /// [`Spectral2dError`] if the refined discretisation cannot be built.
    fn set_level(&mut self, level: u32) -> Result<(), Spectral2dError> {
        let (nx, ny) = (self.cfg.nx << level, self.cfg.ny << level);
        let grid = Grid::nodes(Domain::Plane {
            lx: self.cfg.lx,
            ly: self.cfg.ly,
            nx,
            ny,
        });
        let (mask, kappa) = match &self.cfg.coefficients {
            Some(c) => (c.0)(&grid),
            None => (None, None),
        };
        let old = &self.inner.disc;
        let disc = Self::build(Arc::clone(&old.model), &self.cfg, (nx, ny), mask, kappa)?;
        let (ny_old, mx_old, nm_old) = (old.fft.ny, old.fft.mx, old.nm);
        let (mx_new, nm_new) = (disc.fft.mx, disc.nm);
        let y = self.inner.state();
        let mut fine = vec![ZERO; 4 * nm_new + 2];
        for c in [EPS, THETA, RHO, PHI] {
            for r in 0..ny_old {
                if 2 * r == ny_old {
                    continue; // the old Nyquist row is not a mode of the finer grid
                }
                let iy = if r < ny_old / 2 {
                    r as i64
                } else {
                    r as i64 - ny_old as i64
                };
                let r_new = iy.rem_euclid(ny as i64) as usize;
                for col in 0..mx_old.min(mx_new) {
                    if 2 * col == old.fft.nx {
                        continue;
                    }
                    fine[c * nm_new + r_new * mx_new + col] = y[c * nm_old + r * mx_old + col];
                }
            }
        }
        fine[4 * nm_new] = y[4 * nm_old];
        fine[4 * nm_new + 1] = y[4 * nm_old + 1];
        self.inner.rebuild(disc, fine);
        self.level = level;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &Spectral2dConfig {
        &self.cfg
    }

    /// Grid axes (x: nx values, y: ny values).
    pub fn axes(&self) -> (&[f64], &[f64]) {
        let g = &self.inner.disc.grid;
        (g.axis(0), g.axis(1))
    }

    /// The spectrum of model field `f` (ny × (nx/2+1), row-major; for ε, f = 0).
    pub fn spectrum(&self, f: usize) -> &[C] {
        self.inner.coefficients(f)
    }

    /// The spectrum of the curl θ of the displacement.
    pub fn curl_spectrum(&self) -> &[C] {
        self.inner.component(THETA)
    }

    /// The displacement (u_x, u_y) on the grid.
    pub fn displacement(&self) -> (Vec<f64>, Vec<f64>) {
        self.inner.disc.displacement_grid(self.inner.state())
    }

    /// Sets the curl θ of the displacement from its grid values (the transverse part).
    ///
    /// # Panics
    /// If `theta` does not have nx × ny values.
    pub fn set_curl(&mut self, theta: &[f64]) {
        let d = &self.inner.disc;
        assert_eq!(theta.len(), d.n(), "set_curl: grid size");
        let nm = d.nm;
        let mut spec = vec![ZERO; nm];
        d.fft.forward(theta, &mut spec);
        let mut y = self.inner.state().to_vec();
        y[THETA * nm..(THETA + 1) * nm].copy_from_slice(&spec);
        self.inner.set_state(y);
    }

    /// One evaluation of the right-hand side at the current state into `out`, and the 2D
    /// transforms it took (for the FFT-bound bench).
    pub fn evaluate_rhs(&mut self, out: &mut Vec<C>) -> usize {
        self.inner.evaluate_rhs(out)
    }

    /// 2D transforms the working discretisation has done so far.
    pub fn transforms(&self) -> usize {
        self.inner.transforms()
    }

    /// A free cell's mechanics at the current state: each anchor's reaction force
    /// P_i = −∫ χ_i (κ_i u + Γ_i v) dA and the substrate's friction ∫ ψ_δ v dA (one fresh
    /// force-balance solve); `None` for the periodic sheet.
    pub fn anchor_forces(&mut self) -> Option<(Vec<[f64; 2]>, [f64; 2])> {
        self.inner.disc.free.as_ref()?;
        let mut out = Vec::new();
        self.inner.evaluate_rhs(&mut out);
        let (ux, uy) = self.inner.disc.displacement_grid(self.inner.state());
        let d = &self.inner.disc;
        let free = d.free.as_ref()?;
        let n = d.fft.nx * d.fft.ny;
        let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
        let mut tmp = vec![ZERO; d.nm];
        d.fft.inverse_from(&free.x[0], &mut tmp, &mut vx);
        d.fft.inverse_from(&free.x[1], &mut tmp, &mut vy);
        let da = self.cfg.lx * self.cfg.ly / n as f64;
        Some(free.reactions((&ux, &uy), (&vx, &vy), da))
    }

    /// A free cell's force-balance solver so far: solves, their conjugate-gradient iterations,
    /// and whether the last one missed its tolerance; `None` for the periodic sheet.
    pub fn force_balance_stats(&self) -> Option<(usize, usize, bool)> {
        let f = self.inner.disc.free.as_ref()?;
        Some((f.solves, f.iterations, f.failed))
    }

    /// Index of wave numbers (n_x, n_y) in [`Spectral2dStepper::spectrum`] (n_x ≥ 0).
    pub fn mode_index(&self, n_x: usize, n_y: i64) -> usize {
        let ny = self.inner.disc.fft.ny as i64;
        let r = n_y.rem_euclid(ny) as usize;
        r * self.inner.disc.fft.mx + n_x
    }
}

impl Stepper for Spectral2dStepper {
    fn t(&self) -> f64 {
        self.inner.t()
    }
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    fn grid(&self) -> &Grid {
        self.inner.grid()
    }
    fn model(&self) -> &dyn Model {
        self.inner.model()
    }
    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let failures = self.inner.disc.free.as_ref().map_or(0, |f| f.failures);
        let rep = self.inner.step(t_stop).map_err(|e| {
            // a step refused after a force-balance solve failed: say so, not only what the
            // non-finite right-hand side made of it
            match self.inner.disc.free.as_ref() {
                Some(f) if f.failures > failures => StepError::SolverFailed {
                    t: self.inner.t(),
                    residual: f.failed_residual,
                    iterations: f.failed_iterations,
                },
                _ => e,
            }
        })?;
        if let Some(r) = self.cfg.refine {
            let nx = self.cfg.nx << self.level;
            // a refinement that cannot be built (it can: the sizes were checked at the start)
            // leaves the run on its grid
            if 2 * nx <= r.nx_max && self.needs_refinement(r.tail) {
                let _ = self.set_level(self.level + 1);
            }
        }
        Ok(rep)
    }
    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        self.inner.fields_into(out);
    }
    fn output_grid(&self) -> &Grid {
        &self.out_grid
    }
    fn output_fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        self.inner.fields_into(out);
        if self.level == 0 {
            return;
        }
        // the starting grid's nodes are every 2^level-th node of the working grid
        let step = 1usize << self.level;
        let nx = self.cfg.nx << self.level;
        for f in out.iter_mut() {
            let coarse: Vec<f64> = (0..self.cfg.ny)
                .flat_map(|i| {
                    let row = i * step * nx;
                    (0..self.cfg.nx).map(move |j| row + j * step)
                })
                .map(|k| f[k])
                .collect();
            *f = coarse;
        }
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
    fn cell_mechanics(&mut self) -> Option<CellMechanics> {
        let (anchor_forces, friction) = self.anchor_forces()?;
        let (solves, iterations, _) = self.force_balance_stats()?;
        Some(CellMechanics {
            anchor_forces,
            friction,
            solves,
            iterations,
        })
    }
    fn cell_displacement(&self) -> Option<[Vec<f64>; 2]> {
        self.inner.disc.free.as_ref()?;
        let (ux, uy) = self.displacement();
        Some([ux, uy])
    }
    fn save_state(&self) -> StepperState {
        refined_state(self.level, self.inner.save_state())
    }
    fn load_state(&mut self, state: &StepperState) -> Result<(), StateError> {
        let nx_max = self.cfg.refine.map_or(self.cfg.nx, |r| r.nx_max);
        let (level, imex) = split_refined(state, levels(self.cfg.nx, nx_max))?;
        if level != self.level {
            self.set_level(level)
                .map_err(|e| StateError(format!("refining to the saved grid: {e}")))?;
        }
        self.inner.load_state(&imex)
    }
}
