//! Sizes refused before anything is allocated: a run's stepper, a linear analysis.

use crate::RunError;
use stresslet_scene::{Scene, SceneError};

/// Bytes a stepper for this scene will allocate (state, the six ARK stages, SBDF history and the
/// padded product grids), an upper estimate.
pub fn memory_estimate(scene: &Scene, n_fields: usize) -> f64 {
    if let Some(td) = &scene.two_d {
        // 3 fields × 2 halves of ny(nx/2+1) complex coefficients × (state, 6 ARK stages ×2,
        // SBDF history, stage scratch), plus 8 grid and 7 spectrum scratch arrays
        let n = td.nx as f64 * td.ny as f64;
        return 3.0 * n * 16.0 * 20.0 + 8.0 * n * 8.0 + 7.0 * n * 8.0 + 2.0 * n * 8.0;
    }
    let ng = if scene.walls { 2 * scene.n } else { scene.n } as f64;
    let nf = n_fields as f64;
    let coefficients = nf * (ng / 2.0 + 1.0) * 16.0 * 20.0;
    let grids = (nf + 8.0) * ng * scene.dealias.max(1.0) * 8.0 * 2.0;
    coefficients + grids
}

/// Memory the machine can give (`MemAvailable` of /proc/meminfo), if known.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

pub(crate) fn check_memory(scene: &Scene, n_fields: usize) -> Result<(), RunError> {
    let need = memory_estimate(scene, n_fields);
    let limit = available_memory().unwrap_or(f64::INFINITY).min(1e15);
    if need > 0.8 * limit {
        return Err(RunError::Scene(SceneError::Invalid {
            key: "domain.n".into(),
            message: format!(
                "{}: a stepper this size needs about {:.1} GiB, more than the {:.1} GiB this machine has free",
                scene.n,
                need / 2f64.powi(30),
                limit / 2f64.powi(30)
            ),
        }));
    }
    Ok(())
}

/// Checks that the linear analysis of a scene (its `domain.n / 2` box modes and `nq` points of a
/// continuum curve) fits in the machine's free memory, before anything is allocated.
///
/// # Errors
/// [`RunError::Scene`] naming `domain.n` (or `--nq`) with the sizes.
pub fn check_linear(scene: &Scene, nq: usize) -> Result<(), RunError> {
    let limit = available_memory().unwrap_or(f64::INFINITY).min(1e15);
    // per point: q, the eigenvalues and their copies in the report (≈ 16 numbers)
    let per = 16.0 * 8.0;
    let modes = scene
        .two_d
        .as_ref()
        .map_or(scene.n as f64 / 2.0, |td| td.nx as f64 * td.ny as f64 / 2.0);
    for (key, count) in [("domain.n", modes), ("--nq", nq as f64)] {
        if count * per > 0.5 * limit {
            return Err(RunError::Scene(SceneError::Invalid {
                key: key.into(),
                message: format!(
                    "{count:e} points of the dispersion curve need about {:.1} GiB, more than half the {:.1} GiB this machine has free",
                    count * per / 2f64.powi(30),
                    limit / 2f64.powi(30)
                ),
            }));
        }
    }
    Ok(())
}
