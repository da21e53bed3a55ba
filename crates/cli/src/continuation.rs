//! `stresslet continue`: a branch of travelling waves or periodic orbits in one scene
//! parameter, written as branch.csv, branch.h5, branch.json and branch.png (the work is in
//! `stresslet_continuation::front`, which the Python wheel shares).

use crate::{input, utf8_path, Progress};
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use stresslet_continuation::front::{self, Begin, FrontError, Request};
use stresslet_continuation::Settings;

/// What `stresslet continue` takes.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file or bundled scene name (a periodic 1D scene).
    pub scene: String,
    /// Override a scene key.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The parameter to move (a key under params., e.g. params.zeta_avg).
    #[arg(long)]
    pub param: String,
    /// Where to move it (negative values as they are: --to -5).
    #[arg(long, allow_negative_numbers = true)]
    pub to: f64,
    /// Start from the Hopf point of the homogeneous state of box mode N (without N: the
    /// first met as the parameter moves towards --to).
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "0",
          conflicts_with_all = ["from", "file", "steady"],
          required_unless_present_any = ["from", "file", "steady"])]
    pub hopf: Option<usize>,
    /// Start from the stationary bifurcation of the homogeneous state of box mode N (a real
    /// eigenvalue through zero; without N: the first met): the steady patterns born there.
    #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "0",
          conflicts_with_all = ["from", "file", "orbit"])]
    pub steady: Option<usize>,
    /// Start from a run's last snapshot (DIR or DIR/run.h5) at the scene's parameter value;
    /// its speed is read off the last two snapshots.
    #[arg(long, value_name = "DIR", conflicts_with = "file")]
    pub from: Option<PathBuf>,
    /// Start from snapshot --point of a run file, or point --point of a branch.h5.
    #[arg(long, value_name = "F")]
    pub file: Option<PathBuf>,
    /// With --file: the snapshot or point (negative counts from the end).
    #[arg(long, default_value_t = -1, allow_negative_numbers = true)]
    pub point: i64,
    /// Output directory [default: out/<scene name>-continue].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the branch the output directory holds (its branch.csv, .h5, .json and .png).
    #[arg(long)]
    pub force: bool,
    /// First arclength step (from a Hopf point: the first wave's amplitude).
    #[arg(long, default_value_t = 0.01)]
    pub ds: f64,
    /// Largest arclength step.
    #[arg(long, default_value_t = 0.1)]
    pub ds_max: f64,
    /// Most points on the branch.
    #[arg(long, default_value_t = 200)]
    pub max_points: usize,
    /// Continue periodic orbits by Newton–Krylov shooting instead of travelling waves: swaps
    /// (standing oscillations) and modulated waves (relative periodic orbits, found at the
    /// shortest period and their shift); from a run (--from, --file) or a Hopf point (--hopf N:
    /// the standing oscillation born there).
    #[arg(long)]
    pub orbit: bool,
    /// With --orbit: a standing orbit's period guess [default: the run's swap period, or for a
    /// modulated wave its modulation period as the sweep classifier reads it, reduced to the
    /// orbit's shortest period with its shift].
    #[arg(long, requires = "orbit")]
    pub period: Option<f64>,
    /// With --orbit: the flow map's time step (a period takes ceil(T/dt) equal ARK4 steps).
    #[arg(long, default_value_t = 0.01)]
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
        _ if a.steady.is_some() => Begin::Steady(a.steady),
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
                "give exactly one start: --hopf [N], --steady [N], --from DIR or --file F",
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
    // an earlier branch is replaced only when asked (checked again under the lock)
    let refuse_existing = |out: &std::path::Path| -> anyhow::Result<()> {
        let old = front::existing_branch(out);
        if !a.force && !old.is_empty() {
            return Err(input(format!(
                "--out {}: holds a branch ({}); pass --force to replace it, or choose another directory",
                out.display(),
                old.join(", ")
            )));
        }
        Ok(())
    };
    refuse_existing(&out)?;
    let req = Request {
        param: a.param.clone(),
        to: a.to,
        begin,
        orbit: a.orbit,
        period: a.period,
        dt: a.dt,
        settings: Settings {
            ds: a.ds,
            ds_max: a.ds_max,
            max_points: a.max_points,
            ..Default::default()
        },
    };
    if !a.orbit {
        if let Some((_, n, _)) = base.domain.as_line() {
            let nf = base.build_model().map_err(input)?.n_fields();
            let cost = front::dense_cost(n, nf);
            if cost.seconds > 30.0 {
                eprintln!(
                    "note: each point factors and decomposes a dense Jacobian of {} unknowns (domain.n = {n}): roughly {} a point, up to {} for --max-points {}; a smaller domain.n is much faster (the cost grows as n³)",
                    cost.unknowns,
                    front::duration(cost.seconds),
                    front::duration(cost.seconds * a.max_points as f64),
                    a.max_points
                );
            }
        }
    }
    let what = if a.orbit { "orbits" } else { "points" };
    let mut bar = Progress::new(a.max_points as u64, "{pos}/{len}", what);
    // the branch is computed before the directory is made: bad input writes nothing
    let outcome = front::compute(load, &a.scene, &req, &mut |i, n| bar.count(i, n, None))
        .map_err(classified)?;
    bar.finish();
    // from here the branch is computed: a full disk is a failure (exit 1), not the input's
    let not_written =
        "the branch was computed but not written; free space and run the command again";
    std::fs::create_dir_all(&out).map_err(|e| {
        if e.kind() == std::io::ErrorKind::StorageFull {
            anyhow::Error::new(e).context(not_written)
        } else {
            input(format!("--out {}: {e}", out.display()))
        }
    })?;
    let _lock = stresslet_io::DirLock::acquire(&out).map_err(|e| {
        if e.is_disk_full() {
            anyhow::Error::new(e).context(not_written)
        } else {
            input(format!("--out {}: {e}", out.display()))
        }
    })?;
    refuse_existing(&out)?;
    front::write(&out, &outcome)
        .map_err(classified)
        .context(not_written)?;
    print!("{}", outcome.report);
    println!("wrote {}/branch.{{csv,h5,json,png}}", out.display());
    Ok(ExitCode::SUCCESS)
}
