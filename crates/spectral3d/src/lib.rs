//! # stresslet-spectral3d
//!
//! The binary mixture in 3D (docs/model.md, "M5 in d dimensions") on a periodic
//! Lx × Ly × Lz box, pseudo-spectral, with the same IMEX schemes and tolerance control as the
//! 1D and 2D steppers ([`stresslet_imex`]).
//!
//! **State.** The vector displacement u is carried as its divergence ε = ∇·u (the strain the
//! model's stress depends on), its curl ω = ∇×u and its mean ū:
//! û = −i k ε̂/k² + i k × ω̂/k² (k·ω̂ = 0).
//!
//! **Force balance**, exactly per mode. With the deviator ε̃ = ε_ij − ⅓ε δ_ij the elastic force
//! is ∇σ_el + μ[∇²u + ⅓∇(∇·u)], the viscous operator 1 − η∇∇· − η_s[∇² + ⅓∇∇·]; so
//! v̂_L = i k (σ̂_el + (4μ/3) ε̂) / (1 + (η + 4η_s/3) k²) and
//! v̂_T = −i μ (k × ω̂) / (1 + η_s k²): ε̇ = i k·v̂, ω̇ = i k × v̂ = −μk² ω̂/(1 + η_s k²),
//! ū̇ = v̂(0) = 0 (no body force in a periodic box).
//! Densities: ρ_t = −∇·(ρ v) + D∇²ρ + sources, likewise φ.
//!
//! **Implicit part**: per mode, the longitudinal block (ε, ρ, φ) is the 1D mixture's M(|k|)
//! with B → B + 4μ/3 and η → η + 4η_s/3, and each curl component relaxes at
//! −μk²/(1 + η_s k²). The nonlinear terms are explicit.
//!
//! **Layout**: nine components, `nm = nz × ny × (nx/2+1)` coefficients each for ε̂, ω̂_x, ω̂_y,
//! ω̂_z, ρ̂, φ̂, and one each for the mean displacement ū_x, ū_y, ū_z. Dealiasing: the 2/3
//! rule on every axis. A right-hand side takes 15 transforms: ε, ρ, φ and the three velocity
//! components to the grid, the stress, the six fluxes and the two sources back.

mod fft3;

pub use fft3::Fft3;

use num_complex::Complex64 as C;
use rayon::prelude::*;
use std::sync::Arc;
use stresslet_imex::{Block, Component, Discretization, ImexStepper, Parallelism, TimeConfig};
use stresslet_model::{Domain, Grid, Mat3, Mixture, MixtureParams, Model};

const ZERO: C = C::new(0.0, 0.0);
const I: C = C::new(0.0, 1.0);

/// Components of the state.
const EPS: usize = 0;
const WX: usize = 1;
const WY: usize = 2;
const WZ: usize = 3;
const RHO: usize = 4;
const PHI: usize = 5;
const UX: usize = 6;

/// Grid-sized scratch arrays of the right-hand side: ε, ρ, φ, v (3), the two sources, a
/// product.
const GRID_SCRATCH: usize = 9;
/// Spectrum-sized scratch arrays: σ̂, v̂ (3), a flux (3), a source, the inverse's copy.
const SPECTRUM_SCRATCH: usize = 9;

/// Bytes a 3D stepper on an `nx × ny × nz` grid allocates (an upper estimate): the IMEX state
/// copies of its `6 nm + 3` coefficients, the operator's blocks and inverses, the right-hand
/// side's scratch, wave vectors, the grid and the transforms' buffers.
pub fn memory_estimate(nx: usize, ny: usize, nz: usize) -> f64 {
    let n = nx as f64 * ny as f64 * nz as f64;
    let nm = nz as f64 * ny as f64 * (nx / 2 + 1) as f64;
    let state = stresslet_imex::memory_bytes((6.0 * nm) as usize + 3);
    // blocks: 9 + 3 entries per mode, each with its inverse, and the longitudinal matrices
    let operator = 2.0 * (9.0 + 3.0) * nm * 8.0 + nm * 9.0 * 8.0;
    let scratch = GRID_SCRATCH as f64 * n * 8.0 + SPECTRUM_SCRATCH as f64 * nm * 16.0;
    let per_mode = nm * (4.0 * 8.0 + 1.0 + 8.0 + 8.0);
    let grid = 2.0 * n * 8.0;
    let transforms = 2.0 * nm * 16.0 + 4.0 * n * 8.0;
    state + operator + scratch + per_mode + grid + transforms
}

/// Errors building a 3D stepper: an unusable size or parameter, or initial fields that do not fit.
pub type Spectral3dError = stresslet_imex::GridError;

/// Settings of the 3D stepper.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectral3dConfig {
    /// points along x, y, z (each even, at least 8)
    pub n: [usize; 3],
    /// box lengths along x, y, z
    pub l: [f64; 3],
    /// shear modulus μ
    pub mu: f64,
    /// shear viscosity η_s
    pub eta_s: f64,
    /// the 2/3 rule (`true`), or only the Nyquist modes dropped (`false`)
    pub dealias: bool,
    /// time settings
    pub time: TimeConfig,
}

/// The 3D discretisation (see the crate documentation).
pub struct Pseudospectral3d {
    model: Arc<Mixture>,
    fft: Fft3,
    nm: usize,
    /// per spectrum entry: (k_x, k_y, k_z, k²)
    k: Vec<[f64; 4]>,
    /// per spectrum entry: kept by the truncation
    keep: Vec<bool>,
    /// Parseval weight per coefficient of a field (0 where not kept)
    weights: Vec<f64>,
    /// longitudinal block M(|k|) of the reduced mixture, per mode
    lin: Vec<Mat3>,
    /// transverse rate −μk²/(1 + η_s k²), per mode
    transverse: Vec<f64>,
    components: Vec<Component>,
    mu: f64,
    /// η + 4η_s/3
    eta_l: f64,
    eta_s: f64,
    diff: f64,
    grid: Grid,
    parallel: bool,
    evals: usize,
    g: Vec<Vec<f64>>,
    s: Vec<Vec<C>>,
    tmp: Vec<C>,
}

/// Signed wave number of spectrum row `r` of an axis of `n` points.
fn signed(r: usize, n: usize) -> i64 {
    if r <= n / 2 {
        r as i64
    } else {
        r as i64 - n as i64
    }
}

impl Pseudospectral3d {
    /// The discretisation of `cfg` (sizes checked).
    ///
    /// # Errors
    /// [`Spectral3dError::Invalid`] naming the key of an unusable size or parameter.
    pub fn new(model: Arc<Mixture>, cfg: &Spectral3dConfig) -> Result<Self, Spectral3dError> {
        let bad =
            |key: &'static str, value: String, message: &'static str| Spectral3dError::Invalid {
                key,
                value,
                message,
            };
        for (key, n) in ["domain.nx", "domain.ny", "domain.nz"]
            .into_iter()
            .zip(cfg.n)
        {
            if n < 8 || n % 2 != 0 {
                return Err(bad(key, n.to_string(), "must be even and at least 8"));
            }
        }
        for (key, v) in ["domain.Lx", "domain.Ly", "domain.Lz"]
            .into_iter()
            .zip(cfg.l)
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(key, v.to_string(), "must be finite and > 0"));
            }
        }
        for (key, v) in [("params.mu", cfg.mu), ("params.eta_s", cfg.eta_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, v.to_string(), "must be finite and >= 0"));
            }
        }
        let [nx, ny, nz] = cfg.n;
        let parallel = cfg.time.parallel == Parallelism::Threads;
        let fft = Fft3::new(nx, ny, nz, parallel);
        let (mx, nm) = (fft.mx, fft.len());
        let tau = 2.0 * std::f64::consts::PI;
        let dk = cfg.l.map(|l| tau / l);
        let mut k = Vec::with_capacity(nm);
        let mut keep = Vec::with_capacity(nm);
        let mut weights = Vec::with_capacity(nm);
        for iz in 0..nz {
            let mz = signed(iz, nz);
            for iy in 0..ny {
                let my = signed(iy, ny);
                for ix in 0..mx {
                    let (kx, ky, kz) = (ix as f64 * dk[0], my as f64 * dk[1], mz as f64 * dk[2]);
                    k.push([kx, ky, kz, kx * kx + ky * ky + kz * kz]);
                    let kept = if cfg.dealias {
                        3 * ix < nx
                            && 3 * my.unsigned_abs() < ny as u64
                            && 3 * mz.unsigned_abs() < nz as u64
                    } else {
                        ix < nx / 2 && 2 * iy != ny && 2 * iz != nz
                    };
                    keep.push(kept);
                    let w = if ix == 0 || 2 * ix == nx { 1.0 } else { 2.0 };
                    weights.push(if kept { w } else { 0.0 });
                }
            }
        }
        let p = model.params().clone();
        let eta_l = p.eta + 4.0 * cfg.eta_s / 3.0;
        let longitudinal = Mixture::new(MixtureParams {
            B: p.B + 4.0 * cfg.mu / 3.0,
            eta: eta_l,
            ..p.clone()
        })
        .map_err(|e| {
            bad(
                "params",
                e.to_string(),
                "the longitudinal model (B + 4 mu/3, eta + 4 eta_s/3) is invalid",
            )
        })?;
        let lin = k
            .iter()
            .map(|kk| longitudinal.linear_matrix(kk[3].sqrt()))
            .collect();
        let transverse = k
            .iter()
            .enumerate()
            .map(|(m, kk)| {
                if m > 0 {
                    -cfg.mu * kk[3] / (1.0 + cfg.eta_s * kk[3])
                } else {
                    0.0
                }
            })
            .collect();
        let domain = Domain::Box {
            lx: cfg.l[0],
            ly: cfg.l[1],
            lz: cfg.l[2],
            nx,
            ny,
            nz,
        };
        let components = [
            "eps", "omega_x", "omega_y", "omega_z", "rho", "phi", "u_x", "u_y", "u_z",
        ]
        .into_iter()
        .enumerate()
        .map(|(c, name)| Component {
            name,
            len: if c < UX { nm } else { 1 },
        })
        .collect();
        let n = fft.points();
        Ok(Pseudospectral3d {
            diff: model.diffusion(),
            model,
            nm,
            k,
            keep,
            weights,
            lin,
            transverse,
            components,
            mu: cfg.mu,
            eta_l,
            eta_s: cfg.eta_s,
            grid: Grid::nodes(domain),
            parallel,
            evals: 0,
            g: vec![vec![0.0; n]; GRID_SCRATCH],
            s: vec![vec![ZERO; nm]; SPECTRUM_SCRATCH],
            tmp: Vec::with_capacity(nm),
            fft,
        })
    }

    /// The transforms.
    pub fn fft(&self) -> &Fft3 {
        &self.fft
    }

    /// Coefficients of component `c` of `y`.
    fn part<'a>(&self, y: &'a [C], c: usize) -> &'a [C] {
        let nm = self.nm;
        if c >= UX {
            &y[UX * nm + (c - UX)..UX * nm + (c - UX) + 1]
        } else {
            &y[c * nm..(c + 1) * nm]
        }
    }

    /// û (x, y, z components) of state `y`: −i k ε̂/k² + i k × ω̂/k², and ū at k = 0.
    pub fn displacement(&self, y: &[C]) -> [Vec<C>; 3] {
        let (eps, w) = (
            self.part(y, EPS),
            [self.part(y, WX), self.part(y, WY), self.part(y, WZ)],
        );
        let mut u: [Vec<C>; 3] = std::array::from_fn(|_| vec![ZERO; self.nm]);
        for m in 0..self.nm {
            let [kx, ky, kz, k2] = self.k[m];
            if m == 0 {
                for (a, ua) in u.iter_mut().enumerate() {
                    ua[0] = C::new(self.part(y, UX + a)[0].re, 0.0);
                }
                continue;
            }
            let (wx, wy, wz) = (w[0][m], w[1][m], w[2][m]);
            // k × ω
            let c = [ky * wz - kz * wy, kz * wx - kx * wz, kx * wy - ky * wx];
            for (a, (ka, ca)) in [kx, ky, kz].into_iter().zip(c).enumerate() {
                u[a][m] = (-I * ka * eps[m] + I * ca) / k2;
            }
        }
        u
    }

    /// A pointwise kernel `f(range, out chunk)` over whole z-planes, on rayon's threads or on
    /// one (the chunks, and so the results, are the same either way).
    fn planes<F>(&self, out: &mut [f64], f: F)
    where
        F: Fn(std::ops::Range<usize>, &mut [f64]) + Sync + Send,
    {
        let chunk = self.fft.nx * self.fft.ny;
        let run = |(i, o): (usize, &mut [f64])| f(i * chunk..i * chunk + o.len(), o);
        if self.parallel {
            out.par_chunks_mut(chunk).enumerate().for_each(run);
        } else {
            out.chunks_mut(chunk).enumerate().for_each(run);
        }
    }

    /// `f(m, out)` for every spectrum entry, on rayon's threads or on one.
    fn modes<F>(&self, out: &mut [C], f: F)
    where
        F: Fn(usize, &mut C) + Sync + Send,
    {
        let chunk = self.fft.ny * self.fft.mx;
        let run = |(i, o): (usize, &mut [C])| {
            for (q, v) in o.iter_mut().enumerate() {
                f(i * chunk + q, v);
            }
        };
        if self.parallel {
            out.par_chunks_mut(chunk).enumerate().for_each(run);
        } else {
            out.chunks_mut(chunk).enumerate().for_each(run);
        }
    }

    /// The tail of field `f`'s energy (beyond 2/3 of the kept modes along any axis) and its
    /// total, without the mean.
    fn tail_parts(&self, y: &[C], f: usize) -> (f64, f64) {
        let c = self.part(y, self.field_component(f));
        let (nx, ny, nz, mx) = (self.fft.nx, self.fft.ny, self.fft.nz, self.fft.mx);
        let (mut tail, mut all) = (0.0, 0.0);
        for m in 1..self.nm {
            if !self.keep[m] {
                continue;
            }
            let (ix, iy, iz) = (m % mx, (m / mx) % ny, m / (mx * ny));
            let e = self.weights[m] * c[m].norm_sqr();
            all += e;
            let reach = (ix as f64 / (nx as f64 / 3.0))
                .max(signed(iy, ny).unsigned_abs() as f64 / (ny as f64 / 3.0))
                .max(signed(iz, nz).unsigned_abs() as f64 / (nz as f64 / 3.0));
            if reach > 2.0 / 3.0 {
                tail += e;
            }
        }
        (tail, all)
    }
}

impl Discretization for Pseudospectral3d {
    fn model(&self) -> &dyn Model {
        &*self.model
    }

    fn components(&self) -> &[Component] {
        &self.components
    }

    fn blocks(&self) -> Vec<Block> {
        let transverse: Vec<[[f64; 1]; 1]> = self.transverse.iter().map(|&t| [[t]]).collect();
        let mut blocks = vec![Block::from_rows(vec![EPS, RHO, PHI], &self.lin)];
        for c in [WX, WY, WZ] {
            blocks.push(Block::from_rows(vec![c], &transverse));
        }
        blocks
    }

    fn field_component(&self, f: usize) -> usize {
        [EPS, RHO, PHI][f]
    }

    fn norm_groups(&self) -> Vec<Vec<usize>> {
        vec![
            vec![EPS, WX, WY, WZ],
            vec![RHO, UX],
            vec![PHI, UX + 1, UX + 2],
        ]
    }

    fn rhs(&mut self, y: &[C], out: &mut [C]) {
        self.evals += 1;
        let nm = self.nm;
        let mut g = std::mem::take(&mut self.g);
        let mut s = std::mem::take(&mut self.s);
        let mut tmp = std::mem::take(&mut self.tmp);
        // ε, ρ, φ on the grid
        for (f, c) in [EPS, RHO, PHI].into_iter().enumerate() {
            self.fft.inverse_from(self.part(y, c), &mut tmp, &mut g[f]);
        }
        // the stress
        {
            let mut prod = std::mem::take(&mut g[8]);
            let (model, g0, g1, g2) = (&*self.model, &g[0], &g[1], &g[2]);
            self.planes(&mut prod, |r, o| {
                let fl: [&[f64]; 3] = [&g0[r.clone()], &g1[r.clone()], &g2[r]];
                model.stress(&fl, o);
            });
            self.fft.forward(&prod, &mut s[0]);
            g[8] = prod;
        }
        // the velocity v̂ = v̂_L + v̂_T per kept mode (s[1..4]), ε̇ and ω̇
        let (mu, eta_l, eta_s) = (self.mu, self.eta_l, self.eta_s);
        {
            let (eps, w) = (
                self.part(y, EPS),
                [self.part(y, WX), self.part(y, WY), self.part(y, WZ)],
            );
            let (head, rest) = s.split_at_mut(1);
            let (k, keep, sig) = (&self.k, &self.keep, &head[0]);
            let velocity = |m: usize, a: usize| -> C {
                if m == 0 || !keep[m] {
                    return ZERO;
                }
                let [kx, ky, kz, k2] = k[m];
                let kk = [kx, ky, kz];
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                // (k × ω)_a
                let cross = w[c][m] * kk[b] - w[b][m] * kk[c];
                let long = I * kk[a] * (sig[m] + eps[m] * (4.0 * mu / 3.0)) / (1.0 + eta_l * k2);
                long - I * cross * (mu / (1.0 + eta_s * k2))
            };
            for (a, v) in rest[..3].iter_mut().enumerate() {
                self.modes(v, |m, o| *o = velocity(m, a));
            }
            let (o_eps, o_rest) = out.split_at_mut(nm);
            self.modes(o_eps, |m, o| {
                *o = if m == 0 || !keep[m] {
                    ZERO
                } else {
                    let k2 = k[m][3];
                    -(sig[m] + eps[m] * (4.0 * mu / 3.0)) * (k2 / (1.0 + eta_l * k2))
                };
            });
            for (a, o_w) in o_rest.chunks_mut(nm).take(3).enumerate() {
                let wa = w[a];
                self.modes(o_w, |m, o| {
                    *o = if m == 0 || !keep[m] {
                        ZERO
                    } else {
                        let k2 = k[m][3];
                        wa[m] * (-mu * k2 / (1.0 + eta_s * k2))
                    };
                });
            }
        }
        // the mean displacement does not move: a periodic box has no net body force
        for a in 0..3 {
            out[UX * nm + a] = ZERO;
        }
        // v on the grid
        for a in 0..3 {
            let (src, dst) = (&s[1 + a], &mut g[3 + a]);
            self.fft.inverse_from(src, &mut tmp, dst);
        }
        // the sources
        let sources = self.model.has_sources();
        if sources {
            let (mut a, mut b) = (std::mem::take(&mut g[6]), std::mem::take(&mut g[7]));
            let (model, xf) = (&*self.model, self.grid.x());
            let (g0, g1, g2) = (&g[0], &g[1], &g[2]);
            // a and b side by side: the kernel runs plane by plane over both
            let chunk = self.fft.nx * self.fft.ny;
            let run = |(i, (oa, ob)): (usize, (&mut [f64], &mut [f64]))| {
                let r = i * chunk..i * chunk + oa.len();
                let fl: [&[f64]; 3] = [&g0[r.clone()], &g1[r.clone()], &g2[r.clone()]];
                let mut outs: [&mut [f64]; 2] = [oa, ob];
                model.sources(&xf[r], &fl, &mut outs);
            };
            if self.parallel {
                a.par_chunks_mut(chunk)
                    .zip(b.par_chunks_mut(chunk))
                    .enumerate()
                    .for_each(run);
            } else {
                a.chunks_mut(chunk)
                    .zip(b.chunks_mut(chunk))
                    .enumerate()
                    .for_each(run);
            }
            g[6] = a;
            g[7] = b;
        }
        // the species: −i k·(ρ v)^ − D k² ρ̂ + ŝ per kept mode
        for (d, comp) in [RHO, PHI].into_iter().enumerate() {
            let mut prod = std::mem::take(&mut g[8]);
            for a in 0..3 {
                let (gf, v) = (&g[1 + d], &g[3 + a]);
                self.planes(&mut prod, |r, o| {
                    for ((z, f), v) in o.iter_mut().zip(&gf[r.clone()]).zip(&v[r]) {
                        *z = f * v;
                    }
                });
                self.fft.forward(&prod, &mut s[4 + a]);
            }
            g[8] = prod;
            if sources {
                self.fft.forward(&g[6 + d], &mut s[7]);
            }
            let (k, keep, diff) = (&self.k, &self.keep, self.diff);
            let yd = self.part(y, comp);
            let (fx, fy, fz, src) = (&s[4], &s[5], &s[6], &s[7]);
            self.modes(&mut out[comp * nm..(comp + 1) * nm], |m, o| {
                *o = if keep[m] {
                    let [kx, ky, kz, k2] = k[m];
                    let v = -I * (fx[m] * kx + fy[m] * ky + fz[m] * kz) - yd[m] * (diff * k2);
                    if sources {
                        v + src[m]
                    } else {
                        v
                    }
                } else {
                    ZERO
                };
            });
        }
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
        if c >= UX {
            1.0
        } else {
            self.weights[m]
        }
    }

    fn grid(&self) -> &Grid {
        &self.grid
    }

    fn to_grid(&mut self, c: &[C], out: &mut Vec<f64>) {
        out.resize(self.fft.points(), 0.0);
        let mut tmp = std::mem::take(&mut self.tmp);
        self.fft.inverse_from(&c[..self.nm], &mut tmp, out);
        self.tmp = tmp;
    }

    fn project(&self, y: &mut [C]) {
        let nm = self.nm;
        for c in [EPS, WX, WY, WZ, RHO, PHI] {
            for m in 0..nm {
                if !self.keep[m] {
                    y[c * nm + m] = ZERO;
                }
            }
        }
        // ε and ω have zero mean (u is periodic up to its mean)
        for c in [EPS, WX, WY, WZ] {
            y[c * nm] = ZERO;
        }
        for q in UX * nm..UX * nm + 3 {
            y[q] = C::new(y[q].re, 0.0);
        }
    }

    fn tail_fraction(&self, y: &[C], f: usize) -> Option<f64> {
        let (tail, all) = self.tail_parts(y, f);
        Some(if all > 0.0 { tail / all } else { 0.0 })
    }
}

/// The 3D stepper for M5: the IMEX stepper over [`Pseudospectral3d`].
pub type Spectral3dStepper = ImexStepper<Pseudospectral3d>;

/// Builds the stepper from grid values `initial[f][j]` (row-major nz × ny × nx) of ε, ρ, φ.
/// The initial displacement is the curl-free one with this ε and zero mean.
///
/// # Errors
/// [`Spectral3dError`] on unusable sizes, parameters or initial fields.
pub fn new_stepper(
    model: Arc<Mixture>,
    cfg: &Spectral3dConfig,
    initial: &[Vec<f64>],
) -> Result<Spectral3dStepper, Spectral3dError> {
    let names = model.field_names();
    let disc = Pseudospectral3d::new(model, cfg)?;
    let (n, nm) = (disc.fft.points(), disc.nm);
    let mut y0 = vec![ZERO; 6 * nm + 3];
    for f in 0..3 {
        let u = initial.get(f).map(Vec::as_slice).unwrap_or(&[]);
        if u.len() != n {
            return Err(Spectral3dError::Initial {
                field: names[f],
                message: format!("{} values, the grid has nx × ny × nz = {n}", u.len()),
            });
        }
        if u.iter().any(|v| !v.is_finite()) {
            return Err(Spectral3dError::Initial {
                field: names[f],
                message: "not finite".into(),
            });
        }
        let c = [EPS, RHO, PHI][f];
        disc.fft.forward(u, &mut y0[c * nm..(c + 1) * nm]);
    }
    Ok(ImexStepper::new(disc, cfg.time, y0))
}

/// The curl ω of the displacement of a stepper, on the grid (x, y, z components).
pub fn curl(st: &mut Spectral3dStepper) -> [Vec<f64>; 3] {
    std::array::from_fn(|a| {
        let c = st.component(WX + a).to_vec();
        let mut out = vec![];
        st.disc.to_grid(&c, &mut out);
        out
    })
}

/// Sets the curl ω of a stepper's displacement from its grid values (the transverse part;
/// its divergence-free part is kept, the rest projected out per mode).
///
/// # Panics
/// If a component does not have nx × ny × nz values.
pub fn set_curl(st: &mut Spectral3dStepper, omega: [&[f64]; 3]) {
    let d = &st.disc;
    let nm = d.nm;
    let mut spec: [Vec<C>; 3] = std::array::from_fn(|_| vec![ZERO; nm]);
    for (a, w) in omega.iter().enumerate() {
        assert_eq!(w.len(), d.fft.points(), "set_curl: grid size");
        d.fft.forward(w, &mut spec[a]);
    }
    // the divergence-free part: ω − k (k·ω)/k²
    for m in 1..nm {
        let [kx, ky, kz, k2] = d.k[m];
        let dot = (spec[0][m] * kx + spec[1][m] * ky + spec[2][m] * kz) / k2;
        for (a, ka) in [kx, ky, kz].into_iter().enumerate() {
            spec[a][m] -= dot * ka;
        }
    }
    let mut y = st.state().to_vec();
    for (a, sp) in spec.iter().enumerate() {
        y[(WX + a) * nm..(WX + a + 1) * nm].copy_from_slice(sp);
    }
    st.set_state(y);
}

/// The displacement of a stepper on the grid (x, y, z components).
pub fn displacement(st: &mut Spectral3dStepper) -> [Vec<f64>; 3] {
    let u = st.disc.displacement(st.state());
    let mut tmp = vec![];
    u.map(|ua| {
        let mut out = vec![0.0; st.disc.fft.points()];
        st.disc.fft.inverse_from(&ua, &mut tmp, &mut out);
        out
    })
}

/// Index of the wave numbers (m_x ≥ 0, m_y, m_z) in a field's spectrum.
pub fn mode_index(st: &Spectral3dStepper, mx: usize, my: i64, mz: i64) -> usize {
    st.disc.fft.index(mx, my, mz)
}
