//! `stresslet continue`: a branch of travelling waves or periodic orbits in one scene
//! parameter, written as branch.csv, branch.h5, branch.json and branch.png (the work is in
//! `stresslet_continuation::front`, which the Python wheel shares).

use crate::{input, utf8_path, Progress};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use stresslet_continuation::front::{self, Begin, FrontError, Request};
use stresslet_continuation::Settings;

/// What `stresslet continue` was asked.
pub struct Args {
    pub scene: String,
    pub set: Vec<String>,
    pub param: String,
    pub to: f64,
    pub hopf: Option<usize>,
    pub from: Option<PathBuf>,
    pub file: Option<PathBuf>,
    pub point: i64,
    pub out: Option<PathBuf>,
    pub settings: Settings,
    /// continue periodic orbits (swaps) instead of travelling waves
    pub orbit: bool,
    /// the orbit's period guess (default: read off the run)
    pub period: Option<f64>,
    /// the flow map's step
    pub dt: f64,
}

fn classified(e: FrontError) -> anyhow::Error {
    match e {
        FrontError::Input(m) => input(m),
        e @ FrontError::Write(_) => anyhow::Error::new(e),
    }
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let begin = match (&a.hopf, &a.from, &a.file) {
        (Some(m), None, None) => Begin::Hopf(Some(*m)),
        (None, Some(dir), None) => Begin::File(
            if dir.is_dir() {
                dir.join("run.h5")
            } else {
                dir.clone()
            },
            -1,
        ),
        (None, None, Some(f)) => Begin::File(f.clone(), a.point),
        _ => {
            return Err(input(
                "give exactly one start: --hopf [N], --from DIR or --file F",
            ))
        }
    };
    let (scene, set) = (a.scene.clone(), a.set.clone());
    let base = stresslet_scene::load(&scene, &set).map_err(input)?;
    let load: Arc<front::SceneLoader> = Arc::new(move |extra: &[String]| {
        let mut over = set.clone();
        over.extend_from_slice(extra);
        stresslet_scene::load(&scene, &over)
    });
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-continue", base.name)));
    utf8_path(&out, "--out")?;
    if out.exists() && !out.is_dir() {
        return Err(input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    let req = Request {
        param: a.param.clone(),
        to: a.to,
        begin,
        orbit: a.orbit,
        period: a.period,
        dt: a.dt,
        settings: a.settings.clone(),
    };
    let what = if a.orbit { "orbits" } else { "points" };
    let mut bar = Progress::new(a.settings.max_points as u64, "{pos}/{len}", what);
    // the branch is computed before the directory is made: bad input writes nothing
    let outcome = front::compute(load, &a.scene, &req, &mut |i, n| bar.count(i, n, None))
        .map_err(classified)?;
    bar.finish();
    std::fs::create_dir_all(&out).map_err(|e| input(format!("--out {}: {e}", out.display())))?;
    let _lock = stresslet_io::DirLock::acquire(&out)
        .map_err(|e| input(format!("--out {}: {e}", out.display())))?;
    front::write(&out, &outcome).map_err(classified)?;
    print!("{}", outcome.report);
    println!("wrote {}/branch.{{csv,h5,json,png}}", out.display());
    Ok(ExitCode::SUCCESS)
}
