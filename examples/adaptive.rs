//! The numbers of docs/adaptive.md: band-limited noise across grids, adaptive runs against
//! fixed ones at their final grid (1D periodic, 1D walls, 2D), the honest verdicts of the
//! exponential-law S1, and the travelling scene's modulated wave from band-limited noise at
//! two resolutions. Run with `cargo run --release --example adaptive` (about a minute).

#![allow(clippy::print_stdout)]

use std::time::Instant;
use stresslet::run::{prepare, Driver, MemorySink};

/// Runs a bundled scene with overrides to `t` (or its end), returning the driver and seconds.
fn run(name: &str, set: &[String], t: f64) -> (Driver<'static>, f64) {
    let sc = stresslet::scene::load(name, set).expect("scene");
    let start = Instant::now();
    let mut d = Driver::new(prepare(sc, false).expect("prepare"), vec![]);
    let mut sink = MemorySink::default();
    d.advance(t, &mut sink, None, &mut |_, _| Ok(()))
        .expect("advance");
    (d, start.elapsed().as_secs_f64())
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn rel_max(a: &[f64], b: &[f64]) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    d / b.iter().map(|v| v.abs()).fold(0.0, f64::max)
}

/// Status, t, the working n and the blow-up verdict of a finished run.
fn outcome(d: &Driver) -> String {
    let e = d.end();
    format!(
        "{} at t = {:.4}, n = {}{}",
        e.map_or("running".into(), |e| e.status.to_string()),
        d.stepper().t(),
        d.stepper().grid().domain().nx(),
        e.and_then(|e| e.reason.as_ref())
            .and_then(|r| r.split("; ").nth(1))
            .map_or(String::new(), |r| format!(" ({r})"))
    )
}

fn main() {
    println!("## Band-limited noise\n");
    let noise = |n: usize| {
        let set = strings(&["initial.kind=\"noise\"", &format!("domain.n={n}")]);
        let (d, _) = run("s1", &set, 0.0);
        d.fields()[2].clone()
    };
    let (a, b, c) = (noise(128), noise(256), noise(1024));
    let b2: Vec<f64> = b.iter().step_by(2).copied().collect();
    let c8: Vec<f64> = c.iter().step_by(8).copied().collect();
    println!(
        "S1 phi at t = 0, shared points: max |128 - 256| = {:.1e}, max |128 - 1024| = {:.1e}\n",
        a.iter()
            .zip(&b2)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max),
        a.iter()
            .zip(&c8)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    );

    println!("## Adaptive against fixed (S1 from its modes, tol 1e-6)\n");
    println!("| case | t | refinements | max rel. difference | adaptive s | fixed s |");
    println!("|---|---|---|---|---|---|");
    for (label, base, checks) in [
        ("periodic, 128 → 1024", vec![], vec![3.0, 3.95, 4.0]),
        (
            "walls, noise, 128 → 1024",
            vec![
                "domain.boundary=\"walls\"",
                "initial.kind=\"noise\"",
                "initial.amp=0.2",
            ],
            vec![2.0, 2.6],
        ),
    ] {
        for t in checks {
            let mut ad = base.clone();
            ad.extend(["domain.n=128", "domain.adaptive=true", "domain.n_max=1024"]);
            let mut fx = base.clone();
            fx.push("domain.n=1024");
            let (a, ta) = run("s1_modes", &strings(&ad), t);
            let (f, tf) = run("s1_modes", &strings(&fx), t);
            let levels = a.stepper().refinements();
            // compare where the grids share points: the working grid once refined to 1024,
            // else the fixed run sampled at the coarse nodes (periodic only)
            let e = if levels == 3 {
                rel_max(&a.fields()[2], &f.fields()[2])
            } else if base.is_empty() {
                let step = 1024 / a.fields()[2].len();
                let ff: Vec<f64> = f.fields()[2].iter().step_by(step).copied().collect();
                rel_max(&a.fields()[2], &ff)
            } else {
                f64::NAN
            };
            println!("| {label} | {t} | {levels} | {e:.1e} | {ta:.3} | {tf:.3} |");
        }
    }

    println!("\n## Exponential unbinding, S1 from its modes, to t = 12\n");
    let law = "params.unbinding=\"exponential\"";
    for (label, set) in [
        (
            "adaptive from 512",
            vec![law, "time.t_end=12.0", "domain.adaptive=true"],
        ),
        ("fixed 1024", vec![law, "time.t_end=12.0", "domain.n=1024"]),
        ("fixed 2048", vec![law, "time.t_end=12.0", "domain.n=2048"]),
    ] {
        let (d, s) = run("s1_modes", &strings(&set), 12.0);
        println!("- {label}: {} [{s:.1} s]", outcome(&d));
    }

    println!("\n## 2D: the punctum at (32.2, 1.4)\n");
    // the bundled punctum_2d: six long-wave modes peaking at (32.2, 1.4)
    let base = |n: usize| {
        vec![
            format!("domain.nx={n}"),
            format!("domain.ny={n}"),
            "domain.adaptive=false".to_string(),
        ]
    };
    let ad: Vec<String> = vec![];
    let (a, ta) = run("punctum_2d", &ad, 4.2);
    let (f, tf) = run("punctum_2d", &base(256), 4.2);
    println!(
        "at t = 4.2: refinements {}, max rel. difference of phi against fixed 256² {:.1e} ({ta:.1} s against {tf:.1} s)",
        a.stepper().refinements(),
        rel_max(&a.fields()[2], &f.fields()[2])
    );
    for (label, set) in [
        ("adaptive 64 → 256", ad),
        ("fixed 64²", base(64)),
        ("fixed 256²", base(256)),
    ] {
        let (d, s) = run("punctum_2d", &set, 8.0);
        println!("- {label}: {} [{s:.1} s]", outcome(&d));
    }

    println!("\n## The travelling scene from band-limited noise, t = 1500\n");
    println!("(`stresslet sweep` on `travelling` with `initial.kind = \"noise\"`, n = 128 and 256: see docs/adaptive.md)");
}
