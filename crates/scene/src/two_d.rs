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
    /// `shape = "ellipse"`, `center = [x, y]`, `size = [w, h]` (its axes along x and y)
    Ellipse {
        /// centre
        center: (f64, f64),
        /// width and height
        size: (f64, f64),
    },
    /// `shape = "polygon"`, `points = [[x, y], ...]` (at least three vertices, in order)
    Polygon {
        /// vertices
        points: Vec<(f64, f64)>,
    },
}

impl Cell {
    /// Signed distance from the cell's boundary (negative inside) of a point `(dx, dy)` from
    /// the centre (`x`, `y` absolute for a polygon): exact for the disk, the rectangle and the
    /// polygon, to first order off the boundary for the ellipse.
    fn distance(&self, (dx, dy): (f64, f64), (x, y): (f64, f64)) -> f64 {
        match self {
            Cell::Disk { radius, .. } => (dx * dx + dy * dy).sqrt() - radius,
            Cell::Rectangle { size, .. } => {
                let (qx, qy) = (dx.abs() - size.0 / 2.0, dy.abs() - size.1 / 2.0);
                let outside = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt();
                outside + qx.max(qy).min(0.0)
            }
            Cell::Ellipse { size, .. } => {
                let (a, b) = (size.0 / 2.0, size.1 / 2.0);
                let q = ((dx / a).powi(2) + (dy / b).powi(2)).sqrt();
                let grad = ((dx / (a * a)).powi(2) + (dy / (b * b)).powi(2)).sqrt();
                if grad * a.min(b) < 1e-12 {
                    -a.min(b)
                } else {
                    (q - 1.0) * q / grad
                }
            }
            Cell::Polygon { points } => {
                let mut d2 = f64::INFINITY;
                let mut inside = false;
                for i in 0..points.len() {
                    let (a, b) = (points[i], points[(i + 1) % points.len()]);
                    let (ex, ey) = (b.0 - a.0, b.1 - a.1);
                    let (wx, wy) = (x - a.0, y - a.1);
                    let t = ((wx * ex + wy * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
                    d2 = d2.min((wx - t * ex).powi(2) + (wy - t * ey).powi(2));
                    if (a.1 > y) != (b.1 > y) && x < a.0 + (y - a.1) * ex / ey {
                        inside = !inside;
                    }
                }
                if inside {
                    -d2.sqrt()
                } else {
                    d2.sqrt()
                }
            }
        }
    }

    /// The centre (a polygon's vertex mean).
    fn center(&self) -> (f64, f64) {
        match self {
            Cell::Disk { center, .. }
            | Cell::Rectangle { center, .. }
            | Cell::Ellipse { center, .. } => *center,
            Cell::Polygon { points } => {
                let n = points.len() as f64;
                (
                    points.iter().map(|p| p.0).sum::<f64>() / n,
                    points.iter().map(|p| p.1).sum::<f64>() / n,
                )
            }
        }
    }
}

/// What the cell's boundary is (`cell.boundary`).
#[derive(Debug, Clone, PartialEq)]
pub enum CellBoundary {
    /// `"mask"` (the default): a masked sheet, binding only inside the cell, the same elastomer
    /// outside, anchors as tethers in the sheet
    Mask,
    /// `"free"`: a traction-free boundary closed to the species (the diffuse-domain problem)
    Free(FreeSettings),
}

/// The diffuse-domain settings of a free cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeSettings {
    /// `cell.width`: the interface width w (ψ = ½(1 − tanh(2d/w)); default 4 grid cells)
    pub width: f64,
    /// `cell.residual`: the weight δ outside the cell (default 1e-2)
    pub residual: f64,
    /// `cell.tol`: the force balance's relative residual (default 1e-8)
    pub tol: f64,
    /// `cell.max_iter`: its most iterations per solve (default 2000)
    pub max_iter: usize,
}

/// The smallest `cell.residual` a free cell takes (below it the force balance stalls).
pub const MIN_RESIDUAL: f64 = 1e-6;

/// Default `cell.residual` of a free cell.
pub const FREE_RESIDUAL: f64 = 1e-2;
/// Default anchor stiffness `anchors[i].kappa` of a free cell.
pub const FREE_KAPPA: f64 = 200.0;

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
    /// friction (force −Γ v on the spot; free cells only, default 0: a large friction slows
    /// the force balance's solver, ~300 iterations at Γ = 1e3 against ~30 without)
    pub friction: f64,
    /// the width of the spot's edge, ½(1 − tanh(2(r − a)/width)) (free cells only; `None`:
    /// the cell's interface width). Fixing it keeps the anchors the same while the cell's
    /// width is varied.
    pub width: Option<f64>,
}

/// One Fourier mode of a 2D or 3D initial condition: `{ field, n = [nx, ny(, nz)], amp, phase }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode2d {
    /// field
    pub field: String,
    /// wave numbers along x, y (and z in a box)
    pub n: Vec<i64>,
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
    /// `cell.boundary`
    pub boundary: CellBoundary,
    /// `cell.edge`: width of the smooth edge of the mask and the anchor spots (default 2 grid cells)
    pub edge: f64,
    /// `[[anchors]]`
    pub anchors: Vec<Anchor>,
    /// `initial.modes` with `n = [nx, ny(, nz)]` (when `initial.kind = "modes"`)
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
        notes: &mut Vec<String>,
    ) -> Result<TwoD, SceneError> {
        let (l, n) = (domain.lengths(), domain.counts());
        let h = (l[0] / n[0] as f64).max(l[1] / n[1] as f64);
        let mut boundary = CellBoundary::Mask;
        let (cell, edge) = match cell {
            None => (None, 2.0 * h),
            Some(c) => {
                let center = match c.center {
                    Some(v) => pair(v, "cell.center")?,
                    None => (l[0] / 2.0, l[1] / 2.0),
                };
                let edge = positive(c.edge.unwrap_or(2.0 * h), "cell.edge")?;
                let size = |shape: &str| -> Result<(f64, f64), SceneError> {
                    let size = c.size.ok_or_else(|| {
                        SceneError::invalid(
                            "cell.size",
                            format!("required for shape = \"{shape}\", missing ([w, h])"),
                        )
                    })?;
                    let size = pair(size, "cell.size")?;
                    positive(size.0, "cell.size")?;
                    positive(size.1, "cell.size")?;
                    Ok(size)
                };
                const SHAPES: [&str; 4] = ["disk", "rectangle", "ellipse", "polygon"];
                let cell = match c.shape.as_deref().unwrap_or("disk") {
                    "disk" => Cell::Disk {
                        center,
                        radius: positive(req_f64("cell.radius", c.radius)?, "cell.radius")?,
                    },
                    "rectangle" => Cell::Rectangle {
                        center,
                        size: size("rectangle")?,
                    },
                    "ellipse" => Cell::Ellipse {
                        center,
                        size: size("ellipse")?,
                    },
                    "polygon" => {
                        let pts = c.points.clone().ok_or_else(|| {
                            SceneError::invalid(
                                "cell.points",
                                "required for shape = \"polygon\", missing ([[x, y], ...])",
                            )
                        })?;
                        if pts.len() < 3 {
                            return Err(SceneError::invalid(
                                "cell.points",
                                format!("{} points: a polygon needs at least 3", pts.len()),
                            ));
                        }
                        let points = pts
                            .into_iter()
                            .map(|p| pair(p, "cell.points"))
                            .collect::<Result<Vec<_>, _>>()?;
                        Cell::Polygon { points }
                    }
                    other => {
                        return Err(SceneError::invalid(
                            "cell.shape",
                            format!(
                                "\"{other}\": unknown (known: {}){}",
                                SHAPES.join(", "),
                                crate::did_you_mean(other, &SHAPES)
                            ),
                        ))
                    }
                };
                match c.boundary.as_deref().unwrap_or("mask") {
                    "mask" => {
                        for (key, set) in [
                            ("cell.width", c.width.is_some()),
                            ("cell.residual", c.residual.is_some()),
                            ("cell.tol", c.tol.is_some()),
                            ("cell.max_iter", c.max_iter.is_some()),
                        ] {
                            if set {
                                return Err(SceneError::invalid(
                                    key,
                                    "only with cell.boundary = \"free\"",
                                ));
                            }
                        }
                        if matches!(cell, Cell::Ellipse { .. } | Cell::Polygon { .. }) {
                            return Err(SceneError::invalid(
                                "cell.shape",
                                "ellipse and polygon cells need cell.boundary = \"free\"",
                            ));
                        }
                    }
                    "free" => {
                        let width = positive(c.width.unwrap_or(4.0 * h), "cell.width")?;
                        if width < h {
                            return Err(SceneError::invalid(
                                "cell.width",
                                format!(
                                    "{}: below the grid spacing {} the interface is not resolved (must be at least one grid cell; the default is 4)",
                                    stresslet_model::show(width),
                                    stresslet_model::show(h)
                                ),
                            ));
                        }
                        if width < 2.0 * h {
                            notes.push(format!(
                                "cell.width = {} spans fewer than 2 grid cells ({}): the interface is barely resolved (the default is 4 cells)",
                                stresslet_model::show(width),
                                stresslet_model::show(h)
                            ));
                        }
                        let residual = c.residual.unwrap_or(FREE_RESIDUAL);
                        if !(MIN_RESIDUAL..=1.0).contains(&residual) {
                            return Err(SceneError::invalid(
                                "cell.residual",
                                format!(
                                    "{}: must be in [1e-6, 1] (the force balance's conditioning grows as 1/δ: below 1e-6 its conjugate gradients stall, at 0 steps/s, while the error δ costs is first order and already below the interface's at the default 1e-2)",
                                    stresslet_model::show(residual)
                                ),
                            ));
                        }
                        if residual < 1e-3 {
                            notes.push(format!(
                                "cell.residual = {}: each step's force balance takes more iterations as δ falls (δ = 1e-4 ran about 6× slower than the default 1e-2 on cell_free_disk), for an error first order in δ",
                                stresslet_model::show(residual)
                            ));
                        }
                        let tol = c.tol.unwrap_or(1e-8);
                        if !(tol > 0.0 && tol < 1.0) {
                            return Err(SceneError::invalid(
                                "cell.tol",
                                format!("{tol}: must be in (0, 1)"),
                            ));
                        }
                        let max_iter = match c.max_iter {
                            None => 2000,
                            Some(v) if v >= 1 => v as usize,
                            Some(v) => {
                                return Err(SceneError::invalid(
                                    "cell.max_iter",
                                    format!("{v}: must be at least 1"),
                                ))
                            }
                        };
                        boundary = CellBoundary::Free(FreeSettings {
                            width,
                            residual,
                            tol,
                            max_iter,
                        });
                    }
                    other => {
                        return Err(SceneError::invalid(
                            "cell.boundary",
                            format!(
                                "\"{other}\": unknown (known: mask, free){}",
                                crate::did_you_mean(other, &["mask", "free"])
                            ),
                        ))
                    }
                }
                if c.points.is_some() && !matches!(cell, Cell::Polygon { .. }) {
                    return Err(SceneError::invalid(
                        "cell.points",
                        "only with shape = \"polygon\"",
                    ));
                }
                (Some(cell), edge)
            }
        };
        let free = matches!(boundary, CellBoundary::Free(_));
        let mut spots = vec![];
        for (i, a) in anchors.unwrap_or_default().into_iter().enumerate() {
            let key = |k: &str| format!("anchors[{i}].{k}");
            let kappa = match (a.kappa, free) {
                (None, true) => FREE_KAPPA,
                (k, _) => positive(req_f64(&key("kappa"), k)?, &key("kappa"))?,
            };
            let friction = match (a.friction, free) {
                (None, _) => 0.0,
                (Some(_), false) => {
                    return Err(SceneError::invalid(
                        key("friction"),
                        "only with cell.boundary = \"free\"",
                    ))
                }
                (Some(v), true) if v.is_finite() && v >= 0.0 => v,
                (Some(v), true) => {
                    return Err(SceneError::invalid(
                        key("friction"),
                        format!("{v}: must be finite and >= 0"),
                    ))
                }
            };
            let width = match (a.width, free) {
                (None, _) => None,
                (Some(_), false) => {
                    return Err(SceneError::invalid(
                        key("width"),
                        "only with cell.boundary = \"free\"",
                    ))
                }
                (Some(v), true) => Some(positive(v, &key("width"))?),
            };
            let (x, y) = (req_f64(&key("x"), a.x)?, req_f64(&key("y"), a.y)?);
            for (k, v, len) in [("x", x, l[0]), ("y", y, l[1])] {
                if !(0.0..len).contains(&v) {
                    return Err(SceneError::invalid(
                        key(k),
                        format!(
                            "{}: must lie in the box, [0, {}) (an anchor beyond it would act at its periodic image)",
                            stresslet_model::show(v),
                            stresslet_model::show(len)
                        ),
                    ));
                }
            }
            spots.push(Anchor {
                x,
                y,
                radius: positive(req_f64(&key("radius"), a.radius)?, &key("radius"))?,
                kappa,
                friction,
                width,
            });
        }
        if free && !spots.is_empty() && cell.is_none() {
            return Err(SceneError::invalid("cell", "required, missing"));
        }
        let td = TwoD {
            mu,
            eta_s,
            cell,
            boundary,
            edge,
            anchors: spots,
            modes: None,
        };
        if let CellBoundary::Free(f) = td.boundary {
            td.check_inside(domain, f.width)?;
        }
        td.check_anchors(domain, notes)?;
        Ok(td)
    }

    /// What cannot work is refused, what is merely odd is noted: a free cell thinner than its
    /// own interface (no point of it is inside, ψ ≥ ½(1 + tanh 2) ≈ 0.98: a disk whose radius
    /// is below the interface width); an anchor outside the cell (it tethers the soft exterior)
    /// or wider than a quarter of the box (it tethers most of the cell).
    fn check_anchors(&self, domain: &Domain, notes: &mut Vec<String>) -> Result<(), SceneError> {
        let grid = Grid::nodes(*domain);
        let psi = self.indicator(&grid);
        if let (Some(psi), CellBoundary::Free(f)) = (&psi, &self.boundary) {
            let top = psi.iter().copied().fold(0.0, f64::max);
            if top < 0.5 * (1.0 + 2f64.tanh()) {
                return Err(SceneError::invalid(
                    "cell",
                    format!(
                        "the cell is thinner than its interface (cell.width = {}): no grid point lies a width inside it (the largest indicator is {top:.3}); make the cell larger or cell.width smaller",
                        stresslet_model::show(f.width)
                    ),
                ));
            }
        }
        let l = domain.lengths();
        let (xs, ys) = (grid.axis(0), grid.axis(1));
        for (i, a) in self.anchors.iter().enumerate() {
            if a.radius > 0.25 * l[0].min(l[1]) {
                notes.push(format!(
                    "anchors[{i}].radius = {}: wider than a quarter of the box, the spot tethers most of the sheet",
                    stresslet_model::show(a.radius)
                ));
            }
            let inside = match (&psi, &self.cell) {
                (Some(psi), _) => {
                    // the indicator at the grid point nearest the anchor
                    let near = |axis: &[f64], v: f64| {
                        let h = axis.get(1).copied().unwrap_or(1.0) - axis[0];
                        ((v / h).round() as usize).min(axis.len() - 1)
                    };
                    psi[near(ys, a.y) * xs.len() + near(xs, a.x)] >= 0.5
                }
                (None, Some(cell)) => {
                    let c = cell.center();
                    cell.distance((a.x - c.0, a.y - c.1), (a.x, a.y)) <= 0.0
                }
                (None, None) => true,
            };
            if !inside {
                notes.push(format!(
                    "anchors[{i}] at ({}, {}) lies outside the cell: it tethers the soft material around it, not the cell",
                    stresslet_model::show(a.x),
                    stresslet_model::show(a.y)
                ));
            }
        }
        Ok(())
    }

    /// A free cell and its interface (two widths beyond the boundary) must lie inside the box:
    /// the indicator is below 1e-3 on the box's periodic seams (x = 0 and y = 0).
    fn check_inside(&self, domain: &Domain, width: f64) -> Result<(), SceneError> {
        let Some(psi) = self.indicator(&Grid::nodes(*domain)) else {
            return Ok(());
        };
        let n = domain.counts();
        let nx = n[0];
        // the periodic seams x = 0 and y = 0 (the first column and row)
        let edge = (0..nx).chain((0..n[1]).map(|i| i * nx));
        let worst = edge.map(|q| psi[q]).fold(0.0, f64::max);
        if worst > 1e-3 {
            return Err(SceneError::invalid(
                "cell",
                format!(
                    "the cell's indicator is {worst:.3} on the box's edge: a free cell and its interface (width {width}) must lie inside the box"
                ),
            ));
        }
        Ok(())
    }

    /// The free cell's indicator ψ = ½(1 − tanh(2d/w)) on the plane `grid` (d the signed
    /// distance from the boundary, w `cell.width`), or `None` unless the boundary is free.
    pub fn indicator(&self, grid: &Grid) -> Option<Vec<f64>> {
        let (Some(cell), CellBoundary::Free(f)) = (self.cell.as_ref(), &self.boundary) else {
            return None;
        };
        let (xs, ys) = (grid.axis(0), grid.axis(1));
        let c = cell.center();
        Some(
            (0..grid.len())
                .map(|i| {
                    let (x, y) = (xs[i % xs.len()], ys[i / xs.len()]);
                    let d = cell.distance((x - c.0, y - c.1), (x, y));
                    0.5 * (1.0 - (2.0 * d / f.width).tanh())
                })
                .collect(),
        )
    }

    /// A free cell's anchors on the plane `grid`: each spot's profile ½(1 − tanh(2(r − a)/w))
    /// (a its radius, w the anchor's `width`, by default the interface width), its tether
    /// stiffness and friction. Empty unless the boundary is free.
    pub fn anchor_spots(&self, grid: &Grid) -> Vec<(Vec<f64>, f64, f64)> {
        let CellBoundary::Free(f) = &self.boundary else {
            return vec![];
        };
        let delta = Self::deltas(grid);
        self.anchors
            .iter()
            .map(|a| {
                let profile = (0..grid.len())
                    .map(|i| {
                        let (dx, dy) = delta(i, a.x, a.y);
                        let d = (dx * dx + dy * dy).sqrt() - a.radius;
                        0.5 * (1.0 - (2.0 * d / a.width.unwrap_or(f.width)).tanh())
                    })
                    .collect();
                (profile, a.kappa, a.friction)
            })
            .collect()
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
        if self.boundary != CellBoundary::Mask {
            return None;
        }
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
                    // refused with a masked sheet when the scene is read
                    Cell::Ellipse { .. } | Cell::Polygon { .. } => 1.0,
                })
                .collect(),
        )
    }

    /// The tether stiffness κ(x) on the plane `grid` (smooth spots), or `None` without anchors.
    pub fn kappa(&self, grid: &Grid) -> Option<Vec<f64>> {
        if self.anchors.is_empty() || self.boundary != CellBoundary::Mask {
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
