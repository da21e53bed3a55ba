//! The scene file as serde reads it: one raw struct per table, every key optional,
//! `deny_unknown_fields` everywhere, so that a key the engine does not know is an error naming
//! it and the keys it could have been. Values are checked afterwards, in `validate`, where the
//! defaults are applied and each constraint is stated with its key.
#![allow(non_snake_case)]

use crate::SceneError;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use toml::{Table, Value};

/// The whole file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawScene {
    pub dim: Option<i64>,
    pub name: Option<String>,
    pub description: Option<String>,
    pub model: Option<String>,
    pub allow_ill_posed: Option<bool>,
    /// read in a second pass, by the model the scene names
    pub params: Option<Table>,
    pub domain: Option<RawDomain>,
    pub space: Option<RawSpace>,
    pub time: Option<RawTime>,
    pub initial: Option<RawInitial>,
    pub output: Option<RawOutput>,
    pub blowup: Option<RawBlowup>,
    pub cell: Option<RawCell>,
    pub anchors: Option<Vec<RawAnchor>>,
}

/// Raw tables: every key optional, unknown keys refused.
macro_rules! raw_tables {
    ($( $(#[$doc:meta])* $name:ident { $($field:ident : $ty:ty),* $(,)? } )*) => {$(
        $(#[$doc])*
        #[derive(Debug, Default, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub(crate) struct $name {
            $(pub $field: Option<$ty>,)*
        }
    )*};
}

raw_tables! {
    /// `[domain]`: a line (`L`, `n`, `boundary`), with `dim = 2` a plane (`Lx`, `Ly`, `nx`,
    /// `ny`), with `dim = 3` a box (also `Lz`, `nz`); `validate` refuses the keys of the other
    /// shapes.
    RawDomain {
        L: f64,
        n: i64,
        boundary: String,
        Lx: f64,
        Ly: f64,
        Lz: f64,
        nx: i64,
        ny: i64,
        nz: i64,
        adaptive: bool,
        n_max: i64,
        refine_tail: f64,
        outgrow: String,
    }
    /// `[space]`.
    RawSpace {
        method: String,
        dealias: f64,
        limiter: String,
        cfl: f64,
        parallel: bool,
        mesh_tau: f64,
        mesh_weight: f64,
        mesh_smoothing: i64,
    }
    /// `[time]`.
    RawTime {
        t_end: f64,
        scheme: String,
        dt: f64,
        tol: f64,
        dt_min: f64,
        dt_max: f64,
        max_steps: f64,
        turnover: String,
    }
    /// `[output]`.
    RawOutput {
        every: f64,
        checkpoint_every: f64,
    }
    /// `[blowup]`.
    RawBlowup {
        enabled: bool,
        field: String,
        min_cells: f64,
        max_tail: f64,
        max_value: f64,
        t0_margin: f64,
        window: f64,
        min_growth: f64,
        cadence: f64,
    }
    /// `[initial]`: the keys of every kind; those of another kind than `kind` are noted and
    /// ignored (a `--set initial.kind=…` leaves the old kind's keys behind).
    RawInitial {
        kind: String,
        amp: f64,
        fields: Vec<String>,
        seed: i64,
        n_modes: i64,
        modes: Vec<RawMode>,
        width: f64,
        center: f64,
        front: f64,
        path: String,
        index: i64,
    }
}

/// One entry of `initial.modes`: `n` is a mode number on a line, `[n_x, n_y]` on a plane,
/// `[n_x, n_y, n_z]` in a box.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMode {
    pub field: Option<String>,
    pub n: Option<Value>,
    pub amp: Option<f64>,
    pub phase: Option<f64>,
}

raw_tables! {
    /// `[cell]` of a 2D scene.
    RawCell {
        boundary: String,
        shape: String,
        center: [f64; 2],
        radius: f64,
        size: [f64; 2],
        points: Vec<[f64; 2]>,
        edge: f64,
        width: f64,
        residual: f64,
        tol: f64,
        max_iter: i64,
    }
}

/// One `[[anchors]]` entry of a 2D scene.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAnchor {
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub radius: Option<f64>,
    pub kappa: Option<f64>,
    pub friction: Option<f64>,
    pub width: Option<f64>,
}

/// The parameter structs of the mixture and of the models built on it, from one field list.
macro_rules! mixture_params {
    ($( $(#[$doc:meta])* $name:ident { $($extra:ident : $ty:ty),* } )*) => {$(
        $(#[$doc])*
        #[derive(Debug, Default, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub(crate) struct $name {
            pub B: Option<f64>,
            pub C: Option<f64>,
            pub A: Option<f64>,
            pub D: Option<f64>,
            pub eta: Option<f64>,
            pub chi0: Option<f64>,
            pub chi1: Option<f64>,
            pub chi2: Option<f64>,
            pub chi3: Option<f64>,
            pub zeta_avg: Option<f64>,
            pub zeta_rel: Option<f64>,
            pub k1: Option<f64>,
            pub k2: Option<f64>,
            pub k3: Option<f64>,
            pub k4: Option<f64>,
            pub kb_rel: Option<f64>,
            pub unbinding: Option<String>,
            pub turnover: Option<bool>,
            $(pub $extra: $ty,)*
        }

        impl $name {
            /// The mixture's own parameters (unused for the mixture itself).
            #[allow(dead_code)]
            pub fn base(&self) -> MixtureRaw {
                MixtureRaw {
                    B: self.B,
                    C: self.C,
                    A: self.A,
                    D: self.D,
                    eta: self.eta,
                    chi0: self.chi0,
                    chi1: self.chi1,
                    chi2: self.chi2,
                    chi3: self.chi3,
                    zeta_avg: self.zeta_avg,
                    zeta_rel: self.zeta_rel,
                    k1: self.k1,
                    k2: self.k2,
                    k3: self.k3,
                    k4: self.k4,
                    kb_rel: self.kb_rel,
                    unbinding: self.unbinding.clone(),
                    turnover: self.turnover,
                }
            }
        }
    )*};
}

mixture_params! {
    /// `[params]` of `model = "mixture"` on a line.
    MixtureRaw {}
    /// `[params]` of `model = "mixture"` with `dim = 2`: the shear modulus and viscosity too.
    Mixture2dRaw { mu: Option<f64>, eta_s: Option<f64> }
    /// `[params]` of `model = "wetting"`.
    WettingRaw { wetting: Option<i64>, eps_w: Option<f64>, x_w: Option<f64> }
}

raw_tables! {
    /// `[params]` of `model = "single"`.
    SingleRaw {
        B: f64,
        C: f64,
        A: f64,
        D: f64,
        eta: f64,
        chi0: f64,
        chi1: f64,
        chi2: f64,
        chi3: f64,
        z1: f64,
        z2: f64,
        z3: f64,
        ku: f64,
        alpha: f64,
    }
}

raw_tables! {
    /// `[params]` of `model = "fluid"`.
    FluidRaw {
        D: f64,
        eta: f64,
        z1: f64,
        z2: f64,
        z3: f64,
        kb: f64,
        ku: f64,
    }
}

/// The names serde lists after "expected" in an unknown-field message.
fn expected_names(message: &str) -> Vec<String> {
    let Some((_, tail)) = message.split_once("expected") else {
        return vec![];
    };
    tail.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// What a serde type name means to a user.
fn plain_type(want: &str) -> &str {
    match want.trim() {
        "f64" => "a number",
        "i64" => "an integer",
        "a string" | "string" => "a string",
        "a boolean" | "bool" => "a boolean",
        "a sequence" => "an array",
        "an array of length 2" => "two numbers [x, y]",
        w if w.starts_with("struct") || w.starts_with("a map") || w == "a table" => "a table",
        w => w,
    }
}

/// A serde error at `path` as the scene error a user reads: the key, what is wrong, and for an
/// unknown key the keys allowed there and the nearest of them.
fn scene_error(path: String, message: &str, model: Option<&str>) -> SceneError {
    let first = message.lines().next().unwrap_or(message).trim();
    if let Some(rest) = first.strip_prefix("unknown field `") {
        let word = rest.split('`').next().unwrap_or("");
        let allowed = expected_names(first);
        let names: Vec<&str> = allowed.iter().map(String::as_str).collect();
        let what = match model {
            Some(m) => format!(
                "not a parameter of model \"{m}\" (its parameters: {})",
                names.join(", ")
            ),
            None if names.is_empty() => "unknown key (nothing is allowed here)".to_string(),
            None => format!("unknown key (allowed here: {})", names.join(", ")),
        };
        return SceneError::invalid(path, format!("{what}{}", crate::did_you_mean(word, &names)));
    }
    if let Some(rest) = first.strip_prefix("invalid type: ") {
        if let Some((found, want)) = rest.rsplit_once(", expected ") {
            return SceneError::invalid(
                path,
                format!("expected {}, found {found}", plain_type(want)),
            );
        }
    }
    if let Some(rest) = first.strip_prefix("invalid length ") {
        return SceneError::invalid(path, format!("wrong length {rest}"));
    }
    SceneError::invalid(path, first.to_string())
}

/// Reads `table` as `T` (a raw struct), errors naming the dotted key under `prefix`.
pub(crate) fn read<T: DeserializeOwned>(
    table: Table,
    prefix: &str,
    model: Option<&str>,
) -> Result<T, SceneError> {
    serde_path_to_error::deserialize(Value::Table(table)).map_err(|e| {
        let inner = e.path().to_string();
        let path = match (prefix.is_empty(), inner.as_str()) {
            (true, _) => inner.clone(),
            (false, ".") | (false, "") => prefix.to_string(),
            (false, _) => format!("{prefix}.{inner}"),
        };
        scene_error(path, &e.inner().to_string(), model)
    })
}

/// A finite number (TOML admits nan and inf).
pub(crate) fn finite(key: &str, v: Option<f64>) -> Result<Option<f64>, SceneError> {
    match v {
        Some(x) if !x.is_finite() => Err(SceneError::invalid(key, format!("{x}: must be finite"))),
        v => Ok(v),
    }
}

/// A required value.
pub(crate) fn required<T>(key: &str, v: Option<T>) -> Result<T, SceneError> {
    v.ok_or_else(|| SceneError::invalid(key, "required, missing"))
}

/// A required finite number.
pub(crate) fn req_f64(key: &str, v: Option<f64>) -> Result<f64, SceneError> {
    required(key, finite(key, v)?)
}

/// A count (an integer ≥ 0).
pub(crate) fn count(key: &str, v: i64) -> Result<usize, SceneError> {
    usize::try_from(v).map_err(|_| SceneError::invalid(key, format!("{v}: must be >= 0")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err<T: DeserializeOwned + std::fmt::Debug>(text: &str, prefix: &str) -> String {
        let t: Table = text.parse().expect("toml");
        read::<T>(t, prefix, None).expect_err("refused").to_string()
    }

    #[test]
    fn serde_errors_name_the_key_the_constraint_and_the_nearest_key() {
        let e = err::<RawDomain>("bondary = \"walls\"", "domain");
        assert_eq!(
            e,
            "domain.bondary: unknown key (allowed here: L, n, boundary, Lx, Ly, Lz, nx, ny, nz, adaptive, n_max, refine_tail, outgrow); did you mean \"boundary\"?"
        );
        let e = err::<RawDomain>("n = 2.5", "domain");
        assert_eq!(
            e,
            "domain.n: expected an integer, found floating point `2.5`"
        );
        let e = err::<RawScene>("[time]\nt_end = \"long\"", "");
        assert_eq!(e, "time.t_end: expected a number, found string \"long\"");
        let e = err::<RawInitial>(
            "modes = [{ n = 1, amp = 0.1, field = \"phi\", phse = 1 }]",
            "initial",
        );
        assert!(e.starts_with("initial.modes[0].phse: unknown key"), "{e}");
        assert!(e.ends_with("did you mean \"phase\"?"), "{e}");
        let t: Table = "k3 = 1.0".parse().expect("toml");
        let e = read::<FluidRaw>(t, "params", Some("fluid"))
            .expect_err("refused")
            .to_string();
        assert!(
            e.starts_with("params.k3: not a parameter of model \"fluid\" (its parameters: D, eta,"),
            "{e}"
        );
    }
}
