//! # stresslet-blowup
//!
//! Finite-time singularities (paper Fig. 2b,c; SI Sec. 7): a density peak diverges as
//! `u_max ≈ A (t0 − t)^(−p)` at `x0` while its width shrinks as `(t0 − t)^r`. This crate
//!
//! - tracks the peak of a field after every accepted step ([`Detector`], an
//!   [`Observer`](stresslet_model::Observer) any stepper's run loop drives): value, position,
//!   width (FWHM above the mean), the spectral tail where the stepper has one; on a plane
//!   and in a box the position in every axis and the principal widths ([`box3`] in 3D);
//! - estimates `t0`, `x0`, `p`, `r` online with uncertainties ([`estimate()`]), never assuming
//!   `p = 1/3`, and checks `t0` by the linear extrapolation of `u_max^(−1/p)`;
//! - stops the run (`status = "blowup"`) by configurable policies ([`BlowupConfig`]) before
//!   the numbers turn to garbage, after asking for a denser output cadence on the approach;
//! - re-analyses a finished run: the same estimate plus the self-similar collapse
//!   `u (t0 − t)^p` against `ξ = (x − x0)/(t0 − t)^r` ([`collapse`]);
//! - labels the concentrated structures of a 3D snapshot as sheets, lines or punctae
//!   ([`box3::structures`]).

pub mod box3;
mod detector;
pub mod estimate;
pub mod fit;
pub mod profile;

pub use detector::{Detector, Fit};
pub use estimate::{estimate, estimate_box, estimate_plane, Estimate, Sample};

/// Detector settings: the scene's `[blowup]` section.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BlowupConfig {
    /// `enabled` (default true): track and stop.
    pub enabled: bool,
    /// `field`: the field whose peak is tracked (default: the last density, φ for mixtures).
    pub field: Option<String>,
    /// `min_cells` (default 4): stop when the peak's FWHM spans fewer grid cells.
    pub min_cells: f64,
    /// `max_tail` (default 1e-6): stop when this fraction of the field's spectral energy is in
    /// the top third of the modes (spectral steppers): with status `blowup` while a singularity
    /// is suspected, otherwise `diverged` ("lost resolution"), once the field had been resolved.
    pub max_tail: f64,
    /// `max_value` (default none): stop when the peak exceeds this value.
    pub max_value: Option<f64>,
    /// `t0_margin` (default none): stop when the estimated `t0 − t` is below this.
    pub t0_margin: Option<f64>,
    /// `window` (default 10): the fit uses the last factor-`window` rise of the peak.
    pub window: f64,
    /// `min_growth` (default 3): a blow-up is suspected only once the peak has grown this much
    /// within the window, the fitted `t0` lies within one window span ahead, and the fitted
    /// exponent is positive and known to better than half its value.
    pub min_growth: f64,
    /// `cadence` (default 0.08): while a blow-up is suspected, the next snapshot comes after
    /// this fraction of the estimated `t0 − t` (≈ 28 snapshots per decade of `t0 − t`).
    pub cadence: f64,
}

impl Default for BlowupConfig {
    fn default() -> Self {
        BlowupConfig {
            enabled: true,
            field: None,
            min_cells: 4.0,
            max_tail: 1e-6,
            max_value: None,
            t0_margin: None,
            window: 10.0,
            min_growth: 3.0,
            cadence: 0.08,
        }
    }
}

/// The self-similar collapse of snapshots: `(u − ū)(t0 − t)^p` against
/// `ξ = (x − x0)/(t0 − t)^r` (ū the snapshot's mean).
pub struct Collapse {
    /// snapshot times used
    pub t: Vec<f64>,
    /// ξ per snapshot (sorted ascending)
    pub xi: Vec<Vec<f64>>,
    /// rescaled field per snapshot
    pub scaled: Vec<Vec<f64>>,
}

/// Rescales the snapshots `fields[k]` at times `t[k]` (only those with `t < t0` in
/// `t_from..`) by the estimate; positions are wrapped around `x0` when `period` is given.
pub fn collapse(
    e: &Estimate,
    t: &[f64],
    x: &[f64],
    fields: &[Vec<f64>],
    t_from: f64,
    period: Option<f64>,
) -> Collapse {
    let xs = vec![x; t.len()];
    collapse_on_nodes(e, t, &xs, fields, t_from, period, false)
}

/// [`collapse`] of snapshots each on its own points `xs[k]` (a moving mesh's nodes, with
/// `moving`: the mean is then the profile's integral over the line, not the nodes' average,
/// which the nodes gathered in the collapse would bias).
pub fn collapse_on_nodes(
    e: &Estimate,
    t: &[f64],
    xs: &[&[f64]],
    fields: &[Vec<f64>],
    t_from: f64,
    period: Option<f64>,
    moving: bool,
) -> Collapse {
    let mut out = Collapse {
        t: vec![],
        xi: vec![],
        scaled: vec![],
    };
    let r = if e.r.is_finite() { e.r } else { 0.0 };
    for (k, &tk) in t.iter().enumerate() {
        if tk < t_from || tk >= e.t0 {
            continue;
        }
        let tau = e.t0 - tk;
        let x = xs[k];
        let nodes_mean = moving
            .then(|| profile::peak_on_nodes(&fields[k], x, period).map(|p| p.mean))
            .flatten();
        let mean = nodes_mean
            .unwrap_or_else(|| fields[k].iter().sum::<f64>() / fields[k].len().max(1) as f64);
        let mut pts: Vec<(f64, f64)> = x
            .iter()
            .zip(&fields[k])
            .map(|(&xj, &u)| {
                let mut d = xj - e.x0;
                if let Some(l) = period {
                    d = (d + 0.5 * l).rem_euclid(l) - 0.5 * l;
                }
                (d / tau.powf(r), (u - mean) * tau.powf(e.p))
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        out.t.push(tk);
        out.xi.push(pts.iter().map(|p| p.0).collect());
        out.scaled.push(pts.iter().map(|p| p.1).collect());
    }
    out
}
