//! Long-run health (ignored by default: `cargo test --release --test integration soak --
//! --ignored --nocapture`). The S3 travelling-wave scene (S3 with ζ̄ = 3.5, η = 1; turnover
//! on) at N = 128, SBDF2 with dt = 0.01, through the full run driver (HDF5 output, diagnostics
//! every step, the blow-up detector): 10^6 steps, t = 10^4. Asserts that the exact invariant
//! ∫ε = 0 holds to round-off, that the masses (set by turnover, not invariants) stay within 1 %
//! over the last half, and that the resident memory does not grow by 2 MiB after the first
//! tenth. What it measured last is in docs/reliability.md (regenerated from this test's report
//! line by the docs recipe `reliability.soak_run`). (S3 itself is damped at η = 1, and with turnover off it collapses
//! near t ≈ 49: neither runs 10^6 interesting steps.) `STRESSLET_SOAK_STEPS` sets the length.

use std::cell::RefCell;
use stresslet::model::Status;
use stresslet::run::{prepare, RunOptions};

fn rss_kib() -> f64 {
    let text = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = text
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .unwrap_or(f64::NAN);
    pages * 4.0
}

#[test]
#[ignore = "a 10^6-step soak (about 2 minutes); run explicitly"]
fn soak_s3_a_million_steps_keeps_invariants_and_memory_flat() {
    let steps: f64 = std::env::var("STRESSLET_SOAK_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e6);
    let dt = 0.01;
    let t_end = steps * dt;
    let set: Vec<String> = [
        "domain.n=128".to_string(),
        "time.scheme=\"sbdf2\"".into(),
        format!("time.dt={dt}"),
        format!("time.t_end={t_end}"),
        format!("output.every={}", t_end / 100.0),
    ]
    .into_iter()
    .chain(
        std::env::var("STRESSLET_SOAK_SET")
            .unwrap_or_default()
            .split_whitespace()
            .map(str::to_string),
    )
    .collect();
    let scene = stresslet::scene::load("travelling", &set).expect("scene");
    let prepared = prepare(scene, false).expect("prepare");
    let dir = tempfile::tempdir().expect("tempdir");
    let samples = RefCell::new(Vec::<(f64, f64)>::new());
    let mut next = 0.0;
    let mut progress = |t: f64, t_end: f64| {
        if t >= next {
            samples.borrow_mut().push((t / dt, rss_kib()));
            next += t_end / 20.0;
        }
    };
    let mut opts = RunOptions::new(dir.path().join("soak"));
    opts.progress = Some(&mut progress);
    let start = std::time::Instant::now();
    let summary = prepared.execute(opts).expect("run");
    let wall = start.elapsed().as_secs_f64();
    assert_eq!(summary.status, Status::Completed, "{:?}", summary.reason);
    let data = stresslet::io::read_run(&dir.path().join("soak/run.h5")).expect("read");
    let col = |name: &str| data.diagnostic(name).expect("diagnostic").to_vec();
    let eps_worst = col("mass_eps").iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // relative range of each mass over the last half of the run
    let drift: Vec<f64> = ["mass_rho", "mass_phi"]
        .iter()
        .map(|n| {
            let c = col(n);
            let h = &c[c.len() / 2..];
            let hi = h.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = h.iter().copied().fold(f64::INFINITY, f64::min);
            (hi - lo) / hi.abs()
        })
        .collect();
    let samples = samples.into_inner();
    let after_warmup: Vec<f64> = samples.iter().skip(2).map(|s| s.1).collect();
    let lo = after_warmup.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = after_warmup.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "soak: {} steps in {wall:.1} s ({:.1} us/step); max |∫ε| {eps_worst:.1e}; relative range of (∫ρ, ∫φ) over the last half {drift:?}; \
         RSS after the first tenth {lo:.0}..{hi:.0} KiB (growth {:.0} KiB); diagnostics rows {}",
        summary.steps,
        1e6 * wall / summary.steps as f64,
        hi - lo,
        data.diagnostic("t").map_or(0, <[f64]>::len)
    );
    eprintln!("soak: RSS samples (step, KiB): {samples:.0?}");
    assert!(summary.steps as f64 >= steps);
    assert!(eps_worst < 1e-10, "∫ε reached {eps_worst}");
    assert!(
        drift.iter().all(|d| *d < 1e-2),
        "masses not stationary: {drift:?}"
    );
    // flat: no more than 2 MiB over the last 90 % of a run that writes 10^6 diagnostic rows
    assert!(hi - lo < 2048.0, "resident memory grew by {} KiB", hi - lo);
}
