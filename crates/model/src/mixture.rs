//! Model M1: binary stresslet mixture on an active elastomer (docs/model.md, "M1").

use crate::model::{relax, Mat3, Model, RateViolation};
use crate::ModelError;

/// Form of the strain-dependent unbinding rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unbinding {
    /// `k_avg = k1 + k3 ε`, `k_rel = k2 + k4 ε` (the paper's numerics; can turn negative).
    Linear,
    /// The Hill/Arrhenius form before expansion: rates stay positive, same linearisation.
    Exponential,
}

impl Unbinding {
    /// The scene-file spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Unbinding::Linear => "linear",
            Unbinding::Exponential => "exponential",
        }
    }
}

/// Parameters of M1, named as in docs/model.md.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)]
pub struct MixtureParams {
    pub B: f64,
    pub C: f64,
    pub A: f64,
    pub D: f64,
    pub eta: f64,
    pub chi0: f64,
    pub chi1: f64,
    pub chi2: f64,
    pub chi3: f64,
    pub zeta_avg: f64,
    pub zeta_rel: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
    pub kb_rel: f64,
    pub unbinding: Unbinding,
    pub turnover: bool,
}

impl Default for MixtureParams {
    /// docs/model.md's "common unless stated" values with the S1 scene values for the rest.
    fn default() -> Self {
        MixtureParams {
            B: 10.0,
            C: 1.0,
            A: 1.0,
            D: 1.0,
            eta: 1.0,
            chi0: 1.0,
            chi1: 0.01,
            chi2: 0.001,
            chi3: -0.001,
            zeta_avg: 3.0,
            zeta_rel: 2.0,
            k1: 1.0,
            k2: 0.0,
            k3: 1.0,
            k4: 2.0,
            kb_rel: 0.0,
            unbinding: Unbinding::Linear,
            turnover: true,
        }
    }
}

/// Model M1 with its derived constants.
#[derive(Debug, Clone)]
pub struct Mixture {
    p: MixtureParams,
    c: f64,
    bp: f64,
    rho0: f64,
    phi0: f64,
    // exponential unbinding: k10, k20, a1, a2
    k10: f64,
    k20: f64,
    a1: f64,
    a2: f64,
}

/// The mixture's fields (and the wetting model's), in storage order.
pub const FIELDS: &[&str] = &["eps", "rho", "phi"];

impl Mixture {
    /// The row `s = (s_ε, s_ρ, s_φ)` of the η = 0 principal symbol at state `u`:
    /// A∞ = v sᵀ − D diag(0, 1, 1) with v = (−1, ρ, φ).
    fn symbol_row(&self, u: &[f64]) -> [f64; 3] {
        let (p, c) = (&self.p, self.c);
        let (e, rho, phi) = (u[0], u[1], u[2]);
        let (b1, b2, b3) = (
            -2.0 * p.chi1 * c,
            p.chi2 * c * c,
            -(p.chi3 / 3.0) * c * c * c,
        );
        let z = p.zeta_avg * rho + p.zeta_rel * phi;
        let s_e = self.bp + z * (b1 + e * (2.0 * b2 + 3.0 * b3 * e));
        let g = 2.0 * p.chi0 + e * (b1 + e * (b2 + b3 * e));
        [s_e, p.zeta_avg * g, p.zeta_rel * g]
    }

    /// Validates the parameters and derives `C/A`, `Bp`, the steady state.
    ///
    /// # Errors
    /// A [`ModelError::Invalid`] naming the parameter when a value is non-finite or violates
    /// a constraint (`A ≠ 0`, `D ≥ 0`, `eta ≥ 0`, `k1² ≠ k2²`, positive exponential rates).
    pub fn new(p: MixtureParams) -> Result<Self, ModelError> {
        let named = [
            ("B", p.B),
            ("C", p.C),
            ("A", p.A),
            ("D", p.D),
            ("eta", p.eta),
            ("chi0", p.chi0),
            ("chi1", p.chi1),
            ("chi2", p.chi2),
            ("chi3", p.chi3),
            ("zeta_avg", p.zeta_avg),
            ("zeta_rel", p.zeta_rel),
            ("k1", p.k1),
            ("k2", p.k2),
            ("k3", p.k3),
            ("k4", p.k4),
            ("kb_rel", p.kb_rel),
        ];
        for (key, value) in named {
            if !value.is_finite() {
                return Err(ModelError::Invalid {
                    key,
                    value,
                    constraint: "must be finite",
                });
            }
        }
        let bad = |key, value, constraint| {
            Err(ModelError::Invalid {
                key,
                value,
                constraint,
            })
        };
        if p.A == 0.0 {
            return bad("A", p.A, "must be non-zero (C/A appears everywhere)");
        }
        if p.D < 0.0 {
            return bad("D", p.D, "must be >= 0");
        }
        if p.eta < 0.0 {
            return bad("eta", p.eta, "must be >= 0");
        }
        let det = p.k1 * p.k1 - p.k2 * p.k2;
        if p.turnover && det == 0.0 {
            return bad("k2", p.k2, "k1^2 - k2^2 must be non-zero (steady state)");
        }
        let (k10, k20) = (p.k1 + p.k2, p.k1 - p.k2);
        if p.unbinding == Unbinding::Exponential && (k10 <= 0.0 || k20 <= 0.0) {
            return bad(
                "k2",
                p.k2,
                "exponential unbinding needs k1 + k2 > 0 and k1 - k2 > 0",
            );
        }
        let c = p.C / p.A;
        let (rho0, phi0) = if det != 0.0 {
            (
                (p.k1 - p.k2 * p.kb_rel) / det,
                (p.k1 * p.kb_rel - p.k2) / det,
            )
        } else {
            (1.0, 0.0)
        };
        let (a1, a2) = if p.unbinding == Unbinding::Exponential {
            ((p.k3 + p.k4) / k10, (p.k3 - p.k4) / k20)
        } else {
            (0.0, 0.0)
        };
        Ok(Mixture {
            c,
            bp: p.B - p.C * p.C / p.A,
            rho0,
            phi0,
            k10,
            k20,
            a1,
            a2,
            p,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &MixtureParams {
        &self.p
    }

    /// `Z0 = zeta_avg rho0 + zeta_rel phi0`.
    pub fn z0(&self) -> f64 {
        self.p.zeta_avg * self.rho0 + self.p.zeta_rel * self.phi0
    }

    /// `Bt(Z) = Bp − 2 χ1 (C/A) Z`.
    pub fn bt(&self, z: f64) -> f64 {
        self.bp - 2.0 * self.p.chi1 * self.c * z
    }

    /// Upper edge of the segregation band (symmetric case, docs/model.md):
    /// `2(ζ_avg/k1)(C/A + k3/k1) + 2(ζ_rel/k1)(k4/k1)`.
    pub fn segregation_band_upper(&self) -> f64 {
        let p = &self.p;
        2.0 * (p.zeta_avg / p.k1) * (self.c + p.k3 / p.k1)
            + 2.0 * (p.zeta_rel / p.k1) * (p.k4 / p.k1)
    }

    /// `C/A`.
    pub fn c_over_a(&self) -> f64 {
        self.c
    }

    /// Travelling-wave wave vector `q*_c = (k1/D)^(1/4)`.
    pub fn q_star_c(&self) -> f64 {
        (self.p.k1 / self.p.D).powf(0.25)
    }

    /// The exact flow of the turnover over `h` ([`Model::turnover_flow`]), with an extra
    /// binding `(1 − (C/A)ε) (e_ρ, e_φ)` at point j, `extra(j) = (e_ρ, e_φ)` (a wall's, M4).
    pub(crate) fn flow_with(
        &self,
        f: &mut [&mut [f64]],
        h: f64,
        extra: impl Fn(usize) -> (f64, f64),
    ) {
        if !self.p.turnover {
            return;
        }
        let (c, kb) = (self.c, self.p.kb_rel);
        let (eps, dens) = f.split_at_mut(1);
        let (rho, phi) = dens.split_at_mut(1);
        let (eps, rho, phi) = (&*eps[0], &mut *rho[0], &mut *phi[0]);
        // the species u1 = rho + phi and u2 = rho - phi relax independently, at the rates
        // k_avg + k_rel and k_avg - k_rel, towards their binding over that rate
        for j in 0..eps.len() {
            let bind = 1.0 - c * eps[j];
            let (er, ef) = extra(j);
            let (ka, kr) = self.rates(eps[j]);
            let u1 = relax(rho[j] + phi[j], (1.0 + kb + er + ef) * bind, ka + kr, h);
            let u2 = relax(rho[j] - phi[j], (1.0 - kb + er - ef) * bind, ka - kr, h);
            rho[j] = 0.5 * (u1 + u2);
            phi[j] = 0.5 * (u1 - u2);
        }
    }

    /// Average and relative unbinding rates at strain `eps`.
    #[inline]
    fn rates(&self, eps: f64) -> (f64, f64) {
        let p = &self.p;
        match p.unbinding {
            Unbinding::Linear => (p.k1 + p.k3 * eps, p.k2 + p.k4 * eps),
            Unbinding::Exponential => {
                let e1 = self.k10 * (self.a1 * eps).exp();
                let e2 = self.k20 * (self.a2 * eps).exp();
                (0.5 * (e1 + e2), 0.5 * (e1 - e2))
            }
        }
    }
}

impl Model for Mixture {
    crate::model::model_identity!("mixture", FIELDS, strain = true);
    fn steady_state(&self) -> Vec<f64> {
        vec![0.0, self.rho0, self.phi0]
    }

    fn stress(&self, f: &[&[f64]], out: &mut [f64]) {
        let p = &self.p;
        let (eps, rho, phi) = (f[0], f[1], f[2]);
        let c = self.c;
        // sig = 2 chi0 Z + Bp eps + Z (b1 eps + b2 eps^2 + b3 eps^3)
        let b1 = -2.0 * p.chi1 * c;
        let b2 = p.chi2 * c * c;
        let b3 = -(p.chi3 / 3.0) * c * c * c;
        let two_chi0 = 2.0 * p.chi0;
        let (za, zr) = (p.zeta_avg, p.zeta_rel);
        if b3 == 0.0 {
            for j in 0..out.len() {
                let (e, z) = (eps[j], za * rho[j] + zr * phi[j]);
                out[j] = two_chi0 * z + self.bp * e + z * e * (b1 + b2 * e);
            }
        } else {
            for j in 0..out.len() {
                let (e, z) = (eps[j], za * rho[j] + zr * phi[j]);
                out[j] = two_chi0 * z + self.bp * e + z * e * (b1 + e * (b2 + b3 * e));
            }
        }
    }

    fn has_sources(&self) -> bool {
        self.p.turnover
    }

    fn sources(&self, _x: &[f64], f: &[&[f64]], out: &mut [&mut [f64]]) {
        let (eps, rho, phi) = (f[0], f[1], f[2]);
        let (c, kb) = (self.c, self.p.kb_rel);
        let (orho, ophi) = out.split_at_mut(1);
        let (orho, ophi) = (&mut *orho[0], &mut *ophi[0]);
        let p = &self.p;
        match p.unbinding {
            Unbinding::Linear if p.k3 == 0.0 && p.k4 == 0.0 => {
                for j in 0..eps.len() {
                    let bind = 1.0 - c * eps[j];
                    orho[j] = bind - p.k1 * rho[j] - p.k2 * phi[j];
                    ophi[j] = kb * bind - p.k1 * phi[j] - p.k2 * rho[j];
                }
            }
            _ => {
                for j in 0..eps.len() {
                    let bind = 1.0 - c * eps[j];
                    let (ka, kr) = self.rates(eps[j]);
                    orho[j] = bind - ka * rho[j] - kr * phi[j];
                    ophi[j] = kb * bind - ka * phi[j] - kr * rho[j];
                }
            }
        }
    }

    fn mask_binding(&self, f: &[&[f64]], mask: &[f64], out: &mut [&mut [f64]]) {
        let eps = f[0];
        let (c, kb) = (self.c, self.p.kb_rel);
        let (orho, ophi) = out.split_at_mut(1);
        let (orho, ophi) = (&mut *orho[0], &mut *ophi[0]);
        for j in 0..eps.len() {
            let bind = (1.0 - c * eps[j]) * (1.0 - mask[j]);
            orho[j] -= bind;
            ophi[j] -= kb * bind;
        }
    }

    fn linear_matrix(&self, q: f64) -> Mat3 {
        let p = &self.p;
        let q2 = q * q;
        let g = q2 / (1.0 + p.eta * q2);
        let bt0 = self.bt(self.z0());
        let re = [
            -g * bt0,
            -g * 2.0 * p.chi0 * p.zeta_avg,
            -g * 2.0 * p.chi0 * p.zeta_rel,
        ];
        let (r0, f0) = (self.rho0, self.phi0);
        let mut m = [[0.0; 3]; 3];
        m[0] = re;
        for i in 0..3 {
            m[1][i] = -r0 * re[i];
            m[2][i] = -f0 * re[i];
        }
        m[1][1] -= p.D * q2;
        m[2][2] -= p.D * q2;
        if p.turnover {
            m[1][0] -= self.c + p.k3 * r0 + p.k4 * f0;
            m[1][1] -= p.k1;
            m[1][2] -= p.k2;
            m[2][0] -= p.kb_rel * self.c + p.k3 * f0 + p.k4 * r0;
            m[2][1] -= p.k2;
            m[2][2] -= p.k1;
        }
        m
    }

    fn linear_summary(&self) -> Vec<(&'static str, f64, &'static str)> {
        let mut v = vec![(
            "segregation_band_upper",
            self.segregation_band_upper(),
            "segregation band (symmetric case): 0 < Bt0 < this",
        )];
        if self.p.D > 0.0 && self.p.k1 > 0.0 {
            v.insert(
                0,
                (
                    "q_star_c",
                    self.q_star_c(),
                    "q*_c = (k1/D)^(1/4), the travelling-wave wave vector",
                ),
            );
        }
        v
    }

    fn species(&self) -> Vec<Vec<f64>> {
        vec![vec![1.0, 1.0], vec![1.0, -1.0]]
    }

    fn surely_well_posed_at(&self, u: &[f64]) -> bool {
        // A∞ = v sᵀ − D diag(0, 1, 1) with v = (−1, ρ, φ) (see `principal_symbol`): its
        // eigenvalues are −D and the roots of λ² + T λ + s_ε D with
        // T = D + s_ε − ρ s_ρ − φ s_φ, all left of the axis iff D > 0, T > 0 and s_ε > 0
        if self.p.eta > 0.0 {
            return false;
        }
        let p = &self.p;
        let (rho, phi) = (u[1], u[2]);
        let [s_e, s_r, s_p] = self.symbol_row(u);
        let t = p.D + s_e - rho * s_r - phi * s_p;
        const MARGIN: f64 = 1e-9;
        let scale = p.D + s_e.abs() + (rho * s_r).abs() + (phi * s_p).abs();
        p.D > 0.0 && s_e > MARGIN * scale && t > MARGIN * scale
    }

    fn principal_symbol(&self, u: &[f64]) -> Option<Mat3> {
        if self.p.eta > 0.0 {
            return None;
        }
        let p = &self.p;
        let (rho, phi) = (u[1], u[2]);
        // ε_t = ∂xx σ, c_t = −c ∂xx σ + D c_xx + lower order
        let s = self.symbol_row(u);
        let mut a = [[0.0; 3]; 3];
        for j in 0..3 {
            a[0][j] = -s[j];
            a[1][j] = rho * s[j];
            a[2][j] = phi * s[j];
        }
        a[1][1] -= p.D;
        a[2][2] -= p.D;
        Some(a)
    }

    fn keeps_species_positive(&self, f: &[&[f64]]) -> bool {
        !self.p.turnover
            || (self.p.kb_rel.abs() <= 1.0 && f[0].iter().all(|&e| 1.0 - self.c * e >= 0.0))
    }

    fn oscillation_band(&self) -> Option<f64> {
        (self.p.D > 0.0 && self.p.k1 > 0.0).then(|| self.q_star_c())
    }

    fn bt0(&self) -> Option<f64> {
        Some(self.bt(self.z0()))
    }

    fn turnover_rate_max(&self, f: &[&[f64]]) -> Option<(f64, usize)> {
        if !self.p.turnover {
            return None;
        }
        // the species rates k_avg ± k_rel are the eigenvalues of the local turnover matrix
        f[0].iter()
            .map(|&e| {
                let (ka, kr) = self.rates(e);
                (ka + kr).abs().max((ka - kr).abs())
            })
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(j, k)| (k, j))
    }

    fn turnover_matrix(&self) -> Mat3 {
        let p = &self.p;
        let (r0, f0) = (self.rho0, self.phi0);
        let mut m = [[0.0; 3]; 3];
        if p.turnover {
            m[1] = [-(self.c + p.k3 * r0 + p.k4 * f0), -p.k1, -p.k2];
            m[2] = [-(p.kb_rel * self.c + p.k3 * f0 + p.k4 * r0), -p.k2, -p.k1];
        }
        m
    }

    fn turnover_flow(&self, _x: &[f64], f: &mut [&mut [f64]], h: f64) -> bool {
        self.flow_with(f, h, |_| (0.0, 0.0));
        true
    }

    fn rate_check(&self, f: &[&[f64]]) -> Option<RateViolation> {
        if !self.p.turnover || self.p.unbinding == Unbinding::Exponential {
            return None;
        }
        let p = &self.p;
        // Species rates k^u_1 = k_avg + k_rel, k^u_2 = k_avg - k_rel, and the average.
        let checks: [(&'static str, f64, f64); 3] = [
            ("k_avg = k1 + k3*eps", p.k1, p.k3),
            ("k_u1 = (k1 + k2) + (k3 + k4)*eps", p.k1 + p.k2, p.k3 + p.k4),
            ("k_u2 = (k1 - k2) + (k3 - k4)*eps", p.k1 - p.k2, p.k3 - p.k4),
        ];
        let eps = f[0];
        let mut worst: Option<RateViolation> = None;
        for (rate, a, b) in checks {
            for (j, &e) in eps.iter().enumerate() {
                let k = a + b * e;
                if k < 0.0 && worst.as_ref().is_none_or(|w| k < w.value) {
                    worst = Some(RateViolation {
                        rate,
                        value: k,
                        index: j,
                    });
                }
            }
            if worst.is_some() {
                break;
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_state_is_a_fixed_point() {
        let p = MixtureParams {
            k2: 0.3,
            kb_rel: 0.2,
            ..Default::default()
        };
        let m = Mixture::new(p).unwrap();
        let s = m.steady_state();
        let f: Vec<Vec<f64>> = s.iter().map(|&v| vec![v; 4]).collect();
        let fr: Vec<&[f64]> = f.iter().map(|v| v.as_slice()).collect();
        let mut a = vec![0.0; 4];
        let mut b = vec![0.0; 4];
        m.sources(&[0.0; 4], &fr, &mut [&mut a, &mut b]);
        assert!(a[0].abs() < 1e-14 && b[0].abs() < 1e-14, "{a:?} {b:?}");
    }

    /// Sources at one point (ε, ρ, φ).
    fn src(m: &Mixture, u: [f64; 3]) -> [f64; 2] {
        let (mut a, mut b) = ([0.0], [0.0]);
        m.sources(&[0.0], &[&[u[0]], &[u[1]], &[u[2]]], &mut [&mut a, &mut b]);
        [a[0], b[0]]
    }

    fn stiff_exponential() -> Mixture {
        Mixture::new(MixtureParams {
            unbinding: Unbinding::Exponential,
            k2: 0.3,
            kb_rel: 0.2,
            k3: -1.5,
            k4: 0.7,
            ..Default::default()
        })
        .unwrap()
    }

    #[test]
    fn turnover_matrix_is_the_jacobian_of_the_sources_at_the_steady_state() {
        for m in [
            Mixture::new(MixtureParams {
                k2: 0.3,
                kb_rel: 0.2,
                k3: 0.4,
                k4: -0.2,
                ..Default::default()
            })
            .unwrap(),
            stiff_exponential(),
        ] {
            let s = m.steady_state();
            let t = m.turnover_matrix();
            let d = 1e-6;
            for i in 0..3 {
                let (mut up, mut dn) = ([s[0], s[1], s[2]], [s[0], s[1], s[2]]);
                up[i] += d;
                dn[i] -= d;
                let (a, b) = (src(&m, up), src(&m, dn));
                for r in 0..2 {
                    let fd = (a[r] - b[r]) / (2.0 * d);
                    assert!(
                        (fd - t[r + 1][i]).abs() < 1e-8,
                        "row {r} col {i}: {fd} vs {}",
                        t[r + 1][i]
                    );
                }
            }
            // and linear_matrix is the transport part plus this (a q-independent shift)
            let (l1, l2) = (m.linear_matrix(0.7), m.linear_matrix(1.9));
            let (q1, q2) = (0.7f64.powi(2), 1.9f64.powi(2));
            for r in 1..3 {
                for c in 0..3 {
                    // the only other q-dependence of rows 1, 2 is the stress and diffusion
                    let g = |q2: f64| q2 / (1.0 + m.p.eta * q2);
                    let (a, b) = (l1[r][c] - t[r][c], l2[r][c] - t[r][c]);
                    let (ra, rb) = (a / g(q1), b / g(q2));
                    if c + 1 != r + 1 || m.p.D == 0.0 {
                        assert!((ra - rb).abs() < 1e-12, "row {r} col {c}: {ra} {rb}");
                    }
                }
            }
        }
    }

    #[test]
    fn turnover_flow_is_the_exact_solution_of_the_source_ode() {
        let m = stiff_exponential();
        // a compressed point (a species' rate near 1e4, h k up to 2e4), a stretched one, and
        // the steady state's strain
        for eps in [-3.0, -1.0, 0.0, 0.8] {
            let u0 = [eps, 0.9, -0.3];
            for h in [1e-3, 0.1, 2.0] {
                // reference: RK4 with steps far below the fastest relaxation time
                let (ka, kr) = m.rates(eps);
                let kmax = (ka + kr).abs().max((ka - kr).abs());
                let n = ((h * kmax * 50.0).ceil() as usize).max(2000);
                let dt = h / n as f64;
                let mut u = [u0[1], u0[2]];
                for _ in 0..n {
                    let f = |u: [f64; 2]| src(&m, [eps, u[0], u[1]]);
                    let k1 = f(u);
                    let k2 = f([u[0] + 0.5 * dt * k1[0], u[1] + 0.5 * dt * k1[1]]);
                    let k3 = f([u[0] + 0.5 * dt * k2[0], u[1] + 0.5 * dt * k2[1]]);
                    let k4 = f([u[0] + dt * k3[0], u[1] + dt * k3[1]]);
                    for i in 0..2 {
                        u[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                    }
                }
                let (mut e, mut r, mut p) = ([eps], [u0[1]], [u0[2]]);
                assert!(m.turnover_flow(&[0.0], &mut [&mut e, &mut r, &mut p], h));
                assert_eq!(e[0], eps, "the strain does not move under turnover");
                for (got, want) in [(r[0], u[0]), (p[0], u[1])] {
                    assert!(
                        (got - want).abs() < 1e-10 * (1.0 + want.abs()),
                        "eps {eps} h {h}: {got} vs {want}"
                    );
                }
            }
        }
        // the steady state is a fixed point of the flow
        let s = m.steady_state();
        let (mut e, mut r, mut p) = ([s[0]], [s[1]], [s[2]]);
        m.turnover_flow(&[0.0], &mut [&mut e, &mut r, &mut p], 5.0);
        assert!((r[0] - s[1]).abs() < 1e-14 && (p[0] - s[2]).abs() < 1e-14);
    }

    #[test]
    fn surely_well_posed_agrees_with_the_eigenvalues_of_the_principal_symbol() {
        // random local states around S1 and S2 at η = 0, both sides of the boundary: the
        // closed form never calls a state with Re λ ≥ 0 well posed, and calls every state whose
        // eigenvalues lie clearly left of the axis (by 1e-6 of the symbol's size) well posed
        let mut seed = 99u64;
        let mut r = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut yes, mut no) = (0, 0);
        for zeta_rel in [2.0, -4.7] {
            let m = Mixture::new(MixtureParams {
                eta: 0.0,
                zeta_rel,
                ..Default::default()
            })
            .expect("valid");
            for _ in 0..5000 {
                let u = [0.6 * r(), 1.0 + 3.0 * r(), 1.0 + 3.0 * r()];
                let a = m.principal_symbol(&u).expect("eta = 0");
                let re = crate::eig::eigenvalues(&a, 3)
                    .iter()
                    .map(|z| z.re)
                    .fold(f64::NEG_INFINITY, f64::max);
                let size = a.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
                let sure = m.surely_well_posed_at(&u);
                if sure {
                    assert!(re < 0.0, "{u:?}: called well posed, max Re λ = {re}");
                    yes += 1;
                } else {
                    no += 1;
                }
                if re < -1e-6 * size {
                    assert!(sure, "{u:?}: max Re λ = {re} but not called well posed");
                }
            }
        }
        assert!(yes > 1000 && no > 1000, "{yes} / {no}");
    }

    #[test]
    fn principal_symbol_at_the_steady_state_is_a_inf() {
        for p in [
            MixtureParams {
                eta: 0.0,
                ..Default::default()
            },
            MixtureParams {
                eta: 0.0,
                k2: 0.3,
                kb_rel: 0.2,
                zeta_rel: -2.0,
                ..Default::default()
            },
        ] {
            let m = Mixture::new(p).unwrap();
            let a = m.principal_symbol(&m.steady_state()).unwrap();
            let q = 1e6;
            let mq = m.linear_matrix(q);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((mq[i][j] / (q * q) - a[i][j]).abs() < 1e-9, "{i}{j}");
                }
            }
        }
        let viscous = Mixture::new(MixtureParams::default()).unwrap();
        assert!(viscous.principal_symbol(&viscous.steady_state()).is_none());
    }

    #[test]
    fn exponential_rates_linearise_to_linear_rates() {
        let lin = Mixture::new(MixtureParams {
            k2: 0.2,
            ..Default::default()
        })
        .unwrap();
        let exp = Mixture::new(MixtureParams {
            k2: 0.2,
            unbinding: Unbinding::Exponential,
            ..Default::default()
        })
        .unwrap();
        let h = 1e-6;
        let (a0, r0) = exp.rates(0.0);
        let (ap, rp) = exp.rates(h);
        let (l0, lr0) = lin.rates(0.0);
        assert!((a0 - l0).abs() < 1e-14 && (r0 - lr0).abs() < 1e-14);
        assert!(((ap - a0) / h - lin.p.k3).abs() < 1e-5);
        assert!(((rp - r0) / h - lin.p.k4).abs() < 1e-5);
    }
}
