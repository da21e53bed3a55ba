//! # stresslet
//!
//! Facade over the stresslet workspace: models ([`model`]), scene files ([`scene`]), the
//! spectral stepper ([`spectral`]), the blow-up detector ([`blowup`]), I/O ([`io`]) and the run
//! driver ([`run`]).
//! See the README for the command line and the scene-file reference.

pub use stresslet_blowup as blowup;
pub use stresslet_fv as fv;
pub use stresslet_imex as imex;
pub use stresslet_io as io;
pub use stresslet_model as model;
pub use stresslet_moving as moving;
pub use stresslet_run as run;
pub use stresslet_scene as scene;
pub use stresslet_spectral as spectral;
pub use stresslet_spectral2d as spectral2d;
pub use stresslet_spectral3d as spectral3d;
