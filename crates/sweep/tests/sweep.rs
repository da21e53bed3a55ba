//! Sweeps: linear diagrams against the closed forms of docs/model.md, the classifier on real runs,
//! resume after an interruption, shards merged, failures recorded.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use stresslet_sweep::{merge, read_points, run_point, run_sweep, SweepOptions, SweepSpec};

fn repo(p: &str) -> String {
    format!("{}/../../{p}", env!("CARGO_MANIFEST_DIR"))
}

fn rows(dir: &Path) -> Vec<Vec<String>> {
    let (_, r) = read_points(&dir.join("points.csv")).expect("points.csv");
    // everything but the wall time
    r.into_values()
        .map(|mut f| {
            f.pop();
            f
        })
        .collect()
}

fn col(spec: &SweepSpec, name: &str) -> usize {
    stresslet_sweep::header(spec)
        .split(',')
        .position(|c| c == name)
        .expect("column")
}

#[test]
fn fig1a_segregation_exactly_where_zeta_rel_k4_is_positive_inside_the_band() {
    let spec = SweepSpec::load(Path::new(&repo("configs/sweeps/fig1a.toml"))).expect("sweep");
    let dir = tempfile::tempdir().expect("tempdir");
    run_sweep(&spec, dir.path(), &SweepOptions::default()).expect("sweep");
    let (zr, k4, class) = (
        col(&spec, "params.zeta_rel"),
        col(&spec, "params.k4"),
        col(&spec, "class"),
    );
    let r = rows(dir.path());
    assert_eq!(r.len(), 81 * 81);
    for f in &r {
        let p: f64 = f[zr].parse::<f64>().expect("zr") * f[k4].parse::<f64>().expect("k4");
        // band (docs/model.md): 0 < Bt0 = 5 < 2 zeta_avg (C/A + k3) + 2 zeta_rel k4 = 4 + 2 p
        let c = f[class].as_str();
        if p > 0.8 {
            assert_eq!(c, "segregation", "zeta_rel k4 = {p}");
        } else if p < 0.3 {
            assert_ne!(c, "segregation", "zeta_rel k4 = {p}");
        }
        if p < -0.3 {
            assert_eq!(c, "damped", "zeta_rel k4 = {p}: oscillatory side");
        }
    }
    assert!(dir.path().join("phase_diagram.png").exists() && dir.path().join("sweep.h5").exists());
}

#[test]
fn fig1b_orders_stable_segregation_contractile_with_zeta_avg() {
    let spec = SweepSpec::load(Path::new(&repo("configs/sweeps/fig1b.toml"))).expect("sweep");
    let dir = tempfile::tempdir().expect("tempdir");
    run_sweep(&spec, dir.path(), &SweepOptions::default()).expect("sweep");
    let (b, za, class) = (
        col(&spec, "params.B"),
        col(&spec, "params.zeta_avg"),
        col(&spec, "class"),
    );
    let r = rows(dir.path());
    let rank = |c: &str| match c {
        "stable" | "damped" => 0,
        "segregation" | "growing_oscillation" => 1,
        "contractile" => 2,
        other => panic!("unexpected class {other}"),
    };
    let mut by_b: std::collections::BTreeMap<String, Vec<(f64, usize)>> = Default::default();
    for f in &r {
        let (bv, z): (f64, f64) = (f[b].parse().expect("B"), f[za].parse().expect("za"));
        // contractile exactly when Bt0 = B − 1 − 2 chi1 zeta_avg rho0 <= 0 (chi1 = 1)
        let bt0 = bv - 1.0 - 2.0 * z;
        assert_eq!(
            f[class] == "contractile",
            bt0 <= 0.0,
            "B = {bv}, zeta_avg = {z}"
        );
        by_b.entry(f[b].clone())
            .or_default()
            .push((z, rank(&f[class])));
    }
    let mut saw_segregation = false;
    for (_, mut v) in by_b {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(
            v.windows(2).all(|w| w[0].1 <= w[1].1),
            "ordering along zeta_avg: {v:?}"
        );
        saw_segregation |= v.iter().any(|x| x.1 == 1);
    }
    assert!(saw_segregation);
}

fn point_class(text: &str) -> (String, Vec<(String, f64)>) {
    let spec = SweepSpec::parse(text).expect("sweep");
    let r = run_point(&spec, 0);
    (r.class.to_string(), r.numbers)
}

#[test]
fn the_classifier_names_real_runs() {
    let (c, _) = point_class(
        "scene = \"s1\"\nset = { \"time.t_end\" = 5.0 }\n[[axis]]\nkey = \"params.B\"\nvalues = [10.0]\n",
    );
    assert_eq!(c, "segregation");
    // SI Fig. S5 damped set
    let (c, nums) = point_class(
        "scene = \"s3\"\nset = { \"domain.n\" = 128, \"time.t_end\" = 60.0, \"params.B\" = 8.0, \"params.zeta_avg\" = 1.0, \"params.chi1\" = 1.0, \"params.chi2\" = 0.0, \"params.chi3\" = 0.0 }\n[[axis]]\nkey = \"params.k4\"\nvalues = [3.0]\n",
    );
    assert_eq!(c, "damped", "{nums:?}");
    let (c, nums) = point_class(
        "scene = \"travelling\"\nset = { \"domain.n\" = 64, \"time.t_end\" = 1500.0 }\n[[axis]]\nkey = \"params.B\"\nvalues = [4.0]\n",
    );
    // the travelling scene's attractor is a modulated wave: carrier mode 5 moving at
    // −1.28, sidebands 4 and 6 at about a fifth of its amplitude turning at another rate
    assert_eq!(c, "modulated", "{nums:?}");
    let num = |k: &str| nums.iter().find(|n| n.0 == k).expect(k).1;
    assert!((num("speed") + 1.28).abs() < 0.05, "{nums:?}");
    assert_eq!(num("mode"), 5.0);
    assert!((0.15..0.3).contains(&num("sideband_ratio")), "{nums:?}");
    assert!(num("modulation_frequency") > 0.05, "{nums:?}");
    let (c, _) = point_class(
        "scene = \"s1\"\nset = { \"time.t_end\" = 8.0 }\n[[axis]]\nkey = \"params.B\"\nvalues = [10.0]\n",
    );
    assert_eq!(c, "blowup");
    // B = 1: Bt0 = B − C²/A − 2 chi1 (C/A) Z0 < 0, the mechanical instability
    let (c, _) = point_class(
        "scene = \"s3\"\nset = { \"domain.n\" = 64, \"time.t_end\" = 5.0 }\n[[axis]]\nkey = \"params.B\"\nvalues = [1.0]\n",
    );
    assert_eq!(c, "contractile");
    // the exponential law swaps where the linear one blows up (B = 4, zeta_avg = 3.55)
    let (c, nums) = point_class(
        "scene = \"swap_exponential\"\n[[axis]]\nkey = \"params.zeta_avg\"\nvalues = [3.55]\n",
    );
    assert_eq!(c, "swap", "{nums:?}");
    let num = |k: &str| nums.iter().find(|n| n.0 == k).expect(k).1;
    assert_eq!(num("mode"), 6.0);
    assert!((num("period") - 4.2).abs() < 0.1, "{nums:?}");
    let (c, _) = point_class(
        "scene = \"swap_exponential\"\nset = { \"params.unbinding\" = \"linear\" }\n[[axis]]\nkey = \"params.zeta_avg\"\nvalues = [3.55]\n",
    );
    assert_eq!(c, "blowup");
}

const SMALL: &str = "scene = \"s3\"\nkind = \"nonlinear\"\nset = { \"domain.n\" = 64, \"time.t_end\" = 20.0 }\n[[axis]]\nkey = \"params.zeta_avg\"\nvalues = [1.0, 2.0, 3.0, 3.6]\n[[axis]]\nkey = \"params.eta\"\nvalues = [1.0, 0.0]\n";

#[test]
fn an_interrupted_sweep_resumes_to_the_uninterrupted_result_and_failures_are_rows() {
    let spec = SweepSpec::parse(SMALL).expect("sweep");
    let full = tempfile::tempdir().expect("tempdir");
    run_sweep(&spec, full.path(), &SweepOptions::default()).expect("sweep");
    let want = rows(full.path());
    assert_eq!(want.len(), 8);
    // eta = 0 is ill posed for S3 at zeta_avg >= 2: recorded as failed, the sweep goes on
    let (eta, class, status) = (
        col(&spec, "params.eta"),
        col(&spec, "class"),
        col(&spec, "status"),
    );
    let ill: Vec<&Vec<String>> = want
        .iter()
        .filter(|f| f[status].contains("ill posed"))
        .collect();
    assert_eq!(ill.len(), 3);
    assert!(ill.iter().all(|f| f[class] == "failed" && f[eta] == "0"));
    assert!(want
        .iter()
        .filter(|f| f[eta] == "1")
        .take(3)
        .all(|f| f[class] == "damped"));
    // interrupt after 3 points (one worker, so "after 3" is exact), then resume
    let part = tempfile::tempdir().expect("tempdir");
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    let stop = move |done: usize, _: usize, _: usize| {
        if done >= 3 {
            f2.store(true, Ordering::Relaxed);
        }
    };
    let opts = SweepOptions {
        threads: 1,
        progress: Some(&stop),
        interrupt: Some(flag),
        ..SweepOptions::default()
    };
    run_sweep(&spec, part.path(), &opts).expect("first part");
    assert_eq!(rows(part.path()).len(), 3);
    // without --resume the directory is refused
    assert!(run_sweep(&spec, part.path(), &SweepOptions::default()).is_err());
    let resumed = SweepOptions {
        resume: true,
        ..SweepOptions::default()
    };
    let n = run_sweep(&spec, part.path(), &resumed).expect("resume");
    assert_eq!(n, 5);
    assert_eq!(rows(part.path()), want);
}

#[test]
fn shards_merged_equal_the_unsharded_sweep() {
    let spec = SweepSpec::parse(SMALL).expect("sweep");
    let full = tempfile::tempdir().expect("tempdir");
    run_sweep(&spec, full.path(), &SweepOptions::default()).expect("sweep");
    let parts: Vec<tempfile::TempDir> = (0..3)
        .map(|_| tempfile::tempdir().expect("tempdir"))
        .collect();
    for (i, p) in parts.iter().enumerate() {
        let o = SweepOptions {
            shard: Some((i + 1, 3)),
            ..SweepOptions::default()
        };
        run_sweep(&spec, p.path(), &o).expect("shard");
    }
    let out = tempfile::tempdir().expect("tempdir");
    let paths: Vec<&Path> = parts.iter().map(|p| p.path()).collect();
    // two of three shards: refused, naming the missing one, unless partial
    let refused = merge(&paths[..2], out.path(), false).expect_err("incomplete");
    assert!(
        refused.to_string().contains("missing shards 3/3"),
        "{refused}"
    );
    assert!(!out.path().join("points.csv").exists());
    let some = tempfile::tempdir().expect("tempdir");
    assert_eq!(merge(&paths[..2], some.path(), true).expect("partial"), 6);
    // a shard twice: refused
    let twice = merge(&[paths[0], paths[1], paths[1]], out.path(), false).expect_err("twice");
    assert!(twice.to_string().contains("given twice"), "{twice}");
    // a whole sweep beside a shard of it: the points overlap
    let overlap = merge(&[full.path(), paths[0]], out.path(), false).expect_err("overlap");
    assert!(
        overlap.to_string().contains("the parts overlap"),
        "{overlap}"
    );
    assert_eq!(merge(&paths, out.path(), false).expect("merge"), 8);
    assert_eq!(rows(out.path()), rows(full.path()));
}

#[test]
fn a_line_cut_by_a_crash_is_dropped_on_resume() {
    let spec = SweepSpec::parse(SMALL).expect("sweep");
    let full = tempfile::tempdir().expect("tempdir");
    run_sweep(&spec, full.path(), &SweepOptions::default()).expect("sweep");
    // keep the header, two complete rows and half of the third
    let text = std::fs::read_to_string(full.path().join("points.csv")).expect("csv");
    let lines: Vec<&str> = text.lines().collect();
    let cut = format!(
        "{}\n{}\n{}\n{}",
        lines[0],
        lines[1],
        lines[2],
        &lines[3][..lines[3].len() / 2]
    );
    let part = tempfile::tempdir().expect("tempdir");
    std::fs::write(part.path().join("points.csv"), cut).expect("write");
    // what a crash leaves beside the rows: the sweep file and its identity
    for f in ["sweep.toml", "sweep.identity"] {
        std::fs::copy(full.path().join(f), part.path().join(f)).expect("copy");
    }
    let resumed = SweepOptions {
        resume: true,
        ..SweepOptions::default()
    };
    assert_eq!(run_sweep(&spec, part.path(), &resumed).expect("resume"), 6);
    assert_eq!(rows(part.path()), rows(full.path()));
}

#[test]
fn the_travelling_scene_starts_with_a_swap_phase_coexistence_in_time_order() {
    // n = 256: a standing oscillation of mode 5 until t ≈ 800, then the travelling wave
    let (c, nums) = point_class(
        "scene = \"travelling\"\nset = { \"domain.n\" = 256 }\n[[axis]]\nkey = \"time.t_end\"\nvalues = [600.0]\n",
    );
    assert_eq!(c, "swap", "{nums:?}");
    let period = nums.iter().find(|n| n.0 == "period").expect("period").1;
    assert!((4.0..7.0).contains(&period), "period {period}");
    let (c, nums) = point_class(
        "scene = \"travelling\"\nset = { \"domain.n\" = 256 }\n[[axis]]\nkey = \"time.t_end\"\nvalues = [1000.0]\n",
    );
    assert_eq!(c, "coexistence", "{nums:?}");
}

/// A linear sweep row is the model crate's one report: its class is the report's phase, its
/// numbers the report's, the exceptional point the first of the report's scan.
#[test]
fn a_linear_row_holds_the_model_crates_report() {
    let text =
        "scene = \"s1\"\nkind = \"linear\"\n[[axis]]\nkey = \"params.zeta_rel\"\nvalues = [3.0]\n";
    let spec = SweepSpec::parse(text).expect("sweep");
    let r = run_point(&spec, 0);
    let scene = stresslet_scene::load("s1", &["params.zeta_rel=3.0".to_string()]).expect("scene");
    let model = scene.build_linear_model().expect("model");
    let report = stresslet_model::linear::analyse(&*model, &scene.linear_modes());
    assert_eq!(r.class, stresslet_model::Class::from(report.phase));
    let num = |k: &str| {
        r.numbers
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| *v)
            .expect("column")
    };
    assert_eq!(num("q_fastest"), report.q_fastest);
    assert_eq!(num("lambda_re"), report.lambda_fastest.re);
    let first = report
        .exceptional_points
        .first()
        .copied()
        .unwrap_or(f64::NAN);
    assert!(num("q_exceptional") == first || (first.is_nan() && num("q_exceptional").is_nan()));
    // the same report, serialised, is what `stresslet linear --json` prints
    let json = serde_json::to_value(&report).expect("json");
    assert_eq!(json["phase"], report.phase.as_str());
    assert_eq!(json["q"].as_array().map(Vec::len), Some(report.q.len()));
}

#[test]
fn a_plane_or_a_box_is_contractile_by_its_longitudinal_modulus() {
    // B = 1: S1's B̃0 is just below zero, the mechanical instability of a line; the shear
    // modulus adds μ (2D) or 4μ/3 (3D) to the longitudinal modulus, which a sheet or a box
    // with μ = 1 holds above zero
    for (scene, grid) in [
        ("chains_2d", "\"domain.nx\" = 16, \"domain.ny\" = 16"),
        (
            "chains_3d",
            "\"domain.nx\" = 16, \"domain.ny\" = 16, \"domain.nz\" = 16, \"initial.n_modes\" = 3",
        ),
    ] {
        let point = |mu: f64| {
            point_class(&format!(
                "scene = \"{scene}\"\nset = {{ {grid}, \"time.t_end\" = 0.2, \"params.B\" = 1.0, \"blowup.max_tail\" = 1e-2, \"params.mu\" = {mu:?} }}\n[[axis]]\nkey = \"params.eta_s\"\nvalues = [1.0]\n"
            ))
        };
        assert_eq!(point(0.0).0, "contractile", "{scene}, mu = 0");
        let (c, nums) = point(1.0);
        assert_ne!(c, "contractile", "{scene}, mu = 1: {nums:?}");
        // the amplitude is the whole field's RMS deviation (band-limited noise: amp/√3 at
        // t = 0 for chains_3d's amp = 0.2; a plane's grid noise about amp/√3 as well), not
        // the much smaller one of its mean profile along x
        let amp = nums
            .iter()
            .find(|n| n.0 == "amplitude")
            .expect("amplitude")
            .1;
        assert!(amp > 0.03, "{scene}: amplitude {amp}");
    }
}
