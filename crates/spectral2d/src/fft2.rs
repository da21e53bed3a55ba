//! Real 2D FFTs on an ny × nx row-major grid: real FFTs along x (rows), complex FFTs along y
//! (columns), rayon over rows and columns. Each row and column is transformed by the same
//! code whatever the thread count, so results do not depend on it.

use num_complex::Complex64 as C;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

const ZERO: C = C::new(0.0, 0.0);

/// Plans for one grid size. Spectra are ny × (nx/2 + 1), row-major, scaled by 1/(nx ny) so
/// that entry 0 is the mean.
pub struct Fft2 {
    /// points along x
    pub nx: usize,
    /// points along y
    pub ny: usize,
    /// spectrum columns (nx/2 + 1)
    pub mx: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
}

impl Fft2 {
    /// Plans for an ny × nx grid (both even).
    pub fn new(nx: usize, ny: usize) -> Self {
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        Fft2 {
            nx,
            ny,
            mx: nx / 2 + 1,
            r2c: rp.plan_fft_forward(nx),
            c2r: rp.plan_fft_inverse(nx),
            fy: cp.plan_fft_forward(ny),
            iy: cp.plan_fft_inverse(ny),
        }
    }

    /// Spectrum length.
    pub fn len(&self) -> usize {
        self.ny * self.mx
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// FFTs along y: transpose into columns, transform, transpose back (all in parallel).
    fn columns(&self, spec: &mut [C], fft: &Arc<dyn Fft<f64>>) {
        let (ny, mx) = (self.ny, self.mx);
        let mut cols = vec![ZERO; ny * mx];
        {
            let src: &[C] = spec;
            cols.par_chunks_mut(ny).enumerate().for_each_init(
                || vec![ZERO; fft.get_inplace_scratch_len()],
                |scratch, (c, col)| {
                    for (r, z) in col.iter_mut().enumerate() {
                        *z = src[r * mx + c];
                    }
                    fft.process_with_scratch(col, scratch);
                },
            );
        }
        let cols = &cols;
        spec.par_chunks_mut(mx).enumerate().for_each(|(r, row)| {
            for (c, z) in row.iter_mut().enumerate() {
                *z = cols[c * ny + r];
            }
        });
    }

    /// `spec = FFT2(grid) / (nx ny)`.
    pub fn forward(&self, grid: &[f64], spec: &mut [C]) {
        let (nx, mx) = (self.nx, self.mx);
        let scale = 1.0 / (self.nx * self.ny) as f64;
        spec.par_chunks_mut(mx)
            .zip(grid.par_chunks(nx))
            .for_each_init(
                || (vec![0.0; nx], self.r2c.make_scratch_vec()),
                |(row, scratch), (out, g)| {
                    row.copy_from_slice(g);
                    let _ = self.r2c.process_with_scratch(row, out, scratch);
                    for z in out.iter_mut() {
                        *z *= scale;
                    }
                },
            );
        self.columns(spec, &self.fy);
    }

    /// `grid = IFFT2(spec) × (nx ny)` (the inverse of [`Fft2::forward`]); `spec` is used as
    /// scratch.
    pub fn inverse(&self, spec: &mut [C], grid: &mut [f64]) {
        let (nx, mx) = (self.nx, self.mx);
        self.columns(spec, &self.iy);
        grid.par_chunks_mut(nx)
            .zip(spec.par_chunks_mut(mx))
            .for_each_init(
                || self.c2r.make_scratch_vec(),
                |scratch, (g, row)| {
                    // a real signal's DC and Nyquist terms are real
                    row[0].im = 0.0;
                    row[mx - 1].im = 0.0;
                    let _ = self.c2r.process_with_scratch(row, g, scratch);
                },
            );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_a_single_mode() {
        let (nx, ny) = (16, 8);
        let f = Fft2::new(nx, ny);
        let (lx, ly) = (3.0, 2.0);
        let g: Vec<f64> = (0..ny * nx)
            .map(|i| {
                let (x, y) = (
                    (i % nx) as f64 * lx / nx as f64,
                    (i / nx) as f64 * ly / ny as f64,
                );
                1.5 + (2.0 * std::f64::consts::PI * (2.0 * x / lx + 3.0 * y / ly)).cos()
            })
            .collect();
        let mut s = vec![ZERO; f.len()];
        f.forward(&g, &mut s);
        assert!((s[0].re - 1.5).abs() < 1e-14);
        // cos(2π(2x/Lx + 3y/Ly)) = ½ e^{i(...)} + c.c.: row ky = 3, column kx = 2
        assert!((s[3 * f.mx + 2].re - 0.5).abs() < 1e-14);
        let mut back = vec![0.0; nx * ny];
        f.inverse(&mut s, &mut back);
        for (a, b) in g.iter().zip(&back) {
            assert!((a - b).abs() < 1e-13);
        }
    }
}
