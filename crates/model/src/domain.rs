//! The spatial domain as a type: what a scene asks for ([`Domain`]) and where a discretisation
//! puts its values on it ([`Grid`]). Steppers, observers, run files and Python carry these
//! instead of testing for a second axis.

use serde::{Deserialize, Serialize};

/// What happens at the ends of a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// x ∈ [0, L) with x = L identified with 0.
    Periodic,
    /// Closed walls at x = 0 and x = L: v = 0, no flux.
    Walls,
}

impl Boundary {
    /// The scene-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Boundary::Periodic => "periodic",
            Boundary::Walls => "walls",
        }
    }
}

/// The domain a scene is solved on, with its resolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Domain {
    /// An interval of length `length` with `n` grid values.
    Line {
        /// L
        length: f64,
        /// grid values
        n: usize,
        /// periodic or walls
        boundary: Boundary,
    },
    /// A periodic `lx × ly` rectangle with `nx × ny` grid values (row-major: y slow).
    Plane {
        /// Lx
        lx: f64,
        /// Ly
        ly: f64,
        /// grid values along x
        nx: usize,
        /// grid values along y
        ny: usize,
    },
    /// A periodic `lx × ly × lz` box with `nx × ny × nz` grid values (row-major: z slowest,
    /// x fastest).
    Box {
        /// Lx
        lx: f64,
        /// Ly
        ly: f64,
        /// Lz
        lz: f64,
        /// grid values along x
        nx: usize,
        /// grid values along y
        ny: usize,
        /// grid values along z
        nz: usize,
    },
}

impl Domain {
    /// A line, with walls or periodic.
    pub fn line(length: f64, n: usize, walls: bool) -> Domain {
        Domain::Line {
            length,
            n,
            boundary: if walls {
                Boundary::Walls
            } else {
                Boundary::Periodic
            },
        }
    }

    /// A line's `(L, n, walls)`; `None` for other shapes.
    pub fn as_line(&self) -> Option<(f64, usize, bool)> {
        match *self {
            Domain::Line {
                length,
                n,
                boundary,
            } => Some((length, n, boundary == Boundary::Walls)),
            _ => None,
        }
    }

    /// A periodic line.
    pub fn periodic_line(length: f64, n: usize) -> Domain {
        Domain::Line {
            length,
            n,
            boundary: Boundary::Periodic,
        }
    }

    /// The same domain with other grid counts (x first).
    ///
    /// # Panics
    /// If `counts` does not give one count per axis.
    pub fn with_counts(self, counts: &[usize]) -> Domain {
        assert_eq!(
            counts.len(),
            self.dim(),
            "Domain::with_counts: one count per axis"
        );
        match self {
            Domain::Line {
                length, boundary, ..
            } => Domain::Line {
                length,
                n: counts[0],
                boundary,
            },
            Domain::Plane { lx, ly, .. } => Domain::Plane {
                lx,
                ly,
                nx: counts[0],
                ny: counts[1],
            },
            Domain::Box { lx, ly, lz, .. } => Domain::Box {
                lx,
                ly,
                lz,
                nx: counts[0],
                ny: counts[1],
                nz: counts[2],
            },
        }
    }

    /// Number of axes.
    pub fn dim(&self) -> usize {
        match self {
            Domain::Line { .. } => 1,
            Domain::Plane { .. } => 2,
            Domain::Box { .. } => 3,
        }
    }

    /// Grid values per axis, slowest axis first (`[n]`, `[ny, nx]`): the shape of a field.
    pub fn shape(&self) -> Vec<usize> {
        match *self {
            Domain::Line { n, .. } => vec![n],
            Domain::Plane { nx, ny, .. } => vec![ny, nx],
            Domain::Box { nx, ny, nz, .. } => vec![nz, ny, nx],
        }
    }

    /// Grid values in all.
    pub fn points(&self) -> usize {
        self.shape().iter().product()
    }

    /// Extent along each axis, x first.
    pub fn lengths(&self) -> Vec<f64> {
        match *self {
            Domain::Line { length, .. } => vec![length],
            Domain::Plane { lx, ly, .. } => vec![lx, ly],
            Domain::Box { lx, ly, lz, .. } => vec![lx, ly, lz],
        }
    }

    /// Grid values along each axis, x first.
    pub fn counts(&self) -> Vec<usize> {
        match *self {
            Domain::Line { n, .. } => vec![n],
            Domain::Plane { nx, ny, .. } => vec![nx, ny],
            Domain::Box { nx, ny, nz, .. } => vec![nx, ny, nz],
        }
    }

    /// Length along x (the line's length, or Lx).
    pub fn x_length(&self) -> f64 {
        self.lengths()[0]
    }

    /// Grid values along x.
    pub fn nx(&self) -> usize {
        self.counts()[0]
    }

    /// Length, area or volume: what an integral over the domain is a mean times (no allocation: it
    /// is read every step).
    pub fn measure(&self) -> f64 {
        match *self {
            Domain::Line { length, .. } => length,
            Domain::Plane { lx, ly, .. } => lx * ly,
            Domain::Box { lx, ly, lz, .. } => lx * ly * lz,
        }
    }

    /// The line's boundary (a plane and a box are periodic).
    pub fn boundary(&self) -> Boundary {
        match *self {
            Domain::Line { boundary, .. } => boundary,
            Domain::Plane { .. } | Domain::Box { .. } => Boundary::Periodic,
        }
    }

    /// Whether a line has walls.
    pub fn walls(&self) -> bool {
        self.boundary() == Boundary::Walls
    }

    /// Periods along each axis (`None` for an axis with walls).
    pub fn periods(&self) -> Vec<Option<f64>> {
        let periodic = !self.walls();
        self.lengths()
            .into_iter()
            .map(|l| periodic.then_some(l))
            .collect()
    }

    /// One line a user reads: `line L = 40, n = 256 (periodic)`, `plane 64 × 32, 128 × 64`,
    /// `box 32 × 32 × 32, 64 × 64 × 64`.
    pub fn describe(&self) -> String {
        match *self {
            Domain::Line {
                length,
                n,
                boundary,
            } => format!("line L = {length}, n = {n} ({})", boundary.as_str()),
            Domain::Plane { lx, ly, nx, ny } => {
                format!("plane Lx × Ly = {lx} × {ly}, nx × ny = {nx} × {ny} (periodic)")
            }
            Domain::Box {
                lx,
                ly,
                lz,
                nx,
                ny,
                nz,
            } => format!(
                "box Lx × Ly × Lz = {lx} × {ly} × {lz}, nx × ny × nz = {nx} × {ny} × {nz} (periodic)"
            ),
        }
    }
}

/// Where a discretisation keeps its values: the domain and the coordinates along each axis.
/// Fields on it are row-major with x fastest (`shape()` of the domain).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    domain: Domain,
    axes: Vec<Vec<f64>>,
    /// x of every point, row-major
    flat_x: Vec<f64>,
}

impl Grid {
    /// A grid from its domain and its axes (x first).
    ///
    /// # Panics
    /// If the axes do not match the domain's counts.
    pub fn new(domain: Domain, axes: Vec<Vec<f64>>) -> Grid {
        let counts = domain.counts();
        assert_eq!(
            axes.len(),
            counts.len(),
            "Grid::new: one axis per dimension"
        );
        for (a, n) in axes.iter().zip(&counts) {
            assert_eq!(a.len(), *n, "Grid::new: axis length");
        }
        let rows: usize = counts[1..].iter().product();
        let flat_x = (0..rows).flat_map(|_| axes[0].iter().copied()).collect();
        Grid {
            domain,
            axes,
            flat_x,
        }
    }

    /// Nodes `j L/n` on every axis (a periodic spectral grid).
    pub fn nodes(domain: Domain) -> Grid {
        let axes = domain
            .lengths()
            .iter()
            .zip(domain.counts())
            .map(|(l, n)| (0..n).map(|j| j as f64 * l / n as f64).collect())
            .collect();
        Grid::new(domain, axes)
    }

    /// The domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// Coordinates along axis `a` (0 = x).
    pub fn axis(&self, a: usize) -> &[f64] {
        &self.axes[a]
    }

    /// The axes, x first.
    pub fn axes(&self) -> &[Vec<f64>] {
        &self.axes
    }

    /// x of every point, in the fields' order (row-major).
    pub fn x(&self) -> &[f64] {
        &self.flat_x
    }

    /// Points in all.
    pub fn len(&self) -> usize {
        self.flat_x.len()
    }

    /// Whether the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.flat_x.is_empty()
    }

    /// The x and y axes of a plane.
    pub fn plane(&self) -> Option<(&[f64], &[f64])> {
        match self.domain {
            Domain::Plane { .. } => Some((&self.axes[0], &self.axes[1])),
            _ => None,
        }
    }

    /// Point `j` for a message, `x = 1.5` on a line, `(x, y) = (1.5, 2)` on a plane or
    /// `(x, y, z) = (1.5, 2, 0)` in a box, and its
    /// coordinates by name for a JSON record.
    pub fn place(&self, j: usize) -> (String, Vec<(&'static str, f64)>) {
        let p = self.point(j);
        let short = |v: f64| crate::short_time(v);
        match p.as_slice() {
            [x, y, z] => (
                format!("(x, y, z) = ({}, {}, {})", short(*x), short(*y), short(*z)),
                vec![("x", *x), ("y", *y), ("z", *z)],
            ),
            [x, y] => (
                format!("(x, y) = ({}, {})", short(*x), short(*y)),
                vec![("x", *x), ("y", *y)],
            ),
            [x, ..] => (format!("x = {}", short(*x)), vec![("x", *x)]),
            [] => ("x = ?".into(), vec![]),
        }
    }

    /// Coordinates of point `j` (row-major), x first.
    pub fn point(&self, j: usize) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.axes.len());
        let mut rest = j;
        for a in &self.axes {
            out.push(a[rest % a.len()]);
            rest /= a.len();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_is_row_major_with_x_fastest() {
        let d = Domain::Plane {
            lx: 4.0,
            ly: 2.0,
            nx: 4,
            ny: 2,
        };
        let g = Grid::nodes(d);
        assert_eq!(d.shape(), vec![2, 4]);
        assert_eq!(d.measure(), 8.0);
        assert_eq!(g.x(), &[0.0, 1.0, 2.0, 3.0, 0.0, 1.0, 2.0, 3.0]);
        assert_eq!(g.point(6), vec![2.0, 1.0]);
        // messages name both coordinates on a plane
        assert_eq!(g.place(6).0, "(x, y) = (2, 1)");
        assert_eq!(g.place(6).1, vec![("x", 2.0), ("y", 1.0)]);
        assert_eq!(g.plane().map(|p| p.1.to_vec()), Some(vec![0.0, 1.0]));
        let json = serde_json::to_string(&d).expect("serialises");
        assert_eq!(json, r#"{"shape":"plane","lx":4.0,"ly":2.0,"nx":4,"ny":2}"#);
        assert_eq!(serde_json::from_str::<Domain>(&json).ok(), Some(d));
    }

    #[test]
    fn a_box_is_row_major_with_z_slowest() {
        let d = Domain::Box {
            lx: 4.0,
            ly: 2.0,
            lz: 3.0,
            nx: 4,
            ny: 2,
            nz: 3,
        };
        let g = Grid::nodes(d);
        assert_eq!(d.shape(), vec![3, 2, 4]);
        assert_eq!(d.counts(), vec![4, 2, 3]);
        assert_eq!(d.measure(), 24.0);
        assert_eq!(d.dim(), 3);
        assert_eq!(g.len(), 24);
        // j = (iz ny + iy) nx + ix
        assert_eq!(g.point(2 * 8 + 4 + 3), vec![3.0, 1.0, 2.0]);
        assert_eq!(g.place(2 * 8 + 4 + 3).0, "(x, y, z) = (3, 1, 2)");
        assert!(g.plane().is_none());
        assert_eq!(d.with_counts(&[8, 4, 6]).counts(), vec![8, 4, 6]);
        let json = serde_json::to_string(&d).expect("serialises");
        assert!(json.starts_with(r#"{"shape":"box","#), "{json}");
        assert_eq!(serde_json::from_str::<Domain>(&json).ok(), Some(d));
    }

    #[test]
    fn a_line_with_walls_has_no_period_and_centred_cells() {
        let d = Domain::Line {
            length: 2.0,
            n: 4,
            boundary: Boundary::Walls,
        };
        assert_eq!(d.periods(), vec![None]);
        let g = Grid::new(d, vec![vec![0.25, 0.75, 1.25, 1.75]]);
        assert_eq!(g.point(2), vec![1.25]);
        assert!(g.plane().is_none());
        assert_eq!(Domain::periodic_line(3.0, 8).periods(), vec![Some(3.0)]);
    }
}
