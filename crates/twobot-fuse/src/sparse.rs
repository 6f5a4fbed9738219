//! The normal equations `H δ = −g` of the linearized graph, in 3×3 blocks per pose, factored by
//! faer's sparse LDLᵀ (simplicial, fill-reducing AMD ordering, the symbolic part computed once
//! per graph), and the selected inverse of `H` on the factor's pattern (Takahashi's recursion),
//! which gives every pose's marginal covariance without inverting `H` densely.

use std::sync::Mutex;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use nalgebra::Matrix3;

use crate::FuseError;
use crate::factor::Linearized;

/// Block structure and symbolic factorization of `H` for one graph.
pub(crate) struct Structure {
    /// Estimated poses.
    pub nv: usize,
    /// Pose → variable (None: fixed pose).
    pub var_of: Vec<Option<usize>>,
    /// Variable → pose.
    pub pose_of: Vec<usize>,
    /// Pattern of the upper triangle of `H`, in the factorization's order.
    pattern: SymbolicSparseColMat<usize>,
    /// Where each factor's contributions go, in the factors' order.
    factor_blocks: Vec<FactorBlocks>,
    symbolic: SymbolicCholesky<usize>,
    /// Positions of the diagonal entries in the pattern's values.
    diag: Vec<usize>,
    /// Buffers kept between factorizations (fresh pages for each iteration cost more than
    /// the factorization's arithmetic).
    scratch: Mutex<Scratch>,
}

#[derive(Default)]
struct Scratch {
    vals: Vec<f64>,
    l_values: Vec<Vec<f64>>,
    factor_mem: Option<MemBuffer>,
    solve_mem: Option<MemBuffer>,
}

/// Value positions of one factor's blocks of `H`: entry `(i, j)` of a block at `3 i + j`
/// (`usize::MAX` above the diagonal of a diagonal block).
#[derive(Debug, Clone, Copy)]
struct FactorBlocks {
    /// The variables of the factor's two pose slots (None: no pose or a fixed one).
    vars: [Option<usize>; 2],
    /// Diagonal blocks of the two slots.
    diag: [[usize; 9]; 2],
    /// The off-diagonal block `(max, min)` of the two variables, when both are estimated.
    off: Option<[usize; 9]>,
}

/// Adds `w · Jaᵀ Jb` at the block positions `pos` (rows of the Jacobians past the factor's
/// dimension are zero).
fn add_block(h: &mut [f64], pos: &[usize; 9], ja: &Matrix3<f64>, jb: &Matrix3<f64>, w: f64) {
    let m = ja.tr_mul(jb) * w;
    for i in 0..3 {
        for j in 0..3 {
            let p = pos[3 * i + j];
            if p != usize::MAX {
                h[p] += m[(i, j)];
            }
        }
    }
}

/// A numeric factorization of `H` (+ damping).
pub(crate) struct Numeric {
    l_values: Vec<f64>,
}

/// AMD on the block graph: `below[b]` are the blocks below the diagonal in block column `b`.
/// Returns `perm`, the original block at each position.
fn block_amd(nv: usize, below: &[Vec<usize>]) -> Result<Vec<usize>, FuseError> {
    if nv == 0 {
        return Ok(Vec::new());
    }
    let mut col_ptr = Vec::with_capacity(nv + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for (b, rows) in below.iter().enumerate() {
        row_idx.push(b);
        row_idx.extend_from_slice(rows);
        col_ptr.push(row_idx.len());
    }
    let nnz = row_idx.len();
    let graph = SymbolicSparseColMatRef::new_checked(nv, nv, &col_ptr, None, &row_idx);
    let (mut perm, mut perm_inv) = (vec![0usize; nv], vec![0usize; nv]);
    let mut mem = MemBuffer::new(amd::order_scratch::<usize>(nv, nnz));
    amd::order(
        &mut perm,
        &mut perm_inv,
        graph,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| FuseError::Linear(format!("{e:?}")))?;
    Ok(perm)
}

/// For each variable `k`, the distinct other variables it shares a factor with on one side:
/// `side(a, b)` returns `(k, other)` for a factor between `a` and `b`. Sorted.
fn neighbours(
    nv: usize,
    pairs: &[[Option<usize>; 2]],
    side: impl Fn(usize, usize) -> (usize, usize),
) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for [a, b] in pairs {
        if let (Some(a), Some(b)) = (a, b)
            && a != b
        {
            let (k, other) = side(*a, *b);
            out[k].push(other);
        }
    }
    for rows in &mut out {
        rows.sort_unstable();
        rows.dedup();
    }
    out
}

impl Structure {
    /// The structure for poses `fixed[i]` (not estimated) and factors touching `pairs` of poses.
    ///
    /// Variables are numbered in the fill-reducing order (AMD on the pose graph, each pose's
    /// three unknowns kept together), so `H` is assembled already permuted and the
    /// factorization reads it in place, with no permuted copy per iteration.
    pub fn new(
        fixed: &[bool],
        pairs: impl Iterator<Item = [Option<usize>; 2]>,
    ) -> Result<Self, FuseError> {
        let estimated: Vec<usize> = (0..fixed.len()).filter(|&p| !fixed[p]).collect();
        let nv = estimated.len();
        let mut first = vec![None; fixed.len()];
        for (b, &p) in estimated.iter().enumerate() {
            first[p] = Some(b);
        }
        let pairs: Vec<[Option<usize>; 2]> = pairs
            .map(|[a, b]| [a.and_then(|p| first[p]), b.and_then(|p| first[p])])
            .collect();
        // The fill-reducing order of the pose graph (AMD on nv nodes, not 3 nv).
        let order = block_amd(nv, &neighbours(nv, &pairs, |a, b| (a.min(b), a.max(b))))?;
        let mut position = vec![0; nv];
        for (k, &b) in order.iter().enumerate() {
            position[b] = k;
        }
        let pose_of: Vec<usize> = order.iter().map(|&b| estimated[b]).collect();
        let var_of: Vec<Option<usize>> = first.iter().map(|b| b.map(|b| position[b])).collect();
        let factor_vars: Vec<[Option<usize>; 2]> = pairs
            .iter()
            .map(|vars| vars.map(|v| v.map(|v| position[v])))
            .collect();
        // The upper triangle's pattern (what the simplicial factorization reads), written
        // directly: scalar column 3b + j holds three rows per block above, then the diagonal
        // block's rows 3b..=3b + j.
        let above = neighbours(nv, &factor_vars, |a, b| (a.max(b), a.min(b)));
        let n = 3 * nv;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (b, rows) in above.iter().enumerate() {
            for j in 0..3 {
                for &a in rows {
                    row_idx.extend([3 * a, 3 * a + 1, 3 * a + 2]);
                }
                row_idx.extend((0..=j).map(|i| 3 * b + i));
                col_ptr.push(row_idx.len());
            }
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let ptr = pattern.col_ptr();
        // Entry (i, j) of the lower-triangle block (max, min) of H, i.e. upper entry
        // (3 min + j, 3 max + i).
        let block = |a: usize, b: usize| -> [usize; 9] {
            let (hi, lo) = (a.max(b), a.min(b));
            let rows = &above[hi];
            let k = if hi == lo {
                Some(rows.len())
            } else {
                rows.binary_search(&lo).ok()
            };
            let mut pos = [usize::MAX; 9];
            for i in 0..3 {
                for j in 0..3 {
                    if hi != lo || i >= j {
                        pos[3 * i + j] = k.map_or(usize::MAX, |k| ptr[3 * hi + i] + 3 * k + j);
                    }
                }
            }
            pos
        };
        let diag: Vec<usize> = (0..n).map(|k| ptr[k + 1] - 1).collect();
        let factor_blocks = factor_vars
            .iter()
            .map(|vars| FactorBlocks {
                vars: *vars,
                diag: vars.map(|v| v.map_or([usize::MAX; 9], |v| block(v, v))),
                off: match vars {
                    [Some(a), Some(b)] if a != b => Some(block(*a, *b)),
                    _ => None,
                },
            })
            .collect();
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
                ..Default::default()
            },
        )
        .map_err(|e| FuseError::Linear(format!("{e:?}")))?;
        Ok(Self {
            nv,
            var_of,
            pose_of,
            pattern,
            factor_blocks,
            symbolic,
            diag,
            scratch: Mutex::new(Scratch::default()),
        })
    }

    /// Scalar unknowns.
    pub fn dim(&self) -> usize {
        3 * self.nv
    }

    /// Zeroed `H` (as pattern values) and `g`, their storage reused.
    pub fn zero(&self, h: &mut Vec<f64>, g: &mut Vec<f64>) {
        h.clear();
        h.resize(self.pattern.compute_nnz(), 0.0);
        g.clear();
        g.resize(self.dim(), 0.0);
    }

    /// Adds factor `f`'s whitened linearization with robust weight `w` to
    /// `H = Σ wᵢ Jᵢᵀ Jᵢ` (upper triangle, as pattern values) and `g = Σ wᵢ Jᵢᵀ eᵢ`.
    pub fn accumulate(&self, f: usize, lin: &Linearized, w: f64, h: &mut [f64], g: &mut [f64]) {
        let fb = &self.factor_blocks[f];
        let jac = |slot: usize| lin.jac[slot].as_ref().map(|(_, j)| j);
        for slot in 0..2 {
            let (Some(v), Some(j)) = (fb.vars[slot], jac(slot)) else {
                continue;
            };
            let jte = j.tr_mul(&lin.e) * w;
            for c in 0..3 {
                g[3 * v + c] += jte[c];
            }
            add_block(h, &fb.diag[slot], j, j, w);
        }
        if let (Some(pos), [Some(a), Some(b)]) = (&fb.off, fb.vars) {
            let (hi, lo) = if a > b { (0, 1) } else { (1, 0) };
            if let (Some(jh), Some(jl)) = (jac(hi), jac(lo)) {
                add_block(h, pos, jh, jl, w);
            }
        }
    }

    /// The diagonal of `H` from its pattern values.
    pub fn diagonal(&self, h: &[f64]) -> Vec<f64> {
        self.diag.iter().map(|&p| h[p]).collect()
    }

    /// Factors `H + diag(damping)`. A pivot below `1e-10` of its diagonal entry (or a zero
    /// pivot) is a free direction: its scalar unknown (3 × variable + coordinate) is returned.
    pub fn factor(&self, h: &[f64], damping: Option<&[f64]>) -> Result<Numeric, usize> {
        let mut guard = self
            .scratch
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let sc = &mut *guard;
        sc.vals.clear();
        sc.vals.extend_from_slice(h);
        if let Some(d) = damping {
            for (k, &p) in self.diag.iter().enumerate() {
                sc.vals[p] += d[k];
            }
        }
        let a = SparseColMatRef::new(self.pattern.as_ref(), &sc.vals);
        let mut l_values = sc.l_values.pop().unwrap_or_default();
        l_values.clear();
        l_values.resize(self.symbolic.len_val(), 0.0);
        let mem = sc.factor_mem.get_or_insert_with(|| {
            MemBuffer::new(
                self.symbolic
                    .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            )
        });
        let res = self.symbolic.factorize_numeric_ldlt(
            &mut l_values,
            a,
            Side::Upper,
            LdltRegularization::default(),
            Par::Seq,
            MemStack::new(mem),
            Default::default(),
        );
        let perm = self.perm_fwd();
        // faer reports the failed pivot 1-based.
        if let Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) = res {
            sc.l_values.push(l_values);
            return Err(perm[index.saturating_sub(1).min(perm.len() - 1)]);
        }
        // Near-zero pivots: compare each with its (permuted) diagonal entry.
        let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() else {
            return Err(0);
        };
        let ptr = s.col_ptr();
        for j in 0..self.dim() {
            let dj = l_values[ptr[j]];
            let hjj = sc.vals[self.diag[perm[j]]];
            if dj.is_nan() || dj <= 1e-10 * hjj.abs().max(f64::MIN_POSITIVE) {
                sc.l_values.push(l_values);
                return Err(perm[j]);
            }
        }
        Ok(Numeric { l_values })
    }

    /// Hands a factorization's storage back for the next one.
    pub fn recycle(&self, num: Numeric) {
        let mut guard = self
            .scratch
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        guard.l_values.push(num.l_values);
    }

    /// `perm[j]`: the original unknown at position `j` of the factor.
    fn perm_fwd(&self) -> Vec<usize> {
        match self.symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..self.dim()).collect(),
        }
    }

    /// Solves `(H + damping) x = rhs` in place.
    pub fn solve(&self, num: &Numeric, rhs: &mut [f64]) {
        let n = rhs.len();
        let ldlt = LdltRef::<'_, usize, f64>::new(&self.symbolic, &num.l_values);
        let mut guard = self
            .scratch
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mem = guard.solve_mem.get_or_insert_with(|| {
            MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
        });
        let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        ldlt.solve_in_place_with_conj(Conj::No, x, Par::Seq, MemStack::new(mem));
    }

    /// The entries of `H⁻¹` on the factor's pattern (Takahashi): `Z_jj = 1/d_j − Σ_k L_kj Z_kj`,
    /// `Z_ij = −Σ_k L_kj Z_ik` over the rows `k > j` of column `j`, from the last column back.
    pub fn selected_inverse(&self, num: &Numeric) -> SelectedInverse {
        let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() else {
            return SelectedInverse {
                z: Vec::new(),
                perm_inv: Vec::new(),
                col_ptr: Vec::new(),
                row_idx: Vec::new(),
            };
        };
        let (ptr, idx) = (s.col_ptr().to_vec(), s.row_idx().to_vec());
        let l = &num.l_values;
        let n = self.dim();
        let mut z = vec![0.0; l.len()];
        // For column j with below-diagonal rows P: Z_{P,j} = −Z_{P,P} L_{P,j}. P is a clique of
        // the filled graph, so Z_{P,P} lies on the pattern: gather it densely by scanning the
        // columns of P (no searches), then one small matrix-vector product.
        let mut slot = vec![usize::MAX; n];
        let mut sub: Vec<f64> = Vec::new();
        for j in (0..n).rev() {
            let (start, end) = (ptr[j], ptr[j + 1]);
            let rows = &idx[start + 1..end];
            let m = rows.len();
            for (a, &r) in rows.iter().enumerate() {
                slot[r] = a;
            }
            sub.clear();
            sub.resize(m * m, 0.0);
            for (a, &k) in rows.iter().enumerate() {
                for q in ptr[k]..ptr[k + 1] {
                    let b = slot[idx[q]];
                    if b != usize::MAX {
                        sub[a * m + b] = z[q];
                        sub[b * m + a] = z[q];
                    }
                }
            }
            let lj = &l[start + 1..end];
            let mut diag = 1.0 / l[start];
            for a in 0..m {
                let v: f64 = -(0..m).map(|b| sub[a * m + b] * lj[b]).sum::<f64>();
                z[start + 1 + a] = v;
                diag -= lj[a] * v;
            }
            z[start] = diag;
            for &r in rows {
                slot[r] = usize::MAX;
            }
        }
        let fwd = self.perm_fwd();
        let mut perm_inv = vec![0; n];
        for (j, &o) in fwd.iter().enumerate() {
            perm_inv[o] = j;
        }
        SelectedInverse {
            z,
            perm_inv,
            col_ptr: ptr,
            row_idx: idx,
        }
    }
}

/// `H⁻¹` on the pattern of its factor.
pub(crate) struct SelectedInverse {
    z: Vec<f64>,
    perm_inv: Vec<usize>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SelectedInverse {
    /// Entry `(a, b)` of `H⁻¹` (original unknowns), if it lies on the pattern.
    pub fn get(&self, a: usize, b: usize) -> Option<f64> {
        let (i, j) = (self.perm_inv[a], self.perm_inv[b]);
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        let rows = &self.row_idx[self.col_ptr[c]..self.col_ptr[c + 1]];
        rows.binary_search(&r)
            .ok()
            .map(|q| self.z[self.col_ptr[c] + q])
    }

    /// The 3×3 block of variables `va`, `vb`, if it lies on the pattern.
    pub fn block(&self, va: usize, vb: usize) -> Option<Matrix3<f64>> {
        let mut m = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                m[(i, j)] = self.get(3 * va + i, 3 * vb + j)?;
            }
        }
        Some(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::Linearized;
    use nalgebra::{DMatrix, Vector3};
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    fn assemble(s: &Structure, lins: &[(usize, Linearized, f64)]) -> (Vec<f64>, Vec<f64>) {
        let (mut h, mut g) = (Vec::new(), Vec::new());
        s.zero(&mut h, &mut g);
        for (f, lin, w) in lins {
            s.accumulate(*f, lin, *w, &mut h, &mut g);
        }
        (h, g)
    }

    /// A chain of random factors between consecutive variables plus a few long links.
    fn random_system(nv: usize) -> (Structure, Vec<(usize, Linearized, f64)>) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(12345);
        let mut next = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut pairs = vec![[Some(0), None]];
        let mut lins = Vec::new();
        let rand3 = |next: &mut dyn FnMut() -> f64| Matrix3::from_fn(|_, _| next());
        lins.push((
            0,
            Linearized {
                dim: 3,
                e: Vector3::zeros(),
                jac: [Some((0, Matrix3::identity() * 2.0)), None],
            },
            1.0,
        ));
        for k in 0..nv - 1 {
            for b in [k + 1, (k + 3).min(nv - 1)] {
                if b == k {
                    continue;
                }
                pairs.push([Some(k), Some(b)]);
                let ja = rand3(&mut next) + Matrix3::identity();
                let jb = rand3(&mut next) - Matrix3::identity();
                lins.push((
                    lins.len(),
                    Linearized {
                        dim: 3,
                        e: Vector3::new(next(), next(), next()),
                        jac: [Some((k, ja)), Some((b, jb))],
                    },
                    0.5 + 0.3 * next().abs(),
                ));
            }
        }
        let s = Structure::new(&vec![false; nv], pairs.into_iter()).unwrap();
        (s, lins)
    }

    #[test]
    fn solve_and_selected_inverse_match_dense_linear_algebra() {
        let (s, lins) = random_system(12);
        let (h, g) = assemble(&s, &lins);
        let n = s.dim();
        let mut dense = DMatrix::zeros(n, n);
        let (ptr, idx) = (s.pattern.col_ptr(), s.pattern.row_idx());
        for c in 0..n {
            for q in ptr[c]..ptr[c + 1] {
                dense[(idx[q], c)] = h[q];
                dense[(c, idx[q])] = h[q];
            }
        }
        let num = s.factor(&h, None).unwrap();
        let mut x = g.clone();
        s.solve(&num, &mut x);
        let back = &dense * nalgebra::DVector::from_column_slice(&x);
        for k in 0..n {
            assert!(
                (back[k] - g[k]).abs() < 1e-10,
                "{k}: {} vs {}",
                back[k],
                g[k]
            );
        }
        let inv = dense.clone().try_inverse().unwrap();
        let z = s.selected_inverse(&num);
        for v in 0..s.nv {
            let b = z.block(v, v).unwrap();
            for i in 0..3 {
                for j in 0..3 {
                    let want = inv[(3 * v + i, 3 * v + j)];
                    assert!(
                        (b[(i, j)] - want).abs() < 1e-9 * want.abs().max(1.0),
                        "{v} {i}{j}"
                    );
                }
            }
        }
        // Every entry on the pattern, not just the diagonal blocks.
        for a in 0..n {
            for b in 0..n {
                if let Some(v) = z.get(a, b) {
                    assert!((v - inv[(a, b)]).abs() < 1e-9 * inv[(a, b)].abs().max(1.0));
                }
            }
        }
    }

    #[test]
    fn a_free_direction_is_reported() {
        // One variable, constrained in x and y only.
        let s = Structure::new(&[false], std::iter::once([Some(0), None])).unwrap();
        let mut j = Matrix3::identity();
        j[(2, 2)] = 0.0;
        let lins = [(
            0,
            Linearized {
                dim: 3,
                e: Vector3::zeros(),
                jac: [Some((0, j)), None],
            },
            1.0,
        )];
        let (h, _) = assemble(&s, &lins);
        assert_eq!(s.factor(&h, None).err(), Some(2));
    }
}
