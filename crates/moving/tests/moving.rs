//! The moving mesh against what mathematics fixes: masses exact to round-off without turnover,
//! a uniform state kept uniform on a mesh that moves (the discrete GCL), and the spectral
//! stepper's solution of S1 from its modes, converging with the node count at order > 3.

use std::sync::Arc;
use stresslet_model::{Grid, Model, Stepper};
use stresslet_moving::{
    extreme_between_nodes, from_uniform, MeshSettings, MovingConfig, MovingStepper,
};

fn scene(name: &str, set: &[&str]) -> stresslet_scene::Scene {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    stresslet_scene::load(name, &set).expect("scene")
}

fn config(n: usize, tol: f64) -> MovingConfig {
    MovingConfig {
        n,
        l: 35.0,
        tol,
        dt: 1e-3,
        dt_min: 1e-14,
        dt_max: 0.05,
        mesh: MeshSettings {
            tau: 1.0,
            ..MeshSettings::default()
        },
    }
}

/// A scene's model, grid and initial fields on that grid.
fn start(s: &stresslet_scene::Scene) -> (Arc<dyn Model>, Grid, Vec<Vec<f64>>) {
    let model: Arc<dyn Model> = s.build_model().expect("model");
    let grid: Grid = s.grid();
    let fields = stresslet_scene::initial_fields(
        &s.initial,
        model.field_names(),
        &model.steady_state(),
        &grid,
    )
    .expect("initial");
    (model, grid, fields)
}

fn stepper(s: &stresslet_scene::Scene, n: usize, tol: f64) -> MovingStepper {
    let (model, grid, fields) = start(s);
    from_uniform(model, config(n, tol), &fields, grid).expect("stepper")
}

#[test]
fn without_turnover_the_masses_are_exact_to_round_off_while_the_mesh_moves() {
    let s = scene("s1_modes", &["params.turnover=false", "domain.n=128"]);
    let mut st = stepper(&s, 128, 1e-7);
    let m0 = st.integrals();
    let x0 = st.nodes().to_vec();
    while st.t() < 2.0 {
        st.step(2.0).expect("step");
    }
    let m = st.integrals();
    for f in 0..3 {
        assert!(
            (m[f] - m0[f]).abs() <= 1e-13 * m0[f].abs().max(1.0),
            "field {f}: {} -> {}",
            m0[f],
            m[f]
        );
    }
    // and the mesh did move (the test means something)
    let moved = st
        .nodes()
        .iter()
        .zip(&x0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "the nodes moved by {moved}");
}

#[test]
fn a_uniform_state_stays_uniform_on_a_mesh_that_moves() {
    // the homogeneous steady state on a deliberately uneven mesh: the mesh relaxes towards
    // equidistribution (a uniform one), and the fields must not feel it
    let s = scene("s1", &["domain.n=64", "initial.kind=\"steady\""]);
    let model: Arc<dyn Model> = s.build_model().expect("model");
    let n = 64;
    let l = 35.0;
    let x: Vec<f64> = (0..n)
        .map(|j| {
            let u = j as f64 / n as f64;
            l * (u + 0.05 * (std::f64::consts::TAU * u).sin())
        })
        .collect();
    let q: Vec<Vec<f64>> = model.steady_state().iter().map(|&v| vec![v; n]).collect();
    let mut st =
        MovingStepper::new(Arc::clone(&model), config(n, 1e-8), &x, &q, s.grid()).expect("stepper");
    while st.t() < 1.0 {
        st.step(1.0).expect("step");
    }
    let mut out = vec![];
    st.fields_into(&mut out);
    for (f, (qf, want)) in out.iter().zip(model.steady_state()).enumerate() {
        let worst = qf.iter().map(|v| (v - want).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12, "field {f} moved off {want} by {worst}");
    }
    let moved = st
        .nodes()
        .iter()
        .zip(&x)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.1, "the mesh moved by {moved}");
}

#[test]
fn s1_from_its_modes_converges_to_the_spectral_stepper_at_third_order() {
    // the reference: the spectral stepper at N = 512 and tol 1e-10 (converged to ~1e-10 at
    // t = 3), its peak and trough Fourier-interpolated
    let s = scene("s1_modes", &["domain.n=512", "time.tol=1e-10"]);
    let (model, _, fields) = start(&s);
    let mut spec = stresslet_run::build_stepper(&s, model, &fields).expect("spectral");
    while spec.t() < 3.0 {
        spec.step(3.0).expect("spectral step");
    }
    let mut reference = vec![];
    spec.fields_into(&mut reference);
    let trig_peak = |u: &[f64], sign: f64| {
        let t = stresslet_moving::Trig::new(u, 35.0);
        let k = (0..u.len())
            .max_by(|&a, &b| (sign * u[a]).total_cmp(&(sign * u[b])))
            .unwrap_or(0);
        let x0 = k as f64 * 35.0 / u.len() as f64;
        let h = 35.0 / u.len() as f64;
        sign * (0..=4000)
            .map(|i| sign * t.at(x0 - h + 2.0 * h * i as f64 / 4000.0))
            .fold(f64::MIN, f64::max)
    };
    let (phi_ref, eps_ref) = (
        trig_peak(&reference[2], 1.0),
        trig_peak(&reference[0], -1.0),
    );
    let mut errors = vec![];
    for n in [200, 400] {
        let mut st = stepper(&scene("s1_modes", &[&format!("domain.n={n}")]), n, 1e-10);
        while st.t() < 3.0 {
            st.step(3.0).expect("moving step");
        }
        let mut out = vec![];
        st.fields_into(&mut out);
        let x = st.nodes().to_vec();
        let (phi, eps) = (
            extreme_between_nodes(&x, &out[2], 1.0, 35.0),
            extreme_between_nodes(&x, &out[0], -1.0, 35.0),
        );
        errors.push(
            ((phi - phi_ref) / phi_ref)
                .abs()
                .max(((eps - eps_ref) / eps_ref).abs()),
        );
    }
    eprintln!("relative errors of phi_max and eps_min at t = 3, N = 200, 400: {errors:?}");
    // measured 5.5e-5 and 4.2e-6: halving the spacing divides the error by 13 (order 3.7)
    assert!(errors[1] < 8e-6, "N = 400: {errors:?}");
    assert!(errors[0] / errors[1] > 8.0, "{errors:?}");
}
