//! Linear stability about the homogeneous steady state (docs/model.md, "Linear stability" and
//! "Well-posedness"): dispersion curves, the phase table, exceptional points.

use crate::eig::{char_poly3, cubic_discriminant, eigenvalues};
use crate::model::Model;
use num_complex::Complex64;
use serde::Serialize;

/// Linear phases, spelled as in the CLI's JSON and the sweep CSVs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// All Re λ < 0 and λ_max real in the long-wavelength band.
    Stable,
    /// All Re λ < 0, and Im λ_max ≠ 0 somewhere in the long-wavelength band.
    Damped,
    /// B̃0 > 0 and the fastest-growing mode is real.
    Segregation,
    /// B̃0 > 0 and the fastest-growing mode oscillates.
    GrowingOscillation,
    /// B̃0 ≤ 0: mechanical (contractile) instability.
    Contractile,
}

impl Phase {
    /// The spelling used in outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Stable => "stable",
            Phase::Damped => "damped",
            Phase::Segregation => "segregation",
            Phase::GrowingOscillation => "growing_oscillation",
            Phase::Contractile => "contractile",
        }
    }
}

/// A complex number as `[re, im]`.
fn pair<S: serde::Serializer>(z: &Complex64, s: S) -> Result<S::Ok, S::Error> {
    [z.re, z.im].serialize(s)
}

/// Complex numbers as `[[re, im], …]`.
fn pairs<S: serde::Serializer>(v: &[Complex64], s: S) -> Result<S::Ok, S::Error> {
    v.iter()
        .map(|z| [z.re, z.im])
        .collect::<Vec<_>>()
        .serialize(s)
}

/// Whether the initial-value problem is well posed (docs/model.md, "Well-posedness").
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WellPosedness {
    /// False when some growth rate rises without bound with q.
    pub well_posed: bool,
    /// Eigenvalues of A∞ = lim M(q)/q² (only computed when η = 0; empty otherwise).
    #[serde(serialize_with = "pairs")]
    pub a_inf_eigenvalues: Vec<Complex64>,
    /// One sentence a user can read.
    #[serde(rename = "well_posedness")]
    pub reason: String,
}

/// Wave-vector points of the one exceptional-point scan every report makes: from 10⁻⁴ of the
/// largest evaluated q up to it.
pub const EXCEPTIONAL_SCAN: usize = 4000;

/// Everything `stresslet linear` reports, built once here for the CLI, sweeps and Python.
/// As JSON: the fields below, `lambda` as the columns `re` and `im`, the well-posedness
/// fields at the top level, and the model's own numbers (`linear_summary`) by name.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LinearReport {
    /// The phase from the table.
    pub phase: Phase,
    /// B̃0 (None for models without a modulus).
    pub bt0: Option<f64>,
    /// Wave vector of the fastest mode among the evaluated ones.
    pub q_fastest: f64,
    /// λ_max at that mode.
    #[serde(serialize_with = "pair")]
    pub lambda_fastest: Complex64,
    /// |max Re λ| below 1e-10: a marginal (sustained-oscillation) point.
    pub marginal: bool,
    /// The wave vectors evaluated.
    pub q: Vec<f64>,
    /// λ_max at each of them.
    #[serde(skip)]
    pub lambda: Vec<Complex64>,
    /// Re λ_max at each q.
    pub re: Vec<f64>,
    /// Im λ_max at each q.
    pub im: Vec<f64>,
    /// Upper end of the band used for the oscillation test.
    pub oscillation_band: Option<f64>,
    /// Well-posedness of the problem.
    #[serde(flatten)]
    pub well_posedness: WellPosedness,
    /// Wave vectors where two eigenvalues of M(q) coalesce, in (10⁻⁴ q_max, q_max).
    pub exceptional_points: Vec<f64>,
    /// The model's characteristic numbers (B̃0, the travelling-wave q*, …), by name.
    #[serde(flatten)]
    pub numbers: std::collections::BTreeMap<&'static str, f64>,
}

/// The box's allowed modes `q_n = 2πn/L`, n = 1..=n_max.
pub fn box_modes(l: f64, n_max: usize) -> Vec<f64> {
    (1..=n_max)
        .map(|n| 2.0 * std::f64::consts::PI * n as f64 / l)
        .collect()
}

/// All eigenvalues of M(q), sorted by decreasing real part.
pub fn eigenvalues_at(model: &dyn Model, q: f64) -> Vec<Complex64> {
    eigenvalues(&model.linear_matrix(q), model.n_fields())
}

/// λ_max(q): the eigenvalue of largest real part (for a complex pair, the one with Im ≥ 0).
pub fn lambda_max(model: &dyn Model, q: f64) -> Complex64 {
    eigenvalues_at(model, q)[0]
}

/// λ_max at each q.
pub fn dispersion(model: &dyn Model, q: &[f64]) -> Vec<Complex64> {
    q.iter().map(|&q| lambda_max(model, q)).collect()
}

/// Well-posedness: with η > 0 every rate is bounded; with η = 0, M(q) → q² A∞ and the problem
/// is ill posed when A∞ has an eigenvalue with positive real part.
pub fn well_posedness(model: &dyn Model) -> WellPosedness {
    if model.eta() > 0.0 {
        return WellPosedness {
            well_posed: true,
            a_inf_eigenvalues: vec![],
            reason: format!("eta = {} > 0: every growth rate is bounded", model.eta()),
        };
    }
    // A∞ = lim M(q)/q²; the turnover terms are O(1) and vanish at q = 1e6 to ~1e-12.
    let big = 1e6;
    let mut m = model.linear_matrix(big);
    for row in m.iter_mut() {
        for v in row.iter_mut() {
            *v /= big * big;
        }
    }
    let ev = eigenvalues(&m, model.n_fields());
    let worst = ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    let well_posed = worst <= 1e-9;
    let list: Vec<String> = ev
        .iter()
        .map(|z| format!("{:.3}{:+.3}i", z.re, z.im))
        .collect();
    let reason = if well_posed {
        format!(
            "eta = 0 but A_inf has eigenvalues [{}] with Re <= 0: well posed",
            list.join(", ")
        )
    } else {
        format!(
            "ill posed: eta = 0 and A_inf = lim M(q)/q^2 has eigenvalues [{}]; growth rates rise \
             without bound ~ q^2, so any numerical answer is set by the grid, not the model",
            list.join(", ")
        )
    };
    WellPosedness {
        well_posed,
        a_inf_eigenvalues: ev,
        reason,
    }
}

/// The linear report on the wave vectors `q` (a box's modes): the phase from docs/model.md's
/// table, the fastest mode, the dispersion, well-posedness and the exceptional points.
///
/// # Panics
/// If `q` is empty.
pub fn analyse(model: &dyn Model, q: &[f64]) -> LinearReport {
    assert!(!q.is_empty(), "analyse: no wave vectors");
    let lambda = dispersion(model, q);
    let (imax, lmax) = lambda
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.re.total_cmp(&b.1.re))
        .map(|(i, l)| (i, *l))
        .expect("non-empty");
    let bt0 = model.bt0();
    let band = model.oscillation_band();
    let in_band = |qq: f64| band.is_none_or(|b| qq <= b);
    let oscillates_in_band = q
        .iter()
        .zip(&lambda)
        .any(|(&qq, l)| in_band(qq) && l.im != 0.0);
    let phase = if bt0.is_some_and(|b| b <= 0.0) {
        Phase::Contractile
    } else if lmax.re > 0.0 {
        if lmax.im == 0.0 {
            Phase::Segregation
        } else {
            Phase::GrowingOscillation
        }
    } else if oscillates_in_band {
        Phase::Damped
    } else {
        Phase::Stable
    };
    let q_top = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    LinearReport {
        phase,
        bt0,
        q_fastest: q[imax],
        lambda_fastest: lmax,
        marginal: lmax.re.abs() < 1e-10,
        q: q.to_vec(),
        re: lambda.iter().map(|z| z.re).collect(),
        im: lambda.iter().map(|z| z.im).collect(),
        lambda,
        oscillation_band: band,
        well_posedness: well_posedness(model),
        exceptional_points: exceptional_points(model, q_top * 1e-4, q_top, EXCEPTIONAL_SCAN),
        numbers: model
            .linear_summary()
            .into_iter()
            .map(|(k, v, _)| (k, v))
            .collect(),
    }
}

/// Wave vectors in `[q_min, q_max]` where two eigenvalues of M(q) coalesce (the discriminant of
/// the characteristic cubic changes sign), located by bisection on a grid of `nq` points.
pub fn exceptional_points(model: &dyn Model, q_min: f64, q_max: f64, nq: usize) -> Vec<f64> {
    if model.n_fields() != 3 || nq < 2 {
        return vec![];
    }
    let disc = |q: f64| cubic_discriminant(char_poly3(&model.linear_matrix(q)));
    let mut out = vec![];
    let dq = (q_max - q_min) / (nq - 1) as f64;
    let mut q0 = q_min;
    let mut d0 = disc(q0);
    for i in 1..nq {
        let q1 = q_min + dq * i as f64;
        let d1 = disc(q1);
        if d0 != 0.0 && d1 != 0.0 && d0.signum() != d1.signum() {
            let (mut a, mut b, mut da) = (q0, q1, d0);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                let dm = disc(m);
                if dm.signum() == da.signum() {
                    a = m;
                    da = dm;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        q0 = q1;
        d0 = d1;
    }
    out
}
