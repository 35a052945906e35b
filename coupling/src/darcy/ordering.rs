//! The cells' fill-reducing order (approximate minimum degree, the `amd` crate), which keeps the fill of
//! the Cholesky factor small.

use crate::mesh::FvMesh;

/// The cells' face-neighbour graph (adjacency lists) and its fill-reducing order: `perm[new] = old` and the
/// inverse, `iperm[old] = new`.
pub fn cell_order<M: FvMesh>(mesh: &M) -> (Vec<Vec<usize>>, Vec<usize>, Vec<usize>) {
    let n = mesh.n_cells();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for f in 0..mesh.n_internal_faces() {
        let (o, nb) = (mesh.owner(f), mesh.neighbour(f).unwrap_or(mesh.owner(f)));
        if nb != o {
            adj[o].push(nb);
            adj[nb].push(o);
        }
    }
    let perm = fill_reducing_order(&adj);
    let mut iperm = vec![0; n];
    for (new, &old) in perm.iter().enumerate() {
        iperm[old] = new;
    }
    (adj, perm, iperm)
}

/// Fill-reducing ordering of a symmetric sparsity graph given as adjacency lists
/// (approximate minimum degree): returns `perm` with `perm[new] = old`.
pub fn fill_reducing_order(adj: &[Vec<usize>]) -> Vec<usize> {
    let n = adj.len();
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut rows = Vec::new();
    col_ptr.push(0usize);
    for (v, nb) in adj.iter().enumerate() {
        let mut r: Vec<usize> = nb.iter().cloned().chain(std::iter::once(v)).collect();
        r.sort_unstable();
        r.dedup();
        rows.extend_from_slice(&r);
        col_ptr.push(rows.len());
    }
    match amd::order(n, &col_ptr, &rows, &amd::Control::default()) {
        Ok((perm, _, _)) => perm,
        // AMD refuses only malformed input, which the sorted pattern above is not
        Err(_) => (0..n).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::darcy::cholesky::SparseCholesky;

    #[test]
    fn amd_is_a_permutation_and_cuts_the_fill() {
        // a 60 x 60 five-point grid: natural (banded) order against the fill-reducing order
        let n = 60;
        let mut adj = vec![Vec::new(); n * n];
        for j in 0..n {
            for i in 0..n {
                let a = j * n + i;
                if i + 1 < n {
                    adj[a].push(a + 1);
                    adj[a + 1].push(a);
                }
                if j + 1 < n {
                    adj[a].push(a + n);
                    adj[a + n].push(a);
                }
            }
        }
        let fill = |perm: &[usize]| {
            let mut iperm = vec![0; perm.len()];
            for (k, &o) in perm.iter().enumerate() {
                iperm[o] = k;
            }
            let mut coo = nalgebra_sparse::CooMatrix::new(n * n, n * n);
            for (v, nb) in adj.iter().enumerate() {
                coo.push(iperm[v], iperm[v], 4.5);
                for &u in nb {
                    coo.push(iperm[v], iperm[u], -1.0);
                }
            }
            let m = nalgebra_sparse::CscMatrix::from(&coo);
            SparseCholesky::symbolic(n * n, m.col_offsets(), m.row_indices())
                .unwrap()
                .nnz()
        };
        let perm = fill_reducing_order(&adj);
        let mut seen = perm.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n * n).collect::<Vec<_>>());
        let natural = fill(&(0..n * n).collect::<Vec<_>>());
        let amd = fill(&perm);
        // the band order fills n per column (≈ n³ = 216,000); minimum degree is O(n² log n):
        // at most half of it here
        assert!(natural > 200_000, "natural fill {natural}");
        assert!(2 * amd < natural, "AMD fill {amd} against natural {natural}");
    }
}
