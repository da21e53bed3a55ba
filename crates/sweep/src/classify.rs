//! Classification of a nonlinear run from its snapshots of one field (φ for the mixture).
//!
//! Criteria (documented in `docs/phases.md`), applied in order:
//!
//! 1. `contractile` — the linear theory's mechanical instability (B̃0 ≤ 0).
//! 2. `blowup` — the run was stopped by the blow-up detector; `failed` — it diverged, became
//!    ill posed or could not run.
//! 3. Decay: the pattern's RMS amplitude `A(t)` falls by at least half over the last half of
//!    the run and still falls over the last quarter; or it keeps falling through the last half
//!    and ends below a tenth of its maximum; or it ends below 1e-6 of its maximum. Then `damped` if the dominant Fourier mode oscillates while it
//!    decays (its phase turns by more than π/2, or its projection changes sign at least twice),
//!    otherwise `stable`.
//! 4. Sustained pattern, judged on the last half of the run, from the dominant mode's
//!    coefficient `c(t)`:
//!    - `travelling`: `|c|` steady (max/min < 1.3) and its phase turns by more than 2π —
//!      speed `−ω/k` (negative: moving left) — and rigid: every sideband m ± 1 that carries
//!      more than 5 % of the carrier's amplitude turns with the carrier, `ω_j ≈ ω j/m`, so the
//!      profile is still in the frame moving at the carrier's speed;
//!    - `modulated`: travelling by those tests, but a sideband m ± 1 above 5 % of the carrier
//!      turns at another rate: in the carrier's frame it rotates at the modulation frequency
//!      `Ω = |ω_j − ω j/m|`, more than half a turn over the window (`Ω T > π`: a quasi-periodic,
//!      modulated wave); reported with the
//!      carrier speed, `Ω` and the sideband ratio (largest sideband amplitude over the
//!      carrier's);
//!    - `swap`: the projection of `c` on its mean direction changes sign at least twice while
//!      the phase does not drift (less than π net): a standing oscillation; period from the
//!      sign changes;
//!    - `segregation`: the phase still (less than 0.5 rad) and no sign change: a static pattern
//!      (growing or saturated);
//!    - `coexistence`: the first half of that window is `swap` and the second `travelling`.
//!
//!    Anything else sustained is labelled by the nearest of these (turning phase: travelling,
//!    sign changes: swap, else segregation).

use num_complex::Complex64 as C;
use stresslet_model::{Class, Status};

/// A run's class and the numbers behind it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Classified {
    /// stable, damped, segregation, travelling, swap, coexistence, contractile, blowup or
    /// failed
    pub class: Class,
    /// RMS amplitude of the field's deviation from its mean at the end
    pub amplitude: f64,
    /// final amplitude over initial amplitude
    pub growth: f64,
    /// dominant mode number
    pub mode: usize,
    /// angular frequency of the dominant mode's phase (last half)
    pub omega: f64,
    /// pattern speed `−ω/k` (travelling; NaN otherwise)
    pub speed: f64,
    /// oscillation period (swap, damped; NaN otherwise)
    pub period: f64,
    /// largest mean amplitude of the sidebands m ± 1 over the carrier's (travelling and
    /// modulated; NaN otherwise)
    pub sideband_ratio: f64,
    /// angular frequency of the strongest sideband in the carrier's frame (modulated; NaN
    /// otherwise)
    pub modulation_frequency: f64,
}

/// Sidebands weaker than this fraction of the carrier do not count.
const SIDEBAND_FLOOR: f64 = 0.05;

/// Net phase turned by a mode's coefficient (unwrapped).
fn winding(c: &[C]) -> f64 {
    c.windows(2)
        .filter(|w| w[0].norm() > 0.0 && w[1].norm() > 0.0)
        .map(|w| (w[1] / w[0]).arg())
        .sum()
}

/// The sidebands m ± 1 of a travelling carrier: the largest mean amplitude relative to the
/// carrier's, and the co-moving frequency of the strongest one that counts (NaN: none).
fn sidebands(t: &[f64], u: &[Vec<f64>], m: usize, carrier: &[C]) -> (f64, f64) {
    let dt = t[t.len() - 1] - t[0];
    let mean = |c: &[C]| c.iter().map(|z| z.norm()).sum::<f64>() / c.len().max(1) as f64;
    let a_m = mean(carrier);
    let omega_m = winding(carrier) / dt;
    let (mut ratio, mut omega_mod) = (0.0f64, f64::NAN);
    let n = u.first().map_or(0, Vec::len);
    for j in [m.saturating_sub(1), m + 1] {
        if j == 0 || j >= n / 2 {
            continue;
        }
        let c: Vec<C> = u.iter().map(|s| coefficient(s, j)).collect();
        let r = mean(&c) / a_m;
        if r > ratio {
            ratio = r;
            if r > SIDEBAND_FLOOR {
                omega_mod = winding(&c) / dt - omega_m * j as f64 / m as f64;
            }
        }
    }
    (ratio, omega_mod.abs())
}

fn coefficient(u: &[f64], m: usize) -> C {
    let n = u.len();
    let mut s = C::new(0.0, 0.0);
    for (j, &v) in u.iter().enumerate() {
        s += v * C::from_polar(1.0, -2.0 * std::f64::consts::PI * (m * j) as f64 / n as f64);
    }
    s * (2.0 / n as f64)
}

fn rms_dev(u: &[f64]) -> f64 {
    let n = u.len().max(1) as f64;
    let m = u.iter().sum::<f64>() / n;
    (u.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

fn dominant_mode(snaps: &[&Vec<f64>]) -> usize {
    let n = snaps.first().map_or(0, |u| u.len());
    let kmax = (n / 2).clamp(2, 64);
    (1..kmax)
        .max_by(|&a, &b| {
            let s = |m: usize| snaps.iter().map(|u| coefficient(u, m).norm()).sum::<f64>();
            s(a).total_cmp(&s(b))
        })
        .unwrap_or(1)
}

/// Unwrapped phase change, amplitude swing, sign changes of the projection.
fn track(c: &[C]) -> (f64, f64, usize) {
    // the phase of c² halved: a standing wave's sign flips (a jump of π) do not count as drift
    let mut phase = 0.0;
    for w in c.windows(2) {
        if w[0].norm() > 0.0 && w[1].norm() > 0.0 {
            phase += 0.5 * ((w[1] * w[1]) / (w[0] * w[0])).arg();
        }
    }
    let (lo, hi) = c.iter().fold((f64::INFINITY, 0.0f64), |(a, b), z| {
        (a.min(z.norm()), b.max(z.norm()))
    });
    let swing = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    // projection on the mean direction
    let dir = c.iter().fold(C::new(0.0, 0.0), |a, z| a + z * z);
    let axis = if dir.norm() > 0.0 {
        C::from_polar(1.0, -0.5 * dir.arg())
    } else {
        C::new(1.0, 0.0)
    };
    let proj: Vec<f64> = c.iter().map(|z| (z * axis).re).collect();
    let changes = proj.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
    (phase, swing, changes)
}

fn sustained(t: &[f64], c: &[C], k: f64) -> (Class, f64, f64, f64) {
    let dt = t[t.len() - 1] - t[0];
    let (phase, swing, changes) = track(c);
    let omega = phase / dt;
    let period = if changes >= 2 {
        2.0 * dt / changes as f64
    } else {
        f64::NAN
    };
    let turns = phase.abs() > 2.0 * std::f64::consts::PI;
    let class = if turns && swing < 1.3 {
        Class::Travelling
    } else if changes >= 2 && phase.abs() < std::f64::consts::PI {
        Class::Swap
    } else if phase.abs() < 0.5 && changes < 2 {
        Class::Segregation
    } else if turns {
        Class::Travelling
    } else if changes >= 2 {
        Class::Swap
    } else {
        Class::Segregation
    };
    (class, omega, -omega / k, period)
}

/// Classifies a run from snapshot times `t` and snapshots `u` of one field on a periodic box of
/// length `l`; `status` is the run's status and `bt0` the linear B̃0.
pub fn classify(t: &[f64], u: &[Vec<f64>], l: f64, status: Status, bt0: Option<f64>) -> Classified {
    let amp: Vec<f64> = u.iter().map(|s| rms_dev(s)).collect();
    let a_end = amp.last().copied().unwrap_or(f64::NAN);
    let a0 = amp.first().copied().unwrap_or(f64::NAN);
    let mut out = Classified {
        class: Class::Failed,
        amplitude: a_end,
        growth: a_end / a0,
        mode: 0,
        omega: f64::NAN,
        speed: f64::NAN,
        period: f64::NAN,
        sideband_ratio: f64::NAN,
        modulation_frequency: f64::NAN,
    };
    if bt0.is_some_and(|b| b <= 0.0) {
        out.class = Class::Contractile;
        return out;
    }
    match status {
        Status::Blowup => {
            out.class = Class::Blowup;
            return out;
        }
        Status::Completed => {}
        Status::Unresolved => {
            out.class = Class::Unresolved;
            return out;
        }
        Status::Stalled => {
            out.class = Class::Stalled;
            return out;
        }
        _ => return out,
    }
    let nt = t.len();
    if nt < 8 {
        return out;
    }
    let half = nt / 2;
    let last: Vec<&Vec<f64>> = u[half..].iter().collect();
    let m = dominant_mode(&last);
    out.mode = m;
    let k = 2.0 * std::f64::consts::PI * m as f64 / l;
    let c: Vec<C> = u[half..].iter().map(|s| coefficient(s, m)).collect();
    let a_max = amp.iter().copied().fold(0.0, f64::max);
    let q3 = 3 * nt / 4;
    // decaying: the amplitude halves (at least) over the last half and still falls at the end
    let falling = a_end < amp[q3] && amp[q3] < amp[half];
    if (a_end < 0.5 * amp[half] && a_end < amp[q3])
        || (falling && a_end < 0.1 * a_max)
        || a_end < 1e-6 * a_max
    {
        // decaying: does it oscillate on the way down?
        let from = amp
            .iter()
            .position(|&a| a < 0.5 * a_max)
            .unwrap_or(0)
            .min(nt - 2);
        let mm = dominant_mode(&u[from..].iter().collect::<Vec<_>>());
        let cd: Vec<C> = u[from..].iter().map(|s| coefficient(s, mm)).collect();
        let (phase, _, changes) = track(&cd);
        let dt = t[nt - 1] - t[from];
        out.mode = mm;
        out.omega = phase / dt;
        if phase.abs() > 0.5 * std::f64::consts::PI || changes >= 2 {
            out.class = Class::Damped;
            out.period = if changes >= 2 {
                2.0 * dt / changes as f64
            } else {
                2.0 * std::f64::consts::PI / out.omega.abs()
            };
        } else {
            out.class = Class::Stable;
        }
        return out;
    }
    let (class, omega, speed, period) = sustained(&t[half..], &c, k);
    out.omega = omega;
    let h = c.len() / 2;
    let first = sustained(&t[half..half + h], &c[..h], k).0;
    let second = sustained(&t[half + h..], &c[h..], k).0;
    out.class = if first == Class::Swap && second == Class::Travelling {
        Class::Coexistence
    } else {
        class
    };
    match out.class {
        Class::Travelling | Class::Coexistence => out.speed = speed,
        Class::Swap => out.period = period,
        _ => {}
    }
    if out.class == Class::Travelling {
        // rigid, or modulated: do the sidebands turn with the carrier?
        let (ratio, omega_mod) = sidebands(&t[half..], &u[half..], m, &c);
        out.sideband_ratio = ratio;
        let window = t[nt - 1] - t[half];
        if omega_mod * window > std::f64::consts::PI {
            out.class = Class::Modulated;
            out.modulation_frequency = omega_mod;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(f: impl Fn(f64, f64) -> f64, n: usize, l: f64, t: &[f64]) -> Vec<Vec<f64>> {
        t.iter()
            .map(|&tt| (0..n).map(|j| f(j as f64 * l / n as f64, tt)).collect())
            .collect()
    }

    #[test]
    fn synthetic_patterns_get_their_classes() {
        let (n, l) = (64, 35.0);
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.5).collect();
        let k = 2.0 * std::f64::consts::PI * 3.0 / l;
        let trav = field(|x, t| 0.1 * (k * (x + 1.5 * t)).cos(), n, l, &t);
        let c = classify(&t, &trav, l, Status::Completed, Some(1.0));
        assert_eq!(c.class, Class::Travelling);
        assert_eq!(c.mode, 3);
        assert!((c.speed + 1.5).abs() < 1e-6, "{c:?}");
        let swap = field(|x, t| 0.1 * (k * x).cos() * (0.7 * t).cos(), n, l, &t);
        let c = classify(&t, &swap, l, Status::Completed, Some(1.0));
        assert_eq!(c.class, Class::Swap);
        assert!(
            (c.period - 2.0 * std::f64::consts::PI / 0.7).abs() < 0.5,
            "{c:?}"
        );
        let seg = field(|x, _| 0.3 * (k * x).cos(), n, l, &t);
        assert_eq!(
            classify(&t, &seg, l, Status::Completed, Some(1.0)).class,
            Class::Segregation
        );
        let damped = field(
            |x, t| 0.1 * (-0.1 * t).exp() * (k * x - 1.1 * t).cos(),
            n,
            l,
            &t,
        );
        assert_eq!(
            classify(&t, &damped, l, Status::Completed, Some(1.0)).class,
            Class::Damped
        );
        let stable = field(|x, t| 0.1 * (-0.1 * t).exp() * (k * x).cos(), n, l, &t);
        assert_eq!(
            classify(&t, &stable, l, Status::Completed, Some(1.0)).class,
            Class::Stable
        );
        let coex = field(
            |x, t| {
                if t < 75.0 {
                    0.1 * (k * x).cos() * (0.7 * t).cos()
                } else {
                    0.1 * (k * (x + 1.5 * t)).cos()
                }
            },
            n,
            l,
            &t,
        );
        assert_eq!(
            classify(&t, &coex, l, Status::Completed, Some(1.0)).class,
            Class::Coexistence
        );
        assert_eq!(
            classify(&t, &seg, l, Status::Blowup, Some(1.0)).class,
            Class::Blowup
        );
        assert_eq!(
            classify(&t, &seg, l, Status::Unresolved, Some(1.0)).class,
            Class::Unresolved
        );
        assert_eq!(
            classify(&t, &seg, l, Status::Diverged, Some(1.0)).class,
            Class::Failed
        );
        assert_eq!(
            classify(&t, &seg, l, Status::Completed, Some(-1.0)).class,
            Class::Contractile
        );
    }

    #[test]
    fn a_rigid_wave_with_sidebands_is_travelling_and_a_modulated_one_is_not() {
        // carrier mode 5 with sidebands 4 and 6 at a quarter of its amplitude (the B = 4,
        // ζ_avg = 3.5 attractor's spectrum)
        let (n, l) = (64, 35.0);
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.25).collect();
        let q = 2.0 * std::f64::consts::PI / l;
        let w5 = 0.9;
        // rigid: every mode turns at ω_j = ω5 j/5 (the profile moves at one speed)
        let rigid = field(
            |x, t| {
                let s = x - w5 / (5.0 * q) * t;
                (5.0 * q * s).cos() + 0.25 * (4.0 * q * s).cos() + 0.25 * (6.0 * q * s).cos()
            },
            n,
            l,
            &t,
        );
        let c = classify(&t, &rigid, l, Status::Completed, Some(1.0));
        assert_eq!(c.class, Class::Travelling, "{c:?}");
        assert!((c.sideband_ratio - 0.25).abs() < 0.01, "{c:?}");
        assert!((c.speed - w5 / (5.0 * q)).abs() < 1e-6, "{c:?}");
        // modulated: frequencies in arithmetic progression ω5 ∓ Δ with Δ ≠ ω5/5, so in the
        // carrier's frame the sidebands turn at |Δ − ω5/5| = 0.3
        let d = w5 / 5.0 + 0.3;
        let modulated = field(
            |x, t| {
                (5.0 * q * x - w5 * t).cos()
                    + 0.25 * (4.0 * q * x - (w5 - d) * t).cos()
                    + 0.25 * (6.0 * q * x - (w5 + d) * t).cos()
            },
            n,
            l,
            &t,
        );
        let c = classify(&t, &modulated, l, Status::Completed, Some(1.0));
        assert_eq!(c.class, Class::Modulated, "{c:?}");
        assert!((c.modulation_frequency - 0.3).abs() < 0.01, "{c:?}");
        assert!((c.sideband_ratio - 0.25).abs() < 0.01, "{c:?}");
        // carrier speed: the carrier's phase speed, to the window's resolution
        assert!((c.speed - w5 / (5.0 * q)).abs() < 1e-6, "{c:?}");
        // weak sidebands (2 % of the carrier) do not make a wave modulated
        let weak = field(
            |x, t| (5.0 * q * x - w5 * t).cos() + 0.02 * (6.0 * q * x - (w5 + d) * t).cos(),
            n,
            l,
            &t,
        );
        assert_eq!(
            classify(&t, &weak, l, Status::Completed, Some(1.0)).class,
            Class::Travelling
        );
    }
}
