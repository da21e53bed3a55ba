//! The right-hand side in Fourier space: the full F(Y) assembled from the model's local
//! kernels on the padded grid (the IMEX stepper forms N(Y) = F(Y) − L Y).

use crate::grid::Grid;
use num_complex::Complex64 as C;
use std::sync::Arc;
use stresslet_model::{views, views_mut, Mat3, Model};

const ZERO: C = C::new(0.0, 0.0);

/// Scratch and operators for evaluating the right-hand side; never allocates after `new`.
pub struct Rhs {
    pub(crate) model: Arc<dyn Model>,
    pub(crate) grid: Grid,
    /// number of fields
    pub(crate) nf: usize,
    /// stored coefficients per field
    pub(crate) nk: usize,
    /// modes that carry data (m < n/2)
    nact: usize,
    /// per-mode linear operator M(k_m)
    pub(crate) lin: Vec<Mat3>,
    /// i k / (1 + η k²) per mode
    vel: Vec<f64>,
    phys: Vec<Vec<f64>>,
    sig: Vec<f64>,
    v: Vec<f64>,
    work: Vec<f64>,
    src: Vec<Vec<f64>>,
    cm: Vec<C>,
    cm2: Vec<C>,
    vhat: Vec<C>,
    /// evaluations so far
    pub(crate) evals: usize,
    /// the turnover is split off (`time.turnover = "split"`): not in `lin` nor in the sources
    split: bool,
    /// the padded transforms' scratch, and how many they have done
    fft: FineScratch,
}

/// Scratch of the padded grid's transforms (so that none allocates), and their count.
struct FineScratch {
    buf: Vec<C>,
    count: usize,
}

impl Rhs {
    /// The right-hand side of `model` on `grid`; with `split` the local turnover is left out
    /// (of the sources and of the linear operator), for a stepper that applies
    /// [`Rhs::turnover_flow`] between its steps.
    pub fn new(model: Arc<dyn Model>, grid: Grid, split: bool) -> Self {
        let nf = model.n_fields();
        let nk = grid.nk();
        let m = grid.m;
        let mk = m / 2 + 1;
        let eta = model.eta();
        let turnover = if split {
            model.turnover_matrix()
        } else {
            [[0.0; 3]; 3]
        };
        let lin = grid
            .k
            .iter()
            .map(|&k| {
                let mut l = model.linear_matrix(k);
                for (row, t) in l.iter_mut().zip(&turnover) {
                    for (a, b) in row.iter_mut().zip(t) {
                        *a -= b;
                    }
                }
                l
            })
            .collect();
        let vel = grid.k.iter().map(|&k| k / (1.0 + eta * k * k)).collect();
        let nd = nf - usize::from(model.has_strain());
        Rhs {
            nf,
            nk,
            nact: grid.n / 2,
            lin,
            vel,
            phys: vec![vec![0.0; m]; nf],
            sig: vec![0.0; m],
            v: vec![0.0; m],
            work: vec![0.0; m],
            src: vec![vec![0.0; m]; nd],
            cm: vec![ZERO; mk],
            cm2: vec![ZERO; mk],
            vhat: vec![ZERO; nk],
            evals: 0,
            split,
            fft: FineScratch {
                buf: vec![
                    ZERO;
                    grid.r2c_m
                        .get_scratch_len()
                        .max(grid.c2r_m.get_scratch_len())
                ],
                count: 0,
            },
            model,
            grid,
        }
    }

    /// Advances the densities of `y` by `h` under the local turnover alone: the exact
    /// pointwise flow on the padded grid, projected back onto the active modes. False when the
    /// model has no such flow.
    pub fn turnover_flow(&mut self, y: &mut [C], h: f64) -> bool {
        let (nk, nact, nf) = (self.nk, self.nact, self.nf);
        self.fields_to_fine(y);
        let grid = &self.grid;
        let scale = 1.0 / grid.m as f64;
        {
            let mut fields = views_mut(&mut self.phys);
            if !self.model.turnover_flow(&grid.x_fine, &mut fields[..nf], h) {
                return false;
            }
        }
        let d0 = usize::from(self.model.has_strain());
        for f in d0..nf {
            Self::from_fine(grid, &mut self.fft, &mut self.phys[f], &mut self.cm);
            let o = &mut y[f * nk..(f + 1) * nk];
            for m in 0..nact {
                o[m] = self.cm[m] * scale;
            }
            o[0].im = 0.0;
            o[nact..].fill(ZERO);
        }
        true
    }

    /// Pads coefficients `c` (length nk) to the fine grid and transforms to grid values.
    fn to_fine(
        grid: &Grid,
        fft: &mut FineScratch,
        nact: usize,
        c: &[C],
        cm: &mut [C],
        out: &mut [f64],
    ) {
        cm[..nact].copy_from_slice(&c[..nact]);
        cm[0].im = 0.0;
        for z in cm[nact..].iter_mut() {
            *z = ZERO;
        }
        fft.count += 1;
        grid.c2r_m
            .process_with_scratch(cm, out, &mut fft.buf)
            .expect("fine inverse: sizes are set by Grid");
    }

    /// Every field of `y` on the padded grid, into `phys`.
    fn fields_to_fine(&mut self, y: &[C]) {
        let (nk, nact) = (self.nk, self.nact);
        for (f, u) in self.phys.iter_mut().enumerate() {
            Self::to_fine(
                &self.grid,
                &mut self.fft,
                nact,
                &y[f * nk..(f + 1) * nk],
                &mut self.cm,
                u,
            );
        }
    }

    /// Transforms fine-grid values to coefficients (scaled, truncated to the active modes).
    fn from_fine(grid: &Grid, fft: &mut FineScratch, u: &mut [f64], cm: &mut [C]) {
        fft.count += 1;
        grid.r2c_m
            .process_with_scratch(u, cm, &mut fft.buf)
            .expect("fine forward: sizes are set by Grid");
    }

    /// Padded-grid transforms done so far.
    pub(crate) fn transforms(&self) -> usize {
        self.fft.count
    }

    /// Writes the right-hand side F(Y) into `out` (both field-major, `nf × nk`).
    pub fn rhs(&mut self, y: &[C], out: &mut [C]) {
        self.evals += 1;
        let (nk, nact, nf) = (self.nk, self.nact, self.nf);
        self.fields_to_fine(y);
        let grid = &self.grid;
        let scale = 1.0 / grid.m as f64;
        let strain = self.model.has_strain();
        let d0 = usize::from(strain);
        {
            let fields = views(&self.phys);
            self.model.stress(&fields[..nf], &mut self.sig);
        }
        Self::from_fine(grid, &mut self.fft, &mut self.sig, &mut self.cm);
        for m in 0..nact {
            self.vhat[m] = self.cm[m] * C::new(0.0, self.vel[m] * scale);
        }
        for z in self.vhat[nact..].iter_mut() {
            *z = ZERO;
        }
        if strain {
            for m in 0..nact {
                out[m] = self.vhat[m] * C::new(0.0, grid.k[m]);
            }
            out[nact..nk].fill(ZERO);
        }
        Self::to_fine(
            grid,
            &mut self.fft,
            nact,
            &self.vhat,
            &mut self.cm,
            &mut self.v,
        );
        let dcoef = self.model.diffusion();
        let sources = self.model.has_sources() && !self.split;
        if sources {
            let fields = views(&self.phys);
            let nd = self.src.len();
            let mut outs = views_mut(&mut self.src);
            self.model
                .sources(&grid.x_fine, &fields[..nf], &mut outs[..nd]);
        }
        for f in d0..nf {
            for ((w, a), b) in self.work.iter_mut().zip(&self.phys[f]).zip(&self.v) {
                *w = a * b;
            }
            Self::from_fine(grid, &mut self.fft, &mut self.work, &mut self.cm);
            let o = &mut out[f * nk..(f + 1) * nk];
            let yf = &y[f * nk..(f + 1) * nk];
            for m in 0..nact {
                let k = grid.k[m];
                o[m] = self.cm[m] * C::new(0.0, -k * scale) - yf[m] * (dcoef * k * k);
            }
            o[nact..].fill(ZERO);
            if sources {
                Self::from_fine(grid, &mut self.fft, &mut self.src[f - d0], &mut self.cm2);
                for m in 0..nact {
                    o[m] += self.cm2[m] * scale;
                }
            }
        }
    }
}
