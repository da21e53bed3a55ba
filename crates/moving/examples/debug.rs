#![allow(clippy::print_stdout)]
use stresslet_model::{Grid, Stepper};
use stresslet_moving::{from_uniform, MeshSettings, MovingConfig};

fn main() {
    let n = 64;
    let s = stresslet_scene::load("s1_modes", &[format!("domain.n={n}")]).expect("scene");
    let model = s.build_model().expect("model");
    let grid: Grid = s.grid();
    let fields = stresslet_scene::initial_fields(&s.initial, model.field_names(), &model.steady_state(), &grid).expect("initial");
    let cfg = MovingConfig { n, l: 35.0, tol: 1e-6, dt: 1e-6, dt_min: 1e-14, dt_max: 0.05, mesh: MeshSettings::default() };
    let mut st = from_uniform(model, cfg, &fields, grid).expect("stepper");
    let y = st.state().to_vec();
    let (x, q, v) = st.disc().unpack(&y);
    println!("x[0..6] = {:?}\nx[n-3..] = {:?}", &x[..6], &x[n-3..]);
    println!("q0[0..4] = {:?} q1 {:?} q2 {:?} v {:?}", &q[0][..4], &q[1][..4], &q[2][..4], &v[..4]);
    let u: Vec<stresslet_moving::Trig> = fields.iter().map(|f| stresslet_moving::Trig::new(f, 35.0)).collect();
    println!("trig at grid 3: {} vs {}", u[2].at(3.0 * 35.0 / n as f64), fields[2][3]);
    let mut disc = stresslet_moving::Disc::new(st.model_arc(), n, 35.0, MeshSettings::default());
    disc.freeze_monitor(&y);
    let mut f0 = vec![0.0; y.len()];
    disc.rhs(&y, &mut f0);
    let m = 5;
    let maxres: f64 = (0..n).map(|j| f0[j*m+m-1].abs()).fold(0.0, f64::max);
    println!("force-balance residual after the consistent start: {maxres:e}");
    for k in 0..m { let mx: f64 = (0..n).map(|j| f0[j*m+k].abs()).fold(0.0, f64::max); println!("rhs component {k}: max {mx:e}"); }
    // directional derivative check
    let mut entries = vec![];
    disc.jacobian(&y, &f0, |r, c, v| entries.push((r, c, v)));
    let dir: Vec<f64> = (0..y.len()).map(|i| ((i * 7919) % 13) as f64 / 13.0 - 0.5).collect();
    let mut jd = vec![0.0; y.len()];
    for &(r, c, v) in &entries { jd[r] += v * dir[c]; }
    for eps in [1e-4, 1e-6, 1e-8] {
        let yp: Vec<f64> = y.iter().zip(&dir).map(|(a, d)| a + eps * d * if true {1.0} else {0.0}).collect();
        let mut fp = vec![0.0; y.len()];
        disc.rhs(&yp, &mut fp);
        let mut worst: f64 = 0.0; let mut scale: f64 = 0.0;
        for i in 0..y.len() { let fd = (fp[i]-f0[i])/eps; worst = worst.max((fd - jd[i]).abs()); scale = scale.max(fd.abs()); }
        println!("eps {eps:e}: |J d - FD| = {worst:e} of {scale:e}");
    }
    for dt in [1e-8, 1e-6, 1e-4] {
        let mut s2 = from_uniform(st.model_arc(), MovingConfig { dt, ..cfg }, &fields, st.grid().clone()).expect("st");
        match s2.step(1.0) { Ok(r) => println!("dt {dt:e}: ok {r:?} work {:?}", s2.work()), Err(e) => println!("dt {dt:e}: {e} work {:?}", s2.work()) }
    }
    let _ = st.step(1.0);
}
#[allow(dead_code)]
fn unused() {}
