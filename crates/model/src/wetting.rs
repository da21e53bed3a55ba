//! Model M4: the M1 mixture in a closed box with a wetting substrate at x = 0 (docs/model.md "M4";
//! SI Sec. 9; movies S8, S9).

use crate::mixture::{Mixture, MixtureParams};
use crate::model::{Mat3, Model, RateViolation};
use crate::ModelError;

/// Parameters of M4: those of M1 plus the wall.
#[derive(Debug, Clone, PartialEq)]
pub struct WettingParams {
    /// the bulk mixture
    pub mixture: MixtureParams,
    /// the species that binds preferentially near the wall: 1 or 2
    pub wetting: u8,
    /// depth of the Lennard-Jones wall potential (in units of kT): binding is `e^eps_w`-fold
    /// enhanced at contact
    pub eps_w: f64,
    /// range of the wall potential
    pub x_w: f64,
    /// box length L (the wall is at x = 0; x = L is a neutral closed wall)
    pub l: f64,
}

/// M4: binding of the wetting species `s` is `k^b_s0 w(x)` with the Boltzmann weight
/// `w(x) = exp(−V(x))`, `V = −eps_w (2 s6 − s6²)`, `s6 = (x_w/(x + x_w))^6`.
///
/// Sources: `ρ: (1 − (C/A)ε)(1 + p(x)) − …`, `φ: (1 − (C/A)ε)(kb_rel ± p(x)) − …` with
/// `p = f_s (w − 1)` and `f_s = k^b_s0/(k^b_10 + k^b_20) = (1 ± kb_rel)/2` (+ for species 1).
/// Positions `x > L` are mirror images (the spectral stepper's doubled box): the distance to
/// the wetting wall is `min(x, 2L − x)`.
#[derive(Debug, Clone)]
pub struct Wetting {
    m: Mixture,
    sign: f64,
    f_s: f64,
    eps_w: f64,
    x_w: f64,
    l: f64,
}

impl Wetting {
    /// Validates the parameters.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the parameter (those of M1, `wetting` not 1 or 2,
    /// `eps_w` non-finite, `x_w <= 0`).
    pub fn new(p: WettingParams) -> Result<Self, ModelError> {
        let m = Mixture::new(p.mixture.clone())?;
        let bad = |key, value, constraint| {
            Err(ModelError::Invalid {
                key,
                value,
                constraint,
            })
        };
        if p.wetting != 1 && p.wetting != 2 {
            return bad(
                "wetting",
                f64::from(p.wetting),
                "must be 1 or 2 (the wetting species)",
            );
        }
        if !p.eps_w.is_finite() {
            return bad("eps_w", p.eps_w, "must be finite");
        }
        if !(p.x_w.is_finite() && p.x_w > 0.0) {
            return bad("x_w", p.x_w, "must be > 0");
        }
        let sign = if p.wetting == 1 { 1.0 } else { -1.0 };
        let kb = p.mixture.kb_rel;
        Ok(Wetting {
            m,
            sign,
            f_s: 0.5 * (1.0 + sign * kb),
            eps_w: p.eps_w,
            x_w: p.x_w,
            l: p.l,
        })
    }

    /// The Boltzmann weight `w(x)` of the wall potential (x measured from the wetting wall;
    /// mirror images beyond L fold back).
    pub fn weight(&self, x: f64) -> f64 {
        let two_l = 2.0 * self.l;
        let xm = x.rem_euclid(two_l);
        let d = if xm > self.l { two_l - xm } else { xm };
        let s6 = (self.x_w / (d + self.x_w)).powi(6);
        (self.eps_w * (2.0 * s6 - s6 * s6)).exp()
    }

    /// `p(x) = f_s (w(x) − 1)`.
    pub fn enhancement(&self, x: f64) -> f64 {
        self.f_s * (self.weight(x) - 1.0)
    }
}

impl Model for Wetting {
    fn name(&self) -> &'static str {
        "wetting"
    }
    fn field_names(&self) -> &'static [&'static str] {
        self.m.field_names()
    }
    fn has_strain(&self) -> bool {
        true
    }
    fn eta(&self) -> f64 {
        self.m.eta()
    }
    fn diffusion(&self) -> f64 {
        self.m.diffusion()
    }
    fn steady_state(&self) -> Vec<f64> {
        self.m.steady_state()
    }
    fn stress(&self, fields: &[&[f64]], out: &mut [f64]) {
        self.m.stress(fields, out);
    }
    fn has_sources(&self) -> bool {
        true
    }
    fn sources(&self, x: &[f64], f: &[&[f64]], out: &mut [&mut [f64]]) {
        self.m.sources(x, f, out);
        // add the wall's extra binding (1 − (C/A)ε) p(x) × (1, ±1)
        let c = self.m.c_over_a();
        let (orho, ophi) = out.split_at_mut(1);
        for j in 0..x.len() {
            let extra = (1.0 - c * f[0][j]) * self.enhancement(x[j]);
            orho[0][j] += extra;
            ophi[0][j] += self.sign * extra;
        }
    }
    fn linear_matrix(&self, q: f64) -> Mat3 {
        self.m.linear_matrix(q)
    }
    fn bt0(&self) -> Option<f64> {
        self.m.bt0()
    }
    fn oscillation_band(&self) -> Option<f64> {
        self.m.oscillation_band()
    }
    fn linear_summary(&self) -> Vec<(&'static str, f64, &'static str)> {
        self.m.linear_summary()
    }
    fn species(&self) -> Vec<Vec<f64>> {
        self.m.species()
    }
    fn principal_symbol(&self, u: &[f64]) -> Option<Mat3> {
        self.m.principal_symbol(u)
    }
    fn surely_well_posed_at(&self, u: &[f64]) -> bool {
        self.m.surely_well_posed_at(u)
    }
    fn keeps_species_positive(&self, f: &[&[f64]]) -> bool {
        self.m.keeps_species_positive(f)
    }
    fn rate_check(&self, f: &[&[f64]]) -> Option<RateViolation> {
        self.m.rate_check(f)
    }
    fn turnover_rate_max(&self, f: &[&[f64]]) -> Option<(f64, usize)> {
        self.m.turnover_rate_max(f)
    }
    fn turnover_matrix(&self) -> Mat3 {
        self.m.turnover_matrix()
    }
    fn turnover_flow(&self, x: &[f64], f: &mut [&mut [f64]], h: f64) -> bool {
        self.m.flow_with(f, h, |j| {
            let e = self.enhancement(x[j]);
            (e, self.sign * e)
        });
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s8() -> Wetting {
        Wetting::new(WettingParams {
            mixture: MixtureParams::default(),
            wetting: 1,
            eps_w: 1.0,
            x_w: 1.0,
            l: 35.0,
        })
        .unwrap()
    }

    #[test]
    fn weight_is_e_at_contact_flat_there_and_one_in_the_bulk() {
        let w = s8();
        assert!((w.weight(0.0) - 1f64.exp()).abs() < 1e-14);
        let h = 1e-5;
        assert!(
            ((w.weight(h) - w.weight(0.0)) / h).abs() < 1e-3,
            "V'(0) = 0"
        );
        assert!((w.weight(30.0) - 1.0).abs() < 1e-6);
        // mirror images
        assert!((w.weight(70.0 - 2.0) - w.weight(2.0)).abs() < 1e-14);
    }
}
