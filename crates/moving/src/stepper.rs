//! The moving mesh in time: ESDIRK4(3)6L[2]SA (the implicit table of the engine's ARK4(3)6L[2]SA:
//! L-stable, stiffly accurate, an embedded third-order error estimate) on the index-1 DAE of
//! [`crate::mesh`], each stage solved by a simplified Newton iteration with one banded
//! factorisation per step. Nothing is explicit, so no stability bound ties the step to the
//! smallest node spacing or to the turnover rates; the step follows the error alone.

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
}

/// The saved state: everything a resumed run needs to continue bit for bit.
#[derive(Serialize, Deserialize)]
struct Saved {
    y: Vec<f64>,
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
    y: Vec<f64>,
    t: f64,
    h: f64,
    stats: StepStats,
    work: MovingWork,
    /// each field's absolute tolerance (in node values)
    atol: Vec<f64>,
    grid: Grid,
    /// node positions (increasing; the first in [0, L))
    xs: Vec<f64>,
    sys: Periodic,
    /// scratch: ∂F/∂y entries of the last Jacobian, (row, column, value)
    jac: Vec<(usize, usize, f64)>,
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
        let y = disc.pack(x, q, &vec![0.0; n]);
        let m = disc.m;
        let mut st = MovingStepper {
            disc,
            cfg,
            y,
            t: 0.0,
            h: cfg.dt,
            stats: StepStats::default(),
            work: MovingWork::default(),
            atol,
            grid,
            xs: x.to_vec(),
            sys: Periodic::zeros(n, m, REACH),
            jac: vec![],
        };
        st.consistent_v()?;
        Ok(st)
    }

    /// Solves the force balance for v with x and the fields held (the DAE's consistent start).
    fn consistent_v(&mut self) -> Result<(), String> {
        let m = self.disc.m;
        for _ in 0..2 {
            self.disc.freeze_monitor(&self.y);
            let mut f0 = vec![0.0; self.y.len()];
            self.disc.rhs(&self.y, &mut f0);
            self.form_jacobian(&f0);
            self.sys.clear();
            for &(r, c, v) in &self.jac {
                if r % m == m - 1 {
                    self.sys.add(r, c, v);
                }
            }
            for r in 0..self.y.len() {
                if r % m != m - 1 {
                    self.sys.add(r, r, 1.0);
                }
            }
            self.sys
                .factor()
                .map_err(|k| format!("the force balance is singular at unknown {k}"))?;
            let mut rhs: Vec<f64> = (0..self.y.len())
                .map(|r| if r % m == m - 1 { -f0[r] } else { 0.0 })
                .collect();
            self.sys.solve(&mut rhs);
            for (y, d) in self.y.iter_mut().zip(&rhs) {
                *y += d;
            }
        }
        Ok(())
    }

    fn form_jacobian(&mut self, f0: &[f64]) {
        self.jac.clear();
        let jac = &mut self.jac;
        let evals = self.disc.jacobian(&self.y, f0, |r, c, v| jac.push((r, c, v)));
        self.stats.rhs_evals += evals + 1;
        self.work.jacobians += 1;
    }

    /// The model.
    pub fn model_arc(&self) -> Arc<dyn Model> {
        Arc::clone(&self.disc.model)
    }

    /// The moving-mesh work so far.
    pub fn work(&self) -> MovingWork {
        self.work
    }

    /// The discretisation (monitor, unpacking).
    pub fn disc(&self) -> &Disc {
        &self.disc
    }

    /// The state vector (interleaved per node: x, the conserved fields, v).
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// The node positions (increasing; the first in [0, L)).
    pub fn nodes(&self) -> &[f64] {
        &self.xs
    }

    /// The weighted RMS norm of the step's error at fixed points of the line
    /// ([`Disc::physical_error`]) against atol + tol |q|.
    fn error_norm(&self, e: &[f64], y: &[f64]) -> f64 {
        let (_, q, _) = self.disc.unpack(y);
        let ep = self.disc.physical_error(y, e);
        let mut sum = 0.0;
        let mut count = 0usize;
        for (f, (ef, qf)) in ep.iter().zip(&q).enumerate() {
            for (a, b) in ef.iter().zip(qf) {
                let w = self.atol[f] + self.cfg.tol * b.abs();
                sum += (a / w) * (a / w);
                count += 1;
            }
        }
        (sum / count.max(1) as f64).sqrt()
    }

    /// One attempt at a step of size `h` from the current state with the Jacobian formed.
    /// `Ok(Some((y, err)))` with the new state and its error norm; `Ok(None)` when Newton
    /// did not converge.
    fn attempt(&mut self, h: f64, k0: &[f64]) -> Option<(Vec<f64>, f64)> {
        let (len, m) = (self.y.len(), self.disc.m);
        let alg = |r: usize| r % m == m - 1;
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
        let mut k: Vec<Vec<f64>> = vec![k0.to_vec()];
        let mut yi = self.y.clone();
        let mut f = vec![0.0; len];
        let mut z = vec![0.0; len];
        for i in 1..S {
            // z = y_n + h Σ_{j<i} a_ij k_j on the differential rows
            for r in 0..len {
                if alg(r) {
                    z[r] = 0.0;
                } else {
                    let mut s = 0.0;
                    for (j, kj) in k.iter().enumerate() {
                        s += AI[i][j] * kj[r];
                    }
                    z[r] = self.y[r] + h * s;
                }
            }
            let mut converged = false;
            let mut prev = f64::INFINITY;
            for it in 0..10 {
                self.disc.rhs(&yi, &mut f);
                self.stats.rhs_evals += 1;
                self.work.newton_iterations += 1;
                let mut rhs: Vec<f64> = (0..len)
                    .map(|r| {
                        if alg(r) {
                            -f[r]
                        } else {
                            -(yi[r] - z[r] - h * GAMMA * f[r])
                        }
                    })
                    .collect();
                if rhs.iter().any(|v| !v.is_finite()) {
                    break;
                }
                if std::env::var("MOVING_FULL").is_ok() {
                    // debugging: the Jacobian at the iterate
                    self.jac.clear();
                    let jac = &mut self.jac;
                    self.disc.jacobian(&yi, &f, |r, c, v| jac.push((r, c, v)));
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
                    let _ = self.sys.factor();
                }
                self.sys.solve(&mut rhs);
                for (y, d) in yi.iter_mut().zip(&rhs) {
                    *y += d;
                }
                // converged when the fields at fixed points move no more (the mesh's own
                // positions are free)
                let norm = self.error_norm(&rhs, &yi);
                if std::env::var("MOVING_DEBUG").is_ok() {
                    eprintln!("h {h:.3e} stage {i} it {it} norm {norm:.3e}");
                }
                if !norm.is_finite() {
                    break;
                }
                if norm <= 0.05 || (it > 0 && norm <= 1e-3) {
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
                        (yi[r] - z[r]) / (h * GAMMA)
                    }
                })
                .collect();
            k.push(ki);
        }
        // stiffly accurate: the last stage is the solution; the error from b − b̂
        let mut e = vec![0.0; len];
        for r in 0..len {
            if !alg(r) {
                let mut s = 0.0;
                for (j, kj) in k.iter().enumerate() {
                    s += (B[j] - BHAT[j]) * kj[r];
                }
                e[r] = h * s;
            }
        }
        let err = self.error_norm(&e, &yi);
        if !err.is_finite() || yi.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some((yi, err))
    }

    /// Keeps the first node in [0, L): the mesh is shifted by a period when it drifts out
    /// (a relabelling of the same nodes; positions stay increasing).
    fn wrap(&mut self) {
        let (n, m, l) = (self.disc.n, self.disc.m, self.cfg.l);
        let shift = (self.y[0] / l).floor() * l;
        if shift != 0.0 {
            for j in 0..n {
                self.y[j * m] -= shift;
            }
        }
        self.xs.resize(n, 0.0);
        for j in 0..n {
            self.xs[j] = self.y[j * m];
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
        &self.grid
    }

    fn x(&self) -> &[f64] {
        &self.xs
    }

    fn model(&self) -> &dyn Model {
        self.disc.model.as_ref()
    }

    fn step(&mut self, t_stop: f64) -> Result<StepReport, StepError> {
        let mut h = self.h.min(self.cfg.dt_max);
        let mut rejected = 0;
        self.disc.freeze_monitor(&self.y);
        let mut k0 = vec![0.0; self.y.len()];
        self.disc.rhs(&self.y, &mut k0);
        self.form_jacobian(&k0);
        loop {
            let left = t_stop - self.t;
            // land on t_stop rather than just short of it
            if h >= left * (1.0 - 1e-12) {
                h = left;
            }
            if h < self.cfg.dt_min {
                return Err(StepError::StepSizeTooSmall { t: self.t, dt: h });
            }
            match self.attempt(h, &k0) {
                Some((y, err)) if err <= 1.0 => {
                    self.y = y;
                    self.t = if h == left { t_stop } else { self.t + h };
                    self.wrap();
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
                Some((_, err)) => {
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
        let (_, q, _) = self.disc.unpack(&self.y);
        *out = q;
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn integrals(&self) -> Vec<f64> {
        self.disc.integrals(&self.y)
    }

    fn save_state(&self) -> StepperState {
        StepperState::encode(
            "moving",
            &Saved {
                y: self.y.clone(),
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
        if s.y.len() != self.y.len() || s.atol.len() != self.atol.len() {
            return Err(StateError(format!(
                "the moving mesh has {} unknowns, the checkpoint {}",
                self.y.len(),
                s.y.len()
            )));
        }
        self.y = s.y;
        self.t = s.t;
        self.h = s.h;
        self.stats = StepStats {
            accepted: s.accepted,
            rejected: s.rejected,
            rhs_evals: s.rhs_evals,
        };
        self.work = s.work;
        self.atol = s.atol;
        self.wrap();
        Ok(())
    }
}
