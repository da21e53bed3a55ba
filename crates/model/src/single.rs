//! Models M2 (one stresslet species on an elastomer, movie S6) and M3 (one species in a
//! fluid, movie S7): docs/model.md "M2", "M3"; SI Secs. 4, 5.

use crate::model::{relax, Mat3, Model, RateViolation};
use crate::ModelError;

/// The single-species active stress `z(ρ) = z1 ρ + z2 ρ² + z3 ρ³`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveStress {
    /// linear coefficient
    pub z1: f64,
    /// quadratic coefficient
    pub z2: f64,
    /// cubic coefficient
    pub z3: f64,
}

impl ActiveStress {
    /// `z(ρ)`.
    #[inline]
    pub fn z(&self, r: f64) -> f64 {
        r * (self.z1 + r * (self.z2 + r * self.z3))
    }
    /// `z′(ρ)`.
    #[inline]
    pub fn dz(&self, r: f64) -> f64 {
        self.z1 + r * (2.0 * self.z2 + 3.0 * r * self.z3)
    }
    fn is_linear(&self) -> bool {
        self.z2 == 0.0 && self.z3 == 0.0
    }
}

fn check_finite(named: &[(&'static str, f64)]) -> Result<(), ModelError> {
    for &(key, value) in named {
        if !value.is_finite() {
            return Err(ModelError::Invalid {
                key,
                value,
                constraint: "must be finite",
            });
        }
    }
    Ok(())
}

fn check(
    ok: bool,
    key: &'static str,
    value: f64,
    constraint: &'static str,
) -> Result<(), ModelError> {
    if ok {
        Ok(())
    } else {
        Err(ModelError::Invalid {
            key,
            value,
            constraint,
        })
    }
}

/// Parameters of M2, named as in docs/model.md.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)]
pub struct SingleParams {
    pub B: f64,
    pub C: f64,
    pub A: f64,
    pub D: f64,
    pub eta: f64,
    pub chi0: f64,
    pub chi1: f64,
    pub chi2: f64,
    pub chi3: f64,
    pub z: ActiveStress,
    pub ku: f64,
    pub alpha: f64,
}

impl Default for SingleParams {
    /// The S6 scene values (B = 6, ku = 1, z1 = 2, χ′ = 1, η = 1, α = 3) with docs/model.md's
    /// common values for the rest. A scene that omits `chi1` gets the common 0.01, not S6's 1.
    fn default() -> Self {
        SingleParams {
            B: 6.0,
            C: 1.0,
            A: 1.0,
            D: 1.0,
            eta: 1.0,
            chi0: 1.0,
            chi1: 1.0,
            chi2: 0.001,
            chi3: -0.001,
            z: ActiveStress {
                z1: 2.0,
                z2: 0.0,
                z3: 0.0,
            },
            ku: 1.0,
            alpha: 3.0,
        }
    }
}

/// M2: one species of stresslets on an active elastomer; fields ε, ρ.
///
/// `(1 − η∂xx) v = ∂x σ1`, `σ1 = χ0 z + (B − C²/A − χ1 (C/A) z) ε + (χ2/2)(C/A)² z ε²
/// − (χ3/6)(C/A)³ z ε³`, `ρ_t = −∂x(ρv) + Dρ_xx + (1 − (C/A)ε) − ku(1 + αε)ρ`.
#[derive(Debug, Clone)]
pub struct Single {
    p: SingleParams,
    c: f64,
    bp: f64,
    rho0: f64,
}

impl Single {
    /// Validates the parameters.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the parameter (non-finite, `A = 0`, `D < 0`, `eta < 0`,
    /// `ku <= 0`).
    pub fn new(p: SingleParams) -> Result<Self, ModelError> {
        check_finite(&[
            ("B", p.B),
            ("C", p.C),
            ("A", p.A),
            ("D", p.D),
            ("eta", p.eta),
            ("chi0", p.chi0),
            ("chi1", p.chi1),
            ("chi2", p.chi2),
            ("chi3", p.chi3),
            ("z1", p.z.z1),
            ("z2", p.z.z2),
            ("z3", p.z.z3),
            ("ku", p.ku),
            ("alpha", p.alpha),
        ])?;
        check(
            p.A != 0.0,
            "A",
            p.A,
            "must be non-zero (C/A appears everywhere)",
        )?;
        check(p.D >= 0.0, "D", p.D, "must be >= 0")?;
        check(p.eta >= 0.0, "eta", p.eta, "must be >= 0")?;
        check(
            p.ku > 0.0,
            "ku",
            p.ku,
            "must be > 0 (steady state rho0 = 1/ku)",
        )?;
        Ok(Single {
            c: p.C / p.A,
            bp: p.B - p.C * p.C / p.A,
            rho0: 1.0 / p.ku,
            p,
        })
    }

    /// `B̃0 = B − C²/A − χ1 (C/A) z(ρ0)`.
    pub fn bt0_value(&self) -> f64 {
        self.bp - self.p.chi1 * self.c * self.p.z.z(self.rho0)
    }

    /// Upper edge of the segregation band: `χ0 z′(ρ0)(C/A + α)/ku` (docs/model.md; χ0 = 1 there).
    pub fn segregation_band_upper(&self) -> f64 {
        self.p.chi0 * self.p.z.dz(self.rho0) * (self.c + self.p.alpha) / self.p.ku
    }
}

/// M2's fields, in storage order.
pub const SINGLE_FIELDS: &[&str] = &["eps", "rho"];

impl Model for Single {
    crate::model::model_identity!("single", SINGLE_FIELDS, strain = true);
    fn steady_state(&self) -> Vec<f64> {
        vec![0.0, self.rho0]
    }
    fn stress(&self, f: &[&[f64]], out: &mut [f64]) {
        let p = &self.p;
        let (eps, rho) = (f[0], f[1]);
        let c = self.c;
        let (b1, b2, b3) = (
            -p.chi1 * c,
            0.5 * p.chi2 * c * c,
            -(p.chi3 / 6.0) * c * c * c,
        );
        let zf = p.z;
        let lin = zf.is_linear();
        for j in 0..out.len() {
            let e = eps[j];
            let z = if lin { zf.z1 * rho[j] } else { zf.z(rho[j]) };
            out[j] = p.chi0 * z + self.bp * e + z * e * (b1 + e * (b2 + b3 * e));
        }
    }
    fn has_sources(&self) -> bool {
        true
    }
    fn sources(&self, _x: &[f64], f: &[&[f64]], out: &mut [&mut [f64]]) {
        let (eps, rho) = (f[0], f[1]);
        let (c, ku, a) = (self.c, self.p.ku, self.p.alpha);
        for j in 0..eps.len() {
            out[0][j] = (1.0 - c * eps[j]) - ku * (1.0 + a * eps[j]) * rho[j];
        }
    }
    fn turnover_matrix(&self) -> Mat3 {
        let p = &self.p;
        let mut m = [[0.0; 3]; 3];
        m[1][0] = -(self.c + p.ku * p.alpha * self.rho0);
        m[1][1] = -p.ku;
        m
    }
    fn turnover_flow(&self, _x: &[f64], f: &mut [&mut [f64]], h: f64) -> bool {
        let (c, ku, a) = (self.c, self.p.ku, self.p.alpha);
        let (eps, rho) = f.split_at_mut(1);
        let (eps, rho) = (&*eps[0], &mut *rho[0]);
        for j in 0..eps.len() {
            rho[j] = relax(rho[j], 1.0 - c * eps[j], ku * (1.0 + a * eps[j]), h);
        }
        true
    }
    fn linear_matrix(&self, q: f64) -> Mat3 {
        let p = &self.p;
        let q2 = q * q;
        let g = q2 / (1.0 + p.eta * q2);
        let re = [-g * self.bt0_value(), -g * p.chi0 * p.z.dz(self.rho0)];
        let r0 = self.rho0;
        let mut m = [[0.0; 3]; 3];
        m[0][..2].copy_from_slice(&re);
        m[1][0] = -r0 * re[0] - (self.c + p.ku * p.alpha * r0);
        m[1][1] = -r0 * re[1] - p.D * q2 - p.ku;
        m
    }
    fn bt0(&self) -> Option<f64> {
        Some(self.bt0_value())
    }
    fn keeps_species_positive(&self, f: &[&[f64]]) -> bool {
        f[0].iter().all(|&e| 1.0 - self.c * e >= 0.0)
    }
    fn principal_symbol(&self, u: &[f64]) -> Option<Mat3> {
        if self.p.eta > 0.0 {
            return None;
        }
        let p = &self.p;
        let c = self.c;
        let (e, rho) = (u[0], u[1]);
        let (b1, b2, b3) = (
            -p.chi1 * c,
            0.5 * p.chi2 * c * c,
            -(p.chi3 / 6.0) * c * c * c,
        );
        let z = p.z.z(rho);
        let s_e = self.bp + z * (b1 + e * (2.0 * b2 + 3.0 * b3 * e));
        let s_r = p.z.dz(rho) * (p.chi0 + e * (b1 + e * (b2 + b3 * e)));
        let mut a = [[0.0; 3]; 3];
        a[0][0] = -s_e;
        a[0][1] = -s_r;
        a[1][0] = rho * s_e;
        a[1][1] = rho * s_r - p.D;
        Some(a)
    }
    fn linear_summary(&self) -> Vec<(&'static str, f64, &'static str)> {
        vec![(
            "segregation_band_upper",
            self.segregation_band_upper(),
            "segregation band: 0 < Bt0 < chi0 z'(rho0)(C/A + alpha)/ku",
        )]
    }
    fn turnover_rate_max(&self, f: &[&[f64]]) -> Option<(f64, usize)> {
        let (ku, a) = (self.p.ku, self.p.alpha);
        f[0].iter()
            .map(|&e| (ku * (1.0 + a * e)).abs())
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(j, k)| (k, j))
    }

    fn rate_check(&self, f: &[&[f64]]) -> Option<RateViolation> {
        let a = self.p.alpha;
        let (j, e) = f[0]
            .iter()
            .copied()
            .enumerate()
            .min_by(|x, y| (a * x.1).total_cmp(&(a * y.1)))?;
        let k = self.p.ku * (1.0 + a * e);
        (k < 0.0).then_some(RateViolation {
            rate: "ku*(1 + alpha*eps)",
            value: k,
            index: j,
        })
    }
}

/// Parameters of M3, named as in docs/model.md.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)]
pub struct FluidParams {
    pub D: f64,
    pub eta: f64,
    pub z: ActiveStress,
    pub kb: f64,
    pub ku: f64,
}

impl Default for FluidParams {
    /// The S7 scene values (z1 = 19.76, z2 = −0.54, z3 = 0.64, kb = 2, ku = 0.5, η = 1, D = 1).
    fn default() -> Self {
        FluidParams {
            D: 1.0,
            eta: 1.0,
            z: ActiveStress {
                z1: 19.76,
                z2: -0.54,
                z3: 0.64,
            },
            kb: 2.0,
            ku: 0.5,
        }
    }
}

/// M3: one species of stresslets in a viscous fluid (no elastic memory); field ρ.
///
/// `(1 − η∂xx) v = ∂x z(ρ)`, `ρ_t = −∂x(ρv) + Dρ_xx + kb − ku ρ`.
#[derive(Debug, Clone)]
pub struct Fluid {
    p: FluidParams,
    rho0: f64,
}

impl Fluid {
    /// Validates the parameters.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the parameter (non-finite, `D < 0`, `eta < 0`,
    /// `ku <= 0`, `kb < 0`).
    pub fn new(p: FluidParams) -> Result<Self, ModelError> {
        check_finite(&[
            ("D", p.D),
            ("eta", p.eta),
            ("z1", p.z.z1),
            ("z2", p.z.z2),
            ("z3", p.z.z3),
            ("kb", p.kb),
            ("ku", p.ku),
        ])?;
        check(p.D >= 0.0, "D", p.D, "must be >= 0")?;
        check(p.eta >= 0.0, "eta", p.eta, "must be >= 0")?;
        check(
            p.ku > 0.0,
            "ku",
            p.ku,
            "must be > 0 (steady state rho0 = kb/ku)",
        )?;
        check(p.kb >= 0.0, "kb", p.kb, "must be >= 0")?;
        Ok(Fluid {
            rho0: p.kb / p.ku,
            p,
        })
    }

    /// `ρ0 z′(ρ0)`: the active anti-diffusion; the band is `ρ0 z′(ρ0)/(1 + ηq²) − D > ku/q²`.
    pub fn anti_diffusion(&self) -> f64 {
        self.rho0 * self.p.z.dz(self.rho0)
    }
}

/// M3's fields.
pub const FLUID_FIELDS: &[&str] = &["rho"];

impl Model for Fluid {
    crate::model::model_identity!("fluid", FLUID_FIELDS, strain = false);
    fn steady_state(&self) -> Vec<f64> {
        vec![self.rho0]
    }
    fn stress(&self, f: &[&[f64]], out: &mut [f64]) {
        let z = self.p.z;
        for (o, &r) in out.iter_mut().zip(f[0]) {
            *o = z.z(r);
        }
    }
    fn has_sources(&self) -> bool {
        true
    }
    fn sources(&self, _x: &[f64], f: &[&[f64]], out: &mut [&mut [f64]]) {
        let (kb, ku) = (self.p.kb, self.p.ku);
        for (o, &r) in out[0].iter_mut().zip(f[0]) {
            *o = kb - ku * r;
        }
    }
    fn turnover_matrix(&self) -> Mat3 {
        let mut m = [[0.0; 3]; 3];
        m[0][0] = -self.p.ku;
        m
    }
    fn turnover_flow(&self, _x: &[f64], f: &mut [&mut [f64]], h: f64) -> bool {
        let (kb, ku) = (self.p.kb, self.p.ku);
        for r in f[0].iter_mut() {
            *r = relax(*r, kb, ku, h);
        }
        true
    }
    fn linear_matrix(&self, q: f64) -> Mat3 {
        let p = &self.p;
        let q2 = q * q;
        let g = q2 / (1.0 + p.eta * q2);
        let mut m = [[0.0; 3]; 3];
        m[0][0] = self.anti_diffusion() * g - p.D * q2 - p.ku;
        m
    }
    fn bt0(&self) -> Option<f64> {
        None
    }
    fn principal_symbol(&self, u: &[f64]) -> Option<Mat3> {
        // ρ_t = −∂x(ρ ∂x z(ρ)) + Dρ_xx has principal part (D − ρ z′(ρ)) ρ_xx: A∞ = ρ z′ − D
        (self.p.eta == 0.0).then(|| {
            let mut a = [[0.0; 3]; 3];
            a[0][0] = u[0] * self.p.z.dz(u[0]) - self.p.D;
            a
        })
    }
    fn linear_summary(&self) -> Vec<(&'static str, f64, &'static str)> {
        vec![(
            "anti_diffusion",
            self.anti_diffusion(),
            "rho0 z'(rho0): clumping when rho0 z'(rho0)/(1 + eta q^2) - D > ku/q^2 for some q; decay when below D",
        )]
    }
    fn rate_check(&self, _f: &[&[f64]]) -> Option<RateViolation> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_states_are_fixed_points() {
        let m = Single::new(SingleParams {
            ku: 2.0,
            ..Default::default()
        })
        .unwrap();
        let s = m.steady_state();
        let (e, r) = (vec![s[0]; 3], vec![s[1]; 3]);
        let mut o = vec![1.0; 3];
        m.sources(&[0.0; 3], &[&e, &r], &mut [&mut o]);
        assert!(o.iter().all(|v| v.abs() < 1e-15));
        let f = Fluid::new(FluidParams::default()).unwrap();
        let r = vec![f.steady_state()[0]; 3];
        f.sources(&[0.0; 3], &[&r], &mut [&mut o]);
        assert!(o.iter().all(|v| v.abs() < 1e-15));
    }

    #[test]
    fn active_stress_derivative() {
        let z = FluidParams::default().z;
        let h = 1e-6;
        assert!(((z.z(4.0 + h) - z.z(4.0 - h)) / (2.0 * h) - z.dz(4.0)).abs() < 1e-6);
    }
}
