//! Periodic orbits by Newton–Krylov shooting on the engine's own IMEX flow map: standing
//! oscillations (swaps, `s = 0`) and modulated waves (relative periodic orbits, `u(x, t + T) =
//! u(x − s, t)`), their Floquet multipliers, and their branches.
//!
//! The flow map `Φ_T` is the pseudo-spectral ARK4(3)6L stepper run with a fixed number of
//! equal steps (`T / steps`): a smooth, deterministic map of `(U, T)`, so that finite
//! differences of it are derivatives (an adaptive step sequence would change with the
//! perturbation). Unknowns `(U, T, s)`; equations `S_{−s} Φ_T(U) − U = 0` (conserved means
//! held, as for the relative equilibria), the time phase `⟨F(U_ref), U − U_ref⟩ = 0` and the
//! space phase `⟨∂x U_ref, U − U_ref⟩ = 0`. Each Newton step solves its linear system by GMRES
//! with Jacobian-vector products (one integration each), as channelflow's `findsoln` does for
//! Navier–Stokes; the strongly damped modes map to nearly zero, so `M − I` is close to `−I`
//! on them and GMRES needs about as many iterations as there are multipliers that are not small.
//! The multipliers come from Arnoldi on the monodromy operator `S_{−s} DΦ_T`.

use crate::dense;
use crate::system::{dot, System};
use num_complex::Complex64 as C;
use stresslet_model::Stepper;
use stresslet_spectral::{Scheme, SpectralConfig, SpectralStepper};

/// A relative periodic orbit whose motion is a translation to better than this fraction
/// ([`System::modulation`]) is taken for the rigid travelling wave it has met: its branch stops
/// there, rather than at a spurious fold where the corrector turns back along the same orbits.
pub const RIGID: f64 = 1e-3;

/// An orbit whose shift per period is within this fraction of the box of a whole number of
/// boxes is standing: its drift is 0.
pub const STANDING: f64 = 1e-6;

/// How the flow map integrates and how the solves converge.
#[derive(Debug, Clone, PartialEq)]
pub struct OrbitSettings {
    /// The step the flow map aims at (a period of T takes `ceil(T / dt)` equal steps).
    pub dt: f64,
    /// Newton stops when the largest residual is below this.
    pub tol: f64,
    /// Most Newton iterations.
    pub max_iters: usize,
    /// Most GMRES iterations per Newton step.
    pub krylov: usize,
    /// Arnoldi vectors for the multipliers.
    pub arnoldi: usize,
}

impl Default for OrbitSettings {
    fn default() -> Self {
        OrbitSettings {
            dt: 0.01,
            tol: 1e-9,
            max_iters: 12,
            krylov: 120,
            arnoldi: 40,
        }
    }
}

/// A periodic orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct Orbit {
    /// The state at the orbit's phase (packed).
    pub x: Vec<f64>,
    /// The period.
    pub period: f64,
    /// The shift per period (0 for a standing oscillation; `s / T` is the drift speed).
    pub shift: f64,
    /// The parameter.
    pub p: f64,
    /// Newton iterations, and the flow-map integrations they took.
    pub iters: usize,
    /// Integrations of the flow map so far (Newton and Floquet).
    pub integrations: usize,
    /// The largest residual.
    pub residual: f64,
    /// max − min of the last density over the orbit.
    pub amplitude: f64,
    /// The pattern's mean speed (0 for a standing oscillation): the carrier's drift over the
    /// orbit ([`Seen::drift`]), which `shift / period` gives only modulo `L / period`.
    pub drift: f64,
}

/// The Floquet multipliers of an orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct Floquet {
    /// The leading multipliers other than the neutral ones, by descending modulus.
    pub multipliers: Vec<C>,
    /// The neutral ones and what they are (`"time shift"`, `"translation"`).
    pub neutral: Vec<(C, String)>,
    /// Multipliers outside the unit circle (by more than 1e-4).
    pub unstable: usize,
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// `x` translated: `U(ξ + s)` (the shift that undoes a drift by s).
pub fn unshift(sys: &System, x: &[f64], s: f64) -> Vec<f64> {
    let mut y = x.to_vec();
    for f in 0..sys.nf {
        for m in 1..sys.nact {
            let i = sys.index(f, m);
            let z = C::new(x[i], x[i + 1]) * C::from_polar(1.0, sys.k[m] * s);
            y[i] = z.re;
            y[i + 1] = z.im;
        }
    }
    y
}

/// What a flow-map integration saw along the way (with `observe`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// The last density's range (max − min) over the steps.
    pub range: f64,
    /// The mean speed of the last density's carrier (its strongest mode at the start): minus
    /// the unwrapped turn of that mode's phase over the integration, over `k t`. For a
    /// relative periodic orbit this is the pattern's drift, which the shift per period gives
    /// only modulo `L / T`.
    pub drift: f64,
}

/// The flow map: the state after time `t` from `x` at parameter `p`, in `ceil(t / dt)` equal
/// ARK4 steps; with `observe`, also what [`Seen`] holds (NaN without).
///
/// # Errors
/// The model's or the stepper's message.
pub fn flow_map(
    sys: &System,
    p: f64,
    x: &[f64],
    t: f64,
    dt: f64,
    observe: bool,
) -> Result<(Vec<f64>, Seen), String> {
    let steps = (t / dt).ceil().max(1.0);
    let mut cfg = SpectralConfig::new(sys.n, sys.l, Scheme::Ark4, t / steps, None);
    cfg.dealias = sys.dealias;
    let model = sys.model(p)?;
    let mut st = SpectralStepper::new(model, cfg, &sys.to_grid(x)).map_err(|e| e.to_string())?;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let last = sys.nf - 1;
    let m = if observe { sys.carrier(x, last) } else { 0 };
    let mut phase = st.coefficients(last).get(m).map_or(0.0, |z| z.arg());
    let mut turn = 0.0;
    let mut u = vec![];
    while st.t() < t {
        st.step(t).map_err(|e| e.to_string())?;
        if observe {
            st.fields_into(&mut u);
            for v in &u[last] {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            if m > 0 {
                let now = st.coefficients(last)[m].arg();
                let d = now - phase;
                turn += d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
                phase = now;
            }
        }
    }
    let nk = sys.nact + 1;
    let mut y = vec![C::new(0.0, 0.0); sys.nf * nk];
    for f in 0..sys.nf {
        y[f * nk..(f + 1) * nk].copy_from_slice(&st.coefficients(f)[..nk]);
    }
    let mut out = vec![0.0; sys.len()];
    sys.pack(&y, &mut out);
    let seen = if observe {
        Seen {
            range: hi - lo,
            drift: if m > 0 { -turn / (sys.k[m] * t) } else { 0.0 },
        }
    } else {
        Seen {
            range: f64::NAN,
            drift: f64::NAN,
        }
    };
    Ok((out, seen))
}

/// A linear operator given by its products (each may fail with the model's message).
pub type Operator<'a> = dyn FnMut(&[f64]) -> Result<Vec<f64>, String> + 'a;

/// Unrestarted GMRES for `A x = b` with `A` given by its products; stops at relative
/// residual `rtol` or `m` iterations. Returns the solution and the relative residual reached.
///
/// # Errors
/// The operator's message.
pub fn gmres(
    apply: &mut Operator<'_>,
    b: &[f64],
    rtol: f64,
    m: usize,
) -> Result<(Vec<f64>, f64), String> {
    let n = b.len();
    let beta = norm(b);
    if beta == 0.0 {
        return Ok((vec![0.0; n], 0.0));
    }
    let mut v: Vec<Vec<f64>> = vec![b.iter().map(|x| x / beta).collect()];
    let mut h = vec![vec![0.0; m]; m + 1];
    let (mut cs, mut sn) = (vec![0.0; m], vec![0.0; m]);
    let mut g = vec![0.0; m + 1];
    g[0] = beta;
    let mut k_done = 0;
    let mut rel = 1.0;
    for k in 0..m {
        let mut w = apply(&v[k])?;
        for (i, vi) in v.iter().enumerate() {
            h[i][k] = dot(&w, vi);
            for (wj, vj) in w.iter_mut().zip(vi) {
                *wj -= h[i][k] * vj;
            }
        }
        h[k + 1][k] = norm(&w);
        for i in 0..k {
            let t = cs[i] * h[i][k] + sn[i] * h[i + 1][k];
            h[i + 1][k] = -sn[i] * h[i][k] + cs[i] * h[i + 1][k];
            h[i][k] = t;
        }
        let r = h[k][k].hypot(h[k + 1][k]);
        cs[k] = if r == 0.0 { 1.0 } else { h[k][k] / r };
        sn[k] = if r == 0.0 { 0.0 } else { h[k + 1][k] / r };
        h[k][k] = r;
        h[k + 1][k] = 0.0;
        g[k + 1] = -sn[k] * g[k];
        g[k] *= cs[k];
        k_done = k + 1;
        rel = g[k + 1].abs() / beta;
        let hn = norm(&w);
        if rel < rtol || hn == 0.0 {
            break;
        }
        v.push(w.iter().map(|x| x / hn).collect());
    }
    // back substitution
    let mut y = vec![0.0; k_done];
    for i in (0..k_done).rev() {
        let s: f64 = (i + 1..k_done).map(|j| h[i][j] * y[j]).sum();
        y[i] = (g[i] - s) / h[i][i];
    }
    let mut x = vec![0.0; n];
    for (yi, vi) in y.iter().zip(&v) {
        for (xj, vj) in x.iter_mut().zip(vi) {
            *xj += yi * vj;
        }
    }
    Ok((x, rel))
}

/// The distance `‖S₋ₛ y − x‖` (conserved means left out) minimised over the shift `s`: a scan
/// of `8n` shifts over the box, then golden-section refinement. Returns `(s, distance)`.
pub fn best_shift(sys: &System, x: &[f64], y: &[f64]) -> (f64, f64) {
    let dist = |s: f64| {
        let z = unshift(sys, y, s);
        let mut d: Vec<f64> = z.iter().zip(x).map(|(a, b)| a - b).collect();
        for f in 0..sys.nf {
            if sys.conserved[f] {
                d[sys.index(f, 0)] = 0.0;
            }
        }
        norm(&d)
    };
    let cells = 8 * sys.n;
    let h = sys.l / cells as f64;
    let (mut s0, mut d0) = (0.0, dist(0.0));
    for j in 1..cells {
        let d = dist(j as f64 * h);
        if d < d0 {
            (s0, d0) = (j as f64 * h, d);
        }
    }
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (s0 - h, s0 + h);
    for _ in 0..60 {
        let (c, e) = (b - g * (b - a), a + g * (b - a));
        if dist(c) < dist(e) {
            b = e;
        } else {
            a = c;
        }
    }
    let s = 0.5 * (a + b);
    let d = dist(s);
    if d < d0 {
        (s, d)
    } else {
        (s0, d0)
    }
}

/// The shortest period of a relative periodic orbit near `x`: a run's modulation period `T`
/// may be `q` times the orbit's own, which returns to itself shifted after `T / q` (a mode-m
/// carrier with sidebands m ± 1 repeats after `T / m`, shifted by the drift `± L / m`; the
/// shorter period has multipliers further from 1, so Newton converges better). For each
/// `q ≤ q_max`, the state after `T / q` is compared with `x` at its best shift; the largest `q`
/// whose distance is within twice the full period's is taken. Returns `(T / q, shift, q)`.
///
/// # Errors
/// The model's or the stepper's message.
pub fn shortest_period(
    sys: &System,
    x: &[f64],
    period: f64,
    p: f64,
    dt: f64,
    q_max: usize,
) -> Result<(f64, f64, usize), String> {
    let mut found = vec![];
    for q in 1..=q_max.max(1) {
        let t = period / q as f64;
        let (y, _) = flow_map(sys, p, x, t, dt, false)?;
        let (s, d) = best_shift(sys, x, &y);
        found.push((t, s, q, d));
    }
    let full = found[0].3;
    let best = found
        .iter()
        .rev()
        .find(|f| f.3 <= 2.0 * full)
        .copied()
        .unwrap_or(found[0]);
    Ok((best.0, best.1, best.2))
}

/// The shooting problem at one orbit guess: the end state, the residual and its pieces.
struct Shot {
    /// `S_{−s} Φ_T(U)`
    end: Vec<f64>,
    /// the full residual (N + 2 or N + 3 with an arclength row)
    r: Vec<f64>,
}

/// The orbit's equations at `(x, t, s)`: the shooting residual with conserved means held and
/// the two phase conditions against `(f_ref, d_ref, x_ref)`.
fn shoot(
    sys: &System,
    p: f64,
    (x, t, s): (&[f64], f64, f64),
    refs: (&[f64], &[f64], &[f64]),
    dt: f64,
) -> Result<Shot, String> {
    let (phi, _) = flow_map(sys, p, x, t, dt, false)?;
    let end = unshift(sys, &phi, s);
    let mut r: Vec<f64> = end.iter().zip(x).map(|(a, b)| a - b).collect();
    for f in 0..sys.nf {
        if sys.conserved[f] {
            let i = sys.index(f, 0);
            r[i] = x[i] - sys.means[f];
        }
    }
    let (f_ref, d_ref, x_ref) = refs;
    let dx: Vec<f64> = x.iter().zip(x_ref).map(|(a, b)| a - b).collect();
    r.push(dot(f_ref, &dx));
    r.push(dot(d_ref, &dx));
    Ok(Shot { end, r })
}

/// The product of the shooting Jacobian with `v = (vx, vT, vs)`; `end` is `S_{−s}Φ_T(x)`.
fn jacobian_product(
    sys: &mut System,
    p: f64,
    (x, t, s): (&[f64], f64, f64),
    end: &[f64],
    refs: (&[f64], &[f64]),
    dt: f64,
    v: &[f64],
) -> Result<Vec<f64>, String> {
    let n = sys.len();
    let (vx, vt, vs) = (&v[..n], v[n], v[n + 1]);
    let vn = max_abs(vx);
    let mut out = vec![0.0; n + 2];
    if vn > 0.0 {
        let eps = 1e-7 * max_abs(x).max(1.0) / vn;
        let xp: Vec<f64> = x.iter().zip(vx).map(|(a, b)| a + eps * b).collect();
        let (phi, _) = flow_map(sys, p, &xp, t, dt, false)?;
        let endp = unshift(sys, &phi, s);
        for i in 0..n {
            out[i] = (endp[i] - end[i]) / eps - vx[i];
        }
    } else {
        out[..n].iter_mut().zip(vx).for_each(|(o, v)| *o = -v);
    }
    // d/dT: F at the end (lab frame), shifted; d/ds: ∂x of the shifted end
    let mut fe = vec![0.0; n];
    sys.flow(end, 0.0, p, &mut fe)?;
    let de = sys.derivative(end);
    for i in 0..n {
        out[i] += vt * fe[i] + vs * de[i];
    }
    for f in 0..sys.nf {
        if sys.conserved[f] {
            let i = sys.index(f, 0);
            out[i] = vx[i];
        }
    }
    let (f_ref, d_ref) = refs;
    out[n] = dot(f_ref, vx);
    out[n + 1] = dot(d_ref, vx);
    Ok(out)
}

/// A periodic orbit at fixed `p` from the guess `(x, period, shift)`, by Newton–Krylov
/// shooting.
///
/// # Errors
/// When Newton does not converge, with the residual it reached.
pub fn solve_orbit(
    sys: &mut System,
    x: &[f64],
    period: f64,
    shift: f64,
    p: f64,
    s: &OrbitSettings,
) -> Result<Orbit, String> {
    newton_orbit(sys, (x, period, shift, p), None, s)
}

/// The secant-predictor arclength row: `⟨τ, z − z0⟩ = ds` over `z = (U, T, s, p)`.
struct Arclength<'a> {
    tau: &'a [f64],
    z0: &'a [f64],
    ds: f64,
}

fn newton_orbit(
    sys: &mut System,
    (x, period, shift, p): (&[f64], f64, f64, f64),
    arc: Option<&Arclength<'_>>,
    s: &OrbitSettings,
) -> Result<Orbit, String> {
    let n = sys.len();
    if !(period.is_finite() && period > 0.0) {
        return Err(format!("period guess {period}: must be finite and > 0"));
    }
    let (mut x, mut t, mut sh, mut p) = (x.to_vec(), period, shift, p);
    let x_ref = x.clone();
    let mut f_ref = vec![0.0; n];
    sys.flow(&x_ref, 0.0, p, &mut f_ref)?;
    let d_ref = sys.derivative(&x_ref);
    let mut integrations = 0;
    let mut last = f64::INFINITY;
    for iter in 0..=s.max_iters {
        let shot = shoot(sys, p, (&x, t, sh), (&f_ref, &d_ref, &x_ref), s.dt)?;
        integrations += 1;
        let mut r = shot.r.clone();
        if let Some(a) = arc {
            let z: Vec<f64> = x.iter().copied().chain([t, sh, p]).collect();
            r.push(dot(a.tau, &z) - dot(a.tau, a.z0) - a.ds);
        }
        let res = max_abs(&r);
        if !res.is_finite() {
            return Err(format!(
                "the orbit's residual is not finite at Newton iteration {iter}"
            ));
        }
        if res < s.tol * max_abs(&x).max(1.0) {
            let (_, seen) = flow_map(sys, p, &x, t, s.dt, true)?;
            return Ok(Orbit {
                x,
                period: t,
                shift: sh,
                p,
                iters: iter,
                integrations,
                residual: res,
                amplitude: seen.range,
                // a standing orbit returns unshifted; its carrier passes through zero, so its
                // phase turn says nothing
                drift: if (sh - sys.l * (sh / sys.l).round()).abs() < STANDING * sys.l {
                    0.0
                } else {
                    seen.drift
                },
            });
        }
        if iter == s.max_iters || (iter > 4 && res > last) {
            break;
        }
        last = res;
        let (xc, tc, sc) = (x.clone(), t, sh);
        let end = shot.end.clone();
        // ∂R/∂p by central differences (arclength steps only)
        let r_p = match arc {
            Some(_) => {
                let h = 1e-6 * p.abs().max(1.0);
                let (up, _) = flow_map(sys, p + h, &xc, tc, s.dt, false)?;
                let (um, _) = flow_map(sys, p - h, &xc, tc, s.dt, false)?;
                integrations += 2;
                let mut d: Vec<f64> = unshift(sys, &up, sc)
                    .iter()
                    .zip(&unshift(sys, &um, sc))
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect();
                for f in 0..sys.nf {
                    if sys.conserved[f] {
                        d[sys.index(f, 0)] = 0.0;
                    }
                }
                d
            }
            None => vec![],
        };
        let mut apply = |v: &[f64]| {
            integrations += 1;
            let mut out = jacobian_product(
                sys,
                p,
                (&xc, tc, sc),
                &end,
                (&f_ref, &d_ref),
                s.dt,
                &v[..n + 2],
            )?;
            if let Some(a) = arc {
                let vp = v[n + 2];
                for (o, d) in out.iter_mut().zip(&r_p) {
                    *o += vp * d;
                }
                out.push(dot(a.tau, v));
            }
            Ok(out)
        };
        let rhs: Vec<f64> = r.iter().map(|v| -v).collect();
        let (step, _) = gmres(&mut apply, &rhs, 1e-10, s.krylov)?;
        // a damped step: at most 10 % of the pattern's size (its largest non-mean coefficient,
        // or 0.1) and 5 % of the period (a long orbit's monodromy can be ill-conditioned, and a
        // wild state may run into a singularity)
        let pattern = (0..sys.nf)
            .flat_map(|f| (1..sys.nact).map(move |m| (f, m)))
            .map(|(f, m)| sys.coef(&x, f, m).norm())
            .fold(0.0, f64::max);
        let lim = (0.1 * pattern.max(0.1) / max_abs(&step[..n]).max(1e-300))
            .min(0.05 * t / step[n].abs().max(1e-300))
            .min(1.0);
        for i in 0..n {
            x[i] += lim * step[i];
        }
        t += lim * step[n];
        sh += lim * step[n + 1];
        if arc.is_some() {
            p += lim * step[n + 2];
        }
        if !(t.is_finite() && t > 0.0) {
            return Err(format!(
                "the period left (0, ∞) at Newton iteration {iter}: the guess is not near an orbit"
            ));
        }
    }
    Err(format!(
        "shooting did not converge: residual {last:.2e} after {} Newton iterations (is the run's state on a periodic orbit, and the period guess within a few per cent?)",
        s.max_iters
    ))
}

/// One orbit of a branch with its multipliers and what changed since the previous one.
#[derive(Debug, Clone, PartialEq)]
pub struct OrbitPoint {
    /// The orbit.
    pub orbit: Orbit,
    /// Its multipliers.
    pub floquet: Floquet,
    /// `fold`, `branch_point` (a real multiplier through +1), `period_doubling` (through −1),
    /// `torus` (a complex pair through the unit circle), since the previous point.
    pub bifurcation: Option<(String, f64)>,
}

/// Why an orbit branch ended, and its points.
#[derive(Debug, Clone, PartialEq)]
pub struct OrbitBranch {
    /// The orbits, in order.
    pub points: Vec<OrbitPoint>,
    /// Why it ended.
    pub stop: crate::Stop,
}

fn crossing(f0: &Floquet, f1: &Floquet) -> Option<String> {
    let count = |f: &Floquet, pred: &dyn Fn(&C) -> bool| {
        f.multipliers
            .iter()
            .filter(|m| m.norm() > 1.0 + 1e-4 && pred(m))
            .count()
    };
    let real_pos = |m: &C| m.im.abs() < 1e-6 && m.re > 0.0;
    let real_neg = |m: &C| m.im.abs() < 1e-6 && m.re < 0.0;
    let complex = |m: &C| m.im.abs() >= 1e-6;
    if count(f0, &real_pos) != count(f1, &real_pos) {
        Some("branch_point".into())
    } else if count(f0, &real_neg) != count(f1, &real_neg) {
        Some("period_doubling".into())
    } else if count(f0, &complex) != count(f1, &complex) {
        Some("torus".into())
    } else {
        None
    }
}

/// One pseudo-arclength corrector from `z0` by `ds` along the unit tangent `tau` of the
/// weighted coordinates `W z` (state, T, s, p; `w` the weights of T and s): predictor
/// `z0 + ds W⁻¹ tau`, arclength row `⟨W tau, z − z0⟩ = ds`.
fn arclength_step(
    sys: &mut System,
    z0: &[f64],
    tau: &[f64],
    (ds, w): (f64, f64),
    s: &OrbitSettings,
) -> Result<Orbit, String> {
    let n = sys.len();
    let mut dir = tau.to_vec();
    let mut row = tau.to_vec();
    for i in [n, n + 1] {
        dir[i] /= w;
        row[i] *= w;
    }
    let guess: Vec<f64> = z0.iter().zip(&dir).map(|(a, t)| a + ds * t).collect();
    let arc = Arclength { tau: &row, z0, ds };
    newton_orbit(
        sys,
        (&guess[..n], guess[n], guess[n + 1], guess[n + 2]),
        Some(&arc),
        s,
    )
}

/// `v` in the weighted coordinates of [`arclength_step`], made a unit vector; and its norm.
fn weighted_unit(v: &[f64], n: usize, w: f64) -> (Vec<f64>, f64) {
    let mut u = v.to_vec();
    u[n] *= w;
    u[n + 1] *= w;
    let len = norm(&u);
    u.iter_mut().for_each(|x| *x /= len);
    (u, len)
}

/// The standing oscillation born at the Hopf point `h` of the homogeneous state: the orbit of
/// amplitude `ds` along the standing eigenvector `Re(v) cos(kx)` (period near `2π/ω`), found
/// with the arclength condition from the Hopf point, and the secant from it (to start
/// [`orbit_branch`]).
///
/// # Errors
/// When the shooting does not converge (try a smaller `ds`).
pub fn orbit_from_hopf(
    sys: &mut System,
    h: &crate::HopfPoint,
    ds: f64,
    s: &OrbitSettings,
) -> Result<(Orbit, Vec<f64>), String> {
    let n = sys.len();
    let mut z0 = sys.homogeneous(h.p)?;
    z0.extend([2.0 * std::f64::consts::PI / h.omega, 0.0, h.p]);
    let mut tau = vec![0.0; n + 3];
    for f in 0..sys.nf {
        tau[sys.index(f, h.mode)] = h.vector[f].re;
    }
    let tn = norm(&tau);
    tau.iter_mut().for_each(|v| *v /= tn);
    let o = arclength_step(sys, &z0, &tau, (ds, 1.0), s).map_err(|e| {
        format!("the first standing oscillation of the Hopf branch: {e}; try a smaller --ds")
    })?;
    let z1: Vec<f64> =
        o.x.iter()
            .copied()
            .chain([o.period, o.shift, o.p])
            .collect();
    let secant = z1.iter().zip(&z0).map(|(a, b)| a - b).collect();
    Ok((o, secant))
}

/// Continues the orbit `start` towards the parameter value `to` by pseudo-arclength with a
/// secant predictor (the first secant `secant`, or from a second orbit at `p + ds`), each
/// orbit's multipliers from Arnoldi. `progress(points, p)` after each point.
///
/// # Errors
/// When the second orbit does not converge.
pub fn orbit_branch(
    sys: &mut System,
    start: Orbit,
    secant: Option<Vec<f64>>,
    to: f64,
    b: &crate::Settings,
    s: &OrbitSettings,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<OrbitBranch, String> {
    let n = sys.len();
    let z_of = |o: &Orbit| -> Vec<f64> {
        o.x.iter()
            .copied()
            .chain([o.period, o.shift, o.p])
            .collect()
    };
    let side = (to - start.p).signum();
    // the arclength measures T and s relative to the starting period: a modulated wave's period
    // can change a thousand times faster than the parameter, and would otherwise set the step
    let w = 1.0 / start.period;
    let fl = floquet(sys, &start, s, b.keep)?;
    let mut points = vec![OrbitPoint {
        orbit: start,
        floquet: fl,
        bifurcation: None,
    }];
    progress(1, points[0].orbit.p);
    let (mut secant, mut ds) = match secant {
        Some(sec) => {
            let ds = weighted_unit(&sec, n, w).1;
            (sec, ds)
        }
        None => {
            // the second orbit at p + ds, the step halved while Newton fails (a branch near its
            // onset changes fast with p)
            let first = points[0].orbit.clone();
            let mut step = b.ds;
            let second = loop {
                match solve_orbit(
                    sys,
                    &first.x,
                    first.period,
                    first.shift,
                    first.p + side * step,
                    s,
                ) {
                    Ok(o) => break o,
                    Err(e) if step * 0.5 < b.ds_min => {
                        return Err(format!(
                            "the second orbit, at {} (a step of {step:.1e}): {e}",
                            first.p + side * step
                        ))
                    }
                    Err(_) => step *= 0.5,
                }
            };
            let sec: Vec<f64> = z_of(&second)
                .iter()
                .zip(&z_of(&first))
                .map(|(a, c)| a - c)
                .collect();
            let fl = floquet(sys, &second, s, b.keep)?;
            points.push(OrbitPoint {
                orbit: second,
                floquet: fl,
                bifurcation: None,
            });
            progress(2, points[1].orbit.p);
            let ds = weighted_unit(&sec, n, w).1;
            (sec, ds)
        }
    };
    let stop = loop {
        if points.len() >= b.max_points {
            break crate::Stop::MaxPoints(b.max_points);
        }
        let last = &points[points.len() - 1].orbit;
        if (last.p - to) * side >= 0.0 {
            break crate::Stop::Reached(last.p);
        }
        let tail = sys.tail(&last.x);
        if tail > b.tail_max {
            break crate::Stop::LostResolution { p: last.p, tail };
        }
        if last.drift != 0.0 {
            let modulation = sys.modulation(&last.x, last.p)?;
            if modulation < RIGID {
                // the modulation's square falls linearly to its Hopf point
                let at = match points.len() {
                    k if k >= 2 => {
                        let prev = &points[k - 2].orbit;
                        let m0 = sys.modulation(&prev.x, prev.p)?.powi(2);
                        let m1 = modulation.powi(2);
                        last.p - m1 * (prev.p - last.p) / (m0 - m1)
                    }
                    _ => f64::NAN,
                };
                break crate::Stop::RigidWave {
                    p: last.p,
                    modulation,
                    at,
                };
            }
        }
        let (tau, _) = weighted_unit(&secant, n, w);
        let z0 = z_of(last);
        let attempt = arclength_step(sys, &z0, &tau, (ds, w), s);
        match attempt {
            Ok(o) => {
                let fl = floquet(sys, &o, s, b.keep)?;
                let z1 = z_of(&o);
                let new_secant: Vec<f64> = z1.iter().zip(&z0).map(|(a, c)| a - c).collect();
                let prev = &points[points.len() - 1];
                let bifurcation = if new_secant[n + 2] * secant[n + 2] < 0.0 {
                    Some(("fold".to_string(), o.p))
                } else {
                    // where the leading multiplier's modulus passes 1, interpolated
                    let lead = |f: &Floquet| f.multipliers.first().map_or(0.0, |m| m.norm()) - 1.0;
                    let (a, b) = (lead(&prev.floquet), lead(&fl));
                    let at = if a != b && a * b <= 0.0 {
                        prev.orbit.p + (o.p - prev.orbit.p) * a / (a - b)
                    } else {
                        0.5 * (prev.orbit.p + o.p)
                    };
                    crossing(&prev.floquet, &fl).map(|k| (k, at))
                };
                let iters = o.iters;
                secant = new_secant;
                points.push(OrbitPoint {
                    orbit: o,
                    floquet: fl,
                    bifurcation,
                });
                progress(points.len(), points[points.len() - 1].orbit.p);
                if iters <= 3 {
                    ds = (ds * 1.5).min(b.ds_max);
                }
            }
            Err(e) => {
                ds *= 0.5;
                if ds < b.ds_min {
                    let _ = e;
                    break crate::Stop::StepTooSmall {
                        p: last.p,
                        ds: 2.0 * ds,
                        residual: f64::NAN,
                    };
                }
            }
        }
    };
    Ok(OrbitBranch { points, stop })
}

/// The Floquet multipliers of `orbit`: Arnoldi on the monodromy operator `S_{−s} DΦ_T` over
/// perturbations that keep the conserved means, with the neutral multipliers (time shift,
/// translation) identified by their Ritz vectors.
///
/// # Errors
/// The model's or the eigen-solver's message.
pub fn floquet(
    sys: &mut System,
    orbit: &Orbit,
    s: &OrbitSettings,
    keep: usize,
) -> Result<Floquet, String> {
    let n = sys.len();
    let (phi, _) = flow_map(sys, orbit.p, &orbit.x, orbit.period, s.dt, false)?;
    let end = unshift(sys, &phi, orbit.shift);
    let kept = |v: &mut [f64]| {
        for f in 0..sys.nf {
            if sys.conserved[f] {
                v[sys.index(f, 0)] = 0.0;
            }
        }
    };
    let m = s.arnoldi.min(n - 1);
    // a deterministic start with every mode present
    let mut v0: Vec<f64> = (0..n)
        .map(|i| ((i as f64 * 0.618_034).fract() - 0.5) * (1.0 + (i % 7) as f64))
        .collect();
    kept(&mut v0);
    let b = norm(&v0);
    let mut v: Vec<Vec<f64>> = vec![v0.iter().map(|x| x / b).collect()];
    let mut h = vec![vec![0.0; m]; m];
    let mut size = m;
    for k in 0..m {
        let vk = &v[k];
        let eps = 1e-7 * max_abs(&orbit.x).max(1.0) / max_abs(vk);
        let xp: Vec<f64> = orbit.x.iter().zip(vk).map(|(a, b)| a + eps * b).collect();
        let (phip, _) = flow_map(sys, orbit.p, &xp, orbit.period, s.dt, false)?;
        let endp = unshift(sys, &phip, orbit.shift);
        let mut w: Vec<f64> = endp.iter().zip(&end).map(|(a, b)| (a - b) / eps).collect();
        kept(&mut w);
        for _ in 0..2 {
            for (i, vi) in v.iter().enumerate() {
                let c = dot(&w, vi);
                h[i][k] += c;
                for (wj, vj) in w.iter_mut().zip(vi) {
                    *wj -= c * vj;
                }
            }
        }
        let hn = norm(&w);
        if k + 1 < m {
            h[k + 1][k] = hn;
        }
        if hn < 1e-13 {
            size = k + 1;
            break;
        }
        if k + 1 < m {
            v.push(w.iter().map(|x| x / hn).collect());
        }
    }
    let hs: Vec<Vec<f64>> = h[..size].iter().map(|r| r[..size].to_vec()).collect();
    let (vals, vecs) = dense::eigen(&hs)?;
    // Ritz vectors, to recognise the neutral directions
    let mut fx = vec![0.0; n];
    sys.flow(&orbit.x, 0.0, orbit.p, &mut fx)?;
    let dx = sys.derivative(&orbit.x);
    let align = |y: &[C], u: &[f64]| {
        let un = norm(u);
        if un == 0.0 {
            return 0.0;
        }
        let dotc: C = y.iter().zip(u).map(|(a, b)| a * b).sum();
        let yn = y.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        dotc.norm() / (un * yn)
    };
    let ritz = |j: usize| -> Vec<C> {
        let mut y = vec![C::new(0.0, 0.0); n];
        for (i, vi) in v.iter().enumerate().take(size) {
            let c = vecs[j][i];
            for (yk, vk) in y.iter_mut().zip(vi) {
                *yk += c * vk;
            }
        }
        y
    };
    // the neutral pair spans {F(U), ∂x U}: a multiplier near 1 whose Ritz vector lies in that
    // span is neutral, named by the direction it is nearer (the two are nearly degenerate, so
    // their Ritz vectors mix)
    let fh: Vec<f64> = fx.iter().map(|v| v / norm(&fx).max(1e-300)).collect();
    let mut dh = dx.clone();
    let c = dot(&dh, &fh);
    dh.iter_mut().zip(&fh).for_each(|(d, f)| *d -= c * f);
    let dn = norm(&dh);
    let basis: Vec<Vec<f64>> = if dn > 1e-12 * norm(&dx).max(1e-300) {
        vec![fh, dh.iter().map(|v| v / dn).collect()]
    } else {
        vec![fh]
    };
    let mut neutral = vec![];
    let mut taken = vec![false; vals.len()];
    let mut names = vec!["time shift", "translation"];
    let mut near: Vec<usize> = (0..vals.len())
        .filter(|&j| (vals[j] - 1.0).norm() < 1e-3)
        .collect();
    near.sort_by(|&a, &b| (vals[a] - 1.0).norm().total_cmp(&(vals[b] - 1.0).norm()));
    for j in near {
        let y = ritz(j);
        let parts: Vec<f64> = basis.iter().map(|u| align(&y, u)).collect();
        let inside = parts.iter().map(|a| a * a).sum::<f64>().sqrt();
        if inside > 0.9 && !names.is_empty() {
            let which = if parts.len() > 1 && parts[1] > parts[0] && names.contains(&"translation")
            {
                "translation"
            } else {
                names[0]
            };
            names.retain(|n| *n != which);
            taken[j] = true;
            neutral.push((vals[j], which.to_string()));
        }
    }
    let mut order: Vec<usize> = (0..vals.len()).filter(|&j| !taken[j]).collect();
    order.sort_by(|&a, &b| vals[b].norm().total_cmp(&vals[a].norm()));
    let unstable = order
        .iter()
        .filter(|&&j| vals[j].norm() > 1.0 + 1e-4)
        .count();
    Ok(Floquet {
        multipliers: order.into_iter().take(keep).map(|j| vals[j]).collect(),
        neutral,
        unstable,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gmres_solves_a_small_nonsymmetric_system() {
        let a = [[4.0, 1.0, 0.0], [-1.0, 3.0, 2.0], [0.5, 0.0, 2.0]];
        let want = [1.0, -2.0, 0.5];
        let b: Vec<f64> = a
            .iter()
            .map(|r| r.iter().zip(&want).map(|(x, y)| x * y).sum())
            .collect();
        let mut apply = |v: &[f64]| {
            Ok(a.iter()
                .map(|r| r.iter().zip(v).map(|(x, y)| x * y).sum())
                .collect())
        };
        let (x, rel) = gmres(&mut apply, &b, 1e-14, 3).expect("solves");
        assert!(rel < 1e-12);
        for (g, w) in x.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12, "{x:?}");
        }
    }
}
