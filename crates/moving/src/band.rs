//! Banded LU with partial pivoting (the LAPACK `gbtrf`/`gbtrs` scheme), and the periodic
//! ("cyclic banded") systems of a periodic moving mesh solved through a small dense border: the
//! unknowns of the last nodes couple to those of the first across the seam, so they are taken
//! out as a border, the interior stays banded, and the border's Schur complement is dense and
//! small (a few nodes' unknowns).
//!
//! Everything here is deterministic (one thread, one order of operations): a resumed run
//! repeats its factorisations bit for bit.

/// A square banded matrix with `kl` sub- and `ku` super-diagonals, stored by rows with room
/// for the fill of partial pivoting (`kl` more super-diagonals).
#[derive(Debug, Clone)]
pub struct Banded {
    n: usize,
    kl: usize,
    ku: usize,
    /// row-major: row `i` holds columns `i − kl ..= i + ku + kl` at offsets `0 ..= 2 kl + ku`
    a: Vec<f64>,
    piv: Vec<usize>,
    factored: bool,
}

impl Banded {
    /// A zero `n × n` matrix with `kl` sub- and `ku` super-diagonals.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        Banded {
            n,
            kl,
            ku,
            a: vec![0.0; n * (2 * kl + ku + 1)],
            piv: vec![0; n],
            factored: false,
        }
    }

    fn width(&self) -> usize {
        2 * self.kl + self.ku + 1
    }

    /// The order.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Whether (i, j) lies inside the band.
    pub fn in_band(&self, i: usize, j: usize) -> bool {
        j + self.kl >= i && j <= i + self.ku
    }

    /// Entry (i, j), which must lie inside the band.
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(self.in_band(i, j), "({i}, {j}) outside the band");
        let w = self.width();
        self.a[i * w + (j + self.kl - i)] = v;
    }

    /// Adds to entry (i, j), which must lie inside the band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(self.in_band(i, j), "({i}, {j}) outside the band");
        let w = self.width();
        self.a[i * w + (j + self.kl - i)] += v;
    }

    /// Entry (i, j) (zero outside the band) of the matrix before factorisation.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if !self.in_band(i, j) {
            return 0.0;
        }
        self.a[i * self.width() + (j + self.kl - i)]
    }

    /// Every entry set to zero (the storage kept), ready to be filled again.
    pub fn clear(&mut self) {
        self.a.fill(0.0);
        self.factored = false;
    }

    /// Factors in place: P A = L U, with row interchanges within the `kl` rows below.
    ///
    /// # Errors
    /// The column of an exactly singular pivot.
    pub fn factor(&mut self) -> Result<(), usize> {
        let (n, kl, w) = (self.n, self.kl, self.width());
        // element (i, j) lives at i*w + j + kl - i
        let at = |i: usize, j: usize| i * w + j + kl - i;
        for k in 0..n {
            // the pivot among rows k ..= k + kl
            let last = (k + kl).min(n - 1);
            let mut p = k;
            let mut best = self.a[at(k, k)].abs();
            for i in k + 1..=last {
                let v = self.a[at(i, k)].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            self.piv[k] = p;
            if best == 0.0 {
                return Err(k);
            }
            // columns a row of U can reach after interchanges
            let jmax = (k + self.ku + kl).min(n - 1);
            if p != k {
                for j in k..=jmax {
                    self.a.swap(at(k, j), at(p, j));
                }
            }
            let pivot = self.a[at(k, k)];
            for i in k + 1..=last {
                let l = self.a[at(i, k)] / pivot;
                self.a[at(i, k)] = l;
                if l != 0.0 {
                    for j in k + 1..=jmax {
                        let u = self.a[at(k, j)];
                        self.a[at(i, j)] -= l * u;
                    }
                }
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b in place with the factors of [`Banded::factor`].
    pub fn solve(&self, b: &mut [f64]) {
        debug_assert!(self.factored);
        let (n, kl, w) = (self.n, self.kl, self.width());
        let at = |i: usize, j: usize| i * w + j + kl - i;
        for k in 0..n {
            let p = self.piv[k];
            if p != k {
                b.swap(k, p);
            }
            let bk = b[k];
            if bk != 0.0 {
                for i in k + 1..=(k + kl).min(n - 1) {
                    b[i] -= self.a[at(i, k)] * bk;
                }
            }
        }
        let reach = self.ku + kl;
        for k in (0..n).rev() {
            let mut s = b[k];
            for j in k + 1..=(k + reach).min(n - 1) {
                s -= self.a[at(k, j)] * b[j];
            }
            b[k] = s / self.a[at(k, k)];
        }
    }
}

/// A periodic block-banded system: `nodes` nodes of `m` unknowns each, every node coupled to
/// the nodes up to `reach` away around the ring. Solved as a banded interior plus a dense
/// border of the last `reach` nodes.
#[derive(Debug, Clone)]
pub struct Periodic {
    nodes: usize,
    m: usize,
    reach: usize,
    /// the interior (nodes `0 .. nodes − reach`), banded
    inner: Banded,
    /// interior rows × border columns, dense (row-major, `nb` columns)
    right: Vec<f64>,
    /// border rows × interior columns, dense (row-major)
    bottom: Vec<f64>,
    /// border × border, dense; after factoring, its Schur complement's LU
    corner: Vec<f64>,
    corner_piv: Vec<usize>,
    /// A_II⁻¹ A_IB after factoring (interior × border, column-major: one column per border
    /// unknown)
    inv_right: Vec<f64>,
}

impl Periodic {
    /// A zero system of `nodes` nodes with `m` unknowns each, coupled up to `reach` nodes away
    /// (`nodes > 2 reach + 1`).
    pub fn zeros(nodes: usize, m: usize, reach: usize) -> Self {
        assert!(nodes > 2 * reach + 1, "too few nodes for the stencil");
        let ni = (nodes - reach) * m;
        let nb = reach * m;
        let b = m * (reach + 1) - 1;
        Periodic {
            nodes,
            m,
            reach,
            inner: Banded::zeros(ni, b, b),
            right: vec![0.0; ni * nb],
            bottom: vec![0.0; nb * ni],
            corner: vec![0.0; nb * nb],
            corner_piv: vec![0; nb],
            inv_right: vec![0.0; ni * nb],
        }
    }

    /// Unknowns in all.
    pub fn len(&self) -> usize {
        self.nodes * self.m
    }

    /// Whether there are no unknowns (never: see [`Periodic::zeros`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every entry zero again.
    pub fn clear(&mut self) {
        self.inner.clear();
        self.right.fill(0.0);
        self.bottom.fill(0.0);
        self.corner.fill(0.0);
    }

    /// Adds `v` to entry (row unknown `i`, column unknown `j`), unknown `k` being unknown
    /// `k % m` of node `k / m`. The two nodes must be within `reach` of each other around the
    /// ring.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let ni = (self.nodes - self.reach) * self.m;
        let nb = self.reach * self.m;
        match (i < ni, j < ni) {
            (true, true) => self.inner.add(i, j, v),
            (true, false) => self.right[i * nb + (j - ni)] += v,
            (false, true) => self.bottom[(i - ni) * ni + j] += v,
            (false, false) => self.corner[(i - ni) * nb + (j - ni)] += v,
        }
    }

    /// Factors the system: the interior's LU, A_II⁻¹ A_IB, and the Schur complement's LU.
    ///
    /// # Errors
    /// The unknown where a pivot was exactly zero.
    pub fn factor(&mut self) -> Result<(), usize> {
        let ni = (self.nodes - self.reach) * self.m;
        let nb = self.reach * self.m;
        self.inner.factor()?;
        // only the first and last `reach` interior nodes couple to the border
        let mut col = vec![0.0; ni];
        for c in 0..nb {
            for (i, v) in col.iter_mut().enumerate() {
                *v = self.right[i * nb + c];
            }
            self.inner.solve(&mut col);
            self.inv_right[c * ni..(c + 1) * ni].copy_from_slice(&col);
        }
        // S = A_BB − A_BI (A_II⁻¹ A_IB)
        for r in 0..nb {
            let row = &self.bottom[r * ni..(r + 1) * ni];
            for c in 0..nb {
                let x = &self.inv_right[c * ni..(c + 1) * ni];
                let mut s = 0.0;
                for (a, b) in row.iter().zip(x) {
                    if *a != 0.0 {
                        s += a * b;
                    }
                }
                self.corner[r * nb + c] -= s;
            }
        }
        dense_lu(&mut self.corner, &mut self.corner_piv, nb).map_err(|k| ni + k)
    }

    /// Solves in place with the factors.
    pub fn solve(&self, b: &mut [f64]) {
        let ni = (self.nodes - self.reach) * self.m;
        let nb = self.reach * self.m;
        let (bi, bb) = b.split_at_mut(ni);
        self.inner.solve(bi);
        // border: S x_B = b_B − A_BI A_II⁻¹ b_I
        for (r, v) in bb.iter_mut().enumerate() {
            let row = &self.bottom[r * ni..(r + 1) * ni];
            let mut s = 0.0;
            for (a, x) in row.iter().zip(bi.iter()) {
                if *a != 0.0 {
                    s += a * x;
                }
            }
            *v -= s;
        }
        dense_solve(&self.corner, &self.corner_piv, nb, bb);
        // interior: x_I = A_II⁻¹ b_I − (A_II⁻¹ A_IB) x_B
        for (c, xb) in bb.iter().enumerate() {
            if *xb != 0.0 {
                let x = &self.inv_right[c * ni..(c + 1) * ni];
                for (v, a) in bi.iter_mut().zip(x) {
                    *v -= a * xb;
                }
            }
        }
    }
}

/// Dense LU with partial pivoting of an `n × n` row-major matrix, in place.
fn dense_lu(a: &mut [f64], piv: &mut [usize], n: usize) -> Result<(), usize> {
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            if a[i * n + k].abs() > best {
                best = a[i * n + k].abs();
                p = i;
            }
        }
        piv[k] = p;
        if best == 0.0 {
            return Err(k);
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        for i in k + 1..n {
            let l = a[i * n + k] / a[k * n + k];
            a[i * n + k] = l;
            for j in k + 1..n {
                a[i * n + j] -= l * a[k * n + j];
            }
        }
    }
    Ok(())
}

/// Solves with [`dense_lu`]'s factors. Its interchanges swap whole rows (the multipliers
/// too), so P is applied to b first and L then has the final row order.
fn dense_solve(a: &[f64], piv: &[usize], n: usize, b: &mut [f64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for k in 0..n {
        for i in k + 1..n {
            b[i] -= a[i * n + k] * b[k];
        }
    }
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s -= a[k * n + j] * b[j];
        }
        b[k] = s / a[k * n + k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random number in [−1, 1) from an index (SplitMix64).
    fn r(i: u64) -> f64 {
        let mut z = i.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn dense_reference(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
        let n = b.len();
        let mut m: Vec<f64> = a.iter().flatten().copied().collect();
        let mut piv = vec![0; n];
        dense_lu(&mut m, &mut piv, n).expect("regular");
        let mut x = b.to_vec();
        dense_solve(&m, &piv, n, &mut x);
        x
    }

    #[test]
    fn banded_lu_with_pivoting_solves_as_dense_lu_does() {
        let (n, kl, ku) = (40, 3, 2);
        let mut band = Banded::zeros(n, kl, ku);
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                // a weak diagonal: pivoting is needed
                let v = r((i * n + j) as u64) + if i == j { 0.1 } else { 0.0 };
                band.set(i, j, v);
                dense[i][j] = v;
            }
        }
        let b: Vec<f64> = (0..n).map(|i| r(1000 + i as u64)).collect();
        let want = dense_reference(&dense, &b);
        band.factor().expect("regular");
        let mut x = b.clone();
        band.solve(&mut x);
        for (a, w) in x.iter().zip(&want) {
            assert!((a - w).abs() <= 1e-9 * w.abs().max(1.0), "{a} vs {w}");
        }
    }

    #[test]
    fn a_periodic_block_banded_system_solves_as_dense_lu_does() {
        let (nodes, m, reach) = (12, 3, 2);
        let n = nodes * m;
        let mut sys = Periodic::zeros(nodes, m, reach);
        let mut dense = vec![vec![0.0; n]; n];
        for node in 0..nodes {
            for d in -(reach as i64)..=(reach as i64) {
                let other = (node as i64 + d).rem_euclid(nodes as i64) as usize;
                for a in 0..m {
                    for b in 0..m {
                        let (i, j) = (node * m + a, other * m + b);
                        let v = r((i * n + j) as u64) + if i == j { 4.0 } else { 0.0 };
                        sys.add(i, j, v);
                        dense[i][j] += v;
                    }
                }
            }
        }
        let b: Vec<f64> = (0..n).map(|i| r(5000 + i as u64)).collect();
        let want = dense_reference(&dense, &b);
        sys.factor().expect("regular");
        let mut x = b.clone();
        sys.solve(&mut x);
        for (a, w) in x.iter().zip(&want) {
            assert!((a - w).abs() <= 1e-10 * w.abs().max(1.0), "{a} vs {w}");
        }
    }
}
