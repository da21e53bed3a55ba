//! The semi-discrete equations on a moving mesh.
//!
//! **Coordinates.** N nodes x_j(t) at computational coordinates ξ_j = j/N on a periodic line
//! (x_{j+N} = x_j + L). Every derivative is taken in ξ on the uniform computational grid with
//! fourth-order stencils and mapped, ∂x = (1/J) ∂ξ with J = x_ξ, so a mesh that spreads a
//! narrow structure over many nodes resolves it at fourth order.
//!
//! **Conservation.** Each field is carried as Q = J q, and every equation is in flux form in
//! ξ (the arbitrary Lagrangian–Eulerian form of a conservation law `q_t + f_x = s`):
//!
//! ```text
//! dQ_j/dt = −(G_{j+½} − G_{j−½})/Δξ + J_j s_j,     G = f − q ẋ
//! ```
//!
//! so Σ_j Q_j Δξ changes only by the sources: with turnover off, ∫ρ and ∫φ are exact to
//! round-off. J_j is the fourth-order central difference of x, and the mesh-velocity part of
//! the flux uses that difference's own flux form, so the discrete geometric conservation law
//! holds exactly and a uniform state stays uniform on any moving mesh.
//!
//! **Fluxes.** A first-derivative flux F (advection relative to the mesh, ∂x σ, the strain's
//! −v) enters through H(F)_{j+½} = (−F_{j−1} + 7F_j + 7F_{j+1} − F_{j+2})/12, whose differences
//! are the fourth-order central difference of F. A diffusive flux g = q_ξ/J is taken at the
//! half points with the fourth-order midpoint derivative and corrected to the flux whose
//! differences are fourth order, ĝ_{j+½} = (−g_{j−½} + 26 g_{j+½} − g_{j+3/2})/24; unlike the
//! square of a central difference it damps the grid's highest mode.
//!
//! **Force balance.** (1 − η∂xx) v = ∂x σ at every node, multiplied by J: an algebraic equation
//! for the nodal v (the system is an index-1 DAE).
//!
//! **Mesh.** ẋ = v + w: the nodes are carried by the elastomer (so they gather where the
//! material contracts) and relaxed towards equidistribution of a monitor M,
//! w_j = [M_{j+½}(x_{j+1} − x_j) − M_{j−½}(x_j − x_{j−1})] / (τ Δξ² M̄_j) (MMPDE5 with the
//! 1/M normalisation). M and τ are evaluated from the state at the start of each step and held
//! during it (a lagged monitor): within a step the mesh equation is linear in x.

use std::sync::Arc;
use stresslet_model::{views, Model};

/// How far a node's equations reach: the divergence of a corrected diffusive flux takes node
/// values at j − 3 … j + 3, each a conserved value over J, which takes positions two further.
pub(crate) const REACH: usize = 5;

/// How the mesh moves and what it resolves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshSettings {
    /// τ0: the mesh's relaxation time in units of the fastest strain rate's time scale,
    /// τ = τ0 / (1 + max |∂x v|).
    pub tau: f64,
    /// Passes of the (1, 2, 1)/4 filter over the monitor.
    pub smoothing: usize,
    /// Weight of the solution-adaptive part of the monitor against its uniform floor 1
    /// (1: a third of the nodes stay uniform, two thirds follow the structures).
    pub weight: f64,
    /// The monitor follows the state within a step (`true`), or is held from the step's start.
    pub live: bool,
}

impl Default for MeshSettings {
    fn default() -> Self {
        MeshSettings {
            tau: 1e-2,
            smoothing: 4,
            weight: 1.0,
            live: true,
        }
    }
}

/// The discretised problem: model, mesh size and the lagged monitor.
pub struct Disc {
    pub(crate) model: Arc<dyn Model>,
    /// nodes
    pub(crate) n: usize,
    /// period
    pub(crate) l: f64,
    /// fields
    pub(crate) nf: usize,
    /// unknowns per node: x, the nf conserved fields, v
    pub(crate) m: usize,
    strain: bool,
    eta: f64,
    diff: f64,
    pub(crate) settings: MeshSettings,
    /// the monitor at the half points j + ½ (held during a step)
    monitor: Vec<f64>,
    /// τ (held during a step)
    tau: f64,
    // scratch, one per node (or half point)
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    jac: Vec<f64>,
    jh: Vec<f64>,
    q: Vec<Vec<f64>>,
    sigma: Vec<f64>,
    src: Vec<Vec<f64>>,
    xdot: Vec<f64>,
    flux: Vec<f64>,
    g: Vec<f64>,
    xs: Vec<f64>,
}

impl Disc {
    /// The problem on `n` nodes of a periodic line of length `l`.
    pub fn new(model: Arc<dyn Model>, n: usize, l: f64, settings: MeshSettings) -> Self {
        let nf = model.n_fields();
        let strain = model.has_strain();
        let (eta, diff) = (model.eta(), model.diffusion());
        Disc {
            model,
            n,
            l,
            nf,
            m: nf + 2,
            strain,
            eta,
            diff,
            settings,
            monitor: vec![1.0; n],
            tau: settings.tau,
            scratch: Scratch::default(),
        }
    }

    /// Index of node j's unknown `k` (0: x, 1 ..= nf: the conserved fields, nf + 1: v).
    #[inline]
    pub(crate) fn at(&self, j: usize, k: usize) -> usize {
        j * self.m + k
    }

    /// Node position x_{j} for any integer j (periodic, unwrapped).
    #[inline]
    fn xw(&self, y: &[f64], j: isize) -> f64 {
        let n = self.n as isize;
        let k = j.rem_euclid(n);
        y[k as usize * self.m] + self.l * ((j - k) / n) as f64
    }

    /// The periodic index of j.
    #[inline]
    fn w(&self, j: isize) -> usize {
        j.rem_euclid(self.n as isize) as usize
    }

    /// J_j = (x_{j−2} − 8x_{j−1} + 8x_{j+1} − x_{j+2}) / (12 Δξ) and the half-point
    /// Jh_{j+½} = (x_{j−1} − 27x_j + 27x_{j+1} − x_{j+2}) / (24 Δξ).
    fn metrics(&self, y: &[f64], jac: &mut Vec<f64>, jh: &mut Vec<f64>) {
        let n = self.n as f64;
        jac.resize(self.n, 0.0);
        jh.resize(self.n, 0.0);
        for j in 0..self.n as isize {
            let x = |d: isize| self.xw(y, j + d);
            jac[j as usize] = (x(-2) - 8.0 * x(-1) + 8.0 * x(1) - x(2)) * n / 12.0;
            jh[j as usize] = (x(-1) - 27.0 * x(0) + 27.0 * x(1) - x(2)) * n / 24.0;
        }
    }

    /// The node values of every field (q = Q/J) and the node positions (in [0, L)).
    pub(crate) fn node_values(&self, y: &[f64], jac: &[f64], q: &mut Vec<Vec<f64>>) {
        q.resize(self.nf, vec![]);
        for (f, qf) in q.iter_mut().enumerate() {
            qf.resize(self.n, 0.0);
            for j in 0..self.n {
                qf[j] = y[self.at(j, 1 + f)] / jac[j];
            }
        }
    }

    /// Node positions, field values at the nodes, and the nodal v, from a state.
    pub fn unpack(&self, y: &[f64]) -> (Vec<f64>, Vec<Vec<f64>>, Vec<f64>) {
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(y, &mut jac, &mut jh);
        let mut q = vec![];
        self.node_values(y, &jac, &mut q);
        let x = (0..self.n).map(|j| y[self.at(j, 0)]).collect();
        let v = (0..self.n).map(|j| y[self.at(j, self.m - 1)]).collect();
        (x, q, v)
    }

    /// The state of node positions `x` (increasing, in [0, L)), node values `q[f][j]` and nodal
    /// velocities `v`.
    pub fn pack(&self, x: &[f64], q: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n * self.m];
        for j in 0..self.n {
            y[self.at(j, 0)] = x[j];
            y[self.at(j, self.m - 1)] = v[j];
        }
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(&y, &mut jac, &mut jh);
        for (f, qf) in q.iter().enumerate() {
            for j in 0..self.n {
                y[self.at(j, 1 + f)] = jac[j] * qf[j];
            }
        }
        y
    }

    /// Sets the lagged monitor and τ from the state `y` (at the start of a step).
    pub fn freeze_monitor(&mut self, y: &[f64]) {
        let (m, tau) = self.compute_monitor(y);
        self.monitor = m;
        self.tau = tau;
    }

    /// The monitor at the half points and τ of the state `y`.
    fn compute_monitor(&self, y: &[f64]) -> (Vec<f64>, f64) {
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(y, &mut jac, &mut jh);
        let mut q = vec![];
        self.node_values(y, &jac, &mut q);
        let n = self.n;
        let dxi = 1.0 / n as f64;
        let mut m = vec![0.0; n];
        let mut parts = 0usize;
        for qf in &q {
            // |q_x| and |q_xx|^(1/2) at the half points, each normalised by its mean over x:
            // a fixed share of the nodes whatever the structure's size (scale-invariant)
            let slope: Vec<f64> = (0..n as isize)
                .map(|j| {
                    let a = |d: isize| qf[self.w(j + d)];
                    ((a(-1) - 27.0 * a(0) + 27.0 * a(1) - a(2)) / (24.0 * dxi * jh[j as usize]))
                        .abs()
                })
                .collect();
            let curv: Vec<f64> = (0..n as isize)
                .map(|j| {
                    // q_xx at the half point from the slopes at the neighbouring half points
                    let (a, b) = (self.w(j - 1), j as usize);
                    let s = |i: usize| {
                        let qa = |d: isize| qf[self.w(i as isize + d)];
                        (qa(-1) - 27.0 * qa(0) + 27.0 * qa(1) - qa(2)) / (24.0 * dxi * jh[i])
                    };
                    let c = self.w(j + 1);
                    let dx = 0.5 * (jh[b] + jh[c]) * dxi + 0.5 * (jh[a] + jh[b]) * dxi;
                    ((s(c) - s(a)) / dx).abs().sqrt()
                })
                .collect();
            // a floor on each mean: a variation of the field's own size (at least 1) over the
            // whole line, so a small ripple is not given the nodes a structure gets
            let size = qf.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
            for (part, floor) in [(slope, size / self.l), (curv, size.sqrt() / self.l)] {
                let mean: f64 = part
                    .iter()
                    .zip(&jh)
                    .map(|(p, h)| p * h * dxi)
                    .sum::<f64>()
                    / self.l;
                let mean = mean.max(floor);
                if mean.is_finite() {
                    for (mj, p) in m.iter_mut().zip(&part) {
                        *mj += p / mean;
                    }
                    parts += 1;
                }
            }
        }
        let w = if parts > 0 {
            self.settings.weight / parts as f64
        } else {
            0.0
        };
        for mj in m.iter_mut() {
            *mj = 1.0 + w * *mj;
        }
        for _ in 0..self.settings.smoothing {
            let prev = m.clone();
            for j in 0..n as isize {
                m[j as usize] = 0.25
                    * (prev[self.w(j - 1)] + 2.0 * prev[j as usize] + prev[self.w(j + 1)]);
            }
        }
        // τ in units of the fastest strain rate's time
        let mut rate: f64 = 0.0;
        for j in 0..n as isize {
            let v = |d: isize| y[self.at(self.w(j + d), self.m - 1)];
            let dv = (v(-1) - 27.0 * v(0) + 27.0 * v(1) - v(2)) / (24.0 * dxi * jh[j as usize]);
            rate = rate.max(dv.abs());
        }
        (m, self.settings.tau / (1.0 + rate))
    }

    /// The lagged monitor at the half points.
    pub fn monitor(&self) -> &[f64] {
        &self.monitor
    }

    /// The time derivative of every differential unknown (x and the conserved fields) and the
    /// force-balance residual in the v slots, at `y`.
    pub fn rhs(&mut self, y: &[f64], out: &mut [f64]) {
        let mut s = std::mem::take(&mut self.scratch);
        let live = self.settings.live.then(|| self.compute_monitor(y).0);
        self.rhs_with(y, out, &mut s, live.as_deref());
        self.scratch = s;
    }

    /// The right-hand side with the monitor `live` (computed from `y`), or the held one.
    fn rhs_with(&self, y: &[f64], out: &mut [f64], s: &mut Scratch, live: Option<&[f64]>) {
        let monitor = live.unwrap_or(&self.monitor);
        let (n, m, nf) = (self.n, self.m, self.nf);
        let nn = n as f64;
        self.metrics(y, &mut s.jac, &mut s.jh);
        self.node_values(y, &s.jac, &mut s.q);
        let vi = m - 1;
        let v = |j: isize| y[self.w(j) * m + vi];
        // the stress and the sources at the nodes
        s.sigma.resize(n, 0.0);
        {
            let fv = views(&s.q);
            self.model.stress(&fv[..nf], &mut s.sigma);
        }
        let nd = nf - usize::from(self.strain);
        s.src.resize(nd, vec![]);
        for sf in s.src.iter_mut() {
            sf.resize(n, 0.0);
            sf.fill(0.0);
        }
        if self.model.has_sources() {
            s.xs.resize(n, 0.0);
            for j in 0..n {
                s.xs[j] = y[j * m].rem_euclid(self.l);
            }
            let fv = views(&s.q);
            let mut outs: Vec<&mut [f64]> = s.src.iter_mut().map(Vec::as_mut_slice).collect();
            self.model.sources(&s.xs, &fv[..nf], &mut outs);
        }
        // the mesh velocity ẋ = v + w
        s.xdot.resize(n, 0.0);
        for j in 0..n as isize {
            let x = |d: isize| self.xw(y, j + d);
            let (mp, mm) = (monitor[j as usize], monitor[self.w(j - 1)]);
            let w = (mp * (x(1) - x(0)) - mm * (x(0) - x(-1))) * nn * nn
                / (self.tau * 0.5 * (mp + mm));
            s.xdot[j as usize] = v(j) + w;
            out[j as usize * m] = s.xdot[j as usize];
        }
        // the force balance: J v − η ∂ξ(v_ξ / J) − ∂ξ σ = 0 (residual in the v slots)
        s.g.resize(n, 0.0);
        for j in 0..n as isize {
            let d = (v(j - 1) - 27.0 * v(j) + 27.0 * v(j + 1) - v(j + 2)) * nn / 24.0;
            s.g[j as usize] = d / s.jh[j as usize];
        }
        for j in 0..n as isize {
            let ju = j as usize;
            let hat = |i: isize| {
                let g = |d: isize| s.g[self.w(i + d)];
                (-g(-1) + 26.0 * g(0) - g(1)) / 24.0
            };
            let visc = (hat(j) - hat(j - 1)) * nn;
            let sg = |d: isize| s.sigma[self.w(j + d)];
            let dsig = (sg(-2) - 8.0 * sg(-1) + 8.0 * sg(1) - sg(2)) * nn / 12.0;
            out[ju * m + vi] = s.jac[ju] * v(j) - self.eta * visc - dsig;
        }
        // the fields: dQ/dt = −∂ξ(G) + J s
        s.flux.resize(n, 0.0);
        for f in 0..nf {
            let qf = &s.q[f];
            let is_strain = self.strain && f == 0;
            // the first-derivative node flux: −v − ε ẋ for the strain, q (v − ẋ) otherwise
            for j in 0..n {
                let vj = y[j * m + vi];
                s.flux[j] = if is_strain {
                    -vj - qf[j] * s.xdot[j]
                } else {
                    qf[j] * (vj - s.xdot[j])
                };
            }
            // the diffusive half-point flux g = q_ξ / J (densities only)
            if !is_strain && self.diff != 0.0 {
                for j in 0..n as isize {
                    let a = |d: isize| qf[self.w(j + d)];
                    let d = (a(-1) - 27.0 * a(0) + 27.0 * a(1) - a(2)) * nn / 24.0;
                    s.g[j as usize] = d / s.jh[j as usize];
                }
            }
            let half = |j: isize| -> f64 {
                let fl = |d: isize| s.flux[self.w(j + d)];
                let adv = (-fl(-1) + 7.0 * fl(0) + 7.0 * fl(1) - fl(2)) / 12.0;
                if is_strain || self.diff == 0.0 {
                    adv
                } else {
                    let g = |d: isize| s.g[self.w(j + d)];
                    adv - self.diff * (-g(-1) + 26.0 * g(0) - g(1)) / 24.0
                }
            };
            let src = if is_strain {
                None
            } else {
                Some(&s.src[f - usize::from(self.strain)])
            };
            for j in 0..n as isize {
                let ju = j as usize;
                let div = (half(j) - half(j - 1)) * nn;
                let source = src.map_or(0.0, |sf| s.jac[ju] * sf[ju]);
                out[ju * m + 1 + f] = -div + source;
            }
        }
    }

    /// The error of each field at a fixed point of the line, from the errors `e` of the state's
    /// differential rows (x and Q, interleaved as the state): e_q = (e_Q − q e_J)/J at a node,
    /// less q_x e_x for the node's own displacement. The mesh's trajectory is not an error of
    /// the solution: a node that moved elsewhere samples the same field elsewhere.
    pub fn physical_error(&self, y: &[f64], e: &[f64]) -> Vec<Vec<f64>> {
        let (n, m) = (self.n, self.m);
        let nn = n as f64;
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(y, &mut jac, &mut jh);
        let d4 = |a: &dyn Fn(usize) -> f64, j: isize| {
            (a(self.w(j - 2)) - 8.0 * a(self.w(j - 1)) + 8.0 * a(self.w(j + 1)) - a(self.w(j + 2)))
                * nn
                / 12.0
        };
        let ex = |j: usize| e[j * m];
        let ej: Vec<f64> = (0..n as isize).map(|j| d4(&ex, j)).collect();
        (0..self.nf)
            .map(|f| {
                let q = |j: usize| y[j * m + 1 + f] / jac[j];
                (0..n)
                    .map(|j| {
                        let eq = (e[j * m + 1 + f] - q(j) * ej[j]) / jac[j];
                        let qx = d4(&q, j as isize) / jac[j];
                        eq - qx * ex(j)
                    })
                    .collect()
            })
            .collect()
    }

    /// Σ_j Q_j Δξ of each field: its integral over the line.
    pub fn integrals(&self, y: &[f64]) -> Vec<f64> {
        let dxi = 1.0 / self.n as f64;
        (0..self.nf)
            .map(|f| (0..self.n).map(|j| y[self.at(j, 1 + f)]).sum::<f64>() * dxi)
            .collect()
    }

    /// The Jacobian ∂(rhs)/∂y by finite differences, the columns of nodes 2·REACH + 1 apart
    /// perturbed together (their rows do not overlap), into `rows`: for each unknown `i`, its
    /// nonzero entries `(column, value)` within the stencil.
    pub fn jacobian(&mut self, y: &[f64], f0: &[f64], mut put: impl FnMut(usize, usize, f64)) -> usize {
        let (n, m) = (self.n, self.m);
        // the monitor held at y (f0 is the right-hand side there)
        self.monitor = self.compute_monitor(y).0;
        let groups = column_groups(n);
        let mut yp = y.to_vec();
        let mut fp = vec![0.0; y.len()];
        let mut s = std::mem::take(&mut self.scratch);
        let mut evals = 0;
        for k in 0..m {
            for cols in &groups {
                let mut hs = Vec::with_capacity(cols.len());
                for &j in cols {
                    let i = self.at(j, k);
                    let scale = if k == 0 {
                        self.l / n as f64
                    } else {
                        y[i].abs().max(1e-3)
                    };
                    let h = 1e-7 * scale;
                    yp[i] = y[i] + h;
                    hs.push(h);
                }
                // the monitor held at y: its own dependence on the state (smoothed, and through
                // means over the line) is left out of the Jacobian
                self.rhs_with(&yp, &mut fp, &mut s, None);
                evals += 1;
                for (&j, &h) in cols.iter().zip(&hs) {
                    let i = self.at(j, k);
                    yp[i] = y[i];
                    // the rows this column reaches: nodes j − REACH ..= j + REACH
                    for d in -(REACH as isize)..=(REACH as isize) {
                        let node = self.w(j as isize + d);
                        for r in 0..m {
                            let row = self.at(node, r);
                            let val = (fp[row] - f0[row]) / h;
                            if val != 0.0 {
                                put(row, i, val);
                            }
                        }
                    }
                }
            }
        }
        self.scratch = s;
        evals
    }
}

/// Nodes whose stencils' rows do not overlap, around the ring: nodes at least 2·REACH + 1
/// apart, the remainder of a count that is no multiple of that in groups of their own.
fn column_groups(n: usize) -> Vec<Vec<usize>> {
    let stride = 2 * REACH + 1;
    let full = n / stride * stride;
    let mut groups: Vec<Vec<usize>> = (0..stride.min(n))
        .map(|g| (g..full).step_by(stride).collect())
        .collect();
    groups.extend((full..n).map(|j| vec![j]));
    groups.retain(|g| !g.is_empty());
    groups
}
