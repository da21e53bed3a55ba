//! Classification of a nonlinear run from its snapshots of one field (φ for the mixture).
//!
//! Criteria (documented in `docs/phases.md`), applied in order:
//!
//! 1. `contractile` — the linear theory's mechanical instability (B̃0 ≤ 0).
//! 2. `blowup` — the run was stopped by the blow-up detector; `failed` — it diverged, became
//!    ill posed or could not run.
//! 3. Decay: the envelope of the pattern's RMS amplitude `A(t)` (its maximum over each quarter
//!    of the last half of the run) falls from quarter to quarter, and by at least half or to
//!    below a tenth of its maximum; or `A` ends below 1e-6 of its maximum. Then `damped`
//!    if one of the four strongest Fourier modes (those above 1e-3 of the strongest) oscillates
//!    while it decays (its phase turns by more than π, or its projection changes sign at least
//!    three times), otherwise `stable`. The decay is judged from where the amplitude has halved
//!    to where it falls below 1e-8 of its maximum, each mode only while it is above 1e-8 of the
//!    strongest mode's maximum: beyond, round-off turns the phases at random. So a decay whose slowest mode is real but whose faster modes
//!    oscillate is `damped`, as the linear theory's phase calls it.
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

pub(crate) fn rms_dev(u: &[f64]) -> f64 {
    let n = u.len().max(1) as f64;
    let m = u.iter().sum::<f64>() / n;
    (u.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// A decay is judged down to this fraction of its largest amplitude (round-off is ~1e-16).
const DECAY_FLOOR: f64 = 1e-8;

/// A mode weaker than this fraction of the strongest one is not tested.
const DECAY_RELEVANT: f64 = 1e-3;

/// How many of the strongest modes a decay is tested on.
const DECAY_MODES: usize = 4;

/// The `count` modes of largest summed amplitude over `snaps`, strongest first.
fn strongest_modes(snaps: &[&Vec<f64>], count: usize) -> Vec<usize> {
    let n = snaps.first().map_or(0, |u| u.len());
    let kmax = (n / 2).clamp(2, 64);
    let mut sums: Vec<(usize, f64)> = (1..kmax)
        .map(|m| {
            (
                m,
                snaps.iter().map(|u| coefficient(u, m).norm()).sum::<f64>(),
            )
        })
        .collect();
    sums.sort_by(|a, b| b.1.total_cmp(&a.1));
    sums.into_iter().take(count).map(|(m, _)| m).collect()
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
    classify_with_amplitudes(t, u, &amp, l, status, bt0)
}

/// [`classify`] with the amplitude series given apart from the profiles whose modes and waves
/// are read: a 2D or 3D run's amplitude is its whole field's RMS deviation, its modes those of
/// its profile along x.
pub fn classify_with_amplitudes(
    t: &[f64],
    u: &[Vec<f64>],
    amp: &[f64],
    l: f64,
    status: Status,
    bt0: Option<f64>,
) -> Classified {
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
    // decaying: the envelope of the amplitude (its maximum over each quarter of the last half)
    // falls from quarter to quarter, by half at least over the last half or to below a tenth
    // of its maximum. Read at single times, a slow burst cycle (the amplitude swinging between
    // a tenth of its peak and its peak over hundreds of time units) looked like a decay.
    let envelope: Vec<f64> = (0..4)
        .map(|q| {
            let (a, b) = (half + q * (nt - half) / 4, half + (q + 1) * (nt - half) / 4);
            amp[a..b.max(a + 1)].iter().copied().fold(0.0, f64::max)
        })
        .collect();
    let falling = envelope.windows(2).all(|w| w[1] < w[0]);
    if (falling && (envelope[3] <= 0.5 * envelope[0] || envelope[3] < 0.1 * a_max))
        || a_end < 1e-6 * a_max
    {
        // decaying: does it oscillate on the way down? Judged from where the amplitude has
        // halved to where it reaches DECAY_FLOOR of its maximum (beyond, round-off turns the
        // phases at random), on each of the strongest modes while it is above its own floor
        let from = amp
            .iter()
            .position(|&a| a < 0.5 * a_max)
            .unwrap_or(0)
            .min(nt - 2);
        let to = (from
            + amp[from..]
                .iter()
                .position(|&a| a < DECAY_FLOOR * a_max)
                .unwrap_or(nt - from))
        .max(from + 2)
        .min(nt);
        let window: Vec<&Vec<f64>> = u[from..to].iter().collect();
        let strongest = strongest_modes(&window, DECAY_MODES);
        out.mode = strongest.first().copied().unwrap_or(1);
        out.class = Class::Stable;
        let mut strongest_top = 0.0;
        for &mm in &strongest {
            let cd: Vec<C> = window.iter().map(|s| coefficient(s, mm)).collect();
            let top = cd.iter().map(|z| z.norm()).fold(0.0, f64::max);
            if strongest_top == 0.0 {
                strongest_top = top;
            } else if top < DECAY_RELEVANT * strongest_top {
                // a mode this weak is round-off or nearly: its phases say nothing
                continue;
            }
            let last = cd
                .iter()
                .rposition(|z| z.norm() >= DECAY_FLOOR * strongest_top)
                .map_or(0, |i| i + 1)
                .max(2.min(cd.len()));
            let (phase, _, changes) = track(&cd[..last]);
            let dt = t[from + last - 1] - t[from];
            if phase.abs() > std::f64::consts::PI || changes >= 3 {
                out.class = Class::Damped;
                out.mode = mm;
                out.omega = phase / dt;
                out.period = if changes >= 3 {
                    2.0 * dt / changes as f64
                } else {
                    2.0 * std::f64::consts::PI / out.omega.abs()
                };
                break;
            }
            if mm == out.mode {
                out.omega = phase / dt;
            }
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

    /// A standing oscillation whose amplitude swings slowly between a tenth of its peak and its
    /// peak (a burst cycle, as the exponential law's η = 0.25 runs show) is sustained, not
    /// damped, wherever its last samples fall; a decaying envelope under the same fast
    /// oscillation is damped.
    #[test]
    fn a_slow_burst_cycle_is_not_a_decay() {
        let (n, l) = (64, 35.0);
        let t: Vec<f64> = (0..2001).map(|i| i as f64 * 0.5).collect();
        let k = 2.0 * std::f64::consts::PI * 8.0 / l;
        // the fast swap (period 2.5) puts every sample of the old rule (t = 500, 750, 1000) at
        // a crest, so with phase π they read 0.1, 0.055 and 0.01 of the envelope: "halved
        // over the last half and still falling", which the old rule called a decay
        let w = 2.0 * std::f64::consts::PI / 2.5;
        for phase in [std::f64::consts::PI, 0.0, 1.0, 2.0] {
            let burst = field(
                |x, t| {
                    let env =
                        0.055 + 0.045 * (2.0 * std::f64::consts::PI * t / 200.0 + phase).cos();
                    env * (k * x).cos() * (w * t).cos()
                },
                n,
                l,
                &t,
            );
            let c = classify(&t, &burst, l, Status::Completed, Some(1.0));
            assert_eq!(c.class, Class::Swap, "phase {phase}: {c:?}");
            assert_eq!(c.mode, 8);
        }
        let decay = field(
            |x, t| 0.1 * (-0.004 * t).exp() * (k * x).cos() * (w * t).cos(),
            n,
            l,
            &t,
        );
        assert_eq!(
            classify(&t, &decay, l, Status::Completed, Some(1.0)).class,
            Class::Damped
        );
    }

    /// Round-off (1e-17) on every mode, as a decay to t = 1000 ends.
    fn with_roundoff(u: &mut [Vec<f64>]) {
        let mut z: u64 = 0x9e37_79b9_7f4a_7c15;
        for v in u.iter_mut().flatten() {
            z = z.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            *v += 1e-17 * ((z >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
        }
    }

    #[test]
    fn a_decay_is_judged_above_round_off_on_its_strongest_modes() {
        // decays into round-off by t ≈ 70 and sits there to t = 1000: the round-off's random
        // phases must not make a real decay `damped`
        let (n, l) = (64, 35.0);
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.5).collect();
        let q = 2.0 * std::f64::consts::PI / l;
        let mut real = field(|x, t| 0.1 * (-0.5 * t).exp() * (q * x).cos(), n, l, &t);
        with_roundoff(&mut real);
        let c = classify(&t, &real, l, Status::Completed, Some(1.0));
        assert_eq!((c.class, c.mode), (Class::Stable, 1), "{c:?}");
        // the linear theory's damped case at B = 5, ζ_avg = 2.5: the slowest mode (n = 1,
        // λ = −0.25) is real, mode 2 (λ = −0.50 ± 0.70i) oscillates on the way down
        let mut mixed = field(
            |x, t| {
                0.05 * (-0.25 * t).exp() * (q * x).cos()
                    + 0.05 * (-0.5 * t).exp() * (2.0 * q * x - 0.7 * t).cos()
            },
            n,
            l,
            &t,
        );
        with_roundoff(&mut mixed);
        let c = classify(&t, &mixed, l, Status::Completed, Some(1.0));
        assert_eq!((c.class, c.mode), (Class::Damped, 2), "{c:?}");
        assert!((c.omega.abs() - 0.7).abs() < 0.01, "{c:?}");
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
