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
mod section;
mod two_d;

pub use bundled::{bundled, bundled_names};
pub use initial::{initial_fields, Initial, ModeSpec};
pub use overrides::{apply_override, check_key, MAX_KEY_DEPTH};
pub use two_d::{Anchor, Cell, Mode2d, TwoD};

use section::Section;
use std::path::Path;
use std::sync::Arc;
use stresslet_blowup::BlowupConfig;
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
}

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

/// Time scheme as named in the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SchemeName {
    /// ARK4(3)6L[2]SA.
    Ark4,
    /// IMEX SBDF2.
    Sbdf2,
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

/// The models a scene can name, with their field names.
pub const MODELS: &[(&str, &[&str])] = &[
    ("mixture", &["eps", "rho", "phi"]),
    ("single", &["eps", "rho"]),
    ("fluid", &["rho"]),
    ("wetting", &["eps", "rho", "phi"]),
];

impl ModelSpec {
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
    /// with v = 0 and no flux) or, with `dim = 2`, a periodic plane (`Lx`, `Ly`, `nx`, `ny`).
    pub domain: Domain,
    /// `space.method`
    pub method: Method,
    /// `space.dealias`
    pub dealias: f64,
    /// `space.parallel`: the stepper's per-coefficient loops on all threads (default for a
    /// plane) or on one (default for a line, and inside sweeps, which run points in parallel).
    pub parallel: bool,
    /// `time.t_end`
    pub t_end: f64,
    /// `time.scheme`
    pub scheme: SchemeName,
    /// `time.dt` (fixed step, or first step when adaptive)
    pub dt: f64,
    /// `time.tol` (adaptive when set)
    pub tol: Option<f64>,
    /// `time.dt_min`
    pub dt_min: f64,
    /// `time.dt_max`
    pub dt_max: f64,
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
    /// `dim = 2`: the 2D domain, moduli, cell and anchors (M5).
    pub two_d: Option<TwoD>,
}

/// A 1D scene's domain values: `(L, n, walls)`, `None` for a plane.
fn line_of(d: &Domain) -> Option<(f64, usize, bool)> {
    match *d {
        Domain::Line {
            length,
            n,
            boundary,
        } => Some((length, n, boundary == Boundary::Walls)),
        _ => None,
    }
}

/// Most regular snapshots a scene may ask for (`time.t_end / output.every`).
pub const MAX_SNAPSHOTS: f64 = 1e7;

/// Most fixed steps a scene may ask for (`time.t_end / time.dt`).
pub const MAX_STEPS: f64 = 1e10;

const TOP_KEYS: &[&str] = &[
    "dim",
    "cell",
    "anchors",
    "name",
    "description",
    "model",
    "allow_ill_posed",
    "params",
    "domain",
    "space",
    "time",
    "initial",
    "output",
    "blowup",
];

const SINGLE_PARAMS: &[&str] = &[
    "B", "C", "A", "D", "eta", "chi0", "chi1", "chi2", "chi3", "z1", "z2", "z3", "ku", "alpha",
];

const FLUID_PARAMS: &[&str] = &["D", "eta", "z1", "z2", "z3", "kb", "ku"];

const WETTING_EXTRA: &[&str] = &["wetting", "eps_w", "x_w"];

const MIXTURE_PARAMS: &[&str] = &[
    "B",
    "C",
    "A",
    "D",
    "eta",
    "chi0",
    "chi1",
    "chi2",
    "chi3",
    "zeta_avg",
    "zeta_rel",
    "k1",
    "k2",
    "k3",
    "k4",
    "kb_rel",
    "unbinding",
    "turnover",
];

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
    let (two_d, plane) = match TwoD::extract(&mut table)? {
        Some((t, d)) => (Some(t), Some(d)),
        None => (None, None),
    };
    let mut top = Section::new("", table);
    top.check_keys(TOP_KEYS)?;
    let name = match top.opt_str("name")? {
        Some(n) => {
            check_name(&n)?;
            n
        }
        None => name_from_stem(stem),
    };
    let description = top.opt_str("description")?.unwrap_or_default();
    let model_name = top.req_str("model")?;
    let allow_ill_posed = top.opt_bool("allow_ill_posed")?.unwrap_or(false);
    let mut params = top.section("params")?;
    let mut model = match model_name.as_str() {
        "mixture" => {
            params.check_keys_for_model(MIXTURE_PARAMS, "mixture")?;
            ModelSpec::Mixture(mixture_params(&mut params)?)
        }
        "single" => ModelSpec::Single(single_params(&mut params)?),
        "fluid" => ModelSpec::Fluid(fluid_params(&mut params)?),
        "wetting" => {
            let allowed: Vec<&str> = MIXTURE_PARAMS
                .iter()
                .chain(WETTING_EXTRA)
                .copied()
                .collect();
            params.check_keys_for_model(&allowed, "wetting")?;
            let wetting = match params.opt_i64("wetting")? {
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
            ModelSpec::Wetting(WettingParams {
                mixture: mixture_params(&mut params)?,
                wetting,
                eps_w: params.opt_f64("eps_w")?.unwrap_or(1.0),
                x_w: params.opt_f64("x_w")?.unwrap_or(1.0),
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
    let domain = match plane {
        Some(d) => d,
        None => line_domain(&mut top, &mut model)?,
    };
    let mut notes = vec![];
    let space = top.section("space")?;
    space.check_keys(&["method", "dealias", "limiter", "cfl", "parallel"])?;
    let parallel = space.opt_bool("parallel")?.unwrap_or(domain.dim() > 1);
    let method = match space.opt_str("method")?.as_deref().unwrap_or("spectral") {
        "spectral" => {
            for k in ["limiter", "cfl"] {
                if space.value(k).is_some() {
                    notes.push(format!(
                        "{} is ignored: only space.method = \"fv\" uses it",
                        space.key(k)
                    ));
                }
            }
            Method::Spectral
        }
        "fv" => {
            let limiter = match space.opt_str("limiter")?.as_deref().unwrap_or("vanleer") {
                "minmod" => FvLimiter::Minmod,
                "vanleer" => FvLimiter::VanLeer,
                "mc" => FvLimiter::Mc,
                "upwind" => FvLimiter::Upwind,
                other => {
                    return Err(SceneError::invalid(
                        "space.limiter",
                        format!(
                            "\"{other}\": unknown (known: minmod, vanleer, mc, upwind){}",
                            did_you_mean(other, &["minmod", "vanleer", "mc", "upwind"])
                        ),
                    ))
                }
            };
            let cfl = space.opt_f64("cfl")?.unwrap_or(0.5);
            if !(cfl > 0.0 && cfl <= 1.0) {
                return Err(SceneError::invalid(
                    "space.cfl",
                    format!("{cfl}: must be in (0, 1] (0.5 keeps species positive)"),
                ));
            }
            if space.value("dealias").is_some() {
                notes.push(
                    "space.dealias is ignored: only space.method = \"spectral\" uses it".into(),
                );
            }
            Method::Fv { limiter, cfl }
        }
        other => {
            return Err(SceneError::invalid(
                "space.method",
                format!(
                    "\"{other}\": unknown method (known: spectral, fv){}",
                    did_you_mean(other, &["spectral", "fv"])
                ),
            ))
        }
    };
    let dealias = space.opt_f64("dealias")?.unwrap_or(2.0);
    if !(1.0..=4.0).contains(&dealias) {
        return Err(SceneError::invalid(
            "space.dealias",
            format!("{dealias}: must be in [1, 4] (2 de-aliases cubic terms)"),
        ));
    }
    let time = top.section("time")?;
    time.check_keys(&["t_end", "scheme", "dt", "tol", "dt_min", "dt_max"])?;
    let t_end = time.req_f64("t_end")?;
    if t_end <= 0.0 {
        return Err(SceneError::invalid(
            "time.t_end",
            format!("{t_end}: must be > 0"),
        ));
    }
    let scheme = match time.opt_str("scheme")?.as_deref().unwrap_or("ark4") {
        "ark4" => SchemeName::Ark4,
        "sbdf2" => SchemeName::Sbdf2,
        other => {
            return Err(SceneError::invalid(
                "time.scheme",
                format!(
                    "\"{other}\": unknown scheme (known: ark4, sbdf2){}",
                    did_you_mean(other, &["ark4", "sbdf2"])
                ),
            ))
        }
    };
    let dt_given = time.opt_f64("dt")?;
    let tol_given = time.opt_f64("tol")?;
    if let Some(dt) = dt_given {
        if dt <= 0.0 {
            return Err(SceneError::invalid("time.dt", format!("{dt}: must be > 0")));
        }
    }
    if let Some(tol) = tol_given {
        if tol <= 0.0 || tol >= 1.0 {
            return Err(SceneError::invalid(
                "time.tol",
                format!("{tol}: must be in (0, 1)"),
            ));
        }
    }
    let (dt, tol) = match scheme {
        SchemeName::Ark4 => match (dt_given, tol_given) {
            (Some(dt), None) => (dt, None),
            (dt, tol) => (dt.unwrap_or(1e-3), Some(tol.unwrap_or(1e-6))),
        },
        SchemeName::Sbdf2 => {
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
    let dt_min_given = time.opt_f64("dt_min")?;
    let dt_min = dt_min_given.unwrap_or(1e-10);
    if dt_min <= 0.0 {
        return Err(SceneError::invalid(
            "time.dt_min",
            format!("{dt_min}: must be > 0"),
        ));
    }
    let output = top.section("output")?;
    output.check_keys(&["every", "checkpoint_every"])?;
    let every = output.opt_f64("every")?.unwrap_or(t_end / 100.0);
    let checkpoint_every = output.opt_f64("checkpoint_every")?;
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
    let dt_max = time.opt_f64("dt_max")?.unwrap_or(every.min(1.0));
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
    if tol.is_some() && t_end / dt_max > MAX_STEPS {
        return Err(SceneError::invalid(
            "time.dt_max",
            format!(
                "{dt_max:e}: time.t_end / time.dt_max = {:.3e}, so at least that many steps, more than {MAX_STEPS:e}",
                t_end / dt_max
            ),
        ));
    }
    if tol.is_none() && t_end / dt > MAX_STEPS {
        return Err(SceneError::invalid(
            "time.dt",
            format!(
                "{dt:e}: time.t_end / time.dt = {:.3e} fixed steps, more than {MAX_STEPS:e}",
                t_end / dt
            ),
        ));
    }
    let field_names = model.field_names();
    let mut init = top.section("initial")?;
    let initial = Initial::from_section(&mut init, field_names, domain.nx(), &mut notes)?;
    let blowup = blowup_config(&top.section("blowup")?, field_names)?;
    let scene = Scene {
        name,
        description,
        model,
        allow_ill_posed,
        domain,
        method,
        dealias,
        parallel,
        t_end,
        scheme,
        dt,
        tol,
        dt_min,
        dt_max,
        initial,
        every,
        checkpoint_every,
        blowup,
        toml: toml_text,
        notes,
        two_d,
    };
    scene.build_model()?;
    Ok(scene)
}

/// `[domain]` of a 1D scene: `L`, `n`, `boundary` (walls by default for the wetting model, whose
/// length it sets).
fn line_domain(top: &mut Section, model: &mut ModelSpec) -> Result<Domain, SceneError> {
    let domain = top.section("domain")?;
    domain.check_keys(&["L", "n", "boundary"])?;
    let l = domain.req_f64("L")?;
    if l <= 0.0 {
        return Err(SceneError::invalid("domain.L", format!("{l}: must be > 0")));
    }
    let n = domain.req_usize("n")?;
    if n < 8 || n % 2 != 0 {
        return Err(SceneError::invalid(
            "domain.n",
            format!("{n}: must be even and >= 8"),
        ));
    }
    check_wavenumbers("domain.L", l, n)?;
    let wetting = matches!(model, ModelSpec::Wetting(_));
    let walls = match domain.opt_str("boundary")?.as_deref() {
        None => wetting,
        Some("walls") => true,
        Some("periodic") if wetting => {
            return Err(SceneError::invalid(
                "domain.boundary",
                "\"periodic\": model \"wetting\" has a wall at x = 0 (use \"walls\")",
            ))
        }
        Some("periodic") => false,
        Some(other) => {
            return Err(SceneError::invalid(
                "domain.boundary",
                format!(
                    "\"{other}\": unknown (known: periodic, walls){}",
                    did_you_mean(other, &["periodic", "walls"])
                ),
            ))
        }
    };
    if let ModelSpec::Wetting(w) = model {
        w.l = l;
    }
    Ok(Domain::Line {
        length: l,
        n,
        boundary: if walls {
            Boundary::Walls
        } else {
            Boundary::Periodic
        },
    })
}

fn blowup_config(s: &Section, fields: &[&str]) -> Result<BlowupConfig, SceneError> {
    s.check_keys(&[
        "enabled",
        "field",
        "min_cells",
        "max_tail",
        "max_value",
        "t0_margin",
        "window",
        "min_growth",
        "cadence",
    ])?;
    let d = BlowupConfig::default();
    let positive = |k: &str, v: Option<f64>| -> Result<Option<f64>, SceneError> {
        match v {
            Some(x) if x <= 0.0 => Err(SceneError::invalid(s.key(k), format!("{x}: must be > 0"))),
            other => Ok(other),
        }
    };
    let field = s.opt_str("field")?;
    if let Some(f) = &field {
        if !fields.contains(&f.as_str()) {
            return Err(SceneError::invalid(
                s.key("field"),
                format!(
                    "\"{f}\": not a field of this model ({}){}",
                    fields.join(", "),
                    did_you_mean(f, fields)
                ),
            ));
        }
    }
    let window = positive("window", s.opt_f64("window")?)?.unwrap_or(d.window);
    if window <= 1.0 {
        return Err(SceneError::invalid(
            s.key("window"),
            format!("{window}: must be > 1"),
        ));
    }
    let min_growth = positive("min_growth", s.opt_f64("min_growth")?)?.unwrap_or(d.min_growth);
    if min_growth <= 1.0 {
        return Err(SceneError::invalid(
            s.key("min_growth"),
            format!("{min_growth}: must be > 1"),
        ));
    }
    let cadence = positive("cadence", s.opt_f64("cadence")?)?.unwrap_or(d.cadence);
    if cadence >= 1.0 {
        return Err(SceneError::invalid(
            s.key("cadence"),
            format!("{cadence}: must be in (0, 1)"),
        ));
    }
    Ok(BlowupConfig {
        enabled: s.opt_bool("enabled")?.unwrap_or(d.enabled),
        field,
        min_cells: positive("min_cells", s.opt_f64("min_cells")?)?.unwrap_or(d.min_cells),
        max_tail: positive("max_tail", s.opt_f64("max_tail")?)?.unwrap_or(d.max_tail),
        max_value: positive("max_value", s.opt_f64("max_value")?)?,
        t0_margin: positive("t0_margin", s.opt_f64("t0_margin")?)?,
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

fn active_stress(s: &Section) -> Result<ActiveStress, SceneError> {
    Ok(ActiveStress {
        z1: s.req_f64("z1")?,
        z2: s.opt_f64("z2")?.unwrap_or(0.0),
        z3: s.opt_f64("z3")?.unwrap_or(0.0),
    })
}

fn single_params(s: &mut Section) -> Result<SingleParams, SceneError> {
    s.check_keys_for_model(SINGLE_PARAMS, "single")?;
    let d = SingleParams::default();
    Ok(SingleParams {
        B: s.req_f64("B")?,
        eta: s.req_f64("eta")?,
        z: active_stress(s)?,
        ku: s.req_f64("ku")?,
        alpha: s.req_f64("alpha")?,
        C: s.opt_f64("C")?.unwrap_or(d.C),
        A: s.opt_f64("A")?.unwrap_or(d.A),
        D: s.opt_f64("D")?.unwrap_or(d.D),
        chi0: s.opt_f64("chi0")?.unwrap_or(d.chi0),
        chi1: s.opt_f64("chi1")?.unwrap_or(0.01),
        chi2: s.opt_f64("chi2")?.unwrap_or(d.chi2),
        chi3: s.opt_f64("chi3")?.unwrap_or(d.chi3),
    })
}

fn fluid_params(s: &mut Section) -> Result<FluidParams, SceneError> {
    s.check_keys_for_model(FLUID_PARAMS, "fluid")?;
    Ok(FluidParams {
        eta: s.req_f64("eta")?,
        z: active_stress(s)?,
        kb: s.req_f64("kb")?,
        ku: s.req_f64("ku")?,
        D: s.opt_f64("D")?.unwrap_or(1.0),
    })
}

fn mixture_params(s: &mut Section) -> Result<MixtureParams, SceneError> {
    let d = MixtureParams::default();
    let req = |k: &str| s.req_f64(k);
    let (b, eta, za, zr, k3, k4) = (
        req("B")?,
        req("eta")?,
        req("zeta_avg")?,
        req("zeta_rel")?,
        req("k3")?,
        req("k4")?,
    );
    let unbinding = match s.opt_str("unbinding")?.as_deref().unwrap_or("linear") {
        "linear" => Unbinding::Linear,
        "exponential" => Unbinding::Exponential,
        other => {
            return Err(SceneError::invalid(
                "params.unbinding",
                format!(
                    "\"{other}\": unknown (known: linear, exponential){}",
                    did_you_mean(other, &["linear", "exponential"])
                ),
            ));
        }
    };
    let p = MixtureParams {
        B: b,
        eta,
        zeta_avg: za,
        zeta_rel: zr,
        k3,
        k4,
        C: s.opt_f64("C")?.unwrap_or(d.C),
        A: s.opt_f64("A")?.unwrap_or(d.A),
        D: s.opt_f64("D")?.unwrap_or(d.D),
        chi0: s.opt_f64("chi0")?.unwrap_or(d.chi0),
        chi1: s.opt_f64("chi1")?.unwrap_or(d.chi1),
        chi2: s.opt_f64("chi2")?.unwrap_or(d.chi2),
        chi3: s.opt_f64("chi3")?.unwrap_or(d.chi3),
        k1: s.opt_f64("k1")?.unwrap_or(d.k1),
        k2: s.opt_f64("k2")?.unwrap_or(d.k2),
        kb_rel: s.opt_f64("kb_rel")?.unwrap_or(d.kb_rel),
        unbinding,
        turnover: s.opt_bool("turnover")?.unwrap_or(true),
    };
    Ok(p)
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
        match self.scheme {
            SchemeName::Ark4 => "ark4",
            SchemeName::Sbdf2 => "sbdf2",
        }
    }

    /// The model's name.
    pub fn model_name(&self) -> &'static str {
        self.model.name()
    }

    /// The model whose linear theory is this scene's: the model itself in 1D; in 2D (M5) the
    /// longitudinal reduction, the 1D mixture with B + μ and η + η_s, which is what a mode of
    /// wave vector k grows by at q = |k| (the transverse part only decays, at
    /// −μk²/(1 + η_s k²)).
    ///
    /// # Errors
    /// [`SceneError::Invalid`] naming the parameter if the model rejects it.
    pub fn build_linear_model(&self) -> Result<Arc<dyn Model>, SceneError> {
        match (&self.two_d, &self.model) {
            (Some(td), ModelSpec::Mixture(p)) => {
                let reduced = MixtureParams {
                    B: p.B + td.mu,
                    eta: p.eta + td.eta_s,
                    ..p.clone()
                };
                Ok(Arc::new(Mixture::new(reduced).map_err(model_error)?))
            }
            _ => self.build_model(),
        }
    }

    /// The wavenumbers the scene's box holds, ascending and distinct: 2π m/L for m = 1 …
    /// n/2 in 1D; |k| over the (m_x, m_y) lattice below both Nyquist modes in 2D.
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

    /// A 2D scene's Fourier modes: each `(m_x, m_y)` below both Nyquist modes, one of each ±k
    /// pair (m_x > 0, or m_x = 0 and m_y > 0), with |k|; `None` in 1D.
    pub fn mode_lattice(&self) -> Option<Vec<((i64, i64), f64)>> {
        let Domain::Plane { lx, ly, nx, ny } = self.domain else {
            return None;
        };
        let tau = 2.0 * std::f64::consts::PI;
        let (mx, my) = ((nx / 2) as i64, (ny / 2) as i64);
        Some(
            (0..mx)
                .flat_map(|a| (-my + 1..my).map(move |b| (a, b)))
                .filter(|&(a, b)| a > 0 || b > 0)
                .map(|(a, b)| {
                    let (kx, ky) = (tau * a as f64 / lx, tau * b as f64 / ly);
                    ((a, b), kx.hypot(ky))
                })
                .collect(),
        )
    }

    /// The grid of the output: on a line `j L/n` (periodic spectral) or the cell centres
    /// `(j + ½) L/n` (walls, or finite volumes); on a plane the nodes `(i Lx/nx, j Ly/ny)`.
    pub fn grid(&self) -> Grid {
        let Some((l, n, walls)) = line_of(&self.domain) else {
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
