//! Real 3D FFTs on an nz × ny × nx row-major grid (z slowest): real FFTs along x, complex FFTs
//! along y and z. The x and y passes run plane by plane (each z-plane is contiguous in both
//! the grid and the spectrum); the z pass runs slab by slab (each y-row of the spectrum is
//! gathered into a buffer of `mx` contiguous pencils, transformed and scattered back). With
//! `parallel` the planes and slabs are rayon tasks; each plane, row and pencil is transformed
//! by the same code whatever the thread count, so results do not depend on it.
//!
//! Nothing allocates after [`Fft3::new`]: every task's buffers and scratch are planned once.

use num_complex::Complex64 as C;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

const ZERO: C = C::new(0.0, 0.0);

/// One plane task's buffers: a real row, a complex row, the row transform's scratch, the
/// plane's columns (mx × ny, column-major) and the column transform's scratch.
struct PlaneBuf {
    real: Vec<f64>,
    row: Vec<C>,
    row_scratch: Vec<C>,
    cols: Vec<C>,
    col_scratch: Vec<C>,
}

/// One slab task's buffers: the slab's pencils (mx × nz, pencil-major) and their scratch.
struct SlabBuf {
    pencils: Vec<C>,
    scratch: Vec<C>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // a poisoned buffer is only scratch: its contents are overwritten before use
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A spectrum's base pointer, shared by the tasks of a z pass, which touch disjoint y-rows.
#[derive(Clone, Copy)]
struct Spectrum(*mut C);
// SAFETY: the pointer is only dereferenced inside `Fft3::z_pass`, where the task of slab `iy`
// reads and writes only the entries (iz, iy, ·) of its own y-row, so no entry is touched by
// two tasks, and the borrow it came from outlives the pass.
unsafe impl Send for Spectrum {}
// SAFETY: as above.
unsafe impl Sync for Spectrum {}

impl Spectrum {
    fn ptr(self) -> *mut C {
        self.0
    }
}

/// Plans and buffers for one grid size. Spectra are nz × ny × (nx/2 + 1), row-major, scaled
/// by 1/(nx ny nz) so that entry 0 is the mean.
pub struct Fft3 {
    /// points along x
    pub nx: usize,
    /// points along y
    pub ny: usize,
    /// points along z
    pub nz: usize,
    /// spectrum entries along x (nx/2 + 1)
    pub mx: usize,
    parallel: bool,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fy: Arc<dyn Fft<f64>>,
    iy: Arc<dyn Fft<f64>>,
    fz: Arc<dyn Fft<f64>>,
    iz: Arc<dyn Fft<f64>>,
    planes: Vec<Mutex<PlaneBuf>>,
    slabs: Vec<Mutex<SlabBuf>>,
    count: AtomicUsize,
}

impl Fft3 {
    /// Plans for an nz × ny × nx grid (all even), transformed on rayon's threads when
    /// `parallel`.
    pub fn new(nx: usize, ny: usize, nz: usize, parallel: bool) -> Self {
        let mut rp = RealFftPlanner::<f64>::new();
        let mut cp = FftPlanner::<f64>::new();
        let mx = nx / 2 + 1;
        let (r2c, c2r) = (rp.plan_fft_forward(nx), rp.plan_fft_inverse(nx));
        let (fy, iy) = (cp.plan_fft_forward(ny), cp.plan_fft_inverse(ny));
        let (fz, iz) = (cp.plan_fft_forward(nz), cp.plan_fft_inverse(nz));
        let row_scratch = r2c.get_scratch_len().max(c2r.get_scratch_len());
        let col_scratch = fy
            .get_inplace_scratch_len()
            .max(iy.get_inplace_scratch_len());
        let z_scratch = fz
            .get_inplace_scratch_len()
            .max(iz.get_inplace_scratch_len());
        let planes = (0..nz)
            .map(|_| {
                Mutex::new(PlaneBuf {
                    real: vec![0.0; nx],
                    row: vec![ZERO; mx],
                    row_scratch: vec![ZERO; row_scratch],
                    cols: vec![ZERO; mx * ny],
                    col_scratch: vec![ZERO; col_scratch],
                })
            })
            .collect();
        let slabs = (0..ny)
            .map(|_| {
                Mutex::new(SlabBuf {
                    pencils: vec![ZERO; mx * nz],
                    scratch: vec![ZERO; z_scratch],
                })
            })
            .collect();
        Fft3 {
            nx,
            ny,
            nz,
            mx,
            parallel,
            r2c,
            c2r,
            fy,
            iy,
            fz,
            iz,
            planes,
            slabs,
            count: AtomicUsize::new(0),
        }
    }

    /// Spectrum length.
    pub fn len(&self) -> usize {
        self.nz * self.ny * self.mx
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Grid points.
    pub fn points(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// 3D transforms done so far (each forward or inverse counts one).
    pub fn transforms(&self) -> usize {
        self.count.load(Ordering::Relaxed)
    }

    /// Whether the transforms run on rayon's threads.
    pub fn parallel(&self) -> bool {
        self.parallel
    }

    /// `f(i, chunk)` over `chunk`-sized pieces of `data`, on rayon's threads or on one.
    fn each<T: Send, F>(&self, data: &mut [T], chunk: usize, f: F)
    where
        F: Fn(usize, &mut [T]) + Sync + Send,
    {
        if self.parallel {
            data.par_chunks_mut(chunk)
                .enumerate()
                .for_each(|(i, c)| f(i, c));
        } else {
            data.chunks_mut(chunk)
                .enumerate()
                .for_each(|(i, c)| f(i, c));
        }
    }

    /// The y transforms of one plane's spectrum (ny rows of mx entries), in place.
    fn y_pass(&self, plane: &mut [C], b: &mut PlaneBuf, fft: &Arc<dyn Fft<f64>>) {
        let (ny, mx) = (self.ny, self.mx);
        for iy in 0..ny {
            for ix in 0..mx {
                b.cols[ix * ny + iy] = plane[iy * mx + ix];
            }
        }
        fft.process_with_scratch(&mut b.cols, &mut b.col_scratch);
        for iy in 0..ny {
            for ix in 0..mx {
                plane[iy * mx + ix] = b.cols[ix * ny + iy];
            }
        }
    }

    /// The z transforms of the whole spectrum, scaled by `scale`, slab by slab.
    fn z_pass(&self, spec: &mut [C], fft: &Arc<dyn Fft<f64>>, scale: f64) {
        let (ny, nz, mx) = (self.ny, self.nz, self.mx);
        let base = Spectrum(spec.as_mut_ptr());
        let task = |iy: usize| {
            // through the method, the closure captures the whole (Send) wrapper
            let base = base.ptr();
            let mut b = lock(&self.slabs[iy]);
            let b = &mut *b;
            for iz in 0..nz {
                let o = (iz * ny + iy) * mx;
                for ix in 0..mx {
                    // SAFETY: see `Spectrum`: this task touches only y-row `iy`, within
                    // the spectrum's nz × ny × mx entries
                    b.pencils[ix * nz + iz] = unsafe { *base.add(o + ix) };
                }
            }
            fft.process_with_scratch(&mut b.pencils, &mut b.scratch);
            for iz in 0..nz {
                let o = (iz * ny + iy) * mx;
                for ix in 0..mx {
                    // SAFETY: as above
                    unsafe { *base.add(o + ix) = b.pencils[ix * nz + iz] * scale };
                }
            }
        };
        if self.parallel {
            (0..ny).into_par_iter().for_each(task);
        } else {
            (0..ny).for_each(task);
        }
    }

    /// Forward transform of the grid values `grid` (nz × ny × nx) into `spec`.
    ///
    /// # Panics
    /// If the lengths do not match the grid.
    pub fn forward(&self, grid: &[f64], spec: &mut [C]) {
        let (nx, ny, mx) = (self.nx, self.ny, self.mx);
        assert_eq!(grid.len(), self.points(), "Fft3: grid length");
        assert_eq!(spec.len(), self.len(), "Fft3: spectrum length");
        self.count.fetch_add(1, Ordering::Relaxed);
        self.each(spec, ny * mx, |iz, plane| {
            let mut b = lock(&self.planes[iz]);
            let b = &mut *b;
            for iy in 0..ny {
                let o = (iz * ny + iy) * nx;
                b.real.copy_from_slice(&grid[o..o + nx]);
                // lengths are the plan's: this cannot fail
                let _ = self.r2c.process_with_scratch(
                    &mut b.real,
                    &mut plane[iy * mx..(iy + 1) * mx],
                    &mut b.row_scratch,
                );
            }
            self.y_pass(plane, b, &self.fy);
        });
        self.z_pass(spec, &self.fz, 1.0 / self.points() as f64);
    }

    /// Inverse transform of `spec` into grid values, through the copy `tmp` (`spec` is left
    /// intact). The imaginary parts of the x = 0 and x-Nyquist entries of each row, which a
    /// real field's spectrum has zero, are ignored.
    ///
    /// # Panics
    /// If the lengths do not match the grid.
    pub fn inverse_from(&self, spec: &[C], tmp: &mut Vec<C>, grid: &mut [f64]) {
        let (nx, ny, mx) = (self.nx, self.ny, self.mx);
        assert_eq!(spec.len(), self.len(), "Fft3: spectrum length");
        assert_eq!(grid.len(), self.points(), "Fft3: grid length");
        self.count.fetch_add(1, Ordering::Relaxed);
        tmp.clear();
        tmp.extend_from_slice(spec);
        self.z_pass(tmp, &self.iz, 1.0);
        // planes of the spectrum and of the grid, side by side
        let work = |iz: usize, plane: &mut [C], out: &mut [f64]| {
            let mut b = lock(&self.planes[iz]);
            let b = &mut *b;
            self.y_pass(plane, b, &self.iy);
            for iy in 0..ny {
                b.row.copy_from_slice(&plane[iy * mx..(iy + 1) * mx]);
                b.row[0].im = 0.0;
                b.row[mx - 1].im = 0.0;
                let _ = self.c2r.process_with_scratch(
                    &mut b.row,
                    &mut out[iy * nx..(iy + 1) * nx],
                    &mut b.row_scratch,
                );
            }
        };
        if self.parallel {
            tmp.par_chunks_mut(ny * mx)
                .zip(grid.par_chunks_mut(ny * nx))
                .enumerate()
                .for_each(|(iz, (p, g))| work(iz, p, g));
        } else {
            tmp.chunks_mut(ny * mx)
                .zip(grid.chunks_mut(ny * nx))
                .enumerate()
                .for_each(|(iz, (p, g))| work(iz, p, g));
        }
    }

    /// Index of the wave numbers (m_x ≥ 0, m_y, m_z) in a spectrum (negative numbers wrap).
    pub fn index(&self, mx_: usize, my: i64, mz: i64) -> usize {
        let iy = my.rem_euclid(self.ny as i64) as usize;
        let iz = mz.rem_euclid(self.nz as i64) as usize;
        (iz * self.ny + iy) * self.mx + mx_
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The naive DFT of a small grid, scaled as [`Fft3::forward`].
    fn naive(grid: &[f64], (nx, ny, nz): (usize, usize, usize)) -> Vec<C> {
        let mx = nx / 2 + 1;
        let tau = 2.0 * std::f64::consts::PI;
        let mut out = vec![ZERO; nz * ny * mx];
        for kz in 0..nz {
            for ky in 0..ny {
                for kx in 0..mx {
                    let mut s = ZERO;
                    for z in 0..nz {
                        for y in 0..ny {
                            for x in 0..nx {
                                let ph = -tau
                                    * ((kx * x) as f64 / nx as f64
                                        + (ky * y) as f64 / ny as f64
                                        + (kz * z) as f64 / nz as f64);
                                s += C::from_polar(grid[(z * ny + y) * nx + x], ph);
                            }
                        }
                    }
                    out[(kz * ny + ky) * mx + kx] = s / (nx * ny * nz) as f64;
                }
            }
        }
        out
    }

    #[test]
    fn forward_is_the_dft_and_inverse_undoes_it_on_any_thread_count() {
        let dims = (8, 6, 4);
        let n = dims.0 * dims.1 * dims.2;
        let grid: Vec<f64> = (0..n)
            .map(|j| ((j * 7919) % 101) as f64 / 101.0 - 0.4)
            .collect();
        let exact = naive(&grid, dims);
        let mut results = vec![];
        for parallel in [false, true] {
            let f = Fft3::new(dims.0, dims.1, dims.2, parallel);
            let mut spec = vec![ZERO; f.len()];
            f.forward(&grid, &mut spec);
            let err = spec
                .iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(err < 1e-14, "forward against the DFT: {err:e}");
            let (mut back, mut tmp) = (vec![0.0; n], vec![]);
            f.inverse_from(&spec, &mut tmp, &mut back);
            let err = back
                .iter()
                .zip(&grid)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-14, "inverse of forward: {err:e}");
            assert_eq!(f.transforms(), 2);
            results.push((spec, back));
        }
        // the same bits on one thread and on the pool
        assert!(results[0] == results[1]);
    }

    #[test]
    fn a_mode_lands_at_its_index() {
        let f = Fft3::new(8, 8, 8, false);
        let tau = 2.0 * std::f64::consts::PI;
        let grid: Vec<f64> = (0..512)
            .map(|j| {
                let (x, y, z) = (j % 8, (j / 8) % 8, j / 64);
                (tau * (x as f64 + 2.0 * y as f64 - 3.0 * z as f64) / 8.0).cos()
            })
            .collect();
        let mut spec = vec![ZERO; f.len()];
        f.forward(&grid, &mut spec);
        let m = f.index(1, 2, -3);
        assert!((spec[m] - C::new(0.5, 0.0)).norm() < 1e-14);
        let rest: f64 = spec
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != m)
            .map(|(_, c)| c.norm())
            .sum();
        assert!(rest < 1e-12, "{rest:e}");
    }
}
