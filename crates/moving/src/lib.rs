//! # stresslet-moving
//!
//! The moving-mesh stepper for the 1D models on a periodic line: N nodes whose positions follow
//! the solution, so a collapse whose width shrinks by many decades is followed with a fixed
//! share of the nodes inside it. A scene asks for it with `space.method = "moving"`; the
//! `probe` example runs it on a bundled scene without the run driver.
//!
//! - [`mesh`]: the semi-discrete equations: fourth-order conservative finite differences in the
//!   computational coordinate (every field carried as J q, so masses are exact to round-off),
//!   the force balance as an algebraic equation for the nodal velocity, and the mesh carried
//!   by the elastomer and relaxed towards equidistribution of a scale-invariant monitor.
//! - [`stepper`]: each step moves the mesh first (one implicit Euler step of the nodes carried
//!   by the elastomer and relaxed towards equidistribution), then the fields on that mesh by
//!   ESDIRK4(3)6L\[2\]SA with a simplified Newton iteration on a banded Jacobian (one
//!   factorisation per attempt), error control on the fields at fixed points.
//! - [`band`]: banded LU with pivoting, and the periodic systems through a dense border.
//!
//! Measured (tests/moving.rs, crates/cli/tests/moving.rs): without turnover the masses stay
//! exact to 1e-13 while the mesh moves; a uniform state stays uniform to 1e-12 on a mesh that
//! moves; S1 from its modes at t = 3 agrees with the spectral stepper's peak and trough to
//! 5.5e-5 at 200 nodes and 4.2e-6 at 400. Over the whole line (worst node, relative to each
//! field's variation) ρ and φ converge at fourth order (3.3e-5, 2.3e-6, 1.6e-7 at 200, 400,
//! 800 nodes) and the strain, which no diffusion smooths, at second (7.1e-5, 1.6e-5, 4.2e-6):
//! on a mesh that stays uniform (`space.mesh_weight = 0`) it too converges faster.

pub mod band;
pub mod mesh;
pub mod stepper;

pub use mesh::{Disc, MeshSettings};
pub use stepper::{MovingConfig, MovingStepper, MovingWork};

use std::f64::consts::TAU;
use std::sync::Arc;
use stresslet_model::{Grid, Model};

/// A periodic function known by its values on `n` uniform points `j L / n`: its trigonometric
/// interpolant, evaluated anywhere (exact for fields band-limited to the grid, such as a
/// spectral run's state).
#[derive(Debug, Clone)]
pub struct Trig {
    l: f64,
    /// (k, re, im) of the modes 0 ..= n/2, with the weights of a real series folded in
    coef: Vec<(f64, f64, f64)>,
}

impl Trig {
    /// The interpolant of `u` on `n = u.len()` uniform points of a period `l`.
    pub fn new(u: &[f64], l: f64) -> Self {
        let n = u.len();
        let half = n / 2;
        let coef = (0..=half)
            .map(|m| {
                let k = TAU * m as f64 / l;
                let (mut re, mut im) = (0.0, 0.0);
                for (j, &uj) in u.iter().enumerate() {
                    let a = TAU * (m * j % n) as f64 / n as f64;
                    re += uj * a.cos();
                    im -= uj * a.sin();
                }
                // a real series: 2 Re(c_m e^{ikx}) for 0 < m < n/2, the ends once
                let w = if m == 0 || (n.is_multiple_of(2) && m == half) {
                    1.0
                } else {
                    2.0
                };
                (k, w * re / n as f64, w * im / n as f64)
            })
            .collect();
        Trig { l, coef }
    }

    /// The value at x (the modes' phases by recurrence from e^{i 2π x/L}).
    pub fn at(&self, x: f64) -> f64 {
        let x = x.rem_euclid(self.l);
        let (s1, c1) = (TAU * x / self.l).sin_cos();
        let (mut c, mut s) = (1.0, 0.0);
        let mut sum = 0.0;
        for &(_, re, im) in &self.coef {
            sum += re * c - im * s;
            (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
        }
        sum
    }
}

/// Node positions of `n` nodes on [0, L) that equidistribute the monitor of the fields `u`
/// (functions of x), by de Boor's iteration: each pass places the nodes at equal shares of
/// ∫ M dx on the previous mesh, half way (under-relaxed). Returns the nodes and the fields at
/// them.
pub fn equidistribute(
    model: &Arc<dyn Model>,
    settings: MeshSettings,
    n: usize,
    l: f64,
    u: &[Trig],
    passes: usize,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut x: Vec<f64> = (0..n).map(|j| j as f64 * l / n as f64).collect();
    let sample = |x: &[f64]| -> Vec<Vec<f64>> {
        u.iter()
            .map(|f| x.iter().map(|&xj| f.at(xj)).collect())
            .collect()
    };
    let disc = Disc::new(Arc::clone(model), n, l, settings);
    for _ in 0..passes {
        let q = sample(&x);
        let z = disc.pack(&x, &q, &vec![0.0; n]);
        let (mon, _) = disc.monitor(&x, &z);
        let target = disc.equidistributed(&x, &mon);
        for (xj, t) in x.iter_mut().zip(&target) {
            *xj = 0.5 * (*xj + t);
        }
    }
    let q = sample(&x);
    (x, q)
}

/// A moving-mesh stepper started from fields known on the `grid`'s uniform points: the nodes
/// equidistribute their monitor (20 passes), the fields are their trigonometric interpolants
/// there, and the force balance is solved for the nodal velocity.
///
/// # Errors
/// As [`MovingStepper::new`].
pub fn from_uniform(
    model: Arc<dyn Model>,
    cfg: MovingConfig,
    fields: &[Vec<f64>],
    grid: Grid,
) -> Result<MovingStepper, String> {
    let u: Vec<Trig> = fields.iter().map(|f| Trig::new(f, cfg.l)).collect();
    let (x, q) = equidistribute(&model, cfg.mesh, cfg.n, cfg.l, &u, 20);
    MovingStepper::new(model, cfg, &x, &q, grid)
}

/// Bytes a moving-mesh stepper of `n` nodes and `nf` fields allocates (an upper estimate):
/// the periodic banded system (its LU with pivoting and the dense border), the Jacobian's
/// entries, the six stages and the work vectors.
pub fn memory_estimate(n: usize, nf: usize) -> f64 {
    let (n, m, r) = (n as f64, (nf + 1) as f64, mesh::REACH as f64);
    let len = n * m;
    let band = m * (r + 1.0) - 1.0;
    let border = r * m;
    let lu = len * (3.0 * band + 1.0);
    let dense = 3.0 * len * border + border * border;
    let jacobian = len * (2.0 * r + 1.0) * m * 3.0;
    let vectors = 24.0 * len;
    8.0 * (lu + dense + jacobian + vectors)
}

/// The extreme of `sign · u` (1: the peak, −1: the trough) between the nodes `x` of a periodic
/// line of length `l`: the quartic through the five nodes around the most extreme node value,
/// searched on a fine sampling. Node values alone miss a peak between two nodes by about
/// (h/w)² of it, more than the discretisation's own error.
pub fn extreme_between_nodes(x: &[f64], u: &[f64], sign: f64, l: f64) -> f64 {
    let n = u.len();
    let k = (0..n)
        .max_by(|&a, &b| (sign * u[a]).total_cmp(&(sign * u[b])))
        .unwrap_or(0);
    let pts: Vec<(f64, f64)> = (-2..=2_isize)
        .map(|d| {
            let raw = k as isize + d;
            let j = raw.rem_euclid(n as isize) as usize;
            let shift = if raw < 0 {
                -l
            } else if raw >= n as isize {
                l
            } else {
                0.0
            };
            (x[j] + shift, sign * u[j])
        })
        .collect();
    let lag = |t: f64| -> f64 {
        (0..5)
            .map(|i| {
                let mut w = pts[i].1;
                for (j, pj) in pts.iter().enumerate() {
                    if i != j {
                        w *= (t - pj.0) / (pts[i].0 - pj.0);
                    }
                }
                w
            })
            .sum()
    };
    let (a, b) = (pts[1].0, pts[3].0);
    sign * (0..=4000)
        .map(|i| lag(a + (b - a) * i as f64 / 4000.0))
        .fold(f64::MIN, f64::max)
}
