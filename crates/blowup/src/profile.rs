//! Peak location and width of a profile on a grid: uniform, or the nodes of a moving mesh.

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

/// [`peak`] on nodes `x` that are not equally spaced (a moving mesh), increasing, on a line
/// of period `period` (`None`: between walls). The mean is the profile's integral (trapezoids)
/// over the length, the position the vertex of the parabola through the three highest nodes,
/// the width measured in x between the nodes where the profile falls to half maximum.
pub fn peak_on_nodes(u: &[f64], x: &[f64], period: Option<f64>) -> Option<Peak> {
    let n = u.len();
    if n < 3 || x.len() != n {
        return None;
    }
    let (index, value) = u
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if !value.is_finite() {
        return None;
    }
    // position and value of node k, k counted around the period when there is one
    let node = |k: isize| -> Option<(f64, f64)> {
        match period {
            Some(l) => {
                let j = k.rem_euclid(n as isize) as usize;
                let wraps = k.div_euclid(n as isize) as f64;
                Some((x[j] + wraps * l, u[j]))
            }
            None if k >= 0 && (k as usize) < n => Some((x[k as usize], u[k as usize])),
            None => None,
        }
    };
    let span = match period {
        Some(l) => l,
        None => x[n - 1] - x[0],
    };
    let segments = if period.is_some() { n } else { n - 1 };
    let integral: f64 = (0..segments as isize)
        .filter_map(|k| {
            let (a, b) = (node(k)?, node(k + 1)?);
            Some(0.5 * (a.1 + b.1) * (b.0 - a.0))
        })
        .sum();
    let mean = integral / span;
    let i = index as isize;
    let xpk = match (node(i - 1), node(i + 1)) {
        (Some((xa, a)), Some((xc, c))) => {
            let xb = x[index];
            // the parabola's vertex, kept between the neighbours
            let (d1, d2) = ((a - value) / (xa - xb), (c - value) / (xc - xb));
            let curv = (d2 - d1) / (xc - xa);
            if curv < 0.0 {
                let slope = d1 - curv * (xa - xb);
                (xb - 0.5 * slope / curv).clamp(xa, xc)
            } else {
                xb
            }
        }
        _ => x[index],
    };
    let half = 0.5 * (value + mean);
    let side = |dir: isize| -> Option<f64> {
        let (x0, _) = node(i)?;
        let mut prev = node(i)?;
        for k in 1..=(n as isize / 2) {
            let cur = node(i + dir * k)?;
            if cur.1 <= half {
                let frac = if prev.1 > cur.1 {
                    (prev.1 - half) / (prev.1 - cur.1)
                } else {
                    1.0
                };
                let at = prev.0 + frac * (cur.0 - prev.0);
                return Some((at - x0).abs());
            }
            prev = cur;
        }
        None
    };
    let walls = period.is_none();
    let width = match (side(-1), side(1)) {
        (Some(l), Some(r)) => l + r,
        (None, Some(r)) if walls => 2.0 * r,
        (Some(l), None) if walls => 2.0 * l,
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

/// The node spacing around node `j` of increasing nodes `x` (half the two gaps beside it;
/// `period`: the line's length when periodic).
pub fn spacing_at(x: &[f64], j: usize, period: Option<f64>) -> f64 {
    let n = x.len();
    if n < 2 {
        return 1.0;
    }
    let gap = |k: usize| -> Option<f64> {
        if k + 1 < n {
            Some(x[k + 1] - x[k])
        } else {
            period.map(|l| x[0] + l - x[n - 1])
        }
    };
    let before = if j == 0 { gap(n - 1) } else { gap(j - 1) };
    match (before, gap(j.min(n - 1))) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => 1.0,
    }
}

/// The largest deviation of `u` from its mean, of either sign: the peak of `u` or of `−u`,
/// whichever stands further from the mean. `value` is the signed extreme (a minimum for a
/// downward spike); `width` and `x` are those of the deviation.
pub fn extreme_peak(u: &[f64], x: &[f64], periodic: bool) -> Option<Peak> {
    let n = u.len().max(1) as f64;
    let mean = u.iter().sum::<f64>() / n;
    extreme_of(u, mean, |v| peak(v, x, periodic))
}

/// [`extreme_peak`] on the nodes of a moving mesh (see [`peak_on_nodes`]).
pub fn extreme_peak_on_nodes(u: &[f64], x: &[f64], period: Option<f64>) -> Option<Peak> {
    let mean = peak_on_nodes(u, x, period)?.mean;
    extreme_of(u, mean, |v| peak_on_nodes(v, x, period))
}

/// The peak of `u` or of `−u` (by `find`), whichever extreme stands further from `mean`.
fn extreme_of(u: &[f64], mean: f64, find: impl Fn(&[f64]) -> Option<Peak>) -> Option<Peak> {
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if mean - lo > hi - mean {
        let neg: Vec<f64> = u.iter().map(|v| -v).collect();
        find(&neg).map(|p| Peak {
            value: -p.value,
            mean: -p.mean,
            ..p
        })
    } else {
        find(u)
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
    fn a_peak_on_nodes_gathered_around_it_has_the_gaussians_width_and_place() {
        // 300 nodes on a period of 40, gathered around x = 12.34 (spacing 0.02 there, 0.3
        // far away), and a Gaussian of width 0.2 that a uniform grid of 300 would not resolve
        let (n, l, x0, s) = (300, 40.0, 12.34, 0.2);
        let xi: Vec<f64> = (0..n).map(|j| j as f64 / n as f64).collect();
        let c = x0 / l;
        let x: Vec<f64> = xi
            .iter()
            .map(|&t| {
                l * (t - 0.9 / (2.0 * std::f64::consts::PI)
                    * (2.0 * std::f64::consts::PI * (t - c)).sin())
            })
            .map(|v| v.rem_euclid(l))
            .collect();
        let mut x = x;
        x.sort_by(f64::total_cmp);
        let u: Vec<f64> = x
            .iter()
            .map(|&xi| {
                let d = (xi - x0 + l / 2.0).rem_euclid(l) - l / 2.0;
                1.0 + 5.0 * (-d * d / (2.0 * s * s)).exp()
            })
            .collect();
        let p = peak_on_nodes(&u, &x, Some(l)).expect("peak");
        assert!((p.x - x0).abs() < 1e-3, "{p:?}");
        // the mean is the integral over the period: 1 + 5 s √(2π) / L
        let mean = 1.0 + 5.0 * s * (2.0 * std::f64::consts::PI).sqrt() / l;
        assert!((p.mean - mean).abs() < 1e-4, "{} vs {mean}", p.mean);
        let half = 0.5 * (6.0 + mean);
        let want = 2.0 * s * (2.0 * (5.0 / (half - 1.0)).ln()).sqrt();
        assert!(
            (p.width - want).abs() < 2e-3 * want,
            "{} vs {want}",
            p.width
        );
        // the spacing there is the gathered one
        let h = spacing_at(&x, p.index, Some(l));
        assert!(h < 0.05, "{h}");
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

/// The peak of a field on a periodic plane (row-major `ny × nx` on the axes `xs`, `ys`): the
/// largest deviation from the mean (of either sign, as [`extreme_peak`]), its position refined
/// by the quadratic through its neighbours, and its full widths at half maximum along the
/// principal axes of its curvature, measured by walking the bilinear interpolant in both
/// directions of each axis (periodically; a width is `NaN` if the profile does not fall to
/// half maximum within half the box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanePeak {
    /// the peak; its `x` is the refined x position and its `width` the narrower principal width
    pub peak: Peak,
    /// refined y position
    pub y: f64,
    /// principal widths, narrower first
    pub widths: [f64; 2],
    /// angle of the narrower axis from the x axis, in radians (−π/2, π/2]
    pub angle: f64,
}

/// The point of a field that stands furthest from its mean (of either sign), as
/// `(index, mean, sign)`: `sign · u` has its maximum there.
pub(crate) fn furthest_from_mean(u: &[f64]) -> Option<(usize, f64, f64)> {
    let mean = u.iter().sum::<f64>() / u.len() as f64;
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    // work on the deviation that stands furthest from the mean, as a maximum
    let sign = if mean - lo > hi - mean { -1.0 } else { 1.0 };
    let (index, _) = u
        .iter()
        .map(|v| sign * v)
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    Some((index, mean, sign))
}

/// The distance at which a profile `value(s)` that starts at `top` (s = 0) first falls to
/// `half`, walked in steps of `step` and interpolated linearly within the last; `None` if it
/// does not within `reach`.
pub(crate) fn half_max_distance(
    value: impl Fn(f64) -> f64,
    top: f64,
    half: f64,
    step: f64,
    reach: f64,
) -> Option<f64> {
    let mut prev = top;
    let mut s = 0.0;
    while s < reach {
        let v = value(s + step);
        if v <= half {
            let frac = if prev > v {
                (prev - half) / (prev - v)
            } else {
                1.0
            };
            return Some(s + frac * step);
        }
        prev = v;
        s += step;
    }
    None
}

/// See [`PlanePeak`].
pub fn plane_peak(u: &[f64], xs: &[f64], ys: &[f64]) -> Option<PlanePeak> {
    let (nx, ny) = (xs.len(), ys.len());
    if nx < 3 || ny < 3 || u.len() != nx * ny {
        return None;
    }
    let (dx, dy) = (xs[1] - xs[0], ys[1] - ys[0]);
    let (lx, ly) = (dx * nx as f64, dy * ny as f64);
    let (index, mean, sign) = furthest_from_mean(u)?;
    let at = |i: isize, j: isize| -> f64 {
        let (i, j) = (
            i.rem_euclid(nx as isize) as usize,
            j.rem_euclid(ny as isize) as usize,
        );
        sign * u[j * nx + i]
    };
    let (i, j) = ((index % nx) as isize, (index / nx) as isize);
    let c = at(i, j);
    if !c.is_finite() {
        return None;
    }
    let m = sign * mean;
    // gradient and Hessian by central differences of ln(u − ū) (exact for a Gaussian peak),
    // or of u itself where a neighbour is not above the mean
    let log_ok = (-1..=1).all(|a| (-1..=1).all(|b| at(i + a, j + b) > m));
    let g = |a: isize, b: isize| {
        let v = at(i + a, j + b);
        if log_ok {
            (v - m).ln()
        } else {
            v
        }
    };
    let g0 = g(0, 0);
    let gx = (g(1, 0) - g(-1, 0)) / (2.0 * dx);
    let gy = (g(0, 1) - g(0, -1)) / (2.0 * dy);
    let hxx = (g(1, 0) - 2.0 * g0 + g(-1, 0)) / (dx * dx);
    let hyy = (g(0, 1) - 2.0 * g0 + g(0, -1)) / (dy * dy);
    let hxy = (g(1, 1) - g(1, -1) - g(-1, 1) + g(-1, -1)) / (4.0 * dx * dy);
    let det = hxx * hyy - hxy * hxy;
    // the refined maximum −H⁻¹g, when H is negative definite, within a cell (on a tilted
    // peak the highest grid point need not be the one nearest the maximum)
    let (ox, oy) = if hxx < 0.0 && det > 0.0 {
        (
            (-(hyy * gx - hxy * gy) / det).clamp(-dx, dx),
            (-(-hxy * gx + hxx * gy) / det).clamp(-dy, dy),
        )
    } else {
        (0.0, 0.0)
    };
    let (x0, y0) = (xs[i as usize] + ox, ys[j as usize] + oy);
    // principal axes: the eigenvector of the most negative curvature is the narrow axis
    let angle = 0.5 * (2.0 * hxy).atan2(hxx - hyy);
    let (a1, a2) = (angle + std::f64::consts::FRAC_PI_2, angle);
    let curv =
        |a: f64| hxx * a.cos().powi(2) + 2.0 * hxy * a.sin() * a.cos() + hyy * a.sin().powi(2);
    let narrow = if curv(a1) < curv(a2) { a1 } else { a2 };
    let narrow = if narrow > std::f64::consts::FRAC_PI_2 {
        narrow - std::f64::consts::PI
    } else {
        narrow
    };
    // bilinear interpolation of the (signed) field at (x, y), periodic
    let value_at = |x: f64, y: f64| -> f64 {
        let (fx, fy) = ((x - xs[0]) / dx, (y - ys[0]) / dy);
        let (i0, j0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - i0, fy - j0);
        let (i0, j0) = (i0 as isize, j0 as isize);
        (1.0 - tx) * (1.0 - ty) * at(i0, j0)
            + tx * (1.0 - ty) * at(i0 + 1, j0)
            + (1.0 - tx) * ty * at(i0, j0 + 1)
            + tx * ty * at(i0 + 1, j0 + 1)
    };
    let top = value_at(x0, y0).max(c);
    let half = 0.5 * (top + m);
    let h = 0.25 * dx.min(dy);
    let reach = 0.5 * lx.min(ly);
    let walk = |a: f64, dir: f64| -> Option<f64> {
        let (ex, ey) = (dir * a.cos(), dir * a.sin());
        half_max_distance(|s| value_at(x0 + s * ex, y0 + s * ey), top, half, h, reach)
    };
    let width = |a: f64| match (walk(a, 1.0), walk(a, -1.0)) {
        (Some(l), Some(r)) => l + r,
        _ => f64::NAN,
    };
    let wide = narrow + std::f64::consts::FRAC_PI_2;
    let widths = [width(narrow), width(wide)];
    let wrap = |v: f64, l: f64, o: f64| o + (v - o).rem_euclid(l);
    Some(PlanePeak {
        peak: Peak {
            index,
            value: sign * c,
            x: wrap(x0, lx, xs[0]),
            width: widths[0],
            mean,
        },
        y: wrap(y0, ly, ys[0]),
        widths,
        angle: narrow,
    })
}

#[cfg(test)]
mod plane_tests {
    use super::*;

    /// An anisotropic Gaussian of height 5 on a mean of 1, centred at (x0, y0), rotated by
    /// `theta`, with standard deviations `s1` (narrow) and `s2`, on a periodic 64 × 48 grid.
    fn blob(x0: f64, y0: f64, s1: f64, s2: f64, theta: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (nx, ny, lx, ly) = (64, 48, 32.0, 24.0);
        let xs: Vec<f64> = (0..nx).map(|i| i as f64 * lx / nx as f64).collect();
        let ys: Vec<f64> = (0..ny).map(|j| j as f64 * ly / ny as f64).collect();
        let wrap = |d: f64, l: f64| d - l * (d / l).round();
        let mut u = vec![0.0; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let (dx, dy) = (wrap(xs[i] - x0, lx), wrap(ys[j] - y0, ly));
                let a = dx * theta.cos() + dy * theta.sin();
                let b = -dx * theta.sin() + dy * theta.cos();
                u[j * nx + i] =
                    1.0 + 5.0 * (-(a * a) / (2.0 * s1 * s1) - b * b / (2.0 * s2 * s2)).exp();
            }
        }
        (u, xs, ys)
    }

    #[test]
    fn a_peak_near_the_corner_is_found_with_its_principal_widths() {
        // centred a third of a cell off the grid, across the periodic corner of the box
        let (x0, y0, s1, s2, theta) = (31.7, 0.15, 0.8, 2.0, 0.4);
        let (u, xs, ys) = blob(x0, y0, s1, s2, theta);
        let p = plane_peak(&u, &xs, &ys).expect("peak");
        let fwhm = |s: f64| 2.0 * (2.0 * 2f64.ln()).sqrt() * s;
        assert!((p.peak.x - x0).abs() < 0.05, "x0 {}", p.peak.x);
        assert!((p.y - y0).abs() < 0.05, "y0 {}", p.y);
        assert!(
            (p.widths[0] - fwhm(s1)).abs() < 0.05 * fwhm(s1),
            "{:?}",
            p.widths
        );
        assert!(
            (p.widths[1] - fwhm(s2)).abs() < 0.05 * fwhm(s2),
            "{:?}",
            p.widths
        );
        assert!((p.angle - theta).abs() < 0.05, "angle {}", p.angle);
        assert_eq!(p.peak.width, p.widths[0]);
        // a downward spike is found as the extreme too
        let neg: Vec<f64> = u.iter().map(|v| 2.0 - v).collect();
        let q = plane_peak(&neg, &xs, &ys).expect("peak");
        let lowest = neg.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(q.peak.value, lowest, "the grid extreme, signed");
        assert!((q.peak.x - x0).abs() < 0.05 && (q.y - y0).abs() < 0.05);
    }
}
