//! Adaptive resolution and honest verdicts: a run that refines itself equals the fixed run at
//! its final grid, snapshots stay on the starting grid, band-limited noise is the same field on
//! every grid, and a run that outgrows its grid is never called a blow-up.

use crate::util::{rel_l2, scene};
use stresslet::model::Status;
use stresslet::run::{prepare, Driver, MemorySink};

/// Steps a scene's own stepper to `t_end` (through a driver, as a run does), returning the
/// driver.
fn drive(name: &str, set: &[&str], t_end: f64) -> Driver<'static> {
    let sc = scene(name, set);
    let mut d = Driver::new(prepare(sc, false).expect("prepare"), vec![]);
    let mut sink = MemorySink::default();
    d.advance(t_end, &mut sink, None, &mut |_, _| Ok(()))
        .expect("advance");
    d
}

/// Largest difference relative to the largest value.
fn rel_max(a: &[f64], b: &[f64]) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    d / b.iter().map(|v| v.abs()).fold(0.0, f64::max)
}

#[test]
fn an_adaptive_run_equals_the_fixed_run_at_its_final_grid() {
    // S1 from its modes: started at n = 128 it refines three times on the way to its
    // singularity; after the last refinement (t ≈ 3.95) it is the n = 1024 run to the
    // time stepper's tolerance (1e-6), and before the first (t ≈ 3.5) to round-off
    // With walls the modes start is not a cosine series (its mirror image has kinks at the
    // walls: each grid holds a different start), so the walls case starts from band-limited
    // noise, a cosine series: it refines at t ≈ 2.10, 2.45, 2.55 and blows up at t0 ≈ 2.631
    for (boundary, ic, checks) in [
        (
            "periodic",
            "initial.kind=\"modes\"",
            vec![(3.0, 1e-9, 0), (4.0, 5e-6, 3)],
        ),
        (
            "walls",
            "initial.kind=\"noise\"",
            vec![(2.0, 1e-9, 0), (2.6, 5e-6, 3)],
        ),
    ] {
        let b = format!("domain.boundary=\"{boundary}\"");
        let amp = "initial.amp=0.2"; // noise only (the modes carry their own amplitudes)
        let extra = if ic.contains("noise") {
            vec![ic, amp]
        } else {
            vec![ic]
        };
        let mut adaptive = vec![
            "domain.n=128",
            "domain.adaptive=true",
            "domain.n_max=1024",
            &b,
        ];
        adaptive.extend(&extra);
        let mut fixed = vec!["domain.n=1024", &b];
        fixed.extend(&extra);
        for (t, bound, levels) in checks {
            let mut a = drive("s1_modes", &adaptive, t);
            let f = drive("s1_modes", &fixed, t);
            assert_eq!(a.stepper().t(), t);
            assert_eq!(a.stepper().refinements(), levels, "{boundary}, t = {t}");
            assert_eq!(a.stepper().grid().len(), 128 << levels);
            // the working fields are the fixed run's (at its points, before the refinements)
            for (fa, ff) in a.fields().iter().zip(f.fields()) {
                let step = ff.len() / fa.len();
                if boundary == "walls" && step > 1 {
                    // cell centres of a coarser grid are not fine centres: the fine run's
                    // series there (the sampling test below checks that path)
                    continue;
                }
                let ff: Vec<f64> = ff.iter().step_by(step).copied().collect();
                let e = rel_max(fa, &ff);
                assert!(
                    e < bound,
                    "{boundary}, t = {t}: working fields differ by {e:e}"
                );
            }
            // snapshots stay on the starting grid; without walls its points are points of
            // the fine grid, where the sample must be the fixed run's value (with walls the
            // centres move: see the next test)
            assert_eq!(a.stepper().output_grid().len(), 128);
            if boundary == "periodic" {
                let out = a.output_fields().to_vec();
                for (fa, ff) in out.iter().zip(f.fields()) {
                    let want: Vec<f64> = ff.iter().step_by(8).copied().collect();
                    let e = rel_max(fa, &want);
                    assert!(e < bound, "t = {t}: output fields differ by {e:e}");
                }
            }
        }
    }
}

#[test]
fn the_walls_output_grid_sample_is_the_series_at_the_cell_centres() {
    // with walls the starting grid's centres (j + ½)L/n are not centres of the refined grid:
    // the sample must be the refined series evaluated there, which a fixed run on the
    // starting grid approximates to its own resolution; check it against the exact series
    // of the same state (values_at of a stepper built on the refined state)
    let set = [
        "domain.n=128",
        "domain.adaptive=true",
        "domain.n_max=512",
        "domain.boundary=\"walls\"",
    ];
    let mut a = drive("s1_modes", &set, 3.9);
    assert!(a.stepper().refinements() >= 1);
    let fine = a.fields().to_vec();
    let fine_x = a.stepper().grid().x().to_vec();
    let out = a.output_fields().to_vec();
    let coarse_x = a.stepper().output_grid().x().to_vec();
    // the mirror-even cosine series of the fine grid values, evaluated by direct sums
    let l = 35.0;
    let n = fine_x.len();
    for (f, o) in fine.iter().zip(&out) {
        let coef: Vec<f64> = (0..n)
            .map(|m| {
                let s: f64 = f
                    .iter()
                    .zip(&fine_x)
                    .map(|(v, x)| v * (std::f64::consts::PI * m as f64 * x / l).cos())
                    .sum();
                if m == 0 {
                    s / n as f64
                } else {
                    2.0 * s / n as f64
                }
            })
            .collect();
        let want: Vec<f64> = coarse_x
            .iter()
            .map(|x| {
                coef.iter()
                    .enumerate()
                    .map(|(m, c)| c * (std::f64::consts::PI * m as f64 * x / l).cos())
                    .sum()
            })
            .collect();
        let e = rel_max(o, &want);
        assert!(e < 1e-10, "sampled series differs by {e:e}");
    }
}

#[test]
fn exponential_s1_passes_its_burst_when_refined_and_is_never_called_a_blowup() {
    // with exponential unbinding, S1 from its modes has a burst near t ≈ 9.6 that n = 2048
    // resolves and coarser grids lose: from n = 512 the adaptive run refines through it and
    // reaches t = 12; the fixed n = 1024 run loses resolution and says so (unresolved), and
    // neither claims a blow-up
    let law = "params.unbinding=\"exponential\"";
    let mut d = drive(
        "s1_modes",
        &[law, "time.t_end=12.0", "domain.adaptive=true"],
        12.0,
    );
    let mut sink = MemorySink::default();
    d.step(&mut sink).expect("end");
    let end = d.end().expect("ended");
    assert_eq!(end.status, Status::Completed, "{:?}", end.reason);
    assert_eq!(d.stepper().t(), 12.0);
    assert!(
        d.stepper().grid().len() >= 2048,
        "n = {}",
        d.stepper().grid().len()
    );
    let sc = scene("s1_modes", &[law, "time.t_end=12.0", "domain.n=1024"]);
    let mut f = Driver::new(prepare(sc, false).expect("prepare"), vec![]);
    f.advance(12.0, &mut sink, None, &mut |_, _| Ok(()))
        .expect("advance");
    let end = f.end().expect("ended");
    assert_eq!(end.status, Status::Unresolved, "{:?}", end.reason);
    assert!(f.stepper().t() > 9.0 && f.stepper().t() < 9.6);
}

#[test]
fn band_limited_noise_starts_every_grid_from_the_same_field() {
    // the scene's initial field at n = 128, 256 and 1024 on the shared points, through the
    // run path (steady state plus noise on φ; the other fields untouched)
    let at = |n: usize| {
        let d = drive(
            "s1",
            &[
                "initial.kind=\"noise\"",
                &format!("domain.n={n}"),
                "time.t_end=1e-3",
            ],
            0.0,
        );
        d.fields().to_vec()
    };
    let (a, b, c) = (at(128), at(256), at(1024));
    for f in 0..a.len() {
        let b2: Vec<f64> = b[f].iter().step_by(2).copied().collect();
        let c8: Vec<f64> = c[f].iter().step_by(8).copied().collect();
        let diff = |u: &[f64], v: &[f64]| {
            u.iter()
                .zip(v)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max)
        };
        assert!(
            diff(&a[f], &b2) < 1e-12 && diff(&a[f], &c8) < 1e-12,
            "field {f}"
        );
    }
    // grid_noise (the bundled scenes' per-point draw) is a different field on each grid
    let g = |n: usize| {
        drive("s1", &[&format!("domain.n={n}"), "time.t_end=1e-3"], 0.0).fields()[2].clone()
    };
    let (g1, g2) = (g(128), g(256));
    let g2s: Vec<f64> = g2.iter().step_by(2).copied().collect();
    assert!(rel_l2(&g1, &g2s) > 0.1);
}

/// The bundled punctum_2d (six long-wave modes peaking at (32.2, 1.4), collapsing near
/// t0 = 4.397 and needing 256²) on an n² grid, fixed or adaptive up to 256².
fn punctum_2d(n: usize, adaptive: bool) -> Vec<String> {
    vec![
        format!("domain.nx={n}"),
        format!("domain.ny={n}"),
        format!("domain.adaptive={adaptive}"),
    ]
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn a_2d_adaptive_run_equals_the_fixed_run_at_its_final_grid() {
    // from 64² the punctum refines to 128² (t ≈ 3.3) and 256² (t ≈ 4.1); at t = 4.2 it is
    // the fixed 256² run to the time tolerance, at t = 3 (unrefined) to the 64² grid's error
    let (a_set, f_set) = (punctum_2d(64, true), punctum_2d(256, false));
    for (t, levels, bound) in [(3.0, 0, 1e-7), (4.2, 2, 1e-6)] {
        let mut a = drive("punctum_2d", &strs(&a_set), t);
        let f = drive("punctum_2d", &strs(&f_set), t);
        assert_eq!(a.stepper().refinements(), levels, "t = {t}");
        let out = a.output_fields().to_vec();
        assert_eq!(a.stepper().output_grid().len(), 64 * 64);
        for (fa, ff) in out.iter().zip(f.fields()) {
            // every fourth node of the 256² grid along both axes
            let want: Vec<f64> = (0..64)
                .flat_map(|i| (0..64).map(move |j| ff[4 * i * 256 + 4 * j]))
                .collect();
            let e = rel_max(fa, &want);
            assert!(e < bound, "t = {t}: {e:e}");
        }
        if levels == 2 {
            for (fa, ff) in a.fields().iter().zip(f.fields()) {
                assert!(rel_max(fa, ff) < bound, "working fields");
            }
        }
    }
}

#[test]
fn a_refined_2d_run_resumed_from_its_checkpoint_is_bit_identical() {
    // checkpoint at t = 3.5 (after the first refinement), restore into a fresh driver of the
    // same scene, continue both to t = 4.3 (after the second)
    let set = punctum_2d(64, true);
    let mut a = drive("punctum_2d", &strs(&set), 3.5);
    assert_eq!(a.stepper().refinements(), 1);
    let ck = a.checkpoint((0, 0));
    let mut b = Driver::new(
        prepare(scene("punctum_2d", &strs(&set)), false).expect("prepare"),
        vec![],
    );
    b.resume(&ck).expect("resume");
    assert_eq!(b.stepper().refinements(), 1);
    let mut sink = MemorySink::default();
    for d in [&mut a, &mut b] {
        d.advance(4.3, &mut sink, None, &mut |_, _| Ok(()))
            .expect("advance");
    }
    assert_eq!(a.stepper().refinements(), 2);
    assert_eq!(b.stepper().refinements(), 2);
    assert_eq!(a.stepper().t().to_bits(), b.stepper().t().to_bits());
    for (fa, fb) in a.fields().iter().zip(b.fields()) {
        assert!(fa.iter().zip(fb).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
    assert_eq!(a.stepper().stats(), b.stepper().stats());
}
