//! The estimate of a blow-up from a tracked series: t0, x0, p, r with uncertainties.

use crate::fit;
use serde::{Deserialize, Serialize};

/// One tracked sample of the peak.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// time
    pub t: f64,
    /// peak value (φ_max)
    pub value: f64,
    /// the background the peak stands on (the field's mean); the fits use `value − base`
    pub base: f64,
    /// peak position
    pub x: f64,
    /// its y on a plane (NaN on a line)
    pub y: f64,
    /// its z in a box (NaN otherwise; absent from checkpoints written before 3D)
    #[serde(default = "nan")]
    pub z: f64,
    /// full width at half maximum (NaN if undefined); on a plane, along the narrower principal
    /// axis
    pub width: f64,
}

/// Estimated singularity `u_max − ū ≈ A (t0 − t)^(−p)` (the peak's height above the field's
/// mean ū, which is φ_max itself for a field of zero mean), width `∝ (t0 − t)^r`, at `x0`.
///
/// Errors combine the statistical standard error of the fit with the change of the estimate
/// when only the later half of the window (the upper half of its rise, in ln u_max) is used:
/// a drifting, pre-asymptotic exponent shows up as a large error rather than a false precision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// blow-up time
    pub t0: f64,
    /// its uncertainty
    pub t0_err: f64,
    /// position of the singular peak
    pub x0: f64,
    /// its uncertainty
    pub x0_err: f64,
    /// its y on a plane (NaN on a line)
    pub y0: f64,
    /// its uncertainty
    pub y0_err: f64,
    /// its z in a box (NaN otherwise)
    #[serde(default = "nan")]
    pub z0: f64,
    /// its uncertainty
    #[serde(default = "nan")]
    pub z0_err: f64,
    /// amplitude exponent
    pub p: f64,
    /// its uncertainty
    pub p_err: f64,
    /// width exponent (NaN without width data)
    pub r: f64,
    /// its uncertainty
    pub r_err: f64,
    /// amplitude A
    pub a: f64,
    /// t0 from the linear extrapolation of u_max^(−1/p) (the robust check)
    pub t0_linear: f64,
    /// its standard error
    pub t0_linear_err: f64,
    /// points in the amplitude fit
    pub points: usize,
    /// points in the width fit
    pub width_points: usize,
    /// first time of the fit window
    pub t_first: f64,
    /// last time of the fit window
    pub t_last: f64,
    /// growth of the peak over the window
    pub growth: f64,
}

fn nan() -> f64 {
    f64::NAN
}

impl Sample {
    /// Height of the peak above (or depth below) the background.
    pub fn height(&self) -> f64 {
        (self.value - self.base).abs()
    }
}

/// Start index of the fit window: the samples since the peak value last stood below
/// `v_last / factor` (the last factor-`factor` rise).
pub fn window_start(v: &[f64], factor: f64) -> usize {
    let Some(&last) = v.last() else { return 0 };
    let floor = last / factor;
    v.iter().rposition(|&z| z < floor).map_or(0, |i| i + 1)
}

/// At most `m` indices of `lo..hi`, evenly spread, always keeping the last.
fn thin(lo: usize, hi: usize, m: usize) -> Vec<usize> {
    let n = hi - lo;
    if n <= m {
        return (lo..hi).collect();
    }
    (0..m)
        .map(|i| lo + ((i as f64 * (n - 1) as f64) / (m - 1) as f64).round() as usize)
        .collect()
}

fn wrap(d: f64, period: Option<f64>) -> f64 {
    match period {
        Some(l) => (d + 0.5 * l).rem_euclid(l) - 0.5 * l,
        None => d,
    }
}

/// Estimates the singularity from samples (time-ordered), fitting the last factor-`factor`
/// rise of the peak value with at most `max_points` points. `period` is the domain length for
/// periodic domains (positions are compared modulo it). `None` when the series does not
/// diverge in finite time.
pub fn estimate(
    samples: &[Sample],
    factor: f64,
    max_points: usize,
    period: Option<f64>,
) -> Option<Estimate> {
    estimate_box(samples, factor, max_points, [period, None, None])
}

/// [`estimate`] of a peak on a plane: `period_y` is the box's height (positions in y are
/// compared modulo it); y0 is estimated as x0 is.
pub fn estimate_plane(
    samples: &[Sample],
    factor: f64,
    max_points: usize,
    period: Option<f64>,
    period_y: Option<f64>,
) -> Option<Estimate> {
    estimate_box(samples, factor, max_points, [period, period_y, None])
}

/// [`estimate`] of a peak in a box: `periods` along x, y, z (positions compared modulo each);
/// y0 and z0 are estimated as x0 is.
pub fn estimate_box(
    samples: &[Sample],
    factor: f64,
    max_points: usize,
    periods: [Option<f64>; 3],
) -> Option<Estimate> {
    let [period, period_y, period_z] = periods;
    let v: Vec<f64> = samples.iter().map(Sample::height).collect();
    let lo = window_start(&v, factor);
    let fit_from = |lo: usize| {
        let idx = thin(lo, samples.len(), max_points.max(8));
        let t: Vec<f64> = idx.iter().map(|&i| samples[i].t).collect();
        let y: Vec<f64> = idx.iter().map(|&i| samples[i].height()).collect();
        fit::power_law(&t, &y).map(|f| (f, idx, t, y))
    };
    let mut first = fit_from(lo)?;
    // For a steep divergence (large p) the last factor-`factor` rise spans little of t0 − t;
    // widen the window to the last decade of t0 − t when that is longer.
    let t_end = samples[samples.len() - 1].t;
    let t_dec = first.0.t0 - 10.0 * (first.0.t0 - t_end);
    let lo2 = samples.partition_point(|s| s.t < t_dec);
    if lo2 < lo {
        if let Some(wider) = fit_from(lo2) {
            first = wider;
        }
    }
    let (full, idx, t, y) = first;
    // later half of the rise, in ln u_max
    let (vlo, vhi) = (
        y.iter().copied().fold(f64::INFINITY, f64::min),
        y[y.len() - 1],
    );
    let mid = (vlo * vhi).sqrt();
    let (th, yh): (Vec<f64>, Vec<f64>) = t
        .iter()
        .zip(&y)
        .filter(|(_, &yy)| yy >= mid)
        .map(|(&a, &b)| (a, b))
        .unzip();
    let half = fit::power_law(&th, &yh);
    let sys = |a: f64, b: Option<f64>| b.map_or(0.0, |b| (a - b).abs());
    let t0_err = full
        .t0_err
        .hypot(sys(full.t0, half.map(|h| h.t0)))
        .max(f64::EPSILON * full.t0.abs());
    let p_err = full.p_err.hypot(sys(full.p, half.map(|h| h.p)));
    let (t0_linear, t0_linear_err) =
        fit::linear_t0(&th, &yh, full.p).unwrap_or((f64::NAN, f64::NAN));
    // width exponent on the same window
    let width_fit = |t0: f64, keep: &dyn Fn(f64) -> bool| {
        let (lx, lw): (Vec<f64>, Vec<f64>) = idx
            .iter()
            .map(|&i| samples[i])
            .filter(|s| s.width.is_finite() && s.width > 0.0 && s.t < t0 && keep(s.height()))
            .map(|s| ((t0 - s.t).ln(), s.width.ln()))
            .unzip();
        let n = lx.len();
        fit::line(&lx, &lw).map(|l| (l, n))
    };
    let (r, r_err, width_points) = match width_fit(full.t0, &|_| true) {
        Some((l, n)) => {
            let h = width_fit(full.t0, &|vv| vv >= mid).map(|(h, _)| h.b);
            (l.b, l.b_err.hypot(sys(l.b, h)), n)
        }
        None => (f64::NAN, f64::NAN, 0),
    };
    // position: the last sample, with the spread over the later half as its uncertainty
    let last = samples[samples.len() - 1];
    let dx_floor = samples
        .iter()
        .map(|s| s.width)
        .filter(|w| w.is_finite())
        .fold(f64::INFINITY, f64::min);
    let spread = |pos: &dyn Fn(&Sample) -> f64, period: Option<f64>| -> f64 {
        let d: Vec<f64> = idx
            .iter()
            .map(|&i| samples[i])
            .filter(|s| s.height() >= mid && pos(s).is_finite())
            .map(|s| wrap(pos(&s) - pos(&last), period))
            .collect();
        let m = d.iter().sum::<f64>() / d.len().max(1) as f64;
        let var = d.iter().map(|v| (v - m).powi(2)).sum::<f64>() / d.len().max(1) as f64;
        var.sqrt().max(if dx_floor.is_finite() {
            0.05 * dx_floor
        } else {
            0.0
        })
    };
    let x0_err = spread(&|s| s.x, period);
    let y0_err = if last.y.is_finite() {
        spread(&|s| s.y, period_y)
    } else {
        f64::NAN
    };
    let z0_err = if last.z.is_finite() {
        spread(&|s| s.z, period_z)
    } else {
        f64::NAN
    };
    Some(Estimate {
        t0: full.t0,
        t0_err,
        x0: last.x,
        x0_err,
        y0: last.y,
        y0_err,
        z0: last.z,
        z0_err,
        p: full.p,
        p_err,
        r,
        r_err,
        a: full.a,
        t0_linear,
        t0_linear_err,
        points: full.points,
        width_points,
        t_first: t[0],
        t_last: t[t.len() - 1],
        growth: vhi / vlo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_is_the_last_rise() {
        let v = [5.0, 1.0, 0.5, 1.0, 2.0, 4.0, 8.0];
        assert_eq!(window_start(&v, 10.0), 3);
        assert_eq!(window_start(&v, 100.0), 0);
    }

    #[test]
    fn wrap_is_periodic() {
        assert!((wrap(9.0, Some(10.0)) + 1.0).abs() < 1e-12);
        assert!((wrap(-6.0, Some(10.0)) - 4.0).abs() < 1e-12);
        assert_eq!(wrap(9.0, None), 9.0);
    }
}
