//! The normal equations `H δ = −g` of the linearized graph, in 3×3 blocks per pose, factored by
//! faer's sparse LDLᵀ (simplicial, fill-reducing AMD ordering, the symbolic part computed once
//! per graph), and the selected inverse of `H` on the factor's pattern (Takahashi's recursion),
//! which gives every pose's marginal covariance without inverting `H` densely.

use std::collections::HashMap;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, Triplet};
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
    /// Pattern of the lower triangle of `H`.
    pattern: SymbolicSparseColMat<usize>,
    /// Value positions of each lower block `(a, b)`, `a ≥ b`, entry `(i, j)` at `3 i + j`
    /// (`usize::MAX` above the diagonal of a diagonal block).
    blocks: HashMap<(usize, usize), [usize; 9]>,
    symbolic: SymbolicCholesky<usize>,
    /// Positions of the diagonal entries in the pattern's values.
    diag: Vec<usize>,
}

/// A numeric factorization of `H` (+ damping).
pub(crate) struct Numeric {
    l_values: Vec<f64>,
}

fn find(pattern: &SymbolicSparseColMat<usize>, row: usize, col: usize) -> Option<usize> {
    let (ptr, idx) = (pattern.col_ptr(), pattern.row_idx());
    let rows = &idx[ptr[col]..ptr[col + 1]];
    rows.binary_search(&row).ok().map(|k| ptr[col] + k)
}

impl Structure {
    /// The structure for poses `fixed[i]` (not estimated) and factors touching `pairs` of poses.
    pub fn new(
        fixed: &[bool],
        pairs: impl Iterator<Item = [Option<usize>; 2]>,
    ) -> Result<Self, FuseError> {
        let mut var_of = vec![None; fixed.len()];
        let mut pose_of = Vec::new();
        for (p, f) in fixed.iter().enumerate() {
            if !f {
                var_of[p] = Some(pose_of.len());
                pose_of.push(p);
            }
        }
        let nv = pose_of.len();
        let mut keys: Vec<(usize, usize)> = (0..nv).map(|v| (v, v)).collect();
        for [a, b] in pairs {
            if let (Some(a), Some(b)) = (a.and_then(|p| var_of[p]), b.and_then(|p| var_of[p])) {
                keys.push((a.max(b), a.min(b)));
            }
        }
        keys.sort_unstable();
        keys.dedup();
        let mut triplets = Vec::with_capacity(keys.len() * 9);
        for &(a, b) in &keys {
            for i in 0..3 {
                for j in 0..3 {
                    if a != b || i >= j {
                        triplets.push(Triplet::new(3 * a + i, 3 * b + j, 0.0));
                    }
                }
            }
        }
        let n = 3 * nv;
        let mat = faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| FuseError::Linear(format!("{e:?}")))?;
        let pattern = mat
            .symbolic()
            .to_owned()
            .map_err(|e| FuseError::Linear(format!("{e:?}")))?;
        let mut blocks = HashMap::with_capacity(keys.len());
        for &(a, b) in &keys {
            let mut pos = [usize::MAX; 9];
            for i in 0..3 {
                for j in 0..3 {
                    if a != b || i >= j {
                        pos[3 * i + j] = find(&pattern, 3 * a + i, 3 * b + j)
                            .ok_or_else(|| FuseError::Linear("pattern lookup".into()))?;
                    }
                }
            }
            blocks.insert((a, b), pos);
        }
        let diag = (0..n)
            .map(|k| find(&pattern, k, k).ok_or_else(|| FuseError::Linear("diagonal".into())))
            .collect::<Result<Vec<_>, _>>()?;
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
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
            blocks,
            symbolic,
            diag,
        })
    }

    /// Scalar unknowns.
    pub fn dim(&self) -> usize {
        3 * self.nv
    }

    /// `H = Σ wᵢ Jᵢᵀ Jᵢ` (lower triangle, as pattern values) and `g = Σ wᵢ Jᵢᵀ eᵢ` of the
    /// whitened linearizations, each with its robust weight.
    pub fn assemble(&self, lins: &[(Linearized, f64)]) -> (Vec<f64>, Vec<f64>) {
        let mut h = vec![0.0; self.pattern.compute_nnz()];
        let mut g = vec![0.0; self.dim()];
        for (lin, w) in lins {
            let d = lin.dim;
            let vars: Vec<(usize, &Matrix3<f64>)> = lin
                .jac
                .iter()
                .flatten()
                .filter_map(|(p, j)| self.var_of[*p].map(|v| (v, j)))
                .collect();
            for &(va, ja) in &vars {
                for c in 0..3 {
                    let mut s = 0.0;
                    for r in 0..d {
                        s += ja[(r, c)] * lin.e[r];
                    }
                    g[3 * va + c] += w * s;
                }
                for &(vb, jb) in &vars {
                    if va < vb {
                        continue;
                    }
                    let Some(pos) = self.blocks.get(&(va, vb)) else {
                        continue;
                    };
                    for i in 0..3 {
                        for j in 0..3 {
                            let p = pos[3 * i + j];
                            if p == usize::MAX {
                                continue;
                            }
                            let mut s = 0.0;
                            for r in 0..d {
                                s += ja[(r, i)] * jb[(r, j)];
                            }
                            h[p] += w * s;
                        }
                    }
                }
            }
        }
        (h, g)
    }

    /// The diagonal of `H` from its pattern values.
    pub fn diagonal(&self, h: &[f64]) -> Vec<f64> {
        self.diag.iter().map(|&p| h[p]).collect()
    }

    /// Factors `H + diag(damping)`. A pivot below `1e-10` of its diagonal entry (or a zero
    /// pivot) is a free direction: its scalar unknown (3 × variable + coordinate) is returned.
    pub fn factor(&self, h: &[f64], damping: Option<&[f64]>) -> Result<Numeric, usize> {
        let mut vals = h.to_vec();
        if let Some(d) = damping {
            for (k, &p) in self.diag.iter().enumerate() {
                vals[p] += d[k];
            }
        }
        let a = SparseColMatRef::new(self.pattern.as_ref(), &vals);
        let mut l_values = vec![0.0; self.symbolic.len_val()];
        let mut mem = MemBuffer::new(
            self.symbolic
                .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
        );
        let res = self.symbolic.factorize_numeric_ldlt(
            &mut l_values,
            a,
            Side::Lower,
            LdltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        );
        let perm = self.perm_fwd();
        // faer reports the failed pivot 1-based.
        if let Err(faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index }) = res {
            return Err(perm[index.saturating_sub(1).min(perm.len() - 1)]);
        }
        let num = Numeric { l_values };
        // Near-zero pivots: compare each with its (permuted) diagonal entry.
        let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() else {
            return Err(0);
        };
        let ptr = s.col_ptr();
        for j in 0..self.dim() {
            let dj = num.l_values[ptr[j]];
            let hjj = vals[self.diag[perm[j]]];
            if dj.is_nan() || dj <= 1e-10 * hjj.abs().max(f64::MIN_POSITIVE) {
                return Err(perm[j]);
            }
        }
        Ok(num)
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
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        ldlt.solve_in_place_with_conj(Conj::No, x, Par::Seq, MemStack::new(&mut mem));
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
        let lookup = |z: &[f64], i: usize, k: usize| -> f64 {
            let (r, c) = if i >= k { (i, k) } else { (k, i) };
            let rows = &idx[ptr[c]..ptr[c + 1]];
            rows.binary_search(&r).map_or(0.0, |q| z[ptr[c] + q])
        };
        for j in (0..n).rev() {
            let (start, end) = (ptr[j], ptr[j + 1]);
            // Off-diagonal entries of column j (rows > j, the first entry is the diagonal).
            for q in (start + 1)..end {
                let i = idx[q];
                let mut s = 0.0;
                for q2 in (start + 1)..end {
                    s += l[q2] * lookup(&z, i, idx[q2]);
                }
                z[q] = -s;
            }
            let mut s = 0.0;
            for q in (start + 1)..end {
                s += l[q] * z[q];
            }
            z[start] = 1.0 / l[start] - s;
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

    /// A chain of random factors between consecutive variables plus a few long links.
    fn random_system(nv: usize) -> (Structure, Vec<(Linearized, f64)>) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(12345);
        let mut next = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut pairs = Vec::new();
        let mut lins = Vec::new();
        let rand3 = |next: &mut dyn FnMut() -> f64| Matrix3::from_fn(|_, _| next());
        lins.push((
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
        let (h, g) = s.assemble(&lins);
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
        let s = Structure::new(&[false], std::iter::empty()).unwrap();
        let mut j = Matrix3::identity();
        j[(2, 2)] = 0.0;
        let lins = [(
            Linearized {
                dim: 3,
                e: Vector3::zeros(),
                jac: [Some((0, j)), None],
            },
            1.0,
        )];
        let (h, _) = s.assemble(&lins);
        assert_eq!(s.factor(&h, None).err(), Some(2));
    }
}
