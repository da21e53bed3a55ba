//! Validating a run before anything is written: the model, its well-posedness, the initial
//! state (from the scene's initial condition or an earlier run's snapshot), and the stepper.

use crate::memory::check_memory;
use crate::{build_stepper, Prepared, RunError};
use std::path::Path;
use stresslet_model::{linear, Model};
use stresslet_scene::{initial_fields, Initial, Scene};

/// Validates everything a run needs (scene, well-posedness, initial condition) and builds the
/// stepper. Writes nothing.
///
/// # Errors
/// [`RunError`] describing the first problem.
pub fn prepare(scene: Scene, allow_ill_posed: bool) -> Result<Prepared, RunError> {
    let model = scene.build_model()?;
    check_memory(&scene, model.n_fields())?;
    let mut warnings: Vec<serde_json::Value> = scene
        .notes
        .iter()
        .map(|n| serde_json::json!({"kind": "scene", "message": n}))
        .collect();
    let wp = linear::well_posedness(&*model);
    if !wp.well_posed {
        if !(allow_ill_posed || scene.allow_ill_posed) {
            return Err(RunError::IllPosed(wp.reason, String::new()));
        }
        warnings.push(serde_json::json!({"kind": "ill_posed", "message": wp.reason}));
    }
    let names = model.field_names();
    let grid = scene.grid();
    let x = grid.x();
    if let Some(td) = &scene.two_d {
        let fields = initial_2d(&scene, td, &*model)?;
        check_densities(&fields, &*model, x)?;
        let stepper = build_stepper(&scene, model, &fields)?;
        return Ok(Prepared {
            scene,
            stepper,
            warnings,
            allowed_ill_posed: allow_ill_posed,
        });
    }
    let fields = match &scene.initial {
        Initial::File { path, index } => {
            let snap =
                stresslet_io::read_snapshot(Path::new(path), *index, names).map_err(|e| {
                    RunError::Initial {
                        key: "initial.path".into(),
                        message: e.to_string(),
                    }
                })?;
            let (l, n) = (scene.domain.x_length(), scene.domain.nx());
            if snap.x.len() != n {
                return Err(RunError::Initial {
                    key: "initial.path".into(),
                    message: format!(
                        "{path}: snapshot has {} grid points, domain.n = {n}",
                        snap.x.len(),
                    ),
                });
            }
            let dx = l / n as f64;
            if (snap.x[0] - x[0]).abs() > 1e-9 * dx {
                let on = |x0: f64| {
                    if x0.abs() <= 1e-9 * dx {
                        "nodes j L/n (a periodic spectral run)"
                    } else {
                        "cell centres (j + 1/2) L/n (a run with walls or finite volumes)"
                    }
                };
                return Err(RunError::Initial {
                    key: "initial.path".into(),
                    message: format!(
                        "{path}: the snapshot lies on {}, this run's grid on {}: loading it would shift the state by half a cell",
                        on(snap.x[0]),
                        on(x[0])
                    ),
                });
            }
            let l_file = snap.x.get(1).map_or(0.0, |x1| (x1 - snap.x[0]) * n as f64);
            if (l_file - l).abs() > 1e-9 * l {
                return Err(RunError::Initial {
                    key: "initial.path".into(),
                    message: format!(
                        "{path}: snapshot domain length {l_file} differs from domain.L = {l}"
                    ),
                });
            }
            for (name, v) in &snap.fields {
                if let Some(j) = v.iter().position(|z| !z.is_finite()) {
                    return Err(RunError::Initial {
                        key: "initial.path".into(),
                        message: format!(
                            "{path}: field {name} is not finite at x = {:.6e}",
                            snap.x[j]
                        ),
                    });
                }
            }
            snap.fields.into_iter().map(|(_, v)| v).collect()
        }
        other => initial_fields(other, names, &model.steady_state(), &grid).unwrap_or_default(),
    };
    check_densities(&fields, &*model, x)?;
    let stepper = build_stepper(&scene, model, &fields)?;
    Ok(Prepared {
        scene,
        stepper,
        warnings,
        allowed_ill_posed: allow_ill_posed,
    })
}

/// The species densities (ρ for one species; ρ1 = ρ + φ and ρ2 = ρ − φ for the mixture) start
/// non-negative: a negative concentration is no physical state (the finite-volume method
/// refused it; the spectral one took it without a word).
fn check_densities(fields: &[Vec<f64>], model: &dyn Model, x: &[f64]) -> Result<(), RunError> {
    let d0 = usize::from(model.has_strain());
    for (k, row) in model.species().iter().enumerate() {
        let n = fields.first().map_or(0, Vec::len);
        for j in 0..n {
            let v: f64 = row
                .iter()
                .enumerate()
                .map(|(d, w)| w * fields.get(d0 + d).map_or(0.0, |f| f[j]))
                .sum();
            if v < 0.0 {
                return Err(RunError::Initial {
                    key: "initial".into(),
                    message: format!(
                        "species {} of the initial state is negative ({v:e}) at grid point {j} (x = {:e}): densities must be >= 0 (lower the perturbation amplitude)",
                        k + 1,
                        x.get(j).copied().unwrap_or(f64::NAN)
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The initial fields of a 2D or 3D scene on its row-major (nz ×) ny × nx grid.
fn initial_2d(
    scene: &Scene,
    td: &stresslet_scene::TwoD,
    model: &dyn Model,
) -> Result<Vec<Vec<f64>>, RunError> {
    let names = model.field_names();
    let steady = model.steady_state();
    let grid = scene.grid();
    let n = grid.len();
    let l = scene.domain.lengths();
    if let Some(modes) = &td.modes {
        let mut f: Vec<Vec<f64>> = steady.iter().map(|s| vec![*s; n]).collect();
        for m in modes {
            let Some(k) = names.iter().position(|nm| *nm == m.field) else {
                return Err(RunError::Initial {
                    key: "initial.modes".into(),
                    message: format!("no field `{}` (fields: {})", m.field, names.join(", ")),
                });
            };
            for (i, v) in f[k].iter_mut().enumerate() {
                let p = grid.point(i);
                let arg = 2.0
                    * std::f64::consts::PI
                    * m.n
                        .iter()
                        .zip(&p)
                        .zip(&l)
                        .map(|((&na, &pa), &la)| na as f64 * pa / la)
                        .sum::<f64>();
                *v += m.amp * (arg + m.phase).cos();
            }
        }
        return Ok(f);
    }
    if matches!(scene.initial, Initial::File { .. }) {
        return Err(RunError::Initial {
            key: "initial.kind".into(),
            message: format!(
                "\"file\" is not supported in {}D (use steady, noise or modes)",
                scene.domain.dim()
            ),
        });
    }
    initial_fields(&scene.initial, names, &steady, &grid).ok_or_else(|| RunError::Initial {
        key: "initial".into(),
        message: format!(
            "this initial kind does not apply to a {}D scene",
            scene.domain.dim()
        ),
    })
}
