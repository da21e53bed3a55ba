//! Least-squares fits used by the detector: a power-law divergence `y = A (t0 − t)^(−p)` with
//! unknown `t0`, ordinary linear regression, and the linear extrapolation of `y^(−1/p)`.

/// Ordinary least-squares line `y = a + b x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// intercept
    pub a: f64,
    /// slope
    pub b: f64,
    /// standard error of the slope
    pub b_err: f64,
    /// standard error of the intercept
    pub a_err: f64,
    /// covariance of intercept and slope
    pub cov_ab: f64,
    /// residual sum of squares
    pub rss: f64,
}

/// Fits `y = a + b x`; `None` with fewer than 3 points or no spread in `x`.
pub fn line(x: &[f64], y: &[f64]) -> Option<Line> {
    let n = x.len().min(y.len());
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let mx = x[..n].iter().sum::<f64>() / nf;
    let my = y[..n].iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for i in 0..n {
        sxx += (x[i] - mx) * (x[i] - mx);
        sxy += (x[i] - mx) * (y[i] - my);
    }
    if sxx <= 0.0 || !sxx.is_finite() {
        return None;
    }
    let b = sxy / sxx;
    let a = my - b * mx;
    let rss: f64 = (0..n).map(|i| (y[i] - a - b * x[i]).powi(2)).sum();
    let s2 = rss / (nf - 2.0);
    Some(Line {
        a,
        b,
        b_err: (s2 / sxx).sqrt(),
        a_err: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
        cov_ab: -mx * s2 / sxx,
        rss,
    })
}

/// A fitted power-law divergence `y ≈ A (t0 − t)^(−p)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLaw {
    /// blow-up time
    pub t0: f64,
    /// its statistical standard error
    pub t0_err: f64,
    /// exponent
    pub p: f64,
    /// its statistical standard error
    pub p_err: f64,
    /// amplitude
    pub a: f64,
    /// points used
    pub points: usize,
    /// RMS residual of ln y
    pub rms: f64,
}

impl PowerLaw {
    /// The fitted curve at `t < t0`.
    pub fn eval(&self, t: f64) -> f64 {
        self.a * (self.t0 - t).powf(-self.p)
    }
}

fn profile(t: &[f64], ly: &[f64], t0: f64, s: &mut Vec<f64>) -> Option<Line> {
    s.clear();
    s.extend(t.iter().map(|&ti| (t0 - ti).ln()));
    line(s, ly)
}

/// Fits `ln y = ln A − p ln(t0 − t)` by least squares over (A, p, t0) with `t0 > max t`.
///
/// The fit profiles over `t0` (a linear regression for each candidate, on a logarithmic scan of
/// `t0 − t_last` from 1e-7 to 1e3 times the time span, then a golden-section refinement) and
/// takes its standard errors from the Jacobian at the optimum. Returns `None` when the best
/// `t0` lies at the far end of the scan (the series does not diverge in finite time: e.g.
/// exponential or decelerating growth), or with fewer than 6 usable points.
pub fn power_law(t: &[f64], y: &[f64]) -> Option<PowerLaw> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite() && **b > 0.0)
        .map(|(&a, &b)| (a, b.ln()))
        .collect();
    let n = pts.len();
    if n < 6 {
        return None;
    }
    let (tt, ly): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
    let t_last = tt.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let t_first = tt.iter().copied().fold(f64::INFINITY, f64::min);
    let span = t_last - t_first;
    if span <= 0.0 {
        return None;
    }
    let mut s = Vec::with_capacity(n);
    let rss_at = |lt: f64, s: &mut Vec<f64>| {
        profile(&tt, &ly, t_last + span * lt.exp(), s).map_or(f64::INFINITY, |l| l.rss)
    };
    let (lo, hi, m) = ((1e-7f64).ln(), (1e3f64).ln(), 241);
    let grid: Vec<f64> = (0..m)
        .map(|i| lo + (hi - lo) * i as f64 / (m - 1) as f64)
        .collect();
    let vals: Vec<f64> = grid.iter().map(|&g| rss_at(g, &mut s)).collect();
    let best = (0..m).min_by(|&a, &b| vals[a].total_cmp(&vals[b]))?;
    if best >= m - 2 || !vals[best].is_finite() {
        return None;
    }
    // golden section on [grid[best-1], grid[best+1]]
    let (mut a, mut b) = (grid[best.saturating_sub(1)], grid[best + 1]);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (rss_at(c, &mut s), rss_at(d, &mut s));
    for _ in 0..60 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = rss_at(c, &mut s);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = rss_at(d, &mut s);
        }
    }
    let lt = 0.5 * (a + b);
    let t0 = t_last + span * lt.exp();
    let fit = profile(&tt, &ly, t0, &mut s)?;
    let p = -fit.b;
    // Jacobian of the residual r_i = ln y_i − ln A + p ln(t0 − t_i) in (ln A, p, t0).
    let mut jtj = [[0.0f64; 3]; 3];
    for &ti in &tt {
        let tau = t0 - ti;
        let row = [-1.0, tau.ln(), p / tau];
        for i in 0..3 {
            for j in 0..3 {
                jtj[i][j] += row[i] * row[j];
            }
        }
    }
    let s2 = fit.rss / (n as f64 - 3.0).max(1.0);
    let cov = inv3(&jtj);
    let err = |k: usize| cov.map_or(f64::NAN, |c| (s2 * c[k][k]).max(0.0).sqrt());
    Some(PowerLaw {
        t0,
        t0_err: err(2),
        p,
        p_err: err(1),
        a: fit.a.exp(),
        points: n,
        rms: (fit.rss / n as f64).sqrt(),
    })
}

/// The robust check of docs/model.md: for a known exponent `p`, `y^(−1/p)` is linear in `t` and
/// vanishes at `t0`. Returns the extrapolated `t0` and its standard error.
pub fn linear_t0(t: &[f64], y: &[f64], p: f64) -> Option<(f64, f64)> {
    if p.is_nan() || p <= 0.0 {
        return None;
    }
    let z: Vec<f64> = y.iter().map(|v| v.powf(-1.0 / p)).collect();
    let l = line(t, &z)?;
    if l.b.is_nan() || l.b >= 0.0 {
        return None;
    }
    let t0 = -l.a / l.b;
    // delta method on t0 = −a/b
    let (da, db) = (-1.0 / l.b, l.a / (l.b * l.b));
    let var = da * da * l.a_err.powi(2) + db * db * l.b_err.powi(2) + 2.0 * da * db * l.cov_ab;
    Some((t0, var.max(0.0).sqrt()))
}

fn inv3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = c(j, i) / det;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_recovers_exact_data() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 - 0.5 * v).collect();
        let l = line(&x, &y).unwrap();
        assert!((l.a - 2.0).abs() < 1e-12 && (l.b + 0.5).abs() < 1e-12);
    }

    #[test]
    fn exact_power_law_is_recovered() {
        let t: Vec<f64> = (0..200).map(|i| 4.0 * i as f64 / 200.0).collect();
        let y: Vec<f64> = t.iter().map(|&s| 0.7 * (4.1 - s).powf(-0.8)).collect();
        let f = power_law(&t, &y).unwrap();
        assert!((f.t0 - 4.1).abs() < 1e-6, "{f:?}");
        assert!((f.p - 0.8).abs() < 1e-6, "{f:?}");
        assert!((f.a - 0.7).abs() < 1e-5, "{f:?}");
        let (t0, _) = linear_t0(&t, &y, f.p).unwrap();
        assert!((t0 - 4.1).abs() < 1e-6);
    }

    #[test]
    fn exponential_growth_is_not_a_finite_time_singularity() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.05).collect();
        let y: Vec<f64> = t.iter().map(|&s| 0.01 * (0.9 * s).exp()).collect();
        if let Some(f) = power_law(&t, &y) {
            // the best "t0" is far beyond the data: no divergence within reach
            assert!(f.t0 - 5.0 > 50.0, "{f:?}");
        }
    }
}
