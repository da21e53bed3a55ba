//! The periodic grid, its wave numbers and the FFT plans.

use num_complex::Complex64 as C;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// A periodic grid of `n` points on [0, L), with the padded grid used for products.
pub struct Grid {
    /// Number of grid points (even).
    pub n: usize,
    /// Domain length.
    pub l: f64,
    /// Grid coordinates `x_j = x_0 + j L/n` (`x_0 = 0` unless built with an offset).
    pub x: Vec<f64>,
    /// Wave numbers `k_m = 2π m/L`, m = 0..=n/2.
    pub k: Vec<f64>,
    /// Points of the padded (de-aliasing) grid.
    pub m: usize,
    /// Coordinates on the padded grid.
    pub x_fine: Vec<f64>,
    r2c_n: Arc<dyn RealToComplex<f64>>,
    c2r_n: Arc<dyn ComplexToReal<f64>>,
    pub(crate) r2c_m: Arc<dyn RealToComplex<f64>>,
    pub(crate) c2r_m: Arc<dyn ComplexToReal<f64>>,
}

impl Grid {
    /// Plans the transforms. `dealias` ≥ 1 is the padding factor (2 de-aliases cubic terms).
    ///
    /// # Panics
    /// If `n` is odd or below 4, or `dealias < 1` (validated earlier by the scene).
    pub fn new(n: usize, l: f64, dealias: f64) -> Self {
        Self::with_offset(n, l, dealias, 0.0)
    }

    /// As [`Grid::new`], with grid points at `offset + j L/n` (the coefficients then describe
    /// `u(x − offset)`; products and sources see the shifted coordinates).
    ///
    /// # Panics
    /// As [`Grid::new`].
    pub fn with_offset(n: usize, l: f64, dealias: f64, offset: f64) -> Self {
        assert!(
            n >= 4 && n.is_multiple_of(2),
            "Grid: n = {n} must be even and >= 4"
        );
        assert!(dealias >= 1.0, "Grid: dealias = {dealias} < 1");
        let mut m = (dealias * n as f64).ceil() as usize;
        m += m % 2;
        let mut planner = RealFftPlanner::<f64>::new();
        let dx = l / n as f64;
        let dxf = l / m as f64;
        Grid {
            n,
            l,
            x: (0..n).map(|j| offset + j as f64 * dx).collect(),
            k: (0..=n / 2)
                .map(|j| 2.0 * std::f64::consts::PI * j as f64 / l)
                .collect(),
            m,
            x_fine: (0..m).map(|j| offset + j as f64 * dxf).collect(),
            r2c_n: planner.plan_fft_forward(n),
            c2r_n: planner.plan_fft_inverse(n),
            r2c_m: planner.plan_fft_forward(m),
            c2r_m: planner.plan_fft_inverse(m),
        }
    }

    /// Number of stored coefficients, n/2 + 1 (the last, Nyquist, is kept at zero).
    pub fn nk(&self) -> usize {
        self.n / 2 + 1
    }

    /// Coefficients `c_m = FFT(u)/n` of grid values `u` (Nyquist set to zero).
    pub fn forward(&self, u: &[f64], out: &mut [C]) {
        let mut buf = u.to_vec();
        self.r2c_n
            .process(&mut buf, out)
            .expect("forward: buffer sizes are set by Grid");
        let s = 1.0 / self.n as f64;
        for c in out.iter_mut() {
            *c *= s;
        }
        out[self.n / 2] = C::new(0.0, 0.0);
    }

    /// Grid values from coefficients.
    pub fn inverse(&self, c: &[C], out: &mut [f64]) {
        self.inverse_with(c, out, &mut vec![], &mut vec![]);
    }

    /// [`Grid::inverse`] with caller-held buffers for the coefficients' copy and the
    /// transform's scratch (resized on first use), so that a repeated call allocates nothing.
    pub fn inverse_with(&self, c: &[C], out: &mut [f64], copy: &mut Vec<C>, scratch: &mut Vec<C>) {
        copy.clear();
        copy.extend_from_slice(c);
        copy[0].im = 0.0;
        copy[self.n / 2] = C::new(0.0, 0.0);
        scratch.resize(self.c2r_n.get_scratch_len(), C::new(0.0, 0.0));
        self.c2r_n
            .process_with_scratch(copy, out, scratch)
            .expect("inverse: buffer sizes are set by Grid");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn forward_inverse_roundtrip_and_derivative() {
        let g = Grid::new(64, 7.0, 2.0);
        let u: Vec<f64> =
            g.x.iter()
                .map(|&x| (2.0 * std::f64::consts::PI * 3.0 * x / 7.0).sin())
                .collect();
        let mut c = vec![C::new(0.0, 0.0); g.nk()];
        g.forward(&u, &mut c);
        let mut back = vec![0.0; 64];
        g.inverse(&c, &mut back);
        for (a, b) in u.iter().zip(&back) {
            assert!((a - b).abs() < 1e-13);
        }
        // spectral derivative: i k c
        let d: Vec<C> = c
            .iter()
            .zip(&g.k)
            .map(|(c, k)| c * C::new(0.0, *k))
            .collect();
        g.inverse(&d, &mut back);
        let kk = 2.0 * std::f64::consts::PI * 3.0 / 7.0;
        for (x, b) in g.x.iter().zip(&back) {
            assert!((kk * (kk * x).cos() - b).abs() < 1e-12);
        }
    }
}
