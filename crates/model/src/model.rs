//! The model interface the steppers are generic over.

/// A small dense matrix; models with fewer than three fields use the top-left block.
pub type Mat3 = [[f64; 3]; 3];

/// A model's identity in its [`Model`] impl: its name, its fields, whether it has a strain,
/// and its η and D (the parameters `self.p.eta`, `self.p.D`).
macro_rules! model_identity {
    ($name:literal, $fields:expr, strain = $strain:expr) => {
        fn name(&self) -> &'static str {
            $name
        }
        fn field_names(&self) -> &'static [&'static str] {
            $fields
        }
        fn has_strain(&self) -> bool {
            $strain
        }
        fn eta(&self) -> f64 {
            self.p.eta
        }
        fn diffusion(&self) -> f64 {
            self.p.D
        }
    };
}
pub(crate) use model_identity;

/// Most fields a model has (the size of [`Mat3`]).
pub const MAX_FIELDS: usize = 3;

/// Borrowed views of grid fields, without allocating: `views(v)[..v.len()]` is what the
/// model's pointwise kernels take.
pub fn views(v: &[Vec<f64>]) -> [&[f64]; MAX_FIELDS] {
    std::array::from_fn(|i| v.get(i).map_or(&[][..], Vec::as_slice))
}

/// Mutable views of grid fields, without allocating (the sources' outputs).
pub fn views_mut(v: &mut [Vec<f64>]) -> [&mut [f64]; MAX_FIELDS] {
    let mut out: [&mut [f64]; MAX_FIELDS] = Default::default();
    for (o, f) in out.iter_mut().zip(v.iter_mut()) {
        *o = f.as_mut_slice();
    }
    out
}

/// First place where a physically meaningful rate went negative (docs/model.md asks the engine to
/// report this instead of silently continuing).
#[derive(Debug, Clone, PartialEq)]
pub struct RateViolation {
    /// Which rate, e.g. `"k_avg = k1 + k3*eps"`.
    pub rate: &'static str,
    /// Its most negative value on the grid.
    pub value: f64,
    /// Grid index where it is most negative.
    pub index: usize,
}

/// An active-mesh model in one dimension.
///
/// Fields are stored field-major: `fields[f][j]` is field `f` at grid point `j`. When
/// [`Model::has_strain`] is true, field 0 is the strain ε and the remaining fields are densities
/// advected by the mesh velocity. The kernels work on whole slices so that a model pays for
/// its branches once per call, not once per point, and zero coefficients cost nothing.
pub trait Model: Send + Sync {
    /// The scene's `model` name.
    fn name(&self) -> &'static str;
    /// Field names, in storage order (`["eps", "rho", "phi"]` for the mixture).
    fn field_names(&self) -> &'static [&'static str];
    /// Number of fields.
    fn n_fields(&self) -> usize {
        self.field_names().len()
    }
    /// Whether field 0 is the strain (a mesh with memory) rather than a density.
    fn has_strain(&self) -> bool;
    /// Bulk viscosity η in `(1 − η∂xx) v = ∂x σ`.
    fn eta(&self) -> f64;
    /// Diffusion constant of the densities.
    fn diffusion(&self) -> f64;
    /// Homogeneous steady state, one value per field.
    fn steady_state(&self) -> Vec<f64>;
    /// Local stress σ(ε, ρ, φ) at every grid point.
    fn stress(&self, fields: &[&[f64]], out: &mut [f64]);
    /// Whether the densities have local source terms (turnover).
    fn has_sources(&self) -> bool;
    /// Local sources of the densities: `out[d]` for density `d` (field `d + 1` when there is a
    /// strain). `x` are the grid coordinates (models with walls use them).
    fn sources(&self, x: &[f64], fields: &[&[f64]], out: &mut [&mut [f64]]);
    /// Takes binding away outside a cell: adds −(1 − m) × (each species' binding term) to
    /// `out` (the sources), for a mask `m ∈ [0, 1]` on the grid, so that stresslets bind only
    /// where m > 0. A model without binding leaves the sources as they are.
    fn mask_binding(&self, _fields: &[&[f64]], _mask: &[f64], _out: &mut [&mut [f64]]) {}
    /// Linearisation M(q) about the homogeneous steady state (top-left `n_fields` block).
    fn linear_matrix(&self, q: f64) -> Mat3;
    /// The effective linear bulk modulus B̃0, where the model has one (contractile test).
    fn bt0(&self) -> Option<f64>;
    /// Upper end of the long-wavelength band used by the oscillation test of the phase table
    /// (`q*_c = (k1/D)^(1/4)` for the mixture); `None` uses every mode.
    fn oscillation_band(&self) -> Option<f64> {
        None
    }
    /// Named numbers of the model's linear theory worth printing next to the dispersion curve
    /// (band edges, critical wave vectors), each with a one-line meaning.
    fn linear_summary(&self) -> Vec<(&'static str, f64, &'static str)> {
        vec![]
    }
    /// The species densities as linear combinations of the density fields (rows over the
    /// densities): each must stay non-negative. Default: each density itself. The mixture's
    /// species are ρ1 = ρ + φ and ρ2 = ρ − φ.
    fn species(&self) -> Vec<Vec<f64>> {
        let nd = self.n_fields() - usize::from(self.has_strain());
        (0..nd)
            .map(|i| (0..nd).map(|j| f64::from(u8::from(i == j))).collect())
            .collect()
    }
    /// Whether the exact dynamics keeps the species non-negative from this state (binding
    /// rates non-negative everywhere); when it does not, positivity is not enforced.
    fn keeps_species_positive(&self, _fields: &[&[f64]]) -> bool {
        true
    }
    /// The local principal symbol `A∞(u) = lim M_u(q)/q²` of the equations linearised about the
    /// local state `u` (one value per field), when the highest derivatives are unbounded in q:
    /// only for η = 0 (with η > 0 every rate is bounded and this is `None`). An eigenvalue with
    /// positive real part means the evolution is locally ill posed there.
    fn principal_symbol(&self, _state: &[f64]) -> Option<Mat3> {
        None
    }
    /// Whether every eigenvalue of [`Model::principal_symbol`] at `state` surely has a negative
    /// real part (the local problem is well posed there with a clear margin). `false` when
    /// unsure, or without a principal symbol: then ask for the eigenvalues. The default asks
    /// Routh–Hurwitz ([`crate::eig::surely_stable`]); a model may answer in closed form.
    fn surely_well_posed_at(&self, state: &[f64]) -> bool {
        self.principal_symbol(state)
            .is_some_and(|a| crate::eig::surely_stable(&a, self.n_fields()))
    }
    /// The most negative physical rate on the grid, if any rate is negative.
    fn rate_check(&self, fields: &[&[f64]]) -> Option<RateViolation>;
    /// The largest local turnover (unbinding) rate on the grid and the index where it is, for
    /// models with turnover: the fastest local relaxation, which the explicit part of an IMEX
    /// step must follow (a step longer than about 3/rate is unstable there).
    fn turnover_rate_max(&self, _fields: &[&[f64]]) -> Option<(f64, usize)> {
        None
    }
    /// The part of [`Model::linear_matrix`] that comes from the local turnover (independent
    /// of q): what a stepper that splits the turnover off (`time.turnover = "split"`) takes
    /// out of its implicit operator. Zero for models without sources.
    fn turnover_matrix(&self) -> Mat3 {
        [[0.0; 3]; 3]
    }
    /// Advances the densities by `h` under the local turnover alone, the strain held (it does
    /// not change under turnover): the exact flow of `∂t u = sources(u)`, point by point.
    /// `x` are the grid coordinates. Returns false, leaving the fields as they are, for a
    /// model whose turnover has no such flow.
    fn turnover_flow(&self, _x: &[f64], _fields: &mut [&mut [f64]], _h: f64) -> bool {
        false
    }
}

/// `u(h)` of the scalar relaxation `u' = s − k u` from `u(0) = u0`, exactly and without
/// cancellation for any sign and size of `k h`: `u0 e^{−kh} + s h φ1(−kh)`, with
/// `φ1(z) = (e^z − 1)/z`.
pub fn relax(u0: f64, s: f64, k: f64, h: f64) -> f64 {
    let z = -k * h;
    let phi1 = if z.abs() < 1e-300 {
        1.0
    } else {
        z.exp_m1() / z
    };
    u0 * z.exp() + s * h * phi1
}
