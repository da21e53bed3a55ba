//! Linear stability of a relative equilibrium, its neutral directions, and the bifurcations
//! between two points of a branch.

use crate::dense;
use crate::system::System;
use num_complex::Complex64 as C;

/// A real part above this counts as unstable. The finite-difference Jacobian puts about 1e-8
/// on the neutral eigenvalues; 1e-6 is far above that and far below any growth rate a run
/// could see.
pub const UNSTABLE: f64 = 1e-6;

/// The spectrum of the co-moving linearisation at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Stability {
    /// Eigenvalues other than the neutral ones, by descending real part (at most the number
    /// asked for).
    pub eigenvalues: Vec<C>,
    /// The mode carrying most of each eigenvalue's eigenvector.
    pub modes: Vec<usize>,
    /// The neutral eigenvalues and what they are (`"translation"`, `"conserved mean of eps"`).
    pub neutral: Vec<(C, String)>,
    /// Eigenvalues with real part above [`UNSTABLE`] (a complex pair counts twice).
    pub unstable: usize,
    /// Of those, the real ones.
    pub unstable_real: usize,
    /// The eigenvector of the leading eigenvalue (packed coordinates, unit norm).
    pub leading: Vec<C>,
}

impl Stability {
    /// Whether no eigenvalue grows.
    pub fn stable(&self) -> bool {
        self.unstable == 0
    }

    /// The leading (largest real part) non-neutral eigenvalue.
    pub fn leading_eigenvalue(&self) -> Option<C> {
        self.eigenvalues.first().copied()
    }
}

/// The stability of the relative equilibrium `(x, c)` at `p`: eigenvalues of the flow's
/// Jacobian in the co-moving frame on perturbations that keep the conserved means (their
/// zero eigenvalues are listed as neutral), with the translation mode (eigenvector ∥ ∂x U)
/// identified and set apart. Keeps the `keep` leading eigenvalues.
///
/// # Errors
/// The model's message, or an eigen-decomposition that does not converge.
pub fn stability(
    sys: &mut System,
    x: &[f64],
    c: f64,
    p: f64,
    keep: usize,
) -> Result<Stability, String> {
    let jac = sys.jacobian(x, c, p, true)?;
    let n = sys.len();
    let mut neutral = vec![];
    let dropped: Vec<usize> = (0..sys.nf)
        .filter(|&f| sys.conserved[f])
        .map(|f| {
            neutral.push((
                C::new(0.0, 0.0),
                format!("conserved mean of {}", sys.names[f]),
            ));
            sys.index(f, 0)
        })
        .collect();
    let kept: Vec<usize> = (0..n).filter(|i| !dropped.contains(i)).collect();
    let reduced: Vec<Vec<f64>> = kept
        .iter()
        .map(|&i| kept.iter().map(|&j| jac[i][j]).collect())
        .collect();
    let (vals, vecs) = dense::eigen(&reduced)?;
    let full = |v: &[C]| {
        let mut out = vec![C::new(0.0, 0.0); n];
        for (a, &i) in v.iter().zip(&kept) {
            out[i] = *a;
        }
        out
    };
    // the translation: the eigenvector most parallel to ∂x U, among the eigenvalues near zero
    let d = sys.derivative(x);
    let dn = d.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut translation = None;
    if dn > 1e-12 {
        let align = |v: &[C]| {
            let w = full(v);
            let dot: C = w.iter().zip(&d).map(|(a, b)| a * b).sum();
            dot.norm() / dn
        };
        translation = vals
            .iter()
            .enumerate()
            .filter(|(_, l)| l.norm() < 1e-4)
            .map(|(i, _)| (i, align(&vecs[i])))
            .filter(|&(_, a)| a > 0.9)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
    }
    if let Some(i) = translation {
        neutral.push((vals[i], "translation".into()));
    }
    let mut order: Vec<usize> = (0..vals.len())
        .filter(|&i| Some(i) != translation)
        .collect();
    order.sort_by(|&a, &b| vals[b].re.total_cmp(&vals[a].re));
    let unstable = order.iter().filter(|&&i| vals[i].re > UNSTABLE).count();
    let unstable_real = order
        .iter()
        .filter(|&&i| vals[i].re > UNSTABLE && vals[i].im.abs() <= UNSTABLE)
        .count();
    let leading = order.first().map(|&i| full(&vecs[i])).unwrap_or_default();
    let keep: Vec<usize> = order.into_iter().take(keep).collect();
    let modes = keep
        .iter()
        .map(|&i| {
            let e = sys.mode_energy(&full(&vecs[i]));
            (0..e.len())
                .max_by(|&a, &b| e[a].total_cmp(&e[b]))
                .unwrap_or(0)
        })
        .collect();
    Ok(Stability {
        eigenvalues: keep.iter().map(|&i| vals[i]).collect(),
        modes,
        neutral,
        unstable,
        unstable_real,
        leading,
    })
}

/// A bifurcation found between two points of a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Bifurcation {
    /// `fold`, `branch_point` (a real eigenvalue crosses zero), `hopf` (a complex pair
    /// crosses), each prefixed `sideband_` when the critical eigenvector's mode is not a
    /// multiple of the wave's carrier mode (an Eckhaus-type, modulational instability).
    pub kind: String,
    /// The parameter where it lies, interpolated linearly between the two points (for a fold:
    /// where the tangent's parameter component vanishes).
    pub at: f64,
    /// The mode of the critical eigenvector (0 for a fold).
    pub mode: usize,
    /// The critical eigenvalue at the later point (its imaginary part: the frequency, in the
    /// co-moving frame, of the state born there).
    pub eigenvalue: C,
}

/// What changed between consecutive points `(p0, tangent_p0, s0)` and `(p1, tangent_p1, s1)`
/// of a branch whose waves have carrier mode `carrier`.
pub fn detect(
    (p0, t0, s0): (f64, f64, &Stability),
    (p1, t1, s1): (f64, f64, &Stability),
    carrier: usize,
) -> Option<Bifurcation> {
    if t0 * t1 < 0.0 {
        let at = p0 + (p1 - p0) * t0 / (t0 - t1);
        return Some(Bifurcation {
            kind: "fold".into(),
            at,
            mode: 0,
            eigenvalue: C::new(0.0, 0.0),
        });
    }
    let real_changed = s0.unstable_real != s1.unstable_real;
    let complex_changed = s0.unstable - s0.unstable_real != s1.unstable - s1.unstable_real;
    if !real_changed && !complex_changed {
        return None;
    }
    let want_real = real_changed;
    let of_type = |s: &'_ Stability| -> Vec<(C, usize)> {
        s.eigenvalues
            .iter()
            .zip(&s.modes)
            .filter(|(l, _)| (l.im.abs() <= UNSTABLE) == want_real && (want_real || l.im > 0.0))
            .map(|(l, m)| (*l, *m))
            .collect()
    };
    let (before, after) = (of_type(s0), of_type(s1));
    // each eigenvalue at the later point with its nearest one of the same mode before it; the
    // critical one is a pair whose real parts straddle the threshold (else the nearest to it)
    let paired: Vec<((C, usize), Option<C>)> = after
        .iter()
        .map(|&(l1, m)| {
            let l0 = before
                .iter()
                .filter(|(_, m0)| *m0 == m)
                .map(|(l, _)| *l)
                .min_by(|a, b| (a - l1).norm().total_cmp(&(b - l1).norm()));
            ((l1, m), l0)
        })
        .collect();
    let crossed = |(&(l1, _), l0): (&(C, usize), &Option<C>)| {
        l0.is_some_and(|l0| (l0.re > UNSTABLE) != (l1.re > UNSTABLE))
    };
    let critical = paired
        .iter()
        .filter(|(a, b)| crossed((a, b)))
        .min_by(|a, b| a.0 .0.re.abs().total_cmp(&b.0 .0.re.abs()))
        .or_else(|| {
            paired
                .iter()
                .min_by(|a, b| a.0 .0.re.abs().total_cmp(&b.0 .0.re.abs()))
        });
    let &((l1, mode), l0) = critical?;
    let (lo, hi) = (p0.min(p1), p0.max(p1));
    let at = match l0 {
        Some(l0) if l0.re != l1.re => (p0 + (p1 - p0) * l0.re / (l0.re - l1.re)).clamp(lo, hi),
        _ => p1,
    };
    let base = if want_real { "branch_point" } else { "hopf" };
    let sideband = carrier > 0 && mode % carrier != 0;
    Some(Bifurcation {
        kind: if sideband {
            format!("sideband_{base}")
        } else {
            base.into()
        },
        at,
        mode,
        eigenvalue: l1,
    })
}
