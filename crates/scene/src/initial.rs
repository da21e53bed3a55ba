//! Initial conditions: the homogeneous steady state plus a perturbation.

use crate::raw::{count, finite, req_f64, required, RawInitial, RawMode};
use crate::{Mode2d, SceneError};
use stresslet_model::{Domain, Grid};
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
    /// `kind = "noise"`: band-limited noise defined in Fourier space, the same function of
    /// position on every grid that resolves it. Each mode up to `n_modes` (per axis) gets a
    /// Gaussian random amplitude and phase drawn from a stream keyed by the seed, the field's
    /// name and the mode number alone; the sum is scaled to the RMS `amp/√3` (that of the
    /// per-point uniform draw of the same `amp`). Periodic axes use `e^{2πi m x/L}`, a line with
    /// walls the no-flux cosines `cos(π m x/L)`.
    Noise {
        /// amplitude (RMS amp/√3)
        amp: f64,
        /// fields perturbed
        fields: Vec<String>,
        /// RNG seed
        seed: u64,
        /// the largest mode index drawn per axis
        n_modes: usize,
    },
    /// `kind = "grid_noise"`: uniform white noise in [−amp, amp] at each grid point (SplitMix64
    /// seeded by `seed`) on the listed `fields`. A different field on every grid: kept so that
    /// earlier results can be reproduced.
    GridNoise {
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
        const KINDS: &[&str] = &[
            "steady",
            "noise",
            "grid_noise",
            "modes",
            "tanh_domain",
            "file",
        ];
        let own: &[&str] = match kind.as_str() {
            "noise" => &["amp", "fields", "seed", "n_modes"],
            "grid_noise" => &["amp", "fields", "seed"],
            "modes" => &["modes"],
            "tanh_domain" => &["width", "center", "amp", "front"],
            "file" => &["path", "index"],
            _ => &[],
        };
        let given = [
            ("amp", r.amp.is_some()),
            ("fields", r.fields.is_some()),
            ("seed", r.seed.is_some()),
            ("n_modes", r.n_modes.is_some()),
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
        let plane = domain.dim() >= 2;
        let initial = match kind.as_str() {
            "steady" => Initial::Steady,
            "noise" | "grid_noise" => {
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
                if kind == "grid_noise" {
                    Initial::GridNoise {
                        amp,
                        fields: list,
                        seed,
                    }
                } else {
                    Initial::Noise {
                        amp,
                        fields: list,
                        seed,
                        n_modes: noise_modes(r.n_modes, domain, notes)?,
                    }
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

/// One 2D or 3D mode `{ field, n = [n_x, n_y(, n_z)], amp, phase }` below every Nyquist mode.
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
    let counts = domain.counts();
    let (want, what) = if counts.len() == 3 {
        ("[n_x, n_y, n_z]", "three integers")
    } else {
        ("[n_x, n_y]", "two integers")
    };
    let bad = || SceneError::invalid(k("n"), format!("{n}: expected {want} ({what})"));
    let idx: Vec<i64> = match n.as_array() {
        Some(a) if a.len() == counts.len() => a
            .iter()
            .map(|v| v.as_integer().ok_or_else(bad))
            .collect::<Result<_, _>>()?,
        _ => return Err(bad()),
    };
    for ((&m, &g), axis) in idx.iter().zip(&counts).zip(["nx", "ny", "nz"]) {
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
        n: idx,
        amp: req_f64(&k("amp"), m.amp)?,
        phase: finite(&k("phase"), m.phase)?.unwrap_or(0.0),
    })
}

/// The default cutoff of band-limited noise: a fixed mode index, so the same scene on any
/// grid starts from the same field (grids too coarse for it get the largest cutoff they
/// resolve, with a note).
pub const NOISE_MODES: usize = 16;

/// `initial.n_modes`: at least 1, and below half the points of every axis (a higher mode is
/// not represented on the grid).
fn noise_modes(
    given: Option<i64>,
    domain: &Domain,
    notes: &mut Vec<String>,
) -> Result<usize, SceneError> {
    let n_min = domain.counts().into_iter().min().unwrap_or(0);
    let limit = (n_min / 2).saturating_sub(1);
    let axis = match domain.dim() {
        3 => "the smallest of domain.nx, domain.ny, domain.nz",
        2 => "the smaller of domain.nx, domain.ny",
        _ => "domain.n",
    };
    match given {
        Some(m) => {
            let m = count("initial.n_modes", m)?;
            if m == 0 || m > limit {
                return Err(SceneError::invalid(
                    "initial.n_modes",
                    format!("{m}: must be in 1..={limit} (below half of {axis} = {n_min})"),
                ));
            }
            Ok(m)
        }
        None if limit >= NOISE_MODES => Ok(NOISE_MODES),
        None => {
            let m = (n_min / 4).max(1);
            notes.push(format!(
                "initial.n_modes defaults to {NOISE_MODES}, which {axis} = {n_min} does not resolve: this grid draws modes up to {m}, a different field from finer grids (set initial.n_modes to compare resolutions)"
            ));
            Ok(m)
        }
    }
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

/// The stream of mode `(mx, my, mz)` of field `name`: a SplitMix64 seeded by the seed, the
/// field and the mode alone, so a mode's draw never depends on the grid or on the cutoff
/// (a box's modes with mz = 0 draw what the plane's (mx, my) draw).
fn mode_stream(seed: u64, name: &str, mx: i64, my: i64, mz: i64) -> SplitMix64 {
    // FNV-1a of the name: stable across versions, unlike the standard library's hasher
    let fnv = name.bytes().fold(0xCBF2_9CE4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3)
    });
    let mut key = seed;
    for part in [fnv, mx as u64, my as u64] {
        key = SplitMix64(key ^ part).next_u64();
    }
    if mz != 0 {
        key = SplitMix64(key ^ mz as u64).next_u64();
    }
    SplitMix64(key)
}

/// A complex Gaussian of unit variance per part (Box–Muller): a random amplitude and phase.
fn gaussian_pair(rng: &mut SplitMix64) -> (f64, f64) {
    let u1 = 0.5 * (1.0 - rng.symmetric()); // (0, 1]
    let u2 = 0.5 * (1.0 + rng.symmetric());
    let r = (-2.0 * u1.ln()).sqrt();
    let th = 2.0 * std::f64::consts::PI * u2;
    (r * th.cos(), r * th.sin())
}

/// Band-limited noise of field `name` at the points of `grid` (see [`Initial::Noise`]).
pub fn band_limited_noise(
    grid: &Grid,
    name: &str,
    amp: f64,
    seed: u64,
    n_modes: usize,
) -> Vec<f64> {
    use num_complex::Complex64 as C;
    let two_pi = 2.0 * std::f64::consts::PI;
    let m_max = n_modes as i64;
    let target = amp / 3f64.sqrt();
    match *grid.domain() {
        Domain::Line {
            length, boundary, ..
        } => {
            let x = grid.axis(0);
            let walls = boundary == stresslet_model::Boundary::Walls;
            let coef: Vec<(f64, f64)> = (1..=m_max)
                .map(|m| gaussian_pair(&mut mode_stream(seed, name, m, 0, 0)))
                .collect();
            let (mut u, rms2): (Vec<f64>, f64) = if walls {
                // no-flux cosines cos(π m x/L), amplitude the real part
                let u = x
                    .iter()
                    .map(|&xj| {
                        coef.iter()
                            .enumerate()
                            .map(|(i, c)| {
                                c.0 * (std::f64::consts::PI * (i + 1) as f64 * xj / length).cos()
                            })
                            .sum()
                    })
                    .collect();
                (u, coef.iter().map(|c| 0.5 * c.0 * c.0).sum())
            } else {
                let u = x
                    .iter()
                    .map(|&xj| {
                        coef.iter()
                            .enumerate()
                            .map(|(i, c)| {
                                let e = C::from_polar(1.0, two_pi * (i + 1) as f64 * xj / length);
                                2.0 * (C::new(c.0, c.1) * e).re
                            })
                            .sum()
                    })
                    .collect();
                (u, coef.iter().map(|c| 2.0 * (c.0 * c.0 + c.1 * c.1)).sum())
            };
            let scale = if rms2 > 0.0 {
                target / rms2.sqrt()
            } else {
                0.0
            };
            u.iter_mut().for_each(|v| *v *= scale);
            u
        }
        Domain::Plane { lx, ly, .. } => {
            let (xs, ys) = (grid.axis(0), grid.axis(1));
            // modes of the upper half plane: my > 0, or my = 0 and mx > 0
            let width = (2 * m_max + 1) as usize;
            let mut rms2 = 0.0;
            let mut c = vec![C::new(0.0, 0.0); width * (n_modes + 1)];
            for my in 0..=m_max {
                for mx in -m_max..=m_max {
                    if my == 0 && mx <= 0 {
                        continue;
                    }
                    let (a, b) = gaussian_pair(&mut mode_stream(seed, name, mx, my, 0));
                    c[my as usize * width + (mx + m_max) as usize] = C::new(a, b);
                    rms2 += 2.0 * (a * a + b * b);
                }
            }
            let scale = if rms2 > 0.0 {
                target / rms2.sqrt()
            } else {
                0.0
            };
            // row functions r_my(x) = Σ_mx c e^{i kx x}, then u = Σ_my 2 Re(r_my(x) e^{i ky y})
            let mut rows = vec![C::new(0.0, 0.0); (n_modes + 1) * xs.len()];
            for (j, &x) in xs.iter().enumerate() {
                let ex: Vec<C> = (-m_max..=m_max)
                    .map(|mx| C::from_polar(1.0, two_pi * mx as f64 * x / lx))
                    .collect();
                for my in 0..=n_modes {
                    rows[my * xs.len() + j] =
                        (0..width).map(|i| c[my * width + i] * ex[i]).sum::<C>();
                }
            }
            let mut u = Vec::with_capacity(xs.len() * ys.len());
            for &y in ys {
                let ey: Vec<C> = (0..=m_max)
                    .map(|my| C::from_polar(1.0, two_pi * my as f64 * y / ly))
                    .collect();
                for j in 0..xs.len() {
                    let v: f64 = (0..=n_modes)
                        .map(|my| (rows[my * xs.len() + j] * ey[my]).re)
                        .sum();
                    u.push(2.0 * scale * v);
                }
            }
            u
        }
        Domain::Box { lx, ly, lz, .. } => {
            let (xs, ys, zs) = (grid.axis(0), grid.axis(1), grid.axis(2));
            // modes of the upper half space: mz > 0; mz = 0 and my > 0; or mz = my = 0, mx > 0
            let w = (2 * m_max + 1) as usize;
            let at = |mx: i64, my: i64, mz: i64| {
                (mz as usize * w + (my + m_max) as usize) * w + (mx + m_max) as usize
            };
            let mut rms2 = 0.0;
            let mut c = vec![C::new(0.0, 0.0); w * w * (n_modes + 1)];
            for mz in 0..=m_max {
                for my in -m_max..=m_max {
                    for mx in -m_max..=m_max {
                        if mz == 0 && (my < 0 || (my == 0 && mx <= 0)) {
                            continue;
                        }
                        let (a, b) = gaussian_pair(&mut mode_stream(seed, name, mx, my, mz));
                        c[at(mx, my, mz)] = C::new(a, b);
                        rms2 += 2.0 * (a * a + b * b);
                    }
                }
            }
            let scale = if rms2 > 0.0 {
                target / rms2.sqrt()
            } else {
                0.0
            };
            let phases = |axis: &[f64], l: f64, lo: i64| -> Vec<Vec<C>> {
                axis.iter()
                    .map(|&p| {
                        (lo..=m_max)
                            .map(|m| C::from_polar(1.0, two_pi * m as f64 * p / l))
                            .collect()
                    })
                    .collect()
            };
            let (ex, ey, ez) = (
                phases(xs, lx, -m_max),
                phases(ys, ly, -m_max),
                phases(zs, lz, 0),
            );
            let (nx, ny) = (xs.len(), ys.len());
            // r[mz][my](x) = Σ_mx c e^{i kx x}, then p[mz](x, y) = Σ_my r e^{i ky y}, then
            // u = Σ_mz 2 Re(p e^{i kz z}): three passes, each linear in the grid
            let mut rows = vec![C::new(0.0, 0.0); (n_modes + 1) * w * nx];
            for (q, row) in rows.chunks_mut(nx).enumerate() {
                let cq = &c[q * w..(q + 1) * w];
                for (v, e) in row.iter_mut().zip(&ex) {
                    *v = cq.iter().zip(e).map(|(a, b)| a * b).sum();
                }
            }
            let mut planes = vec![C::new(0.0, 0.0); (n_modes + 1) * ny * nx];
            for mz in 0..=n_modes {
                for (j, e) in ey.iter().enumerate() {
                    for i in 0..nx {
                        planes[(mz * ny + j) * nx + i] =
                            (0..w).map(|my| rows[(mz * w + my) * nx + i] * e[my]).sum();
                    }
                }
            }
            let mut u = Vec::with_capacity(grid.len());
            for e in &ez {
                for q in 0..ny * nx {
                    let v: f64 = (0..=n_modes)
                        .map(|mz| (planes[mz * ny * nx + q] * e[mz]).re)
                        .sum();
                    u.push(2.0 * scale * v);
                }
            }
            u
        }
        // a shape this version does not know: no perturbation
        _ => vec![0.0; grid.len()],
    }
}

/// Grid values of the initial fields (steady state plus perturbation), field-major, at the
/// points of `grid` (a line's profiles depend on x alone on a plane).
/// `Initial::File` is resolved by the caller (it needs the HDF5 reader) and returns `None`.
pub fn initial_fields(
    initial: &Initial,
    names: &[&str],
    steady: &[f64],
    grid: &Grid,
) -> Option<Vec<Vec<f64>>> {
    let x = grid.x();
    let l = grid.domain().x_length();
    let n = x.len();
    let mut f: Vec<Vec<f64>> = steady.iter().map(|&v| vec![v; n]).collect();
    let idx = |name: &str| names.iter().position(|&m| m == name);
    match initial {
        Initial::Steady => {}
        Initial::Noise {
            amp,
            fields,
            seed,
            n_modes,
        } => {
            for name in fields {
                if let Some(i) = idx(name) {
                    let d = band_limited_noise(grid, name, *amp, *seed, *n_modes);
                    f[i].iter_mut().zip(d).for_each(|(v, d)| *v += d);
                }
            }
        }
        Initial::GridNoise { amp, fields, seed } => {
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

    /// Grid values of this initial condition on the nodes `j L/n` of a periodic line for
    /// `model` (`None` for `Initial::File`, which needs the HDF5 reader).
    pub fn fields_on_grid(
        &self,
        model: &dyn stresslet_model::Model,
        n: usize,
        l: f64,
    ) -> Option<Vec<Vec<f64>>> {
        let grid = Grid::nodes(Domain::periodic_line(l, n));
        initial_fields(self, model.field_names(), &model.steady_state(), &grid)
    }
}

#[cfg(test)]
mod noise_tests {
    use super::*;

    /// Values of `grid`'s field at the points of a coarse grid that the fine grid also has
    /// (every `step`-th point along each axis).
    fn on_coarse(u: &[f64], counts: &[usize], step: usize) -> Vec<f64> {
        let nx = counts[0];
        let ny = counts.get(1).copied().unwrap_or(1);
        let mut out = vec![];
        for i in (0..ny).step_by(if counts.len() > 1 { step } else { 1 }) {
            for j in (0..nx).step_by(step) {
                out.push(u[i * nx + j]);
            }
        }
        out
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    }

    fn rms(u: &[f64]) -> f64 {
        (u.iter().map(|v| v * v).sum::<f64>() / u.len() as f64).sqrt()
    }

    #[test]
    fn band_limited_noise_is_one_function_on_every_periodic_grid() {
        for (seed, m) in [(1u64, 16usize), (7, 5)] {
            let at = |n: usize| {
                band_limited_noise(
                    &Grid::nodes(Domain::periodic_line(35.0, n)),
                    "phi",
                    0.2,
                    seed,
                    m,
                )
            };
            let (a, b, c) = (at(128), at(256), at(1024));
            assert!(max_diff(&a, &on_coarse(&b, &[256], 2)) < 1e-12);
            assert!(max_diff(&a, &on_coarse(&c, &[1024], 8)) < 1e-12);
            // the discrete RMS of a band-limited field is its continuous RMS: amp/√3
            for u in [&a, &b, &c] {
                assert!((rms(u) - 0.2 / 3f64.sqrt()).abs() < 1e-13, "{}", rms(u));
                assert!(u.iter().sum::<f64>().abs() < 1e-11 * u.len() as f64);
            }
        }
    }

    #[test]
    fn band_limited_noise_with_walls_is_one_function_and_has_no_flux() {
        // cell centres (j + ½) L/n of a coarse grid are not fine centres: evaluate the
        // coarse grid's field on the fine grid's own points and compare pointwise through
        // the series itself at shared points x = (j + ½) L/n_c on a grid with offset
        let l = 20.0;
        let centres = |n: usize| {
            let dx = l / n as f64;
            Grid::new(
                Domain::line(l, n, true),
                vec![(0..n).map(|j| (j as f64 + 0.5) * dx).collect()],
            )
        };
        let a = band_limited_noise(&centres(128), "rho", 0.3, 3, 16);
        // the fine grid at 3× the points shares the coarse centres: (3j + 1 + ½) L/(3n)
        let c = band_limited_noise(&centres(384), "rho", 0.3, 3, 16);
        let shared: Vec<f64> = (0..128).map(|j| c[3 * j + 1]).collect();
        assert!(max_diff(&a, &shared) < 1e-12);
        assert!((rms(&a) - 0.3 / 3f64.sqrt()).abs() < 1e-13);
        // a cosine series: even about both walls, u(−x) = u(x) and u(L + x) = u(L − x), so
        // its slope (the flux of a density) vanishes at the walls
        let xs = [0.3, 1.7, 4.1];
        let pts: Vec<f64> = xs.iter().flat_map(|&x| [x, -x, l - x, l + x]).collect();
        let g = Grid::new(Domain::line(l, pts.len(), true), vec![pts]);
        let e = band_limited_noise(&g, "rho", 0.3, 3, 16);
        for q in e.chunks(4) {
            assert!(
                (q[0] - q[1]).abs() < 1e-13 && (q[2] - q[3]).abs() < 1e-13,
                "{q:?}"
            );
        }
    }

    #[test]
    fn band_limited_noise_is_one_function_on_every_plane_grid() {
        let at = |nx: usize, ny: usize| {
            band_limited_noise(
                &Grid::nodes(Domain::Plane {
                    lx: 35.0,
                    ly: 20.0,
                    nx,
                    ny,
                }),
                "phi",
                0.2,
                11,
                16,
            )
        };
        let a = at(128, 128);
        let b = at(256, 256);
        let c = at(1024, 1024);
        assert!(max_diff(&a, &on_coarse(&b, &[256, 256], 2)) < 1e-12);
        assert!(max_diff(&a, &on_coarse(&c, &[1024, 1024], 8)) < 1e-12);
        for u in [&a, &b] {
            assert!((rms(u) - 0.2 / 3f64.sqrt()).abs() < 1e-13, "{}", rms(u));
        }
        // band limited: the field has no energy beyond mode 16 along x (one row's DFT)
        let row: Vec<f64> = a[..128].to_vec();
        for m in 17..64 {
            let (mut re, mut im) = (0.0, 0.0);
            for (j, v) in row.iter().enumerate() {
                let th = 2.0 * std::f64::consts::PI * (m * j) as f64 / 128.0;
                re += v * th.cos();
                im += v * th.sin();
            }
            assert!(re.hypot(im) < 1e-12, "mode {m}: {}", re.hypot(im));
        }
    }

    #[test]
    fn band_limited_noise_is_one_function_on_every_box_grid() {
        let at = |nx: usize, ny: usize, nz: usize| {
            let d = Domain::Box {
                lx: 12.0,
                ly: 9.0,
                lz: 15.0,
                nx,
                ny,
                nz,
            };
            band_limited_noise(&Grid::nodes(d), "phi", 0.2, 4, 5)
        };
        let (a, b) = (at(12, 16, 14), at(24, 32, 28));
        // the fine grid's every other point along each axis, z slowest
        let mut shared = vec![];
        for k in (0..28).step_by(2) {
            for j in (0..32).step_by(2) {
                for i in (0..24).step_by(2) {
                    shared.push(b[(k * 32 + j) * 24 + i]);
                }
            }
        }
        assert!(max_diff(&a, &shared) < 1e-12, "{}", max_diff(&a, &shared));
        for u in [&a, &b] {
            assert!((rms(u) - 0.2 / 3f64.sqrt()).abs() < 1e-13, "{}", rms(u));
            assert!(u.iter().sum::<f64>().abs() < 1e-11 * u.len() as f64);
        }
        // a z-independent projection: the mean over z of the box's draw is the plane's draw
        // of the modes with mz = 0, which the plane draws as well (same streams), up to scale
        let plane = band_limited_noise(
            &Grid::nodes(Domain::Plane {
                lx: 12.0,
                ly: 9.0,
                nx: 12,
                ny: 16,
            }),
            "phi",
            1.0,
            4,
            5,
        );
        let mean_z: Vec<f64> = (0..12 * 16)
            .map(|q| (0..14).map(|k| a[k * 192 + q]).sum::<f64>() / 14.0)
            .collect();
        let ratio = mean_z[3] / plane[3];
        assert!(
            max_diff(
                &mean_z,
                &plane.iter().map(|v| v * ratio).collect::<Vec<_>>()
            ) < 1e-12
        );
        assert!(ratio > 0.0 && ratio < 0.2);
    }

    #[test]
    fn a_mode_draw_depends_on_the_seed_field_and_mode_only() {
        let g = Grid::nodes(Domain::periodic_line(10.0, 64));
        let u = band_limited_noise(&g, "phi", 1.0, 5, 4);
        assert_ne!(u, band_limited_noise(&g, "phi", 1.0, 6, 4));
        assert_ne!(u, band_limited_noise(&g, "rho", 1.0, 5, 4));
        // raising the cutoff adds modes and keeps the old ones: the projection of the wider
        // draw onto modes 1..=4 is the narrower draw (up to the RMS scale)
        let w = band_limited_noise(&g, "phi", 1.0, 5, 8);
        let project = |v: &[f64]| -> Vec<f64> {
            (1..=4)
                .flat_map(|m| {
                    let (mut re, mut im) = (0.0, 0.0);
                    for (j, x) in v.iter().enumerate() {
                        let th = 2.0 * std::f64::consts::PI * (m * j) as f64 / 64.0;
                        re += x * th.cos();
                        im += x * th.sin();
                    }
                    [re, im]
                })
                .collect()
        };
        let (pu, pw) = (project(&u), project(&w));
        let ratio = pw[0] / pu[0];
        for (a, b) in pu.iter().zip(&pw) {
            assert!((b - ratio * a).abs() < 1e-12 * a.abs().max(1.0), "{a} {b}");
        }
    }
}
