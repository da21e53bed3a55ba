//! Peak location and width of a profile on a uniform grid.

/// The highest peak of a profile: its value, position (refined by a parabola through the three
/// highest grid values) and full width at half maximum above the profile's mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// grid index of the maximum
    pub index: usize,
    /// maximum grid value
    pub value: f64,
    /// sub-grid position of the maximum
    pub x: f64,
    /// full width at half maximum, measured from the mean of the profile; `NaN` if the profile
    /// never falls to half maximum within half the domain
    pub width: f64,
    /// mean of the profile
    pub mean: f64,
}

/// Finds the peak of `u` on the uniform grid `x` (spacing `dx`); `periodic` wraps around the
/// ends (otherwise the width stops at the walls).
pub fn peak(u: &[f64], x: &[f64], periodic: bool) -> Option<Peak> {
    let n = u.len();
    if n < 3 || x.len() != n {
        return None;
    }
    let dx = x[1] - x[0];
    let (index, value) = u
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if !value.is_finite() {
        return None;
    }
    let mean = u.iter().sum::<f64>() / n as f64;
    let at = |k: isize| -> Option<f64> {
        if periodic {
            Some(u[k.rem_euclid(n as isize) as usize])
        } else if k >= 0 && (k as usize) < n {
            Some(u[k as usize])
        } else {
            None
        }
    };
    let i = index as isize;
    let xpk = match (at(i - 1), at(i + 1)) {
        (Some(a), Some(c)) => {
            let den = a - 2.0 * value + c;
            let off = if den < 0.0 {
                (0.5 * (a - c) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            x[index] + off * dx
        }
        _ => x[index],
    };
    let half = 0.5 * (value + mean);
    let side = |dir: isize| -> Option<f64> {
        let mut prev = value;
        for k in 1..=(n as isize / 2) {
            let v = at(i + dir * k)?;
            if v <= half {
                // linear interpolation between k−1 and k
                let frac = if prev > v {
                    (prev - half) / (prev - v)
                } else {
                    1.0
                };
                return Some((k as f64 - 1.0 + frac) * dx);
            }
            prev = v;
        }
        None
    };
    let width = match (side(-1), side(1)) {
        (Some(l), Some(r)) => l + r,
        (None, Some(r)) if !periodic => 2.0 * r,
        (Some(l), None) if !periodic => 2.0 * l,
        _ => f64::NAN,
    };
    Some(Peak {
        index,
        value,
        x: xpk,
        width,
        mean,
    })
}

/// The largest deviation of `u` from its mean, of either sign: the peak of `u` or of `−u`,
/// whichever stands further from the mean. `value` is the signed extreme (a minimum for a
/// downward spike); `width` and `x` are those of the deviation.
pub fn extreme_peak(u: &[f64], x: &[f64], periodic: bool) -> Option<Peak> {
    let n = u.len().max(1) as f64;
    let mean = u.iter().sum::<f64>() / n;
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if mean - lo > hi - mean {
        let neg: Vec<f64> = u.iter().map(|v| -v).collect();
        peak(&neg, x, periodic).map(|p| Peak {
            value: -p.value,
            mean: -p.mean,
            ..p
        })
    } else {
        peak(u, x, periodic)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_width_and_position() {
        let n = 400;
        let l = 40.0;
        let x: Vec<f64> = (0..n).map(|j| j as f64 * l / n as f64).collect();
        let (x0, s) = (12.34, 0.8);
        let u: Vec<f64> = x
            .iter()
            .map(|&xi| 5.0 * (-(xi - x0).powi(2) / (2.0 * s * s)).exp())
            .collect();
        let p = peak(&u, &x, true).unwrap();
        assert!((p.x - x0).abs() < 0.01, "{p:?}");
        let mean = u.iter().sum::<f64>() / n as f64;
        // half maximum above the mean: exp(-d²/2s²) = (1 + mean/5)/2
        let want = 2.0 * s * (-2.0 * ((1.0 + mean / 5.0) / 2.0).ln()).sqrt();
        assert!((p.width - want).abs() < 0.01, "{} vs {want}", p.width);
    }

    #[test]
    fn a_downward_spike_is_the_extreme() {
        let x: Vec<f64> = (0..200).map(|j| j as f64 * 0.1).collect();
        let u: Vec<f64> = x
            .iter()
            .map(|&xi| 0.3 * xi.sin() - 4.0 * (-(xi - 7.0).powi(2) / 0.1).exp())
            .collect();
        let p = extreme_peak(&u, &x, true).unwrap();
        assert!(p.value < -3.5 && (p.x - 7.0).abs() < 0.05, "{p:?}");
        assert!(p.width > 0.3 && p.width < 0.7, "{p:?}");
    }

    #[test]
    fn peak_across_the_periodic_seam() {
        let n = 100;
        let x: Vec<f64> = (0..n).map(|j| j as f64 * 0.1).collect();
        let u: Vec<f64> = x
            .iter()
            .map(|&xi| {
                let d = (xi - 0.05 + 5.0).rem_euclid(10.0) - 5.0;
                (-d * d / 0.5).exp()
            })
            .collect();
        let p = peak(&u, &x, true).unwrap();
        assert!(
            p.width.is_finite() && p.width > 0.5 && p.width < 1.5,
            "{p:?}"
        );
    }
}
