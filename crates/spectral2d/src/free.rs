//! The free cell: a body with a traction-free, closed boundary inside the periodic box, by the
//! diffuse-domain method (Li, Lowengrub, Rätz & Voigt, Commun. Math. Sci. 7, 2009).
//!
//! A smooth indicator ψ (1 in the cell, 0 outside, a tanh profile of the signed distance with
//! interface width w) weights every term; outside, a residual δ keeps the problem solvable:
//! ψ_δ = ψ + δ (1 − ψ). With the total stress σ = σ_el(ε, ρ, φ) I + 2μ ε̃ + η ε̇ I + 2η_s dε̃/dt,
//! the force balance becomes
//!
//! ```text
//! (ψ_δ + Γ_a) v − ∇·[ψ_δ (η (∇·v) I + 2 η_s ε̃(v))] = ∇·[ψ_δ (σ_el I + 2 μ ε̃(u))] − κ_a u
//! ```
//!
//! with the anchors' tether stiffness κ_a(x) and friction Γ_a(x) on their spots. It has
//! variable coefficients, so it is solved by preconditioned conjugate gradients on the kept
//! Fourier modes: the operator is symmetric positive definite in the Parseval inner product (a
//! product D* W D of spectral derivatives and pointwise weights, plus friction), and its
//! preconditioner is the exact per-mode inverse of the same operator with ψ_δ = 1 (the
//! periodic sheet's). The species are carried as their mass densities c = ψ_δ ρ:
//!
//! ```text
//! ∂t c = D ∇²c − ∇·[c (v + D ∇ ln ψ_δ)] + ψ S(ε, c/ψ_δ)
//! ```
//!
//! (the weighted flux ψ_δ (D∇ρ − ρ v) in divergence form), so the total mass ∫c changes only by
//! the turnover, to round-off, and the drift D ∇ ln ψ_δ (at most 2D/w) is what closes the
//! boundary to the species.

use crate::fft2::Fft2;
use crate::Lattice;
use num_complex::Complex64 as C;
use stresslet_model::Model;

const ZERO: C = C::new(0.0, 0.0);
const I: C = C::new(0.0, 1.0);

/// One anchor of a free cell: its spot's profile on the grid (values in [0, 1], row-major
/// ny × nx), its tether stiffness κ (force −κ u) and its friction Γ (force −Γ v).
#[derive(Debug, Clone, PartialEq)]
pub struct AnchorSpot {
    /// profile χ(x) of the spot
    pub profile: Vec<f64>,
    /// tether stiffness κ
    pub kappa: f64,
    /// friction Γ
    pub friction: f64,
}

/// Settings of a free cell (the diffuse-domain problem; see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct FreeCellConfig {
    /// the indicator ψ ∈ [0, 1] on the grid (row-major ny × nx)
    pub psi: Vec<f64>,
    /// residual weight δ outside the cell (0 < δ ≤ 1)
    pub residual: f64,
    /// anchors
    pub anchors: Vec<AnchorSpot>,
    /// relative residual at which the force balance's conjugate gradients stop
    pub tol: f64,
    /// most conjugate-gradient iterations per solve
    pub max_iter: usize,
}

/// The residual of the species' weight outside the cell: what the concentration ρ = c/ψ_s is
/// divided by there. Their drift D ∇ ln ψ_s is bounded by 4D/w whatever δ_s, so it can be far
/// below the mechanical residual δ; it bounds the mass the empty outside can take up (its share
/// at equilibrium is δ_s times the outside area over the cell's).
pub const SPECIES_RESIDUAL: f64 = 1e-6;

/// A weight ψ + δ(1 − ψ) of the indicator ψ: the mechanical one (δ = `cell.residual`) or the
/// species' one (δ = [`SPECIES_RESIDUAL`]).
pub fn cell_weight(psi: f64, residual: f64) -> f64 {
    psi + residual * (1.0 - psi)
}

/// The isotropic stress of a free cell's force balance at a point: ψ_δ σ_el(ε, 0, 0) +
/// ψ (σ_el(ε, ρ, φ) − σ_el(ε, 0, 0)), the passive part weighted by ψ_δ (`weight`) and the
/// active part acting inside only, from σ_el (`sigma`) and its passive part (`passive`).
pub fn weighted_isotropic(weight: f64, psi: f64, sigma: f64, passive: f64) -> f64 {
    weight * sigma - (weight - psi) * (sigma - passive)
}

/// The isotropic stress a free cell's force balance sees, on the grid, from a state's strain
/// `eps` and its species' mass densities c = ψ_s ρ (what a run writes for ρ and φ): the
/// concentrations ρ = c/ψ_s, the model's stress of them and its passive part, combined by
/// [`weighted_isotropic`]. What the stepper's right-hand side forms, for analyses of a run.
pub fn cell_isotropic_stress(
    model: &dyn Model,
    psi: &[f64],
    residual: f64,
    eps: &[f64],
    mass: [&[f64]; 2],
) -> Vec<f64> {
    let n = psi.len();
    let conc = |c: &[f64]| -> Vec<f64> {
        c.iter()
            .zip(psi)
            .map(|(c, &p)| c / cell_weight(p, SPECIES_RESIDUAL))
            .collect()
    };
    let (rho, phi, zeros) = (conc(mass[0]), conc(mass[1]), vec![0.0; n]);
    let (mut sigma, mut passive) = (vec![0.0; n], vec![0.0; n]);
    model.stress(&[eps, &rho, &phi], &mut sigma);
    model.stress(&[eps, &zeros, &zeros], &mut passive);
    (0..n)
        .map(|j| weighted_isotropic(cell_weight(psi[j], residual), psi[j], sigma[j], passive[j]))
        .collect()
}

/// The spectral geometry the operator needs (borrowed from the discretisation).
pub(crate) struct Modes<'a> {
    pub fft: &'a Fft2,
    /// per spectrum entry: (k_x, k_y, k²)
    pub k: &'a [(f64, f64, f64)],
    pub keep: &'a [bool],
    /// Parseval weights (0 where a mode is not kept)
    pub weights: &'a [f64],
    /// spectrum columns holding kept modes
    pub cols: usize,
    /// bulk and shear viscosity (the moduli B and μ for the static problem)
    pub eta: f64,
    pub eta_s: f64,
    /// the friction the preconditioner assumes (1: the stepper's Γ = 1; 0: statics)
    pub friction: f64,
}

/// A vector field's two spectra.
type Pair = [Vec<C>; 2];

/// The free cell's coefficients and the force balance's workspace.
pub(crate) struct FreeCell {
    /// ψ
    pub psi: Vec<f64>,
    /// ψ_δ
    pub weight: Vec<f64>,
    /// the species' weight ψ + δ_s (1 − ψ), δ_s = [`SPECIES_RESIDUAL`]: c = ψ_s ρ
    pub species_weight: Vec<f64>,
    /// the species' drift D ∇ ln ψ_s (x and y)
    pub drift: [Vec<f64>; 2],
    /// Σ κ_i χ_i (`None` without anchors)
    pub kappa: Option<Vec<f64>>,
    /// ψ_δ + Σ Γ_i χ_i: the friction of the force balance
    pub friction: Vec<f64>,
    /// the preconditioner's pointwise scaling 1/√(ψ_δ + Σ Γ_i χ_i): S P⁻¹ S undoes the
    /// contrast between the cell, the residual outside and the anchors (4× fewer iterations
    /// than P⁻¹ alone at δ = 1e-2, 3–6× at 1e-3 to 1e-6), at 8 transforms per application;
    /// `None`: P⁻¹ alone
    pub scale: Option<Vec<f64>>,
    pub anchors: Vec<AnchorSpot>,
    tol: f64,
    max_iter: usize,
    /// iterations of the last solve, and of all solves
    pub last_iterations: usize,
    pub iterations: usize,
    pub solves: usize,
    /// whether the last solve missed its tolerance
    pub failed: bool,
    /// solves that missed their tolerance, and the relative residual and iterations of the
    /// last of them
    pub failures: usize,
    pub failed_residual: f64,
    pub failed_iterations: usize,
    // workspace: the solution, residual, preconditioned residual, direction and its image
    pub x: Pair,
    r: Pair,
    z: Pair,
    p: Pair,
    ap: Pair,
    /// spectra of the divergence and the two shear rates
    sd: [Vec<C>; 3],
    /// grids of the divergence, the two shear rates, v_x and v_y
    gd: [Vec<f64>; 5],
    tmp: Vec<C>,
    /// grids the right-hand side fills: ρ, φ (concentrations), σ_el, the two shear strains
    pub conc: [Vec<f64>; 2],
    pub sigma: Vec<f64>,
    /// σ_el(ε, 0, 0), the passive part of σ_el, and zeros to form it from
    pub passive: Vec<f64>,
    pub zeros: Vec<f64>,
    pub strain: [Vec<f64>; 2],
}

/// Bytes a free cell adds to a stepper on an nx × ny grid with `anchors` anchors.
pub fn memory_estimate(nx: usize, ny: usize, anchors: usize) -> f64 {
    let n = (nx * ny) as f64;
    let nm = (ny * (nx / 2 + 1)) as f64;
    (19.0 + anchors as f64) * n * 8.0 + 14.0 * nm * 16.0
}

impl FreeCell {
    /// The coefficients on an nx × ny grid of a box lx × ly, for a species diffusivity `diff`.
    pub(crate) fn new(cfg: &FreeCellConfig, fft: &Fft2, lx: f64, ly: f64, diff: f64) -> Self {
        let (nx, ny, nm) = (fft.nx, fft.ny, fft.len());
        let n = nx * ny;
        let delta = cfg.residual;
        let weight: Vec<f64> = cfg.psi.iter().map(|&p| cell_weight(p, delta)).collect();
        let species_weight: Vec<f64> = cfg
            .psi
            .iter()
            .map(|&p| cell_weight(p, SPECIES_RESIDUAL))
            .collect();
        // D ∇ ln ψ_s, spectrally (ln ψ_s is as smooth as ψ on the scale w, and periodic)
        let ln: Vec<f64> = species_weight.iter().map(|w| w.ln()).collect();
        let mut spec = vec![ZERO; nm];
        fft.forward(&ln, &mut spec);
        let (dkx, dky) = (
            2.0 * std::f64::consts::PI / lx,
            2.0 * std::f64::consts::PI / ly,
        );
        let mx = fft.mx;
        let mut drift = [vec![0.0; n], vec![0.0; n]];
        for (axis, d) in drift.iter_mut().enumerate() {
            let mut s = spec.clone();
            for (m, z) in s.iter_mut().enumerate() {
                let (r, c) = (m / mx, m % mx);
                let iy = if r <= ny / 2 {
                    r as f64
                } else {
                    r as f64 - ny as f64
                };
                // the Nyquist modes have no derivative
                let kk = if axis == 0 {
                    if 2 * c == nx {
                        0.0
                    } else {
                        c as f64 * dkx
                    }
                } else if 2 * r == ny {
                    0.0
                } else {
                    iy * dky
                };
                *z *= I * (kk * diff);
            }
            fft.inverse(&mut s, d);
        }
        let kappa = (!cfg.anchors.is_empty()).then(|| {
            (0..n)
                .map(|j| cfg.anchors.iter().map(|a| a.kappa * a.profile[j]).sum())
                .collect()
        });
        let friction: Vec<f64> = (0..n)
            .map(|j| {
                weight[j]
                    + cfg
                        .anchors
                        .iter()
                        .map(|a| a.friction * a.profile[j])
                        .sum::<f64>()
            })
            .collect();
        let pair = || [vec![ZERO; nm], vec![ZERO; nm]];
        let scale = Some(friction.iter().map(|f| 1.0 / f.sqrt()).collect());
        FreeCell {
            scale,
            psi: cfg.psi.clone(),
            weight,
            species_weight,
            passive: vec![0.0; n],
            zeros: vec![0.0; n],
            drift,
            kappa,
            friction,
            anchors: cfg.anchors.clone(),
            tol: cfg.tol,
            max_iter: cfg.max_iter,
            last_iterations: 0,
            iterations: 0,
            solves: 0,
            failed: false,
            failures: 0,
            failed_residual: 0.0,
            failed_iterations: 0,
            x: pair(),
            r: pair(),
            z: pair(),
            p: pair(),
            ap: pair(),
            sd: [vec![ZERO; nm], vec![ZERO; nm], vec![ZERO; nm]],
            gd: [
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
            ],
            tmp: vec![ZERO; nm],
            conc: [vec![0.0; n], vec![0.0; n]],
            sigma: vec![0.0; n],
            strain: [vec![0.0; n], vec![0.0; n]],
        }
    }

    /// The Parseval inner product of two vector fields on the kept modes.
    fn dot(modes: &Modes<'_>, a: &Pair, b: &Pair) -> f64 {
        let mut s = 0.0;
        for c in 0..2 {
            for (m, w) in modes.weights.iter().enumerate() {
                if *w > 0.0 {
                    s += w * (a[c][m].conj() * b[c][m]).re;
                }
            }
        }
        s
    }

    /// `out = S P⁻¹ S r`, with the pointwise scaling S when there is one.
    fn precondition_scaled(&mut self, modes: &Modes<'_>) {
        let Some(scale) = &self.scale else {
            Self::precondition(modes, &self.r, &mut self.z);
            return;
        };
        let (fft, cols, nx) = (modes.fft, modes.cols, modes.fft.nx);
        let row = |r: usize| r * nx..(r + 1) * nx;
        // S r on the kept modes, into ap (free here: apply overwrites it)
        let scaled = |src: &[C], grid: &mut Vec<f64>, tmp: &mut Vec<C>, dst: &mut [C]| {
            fft.inverse_from_pruned(src, tmp, grid, cols);
            let g = &*grid;
            fft.forward_fused(
                |r, o| {
                    for (k, j) in row(r).enumerate() {
                        o[k] = scale[j] * g[j];
                    }
                },
                dst,
                cols,
            );
            for (d, keep) in dst.iter_mut().zip(modes.keep) {
                if !keep {
                    *d = ZERO;
                }
            }
        };
        for c in 0..2 {
            scaled(&self.r[c], &mut self.gd[c], &mut self.tmp, &mut self.ap[c]);
        }
        Self::precondition(modes, &self.ap, &mut self.z);
        for c in 0..2 {
            let z = std::mem::take(&mut self.z[c]);
            let mut out = std::mem::take(&mut self.ap[c]);
            scaled(&z, &mut self.gd[c], &mut self.tmp, &mut out);
            self.z[c] = out;
            self.ap[c] = z;
        }
    }

    /// `out = P⁻¹ r`: the exact inverse of the operator with ψ_δ = 1 and no anchors, per mode.
    fn precondition(modes: &Modes<'_>, r: &Pair, out: &mut Pair) {
        let (eta_l, eta_s, f0) = (modes.eta + modes.eta_s, modes.eta_s, modes.friction);
        for m in 0..r[0].len() {
            let (kx, ky, k2) = modes.k[m];
            let (gx, gy) = (r[0][m], r[1][m]);
            let (a, b) = if !modes.keep[m] {
                (ZERO, ZERO)
            } else if m == 0 {
                (gx, gy)
            } else {
                let l = (gx * kx + gy * ky) / k2;
                let (lx, ly) = (l * kx, l * ky);
                let (dl, dt) = (1.0 / (f0 + eta_l * k2), 1.0 / (f0 + eta_s * k2));
                (lx * dl + (gx - lx) * dt, ly * dl + (gy - ly) * dt)
            };
            out[0][m] = a;
            out[1][m] = b;
        }
    }

    /// `out = A x` (see the module documentation), on the kept modes.
    fn apply(&mut self, modes: &Modes<'_>, which: Which) {
        let (eta, eta_s, cols) = (modes.eta, modes.eta_s, modes.cols);
        let x = match which {
            Which::X => &self.x,
            Which::P => &self.p,
        };
        for m in 0..x[0].len() {
            let (kx, ky, _) = modes.k[m];
            let (a, b) = (I * kx * x[0][m], I * ky * x[0][m]);
            let (c, d) = (I * kx * x[1][m], I * ky * x[1][m]);
            self.sd[0][m] = a + d;
            self.sd[1][m] = a - d;
            self.sd[2][m] = b + c;
        }
        let fft = modes.fft;
        for (s, g) in self.sd.iter().zip(self.gd.iter_mut()) {
            fft.inverse_from_pruned(s, &mut self.tmp, g, cols);
        }
        fft.inverse_from_pruned(&x[0], &mut self.tmp, &mut self.gd[3], cols);
        fft.inverse_from_pruned(&x[1], &mut self.tmp, &mut self.gd[4], cols);
        let nx = fft.nx;
        let (w, f, gd) = (&self.weight, &self.friction, &self.gd);
        // the viscous stress T and the friction, formed inside their transforms
        let out = &mut self.ap;
        let mut t = [
            std::mem::take(&mut self.sd[0]),
            std::mem::take(&mut self.sd[1]),
            std::mem::take(&mut self.sd[2]),
        ];
        let row = |r: usize| r * nx..(r + 1) * nx;
        fft.forward_fused(
            |r, o| {
                for (k, j) in row(r).enumerate() {
                    o[k] = w[j] * (eta * gd[0][j] + eta_s * gd[1][j]);
                }
            },
            &mut t[0],
            cols,
        );
        fft.forward_fused(
            |r, o| {
                for (k, j) in row(r).enumerate() {
                    o[k] = w[j] * (eta * gd[0][j] - eta_s * gd[1][j]);
                }
            },
            &mut t[1],
            cols,
        );
        fft.forward_fused(
            |r, o| {
                for (k, j) in row(r).enumerate() {
                    o[k] = w[j] * eta_s * gd[2][j];
                }
            },
            &mut t[2],
            cols,
        );
        for (c, grid) in [(0, &gd[3]), (1, &gd[4])] {
            fft.forward_fused(
                |r, o| {
                    for (k, j) in row(r).enumerate() {
                        o[k] = f[j] * grid[j];
                    }
                },
                &mut out[c],
                cols,
            );
        }
        for m in 0..out[0].len() {
            if modes.keep[m] {
                let (kx, ky, _) = modes.k[m];
                out[0][m] -= I * (kx * t[0][m] + ky * t[2][m]);
                out[1][m] -= I * (kx * t[2][m] + ky * t[1][m]);
            } else {
                out[0][m] = ZERO;
                out[1][m] = ZERO;
            }
        }
        self.sd = t;
    }

    /// Solves A v = g for v (into `self.x`) by preconditioned conjugate gradients, from the
    /// preconditioner's answer P⁻¹ g (exact where ψ_δ = 1). Deterministic: the same g gives
    /// the same bits.
    pub(crate) fn solve(&mut self, modes: &Modes<'_>, g: &Pair) {
        self.solves += 1;
        self.failed = false;
        let gnorm = Self::dot(modes, g, g).sqrt();
        if gnorm == 0.0 {
            self.x.iter_mut().for_each(|c| c.fill(ZERO));
            self.last_iterations = 0;
            return;
        }
        // start from the preconditioner's answer
        self.r[0].copy_from_slice(&g[0]);
        self.r[1].copy_from_slice(&g[1]);
        self.precondition_scaled(modes);
        self.x[0].copy_from_slice(&self.z[0]);
        self.x[1].copy_from_slice(&self.z[1]);
        self.apply(modes, Which::X);
        for c in 0..2 {
            for m in 0..g[c].len() {
                self.r[c][m] = g[c][m] - self.ap[c][m];
            }
        }
        self.precondition_scaled(modes);
        self.p = self.z.clone();
        let mut rz = Self::dot(modes, &self.r, &self.z);
        let mut it = 0;
        while Self::dot(modes, &self.r, &self.r).sqrt() > self.tol * gnorm {
            if it >= self.max_iter {
                self.failed = true;
                break;
            }
            it += 1;
            self.apply(modes, Which::P);
            let pap = Self::dot(modes, &self.p, &self.ap);
            if pap.is_nan() || pap <= 0.0 {
                self.failed = true;
                break;
            }
            let alpha = rz / pap;
            for c in 0..2 {
                for m in 0..g[c].len() {
                    self.x[c][m] += alpha * self.p[c][m];
                    self.r[c][m] -= alpha * self.ap[c][m];
                }
            }
            self.precondition_scaled(modes);
            let rz_new = Self::dot(modes, &self.r, &self.z);
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..2 {
                for m in 0..g[c].len() {
                    self.p[c][m] = self.z[c][m] + beta * self.p[c][m];
                }
            }
        }
        self.last_iterations = it;
        self.iterations += it;
        if self.failed {
            self.failures += 1;
            self.failed_residual = Self::dot(modes, &self.r, &self.r).sqrt() / gnorm;
            self.failed_iterations = it;
        }
    }
}

impl FreeCell {
    /// Each anchor's reaction force P_i = −∫ χ_i (κ_i u + Γ_i v) dA, and the substrate's
    /// friction ∫ ψ_δ v dA, from the grids of u and v and the cell area of a grid point
    /// (Σ_i P_i equals the friction up to the solver's tolerance: the force balance integrated
    /// over the periodic box).
    pub(crate) fn reactions(
        &self,
        u: (&[f64], &[f64]),
        v: (&[f64], &[f64]),
        da: f64,
    ) -> (Vec<[f64; 2]>, [f64; 2]) {
        let forces = self
            .anchors
            .iter()
            .map(|a| {
                let (mut fx, mut fy) = (0.0, 0.0);
                for (j, chi) in a.profile.iter().enumerate() {
                    if *chi > 0.0 {
                        fx -= chi * (a.kappa * u.0[j] + a.friction * v.0[j]);
                        fy -= chi * (a.kappa * u.1[j] + a.friction * v.1[j]);
                    }
                }
                [fx * da, fy * da]
            })
            .collect();
        let (mut gx, mut gy) = (0.0, 0.0);
        for (j, w) in self.weight.iter().enumerate() {
            gx += w * v.0[j];
            gy += w * v.1[j];
        }
        (forces, [gx * da, gy * da])
    }
}

/// Which vector [`FreeCell::apply`] maps.
#[derive(Clone, Copy)]
enum Which {
    X,
    P,
}

/// The static displacement of a free cell under an active pressure p(x): the solution of
/// ∇·[ψ_δ ((B ε + p) I + 2 μ ε̃(u))] = 0 with zero mean, on an nx × ny grid of the box lx × ly
/// (the 2/3 rule, as the stepper), by the same operator and conjugate gradients as the
/// stepper's force balance with the moduli in place of the viscosities and no friction.
/// Returns u_x, u_y on the grid and the iterations; the diffuse-domain benchmark.
#[allow(clippy::too_many_arguments)]
pub fn equilibrium(
    (nx, ny): (usize, usize),
    (lx, ly): (f64, f64),
    psi: &[f64],
    residual: f64,
    (b, mu): (f64, f64),
    pressure: &[f64],
    tol: f64,
    max_iter: usize,
) -> (Vec<f64>, Vec<f64>, usize, bool) {
    let fft = Fft2::new(nx, ny, false);
    let nm = fft.len();
    let Lattice {
        k,
        mut keep,
        mut weights,
        kept_cols: cols,
    } = Lattice::new(&fft, (lx, ly), true);
    // the mean is fixed (no friction holds it)
    keep[0] = false;
    weights[0] = 0.0;
    let cfg = FreeCellConfig {
        psi: psi.to_vec(),
        residual,
        anchors: vec![],
        tol,
        max_iter,
    };
    let mut cell = FreeCell::new(&cfg, &fft, lx, ly, 0.0);
    cell.friction.iter_mut().for_each(|f| *f = 0.0);
    if let Some(s) = &mut cell.scale {
        s.iter_mut()
            .zip(&cell.weight)
            .for_each(|(s, w)| *s = 1.0 / w.sqrt());
    }
    let modes = Modes {
        fft: &fft,
        k: &k,
        keep: &keep,
        weights: &weights,
        cols,
        eta: b,
        eta_s: mu,
        friction: 0.0,
    };
    // the force ∇(ψ_δ p)
    let wp: Vec<f64> = cell
        .weight
        .iter()
        .zip(pressure)
        .map(|(w, p)| w * p)
        .collect();
    let mut spec = vec![ZERO; nm];
    fft.forward(&wp, &mut spec);
    let mut g = [vec![ZERO; nm], vec![ZERO; nm]];
    for m in 0..nm {
        if keep[m] {
            let (kx, ky, _) = k[m];
            g[0][m] = I * kx * spec[m];
            g[1][m] = I * ky * spec[m];
        }
    }
    cell.solve(&modes, &g);
    let (mut ux, mut uy) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
    let mut x = cell.x.clone();
    fft.inverse(&mut x[0], &mut ux);
    fft.inverse(&mut x[1], &mut uy);
    (ux, uy, cell.last_iterations, cell.failed)
}
