//! The Krylov solver for meshes whose Cholesky factor does not fit ([`LinearSolver`](super::LinearSolver)):
//! faer's preconditioned conjugate gradient (`faer::operator::conjugate_gradient`) with OpenFOAM's DIC
//! preconditioner, the pair laplacianFoam solves the same matrix with (`PCG` / `DIC` in the study's
//! `fvSolution`), behind the interface of the direct factors (`refactor`, `solve_in_place`).
//!
//! Why faer's CG: the project already depends on faer for the supernodal factor, its CG is the textbook algorithm
//! over any linear operator with a preconditioner trait, and it runs sequentially here (`Par::Seq`), so a solve's
//! bits do not depend on the thread count. Why DIC: it is OpenFOAM's own choice for this symmetric matrix, it needs
//! one value per cell beyond the matrix (a direct factor of a 3D mesh needs hundreds: BENCHMARKS.md "the Cholesky
//! factor's fill"), and it keeps the iteration count growing as about the cube root of the cells on 3D meshes.
//!
//! DIC (diagonal incomplete Cholesky): with A = L + D_A + Lᵀ (L its strict lower triangle), the preconditioner is
//! M = (D + L) D⁻¹ (D + Lᵀ) with d_i = a_ii − Σ_{j<i} a_ij² / d_j, which keeps A's off-diagonal part and changes
//! only the diagonal.

use crate::CouplingError;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::conjugate_gradient::{conjugate_gradient, conjugate_gradient_scratch, CgParams};
use faer::matrix_free::{InitialGuessStatus, LinOp, Precond};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{MatMut, MatRef, Par};

/// The relative residual ‖b − A x‖ / ‖b‖ a solve stops at: a few hundred times the round-off of the matrix's
/// entries, below the 1e-13 of the head range the OpenFOAM comparisons hold the solvers to.
pub const REL_TOLERANCE: f64 = 1e-13;

/// A symmetric positive-definite matrix in compressed columns (both triangles, rows sorted), solved by PCG/DIC.
pub struct Pcg {
    offsets: Vec<usize>,
    rows: Vec<usize>,
    values: Vec<f64>,
    /// The strict lower triangle by columns (the preconditioner's sweeps read only it): its offsets, rows, where
    /// each entry sits in `values`, and its values.
    lower_offsets: Vec<usize>,
    lower_rows: Vec<usize>,
    lower_pick: Vec<usize>,
    lower: Vec<f64>,
    /// The DIC diagonal's reciprocals, 1/d_i.
    rdiag: Vec<f64>,
    factored: bool,
    scratch: MemBuffer,
    /// The right-hand side of a solve (kept: a coupled run solves once per corrector).
    rhs: faer::Mat<f64>,
    /// The last solve's iterations.
    pub iterations: usize,
}

impl std::fmt::Debug for Pcg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pcg {{ n: {}, nnz: {} }}", self.rdiag.len(), self.values.len())
    }
}

/// The DIC preconditioner of a matrix: the matrix's strict lower triangle (in compressed columns) and 1/d.
#[derive(Debug)]
struct Dic<'a> {
    offsets: &'a [usize],
    rows: &'a [usize],
    values: &'a [f64],
    rdiag: &'a [f64],
}

impl Dic<'_> {
    /// z = M⁻¹ r for one column, in place: (D + L) u = r forward, then (D + Lᵀ) z = D u backward.
    fn solve(&self, z: &mut [f64]) {
        let n = self.rdiag.len();
        for j in 0..n {
            z[j] *= self.rdiag[j];
            let uj = z[j];
            let (a, b) = (self.offsets[j], self.offsets[j + 1]);
            for (&i, &v) in self.rows[a..b].iter().zip(&self.values[a..b]) {
                z[i] -= v * uj;
            }
        }
        // z now holds u; w = D u, then z_j = (w_j − Σ_{i>j} a_ij z_i) / d_j = u_j − (Σ_{i>j} a_ij z_i) / d_j
        for j in (0..n).rev() {
            let (a, b) = (self.offsets[j], self.offsets[j + 1]);
            let s: f64 = self.rows[a..b]
                .iter()
                .zip(&self.values[a..b])
                .map(|(&i, &v)| v * z[i])
                .sum();
            z[j] -= s * self.rdiag[j];
        }
    }
}

impl LinOp<f64> for Dic<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.rdiag.len()
    }
    fn ncols(&self) -> usize {
        self.rdiag.len()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        out.copy_from(rhs);
        for c in 0..out.ncols() {
            let col = out.as_mut().col_mut(c);
            match col.try_as_col_major_mut() {
                Some(z) => self.solve(z.as_slice_mut()),
                None => {
                    let mut col = out.as_mut().col_mut(c);
                    let mut z: Vec<f64> = (0..col.nrows()).map(|i| col[i]).collect();
                    self.solve(&mut z);
                    for (i, v) in z.iter().enumerate() {
                        col[i] = *v;
                    }
                }
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        // a real operator is its own conjugate
        self.apply(out, rhs, par, stack)
    }
}

impl Precond<f64> for Dic<'_> {}

impl Pcg {
    /// The pattern `(col_offsets, rows)` (n × n, both triangles, the diagonal present, rows sorted and unique
    /// within a column).
    pub fn symbolic(n: usize, col_offsets: &[usize], rows: &[usize]) -> Result<Pcg, CouplingError> {
        let bad = |what: String| CouplingError::Mesh(format!("the seepage matrix's pattern: {what}"));
        if col_offsets.len() != n + 1 || col_offsets[n] != rows.len() {
            return Err(bad(format!(
                "{} column offsets for {n} columns and {} rows",
                col_offsets.len(),
                rows.len()
            )));
        }
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, col_offsets, None, rows);
        let zeros = vec![0.0; rows.len()];
        let a = SparseColMatRef::new(pattern, &zeros[..]);
        let scratch = MemBuffer::new(conjugate_gradient_scratch(
            faer::matrix_free::IdentityPrecond { dim: n },
            a,
            1,
            Par::Seq,
        ));
        let (mut lower_offsets, mut lower_rows, mut lower_pick) = (vec![0], vec![], vec![]);
        for j in 0..n {
            for (p, &i) in rows.iter().enumerate().take(col_offsets[j + 1]).skip(col_offsets[j]) {
                if i > j {
                    lower_rows.push(i);
                    lower_pick.push(p);
                }
            }
            lower_offsets.push(lower_rows.len());
        }
        Ok(Pcg {
            lower: vec![0.0; lower_pick.len()],
            lower_offsets,
            lower_rows,
            lower_pick,
            offsets: col_offsets.to_vec(),
            rows: rows.to_vec(),
            values: vec![0.0; rows.len()],
            rdiag: vec![0.0; n],
            factored: false,
            scratch,
            rhs: faer::Mat::zeros(n, 1),
            iterations: 0,
        })
    }

    /// Values held: the matrix's, its lower triangle's copy and the DIC diagonal.
    pub fn nnz(&self) -> usize {
        self.values.len() + self.lower.len() + self.rdiag.len()
    }

    /// Take the matrix's `values` and build the DIC diagonal; a non-positive pivot (a matrix that is not
    /// positive definite) is an error.
    pub fn refactor(&mut self, values: &[f64]) -> Result<(), CouplingError> {
        self.factored = false;
        if values.len() != self.values.len() {
            return Err(CouplingError::Mesh(format!(
                "the seepage matrix has {} values for a pattern of {}",
                values.len(),
                self.values.len()
            )));
        }
        self.values.copy_from_slice(values);
        for (l, &p) in self.lower.iter_mut().zip(&self.lower_pick) {
            *l = values[p];
        }
        let n = self.rdiag.len();
        let mut d: Vec<f64> = (0..n)
            .map(|j| {
                (self.offsets[j]..self.offsets[j + 1])
                    .find(|&p| self.rows[p] == j)
                    .map_or(0.0, |p| self.values[p])
            })
            .collect();
        for j in 0..n {
            if !(d[j] > 0.0 && d[j].is_finite()) {
                return Err(CouplingError::NotPositiveDefinite);
            }
            let r = 1.0 / d[j];
            self.rdiag[j] = r;
            let (a, b) = (self.lower_offsets[j], self.lower_offsets[j + 1]);
            for (&i, &v) in self.lower_rows[a..b].iter().zip(&self.lower[a..b]) {
                d[i] -= v * v * r;
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Solve `A x = b` in place (`x` holds b on entry) to [`REL_TOLERANCE`], from x = 0.
    ///
    /// # Panics
    /// Before a successful [`Pcg::refactor`] (as the direct factors do).
    pub fn solve_in_place(&mut self, x: &mut [f64]) -> Result<(), CouplingError> {
        assert!(self.factored, "solve with a matrix that is not set");
        let n = x.len();
        for (i, v) in x.iter_mut().enumerate() {
            self.rhs[(i, 0)] = *v;
            *v = 0.0;
        }
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &self.offsets, None, &self.rows),
            &self.values[..],
        );
        let dic = Dic {
            offsets: &self.lower_offsets,
            rows: &self.lower_rows,
            values: &self.lower,
            rdiag: &self.rdiag,
        };
        // from x = 0, told as `MaybeNonZero`: faer 0.23's `Zero` branch leaves its residual unset (its first
        // residual must be b); one product with A more
        let params = CgParams {
            initial_guess: InitialGuessStatus::MaybeNonZero,
            rel_tolerance: REL_TOLERANCE,
            abs_tolerance: 0.0,
            max_iters: 20 * n.max(50),
            ..Default::default()
        };
        let info = conjugate_gradient(
            MatMut::from_column_major_slice_mut(x, n, 1),
            dic,
            a,
            self.rhs.as_ref(),
            params,
            |_| {},
            Par::Seq,
            MemStack::new(&mut self.scratch),
        )
        .map_err(|e| CouplingError::Solver(format!("the conjugate gradient solve did not converge: {e:?}")))?;
        self.iterations = info.iter_count;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::darcy::supernodal::Supernodal;
    use crate::darcy::tests::grid_laplacian;

    #[test]
    fn pcg_dic_solves_a_3d_laplacian_as_the_direct_factor_does() {
        let n = 14;
        let (offsets, rows, vals) = grid_laplacian(n, 1e-3);
        let m = n * n * n;
        let b: Vec<f64> = (0..m).map(|i| ((i * 37) % 101) as f64 - 50.0).collect();
        let mut direct = Supernodal::symbolic(m, &offsets, &rows).unwrap();
        direct.refactor(&vals).unwrap();
        let mut x_d = b.clone();
        direct.solve_in_place(&mut x_d);
        let mut pcg = Pcg::symbolic(m, &offsets, &rows).unwrap();
        pcg.refactor(&vals).unwrap();
        let mut x_k = b.clone();
        pcg.solve_in_place(&mut x_k).unwrap();
        let scale = x_d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let err = x_d.iter().zip(&x_k).fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        assert!(err <= 1e-10 * scale, "max difference {err:e} of {scale:e}");
        // DIC earns its keep: the same solve unpreconditioned takes several times the iterations
        let with_dic = pcg.iterations;
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(m, m, &offsets, None, &rows),
            &vals[..],
        );
        let mut x = vec![0.0; m];
        let bm = faer::Mat::from_fn(m, 1, |i, _| b[i]);
        let params = CgParams {
            initial_guess: InitialGuessStatus::MaybeNonZero,
            rel_tolerance: REL_TOLERANCE,
            ..Default::default()
        };
        let id = faer::matrix_free::IdentityPrecond { dim: m };
        let mut buf = MemBuffer::new(conjugate_gradient_scratch(id, a, 1, Par::Seq));
        let info = conjugate_gradient(
            MatMut::from_column_major_slice_mut(&mut x, m, 1),
            id,
            a,
            bm.as_ref(),
            params,
            |_| {},
            Par::Seq,
            MemStack::new(&mut buf),
        )
        .unwrap();
        assert!(
            with_dic * 2 < info.iter_count,
            "DIC {with_dic} iterations, none {}",
            info.iter_count
        );
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_is_an_error() {
        let (offsets, rows, mut vals) = grid_laplacian(3, 1e-3);
        let m = 27;
        let mut pcg = Pcg::symbolic(m, &offsets, &rows).unwrap();
        // the first diagonal negative
        let p = (offsets[0]..offsets[1]).find(|&p| rows[p] == 0).unwrap();
        vals[p] = -1.0;
        assert!(matches!(pcg.refactor(&vals), Err(CouplingError::NotPositiveDefinite)));
        assert!(pcg.refactor(&vals[1..]).is_err());
    }
}
