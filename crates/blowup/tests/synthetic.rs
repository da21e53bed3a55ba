//! The estimator on synthetic divergences: exact power laws with multiplicative noise.

use stresslet_blowup::{estimate, Sample};

/// Deterministic standard normals (SplitMix64 + Box–Muller).
struct Normal(u64);
impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Samples on an adaptive-looking clock: steps shrink in proportion to t0 − t, as an adaptive
/// stepper's do near a singularity, down to (t0 − t)/t0 = 1e-4.
fn series(t0: f64, p: f64, r: f64, noise: f64, seed: u64) -> Vec<Sample> {
    let mut g = Normal(seed);
    let mut out = vec![];
    let mut t = 0.0;
    while t0 - t > 1e-4 * t0 {
        let tau = t0 - t;
        out.push(Sample {
            t,
            value: 0.8 * tau.powf(-p) * (noise * g.next()).exp(),
            base: 0.0,
            x: 12.0 + 0.01 * noise * g.next(),
            y: f64::NAN,
            z: f64::NAN,
            width: 0.5 * tau.powf(r) * (noise * g.next()).exp(),
        });
        t += (0.02 * tau).min(0.01);
    }
    out
}

#[test]
fn t0_within_half_a_percent_and_p_within_two_hundredths() {
    for (k, &p) in [1.0 / 3.0, 0.5, 1.0, 2.0].iter().enumerate() {
        for &noise in &[0.0, 0.01, 0.03] {
            let t0 = 4.2;
            let s = series(t0, p, 1.0 / 3.0, noise, 7 + k as u64);
            let e = estimate(&s, 10.0, 400, Some(35.0)).expect("a divergence is found");
            // one line per case for docs/blowup.md's table (docs/scripts/regen.py reads them
            // with --nocapture)
            eprintln!(
                "synthetic p={p} noise={noise} t0_error={:e} t0_err={:e} p_error={:e} p_err={:e} r={}",
                (e.t0 - t0).abs(),
                e.t0_err,
                (e.p - p).abs(),
                e.p_err,
                e.r
            );
            assert!(
                (e.t0 - t0).abs() < 0.005 * t0,
                "p = {p}, noise {noise}: t0 = {} ± {}",
                e.t0,
                e.t0_err
            );
            assert!(
                (e.p - p).abs() < 0.02,
                "p = {p}, noise {noise}: p = {} ± {}",
                e.p,
                e.p_err
            );
            assert!((e.r - 1.0 / 3.0).abs() < 0.02, "r = {} ± {}", e.r, e.r_err);
            assert!((e.x0 - 12.0).abs() < 0.01);
            // the stated uncertainty covers the actual error (within a factor 3)
            assert!(
                (e.t0 - t0).abs() <= 3.0 * e.t0_err + 1e-9,
                "t0 error {} vs stated {}",
                (e.t0 - t0).abs(),
                e.t0_err
            );
            assert!((e.p - p).abs() <= 3.0 * e.p_err + 1e-9);
            // the robust check agrees
            assert!((e.t0_linear - t0).abs() < 0.01 * t0, "{e:?}");
        }
    }
}

#[test]
fn exponential_growth_is_not_reported_as_a_blowup() {
    let s: Vec<Sample> = (0..400)
        .map(|i| {
            let t = i as f64 * 0.02;
            Sample {
                t,
                value: 1e-3 * (1.1 * t).exp(),
                base: 0.0,
                x: 3.0,
                y: f64::NAN,
                z: f64::NAN,
                width: 2.0,
            }
        })
        .collect();
    if let Some(e) = estimate(&s, 10.0, 400, None) {
        // whatever the fit finds, t0 is not within one window span ahead
        assert!(e.t0 - e.t_last > e.t_last - e.t_first, "{e:?}");
    }
}
