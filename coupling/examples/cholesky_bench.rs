//! The sparse Cholesky of the seepage matrix on the FiPy benchmark's 20,480-cell tunnel mesh (AMD order):
//! numeric refactorisation and one pair of triangular solves, seepdem's `SparseCholesky` against
//! nalgebra-sparse's `CscCholesky` on the same matrix (the reason the project carries its own):
//!     cargo run --release -p coupling --example cholesky_bench [-- N_THETA]
use coupling::darcy::cell_order;
use coupling::darcy::cholesky::SparseCholesky;
use coupling::mesh::{square_with_tunnel, RingPlacement};
use nalgebra_sparse::factorization::CscCholesky;
use nalgebra_sparse::{CooMatrix, CscMatrix};
use std::time::Instant;

fn best_of<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let n_theta: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(256);
    let mesh = square_with_tunnel(
        0.05,
        0.01,
        n_theta * 80 / 256,
        n_theta,
        RingPlacement::FaceCentresOnCircle,
    )
    .unwrap();
    let n = mesh.n_cells();
    // the embedded solver's own order of the cells
    let (_, _, iperm) = cell_order(&mesh);
    // the two-point Laplacian with a storage term, in the AMD order
    let mut coo = CooMatrix::new(n, n);
    for f in &mesh.faces[..mesh.n_internal_faces] {
        let (p, q) = (iperm[f.owner], iperm[f.neighbour.unwrap()]);
        let c = f.area / (mesh.cell_centres[f.owner] - mesh.cell_centres[f.neighbour.unwrap()]).norm();
        coo.push(p, q, -c);
        coo.push(q, p, -c);
        coo.push(p, p, c);
        coo.push(q, q, c);
    }
    for (c, v) in mesh.cell_volumes.iter().enumerate() {
        coo.push(iperm[c], iperm[c], 1e-2 * v / 1e-4);
    }
    let m = CscMatrix::from(&coo);
    let mut ours = SparseCholesky::symbolic(n, m.col_offsets(), m.row_indices()).unwrap();
    let mut theirs = CscCholesky::factor(&m).unwrap();
    let t_ours = best_of(5, || ours.refactor(m.values()).unwrap());
    let t_theirs = best_of(5, || theirs.refactor(m.values()).unwrap());
    let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
    let mut x = b.clone();
    let s_ours = best_of(20, || {
        x.copy_from_slice(&b);
        ours.solve_in_place(&mut x)
    });
    let mut xm = nalgebra::DMatrix::from_column_slice(n, 1, &b);
    let s_theirs = best_of(20, || {
        xm.copy_from_slice(&b);
        theirs.solve_mut(&mut xm)
    });
    let diff = x.iter().zip(xm.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("{n} cells, nnz(L) {}", ours.nnz());
    println!(
        "refactor: seepdem {:.2} ms, nalgebra-sparse {:.2} ms",
        1e3 * t_ours,
        1e3 * t_theirs
    );
    println!(
        "solve:    seepdem {:.3} ms, nalgebra-sparse {:.3} ms",
        1e3 * s_ours,
        1e3 * s_theirs
    );
    println!("max |x_seepdem - x_nalgebra| = {diff:.2e}");
}
