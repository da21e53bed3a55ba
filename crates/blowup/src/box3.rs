//! Peaks and structures of a field in a periodic 3D box (row-major nz × ny × nx, x fastest):
//! the peak with its refined position (x0, y0, z0) and principal widths, for the blow-up
//! detector; and the classifier that labels the concentrated structures of a snapshot as
//! sheets, lines or punctae from the curvature at their maxima.

use crate::profile::Peak;

/// Eigenvalues (ascending) and unit eigenvectors (`vectors[i]` belongs to `values[i]`) of a
/// symmetric 3 × 3 matrix, by cyclic Jacobi rotations (to round-off in a few sweeps).
pub fn sym3_eigen(m: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = (0..3).map(|i| a[i][i].powi(2)).sum::<f64>() + off;
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J with the rotation J in the (p, q) plane
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let values = order.map(|i| a[i][i]);
    // the columns of v are the eigenvectors
    let vectors = order.map(|i| [v[0][i], v[1][i], v[2][i]]);
    (values, vectors)
}

/// A field on a periodic box: values row-major (z slowest) and the three uniform axes.
#[derive(Debug, Clone, Copy)]
pub struct BoxField<'a> {
    /// values, `nz × ny × nx`
    pub u: &'a [f64],
    /// x, y, z axes
    pub axes: [&'a [f64]; 3],
}

impl BoxField<'_> {
    fn n(&self) -> [usize; 3] {
        self.axes.map(<[f64]>::len)
    }

    fn h(&self) -> [f64; 3] {
        self.axes.map(|a| a[1] - a[0])
    }

    fn at(&self, i: isize, j: isize, k: isize) -> f64 {
        let [nx, ny, nz] = self.n();
        let (i, j, k) = (
            i.rem_euclid(nx as isize) as usize,
            j.rem_euclid(ny as isize) as usize,
            k.rem_euclid(nz as isize) as usize,
        );
        self.u[(k * ny + j) * nx + i]
    }

    /// Grid indices of flat index `q`.
    fn ijk(&self, q: usize) -> [isize; 3] {
        let [nx, ny, _] = self.n();
        [
            (q % nx) as isize,
            ((q / nx) % ny) as isize,
            (q / (nx * ny)) as isize,
        ]
    }

    /// Gradient and Hessian of `g(value)` at grid point `p` by central differences.
    fn derivatives(&self, p: [isize; 3], g: &dyn Fn(f64) -> f64) -> ([f64; 3], [[f64; 3]; 3]) {
        let h = self.h();
        let e = |a: usize| {
            let mut d = [0isize; 3];
            d[a] = 1;
            d
        };
        let val = |d: [isize; 3]| g(self.at(p[0] + d[0], p[1] + d[1], p[2] + d[2]));
        let add = |a: [isize; 3], b: [isize; 3], s: isize| {
            [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
        };
        let g0 = val([0, 0, 0]);
        let mut grad = [0.0; 3];
        let mut hess = [[0.0; 3]; 3];
        for a in 0..3 {
            let (up, dn) = (val(e(a)), val(add([0; 3], e(a), -1)));
            grad[a] = (up - dn) / (2.0 * h[a]);
            hess[a][a] = (up - 2.0 * g0 + dn) / (h[a] * h[a]);
            for b in a + 1..3 {
                let pp = val(add(e(a), e(b), 1));
                let pm = val(add(e(a), e(b), -1));
                let mp = val(add(add([0; 3], e(a), -1), e(b), 1));
                let mm = val(add(add([0; 3], e(a), -1), e(b), -1));
                let v = (pp - pm - mp + mm) / (4.0 * h[a] * h[b]);
                hess[a][b] = v;
                hess[b][a] = v;
            }
        }
        (grad, hess)
    }

    /// Trilinear interpolation at (x, y, z), periodic.
    fn value_at(&self, p: [f64; 3]) -> f64 {
        let h = self.h();
        let f: [f64; 3] = std::array::from_fn(|a| (p[a] - self.axes[a][0]) / h[a]);
        let i0 = f.map(f64::floor);
        let t: [f64; 3] = std::array::from_fn(|a| f[a] - i0[a]);
        let i0 = i0.map(|v| v as isize);
        let mut s = 0.0;
        for corner in 0..8 {
            let d = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
            let w: f64 = (0..3)
                .map(|a| if d[a] == 1 { t[a] } else { 1.0 - t[a] })
                .product();
            s += w * self.at(
                i0[0] + d[0] as isize,
                i0[1] + d[1] as isize,
                i0[2] + d[2] as isize,
            );
        }
        s
    }
}

/// The peak of a field in a periodic box: the largest deviation from the mean (of either
/// sign), its position refined by the quadratic through its neighbours, and its full widths at
/// half maximum along the principal axes of its curvature (narrowest first; `NaN` where the
/// profile does not fall to half maximum within half the box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxPeak {
    /// the peak; its `x` is the refined x position and its `width` the narrowest width
    pub peak: Peak,
    /// refined y position
    pub y: f64,
    /// refined z position
    pub z: f64,
    /// principal widths, narrowest first
    pub widths: [f64; 3],
    /// the principal axes (unit vectors), in the order of `widths`
    pub axes: [[f64; 3]; 3],
}

/// See [`BoxPeak`].
pub fn box_peak(field: BoxField<'_>) -> Option<BoxPeak> {
    let n = field.n();
    let u = field.u;
    if n.iter().any(|&m| m < 3) || u.len() != n.iter().product::<usize>() {
        return None;
    }
    let h = field.h();
    let l: [f64; 3] = std::array::from_fn(|a| h[a] * n[a] as f64);
    let (index, mean, sign) = crate::profile::furthest_from_mean(u)?;
    let p = field.ijk(index);
    let c = sign * u[index];
    if !c.is_finite() {
        return None;
    }
    let m = sign * mean;
    // ln(u − ū) is quadratic for a Gaussian peak: use it where every neighbour stands above
    // the mean, u itself otherwise
    let mut log_ok = true;
    for dk in -1..=1 {
        for dj in -1..=1 {
            for di in -1..=1 {
                log_ok &= sign * field.at(p[0] + di, p[1] + dj, p[2] + dk) > m;
            }
        }
    }
    let g = |v: f64| {
        if log_ok {
            (sign * v - m).ln()
        } else {
            sign * v
        }
    };
    let (grad, hess) = field.derivatives(p, &g);
    let (values, vectors) = sym3_eigen(hess);
    // the refined maximum −H⁻¹∇g when H is negative definite, within a cell
    let offset: [f64; 3] = if values[2] < 0.0 {
        let mut o = [0.0; 3];
        for (lam, e) in values.iter().zip(&vectors) {
            let along = (0..3).map(|a| e[a] * grad[a]).sum::<f64>() / lam;
            for a in 0..3 {
                o[a] -= along * e[a];
            }
        }
        std::array::from_fn(|a| o[a].clamp(-h[a], h[a]))
    } else {
        [0.0; 3]
    };
    let x0: [f64; 3] = std::array::from_fn(|a| field.axes[a][p[a] as usize] + offset[a]);
    let signed = |q: [f64; 3]| sign * field.value_at(q);
    let top = signed(x0).max(c);
    let half = 0.5 * (top + m);
    let step = 0.25 * h.iter().copied().fold(f64::INFINITY, f64::min);
    let reach = 0.5 * l.iter().copied().fold(f64::INFINITY, f64::min);
    let walk = |e: [f64; 3], dir: f64| -> Option<f64> {
        let along = |s: f64| signed(std::array::from_fn(|a| x0[a] + dir * s * e[a]));
        crate::profile::half_max_distance(along, top, half, step, reach)
    };
    // the most negative curvature is the narrowest axis
    let widths = vectors.map(|e| match (walk(e, 1.0), walk(e, -1.0)) {
        (Some(a), Some(b)) => a + b,
        _ => f64::NAN,
    });
    let wrap = |v: f64, a: usize| field.axes[a][0] + (v - field.axes[a][0]).rem_euclid(l[a]);
    Some(BoxPeak {
        peak: Peak {
            index,
            value: sign * c,
            x: wrap(x0[0], 0),
            width: widths[0],
            mean,
        },
        y: wrap(x0[1], 1),
        z: wrap(x0[2], 2),
        widths,
        axes: vectors,
    })
}

/// The kind of a concentrated structure: how many directions its peak is narrow in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Structure {
    /// narrow in one direction (one large negative curvature): a tension sheet
    Sheet,
    /// narrow in two: a tension line
    Line,
    /// narrow in all three: a punctum
    Punctum,
}

impl Structure {
    /// The kind from the curvature eigenvalues at a maximum (ascending, the first the most
    /// negative): an eigenvalue counts as large when it is negative and at least `ratio` times
    /// the most negative (a width at most 1/√ratio times the narrowest).
    pub fn from_curvatures(values: [f64; 3], ratio: f64) -> Option<Structure> {
        if values[0] >= 0.0 {
            return None;
        }
        let large = values
            .iter()
            .filter(|&&v| v < 0.0 && v <= ratio * values[0])
            .count();
        Some(match large {
            1 => Structure::Sheet,
            2 => Structure::Line,
            _ => Structure::Punctum,
        })
    }

    /// Its name in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Structure::Sheet => "sheet",
            Structure::Line => "line",
            Structure::Punctum => "punctum",
        }
    }
}

/// One concentrated structure of a snapshot: a connected region above the level, labelled by
/// the curvature at its highest point.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Found {
    /// its kind
    pub kind: Structure,
    /// its highest point (x, y, z)
    pub at: [f64; 3],
    /// the field's value there
    pub value: f64,
    /// the curvature eigenvalues of the field there, ascending
    pub curvatures: [f64; 3],
    /// its fraction of the box's volume
    pub volume_fraction: f64,
}

/// The concentrated structures of a snapshot: the connected regions (6-neighbour, periodic) of
/// the superlevel set u > ū + `level` (max u − ū), each labelled by the eigenvalues of the
/// Hessian of u at its highest point with [`Structure::from_curvatures`] (`ratio`). Regions
/// whose highest point is not a curvature maximum (a flat top) are left out.
pub fn structures(field: BoxField<'_>, level: f64, ratio: f64) -> Vec<Found> {
    let n = field.n();
    let u = field.u;
    let len: usize = n.iter().product();
    if n.iter().any(|&m| m < 3) || u.len() != len {
        return vec![];
    }
    let mean = u.iter().sum::<f64>() / len as f64;
    let top = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if top.partial_cmp(&mean) != Some(std::cmp::Ordering::Greater) {
        return vec![];
    }
    let cut = mean + level * (top - mean);
    let mut label = vec![usize::MAX; len];
    let mut found = vec![];
    let mut stack = vec![];
    for start in 0..len {
        if label[start] != usize::MAX || u[start] <= cut {
            continue;
        }
        // flood fill one region, tracking its highest point and size
        let id = found.len();
        label[start] = id;
        stack.push(start);
        let (mut size, mut best) = (0usize, start);
        while let Some(q) = stack.pop() {
            size += 1;
            if u[q] > u[best] {
                best = q;
            }
            let p = field.ijk(q);
            for a in 0..3 {
                for s in [-1isize, 1] {
                    let mut r = p;
                    r[a] += s;
                    let r: [usize; 3] =
                        std::array::from_fn(|b| r[b].rem_euclid(n[b] as isize) as usize);
                    let nb = (r[2] * n[1] + r[1]) * n[0] + r[0];
                    if label[nb] == usize::MAX && u[nb] > cut {
                        label[nb] = id;
                        stack.push(nb);
                    }
                }
            }
        }
        let p = field.ijk(best);
        let (_, hess) = field.derivatives(p, &|v| v);
        let (values, _) = sym3_eigen(hess);
        found.push(Structure::from_curvatures(values, ratio).map(|kind| Found {
            kind,
            at: std::array::from_fn(|a| field.axes[a][p[a] as usize]),
            value: u[best],
            curvatures: values,
            volume_fraction: size as f64 / len as f64,
        }));
    }
    found.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes(n: [usize; 3], l: [f64; 3]) -> [Vec<f64>; 3] {
        std::array::from_fn(|a| (0..n[a]).map(|i| i as f64 * l[a] / n[a] as f64).collect())
    }

    /// Σ of Gaussians of height `h` with standard deviations `s` along the rotated axes `r`
    /// (rows), centred at `c`, on a mean of 1.
    fn blobs(
        n: [usize; 3],
        l: [f64; 3],
        list: &[([f64; 3], [f64; 3], f64)],
        r: [[f64; 3]; 3],
    ) -> Vec<f64> {
        let ax = axes(n, l);
        let wrap = |d: f64, l: f64| d - l * (d / l).round();
        let mut u = vec![1.0; n.iter().product()];
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let p = [ax[0][i], ax[1][j], ax[2][k]];
                    for (c, s, h) in list {
                        let d: [f64; 3] = std::array::from_fn(|a| wrap(p[a] - c[a], l[a]));
                        let q: f64 = (0..3)
                            .map(|b| {
                                let along: f64 = (0..3).map(|a| r[b][a] * d[a]).sum();
                                (along / s[b]).powi(2)
                            })
                            .sum();
                        u[(k * n[1] + j) * n[0] + i] += h * (-0.5 * q).exp();
                    }
                }
            }
        }
        u
    }

    const ID: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let m = [[2.0, -1.0, 0.5], [-1.0, 3.0, 0.25], [0.5, 0.25, -4.0]];
        let (v, e) = sym3_eigen(m);
        assert!(v[0] <= v[1] && v[1] <= v[2]);
        for i in 0..3 {
            for a in 0..3 {
                let me: f64 = (0..3).map(|b| m[a][b] * e[i][b]).sum();
                assert!((me - v[i] * e[i][a]).abs() < 1e-13, "{i} {a}");
            }
            let norm: f64 = e[i].iter().map(|x| x * x).sum();
            assert!((norm - 1.0).abs() < 1e-13);
        }
        assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-13, "trace");
    }

    #[test]
    fn a_tilted_gaussian_peak_is_found_with_its_position_and_widths() {
        let (n, l) = ([48, 40, 44], [24.0, 20.0, 22.0]);
        let (c, s) = ([11.3, 7.7, 15.2], [0.8, 1.6, 2.4]);
        // axes rotated about z by 0.5 rad
        let (co, si) = (0.5f64.cos(), 0.5f64.sin());
        let r = [[co, si, 0.0], [-si, co, 0.0], [0.0, 0.0, 1.0]];
        let u = blobs(n, l, &[(c, s, 5.0)], r);
        let ax = axes(n, l);
        let f = BoxField {
            u: &u,
            axes: [&ax[0], &ax[1], &ax[2]],
        };
        let p = box_peak(f).expect("peak");
        // ln(u − ū) is not exactly quadratic (the background 1 is not the mean ū): within a
        // hundredth of a cell
        for (got, want) in [p.peak.x, p.y, p.z].into_iter().zip(c) {
            assert!((got - want).abs() < 5e-3, "{got} vs {want}");
        }
        // the full width at half the height above the mean ū along each principal axis,
        // narrowest first: 1 + 5 e^{−d²/2σ²} = (6 + ū)/2 at d = σ √(2 ln(10/(4 + ū)))
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        let k = 2.0 * (2.0 * (10.0 / (4.0 + mean)).ln()).sqrt();
        // (to 3 %: the trilinear interpolant walked at 1.6 points per σ on the narrow axis)
        for (w, sd) in p.widths.iter().zip(s) {
            assert!((w - k * sd).abs() < 0.03 * k * sd, "{w} vs {}", k * sd);
        }
        let dot: f64 = (0..3).map(|a| p.axes[0][a] * r[0][a]).sum();
        assert!(dot.abs() > 0.9999, "narrow axis {:?}", p.axes[0]);
        // the value is the grid's maximum
        let top = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(p.peak.value, top);
        assert!(top > 5.5 && top < 6.0);
    }

    #[test]
    fn sheets_lines_and_punctae_are_told_apart_and_counted() {
        let (n, l) = ([48, 48, 48], [24.0, 24.0, 24.0]);
        // a sheet (narrow in z only), a line along y (narrow in x and z), a punctum
        let list = [
            ([12.0, 12.0, 4.0], [20.0, 20.0, 0.8], 4.0),
            ([4.0, 12.0, 16.0], [0.9, 20.0, 0.9], 4.0),
            ([18.0, 4.0, 14.0], [1.0, 1.0, 1.0], 4.0),
        ];
        // the sheet and the line are long Gaussians: along their wide axes they stay above
        // half their height over most of the box
        let u = blobs(n, l, &list, ID);
        let ax = axes(n, l);
        let f = BoxField {
            u: &u,
            axes: [&ax[0], &ax[1], &ax[2]],
        };
        let found = structures(f, 0.5, 0.25);
        let kinds: Vec<Structure> = found.iter().map(|s| s.kind).collect();
        assert_eq!(found.len(), 3, "{found:?}");
        for want in [Structure::Sheet, Structure::Line, Structure::Punctum] {
            assert_eq!(kinds.iter().filter(|&&k| k == want).count(), 1, "{kinds:?}");
        }
        let frac = |k: Structure| {
            found
                .iter()
                .find(|s| s.kind == k)
                .map_or(0.0, |s| s.volume_fraction)
        };
        // the sheet fills more of the box than the line, the line more than the punctum
        assert!(frac(Structure::Sheet) > frac(Structure::Line));
        assert!(frac(Structure::Line) > frac(Structure::Punctum));
        // the punctum's region above half its height: a ball of radius √(2 ln 2)·σ, less
        // the mean's share
        assert!(frac(Structure::Punctum) > 0.0 && frac(Structure::Punctum) < 1e-3);
    }
}
