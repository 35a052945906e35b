//! The supernodal sparse Cholesky factor of faer (its `sparse::linalg::cholesky`), behind the interface of
//! [`SparseCholesky`](super::cholesky::SparseCholesky): the solver's choice for 3D meshes
//! ([`LinearSolver`](super::LinearSolver)).
//!
//! Why: a 3D mesh's factor is dense in its lower levels (the separators of a 3D graph are planes, not lines), where
//! the column-by-column factorisation of `cholesky.rs` does its work as scalar updates; faer groups the columns
//! with one pattern into supernodes and updates them as dense blocks (BLAS-3 kernels). On a 48³ box of hexahedra
//! (110,592 cells, 52 M non-zeros in L) that is 3.0 s per numeric factorisation against 111 s, and the triangular
//! solves are twice as fast (coupling/examples/fill3d.rs, BENCHMARKS.md). On the plane meshes the simplicial
//! factor stays: its solves measured faster there, and its results are the 2D study's.
//!
//! The cells arrive in the solver's own fill-reducing order (AMD, [`cell_order`](super::cell_order)), so faer is
//! told not to reorder; everything runs sequentially (`Par::Seq`): faer's parallel blocked kernels sum in an
//! order that depends on the threads (measured: other bits with 2 threads), and the coupled runs must not.

use crate::CouplingError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// A supernodal Cholesky factor of a symmetric positive-definite matrix in compressed columns (both triangles
/// stored, rows sorted; faer is given the upper one).
pub struct Supernodal {
    symbolic: SymbolicCholesky<usize>,
    /// the upper triangle's pattern (faer reads one triangle: given both, its simplicial path — which it takes for
    /// factors with small supernodes — summed them twice; given the lower one with `Identity` ordering, its symbolic
    /// elimination-tree walk, which reads the upper one, failed), and where each entry sits in the caller's values
    offsets: Vec<usize>,
    rows: Vec<usize>,
    pick: Vec<usize>,
    lower: Vec<f64>,
    values: Vec<f64>,
    /// the numeric factorisation's and the solves' workspaces (kept: the largest supernode's update, and its
    /// pattern for one right-hand side)
    scratch: MemBuffer,
    solve_scratch: MemBuffer,
    factored: bool,
}

impl std::fmt::Debug for Supernodal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Supernodal {{ n: {}, nnz: {} }}",
            self.offsets.len() - 1,
            self.values.len()
        )
    }
}

impl Supernodal {
    /// The symbolic factorisation of the pattern `(col_offsets, rows)` (n × n, both triangles, the diagonal
    /// present, rows sorted and unique within a column).
    pub fn symbolic(n: usize, col_offsets: &[usize], rows: &[usize]) -> Result<Supernodal, CouplingError> {
        let bad = |what: String| CouplingError::Mesh(format!("the seepage matrix's pattern: {what}"));
        if col_offsets.len() != n + 1 || col_offsets[n] != rows.len() {
            return Err(bad(format!(
                "{} column offsets for {n} columns and {} rows",
                col_offsets.len(),
                rows.len()
            )));
        }
        let (mut offsets, mut lrows, mut pick) = (Vec::with_capacity(n + 1), Vec::new(), Vec::new());
        offsets.push(0);
        for j in 0..n {
            for (p, &i) in rows.iter().enumerate().take(col_offsets[j + 1]).skip(col_offsets[j]) {
                if i <= j {
                    lrows.push(i);
                    pick.push(p);
                }
            }
            offsets.push(lrows.len());
        }
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &offsets, None, &lrows);
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| bad(format!("{e:?}")))?;
        let scratch = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
        let solve_scratch = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        Ok(Supernodal {
            values: vec![0.0; symbolic.len_val()],
            symbolic,
            lower: vec![0.0; pick.len()],
            offsets,
            rows: lrows,
            pick,
            scratch,
            solve_scratch,
            factored: false,
        })
    }

    /// Stored values of L (the supernodes' dense blocks included).
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// The numeric factorisation of the matrix with the symbolic pattern's structure and `values`.
    pub fn refactor(&mut self, values: &[f64]) -> Result<(), CouplingError> {
        self.factored = false;
        let n = self.offsets.len() - 1;
        for (l, &p) in self.lower.iter_mut().zip(&self.pick) {
            *l = values[p];
        }
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &self.offsets, None, &self.rows),
            &self.lower,
        );
        self.symbolic
            .factorize_numeric_llt(
                &mut self.values,
                a,
                Side::Upper,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut self.scratch),
                Default::default(),
            )
            .map_err(|_| CouplingError::NotPositiveDefinite)?;
        self.factored = true;
        Ok(())
    }

    /// Solve `A x = b` in place (`x` holds b on entry).
    ///
    /// # Panics
    /// Before a successful [`Supernodal::refactor`] (as the simplicial factor does).
    pub fn solve_in_place(&mut self, x: &mut [f64]) {
        assert!(self.factored, "solve with a factor that is not factored");
        let n = x.len();
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(x, n, 1),
            Par::Seq,
            MemStack::new(&mut self.solve_scratch),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::darcy::cholesky::SparseCholesky;
    use crate::darcy::tests::grid_laplacian;

    #[test]
    fn the_supernodal_factor_solves_as_the_simplicial_one() {
        let n = 12;
        let (o, r, v) = grid_laplacian(n, 1e-3);
        let nn = n * n * n;
        let mut a = Supernodal::symbolic(nn, &o, &r).unwrap();
        let mut b = SparseCholesky::symbolic(nn, &o, &r).unwrap();
        a.refactor(&v).unwrap();
        b.refactor(&v).unwrap();
        let rhs: Vec<f64> = (0..nn).map(|k| ((k * 7919) % 101) as f64 - 50.0).collect();
        let (mut xa, mut xb) = (rhs.clone(), rhs.clone());
        a.solve_in_place(&mut xa);
        b.solve_in_place(&mut xb);
        let scale = xb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = xa.iter().zip(&xb).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(diff <= 1e-11 * scale, "solutions differ by {diff:e} (scale {scale:e})");
        // the residual of A x = b
        let mut res = rhs.clone();
        for j in 0..nn {
            for p in o[j]..o[j + 1] {
                res[r[p]] -= v[p] * xa[j];
            }
        }
        let rmax = res.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(rmax <= 1e-9, "residual {rmax:e}");
        // a refactorisation with other values is the new matrix's
        let v2: Vec<f64> = v.iter().map(|x| 2.0 * x).collect();
        a.refactor(&v2).unwrap();
        let mut x2 = rhs.clone();
        a.solve_in_place(&mut x2);
        let d2 = x2.iter().zip(&xa).fold(0.0f64, |m, (p, q)| m.max((2.0 * p - q).abs()));
        assert!(d2 <= 1e-11 * scale, "after refactoring twice the matrix: {d2:e}");
    }

    #[test]
    fn a_factor_faer_keeps_simplicial_reads_one_triangle() {
        // a 12 × 12 × 1 grid: supernodes too small for faer's supernodal path, so it factors simplicially, which
        // transposes its input; given both triangles it summed them twice and refused the matrix as indefinite
        let n = 12;
        let idx = |i: usize, j: usize| j * n + i;
        let (mut o, mut r, mut v) = (vec![0], vec![], vec![]);
        for a in 0..n * n {
            let (i, j) = (a % n, a / n);
            let mut col = vec![(a, 4.0 + 1e-3)];
            for (di, dj) in [(1i64, 0i64), (0, 1), (-1, 0), (0, -1)] {
                let (ii, jj) = (i as i64 + di, j as i64 + dj);
                if ii >= 0 && jj >= 0 && ii < n as i64 && jj < n as i64 {
                    col.push((idx(ii as usize, jj as usize), -1.0));
                }
            }
            col.sort_by_key(|e| e.0);
            r.extend(col.iter().map(|e| e.0));
            v.extend(col.iter().map(|e| e.1));
            o.push(r.len());
        }
        let mut a = Supernodal::symbolic(n * n, &o, &r).unwrap();
        let mut b = SparseCholesky::symbolic(n * n, &o, &r).unwrap();
        a.refactor(&v).unwrap();
        b.refactor(&v).unwrap();
        let (mut xa, mut xb) = (vec![1.0; n * n], vec![1.0; n * n]);
        a.solve_in_place(&mut xa);
        b.solve_in_place(&mut xb);
        let d = xa.iter().zip(&xb).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(d <= 1e-12, "{d:e}");
    }

    #[test]
    fn an_indefinite_matrix_is_an_error_and_the_factor_is_not_used() {
        let n = 4;
        let (o, r, mut v) = grid_laplacian(n, 1e-3);
        for j in 0..n * n * n {
            for p in o[j]..o[j + 1] {
                if r[p] == j {
                    v[p] = -v[p];
                }
            }
        }
        let mut a = Supernodal::symbolic(n * n * n, &o, &r).unwrap();
        assert!(matches!(a.refactor(&v), Err(CouplingError::NotPositiveDefinite)));
        let mut x = vec![1.0; n * n * n];
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| a.solve_in_place(&mut x)));
        assert!(r.is_err(), "a failed factor solved");
    }

    #[test]
    fn a_malformed_pattern_is_an_error() {
        assert!(Supernodal::symbolic(3, &[0, 1, 2], &[0, 1]).is_err());
        assert!(Supernodal::symbolic(2, &[0, 1, 3], &[0, 1]).is_err());
    }
}
