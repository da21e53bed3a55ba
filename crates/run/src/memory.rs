//! Sizes refused before anything is allocated: a run's stepper, a linear analysis.

use crate::RunError;
use stresslet_fv::FvConfig;
use stresslet_model::Domain;
use stresslet_scene::{Method, Scene, SceneError};
use stresslet_spectral::{Scheme, SpectralConfig};

/// Bytes a stepper for this scene will allocate, as its discretisation estimates them (an
/// upper estimate, computed before anything is allocated).
pub fn memory_estimate(scene: &Scene, n_fields: usize) -> f64 {
    let Some((l, n, walls)) = scene.domain.as_line() else {
        return match scene.domain {
            Domain::Plane { nx, ny, .. } => {
                // an adaptive run ends at its largest grid
                let k = scene.refine.map_or(1, |r| (r.n_max / nx).max(1));
                let free = scene.two_d.as_ref().map_or(0.0, |td| match td.boundary {
                    stresslet_scene::CellBoundary::Free(_) => {
                        stresslet_spectral2d::free_cell_memory_estimate(nx, ny, td.anchors.len())
                    }
                    stresslet_scene::CellBoundary::Mask => 0.0,
                });
                stresslet_spectral2d::memory_estimate(nx * k, ny * k) + free
            }
            Domain::Box { nx, ny, nz, .. } => stresslet_spectral3d::memory_estimate(nx, ny, nz),
            _ => f64::INFINITY,
        };
    };
    match scene.method {
        Method::Spectral => {
            let mut cfg = SpectralConfig::new(n, l, Scheme::Ark4, scene.time.dt, scene.time.tol);
            cfg.walls = walls;
            cfg.dealias = scene.dealias;
            cfg.refine = scene.refine.map(|r| stresslet_spectral::Refinement {
                n_max: r.n_max,
                tail: r.tail,
            });
            cfg.memory_estimate(n_fields)
        }
        Method::Fv { .. } => {
            let mut cfg = FvConfig::new(n, l, Scheme::Ark4, scene.time.dt, scene.time.tol);
            cfg.walls = walls;
            // every field counted as a density: an upper estimate
            cfg.memory_estimate(n_fields, n_fields)
        }
        Method::Moving(_) => stresslet_moving::memory_estimate(n, n_fields),
    }
}

/// Memory this process can still allocate: the least of the machine's `MemAvailable`, the
/// room under the address-space limit (`ulimit -v`) and under the cgroup's limit (a Slurm job's
/// or a container's), if any is known.
pub fn available_memory() -> Option<f64> {
    stresslet_io::memory::available_memory()
}

pub(crate) fn check_memory(scene: &Scene, n_fields: usize) -> Result<(), RunError> {
    let need = memory_estimate(scene, n_fields);
    let limits = stresslet_io::memory::MemoryLimits::now();
    let limit = limits.available().unwrap_or(f64::INFINITY).min(1e15);
    if need > 0.8 * limit {
        return Err(RunError::Scene(SceneError::Invalid {
            key: match (scene.domain.dim(), scene.refine) {
                (1, None) => "domain.n",
                (_, Some(_)) => "domain.n_max",
                _ => "domain.nx",
            }
            .into(),
            message: format!(
                "{}: a stepper this size needs about {:.2} GiB, more than {:.2} GiB ({} {:.2} GiB free)",
                scene.refine.map_or(scene.domain.nx(), |r| r.n_max),
                need / 2f64.powi(30),
                0.8 * limit / 2f64.powi(30),
                limits.binding(),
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
    let limits = stresslet_io::memory::MemoryLimits::now();
    let limit = limits.available().unwrap_or(f64::INFINITY).min(1e15);
    // per point: q, the eigenvalues and their copies in the report (≈ 16 numbers)
    let per = 16.0 * 8.0;
    let modes = scene.domain.points() as f64 / 2.0;
    for (key, count) in [("domain.n", modes), ("--nq", nq as f64)] {
        if count * per > 0.5 * limit {
            return Err(RunError::Scene(SceneError::Invalid {
                key: key.into(),
                message: format!(
                    "{count:e} points of the dispersion curve need about {:.1} GiB, more than half the {:.1} GiB free ({})",
                    count * per / 2f64.powi(30),
                    limit / 2f64.powi(30),
                    limits.binding()
                ),
            }));
        }
    }
    Ok(())
}
