//! Hopf points and stationary bifurcations of the homogeneous state, from the linear theory of
//! the box's modes.

use crate::system::System;
use num_complex::Complex64 as C;
use stresslet_model::linear;

/// Where box mode `mode` of the homogeneous state loses stability: to an oscillation (a Hopf
/// point), or to a steady pattern (a stationary bifurcation: `omega = c = 0`, the eigenvector
/// real).
#[derive(Debug, Clone, PartialEq)]
pub struct HopfPoint {
    /// The parameter value (bisected to round-off).
    pub p: f64,
    /// The box mode (wave number `2π mode / L`).
    pub mode: usize,
    /// `Im λ` there: the oscillation's angular frequency (0 at a stationary bifurcation).
    pub omega: f64,
    /// The travelling wave's speed as it is born, `−ω / k`.
    pub c: f64,
    /// The critical eigenvector of `M(k)` (one entry per field).
    pub vector: Vec<C>,
}

/// Re λ_max and λ_max of mode `m` at `p`.
fn lead(sys: &System, m: usize, p: f64) -> Result<C, String> {
    let model = sys.model(p)?;
    Ok(linear::lambda_max(model.as_ref(), sys.k[m]))
}

/// Which loss of stability [`find_onset`] looks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Onset {
    /// A complex pair through the imaginary axis (travelling and standing waves are born).
    Hopf,
    /// A real eigenvalue through zero (steady patterns are born).
    Stationary,
}

/// The first Hopf point met as the parameter moves from `p0` towards `to`: of box mode `mode`,
/// or of any mode (the nearest to `p0`) when `mode` is `None`. A real instability (Im λ = 0 at
/// the crossing) is not a Hopf point and is passed over.
///
/// # Errors
/// When no mode crosses in the interval, or the model rejects a parameter value.
pub fn find(sys: &System, p0: f64, to: f64, mode: Option<usize>) -> Result<HopfPoint, String> {
    find_onset(sys, p0, to, mode, Onset::Hopf)
}

/// The first loss of stability of kind `kind` met as the parameter moves from `p0` towards
/// `to` ([`find`] for Hopf points; [`Onset::Stationary`] for a real eigenvalue through zero,
/// where a steady pattern is born).
///
/// # Errors
/// When no mode crosses in the interval, or the model rejects a parameter value.
pub fn find_onset(
    sys: &System,
    p0: f64,
    to: f64,
    mode: Option<usize>,
    kind: Onset,
) -> Result<HopfPoint, String> {
    let (flag, what) = match kind {
        Onset::Hopf => ("--hopf", "Hopf point"),
        Onset::Stationary => ("--steady", "stationary bifurcation"),
    };
    let modes: Vec<usize> = match mode {
        Some(m) if m == 0 || m >= sys.nact => {
            return Err(format!(
                "{flag} {m}: the box holds modes 1 to {}",
                sys.nact - 1
            ))
        }
        Some(m) => vec![m],
        None => (1..sys.nact).collect(),
    };
    const SCAN: usize = 400;
    let mut best: Option<(f64, usize)> = None;
    for &m in &modes {
        let mut prev = (p0, lead(sys, m, p0)?);
        for i in 1..=SCAN {
            let p = p0 + (to - p0) * i as f64 / SCAN as f64;
            let l = lead(sys, m, p)?;
            if (prev.1.re < 0.0) != (l.re < 0.0) {
                let (mut a, mut b) = (prev.0, p);
                let below = prev.1.re < 0.0;
                for _ in 0..200 {
                    let mid = 0.5 * (a + b);
                    if mid == a || mid == b {
                        break;
                    }
                    if (lead(sys, m, mid)?.re < 0.0) == below {
                        a = mid;
                    } else {
                        b = mid;
                    }
                }
                let at = 0.5 * (a + b);
                if (lead(sys, m, at)?.im.abs() > 1e-9) == (kind == Onset::Hopf) {
                    if best.is_none_or(|(q, _)| (at - p0).abs() < (q - p0).abs()) {
                        best = Some((at, m));
                    }
                    break;
                }
            }
            prev = (p, l);
        }
    }
    let Some((p, m)) = best else {
        let which = mode.map_or("any box mode".to_string(), |m| format!("box mode {m}"));
        let growing: Vec<String> = modes
            .iter()
            .filter(|&&m| lead(sys, m, p0).is_ok_and(|l| l.re > 0.0))
            .map(|m| m.to_string())
            .collect();
        let already = if growing.is_empty() {
            String::new()
        } else {
            format!(
                " (at {} the homogeneous state already grows in mode(s) {}: start on the stable side of the {what})",
                stresslet_model::show(p0),
                growing.join(", ")
            )
        };
        return Err(format!(
            "no {what} of {which} of the homogeneous state between {} and {}{already}",
            stresslet_model::show(p0),
            stresslet_model::show(to)
        ));
    };
    let model = sys.model(p)?;
    let k = sys.k[m];
    let mut lambda = linear::lambda_max(model.as_ref(), k);
    if lambda.im < 0.0 {
        lambda = lambda.conj();
    }
    if kind == Onset::Stationary {
        lambda = C::new(0.0, 0.0);
    }
    let a = model.linear_matrix(k);
    let vector = null_vector(&a, sys.nf, C::new(0.0, lambda.im));
    Ok(HopfPoint {
        p,
        mode: m,
        omega: lambda.im,
        c: -lambda.im / k,
        vector,
    })
}

/// A null vector of `a − λ I` (top-left `nf × nf` block, nf ≤ 3), unit norm.
fn null_vector(a: &stresslet_model::Mat3, nf: usize, lambda: C) -> Vec<C> {
    let m =
        |i: usize, j: usize| C::new(a[i][j], 0.0) - if i == j { lambda } else { C::new(0.0, 0.0) };
    let v = match nf {
        1 => vec![C::new(1.0, 0.0)],
        2 => {
            let (u, w) = (vec![-m(0, 1), m(0, 0)], vec![m(1, 1), -m(1, 0)]);
            if norm(&u) >= norm(&w) {
                u
            } else {
                w
            }
        }
        _ => {
            let rows: Vec<[C; 3]> = (0..3).map(|i| [m(i, 0), m(i, 1), m(i, 2)]).collect();
            let cross = |r: &[C; 3], s: &[C; 3]| {
                vec![
                    r[1] * s[2] - r[2] * s[1],
                    r[2] * s[0] - r[0] * s[2],
                    r[0] * s[1] - r[1] * s[0],
                ]
            };
            [
                cross(&rows[0], &rows[1]),
                cross(&rows[0], &rows[2]),
                cross(&rows[1], &rows[2]),
            ]
            .into_iter()
            .max_by(|a, b| norm(a).total_cmp(&norm(b)))
            .unwrap_or_default()
        }
    };
    let n = norm(&v).max(1e-300);
    v.into_iter().map(|z| z / n).collect()
}

fn norm(v: &[C]) -> f64 {
    v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt()
}
