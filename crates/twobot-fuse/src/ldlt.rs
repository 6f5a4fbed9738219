//! The LDLᵀ factorization `H = L D Lᵀ` on the structure's block pattern, its solves, and the
//! selected inverse of `H` on the factor's pattern (Takahashi's recursion), which gives every
//! pose's marginal covariance without inverting `H` densely.
//!
//! The scalar LDLᵀ of `H` in the block order, computed a 3×3 block at a time, right-looking
//! over the planned block updates: block column `j`'s updated diagonal block is factored as
//! `D_j = Λ Δ Λᵀ` (Λ unit lower, Δ diagonal: the scalar pivots), its updated blocks `F_i` below
//! give `L`'s blocks `S_i = F_i Λ⁻ᵀ Δ⁻¹`, and every pair `i ≥ k` of its rows updates block
//! `(i, k)` by `−(F_i Λ⁻ᵀ) S_kᵀ`. A pivot not above `1e-10` of its diagonal entry of `H` is a
//! free direction.

use nalgebra::{Matrix3, Vector3};

use crate::sparse::Structure;

/// A numeric factorization of `H` (+ damping): on the pattern, `S_i` below the diagonal and
/// each diagonal block's `Λ` (strictly lower) with `Δ` on its diagonal.
pub(crate) struct Numeric {
    l: Vec<Matrix3<f64>>,
}

/// `H⁻¹` on the pattern of its factor, block by block as the pattern stores `H`.
pub(crate) struct SelectedInverse {
    z: Vec<Matrix3<f64>>,
}

/// The compact `Λ Δ Λᵀ` of a symmetric 3×3 block (lower triangle read), or the first
/// coordinate whose pivot is not above `1e-10 · |reference|` (or is NaN).
fn ldl3(d: &Matrix3<f64>, reference: [f64; 3]) -> Result<Matrix3<f64>, usize> {
    let free =
        |p: f64, k: usize| p.is_nan() || p <= 1e-10 * reference[k].abs().max(f64::MIN_POSITIVE);
    let d0 = d[(0, 0)];
    if free(d0, 0) {
        return Err(0);
    }
    let (l10, l20) = (d[(1, 0)] / d0, d[(2, 0)] / d0);
    let d1 = d[(1, 1)] - l10 * l10 * d0;
    if free(d1, 1) {
        return Err(1);
    }
    let l21 = (d[(2, 1)] - l20 * l10 * d0) / d1;
    let d2 = d[(2, 2)] - l20 * l20 * d0 - l21 * l21 * d1;
    if free(d2, 2) {
        return Err(2);
    }
    Ok(Matrix3::new(d0, 0.0, 0.0, l10, d1, 0.0, l20, l21, d2))
}

/// `Λ⁻¹ v` (forward substitution).
fn forward(c: &Matrix3<f64>, v: Vector3<f64>) -> Vector3<f64> {
    let v1 = v[1] - c[(1, 0)] * v[0];
    Vector3::new(v[0], v1, v[2] - c[(2, 0)] * v[0] - c[(2, 1)] * v1)
}

/// `Λ⁻ᵀ v` (back substitution).
fn backward(c: &Matrix3<f64>, v: Vector3<f64>) -> Vector3<f64> {
    let x1 = v[1] - c[(2, 1)] * v[2];
    Vector3::new(v[0] - c[(1, 0)] * x1 - c[(2, 0)] * v[2], x1, v[2])
}

/// `F Λ⁻ᵀ`, row by row (`Λ y = f`).
fn times_inv_lt(c: &Matrix3<f64>, f: &Matrix3<f64>) -> Matrix3<f64> {
    let mut y = *f;
    for r in 0..3 {
        let row = forward(c, Vector3::new(f[(r, 0)], f[(r, 1)], f[(r, 2)]));
        for k in 0..3 {
            y[(r, k)] = row[k];
        }
    }
    y
}

/// `Y Λ⁻¹`, row by row (`Λᵀ x = y`).
fn times_inv_l(c: &Matrix3<f64>, y: &Matrix3<f64>) -> Matrix3<f64> {
    let mut x = *y;
    for r in 0..3 {
        let row = backward(c, Vector3::new(y[(r, 0)], y[(r, 1)], y[(r, 2)]));
        for k in 0..3 {
            x[(r, k)] = row[k];
        }
    }
    x
}

/// `Δ⁻¹` of a compact block.
fn pivots_inv(c: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(1.0 / c[(0, 0)], 1.0 / c[(1, 1)], 1.0 / c[(2, 2)])
}

impl Structure {
    /// Factors `H + diag(damping)`. A free direction (see the module) is returned as its
    /// scalar unknown (3 × variable + coordinate).
    pub fn factor(&self, h: &[Matrix3<f64>], damping: Option<&[f64]>) -> Result<Numeric, usize> {
        let mut num = self
            .pool
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .pop()
            .unwrap_or(Numeric { l: Vec::new() });
        let a = &mut num.l;
        a.clear();
        a.extend_from_slice(h);
        if let Some(d) = damping {
            for v in 0..self.nv {
                for k in 0..3 {
                    a[self.col_ptr[v]][(k, k)] += d[3 * v + k];
                }
            }
        }
        // `F_i Λ⁻ᵀ` of the current column's blocks.
        let mut y: Vec<Matrix3<f64>> = Vec::new();
        for j in 0..self.nv {
            let s = self.col_ptr[j];
            let reference = [0, 1, 2].map(|k| h[s][(k, k)] + damping.map_or(0.0, |d| d[3 * j + k]));
            let c = match ldl3(&a[s], reference) {
                Ok(c) => c,
                Err(k) => {
                    self.recycle(num);
                    return Err(3 * j + k);
                }
            };
            a[s] = c;
            let inv = pivots_inv(&c);
            y.clear();
            for block in &mut a[s + 1..self.col_ptr[j + 1]] {
                let yq = times_inv_lt(&c, block);
                y.push(yq);
                *block = yq * Matrix3::from_diagonal(&inv);
            }
            for u in &self.updates[self.update_ptr[j]..self.update_ptr[j + 1]] {
                let change = y[u.a - s - 1] * a[u.b].transpose();
                a[u.target] -= change;
            }
        }
        Ok(num)
    }

    /// Hands a factorization's storage back for the next one.
    pub fn recycle(&self, num: Numeric) {
        self.pool
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .push(num);
    }

    /// Solves `(H + damping) x = rhs` in place: `L y = rhs`, `z = Δ⁻¹ y`, `Lᵀ x = z`, a block
    /// at a time.
    pub fn solve(&self, num: &Numeric, rhs: &mut [f64]) {
        let at = |v: &[f64], j: usize| Vector3::new(v[3 * j], v[3 * j + 1], v[3 * j + 2]);
        let put = |v: &mut [f64], j: usize, x: Vector3<f64>| {
            v[3 * j..3 * j + 3].copy_from_slice(x.as_slice());
        };
        let l = &num.l;
        for j in 0..self.nv {
            let s = self.col_ptr[j];
            let y = forward(&l[s], at(rhs, j));
            put(rhs, j, y);
            for (lq, &i) in l[s + 1..self.col_ptr[j + 1]].iter().zip(&self.row[s + 1..]) {
                put(rhs, i, at(rhs, i) - lq * y);
            }
        }
        for j in (0..self.nv).rev() {
            let s = self.col_ptr[j];
            let mut x = at(rhs, j).component_mul(&pivots_inv(&l[s]));
            for (lq, &i) in l[s + 1..self.col_ptr[j + 1]].iter().zip(&self.row[s + 1..]) {
                x -= lq.tr_mul(&at(rhs, i));
            }
            put(rhs, j, backward(&l[s], x));
        }
    }

    /// The blocks of `H⁻¹` on the factor's pattern (Takahashi), from the last column back:
    /// `Z_ij = −(Σ_k Z_ik S_k) Λ⁻¹` for the blocks `i` below `j` and
    /// `Z_jj = (Λ⁻ᵀ Δ⁻¹ − Σ_k Z_kjᵀ S_k) Λ⁻¹`, over the blocks `k` below `j` (the block updates'
    /// pairs, whose blocks `Z_ik` lie on the pattern and belong to later columns).
    pub fn selected_inverse(&self, num: &Numeric) -> SelectedInverse {
        let l = &num.l;
        let mut z = vec![Matrix3::zeros(); l.len()];
        for j in (0..self.nv).rev() {
            let (s, e) = (self.col_ptr[j], self.col_ptr[j + 1]);
            for u in &self.updates[self.update_ptr[j]..self.update_ptr[j + 1]] {
                let zik = z[u.target];
                z[u.a] -= zik * l[u.b];
                if u.a != u.b {
                    z[u.b] -= zik.tr_mul(&l[u.a]);
                }
            }
            let c = &l[s];
            for block in &mut z[s + 1..e] {
                *block = times_inv_l(c, block);
            }
            // Λ⁻ᵀ Δ⁻¹, column by column.
            let inv = pivots_inv(c);
            let mut zjj = Matrix3::zeros();
            for k in 0..3 {
                let mut unit = Vector3::zeros();
                unit[k] = inv[k];
                zjj.set_column(k, &backward(c, unit));
            }
            for q in s + 1..e {
                zjj -= z[q].tr_mul(&l[q]);
            }
            let zjj = times_inv_l(c, &zjj);
            z[s] = (zjj + zjj.transpose()) * 0.5;
        }
        SelectedInverse { z }
    }

    /// Block `(va, vb)` of `H⁻¹` (rows of `va`), if it lies on the factor's pattern.
    pub fn inverse_block(
        &self,
        inverse: &SelectedInverse,
        va: usize,
        vb: usize,
    ) -> Option<Matrix3<f64>> {
        let q = self.position(va, vb)?;
        let m = inverse.z[q];
        Some(if va >= vb { m } else { m.transpose() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::Linearized;
    use nalgebra::DMatrix;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    fn assemble(s: &Structure, lins: &[(usize, Linearized, f64)]) -> (Vec<Matrix3<f64>>, Vec<f64>) {
        let (mut h, mut g) = (Vec::new(), Vec::new());
        s.zero(&mut h, &mut g);
        for (f, lin, w) in lins {
            s.accumulate(*f, lin, *w, &mut h, &mut g);
        }
        (h, g)
    }

    /// `H` densely, from the blocks on the pattern.
    fn dense(s: &Structure, h: &[Matrix3<f64>]) -> DMatrix<f64> {
        let n = s.dim();
        let mut m = DMatrix::zeros(n, n);
        for j in 0..s.nv {
            let range = s.col_ptr[j]..s.col_ptr[j + 1];
            for (block, &i) in h[range.clone()].iter().zip(&s.row[range]) {
                for r in 0..3 {
                    for c in 0..3 {
                        m[(3 * i + r, 3 * j + c)] = block[(r, c)];
                        m[(3 * j + c, 3 * i + r)] = block[(r, c)];
                    }
                }
            }
        }
        m
    }

    /// Random factors between consecutive variables plus long links (fill-in), one prior.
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
            for b in [k + 1, (k + 3).min(nv - 1), (k * 7 + 5) % nv] {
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
        // The long links fill in: the factor's pattern is larger than H's.
        let (h, g) = assemble(&s, &lins);
        assert!(h.iter().any(|b| *b == Matrix3::zeros()));
        let dense = dense(&s, &h);
        let num = s.factor(&h, None).unwrap();
        let mut x = g.clone();
        s.solve(&num, &mut x);
        let back = &dense * nalgebra::DVector::from_column_slice(&x);
        for k in 0..s.dim() {
            assert!(
                (back[k] - g[k]).abs() < 1e-10,
                "{k}: {} vs {}",
                back[k],
                g[k]
            );
        }
        let inv = dense.clone().try_inverse().unwrap();
        let z = s.selected_inverse(&num);
        // Every block on the pattern, both ways round.
        let mut checked = 0;
        for a in 0..s.nv {
            for b in 0..s.nv {
                let Some(m) = s.inverse_block(&z, a, b) else {
                    continue;
                };
                checked += 1;
                for i in 0..3 {
                    for j in 0..3 {
                        let want = inv[(3 * a + i, 3 * b + j)];
                        assert!(
                            (m[(i, j)] - want).abs() < 1e-9 * want.abs().max(1.0),
                            "({a}, {b}) {i}{j}: {} vs {want}",
                            m[(i, j)]
                        );
                    }
                }
            }
        }
        assert!(checked > 3 * s.nv, "{checked} blocks");
        // Damping adds to the diagonal: the solve matches the damped dense system.
        let damping: Vec<f64> = (0..s.dim()).map(|k| 0.1 + 0.01 * k as f64).collect();
        let num = s.factor(&h, Some(&damping)).unwrap();
        let mut x = g.clone();
        s.solve(&num, &mut x);
        let damped = dense + DMatrix::from_diagonal(&nalgebra::DVector::from_vec(damping));
        let back = damped * nalgebra::DVector::from_column_slice(&x);
        for k in 0..s.dim() {
            assert!((back[k] - g[k]).abs() < 1e-10, "damped {k}");
        }
    }

    #[test]
    fn a_free_direction_is_reported() {
        // One variable and one factor on it with Jacobian `j`.
        let s = Structure::new(&[false], std::iter::once([Some(0), None])).unwrap();
        let free = |j: Matrix3<f64>| {
            let lin = Linearized {
                dim: 3,
                e: Vector3::zeros(),
                jac: [Some((0, j)), None],
            };
            let (h, _) = assemble(&s, &[(0, lin, 1.0)]);
            s.factor(&h, None).err()
        };
        // Constrained in x and y only.
        assert_eq!(
            free(Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0))),
            Some(2)
        );
        // Free only in combination: x and y tied together, θ constrained.
        assert_eq!(
            free(Matrix3::new(1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)),
            Some(1)
        );
    }
}
