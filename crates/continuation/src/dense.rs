//! Dense linear algebra on the Jacobians (faer): LU solves and the eigen-decomposition.
//!
//! The Jacobians are a few hundred rows (3 fields × (n − 1) reals: 381 at n = 128, 765 at
//! n = 256), so a dense LU (≈ N³ · 2/3 flops, milliseconds) and a full non-symmetric eigen-
//! decomposition (≈ 25 N³, a fraction of a second) are cheaper and more robust than Krylov
//! iterations, which would need a preconditioner for the stiff diffusive modes.

use faer::prelude::Solve;
use faer::Mat;
use num_complex::Complex64 as C;

/// Solves `a x = b` by LU with partial pivoting. `None` when the solution is not finite (a
/// singular matrix).
pub fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let m = Mat::<f64>::from_fn(n, n, |i, j| a[i][j]);
    let rhs = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    let x = m.partial_piv_lu().solve(&rhs);
    let out: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Eigenvalues and right eigenvectors (columns, unit 2-norm) of a real square matrix.
///
/// # Errors
/// When the QR iteration does not converge.
pub fn eigen(a: &[Vec<f64>]) -> Result<(Vec<C>, Vec<Vec<C>>), String> {
    let n = a.len();
    let m = Mat::<f64>::from_fn(n, n, |i, j| a[i][j]);
    let e = m
        .eigen()
        .map_err(|e| format!("eigen-decomposition failed: {e:?}"))?;
    let s = e.S();
    let u = e.U();
    let vals: Vec<C> = (0..n).map(|i| s[i]).collect();
    let vecs = (0..n)
        .map(|j| {
            let v: Vec<C> = (0..n).map(|i| u[(i, j)]).collect();
            let norm = v
                .iter()
                .map(|z| z.norm_sqr())
                .sum::<f64>()
                .sqrt()
                .max(1e-300);
            v.into_iter().map(|z| z / norm).collect()
        })
        .collect();
    Ok((vals, vecs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_and_finds_a_rotation_pair() {
        let a = vec![vec![4.0, 1.0], vec![2.0, 3.0]];
        let x = solve(&a, &[1.0, 2.0]).expect("regular");
        assert!(
            (4.0 * x[0] + x[1] - 1.0).abs() < 1e-14
                && (2.0 * x[0] + 3.0 * x[1] - 2.0).abs() < 1e-14
        );
        // [[σ, −ω], [ω, σ]] has eigenvalues σ ± iω
        let (vals, vecs) = eigen(&[vec![-0.5, -2.0], vec![2.0, -0.5]]).expect("converges");
        let mut ims: Vec<f64> = vals.iter().map(|z| z.im).collect();
        ims.sort_by(f64::total_cmp);
        assert!((ims[0] + 2.0).abs() < 1e-13 && (ims[1] - 2.0).abs() < 1e-13);
        assert!(vals.iter().all(|z| (z.re + 0.5).abs() < 1e-13));
        for (l, v) in vals.iter().zip(&vecs) {
            let r0 = C::new(-0.5, 0.0) * v[0] + C::new(-2.0, 0.0) * v[1] - l * v[0];
            assert!(r0.norm() < 1e-13);
        }
    }
}
