//! Newton's method on the co-moving equations and pseudo-arclength continuation of a branch.
//!
//! Unknowns `z = (U, c, p)`. Equations: `G(U, c; p) = 0` (the co-moving steady equations with
//! the conserved means held), the phase condition `⟨∂x U_ref, U − U_ref⟩ = 0` (pins the
//! translation; `U_ref` is the previous point), and either `p` fixed (a single solve) or the
//! arclength condition `⟨τ, z − z_prev⟩ = ds` (`τ` the unit tangent at the previous point).
//! The tangent solves the bordered system `[G_U G_c G_p; ∂x U_refᵀ 0 0; τ_prevᵀ] τ = e_last`.

use crate::dense;
use crate::hopf::HopfPoint;
use crate::stability::{self, Bifurcation, Stability};
use crate::system::{dot, System};

/// Step control and tolerances.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// First arclength step (from a Hopf point: the first wave's amplitude in packed
    /// coordinates).
    pub ds: f64,
    /// Smallest step before the branch is given up.
    pub ds_min: f64,
    /// Largest step.
    pub ds_max: f64,
    /// Most points on the branch.
    pub max_points: usize,
    /// Newton stops when the largest residual is below this.
    pub tol: f64,
    /// Most Newton iterations per point.
    pub max_iters: usize,
    /// The branch stops when the spectral tail (top third of the modes against the largest)
    /// exceeds this: the grid no longer resolves the pattern.
    pub tail_max: f64,
    /// Eigenvalues kept per point.
    pub keep: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            ds: 0.01,
            ds_min: 1e-7,
            ds_max: 0.1,
            max_points: 200,
            tol: 1e-10,
            max_iters: 12,
            tail_max: 1e-6,
            keep: 12,
        }
    }
}

/// One solution on a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The parameter.
    pub p: f64,
    /// The speed (0: a steady pattern).
    pub c: f64,
    /// The state, packed ([`System`]).
    pub x: Vec<f64>,
    /// max − min of the last density.
    pub amplitude: f64,
    /// The carrier mode of the last density.
    pub mode: usize,
    /// Its stability.
    pub stability: Stability,
    /// A bifurcation between the previous point and this one.
    pub bifurcation: Option<Bifurcation>,
    /// Newton iterations it took.
    pub iters: usize,
    /// Its largest residual.
    pub residual: f64,
    /// Its spectral tail.
    pub tail: f64,
    /// The parameter component of the unit tangent there (changes sign at a fold).
    pub tangent_p: f64,
}

impl Point {
    /// The temporal period at a fixed point of the lab frame, `L / (mode |c|)`; `None` for a
    /// steady pattern.
    pub fn period(&self, l: f64) -> Option<f64> {
        (self.c.abs() > 1e-9 && self.mode > 0).then(|| l / (self.mode as f64 * self.c.abs()))
    }
}

/// Why a branch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The parameter reached the requested end.
    Reached(f64),
    /// The most points were computed.
    MaxPoints(usize),
    /// Newton failed even at the smallest step.
    StepTooSmall {
        /// where
        p: f64,
        /// the step that failed
        ds: f64,
        /// the last residual
        residual: f64,
    },
    /// The pattern outgrew the grid.
    LostResolution {
        /// where
        p: f64,
        /// its tail
        tail: f64,
    },
    /// The branch fell back onto the homogeneous state.
    Homogeneous {
        /// where
        p: f64,
    },
    /// A modulated wave's branch met the rigid travelling wave: the orbit's motion is a
    /// translation to better than [`crate::orbit::RIGID`] (its modulation vanishes at a Hopf
    /// point of the wave).
    RigidWave {
        /// the last orbit's parameter
        p: f64,
        /// its modulation (the part of its motion that is not a translation)
        modulation: f64,
        /// where the modulation vanishes, from its square's linear trend over the last two
        /// orbits (NaN without two)
        at: f64,
    },
    /// The model refused a parameter value.
    Model(String),
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Reached(p) => write!(f, "reached the end of the range at {p}"),
            Stop::MaxPoints(n) => write!(f, "computed the most points asked for ({n}, --max-points)"),
            Stop::StepTooSmall { p, ds, residual } => write!(
                f,
                "Newton did not converge beyond {p} even at step {ds:.2e} (residual {residual:.2e}): \
                 a singular point or a branch that turns too sharply"
            ),
            Stop::LostResolution { p, tail } => write!(
                f,
                "the pattern outgrew the grid at {p} (spectral tail {tail:.2e}); raise domain.n (with --set domain.n=N)"
            ),
            Stop::Homogeneous { p } => write!(f, "the branch returned to the homogeneous state at {p}"),
            Stop::RigidWave { p, modulation, at } => write!(
                f,
                "the modulated wave met the rigid travelling wave at {p} (modulation {modulation:.1e} of its motion), \
                 vanishing near {at:.7}: a Hopf point of the wave"
            ),
            Stop::Model(m) => write!(f, "the model refused a parameter value: {m}"),
        }
    }
}

impl Stop {
    /// A short machine-readable name.
    pub fn code(&self) -> &'static str {
        match self {
            Stop::Reached(_) => "reached",
            Stop::MaxPoints(_) => "max_points",
            Stop::StepTooSmall { .. } => "step_too_small",
            Stop::LostResolution { .. } => "lost_resolution",
            Stop::Homogeneous { .. } => "homogeneous",
            Stop::RigidWave { .. } => "rigid_wave",
            Stop::Model(_) => "model",
        }
    }
}

/// A computed branch.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Its points, in order.
    pub points: Vec<Point>,
    /// Why it ended.
    pub stop: Stop,
    /// The Hopf point it started from.
    pub hopf: Option<HopfPoint>,
}

/// Where a branch starts.
pub enum Start {
    /// The Hopf point of the homogeneous state: the branch of travelling waves born there.
    Hopf(HopfPoint),
    /// A state (e.g. a run's last snapshot) and a guess of its speed, at the scene's parameter.
    State {
        /// packed state
        x: Vec<f64>,
        /// speed guess
        c: f64,
        /// parameter
        p: f64,
    },
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// What closes the system besides `G = 0` and the phase condition.
enum Closure<'a> {
    /// p held at this value (the unknowns are U and c only)
    Fixed(f64),
    /// ⟨τ, z − z0⟩ = ds
    Arclength {
        tau: &'a [f64],
        z0: &'a [f64],
        ds: f64,
    },
}

/// A converged Newton solve: `z`, the iterations, the final residual.
type Solved = (Vec<f64>, usize, f64);
/// A failed one: the residual it stopped at, and the model's message if it refused `p`.
type Failed = (f64, Option<String>);

/// Newton on `(U, c[, p])` from `z` (packed state, c, p). Returns the solution, the iterations
/// and the final residual, or the residual it got stuck at.
fn newton(
    sys: &mut System,
    z: &[f64],
    reference: &[f64],
    closure: &Closure<'_>,
    s: &Settings,
) -> Result<Solved, Failed> {
    let n = sys.len();
    let free_p = matches!(closure, Closure::Arclength { .. });
    let mut z = z.to_vec();
    if let Closure::Fixed(p) = closure {
        z[n + 1] = *p;
    }
    let d = sys.derivative(reference);
    let mut g = vec![0.0; n];
    let mut last = f64::INFINITY;
    for iter in 0..=s.max_iters {
        let (c, p) = (z[n], z[n + 1]);
        sys.residual(&z[..n], c, p, &mut g)
            .map_err(|e| (last, Some(e)))?;
        let mut r = g.clone();
        r.push(dot(&d, &z[..n]) - dot(&d, reference));
        if let Closure::Arclength { tau, z0, ds } = closure {
            let dz: Vec<f64> = z.iter().zip(*z0).map(|(a, b)| a - b).collect();
            r.push(dot(tau, &dz) - ds);
        }
        let res = max_abs(&r);
        if !res.is_finite() {
            return Err((res, None));
        }
        let scale = max_abs(&z[..n]).max(1.0);
        if res < s.tol * scale {
            return Ok((z, iter, res));
        }
        if iter == s.max_iters || (iter > 3 && res > last) {
            return Err((res, None));
        }
        last = res;
        let m = if free_p { n + 2 } else { n + 1 };
        let mut a = bordered(sys, z.as_slice(), &d, free_p).map_err(|e| (res, Some(e)))?;
        if let Closure::Arclength { tau, .. } = closure {
            a.push(tau.to_vec());
        }
        debug_assert!(a.iter().all(|row| row.len() == m) && a.len() == m);
        let Some(step) = dense::solve(&a, &r) else {
            return Err((res, None));
        };
        for (zi, si) in z.iter_mut().zip(&step) {
            *zi -= si;
        }
    }
    Err((last, None))
}

/// The Jacobian of the co-moving system at `z = (U, c, p)`: `∂G/∂U` with the columns `∂G/∂c`
/// (and, with `free_p`, `∂G/∂p`) appended, zero in the rows of the held means, and the phase
/// condition's row `(phase, 0, 0)` below it.
fn bordered(
    sys: &mut System,
    z: &[f64],
    phase: &[f64],
    free_p: bool,
) -> Result<Vec<Vec<f64>>, String> {
    let n = sys.len();
    let (c, p) = (z[n], z[n + 1]);
    let mut a = sys.jacobian(&z[..n], c, p, false)?;
    let gc = sys.derivative(&z[..n]);
    let gp = if free_p {
        Some(sys.d_param(&z[..n], c, p)?)
    } else {
        None
    };
    for (i, row) in a.iter_mut().enumerate() {
        let held = (0..sys.nf).any(|f| sys.conserved[f] && sys.index(f, 0) == i);
        row.push(if held { 0.0 } else { gc[i] });
        if let Some(gp) = &gp {
            row.push(if held { 0.0 } else { gp[i] });
        }
    }
    let mut last = phase.to_vec();
    last.extend(std::iter::repeat_n(0.0, 1 + usize::from(free_p)));
    a.push(last);
    Ok(a)
}

/// The unit tangent at `z` (state, c, p), oriented along `prev` (or towards increasing p
/// times `sign` when there is no previous tangent).
fn tangent(
    sys: &mut System,
    z: &[f64],
    prev: Option<&[f64]>,
    sign: f64,
) -> Result<Vec<f64>, String> {
    let n = sys.len();
    let phase = sys.derivative(&z[..n]);
    let mut a = bordered(sys, z, &phase, true)?;
    let last = match prev {
        Some(t) => t.to_vec(),
        None => {
            let mut e = vec![0.0; n + 2];
            e[n + 1] = 1.0;
            e
        }
    };
    a.push(last);
    let mut rhs = vec![0.0; n + 2];
    rhs[n + 1] = 1.0;
    let t = dense::solve(&a, &rhs).ok_or("the tangent's bordered system is singular")?;
    let norm = dot(&t, &t).sqrt();
    let mut t: Vec<f64> = t.iter().map(|v| v / norm).collect();
    let flip = match prev {
        Some(pr) => dot(&t, pr) < 0.0,
        None => t[n + 1] * sign < 0.0,
    };
    if flip {
        t.iter_mut().for_each(|v| *v = -*v);
    }
    Ok(t)
}

/// A solution of the co-moving problem at fixed `p` from the guess `(x, c)`: its state, speed,
/// iterations and residual.
///
/// # Errors
/// When Newton does not converge (with its last residual), or the model refuses `p`.
pub fn solve(
    sys: &mut System,
    x: &[f64],
    c: f64,
    p: f64,
    s: &Settings,
) -> Result<(Vec<f64>, f64, usize, f64), String> {
    let mut z = x.to_vec();
    z.extend([c, p]);
    let n = sys.len();
    match newton(sys, &z, x, &Closure::Fixed(p), s) {
        Ok((z, it, res)) => Ok((z[..n].to_vec(), z[n], it, res)),
        Err((res, Some(e))) => Err(format!("{e} (residual {res:.2e})")),
        Err((res, None)) => Err(format!(
            "Newton did not converge from this state at p = {p}: residual {res:.2e} after at most {} iterations \
             (is the state near a travelling or steady wave? a run's final state must have settled)",
            s.max_iters
        )),
    }
}

fn amplitude(sys: &System, x: &[f64]) -> f64 {
    let u = sys.to_grid(x);
    let last = &u[sys.nf - 1];
    let (lo, hi) = last
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    hi - lo
}

fn point(
    sys: &mut System,
    z: &[f64],
    iters: usize,
    residual: f64,
    tangent_p: f64,
    s: &Settings,
) -> Result<Point, String> {
    let n = sys.len();
    let x = z[..n].to_vec();
    let (c, p) = (z[n], z[n + 1]);
    let stability = stability::stability(sys, &x, c, p, s.keep)?;
    Ok(Point {
        p,
        c,
        amplitude: amplitude(sys, &x),
        mode: sys.carrier(&x, sys.nf - 1),
        tail: sys.tail(&x),
        x,
        stability,
        bifurcation: None,
        iters,
        residual,
        tangent_p,
    })
}

/// Continues a branch from `start` towards the parameter value `to`. `progress(points, p)` is
/// called after each point.
///
/// # Errors
/// When the start does not converge (a state that is not near a wave), or the model refuses
/// the starting parameter.
pub fn continue_branch(
    sys: &mut System,
    start: Start,
    to: f64,
    s: &Settings,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<Branch, String> {
    let n = sys.len();
    let (mut z, mut tau, hopf, first) = match start {
        Start::State { x, c, p } => {
            let before = pattern_size(sys, &x);
            let (x, c, iters, res) = solve(sys, &x, c, p, s)?;
            let after = pattern_size(sys, &x);
            if after <= 1e-6 * before || after < 1e-10 {
                return Err(format!(
                    "the start is not near a travelling wave: Newton from it converged onto the homogeneous state (pattern size {after:.1e}, against {before:.1e} in the snapshot); start from a run that settled on a rigid wave (class travelling), or from a Hopf point (--hopf)"
                ));
            }
            let mut z = x;
            z.extend([c, p]);
            let tau = tangent(sys, &z, None, (to - p).signum())?;
            let pt = point(sys, &z, iters, res, tau[n + 1], s)?;
            (z, tau, None, pt)
        }
        Start::Hopf(h) => {
            // the travelling wave born at the Hopf point: U = U_hom + a Re(v e^{ikx}), found
            // with the amplitude a = ds along v (the arclength condition from the Hopf point)
            let mut z0 = sys.homogeneous(h.p)?;
            z0.extend([h.c, h.p]);
            let mut tau = vec![0.0; n + 2];
            for f in 0..sys.nf {
                let i = sys.index(f, h.mode);
                tau[i] = h.vector[f].re;
                tau[i + 1] = h.vector[f].im;
            }
            let norm = dot(&tau, &tau).sqrt();
            tau.iter_mut().for_each(|v| *v /= norm);
            let guess: Vec<f64> = z0.iter().zip(&tau).map(|(a, t)| a + s.ds * t).collect();
            let closure = Closure::Arclength {
                tau: &tau,
                z0: &z0,
                ds: s.ds,
            };
            let (z, iters, res) = newton(sys, &guess, &guess[..n], &closure, s).map_err(|(res, e)| {
                format!(
                    "the first wave of the Hopf branch did not converge (residual {res:.2e}{}); try a smaller --ds",
                    e.map(|e| format!(": {e}")).unwrap_or_default()
                )
            })?;
            let secant: Vec<f64> = z.iter().zip(&z0).map(|(a, b)| a - b).collect();
            let tau = tangent(sys, &z, Some(&secant), 1.0)?;
            let pt = point(sys, &z, iters, res, tau[n + 1], s)?;
            (z, tau, Some(h), pt)
        }
    };
    let p_start = z[n + 1];
    let side = (to - p_start).signum();
    let mut points = vec![first];
    progress(points.len(), p_start);
    let mut ds = s.ds;
    let stop = loop {
        if points.len() >= s.max_points {
            break Stop::MaxPoints(s.max_points);
        }
        let last = points.last().map_or(0.0, |pt| pt.tail);
        if last > s.tail_max {
            break Stop::LostResolution {
                p: z[n + 1],
                tail: last,
            };
        }
        let guess: Vec<f64> = z.iter().zip(&tau).map(|(a, t)| a + ds * t).collect();
        // the predictor passes the end: land on it with p held
        let crossing = (guess[n + 1] - to) * side >= 0.0 && (z[n + 1] - to) * side < 0.0;
        let attempt = if crossing {
            let w = (to - z[n + 1]) / (guess[n + 1] - z[n + 1]);
            let g: Vec<f64> = z.iter().zip(&guess).map(|(a, b)| a + w * (b - a)).collect();
            newton(sys, &g, &z[..n], &Closure::Fixed(to), s)
        } else {
            let closure = Closure::Arclength {
                tau: &tau,
                z0: &z,
                ds,
            };
            newton(sys, &guess, &z[..n], &closure, s)
        };
        match attempt {
            Ok((znew, iters, res)) => {
                let new_tau = match tangent(sys, &znew, Some(&tau), 1.0) {
                    Ok(t) => t,
                    Err(_) => {
                        break Stop::StepTooSmall {
                            p: znew[n + 1],
                            ds,
                            residual: res,
                        }
                    }
                };
                let mut pt = match point(sys, &znew, iters, res, new_tau[n + 1], s) {
                    Ok(pt) => pt,
                    Err(e) => break Stop::Model(e),
                };
                if let Some(prev) = points.last() {
                    pt.bifurcation = stability::detect(
                        (prev.p, prev.tangent_p, &prev.stability),
                        (pt.p, pt.tangent_p, &pt.stability),
                        pt.mode.max(prev.mode),
                    );
                }
                let homogeneous = pt.amplitude < 1e-9;
                points.push(pt);
                progress(points.len(), znew[n + 1]);
                z = znew;
                tau = new_tau;
                if crossing {
                    break Stop::Reached(to);
                }
                if homogeneous {
                    break Stop::Homogeneous { p: z[n + 1] };
                }
                if iters <= 3 {
                    ds = (ds * 1.5).min(s.ds_max);
                } else if iters > 6 {
                    ds *= 0.7;
                }
            }
            Err((res, Some(e))) if ds <= s.ds_min => {
                break Stop::Model(format!("{e} (residual {res:.2e})"))
            }
            Err((res, _)) => {
                ds *= 0.5;
                if ds < s.ds_min {
                    break Stop::StepTooSmall {
                        p: z[n + 1],
                        ds: ds * 2.0,
                        residual: res,
                    };
                }
            }
        }
    };
    Ok(Branch { points, stop, hopf })
}

/// The size of a packed state's pattern: the largest Fourier coefficient of any field, the
/// means aside (0 on the homogeneous state).
fn pattern_size(sys: &System, x: &[f64]) -> f64 {
    (0..sys.nf)
        .flat_map(|f| (1..sys.nact).map(move |m| (f, m)))
        .map(|(f, m)| sys.coef(x, f, m).norm())
        .fold(0.0, f64::max)
}
