//! The fill of the embedded solver's sparse Cholesky factor in 3D (AMD order), and what it costs, for both factors
//! (`simplicial`, src/darcy/cholesky.rs, and `supernodal`, faer's, src/darcy/supernodal.rs): on box meshes of n³
//! hexahedra and on Gmsh's tetrahedra of the hollow cylinder (`verify thiem-tet`'s mesh), the factor's stored
//! values (per cell, and in MB at 8 bytes each), the symbolic and the numeric factorisation and one pair of
//! triangular solves, best of three (the simplicial factor only up to 64,000 cells: 111 s per factorisation at
//! 110,592):
//!     cargo run --release -p coupling --example fill3d [-- box|tet]
//! With `krylov`: the supernodal factor against PCG/DIC (`src/darcy/pcg.rs`, what `LinearSolver::Auto` turns to
//! beyond `DIRECT_LIMIT_BYTES`) on boxes up to 64³, and PCG alone on 96³ and 128³ (0.9 M and 2.1 M cells, where
//! the factor would need tens of GB): for PCG "stored values" are the matrix's and the DIC diagonal, "numeric" is
//! the DIC diagonal, "solves" one solve from zero to a relative residual of 1e-13 (its iterations beside it),
//! and its solution is checked against the factor's where both run.
use coupling::darcy::cell_order;
use coupling::darcy::cholesky::SparseCholesky;
use coupling::darcy::pcg::Pcg;
use coupling::darcy::supernodal::Supernodal;
use coupling::mesh::{box_mesh, FvMesh, FvVector};
use coupling::verify::three_d::{gmsh_mesh, HOLLOW_CYLINDER_GEO};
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

/// The two-point Laplacian (face area / centre distance) plus a storage term, in the solver's cell order, as
/// compressed columns of both triangles.
fn matrix<M: FvMesh>(mesh: &M) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let n = mesh.n_cells();
    let (_, perm, iperm) = cell_order(mesh);
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut diag = vec![1e-3; n];
    for f in 0..mesh.n_internal_faces() {
        let (o, nb) = (mesh.owner(f), mesh.neighbour(f).unwrap());
        let c = mesh.face_area(f) / (mesh.cell_centre(nb) - mesh.cell_centre(o)).norm();
        let (p, q) = (iperm[o], iperm[nb]);
        cols[p].push((q, -c));
        cols[q].push((p, -c));
        diag[o] += c;
        diag[nb] += c;
    }
    let (mut offsets, mut rows, mut values) = (vec![0], Vec::new(), Vec::new());
    for (j, col) in cols.iter_mut().enumerate() {
        col.push((j, diag[perm[j]]));
        col.sort_by_key(|e| e.0);
        rows.extend(col.iter().map(|e| e.0));
        values.extend(col.iter().map(|e| e.1));
        offsets.push(rows.len());
    }
    (offsets, rows, values)
}

fn report<M: FvMesh>(label: &str, mesh: &M) {
    let n = mesh.n_cells();
    let (offsets, rows, values) = matrix(mesh);
    let line = |kind: &str, nnz: usize, t: [f64; 3]| {
        println!(
            "| {label} | {kind} | {n} | {nnz} | {:.0} | {:.0} | {:.3} | {:.3} | {:.4} |",
            nnz as f64 / n as f64,
            nnz as f64 * 8.0 / 1e6,
            t[0],
            t[1],
            t[2]
        )
    };
    let mut x = vec![0.0; n];
    if n <= 64_000 {
        let mut symbolic = None;
        let t_sym = best_of(3, || {
            symbolic = Some(SparseCholesky::symbolic(n, &offsets, &rows).unwrap())
        });
        let mut l = symbolic.unwrap();
        let t_num = best_of(3, || l.refactor(&values).unwrap());
        let mut b = vec![1.0; n];
        let t_solve = best_of(3, || l.solve_in_place(&mut b));
        line("simplicial", l.nnz(), [t_sym, t_num, t_solve]);
        x = b;
    }
    let mut symbolic = None;
    let t_sym = best_of(3, || symbolic = Some(Supernodal::symbolic(n, &offsets, &rows).unwrap()));
    let mut l = symbolic.unwrap();
    let t_num = best_of(3, || l.refactor(&values).unwrap());
    let mut b = vec![1.0; n];
    let t_solve = best_of(3, || l.solve_in_place(&mut b));
    line("supernodal", l.nnz(), [t_sym, t_num, t_solve]);
    if n <= 64_000 {
        // both solved the same right-hand side three times in place: the same iterate
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = x.iter().zip(&b).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(d <= 1e-9 * scale, "the factors disagree: {d:e} of {scale:e}");
    }
}

/// The supernodal factor (up to 64³) and PCG/DIC on one mesh, one solve of b = 1 each.
fn report_krylov<M: FvMesh>(label: &str, mesh: &M) {
    let n = mesh.n_cells();
    let (offsets, rows, values) = matrix(mesh);
    let mut direct = None;
    if n <= 262_144 {
        let mut l = Supernodal::symbolic(n, &offsets, &rows).unwrap();
        let t_num = best_of(1, || l.refactor(&values).unwrap());
        let mut b = vec![1.0; n];
        let t_solve = best_of(1, || l.solve_in_place(&mut b));
        println!(
            "| {label} | supernodal | {n} | {} | {:.0} | {:.0} | {t_num:.3} | {t_solve:.4} | |",
            l.nnz(),
            l.nnz() as f64 / n as f64,
            l.nnz() as f64 * 8.0 / 1e6
        );
        direct = Some(b);
    }
    let mut p = Pcg::symbolic(n, &offsets, &rows).unwrap();
    let t_num = best_of(3, || p.refactor(&values).unwrap());
    let mut x = vec![];
    let t_solve = best_of(3, || {
        x = vec![1.0; n];
        p.solve_in_place(&mut x).unwrap()
    });
    println!(
        "| {label} | pcg (DIC) | {n} | {} | {:.0} | {:.0} | {t_num:.3} | {t_solve:.4} | {} |",
        p.nnz(),
        p.nnz() as f64 / n as f64,
        p.nnz() as f64 * 8.0 / 1e6,
        p.iterations
    );
    if let Some(b) = direct {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let d = x.iter().zip(&b).fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(d <= 1e-9 * scale, "PCG and the factor disagree: {d:e} of {scale:e}");
    }
}

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "both".into());
    if which == "krylov" {
        println!("| mesh | solver | cells | stored values | per cell | MB | numeric s | solve s | iterations |");
        println!("|---|---|---|---|---|---|---|---|---|");
        for n in [32, 48, 64, 96, 128] {
            report_krylov(
                &format!("box {n}³ hexahedra"),
                &box_mesh(1.0, 1.0, 1.0, n, n, n).unwrap(),
            );
        }
        return;
    }
    println!("| mesh | factor | cells | stored values | per cell | MB | symbolic s | numeric s | solves s |");
    println!("|---|---|---|---|---|---|---|---|---|");
    if which != "tet" {
        for n in [16, 24, 32, 40, 48, 64] {
            report(
                &format!("box {n}³ hexahedra"),
                &box_mesh(1.0, 1.0, 1.0, n, n, n).unwrap(),
            );
        }
    }
    if which != "box" {
        for f in [0.2, 0.14, 0.1, 0.07] {
            let m = gmsh_mesh(HOLLOW_CYLINDER_GEO, &[("f", f), ("hz", 3.0)]).unwrap();
            report(&format!("hollow cylinder, Gmsh tetrahedra, f = {f}"), &m);
        }
    }
}
