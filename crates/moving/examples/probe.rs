//! A probe of the moving mesh on a bundled scene: `cargo run --release -p stresslet-moving
//! --example probe -- SCENE N T_END [TOL]` prints the peak, the strain minimum and the work at
//! regular times.
#![allow(clippy::print_stdout)]

use stresslet_model::{Grid, Stepper};
use stresslet_moving::{extreme_between_nodes, from_uniform, MeshSettings, MovingConfig};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let scene = a.get(1).map_or("s1_modes", String::as_str);
    let n: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(400);
    let t_end: f64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(4.0);
    let tol: f64 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(1e-6);
    let every: f64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let s = stresslet_scene::load(scene, &[format!("domain.n={n}")]).expect("scene");
    let model = s.build_model().expect("model");
    let grid: Grid = s.grid();
    let names = model.field_names();
    let fields = stresslet_scene::initial_fields(&s.initial, names, &model.steady_state(), &grid)
        .expect("initial");
    let (l, _, _) = s.domain.as_line().expect("line");
    let cfg = MovingConfig {
        n,
        l,
        tol,
        dt: 1e-3,
        dt_min: 1e-14,
        dt_max: 0.05,
        mesh: MeshSettings {
            tau: std::env::var("TAU")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(MeshSettings::default().tau),
            ..MeshSettings::default()
        },
    };
    let start = std::time::Instant::now();
    let mut st = from_uniform(model, cfg, &fields, grid).expect("stepper");
    let m0 = st.integrals();
    let mut out = vec![];
    let mut next: f64 = 0.0;
    loop {
        let target = next.min(t_end);
        while st.t() < target {
            if let Err(e) = st.step(target) {
                println!("stop: {e}");
                return;
            }
        }
        st.fields_into(&mut out);
        let x = st.x();
        let pmax = extreme_between_nodes(x, &out[2], 1.0, l);
        let emin = extreme_between_nodes(x, &out[0], -1.0, l);
        let hmin = (0..n - 1).map(|j| x[j + 1] - x[j]).fold(f64::MAX, f64::min);

        let m = st.integrals();
        let w = st.work();
        println!(
            "t = {:.6} phi_max = {pmax:.10e} eps_min = {emin:.10e} h_min = {hmin:.3e} steps = {} rej = {} newton = {} fail = {} mesh = {} mass drift = {:.1e} {:.1e} wall = {:.2} s",
            st.t(),
            st.stats().accepted,
            st.stats().rejected,
            w.newton_iterations,
            w.newton_failures,
            w.mesh_limited,
            m[1] - m0[1],
            m[2] - m0[2],
            start.elapsed().as_secs_f64()
        );
        if st.t() >= t_end {
            if std::env::var("DUMP").is_ok() {
                let k = (0..n)
                    .max_by(|&a, &b| out[2][a].total_cmp(&out[2][b]))
                    .unwrap_or(0);
                for d in -40..=40_isize {
                    let j = (k as isize + d).rem_euclid(n as isize) as usize;
                    println!(
                        "node {d} x = {:.9e} eps = {:.6e} rho = {:.6e} phi = {:.6e}",
                        x[j], out[0][j], out[1][j], out[2][j]
                    );
                }
            }
            break;
        }
        next += every;
    }
}
