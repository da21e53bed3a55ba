//! The co-moving steady equations of a 1D periodic model in real coordinates.
//!
//! A travelling wave `u(x, t) = U(x − c t)` of `∂t u = F(u)` solves `G(U, c) = F(U) + c ∂x U = 0`.
//! `F` is the engine's own pseudo-spectral right-hand side ([`stresslet_spectral::Rhs`]), so a
//! solution here is a solution of the stepper's semi-discretisation, to round-off.
//!
//! **Coordinates.** Field `f`'s Fourier coefficients `c_m` (m < n/2, the modes that carry data)
//! are packed into `2·(n/2) − 1` reals: `Re c_0`, then `Re c_m, Im c_m` for m = 1 … n/2 − 1.
//! The fields follow one another ([`System::len`] reals in all).
//!
//! **Conserved means.** The mean of the strain (and of every density of a model without
//! turnover) never changes: its row of `∂G/∂U` is zero, so the steady problem fixes it to the
//! starting state's value instead (`c_0 − mean = 0`). The stability problem drops that row and
//! column: perturbations keep the mean, and the dropped direction is a zero eigenvalue that is a
//! conservation law, not an instability.

use num_complex::Complex64 as C;
use std::sync::Arc;
use stresslet_model::Model;
use stresslet_spectral::{Grid, Rhs};

/// A model at one parameter value.
pub type ModelAt = dyn Fn(f64) -> Result<Arc<dyn Model>, String> + Send + Sync;

/// The discretised co-moving problem: the grid, the packing, and the model as a function of
/// the continuation parameter.
pub struct System {
    /// Grid points.
    pub n: usize,
    /// Domain length.
    pub l: f64,
    /// De-aliasing factor of the products.
    pub dealias: f64,
    /// Fields of the model.
    pub nf: usize,
    /// Field names, in storage order.
    pub names: Vec<&'static str>,
    /// Modes that carry data (m < n/2).
    pub nact: usize,
    /// Reals per field.
    pub np: usize,
    /// Fields whose mean the dynamics conserves.
    pub conserved: Vec<bool>,
    /// The conserved means the steady problem holds (one per field; unused where not conserved).
    pub means: Vec<f64>,
    model_at: Box<ModelAt>,
    /// The right-hand side at the parameter value it was built for.
    cache: Option<(f64, Rhs)>,
    /// Wave numbers `k_m`, m < n/2.
    pub k: Vec<f64>,
    yc: Vec<C>,
    out: Vec<C>,
    /// Right-hand-side evaluations so far.
    pub evals: usize,
}

impl System {
    /// The problem on a periodic line of `n` points and length `l`, de-aliased by `dealias`,
    /// for the models `model_at(p)`; `p0` is where the model is first built (its fields and
    /// conservation laws are those of every `p`).
    ///
    /// # Errors
    /// The message of `model_at(p0)`, or a grid that is too small.
    pub fn new(
        n: usize,
        l: f64,
        dealias: f64,
        p0: f64,
        model_at: Box<ModelAt>,
    ) -> Result<Self, String> {
        if n < 8 || !n.is_multiple_of(2) {
            return Err(format!("domain.n = {n}: continuation needs an even n >= 8"));
        }
        let model = model_at(p0)?;
        let nf = model.n_fields();
        let nact = n / 2;
        let strain = model.has_strain();
        let conserved = (0..nf)
            .map(|f| (strain && f == 0) || (f >= usize::from(strain) && !model.has_sources()))
            .collect();
        let names = model.field_names().to_vec();
        let grid = Grid::new(n, l, dealias);
        let k = grid.k[..nact].to_vec();
        let nk = grid.nk();
        let means = model.steady_state();
        let rhs = Rhs::new(model, grid, false);
        Ok(System {
            n,
            l,
            dealias,
            nf,
            names,
            nact,
            np: 2 * nact - 1,
            conserved,
            means,
            model_at,
            cache: Some((p0, rhs)),
            k,
            yc: vec![C::new(0.0, 0.0); nf * nk],
            out: vec![C::new(0.0, 0.0); nf * nk],
            evals: 0,
        })
    }

    /// Reals in a packed state.
    pub fn len(&self) -> usize {
        self.nf * self.np
    }

    /// Whether a packed state is empty (never: a model has a field).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The model at `p`.
    ///
    /// # Errors
    /// The model's message when `p` is out of its range.
    pub fn model(&self, p: f64) -> Result<Arc<dyn Model>, String> {
        (self.model_at)(p)
    }

    fn rhs_at(&mut self, p: f64) -> Result<&mut Rhs, String> {
        let fresh = !matches!(&self.cache, Some((q, _)) if *q == p);
        if fresh {
            let model = (self.model_at)(p)?;
            let grid = Grid::new(self.n, self.l, self.dealias);
            self.cache = Some((p, Rhs::new(model, grid, false)));
        }
        match &mut self.cache {
            Some((_, rhs)) => Ok(rhs),
            None => Err("no right-hand side".into()),
        }
    }

    /// Index of `Re c_m` (and `Im c_m` one further, m ≥ 1) of field `f`.
    pub fn index(&self, f: usize, m: usize) -> usize {
        f * self.np + if m == 0 { 0 } else { 2 * m - 1 }
    }

    /// Coefficient `c_m` of field `f` of a packed state.
    pub fn coef(&self, x: &[f64], f: usize, m: usize) -> C {
        let i = self.index(f, m);
        if m == 0 {
            C::new(x[i], 0.0)
        } else {
            C::new(x[i], x[i + 1])
        }
    }

    /// Packs coefficients (field-major, `nf × (n/2 + 1)`) into reals.
    pub fn pack(&self, y: &[C], x: &mut [f64]) {
        let nk = self.nact + 1;
        for f in 0..self.nf {
            let c = &y[f * nk..(f + 1) * nk];
            x[self.index(f, 0)] = c[0].re;
            for m in 1..self.nact {
                let i = self.index(f, m);
                x[i] = c[m].re;
                x[i + 1] = c[m].im;
            }
        }
    }

    /// Unpacks reals into coefficients (the Nyquist mode zero).
    pub fn unpack(&self, x: &[f64], y: &mut [C]) {
        let nk = self.nact + 1;
        for f in 0..self.nf {
            let c = &mut y[f * nk..(f + 1) * nk];
            c.fill(C::new(0.0, 0.0));
            for (m, z) in c.iter_mut().enumerate().take(self.nact) {
                *z = self.coef(x, f, m);
            }
        }
    }

    /// Packed state of grid values `fields[f][j]` at `x_j = j L/n` (their modes m ≥ n/2 are
    /// dropped).
    pub fn from_grid(&self, fields: &[Vec<f64>]) -> Vec<f64> {
        let grid = Grid::new(self.n, self.l, self.dealias);
        let nk = grid.nk();
        let mut y = vec![C::new(0.0, 0.0); self.nf * nk];
        for (f, u) in fields.iter().enumerate().take(self.nf) {
            grid.forward(u, &mut y[f * nk..(f + 1) * nk]);
        }
        let mut x = vec![0.0; self.len()];
        self.pack(&y, &mut x);
        x
    }

    /// Grid values (at `j L/n`) of a packed state.
    pub fn to_grid(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let grid = Grid::new(self.n, self.l, self.dealias);
        let nk = grid.nk();
        let mut y = vec![C::new(0.0, 0.0); self.nf * nk];
        self.unpack(x, &mut y);
        (0..self.nf)
            .map(|f| {
                let mut u = vec![0.0; self.n];
                grid.inverse(&y[f * nk..(f + 1) * nk], &mut u);
                u
            })
            .collect()
    }

    /// `∂x U` of a packed state (the direction of a translation).
    pub fn derivative(&self, x: &[f64]) -> Vec<f64> {
        let mut d = vec![0.0; self.len()];
        for f in 0..self.nf {
            for m in 1..self.nact {
                let i = self.index(f, m);
                let (re, im) = (x[i], x[i + 1]);
                // i k (re + i im) = −k im + i k re
                d[i] = -self.k[m] * im;
                d[i + 1] = self.k[m] * re;
            }
        }
        d
    }

    /// How far the state's motion is from a rigid translation: `|F − (F·∂xU / |∂xU|²) ∂xU| / |F|`
    /// (0 for a travelling wave, whose time derivative is `−c ∂xU`; NaN for a state at rest).
    ///
    /// # Errors
    /// The model's message when `p` is out of its range.
    pub fn modulation(&mut self, x: &[f64], p: f64) -> Result<f64, String> {
        let mut f = vec![0.0; self.len()];
        self.flow(x, 0.0, p, &mut f)?;
        let d = self.derivative(x);
        let (dd, fd, ff) = (dot(&d, &d), dot(&f, &d), dot(&f, &f));
        let rest: f64 = f
            .iter()
            .zip(&d)
            .map(|(a, b)| (a - fd / dd * b).powi(2))
            .sum();
        Ok((rest / ff).sqrt())
    }

    /// `F(U) + c ∂x U` at parameter `p` into `g`: the time derivative of the state in the frame
    /// moving at `c` (zero for a travelling wave of speed c). Rows of conserved means hold zero.
    ///
    /// # Errors
    /// The model's message when `p` is out of its range.
    pub fn flow(&mut self, x: &[f64], c: f64, p: f64, g: &mut [f64]) -> Result<(), String> {
        let mut yc = std::mem::take(&mut self.yc);
        let mut out = std::mem::take(&mut self.out);
        self.unpack(x, &mut yc);
        let r = self.rhs_at(p).map(|rhs| rhs.rhs(&yc, &mut out));
        if r.is_ok() {
            self.pack(&out, g);
        }
        self.yc = yc;
        self.out = out;
        self.evals += 1;
        r?;
        let d = self.derivative(x);
        for (gi, di) in g.iter_mut().zip(&d) {
            *gi += c * di;
        }
        for f in 0..self.nf {
            if self.conserved[f] {
                g[self.index(f, 0)] = 0.0;
            }
        }
        Ok(())
    }

    /// The steady residual `G(U, c; p)`: [`System::flow`] with each conserved mean's row
    /// replaced by its constraint `c_0 − mean`.
    ///
    /// # Errors
    /// As [`System::flow`].
    pub fn residual(&mut self, x: &[f64], c: f64, p: f64, g: &mut [f64]) -> Result<(), String> {
        self.flow(x, c, p, g)?;
        for f in 0..self.nf {
            if self.conserved[f] {
                let i = self.index(f, 0);
                g[i] = x[i] - self.means[f];
            }
        }
        Ok(())
    }

    /// `∂G/∂U` at `(x, c, p)` by central differences, column by column (`2 len` evaluations of
    /// F), as a dense row-major matrix; `flow_only` gives the flow's Jacobian (zero rows at the
    /// conserved means) instead of the residual's (unit rows there).
    ///
    /// # Errors
    /// As [`System::flow`].
    pub fn jacobian(
        &mut self,
        x: &[f64],
        c: f64,
        p: f64,
        flow_only: bool,
    ) -> Result<Vec<Vec<f64>>, String> {
        let n = self.len();
        let mut jt = vec![vec![0.0; n]; n];
        let mut xp = x.to_vec();
        let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
        let scale = x.iter().fold(0.0_f64, |a, v| a.max(v.abs())).max(1e-3);
        for j in 0..n {
            let h = 1e-6 * scale;
            xp[j] = x[j] + h;
            self.flow(&xp, c, p, &mut gp)?;
            xp[j] = x[j] - h;
            self.flow(&xp, c, p, &mut gm)?;
            xp[j] = x[j];
            for (i, row) in jt[j].iter_mut().enumerate() {
                *row = (gp[i] - gm[i]) / (2.0 * h);
            }
        }
        let mut jac = vec![vec![0.0; n]; n];
        for (j, col) in jt.iter().enumerate() {
            for (i, v) in col.iter().enumerate() {
                jac[i][j] = *v;
            }
        }
        if !flow_only {
            for f in 0..self.nf {
                if self.conserved[f] {
                    let i = self.index(f, 0);
                    jac[i].fill(0.0);
                    jac[i][i] = 1.0;
                }
            }
        }
        Ok(jac)
    }

    /// `∂G/∂p` by central differences (relative step 1e-6).
    ///
    /// # Errors
    /// As [`System::flow`].
    pub fn d_param(&mut self, x: &[f64], c: f64, p: f64) -> Result<Vec<f64>, String> {
        let n = self.len();
        let h = 1e-6 * p.abs().max(1.0);
        let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
        self.flow(x, c, p + h, &mut gp)?;
        self.flow(x, c, p - h, &mut gm)?;
        // build the cache back at p for the next residual
        self.rhs_at(p)?;
        Ok(gp
            .iter()
            .zip(&gm)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect())
    }

    /// Packed homogeneous steady state of the model at `p` (conserved means as held).
    ///
    /// # Errors
    /// As [`System::model`].
    pub fn homogeneous(&self, p: f64) -> Result<Vec<f64>, String> {
        let s = self.model(p)?.steady_state();
        let mut x = vec![0.0; self.len()];
        for f in 0..self.nf {
            x[self.index(f, 0)] = if self.conserved[f] {
                self.means[f]
            } else {
                s[f]
            };
        }
        Ok(x)
    }

    /// Energy of each mode m (summed over fields, m ≥ 1) of a packed (possibly complex)
    /// vector: what a pattern or an eigenvector is made of.
    pub fn mode_energy(&self, v: &[C]) -> Vec<f64> {
        let mut e = vec![0.0; self.nact];
        for f in 0..self.nf {
            for (m, em) in e.iter_mut().enumerate().skip(1) {
                let i = self.index(f, m);
                *em += v[i].norm_sqr() + v[i + 1].norm_sqr();
            }
        }
        e
    }

    /// The mode that carries most of field `f`'s variation (0 for a homogeneous field).
    pub fn carrier(&self, x: &[f64], f: usize) -> usize {
        (1..self.nact)
            .map(|m| (m, self.coef(x, f, m).norm_sqr()))
            .filter(|&(_, e)| e > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(m, _)| m)
    }

    /// Spectral tail of a packed state: the largest ratio, over fields with variation, of the
    /// amplitude of the top third of the modes to the field's largest mode amplitude.
    pub fn tail(&self, x: &[f64]) -> f64 {
        let top = 2 * self.nact / 3;
        (0..self.nf)
            .filter_map(|f| {
                let amp = |m: usize| self.coef(x, f, m).norm();
                let big = (1..self.nact).map(amp).fold(0.0, f64::max);
                (big > 1e-12).then(|| (top..self.nact).map(amp).fold(0.0, f64::max) / big)
            })
            .fold(0.0, f64::max)
    }
}

/// The Euclidean inner product of two packed vectors.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
