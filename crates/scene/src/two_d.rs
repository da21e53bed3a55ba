//! `dim = 2` scenes (model M5): the 2D domain, μ and η_s, the cell mask and the anchors.
//! The 2D keys are taken out of the table first; what remains is validated like a 1D scene.

use crate::section::Section;
use crate::SceneError;
use stresslet_model::{Domain, Grid};
use toml::{Table, Value};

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

fn pair(v: &Value, key: &str) -> Result<(f64, f64), SceneError> {
    let bad = || SceneError::invalid(key, format!("{v}: expected [x, y] (two finite numbers)"));
    let a = v.as_array().ok_or_else(bad)?;
    let num = |x: &Value| match x {
        Value::Float(f) if f.is_finite() => Ok(*f),
        Value::Integer(i) => Ok(*i as f64),
        _ => Err(bad()),
    };
    match a.as_slice() {
        [x, y] => Ok((num(x)?, num(y)?)),
        _ => Err(bad()),
    }
}

fn positive(v: f64, key: &str) -> Result<f64, SceneError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(key, format!("{v}: must be > 0")))
    }
}

impl TwoD {
    /// Takes the 2D keys and the plane out of `table` (leaving a table the rest of the parser
    /// reads as for a line); `None` for a 1D scene.
    pub(crate) fn extract(table: &mut Table) -> Result<Option<(TwoD, Domain)>, SceneError> {
        let dim = match table.remove("dim") {
            None => return Ok(None),
            Some(Value::Integer(1)) => return Ok(None),
            Some(Value::Integer(2)) => 2,
            Some(v) => return Err(SceneError::invalid("dim", format!("{v}: must be 1 or 2"))),
        };
        debug_assert_eq!(dim, 2);
        if table.get("model").and_then(Value::as_str) != Some("mixture") {
            return Err(SceneError::invalid(
                "model",
                "dim = 2 solves the mixture (M5): model must be \"mixture\"",
            ));
        }
        let domain = match table.remove("domain") {
            Some(Value::Table(t)) => Section::new("domain", t),
            None => Section::new("domain", Table::new()),
            Some(v) => {
                return Err(SceneError::invalid(
                    "domain",
                    format!("{v}: expected a table"),
                ))
            }
        };
        domain.check_keys(&["Lx", "Ly", "nx", "ny"])?;
        let lx = positive(domain.req_f64("Lx")?, "domain.Lx")?;
        let ly = positive(domain.req_f64("Ly")?, "domain.Ly")?;
        let (nx, ny) = (domain.req_usize("nx")?, domain.req_usize("ny")?);
        for (k, n, (lk, l)) in [
            ("domain.nx", nx, ("domain.Lx", lx)),
            ("domain.ny", ny, ("domain.Ly", ly)),
        ] {
            if n < 8 || n % 2 != 0 {
                return Err(SceneError::invalid(
                    k,
                    format!("{n}: must be even and >= 8"),
                ));
            }
            crate::check_wavenumbers(lk, l, n)?;
        }
        // every later size is a product of these: refuse what the address space cannot hold
        // (the memory check refuses what the machine cannot)
        if nx.checked_mul(ny).is_none_or(|p| p > 1 << 40) {
            return Err(SceneError::invalid(
                "domain.nx",
                format!("{nx} x domain.ny = {ny}: more than 2^40 grid points"),
            ));
        }
        let mut take_param = |k: &str| -> Result<f64, SceneError> {
            let p = table.get_mut("params").and_then(Value::as_table_mut);
            match p.and_then(|t| t.remove(k)) {
                None => Ok(0.0),
                Some(Value::Float(f)) if f.is_finite() && f >= 0.0 => Ok(f),
                Some(Value::Integer(i)) if i >= 0 => Ok(i as f64),
                Some(v) => Err(SceneError::invalid(
                    format!("params.{k}"),
                    format!("{v}: must be a finite number >= 0"),
                )),
            }
        };
        let mu = take_param("mu")?;
        let eta_s = take_param("eta_s")?;
        let h = (lx / nx as f64).max(ly / ny as f64);
        let (cell, edge) = match table.remove("cell") {
            None => (None, 2.0 * h),
            Some(Value::Table(t)) => {
                let s = Section::new("cell", t);
                s.check_keys(&["shape", "center", "radius", "size", "edge"])?;
                let center = match s.value("center") {
                    Some(v) => pair(v, "cell.center")?,
                    None => (lx / 2.0, ly / 2.0),
                };
                let edge = positive(s.opt_f64("edge")?.unwrap_or(2.0 * h), "cell.edge")?;
                let cell = match s.opt_str("shape")?.as_deref().unwrap_or("disk") {
                    "disk" => Cell::Disk {
                        center,
                        radius: positive(s.req_f64("radius")?, "cell.radius")?,
                    },
                    "rectangle" => {
                        let size = pair(
                            s.value("size").ok_or_else(|| {
                                SceneError::invalid("cell.size", "required, missing ([w, h])")
                            })?,
                            "cell.size",
                        )?;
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
            Some(v) => {
                return Err(SceneError::invalid(
                    "cell",
                    format!("{v}: expected a table"),
                ))
            }
        };
        let mut anchors = vec![];
        match table.remove("anchors") {
            None => {}
            Some(Value::Array(a)) => {
                for (i, v) in a.into_iter().enumerate() {
                    let key = format!("anchors[{i}]");
                    let Value::Table(t) = v else {
                        return Err(SceneError::invalid(
                            key,
                            "expected a table { x, y, radius, kappa }",
                        ));
                    };
                    let s = Section::new(&key, t);
                    s.check_keys(&["x", "y", "radius", "kappa"])?;
                    anchors.push(Anchor {
                        x: s.req_f64("x")?,
                        y: s.req_f64("y")?,
                        radius: positive(s.req_f64("radius")?, &format!("{key}.radius"))?,
                        kappa: positive(s.req_f64("kappa")?, &format!("{key}.kappa"))?,
                    });
                }
            }
            Some(v) => {
                return Err(SceneError::invalid(
                    "anchors",
                    format!("{v}: expected an array of tables ([[anchors]])"),
                ))
            }
        }
        // 2D modes: n = [nx, ny]; the 1D parser then sees a homogeneous start
        let mut modes = None;
        if let Some(Value::Table(init)) = table.get_mut("initial") {
            if init.get("kind").and_then(Value::as_str) == Some("modes") {
                let list = match init.remove("modes") {
                    Some(Value::Array(a)) => a,
                    _ => {
                        return Err(SceneError::invalid(
                            "initial.modes",
                            "required: a list of { field, n = [nx, ny], amp, phase }",
                        ))
                    }
                };
                let mut out = vec![];
                for (i, v) in list.into_iter().enumerate() {
                    let key = format!("initial.modes[{i}]");
                    let Value::Table(t) = v else {
                        return Err(SceneError::invalid(
                            key,
                            "expected { field, n = [nx, ny], amp, phase }",
                        ));
                    };
                    let s = Section::new(&key, t);
                    s.check_keys(&["field", "n", "amp", "phase"])?;
                    let n = s.value("n").ok_or_else(|| {
                        SceneError::invalid(format!("{key}.n"), "required, missing")
                    })?;
                    let (a, b) = pair(n, &format!("{key}.n"))?;
                    if a.fract() != 0.0 || b.fract() != 0.0 {
                        return Err(SceneError::invalid(
                            format!("{key}.n"),
                            format!("{n}: wave numbers are integers"),
                        ));
                    }
                    for (m, g, axis) in [(a, nx, "nx"), (b, ny, "ny")] {
                        if m.abs() >= (g / 2) as f64 {
                            return Err(SceneError::invalid(
                                format!("{key}.n"),
                                format!(
                                    "{n}: |{m}| must be < domain.{axis}/2 = {} (a higher mode is aliased onto the grid)",
                                    g / 2
                                ),
                            ));
                        }
                    }
                    out.push(Mode2d {
                        field: s.req_str("field")?,
                        n: (a as i64, b as i64),
                        amp: s.req_f64("amp")?,
                        phase: s.opt_f64("phase")?.unwrap_or(0.0),
                    });
                }
                init.insert("kind".into(), Value::String("steady".into()));
                modes = Some(out);
            }
        }
        Ok(Some((
            TwoD {
                mu,
                eta_s,
                cell,
                edge,
                anchors,
                modes,
            },
            Domain::Plane { lx, ly, nx, ny },
        )))
    }

    /// Periodic distance components from `(x0, y0)` on the plane of `grid`.
    fn delta(grid: &Grid, x: f64, y: f64, x0: f64, y0: f64) -> (f64, f64) {
        let wrap = |d: f64, l: f64| d - l * (d / l).round();
        let l = grid.domain().lengths();
        (wrap(x - x0, l[0]), wrap(y - y0, l[1]))
    }

    /// The cell mask m ∈ [0, 1] on the plane `grid`, or `None` without a cell.
    pub(crate) fn mask(&self, grid: &Grid) -> Option<Vec<f64>> {
        let cell = self.cell.as_ref()?;
        let step = |d: f64| 0.5 * (1.0 - (d / self.edge).tanh());
        Some(
            (0..grid.len())
                .map(|i| {
                    let p = grid.point(i);
                    let (x, y) = (p[0], p[1]);
                    match *cell {
                        Cell::Disk { center, radius } => {
                            let (dx, dy) = Self::delta(grid, x, y, center.0, center.1);
                            step((dx * dx + dy * dy).sqrt() - radius)
                        }
                        Cell::Rectangle { center, size } => {
                            let (dx, dy) = Self::delta(grid, x, y, center.0, center.1);
                            step(dx.abs() - size.0 / 2.0) * step(dy.abs() - size.1 / 2.0)
                        }
                    }
                })
                .collect(),
        )
    }

    /// The tether stiffness κ(x) on the plane `grid` (smooth spots), or `None` without anchors.
    pub(crate) fn kappa(&self, grid: &Grid) -> Option<Vec<f64>> {
        if self.anchors.is_empty() {
            return None;
        }
        Some(
            (0..grid.len())
                .map(|i| {
                    let p = grid.point(i);
                    let (x, y) = (p[0], p[1]);
                    self.anchors
                        .iter()
                        .map(|a| {
                            let (dx, dy) = Self::delta(grid, x, y, a.x, a.y);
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
