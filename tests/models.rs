//! Models M2, M3, M4 (issue "model variants"): linear growth against each model's own theory,
//! the band conditions of docs/model.md, the exponential unbinding law, wall profiles, and every
//! bundled scene running from a clean checkout.

use crate::util::*;
use num_complex::Complex64;
use std::sync::Arc;
use stresslet::model::Status;
use stresslet::model::{
    eig, linear, ActiveStress, Fluid, FluidParams, MixtureParams, Model, Single, SingleParams,
    Stepper, Unbinding,
};
use stresslet::run::{prepare, RunOptions};
use stresslet::scene::{bundled_names, load};
use stresslet::spectral::{Scheme, SpectralStepper};

/// Right eigenvector of the leading `n × n` block of M for eigenvalue `lam`.
fn eigvec(m: &stresslet::model::Mat3, n: usize, lam: Complex64) -> Vec<Complex64> {
    match n {
        1 => vec![Complex64::new(1.0, 0.0)],
        2 => {
            let (a, b, c, d) = (m[0][0], m[0][1], m[1][0], m[1][1]);
            let v = if b != 0.0 {
                [Complex64::new(b, 0.0), lam - a]
            } else {
                [lam - d, Complex64::new(c, 0.0)]
            };
            let s = (v[0].norm_sqr() + v[1].norm_sqr()).sqrt();
            v.iter().map(|z| z / s).collect()
        }
        _ => eig::eigenvector3(m, lam).to_vec(),
    }
}

/// Growth rate of box mode `n_mode` (amplitude 1e-7 along the leading eigenvector), measured
/// over `t_end` with fixed-step ARK4, against Re λ_max.
fn growth(model: Arc<dyn Model>, l: f64, n_mode: usize, t_end: f64, dt: f64) -> (f64, f64) {
    growth_from(model, l, n_mode, t_end, dt, 1e-7)
}

fn growth_from(
    model: Arc<dyn Model>,
    l: f64,
    n_mode: usize,
    t_end: f64,
    dt: f64,
    amp: f64,
) -> (f64, f64) {
    let n = 64;
    let nf = model.n_fields();
    let q = 2.0 * std::f64::consts::PI * n_mode as f64 / l;
    let lam = linear::lambda_max(&*model, q);
    let v = eigvec(&model.linear_matrix(q), nf, lam);
    let ss = model.steady_state();
    let ic = eigenmode_ic(&ss[..nf], &v, q, l, n, amp);
    let f = (0..nf)
        .max_by(|&a, &b| v[a].norm().total_cmp(&v[b].norm()))
        .unwrap_or(0);
    let mut st =
        SpectralStepper::new(model, config(n, l, Scheme::Ark4, dt, None), &ic).expect("stepper");
    let c0 = st.coefficients(f)[n_mode].norm();
    while st.t() < t_end {
        st.step(t_end).expect("step");
    }
    let c1 = st.coefficients(f)[n_mode].norm();
    ((c1 / c0).ln() / t_end, lam.re)
}

fn s6() -> SingleParams {
    SingleParams::default()
}

#[test]
fn m2_modes_grow_and_decay_at_their_linear_rates() {
    let model: Arc<dyn Model> = Arc::new(Single::new(s6()).expect("S6"));
    // S6 is in the segregation band: Bt0 = 3 < chi0 z'(rho0)(C/A + alpha)/ku = 8
    assert_eq!(model.bt0(), Some(3.0));
    for (n_mode, t_end) in [(4usize, 4.0), (2, 4.0), (20, 0.5)] {
        let (got, want) = growth(model.clone(), 35.0, n_mode, t_end, 1e-3);
        let rel = (got - want).abs() / want.abs();
        assert!(rel < 1e-4, "mode {n_mode}: {got} vs {want} (rel {rel:.2e})");
        if n_mode == 4 {
            assert!(want > 0.45, "the fastest S6 mode grows: {want}");
        }
        if n_mode == 20 {
            assert!(want < 0.0, "short waves decay: {want}");
        }
    }
}

#[test]
fn m2_band_edges_are_those_of_model_md() {
    // small-q sign of lambda_max flips at Bt0 = chi0 z'(rho0)(C/A + alpha)/ku and at Bt0 = 0
    let edge = Single::new(s6()).expect("S6").segregation_band_upper();
    assert!((edge - 8.0).abs() < 1e-12);
    let at_bt0 = |bt0: f64| {
        // Bt0 = B − C²/A − chi1 (C/A) z1 rho0 = B − 1 − 2
        let m = Single::new(SingleParams {
            B: bt0 + 3.0,
            ..s6()
        })
        .expect("valid");
        assert!((m.bt0_value() - bt0).abs() < 1e-12);
        linear::lambda_max(&m, 1e-2).re
    };
    assert!(at_bt0(edge - 0.05) > 0.0);
    assert!(at_bt0(edge + 0.05) < 0.0);
    assert!(at_bt0(0.05) > 0.0);
    let contractile = Single::new(SingleParams { B: 2.9, ..s6() }).expect("valid");
    assert_eq!(
        linear::analyse(&contractile, &linear::box_modes(35.0, 64)).phase,
        linear::Phase::Contractile
    );
}

#[test]
fn m3_clumping_grows_at_its_linear_rate_and_decays_below_threshold() {
    let s7 = Fluid::new(FluidParams::default()).expect("S7");
    assert!(
        (s7.anti_diffusion() - 4.0 * 46.16).abs() < 1e-9,
        "rho0 z'(rho0)"
    );
    let model: Arc<dyn Model> = Arc::new(s7);
    // growth rates up to 158: short runs from amplitude 1e-9 keep the mode linear and the
    // round-off in the fastest mode (e^(158 t) × 1e-16) far below it
    for (n_mode, t_end) in [(5usize, 0.08), (10, 0.05), (20, 0.04)] {
        let (got, want) = growth_from(model.clone(), 35.0, n_mode, t_end, 2e-5, 1e-9);
        assert!(want > 1.0, "S7 clumps: lambda = {want}");
        let rel = (got - want).abs() / want;
        assert!(rel < 1e-4, "mode {n_mode}: {got} vs {want} (rel {rel:.2e})");
    }
    // rho0 z'(rho0) = 0.8 < D = 1: every mode decays, at its linear rate
    let weak = Fluid::new(FluidParams {
        z: ActiveStress {
            z1: 0.2,
            z2: 0.0,
            z3: 0.0,
        },
        ..FluidParams::default()
    })
    .expect("valid");
    assert!(weak.anti_diffusion() < 1.0);
    let modes = linear::box_modes(35.0, 256);
    assert!(linear::dispersion(&weak, &modes).iter().all(|l| l.re < 0.0));
    let weak: Arc<dyn Model> = Arc::new(weak);
    let (got, want) = growth(weak, 35.0, 3, 4.0, 1e-3);
    assert!(
        want < 0.0 && (got - want).abs() < 1e-4 * want.abs(),
        "{got} vs {want}"
    );
}

#[test]
fn exponential_unbinding_has_the_linear_laws_growth_rates() {
    for (n_mode, p) in [
        (3usize, MixtureParams::default()),
        (
            2,
            MixtureParams {
                k2: 0.2,
                kb_rel: 0.1,
                ..MixtureParams::default()
            },
        ),
    ] {
        let exp = MixtureParams {
            unbinding: Unbinding::Exponential,
            ..p.clone()
        };
        let (g_lin, want) = growth(mixture(p), 35.0, n_mode, 2.0, 2e-3);
        let (g_exp, want_exp) = growth(mixture(exp), 35.0, n_mode, 2.0, 2e-3);
        assert_eq!(want, want_exp, "same linearisation");
        assert!(
            (g_exp - want).abs() < 1e-4 * want.abs(),
            "{g_exp} vs {want}"
        );
        assert!(
            (g_exp - g_lin).abs() < 1e-4 * want.abs(),
            "{g_exp} vs {g_lin}"
        );
    }
}

/// ρ1 = ρ + φ and ρ2 = ρ − φ of a bundled wetting scene at its end time (n = 256).
fn species(scene: &str, dir: &std::path::Path) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let sc = load(scene, &["domain.n=256".to_string()]).expect("scene");
    let s = prepare(sc, false)
        .expect("prepare")
        .execute(RunOptions::new(dir))
        .expect("run");
    assert_eq!(s.status, Status::Completed, "{:?}", s.reason);
    let data = stresslet::io::read_run(&dir.join("run.h5")).expect("run file");
    let last = |f: &str| {
        data.field(f)
            .and_then(|s| s.last())
            .cloned()
            .expect("field")
    };
    let (rho, phi) = (last("rho"), last("phi"));
    let r1 = rho.iter().zip(&phi).map(|(r, p)| r + p).collect();
    let r2 = rho.iter().zip(&phi).map(|(r, p)| r - p).collect();
    (data.x, r1, r2)
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len())
        .max_by(|&a, &b| v[a].total_cmp(&v[b]))
        .unwrap_or(0)
}

#[test]
fn s8_colocalises_and_s9_stratifies_at_the_wall() {
    let dir = tempfile::tempdir().expect("tempdir");
    // S8: species 1 wets; both species enriched at the wall, peaks at the same place
    let (x, r1, r2) = species("s8", &dir.path().join("s8"));
    let bulk = |v: &[f64]| v[v.len() * 3 / 4];
    assert!(
        r1[0] > 1.3 * bulk(&r1),
        "rho1 at wall {} bulk {}",
        r1[0],
        bulk(&r1)
    );
    assert!(
        r2[0] > 1.05 * bulk(&r2),
        "rho2 at wall {} bulk {}",
        r2[0],
        bulk(&r2)
    );
    let (i1, i2) = (argmax(&r1), argmax(&r2));
    assert!(
        x[i1] < 0.5 && x[i2] < 0.5,
        "co-localised at the wall: {} {}",
        x[i1],
        x[i2]
    );
    // S9: species 2 wets; rho2 enriched at the wall, rho1 depleted there and enriched in the
    // next layer
    let (x, r1, r2) = species("s9", &dir.path().join("s9"));
    assert!(
        r2[0] > 1.5 * bulk(&r2),
        "rho2 at wall {} bulk {}",
        r2[0],
        bulk(&r2)
    );
    assert!(
        r1[0] < 0.9 * bulk(&r1),
        "rho1 depleted at the wall: {}",
        r1[0]
    );
    let i1 = argmax(&r1[..r1.len() / 4]);
    assert!(
        (1.0..4.0).contains(&x[i1]) && r1[i1] > 1.05 * bulk(&r1),
        "rho1 layer at x = {} ({} vs bulk {})",
        x[i1],
        r1[i1],
        bulk(&r1)
    );
}

#[test]
fn s6_segregates_into_dense_and_dilute_regions() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sc = load("s6", &[]).expect("s6");
    let s = prepare(sc, false)
        .expect("prepare")
        .execute(RunOptions::new(dir.path()))
        .expect("run");
    assert_eq!(
        s.status,
        Status::Blowup,
        "S6 ends in singular peaks: {:?}",
        s.reason
    );
    let data = stresslet::io::read_run(&dir.path().join("run.h5")).expect("run file");
    let rho = data.field("rho").expect("rho");
    // the segregated state just before the singular peaks dominate: rho_max first above 1.8
    let k = rho
        .iter()
        .position(|r| r.iter().copied().fold(0.0, f64::max) > 1.8)
        .expect("segregates");
    let r = &rho[k];
    let n = r.len() as f64;
    let frac = |f: &dyn Fn(f64) -> bool| r.iter().filter(|&&v| f(v)).count() as f64 / n;
    let (dense, dilute, near) = (
        frac(&|v| v > 1.2),
        frac(&|v| v < 0.85),
        frac(&|v| (0.95..1.05).contains(&v)),
    );
    assert!(
        dense > 0.15 && dilute > 0.15 && near < 0.3,
        "{dense} {dilute} {near}"
    );
    let domains = (0..r.len())
        .filter(|&j| r[j] > 1.2 && r[(j + r.len() - 1) % r.len()] <= 1.2)
        .count();
    assert!(domains >= 2, "{domains} dense domains");
    // bimodal by Sarle's coefficient (skewness² + 1)/kurtosis > 5/9
    let m = r.iter().sum::<f64>() / n;
    let mom = |k: i32| r.iter().map(|v| (v - m).powi(k)).sum::<f64>() / n;
    let (sd, sk) = (mom(2).sqrt(), mom(3));
    let b = ((sk / sd.powi(3)).powi(2) + 1.0) / (mom(4) / sd.powi(4));
    assert!(b > 5.0 / 9.0, "Sarle's bimodality coefficient {b}");
}

#[test]
fn every_bundled_scene_runs_from_a_clean_checkout() {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in bundled_names() {
        // every scene as shipped, to its end, except the two free cells, which run their first
        // 0.3 (about a minute each at 96², a tenth of the suite's time: their full runs are
        // the docs' `cell.scenes` recipe, and their numerics are tests/cell.rs's)
        let free = load(name, &[])
            .expect("bundled scene parses")
            .two_d
            .is_some_and(|td| matches!(td.boundary, stresslet::scene::CellBoundary::Free(_)));
        let set = if free {
            vec!["time.t_end=0.3".to_string()]
        } else {
            vec![]
        };
        let sc = load(name, &set).expect("bundled scene parses");
        let s = prepare(sc, false)
            .expect("bundled scene is valid and well posed")
            .execute(RunOptions::new(dir.path().join(name)))
            .expect("runs");
        // a scene whose grid the solution outgrows says so (unresolved, with the reason)
        // rather than claiming an unconfirmed blow-up
        let honest = s.status == Status::Unresolved
            && s.reason
                .as_deref()
                .is_some_and(|r| r.contains("is not claimed") || r.starts_with("lost resolution"));
        assert!(
            s.status == Status::Completed || s.status == Status::Blowup || honest,
            "{name}: {} ({:?})",
            s.status,
            s.reason
        );
    }
}

#[test]
fn a_scene_may_only_give_parameters_its_model_uses() {
    let err = |scene: &str, set: &[&str]| {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        load(scene, &set).expect_err("must be refused").to_string()
    };
    let e = err("s7", &["params.k3=1.0"]);
    assert!(
        e.contains("params.k3") && e.contains("model \"fluid\""),
        "{e}"
    );
    let e = err("s6", &["params.zeta_rel=1.0"]);
    assert!(
        e.contains("params.zeta_rel") && e.contains("model \"single\""),
        "{e}"
    );
    let e = err("s1", &["params.z1=1.0"]);
    assert!(
        e.contains("params.z1") && e.contains("model \"mixture\""),
        "{e}"
    );
    let e = err("s1", &["params.wetting=1"]);
    assert!(e.contains("params.wetting"), "{e}");
    let e = err("s8", &["params.wetting=3"]);
    assert!(e.contains("params.wetting") && e.contains("1 or 2"), "{e}");
    let e = err("s8", &["domain.boundary=\"periodic\""]);
    assert!(e.contains("domain.boundary"), "{e}");
    let e = err("s7", &["params.ku=0.0"]);
    assert!(e.contains("params.ku") && e.contains("> 0"), "{e}");
    let e = err("s1", &["model=\"nonsense\""]);
    assert!(e.contains("unknown model") && e.contains("wetting"), "{e}");
}

#[test]
fn exponential_unbinding_keeps_rates_positive_and_removes_the_t_4_singularity() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |law: &str, sub: &str| {
        let sc = load(
            "s1_modes",
            &[
                format!("params.unbinding=\"{law}\""),
                "time.t_end=6.0".to_string(),
            ],
        )
        .expect("scene");
        prepare(sc, false)
            .expect("prepare")
            .execute(RunOptions::new(dir.path().join(sub)))
            .expect("run")
    };
    let lin = run("linear", "lin");
    assert_eq!(lin.status, Status::Blowup);
    assert!(lin.t_final < 4.05);
    assert!(lin
        .warnings
        .iter()
        .any(|w| w["kind"] == "negative_unbinding_rate"));
    let exp = run("exponential", "exp");
    assert_eq!(exp.status, Status::Completed, "{:?}", exp.reason);
    assert!(!exp
        .warnings
        .iter()
        .any(|w| w["kind"] == "negative_unbinding_rate"));
    let phi_max = exp.last_state["phi_max"];
    assert!(phi_max < 5.0, "phi_max = {phi_max}");
}
