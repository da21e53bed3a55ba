//! The stepper a scene asks for: spectral, finite volumes or a moving mesh in 1D, the 2D and 3D spectral
//! steppers.

use crate::RunError;
use std::sync::Arc;
use stresslet_fv::{FvConfig, FvStepper, Limiter};
use stresslet_model::{Domain, Model, Stepper};
use stresslet_scene::{FvLimiter, Method, Scene};
use stresslet_spectral::{SpectralConfig, SpectralStepper};

/// Builds the stepper for a scene from given initial fields.
///
/// # Errors
/// [`RunError::Initial`] if the fields do not fit the grid.
pub fn build_stepper(
    scene: &Scene,
    model: Arc<dyn Model>,
    fields: &[Vec<f64>],
) -> Result<Box<dyn Stepper>, RunError> {
    let initial_error = |e: &dyn std::fmt::Display| RunError::Initial {
        key: "initial".into(),
        message: e.to_string(),
    };
    let line = scene.domain.as_line();
    let td = scene.two_d.as_ref();
    if let (Some(td), Domain::Box { .. }, stresslet_scene::ModelSpec::Mixture(p)) =
        (td, scene.domain, &scene.model)
    {
        let mixture = stresslet_model::Mixture::new(p.clone()).map_err(|e| initial_error(&e))?;
        let (c, l) = (scene.domain.counts(), scene.domain.lengths());
        let cfg = stresslet_spectral3d::Spectral3dConfig {
            n: [c[0], c[1], c[2]],
            l: [l[0], l[1], l[2]],
            mu: td.mu,
            eta_s: td.eta_s,
            dealias: scene.dealias > 1.0,
            time: scene.time,
        };
        let st = stresslet_spectral3d::new_stepper(Arc::new(mixture), &cfg, fields)
            .map_err(|e| initial_error(&e))?;
        return Ok(Box::new(st));
    }
    if let (Some(td), Domain::Plane { lx, ly, nx, ny }) = (td, scene.domain) {
        let stresslet_scene::ModelSpec::Mixture(p) = &scene.model else {
            return Err(RunError::Initial {
                key: "model".into(),
                message: "dim = 2 solves the mixture".into(),
            });
        };
        let mixture = stresslet_model::Mixture::new(p.clone()).map_err(|e| initial_error(&e))?;
        let cfg = stresslet_spectral2d::Spectral2dConfig {
            nx,
            ny,
            lx,
            ly,
            mu: td.mu,
            eta_s: td.eta_s,
            dealias: scene.dealias > 1.0,
            time: scene.time,
            mask: scene.cell_mask(),
            kappa: scene.anchor_stiffness(),
            refine: scene.refine.map(|r| stresslet_spectral2d::Refine2d {
                nx_max: r.n_max,
                tail: r.tail,
            }),
            coefficients: {
                let td = td.clone();
                Some(stresslet_spectral2d::OnGrid(Arc::new(move |g| {
                    (td.mask(g), td.kappa(g))
                })))
            },
            free: match &td.boundary {
                stresslet_scene::CellBoundary::Free(f) => {
                    let grid = scene.grid();
                    Some(stresslet_spectral2d::FreeCellConfig {
                        psi: td.indicator(&grid).unwrap_or_default(),
                        residual: f.residual,
                        anchors: td
                            .anchor_spots(&grid)
                            .into_iter()
                            .map(
                                |(profile, kappa, friction)| stresslet_spectral2d::AnchorSpot {
                                    profile,
                                    kappa,
                                    friction,
                                },
                            )
                            .collect(),
                        tol: f.tol,
                        max_iter: f.max_iter,
                    })
                }
                stresslet_scene::CellBoundary::Mask => None,
            },
        };
        let st = stresslet_spectral2d::Spectral2dStepper::new(Arc::new(mixture), cfg, fields)
            .map_err(|e| initial_error(&e))?;
        return Ok(Box::new(st));
    }
    let Some((l, n, walls)) = line else {
        return Err(RunError::Initial {
            key: "dim".into(),
            message: format!(
                "no stepper for a {} with model {}",
                scene.domain.describe(),
                scene.model_name()
            ),
        });
    };
    match scene.method {
        Method::Spectral => {
            let cfg = SpectralConfig {
                n,
                l,
                dealias: scene.dealias,
                time: scene.time,
                walls,
                refine: scene.refine.map(|r| stresslet_spectral::Refinement {
                    n_max: r.n_max,
                    tail: r.tail,
                }),
            };
            let st = SpectralStepper::new(model, cfg, fields).map_err(|e| initial_error(&e))?;
            Ok(Box::new(st))
        }
        Method::Fv { limiter, cfl } => {
            let cfg = FvConfig {
                n,
                l,
                walls,
                limiter: match limiter {
                    FvLimiter::Minmod => Limiter::Minmod,
                    FvLimiter::VanLeer => Limiter::VanLeer,
                    FvLimiter::Mc => Limiter::Mc,
                    FvLimiter::Upwind => Limiter::Upwind,
                },
                cfl,
                time: scene.time,
            };
            let st = FvStepper::new(model, cfg, fields).map_err(|e| initial_error(&e))?;
            Ok(Box::new(st))
        }
        Method::Moving(k) => {
            let st = moving_stepper(scene, k, model, fields).map_err(|e| initial_error(&e))?;
            Ok(Box::new(st))
        }
    }
}

/// A moving-mesh stepper for a line scene, from fields on any uniform grid of the period
/// (their trigonometric interpolants are evaluated at the nodes): `domain.n` nodes, or for an
/// adaptive scene handing over `domain.n_max`, written every `n_max / n`-th.
fn moving_stepper(
    scene: &Scene,
    k: stresslet_scene::MeshKnobs,
    model: Arc<dyn Model>,
    fields: &[Vec<f64>],
) -> Result<stresslet_moving::MovingStepper, String> {
    let (l, n, _) = scene
        .domain
        .as_line()
        .ok_or_else(|| "the moving mesh solves a line".to_string())?;
    let mut nodes = scene.clone();
    // a hand-over takes as many nodes as the finest grid had points
    let n_nodes = scene.refine.map_or(n, |r| r.n_max);
    nodes.domain = scene.domain.with_counts(&[n_nodes]);
    let cfg = stresslet_moving::MovingConfig {
        n: n_nodes,
        l,
        tol: scene.time.tol.unwrap_or(1e-6),
        dt: scene.time.dt,
        dt_min: scene.time.dt_min,
        dt_max: scene.time.dt_max,
        mesh: stresslet_moving::MeshSettings {
            tau: k.tau,
            smoothing: k.smoothing,
            weight: k.weight,
        },
    };
    stresslet_moving::from_uniform(model, cfg, fields, nodes.grid())?.writing_on(scene.grid())
}

/// The moving mesh an adaptive run hands over to when it outgrows its finest grid
/// (`domain.outgrow = "moving"`): `domain.n_max` nodes (snapshots keep every
/// `n_max / n`-th, on the starting grid's size) spread by the monitor of the working grid's
/// state, that state's Fourier series evaluated at them, the run's time, next step and
/// work carried on.
///
/// # Errors
/// [`RunError::Initial`] if the moving mesh cannot start from that state.
pub fn hand_over(scene: &Scene, from: &mut dyn Stepper) -> Result<Box<dyn Stepper>, RunError> {
    let mut fields = vec![];
    from.fields_into(&mut fields);
    let model = scene.build_model()?;
    let st = moving_stepper(scene, stresslet_scene::MeshKnobs::default(), model, &fields).map_err(
        |e| RunError::Initial {
            key: "domain.outgrow".into(),
            message: format!("the moving mesh cannot take over at t = {}: {e}", from.t()),
        },
    )?;
    Ok(Box::new(st.continuing(from.t(), from.dt(), from.stats())))
}
