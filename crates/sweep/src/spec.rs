//! The sweep file: a base scene, overrides, axes, the kind of sweep.

use crate::SweepError;
use std::path::Path;
use toml::Value;

/// Most points a sweep may have (axes product × repeats).
pub const MAX_POINTS: usize = 100_000_000;

/// What each point computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The linear stability phase of the homogeneous state (fast).
    Linear,
    /// A run of the scene, classified from its time series.
    Nonlinear,
}

/// One axis: a dotted scene key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// dotted key, e.g. `params.zeta_avg`
    pub key: String,
    /// values, in order
    pub values: Vec<f64>,
}

/// A parsed sweep file.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// bundled scene name or path
    pub scene: String,
    /// linear or nonlinear
    pub kind: Kind,
    /// overrides of the scene (`KEY=VALUE`)
    pub set: Vec<String>,
    /// the axes (the first varies slowest)
    pub axes: Vec<Axis>,
    /// repeats per point with seeds `initial.seed + r` (noise initial conditions)
    pub repeats: usize,
    /// the sweep file's text (stored with the results)
    pub text: String,
}

fn invalid(key: impl Into<String>, message: impl Into<String>) -> SweepError {
    SweepError::Invalid {
        key: key.into(),
        message: message.into(),
    }
}

/// Refuses a key of `table` (under `prefix`) that is not `allowed`, naming the allowed ones and
/// the nearest.
fn check_keys(table: &toml::Table, prefix: &str, allowed: &[&str]) -> Result<(), SweepError> {
    match table.keys().find(|k| !allowed.contains(&k.as_str())) {
        None => Ok(()),
        Some(k) => Err(invalid(
            if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            },
            format!(
                "unknown key (allowed: {}){}",
                allowed.join(", "),
                stresslet_scene::did_you_mean(k, allowed)
            ),
        )),
    }
}

fn number(v: &Value, key: &str) -> Result<f64, SweepError> {
    let x = match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        other => return Err(invalid(key, format!("expected a number, found {other}"))),
    };
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(key, format!("{x}: must be finite")))
    }
}

fn triple(v: &Value, key: &str) -> Result<(f64, f64, usize), SweepError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| invalid(key, "expected [start, stop, num]"))?;
    let num = number(&a[2], key)?;
    if num < 1.0 || num.fract() != 0.0 || num > 1e7 {
        return Err(invalid(
            key,
            format!("num = {num}: must be a whole number >= 1"),
        ));
    }
    Ok((number(&a[0], key)?, number(&a[1], key)?, num as usize))
}

fn spaced(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![a];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

impl SweepSpec {
    /// Reads a sweep file.
    ///
    /// # Errors
    /// [`SweepError`] naming the key on any problem.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let text = stresslet_scene::read_text_file(path).map_err(|e| SweepError::Read {
            path: path.display().to_string(),
            message: match e {
                stresslet_scene::SceneError::Read { message, .. } => message,
                other => other.to_string(),
            },
        })?;
        Self::parse(&text)
    }

    /// Parses sweep text.
    ///
    /// # Errors
    /// [`SweepError`] naming the key on any problem.
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let t: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| SweepError::Parse {
                message: e.message().to_string(),
            })?;
        check_keys(
            &t,
            "",
            &["scene", "kind", "set", "axis", "repeats", "description"],
        )?;
        let scene = t
            .get("scene")
            .and_then(Value::as_str)
            .ok_or_else(|| invalid("scene", "required: a bundled scene name or a path"))?
            .to_string();
        let kind = match t.get("kind").and_then(Value::as_str).unwrap_or("nonlinear") {
            "linear" => Kind::Linear,
            "nonlinear" => Kind::Nonlinear,
            other => {
                return Err(invalid(
                    "kind",
                    format!("\"{other}\": must be linear or nonlinear"),
                ))
            }
        };
        let mut set = vec![];
        if let Some(s) = t.get("set") {
            let tab = s
                .as_table()
                .ok_or_else(|| invalid("set", "expected a table of dotted keys"))?;
            for (k, v) in tab {
                set.push(format!("{k}={v}"));
            }
        }
        let repeats = match t.get("repeats") {
            None => 1,
            Some(v) => {
                let r = number(v, "repeats")?;
                if r < 1.0 || r.fract() != 0.0 || r > MAX_POINTS as f64 {
                    return Err(invalid(
                        "repeats",
                        format!("{r:e}: must be a whole number in [1, {MAX_POINTS:e}]"),
                    ));
                }
                r as usize
            }
        };
        let arr = t.get("axis").and_then(Value::as_array).ok_or_else(|| {
            invalid(
                "axis",
                "at least one [[axis]] with key and values is required",
            )
        })?;
        if arr.is_empty() {
            return Err(invalid(
                "axis",
                "empty: at least one [[axis]] with key and values is required",
            ));
        }
        let mut axes: Vec<Axis> = vec![];
        for (i, a) in arr.iter().enumerate() {
            let name = format!("axis[{i}]");
            let tab = a
                .as_table()
                .ok_or_else(|| invalid(&name, "expected a table"))?;
            check_keys(tab, &name, &["key", "values", "linspace", "logspace"])?;
            let key = tab
                .get("key")
                .and_then(Value::as_str)
                .ok_or_else(|| invalid(format!("{name}.key"), "required: a dotted scene key"))?
                .to_string();
            stresslet_scene::check_key(&key)?;
            if let Some(j) = axes.iter().position(|a| a.key == key) {
                return Err(invalid(
                    format!("{name}.key"),
                    format!("\"{key}\" is already axis[{j}]: each key is swept by one axis"),
                ));
            }

            let given: Vec<&str> = ["values", "linspace", "logspace"]
                .into_iter()
                .filter(|k| tab.contains_key(*k))
                .collect();
            if given.len() != 1 {
                return Err(invalid(
                    &name,
                    "give exactly one of values, linspace = [start, stop, num], logspace = [start, stop, num] (exponents of 10)",
                ));
            }
            let k = format!("{name}.{}", given[0]);
            let values = match given[0] {
                "values" => tab["values"]
                    .as_array()
                    .ok_or_else(|| invalid(&k, "expected an array of numbers"))?
                    .iter()
                    .map(|v| number(v, &k))
                    .collect::<Result<Vec<_>, _>>()?,
                "linspace" => {
                    let (a, b, n) = triple(&tab["linspace"], &k)?;
                    spaced(a, b, n)
                }
                _ => {
                    let (a, b, n) = triple(&tab["logspace"], &k)?;
                    spaced(a, b, n).into_iter().map(|e| 10f64.powf(e)).collect()
                }
            };
            if values.is_empty() {
                return Err(invalid(&k, "no values"));
            }
            axes.push(Axis { key, values });
        }
        let total = axes
            .iter()
            .try_fold(repeats, |acc, a| acc.checked_mul(a.values.len()))
            .filter(|&n| n <= MAX_POINTS);
        if total.is_none() {
            let sizes: Vec<String> = axes.iter().map(|a| a.values.len().to_string()).collect();
            return Err(invalid(
                "axis",
                format!(
                    "{} values x {repeats} repeats: more than {MAX_POINTS:e} points (split the sweep into several files)",
                    sizes.join(" x ")
                ),
            ));
        }
        Ok(SweepSpec {
            scene,
            kind,
            set,
            axes,
            repeats,
            text: text.to_string(),
        })
    }

    /// Number of points (axes product × repeats; at most [`MAX_POINTS`], checked when parsed).
    pub fn len(&self) -> usize {
        self.axes
            .iter()
            .try_fold(self.repeats, |acc, a| acc.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX)
    }

    /// The sweep's identity: a hash of everything that fixes its points (the kind, the base
    /// scene as resolved with the overrides, each axis's key and exact values, the repeats).
    /// Stored in the sweep's directory and checked on resume and merge, so rows of two
    /// different sweeps are never mixed.
    ///
    /// # Errors
    /// [`SweepError::Scene`] if the base scene does not load.
    pub fn identity(&self) -> Result<String, SweepError> {
        let base = stresslet_scene::load(&self.scene, &self.set)?;
        let mut h = Fnv::new();
        h.write(match self.kind {
            Kind::Linear => b"linear",
            Kind::Nonlinear => b"nonlinear",
        });
        h.write(base.toml.as_bytes());
        for a in &self.axes {
            h.write(b"\0axis\0");
            h.write(a.key.as_bytes());
            for v in &a.values {
                h.write(&v.to_bits().to_le_bytes());
            }
        }
        h.write(&(self.repeats as u64).to_le_bytes());
        Ok(format!("{:016x}", h.0))
    }

    /// Whether the sweep has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis values and repeat of point `id` (first axis slowest, repeat fastest).
    pub fn point(&self, id: usize) -> (Vec<f64>, usize) {
        let mut rest = id / self.repeats;
        let rep = id % self.repeats;
        let mut vals = vec![0.0; self.axes.len()];
        for (i, a) in self.axes.iter().enumerate().rev() {
            vals[i] = a.values[rest % a.values.len()];
            rest /= a.values.len();
        }
        (vals, rep)
    }
}

/// FNV-1a, 64 bits: a stable hash (the same identity on every machine and version).
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}
