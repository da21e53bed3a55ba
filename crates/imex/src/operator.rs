//! The state's layout and the implicit operator, generic over the number of fields per mode.
//!
//! A state is a list of [`Component`]s (a field's Fourier coefficients, or a few scalars such
//! as a mean displacement) stored one after another. The implicit operator is a list of
//! [`Block`]s: a block couples coefficient `m` of each of its components through a small dense
//! real matrix `L_m`, for every mode `m` it covers. Coefficients no block covers are treated
//! explicitly only (their `L` is zero). The 1D steppers have one block over all fields; the 2D
//! stepper has the longitudinal block (ε, ρ, φ) and the transverse one (θ).

use crate::mat;
use num_complex::Complex64 as C;
use rayon::prelude::*;

const ZERO: C = C::new(0.0, 0.0);

/// One part of the state vector.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Component {
    /// Name (the field it holds).
    pub name: &'static str,
    /// Coefficients stored.
    pub len: usize,
}

/// Per-mode dense blocks of the implicit operator over some components.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// The components it couples, ascending.
    pub components: Vec<usize>,
    /// Modes it covers: coefficients `0..modes` of each component.
    pub modes: usize,
    /// `modes` row-major `b × b` matrices, `b = components.len()`.
    pub matrices: Vec<f64>,
}

impl Block {
    /// A block from one matrix per mode, each given as rows (`b` rows of `b` entries, the
    /// top-left of a larger array is fine: `b` is the number of components).
    pub fn from_rows<M: AsRef<[R]>, R: AsRef<[f64]>>(components: Vec<usize>, rows: &[M]) -> Block {
        let b = components.len();
        let mut matrices = Vec::with_capacity(rows.len() * b * b);
        for m in rows {
            let m = m.as_ref();
            for row in &m[..b] {
                matrices.extend_from_slice(&row.as_ref()[..b]);
            }
        }
        Block {
            components,
            modes: rows.len(),
            matrices,
        }
    }

    /// Size of each matrix.
    pub fn size(&self) -> usize {
        self.components.len()
    }

    /// The matrix of mode `m`, row-major.
    pub fn matrix(&self, m: usize) -> &[f64] {
        let b2 = self.size() * self.size();
        &self.matrices[m * b2..(m + 1) * b2]
    }
}

/// Most components one block may couple.
pub const MAX_BLOCK: usize = 8;

/// One term `n ae + l ai` of an ARK stage's combination ([`Operator::stage`]).
#[derive(Clone, Copy)]
pub struct StageTerm<'a> {
    /// explicit term of an earlier stage
    pub n: &'a [C],
    /// implicit term of an earlier stage
    pub l: &'a [C],
    /// its explicit coefficient (times h)
    pub ae: f64,
    /// its implicit coefficient (times h)
    pub ai: f64,
}

/// What a per-mode pass of the operator does.
#[derive(Clone, Copy)]
enum Kind {
    /// `out = L y`
    Apply,
    /// `out −= L y`
    Subtract,
    /// `out ← inverse · out`
    Solve,
}

/// Disjoint mutable views of the components `comps` (ascending) of `v`, each `modes` long.
fn views<'a>(
    v: &'a mut [C],
    offsets: &[usize],
    comps: &[usize],
    modes: usize,
) -> [&'a mut [C]; MAX_BLOCK] {
    let mut out: [&'a mut [C]; MAX_BLOCK] = Default::default();
    let mut rest = v;
    let mut consumed = 0;
    for (slot, &c) in out.iter_mut().zip(comps) {
        let (_, tail) = rest.split_at_mut(offsets[c] - consumed);
        let (mine, tail) = tail.split_at_mut(modes);
        consumed = offsets[c] + modes;
        *slot = mine;
        rest = tail;
    }
    out
}

/// [`views`] as an array of exactly `N` slices (`N` = the number of components).
fn views_n<'a, const N: usize>(
    v: &'a mut [C],
    offsets: &[usize],
    comps: &[usize],
    modes: usize,
) -> [&'a mut [C]; N] {
    let mut it = views(v, offsets, comps, modes).into_iter();
    std::array::from_fn(|_| it.next().unwrap_or_default())
}

/// The same chunks of [`CHUNK`] modes of every view, zipped: the tasks of a parallel pass.
fn chunked_views<const N: usize>(parts: [&mut [C]; N]) -> Vec<[&mut [C]; N]> {
    let mut ps = parts.into_iter();
    let mut its: [std::slice::ChunksMut<'_, C>; N] =
        std::array::from_fn(|_| ps.next().unwrap_or_default().chunks_mut(CHUNK));
    let mut out = vec![];
    loop {
        let next: [Option<&mut [C]>; N] = std::array::from_fn(|g| its[g].next());
        if next.iter().any(Option::is_none) {
            break;
        }
        out.push(next.map(Option::unwrap_or_default));
    }
    out
}

/// Read-only views of the components `comps` of `y`, each `modes` long.
fn sources<'a>(
    y: &'a [C],
    offsets: &[usize],
    comps: &[usize],
    modes: usize,
) -> [&'a [C]; MAX_BLOCK] {
    let mut out: [&'a [C]; MAX_BLOCK] = Default::default();
    for (slot, &c) in out.iter_mut().zip(comps) {
        *slot = &y[offsets[c]..offsets[c] + modes];
    }
    out
}

/// `out_f = Σ_g a[f][g] x_g` for a `b × b` row-major `a`. For b = 3 the sums are written out
/// (the order the 1D steppers have always used); otherwise they start from zero.
#[inline]
fn mat_vec(a: &[f64], x: &[C], out: &mut [C]) {
    let b = x.len();
    if b == 3 {
        out[0] = x[0] * a[0] + x[1] * a[1] + x[2] * a[2];
        out[1] = x[0] * a[3] + x[1] * a[4] + x[2] * a[5];
        out[2] = x[0] * a[6] + x[1] * a[7] + x[2] * a[8];
        return;
    }
    for f in 0..b {
        let mut s = ZERO;
        for g in 0..b {
            s += x[g] * a[f * b + g];
        }
        out[f] = s;
    }
}

/// Σ_g a[f][g] x_g, every sum started from zero (the order of an explicit N = F − L y).
#[inline]
fn mat_vec_from_zero(a: &[f64], x: &[C], out: &mut [C]) {
    let b = x.len();
    for f in 0..b {
        let mut s = ZERO;
        for g in 0..b {
            s += x[g] * a[f * b + g];
        }
        out[f] = s;
    }
}

/// `v[k] = y[q0 + k] + Σ_j (n_j ae_j + l_j ai_j)[q0 + k]` for a run of coefficients, term after
/// term over contiguous slices (loops the compiler vectorises). Each coefficient sees `y`, then
/// each term `n ae + l ai` added in order (`y + t` for the first is `v = y; v += t`): the same
/// bits as combining one coefficient at a time.
fn combine_run(y: &[C], terms: &[StageTerm<'_>], q0: usize, v: &mut [C]) {
    let w = v.len();
    let yq = &y[q0..q0 + w];
    let Some((first, rest)) = terms.split_first() else {
        v.copy_from_slice(yq);
        return;
    };
    let (n, l) = (&first.n[q0..q0 + w], &first.l[q0..q0 + w]);
    for (((v, y), n), l) in v.iter_mut().zip(yq).zip(n).zip(l) {
        *v = *y + (*n * first.ae + *l * first.ai);
    }
    for t in rest {
        let (n, l) = (&t.n[q0..q0 + w], &t.l[q0..q0 + w]);
        for ((v, n), l) in v.iter_mut().zip(n).zip(l) {
            *v += *n * t.ae + *l * t.ai;
        }
    }
}

/// How per-mode loops run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parallelism {
    /// One thread.
    #[default]
    Serial,
    /// rayon's current pool, in fixed chunks of modes: every coefficient is computed by the
    /// same operations in the same order whatever the thread count, so results do not depend
    /// on it.
    Threads,
}

/// Modes per parallel task.
pub const CHUNK: usize = 4096;

/// Modes whose stage combination [`Operator::stage`] forms at once (on the stack: 2 KiB per
/// component).
const STAGE_RUN: usize = 128;

/// The operator with its layout: offsets of the components, the blocks, and the inverses of
/// `(a I − h L)` for the current `(a, h)`.
#[derive(Debug, Clone)]
pub struct Operator {
    /// Start of each component in the state.
    pub offsets: Vec<usize>,
    /// State length.
    pub size: usize,
    blocks: Vec<Block>,
    inverses: Vec<Vec<f64>>,
    key: (f64, f64),
    /// ranges of the state no block covers
    uncovered: Vec<(usize, usize)>,
    /// How the per-mode loops run.
    pub parallel: Parallelism,
}

impl Operator {
    /// The operator over `components` with `blocks`.
    ///
    /// # Panics
    /// If a block names a component that does not exist, is not ascending, or covers more
    /// modes than one of its components holds.
    pub fn new(components: &[Component], blocks: Vec<Block>, parallel: Parallelism) -> Operator {
        let mut offsets = Vec::with_capacity(components.len());
        let mut size = 0;
        for c in components {
            offsets.push(size);
            size += c.len;
        }
        for b in &blocks {
            assert!(
                (1..=MAX_BLOCK).contains(&b.size()),
                "Operator: a block couples 1 to {MAX_BLOCK} components"
            );
            assert!(
                b.components.windows(2).all(|w| w[0] < w[1]),
                "Operator: block components must ascend"
            );
            for &c in &b.components {
                assert!(
                    c < components.len() && components[c].len >= b.modes,
                    "Operator: block over a missing or short component"
                );
            }
            assert_eq!(b.matrices.len(), b.modes * b.size() * b.size());
        }
        let inverses = blocks.iter().map(|b| vec![0.0; b.matrices.len()]).collect();
        let mut covered = vec![false; size];
        for b in &blocks {
            for &c in &b.components {
                covered[offsets[c]..offsets[c] + b.modes].fill(true);
            }
        }
        let mut uncovered = vec![];
        let mut q = 0;
        while q < size {
            if covered[q] {
                q += 1;
                continue;
            }
            let start = q;
            while q < size && !covered[q] {
                q += 1;
            }
            uncovered.push((start, q));
        }
        Operator {
            offsets,
            size,
            blocks,
            inverses,
            key: (f64::NAN, f64::NAN),
            uncovered,
            parallel,
        }
    }

    fn threaded(&self, modes: usize) -> bool {
        self.parallel == Parallelism::Threads && modes >= CHUNK
    }

    /// Runs `kind` over every mode of block `bi`: `out` in place, reading `y` (apply,
    /// subtract) or `out` itself (solve). Dispatches to a kernel compiled for the block's size
    /// (1, 2 and 3 are the sizes the steppers use; others take the general one).
    fn block_op(&self, bi: usize, kind: Kind, y: &[C], out: &mut [C]) {
        match self.blocks[bi].size() {
            1 => self.block_op_n::<1>(bi, kind, y, out),
            2 => self.block_op_n::<2>(bi, kind, y, out),
            3 => self.block_op_n::<3>(bi, kind, y, out),
            4 => self.block_op_n::<4>(bi, kind, y, out),
            5 => self.block_op_n::<5>(bi, kind, y, out),
            6 => self.block_op_n::<6>(bi, kind, y, out),
            7 => self.block_op_n::<7>(bi, kind, y, out),
            _ => self.block_op_n::<8>(bi, kind, y, out),
        }
    }

    /// [`Operator::block_op`] for blocks of `N` components: per mode, the `N` values are
    /// gathered, multiplied by the mode's matrix (`L`, or the inverse for a solve) with the
    /// sums in the order of [`mat_vec`] / [`mat_vec_from_zero`], and written back. The modes
    /// run in fixed chunks on rayon's pool when threaded, so results do not depend on it.
    fn block_op_n<const N: usize>(&self, bi: usize, kind: Kind, y: &[C], out: &mut [C]) {
        let b = &self.blocks[bi];
        debug_assert_eq!(b.size(), N);
        let mats: &[f64] = match kind {
            Kind::Solve => &self.inverses[bi],
            _ => &b.matrices,
        };
        let src: [&[C]; N] = match kind {
            Kind::Solve => [&[]; N],
            _ => {
                let s = sources(y, &self.offsets, &b.components, b.modes);
                std::array::from_fn(|g| s[g])
            }
        };
        let mut parts = views_n::<N>(out, &self.offsets, &b.components, b.modes);
        let run = |base: usize, parts: &mut [&mut [C]; N]| {
            let len = parts[0].len();
            for k in 0..len {
                let m = base + k;
                let a = &mats[m * N * N..(m + 1) * N * N];
                let x: [C; N] = match kind {
                    Kind::Solve => std::array::from_fn(|g| parts[g][k]),
                    _ => std::array::from_fn(|g| src[g][m]),
                };
                let mut r = [ZERO; N];
                match kind {
                    Kind::Apply => mat_vec(a, &x, &mut r),
                    _ => mat_vec_from_zero(a, &x, &mut r),
                }
                for (p, r) in parts.iter_mut().zip(r) {
                    match kind {
                        Kind::Subtract => p[k] -= r,
                        _ => p[k] = r,
                    }
                }
            }
        };
        if self.threaded(b.modes) {
            // the same chunks of every component, zipped
            chunked_views(parts)
                .into_par_iter()
                .enumerate()
                .for_each(|(i, mut parts)| run(i * CHUNK, &mut parts));
        } else {
            run(0, &mut parts);
        }
    }

    /// One implicit stage of an additive Runge–Kutta step, fused into a single pass over the
    /// state: for every coefficient, `v = y + Σ_j (n_j ae_j + l_j ai_j)` (the terms added in
    /// order), then per mode `ys = (a I − h L)⁻¹ v` and `ly = L ys`. The same operations, in
    /// the same order, as forming `v`, [`Operator::solve`] and [`Operator::apply`] one after
    /// another, so the same bits; one read of each input and one write of each output instead
    /// of four passes.
    pub fn stage(&self, y: &[C], terms: &[StageTerm<'_>], ys: &mut [C], ly: &mut [C]) {
        let a = self.key.0;
        for &(start, end) in &self.uncovered {
            let v = &mut ys[start..end];
            combine_run(y, terms, start, v);
            if a != 1.0 {
                for z in v.iter_mut() {
                    *z /= a;
                }
            }
            ly[start..end].fill(ZERO);
        }
        for bi in 0..self.blocks.len() {
            match self.blocks[bi].size() {
                1 => self.stage_n::<1>(bi, y, terms, ys, ly),
                2 => self.stage_n::<2>(bi, y, terms, ys, ly),
                3 => self.stage_n::<3>(bi, y, terms, ys, ly),
                4 => self.stage_n::<4>(bi, y, terms, ys, ly),
                5 => self.stage_n::<5>(bi, y, terms, ys, ly),
                6 => self.stage_n::<6>(bi, y, terms, ys, ly),
                7 => self.stage_n::<7>(bi, y, terms, ys, ly),
                _ => self.stage_n::<8>(bi, y, terms, ys, ly),
            }
        }
    }

    /// [`Operator::stage`] over block `bi` of `N` components. The combination is formed a
    /// run of [`STAGE_RUN`] modes at a time, term after term over contiguous slices (loops the
    /// compiler vectorises, without a bounds check per term and coefficient), then each mode
    /// is solved and multiplied by L from the run's values. Every coefficient still sees
    /// `y`, then the terms in order, each as `n ae + l ai` added to it: the same bits as
    /// combining one coefficient at a time.
    fn stage_n<const N: usize>(
        &self,
        bi: usize,
        y: &[C],
        terms: &[StageTerm<'_>],
        ys: &mut [C],
        ly: &mut [C],
    ) {
        let b = &self.blocks[bi];
        let (inv, mats) = (&self.inverses[bi], &b.matrices);
        let off: [usize; N] = std::array::from_fn(|g| self.offsets[b.components[g]]);
        let ysp = views_n::<N>(ys, &self.offsets, &b.components, b.modes);
        let lyp = views_n::<N>(ly, &self.offsets, &b.components, b.modes);
        let run = |base: usize, ysp: &mut [&mut [C]; N], lyp: &mut [&mut [C]; N]| {
            let len = ysp[0].len();
            let mut v = [[ZERO; STAGE_RUN]; N];
            let mut k0 = 0;
            while k0 < len {
                let w = STAGE_RUN.min(len - k0);
                let m0 = base + k0;
                for (vg, &o) in v.iter_mut().zip(&off) {
                    combine_run(y, terms, o + m0, &mut vg[..w]);
                }
                for k in 0..w {
                    let m = m0 + k;
                    let x: [C; N] = std::array::from_fn(|g| v[g][k]);
                    let mut xs = [ZERO; N];
                    mat_vec_from_zero(&inv[m * N * N..(m + 1) * N * N], &x, &mut xs);
                    let mut lx = [ZERO; N];
                    mat_vec(&mats[m * N * N..(m + 1) * N * N], &xs, &mut lx);
                    for g in 0..N {
                        ysp[g][k0 + k] = xs[g];
                        lyp[g][k0 + k] = lx[g];
                    }
                }
                k0 += w;
            }
        };
        if self.threaded(b.modes) {
            chunked_views(ysp)
                .into_par_iter()
                .zip(chunked_views(lyp))
                .enumerate()
                .for_each(|(i, (mut a, mut b))| run(i * CHUNK, &mut a, &mut b));
        } else {
            let (mut a, mut b) = (ysp, lyp);
            run(0, &mut a, &mut b);
        }
    }

    /// `out = L y` (zero where no block acts).
    pub fn apply(&self, y: &[C], out: &mut [C]) {
        out.fill(ZERO);
        for bi in 0..self.blocks.len() {
            self.block_op(bi, Kind::Apply, y, out);
        }
    }

    /// `out −= L y`: the explicit remainder N = F − L y from a full right-hand side F in `out`.
    pub fn subtract(&self, y: &[C], out: &mut [C]) {
        for bi in 0..self.blocks.len() {
            self.block_op(bi, Kind::Subtract, y, out);
        }
    }

    /// Makes the inverses of `(a I − h L)` current (kept until `(a, h)` changes).
    pub fn prepare(&mut self, a: f64, h: f64) {
        if self.key == (a, h) {
            return;
        }
        let parallel = self.parallel == Parallelism::Threads;
        for (b, inv) in self.blocks.iter().zip(self.inverses.iter_mut()) {
            let n = b.size();
            // each mode's inverse alone: chunks on rayon's pool give the same bits
            let run = |c: usize, inv: &mut [f64]| {
                for (k, out) in inv.chunks_exact_mut(n * n).enumerate() {
                    invert_shifted(b.matrix(c * CHUNK + k), n, a, h, out);
                }
            };
            if parallel && b.modes >= CHUNK {
                inv.par_chunks_mut(CHUNK * n * n)
                    .enumerate()
                    .for_each(|(c, inv)| run(c, inv));
            } else {
                run(0, inv);
            }
        }
        self.key = (a, h);
    }

    /// `v ← (a I − h L)⁻¹ v` for the `(a, h)` of the last [`Operator::prepare`]; coefficients no
    /// block covers are divided by `a`.
    pub fn solve(&self, v: &mut [C]) {
        let a = self.key.0;
        if a != 1.0 {
            for &(start, end) in &self.uncovered {
                for z in &mut v[start..end] {
                    *z /= a;
                }
            }
        }
        for bi in 0..self.blocks.len() {
            // the sums of the 1D steppers' solve, in their order (from zero)
            self.block_op(bi, Kind::Solve, &[], v);
        }
    }
}

/// `out = (a I − h M)⁻¹` for an `n × n` row-major `M`; where that is singular (h M with an
/// eigenvalue exactly `a`), `I/a`.
fn invert_shifted(m: &[f64], n: usize, a: f64, h: f64, out: &mut [f64]) {
    if n <= 3 {
        let mut m3 = [[0.0; 3]; 3];
        for i in 0..n {
            m3[i][..n].copy_from_slice(&m[i * n..(i + 1) * n]);
        }
        let r = mat::inv(&mat::shifted(&m3, n, a, h), n);
        for i in 0..n {
            for j in 0..n {
                out[i * n + j] = match &r {
                    Some(r) => r[i][j],
                    None if i == j => 1.0 / a,
                    None => 0.0,
                };
            }
        }
        return;
    }
    // Gauss–Jordan with partial pivoting for larger blocks
    let mut w: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = (k / n, k % n);
            -h * m[k] + if i == j { a } else { 0.0 }
        })
        .collect();
    out.fill(0.0);
    for i in 0..n {
        out[i * n + i] = 1.0;
    }
    for col in 0..n {
        let p = (col..n)
            .max_by(|&r, &s| w[r * n + col].abs().total_cmp(&w[s * n + col].abs()))
            .unwrap_or(col);
        let piv = w[p * n + col];
        if piv == 0.0 || !piv.is_finite() {
            out.fill(0.0);
            for i in 0..n {
                out[i * n + i] = 1.0 / a;
            }
            return;
        }
        for j in 0..n {
            w.swap(col * n + j, p * n + j);
            out.swap(col * n + j, p * n + j);
        }
        for j in 0..n {
            w[col * n + j] /= piv;
            out[col * n + j] /= piv;
        }
        for r in 0..n {
            if r != col {
                let f = w[r * n + col];
                if f != 0.0 {
                    for j in 0..n {
                        w[r * n + j] -= f * w[col * n + j];
                        out[r * n + j] -= f * out[col * n + j];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A deterministic value in [−0.5, 0.5) (the crate's tests share it).
    pub(crate) fn lcg(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// A 4-field block solved by (a I − h L)⁻¹ returns x with (a I − h L) x = v, and the same
    /// state split over threads gives the same bits.
    #[test]
    fn blocks_of_any_size_solve_exactly_and_independently_of_threads() {
        let mut s = 7u64;
        let modes = 2 * CHUNK + 5;
        let comps: Vec<Component> = ["a", "b", "c", "d", "mean"]
            .iter()
            .map(|n| Component {
                name: n,
                len: if *n == "mean" { 2 } else { modes },
            })
            .collect();
        let mats: Vec<f64> = (0..modes * 16).map(|_| lcg(&mut s)).collect();
        let block = Block {
            components: vec![0, 1, 2, 3],
            modes,
            matrices: mats,
        };
        let v: Vec<C> = (0..4 * modes + 2)
            .map(|_| C::new(lcg(&mut s), lcg(&mut s)))
            .collect();
        let mut results = vec![];
        for par in [Parallelism::Serial, Parallelism::Threads] {
            let mut op = Operator::new(&comps, vec![block.clone()], par);
            op.prepare(1.5, 0.3);
            let mut x = v.clone();
            op.solve(&mut x);
            let mut lx = vec![ZERO; x.len()];
            op.apply(&x, &mut lx);
            for q in 0..x.len() {
                let back = x[q] * 1.5 - lx[q] * 0.3;
                assert!((back - v[q]).norm() < 1e-9 * (1.0 + v[q].norm()), "at {q}");
            }
            results.push(x);
        }
        assert_eq!(results[0], results[1]);
    }

    /// [`Operator::stage`] forms the combination a run of modes at a time; it must give the
    /// same bits as combining coefficient by coefficient, then [`Operator::solve`], then
    /// [`Operator::apply`]: with 0 to 5 earlier stages, blocks of 3 and 1 components and an
    /// uncovered one, over a number of modes that ends inside a run and crosses a parallel
    /// chunk, on one thread and on the pool.
    #[test]
    fn a_stage_is_the_same_bits_as_combining_then_solving_then_applying() {
        let mut s = 11u64;
        let modes = CHUNK + 2 * STAGE_RUN + 7;
        let comps: Vec<Component> = ["e", "r", "p", "t", "mean"]
            .iter()
            .map(|n| Component {
                name: n,
                len: if *n == "mean" { 2 } else { modes },
            })
            .collect();
        let size = 4 * modes + 2;
        let block = |comps: Vec<usize>, s: &mut u64| {
            let b = comps.len();
            Block {
                components: comps,
                modes,
                matrices: (0..modes * b * b).map(|_| lcg(s)).collect(),
            }
        };
        let blocks = vec![block(vec![0, 1, 2], &mut s), block(vec![3], &mut s)];
        let vec_of =
            |s: &mut u64| -> Vec<C> { (0..size).map(|_| C::new(lcg(s), lcg(s))).collect() };
        let y = vec_of(&mut s);
        let (ns, ls): (Vec<Vec<C>>, Vec<Vec<C>>) =
            (0..5).map(|_| (vec_of(&mut s), vec_of(&mut s))).unzip();
        let coef: Vec<(f64, f64)> = (0..5).map(|_| (lcg(&mut s), lcg(&mut s))).collect();
        for par in [Parallelism::Serial, Parallelism::Threads] {
            let mut op = Operator::new(&comps, blocks.clone(), par);
            op.prepare(1.0, 0.27);
            for i in 0..=5 {
                let terms: Vec<StageTerm<'_>> = (0..i)
                    .map(|j| StageTerm {
                        n: &ns[j],
                        l: &ls[j],
                        ae: coef[j].0,
                        ai: coef[j].1,
                    })
                    .collect();
                let mut want: Vec<C> = (0..size)
                    .map(|q| {
                        let mut v = y[q];
                        for t in &terms {
                            v += t.n[q] * t.ae + t.l[q] * t.ai;
                        }
                        v
                    })
                    .collect();
                op.solve(&mut want);
                let mut want_l = vec![ZERO; size];
                op.apply(&want, &mut want_l);
                let (mut ys, mut ly) = (vec![ZERO; size], vec![ZERO; size]);
                op.stage(&y, &terms, &mut ys, &mut ly);
                assert_eq!(ys, want, "{par:?}, {i} terms: the stage");
                assert_eq!(ly, want_l, "{par:?}, {i} terms: L times the stage");
            }
        }
    }

    #[test]
    fn a_three_block_over_separated_components_leaves_the_others_alone() {
        let comps: Vec<Component> = ["e", "t", "r", "p"]
            .iter()
            .map(|n| Component { name: n, len: 3 })
            .collect();
        let rows: Vec<[[f64; 3]; 3]> = (0..3)
            .map(|m| [[1.0 + m as f64, 0.5, 0.0], [0.0, 2.0, 0.1], [0.2, 0.0, 3.0]])
            .collect();
        let op = Operator::new(
            &comps,
            vec![Block::from_rows(vec![0, 2, 3], &rows)],
            Parallelism::Serial,
        );
        let y: Vec<C> = (0..12).map(|q| C::new(q as f64, 0.0)).collect();
        let mut out = vec![ZERO; 12];
        op.apply(&y, &mut out);
        // component t (3..6) has no block
        assert!(out[3..6].iter().all(|z| *z == ZERO));
        // mode 1: y = (1, 7, 10) over (e, r, p)
        assert_eq!(out[1].re, 2.0 * 1.0 + 0.5 * 7.0);
        assert_eq!(out[7].re, 2.0 * 7.0 + 0.1 * 10.0);
        assert_eq!(out[10].re, 0.2 * 1.0 + 3.0 * 10.0);
    }
}
