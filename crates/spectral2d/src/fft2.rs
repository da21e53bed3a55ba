//! Real 2D FFTs on an ny × nx row-major grid: real FFTs along x (rows), complex FFTs along y
//! (columns), in parallel over rows and over blocks of columns when asked. Each row and column
//! is transformed by the same code whatever the thread count, so results do not depend on it.
//!
//! Nothing allocates after [`Fft2::new`]: the row transforms' scratch and the column blocks'
//! buffers are planned once. A column pass gathers [`BLOCK`] neighbouring columns into one
//! contiguous buffer (each row contributes `BLOCK` adjacent coefficients, whole cache lines),
//! transforms them there and scatters them back: one read and one write of the spectrum.

use num_complex::Complex64 as C;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

const ZERO: C = C::new(0.0, 0.0);

/// Columns per block of the column pass (8 coefficients: two cache lines of each row).
pub const BLOCK: usize = 4;

/// Rows per parallel task of the row pass.
const ROWS: usize = 4;

/// A block's buffer: its columns one after another, then the column FFT's scratch.
type BlockBuf = Mutex<Vec<C>>;

/// Plans and buffers for one grid size. Spectra are ny × (nx/2 + 1), row-major, scaled by
/// 1/(nx ny) so that entry 0 is the mean.
pub struct Fft2 {
    /// points along x
    pub nx: usize,
    /// points along y
    pub ny: usize,
    /// spectrum columns (nx/2 + 1)
    pub mx: usize,
    parallel: bool,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
    /// one buffer per block of columns
    blocks: Vec<BlockBuf>,
    /// one row buffer (and scratch) per task of rows
    rows: Vec<Mutex<(Vec<f64>, Vec<C>)>>,
    /// 2D transforms done (forward or inverse)
    count: AtomicUsize,
    /// of which pruned (column FFTs of only the leading columns)
    pruned: AtomicUsize,
}

/// A spectrum's base pointer, shared by the tasks of a column pass, which touch disjoint
/// columns.
#[derive(Clone, Copy)]
struct Columns(*mut C);
// SAFETY: the pointer is only dereferenced inside `Fft2::columns`, where each task reads and
// writes only the columns of its own block, so no element is touched by two tasks.
unsafe impl Send for Columns {}
// SAFETY: as above.
unsafe impl Sync for Columns {}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // a poisoned buffer is only scratch: its contents are overwritten before use
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Fft2 {
    /// Plans for an ny × nx grid (both even), transformed on rayon's threads when `parallel`.
    pub fn new(nx: usize, ny: usize, parallel: bool) -> Self {
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        let mx = nx / 2 + 1;
        let (r2c, c2r) = (rp.plan_fft_forward(nx), rp.plan_fft_inverse(nx));
        let (fy, iy): (Arc<dyn Fft<f64>>, Arc<dyn Fft<f64>>) =
            (cp.plan_fft_forward(ny), cp.plan_fft_inverse(ny));
        let col_scratch = fy
            .get_inplace_scratch_len()
            .max(iy.get_inplace_scratch_len());
        let blocks = (0..mx.div_ceil(BLOCK))
            .map(|_| Mutex::new(vec![ZERO; BLOCK * ny + col_scratch]))
            .collect();
        let row_scratch = r2c.get_scratch_len().max(c2r.get_scratch_len());
        let rows = (0..ny.div_ceil(ROWS))
            .map(|_| Mutex::new((vec![0.0; nx], vec![ZERO; row_scratch])))
            .collect();
        Fft2 {
            nx,
            ny,
            mx,
            parallel,
            r2c,
            c2r,
            fy,
            iy,
            blocks,
            rows,
            count: AtomicUsize::new(0),
            pruned: AtomicUsize::new(0),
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

    /// 2D transforms done so far (each forward or inverse counts one).
    pub fn transforms(&self) -> usize {
        self.count.load(Ordering::Relaxed)
    }

    /// Of [`Fft2::transforms`], those pruned to the leading columns.
    pub fn pruned_transforms(&self) -> usize {
        self.pruned.load(Ordering::Relaxed)
    }

    /// Whether the transforms run on rayon's threads.
    pub fn parallel(&self) -> bool {
        self.parallel
    }

    /// FFTs along y of `dst`'s columns, read from `src` (`None`: from `dst` itself): the
    /// blocks that hold the first `cols` columns (a pruned pass when `cols < mx`; the other
    /// columns of `dst` are left as they were).
    fn columns(&self, src: Option<&[C]>, dst: &mut [C], fft: &Arc<dyn Fft<f64>>, cols: usize) {
        let (ny, mx) = (self.ny, self.mx);
        assert_eq!(dst.len(), ny * mx, "Fft2: spectrum length");
        if let Some(s) = src {
            assert_eq!(s.len(), ny * mx, "Fft2: spectrum length");
        }
        let base = Columns(dst.as_mut_ptr());
        let src = src.map(|s| Columns(s.as_ptr().cast_mut()));
        let task = |b: usize| {
            let (base, src) = (base, src);
            let c0 = b * BLOCK;
            let w = BLOCK.min(mx - c0);
            let mut guard = lock(&self.blocks[b]);
            let (cols, scratch) = guard.split_at_mut(BLOCK * ny);
            let from = src.unwrap_or(base).0;
            let mut col: [&mut [C]; BLOCK] = Default::default();
            for (slot, c) in col.iter_mut().zip(cols.chunks_exact_mut(ny)) {
                *slot = c;
            }
            let col = &mut col[..w];
            for r in 0..ny {
                // SAFETY: r < ny and c0 + w <= mx: the w coefficients lie inside the ny × mx
                // spectrum, in columns that this task alone touches (see `Columns`).
                let row = unsafe { std::slice::from_raw_parts(from.add(r * mx + c0), w) };
                for (c, v) in col.iter_mut().zip(row) {
                    c[r] = *v;
                }
            }
            for c in col.iter_mut() {
                fft.process_with_scratch(c, scratch);
            }
            for r in 0..ny {
                // SAFETY: as above.
                let row = unsafe { std::slice::from_raw_parts_mut(base.0.add(r * mx + c0), w) };
                for (v, c) in row.iter_mut().zip(col.iter()) {
                    *v = c[r];
                }
            }
        };
        let nb = cols.min(mx).div_ceil(BLOCK);
        if self.parallel {
            (0..nb).into_par_iter().for_each(task);
        } else {
            (0..nb).for_each(task);
        }
    }

    /// `spec = FFT2(grid) / (nx ny)`.
    pub fn forward(&self, grid: &[f64], spec: &mut [C]) {
        self.forward_pruned(grid, spec, self.mx);
    }

    /// `spec = FFT2(g) / (nx ny)` of a grid that is never stored: `fill(r, row)` writes row
    /// `r` of g straight into the row transform's buffer (a pointwise kernel fused into the
    /// transform, saving one write and one read of the grid), pruned to the first `cols`
    /// columns as [`Fft2::forward_pruned`] when `cols < mx`. The same bits as forming the grid
    /// and transforming it.
    pub fn forward_fused<F>(&self, fill: F, spec: &mut [C], cols: usize)
    where
        F: Fn(usize, &mut [f64]) + Sync,
    {
        self.count.fetch_add(1, Ordering::Relaxed);
        let mx = self.mx;
        let scale = 1.0 / (self.nx * self.ny) as f64;
        let task = |(i, out): (usize, &mut [C])| {
            let mut guard = lock(&self.rows[i]);
            let (row, scratch) = &mut *guard;
            for (k, o) in out.chunks_mut(mx).enumerate() {
                fill(i * ROWS + k, row);
                let _ = self.r2c.process_with_scratch(row, o, scratch);
                for z in o.iter_mut() {
                    *z *= scale;
                }
            }
        };
        if self.parallel {
            spec.par_chunks_mut(ROWS * mx).enumerate().for_each(task);
        } else {
            spec.chunks_mut(ROWS * mx).enumerate().for_each(task);
        }
        if cols < mx {
            self.pruned.fetch_add(1, Ordering::Relaxed);
        }
        self.columns(None, spec, &self.fy, cols);
    }

    /// [`Fft2::forward`] for a caller that reads only the first `cols` columns of the spectrum
    /// (the modes a truncation keeps): the column FFTs of the others are skipped, and their
    /// entries are left unspecified. The columns it computes are the same bits as a full
    /// transform's.
    pub fn forward_pruned(&self, grid: &[f64], spec: &mut [C], cols: usize) {
        let nx = self.nx;
        self.forward_fused(
            |r, row| row.copy_from_slice(&grid[r * nx..(r + 1) * nx]),
            spec,
            cols,
        );
    }

    /// `grid = IFFT2(spec) × (nx ny)` (the inverse of [`Fft2::forward`]); `spec` is used as
    /// scratch.
    pub fn inverse(&self, spec: &mut [C], grid: &mut [f64]) {
        self.columns(None, spec, &self.iy, self.mx);
        self.rows_inverse(spec, grid);
    }

    /// As [`Fft2::inverse`], leaving `spec` intact: `work` (the spectrum's length) takes the
    /// column pass's output.
    pub fn inverse_from(&self, spec: &[C], work: &mut [C], grid: &mut [f64]) {
        self.columns(Some(spec), work, &self.iy, self.mx);
        self.rows_inverse(work, grid);
    }

    /// [`Fft2::inverse_from`] of a spectrum that is zero beyond its first `cols` columns (a
    /// truncated one): the zero columns need no FFT, and are written as zeros into `work`.
    /// The same bits as the full transform.
    pub fn inverse_from_pruned(&self, spec: &[C], work: &mut [C], grid: &mut [f64], cols: usize) {
        let done = (cols.min(self.mx).div_ceil(BLOCK) * BLOCK).min(self.mx);
        if done < self.mx {
            self.pruned.fetch_add(1, Ordering::Relaxed);
            for row in work.chunks_mut(self.mx) {
                row[done..].fill(ZERO);
            }
        }
        self.columns(Some(spec), work, &self.iy, cols);
        self.rows_inverse(work, grid);
    }

    /// The row pass of an inverse transform.
    fn rows_inverse(&self, spec: &mut [C], grid: &mut [f64]) {
        self.count.fetch_add(1, Ordering::Relaxed);
        let (nx, mx) = (self.nx, self.mx);
        let task = |(i, (g, s)): (usize, (&mut [f64], &mut [C]))| {
            let mut guard = lock(&self.rows[i]);
            let scratch = &mut guard.1;
            for (g, row) in g.chunks_mut(nx).zip(s.chunks_mut(mx)) {
                // a real signal's DC and Nyquist terms are real
                row[0].im = 0.0;
                row[mx - 1].im = 0.0;
                let _ = self.c2r.process_with_scratch(row, g, scratch);
            }
        };
        if self.parallel {
            grid.par_chunks_mut(ROWS * nx)
                .zip(spec.par_chunks_mut(ROWS * mx))
                .enumerate()
                .for_each(task);
        } else {
            grid.chunks_mut(ROWS * nx)
                .zip(spec.chunks_mut(ROWS * mx))
                .enumerate()
                .for_each(task);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(nx: usize, ny: usize) -> Vec<f64> {
        let (lx, ly) = (3.0, 2.0);
        (0..ny * nx)
            .map(|i| {
                let (x, y) = (
                    (i % nx) as f64 * lx / nx as f64,
                    (i / nx) as f64 * ly / ny as f64,
                );
                1.5 + (2.0 * std::f64::consts::PI * (2.0 * x / lx + 3.0 * y / ly)).cos()
                    + 0.1 * (x * y).sin()
            })
            .collect()
    }

    #[test]
    fn round_trip_and_a_single_mode() {
        let (nx, ny) = (16, 8);
        let f = Fft2::new(nx, ny, false);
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
        assert_eq!(f.transforms(), 2);
    }

    /// Blocks that do not divide the columns (mx = 21 = 2·8 + 5), rows that do not divide the
    /// row tasks (ny = 10): serial, parallel and a naive 2D DFT give the same spectrum, the
    /// first two to the bit; `inverse_from` leaves its input intact and equals `inverse`.
    #[test]
    fn ragged_blocks_serial_parallel_and_naive_agree() {
        let (nx, ny) = (40, 10);
        let g = field(nx, ny);
        let (fs, fp) = (Fft2::new(nx, ny, false), Fft2::new(nx, ny, true));
        let (mut s1, mut s2) = (vec![ZERO; fs.len()], vec![ZERO; fs.len()]);
        fs.forward(&g, &mut s1);
        fp.forward(&g, &mut s2);
        assert_eq!(s1, s2);
        for r in 0..ny {
            for c in 0..fs.mx {
                let mut z = ZERO;
                for (i, v) in g.iter().enumerate() {
                    let (x, y) = (i % nx, i / nx);
                    let a = -2.0
                        * std::f64::consts::PI
                        * (c as f64 * x as f64 / nx as f64 + r as f64 * y as f64 / ny as f64);
                    z += C::new(a.cos(), a.sin()) * *v;
                }
                z /= (nx * ny) as f64;
                assert!((z - s1[r * fs.mx + c]).norm() < 1e-13, "mode ({r}, {c})");
            }
        }
        let keep = s1.clone();
        let mut work = vec![ZERO; fs.len()];
        let (mut a, mut b) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
        fp.inverse_from(&s1, &mut work, &mut a);
        assert_eq!(s1, keep);
        fs.inverse(&mut s1, &mut b);
        assert_eq!(a, b);
        for (x, y) in a.iter().zip(&g) {
            assert!((x - y).abs() < 1e-13);
        }
    }

    /// A fused forward (rows written by a kernel) is the forward of the grid the kernel
    /// would have written, to the bit, full and pruned.
    #[test]
    fn fused_forward_equals_forward_of_the_grid() {
        let (nx, ny) = (24, 10);
        let g = field(nx, ny);
        let f = Fft2::new(nx, ny, true);
        // a product formed into the row buffer, against the stored product grid
        let square: Vec<f64> = g.iter().map(|v| v * v).collect();
        let fill = |r: usize, row: &mut [f64]| {
            for (k, z) in row.iter_mut().enumerate() {
                *z = g[r * nx + k] * g[r * nx + k];
            }
        };
        let (mut a, mut b) = (vec![ZERO; f.len()], vec![ZERO; f.len()]);
        f.forward(&square, &mut a);
        f.forward_fused(fill, &mut b, f.mx);
        assert_eq!(a, b);
        f.forward_fused(fill, &mut b, 5);
        for r in 0..ny {
            assert_eq!(a[r * f.mx..r * f.mx + 5], b[r * f.mx..r * f.mx + 5]);
        }
    }

    /// Pruned transforms give the bits of full ones where they are defined: a forward pruned
    /// to 14 of 21 columns (not a multiple of the block) in those columns, and an inverse of a
    /// spectrum truncated to 14 columns everywhere.
    #[test]
    fn pruned_transforms_equal_full_ones_where_defined() {
        let (nx, ny) = (40, 12);
        let g = field(nx, ny);
        for parallel in [false, true] {
            let f = Fft2::new(nx, ny, parallel);
            let cols = 14;
            let (mut full, mut pruned) = (vec![ZERO; f.len()], vec![ZERO; f.len()]);
            f.forward(&g, &mut full);
            f.forward_pruned(&g, &mut pruned, cols);
            for r in 0..ny {
                assert_eq!(
                    full[r * f.mx..r * f.mx + cols],
                    pruned[r * f.mx..r * f.mx + cols]
                );
            }
            // truncate, and invert both ways
            for row in full.chunks_mut(f.mx) {
                row[cols..].fill(ZERO);
            }
            let mut work = vec![C::new(7.0, 7.0); f.len()];
            let (mut a, mut b) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
            f.inverse_from_pruned(&full, &mut work, &mut a, cols);
            f.inverse(&mut full.clone(), &mut b);
            assert_eq!(a, b);
            assert_eq!(f.pruned_transforms(), 2);
        }
    }
}
