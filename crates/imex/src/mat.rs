//! Per-mode 3×3 real-matrix helpers acting on complex coefficient vectors.

use num_complex::Complex64 as C;
use stresslet_model::Mat3;

/// Inverse of the top-left n×n block (n ≤ 3) of `m`; `None` if singular.
pub fn inv(m: &Mat3, n: usize) -> Option<Mat3> {
    let mut r = [[0.0; 3]; 3];
    match n {
        1 => {
            if m[0][0] == 0.0 {
                return None;
            }
            r[0][0] = 1.0 / m[0][0];
        }
        2 => {
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            if det == 0.0 {
                return None;
            }
            r[0][0] = m[1][1] / det;
            r[0][1] = -m[0][1] / det;
            r[1][0] = -m[1][0] / det;
            r[1][1] = m[0][0] / det;
        }
        _ => {
            let det = stresslet_model::eig::det3(m);
            if det == 0.0 || !det.is_finite() {
                return None;
            }
            for i in 0..3 {
                for j in 0..3 {
                    let (i1, i2) = ((j + 1) % 3, (j + 2) % 3);
                    let (j1, j2) = ((i + 1) % 3, (i + 2) % 3);
                    r[i][j] = (m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]) / det;
                }
            }
        }
    }
    Some(r)
}

/// `out[f] = Σ_g m[f][g] v[g]` for the n fields of one mode (strided by `nk`).
#[inline]
pub fn apply(m: &Mat3, n: usize, v: &[C], nk: usize, k: usize, out: &mut [C]) {
    match n {
        3 => {
            let (a, b, c) = (v[k], v[nk + k], v[2 * nk + k]);
            out[k] = a * m[0][0] + b * m[0][1] + c * m[0][2];
            out[nk + k] = a * m[1][0] + b * m[1][1] + c * m[1][2];
            out[2 * nk + k] = a * m[2][0] + b * m[2][1] + c * m[2][2];
        }
        _ => {
            let mut tmp = [C::new(0.0, 0.0); 3];
            for (f, t) in tmp.iter_mut().enumerate().take(n) {
                for g in 0..n {
                    *t += v[g * nk + k] * m[f][g];
                }
            }
            for f in 0..n {
                out[f * nk + k] = tmp[f];
            }
        }
    }
}

/// `I·a − h·M` for the top-left n×n block.
pub fn shifted(m: &Mat3, n: usize, a: f64, h: f64) -> Mat3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..n {
        for j in 0..n {
            r[i][j] = -h * m[i][j];
        }
        r[i][i] += a;
    }
    r
}

/// Calls `f(m, [v0, v1, v2])` for every mode `m` of a three-field, field-major vector
/// (`v[f * nk + m]`), in parallel chunks of `chunk` modes. Each mode's values are computed
/// by `f` alone, so the result does not depend on the thread count.
pub fn par_modes3<F>(v: &mut [C], nk: usize, chunk: usize, f: F)
where
    F: Fn(usize, [&mut C; 3]) + Sync,
{
    use rayon::prelude::*;
    let (o0, rest) = v.split_at_mut(nk);
    let (o1, o2) = rest.split_at_mut(nk);
    o0.par_chunks_mut(chunk)
        .zip(o1.par_chunks_mut(chunk))
        .zip(o2.par_chunks_mut(chunk))
        .enumerate()
        .for_each(|(c, ((a, b), d))| {
            for ((k, x), (y, z)) in a.iter_mut().enumerate().zip(b.iter_mut().zip(d.iter_mut())) {
                f(c * chunk + k, [x, y, z]);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn inverse_times_matrix_is_identity() {
        let m = [[2.0, -1.0, 0.5], [0.3, 4.0, -2.0], [1.0, 0.0, 3.0]];
        let r = inv(&m, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| r[i][k] * m[k][j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }
}
