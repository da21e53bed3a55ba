//! Per-mode real 3×3 matrix helpers: the shifted operator `a I − h M` and its inverse.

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
