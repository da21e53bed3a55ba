//! Where the time of a linear sweep point goes (scene parsing, the phase analysis, the
//! exceptional-point scan). `cargo run --release -p stresslet-sweep --example linear_timing`
#![allow(clippy::print_stdout)]

use std::time::Instant;
use stresslet_model::linear;

fn main() {
    let n = 500;
    let t = Instant::now();
    let mut scenes = vec![];
    for i in 0..n {
        let set = vec![format!("params.zeta_rel={}", 0.01 * i as f64)];
        scenes.push(stresslet_scene::load("s1", &set).expect("scene"));
    }
    let parse = t.elapsed().as_secs_f64() / n as f64;
    let models: Vec<_> = scenes
        .iter()
        .map(|s| s.build_model().expect("model"))
        .collect();
    let t = Instant::now();
    for (s, m) in scenes.iter().zip(&models) {
        let modes = linear::box_modes(s.domain.x_length(), s.domain.nx() / 2);
        std::hint::black_box(linear::analyse(&**m, &modes));
    }
    let analyse = t.elapsed().as_secs_f64() / n as f64;
    let t = Instant::now();
    for m in &models {
        std::hint::black_box(linear::exceptional_points(&**m, 1e-3, 45.0, 400));
    }
    let ep = t.elapsed().as_secs_f64() / n as f64;
    println!(
        "per point: parse {:.1} µs, analyse {:.1} µs, exceptional points {:.1} µs",
        parse * 1e6,
        analyse * 1e6,
        ep * 1e6
    );
}
