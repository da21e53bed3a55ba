//! The moving mesh in time. Each step first moves the nodes ([`Disc::mesh_step`]), then
//! advances the fields on that mesh, moving at a constant velocity through the step, by
//! ESDIRK4(3)6L\[2\]SA (the implicit table of the engine's ARK4(3)6L\[2\]SA: L-stable, stiffly
//! accurate, an embedded third-order error estimate) on the index-1 DAE of [`crate::mesh`],
//! each stage solved by a simplified Newton iteration with one banded factorisation per
//! attempt. Nothing is explicit, so no stability bound ties the step to the smallest node
//! spacing or to the turnover rates; the step follows the error alone.
//!
//! Why the mesh is decoupled: solved together with the fields in one Newton system, the
//! mesh's fast relaxation changed the Jacobian within a step and the simplified Newton
//! converged only linearly (factor ~0.15; a full Newton converged in 1–2 iterations), so S1
//! took ~180 steps a time unit at 256 nodes. Moved first, the mesh leaves a Newton system of
//! nf + 1 unknowns a node that converges in 2–3 iterations a stage.

use crate::band::Periodic;
use crate::mesh::{Disc, MeshSettings, REACH};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use stresslet_imex::ark::{AI, B, BHAT, GAMMA, S};
use stresslet_model::{
    Grid, Model, StateError, StepError, StepReport, StepStats, Stepper, StepperState,
};

/// What a moving-mesh run is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingConfig {
    /// Nodes.
    pub n: usize,
    /// Period.
    pub l: f64,
    /// Relative tolerance of the step's error (each field's absolute tolerance is this times
    /// the field's initial size, at least 0.1).
    pub tol: f64,
    /// First step.
    pub dt: f64,
    /// Smallest step before the run stops as not resolved in time.
    pub dt_min: f64,
    /// Largest step.
    pub dt_max: f64,
    /// The mesh's motion.
    pub mesh: MeshSettings,
}

/// Work a moving-mesh run has done, besides [`StepStats`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MovingWork {
    /// Jacobians formed (one per step attempt's first try at a state).
    pub jacobians: usize,
    /// Banded factorisations.
    pub factorisations: usize,
    /// Newton iterations, all stages.
    pub newton_iterations: usize,
    /// Attempts whose Newton iteration did not converge.
    pub newton_failures: usize,
    /// Attempts refused because the mesh step would have shrunk a cell by more than half.
    pub mesh_limited: usize,
}

/// The saved state: everything a resumed run needs to continue bit for bit.
#[derive(Serialize, Deserialize)]
struct Saved {
    x: Vec<f64>,
    z: Vec<f64>,
    t: f64,
    h: f64,
    accepted: usize,
    rejected: usize,
    rhs_evals: usize,
    work: MovingWork,
    atol: Vec<f64>,
}

/// The moving-mesh stepper.
pub struct MovingStepper {
    disc: Disc,
    cfg: MovingConfig,
    /// node positions (increasing; the first in [0, L))
    x: Vec<f64>,
    /// the fields' unknowns, interleaved per node: Q_0 … Q_{nf−1}, v
    z: Vec<f64>,
    t: f64,
    h: f64,
    stats: StepStats,
    work: MovingWork,
    /// each field's absolute tolerance (in node values)
    atol: Vec<f64>,
    /// the grid snapshots are written on: the uniform computational coordinate ξ_j L of the
    /// nodes written (every `stride`-th; the run file's `/x`)
    xi_grid: Grid,
    /// the domain of all the nodes
    node_domain: stresslet_model::Domain,
    /// snapshots hold every `stride`-th node (a run handed over from an adaptive grid keeps
    /// its starting grid's snapshot size)
    stride: usize,
    /// the nodes written, in snapshot order
    out_x: Vec<f64>,
    /// the current nodes as shown (snapshots, warnings, the detector): wrapped into [0, L)
    /// and rotated to increase, the node `rot` first
    node_grid: Grid,
    rot: usize,
    sys: Periodic,
    /// ∂F/∂z of the last Jacobian, (row, column, value)
    jac: Vec<(usize, usize, f64)>,
}

/// The nodes of a step and their velocity (constant through the step).
struct MeshPath {
    x0: Vec<f64>,
    xdot: Vec<f64>,
}

impl MeshPath {
    fn at(&self, c: f64, h: f64) -> Vec<f64> {
        self.x0
            .iter()
            .zip(&self.xdot)
            .map(|(x, v)| x + c * h * v)
            .collect()
    }
}

impl MovingStepper {
    /// A stepper from node positions `x` (increasing, the first in [0, L)) and node values
    /// `q[f][j]`: the nodal velocity is solved for (a consistent start of the DAE).
    ///
    /// # Errors
    /// A message when the grid is too small or the start cannot be made consistent.
    pub fn new(
        model: Arc<dyn Model>,
        cfg: MovingConfig,
        x: &[f64],
        q: &[Vec<f64>],
        grid: Grid,
    ) -> Result<Self, String> {
        let n = cfg.n;
        if n < 4 * REACH + 4 || x.len() != n || q.iter().any(|f| f.len() != n) {
            return Err(format!(
                "domain.n = {n}: a moving mesh needs at least {} nodes",
                4 * REACH + 4
            ));
        }
        let disc = Disc::new(model, n, cfg.l, cfg.mesh);
        let atol = q
            .iter()
            .map(|f| cfg.tol * f.iter().fold(0.1_f64, |a, v| a.max(v.abs())))
            .collect();
        let z = disc.pack(x, q, &vec![0.0; n]);
        let m = disc.m;
        let mut st = MovingStepper {
            disc,
            cfg,
            x: x.to_vec(),
            z,
            t: 0.0,
            h: cfg.dt,
            stats: StepStats::default(),
            work: MovingWork::default(),
            atol,
            node_grid: Grid::new(*grid.domain(), vec![x.to_vec()]),
            rot: 0,
            node_domain: *grid.domain(),
            stride: 1,
            out_x: x.to_vec(),
            xi_grid: grid,
            sys: Periodic::zeros(n, m, REACH),
            jac: vec![],
        };
        st.consistent_v()?;
        st.show_nodes();
        Ok(st)
    }

    /// Solves the force balance for v with the mesh and the fields held (the DAE's consistent
    /// start; the balance is linear in v, a second pass polishes).
    fn consistent_v(&mut self) -> Result<(), String> {
        let m = self.disc.m;
        let still = vec![0.0; self.disc.n];
        let x = self.x.clone();
        for _ in 0..2 {
            let mut f0 = vec![0.0; self.z.len()];
            self.disc.rhs(&x, &still, &self.z, &mut f0);
            self.form_jacobian(&x, &still, &f0);
            self.sys.clear();
            for &(r, c, v) in &self.jac {
                if r % m == m - 1 {
                    self.sys.add(r, c, v);
                }
            }
            for r in 0..self.z.len() {
                if r % m != m - 1 {
                    self.sys.add(r, r, 1.0);
                }
            }
            self.sys
                .factor()
                .map_err(|k| format!("the force balance is singular at unknown {k}"))?;
            let mut rhs: Vec<f64> = (0..self.z.len())
                .map(|r| if r % m == m - 1 { -f0[r] } else { 0.0 })
                .collect();
            self.sys.solve(&mut rhs);
            for (y, d) in self.z.iter_mut().zip(&rhs) {
                *y += d;
            }
        }
        Ok(())
    }

    fn form_jacobian(&mut self, x: &[f64], xdot: &[f64], f0: &[f64]) {
        self.jac.clear();
        let jac = &mut self.jac;
        let evals = self
            .disc
            .jacobian(x, xdot, &self.z, f0, |r, c, v| jac.push((r, c, v)));
        self.stats.rhs_evals += evals;
        self.work.jacobians += 1;
    }

    /// Continues another stepper's run from its time `t`, its next step `dt` and its work so
    /// far (a run handed over to the moving mesh keeps its clock and its step counts).
    pub fn continuing(mut self, t: f64, dt: f64, stats: StepStats) -> Self {
        self.t = t;
        self.h = dt.clamp(self.cfg.dt_min, self.cfg.dt_max);
        self.stats = StepStats {
            rhs_evals: stats.rhs_evals + self.stats.rhs_evals,
            ..stats
        };
        self
    }

    /// The model.
    pub fn model_arc(&self) -> Arc<dyn Model> {
        Arc::clone(&self.disc.model)
    }

    /// The moving-mesh work so far.
    pub fn work(&self) -> MovingWork {
        self.work
    }

    /// The discretisation.
    pub fn disc(&self) -> &Disc {
        &self.disc
    }

    /// The node positions (increasing; the first in [0, L)).
    pub fn nodes(&self) -> &[f64] {
        &self.x
    }

    /// The fields' unknowns (interleaved per node: Q_0 … Q_{nf−1}, v).
    pub fn unknowns(&self) -> &[f64] {
        &self.z
    }

    /// Weighted RMS norm of field increments `d` (of Q, compared in node values on the mesh of
    /// Jacobian `jac` against atol + tol |q|).
    fn norm(&self, d: &[f64], z: &[f64], jac: &[f64]) -> f64 {
        let (n, m, nf) = (self.disc.n, self.disc.m, self.disc.nf);
        let mut sum = 0.0;
        for j in 0..n {
            for f in 0..nf {
                let i = j * m + f;
                let w = self.atol[f] + self.cfg.tol * (z[i] / jac[j]).abs();
                let e = d[i] / jac[j] / w;
                sum += e * e;
            }
        }
        (sum / (n * nf) as f64).sqrt()
    }

    /// One attempt at a step of size `h` on the mesh `path`. `Some((z, err))` with the new
    /// unknowns and their error norm; `None` when Newton did not converge.
    fn attempt(&mut self, h: f64, path: &MeshPath) -> Option<(Vec<f64>, f64)> {
        let (len, m) = (self.z.len(), self.disc.m);
        let alg = |r: usize| r % m == m - 1;
        // the Jacobian at the step's start, on the mesh moving with this step's velocity
        let mut k0 = vec![0.0; len];
        self.disc.rhs(&path.x0, &path.xdot, &self.z, &mut k0);
        self.stats.rhs_evals += 1;
        self.form_jacobian(&path.x0, &path.xdot, &k0);
        self.sys.clear();
        for &(r, c, v) in &self.jac {
            if alg(r) {
                self.sys.add(r, c, v);
            } else {
                self.sys.add(r, c, -h * GAMMA * v);
            }
        }
        for r in 0..len {
            if !alg(r) {
                self.sys.add(r, r, 1.0);
            }
        }
        self.work.factorisations += 1;
        if self.sys.factor().is_err() {
            return None;
        }
        let mut k: Vec<Vec<f64>> = vec![k0];
        let mut zi = self.z.clone();
        let mut f = vec![0.0; len];
        let mut base = vec![0.0; len];
        let (mut jac, mut jh) = (vec![], vec![]);
        for i in 1..S {
            let c: f64 = AI[i].iter().sum();
            let xi = path.at(c, h);
            self.disc.metrics(&xi, &mut jac, &mut jh);
            // base = z_n + h Σ_{j<i} a_ij k_j on the differential rows
            for r in 0..len {
                base[r] = if alg(r) {
                    0.0
                } else {
                    self.z[r]
                        + h * k
                            .iter()
                            .enumerate()
                            .map(|(j, kj)| AI[i][j] * kj[r])
                            .sum::<f64>()
                };
            }
            // predictor: the previous stage extrapolated along its derivative
            if let Some(last) = k.last() {
                let dc = c - AI[i - 1].iter().sum::<f64>();
                for r in 0..len {
                    if !alg(r) {
                        zi[r] += dc * h * last[r];
                    }
                }
            }
            let mut converged = false;
            let mut prev = f64::INFINITY;
            for it in 0..10 {
                self.disc.rhs(&xi, &path.xdot, &zi, &mut f);
                self.stats.rhs_evals += 1;
                self.work.newton_iterations += 1;
                let mut rhs: Vec<f64> = (0..len)
                    .map(|r| {
                        if alg(r) {
                            -f[r]
                        } else {
                            -(zi[r] - base[r] - h * GAMMA * f[r])
                        }
                    })
                    .collect();
                if rhs.iter().any(|v| !v.is_finite()) {
                    break;
                }
                self.sys.solve(&mut rhs);
                for (y, d) in zi.iter_mut().zip(&rhs) {
                    *y += d;
                }
                let norm = self.norm(&rhs, &zi, &jac);
                if !norm.is_finite() {
                    break;
                }
                if norm <= 0.02 {
                    converged = true;
                    break;
                }
                if it >= 2 && norm > 0.9 * prev {
                    break;
                }
                prev = norm;
            }
            if !converged {
                self.work.newton_failures += 1;
                return None;
            }
            // the stage derivative from the stage equation (no extra evaluation)
            let ki: Vec<f64> = (0..len)
                .map(|r| {
                    if alg(r) {
                        0.0
                    } else {
                        (zi[r] - base[r]) / (h * GAMMA)
                    }
                })
                .collect();
            k.push(ki);
        }
        // stiffly accurate: the last stage is the solution; the error from b − b̂
        let mut e = vec![0.0; len];
        for r in 0..len {
            if !alg(r) {
                e[r] = h * k
                    .iter()
                    .enumerate()
                    .map(|(j, kj)| (B[j] - BHAT[j]) * kj[r])
                    .sum::<f64>();
            }
        }
        let err = self.norm(&e, &zi, &jac);
        if !err.is_finite() || zi.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some((zi, err))
    }

    /// The mesh of a step of size `h`: one implicit Euler step of the MMPDE with the monitor and
    /// the velocities of the step's start. `None` when a cell would shrink by more than half
    /// (the step is then too long for the mesh to follow the material).
    fn mesh_path(&self, h: f64, mon: &[f64], tau: f64) -> Option<MeshPath> {
        let v = self.disc.velocities(&self.z);
        let x1 = self.disc.mesh_step(&self.x, &v, mon, tau, h);
        let n = self.disc.n;
        let l = self.cfg.l;
        for j in 0..n {
            let (a0, a1) = if j + 1 < n {
                (self.x[j + 1] - self.x[j], x1[j + 1] - x1[j])
            } else {
                (self.x[0] + l - self.x[j], x1[0] + l - x1[j])
            };
            if a1.partial_cmp(&(0.5 * a0)) != Some(std::cmp::Ordering::Greater) {
                return None;
            }
        }
        let xdot = x1.iter().zip(&self.x).map(|(b, a)| (b - a) / h).collect();
        Some(MeshPath {
            x0: self.x.clone(),
            xdot,
        })
    }

    /// The nodes as the run shows them: the positions in [0, L), increasing, from the node
    /// that lies first in [0, L) (the nodes beyond L, which the mesh carries as x ≥ L, wrapped
    /// back by a period).
    fn show_nodes(&mut self) {
        let l = self.cfg.l;
        let n = self.x.len();
        self.rot = self.x.iter().position(|&x| x >= l).unwrap_or(n) % n.max(1);
        let shown: Vec<f64> = (0..n)
            .map(|i| {
                let x = self.x[(self.rot + i) % n];
                if x >= l {
                    x - l
                } else {
                    x
                }
            })
            .collect();
        self.out_x = shown.iter().step_by(self.stride).copied().collect();
        self.node_grid = Grid::new(self.node_domain, vec![shown]);
    }

    /// Snapshots of every `n / out.len()`-th node, written on `out`'s points as their
    /// computational coordinate (a run handed over from an adaptive grid keeps its snapshot
    /// size, as the adaptive grid wrote its starting grid's points).
    ///
    /// # Errors
    /// A message when the node count is not a multiple of `out`'s.
    pub fn writing_on(mut self, out: Grid) -> Result<Self, String> {
        let (n, m) = (self.x.len(), out.len());
        if m == 0 || !n.is_multiple_of(m) {
            return Err(format!(
                "{n} nodes cannot be written on {m} snapshot points (not a multiple)"
            ));
        }
        self.stride = n / m;
        self.xi_grid = out;
        self.show_nodes();
        Ok(self)
    }

    /// Keeps the first node in [0, L): the mesh is shifted by a period when it drifts out
    /// (the same nodes; positions stay increasing).
    fn wrap(&mut self) {
        let l = self.cfg.l;
        let shift = (self.x[0] / l).floor() * l;
        if shift != 0.0 {
            for xj in self.x.iter_mut() {
                *xj -= shift;
            }
        }
    }
}

impl Stepper for MovingStepper {
    fn t(&self) -> f64 {
        self.t
    }

    fn dt(&self) -> f64 {
        self.h
    }

    fn grid(&self) -> &Grid {
        &self.node_grid
    }

    fn output_grid(&self) -> &Grid {
        &self.xi_grid
    }

    fn x(&self) -> &[f64] {
        self.node_grid.x()
    }

    fn nodes_move(&self) -> bool {
        true
    }

    fn model(&self) -> &dyn Model {
        self.disc.model.as_ref()
    }

    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let mut h = self.h.min(self.cfg.dt_max);
        let mut rejected = 0;
        let (mon, tau) = self.disc.monitor(&self.x, &self.z);
        loop {
            let left = t_stop - self.t;
            // land on t_stop rather than just short of it
            if h >= left * (1.0 - 1e-12) {
                h = left;
            }
            // a short last step onto t_stop is not a failure to resolve the solution in time
            if h < self.cfg.dt_min && h < left {
                return Err(StepError::StepSizeTooSmall { t: self.t, dt: h });
            }
            let path = self.mesh_path(h, &mon, tau);
            if path.is_none() {
                self.work.mesh_limited += 1;
            }
            let outcome = path.and_then(|path| self.attempt(h, &path).map(|r| (r, path)));
            match outcome {
                Some(((z, err), path)) if err <= 1.0 => {
                    self.x = path.at(1.0, h);
                    self.z = z;
                    self.t = if h == left { t_stop } else { self.t + h };
                    self.wrap();
                    self.show_nodes();
                    self.stats.accepted += 1;
                    let grow = if err > 0.0 {
                        (0.9 * err.powf(-0.25)).clamp(0.2, 5.0)
                    } else {
                        5.0
                    };
                    // the step that landed on an output time does not limit the next one
                    self.h = if h == left && h < self.h {
                        self.h
                    } else {
                        (h * grow).min(self.cfg.dt_max)
                    };
                    return Ok(StepReport {
                        t: self.t,
                        dt: h,
                        rejected,
                    });
                }
                Some(((_, err), _)) => {
                    rejected += 1;
                    self.stats.rejected += 1;
                    h *= (0.9 * err.powf(-0.25)).clamp(0.1, 0.9);
                }
                None => {
                    rejected += 1;
                    self.stats.rejected += 1;
                    h *= 0.25;
                }
            }
        }
    }

    fn fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        let mut q = self.disc.node_values(&self.x, &self.z);
        for f in q.iter_mut() {
            f.rotate_left(self.rot);
        }
        *out = q;
    }

    fn output_fields_into(&mut self, out: &mut Vec<Vec<f64>>) {
        self.fields_into(out);
        if self.stride > 1 {
            for f in out.iter_mut() {
                *f = f.iter().step_by(self.stride).copied().collect();
            }
        }
    }

    fn output_x(&self) -> &[f64] {
        &self.out_x
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn integrals(&self) -> Vec<f64> {
        self.disc.integrals(&self.z)
    }

    fn save_state(&self) -> StepperState {
        StepperState::encode(
            "moving",
            &Saved {
                x: self.x.clone(),
                z: self.z.clone(),
                t: self.t,
                h: self.h,
                accepted: self.stats.accepted,
                rejected: self.stats.rejected,
                rhs_evals: self.stats.rhs_evals,
                work: self.work,
                atol: self.atol.clone(),
            },
        )
    }

    fn load_state(&mut self, state: &StepperState) -> Result<(), StateError> {
        let s: Saved = state.decode("moving")?;
        if s.z.len() != self.z.len() || s.x.len() != self.x.len() || s.atol.len() != self.atol.len()
        {
            return Err(StateError(format!(
                "the moving mesh has {} unknowns, the checkpoint {}",
                self.z.len(),
                s.z.len()
            )));
        }
        self.x = s.x;
        self.z = s.z;
        self.t = s.t;
        self.h = s.h;
        self.stats = StepStats {
            accepted: s.accepted,
            rejected: s.rejected,
            rhs_evals: s.rhs_evals,
        };
        self.work = s.work;
        self.atol = s.atol;
        self.show_nodes();
        Ok(())
    }
}
