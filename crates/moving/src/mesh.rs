//! The semi-discrete equations on a moving mesh.
//!
//! **Coordinates.** N nodes x_j(t) at computational coordinates ξ_j = j/N on a periodic line
//! (x_{j+N} = x_j + L). Every derivative is taken in ξ on the uniform computational grid with
//! fourth-order stencils and mapped, ∂x = (1/J) ∂ξ with J = x_ξ, so a mesh that spreads a
//! narrow structure over many nodes resolves it with fourth-order stencils.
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
//! for the nodal v (the system in time is an index-1 DAE).
//!
//! **Mesh.** Decoupled from the fields (the alternating approach of Huang & Russell): at the
//! start of each step the new positions solve one implicit Euler step of
//! ẋ = v + (1/τ) [M_{j+½}(x_{j+1} − x_j) − M_{j−½}(x_j − x_{j−1})] / (Δξ² M̄_j) (nodes carried by
//! the elastomer and relaxed towards equidistribution of the monitor M, MMPDE5 with the 1/M
//! normalisation), M and v taken from the step's start; the fields then move on that mesh, its
//! velocity constant through the step, which keeps the discrete GCL exact at every stage.

use std::sync::Arc;
use stresslet_model::{views, Model};

/// How far a node's field equations reach: the divergence of a corrected diffusive flux takes
/// node values at j − 3 … j + 3.
pub(crate) const REACH: usize = 3;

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
}

impl Default for MeshSettings {
    fn default() -> Self {
        MeshSettings {
            tau: 1.0,
            smoothing: 4,
            weight: 1.0,
        }
    }
}

/// The discretised problem on `n` nodes of a periodic line.
pub struct Disc {
    pub(crate) model: Arc<dyn Model>,
    /// nodes
    pub(crate) n: usize,
    /// period
    pub(crate) l: f64,
    /// fields
    pub(crate) nf: usize,
    /// unknowns per node: the nf conserved fields, v
    pub(crate) m: usize,
    strain: bool,
    eta: f64,
    diff: f64,
    pub(crate) settings: MeshSettings,
    scratch: Scratch,
}

#[derive(Default)]
struct Scratch {
    jac: Vec<f64>,
    jh: Vec<f64>,
    q: Vec<Vec<f64>>,
    sigma: Vec<f64>,
    src: Vec<Vec<f64>>,
    flux: Vec<f64>,
    g: Vec<f64>,
    xs: Vec<f64>,
}

impl Disc {
    /// The problem of `model` on `n` nodes of a periodic line of length `l`.
    pub fn new(model: Arc<dyn Model>, n: usize, l: f64, settings: MeshSettings) -> Self {
        let nf = model.n_fields();
        let strain = model.has_strain();
        let (eta, diff) = (model.eta(), model.diffusion());
        Disc {
            model,
            n,
            l,
            nf,
            m: nf + 1,
            strain,
            eta,
            diff,
            settings,
            scratch: Scratch::default(),
        }
    }

    /// The periodic index of j.
    #[inline]
    fn w(&self, j: isize) -> usize {
        j.rem_euclid(self.n as isize) as usize
    }

    /// Node position x_j for any integer j (periodic, unwrapped).
    #[inline]
    fn xw(&self, x: &[f64], j: isize) -> f64 {
        let n = self.n as isize;
        let k = j.rem_euclid(n);
        x[k as usize] + self.l * ((j - k) / n) as f64
    }

    /// J_j = (x_{j−2} − 8x_{j−1} + 8x_{j+1} − x_{j+2}) / (12 Δξ) and the half-point
    /// Jh_{j+½} = (x_{j−1} − 27x_j + 27x_{j+1} − x_{j+2}) / (24 Δξ).
    pub(crate) fn metrics(&self, x: &[f64], jac: &mut Vec<f64>, jh: &mut Vec<f64>) {
        let nn = self.n as f64;
        jac.resize(self.n, 0.0);
        jh.resize(self.n, 0.0);
        for j in 0..self.n as isize {
            let p = |d: isize| self.xw(x, j + d);
            jac[j as usize] = (p(-2) - 8.0 * p(-1) + 8.0 * p(1) - p(2)) * nn / 12.0;
            jh[j as usize] = (p(-1) - 27.0 * p(0) + 27.0 * p(1) - p(2)) * nn / 24.0;
        }
    }

    /// The node values `q[f][j]` = Q/J of the unknowns `z` on the mesh `x`.
    pub fn node_values(&self, x: &[f64], z: &[f64]) -> Vec<Vec<f64>> {
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(x, &mut jac, &mut jh);
        (0..self.nf)
            .map(|f| (0..self.n).map(|j| z[j * self.m + f] / jac[j]).collect())
            .collect()
    }

    /// The nodal velocities of `z`.
    pub fn velocities(&self, z: &[f64]) -> Vec<f64> {
        (0..self.n).map(|j| z[j * self.m + self.m - 1]).collect()
    }

    /// The unknowns of node values `q[f][j]` on the mesh `x`, with nodal velocities `v`.
    pub fn pack(&self, x: &[f64], q: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(x, &mut jac, &mut jh);
        let mut z = vec![0.0; self.n * self.m];
        for j in 0..self.n {
            for (f, qf) in q.iter().enumerate() {
                z[j * self.m + f] = jac[j] * qf[j];
            }
            z[j * self.m + self.m - 1] = v[j];
        }
        z
    }

    /// The monitor at the half points j + ½ and the mesh's τ, for the fields `z` on `x`:
    /// M = 1 + weight · mean over the fields and parts of |q_x| / ⟨|q_x|⟩ and
    /// |q_xx|^½ / ⟨|q_xx|^½⟩ (each part normalised by its mean over x, with a floor of a
    /// variation of the field's own size over the line), smoothed; τ = τ0 / (1 + max |∂x v|).
    pub fn monitor(&self, x: &[f64], z: &[f64]) -> (Vec<f64>, f64) {
        let (mut jac, mut jh) = (vec![], vec![]);
        self.metrics(x, &mut jac, &mut jh);
        let q = self.node_values(x, z);
        let n = self.n;
        let dxi = 1.0 / n as f64;
        // the x-derivative at the half point j + ½ of node values a
        let slope_at = |a: &[f64], j: usize| {
            let v = |d: isize| a[self.w(j as isize + d)];
            (v(-1) - 27.0 * v(0) + 27.0 * v(1) - v(2)) / (24.0 * dxi * jh[j])
        };
        let mut m = vec![0.0; n];
        let mut parts = 0usize;
        for qf in &q {
            // smooth in the state (no kink where q_x or q_xx changes sign, so the mesh does
            // not jitter as an inflection point moves): √(q_x² + s²) and (q_xx² + c²)^¼, with
            // s and c a variation of the field's own size (at least 1) over the line
            let size = qf.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
            let (s0, c0) = (size / self.l, size / (self.l * self.l));
            let slope: Vec<f64> = (0..n).map(|j| slope_at(qf, j).hypot(s0)).collect();
            let curv: Vec<f64> = (0..n)
                .map(|j| {
                    let (a, c) = (self.w(j as isize - 1), self.w(j as isize + 1));
                    let dx = 0.5 * (jh[a] + 2.0 * jh[j] + jh[c]) * dxi;
                    ((slope_at(qf, c) - slope_at(qf, a)) / dx).hypot(c0).sqrt()
                })
                .collect();
            for part in [slope, curv] {
                let mean = part.iter().zip(&jh).map(|(p, h)| p * h * dxi).sum::<f64>() / self.l;
                if mean.is_finite() && mean > 0.0 {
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
                m[j as usize] =
                    0.25 * (prev[self.w(j - 1)] + 2.0 * prev[j as usize] + prev[self.w(j + 1)]);
            }
        }
        let v = self.velocities(z);
        let rate = (0..n).map(|j| slope_at(&v, j).abs()).fold(0.0, f64::max);
        (m, self.settings.tau / (1.0 + rate))
    }

    /// The positions that equidistribute the monitor `mon` (piecewise constant on the cells of
    /// `x`): node j at the share j/N of ∫ M dx, the whole shifted so that it does not drift
    /// (the mean of the displacement is zero).
    pub fn equidistributed(&self, x: &[f64], mon: &[f64]) -> Vec<f64> {
        let (n, l) = (self.n, self.l);
        let mut cum = vec![0.0; n + 1];
        for j in 0..n {
            let next = if j + 1 < n { x[j + 1] } else { x[0] + l };
            cum[j + 1] = cum[j] + mon[j] * (next - x[j]);
        }
        let total = cum[n];
        let mut target = vec![0.0; n];
        let mut cell = 0;
        for (j, t) in target.iter_mut().enumerate() {
            let want = total * j as f64 / n as f64;
            while cell + 1 < n && cum[cell + 1] < want {
                cell += 1;
            }
            let next = if cell + 1 < n { x[cell + 1] } else { x[0] + l };
            let frac = (want - cum[cell]) / (cum[cell + 1] - cum[cell]).max(1e-300);
            *t = x[cell] + frac.clamp(0.0, 1.0) * (next - x[cell]);
        }
        let drift = target.iter().zip(x).map(|(t, x)| t - x).sum::<f64>() / n as f64;
        for t in target.iter_mut() {
            *t -= drift;
        }
        target
    }

    /// The mesh after one implicit Euler step of length `h` of ẋ = v + (x_eq − x)/τ from `x`:
    /// nodes carried by the elastomer (`v`) and relaxed, all at the one rate 1/τ, towards the
    /// positions x_eq that equidistribute the monitor `mon` (held through the step). A single
    /// rate for every mesh mode keeps the relaxation in a step proportional to the step: the
    /// MMPDE5 form relaxes its grid-scale modes at ~N²/τ, so they jumped in every step and the
    /// fields' error stopped scaling with it.
    pub fn mesh_step(&self, x: &[f64], v: &[f64], mon: &[f64], tau: f64, h: f64) -> Vec<f64> {
        let eq = self.equidistributed(x, mon);
        let r = h / tau;
        x.iter()
            .zip(v)
            .zip(&eq)
            .map(|((x, v), e)| (x + h * v + r * e) / (1.0 + r))
            .collect()
    }

    /// The time derivative of every conserved field and the force-balance residual (in the v
    /// slots) of the unknowns `z` on the mesh `x` moving with velocity `xdot`.
    pub fn rhs(&mut self, x: &[f64], xdot: &[f64], z: &[f64], out: &mut [f64]) {
        let mut s = std::mem::take(&mut self.scratch);
        self.rhs_with(x, xdot, z, out, &mut s);
        self.scratch = s;
    }

    fn rhs_with(&self, x: &[f64], xdot: &[f64], z: &[f64], out: &mut [f64], s: &mut Scratch) {
        let (n, m, nf) = (self.n, self.m, self.nf);
        let nn = n as f64;
        self.metrics(x, &mut s.jac, &mut s.jh);
        s.q.resize(nf, vec![]);
        for (f, qf) in s.q.iter_mut().enumerate() {
            qf.resize(n, 0.0);
            for j in 0..n {
                qf[j] = z[j * m + f] / s.jac[j];
            }
        }
        let vi = m - 1;
        let v = |j: isize| z[self.w(j) * m + vi];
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
                s.xs[j] = x[j].rem_euclid(self.l);
            }
            let fv = views(&s.q);
            let mut outs: Vec<&mut [f64]> = s.src.iter_mut().map(Vec::as_mut_slice).collect();
            self.model.sources(&s.xs, &fv[..nf], &mut outs);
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
            let is_strain = self.strain && f == 0;
            // the first-derivative node flux: −v − ε ẋ for the strain, q (v − ẋ) otherwise
            for j in 0..n {
                let (vj, qj) = (z[j * m + vi], s.q[f][j]);
                s.flux[j] = if is_strain {
                    -vj - qj * xdot[j]
                } else {
                    qj * (vj - xdot[j])
                };
            }
            let diffusive = !is_strain && self.diff != 0.0;
            if diffusive {
                // the half-point flux g = q_ξ / J
                for j in 0..n as isize {
                    let a = |d: isize| s.q[f][self.w(j + d)];
                    let d = (a(-1) - 27.0 * a(0) + 27.0 * a(1) - a(2)) * nn / 24.0;
                    s.g[j as usize] = d / s.jh[j as usize];
                }
            }
            let half = |j: isize| -> f64 {
                let fl = |d: isize| s.flux[self.w(j + d)];
                let adv = (-fl(-1) + 7.0 * fl(0) + 7.0 * fl(1) - fl(2)) / 12.0;
                if is_strain {
                    // the strain carried by the mesh, −ε ẋ, with the upwind scheme's
                    // dissipation (see `upwind_dissipation`)
                    let xh = {
                        let a = |d: isize| xdot[self.w(j + d)];
                        (-a(-1) + 7.0 * a(0) + 7.0 * a(1) - a(2)) / 12.0
                    };
                    return adv - xh * upwind_dissipation(|d| s.q[f][self.w(j + d)], xh);
                }
                if diffusive {
                    let g = |d: isize| s.g[self.w(j + d)];
                    adv - self.diff * (-g(-1) + 26.0 * g(0) - g(1)) / 24.0
                } else {
                    adv
                }
            };
            let src = (!is_strain).then(|| &s.src[f - usize::from(self.strain)]);
            for j in 0..n as isize {
                let ju = j as usize;
                let div = (half(j) - half(j - 1)) * nn;
                let source = src.map_or(0.0, |sf| s.jac[ju] * sf[ju]);
                out[ju * m + f] = -div + source;
            }
        }
    }

    /// Σ_j Q_j Δξ of each field: its integral over the line.
    pub fn integrals(&self, z: &[f64]) -> Vec<f64> {
        let dxi = 1.0 / self.n as f64;
        (0..self.nf)
            .map(|f| (0..self.n).map(|j| z[j * self.m + f]).sum::<f64>() * dxi)
            .collect()
    }

    /// The Jacobian ∂(rhs)/∂z by finite differences, the columns of nodes 2·REACH + 1 apart
    /// perturbed together (their rows do not overlap); each nonzero goes to `put(row, col, v)`.
    /// Returns the evaluations it took.
    pub fn jacobian(
        &mut self,
        x: &[f64],
        xdot: &[f64],
        z: &[f64],
        f0: &[f64],
        mut put: impl FnMut(usize, usize, f64),
    ) -> usize {
        let (n, m) = (self.n, self.m);
        let groups = column_groups(n);
        let mut zp = z.to_vec();
        let mut fp = vec![0.0; z.len()];
        let mut s = std::mem::take(&mut self.scratch);
        let mut evals = 0;
        let mut hs = vec![];
        for k in 0..m {
            for cols in &groups {
                hs.clear();
                for &j in cols {
                    let i = j * m + k;
                    let h = 1e-7 * z[i].abs().max(1e-3);
                    zp[i] = z[i] + h;
                    hs.push(h);
                }
                self.rhs_with(x, xdot, &zp, &mut fp, &mut s);
                evals += 1;
                for (&j, &h) in cols.iter().zip(&hs) {
                    let i = j * m + k;
                    zp[i] = z[i];
                    for d in -(REACH as isize)..=(REACH as isize) {
                        let node = self.w(j as isize + d);
                        for r in 0..m {
                            let row = node * m + r;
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

/// The part of the fifth-order upwind interpolation of node values `q(d)` = q_{j+d} at the
/// half point j + ½ beyond the sixth-order central one: ∓ δ⁵q / 60, upwind of the mesh
/// velocity `xdot` there. Added to the strain's flux it is the dissipation |ẋ| Δ⁵ ∂⁶ε / 60
/// of the upwind scheme, which damps the node-to-node mode of the strain (no diffusion does,
/// and the central differences of v and σ do not see it: without it that mode grew until the
/// run broke down, at 400 nodes at t = 4.0516 in S1) and is of fifth order on smooth fields.
fn upwind_dissipation(q: impl Fn(isize) -> f64, xdot: f64) -> f64 {
    let d5 = (q(-2) - 5.0 * q(-1) + 10.0 * q(0) - 10.0 * q(1) + 5.0 * q(2) - q(3)) / 60.0;
    if xdot < 0.0 {
        d5
    } else {
        -d5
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
