//! The normal equations `H δ = −g` of the linearized graph in 3×3 blocks, one block row and
//! column per estimated pose: the fill-reducing order (faer's AMD on the pose graph), the block
//! pattern of the factor (faer's symbolic Cholesky on the pose graph, computed once per graph),
//! the plan of the factorization's block updates, and the assembly of `H` and `g` into that
//! pattern. The numeric factorization and the selected inverse are in [`crate::ldlt`].

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::simplicial::{
    factorize_simplicial_symbolic_cholesky, factorize_simplicial_symbolic_cholesky_scratch,
    prefactorize_symbolic_cholesky, prefactorize_symbolic_cholesky_scratch,
};
use std::sync::Mutex;

use nalgebra::Matrix3;

use crate::FuseError;
use crate::factor::Linearized;
use crate::ldlt::Numeric;

/// A block update of the factorization (and a term of the selected inverse): for block column
/// `j` with below-diagonal blocks at `a` (row `i`) and `b` (row `k ≤ i`), the block `(i, k)`
/// at `target` (the diagonal block of `i` when `a == b`). Entries are positions in the pattern.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Update {
    pub a: usize,
    pub b: usize,
    pub target: usize,
}

/// Block positions of one factor's contributions to `H`.
#[derive(Debug, Clone, Copy)]
struct FactorBlocks {
    /// The variables of the factor's two pose slots (None: no pose or a fixed one).
    vars: [Option<usize>; 2],
    /// Diagonal blocks of the two slots (`usize::MAX`: none).
    diag: [usize; 2],
    /// The block `(max, min)` of the two variables when both are estimated and differ
    /// (`usize::MAX`: none), and the slot holding the larger variable.
    off: usize,
    hi: usize,
}

/// Block structure of `H` and of its factor for one graph.
///
/// Variables are numbered in the fill-reducing order, so `H` is assembled already permuted.
/// The pattern is the factor's lower triangle in blocks, column by column, the diagonal block
/// first and the rows below it sorted; `H` is stored on it (zero where the factor fills in),
/// a diagonal block in full, an off-diagonal block `(i, k)` with the rows of variable `i`.
pub(crate) struct Structure {
    /// Estimated poses.
    pub nv: usize,
    /// Pose → variable (None: fixed pose).
    pub var_of: Vec<Option<usize>>,
    /// Variable → pose.
    pub pose_of: Vec<usize>,
    /// Where each block column starts in the pattern (its diagonal block), `nv + 1` entries.
    pub col_ptr: Vec<usize>,
    /// The block row of each block of the pattern.
    pub row: Vec<usize>,
    /// The updates of block column `j`: `updates[update_ptr[j]..update_ptr[j + 1]]`.
    pub update_ptr: Vec<usize>,
    pub updates: Vec<Update>,
    /// Where each factor's contributions go, in the factors' order.
    factor_blocks: Vec<FactorBlocks>,
    /// Factorizations' storage handed back for the next one (fresh pages for each iteration
    /// cost more than the factorization's arithmetic).
    pub pool: Mutex<Vec<Numeric>>,
}

/// The position of block `(max(a, b), min(a, b))` in the pattern `(col_ptr, row)` (rows sorted
/// within a column), if it lies on it.
fn block_position(col_ptr: &[usize], row: &[usize], a: usize, b: usize) -> Option<usize> {
    let (hi, lo) = (a.max(b), a.min(b));
    let (start, end) = (*col_ptr.get(lo)?, *col_ptr.get(lo + 1)?);
    row[start..end].binary_search(&hi).ok().map(|k| start + k)
}

/// The column pointers and row indices of the block graph whose column `j` holds `lists[j]`
/// and the diagonal (first, or last when `diagonal_last`).
fn columns(lists: &[Vec<usize>], diagonal_last: bool) -> (Vec<usize>, Vec<usize>) {
    let mut col_ptr = Vec::with_capacity(lists.len() + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for (j, rows) in lists.iter().enumerate() {
        if !diagonal_last {
            row_idx.push(j);
        }
        row_idx.extend_from_slice(rows);
        if diagonal_last {
            row_idx.push(j);
        }
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx)
}

/// AMD on the block graph: `below[b]` are the blocks below the diagonal in block column `b`.
/// Returns `perm`, the original block at each position.
fn block_amd(nv: usize, below: &[Vec<usize>]) -> Result<Vec<usize>, FuseError> {
    if nv == 0 {
        return Ok(Vec::new());
    }
    let (col_ptr, row_idx) = columns(below, false);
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

/// The factor's block pattern `(col_ptr, row)` from the upper triangle of the block graph
/// (`above[j]`: the variables before `j` it shares a factor with), by faer's symbolic
/// Cholesky (elimination tree and column counts, then the columns' rows).
fn factor_pattern(above: &[Vec<usize>]) -> Result<(Vec<usize>, Vec<usize>), FuseError> {
    let nv = above.len();
    if nv == 0 {
        return Ok((vec![0], Vec::new()));
    }
    let (col_ptr, row_idx) = columns(above, true);
    let upper = SymbolicSparseColMatRef::new_checked(nv, nv, &col_ptr, None, &row_idx);
    let mut etree = vec![0isize; nv];
    let mut counts = vec![0usize; nv];
    let mut mem = MemBuffer::new(StackReq::any_of(&[
        prefactorize_symbolic_cholesky_scratch::<usize>(nv, row_idx.len()),
        factorize_simplicial_symbolic_cholesky_scratch::<usize>(nv),
    ]));
    let tree =
        prefactorize_symbolic_cholesky(&mut etree, &mut counts, upper, MemStack::new(&mut mem));
    let symbolic =
        factorize_simplicial_symbolic_cholesky(upper, tree, &counts, MemStack::new(&mut mem))
            .map_err(|e| FuseError::Linear(format!("{e:?}")))?;
    let (ptr, mut row) = (symbolic.col_ptr().to_vec(), symbolic.row_idx().to_vec());
    for j in 0..nv {
        let rows = &mut row[ptr[j]..ptr[j + 1]];
        rows.sort_unstable();
        if rows.first() != Some(&j) {
            return Err(FuseError::Linear(format!(
                "the symbolic factor's column {j} does not start at its diagonal"
            )));
        }
    }
    Ok((ptr, row))
}

/// The block updates of every column: each pair of below-diagonal blocks of a column, with the
/// position of the block they update (it lies on the pattern: the rows below a column's
/// diagonal form a clique of the filled graph).
fn update_plan(col_ptr: &[usize], row: &[usize]) -> Result<(Vec<usize>, Vec<Update>), FuseError> {
    let nv = col_ptr.len() - 1;
    let mut slot = vec![usize::MAX; nv];
    let mut ptr = Vec::with_capacity(nv + 1);
    let mut updates = Vec::new();
    ptr.push(0);
    for j in 0..nv {
        let below = col_ptr[j] + 1..col_ptr[j + 1];
        for b in below.clone() {
            let k = row[b];
            for q in col_ptr[k]..col_ptr[k + 1] {
                slot[row[q]] = q;
            }
            for a in b..below.end {
                let target = slot[row[a]];
                if target == usize::MAX {
                    return Err(FuseError::Linear(format!(
                        "block ({}, {k}) is missing from the symbolic factor",
                        row[a]
                    )));
                }
                updates.push(Update { a, b, target });
            }
            for q in col_ptr[k]..col_ptr[k + 1] {
                slot[row[q]] = usize::MAX;
            }
        }
        ptr.push(updates.len());
    }
    Ok((ptr, updates))
}

impl Structure {
    /// The structure for poses `fixed[i]` (not estimated) and factors touching `pairs` of poses.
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
        let above = neighbours(nv, &factor_vars, |a, b| (a.max(b), a.min(b)));
        let (col_ptr, row) = factor_pattern(&above)?;
        let (update_ptr, updates) = update_plan(&col_ptr, &row)?;
        let find = |a: usize, b: usize| {
            block_position(&col_ptr, &row, a, b).ok_or_else(|| {
                FuseError::Linear(format!("block ({a}, {b}) is off the factor's pattern"))
            })
        };
        let factor_blocks = factor_vars
            .iter()
            .map(|vars| {
                let (off, hi) = match vars {
                    [Some(a), Some(b)] if a != b => (find(*a, *b)?, usize::from(b > a)),
                    _ => (usize::MAX, 0),
                };
                Ok(FactorBlocks {
                    vars: *vars,
                    diag: vars.map(|v| v.map_or(usize::MAX, |v| col_ptr[v])),
                    off,
                    hi,
                })
            })
            .collect::<Result<_, FuseError>>()?;
        Ok(Self {
            nv,
            var_of,
            pose_of,
            col_ptr,
            row,
            update_ptr,
            updates,
            factor_blocks,
            pool: Mutex::new(Vec::new()),
        })
    }

    /// Scalar unknowns.
    pub fn dim(&self) -> usize {
        3 * self.nv
    }

    /// The position of block `(max(a, b), min(a, b))` in the pattern, if it lies on it.
    pub fn position(&self, a: usize, b: usize) -> Option<usize> {
        block_position(&self.col_ptr, &self.row, a, b)
    }

    /// Zeroed `H` (on the pattern) and `g`, their storage reused.
    pub fn zero(&self, h: &mut Vec<Matrix3<f64>>, g: &mut Vec<f64>) {
        h.clear();
        h.resize(self.row.len(), Matrix3::zeros());
        g.clear();
        g.resize(self.dim(), 0.0);
    }

    /// Adds factor `f`'s whitened linearization with robust weight `w` to `H = Σ wᵢ Jᵢᵀ Jᵢ`
    /// and `g = Σ wᵢ Jᵢᵀ eᵢ` (the Jacobians' rows past the factor's dimension are zero).
    pub fn accumulate(
        &self,
        f: usize,
        lin: &Linearized,
        w: f64,
        h: &mut [Matrix3<f64>],
        g: &mut [f64],
    ) {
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
            h[fb.diag[slot]] += j.tr_mul(j) * w;
        }
        if fb.off != usize::MAX
            && let (Some(jh), Some(jl)) = (jac(fb.hi), jac(1 - fb.hi))
        {
            h[fb.off] += jh.tr_mul(jl) * w;
        }
    }

    /// The diagonal of `H`.
    pub fn diagonal(&self, h: &[Matrix3<f64>]) -> Vec<f64> {
        (0..self.dim())
            .map(|k| h[self.col_ptr[k / 3]][(k % 3, k % 3)])
            .collect()
    }
}
