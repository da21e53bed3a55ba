//! Closed walls as a mirror: a field on [0, L] with walls (v = 0, no flux) is extended
//! mirror-even to a periodic box of length 2L, u(2L − x) = u(x), and kept so. For values at the
//! cell centres (j + ½) L/n, mirror-evenness is "c_m e^{−i k_m x₀} is real" (x₀ the first
//! centre): [`Mirror::project`] imposes it after every step. The spectral and the finite-volume
//! discretisations share this.

use num_complex::Complex64 as C;

/// The mirror of a box with walls: e^{−i k_m x₀} per stored mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mirror {
    phase: Vec<C>,
}

impl Mirror {
    /// From the phases e^{−i k_m x₀} (each discretisation computes them on its own grid).
    pub fn new(phase: Vec<C>) -> Mirror {
        Mirror { phase }
    }

    /// The mirror-even extension of the `n` values `u` into `ext` (length 2n).
    pub fn extend(u: &[f64], ext: &mut [f64]) {
        let (n, ng) = (u.len(), ext.len());
        for j in 0..ng {
            ext[j] = if j < n { u[j] } else { u[ng - 1 - j] };
        }
    }

    /// Projects every field of the state `y` (fields of `nk` coefficients) onto the mirror-even
    /// ones.
    pub fn project(&self, y: &mut [C], nk: usize) {
        for chunk in y.chunks_mut(nk) {
            for (c, p) in chunk.iter_mut().zip(&self.phase) {
                let a = (*c * p).re;
                *c = C::new(a, 0.0) * p.conj();
            }
        }
    }
}

/// Why the initial fields do not fit a line's grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InitialError {
    /// The initial fields do not match the grid.
    #[error("initial field `{field}` has {got} values, the grid has {want}")]
    InitialLength {
        /// field name
        field: &'static str,
        /// values given
        got: usize,
        /// grid points (or cells)
        want: usize,
    },
    /// A value of the initial state is not finite.
    #[error("initial field `{field}` is not finite at x = {x:.6e}")]
    InitialNonFinite {
        /// field name
        field: &'static str,
        /// position
        x: f64,
    },
}

/// Why a grid of a plane or a box cannot be built: an unusable size or parameter, or initial
/// fields that do not fit it (the 2D and 3D steppers' error, `Spectral2dError` and
/// `Spectral3dError`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// A size or parameter is not usable.
    #[error("{key} = {value}: {message}")]
    Invalid {
        /// key
        key: &'static str,
        /// value
        value: String,
        /// constraint
        message: &'static str,
    },
    /// The initial fields do not fit the grid or are not finite.
    #[error("initial field `{field}`: {message}")]
    Initial {
        /// field
        field: &'static str,
        /// message
        message: String,
    },
}

/// Field `f` (named `name`) of `initial`, checked to hold one finite value per point of `x`.
///
/// # Errors
/// [`InitialError`] naming the field (and the first bad position).
pub fn initial_field<'a>(
    initial: &'a [Vec<f64>],
    f: usize,
    name: &'static str,
    x: &[f64],
) -> Result<&'a [f64], InitialError> {
    let u = initial.get(f).map(Vec::as_slice).unwrap_or(&[]);
    if u.len() != x.len() {
        return Err(InitialError::InitialLength {
            field: name,
            got: u.len(),
            want: x.len(),
        });
    }
    if let Some(j) = u.iter().position(|v| !v.is_finite()) {
        return Err(InitialError::InitialNonFinite {
            field: name,
            x: x[j],
        });
    }
    Ok(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extension_is_even_about_the_wall() {
        let mut ext = vec![0.0; 6];
        Mirror::extend(&[1.0, 2.0, 3.0], &mut ext);
        assert_eq!(ext, vec![1.0, 2.0, 3.0, 3.0, 2.0, 1.0]);
    }
}
