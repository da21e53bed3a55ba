//! # stresslet-scene
//!
//! Scene files: a TOML file that names its model and only the physics it needs. This crate
//! parses it, applies `--set key=value` overrides, validates every key (errors name the key,
//! the value and the constraint) and builds the model and the initial fields.
//!
//! See the README's "Scene file reference" for every key and its default.

mod bundled;
mod initial;
mod overrides;
mod raw;
mod two_d;

pub use bundled::{bundled, bundled_names};
pub use initial::{band_limited_noise, initial_fields, Initial, ModeSpec, NOISE_MODES};
pub use overrides::{apply_override, check_key, MAX_KEY_DEPTH};
pub use two_d::{
    Anchor, Cell, CellBoundary, FreeSettings, Mode2d, TwoD, FREE_KAPPA, FREE_RESIDUAL,
};

use raw::{
    count, finite, req_f64, required, FluidRaw, Mixture2dRaw, MixtureRaw, RawBlowup, RawDomain,
    RawScene, SingleRaw, WettingRaw,
};
use std::path::Path;
use std::sync::Arc;
use stresslet_blowup::BlowupConfig;
pub use stresslet_imex::{Parallelism, Scheme, TimeConfig, Turnover};
use stresslet_model::{
    ActiveStress, Fluid, FluidParams, Mixture, MixtureParams, Model, Single, SingleParams,
    Unbinding, Wetting, WettingParams,
};
pub use stresslet_model::{Boundary, Domain, Grid};

/// Errors reading or validating a scene. All are the user's to fix (exit code 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A key has a bad value, a wrong type, or is not allowed.
    #[error("{key}: {message}")]
    Invalid {
        /// dotted key
        key: String,
        /// what is wrong
        message: String,
    },
    /// The file is not valid TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Parse {
        /// file or scene name
        origin: String,
        /// parser message
        message: String,
    },
    /// The file could not be read.
    #[error("{path}: {message}")]
    Read {
        /// path
        path: String,
        /// OS message
        message: String,
    },
}

impl SceneError {
    pub(crate) fn invalid(key: impl Into<String>, message: impl Into<String>) -> Self {
        SceneError::Invalid {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Spatial method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Pseudo-spectral (`space.method = "spectral"`).
    Spectral,
    /// Finite volume (`space.method = "fv"`): `space.limiter`, `space.cfl`.
    Fv {
        /// `minmod`, `vanleer` (default), `mc` or `upwind`
        limiter: FvLimiter,
        /// largest advective Courant number (default 0.5, which keeps species positive)
        cfl: f64,
    },
    /// A moving mesh (`space.method = "moving"`, a periodic line): `domain.n` nodes that follow
    /// the solution, `space.mesh_tau`, `space.mesh_weight`, `space.mesh_smoothing`.
    Moving(MeshKnobs),
}

/// What an adaptive run does when it would outgrow `domain.n_max` (`domain.outgrow`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Outgrow {
    /// `"stop"` (default): the run ends `unresolved`, saying to raise `domain.n_max`.
    #[default]
    Stop,
    /// `"moving"`: the run goes on on a moving mesh of `domain.n` nodes (the default mesh
    /// settings), started from the Fourier series of its finest grid evaluated at the nodes.
    Moving,
}

/// How a moving mesh moves (`space.mesh_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshKnobs {
    /// `space.mesh_tau`: the mesh's relaxation time towards equidistribution, in units of the
    /// fastest strain rate's time (default 1)
    pub tau: f64,
    /// `space.mesh_weight`: the monitor's solution-adaptive part against its uniform floor
    /// (default 1: a third of the nodes stay spread over the line)
    pub weight: f64,
    /// `space.mesh_smoothing`: passes of the (1, 2, 1)/4 filter over the monitor (default 4)
    pub smoothing: usize,
}

impl Method {
    /// The scene's `space.method` name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Spectral => "spectral",
            Method::Fv { .. } => "fv",
            Method::Moving(_) => "moving",
        }
    }
}

impl Default for MeshKnobs {
    fn default() -> Self {
        MeshKnobs {
            tau: 1.0,
            weight: 1.0,
            smoothing: 4,
        }
    }
}

/// The fewest nodes of a moving mesh (its fourth-order stencils reach three nodes each way).
pub const MOVING_MIN_NODES: usize = 16;

/// Slope limiter of the finite-volume reconstruction, as named in the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FvLimiter {
    /// minmod
    Minmod,
    /// van Leer
    VanLeer,
    /// monotonised central
    Mc,
    /// first-order upwind
    Upwind,
}

/// The model a scene names, with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSpec {
    /// M1, `model = "mixture"`.
    Mixture(MixtureParams),
    /// M2, `model = "single"`.
    Single(SingleParams),
    /// M3, `model = "fluid"`.
    Fluid(FluidParams),
    /// M4, `model = "wetting"`.
    Wetting(WettingParams),
}

/// The models a scene can name, with their field names (the model crate's own lists).
pub const MODELS: &[(&str, &[&str])] = &[
    ("mixture", stresslet_model::mixture::FIELDS),
    ("single", stresslet_model::single::SINGLE_FIELDS),
    ("fluid", stresslet_model::single::FLUID_FIELDS),
    ("wetting", stresslet_model::mixture::FIELDS),
];

impl ModelSpec {
    /// Whether the model binds and unbinds (has local turnover sources).
    pub fn has_turnover(&self) -> bool {
        match self {
            ModelSpec::Mixture(p) => p.turnover,
            ModelSpec::Wetting(p) => p.mixture.turnover,
            ModelSpec::Single(_) | ModelSpec::Fluid(_) => true,
        }
    }

    /// The scene's `model` name.
    pub fn name(&self) -> &'static str {
        match self {
            ModelSpec::Mixture(_) => "mixture",
            ModelSpec::Single(_) => "single",
            ModelSpec::Fluid(_) => "fluid",
            ModelSpec::Wetting(_) => "wetting",
        }
    }

    /// Field names in storage order.
    pub fn field_names(&self) -> &'static [&'static str] {
        let name = self.name();
        MODELS
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(&[], |(_, f)| f)
    }
}

/// A validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// `name`
    pub name: String,
    /// `description`
    pub description: String,
    /// `model` + `[params]`
    pub model: ModelSpec,
    /// `allow_ill_posed`
    pub allow_ill_posed: bool,
    /// `[domain]`: a line (`L`, `n`, `boundary`: periodic, or closed walls at x = 0 and x = L
    /// with v = 0 and no flux), with `dim = 2` a periodic plane (`Lx`, `Ly`, `nx`, `ny`), with
    /// `dim = 3` a periodic box (`Lx`, `Ly`, `Lz`, `nx`, `ny`, `nz`).
    pub domain: Domain,
    /// `space.method`
    pub method: Method,
    /// `space.dealias`
    pub dealias: f64,

    /// `time.t_end`
    pub t_end: f64,
    /// `[time]` (scheme, first or fixed step, tolerance, step bounds) and `space.parallel`
    /// (the stepper's per-coefficient loops on all threads: default on a plane; off on a line
    /// and inside sweeps, which run points in parallel), as the IMEX schemes take them.
    pub time: TimeConfig,
    /// `[initial]`
    pub initial: Initial,
    /// `output.every`
    pub every: f64,
    /// `output.checkpoint_every`: write `checkpoint.h5` after the first step past each
    /// multiple of this time, and at the end (none: only when interrupted).
    pub checkpoint_every: Option<f64>,
    /// `[blowup]`: the blow-up detector's policies.
    pub blowup: BlowupConfig,
    /// The scene as TOML after overrides (stored in run files).
    pub toml: String,
    /// Things the user should know about how the scene was read (e.g. ignored keys).
    pub notes: Vec<String>,
    /// `dim = 2` or `3`: the physics of M5 (moduli, modes; in 2D also the cell and anchors).
    pub two_d: Option<TwoD>,
    /// `domain.adaptive`: the refinement of an adaptive run (`None`: the grid is fixed)
    pub refine: Option<Refine>,
    /// `domain.outgrow`: what an adaptive run does when its finest grid no longer resolves
    /// the solution.
    pub outgrow: Outgrow,
    /// `time.max_steps`: the most steps an adaptive run may take. It stops as `stalled` when
    /// its steps reach this, or when at the steady pace of its last steps it would (see
    /// [`MAX_STEPS_DEFAULT`]). Fixed-step runs are bounded by [`MAX_STEPS`] when they load.
    pub max_steps: f64,
}

/// The default `time.max_steps`: 10^8 steps, hours of work at n = 1024 on one core.
pub const MAX_STEPS_DEFAULT: f64 = 1e8;

/// Most regular snapshots a scene may ask for (`time.t_end / output.every`).
pub const MAX_SNAPSHOTS: f64 = 1e7;

/// Most fixed steps a scene may ask for (`time.t_end / time.dt`).
pub const MAX_STEPS: f64 = 1e10;

/// Reads a scene from a path, or a bundled scene by bare name (`s1`, …), and applies overrides.
///
/// # Errors
/// [`SceneError`] naming the key on any problem.
pub fn load(path_or_name: &str, overrides: &[String]) -> Result<Scene, SceneError> {
    let p = Path::new(path_or_name);
    let (text, origin, stem) = if p.exists() {
        let text = read_text_file(p)?;
        let stem = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        (text, p.display().to_string(), stem)
    } else if let Some(text) = bundled(path_or_name) {
        (
            text.to_string(),
            format!("bundled scene `{path_or_name}`"),
            path_or_name.to_string(),
        )
    } else {
        return Err(SceneError::Read {
            path: path_or_name.to_string(),
            message: format!(
                "no such file, and not a bundled scene (bundled: {}){}",
                bundled_names().join(", "),
                did_you_mean(path_or_name, &bundled_names())
            ),
        });
    };
    parse(&text, &origin, &stem, overrides)
}

/// Largest size of a scene or sweep file read.
const MAX_TEXT: u64 = 16 << 20;

/// Reads a text file, refusing anything but a regular file: the open does not block (a FIFO
/// would hang the reader forever) and the opened file is checked before it is read.
///
/// # Errors
/// [`SceneError::Read`] naming the path: missing, not a regular file, too large, not UTF-8.
pub fn read_text_file(path: &Path) -> Result<String, SceneError> {
    use std::io::Read;
    let err = |message: String| SceneError::Read {
        path: path.display().to_string(),
        message,
    };
    let f = open_regular(path).map_err(|e| err(e.to_string()))?;
    let m = f.metadata().map_err(|e| err(e.to_string()))?;
    if m.len() > MAX_TEXT {
        return Err(err(format!(
            "{} bytes: larger than the {MAX_TEXT} a scene or sweep file may have",
            m.len()
        )));
    }
    let mut text = String::new();
    f.take(MAX_TEXT)
        .read_to_string(&mut text)
        .map_err(|e| err(e.to_string()))?;
    Ok(text)
}

/// Opens a file for reading without blocking (a FIFO would block the open forever) and checks
/// that what was opened is a regular file.
///
/// # Errors
/// The OS error, or `InvalidInput` saying what the path is instead (a FIFO, a directory, …).
pub fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    let t = f.metadata()?.file_type();
    if t.is_file() {
        return Ok(f);
    }
    let what = if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a device"
    };
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("is {what}, not a regular file"),
    ))
}

/// The candidate nearest to `word`, as a clause for an error message (`; did you mean "B"?`),
/// or nothing when none is near: the same word in another case, or one within an edit
/// distance of a third of its length (at least 1).
pub fn did_you_mean(word: &str, candidates: &[&str]) -> String {
    let lower = word.to_lowercase();
    let near = candidates
        .iter()
        .find(|c| c.to_lowercase() == lower)
        .or_else(|| {
            let limit = (word.chars().count() / 3).max(1);
            candidates
                .iter()
                .map(|c| (edit_distance(&lower, &c.to_lowercase()), c))
                .filter(|(d, _)| *d <= limit)
                .min_by_key(|(d, _)| *d)
                .map(|(_, c)| c)
        });
    near.map_or_else(String::new, |c| format!("; did you mean \"{c}\"?"))
}

/// Edit distance over characters, a swap of neighbours counting as one edit (optimal string
/// alignment): "nosie" is one edit from "noise".
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for j in 0..=b.len() {
        d[0][j] = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[a.len()][b.len()]
}

/// The longest scene `name` (it names the output directory `out/<name>`).
const MAX_NAME: usize = 64;

/// Checks a scene `name`: it becomes a directory under `out/`, so it is one plain path
/// component (letters, digits, `_`, `-`, `.`; not starting with `.`).
fn check_name(name: &str) -> Result<(), SceneError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
    if ok {
        Ok(())
    } else {
        Err(SceneError::invalid(
            "name",
            format!(
                "{name:?}: must be 1 to {MAX_NAME} letters, digits, '_', '-' or '.', not starting with '.' (it names the output directory out/<name>)"
            ),
        ))
    }
}

/// The default `name` from a file stem: characters a name may not have become `_`.
fn name_from_stem(stem: &str) -> String {
    let s: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(MAX_NAME)
        .collect();
    let s = s.trim_start_matches('.').to_string();
    if s.is_empty() {
        "scene".into()
    } else {
        s
    }
}

/// A grid of `n` points over `l` must resolve its wavenumbers in floating point: the largest,
/// π n / l, raised to the fourth power (the stiffest term) must stay finite.
pub(crate) fn check_wavenumbers(key: &str, l: f64, n: usize) -> Result<(), SceneError> {
    let q = std::f64::consts::PI * n as f64 / l;
    if !(q.powi(4).is_finite() && q.powi(4) < 1e300) {
        return Err(SceneError::invalid(
            key,
            format!("{l:e}: too small for {n} grid points (the largest wavenumber pi n/L = {q:e} overflows)"),
        ));
    }
    Ok(())
}

/// Parses scene text; `stem` is the default `name`.
///
/// # Errors
/// [`SceneError`] naming the key on any problem.
pub fn parse(
    text: &str,
    origin: &str,
    stem: &str,
    overrides: &[String],
) -> Result<Scene, SceneError> {
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| SceneError::Parse {
            origin: origin.into(),
            message: e.message().into(),
        })?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let toml_text = toml::to_string(&table).unwrap_or_default();
    let raw: RawScene = raw::read(table, "", None)?;
    let scene = validate(raw, stem, toml_text)?;
    scene.build_model()?;
    Ok(scene)
}

/// The finite-volume limiters by name.
const LIMITERS: &[(&str, FvLimiter)] = &[
    ("minmod", FvLimiter::Minmod),
    ("vanleer", FvLimiter::VanLeer),
    ("mc", FvLimiter::Mc),
    ("upwind", FvLimiter::Upwind),
];

/// The unbinding laws by name.
const UNBINDINGS: &[(&str, Unbinding)] = &[
    ("linear", Unbinding::Linear),
    ("exponential", Unbinding::Exponential),
];

/// A value from a list of names, or an error naming the key, the known names and the nearest.
fn one_of<T: Copy>(key: &str, v: &str, what: &str, known: &[(&str, T)]) -> Result<T, SceneError> {
    if let Some((_, t)) = known.iter().find(|(n, _)| *n == v) {
        return Ok(*t);
    }
    let names: Vec<&str> = known.iter().map(|(n, _)| *n).collect();
    Err(SceneError::invalid(
        key,
        format!(
            "\"{v}\": unknown{what} (known: {}){}",
            names.join(", "),
            did_you_mean(v, &names)
        ),
    ))
}

/// The raw scene checked and completed with its defaults: every constraint named with its key.
fn validate(raw: RawScene, stem: &str, toml_text: String) -> Result<Scene, SceneError> {
    let dim = match raw.dim {
        None | Some(1) => 1,
        Some(2) => 2,
        Some(3) => 3,
        Some(v) => {
            return Err(SceneError::invalid(
                "dim",
                format!("{v}: must be 1, 2 or 3"),
            ))
        }
    };
    // a plane or a box solves M5, the mixture with shear modulus and viscosity
    let m5 = dim >= 2;
    let name = match raw.name {
        Some(n) => {
            check_name(&n)?;
            n
        }
        None => name_from_stem(stem),
    };
    let model_name = required("model", raw.model)?;
    if m5 && model_name != "mixture" {
        return Err(SceneError::invalid(
            "model",
            format!("dim = {dim} solves the mixture (M5): model must be \"mixture\""),
        ));
    }
    let params = raw.params.unwrap_or_default();
    let (mut model, moduli) = model_spec(&model_name, params, m5)?;
    let rd = raw.domain.unwrap_or_default();
    if dim != 2 && (raw.cell.is_some() || raw.anchors.is_some()) {
        let key = if raw.cell.is_some() {
            "cell"
        } else {
            "anchors"
        };
        return Err(SceneError::invalid(
            key,
            if dim == 3 {
                "only a 2D scene (dim = 2) has a cell and anchors; a box (dim = 3) is periodic"
            } else {
                "only a 2D scene (dim = 2) has a cell and anchors"
            },
        ));
    }
    let mut notes = vec![];
    let (domain, two_d) = if m5 {
        let d = if dim == 3 {
            box_domain(&rd)?
        } else {
            plane_domain(&rd)?
        };
        let (mu, eta_s) = moduli;
        let td = TwoD::from_raw(raw.cell, raw.anchors, &d, mu, eta_s, &mut notes)?;
        (d, Some(td))
    } else {
        (line_domain(&rd, &mut model)?, None)
    };
    let sp = raw.space.unwrap_or_default();
    let parallel = sp.parallel.unwrap_or(domain.dim() > 1);
    let method = match sp.method.as_deref().unwrap_or("spectral") {
        "spectral" => {
            for (k, given) in [("limiter", sp.limiter.is_some()), ("cfl", sp.cfl.is_some())] {
                if given {
                    notes.push(format!(
                        "space.{k} is ignored: only space.method = \"fv\" uses it"
                    ));
                }
            }
            Method::Spectral
        }
        "fv" => {
            if m5 {
                return Err(SceneError::invalid(
                    "space.method",
                    format!(
                        "\"fv\": a {dim}D scene is solved spectrally (space.method = \"spectral\")"
                    ),
                ));
            }
            let limiter = sp.limiter.as_deref().unwrap_or("vanleer");
            let limiter = one_of("space.limiter", limiter, "", LIMITERS)?;
            let cfl = finite("space.cfl", sp.cfl)?.unwrap_or(0.5);
            if !(cfl > 0.0 && cfl <= 1.0) {
                return Err(SceneError::invalid(
                    "space.cfl",
                    format!("{cfl}: must be in (0, 1] (0.5 keeps species positive)"),
                ));
            }
            if sp.dealias.is_some() {
                notes.push(
                    "space.dealias is ignored: only space.method = \"spectral\" uses it".into(),
                );
            }
            Method::Fv { limiter, cfl }
        }
        "moving" => moving_method(&sp, &domain, dim, &mut notes)?,
        other => {
            return Err(SceneError::invalid(
                "space.method",
                format!(
                    "\"{other}\": unknown method (known: spectral, fv, moving){}",
                    did_you_mean(other, &["spectral", "fv", "moving"])
                ),
            ))
        }
    };
    if !matches!(method, Method::Moving(_)) {
        for (k, given) in [
            ("mesh_tau", sp.mesh_tau.is_some()),
            ("mesh_weight", sp.mesh_weight.is_some()),
            ("mesh_smoothing", sp.mesh_smoothing.is_some()),
        ] {
            if given {
                notes.push(format!(
                    "space.{k} is ignored: only space.method = \"moving\" uses it"
                ));
            }
        }
    }
    let refine = refinement(&rd, &domain, method, &mut notes)?;
    let outgrow = outgrow(&rd, &domain, method, refine.is_some())?;
    let dealias = finite("space.dealias", sp.dealias)?.unwrap_or(2.0);
    if !(1.0..=4.0).contains(&dealias) {
        return Err(SceneError::invalid(
            "space.dealias",
            format!("{dealias}: must be in [1, 4] (2 de-aliases cubic terms)"),
        ));
    }
    let time = raw.time.unwrap_or_default();
    let t_end = req_f64("time.t_end", time.t_end)?;
    if t_end <= 0.0 {
        return Err(SceneError::invalid(
            "time.t_end",
            format!("{t_end}: must be > 0"),
        ));
    }
    let scheme = one_of(
        "time.scheme",
        time.scheme.as_deref().unwrap_or("ark4"),
        " scheme",
        &[("ark4", Scheme::Ark4), ("sbdf2", Scheme::Sbdf2)],
    )?;
    let dt_given = finite("time.dt", time.dt)?;
    let tol_given = finite("time.tol", time.tol)?;
    if let Some(dt) = dt_given.filter(|dt| *dt <= 0.0) {
        return Err(SceneError::invalid("time.dt", format!("{dt}: must be > 0")));
    }
    if let Some(tol) = tol_given.filter(|t| *t <= 0.0 || *t >= 1.0) {
        return Err(SceneError::invalid(
            "time.tol",
            format!("{tol}: must be in (0, 1)"),
        ));
    }
    let (dt, tol) = match scheme {
        Scheme::Ark4 => match (dt_given, tol_given) {
            (Some(dt), None) => (dt, None),
            (dt, tol) => (dt.unwrap_or(1e-3), Some(tol.unwrap_or(1e-6))),
        },
        Scheme::Sbdf2 => {
            if let Some(tol) = tol_given {
                notes.push(format!(
                    "time.tol = {tol} is ignored: sbdf2 is a fixed-step scheme (time.dt)"
                ));
            }
            (
                dt_given.ok_or_else(|| {
                    SceneError::invalid("time.dt", "sbdf2 needs a fixed step time.dt")
                })?,
                None,
            )
        }
    };
    if let Method::Moving(_) = method {
        if scheme != Scheme::Ark4 {
            return Err(SceneError::invalid(
                "time.scheme",
                "\"sbdf2\": a moving mesh steps by ESDIRK4(3) with error control (time.scheme = \"ark4\", time.tol)",
            ));
        }
        if tol.is_none() {
            return Err(SceneError::invalid(
                "time.dt",
                format!(
                    "{dt}: a moving mesh has no fixed step; it steps by its error (set time.tol; time.dt is then its first step)"
                ),
            ));
        }
    }
    let turnover = one_of(
        "time.turnover",
        time.turnover.as_deref().unwrap_or("explicit"),
        " turnover treatment",
        &[("explicit", Turnover::Explicit), ("split", Turnover::Split)],
    )?;
    if turnover == Turnover::Split {
        let refuse = |why: &str| {
            Err(SceneError::invalid(
                "time.turnover",
                format!("\"split\": {why}"),
            ))
        };
        if scheme != Scheme::Ark4 {
            return refuse("only ark4 splits the turnover off (time.scheme = \"sbdf2\")");
        }
        if let Method::Fv { .. } | Method::Moving(_) = method {
            return refuse(&format!(
                "built for the spectral stepper (space.method = \"{}\")",
                method.name()
            ));
        }
        if m5 {
            return refuse(&format!(
                "built for a line (dim = 1); dim = {dim} integrates its turnover explicitly"
            ));
        }
        if !model.has_turnover() {
            notes.push(
                "time.turnover = \"split\" changes nothing: the model has no turnover".into(),
            );
        }
    }
    let dt_min_given = finite("time.dt_min", time.dt_min)?;
    let dt_min = dt_min_given.unwrap_or(1e-10);
    if dt_min <= 0.0 {
        return Err(SceneError::invalid(
            "time.dt_min",
            format!("{dt_min}: must be > 0"),
        ));
    }
    let output = raw.output.unwrap_or_default();
    let every = finite("output.every", output.every)?.unwrap_or(t_end / 100.0);
    let checkpoint_every = finite("output.checkpoint_every", output.checkpoint_every)?;
    if let Some(c) = checkpoint_every.filter(|c| *c <= 0.0) {
        return Err(SceneError::invalid(
            "output.checkpoint_every",
            format!("{c}: must be > 0"),
        ));
    }
    if every <= 0.0 {
        return Err(SceneError::invalid(
            "output.every",
            format!("{every}: must be > 0"),
        ));
    }
    // bounded work and output, checked before anything runs
    let snapshots = t_end / every;
    if snapshots > MAX_SNAPSHOTS {
        return Err(SceneError::invalid(
            "output.every",
            format!(
                "{every:e}: time.t_end / output.every = {snapshots:.3e} snapshots, more than {MAX_SNAPSHOTS:e} (raise output.every)"
            ),
        ));
    }
    let dt_max = finite("time.dt_max", time.dt_max)?.unwrap_or(every.min(1.0));
    // the default floor follows a ceiling set below it
    let dt_min = if dt_min_given.is_none() {
        dt_min.min(dt_max)
    } else {
        dt_min
    };
    if dt_max <= 0.0 {
        return Err(SceneError::invalid(
            "time.dt_max",
            format!("{dt_max}: must be > 0"),
        ));
    }
    if dt_min > dt_max {
        return Err(SceneError::invalid(
            "time.dt_min",
            format!("{dt_min:e}: must be <= time.dt_max = {dt_max:e}"),
        ));
    }
    // an adaptive run takes at least t_end / dt_max steps, a fixed-step one t_end / dt
    let (key, step, what) = match tol {
        Some(_) => ("time.dt_max", dt_max, ", so at least that many steps"),
        None => ("time.dt", dt, " fixed steps"),
    };
    if t_end / step > MAX_STEPS {
        return Err(SceneError::invalid(
            key,
            format!(
                "{step:e}: time.t_end / {key} = {:.3e}{what}, more than {MAX_STEPS:e}",
                t_end / step
            ),
        ));
    }
    let max_steps = finite("time.max_steps", time.max_steps)?.unwrap_or(MAX_STEPS_DEFAULT);
    if !(1.0..=MAX_STEPS).contains(&max_steps) {
        return Err(SceneError::invalid(
            "time.max_steps",
            format!("{max_steps:e}: must be in [1, {MAX_STEPS:e}]"),
        ));
    }
    if tol.is_none() && time.max_steps.is_some() && matches!(method, Method::Spectral) {
        notes.push(format!(
            "time.max_steps = {max_steps:e} is ignored: fixed steps (time.dt without time.tol) set their own count"
        ));
    }
    let field_names = model.field_names();
    let init = raw.initial.unwrap_or_default();
    let (initial, modes_2d) = Initial::from_raw(init, field_names, &domain, &mut notes)?;
    if refine.is_some() && matches!(initial, Initial::GridNoise { .. }) {
        notes.push(
            "initial.kind = \"grid_noise\" puts energy in every mode, so an adaptive run refines at once: start it from the band-limited \"noise\"".into(),
        );
    }
    let two_d = two_d.map(|td| TwoD {
        modes: modes_2d,
        ..td
    });
    if refine.is_some()
        && two_d
            .as_ref()
            .is_some_and(|td| matches!(td.boundary, CellBoundary::Free(_)))
    {
        return Err(SceneError::invalid(
            "domain.adaptive",
            "true: not available with cell.boundary = \"free\" (use a fixed grid)",
        ));
    }
    let blowup = blowup_config(raw.blowup.unwrap_or_default(), field_names)?;
    Ok(Scene {
        name,
        description: raw.description.unwrap_or_default(),
        model,
        allow_ill_posed: raw.allow_ill_posed.unwrap_or(false),
        domain,
        method,
        dealias,
        t_end,
        time: TimeConfig {
            scheme,
            dt,
            tol,
            dt_min,
            dt_max,
            parallel: if parallel {
                Parallelism::Threads
            } else {
                Parallelism::Serial
            },
            turnover,
        },
        initial,
        every,
        checkpoint_every,
        blowup,
        toml: toml_text,
        notes,
        two_d,
        refine,
        outgrow,
        max_steps,
    })
}

/// The default refinement trigger of an adaptive run: a field's spectral energy in the top
/// third of its modes beyond 1e-10 of its variation (an amplitude of about 1e-5 there).
pub const REFINE_TAIL: f64 = 1e-10;

/// The default `domain.n_max` of an adaptive run: this many times `domain.n`.
pub const REFINE_FACTOR: usize = 8;

/// Adaptive resolution (`domain.adaptive = true`): the spectral run doubles its working grid
/// whenever a field's spectral tail exceeds `tail`, up to `n_max` points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refine {
    /// `domain.n_max`: the most points (`domain.n` times a power of two).
    pub n_max: usize,
    /// `domain.refine_tail`
    pub tail: f64,
}

/// `space.method = "moving"` with its `space.mesh_*` knobs: a periodic line of at least
/// [`MOVING_MIN_NODES`] nodes.
fn moving_method(
    sp: &raw::RawSpace,
    domain: &Domain,
    dim: i64,
    notes: &mut Vec<String>,
) -> Result<Method, SceneError> {
    let Some((_, n, walls)) = domain.as_line() else {
        return Err(SceneError::invalid(
            "space.method",
            format!("\"moving\": the moving mesh solves a line (dim = 1), not dim = {dim}"),
        ));
    };
    if walls {
        return Err(SceneError::invalid(
            "domain.boundary",
            "\"walls\": the moving mesh solves a periodic line (domain.boundary = \"periodic\")",
        ));
    }
    if n < MOVING_MIN_NODES {
        return Err(SceneError::invalid(
            "domain.n",
            format!(
                "{n}: a moving mesh needs at least {MOVING_MIN_NODES} nodes (its fourth-order stencils reach three nodes each way)"
            ),
        ));
    }
    let d = MeshKnobs::default();
    let tau = finite("space.mesh_tau", sp.mesh_tau)?.unwrap_or(d.tau);
    if !(tau > 0.0 && tau <= 100.0) {
        return Err(SceneError::invalid(
            "space.mesh_tau",
            format!("{tau}: must be in (0, 100] (the mesh relaxes in mesh_tau strain-rate times; 1 is the default)"),
        ));
    }
    let weight = finite("space.mesh_weight", sp.mesh_weight)?.unwrap_or(d.weight);
    if !(0.0..=100.0).contains(&weight) {
        return Err(SceneError::invalid(
            "space.mesh_weight",
            format!("{weight}: must be in [0, 100] (0: nodes stay equally spaced; 1: two thirds follow the structures)"),
        ));
    }
    let smoothing = match sp.mesh_smoothing {
        None => d.smoothing,
        Some(v) if (0..=64).contains(&v) => v as usize,
        Some(v) => {
            return Err(SceneError::invalid(
                "space.mesh_smoothing",
                format!(
                    "{v}: must be an integer in [0, 64] (passes of the monitor's smoothing filter)"
                ),
            ))
        }
    };
    for (k, given) in [("limiter", sp.limiter.is_some()), ("cfl", sp.cfl.is_some())] {
        if given {
            notes.push(format!(
                "space.{k} is ignored by the moving mesh (space.method = \"moving\")"
            ));
        }
    }
    Ok(Method::Moving(MeshKnobs {
        tau,
        weight,
        smoothing,
    }))
}

/// `domain.outgrow`: `"stop"` (default) or `"moving"`, which needs an adaptive spectral run
/// on a periodic line (the moving mesh's domain).
fn outgrow(
    rd: &RawDomain,
    domain: &Domain,
    method: Method,
    adaptive: bool,
) -> Result<Outgrow, SceneError> {
    let key = "domain.outgrow";
    match rd.outgrow.as_deref() {
        None | Some("stop") => Ok(Outgrow::Stop),
        Some("moving") => {
            let refuse = |why: &str| Err(SceneError::invalid(key, format!("\"moving\": {why}")));
            if !adaptive {
                return refuse(
                    "only an adaptive run (domain.adaptive = true) outgrows its finest grid",
                );
            }
            if !matches!(method, Method::Spectral) {
                return refuse(&format!(
                    "hands an adaptive spectral run over (space.method = \"{}\")",
                    method.name()
                ));
            }
            match domain.as_line() {
                Some((_, _, false)) => Ok(Outgrow::Moving),
                Some((_, _, true)) => {
                    refuse("the moving mesh solves a periodic line (domain.boundary = \"walls\")")
                }
                None => refuse("the moving mesh solves a line (dim = 1)"),
            }
        }
        Some(other) => Err(SceneError::invalid(
            key,
            format!(
                "\"{other}\": unknown (known: stop, moving){}",
                did_you_mean(other, &["stop", "moving"])
            ),
        )),
    }
}

/// `domain.adaptive`, `domain.n_max`, `domain.refine_tail`.
fn refinement(
    rd: &RawDomain,
    domain: &Domain,
    method: Method,
    notes: &mut Vec<String>,
) -> Result<Option<Refine>, SceneError> {
    if rd.adaptive != Some(true) {
        for (k, set) in [
            ("n_max", rd.n_max.is_some()),
            ("refine_tail", rd.refine_tail.is_some()),
        ] {
            if set {
                notes.push(format!(
                    "domain.{k} is ignored: only an adaptive run (domain.adaptive = true) uses it"
                ));
            }
        }
        return Ok(None);
    }
    // on a plane both axes double together: n_max bounds nx (ny follows)
    let n = domain.nx();
    if domain.dim() == 3 {
        return Err(SceneError::invalid(
            "domain.adaptive",
            "true: a box (dim = 3) runs on a fixed grid (set domain.nx, ny, nz)",
        ));
    }
    if let Method::Fv { .. } = method {
        return Err(SceneError::invalid(
            "domain.adaptive",
            "true: the finite-volume method does not refine its grid (use space.method = \"spectral\")",
        ));
    }
    if let Method::Moving(_) = method {
        return Err(SceneError::invalid(
            "domain.adaptive",
            "true: a moving mesh keeps its domain.n nodes and moves them where the solution needs them (drop domain.adaptive)",
        ));
    }
    let n_max = match rd.n_max {
        None => n.saturating_mul(REFINE_FACTOR),
        Some(v) => {
            let m = count("domain.n_max", v)?;
            let ratio = m / n.max(1);
            if m < n || m % n != 0 || !ratio.is_power_of_two() {
                return Err(SceneError::invalid(
                    "domain.n_max",
                    format!(
                        "{m}: must be domain.{} = {n} times a power of two (the grid doubles)",
                        if domain.dim() == 2 { "nx" } else { "n" }
                    ),
                ));
            }
            m
        }
    };
    if n_max > 1 << 30 {
        return Err(SceneError::invalid(
            "domain.n_max",
            format!("{n_max}: more than 2^30 grid points"),
        ));
    }
    let tail = finite("domain.refine_tail", rd.refine_tail)?.unwrap_or(REFINE_TAIL);
    if !(tail > 0.0 && tail < 1.0) {
        return Err(SceneError::invalid(
            "domain.refine_tail",
            format!("{tail}: must be in (0, 1)"),
        ));
    }
    Ok(Some(Refine { n_max, tail }))
}

/// Refuses keys of `[domain]` that belong to the other shape, naming the ones allowed.
fn domain_keys(rd: &RawDomain, dim: usize) -> Result<(), SceneError> {
    let given = [
        ("L", rd.L.is_some()),
        ("n", rd.n.is_some()),
        ("boundary", rd.boundary.is_some()),
        ("Lx", rd.Lx.is_some()),
        ("Ly", rd.Ly.is_some()),
        ("Lz", rd.Lz.is_some()),
        ("nx", rd.nx.is_some()),
        ("ny", rd.ny.is_some()),
        ("nz", rd.nz.is_some()),
        ("adaptive", rd.adaptive.is_some()),
        ("n_max", rd.n_max.is_some()),
        ("refine_tail", rd.refine_tail.is_some()),
        ("outgrow", rd.outgrow.is_some()),
    ];
    let allowed: &[&str] = match dim {
        3 => &["Lx", "Ly", "Lz", "nx", "ny", "nz"],
        2 => &["Lx", "Ly", "nx", "ny", "adaptive", "n_max", "refine_tail"],
        _ => &[
            "L",
            "n",
            "boundary",
            "adaptive",
            "n_max",
            "refine_tail",
            "outgrow",
        ],
    };
    for (k, set) in given {
        if set && !allowed.contains(&k) {
            return Err(SceneError::invalid(
                format!("domain.{k}"),
                format!(
                    "unknown key for a {dim}D scene (allowed here: {}){}",
                    allowed.join(", "),
                    did_you_mean(k, allowed)
                ),
            ));
        }
    }
    Ok(())
}

/// Grid points along one axis: even, at least 8.
fn points(key: &str, v: Option<i64>) -> Result<usize, SceneError> {
    let n = count(key, required(key, v)?)?;
    if n < 8 || n % 2 != 0 {
        return Err(SceneError::invalid(
            key,
            format!("{n}: must be even and >= 8"),
        ));
    }
    Ok(n)
}

/// A required length of `[domain]`: finite and > 0.
fn positive_length(key: &str, v: Option<f64>) -> Result<f64, SceneError> {
    let v = req_f64(key, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(SceneError::invalid(key, format!("{v}: must be > 0")))
    }
}

/// `[domain]` of a 3D scene: a periodic box.
fn box_domain(rd: &RawDomain) -> Result<Domain, SceneError> {
    domain_keys(rd, 3)?;
    let lx = positive_length("domain.Lx", rd.Lx)?;
    let ly = positive_length("domain.Ly", rd.Ly)?;
    let lz = positive_length("domain.Lz", rd.Lz)?;
    let nx = points("domain.nx", rd.nx)?;
    let ny = points("domain.ny", rd.ny)?;
    let nz = points("domain.nz", rd.nz)?;
    check_wavenumbers("domain.Lx", lx, nx)?;
    check_wavenumbers("domain.Ly", ly, ny)?;
    check_wavenumbers("domain.Lz", lz, nz)?;
    // every later size is a product of these: refuse what the address space cannot hold
    // (the memory check refuses what the machine cannot)
    if nx
        .checked_mul(ny)
        .and_then(|p| p.checked_mul(nz))
        .is_none_or(|p| p > 1 << 40)
    {
        return Err(SceneError::invalid(
            "domain.nx",
            format!("{nx} x domain.ny = {ny} x domain.nz = {nz}: more than 2^40 grid points"),
        ));
    }
    Ok(Domain::Box {
        lx,
        ly,
        lz,
        nx,
        ny,
        nz,
    })
}

/// `[domain]` of a 2D scene: a periodic plane.
fn plane_domain(rd: &RawDomain) -> Result<Domain, SceneError> {
    domain_keys(rd, 2)?;
    let positive = positive_length;
    let lx = positive("domain.Lx", rd.Lx)?;
    let ly = positive("domain.Ly", rd.Ly)?;
    let nx = points("domain.nx", rd.nx)?;
    let ny = points("domain.ny", rd.ny)?;
    check_wavenumbers("domain.Lx", lx, nx)?;
    check_wavenumbers("domain.Ly", ly, ny)?;
    // every later size is a product of these: refuse what the address space cannot hold
    // (the memory check refuses what the machine cannot)
    if nx.checked_mul(ny).is_none_or(|p| p > 1 << 40) {
        return Err(SceneError::invalid(
            "domain.nx",
            format!("{nx} x domain.ny = {ny}: more than 2^40 grid points"),
        ));
    }
    Ok(Domain::Plane { lx, ly, nx, ny })
}

/// `[domain]` of a 1D scene: `L`, `n`, `boundary` (walls by default for the wetting model, whose
/// length it sets).
fn line_domain(rd: &RawDomain, model: &mut ModelSpec) -> Result<Domain, SceneError> {
    domain_keys(rd, 1)?;
    let l = req_f64("domain.L", rd.L)?;
    if l <= 0.0 {
        return Err(SceneError::invalid("domain.L", format!("{l}: must be > 0")));
    }
    let n = points("domain.n", rd.n)?;
    check_wavenumbers("domain.L", l, n)?;
    let wetting = matches!(model, ModelSpec::Wetting(_));
    let walls = match rd.boundary.as_deref() {
        None => wetting,
        Some("periodic") if wetting => {
            return Err(SceneError::invalid(
                "domain.boundary",
                "\"periodic\": model \"wetting\" has a wall at x = 0 (use \"walls\")",
            ))
        }
        Some(b) => one_of(
            "domain.boundary",
            b,
            "",
            &[("periodic", false), ("walls", true)],
        )?,
    };
    if let ModelSpec::Wetting(w) = model {
        w.l = l;
    }
    Ok(Domain::line(l, n, walls))
}

fn blowup_config(s: RawBlowup, fields: &[&str]) -> Result<BlowupConfig, SceneError> {
    let d = BlowupConfig::default();
    let positive = |k: &str, v: Option<f64>| -> Result<Option<f64>, SceneError> {
        let key = format!("blowup.{k}");
        match finite(&key, v)? {
            Some(x) if x <= 0.0 => Err(SceneError::invalid(key, format!("{x}: must be > 0"))),
            other => Ok(other),
        }
    };
    if let Some(f) = &s.field {
        if !fields.contains(&f.as_str()) {
            return Err(SceneError::invalid(
                "blowup.field",
                format!(
                    "\"{f}\": not a field of this model ({}){}",
                    fields.join(", "),
                    did_you_mean(f, fields)
                ),
            ));
        }
    }
    let window = positive("window", s.window)?.unwrap_or(d.window);
    if window <= 1.0 {
        return Err(SceneError::invalid(
            "blowup.window",
            format!("{window}: must be > 1"),
        ));
    }
    let min_growth = positive("min_growth", s.min_growth)?.unwrap_or(d.min_growth);
    if min_growth <= 1.0 {
        return Err(SceneError::invalid(
            "blowup.min_growth",
            format!("{min_growth}: must be > 1"),
        ));
    }
    let cadence = positive("cadence", s.cadence)?.unwrap_or(d.cadence);
    if cadence >= 1.0 {
        return Err(SceneError::invalid(
            "blowup.cadence",
            format!("{cadence}: must be in (0, 1)"),
        ));
    }
    Ok(BlowupConfig {
        enabled: s.enabled.unwrap_or(d.enabled),
        field: s.field,
        min_cells: positive("min_cells", s.min_cells)?.unwrap_or(d.min_cells),
        max_tail: positive("max_tail", s.max_tail)?.unwrap_or(d.max_tail),
        max_value: positive("max_value", s.max_value)?,
        t0_margin: positive("t0_margin", s.t0_margin)?,
        window,
        min_growth,
        cadence,
    })
}

fn model_error(e: stresslet_model::ModelError) -> SceneError {
    match e {
        stresslet_model::ModelError::Invalid {
            key,
            value,
            constraint,
        } => SceneError::invalid(format!("params.{key}"), format!("{value}: {constraint}")),
        other => SceneError::invalid("params", other.to_string()),
    }
}

/// `params.<k>` of a finite value, or the default.
fn param(k: &str, v: Option<f64>, default: f64) -> Result<f64, SceneError> {
    Ok(finite(&format!("params.{k}"), v)?.unwrap_or(default))
}

/// `params.<k>`, required.
fn req_param(k: &str, v: Option<f64>) -> Result<f64, SceneError> {
    req_f64(&format!("params.{k}"), v)
}

/// The active stress z(ρ) = z1 ρ + z2 ρ² + z3 ρ³ (z1 required).
fn active_stress(
    z1: Option<f64>,
    z2: Option<f64>,
    z3: Option<f64>,
) -> Result<ActiveStress, SceneError> {
    Ok(ActiveStress {
        z1: req_param("z1", z1)?,
        z2: param("z2", z2, 0.0)?,
        z3: param("z3", z3, 0.0)?,
    })
}

/// The model `name` with its `[params]`, and (M5: 2D or 3D) the shear modulus and viscosity.
fn model_spec(
    name: &str,
    params: toml::Table,
    m5: bool,
) -> Result<(ModelSpec, (f64, f64)), SceneError> {
    let spec = match name {
        "mixture" if m5 => {
            let r: Mixture2dRaw = raw::read(params, "params", Some("mixture"))?;
            let nonneg = |k: &str, v: Option<f64>| -> Result<f64, SceneError> {
                let v = param(k, v, 0.0)?;
                if v >= 0.0 {
                    Ok(v)
                } else {
                    Err(SceneError::invalid(
                        format!("params.{k}"),
                        format!("{v}: must be a finite number >= 0"),
                    ))
                }
            };
            let moduli = (nonneg("mu", r.mu)?, nonneg("eta_s", r.eta_s)?);
            let p = mixture_params(r.base())?;
            return Ok((ModelSpec::Mixture(p), moduli));
        }
        "mixture" => {
            let r: MixtureRaw = raw::read(params, "params", Some("mixture"))?;
            ModelSpec::Mixture(mixture_params(r)?)
        }
        "single" => {
            let r: SingleRaw = raw::read(params, "params", Some("single"))?;
            let d = SingleParams::default();
            ModelSpec::Single(SingleParams {
                B: req_param("B", r.B)?,
                eta: req_param("eta", r.eta)?,
                z: active_stress(r.z1, r.z2, r.z3)?,
                ku: req_param("ku", r.ku)?,
                alpha: req_param("alpha", r.alpha)?,
                C: param("C", r.C, d.C)?,
                A: param("A", r.A, d.A)?,
                D: param("D", r.D, d.D)?,
                chi0: param("chi0", r.chi0, d.chi0)?,
                // not S6's χ′ = 1 (SingleParams::default()), docs/model.md's common value
                chi1: param("chi1", r.chi1, MixtureParams::default().chi1)?,
                chi2: param("chi2", r.chi2, d.chi2)?,
                chi3: param("chi3", r.chi3, d.chi3)?,
            })
        }
        "fluid" => {
            let r: FluidRaw = raw::read(params, "params", Some("fluid"))?;
            ModelSpec::Fluid(FluidParams {
                eta: req_param("eta", r.eta)?,
                z: active_stress(r.z1, r.z2, r.z3)?,
                kb: req_param("kb", r.kb)?,
                ku: req_param("ku", r.ku)?,
                D: param("D", r.D, 1.0)?,
            })
        }
        "wetting" => {
            let r: WettingRaw = raw::read(params, "params", Some("wetting"))?;
            let wetting = match r.wetting {
                Some(w @ (1 | 2)) => w as u8,
                Some(w) => {
                    return Err(SceneError::invalid(
                        "params.wetting",
                        format!("{w}: must be 1 or 2 (the species that wets the wall)"),
                    ))
                }
                None => {
                    return Err(SceneError::invalid(
                        "params.wetting",
                        "required, missing (1 or 2)",
                    ))
                }
            };
            let mixture = mixture_params(r.base())?;
            ModelSpec::Wetting(WettingParams {
                mixture,
                wetting,
                eps_w: param("eps_w", r.eps_w, 1.0)?,
                x_w: param("x_w", r.x_w, 1.0)?,
                l: f64::NAN,
            })
        }
        other => {
            let known: Vec<&str> = MODELS.iter().map(|m| m.0).collect();
            return Err(SceneError::invalid(
                "model",
                format!(
                    "\"{other}\": unknown model (known: {}){}",
                    known.join(", "),
                    did_you_mean(other, &known)
                ),
            ));
        }
    };
    Ok((spec, (0.0, 0.0)))
}

fn mixture_params(r: MixtureRaw) -> Result<MixtureParams, SceneError> {
    let d = MixtureParams::default();
    let unbinding = r.unbinding.as_deref().unwrap_or("linear");
    let unbinding = one_of("params.unbinding", unbinding, "", UNBINDINGS)?;
    Ok(MixtureParams {
        B: req_param("B", r.B)?,
        eta: req_param("eta", r.eta)?,
        zeta_avg: req_param("zeta_avg", r.zeta_avg)?,
        zeta_rel: req_param("zeta_rel", r.zeta_rel)?,
        k3: req_param("k3", r.k3)?,
        k4: req_param("k4", r.k4)?,
        C: param("C", r.C, d.C)?,
        A: param("A", r.A, d.A)?,
        D: param("D", r.D, d.D)?,
        chi0: param("chi0", r.chi0, d.chi0)?,
        chi1: param("chi1", r.chi1, d.chi1)?,
        chi2: param("chi2", r.chi2, d.chi2)?,
        chi3: param("chi3", r.chi3, d.chi3)?,
        k1: param("k1", r.k1, d.k1)?,
        k2: param("k2", r.k2, d.k2)?,
        kb_rel: param("kb_rel", r.kb_rel, d.kb_rel)?,
        unbinding,
        turnover: r.turnover.unwrap_or(true),
    })
}

impl Scene {
    /// Builds the model.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the parameter if the model rejects it.
    pub fn build_model(&self) -> Result<Arc<dyn Model>, SceneError> {
        let m: Arc<dyn Model> = match &self.model {
            ModelSpec::Mixture(p) => Arc::new(Mixture::new(p.clone()).map_err(model_error)?),
            ModelSpec::Single(p) => Arc::new(Single::new(p.clone()).map_err(model_error)?),
            ModelSpec::Fluid(p) => Arc::new(Fluid::new(p.clone()).map_err(model_error)?),
            ModelSpec::Wetting(p) => Arc::new(Wetting::new(p.clone()).map_err(model_error)?),
        };
        Ok(m)
    }

    /// The time scheme as the engine names it (`"ark4"`, `"sbdf2"`).
    pub fn scheme_name(&self) -> &'static str {
        self.time.scheme.as_str()
    }

    /// The model's name.
    pub fn model_name(&self) -> &'static str {
        self.model.name()
    }

    /// What the shear modulus and viscosity add to the longitudinal modulus and viscosity of
    /// M5: (μ, η_s) on a plane, (4μ/3, 4η_s/3) in a box (the deviator subtracts a third of
    /// the trace in 3D, a half in 2D); `None` in 1D.
    pub fn longitudinal_shear(&self) -> Option<(f64, f64)> {
        let td = self.two_d.as_ref()?;
        let f = if self.domain.dim() == 3 {
            4.0 / 3.0
        } else {
            1.0
        };
        Some((f * td.mu, f * td.eta_s))
    }

    /// The model whose linear theory is this scene's: the model itself in 1D; in 2D and 3D
    /// (M5) the longitudinal reduction, the 1D mixture with B + μ and η + η_s (2D) or
    /// B + 4μ/3 and η + 4η_s/3 (3D), which is what a mode of wave vector k grows by at
    /// q = |k| (the transverse part only decays, at −μk²/(1 + η_s k²)).
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the parameter if the model rejects it.
    pub fn build_linear_model(&self) -> Result<Arc<dyn Model>, SceneError> {
        match (self.longitudinal_shear(), &self.model) {
            (Some((db, deta)), ModelSpec::Mixture(p)) => {
                let reduced = MixtureParams {
                    B: p.B + db,
                    eta: p.eta + deta,
                    ..p.clone()
                };
                Ok(Arc::new(Mixture::new(reduced).map_err(model_error)?))
            }
            _ => self.build_model(),
        }
    }

    /// The wavenumbers the scene's box holds, ascending and distinct: 2π m/L for m = 1 …
    /// n/2 in 1D; |k| over the mode lattice below every Nyquist mode in 2D and 3D.
    pub fn linear_modes(&self) -> Vec<f64> {
        let Some(lattice) = self.mode_lattice() else {
            let d = &self.domain;
            return stresslet_model::linear::box_modes(d.x_length(), d.nx() / 2);
        };
        let mut q: Vec<f64> = lattice.into_iter().map(|(_, q)| q).collect();
        q.sort_by(f64::total_cmp);
        q.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
        q
    }

    /// A 2D or 3D scene's Fourier modes: each `[m_x, m_y(, m_z)]` below every Nyquist mode,
    /// one of each ±k pair (the first nonzero index positive, x first), with |k|; `None` in 1D.
    pub fn mode_lattice(&self) -> Option<Vec<(Vec<i64>, f64)>> {
        if self.domain.dim() < 2 {
            return None;
        }
        let tau = 2.0 * std::f64::consts::PI;
        let (l, n) = (self.domain.lengths(), self.domain.counts());
        let mut out = vec![];
        let mut m = vec![0i64; n.len()];
        // odometer over the lattice
        let half: Vec<i64> = n.iter().map(|&c| (c / 2) as i64).collect();
        m.iter_mut().zip(&half).for_each(|(a, h)| *a = 1 - h);
        loop {
            if m.iter().find(|&&a| a != 0).is_some_and(|&a| a > 0) {
                let q = m
                    .iter()
                    .zip(&l)
                    .map(|(&a, &la)| (tau * a as f64 / la).powi(2))
                    .sum::<f64>()
                    .sqrt();
                out.push((m.clone(), q));
            }
            // the last axis fastest (the order the 2D lattice always had)
            let mut axis = m.len();
            loop {
                if axis == 0 {
                    return Some(out);
                }
                axis -= 1;
                m[axis] += 1;
                if m[axis] < half[axis] {
                    break;
                }
                m[axis] = 1 - half[axis];
            }
        }
    }

    /// The grid of the output: on a line `j L/n` (periodic spectral) or the cell centres
    /// `(j + ½) L/n` (walls, or finite volumes); on a plane the nodes `(i Lx/nx, j Ly/ny)`.
    pub fn grid(&self) -> Grid {
        let Some((l, n, walls)) = self.domain.as_line() else {
            return Grid::nodes(self.domain);
        };
        let dx = l / n as f64;
        let centred = walls || matches!(self.method, Method::Fv { .. });
        let off = if centred { 0.5 * dx } else { 0.0 };
        Grid::new(
            self.domain,
            vec![(0..n).map(|j| off + j as f64 * dx).collect()],
        )
    }

    /// The scene an adaptive run continues with when it outgrows its finest grid on a moving
    /// mesh (`domain.outgrow = "moving"`): the same physics and output on `domain.n_max`
    /// moving nodes (`refine` keeps that count) with the default mesh settings.
    pub fn handed_over(&self) -> Scene {
        Scene {
            method: Method::Moving(MeshKnobs::default()),
            outgrow: Outgrow::Stop,
            ..self.clone()
        }
    }

    /// The cell mask of a 2D scene on its grid (`None` without a cell).
    pub fn cell_mask(&self) -> Option<Vec<f64>> {
        self.two_d.as_ref()?.mask(&self.grid())
    }

    /// The anchors' tether stiffness κ(x) of a 2D scene on its grid (`None` without anchors).
    pub fn anchor_stiffness(&self) -> Option<Vec<f64>> {
        self.two_d.as_ref()?.kappa(&self.grid())
    }
}

#[cfg(test)]
mod serde_scene_tests {
    use super::*;

    const SINGLE: &str = "model = \"single\"\n[params]\nB = 6.0\neta = 1.0\nz1 = 2.0\nku = 1.0\nalpha = 3.0\n[domain]\nL = 10.0\nn = 16\n[time]\nt_end = 1.0\n";

    #[test]
    fn defaults_come_from_one_place_and_keys_of_the_other_shape_are_refused() {
        let s = parse(SINGLE, "t", "t", &[]).expect("scene");
        match s.model {
            ModelSpec::Single(p) => assert_eq!(p.chi1, MixtureParams::default().chi1),
            other => panic!("{other:?}"),
        }
        assert_eq!(s.domain, Domain::periodic_line(10.0, 16));
        let refused = |set: &str| {
            parse(SINGLE, "t", "t", &[set.to_string()])
                .expect_err(set)
                .to_string()
        };
        for (set, starts) in [
            (
                "domain.nx=16",
                "domain.nx: unknown key for a 1D scene (allowed here: L, n, boundary, adaptive, n_max, refine_tail, outgrow)",
            ),
            ("cell.radius=1.0", "cell: only a 2D scene"),
            (
                "params.zeta_avg=1.0",
                "params.zeta_avg: not a parameter of model \"single\"",
            ),
            (
                "spacee.method=\"fv\"",
                "spacee: unknown key (allowed here: dim, name,",
            ),
        ] {
            let e = refused(set);
            assert!(e.starts_with(starts), "{e}");
        }
        assert!(refused("spacee.method=1").ends_with("did you mean \"space\"?"));
    }

    #[test]
    fn split_turnover_is_refused_where_it_is_not_built_and_names_the_key() {
        let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let s = load("s1", &set(&["time.turnover=\"split\""])).expect("a line splits");
        assert_eq!(s.time.turnover, Turnover::Split);
        assert_eq!(
            load("s1", &[]).expect("s1").time.turnover,
            Turnover::Explicit
        );
        for (name, v, why) in [
            (
                "s1",
                vec!["time.turnover=\"implicit\""],
                "unknown turnover treatment",
            ),
            (
                "s1",
                vec![
                    "time.turnover=\"split\"",
                    "time.scheme=\"sbdf2\"",
                    "time.dt=0.01",
                ],
                "only ark4",
            ),
            (
                "s1",
                vec!["time.turnover=\"split\"", "space.method=\"fv\""],
                "spectral stepper",
            ),
            (
                "punctum_2d",
                vec!["time.turnover=\"split\""],
                "built for a line",
            ),
        ] {
            let e = load(name, &set(&v)).expect_err(&v.join(" ")).to_string();
            assert!(
                e.starts_with("time.turnover") && e.contains(why),
                "{v:?}: {e}"
            );
        }
        // a model without turnover is told so
        let s = load(
            "s1",
            &set(&["time.turnover=\"split\"", "params.turnover=false"]),
        )
        .expect("scene");
        assert!(
            s.notes.iter().any(|n| n.contains("no turnover")),
            "{:?}",
            s.notes
        );
    }

    #[test]
    fn adaptive_and_noise_keys_are_checked_with_the_key_and_the_constraint() {
        let refused = |set: &[&str]| {
            let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            parse(SINGLE, "t", "t", &set)
                .expect_err("refused")
                .to_string()
        };
        for (set, starts) in [
            (
                vec!["domain.adaptive=true", "domain.n_max=24"],
                "domain.n_max: 24: must be domain.n = 16 times a power of two",
            ),
            (
                vec!["domain.adaptive=true", "space.method=\"fv\""],
                "domain.adaptive: true: the finite-volume method does not refine",
            ),
            (
                vec!["domain.adaptive=true", "domain.refine_tail=2.0"],
                "domain.refine_tail: 2: must be in (0, 1)",
            ),
            (
                vec![
                    "initial.kind=\"noise\"",
                    "initial.amp=0.1",
                    "initial.fields=[\"rho\"]",
                    "initial.n_modes=8",
                ],
                "initial.n_modes: 8: must be in 1..=7 (below half of domain.n = 16)",
            ),
            (
                vec![
                    "initial.kind=\"noise\"",
                    "initial.amp=0.1",
                    "initial.fields=[\"rho\"]",
                    "initial.n_modes=0",
                ],
                "initial.n_modes: 0: must be in 1..=7",
            ),
        ] {
            let e = refused(&set);
            assert!(e.starts_with(starts), "{set:?}: {e}");
        }
        let ok = |set: &[&str]| {
            let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            parse(SINGLE, "t", "t", &set).expect("scene")
        };
        let s = ok(&["domain.adaptive=true"]);
        assert_eq!(
            s.refine,
            Some(Refine {
                n_max: 16 * REFINE_FACTOR,
                tail: REFINE_TAIL
            })
        );
        // keys of an adaptive run on a fixed one are noted, not silently used
        let s = ok(&["domain.n_max=64"]);
        assert!(
            s.refine.is_none()
                && s.notes
                    .iter()
                    .any(|n| n.contains("domain.n_max is ignored"))
        );
        // the default cutoff, capped (with a note) on a grid too coarse for it
        let s = ok(&[
            "initial.kind=\"noise\"",
            "initial.amp=0.1",
            "initial.fields=[\"rho\"]",
        ]);
        assert!(
            matches!(s.initial, Initial::Noise { n_modes: 4, .. }),
            "{:?}",
            s.initial
        );
        assert!(s
            .notes
            .iter()
            .any(|n| n.contains("initial.n_modes defaults to 16")));
    }
}

#[cfg(test)]
mod suggestion_tests {
    use super::did_you_mean;

    #[test]
    fn near_names_are_suggested_and_far_ones_are_not() {
        assert_eq!(did_you_mean("b", &["B", "C"]), "; did you mean \"B\"?");
        assert_eq!(
            did_you_mean("nosie", &["steady", "noise"]),
            "; did you mean \"noise\"?"
        );
        assert_eq!(
            did_you_mean("bondary", &["L", "n", "boundary"]),
            "; did you mean \"boundary\"?"
        );
        assert_eq!(
            did_you_mean("zeta_avgg", &["zeta_avg", "zeta_rel"]),
            "; did you mean \"zeta_avg\"?"
        );
        assert_eq!(did_you_mean("xyz", &["B", "eta"]), "");
        assert_eq!(did_you_mean("temperature", &["t_end", "tol"]), "");
    }
}
