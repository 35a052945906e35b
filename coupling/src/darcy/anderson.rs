//! Anderson acceleration of the deferred-correction sweeps (Walker & Ni 2011), see the module docs of
//! [`super`] ("Converging the deferred correction").

use nalgebra::DMatrix;
use std::collections::VecDeque;

/// Anderson acceleration (type II, depth `m`) of a fixed-point iteration `x ← G(x)`:
/// given the input `x_k` and the output `g_k = G(x_k)`, the next input is
/// `g_k − ΔG γ` with `γ` minimising `‖f_k − ΔF γ‖₂`, `f = g − x` and `ΔF`, `ΔG` the differences
/// of the last `m` residuals and outputs. Depth 0 is the plain iteration.
pub(super) struct Anderson {
    depth: usize,
    x: Vec<f64>,
    f_prev: Option<Vec<f64>>,
    g_prev: Vec<f64>,
    df: VecDeque<Vec<f64>>,
    dg: VecDeque<Vec<f64>>,
    /// ΔFᵀΔF, kept in step with `df`: a new difference adds one row of dot products
    gram: VecDeque<VecDeque<f64>>,
}

/// Σ a_i b_i in four partial sums (a fixed order, so the same vectors give the same bits).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for m in 0..4 {
            acc[m] += x[m] * y[m];
        }
    }
    for (x, y) in ra.iter().zip(rb) {
        acc[0] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

impl Anderson {
    pub(super) fn new(depth: usize, n: usize) -> Anderson {
        Anderson {
            depth,
            x: if depth > 0 { vec![0.0; n] } else { Vec::new() },
            f_prev: None,
            g_prev: Vec::new(),
            df: VecDeque::new(),
            dg: VecDeque::new(),
            gram: VecDeque::new(),
        }
    }

    /// Forget everything (the map's linear part changed).
    pub(super) fn clear_history(&mut self) {
        self.f_prev = None;
        self.df.clear();
        self.dg.clear();
        self.gram.clear();
    }

    /// A new fixed-point problem with the same linear part: the differences stay valid (they
    /// do not depend on the right-hand side), the last residual does not.
    pub(super) fn start_solve(&mut self) {
        self.f_prev = None;
    }

    /// Record the input `x_k` of the coming evaluation of `G`.
    pub(super) fn remember_input(&mut self, x: &[f64]) {
        if self.depth > 0 {
            self.x.copy_from_slice(x);
        }
    }

    /// Given `g = G(x_k)` in place, replace it by the accelerated next input.
    pub(super) fn mix(&mut self, g: &mut [f64]) {
        if self.depth == 0 {
            return;
        }
        let f: Vec<f64> = g.iter().zip(&self.x).map(|(g, x)| g - x).collect();
        if let Some(fp) = &self.f_prev {
            let new_df: Vec<f64> = f.iter().zip(fp).map(|(a, b)| a - b).collect();
            if self.df.len() == self.depth {
                self.df.pop_front();
                self.dg.pop_front();
                self.gram.pop_front();
                for row in &mut self.gram {
                    row.pop_front();
                }
            }
            let mut row: VecDeque<f64> = self.df.iter().map(|d| dot(d, &new_df)).collect();
            for (r, &v) in self.gram.iter_mut().zip(&row) {
                r.push_back(v);
            }
            row.push_back(dot(&new_df, &new_df));
            self.gram.push_back(row);
            self.df.push_back(new_df);
            self.dg
                .push_back(g.iter().zip(&self.g_prev).map(|(a, b)| a - b).collect());
        }
        self.g_prev.clear();
        self.g_prev.extend_from_slice(g);
        let m = self.df.len();
        if m > 0 {
            // normal equations ΔFᵀΔF γ = ΔFᵀ f (m ≤ depth, a few): an SVD of the small Gram
            // matrix with a relative cut-off drops the nearly dependent directions
            let gram = DMatrix::from_fn(m, m, |i, j| self.gram[i][j]);
            let rhs = DMatrix::from_fn(m, 1, |i, _| dot(&self.df[i], &f));
            let svd = gram.svd(true, true);
            let cutoff = 1e-12 * svd.singular_values.max();
            if let Ok(gamma) = svd.solve(&rhs, cutoff) {
                for (j, dg) in self.dg.iter().enumerate() {
                    let c = gamma[(j, 0)];
                    for (gi, d) in g.iter_mut().zip(dg) {
                        *gi -= c * d;
                    }
                }
            }
        }
        self.f_prev = Some(f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anderson_keeps_its_gram_matrix_equal_to_a_full_recomputation() {
        let n = 37;
        let mut a = Anderson::new(3, n);
        let mut x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        for it in 0..9 {
            a.remember_input(&x);
            // an affine contraction G(x) = 0.5 x + c, with c changing (a new solve) half-way
            let mut g: Vec<f64> = x
                .iter()
                .enumerate()
                .map(|(i, v)| 0.5 * v + (i + it / 5) as f64)
                .collect();
            a.mix(&mut g);
            x = g;
            assert_eq!(a.gram.len(), a.df.len());
            assert!(a.df.len() <= 3);
            for (i, row) in a.gram.iter().enumerate() {
                assert_eq!(row.len(), a.df.len());
                for (j, v) in row.iter().enumerate() {
                    assert_eq!(*v, dot(&a.df[i], &a.df[j]), "iteration {it}, entry ({i}, {j})");
                }
            }
            if it == 4 {
                a.start_solve();
            }
        }
        a.clear_history();
        assert!(a.gram.is_empty() && a.df.is_empty());
    }
}
