//! Initial conditions: the homogeneous steady state plus a perturbation.

use crate::raw::{count, finite, req_f64, required, RawInitial, RawMode};
use crate::{Mode2d, SceneError};
use stresslet_model::Domain;
use toml::Value;

/// One Fourier mode `amp cos(2π n x/L + phase)` added to a field.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSpec {
    /// field name
    pub field: String,
    /// mode number
    pub n: usize,
    /// amplitude
    pub amp: f64,
    /// phase
    pub phase: f64,
}

/// `[initial]`.
#[derive(Debug, Clone, PartialEq)]
pub enum Initial {
    /// `kind = "steady"`: the homogeneous steady state, unperturbed.
    Steady,
    /// `kind = "noise"`: uniform white noise in [−amp, amp] at each grid point (SplitMix64 seeded
    /// by `seed`) on the listed `fields`.
    Noise {
        /// amplitude
        amp: f64,
        /// fields perturbed
        fields: Vec<String>,
        /// RNG seed
        seed: u64,
    },
    /// `kind = "modes"`: a list of `{field, n, amp, phase}`.
    Modes(Vec<ModeSpec>),
    /// `kind = "tanh_domain"`: φ = a[tanh((x′+w)/δ) − tanh((x′−w)/δ) − tanh(w/δ)], ε = −φ shifted to zero mean (a periodic or pinned u needs ∫ε = 0), x′ = x − center, δ = `front`
    /// (SI Sec. 7 with w = 10).
    TanhDomain {
        /// half width w
        width: f64,
        /// centre of the domain
        center: Option<f64>,
        /// amplitude a
        amp: f64,
        /// front width δ (default 1, the paper's profile)
        front: f64,
    },
    /// `kind = "file"`: snapshot `index` (negative from the end) of an earlier run's HDF5.
    File {
        /// path to run.h5
        path: String,
        /// snapshot index
        index: i64,
    },
}

impl Initial {
    /// Validates `[initial]` for a model with `fields` on `domain`. Keys of other kinds (left
    /// over when `--set initial.kind=...` switches kind) are reported in `notes`. On a plane,
    /// `kind = "modes"` gives 2D modes (`n = [n_x, n_y]`), returned beside a steady start.
    pub(crate) fn from_raw(
        r: RawInitial,
        fields: &[&str],
        domain: &Domain,
        notes: &mut Vec<String>,
    ) -> Result<(Self, Option<Vec<Mode2d>>), SceneError> {
        let kind = r.kind.clone().unwrap_or_else(|| "steady".into());
        const KINDS: &[&str] = &["steady", "noise", "modes", "tanh_domain", "file"];
        let own: &[&str] = match kind.as_str() {
            "noise" => &["amp", "fields", "seed"],
            "modes" => &["modes"],
            "tanh_domain" => &["width", "center", "amp", "front"],
            "file" => &["path", "index"],
            _ => &[],
        };
        let given = [
            ("amp", r.amp.is_some()),
            ("fields", r.fields.is_some()),
            ("seed", r.seed.is_some()),
            ("modes", r.modes.is_some()),
            ("width", r.width.is_some()),
            ("center", r.center.is_some()),
            ("front", r.front.is_some()),
            ("path", r.path.is_some()),
            ("index", r.index.is_some()),
        ];
        for (k, set) in given {
            if set && !own.contains(&k) {
                notes.push(format!(
                    "initial.{k} is ignored: initial.kind = \"{kind}\" does not use it"
                ));
            }
        }
        let field_ok = |key: String, f: &str| -> Result<(), SceneError> {
            if fields.contains(&f) {
                Ok(())
            } else {
                Err(SceneError::invalid(
                    key,
                    format!(
                        "\"{f}\": not a field of this model (fields: {}){}",
                        fields.join(", "),
                        crate::did_you_mean(f, fields)
                    ),
                ))
            }
        };
        let plane = domain.dim() == 2;
        let initial = match kind.as_str() {
            "steady" => Initial::Steady,
            "noise" => {
                let amp = req_f64("initial.amp", r.amp)?;
                if amp < 0.0 {
                    return Err(SceneError::invalid(
                        "initial.amp",
                        format!("{amp}: must be >= 0"),
                    ));
                }
                let seed = match r.seed {
                    None => 0,
                    Some(i) => u64::try_from(i).map_err(|_| {
                        SceneError::invalid("initial.seed", format!("{i}: must be >= 0"))
                    })?,
                };
                let list = r.fields.unwrap_or_else(|| vec!["phi".to_string()]);
                for (i, f) in list.iter().enumerate() {
                    field_ok("initial.fields".into(), f)?;
                    if list[..i].contains(f) {
                        return Err(SceneError::invalid(
                            "initial.fields",
                            format!("\"{f}\" is listed twice (each field gets its noise once)"),
                        ));
                    }
                }
                if list.is_empty() {
                    return Err(SceneError::invalid(
                        "initial.fields",
                        "empty: name the fields to perturb",
                    ));
                }
                Initial::Noise {
                    amp,
                    fields: list,
                    seed,
                }
            }
            "modes" => {
                let list = required("initial.modes", r.modes)?;
                if plane {
                    let mut out = vec![];
                    for (i, m) in list.into_iter().enumerate() {
                        out.push(mode_2d(
                            m,
                            &format!("initial.modes[{i}]"),
                            domain,
                            &field_ok,
                        )?);
                    }
                    return Ok((Initial::Steady, Some(out)));
                }
                let n_grid = domain.nx();
                let mut out = vec![];
                for (i, m) in list.into_iter().enumerate() {
                    let key = |k: &str| format!("initial.modes[{i}].{k}");
                    let field = required(&key("field"), m.field)?;
                    field_ok(key("field"), &field)?;
                    let n = match required(&key("n"), m.n)? {
                        Value::Integer(n) => count(&key("n"), n)?,
                        other => {
                            return Err(SceneError::invalid(
                                key("n"),
                                format!("expected an integer (a mode number), found {other}"),
                            ))
                        }
                    };
                    if n >= n_grid / 2 {
                        return Err(SceneError::invalid(
                            key("n"),
                            format!("{n}: must be < domain.n/2 = {}", n_grid / 2),
                        ));
                    }
                    out.push(ModeSpec {
                        field,
                        n,
                        amp: req_f64(&key("amp"), m.amp)?,
                        phase: finite(&key("phase"), m.phase)?.unwrap_or(0.0),
                    });
                }
                Initial::Modes(out)
            }
            "tanh_domain" => {
                let width = finite("initial.width", r.width)?.unwrap_or(10.0);
                if width <= 0.0 {
                    return Err(SceneError::invalid(
                        "initial.width",
                        format!("{width}: must be > 0"),
                    ));
                }
                let front = finite("initial.front", r.front)?.unwrap_or(1.0);
                if front <= 0.0 {
                    return Err(SceneError::invalid(
                        "initial.front",
                        format!("{front}: must be > 0"),
                    ));
                }
                Initial::TanhDomain {
                    width,
                    center: finite("initial.center", r.center)?,
                    amp: finite("initial.amp", r.amp)?.unwrap_or(1.0),
                    front,
                }
            }
            "file" => Initial::File {
                path: required("initial.path", r.path)?,
                index: r.index.unwrap_or(-1),
            },
            other => {
                return Err(SceneError::invalid(
                    "initial.kind",
                    format!(
                        "\"{other}\": unknown initial condition (known: {}){}",
                        KINDS.join(", "),
                        crate::did_you_mean(other, KINDS)
                    ),
                ))
            }
        };
        Ok((initial, None))
    }
}

/// One 2D mode `{ field, n = [n_x, n_y], amp, phase }` below both Nyquist modes.
fn mode_2d(
    m: RawMode,
    key: &str,
    domain: &Domain,
    field_ok: &dyn Fn(String, &str) -> Result<(), SceneError>,
) -> Result<Mode2d, SceneError> {
    let k = |s: &str| format!("{key}.{s}");
    let field = required(&k("field"), m.field)?;
    field_ok(k("field"), &field)?;
    let n = required(&k("n"), m.n)?;
    let bad = || SceneError::invalid(k("n"), format!("{n}: expected [n_x, n_y] (two integers)"));
    let (a, b) = match n.as_array().map(Vec::as_slice) {
        Some([Value::Integer(a), Value::Integer(b)]) => (*a, *b),
        _ => return Err(bad()),
    };
    let counts = domain.counts();
    for (m, g, axis) in [(a, counts[0], "nx"), (b, counts[1], "ny")] {
        if m.unsigned_abs() >= (g / 2) as u64 {
            return Err(SceneError::invalid(
                k("n"),
                format!(
                    "{n}: |{m}| must be < domain.{axis}/2 = {} (a higher mode is aliased onto the grid)",
                    g / 2
                ),
            ));
        }
    }
    Ok(Mode2d {
        field,
        n: (a, b),
        amp: req_f64(&k("amp"), m.amp)?,
        phase: finite(&k("phase"), m.phase)?.unwrap_or(0.0),
    })
}

/// SplitMix64 (Steele, Lea & Flood 2014): tiny, seedable, and stable across versions, so a
/// seed reproduces the same noise forever.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f64 {
        2.0 * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// Grid values of the initial fields (steady state plus perturbation), field-major.
/// `Initial::File` is resolved by the caller (it needs the HDF5 reader) and returns `None`.
pub fn initial_fields(
    initial: &Initial,
    names: &[&str],
    steady: &[f64],
    x: &[f64],
    l: f64,
) -> Option<Vec<Vec<f64>>> {
    let n = x.len();
    let mut f: Vec<Vec<f64>> = steady.iter().map(|&v| vec![v; n]).collect();
    let idx = |name: &str| names.iter().position(|&m| m == name);
    match initial {
        Initial::Steady => {}
        Initial::Noise { amp, fields, seed } => {
            let mut rng = SplitMix64(*seed);
            for name in fields {
                if let Some(i) = idx(name) {
                    for v in f[i].iter_mut() {
                        *v += amp * rng.symmetric();
                    }
                }
            }
        }
        Initial::Modes(modes) => {
            for m in modes {
                if let Some(i) = idx(&m.field) {
                    let q = 2.0 * std::f64::consts::PI * m.n as f64 / l;
                    for (v, &xj) in f[i].iter_mut().zip(x) {
                        *v += m.amp * (q * xj + m.phase).cos();
                    }
                }
            }
        }
        Initial::TanhDomain {
            width,
            center,
            amp,
            front,
        } => {
            let c = center.unwrap_or(l / 2.0);
            let (ie, ip) = (idx("eps"), idx("phi"));
            for (j, &xj) in x.iter().enumerate() {
                let xp = xj - c;
                let phi = amp
                    * (((xp + width) / front).tanh()
                        - ((xp - width) / front).tanh()
                        - (width / front).tanh());
                if let Some(ip) = ip {
                    f[ip][j] += phi;
                }
                if let Some(ie) = ie {
                    f[ie][j] -= phi;
                }
            }
        }
        Initial::File { .. } => return None,
    }
    // ε = ∂x u with u periodic (or pinned at both walls) has zero mean: remove any mean a
    // profile such as ε = −φ brings (docs/model.md: ∫ε = 0 always)
    if let Some(ie) = idx("eps") {
        let mean = f[ie].iter().sum::<f64>() / n.max(1) as f64;
        for v in f[ie].iter_mut() {
            *v -= mean;
        }
    }
    Some(f)
}

impl Initial {
    /// The deterministic S1 initial condition of the core issue and the blow-up study:
    /// φ modes n = 3, 5, 2 with amplitudes 0.05, 0.03, 0.02 and phases 0, −1.2708, 1.0.
    pub fn s1_deterministic_modes() -> Self {
        let m = |n, amp, phase| ModeSpec {
            field: "phi".into(),
            n,
            amp,
            phase,
        };
        Initial::Modes(vec![
            m(3, 0.05, 0.0),
            m(5, 0.03, -1.2707963267948966),
            m(2, 0.02, 1.0),
        ])
    }

    /// Grid values of this initial condition on `n` points of [0, L) for `model`
    /// (`None` for `Initial::File`, which needs the HDF5 reader).
    pub fn fields_on_grid(
        &self,
        model: &dyn stresslet_model::Model,
        n: usize,
        l: f64,
    ) -> Option<Vec<Vec<f64>>> {
        let x: Vec<f64> = (0..n).map(|j| j as f64 * l / n as f64).collect();
        initial_fields(self, model.field_names(), &model.steady_state(), &x, l)
    }
}
