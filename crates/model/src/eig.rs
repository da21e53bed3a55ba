//! Eigenvalues of the small real matrices M(q) (n ≤ 3) through their characteristic polynomial,
//! with Newton polishing. No LAPACK: the matrices are 1×1 to 3×3 and evaluated millions of times
//! in linear phase diagrams.

use crate::model::Mat3;
use num_complex::Complex64;

/// Coefficients `[a, b, c]` of the monic characteristic polynomial `λ³ + aλ² + bλ + c` of the
/// top-left 3×3 block.
pub fn char_poly3(m: &Mat3) -> [f64; 3] {
    let tr = m[0][0] + m[1][1] + m[2][2];
    let minors = m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] * m[2][2] - m[0][2] * m[2][0]
        + m[1][1] * m[2][2]
        - m[1][2] * m[2][1];
    [-tr, minors, -det3(m)]
}

/// Whether every eigenvalue of the top-left `n × n` block (n ≤ 3) has a real part below zero
/// by a clear margin, from the Routh–Hurwitz conditions on its characteristic polynomial (no
/// roots are computed). `false` means "not surely": near the boundary (a margin of 1e-9
/// relative to the terms compared) or beyond it, ask [`eigenvalues`].
pub fn surely_stable(m: &Mat3, n: usize) -> bool {
    const MARGIN: f64 = 1e-9;
    match n {
        1 => m[0][0] < 0.0,
        2 => {
            let tr = m[0][0] + m[1][1];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            let scale = (m[0][0] * m[1][1]).abs() + (m[0][1] * m[1][0]).abs();
            tr < 0.0 && det > MARGIN * scale
        }
        3 => {
            // λ³ + a λ² + b λ + c: stable iff a > 0, c > 0 and a b > c
            let [a, b, c] = char_poly3(m);
            let norm = m.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
            a > MARGIN * norm
                && c > MARGIN * norm * norm * norm
                && a * b - c > MARGIN * ((a * b).abs() + c.abs())
        }
        _ => false,
    }
}

/// Determinant of a 3×3 matrix.
pub fn det3(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Discriminant of the monic cubic `λ³ + aλ² + bλ + c`: positive for three distinct real roots,
/// negative for a complex pair, zero at a multiple root (an exceptional point of M(q)).
pub fn cubic_discriminant([a, b, c]: [f64; 3]) -> f64 {
    18.0 * a * b * c - 4.0 * a * a * a * c + a * a * b * b - 4.0 * b * b * b - 27.0 * c * c
}

/// Roots of `λ² + eλ + f`, numerically stable.
fn quadratic(e: f64, f: f64) -> [Complex64; 2] {
    let disc = e * e - 4.0 * f;
    if disc >= 0.0 {
        let s = disc.sqrt();
        let qq = -0.5 * (e + e.signum() * s);
        if qq == 0.0 {
            return [Complex64::new(0.0, 0.0); 2];
        }
        let (r1, r2) = (qq, f / qq);
        [
            Complex64::new(r1.max(r2), 0.0),
            Complex64::new(r1.min(r2), 0.0),
        ]
    } else {
        let im = 0.5 * (-disc).sqrt();
        [Complex64::new(-0.5 * e, im), Complex64::new(-0.5 * e, -im)]
    }
}

fn horner(p: [f64; 3], x: f64) -> (f64, f64) {
    let [a, b, c] = p;
    let v = ((x + a) * x + b) * x + c;
    let d = (3.0 * x + 2.0 * a) * x + b;
    (v, d)
}

/// Roots of the monic cubic, sorted by decreasing real part (complex pairs: positive imaginary
/// part first).
pub fn cubic_roots(p: [f64; 3]) -> [Complex64; 3] {
    let [a, b, c] = p;
    // One real root: Cardano / trigonometric on the depressed cubic, then Newton polish.
    let pp = b - a * a / 3.0;
    let qq = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
    let disc = qq * qq / 4.0 + pp * pp * pp / 27.0;
    let t = if disc > 0.0 {
        let s = disc.sqrt();
        let u = -qq / 2.0 + if qq > 0.0 { -s } else { s };
        let u = u.cbrt();
        if u == 0.0 {
            0.0
        } else {
            u - pp / (3.0 * u)
        }
    } else if pp < 0.0 {
        // three real roots: take the one of largest magnitude for a stable deflation
        let r = 2.0 * (-pp / 3.0).sqrt();
        let arg = (3.0 * qq / (pp * r)).clamp(-1.0, 1.0);
        let th = arg.acos() / 3.0;
        let cands = [
            r * th.cos(),
            r * (th - 2.0 * std::f64::consts::PI / 3.0).cos(),
        ];
        if (cands[0] - a / 3.0).abs() >= (cands[1] - a / 3.0).abs() {
            cands[0]
        } else {
            cands[1]
        }
    } else {
        0.0
    };
    let mut r = t - a / 3.0;
    for _ in 0..4 {
        let (v, d) = horner(p, r);
        if d == 0.0 {
            break;
        }
        let step = v / d;
        if !step.is_finite() {
            break;
        }
        r -= step;
    }
    // deflate: λ³ + aλ² + bλ + c = (λ − r)(λ² + eλ + f)
    let e = a + r;
    let f = if r.abs() > 1.0 && c != 0.0 {
        -c / r
    } else {
        b + e * r
    };
    let [q1, q2] = quadratic(e, f);
    let mut roots = [Complex64::new(r, 0.0), polish(p, q1), polish(p, q2)];
    if roots[1].im != 0.0 {
        roots[2] = roots[1].conj();
    }
    roots.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    roots
}

fn polish(p: [f64; 3], z: Complex64) -> Complex64 {
    let [a, b, c] = p;
    let mut z = z;
    for _ in 0..2 {
        let v = ((z + a) * z + b) * z + c;
        let d = (3.0 * z + 2.0 * a) * z + b;
        if d.norm() == 0.0 {
            break;
        }
        let nz = z - v / d;
        if !(nz.re.is_finite() && nz.im.is_finite()) {
            break;
        }
        z = nz;
    }
    if z.im.abs() <= 1e-14 * z.re.abs() {
        // a real root stays real
        z.im = 0.0;
    }
    z
}

/// Eigenvalues of the top-left `n × n` block (n = 1, 2, 3), sorted by decreasing real part.
///
/// # Panics
/// If `n` is not 1, 2 or 3.
pub fn eigenvalues(m: &Mat3, n: usize) -> Vec<Complex64> {
    match n {
        1 => vec![Complex64::new(m[0][0], 0.0)],
        2 => {
            let tr = m[0][0] + m[1][1];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            quadratic(-tr, det).to_vec()
        }
        3 => cubic_roots(char_poly3(m)).to_vec(),
        _ => panic!("eigenvalues: n = {n} not in 1..=3"),
    }
}

/// A right eigenvector of the top-left 3×3 block for the eigenvalue `lambda` (from the cross
/// product of two rows of `M − λI`), normalised to unit 2-norm.
pub fn eigenvector3(m: &Mat3, lambda: Complex64) -> [Complex64; 3] {
    let row = |i: usize| -> [Complex64; 3] {
        let mut r = [
            Complex64::new(m[i][0], 0.0),
            Complex64::new(m[i][1], 0.0),
            Complex64::new(m[i][2], 0.0),
        ];
        r[i] -= lambda;
        r
    };
    let cross = |a: [Complex64; 3], b: [Complex64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let cands = [
        cross(row(0), row(1)),
        cross(row(0), row(2)),
        cross(row(1), row(2)),
    ];
    let norm = |v: &[Complex64; 3]| v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
    let best = cands
        .iter()
        .max_by(|a, b| norm(a).total_cmp(&norm(b)))
        .copied()
        .unwrap_or(cands[0]);
    let s = norm(&best);
    if s == 0.0 {
        return best;
    }
    [best[0] / s, best[1] / s, best[2] / s]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Routh–Hurwitz agrees with the roots: on 20 000 random matrices of sizes 1–3 (entries
    /// spread over four decades), a matrix it calls surely stable has every Re λ < 0, and one
    /// whose eigenvalues all lie clearly left of the axis (Re λ < −1e-6 of its largest entry)
    /// it calls surely stable.
    #[test]
    fn surely_stable_agrees_with_the_eigenvalues() {
        let mut seed = 12345u64;
        let mut r = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut stable, mut unstable) = (0, 0);
        for k in 0..20_000 {
            let n = 1 + k % 3;
            let scale = 10f64.powf(4.0 * r());
            let mut m = [[0.0; 3]; 3];
            for row in m.iter_mut().take(n) {
                for v in row.iter_mut().take(n) {
                    *v = scale * r();
                }
            }
            // shift half of them to the left so that both outcomes are common
            if k % 2 == 0 {
                for (i, row) in m.iter_mut().enumerate().take(n) {
                    row[i] -= 1.5 * scale;
                }
            }
            let re = eigenvalues(&m, n)
                .iter()
                .map(|z| z.re)
                .fold(f64::NEG_INFINITY, f64::max);
            let norm = m.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
            let sure = surely_stable(&m, n);
            if sure {
                assert!(re < 0.0, "n = {n}: {m:?} called stable, max Re λ = {re}");
                stable += 1;
            } else {
                unstable += 1;
            }
            if re < -1e-6 * norm {
                assert!(
                    sure,
                    "n = {n}: {m:?} has max Re λ = {re} but was not called stable"
                );
            }
        }
        assert!(stable > 5000 && unstable > 5000, "{stable} / {unstable}");
    }

    fn check(roots: [Complex64; 3]) {
        // build the polynomial from the roots and recover them
        let [r1, r2, r3] = roots;
        let a = -(r1 + r2 + r3);
        let b = r1 * r2 + r1 * r3 + r2 * r3;
        let c = -(r1 * r2 * r3);
        let got = cubic_roots([a.re, b.re, c.re]);
        for r in roots {
            let best = got
                .iter()
                .map(|g| (g - r).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                best <= 1e-9 * (1.0 + r.norm()),
                "root {r} not found in {got:?}"
            );
        }
    }

    #[test]
    fn cubic_roots_recovered() {
        check([
            Complex64::new(1.0, 0.0),
            Complex64::new(-2.0, 0.0),
            Complex64::new(-3.5, 0.0),
        ]);
        check([
            Complex64::new(-1.0, 0.0),
            Complex64::new(0.3, 2.0),
            Complex64::new(0.3, -2.0),
        ]);
        check([
            Complex64::new(-1e6, 0.0),
            Complex64::new(-0.01, 0.5),
            Complex64::new(-0.01, -0.5),
        ]);
        check([
            Complex64::new(-1e5, 0.0),
            Complex64::new(-2e5, 0.0),
            Complex64::new(0.5, 0.0),
        ]);
        check([
            Complex64::new(0.0, 0.0),
            Complex64::new(-1.0, 0.0),
            Complex64::new(2.0, 0.0),
        ]);
    }

    #[test]
    fn discriminant_sign() {
        // (λ-1)(λ-2)(λ-3): three real roots
        assert!(cubic_discriminant([-6.0, 11.0, -6.0]) > 0.0);
        // (λ+1)(λ²+1)
        assert!(cubic_discriminant([1.0, 1.0, 1.0]) < 0.0);
    }
}
