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

pub use bundled::{bundled, bundled_names};
pub use initial::{initial_fields, Initial, ModeSpec};
pub use overrides::apply_override;

use section::Section;
use std::path::Path;
use std::sync::Arc;
use stresslet_blowup::BlowupConfig;
use stresslet_model::{Mixture, MixtureParams, Model, Unbinding};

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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Pseudo-spectral (periodic).
    Spectral,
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
    /// M1.
    Mixture(MixtureParams),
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
    /// `domain.L`
    pub l: f64,
    /// `domain.n`
    pub n: usize,
    /// `space.method`
    pub method: Method,
    /// `space.dealias`
    pub dealias: f64,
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
    /// `[blowup]`: the blow-up detector's policies.
    pub blowup: BlowupConfig,
    /// The scene as TOML after overrides (stored in run files).
    pub toml: String,
    /// Things the user should know about how the scene was read (e.g. ignored keys).
    pub notes: Vec<String>,
}

const TOP_KEYS: &[&str] = &[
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
        let text = std::fs::read_to_string(p).map_err(|e| SceneError::Read {
            path: p.display().to_string(),
            message: e.to_string(),
        })?;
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
                "no such file, and not a bundled scene (bundled: {})",
                bundled_names().join(", ")
            ),
        });
    };
    parse(&text, &origin, &stem, overrides)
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
    let mut top = Section::new("", table);
    top.check_keys(TOP_KEYS)?;
    let name = top.opt_str("name")?.unwrap_or_else(|| stem.to_string());
    let description = top.opt_str("description")?.unwrap_or_default();
    let model_name = top.req_str("model")?;
    let allow_ill_posed = top.opt_bool("allow_ill_posed")?.unwrap_or(false);
    let mut params = top.section("params")?;
    let model = match model_name.as_str() {
        "mixture" => ModelSpec::Mixture(mixture_params(&mut params)?),
        other => {
            return Err(SceneError::invalid(
                "model",
                format!("\"{other}\": unknown model (known: mixture)"),
            ));
        }
    };
    let domain = top.section("domain")?;
    domain.check_keys(&["L", "n"])?;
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
    let space = top.section("space")?;
    space.check_keys(&["method", "dealias"])?;
    let method = match space.opt_str("method")?.as_deref().unwrap_or("spectral") {
        "spectral" => Method::Spectral,
        "fv" => {
            return Err(SceneError::invalid(
                "space.method",
                "\"fv\": the finite-volume stepper is not built yet (use \"spectral\")",
            ));
        }
        other => {
            return Err(SceneError::invalid(
                "space.method",
                format!("\"{other}\": unknown method (known: spectral)"),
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
                format!("\"{other}\": unknown scheme (known: ark4, sbdf2)"),
            ))
        }
    };
    let mut notes = vec![];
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
    let dt_min = time.opt_f64("dt_min")?.unwrap_or(1e-10);
    if dt_min <= 0.0 {
        return Err(SceneError::invalid(
            "time.dt_min",
            format!("{dt_min}: must be > 0"),
        ));
    }
    let output = top.section("output")?;
    output.check_keys(&["every"])?;
    let every = output.opt_f64("every")?.unwrap_or(t_end / 100.0);
    if every <= 0.0 {
        return Err(SceneError::invalid(
            "output.every",
            format!("{every}: must be > 0"),
        ));
    }
    let dt_max = time.opt_f64("dt_max")?.unwrap_or(every.min(1.0));
    if dt_max <= 0.0 {
        return Err(SceneError::invalid(
            "time.dt_max",
            format!("{dt_max}: must be > 0"),
        ));
    }
    let field_names: &[&str] = match &model {
        ModelSpec::Mixture(_) => &["eps", "rho", "phi"],
    };
    let mut init = top.section("initial")?;
    let initial = Initial::from_section(&mut init, field_names, n, &mut notes)?;
    let blowup = blowup_config(&top.section("blowup")?, field_names)?;
    let scene = Scene {
        name,
        description,
        model,
        allow_ill_posed,
        l,
        n,
        method,
        dealias,
        t_end,
        scheme,
        dt,
        tol,
        dt_min,
        dt_max,
        initial,
        every,
        blowup,
        toml: toml_text,
        notes,
    };
    scene.build_model()?;
    Ok(scene)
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
                format!("\"{f}\": not a field of this model ({})", fields.join(", ")),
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

fn mixture_params(s: &mut Section) -> Result<MixtureParams, SceneError> {
    s.check_keys_for_model(MIXTURE_PARAMS, "mixture")?;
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
                format!("\"{other}\": unknown (known: linear, exponential)"),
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
        match &self.model {
            ModelSpec::Mixture(p) => Mixture::new(p.clone())
                .map(|m| Arc::new(m) as Arc<dyn Model>)
                .map_err(model_error),
        }
    }

    /// The model's name.
    pub fn model_name(&self) -> &'static str {
        match self.model {
            ModelSpec::Mixture(_) => "mixture",
        }
    }
}
