//! The free cell (diffuse domain): the passive benchmark against the exact free disk, the
//! periodic sheet recovered with ψ = 1, mass and no flux in a closed cell, and the anchors'
//! reactions against the force balance integrated over the box.

use crate::util::{advance, fixed};
use std::sync::Arc;
use stresslet::imex::TimeConfig;
use stresslet::model::{Mixture, MixtureParams, Stepper};
use stresslet::spectral2d::{
    free_cell_equilibrium, AnchorSpot, FreeCellConfig, Spectral2dConfig, Spectral2dStepper,
};

/// ψ = ½(1 − tanh(2d/w)) of the signed distance d to a disk of radius `r` centred at (cx, cy)
/// on an n × n grid of the box l × l, and r² from the centre.
fn disk(n: usize, l: f64, (cx, cy): (f64, f64), r: f64, w: f64) -> (Vec<f64>, Vec<f64>) {
    let h = l / n as f64;
    let (mut psi, mut r2) = (vec![0.0; n * n], vec![0.0; n * n]);
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (j as f64 * h - cx, i as f64 * h - cy);
            let d = (x * x + y * y).sqrt() - r;
            psi[i * n + j] = 0.5 * (1.0 - (2.0 * d / w).tanh());
            r2[i * n + j] = x * x + y * y;
        }
    }
    (psi, r2)
}

/// The free disk's radial displacement under the active pressure p = a r² (plane elasticity,
/// traction-free rim at R): ε = C0 − p/(B + μ), u_r = C0 r/2 − a r³/(4(B + μ)),
/// C0 = −a R² μ/(2B(B + μ)).
fn exact_ur(r: f64, a: f64, radius: f64, b: f64, mu: f64) -> f64 {
    let c0 = -a * radius * radius * mu / (2.0 * b * (b + mu));
    c0 * r / 2.0 - a * r.powi(3) / (4.0 * (b + mu))
}

const L: f64 = 20.0;
const R: f64 = 6.0;
const B: f64 = 2.0;
const MU: f64 = 1.0;
const A: f64 = 0.01;

/// The diffuse-domain equilibrium of the disk under p = a r² ψ at n, w, δ, and its largest
/// displacement error against the exact one inside r < R − 2.5 (two of the widest interfaces
/// from the rim), with the scale max |u_r| there.
fn disk_error(n: usize, w: f64, delta: f64) -> (f64, f64, (Vec<f64>, Vec<f64>)) {
    let (psi, r2) = disk(n, L, (L / 2.0, L / 2.0), R, w);
    let p: Vec<f64> = r2.iter().zip(&psi).map(|(r2, s)| A * r2 * s).collect();
    let (ux, uy, it, failed) =
        free_cell_equilibrium((n, n), (L, L), &psi, delta, (B, MU), &p, 1e-11, 20000);
    assert!(
        !failed,
        "n {n}: the solve missed its tolerance after {it} iterations"
    );
    let h = L / n as f64;
    let (mut err, mut scale) = (0.0f64, 0.0f64);
    for (q, r2) in r2.iter().enumerate() {
        let r = r2.sqrt();
        if r < R - 2.5 && r > 0.0 {
            let (x, y) = ((q % n) as f64 * h - L / 2.0, (q / n) as f64 * h - L / 2.0);
            let ur = exact_ur(r, A, R, B, MU);
            let e = ((ux[q] - ur * x / r).powi(2) + (uy[q] - ur * y / r).powi(2)).sqrt();
            err = err.max(e);
            scale = scale.max(ur.abs());
        }
    }
    (err, scale, (ux, uy))
}

#[test]
fn a_free_disk_under_active_pressure_converges_to_the_exact_displacement_at_first_order_in_w() {
    // w = 4 grid cells halves with the grid; δ = 1e-4 is below the w error
    let runs: Vec<(f64, f64)> = [(64, 1.25), (128, 0.625), (256, 0.3125)]
        .into_iter()
        .map(|(n, w)| {
            let (e, s, _) = disk_error(n, w, 1e-4);
            eprintln!("free disk: n = {n}, w = {w}: max |u − u_exact| = {e:.4e} (max |u| {s:.4e} in r < R − 2.5)");
            (w, e)
        })
        .collect();
    let orders: Vec<f64> = runs
        .windows(2)
        .map(|p| (p[0].1 / p[1].1).ln() / (p[0].0 / p[1].0).ln())
        .collect();
    eprintln!("free disk: orders in w {orders:.3?}");
    // measured: 8.92e-3, 4.94e-3, 2.61e-3 (orders 0.85, 0.92): first order in w, as the
    // diffuse-domain method with weighted stresses is for a traction condition
    assert!(runs[2].1 < 3.5e-3, "error at w = 0.3125: {:.3e}", runs[2].1);
    assert!(
        orders[0] > 0.7 && orders[1] > 0.8 && orders[1] < 1.2,
        "{orders:?}"
    );
}

/// The largest difference of two displacement fields inside r < R − 2.5.
fn inside_difference(n: usize, a: &(Vec<f64>, Vec<f64>), b: &(Vec<f64>, Vec<f64>)) -> f64 {
    let h = L / n as f64;
    (0..n * n)
        .filter(|q| {
            let (x, y) = ((q % n) as f64 * h - L / 2.0, (q / n) as f64 * h - L / 2.0);
            (x * x + y * y).sqrt() < R - 2.5
        })
        .map(|q| ((a.0[q] - b.0[q]).powi(2) + (a.1[q] - b.1[q]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn the_residual_outside_a_free_disk_costs_an_error_linear_in_delta() {
    // at n = 128, w = 0.625: the displacement's change from δ = 1e-5, for δ = 1e-2 and 1e-3
    let (w_err, _, base) = disk_error(128, 0.625, 1e-5);
    let change = |delta: f64| inside_difference(128, &disk_error(128, 0.625, delta).2, &base);
    let (c2, c3) = (change(1e-2), change(1e-3));
    eprintln!("free disk: change from delta = 1e-5: {c2:.4e} (1e-2), {c3:.4e} (1e-3); the w error {w_err:.4e}");
    let ratio = c2 / c3;
    assert!(ratio > 7.0 && ratio < 13.0, "ratio {ratio}");
    // at the default δ = 1e-2 the residual's error is below the interface's at w = 4h
    assert!(c2 < w_err, "{c2:.3e} vs {w_err:.3e}");
}

#[test]
fn a_masked_sheet_holds_the_disk_that_a_free_boundary_lets_contract() {
    // δ = 1: the same elastomer outside (the masked sheet's problem) barely lets the disk move
    let (n, w) = (128, 0.625);
    let (_, scale, free) = disk_error(n, w, 1e-4);
    let (_, _, sheet) = disk_error(n, w, 1.0);
    let zero = (vec![0.0; n * n], vec![0.0; n * n]);
    let (moved_free, moved_sheet) = (
        inside_difference(n, &free, &zero),
        inside_difference(n, &sheet, &zero),
    );
    eprintln!("free disk: largest |u| inside: free {moved_free:.4e} (exact {scale:.4e}), sheet {moved_sheet:.4e}");
    assert!((moved_free - scale).abs() < 0.1 * scale);
    assert!(moved_sheet < 0.25 * scale);
}

fn config(n: usize, time: TimeConfig, free: Option<FreeCellConfig>) -> Spectral2dConfig {
    Spectral2dConfig {
        nx: n,
        ny: n,
        lx: L,
        ly: L,
        mu: 1.0,
        eta_s: 0.5,
        dealias: true,
        time,
        mask: None,
        kappa: None,
        refine: None,
        coefficients: None,
        free,
    }
}

/// Smooth initial fields (ε, ρ, φ) on the n × n grid: the model's homogeneous ρ0, φ0 with a
/// few modes.
fn initial(model: &Mixture, n: usize) -> Vec<Vec<f64>> {
    let h = stresslet::model::Model::steady_state(model);
    initial_about(h[1], h[2], n)
}

/// Smooth initial fields (ε, ρ, φ) on the n × n grid about (ρ0, φ0).
fn initial_about(r0: f64, f0: f64, n: usize) -> Vec<Vec<f64>> {
    let k = 2.0 * std::f64::consts::PI / L;
    let at = |q: usize| ((q % n) as f64 * L / n as f64, (q / n) as f64 * L / n as f64);
    vec![
        vec![0.0; n * n],
        (0..n * n)
            .map(|q| {
                let (x, y) = at(q);
                r0 * (1.0 + 0.05 * (2.0 * k * x).cos() * (k * y).sin())
            })
            .collect(),
        (0..n * n)
            .map(|q| {
                let (x, y) = at(q);
                f0 * (1.0 + 0.1 * (3.0 * k * x + 1.0).sin() * (2.0 * k * y).cos())
            })
            .collect(),
    ]
}

#[test]
fn with_psi_one_everywhere_the_free_cell_is_the_periodic_sheet() {
    let n = 32;
    let model = Arc::new(Mixture::new(MixtureParams::default()).expect("params"));
    let ic = initial(&model, n);
    let free = FreeCellConfig {
        psi: vec![1.0; n * n],
        residual: 1e-2,
        anchors: vec![],
        tol: 1e-13,
        max_iter: 100,
    };
    let mut a = Spectral2dStepper::new(model.clone(), config(n, fixed(0.01), None), &ic).unwrap();
    let mut b = Spectral2dStepper::new(model, config(n, fixed(0.01), Some(free)), &ic).unwrap();
    advance(&mut a, 1.0);
    advance(&mut b, 1.0);
    let (mut fa, mut fb) = (vec![], vec![]);
    a.fields_into(&mut fa);
    b.fields_into(&mut fb);
    for f in 0..3 {
        let scale = fa[f].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = fa[f]
            .iter()
            .zip(&fb[f])
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        eprintln!("psi = 1: field {f}: max difference {diff:.3e} (scale {scale:.3e})");
        assert!(diff < 1e-10 * scale.max(1.0), "field {f}: {diff:.3e}");
    }
}

/// A free disk (radius R, interface 4h) on an n × n grid, with these anchors.
fn free_disk(n: usize, anchors: Vec<AnchorSpot>) -> FreeCellConfig {
    let (psi, _) = disk(n, L, (L / 2.0, L / 2.0), R, 4.0 * L / n as f64);
    FreeCellConfig {
        psi,
        residual: 1e-2,
        anchors,
        tol: 1e-10,
        max_iter: 2000,
    }
}

/// Where a grid point counts as outside the cell: ψ below this.
const OUTSIDE: f64 = 1e-2;

#[test]
fn a_free_cell_keeps_its_mass_to_round_off_and_inside_its_boundary() {
    let n = 64;
    // contractile, below the segregation instability, no turnover
    let p = MixtureParams {
        turnover: false,
        zeta_avg: 0.5,
        zeta_rel: 0.2,
        ..MixtureParams::default()
    };
    let model = Arc::new(Mixture::new(p).expect("params"));
    let ic = initial_about(1.0, 0.5, n);
    let cfg = free_disk(n, vec![]);
    let psi = cfg.psi.clone();
    let time = TimeConfig {
        tol: Some(1e-6),
        dt_max: 0.1,
        ..fixed(1e-3)
    };
    let mut st = Spectral2dStepper::new(model, config(n, time, Some(cfg)), &ic).unwrap();
    let masses = |st: &mut Spectral2dStepper| {
        let mut f = vec![];
        st.fields_into(&mut f);
        let total: Vec<f64> = (1..3).map(|k| f[k].iter().sum::<f64>()).collect();
        let outside: Vec<f64> = (1..3)
            .map(|k| {
                f[k].iter()
                    .zip(&psi)
                    .filter(|(_, s)| **s < OUTSIDE)
                    .map(|(c, _)| c)
                    .sum::<f64>()
            })
            .collect();
        (total, outside)
    };
    let (m0, out0) = masses(&mut st);
    advance(&mut st, 2.0);
    let (m1, out1) = masses(&mut st);
    for k in 0..2 {
        let drift = (m1[k] - m0[k]).abs() / m0[k];
        eprintln!(
            "free cell: species {k}: mass drift {drift:.2e}; outside (psi < {OUTSIDE}) {:.3e} of it at t = 0, {:.3e} at t = 2",
            out0[k] / m0[k],
            out1[k] / m1[k]
        );
        assert!(drift < 1e-12, "species {k}: {drift:.3e}");
        // what starts outside is the indicator's tail; the drift keeps it from growing
        assert!(
            out1[k] / m1[k] <= out0[k] / m0[k],
            "species {k}: {:.3e}",
            out1[k] / m1[k]
        );
    }
    let (solves, iterations, failed) = st.force_balance_stats().unwrap();
    eprintln!(
        "free cell: {solves} solves, {:.1} iterations each",
        iterations as f64 / solves as f64
    );
    assert!(!failed);
}

#[test]
fn the_anchors_reactions_balance_the_substrate_friction_and_hold_the_cell_in_tension() {
    let n = 64;
    let h = L / n as f64;
    // a contractile disk below its instability, held at two points of its rim
    let p = MixtureParams {
        zeta_avg: 0.5,
        zeta_rel: 0.2,
        ..MixtureParams::default()
    };
    let model = Arc::new(Mixture::new(p).expect("params"));
    let ic = initial(&model, n);
    let spot = |x0: f64, y0: f64| AnchorSpot {
        profile: (0..n * n)
            .map(|q| {
                let (x, y) = ((q % n) as f64 * h, (q / n) as f64 * h);
                let d = ((x - x0).powi(2) + (y - y0).powi(2)).sqrt() - 0.8;
                0.5 * (1.0 - (2.0 * d / (4.0 * h)).tanh())
            })
            .collect(),
        kappa: 200.0,
        friction: 0.0,
    };
    let anchors = vec![
        spot(L / 2.0 - R + 0.8, L / 2.0),
        spot(L / 2.0 + R - 0.8, L / 2.0),
    ];
    let time = TimeConfig {
        tol: Some(1e-6),
        dt_max: 0.2,
        ..fixed(1e-3)
    };
    let mut st =
        Spectral2dStepper::new(model, config(n, time, Some(free_disk(n, anchors))), &ic).unwrap();
    let mut last = [[0.0; 2]; 2];
    for t in [0.5, 1.0] {
        advance(&mut st, t);
        let (solves, iterations, _) = st.force_balance_stats().unwrap();
        eprintln!(
            "anchors: {} steps, {solves} solves, {:.1} iterations each",
            st.stats().accepted,
            iterations as f64 / solves as f64
        );
        let (forces, friction) = st.anchor_forces().unwrap();
        let sum = [forces[0][0] + forces[1][0], forces[0][1] + forces[1][1]];
        let scale = forces[0][0].abs().max(forces[0][1].abs());
        eprintln!(
            "anchors at t = {t}: P1 = {:?}, P2 = {:?}, sum {sum:?}, friction {friction:?}",
            forces[0], forces[1]
        );
        for c in 0..2 {
            assert!(
                (sum[c] - friction[c]).abs() < 1e-6 * scale,
                "t {t}: {sum:?} vs {friction:?}"
            );
        }
        last = [forces[0], forces[1]];
    }
    // the contracting disk pulls the anchors inward: each reaction points outward along the
    // axis, and the two are opposite once the flow has slowed (the tension across the cell)
    let [p1, p2] = last;
    assert!(p1[0] < -1.0 && p2[0] > 1.0, "{p1:?} {p2:?}");
    assert!((p1[0] + p2[0]).abs() < 1e-9 * p1[0].abs(), "{p1:?} {p2:?}");
    assert!(p1[1].abs() < 1e-2 * p1[0].abs(), "{p1:?}");
}

/// The error a scene's overrides get.
fn refused(scene: &str, set: &[&str]) -> String {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    stresslet::scene::load(scene, &set)
        .expect_err("must be refused")
        .to_string()
}

/// The error a bundled scene gets with `line` added to its first anchor (after `after`).
fn anchor_refused(scene: &str, after: &str, line: &str) -> String {
    let text = stresslet::scene::bundled(scene).expect("bundled").replacen(
        after,
        &format!("{after}\n{line}"),
        1,
    );
    stresslet::scene::parse(&text, "test", "test", &[])
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn free_cell_keys_are_checked_and_name_the_key_the_value_and_the_constraint() {
    let e = refused("cell_web", &["cell.boundary=\"fre\""]);
    assert!(e.contains("cell.boundary") && e.contains("\"free\""), "{e}");
    let e = refused("cell_anchors_2d", &["cell.width=1.0"]);
    assert!(e.contains("cell.width") && e.contains("only with"), "{e}");
    let e = anchor_refused("cell_anchors_2d", "kappa = 20.0", "friction = 1.0");
    assert!(
        e.contains("anchors[0].friction") && e.contains("only with"),
        "{e}"
    );
    let e = anchor_refused("cell_anchors_2d", "kappa = 20.0", "width = 1.0");
    assert!(
        e.contains("anchors[0].width") && e.contains("only with"),
        "{e}"
    );
    let e = anchor_refused("cell_web", "kappa = 200.0", "width = -1.0");
    assert!(e.contains("anchors[0].width") && e.contains("> 0"), "{e}");
    let web = stresslet::scene::bundled("cell_web").expect("bundled");
    // an anchor's own width sets its spot's edge, the cell's width the rest
    let sharp = stresslet::scene::parse(
        &web.replacen("kappa = 200.0", "kappa = 200.0\nwidth = 0.5", 1),
        "test",
        "test",
        &[],
    )
    .expect("an anchor width");
    let grid = sharp.grid();
    let td = |s: &stresslet::scene::Scene| s.two_d.clone().expect("2D");
    let (a, b) = (
        td(&sharp).anchor_spots(&grid),
        td(&stresslet::scene::parse(web, "test", "test", &[]).expect("web")).anchor_spots(&grid),
    );
    let area = |p: &[f64]| p.iter().sum::<f64>();
    assert!(area(&a[0].0) < area(&b[0].0) && area(&a[1].0) == area(&b[1].0));
    let e = refused("cell_web", &["cell.residual=0.0"]);
    assert!(
        e.contains("cell.residual") && e.contains("[1e-6, 1]"),
        "{e}"
    );
    let e = refused("cell_web", &["cell.radius=19.0"]);
    assert!(e.contains("inside the box"), "{e}");
    let e = refused(
        "cell_free_disk",
        &[
            "cell.shape=\"polygon\"",
            "cell.points=[[10.0, 10.0], [30.0, 10.0]]",
        ],
    );
    assert!(e.contains("cell.points") && e.contains("at least 3"), "{e}");
    let e = refused("cell_free_disk", &["cell.shape=\"ellipse\""]);
    assert!(e.contains("cell.size"), "{e}");
    let e = refused("cell_free_disk", &["domain.adaptive=true"]);
    assert!(e.contains("domain.adaptive") || e.contains("free"), "{e}");
    // every shape reads, and its indicator is 1 at its centre and 0 on the seams
    for set in [
        vec!["cell.shape=\"ellipse\"", "cell.size=[30.0, 20.0]"],
        vec!["cell.shape=\"rectangle\"", "cell.size=[24.0, 16.0]"],
        vec![
            "cell.shape=\"polygon\"",
            "cell.points=[[8.0, 8.0], [32.0, 10.0], [28.0, 30.0], [12.0, 28.0]]",
        ],
    ] {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        let sc = stresslet::scene::load("cell_free_disk", &set).expect("shape");
        let td = sc.two_d.as_ref().expect("2d");
        let grid = sc.grid();
        let psi = td.indicator(&grid).expect("free");
        let n = 96;
        assert!(psi[n / 2 * n + n / 2] > 0.999, "{set:?}");
        assert!(psi[0] < 1e-3 && psi[n / 2] < 1e-3, "{set:?}");
    }
}

/// A bundled scene with overrides, run as the CLI runs it (into a temporary directory).
fn run_bundled(scene: &str, set: &[&str]) -> stresslet::io::Summary {
    let dir = tempfile::tempdir().expect("tempdir");
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let scene = stresslet::scene::load(scene, &set).expect("scene");
    stresslet::run::prepare(scene, false)
        .expect("prepare")
        .execute(stresslet::run::RunOptions::new(dir.path().join("run")))
        .expect("run")
}

#[test]
fn a_free_cell_run_reports_its_anchors_reaction_forces_in_the_summary() {
    let s = run_bundled(
        "cell_web",
        &[
            "domain.nx=48",
            "domain.ny=48",
            "time.t_end=0.2",
            "output.every=0.1",
        ],
    );
    assert_eq!(
        s.status,
        stresslet::model::Status::Completed,
        "{:?}",
        s.reason
    );
    let cell = &s.reports["cell"];
    let forces = cell["anchor_forces"].as_array().expect("forces");
    assert_eq!(forces.len(), 4);
    let f = |i: usize, c: usize| forces[i][c].as_f64().expect("number");
    // right, top, left, bottom: each pulled inward, so each reaction points outward
    assert!(
        f(0, 0) > 1.0 && f(1, 1) > 1.0 && f(2, 0) < -1.0 && f(3, 1) < -1.0,
        "{forces:?}"
    );
    for c in 0..2 {
        let sum = cell["anchor_force_sum"][c].as_f64().expect("sum");
        let friction = cell["substrate_friction"][c].as_f64().expect("friction");
        assert!(
            (sum - friction).abs() < 1e-6 * f(0, 0).abs(),
            "{sum} vs {friction}"
        );
    }
    assert!(
        cell["force_balance_iterations_mean"]
            .as_f64()
            .expect("iterations")
            > 1.0
    );
}

#[test]
fn a_force_balance_that_does_not_converge_stops_the_run_and_says_so() {
    // five iterations cannot reach cell.tol = 1e-8 (about 20 are needed)
    let s = run_bundled(
        "cell_free_disk",
        &[
            "domain.nx=48",
            "domain.ny=48",
            "time.t_end=0.2",
            "cell.max_iter=5",
        ],
    );
    assert_eq!(s.status, stresslet::model::Status::Diverged);
    let reason = s.reason.unwrap_or_default();
    assert!(
        reason.contains("force balance did not converge") && reason.contains("in 5 iterations"),
        "{reason}"
    );
    assert!(
        s.t_final < 1e-6,
        "stopped at the first step, t = {}",
        s.t_final
    );
}

#[test]
fn a_free_cell_restart_is_bit_identical() {
    // each force-balance solve starts from the preconditioner's answer, so a saved state
    // continues to the same bits as the run that never stopped
    let n = 32;
    let model = Arc::new(Mixture::new(MixtureParams::default()).expect("params"));
    let ic = initial(&model, n);
    let h = L / n as f64;
    let spot = AnchorSpot {
        profile: (0..n * n)
            .map(|q| {
                let (x, y) = ((q % n) as f64 * h, (q / n) as f64 * h);
                let d = ((x - L / 2.0 - R + 1.0).powi(2) + (y - L / 2.0).powi(2)).sqrt() - 1.0;
                0.5 * (1.0 - (2.0 * d / (4.0 * h)).tanh())
            })
            .collect(),
        kappa: 200.0,
        friction: 0.0,
    };
    let time = TimeConfig {
        tol: Some(1e-5),
        dt_max: 0.1,
        ..fixed(1e-3)
    };
    let cfg = config(n, time, Some(free_disk(n, vec![spot])));
    let mut a = Spectral2dStepper::new(model.clone(), cfg.clone(), &ic).unwrap();
    advance(&mut a, 0.3);
    let saved = a.save_state();
    let mut b = Spectral2dStepper::new(model, cfg, &ic).unwrap();
    b.load_state(&saved).expect("load");
    advance(&mut a, 0.6);
    advance(&mut b, 0.6);
    let (mut fa, mut fb) = (vec![], vec![]);
    a.fields_into(&mut fa);
    b.fields_into(&mut fb);
    for f in 0..3 {
        assert!(
            fa[f]
                .iter()
                .zip(&fb[f])
                .all(|(p, q)| p.to_bits() == q.to_bits()),
            "field {f}"
        );
    }
    assert_eq!(a.stats().accepted, b.stats().accepted);
}
