//! `dim = 2` scenes (model M5): μ and η_s, the cell mask and the anchors on the scene's plane.

use crate::raw::{req_f64, RawAnchor, RawCell};
use crate::SceneError;
use stresslet_model::{Domain, Grid};

/// The cell inside which stresslets bind (`[cell]`), with a smooth edge.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// `shape = "disk"`, `center = [x, y]`, `radius`
    Disk {
        /// centre
        center: (f64, f64),
        /// radius
        radius: f64,
    },
    /// `shape = "rectangle"`, `center = [x, y]`, `size = [w, h]`
    Rectangle {
        /// centre
        center: (f64, f64),
        /// width and height
        size: (f64, f64),
    },
}

/// An anchor spot (focal adhesion) tethering the mesh: `[[anchors]]` with `x`, `y`, `radius`,
/// `kappa` (tether stiffness, force −κ u).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    /// x
    pub x: f64,
    /// y
    pub y: f64,
    /// radius of the spot
    pub radius: f64,
    /// tether stiffness
    pub kappa: f64,
}

/// One Fourier mode of a 2D initial condition: `{ field, n = [nx, ny], amp, phase }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode2d {
    /// field
    pub field: String,
    /// wave numbers along x and y
    pub n: (i64, i64),
    /// amplitude
    pub amp: f64,
    /// phase
    pub phase: f64,
}

/// The 2D physics of a scene (its plane is the scene's `domain`).
#[derive(Debug, Clone, PartialEq)]
pub struct TwoD {
    /// `params.mu` (shear modulus)
    pub mu: f64,
    /// `params.eta_s` (shear viscosity)
    pub eta_s: f64,
    /// `[cell]`
    pub cell: Option<Cell>,
    /// `cell.edge`: width of the smooth edge of the mask and the anchor spots (default 2 grid cells)
    pub edge: f64,
    /// `[[anchors]]`
    pub anchors: Vec<Anchor>,
    /// `initial.modes` with `n = [nx, ny]` (when `initial.kind = "modes"`)
    pub modes: Option<Vec<Mode2d>>,
}

fn positive(v: f64, key: &str) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(key, format!("{v}: must be > 0")))
    }
}

fn pair(v: [f64; 2], key: &str) -> Result<(f64, f64), SceneError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok((v[0], v[1]))
    } else {
        Err(SceneError::invalid(
            key,
            format!("{v:?}: expected [x, y] (two finite numbers)"),
        ))
    }
}

impl TwoD {
    /// The 2D physics of a scene on the plane `domain`: μ and η_s, `[cell]` and `[[anchors]]`
    /// (2D initial modes are added by the initial-condition reader).
    pub(crate) fn from_raw(
        cell: Option<RawCell>,
        anchors: Option<Vec<RawAnchor>>,
        domain: &Domain,
        mu: f64,
        eta_s: f64,
    ) -> Result<TwoD, SceneError> {
        let (l, n) = (domain.lengths(), domain.counts());
        let h = (l[0] / n[0] as f64).max(l[1] / n[1] as f64);
        let (cell, edge) = match cell {
            None => (None, 2.0 * h),
            Some(c) => {
                let center = match c.center {
                    Some(v) => pair(v, "cell.center")?,
                    None => (l[0] / 2.0, l[1] / 2.0),
                };
                let edge = positive(c.edge.unwrap_or(2.0 * h), "cell.edge")?;
                let cell = match c.shape.as_deref().unwrap_or("disk") {
                    "disk" => Cell::Disk {
                        center,
                        radius: positive(req_f64("cell.radius", c.radius)?, "cell.radius")?,
                    },
                    "rectangle" => {
                        let size = c.size.ok_or_else(|| {
                            SceneError::invalid("cell.size", "required, missing ([w, h])")
                        })?;
                        let size = pair(size, "cell.size")?;
                        positive(size.0, "cell.size")?;
                        positive(size.1, "cell.size")?;
                        Cell::Rectangle { center, size }
                    }
                    other => {
                        return Err(SceneError::invalid(
                            "cell.shape",
                            format!(
                                "\"{other}\": unknown (known: disk, rectangle){}",
                                crate::did_you_mean(other, &["disk", "rectangle"])
                            ),
                        ))
                    }
                };
                (Some(cell), edge)
            }
        };
        let mut spots = vec![];
        for (i, a) in anchors.unwrap_or_default().into_iter().enumerate() {
            let key = |k: &str| format!("anchors[{i}].{k}");
            spots.push(Anchor {
                x: req_f64(&key("x"), a.x)?,
                y: req_f64(&key("y"), a.y)?,
                radius: positive(req_f64(&key("radius"), a.radius)?, &key("radius"))?,
                kappa: positive(req_f64(&key("kappa"), a.kappa)?, &key("kappa"))?,
            });
        }
        Ok(TwoD {
            mu,
            eta_s,
            cell,
            edge,
            anchors: spots,
            modes: None,
        })
    }

    /// For each point of the plane `grid` (row-major), its periodic distance components
    /// `(dx, dy)` from `(x0, y0)`, as a function of the point index.
    fn deltas(grid: &Grid) -> impl Fn(usize, f64, f64) -> (f64, f64) + '_ {
        let (xs, ys) = (grid.axis(0), grid.axis(1));
        let l = grid.domain().lengths();
        let (lx, ly) = (l[0], l[1]);
        let wrap = |d: f64, l: f64| d - l * (d / l).round();
        move |i, x0, y0| {
            let (x, y) = (xs[i % xs.len()], ys[i / xs.len()]);
            (wrap(x - x0, lx), wrap(y - y0, ly))
        }
    }

    /// The cell mask m ∈ [0, 1] on the plane `grid`, or `None` without a cell.
    pub fn mask(&self, grid: &Grid) -> Option<Vec<f64>> {
        let cell = self.cell.as_ref()?;
        let step = |d: f64| 0.5 * (1.0 - (d / self.edge).tanh());
        let delta = Self::deltas(grid);
        Some(
            (0..grid.len())
                .map(|i| match *cell {
                    Cell::Disk { center, radius } => {
                        let (dx, dy) = delta(i, center.0, center.1);
                        step((dx * dx + dy * dy).sqrt() - radius)
                    }
                    Cell::Rectangle { center, size } => {
                        let (dx, dy) = delta(i, center.0, center.1);
                        step(dx.abs() - size.0 / 2.0) * step(dy.abs() - size.1 / 2.0)
                    }
                })
                .collect(),
        )
    }

    /// The tether stiffness κ(x) on the plane `grid` (smooth spots), or `None` without anchors.
    pub fn kappa(&self, grid: &Grid) -> Option<Vec<f64>> {
        if self.anchors.is_empty() {
            return None;
        }
        let delta = Self::deltas(grid);
        Some(
            (0..grid.len())
                .map(|i| {
                    self.anchors
                        .iter()
                        .map(|a| {
                            let (dx, dy) = delta(i, a.x, a.y);
                            a.kappa
                                * 0.5
                                * (1.0
                                    - (((dx * dx + dy * dy).sqrt() - a.radius) / self.edge).tanh())
                        })
                        .sum()
                })
                .collect(),
        )
    }
}
