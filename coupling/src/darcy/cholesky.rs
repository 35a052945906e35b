//! Sparse Cholesky factorisation `A = L Lᵀ` of the seepage matrix, with the symbolic part
//! (elimination tree, the pattern of `L`) computed once per mesh and the numeric part redone
//! whenever the values change (a coupled run changes K every exchange).
//!
//! The algorithms are the textbook ones (Davis, *Direct Methods for Sparse Linear Systems*,
//! SIAM 2006): Liu's elimination tree with path compression, the row patterns of `L` as the
//! row subtrees of the tree (`ereach`), and a left-looking numeric factorisation in which
//! column `k` gathers the updates of exactly the columns `j < k` with `L[k, j] ≠ 0`, each from
//! its entry in row `k` downwards.
//!
//! Why not nalgebra-sparse's `CscCholesky` (which this replaces and is tested against): its
//! `refactor` scans each updating column `j` *whole* (from its diagonal, skipping the rows
//! above `k` one by one), so a refactorisation costs `Σ_k Σ_{j ∈ row k} |L_j|` instead of the
//! floating-point work; on the 20,480-cell tunnel mesh that was 48 ms against 26 ms here (perf), and
//! in a coupled run (K new every exchange) the refactorisation was two thirds of the solve.
//! The row indices are `u32` (12 bytes per non-zero instead of 16). The triangular solves are
//! limited by their chains of dependent operations, not by memory traffic (values in f32 were no
//! faster): the forward solve runs by rows of L (a copy of the values by rows) and the backward
//! one by columns, so both gather sums of products in four partial sums instead of scattering
//! single updates, and multiply by the inverse diagonal: 0.95 → 0.80 ms per pair on the
//! 20,480-cell tunnel mesh.

use crate::CouplingError;

const NONE: usize = usize::MAX;

/// A symbolic + numeric sparse Cholesky factor of a symmetric positive-definite matrix given
/// in compressed-column form with both triangles stored (rows sorted within each column).
#[derive(Debug, Clone)]
pub struct SparseCholesky {
    n: usize,
    /// per column k of A: the entries with row ≥ k, as (row, position in the caller's values)
    lower_ptr: Vec<usize>,
    lower_rows: Vec<u32>,
    lower_pos: Vec<u32>,
    /// entries of A's pattern (both triangles)
    a_nnz: usize,
    /// L by columns, the diagonal first, rows ascending
    l_ptr: Vec<usize>,
    l_rows: Vec<u32>,
    l_vals: Vec<f64>,
    /// L by rows, strictly below the diagonal: the columns j < k with L[k, j] ≠ 0, ascending
    r_ptr: Vec<usize>,
    r_cols: Vec<u32>,
    /// the values of L by rows (as `r_cols`), copied from `l_vals` after each factorisation for the forward
    /// solve, and where each sits in `l_vals`
    r_vals: Vec<f64>,
    r_pos: Vec<u32>,
    /// 1 / L[k, k]: a multiplication, not a division, on the solves' critical path (each row waits for the last)
    inv_diag: Vec<f64>,
    /// scratch of the numeric factorisation
    x: Vec<f64>,
    next: Vec<usize>,
    factored: bool,
}

impl SparseCholesky {
    /// The symbolic factorisation of the pattern `(col_offsets, rows)` (n × n, both triangles,
    /// the diagonal present, rows sorted and unique within a column).
    pub fn symbolic(n: usize, col_offsets: &[usize], rows: &[usize]) -> Result<SparseCholesky, CouplingError> {
        check_pattern(n, col_offsets, rows)?;
        let (lower_ptr, lower_rows, lower_pos) = lower_entries(n, col_offsets, rows);
        let parent = elimination_tree(n, col_offsets, rows);
        let (r_ptr, r_cols, counts) = row_patterns(n, col_offsets, rows, &parent);
        let (l_ptr, l_rows, r_pos) = columns_from_rows(n, &r_ptr, &r_cols, &counts);
        Ok(SparseCholesky {
            n,
            lower_ptr,
            lower_rows,
            lower_pos,
            a_nnz: rows.len(),
            l_vals: vec![0.0; l_rows.len()],
            l_ptr,
            l_rows,
            r_ptr,
            r_vals: vec![0.0; r_cols.len()],
            r_cols,
            r_pos,
            inv_diag: vec![0.0; n],
            x: vec![0.0; n],
            next: vec![0; n],
            factored: false,
        })
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Non-zeros of L (the diagonal included).
    pub fn nnz(&self) -> usize {
        self.l_rows.len()
    }

    /// The numeric factorisation of the matrix with the symbolic pattern and `values` (one per
    /// pattern entry, in the pattern's order; only the lower triangle is read).
    pub fn refactor(&mut self, values: &[f64]) -> Result<(), CouplingError> {
        assert_eq!(values.len(), self.a_nnz, "one value per pattern entry");
        self.factored = false;
        let (l_ptr, l_rows, l_vals) = (&self.l_ptr, &self.l_rows, &mut self.l_vals);
        let (x, next) = (&mut self.x, &mut self.next);
        for k in 0..self.n {
            for q in self.lower_ptr[k]..self.lower_ptr[k + 1] {
                x[self.lower_rows[q] as usize] = values[self.lower_pos[q] as usize];
            }
            for &j in &self.r_cols[self.r_ptr[k]..self.r_ptr[k + 1]] {
                let j = j as usize;
                let p = next[j];
                let ljk = l_vals[p];
                next[j] = p + 1;
                let end = l_ptr[j + 1];
                for (&r, &v) in l_rows[p..end].iter().zip(&l_vals[p..end]) {
                    x[r as usize] -= v * ljk;
                }
            }
            let d = x[k];
            x[k] = 0.0;
            if !(d > 0.0 && d.is_finite()) {
                x.iter_mut().for_each(|v| *v = 0.0);
                return Err(CouplingError::NotPositiveDefinite);
            }
            let d = d.sqrt();
            let (s, e) = (l_ptr[k], l_ptr[k + 1]);
            l_vals[s] = d;
            for q in s + 1..e {
                let r = l_rows[q] as usize;
                l_vals[q] = x[r] / d;
                x[r] = 0.0;
            }
            next[k] = s + 1;
        }
        for (v, &p) in self.r_vals.iter_mut().zip(&self.r_pos) {
            *v = l_vals[p as usize];
        }
        for (d, &p) in self.inv_diag.iter_mut().zip(&l_ptr[..self.n]) {
            *d = 1.0 / l_vals[p];
        }
        self.factored = true;
        Ok(())
    }

    /// Solve `L Lᵀ x = b` in place (after a successful [`SparseCholesky::refactor`]).
    pub fn solve_in_place(&self, x: &mut [f64]) {
        assert!(self.factored, "solve before a successful numeric factorisation");
        assert_eq!(x.len(), self.n);
        let (ptr, rows, vals) = (&self.l_ptr, &self.l_rows, &self.l_vals);
        // forward by rows, backward by columns: both as sums of products gathered from x (no scattered stores),
        // each in four partial sums (a single running sum would chain every multiply-add)
        let gather = |idx: &[u32], v: &[f64], x: &[f64]| {
            let mut acc = [0.0f64; 4];
            let (ic, vc) = (idx.chunks_exact(4), v.chunks_exact(4));
            let (ir, vr) = (ic.remainder(), vc.remainder());
            for (i4, v4) in ic.zip(vc) {
                for m in 0..4 {
                    acc[m] += v4[m] * x[i4[m] as usize];
                }
            }
            for (&i, &vv) in ir.iter().zip(vr) {
                acc[0] += vv * x[i as usize];
            }
            (acc[0] + acc[1]) + (acc[2] + acc[3])
        };
        for k in 0..self.n {
            let (s, e) = (self.r_ptr[k], self.r_ptr[k + 1]);
            x[k] = (x[k] - gather(&self.r_cols[s..e], &self.r_vals[s..e], x)) * self.inv_diag[k];
        }
        for k in (0..self.n).rev() {
            let (s, e) = (ptr[k], ptr[k + 1]);
            x[k] = (x[k] - gather(&rows[s + 1..e], &vals[s + 1..e], x)) * self.inv_diag[k];
        }
    }
}

/// [`SparseCholesky::symbolic`]'s pattern is n × n with `u32` row indices, sorted, unique rows
/// within each column, and the diagonal present.
fn check_pattern(n: usize, col_offsets: &[usize], rows: &[usize]) -> Result<(), CouplingError> {
    let bad = |what: String| CouplingError::Mesh(format!("matrix pattern: {what}"));
    if col_offsets.len() != n + 1 || col_offsets[n] != rows.len() || n >= u32::MAX as usize {
        return Err(bad(format!(
            "{} column offsets and {} rows for {n} columns",
            col_offsets.len(),
            rows.len()
        )));
    }
    if rows.len() >= u32::MAX as usize {
        return Err(bad(format!("{} non-zeros (at most 2³² supported)", rows.len())));
    }
    for k in 0..n {
        let col = &rows[col_offsets[k]..col_offsets[k + 1]];
        if col.windows(2).any(|w| w[0] >= w[1]) || col.iter().any(|&r| r >= n) {
            return Err(bad(format!("column {k}: rows not sorted, repeated or out of range")));
        }
        if col.binary_search(&k).is_err() {
            return Err(bad(format!("column {k} has no diagonal entry")));
        }
    }
    Ok(())
}

/// The entries with row ≥ k of each column k, for the scatter of A's values: `lower_ptr`,
/// `lower_rows`, `lower_pos` of [`SparseCholesky`].
fn lower_entries(n: usize, col_offsets: &[usize], rows: &[usize]) -> (Vec<usize>, Vec<u32>, Vec<u32>) {
    let mut lower_ptr = Vec::with_capacity(n + 1);
    let mut lower_rows = Vec::new();
    let mut lower_pos = Vec::new();
    lower_ptr.push(0);
    for k in 0..n {
        for (p, &r) in rows.iter().enumerate().take(col_offsets[k + 1]).skip(col_offsets[k]) {
            if r >= k {
                lower_rows.push(r as u32);
                lower_pos.push(p as u32);
            }
        }
        lower_ptr.push(lower_rows.len());
    }
    (lower_ptr, lower_rows, lower_pos)
}

/// The elimination tree (Liu, with path compression), from the upper triangle column by
/// column: the parent of each column (`NONE` for a root).
fn elimination_tree(n: usize, col_offsets: &[usize], rows: &[usize]) -> Vec<usize> {
    let mut parent = vec![NONE; n];
    let mut ancestor = vec![NONE; n];
    for k in 0..n {
        for &i0 in &rows[col_offsets[k]..col_offsets[k + 1]] {
            let mut i = i0;
            while i != NONE && i < k {
                let up = ancestor[i];
                ancestor[i] = k;
                if up == NONE {
                    parent[i] = k;
                }
                i = up;
            }
        }
    }
    parent
}

/// The row patterns of L strictly below the diagonal: the row subtree of k reached from A's
/// entries in row k (= column k). `r_ptr` and `r_cols` of [`SparseCholesky`], and the number of
/// non-zeros of each column of L (the diagonal included).
fn row_patterns(
    n: usize,
    col_offsets: &[usize],
    rows: &[usize],
    parent: &[usize],
) -> (Vec<usize>, Vec<u32>, Vec<usize>) {
    let mut mark = vec![NONE; n];
    let mut r_ptr = Vec::with_capacity(n + 1);
    let mut r_cols: Vec<u32> = Vec::new();
    let mut counts = vec![1usize; n];
    r_ptr.push(0);
    for k in 0..n {
        mark[k] = k;
        let start = r_cols.len();
        for &i0 in &rows[col_offsets[k]..col_offsets[k + 1]] {
            let mut i = i0;
            while i < k && mark[i] != k {
                mark[i] = k;
                r_cols.push(i as u32);
                counts[i] += 1;
                i = parent[i];
            }
        }
        r_cols[start..].sort_unstable();
        r_ptr.push(r_cols.len());
    }
    (r_ptr, r_cols, counts)
}

/// The columns of L from its rows (row k visits its columns after every smaller row: the rows
/// come out sorted): `l_ptr`, `l_rows` and `r_pos` of [`SparseCholesky`].
fn columns_from_rows(n: usize, r_ptr: &[usize], r_cols: &[u32], counts: &[usize]) -> (Vec<usize>, Vec<u32>, Vec<u32>) {
    let mut l_ptr = Vec::with_capacity(n + 1);
    l_ptr.push(0);
    for c in counts {
        l_ptr.push(l_ptr.last().unwrap() + c);
    }
    let mut fill: Vec<usize> = l_ptr[..n].to_vec();
    let mut l_rows = vec![0u32; l_ptr[n]];
    let mut r_pos = vec![0u32; r_cols.len()];
    for k in 0..n {
        l_rows[fill[k]] = k as u32;
        fill[k] += 1;
        for (q, &j) in r_cols.iter().enumerate().take(r_ptr[k + 1]).skip(r_ptr[k]) {
            l_rows[fill[j as usize]] = k as u32;
            r_pos[q] = fill[j as usize] as u32;
            fill[j as usize] += 1;
        }
    }
    (l_ptr, l_rows, r_pos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use nalgebra_sparse::factorization::CscCholesky;
    use nalgebra_sparse::{CooMatrix, CscMatrix};

    /// A symmetric positive-definite matrix on an nx × ny grid with the five-point stencil, random weights and a
    /// few long-range couplings (so the elimination tree is not a path), in a scrambled order.
    fn test_matrix(nx: usize, ny: usize, seed: u64) -> CscMatrix<f64> {
        let n = nx * ny;
        let mut state = seed;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64)
        };
        let order: Vec<usize> = {
            let mut o: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                o.swap(i, (rnd() * (i + 1) as f64) as usize % (i + 1));
            }
            o
        };
        let mut coo = CooMatrix::new(n, n);
        let mut diag = vec![1e-3; n];
        let couple = |a: usize, b: usize, w: f64, coo: &mut CooMatrix<f64>, diag: &mut Vec<f64>| {
            coo.push(order[a], order[b], -w);
            coo.push(order[b], order[a], -w);
            diag[a] += w;
            diag[b] += w;
        };
        for j in 0..ny {
            for i in 0..nx {
                let a = j * nx + i;
                if i + 1 < nx {
                    couple(a, a + 1, 0.1 + rnd(), &mut coo, &mut diag);
                }
                if j + 1 < ny {
                    couple(a, a + nx, 0.1 + rnd(), &mut coo, &mut diag);
                }
            }
        }
        for _ in 0..n / 10 {
            let (a, b) = ((rnd() * n as f64) as usize % n, (rnd() * n as f64) as usize % n);
            if a != b {
                couple(a, b, 0.01 + 0.1 * rnd(), &mut coo, &mut diag);
            }
        }
        for (a, d) in diag.iter().enumerate() {
            coo.push(order[a], order[a], *d);
        }
        CscMatrix::from(&coo)
    }

    fn factor_of(m: &CscMatrix<f64>) -> SparseCholesky {
        let mut f = SparseCholesky::symbolic(m.nrows(), m.col_offsets(), m.row_indices()).unwrap();
        f.refactor(m.values()).unwrap();
        f
    }

    #[test]
    fn factor_matches_nalgebra_sparse_entry_by_entry() {
        for (nx, ny, seed) in [(1, 1, 1), (7, 5, 2), (30, 20, 3)] {
            let m = test_matrix(nx, ny, seed);
            let ours = factor_of(&m);
            let theirs = CscCholesky::factor(&m).unwrap();
            let l = theirs.l();
            // the same pattern, and the same operations in the same order: the same values to round-off
            // (not to the bit: nalgebra's square root of 1e-3 is one ulp above IEEE's, 0.03162277660168379)
            assert_eq!(ours.l_ptr, l.col_offsets());
            assert_eq!(
                ours.l_rows.iter().map(|&r| r as usize).collect::<Vec<_>>(),
                l.row_indices()
            );
            for k in 0..ours.n {
                let (s, e) = (ours.l_ptr[k], ours.l_ptr[k + 1]);
                for q in s..e {
                    let (a, b) = (ours.l_vals[q], l.values()[q]);
                    assert!(
                        (a - b).abs() <= 1e-13 * b.abs().max(ours.l_vals[s]),
                        "L entry {q}: {a} vs {b}"
                    );
                }
            }
            assert_eq!(ours.nnz(), l.nnz());
        }
    }

    #[test]
    fn solve_inverts_the_matrix() {
        let m = test_matrix(25, 16, 7);
        let n = m.nrows();
        let f = factor_of(&m);
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 2.0).collect();
        let dense = DMatrix::from(&m);
        let b = &dense * nalgebra::DVector::from_vec(x_true.clone());
        let mut x = b.as_slice().to_vec();
        f.solve_in_place(&mut x);
        let err = x.iter().zip(&x_true).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // the condition number of this matrix is ~1e4: 1e-10 is a hundred times round-off
        assert!(err < 1e-10, "max error {err}");
    }

    #[test]
    fn refactor_with_new_values_reuses_the_pattern() {
        let m = test_matrix(12, 9, 11);
        let mut f = factor_of(&m);
        // scale the matrix by 4: L scales by 2 exactly
        let scaled: Vec<f64> = m.values().iter().map(|v| 4.0 * v).collect();
        let before = f.l_vals.clone();
        f.refactor(&scaled).unwrap();
        for (a, b) in f.l_vals.iter().zip(&before) {
            assert_eq!(*a, 2.0 * b);
        }
    }

    #[test]
    fn an_indefinite_matrix_is_refused_and_the_factor_recovers() {
        let m = test_matrix(6, 6, 5);
        let mut f = factor_of(&m);
        let negated: Vec<f64> = m.values().iter().map(|v| -v).collect();
        assert_eq!(f.refactor(&negated), Err(CouplingError::NotPositiveDefinite));
        let nan: Vec<f64> = m.values().iter().map(|_| f64::NAN).collect();
        assert_eq!(f.refactor(&nan), Err(CouplingError::NotPositiveDefinite));
        // a failed factorisation leaves no stale scratch behind: the next good one is exact
        f.refactor(m.values()).unwrap();
        assert_eq!(f.l_vals, factor_of(&m).l_vals);
    }

    #[test]
    #[should_panic(expected = "solve before a successful numeric factorisation")]
    fn solving_with_a_failed_factor_panics() {
        let m = test_matrix(3, 3, 5);
        let mut f = factor_of(&m);
        let negated: Vec<f64> = m.values().iter().map(|v| -v).collect();
        let _ = f.refactor(&negated);
        f.solve_in_place(&mut [1.0; 9]);
    }

    #[test]
    fn malformed_patterns_are_refused_with_the_column() {
        let err = |offsets: &[usize], rows: &[usize]| match SparseCholesky::symbolic(2, offsets, rows) {
            Err(CouplingError::Mesh(m)) => m,
            other => panic!("expected an error, got {other:?}"),
        };
        assert!(err(&[0, 1], &[0]).contains("column offsets"));
        assert!(err(&[0, 2, 3], &[1, 0, 1]).contains("column 0: rows not sorted"));
        assert!(err(&[0, 1, 2], &[1, 1]).contains("column 0 has no diagonal"));
        assert!(err(&[0, 1, 2], &[0, 2]).contains("out of range"));
    }
}
